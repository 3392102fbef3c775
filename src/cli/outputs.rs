//! Output paths checked before the work that fills them: a command that
//! writes several files (a sweep's CSV and plot, `optimize`'s out-dir)
//! either writes them all or, when one path is unusable, none, instead of
//! failing half-way after minutes of runs.

use std::fs::OpenOptions;
use std::path::{Path, PathBuf};

/// Checks that each `(argument, path)` can be written, before anything
/// is: missing parent directories are created (as the writes would
/// create them), a directory or a path under a regular file is refused,
/// an existing file is opened for writing without truncating it, and a new
/// one is created and removed again. On a refusal the directories this
/// made are removed again, so a refused command leaves nothing behind.
/// The error names the argument and the path.
pub fn check_writable(paths: &[(&str, &Path)]) -> Result<Made, String> {
    let mut made = Made(Vec::new());
    match paths.iter().try_for_each(|&(arg, p)| {
        probe(p, &mut made.0).map_err(|e| format!("{arg} {}: {e}", p.display()))
    }) {
        Ok(()) => Ok(made),
        Err(e) => {
            made.undo();
            Err(e)
        }
    }
}

/// The directories [`check_writable`] made, to remove again if the work
/// fails before writing into them.
#[derive(Debug)]
#[must_use]
pub struct Made(Vec<PathBuf>);

impl Made {
    /// Removes the directories made, innermost first; `remove_dir` only
    /// removes an empty directory, so nothing written there since goes.
    pub fn undo(self) {
        for d in self.0.iter().rev() {
            let _ = std::fs::remove_dir(d);
        }
    }
}

fn probe(p: &Path, made: &mut Vec<PathBuf>) -> Result<(), String> {
    if let Some(dir) = p.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dirs(dir, made)?;
    }
    match std::fs::metadata(p) {
        Ok(md) if md.is_dir() => Err("is a directory".into()),
        Ok(_) => {
            // Non-blocking, so that a FIFO without a reader is an error
            // (ENXIO) here rather than a hang; no truncation: the file is
            // only replaced once the work is done.
            let mut o = OpenOptions::new();
            o.write(true);
            #[cfg(unix)]
            {
                use std::os::unix::fs::OpenOptionsExt;
                o.custom_flags(libc::O_NONBLOCK);
            }
            o.open(p).map(drop).map_err(|e| e.to_string())
        }
        Err(_) => {
            OpenOptions::new()
                .write(true)
                .create_new(true)
                .open(p)
                .map_err(|e| e.to_string())?;
            std::fs::remove_file(p).map_err(|e| e.to_string())
        }
    }
}

/// `create_dir_all`, recording each directory it makes.
fn create_dirs(dir: &Path, made: &mut Vec<PathBuf>) -> Result<(), String> {
    if dir.is_dir() {
        return Ok(());
    }
    if let Some(up) = dir.parent().filter(|d| !d.as_os_str().is_empty()) {
        create_dirs(up, made)?;
    }
    match std::fs::create_dir(dir) {
        Ok(()) => {
            made.push(dir.to_path_buf());
            Ok(())
        }
        Err(e) if e.kind() == std::io::ErrorKind::AlreadyExists && dir.is_dir() => Ok(()),
        Err(e) => Err(format!("directory {}: {e}", dir.display())),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_refusal_leaves_nothing_and_names_the_path() {
        let d = std::env::temp_dir().join(format!("wb-outputs-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&d);
        std::fs::create_dir_all(d.join("taken")).unwrap();
        let ok = d.join("new").join("deeper").join("a.csv");
        let bad = d.join("taken");
        let e = check_writable(&[("--out", &ok), ("--plot", &bad)]).unwrap_err();
        assert!(
            e.contains("--plot") && e.contains(&bad.display().to_string()),
            "{e}"
        );
        assert!(!d.join("new").exists(), "the directories it made are gone");
        let made = check_writable(&[("--out", &ok)]).unwrap();
        assert!(ok.parent().unwrap().is_dir() && !ok.exists());
        made.undo();
        assert!(!d.join("new").exists());
        // An existing file is kept as it is.
        let _ = check_writable(&[("--out", &ok)]).unwrap();
        std::fs::write(&ok, "keep").unwrap();
        let _ = check_writable(&[("--out", &ok)]).unwrap();
        assert_eq!(std::fs::read_to_string(&ok).unwrap(), "keep");
        let _ = std::fs::remove_dir_all(&d);
    }
}
