//! What the commands say on standard error besides their errors: one line
//! per file written or removed, the run's figures, and with `-v` more.
//! `-q` keeps only the errors. Standard output carries only what a command
//! was asked to write there (`--out -`, `--summary-json -`).

use std::io::Write;
use std::path::Path;
use std::sync::atomic::{AtomicU8, Ordering};

/// 0 quiet (`-q`), 1 normal, 2 and more verbose (`-v`, `-vv`).
static LEVEL: AtomicU8 = AtomicU8::new(1);

/// Sets the level from the global `-q` and `-v` flags.
pub fn set_level(quiet: bool, verbose: u8) {
    let level = if quiet { 0 } else { 1 + verbose.min(254) };
    LEVEL.store(level, Ordering::Relaxed);
}

pub fn level() -> u8 {
    LEVEL.load(Ordering::Relaxed)
}

/// A progress bar is drawn (on a terminal) unless `-q`.
pub fn progress_allowed() -> bool {
    level() >= 1
}

fn line(text: &str) {
    // Not `eprintln!`: a closed stderr must not turn a result into a panic.
    let _ = writeln!(std::io::stderr(), "{text}");
}

/// A line of the normal output (silenced by `-q`).
pub fn say(text: &str) {
    if level() >= 1 {
        line(text);
    }
}

/// A line only `-v` shows.
pub fn detail(text: &str) {
    if level() >= 2 {
        line(text);
    }
}

/// `wrote PATH`: each file a command writes, once written.
pub fn wrote(path: &Path) {
    say(&format!("wrote {}", path.display()));
}

/// `made directory PATH`: a directory the command was asked to make.
pub fn made_dir(path: &Path) {
    say(&format!("made directory {}", path.display()));
}

/// Removes `path`, an output of an earlier run that this run does not
/// write again (so that it is not taken for this run's), and says so.
pub fn remove_stale(path: &Path, why: &str) -> Result<(), String> {
    match std::fs::symlink_metadata(path) {
        Ok(md) if md.is_file() => {
            std::fs::remove_file(path).map_err(|e| format!("{}: {e}", path.display()))?;
            say(&format!("removed {} ({why})", path.display()));
            Ok(())
        }
        _ => Ok(()),
    }
}

/// A spinner on a terminal (not with `-q`) for work of unknown length (a
/// long `simulate`, `compare`): it shows only once the work has taken
/// `after`, so a run of a few milliseconds draws nothing, and it goes when
/// the returned guard is dropped.
pub fn spinner_after(after: std::time::Duration, message: String) -> Spinner {
    #[cfg(feature = "design")]
    {
        use std::io::IsTerminal;
        if std::io::stderr().is_terminal() && progress_allowed() {
            let (tx, rx) = std::sync::mpsc::channel::<()>();
            let thread = std::thread::spawn(move || {
                if rx.recv_timeout(after).is_ok() {
                    return;
                }
                let bar = indicatif::ProgressBar::new_spinner();
                bar.set_style(
                    indicatif::ProgressStyle::with_template("{spinner} {msg} {elapsed}")
                        .expect("a valid template"),
                );
                bar.set_message(message);
                bar.enable_steady_tick(std::time::Duration::from_millis(120));
                let _ = rx.recv();
                bar.finish_and_clear();
            });
            return Spinner(Some((tx, thread)));
        }
    }
    let _ = (after, message);
    Spinner(None)
}

/// Ends the spinner of [`spinner_after`] when dropped.
pub struct Spinner(Option<(std::sync::mpsc::Sender<()>, std::thread::JoinHandle<()>)>);

impl Drop for Spinner {
    fn drop(&mut self) {
        if let Some((tx, thread)) = self.0.take() {
            let _ = tx.send(());
            let _ = thread.join();
        }
    }
}
