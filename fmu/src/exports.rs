//! The 34 functions of an FMI 2.0 Co-Simulation FMU, with the C ABI.
//!
//! Each is a thin shell: check the pointers the master passed, turn C
//! arrays into slices, and hand over to [`Model`] through
//! [`with_instance`], which checks the instance and its state and logs
//! every refusal. Functions this FMU does not support exist (tools look all
//! of them up) and answer fmi2Error.

#![allow(non_snake_case)]
// The master passes raw pointers; each function checks them before use.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use crate::ffi_types::*;
use crate::instance::{
    allowed, install_panic_hook, panic_message, state_mut, with_instance, CallResult, Instance,
};
use crate::logging::{Category, LogFilter, Logger};
use crate::model::{Model, StepStatus};
use crate::model_description::{guid, MODEL_IDENTIFIER};
use crate::registry;
use crate::state;
use std::ffi::{c_int, CStr};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use wheelbot::sim::EventKind;

const OK: CallResult = Ok(fmi2Status::OK);

/// `n` elements at `p`; NULL is allowed only for `n == 0`.
fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], String> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but {n} values were requested"));
    }
    // SAFETY: the master promises `n` valid elements at a non-NULL `p`
    // (fmi2FunctionTypes.h); that is all C lets us know.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], String> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but {n} values were requested"));
    }
    // SAFETY: as in `slice`, for a writable array.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn out<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, String> {
    // SAFETY: a non-NULL output argument points to one writable T.
    unsafe { p.as_mut() }.ok_or_else(|| format!("{what} is NULL"))
}

fn c_str<'a>(p: fmi2String) -> Option<&'a CStr> {
    // SAFETY: a non-NULL fmi2String is NUL-terminated (FMI 2.0).
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) })
}

// ---------------------------------------------------------------- inquiry

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    TYPES_PLATFORM.as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> fmi2String {
    VERSION.as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetDebugLogging", allowed::ANY, |inst| {
        let ptrs = slice(categories, nCategories, "categories")?;
        let mut names = Vec::with_capacity(ptrs.len());
        for &p in ptrs {
            names.push(c_str(p).ok_or("a category name is NULL")?.to_bytes());
        }
        inst.logger.filter.set(loggingOn != FMI2_FALSE, &names)?;
        OK
    })
}

// ---------------------------------------------------------------- life cycle

#[no_mangle]
pub extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    install_panic_hook();
    // No unwinding into the master: a panic here is an instance not made.
    catch_unwind(|| {
        instantiate(
            instanceName,
            fmuType,
            fmuGUID,
            fmuResourceLocation,
            functions,
            visible,
            loggingOn,
        )
    })
    .unwrap_or_else(|_| {
        let _ = panic_message();
        ptr::null_mut()
    })
}

fn instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    _fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: a non-NULL `functions` points to the master's struct.
    let Some(cb) = (unsafe { functions.as_ref() }) else {
        return ptr::null_mut();
    };
    let name = c_str(instanceName).map(CStr::to_owned).unwrap_or_default();
    let logger = Logger::new(
        cb.logger,
        cb.component_environment,
        name.clone(),
        LogFilter::at_instantiate(loggingOn != FMI2_FALSE),
    );
    let refuse = |why: String| {
        logger.error(&format!("fmi2Instantiate: {why}"));
        ptr::null_mut()
    };
    if name.is_empty() {
        return refuse("instanceName must be a non-empty string".into());
    }
    if fmuType != FMI2_CO_SIMULATION {
        return refuse(format!(
            "{MODEL_IDENTIFIER} is a Co-Simulation FMU only (fmuType {fmuType} requested)"
        ));
    }
    match c_str(fmuGUID) {
        Some(g) if g.to_bytes() == guid().as_bytes() => {}
        g => {
            return refuse(format!(
                "GUID mismatch: this FMU is {}, the master expects {}",
                guid(),
                g.map_or("NULL".into(), |g| g.to_string_lossy().into_owned())
            ))
        }
    }
    let inst = Box::new(Instance {
        model: Model::new(),
        logger,
        strings: Vec::new(),
    });
    let p = Box::into_raw(inst);
    registry::insert_instance(p as usize);
    p.cast()
}

/// Frees the instance and every FMU state it still owns (a master that
/// forgot fmi2FreeFMUstate leaks nothing, and no orphan outlives it).
#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() {
        return;
    }
    let Some(states) = registry::remove_instance(c as usize) else {
        return;
    };
    let _ = catch_unwind(AssertUnwindSafe(|| {
        for s in states {
            // SAFETY: it was a live state (just removed), so our Box<Model>.
            drop(unsafe { Box::from_raw(s as *mut Model) });
        }
        // SAFETY: it was live (just removed), so it is our Box<Instance>.
        drop(unsafe { Box::from_raw(c as *mut Instance) });
    }));
}

#[no_mangle]
pub extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    toleranceDefined: fmi2Boolean,
    tolerance: fmi2Real,
    startTime: fmi2Real,
    stopTimeDefined: fmi2Boolean,
    stopTime: fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetupExperiment", allowed::INSTANTIATED, |inst| {
        let tol = (toleranceDefined != FMI2_FALSE).then_some(tolerance);
        let stop = (stopTimeDefined != FMI2_FALSE).then_some(stopTime);
        let warning = inst.model.setup_experiment(tol, startTime, stop)?;
        inst.logger.log(
            fmi2Status::OK,
            Category::All,
            &format!("fmi2SetupExperiment: {}", inst.model.tolerance_note(tol)),
        );
        match warning {
            None => OK,
            Some(w) => {
                inst.logger.log(
                    fmi2Status::Warning,
                    Category::StatusWarning,
                    &format!("fmi2SetupExperiment: {w}"),
                );
                Ok(fmi2Status::Warning)
            }
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(
        c,
        "fmi2EnterInitializationMode",
        allowed::INSTANTIATED,
        |inst| {
            inst.model.enter_initialization_mode();
            OK
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2ExitInitializationMode", allowed::INIT, |inst| {
        inst.model.exit_initialization_mode()?;
        let (rtol, set) = inst.model.rtol();
        inst.logger.log(
            fmi2Status::OK,
            Category::All,
            &format!(
                "fmi2ExitInitializationMode: integrating with rtol = {rtol:e}{}",
                if set {
                    " (set through fmi2SetReal)"
                } else {
                    ""
                }
            ),
        );
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Terminate", allowed::TERMINATE, |inst| {
        inst.model.terminate();
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2Reset", allowed::ANY, |inst| {
        inst.model = Model::new();
        OK
    })
}

// ---------------------------------------------------------------- values

#[no_mangle]
pub extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetReal", allowed::GET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let out = slice_mut(value, nvr, "value")?;
        inst.model.get_reals(vrs, out)?;
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2GetInteger", allowed::GET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let out = slice_mut(value, nvr, "value")?;
        inst.model.get_integers(vrs, out)?;
        OK
    })
}

/// This FMU has no Boolean or String variables: any reference is unknown.
fn none_of_type(vrs: &[fmi2ValueReference], ty: &str) -> CallResult {
    match vrs.first() {
        None => OK,
        Some(vr) => Err(format!(
            "unknown value reference {vr} (this FMU has no {ty} variables)"
        )),
    }
}

#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *mut fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2GetBoolean", allowed::GET, |_| {
        none_of_type(slice(vr, nvr, "vr")?, "Boolean")
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2GetString", allowed::GET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let out = slice_mut(value, nvr, "value")?;
        let strings = inst.model.get_strings(vrs)?;
        // FMI 2.0: the strings stay valid until the next call on this
        // instance; the instance keeps them.
        inst.strings = strings
            .into_iter()
            .map(|s| std::ffi::CString::new(s.replace('\0', "")).expect("NULs removed"))
            .collect();
        for (slot, s) in out.iter_mut().zip(&inst.strings) {
            *slot = s.as_ptr();
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetReal", allowed::SET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let vals = slice(value, nvr, "value")?;
        inst.model.set_reals(vrs, vals)?;
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    with_instance(c, "fmi2SetInteger", allowed::SET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let vals = slice(value, nvr, "value")?;
        inst.model.set_integers(vrs, vals)?;
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    _value: *const fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2SetBoolean", allowed::SET, |_| {
        none_of_type(slice(vr, nvr, "vr")?, "Boolean")
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    with_instance(c, "fmi2SetString", allowed::SET, |inst| {
        let vrs = slice(vr, nvr, "vr")?;
        let ptrs = slice(value, nvr, "value")?;
        let mut vals = Vec::with_capacity(ptrs.len());
        for &p in ptrs {
            let s = c_str(p).ok_or("a String value is NULL")?;
            vals.push(
                s.to_str()
                    .map_err(|_| "a String value is not UTF-8")?
                    .to_string(),
            );
        }
        inst.model.set_strings(vrs, &vals)?;
        OK
    })
}

// ---------------------------------------------------------------- FMU state

fn new_state(m: Model, owner: &Instance) -> fmi2FMUstate {
    let p = Box::into_raw(Box::new(m));
    registry::insert_state(p as usize, owner as *const Instance as usize);
    p.cast()
}

#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2GetFMUstate", allowed::ANY, |inst| {
        inst.model.check_state_allowed()?;
        let slot = out(FMUstate, "FMUstate")?;
        if slot.is_null() {
            *slot = new_state(inst.model.clone(), inst);
        } else {
            // FMI 2.0: a non-NULL *FMUstate is a state to overwrite.
            // SAFETY: checked against the registry inside; no other
            // reference to that state exists during this call.
            *unsafe { state_mut(*slot, inst) }? = inst.model.clone();
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2SetFMUstate", allowed::ANY, |inst| {
        inst.model.check_state_allowed()?;
        // SAFETY: see fmi2GetFMUstate.
        inst.model = unsafe { state_mut(FMUstate, inst) }?.clone();
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with_instance(c, "fmi2FreeFMUstate", allowed::ANY, |inst| {
        let slot = out(FMUstate, "FMUstate")?;
        if slot.is_null() {
            return OK; // FMI 2.0: freeing a NULL state is a no-op.
        }
        registry::remove_state(*slot as usize, inst as *const Instance as usize)
            .map_err(|r| r.message().to_string())?;
        // SAFETY: it was live (just removed), so it is our Box<Model>.
        drop(unsafe { Box::from_raw(*slot as *mut Model) });
        *slot = ptr::null_mut();
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializedFMUstateSize", allowed::ANY, |inst| {
        let size = out(size, "size")?;
        // SAFETY: see fmi2GetFMUstate.
        *size = state::encode(unsafe { state_mut(FMUstate, inst) }?)?.len();
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with_instance(c, "fmi2SerializeFMUstate", allowed::ANY, |inst| {
        // SAFETY: see fmi2GetFMUstate.
        let bytes = state::encode(unsafe { state_mut(FMUstate, inst) }?)?;
        if size < bytes.len() {
            return Err(format!(
                "buffer of {size} bytes is too small for the state's {} (ask fmi2SerializedFMUstateSize)",
                bytes.len()
            ));
        }
        let dst = slice_mut(serializedState.cast::<u8>(), bytes.len(), "serializedState")?;
        dst.copy_from_slice(&bytes);
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with_instance(c, "fmi2DeSerializeFMUstate", allowed::ANY, |inst| {
        let slot = out(FMUstate, "FMUstate")?;
        let bytes = slice(serializedState.cast::<u8>(), size, "serializedState")?;
        let m = state::decode(bytes)?;
        if slot.is_null() {
            *slot = new_state(m, inst);
        } else {
            // SAFETY: see fmi2GetFMUstate.
            *unsafe { state_mut(*slot, inst) }? = m;
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetDirectionalDerivative", allowed::ANY, |_| {
        Err("not supported (providesDirectionalDerivative = false)".into())
    })
}

// ---------------------------------------------------------------- co-simulation

#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2SetRealInputDerivatives", allowed::ANY, |_| {
        Err("not supported (canInterpolateInputs = false: inputs are held over a step)".into())
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    with_instance(c, "fmi2GetRealOutputDerivatives", allowed::ANY, |_| {
        Err("not supported (maxOutputDerivativeOrder = 0)".into())
    })
}

fn log_events(inst: &Instance, events: &[wheelbot::sim::Event]) {
    for e in events {
        let o = &e.outputs;
        let detail = match e.kind {
            EventKind::Landing => {
                format!(", y_dot = {:.6} m/s, v_slip = {:.6} m/s", o.y_dot, o.v_slip)
            }
            EventKind::Bounce => format!(", leaving at y_dot = {:.6} m/s", o.y_dot),
            EventKind::SlipStart | EventKind::Stick | EventKind::SlipReversal => {
                format!(
                    ", lambda_1 = {:.6} N, lambda_2 = {:.6} N",
                    o.lambda_1, o.lambda_2
                )
            }
            _ => String::new(),
        };
        inst.logger.log(
            fmi2Status::OK,
            Category::Events,
            &format!(
                "{} at t = {:.12} s: x = {:.6} m, y = {:.6} m, y_com = {:.6} m{detail}",
                e.kind.name(),
                o.time,
                o.x,
                o.y,
                o.y_com
            ),
        );
    }
}

#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with_instance(c, "fmi2DoStep", allowed::STEP_COMPLETE, |inst| {
        let r = inst
            .model
            .do_step(currentCommunicationPoint, communicationStepSize)?;
        log_events(inst, &r.events);
        let why = if r.ended {
            format!(
                "the run ends at the first landing, t = {:.12} s (fmi2LastSuccessfulTime)",
                r.time
            )
        } else if let Some(why) = &r.stopped_by {
            format!("{why} (fmi2LastSuccessfulTime = {:.12} s)", r.time)
        } else if r.incomplete {
            format!(
                "max_steps = {} integrator steps ran out at t = {:.12} s, before the end of the \
                 step (fmi2LastSuccessfulTime; not terminated: restore an earlier FMU state \
                 and take shorter steps, or raise max_steps)",
                inst.model.config().max_steps,
                r.time
            )
        } else {
            return OK;
        };
        inst.logger.log(
            fmi2Status::Discard,
            Category::StatusDiscard,
            &format!("fmi2DoStep: {why}"),
        );
        Ok(fmi2Status::Discard)
    })
}

#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    with_instance(c, "fmi2CancelStep", allowed::ANY, |_| {
        Err("no step is in progress (this FMU never returns fmi2Pending)".into())
    })
}

/// A status this FMU cannot provide: fmi2Discard, as FMI 2.0 says
/// (section 4.2.3), with the reason in the log; nothing changes.
fn cannot_provide(inst: &Instance, function: &str, why: String) -> CallResult {
    inst.logger.log(
        fmi2Status::Discard,
        Category::StatusDiscard,
        &format!("{function}: {why}"),
    );
    Ok(fmi2Status::Discard)
}

#[no_mangle]
pub extern "C" fn fmi2GetStatus(c: fmi2Component, s: c_int, value: *mut fmi2Status) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    with_instance(c, F, allowed::STATUS, |inst| {
        let v = out(value, "value")?;
        match s {
            FMI2_DO_STEP_STATUS => {
                *v = match inst.model.last_step {
                    StepStatus::Ok => fmi2Status::OK,
                    StepStatus::Discard => fmi2Status::Discard,
                }
            }
            FMI2_PENDING_STATUS => {
                return cannot_provide(
                    inst,
                    F,
                    "no step is pending (this FMU never returns fmi2Pending)".into(),
                )
            }
            _ => {
                return cannot_provide(inst, F, format!("status kind {s} has no fmi2Status value"))
            }
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with_instance(c, F, allowed::STATUS, |inst| {
        let v = out(value, "value")?;
        match s {
            FMI2_LAST_SUCCESSFUL_TIME => *v = inst.model.time(),
            _ => return cannot_provide(inst, F, format!("status kind {s} has no fmi2Real value")),
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    with_instance(c, F, allowed::STATUS, |inst| {
        out(value, "value")?;
        cannot_provide(
            inst,
            F,
            format!("status kind {s}: FMI 2.0 defines no Integer status"),
        )
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    with_instance(c, F, allowed::STATUS, |inst| {
        let v = out(value, "value")?;
        match s {
            FMI2_TERMINATED => {
                *v = if inst.model.ended() {
                    FMI2_TRUE
                } else {
                    FMI2_FALSE
                }
            }
            _ => {
                return cannot_provide(inst, F, format!("status kind {s} has no fmi2Boolean value"))
            }
        }
        OK
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    with_instance(c, F, allowed::STATUS, |inst| {
        out(value, "value")?;
        cannot_provide(
            inst,
            F,
            format!("status kind {s}: no String status (fmi2PendingStatus only, and nothing is pending)"),
        )
    })
}
