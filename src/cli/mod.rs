//! The `wheelbot` command line: a whole run on an output grid, the
//! `simulate` command and its plot, `compare` (a HIL run against the
//! simulation of the driver's loop).

pub mod animate;
pub mod compare;
#[cfg(feature = "design")]
pub mod interrupt;
#[cfg(feature = "design")]
pub mod optimize;
pub mod outputs;
pub mod plot;
pub mod run;
pub mod simulate;
#[cfg(feature = "design")]
pub mod sweep;

/// The exit status of a result that could not be written to standard
/// output (a closed pipe, a full device); refusals of arguments are 2.
pub const EXIT_STDOUT: i32 = 3;

/// Writes `text` (`what`, for the message) to standard output and flushes
/// it. On an error (the reader gone: `| head -c 10`; `>/dev/full`) prints
/// one line, "wheelbot: writing the summary to stdout: Broken pipe", and
/// exits with [`EXIT_STDOUT`]: never a panic.
pub fn to_stdout(what: &str, text: &str) {
    use std::io::Write;
    let mut out = std::io::stdout().lock();
    if let Err(e) = out.write_all(text.as_bytes()).and_then(|()| out.flush()) {
        let _ = writeln!(std::io::stderr(), "wheelbot: writing {what} to stdout: {e}");
        std::process::exit(EXIT_STDOUT);
    }
}
