//! The `wheelbot` command line: a whole run on an output grid, the
//! `simulate` command and its plot, `compare` (a HIL run against the
//! simulation of the driver's loop).

pub mod animate;
pub mod compare;
pub mod figure;
#[cfg(feature = "design")]
pub mod interrupt;
#[cfg(feature = "design")]
pub mod optimize;
pub mod outputs;
pub mod plot;
pub mod report;
pub mod run;
pub mod simulate;
#[cfg(feature = "design")]
pub mod sweep;
#[cfg(feature = "design")]
pub mod sweep_plot;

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
    let written = if STDOUT_WAS_CLOSED.load(std::sync::atomic::Ordering::Relaxed) {
        Err(std::io::Error::other("standard output is closed"))
    } else {
        out.write_all(text.as_bytes()).and_then(|()| out.flush())
    };
    if let Err(e) = written {
        let _ = writeln!(std::io::stderr(), "wheelbot: writing {what} to stdout: {e}");
        std::process::exit(EXIT_STDOUT);
    }
}

/// Standard output was closed when the command started (see
/// [`hold_standard_descriptors`]).
pub static STDOUT_WAS_CLOSED: std::sync::atomic::AtomicBool =
    std::sync::atomic::AtomicBool::new(false);

/// Call before `main` (the binary's ELF constructor), before any file is
/// opened. A standard descriptor
/// the parent closed (`>&-`) would be the first one the next open takes:
/// `--out`'s CSV would then get the summary meant for standard output (and
/// Rust's stdout takes a closed descriptor for success, so nothing would
/// say so). /dev/null holds its place, and [`to_stdout`] reports it.
pub fn hold_standard_descriptors() {
    for fd in 0..3 {
        // SAFETY: fcntl/open/dup2/close on plain integers, before any
        // other thread exists.
        unsafe {
            if libc::fcntl(fd, libc::F_GETFD) == -1 {
                if fd == 1 {
                    STDOUT_WAS_CLOSED.store(true, std::sync::atomic::Ordering::Relaxed);
                }
                let null = libc::open(c"/dev/null".as_ptr(), libc::O_RDWR);
                if null >= 0 && null != fd {
                    libc::dup2(null, fd);
                    libc::close(null);
                }
            }
        }
    }
}
