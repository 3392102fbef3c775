//! Log categories (declared in modelDescription.xml) and the call into the
//! master's logger.
//!
//! Policy: with `loggingOn = fmi2True` at fmi2Instantiate every category is
//! on; with `fmi2False` only `logStatusError` is, so that a refused call is
//! still explained. fmi2SetDebugLogging then switches the named categories
//! (all of them when none is named) on or off, `logStatusError` included.
//! A message is sent when its category or `logAll` is on.

use crate::ffi_types::{fmi2CallbackLogger, fmi2ComponentEnvironment, fmi2Status};
use std::ffi::{CStr, CString};

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Category {
    Events,
    StatusWarning,
    StatusDiscard,
    StatusError,
    All,
}

impl Category {
    pub const ALL: [Category; 5] = [
        Category::Events,
        Category::StatusWarning,
        Category::StatusDiscard,
        Category::StatusError,
        Category::All,
    ];

    pub fn name(self) -> &'static CStr {
        match self {
            Category::Events => c"logEvents",
            Category::StatusWarning => c"logStatusWarning",
            Category::StatusDiscard => c"logStatusDiscard",
            Category::StatusError => c"logStatusError",
            Category::All => c"logAll",
        }
    }

    pub fn description(self) -> &'static str {
        match self {
            Category::Events => "Lift-off, apex and landing, with their time and position",
            Category::StatusWarning => "Calls that return fmi2Warning",
            Category::StatusDiscard => {
                "Calls that return fmi2Discard (the run ends at the first landing)"
            }
            Category::StatusError => "Calls that return fmi2Error, and why",
            Category::All => "Every message",
        }
    }

    fn bit(self) -> u32 {
        1 << (self as u32)
    }

    fn by_name(name: &[u8]) -> Option<Category> {
        Category::ALL
            .into_iter()
            .find(|c| c.name().to_bytes() == name)
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct LogFilter(u32);

impl LogFilter {
    const EVERYTHING: u32 = (1 << Category::ALL.len()) - 1;

    pub fn at_instantiate(logging_on: bool) -> LogFilter {
        if logging_on {
            LogFilter(Self::EVERYTHING)
        } else {
            LogFilter(Category::StatusError.bit())
        }
    }

    /// fmi2SetDebugLogging. An unknown name is refused and nothing changes.
    pub fn set(&mut self, on: bool, names: &[&[u8]]) -> Result<(), String> {
        let mut mask = 0;
        for n in names {
            match Category::by_name(n) {
                Some(c) => mask |= c.bit(),
                None => {
                    return Err(format!(
                        "unknown log category `{}`",
                        String::from_utf8_lossy(n)
                    ))
                }
            }
        }
        if names.is_empty() {
            mask = Self::EVERYTHING;
        }
        if on {
            self.0 |= mask;
        } else {
            self.0 &= !mask;
        }
        Ok(())
    }

    pub fn enabled(&self, c: Category) -> bool {
        self.0 & (c.bit() | Category::All.bit()) != 0
    }
}

/// The master's logger, bound to one instance.
#[derive(Debug)]
pub struct Logger {
    callback: Option<fmi2CallbackLogger>,
    env: fmi2ComponentEnvironment,
    instance_name: CString,
    pub filter: LogFilter,
}

impl Logger {
    pub fn new(
        callback: Option<fmi2CallbackLogger>,
        env: fmi2ComponentEnvironment,
        instance_name: CString,
        filter: LogFilter,
    ) -> Logger {
        Logger {
            callback,
            env,
            instance_name,
            filter,
        }
    }

    pub fn instance_name(&self) -> &CStr {
        &self.instance_name
    }

    pub fn log(&self, status: fmi2Status, category: Category, message: &str) {
        if !self.filter.enabled(category) {
            return;
        }
        let Some(cb) = self.callback else { return };
        // An interior NUL would cut the C string; show it instead.
        let text = CString::new(message.replace('\0', "\\0")).expect("NULs replaced");
        // SAFETY: the callback comes from the master's fmi2CallbackFunctions;
        // every pointer passed is a valid NUL-terminated string that
        // outlives the call, and "%s" consumes exactly the one argument.
        unsafe {
            cb(
                self.env,
                self.instance_name.as_ptr(),
                status,
                category.name().as_ptr(),
                c"%s".as_ptr(),
                text.as_ptr(),
            );
        }
    }

    pub fn error(&self, message: &str) {
        self.log(fmi2Status::Error, Category::StatusError, message);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn filter_follows_set_debug_logging() {
        let mut f = LogFilter::at_instantiate(false);
        assert!(f.enabled(Category::StatusError));
        assert!(!f.enabled(Category::Events));
        f.set(true, &[b"logEvents"]).unwrap();
        assert!(f.enabled(Category::Events));
        f.set(false, &[]).unwrap();
        assert!(!f.enabled(Category::StatusError) && !f.enabled(Category::Events));
        f.set(true, &[b"logAll"]).unwrap();
        assert!(f.enabled(Category::Events) && f.enabled(Category::StatusWarning));
        let before = f;
        assert!(f.set(false, &[b"logEvents", b"nope"]).is_err());
        assert_eq!(f, before);
    }
}
