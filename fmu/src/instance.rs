//! One FMU instance behind an `fmi2Component`, and the guard every exported
//! function goes through: pointer check, state check, panic barrier, log.

use crate::ffi_types::{fmi2Component, fmi2Status};
use crate::logging::{Category, Logger};
use crate::model::{Mode, Model};
use crate::registry::{self, Kind};
use std::panic::{catch_unwind, AssertUnwindSafe};

pub struct Instance {
    pub model: Model,
    pub logger: Logger,
    /// Status of the last fmi2DoStep (fmi2GetStatus(fmi2DoStepStatus)).
    pub last_step: fmi2Status,
    /// What the last fmi2GetString returned (valid until the next call).
    pub strings: Vec<std::ffi::CString>,
}

/// Sets of states in which a call is allowed (FMI 2.0.4, section 4.2.4).
pub mod allowed {
    use crate::model::Mode::*;

    pub const fn mask(modes: &[crate::model::Mode]) -> u32 {
        let mut m = 0;
        let mut i = 0;
        while i < modes.len() {
            m |= modes[i].bit();
            i += 1;
        }
        m
    }

    pub const ANY: u32 = mask(&[
        Instantiated,
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    pub const INSTANTIATED: u32 = mask(&[Instantiated]);
    pub const INIT: u32 = mask(&[InitializationMode]);
    pub const STEP_COMPLETE: u32 = mask(&[StepComplete]);
    /// fmi2GetXXX: initialisation mode and later.
    pub const GET: u32 = mask(&[
        InitializationMode,
        StepComplete,
        StepFailed,
        Terminated,
        Error,
    ]);
    /// fmi2SetXXX; the model then checks causality (parameters only before
    /// initialisation ends, inputs also while stepping).
    pub const SET: u32 = mask(&[Instantiated, InitializationMode, StepComplete]);
    pub const TERMINATE: u32 = mask(&[StepComplete, StepFailed]);
    pub const STATUS: u32 = mask(&[StepComplete, StepFailed, Terminated]);
}

pub type CallResult = Result<fmi2Status, String>;

/// Runs `f` on the instance behind `c`, if `c` is a live instance in one of
/// the `allowed` states. Errors are logged (under logStatusError, with the
/// function's name) and answered with fmi2Error; a panic is caught, puts the
/// instance in the Error state, and is answered the same way.
pub fn with_instance(
    c: fmi2Component,
    function: &str,
    allowed: u32,
    f: impl FnOnce(&mut Instance) -> CallResult,
) -> fmi2Status {
    if c.is_null() || !registry::contains(Kind::Instance, c as usize) {
        // No logger to tell: the pointer is not an instance of ours.
        return fmi2Status::Error;
    }
    // SAFETY: `c` is live in the registry, so it is a Box<Instance> we
    // leaked in fmi2Instantiate and have not freed; FMI forbids calling one
    // instance from two threads at once, so this is the only reference.
    let inst = unsafe { &mut *(c as *mut Instance) };
    let mode = inst.model.mode;
    if allowed & mode.bit() == 0 {
        inst.logger
            .error(&format!("{function}: not allowed in state {}", mode.name()));
        return fmi2Status::Error;
    }
    match catch_unwind(AssertUnwindSafe(|| f(inst))) {
        Ok(Ok(status)) => status,
        Ok(Err(msg)) => {
            inst.logger.error(&format!("{function}: {msg}"));
            fmi2Status::Error
        }
        Err(_) => {
            inst.model.mode = Mode::Error;
            inst.logger.log(
                fmi2Status::Error,
                Category::StatusError,
                &format!(
                    "{function}: internal error (panic); the instance is now in the Error state"
                ),
            );
            fmi2Status::Error
        }
    }
}

/// A live FMU state pointer as the model it holds.
///
/// # Safety
/// The caller must not hold another reference to the same state.
pub unsafe fn state_mut<'a>(s: *mut std::ffi::c_void) -> Result<&'a mut Model, String> {
    if s.is_null() {
        return Err("the FMU state is NULL".into());
    }
    if !registry::contains(Kind::State, s as usize) {
        return Err("the FMU state was not made by this FMU, or has been freed".into());
    }
    // SAFETY: registered states are Box<Model>s we leaked and not yet freed.
    Ok(unsafe { &mut *(s as *mut Model) })
}
