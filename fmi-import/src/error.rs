//! The crate's one error type, and the FMI status codes it reports.

use std::fmt;
use std::path::PathBuf;

use crate::description::ValueType;
use crate::ffi::Fmi2Status;

/// `fmi2Status`, as returned by every FMI call.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Status {
    Ok,
    Warning,
    Discard,
    Error,
    Fatal,
    Pending,
}

impl Status {
    /// Maps the C value; anything outside the enum is treated as `Fatal`,
    /// because an FMU returning garbage cannot be trusted any further.
    pub(crate) fn from_raw(raw: Fmi2Status) -> Status {
        match raw {
            0 => Status::Ok,
            1 => Status::Warning,
            2 => Status::Discard,
            3 => Status::Error,
            5 => Status::Pending,
            _ => Status::Fatal,
        }
    }

    pub(crate) fn to_raw(self) -> Fmi2Status {
        match self {
            Status::Ok => 0,
            Status::Warning => 1,
            Status::Discard => 2,
            Status::Error => 3,
            Status::Fatal => 4,
            Status::Pending => 5,
        }
    }
}

impl fmt::Display for Status {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let name = match self {
            Status::Ok => "fmi2OK",
            Status::Warning => "fmi2Warning",
            Status::Discard => "fmi2Discard",
            Status::Error => "fmi2Error",
            Status::Fatal => "fmi2Fatal",
            Status::Pending => "fmi2Pending",
        };
        f.write_str(name)
    }
}

/// Everything that can go wrong while opening or running an FMU.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    #[error("{action} {path}: {source}")]
    Io {
        action: &'static str,
        path: PathBuf,
        #[source]
        source: std::io::Error,
    },

    #[error("cannot unpack FMU archive {path}: {source}")]
    Archive {
        path: PathBuf,
        #[source]
        source: zip::result::ZipError,
    },

    #[error("invalid modelDescription.xml: {0}")]
    ModelDescription(String),

    #[error("unsupported FMU: {0}")]
    Unsupported(String),

    #[error("cannot load shared library {path}: {message}")]
    LibraryLoad { path: PathBuf, message: String },

    #[error("shared library {path} does not export the FMI function {function}")]
    MissingFunction {
        path: PathBuf,
        function: &'static str,
    },

    /// An FMI call returned a status the caller has to treat as failure.
    #[error("{function} returned {status}")]
    Fmi {
        function: &'static str,
        status: Status,
    },

    /// `fmi2Instantiate` returned NULL; `log` holds what the FMU said about it.
    #[error("fmi2Instantiate failed for instance {instance:?}{}", fmt_log(.log))]
    Instantiate { instance: String, log: Vec<String> },

    #[error("no variable named {0:?} in the model description")]
    UnknownVariable(String),

    #[error("variable {name:?} is of type {actual}, not {expected}")]
    WrongType {
        name: String,
        expected: ValueType,
        actual: ValueType,
    },

    #[error("{function}: {refs} value references but {values} values")]
    LengthMismatch {
        function: &'static str,
        refs: usize,
        values: usize,
    },

    #[error("string passed to {function} contains a NUL byte")]
    NulInString { function: &'static str },

    #[error("the FMU state belongs to a different instance")]
    ForeignState,

    /// A value reference that the model description does not declare for
    /// a variable of the type the call needs; refused before the FMU sees it.
    #[error("{function}: value reference {vr} is not a {expected} variable of this FMU")]
    UnknownValueReference {
        function: &'static str,
        vr: u32,
        expected: ValueType,
    },

    /// A call the FMI 2.0 state machine does not allow in the instance's
    /// current state (e.g. fmi2DoStep before initialisation, anything after
    /// fmi2Fatal); refused before the FMU sees it.
    #[error("{function} is not allowed {state}")]
    IllegalCall {
        function: &'static str,
        state: &'static str,
    },

    #[error("cannot query the Python interpreter {python}: {message}")]
    Python { python: PathBuf, message: String },
}

fn fmt_log(log: &[String]) -> String {
    if log.is_empty() {
        String::new()
    } else {
        format!("; FMU log:\n  {}", log.join("\n  "))
    }
}

pub type Result<T, E = Error> = std::result::Result<T, E>;

/// Turns an FMI status into `Ok(status)` for OK/Warning and an error otherwise.
pub(crate) fn check(function: &'static str, raw: Fmi2Status) -> Result<Status> {
    match Status::from_raw(raw) {
        s @ (Status::Ok | Status::Warning) => Ok(s),
        status => Err(Error::Fmi { function, status }),
    }
}
