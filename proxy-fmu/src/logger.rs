//! Messages to the tool's logger (the `logger` of fmi2CallbackFunctions).

use crate::ffi::{
    fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status, DISCARD, ERROR, OK, WARNING,
};
use std::ffi::CString;

pub struct Logger {
    callback: Option<fmi2CallbackLogger>,
    env: fmi2ComponentEnvironment,
    instance: CString,
    /// fmi2Instantiate's loggingOn / fmi2SetDebugLogging: the remote FMU's
    /// own messages are passed on only then; the proxy's errors always.
    pub debug: bool,
}

// SAFETY: the environment pointer is the tool's, handed back to its own
// logger; the proxy never dereferences it. An instance is called by one
// thread at a time (FMI), behind a Mutex here.
unsafe impl Send for Logger {}

fn c(s: &str) -> CString {
    CString::new(s.replace('\0', " ")).expect("no NUL left")
}

impl Logger {
    pub fn new(
        callback: Option<fmi2CallbackLogger>,
        env: fmi2ComponentEnvironment,
        instance: &str,
        debug: bool,
    ) -> Logger {
        Logger {
            callback,
            env,
            instance: c(instance),
            debug,
        }
    }

    fn emit(&self, status: fmi2Status, category: &str, message: &str) {
        if let Some(f) = self.callback {
            let (cat, msg) = (c(category), c(message));
            // SAFETY: the tool's logger, with NUL-terminated strings that
            // live across the call and a "%s" format with one argument.
            unsafe {
                f(
                    self.env,
                    self.instance.as_ptr(),
                    status,
                    cat.as_ptr(),
                    c"%s".as_ptr(),
                    msg.as_ptr(),
                )
            };
        }
    }

    pub fn error(&self, message: &str) {
        self.emit(ERROR, "logStatusError", message);
    }

    pub fn warning(&self, message: &str) {
        if self.debug {
            self.emit(WARNING, "logStatusWarning", message);
        }
    }

    /// Why a call answered fmi2Discard (with debug logging on).
    pub fn discard(&self, message: &str) {
        if self.debug {
            self.emit(DISCARD, "logStatusDiscard", message);
        }
    }

    /// A message the remote FMU logged (with debug logging on).
    pub fn remote(&self, message: &str) {
        if self.debug {
            self.emit(OK, "logAll", &format!("[remote] {message}"));
        }
    }
}
