//! The FMI 2.0 Co-Simulation functions, with the C ABI.
//!
//! Each checks what the tool passed (the instance against the registry of
//! live ones, NULL arrays, the FMI state), then calls [`Proxy`]. A failure
//! is logged to the tool's logger and answers fmi2Error. Calls the state
//! machine forbids and requests the bridge refused change nothing (the
//! tool may go on, as with the local FMU); a call that got no valid reply
//! (timeout, bridge gone), or whose reply says the served FMU failed or
//! the claim is gone, leaves the proxy in its error state, since the
//! served instance is then not where the tool believes: reset, or restore
//! a saved state. Panics never cross into the tool.

#![allow(non_snake_case)]
// The tool passes raw pointers; each function checks them before use.
#![allow(clippy::not_unsafe_ptr_arg_deref)]

use crate::ffi::*;
use crate::logger::Logger;
use crate::remote::{resource_dir, run_bytes, run_text, Fail, Kind, Mode, Proxy, StateHandle, Val};
use std::collections::HashSet;
use std::ffi::{c_int, CStr, CString};
use std::panic::{catch_unwind, AssertUnwindSafe};
use std::ptr;
use std::sync::{Mutex, MutexGuard};
use wheelbot_bridge_protocol::protocol::StepStatus;

/// One instance: the proxy, and the output names in `describe` order
/// (for the JSON form of replies).
struct Instance {
    proxy: Proxy,
    outputs: Vec<String>,
}

/// Live instances and states, by address: a pointer the proxy did not
/// hand out (or already freed) is refused, not dereferenced.
static INSTANCES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);
static STATES: Mutex<Option<HashSet<usize>>> = Mutex::new(None);

fn registry(
    r: &'static Mutex<Option<HashSet<usize>>>,
) -> MutexGuard<'static, Option<HashSet<usize>>> {
    r.lock().unwrap_or_else(|p| p.into_inner())
}

fn registered(r: &'static Mutex<Option<HashSet<usize>>>, p: usize) -> bool {
    registry(r).as_ref().is_some_and(|s| s.contains(&p))
}

fn register(r: &'static Mutex<Option<HashSet<usize>>>, p: usize) {
    registry(r).get_or_insert_with(HashSet::new).insert(p);
}

fn unregister(r: &'static Mutex<Option<HashSet<usize>>>, p: usize) -> bool {
    registry(r).as_mut().is_some_and(|s| s.remove(&p))
}

type Out = Result<fmi2Status, Fail>;

const ANY: &[Mode] = &[
    Mode::Instantiated,
    Mode::InitializationMode,
    Mode::StepComplete,
    Mode::StepFailed,
    Mode::Terminated,
    Mode::Error,
];
const SET: &[Mode] = &[
    Mode::Instantiated,
    Mode::InitializationMode,
    Mode::StepComplete,
];
const GET: &[Mode] = &[
    Mode::Instantiated,
    Mode::InitializationMode,
    Mode::StepComplete,
    Mode::StepFailed,
    Mode::Terminated,
    Mode::Error,
];
const STATUS: &[Mode] = &[Mode::StepComplete, Mode::StepFailed, Mode::Terminated];

/// Runs `body` on the live instance `c` if `allowed` has its mode.
fn with(
    c: fmi2Component,
    function: &str,
    allowed: &[Mode],
    body: impl FnOnce(&mut Instance) -> Out,
) -> fmi2Status {
    if c.is_null() || !registered(&INSTANCES, c as usize) {
        return ERROR;
    }
    // SAFETY: registered, so it is our live Box<Mutex<Instance>>; the lock
    // serialises a tool that calls from two threads against FMI's rules.
    let cell = unsafe { &*(c as *const Mutex<Instance>) };
    let mut inst = cell.lock().unwrap_or_else(|p| p.into_inner());
    if !allowed.contains(&inst.proxy.mode) {
        inst.proxy.logger.error(&format!(
            "{function} is not allowed in state {:?}",
            inst.proxy.mode
        ));
        return ERROR;
    }
    match catch_unwind(AssertUnwindSafe(|| body(&mut inst))) {
        Ok(Ok(status)) => status,
        Ok(Err(f)) => {
            inst.proxy.logger.error(&format!("{function}: {}", f.msg));
            if f.lost {
                inst.proxy.mode = Mode::Error;
            }
            ERROR
        }
        Err(_) => {
            inst.proxy.logger.error(&format!(
                "{function}: internal error (a panic in the proxy)"
            ));
            inst.proxy.mode = Mode::Error;
            ERROR
        }
    }
}

fn slice<'a, T>(p: *const T, n: usize, what: &str) -> Result<&'a [T], Fail> {
    if n == 0 {
        return Ok(&[]);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but {n} values were passed").into());
    }
    // SAFETY: the tool promises `n` valid elements at a non-NULL `p`.
    Ok(unsafe { std::slice::from_raw_parts(p, n) })
}

fn slice_mut<'a, T>(p: *mut T, n: usize, what: &str) -> Result<&'a mut [T], Fail> {
    if n == 0 {
        return Ok(&mut []);
    }
    if p.is_null() {
        return Err(format!("{what} is NULL but {n} values were requested").into());
    }
    // SAFETY: as in `slice`, writable.
    Ok(unsafe { std::slice::from_raw_parts_mut(p, n) })
}

fn out<'a, T>(p: *mut T, what: &str) -> Result<&'a mut T, Fail> {
    // SAFETY: a non-NULL output argument points to one writable T.
    unsafe { p.as_mut() }.ok_or_else(|| format!("{what} is NULL").into())
}

fn c_str(p: fmi2String) -> Option<String> {
    // SAFETY: a non-NULL fmi2String is NUL-terminated (FMI 2.0).
    (!p.is_null()).then(|| unsafe { CStr::from_ptr(p) }.to_string_lossy().into_owned())
}

// ---------------------------------------------------------------- inquiry

#[no_mangle]
pub extern "C" fn fmi2GetTypesPlatform() -> fmi2String {
    c"default".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2GetVersion() -> fmi2String {
    c"2.0".as_ptr()
}

#[no_mangle]
pub extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    with(c, "fmi2SetDebugLogging", ANY, |i| {
        slice(categories, nCategories, "categories")?;
        i.proxy.logger.debug = loggingOn != FMI2_FALSE;
        Ok(OK)
    })
}

// ------------------------------------------------------------ life cycle

#[no_mangle]
pub extern "C" fn fmi2Instantiate(
    instanceName: fmi2String,
    fmuType: c_int,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    // SAFETY: a non-NULL `functions` points to the tool's struct.
    let Some(cb) = (unsafe { functions.as_ref() }) else {
        return ptr::null_mut();
    };
    let name = c_str(instanceName).unwrap_or_default();
    let logger = Logger::new(
        cb.logger,
        cb.component_environment,
        &name,
        loggingOn != FMI2_FALSE,
    );
    let r = catch_unwind(AssertUnwindSafe(|| -> Result<Instance, String> {
        if name.is_empty() {
            return Err("instanceName must be a non-empty string".into());
        }
        if fmuType != FMI2_CO_SIMULATION {
            return Err(format!(
                "the proxy is a Co-Simulation FMU only (fmuType {fmuType} requested)"
            ));
        }
        let guid = c_str(fmuGUID).ok_or("fmuGUID is NULL")?;
        let uri = c_str(fmuResourceLocation)
            .ok_or("fmuResourceLocation is NULL: the proxy reads its settings from resources/")?;
        let dir = resource_dir(&uri).map_err(|f| f.msg)?;
        let log2 = Logger::new(
            cb.logger,
            cb.component_environment,
            &name,
            loggingOn != FMI2_FALSE,
        );
        let proxy = Proxy::connect(log2, &guid, &dir)?;
        Ok(Instance {
            proxy,
            outputs: Vec::new(),
        })
    }));
    match r {
        Ok(Ok(mut inst)) => {
            inst.outputs = inst.proxy.output_names();
            let p = Box::into_raw(Box::new(Mutex::new(inst)));
            register(&INSTANCES, p as usize);
            p.cast()
        }
        Ok(Err(why)) => {
            logger.error(&format!("fmi2Instantiate: {why}"));
            ptr::null_mut()
        }
        Err(_) => {
            logger.error("fmi2Instantiate: internal error (a panic in the proxy)");
            ptr::null_mut()
        }
    }
}

#[no_mangle]
pub extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if c.is_null() || !unregister(&INSTANCES, c as usize) {
        return;
    }
    // SAFETY: it was registered (and is no longer): our Box, freed once.
    let cell = unsafe { Box::from_raw(c as *mut Mutex<Instance>) };
    let inst = cell.into_inner().unwrap_or_else(|p| p.into_inner());
    let _ = catch_unwind(AssertUnwindSafe(|| inst.proxy.close()));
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
    with(c, "fmi2SetupExperiment", &[Mode::Instantiated], |i| {
        let tol = (toleranceDefined != FMI2_FALSE).then_some(tolerance);
        let stop = (stopTimeDefined != FMI2_FALSE).then_some(stopTime);
        if !startTime.is_finite()
            || tol.is_some_and(|t| !t.is_finite())
            || stop.is_some_and(|t| !t.is_finite())
        {
            return Err("startTime, tolerance and stopTime must be finite".into());
        }
        i.proxy.setup_experiment(tol, startTime, stop);
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    with(
        c,
        "fmi2EnterInitializationMode",
        &[Mode::Instantiated],
        |i| {
            i.proxy.mode = Mode::InitializationMode;
            Ok(OK)
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    with(
        c,
        "fmi2ExitInitializationMode",
        &[Mode::InitializationMode],
        |i| {
            match i.proxy.initialize(&i.outputs) {
                Ok(()) => {
                    i.proxy.mode = Mode::StepComplete;
                    Ok(OK)
                }
                // The bridge reset the served instance after a failed
                // initialisation and kept the values: correct one and retry.
                Err(f) => {
                    if !f.lost {
                        i.proxy.mode = Mode::InitializationMode;
                    }
                    Err(f)
                }
            }
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    with(
        c,
        "fmi2Terminate",
        &[Mode::StepComplete, Mode::StepFailed],
        |i| {
            i.proxy.terminate()?;
            i.proxy.mode = Mode::Terminated;
            Ok(OK)
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    with(c, "fmi2Reset", ANY, |i| {
        // Whatever the reply, the proxy's own state starts over only if the
        // bridge did.
        i.proxy.reset()?;
        i.proxy.mode = Mode::Instantiated;
        Ok(OK)
    })
}

// ---------------------------------------------------------------- values

fn get<T>(
    c: fmi2Component,
    function: &str,
    kind: Kind,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut T,
    conv: impl Fn(Val) -> Option<T>,
) -> fmi2Status {
    with(c, function, GET, |i| {
        let vrs = slice(vr, nvr, "vr")?;
        let dst = slice_mut(value, nvr, "value")?;
        let vals = i.proxy.get(kind, vrs)?;
        for (d, v) in dst.iter_mut().zip(vals) {
            *d = conv(v).ok_or_else(|| Fail::from(format!("not a {kind:?} value")))?;
        }
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    get(c, "fmi2GetReal", Kind::Real, vr, nvr, value, |v| match v {
        Val::Real(x) => Some(x),
        _ => None,
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    get(
        c,
        "fmi2GetInteger",
        Kind::Integer,
        vr,
        nvr,
        value,
        |v| match v {
            Val::Integer(x) => Some(x),
            _ => None,
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    get(
        c,
        "fmi2GetBoolean",
        Kind::Boolean,
        vr,
        nvr,
        value,
        |v| match v {
            Val::Boolean(b) => Some(if b { FMI2_TRUE } else { FMI2_FALSE }),
            _ => None,
        },
    )
}

#[no_mangle]
pub extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    with(c, "fmi2GetString", GET, |i| {
        let vrs = slice(vr, nvr, "vr")?;
        let dst = slice_mut(value, nvr, "value")?;
        let vals = i.proxy.get(Kind::String, vrs)?;
        // FMI: the strings stay valid until the next call on the instance.
        i.proxy.strings = vals
            .into_iter()
            .map(|v| match v {
                Val::String(s) => CString::new(s.replace('\0', " ")).expect("no NUL"),
                _ => CString::default(),
            })
            .collect();
        for (d, s) in dst.iter_mut().zip(&i.proxy.strings) {
            *d = s.as_ptr();
        }
        Ok(OK)
    })
}

fn set<T: Copy>(
    c: fmi2Component,
    function: &str,
    kind: Kind,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const T,
    conv: impl Fn(T) -> Result<Val, Fail>,
) -> fmi2Status {
    with(c, function, SET, |i| {
        let vrs = slice(vr, nvr, "vr")?;
        let vals = slice(value, nvr, "value")?
            .iter()
            .map(|&x| conv(x))
            .collect::<Result<Vec<_>, Fail>>()?;
        i.proxy.set(kind, vrs, vals)?;
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    set(c, "fmi2SetReal", Kind::Real, vr, nvr, value, |x| {
        Ok(Val::Real(x))
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    set(c, "fmi2SetInteger", Kind::Integer, vr, nvr, value, |x| {
        Ok(Val::Integer(x))
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    set(c, "fmi2SetBoolean", Kind::Boolean, vr, nvr, value, |x| {
        Ok(Val::Boolean(x != FMI2_FALSE))
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    set(c, "fmi2SetString", Kind::String, vr, nvr, value, |p| {
        c_str(p)
            .map(Val::String)
            .ok_or_else(|| "a String value is NULL".into())
    })
}

// ------------------------------------------------------------- FMU state

/// The handle behind an fmi2FMUstate, if it is one of ours.
fn state_mut<'a>(s: fmi2FMUstate) -> Result<&'a mut StateHandle, Fail> {
    if s.is_null() || !registered(&STATES, s as usize) {
        return Err("the FMU state was not made by this FMU, or has been freed".into());
    }
    // SAFETY: registered, so it is our live Box<StateHandle>; the
    // instance's lock is held by the caller.
    Ok(unsafe { &mut *(s as *mut StateHandle) })
}

fn new_state(h: StateHandle) -> fmi2FMUstate {
    let p = Box::into_raw(Box::new(h));
    register(&STATES, p as usize);
    p.cast()
}

#[no_mangle]
pub extern "C" fn fmi2GetFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2GetFMUstate", ANY, |i| {
        let slot = out(FMUstate, "FMUstate")?;
        let old = if slot.is_null() {
            None
        } else {
            Some(state_mut(*slot)?.clone())
        };
        let h = i.proxy.save_state()?;
        match old {
            None => *slot = new_state(h),
            Some(o) => {
                // FMI: a non-NULL state is overwritten.
                if o.owned {
                    let _ = i.proxy.drop_state(o.id);
                }
                *state_mut(*slot)? = h;
            }
        }
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2SetFMUstate", ANY, |i| {
        let h = state_mut(FMUstate)?.clone();
        i.proxy.restore_state(&h)?;
        i.proxy.mode = h.mode;
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2FreeFMUstate(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    with(c, "fmi2FreeFMUstate", ANY, |i| {
        let slot = out(FMUstate, "FMUstate")?;
        if slot.is_null() {
            return Ok(OK); // FMI: freeing NULL is a no-op.
        }
        let h = state_mut(*slot)?.clone();
        unregister(&STATES, *slot as usize);
        // SAFETY: it was registered: our Box, freed once.
        drop(unsafe { Box::from_raw(*slot as *mut StateHandle) });
        *slot = ptr::null_mut();
        if h.owned {
            i.proxy.drop_state(h.id)?;
        }
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    with(c, "fmi2SerializedFMUstateSize", ANY, |_| {
        state_mut(FMUstate)?;
        *out(size, "size")? = crate::remote::SERIALIZED_STATE_LEN;
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    with(c, "fmi2SerializeFMUstate", ANY, |i| {
        let h = state_mut(FMUstate)?;
        let bytes = h.serialize();
        if size < bytes.len() {
            return Err(format!(
                "a buffer of {size} bytes is too small for the state's {}",
                bytes.len()
            )
            .into());
        }
        let dst = slice_mut(serializedState.cast::<u8>(), bytes.len(), "serializedState")?;
        dst.copy_from_slice(&bytes);
        // The bytes refer to the bridge's state from now on.
        h.owned = false;
        let id = h.id;
        i.proxy.disown_state(id);
        Ok(OK)
    })
}

#[no_mangle]
pub extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    with(c, "fmi2DeSerializeFMUstate", ANY, |i| {
        let slot = out(FMUstate, "FMUstate")?;
        let bytes = slice(serializedState.cast::<u8>(), size, "serializedState")?;
        let h = StateHandle::deserialize(bytes)?;
        // Refused here if the proxy knows the bridge restarted since; else
        // the bridge refuses it at fmi2SetFMUstate.
        if h.run != run_bytes(i.proxy.run()) {
            return Err(format!(
                "the serialized state was saved by another run of the bridge (run {}; the \
                 bridge serving {} now is run {}): a bridge keeps its states only while it runs",
                run_text(&h.run),
                i.proxy.key(),
                i.proxy.run()
            )
            .into());
        }
        if slot.is_null() {
            *slot = new_state(h);
        } else {
            *state_mut(*slot)? = h;
        }
        Ok(OK)
    })
}

// ------------------------------------------------- not offered by a proxy

fn unsupported(c: fmi2Component, function: &str) -> fmi2Status {
    with(c, function, ANY, |_| {
        Err(format!("{function} is not offered by the proxy FMU (see its modelDescription)").into())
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
    unsupported(c, "fmi2GetDirectionalDerivative")
}

#[no_mangle]
pub extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsupported(c, "fmi2SetRealInputDerivatives")
}

#[no_mangle]
pub extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsupported(c, "fmi2GetRealOutputDerivatives")
}

#[no_mangle]
pub extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsupported(c, "fmi2CancelStep")
}

// ---------------------------------------------------------------- stepping

#[no_mangle]
pub extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    with(c, "fmi2DoStep", &[Mode::StepComplete], |i| {
        let (t, h) = (currentCommunicationPoint, communicationStepSize);
        if !(t.is_finite() && h.is_finite() && h > 0.0) {
            return Err(format!(
                "currentCommunicationPoint must be finite and communicationStepSize positive, \
                 got {t} and {h}"
            )
            .into());
        }
        // A step the bridge refused (a wrong communication point, past the
        // stop time) changed nothing, as the local FMU's refusal does; one
        // whose reply is lost or says the FMU failed ends in `with`.
        match i.proxy.do_step(t, h, &i.outputs)? {
            StepStatus::Ok => Ok(OK),
            StepStatus::Warning => Ok(WARNING),
            StepStatus::Discard => {
                i.proxy.mode = Mode::StepFailed;
                Ok(DISCARD)
            }
        }
    })
}

// Status functions as FMI 2.0 (4.2.3) has them, and as the local FMU
// answers: the last step's status, fmi2LastSuccessfulTime, fmi2Terminated;
// fmi2Discard ("not able to return the required status information") for
// every other kind, with the reason under logStatusDiscard. Nothing to ask
// the bridge: the proxy's steps are synchronous and it keeps all three.

fn cannot_provide(i: &Instance, function: &str, why: String) -> Out {
    i.proxy.logger.discard(&format!("{function}: {why}"));
    Ok(DISCARD)
}

#[no_mangle]
pub extern "C" fn fmi2GetStatus(c: fmi2Component, s: c_int, value: *mut fmi2Status) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    with(c, F, STATUS, |i| {
        let v = out(value, "value")?;
        match s {
            FMI2_DO_STEP_STATUS => {
                *v = match i.proxy.last_status() {
                    StepStatus::Ok => OK,
                    StepStatus::Warning => WARNING,
                    StepStatus::Discard => DISCARD,
                };
                Ok(OK)
            }
            FMI2_PENDING_STATUS => cannot_provide(
                i,
                F,
                "no step is pending (the proxy never returns fmi2Pending)".into(),
            ),
            _ => cannot_provide(i, F, format!("status kind {s} has no fmi2Status value")),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    with(c, F, STATUS, |i| {
        let v = out(value, "value")?;
        match s {
            FMI2_LAST_SUCCESSFUL_TIME => {
                *v = i.proxy.time();
                Ok(OK)
            }
            _ => cannot_provide(i, F, format!("status kind {s} has no fmi2Real value")),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    with(c, F, STATUS, |i| {
        out(value, "value")?;
        cannot_provide(
            i,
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
    with(c, F, STATUS, |i| {
        let v = out(value, "value")?;
        match s {
            FMI2_TERMINATED => {
                *v = if i.proxy.terminated() {
                    FMI2_TRUE
                } else {
                    FMI2_FALSE
                };
                Ok(OK)
            }
            _ => cannot_provide(i, F, format!("status kind {s} has no fmi2Boolean value")),
        }
    })
}

#[no_mangle]
pub extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: c_int,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    with(c, F, STATUS, |i| {
        out(value, "value")?;
        cannot_provide(
            i,
            F,
            format!("status kind {s}: no String status (fmi2PendingStatus only, and nothing is pending)"),
        )
    })
}
