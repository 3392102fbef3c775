//! SIGINT and SIGTERM during a long search or sweep: the first asks it to
//! stop; it then writes what it has done and exits with 128 + the signal
//! (130, 143), as a shell reports a process the signal ended. A second
//! signal ends the process at once, in case the writing itself hangs.

use signal_hook::consts::{SIGINT, SIGTERM};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Arc;

/// The stop request, set by the signal handlers.
#[derive(Debug, Clone)]
pub struct Interrupt {
    signal: Arc<AtomicUsize>,
}

impl Interrupt {
    /// Installs the handlers (for the rest of the process).
    pub fn register() -> Result<Interrupt, String> {
        let signal = Arc::new(AtomicUsize::new(0));
        let armed = Arc::new(AtomicBool::new(false));
        let fail = |e: std::io::Error| format!("signal handler: {e}");
        for sig in [SIGINT, SIGTERM] {
            // The shutdown goes first: at the first signal `armed` is still
            // false, and the next handler sets it.
            signal_hook::flag::register_conditional_shutdown(sig, 128 + sig, armed.clone())
                .map_err(fail)?;
            signal_hook::flag::register(sig, armed.clone()).map_err(fail)?;
            signal_hook::flag::register_usize(sig, signal.clone(), sig as usize).map_err(fail)?;
        }
        Ok(Interrupt { signal })
    }

    /// The signal that asked to stop, if one did.
    pub fn signal(&self) -> Option<i32> {
        match self.signal.load(Ordering::Relaxed) {
            0 => None,
            s => Some(s as i32),
        }
    }

    pub fn requested(&self) -> bool {
        self.signal().is_some()
    }
}

pub fn name(sig: i32) -> &'static str {
    match sig {
        SIGINT => "SIGINT",
        SIGTERM => "SIGTERM",
        _ => "a signal",
    }
}

/// Ends the process after an interrupted command wrote what it had.
pub fn exit(sig: i32, message: &str) -> ! {
    use std::io::Write;
    let _ = writeln!(
        std::io::stderr(),
        "wheelbot: interrupted by {}: {message}",
        name(sig)
    );
    std::process::exit(128 + sig)
}
