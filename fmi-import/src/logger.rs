//! Getting the FMU's log messages to the caller.
//!
//! Each instance owns a boxed [`LogContext`]; its address is the
//! `componentEnvironment` handed to `fmi2Instantiate`, which the FMU passes
//! back to every logger call. `csrc/logger.c` formats the variadic message
//! and calls [`LogContext::deliver`] through the context's first field.

use std::ffi::{c_char, c_int, c_void, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::Mutex;

use crate::error::Status;

/// One message logged by an FMU instance.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct LogRecord {
    /// The instance name the FMU reported (normally the one given to instantiate).
    pub instance: String,
    pub status: Status,
    pub category: String,
    pub message: String,
}

/// A caller-supplied log handler. It may be called from any thread that
/// calls into the instance (and, for FMUs that log from their own threads,
/// from those), hence `Send + Sync`.
pub type LogCallback = Box<dyn Fn(LogRecord) + Send + Sync>;

pub(crate) enum Sink {
    /// Kept until [`crate::Instance::take_log`] collects it.
    Buffer(Mutex<Vec<LogRecord>>),
    Callback(LogCallback),
}

type DeliverFn = unsafe extern "C" fn(
    env: *mut c_void,
    instance_name: *const c_char,
    status: c_int,
    category: *const c_char,
    message: *const c_char,
);

/// Per-instance logging state. `#[repr(C)]` with `deliver` first, because
/// `csrc/logger.c` reads that field through the environment pointer.
#[repr(C)]
pub(crate) struct LogContext {
    deliver: DeliverFn,
    sink: Sink,
}

extern "C" {
    /// Implemented in `csrc/logger.c`.
    pub(crate) fn fmi_import_logger(
        env: *mut c_void,
        instance_name: *const c_char,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
        ...
    );
}

impl LogContext {
    pub(crate) fn new(sink: Sink) -> Box<LogContext> {
        Box::new(LogContext {
            deliver: Self::deliver,
            sink,
        })
    }

    /// Called by the C shim with the fully formatted message.
    unsafe extern "C" fn deliver(
        env: *mut c_void,
        instance_name: *const c_char,
        status: c_int,
        category: *const c_char,
        message: *const c_char,
    ) {
        // SAFETY: env is the LogContext registered at instantiation; it is
        // freed only after fmi2FreeInstance, after which the FMU may not log.
        let ctx = &*(env as *const LogContext);
        let record = LogRecord {
            instance: lossy(instance_name),
            status: Status::from_raw(status),
            category: lossy(category),
            message: lossy(message),
        };
        // A panic must not unwind into the FMU's C code.
        let _ = catch_unwind(AssertUnwindSafe(|| ctx.push(record)));
    }

    fn push(&self, record: LogRecord) {
        match &self.sink {
            Sink::Buffer(buf) => buf.lock().unwrap_or_else(|p| p.into_inner()).push(record),
            Sink::Callback(f) => f(record),
        }
    }

    /// Drains the buffered records (always empty with a callback sink).
    pub(crate) fn take(&self) -> Vec<LogRecord> {
        match &self.sink {
            Sink::Buffer(buf) => {
                std::mem::take(&mut *buf.lock().unwrap_or_else(|p| p.into_inner()))
            }
            Sink::Callback(_) => Vec::new(),
        }
    }
}

/// # Safety
/// `p` is NULL or a NUL-terminated string.
unsafe fn lossy(p: *const c_char) -> String {
    if p.is_null() {
        String::new()
    } else {
        CStr::from_ptr(p).to_string_lossy().into_owned()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::ffi::CString;

    /// Drives the C shim directly, as an FMU would.
    #[test]
    fn shim_formats_short_and_long_messages() {
        let ctx = LogContext::new(Sink::Buffer(Mutex::new(Vec::new())));
        let env = &*ctx as *const LogContext as *mut c_void;
        let name = CString::new("inst").unwrap();
        let cat = CString::new("logAll").unwrap();
        let fmt = CString::new("x=%d y=%s %.2f").unwrap();
        let word = CString::new("abc").unwrap();
        let long = "L".repeat(5000);
        let long_c = CString::new(long.clone()).unwrap();
        let fmt_s = CString::new("<%s>").unwrap();
        unsafe {
            fmi_import_logger(
                env,
                name.as_ptr(),
                1,
                cat.as_ptr(),
                fmt.as_ptr(),
                42 as c_int,
                word.as_ptr(),
                1.5f64,
            );
            fmi_import_logger(
                env,
                name.as_ptr(),
                3,
                cat.as_ptr(),
                fmt_s.as_ptr(),
                long_c.as_ptr(),
            );
            fmi_import_logger(env, name.as_ptr(), 0, cat.as_ptr(), std::ptr::null());
        }
        let log = ctx.take();
        assert_eq!(log.len(), 3);
        assert_eq!(
            log[0],
            LogRecord {
                instance: "inst".into(),
                status: Status::Warning,
                category: "logAll".into(),
                message: "x=42 y=abc 1.50".into(),
            }
        );
        assert_eq!(log[1].status, Status::Error);
        assert_eq!(log[1].message, format!("<{long}>"));
        assert_eq!(log[2].message, "");
        assert!(ctx.take().is_empty(), "take drains the buffer");
    }
}
