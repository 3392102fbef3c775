//! One seeded sequence of random FMI calls, each checked by the oracle.

use crate::fnv;
use crate::oracle::{self, Abstract, Filter, Func, Mode, Rules};
use crate::target::{c_strings, settable_in, Target};
use fmi_import::ffi::{Fmi2FmuState, FMI2_FALSE, FMI2_TRUE};
use fmi_import::raw::RawLogger;
use fmi_import::{ScalarVariable, Status, ValueType};
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::ffi::{c_void, CString};
use std::ptr;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::Mutex;
use std::time::Instant;

/// What the watchdog sees of the call in progress.
#[derive(Default)]
pub struct Progress {
    /// FMI calls made so far.
    pub calls: AtomicU64,
    /// Nanoseconds since `epoch` when the current call started; 0 between calls.
    pub started_ns: AtomicU64,
    /// The function of the current call.
    pub current: Mutex<&'static str>,
}

impl Progress {
    fn begin(&self, epoch: Instant, f: &'static str) {
        *self.current.lock().unwrap_or_else(|p| p.into_inner()) = f;
        let ns = epoch.elapsed().as_nanos() as u64;
        self.started_ns.store(ns.max(1), Ordering::Release);
    }

    fn end(&self) {
        self.started_ns.store(0, Ordering::Release);
        self.calls.fetch_add(1, Ordering::Relaxed);
    }
}

/// The figures of one run.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct Totals {
    pub seed: u64,
    pub calls: u64,
    /// Answers by fmi2Status (OK, Warning, Discard, Error, Fatal, Pending).
    pub by_status: [u64; 6],
    pub unexpected: u64,
    pub instances: u64,
    pub states: u64,
    pub steps_ok: u64,
    pub steps_discard: u64,
    /// fmi2DoStep answered fmi2Error for a valid request, saying why
    /// (non-finite state, step-size underflow): the model's own limit.
    pub model_failures: u64,
    /// Crafted states (payload changed, checksum recomputed) refused /
    /// accepted; an accepted one must not make a later call misbehave.
    pub crafted_refused: u64,
    pub crafted_accepted: u64,
    /// Calls that make, restore or free an FMU state on an instance whose
    /// state the oracle does not know (after an accepted crafted state).
    pub state_calls_unknown: u64,
    /// The first unexpected answers, described.
    pub findings: Vec<String>,
}

struct Inst {
    ptr: usize,
    name: String,
    /// Its callbacks live on the heap, so moving this keeps them in place.
    log: RawLogger,
    abs: Abstract,
    filter: Filter,
}

struct StateRec {
    ptr: usize,
    owner: usize,
    live: bool,
    /// The instance as it was when the state was taken; `None` for a
    /// crafted state whose contents the oracle cannot know.
    snap: Option<Abstract>,
}

struct Blob {
    bytes: Vec<u8>,
    snap: Abstract,
}

/// Whom a call goes to.
enum Who {
    Live(usize),
    /// Freed, NULL or never ours: fmi2Error, and nothing to log to.
    NotAnInstance(usize),
}

pub struct Fuzzer<'t> {
    t: &'t Target,
    rules: Rules,
    categories: Vec<String>,
    rng: ChaCha8Rng,
    insts: Vec<Inst>,
    dead: Vec<usize>,
    states: Vec<StateRec>,
    blobs: Vec<Blob>,
    /// Loggers of freed instances: an FMU must not log after
    /// fmi2FreeInstance, but the memory stays valid in case it does.
    retired_logs: Vec<RawLogger>,
    /// A buffer of ours whose address is passed as a foreign pointer.
    garbage: Box<[u64; 16]>,
    made: u64,
    /// The instance the next call goes to, chosen with the call.
    next_who: Option<Who>,
    pub totals: Totals,
    trace: bool,
    epoch: Instant,
    progress: &'t Progress,
}

/// Values the fuzzer never gives: settings that would reach hardware.
fn forbidden(v: &ScalarVariable, x: f64) -> bool {
    v.name == "hil" && x != 0.0
}

/// The watchdog allows each call a few seconds; `max_steps` above this
/// would let a legitimate huge step take longer.
const MAX_STEPS_FUZZED: f64 = 1e6;

impl<'t> Fuzzer<'t> {
    pub fn new(t: &'t Target, seed: u64, trace: bool, progress: &'t Progress) -> Fuzzer<'t> {
        Fuzzer {
            t,
            rules: Rules::new(&t.md.variables),
            categories: t.md.log_categories.iter().map(|c| c.name.clone()).collect(),
            rng: ChaCha8Rng::seed_from_u64(seed),
            insts: Vec::new(),
            dead: Vec::new(),
            states: Vec::new(),
            blobs: Vec::new(),
            retired_logs: Vec::new(),
            garbage: Box::new([0x5a5a_5a5a_5a5a_5a5a; 16]),
            made: 0,
            next_who: None,
            totals: Totals {
                seed,
                ..Totals::default()
            },
            trace,
            epoch: Instant::now(),
            progress,
        }
    }

    /// Makes `n` FMI calls (a few more: an action's follow-up queries),
    /// then frees every instance.
    pub fn run(&mut self, n: u64) -> Totals {
        while self.totals.calls < n {
            self.action();
        }
        self.audit_states();
        while let Some(i) = self.insts.pop() {
            self.raw("fmi2FreeInstance", |f| {
                // SAFETY: a live instance of this FMU.
                unsafe { (f.free_instance)(i.ptr as *mut c_void) };
                oracle::OK
            });
            self.retired_logs.push(i.log);
        }
        self.totals.clone()
    }

    fn unexpected(&mut self, what: String) {
        self.totals.unexpected += 1;
        if self.totals.findings.len() < 20 {
            self.totals.findings.push(format!(
                "seed {} call {}: {what}",
                self.totals.seed, self.totals.calls
            ));
        }
        if self.trace {
            eprintln!("UNEXPECTED: {what}");
        }
    }

    /// Makes one FMI call under the watchdog and counts its status.
    fn raw(
        &mut self,
        name: &'static str,
        call: impl FnOnce(&fmi_import::raw::Functions) -> i32,
    ) -> i32 {
        self.progress.begin(self.epoch, name);
        let s = call(self.t.f());
        self.progress.end();
        self.totals.calls += 1;
        match usize::try_from(s).ok().filter(|&i| i < 6) {
            Some(i) => self.totals.by_status[i] += 1,
            None => self.unexpected(format!("{name} returned {s}, not an fmi2Status")),
        }
        s
    }

    // ---------------------------------------------------------- choices

    fn chance(&mut self, p: f64) -> bool {
        self.rng.gen::<f64>() < p
    }

    fn pick<T: Copy>(&mut self, xs: &[T]) -> T {
        xs[self.rng.gen_range(0..xs.len())]
    }

    fn who(&mut self) -> Who {
        if let Some(w) = self.next_who.take() {
            return w;
        }
        let r = self.rng.gen::<f64>();
        if !self.insts.is_empty() && r < 0.9 {
            return Who::Live(self.rng.gen_range(0..self.insts.len()));
        }
        let p = if r < 0.94 && !self.dead.is_empty() {
            let i = self.rng.gen_range(0..self.dead.len());
            self.dead[i]
        } else if r < 0.97 {
            0
        } else {
            self.garbage.as_ptr() as usize
        };
        // A freed address may have been reused for a new instance.
        match self.insts.iter().position(|i| i.ptr == p) {
            Some(i) => Who::Live(i),
            None => Who::NotAnInstance(p),
        }
    }

    /// A Real for variable `v` (or for an unknown reference).
    fn real_for(&mut self, v: Option<&ScalarVariable>) -> f64 {
        let (lo, hi, start) = match v {
            Some(v) => (
                v.min,
                v.max,
                match v.start {
                    Some(fmi_import::StartValue::Real(x)) => x,
                    _ => 0.0,
                },
            ),
            None => (None, None, 0.0),
        };
        let sign = if self.chance(0.5) { 1.0 } else { -1.0 };
        match self.rng.gen_range(0..100) {
            0..=59 => {
                let x = if start != 0.0 {
                    start * self.rng.gen_range(0.5..2.0)
                } else {
                    self.rng.gen_range(-10.0..10.0)
                };
                match (lo, hi) {
                    (Some(lo), Some(hi)) => x.clamp(lo, hi),
                    _ => x,
                }
            }
            60..=64 => lo.unwrap_or(start),
            65..=69 => hi.unwrap_or(start),
            70..=74 => lo.map_or(-1.0, |lo| lo - lo.abs() * 0.5 - 1e-6),
            75..=79 => hi.map_or(1e9, |hi| hi * 10.0 + 1.0),
            80..=84 => f64::NAN,
            85..=89 => sign * f64::INFINITY,
            90..=94 => sign * 1e300,
            _ => sign * 1e-300,
        }
    }

    fn int_for(&mut self, v: Option<&ScalarVariable>) -> i32 {
        let (lo, hi) = v.map_or((None, None), |v| (v.min, v.max));
        let x = match self.rng.gen_range(0..10) {
            0..=6 => match (lo, hi) {
                (Some(lo), Some(hi)) => self.rng.gen_range(lo..=hi.min(lo + 1e6).max(lo)),
                _ => self.rng.gen_range(-3.0..10.0),
            },
            7 => lo.map_or(-1.0, |l| l - 1.0),
            8 => hi.map_or(1e6, |h| h + 1.0),
            _ => self.pick(&[i32::MIN as f64, i32::MAX as f64, -1.0, 0.0]),
        };
        let x = x.clamp(i32::MIN as f64, i32::MAX as f64) as i32;
        match v {
            // Never switch hardware in the loop on; never give a step
            // budget the watchdog cannot wait for.
            Some(v) if forbidden(v, f64::from(x)) => 0,
            Some(v) if v.name == "max_steps" && f64::from(x) > MAX_STEPS_FUZZED => {
                self.rng.gen_range(1..=1000)
            }
            _ => x,
        }
    }

    fn vrs_of(&mut self, ty: ValueType) -> Vec<u32> {
        let known: Vec<u32> = self.t.vars(ty).map(|v| v.value_reference).collect();
        let n = self.pick(&[0usize, 1, 1, 1, 2, 3, 4]);
        (0..n)
            .map(|_| {
                if known.is_empty() || self.chance(0.08) {
                    self.pick(&[9999u32, u32::MAX, 300, 42])
                } else {
                    self.pick(&known)
                }
            })
            .collect()
    }

    // ---------------------------------------------------------- the loop

    fn action(&mut self) {
        let live = self.insts.len();
        if live == 0 || (live < 6 && self.chance(0.03)) {
            return self.instantiate();
        }
        // Most calls go where the life cycle leads (so that stepping,
        // states and statuses are reached often), the rest anywhere.
        let who = self.who();
        let mode = match who {
            Who::Live(i) if self.insts[i].abs.known => Some(self.insts[i].abs.mode),
            _ => None,
        };
        self.next_who = Some(who);
        if let (Some(m), true) = (mode, self.chance(0.7)) {
            let r = self.rng.gen_range(0..100);
            return match (m, r) {
                (Mode::Instantiated, 0..=29) => self.set_real(),
                (Mode::Instantiated, 30..=44) => self.set_integer(),
                (Mode::Instantiated, 45..=59) => self.setup_experiment(),
                (Mode::Instantiated, _) => self.lifecycle(Func::EnterInit),
                (Mode::Init, 0..=29) => self.set_real(),
                (Mode::Init, 30..=39) => self.get_values(ValueType::Real),
                (Mode::Init, _) => self.lifecycle(Func::ExitInit),
                (Mode::StepComplete, 0..=54) => self.do_step(),
                (Mode::StepComplete, 55..=69) => self.set_real(),
                (Mode::StepComplete, 70..=79) => self.get_values(ValueType::Real),
                (Mode::StepComplete, 80..=87) => self.get_state(),
                (Mode::StepComplete, 88..=93) => self.serialize(),
                (Mode::StepComplete, _) => self.status(),
                (Mode::StepFailed | Mode::Terminated, 0..=29) => self.status(),
                (Mode::StepFailed | Mode::Terminated, 30..=59) => self.set_state(),
                (Mode::StepFailed, 60..=69) => self.lifecycle(Func::Terminate),
                (_, _) => self.lifecycle(Func::Reset),
            };
        }
        let r = self.rng.gen_range(0..1000);
        match r {
            0..=44 => self.free_instance(),
            45..=99 => self.set_real(),
            100..=129 => self.set_integer(),
            130..=139 => self.set_string(),
            140..=149 => self.set_boolean(),
            150..=199 => self.get_values(ValueType::Real),
            200..=219 => self.get_values(ValueType::Integer),
            220..=229 => self.get_values(ValueType::String),
            230..=234 => self.get_values(ValueType::Boolean),
            235..=274 => self.setup_experiment(),
            275..=324 => self.lifecycle(Func::EnterInit),
            325..=374 => self.lifecycle(Func::ExitInit),
            375..=389 => self.lifecycle(Func::Terminate),
            390..=414 => self.lifecycle(Func::Reset),
            415..=614 => self.do_step(),
            615..=664 => self.status(),
            665..=704 => self.get_state(),
            705..=744 => self.set_state(),
            745..=769 => self.free_state(),
            770..=799 => self.serialize(),
            800..=849 => self.deserialize(),
            850..=869 => self.set_debug_logging(),
            870..=889 => self.unsupported(),
            _ => self.lifecycle(Func::ExitInit),
        }
    }

    /// After a call on a live instance: every fmi2Error and fmi2Discard
    /// is explained in the log (where its category is on), an OK call
    /// logs no error, and messages name the instance.
    fn check_log(&mut self, i: usize, f: &'static str, status: i32, discard_logged: bool) {
        let recs = self.insts[i].log.take();
        self.check_records(i, f, status, discard_logged, recs)
    }

    fn check_records(
        &mut self,
        i: usize,
        f: &'static str,
        status: i32,
        discard_logged: bool,
        recs: Vec<fmi_import::LogRecord>,
    ) {
        let name = self.insts[i].name.clone();
        if let Some(r) = recs.iter().find(|r| r.instance != name) {
            self.unexpected(format!(
                "{f}: a log message names instance {:?}, not {name:?}",
                r.instance
            ));
        }
        let has = |s: Status| recs.iter().any(|r| r.status == s);
        let filter = self.insts[i].filter.clone();
        if status == oracle::ERROR && filter.sends("logStatusError") && !has(Status::Error) {
            self.unexpected(format!("{f}: fmi2Error without a logged reason"));
        }
        if status == oracle::DISCARD
            && discard_logged
            && filter.sends("logStatusDiscard")
            && !has(Status::Discard)
        {
            self.unexpected(format!("{f}: fmi2Discard without a logged reason"));
        }
        if status == oracle::OK && has(Status::Error) {
            self.unexpected(format!("{f}: fmi2OK, but an error was logged"));
        }
    }

    /// The common frame of a call to an instance: not-an-instance and
    /// wrong-state calls answer fmi2Error and change nothing; an instance
    /// in an unknown (crafted) state may answer anything but Fatal.
    /// `body` makes the call on a live instance in an allowed state and
    /// returns (status, expected statuses, whether Discard is logged).
    fn call(
        &mut self,
        func: Func,
        name: &'static str,
        make: impl Fn(&fmi_import::raw::Functions, *mut c_void) -> i32,
        body: impl FnOnce(&mut Self, usize, i32) -> Vec<i32>,
    ) {
        let who = self.who();
        self.call_to(who, func, name, make, body)
    }

    fn call_to(
        &mut self,
        who: Who,
        func: Func,
        name: &'static str,
        make: impl Fn(&fmi_import::raw::Functions, *mut c_void) -> i32,
        body: impl FnOnce(&mut Self, usize, i32) -> Vec<i32>,
    ) {
        match who {
            Who::NotAnInstance(p) => {
                let s = self.raw(name, |f| make(f, p as *mut c_void));
                if s != oracle::ERROR {
                    self.unexpected(format!("{name} on a pointer that is no instance: {s}"));
                }
            }
            Who::Live(i) => {
                let p = self.insts[i].ptr as *mut c_void;
                let abs = self.insts[i].abs.clone();
                let s = self.raw(name, |f| make(f, p));
                if self.trace {
                    eprintln!(
                        "#{} {name} on {} in {:?} -> {s}",
                        self.totals.calls, self.insts[i].name, abs.mode
                    );
                }
                if !abs.known {
                    if matches!(
                        func,
                        Func::GetState | Func::SetState | Func::FreeState | Func::Deserialize
                    ) {
                        // Nothing to expect, but the book of states is
                        // kept: a state made or freed here and not
                        // written down read, once its address was reused,
                        // as a wrong answer of the FMU (CI: "fmi2GetFMUstate
                        // answered 0, expected [3]"). The bodies change
                        // the book only on the answer they are given.
                        self.totals.state_calls_unknown += 1;
                        let _ = body(self, i, s);
                    }
                    if s == oracle::FATAL {
                        self.unexpected(format!("{name} answered fmi2Fatal"));
                    }
                    if func == Func::Reset && s == oracle::OK {
                        self.insts[i].abs = self.rules.fresh();
                    }
                    let _ = self.insts[i].log.take();
                    return;
                }
                if !func.allowed(abs.mode) {
                    if s != oracle::ERROR {
                        self.unexpected(format!("{name} in state {:?} answered {s}", abs.mode));
                    }
                    self.check_log(i, name, s, true);
                    return;
                }
                let expected = body(self, i, s);
                let recs = self.insts[i].log.take();
                if !expected.contains(&s) {
                    let said: Vec<&str> = recs.iter().map(|r| r.message.as_str()).collect();
                    self.unexpected(format!(
                        "{name} in state {:?} answered {s}, expected one of {expected:?}; log: {said:?}",
                        abs.mode
                    ));
                }
                self.check_records(i, name, s, true, recs);
            }
        }
    }

    // ---------------------------------------------------------- life cycle

    fn instantiate(&mut self) {
        self.made += 1;
        let good = format!("i{}", self.made);
        let kind = self.rng.gen_range(0..100);
        let name = match kind {
            0..=2 => None,
            3..=5 => Some(CString::new("").unwrap()),
            _ => Some(CString::new(good.clone()).unwrap()),
        };
        let wrong_guid = CString::new("{00000000-0000-0000-0000-000000000000}").unwrap();
        let guid = match kind {
            6..=8 => Some(&wrong_guid),
            9..=10 => None,
            _ => Some(&self.t.guid),
        }
        .cloned();
        let fmu_type = if (11..=13).contains(&kind) { 0 } else { 1 };
        let logging_on = self.chance(0.7);
        let log = RawLogger::new();
        let valid = kind >= 14;
        let t = self.t;
        self.progress.begin(self.epoch, "fmi2Instantiate");
        // SAFETY: `log` outlives the instance (kept with it, then retired).
        let c = unsafe { t.instantiate(name.as_ref(), guid.as_ref(), fmu_type, &log, logging_on) }
            as usize;
        self.progress.end();
        self.totals.calls += 1;
        if !valid {
            if c != 0 {
                self.unexpected(format!(
                    "fmi2Instantiate accepted a bad request (case {kind})"
                ));
                // SAFETY: it is a live instance now; free it again.
                unsafe { (t.f().free_instance)(c as *mut c_void) };
            }
            self.retired_logs.push(log);
            return;
        }
        if c == 0 {
            self.unexpected("fmi2Instantiate refused a valid request".into());
            self.retired_logs.push(log);
            return;
        }
        self.totals.instances += 1;
        let _ = log.take();
        self.insts.push(Inst {
            ptr: c,
            name: good,
            log,
            abs: self.rules.fresh(),
            filter: Filter::new(&self.categories, logging_on),
        });
    }

    fn free_instance(&mut self) {
        match self.who() {
            Who::Live(i) => {
                let inst = self.insts.swap_remove(i);
                self.raw("fmi2FreeInstance", |f| {
                    // SAFETY: a live instance.
                    unsafe { (f.free_instance)(inst.ptr as *mut c_void) };
                    oracle::OK
                });
                for s in self.states.iter_mut().filter(|s| s.owner == inst.ptr) {
                    s.live = false;
                }
                self.dead.push(inst.ptr);
                self.retired_logs.push(inst.log);
            }
            Who::NotAnInstance(p) => {
                // Must be a harmless no-op (a double free is the classic).
                self.raw("fmi2FreeInstance", |f| {
                    // SAFETY: the FMU must check the pointer.
                    unsafe { (f.free_instance)(p as *mut c_void) };
                    oracle::OK
                });
            }
        }
    }

    fn lifecycle(&mut self, func: Func) {
        let name = match func {
            Func::EnterInit => "fmi2EnterInitializationMode",
            Func::ExitInit => "fmi2ExitInitializationMode",
            Func::Terminate => "fmi2Terminate",
            _ => "fmi2Reset",
        };
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            let g = match func {
                Func::EnterInit => f.enter_initialization_mode,
                Func::ExitInit => f.exit_initialization_mode,
                Func::Terminate => f.terminate,
                _ => f.reset,
            };
            // SAFETY: the FMU must check `c`.
            unsafe { g(c) }
        };
        self.call(func, name, make, |me, i, s| {
            let a = &mut me.insts[i].abs;
            match func {
                Func::EnterInit => {
                    a.mode = Mode::Init;
                    vec![oracle::OK]
                }
                Func::ExitInit => {
                    if me.rules.initialisable(a) {
                        a.mode = Mode::StepComplete;
                        a.time = 0.0;
                        vec![oracle::OK]
                    } else {
                        vec![oracle::ERROR]
                    }
                }
                Func::Terminate => {
                    a.mode = Mode::Terminated;
                    vec![oracle::OK]
                }
                _ => {
                    if s == oracle::OK {
                        *a = me.rules.fresh();
                    }
                    vec![oracle::OK]
                }
            }
        });
    }

    fn setup_experiment(&mut self) {
        let tol_defined = self.chance(0.5);
        let tol = self.pick(&[1e-6, 1e-9, 1e-4, 1e-20, 0.5, f64::NAN]);
        let start = if self.chance(0.9) {
            0.0
        } else {
            self.pick(&[1.0, -1.0, f64::NAN])
        };
        let stop_defined = self.chance(0.4);
        let stop = self.pick(&[6.0, 0.5, 100.0, 0.0, -1.0, f64::INFINITY, f64::NAN]);
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            let b = |x: bool| if x { FMI2_TRUE } else { FMI2_FALSE };
            // SAFETY: the FMU must check `c`.
            unsafe { (f.setup_experiment)(c, b(tol_defined), tol, start, b(stop_defined), stop) }
        };
        self.call(
            Func::SetupExperiment,
            "fmi2SetupExperiment",
            make,
            |me, i, _| {
                let ok = start == 0.0
                    && (!stop_defined || (stop.is_finite() && stop > start))
                    && (!tol_defined || (tol.is_finite() && tol > 0.0));
                if !ok {
                    return vec![oracle::ERROR];
                }
                // The README: a tolerance outside rtol's range is brought into
                // it, with fmi2Warning.
                let range = me.rules.named("rtol").map(|v| (v.min, v.max));
                let a = &mut me.insts[i].abs;
                a.stop = stop_defined.then_some(stop);
                if tol_defined && !a.rtol_set {
                    let (lo, hi) = range.unwrap_or((None, None));
                    let used = tol.clamp(lo.unwrap_or(0.0), hi.unwrap_or(f64::MAX));
                    a.tolerance = Some(used);
                    if used != tol {
                        return vec![oracle::WARNING];
                    }
                }
                vec![oracle::OK]
            },
        );
    }

    // ---------------------------------------------------------- values

    fn set_real(&mut self) {
        let vrs = self.vrs_of(ValueType::Real);
        let vals: Vec<f64> = vrs
            .clone()
            .iter()
            .map(|&vr| {
                let v = self.rules.var(ValueType::Real, vr).cloned();
                self.real_for(v.as_ref())
            })
            .collect();
        let null = !vrs.is_empty() && self.chance(0.03);
        let (vp, xp) = if null {
            (ptr::null(), vals.as_ptr())
        } else {
            (vrs.as_ptr(), vals.as_ptr())
        };
        let n = vrs.len();
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` elements at each pointer, or NULL.
            unsafe { (f.set_real)(c, vp, n, xp) }
        };
        self.call(Func::SetReal, "fmi2SetReal", make, |me, i, _| {
            if null {
                return vec![oracle::ERROR];
            }
            let mode = me.insts[i].abs.mode;
            let before = mode != Mode::StepComplete;
            for (&vr, &x) in vrs.iter().zip(&vals) {
                let Some(v) = me.rules.var(ValueType::Real, vr) else {
                    return vec![oracle::ERROR];
                };
                if !settable_in(v, before, mode == Mode::StepComplete) || !Rules::in_range(v, x) {
                    return vec![oracle::ERROR];
                }
            }
            let rtol = me.rules.named("rtol").map(|v| v.value_reference);
            let a = &mut me.insts[i].abs;
            for (&vr, &x) in vrs.iter().zip(&vals) {
                a.reals.insert(vr, x);
                if Some(vr) == rtol {
                    a.rtol_set = true;
                }
            }
            vec![oracle::OK]
        });
    }

    fn set_integer(&mut self) {
        let vrs = self.vrs_of(ValueType::Integer);
        let vals: Vec<i32> = vrs
            .clone()
            .iter()
            .map(|&vr| {
                let v = self.rules.var(ValueType::Integer, vr).cloned();
                self.int_for(v.as_ref())
            })
            .collect();
        let n = vrs.len();
        let (vp, xp) = (vrs.as_ptr(), vals.as_ptr());
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` elements at each pointer.
            unsafe { (f.set_integer)(c, vp, n, xp) }
        };
        self.call(Func::SetInteger, "fmi2SetInteger", make, |me, i, _| {
            let mode = me.insts[i].abs.mode;
            for (&vr, &x) in vrs.iter().zip(&vals) {
                let Some(v) = me.rules.var(ValueType::Integer, vr) else {
                    return vec![oracle::ERROR];
                };
                if !settable_in(v, mode != Mode::StepComplete, mode == Mode::StepComplete)
                    || !Rules::in_range(v, f64::from(x))
                {
                    return vec![oracle::ERROR];
                }
            }
            let a = &mut me.insts[i].abs;
            for (&vr, &x) in vrs.iter().zip(&vals) {
                a.ints.insert(vr, x);
            }
            vec![oracle::OK]
        });
    }

    fn set_string(&mut self) {
        let vrs = self.vrs_of(ValueType::String);
        let texts: Vec<String> = vrs
            .iter()
            .map(|_| {
                self.pick(&["", "x", "can9", "päth/ünicode", "a b"])
                    .to_string()
            })
            .collect();
        let (_keep, mut ptrs) = c_strings(&texts);
        let null_entry = !ptrs.is_empty() && self.chance(0.05);
        if null_entry {
            ptrs[0] = ptr::null();
        }
        let n = vrs.len();
        let (vp, sp) = (vrs.as_ptr(), ptrs.as_ptr());
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` elements at each pointer; strings NUL-terminated or NULL.
            unsafe { (f.set_string)(c, vp, n, sp) }
        };
        self.call(Func::SetString, "fmi2SetString", make, |me, i, _| {
            let mode = me.insts[i].abs.mode;
            for &vr in &vrs {
                let Some(v) = me.rules.var(ValueType::String, vr) else {
                    return vec![oracle::ERROR];
                };
                if !settable_in(v, mode != Mode::StepComplete, mode == Mode::StepComplete) {
                    return vec![oracle::ERROR];
                }
            }
            if null_entry {
                return vec![oracle::ERROR];
            }
            vec![oracle::OK]
        });
    }

    fn set_boolean(&mut self) {
        let vrs = self.vrs_of(ValueType::Boolean);
        let vals = vec![FMI2_TRUE; vrs.len()];
        let n = vrs.len();
        let (vp, xp) = (vrs.as_ptr(), vals.as_ptr());
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` elements at each pointer.
            unsafe { (f.set_boolean)(c, vp, n, xp) }
        };
        self.call(Func::SetBoolean, "fmi2SetBoolean", make, |me, i, _| {
            let mode = me.insts[i].abs.mode;
            let ok = vrs.iter().all(|&vr| {
                me.rules.var(ValueType::Boolean, vr).is_some_and(|v| {
                    settable_in(v, mode != Mode::StepComplete, mode == Mode::StepComplete)
                })
            });
            vec![if ok { oracle::OK } else { oracle::ERROR }]
        });
    }

    fn get_values(&mut self, ty: ValueType) {
        let vrs = self.vrs_of(ty);
        let n = vrs.len();
        let null = n > 0 && self.chance(0.03);
        let mut reals = vec![0.0f64; n];
        let mut ints = vec![0i32; n];
        let mut strs = vec![ptr::null::<std::ffi::c_char>(); n];
        let (rp, ip, sp) = if null {
            (ptr::null_mut(), ptr::null_mut(), ptr::null_mut())
        } else {
            (reals.as_mut_ptr(), ints.as_mut_ptr(), strs.as_mut_ptr())
        };
        let vp = vrs.as_ptr();
        let (func, name) = match ty {
            ValueType::Real => (Func::GetReal, "fmi2GetReal"),
            ValueType::Integer => (Func::GetInteger, "fmi2GetInteger"),
            ValueType::String => (Func::GetString, "fmi2GetString"),
            _ => (Func::GetBoolean, "fmi2GetBoolean"),
        };
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` writable elements at each pointer, or NULL.
            unsafe {
                match ty {
                    ValueType::Real => (f.get_real)(c, vp, n, rp),
                    ValueType::Integer => (f.get_integer)(c, vp, n, ip),
                    ValueType::String => (f.get_string)(c, vp, n, sp),
                    _ => (f.get_boolean)(c, vp, n, ip),
                }
            }
        };
        self.call(func, name, make, |me, i, s| {
            if null {
                return vec![oracle::ERROR];
            }
            let mut outputs = false;
            for &vr in &vrs {
                match me.rules.var(ty, vr) {
                    None => return vec![oracle::ERROR],
                    Some(v) => outputs |= v.causality == fmi_import::Causality::Output,
                }
            }
            let a = &me.insts[i].abs;
            // Before initialisation, outputs follow from the parameters,
            // and exist only for a set that can be initialised.
            if outputs && a.mode == Mode::Init && !me.rules.initialisable(a) {
                return vec![oracle::ERROR];
            }
            if s == oracle::OK && ty == ValueType::Real {
                if let Some((vr, x)) = vrs.iter().zip(&reals).find(|(_, x)| !x.is_finite()) {
                    me.unexpected(format!("fmi2GetReal gave {x} for value reference {vr}"));
                }
            }
            if s == oracle::OK && ty == ValueType::String && strs.iter().any(|p| p.is_null()) {
                me.unexpected("fmi2GetString left a NULL string".into());
            }
            vec![oracle::OK]
        });
    }

    // ---------------------------------------------------------- stepping

    fn do_step(&mut self) {
        let h = match self.rng.gen_range(0..1000) {
            0..=699 => self.pick(&[1e-3, 1e-3, 2e-3, 1e-2, 5e-2]),
            700..=849 => self.rng.gen_range(0.1..2.0),
            850..=899 => self.pick(&[1e-300, 1e-17, 5e-324]),
            900..=901 => self.pick(&[1e308, 1e30, f64::MAX]),
            902..=904 => self.rng.gen_range(0.1..2.0),
            _ => self.pick(&[0.0, -1e-3, f64::NAN, f64::INFINITY, -f64::INFINITY]),
        };
        let off = self.chance(0.06);
        let dt = self.pick(&[0.01, -0.01, 1.0, f64::NAN]);
        let who = self.who();
        let time = match who {
            Who::Live(i) => self.insts[i].abs.time,
            Who::NotAnInstance(_) => 0.0,
        };
        let ccp = if off { time + dt } else { time };
        let no_set_prior = self.chance(0.5);
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            let b = if no_set_prior { FMI2_TRUE } else { FMI2_FALSE };
            // SAFETY: the FMU must check `c`.
            unsafe { (f.do_step)(c, ccp, h, b) }
        };
        self.call_to(who, Func::DoStep, "fmi2DoStep", make, |me, i, s| {
            let a = me.insts[i].abs.clone();
            let t = a.time;
            if off || !(h.is_finite() && h > 0.0) {
                return vec![oracle::ERROR];
            }
            let target = ccp + h;
            if let Some(stop) = a.stop {
                let tol = 1e-9 * stop.abs().max(1.0);
                if target > stop + 2.0 * tol {
                    return vec![oracle::ERROR];
                }
                if target > stop {
                    return vec![oracle::OK, oracle::DISCARD, oracle::ERROR];
                }
            }
            // A step that does not move the clock past rounding.
            let tiny = h < 1e-12 * t.abs().max(1.0);
            match s {
                oracle::OK => {
                    me.totals.steps_ok += 1;
                    me.insts[i].abs.time = target;
                    me.insts[i].abs.last_discard = false;
                }
                oracle::DISCARD => {
                    me.totals.steps_discard += 1;
                    let (lst, terminated) = me.step_status(i);
                    if !(lst > t && lst <= target) {
                        me.unexpected(format!(
                            "fmi2DoStep Discard from {t} by {h}: fmi2LastSuccessfulTime {lst}"
                        ));
                    }
                    let a = &mut me.insts[i].abs;
                    a.time = lst;
                    a.terminated = terminated;
                    a.last_discard = true;
                    a.mode = Mode::StepFailed;
                }
                oracle::ERROR if !tiny => {
                    // Only the model's own failure may refuse a valid step,
                    // and it must say so; the instance is then in Error.
                    let why = me.insts[i].log.take();
                    if why.iter().any(|r| {
                        r.message.contains("non-finite") || r.message.contains("underflow")
                    }) {
                        me.totals.model_failures += 1;
                        me.insts[i].abs.mode = Mode::Error;
                        return vec![oracle::ERROR];
                    }
                    return vec![oracle::OK, oracle::DISCARD];
                }
                _ => {}
            }
            if tiny {
                vec![oracle::OK, oracle::DISCARD, oracle::ERROR]
            } else {
                vec![oracle::OK, oracle::DISCARD]
            }
        });
    }

    /// fmi2LastSuccessfulTime and fmi2Terminated after a Discard.
    fn step_status(&mut self, i: usize) -> (f64, bool) {
        let c = self.insts[i].ptr as *mut c_void;
        let mut lst = f64::NAN;
        let mut term = FMI2_FALSE;
        let lp: *mut f64 = &mut lst;
        let tp: *mut i32 = &mut term;
        let s1 = self.raw("fmi2GetRealStatus", |f| {
            // SAFETY: a live instance and a writable f64.
            unsafe { (f.get_real_status)(c, oracle::LAST_SUCCESSFUL_TIME, lp) }
        });
        let s2 = self.raw("fmi2GetBooleanStatus", |f| {
            // SAFETY: a live instance and a writable int.
            unsafe { (f.get_boolean_status)(c, oracle::TERMINATED, tp) }
        });
        if s1 != oracle::OK || s2 != oracle::OK {
            self.unexpected(format!("status after Discard: {s1} {s2}"));
        }
        (lst, term != FMI2_FALSE)
    }

    fn status(&mut self) {
        let which = self.rng.gen_range(0..5);
        let kind = self.pick(&[0, 1, 2, 3, 0, 2, 3, 7, -1]);
        let null = self.chance(0.04);
        let mut st = -1i32;
        let mut re = f64::NAN;
        let mut bo = -1i32;
        let mut inn = -1i32;
        let mut sv: *const std::ffi::c_char = ptr::null();
        let (sp, rp, bp, ip, svp): (
            *mut i32,
            *mut f64,
            *mut i32,
            *mut i32,
            *mut *const std::ffi::c_char,
        ) = if null {
            (
                ptr::null_mut(),
                ptr::null_mut(),
                ptr::null_mut(),
                ptr::null_mut(),
                ptr::null_mut(),
            )
        } else {
            (&mut st, &mut re, &mut bo, &mut inn, &mut sv)
        };
        let (func, name) = match which {
            0 => (Func::GetStatus, "fmi2GetStatus"),
            1 => (Func::GetRealStatus, "fmi2GetRealStatus"),
            2 => (Func::GetBooleanStatus, "fmi2GetBooleanStatus"),
            3 => (Func::GetIntegerStatus, "fmi2GetIntegerStatus"),
            _ => (Func::GetStringStatus, "fmi2GetStringStatus"),
        };
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: one writable value at each pointer, or NULL.
            unsafe {
                match which {
                    0 => (f.get_status)(c, kind, sp),
                    1 => (f.get_real_status)(c, kind, rp),
                    2 => (f.get_boolean_status)(c, kind, bp),
                    3 => (f.get_integer_status)(c, kind, ip),
                    _ => (f.get_string_status)(c, kind, svp),
                }
            }
        };
        self.call(func, name, make, |me, i, s| {
            if null {
                return vec![oracle::ERROR];
            }
            let a = &me.insts[i].abs;
            let provided = matches!(
                (which, kind),
                (0, oracle::DO_STEP_STATUS)
                    | (1, oracle::LAST_SUCCESSFUL_TIME)
                    | (2, oracle::TERMINATED)
            );
            if !provided {
                return vec![oracle::DISCARD];
            }
            if s == oracle::OK {
                let ok = match which {
                    0 => st == if a.last_discard { oracle::DISCARD } else { oracle::OK },
                    1 => re == a.time,
                    _ => (bo != FMI2_FALSE) == a.terminated && (bo == 0 || bo == 1),
                };
                if !ok {
                    let msg = format!(
                        "{name}({kind}) gave {st}/{re}/{bo}; the oracle has last Discard {}, time {}, terminated {}",
                        a.last_discard, a.time, a.terminated
                    );
                    me.unexpected(msg);
                }
            }
            vec![oracle::OK]
        });
    }

    // ---------------------------------------------------------- FMU states

    /// A state pointer to pass: one of `owner`'s, another instance's, a
    /// freed one, or garbage. Returns the pointer and the record index if
    /// it is a live state (whatever its owner).
    fn state_arg(&mut self) -> (usize, Option<usize>) {
        let r = self.rng.gen::<f64>();
        let p = if !self.states.is_empty() && r < 0.9 {
            let k = self.rng.gen_range(0..self.states.len());
            self.states[k].ptr
        } else if r < 0.95 {
            0
        } else {
            self.garbage.as_ptr() as usize + 8
        };
        let live = self.states.iter().position(|s| s.live && s.ptr == p);
        (p, live)
    }

    fn get_state(&mut self) {
        let fresh = self.chance(0.8);
        let (p, rec) = if fresh { (0, None) } else { self.state_arg() };
        self.get_state_at(p, rec);
    }

    /// fmi2GetFMUstate into `p` (0: a new state; else the state of record
    /// `rec`, if it is a live one, to overwrite).
    fn get_state_at(&mut self, p: usize, rec: Option<usize>) {
        let mut slot: Fmi2FmuState = p as *mut c_void;
        let sp: *mut Fmi2FmuState = &mut slot;
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: a writable fmi2FMUstate.
            unsafe { (f.get_fmu_state)(c, sp) }
        };
        self.call(Func::GetState, "fmi2GetFMUstate", make, |me, i, s| {
            let owner = me.insts[i].ptr;
            let snap = Some(me.insts[i].abs.clone());
            if p == 0 {
                if s == oracle::OK {
                    me.totals.states += 1;
                    me.states.push(StateRec {
                        ptr: slot as usize,
                        owner,
                        live: true,
                        snap,
                    });
                }
                return vec![oracle::OK];
            }
            match rec {
                Some(k) if me.states[k].owner == owner => {
                    if s == oracle::OK {
                        me.states[k].snap = snap;
                    }
                    vec![oracle::OK]
                }
                _ => vec![oracle::ERROR],
            }
        });
        self.forget_dead_states();
    }

    fn set_state(&mut self) {
        let (p, rec) = self.state_arg();
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: the FMU must check the state pointer.
            unsafe { (f.set_fmu_state)(c, p as *mut c_void) }
        };
        self.call(Func::SetState, "fmi2SetFMUstate", make, |me, i, s| {
            let owner = me.insts[i].ptr;
            match rec {
                Some(k) if me.states[k].owner == owner => {
                    if s == oracle::OK {
                        match me.states[k].snap.clone() {
                            Some(a) => me.insts[i].abs = a,
                            None => me.insts[i].abs.known = false,
                        }
                    }
                    vec![oracle::OK]
                }
                _ => vec![oracle::ERROR],
            }
        });
    }

    fn free_state(&mut self) {
        let null_arg = self.chance(0.03);
        let (p, rec) = if self.chance(0.05) {
            (0, None)
        } else {
            self.state_arg()
        };
        self.free_state_at(null_arg, p, rec);
    }

    /// fmi2FreeFMUstate of `p` (the state of record `rec`, if live), or
    /// with a NULL argument.
    fn free_state_at(&mut self, null_arg: bool, p: usize, rec: Option<usize>) {
        let mut slot: Fmi2FmuState = p as *mut c_void;
        let sp: *mut Fmi2FmuState = if null_arg { ptr::null_mut() } else { &mut slot };
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: a writable fmi2FMUstate, or NULL.
            unsafe { (f.free_fmu_state)(c, sp) }
        };
        self.call(Func::FreeState, "fmi2FreeFMUstate", make, |me, i, s| {
            if null_arg {
                return vec![oracle::ERROR];
            }
            if p == 0 {
                return vec![oracle::OK];
            }
            let owner = me.insts[i].ptr;
            match rec {
                Some(k) if me.states[k].owner == owner => {
                    if s == oracle::OK {
                        me.states[k].live = false;
                        if !slot.is_null() {
                            me.unexpected("fmi2FreeFMUstate left the pointer set".into());
                        }
                    }
                    vec![oracle::OK]
                }
                _ => vec![oracle::ERROR],
            }
        });
        self.forget_dead_states();
    }

    /// At the end of a run, the fuzzer's book of states against the FMU's:
    /// every state the book holds live answers its owner, and every freed
    /// address it remembers (not reused since) is refused by every
    /// instance. A state made or freed without the book knowing would,
    /// once its address is reused, read as a wrong answer of the FMU.
    fn audit_states(&mut self) {
        let insts: Vec<usize> = self.insts.iter().map(|i| i.ptr).collect();
        let live: Vec<(usize, usize)> = self
            .states
            .iter()
            .filter(|s| s.live)
            .map(|s| (s.ptr, s.owner))
            .collect();
        let dead: Vec<usize> = self
            .states
            .iter()
            .filter(|s| !s.live && !live.iter().any(|&(p, _)| p == s.ptr))
            .map(|s| s.ptr)
            .collect();
        for (p, owner) in live {
            if !insts.contains(&owner) {
                self.unexpected(format!(
                    "audit: the book holds state {p:#x} live for a freed instance"
                ));
                continue;
            }
            let s = self.state_size(owner, p);
            if s != oracle::OK {
                self.unexpected(format!(
                    "audit: state {p:#x}, live in the book, answers {s} to its owner"
                ));
            }
        }
        for p in dead {
            for &c in &insts {
                let s = self.state_size(c, p);
                if s != oracle::ERROR {
                    self.unexpected(format!(
                        "audit: state {p:#x}, freed in the book, answers {s}"
                    ));
                }
            }
        }
        for i in &mut self.insts {
            let _ = i.log.take();
        }
    }

    fn state_size(&mut self, c: usize, p: usize) -> i32 {
        let mut size = 0usize;
        let zp: *mut usize = &mut size;
        self.raw("fmi2SerializedFMUstateSize", |f| {
            // SAFETY: a live instance of this FMU and a writable size_t; the
            // FMU must check the state pointer.
            unsafe { (f.serialized_fmu_state_size)(c as *mut c_void, p as *mut c_void, zp) }
        })
    }

    /// Keeps a few freed states (stale pointers are good inputs) and drops
    /// the rest, so the pool does not grow without end.
    fn forget_dead_states(&mut self) {
        if self.states.len() > 64 {
            let mut dead_kept = 0;
            self.states.retain(|s| {
                s.live || {
                    dead_kept += 1;
                    dead_kept <= 8
                }
            });
        }
    }

    fn serialize(&mut self) {
        let (p, rec) = self.state_arg();
        let short = self.chance(0.1);
        let mut size = 0usize;
        let zp: *mut usize = &mut size;
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: a writable size_t.
            unsafe { (f.serialized_fmu_state_size)(c, p as *mut c_void, zp) }
        };
        let mut got: Option<(usize, usize)> = None;
        self.call(
            Func::SerializedSize,
            "fmi2SerializedFMUstateSize",
            make,
            |me, i, s| match rec {
                Some(k) if me.states[k].owner == me.insts[i].ptr => {
                    if s == oracle::OK {
                        got = Some((i, k));
                    }
                    vec![oracle::OK]
                }
                _ => vec![oracle::ERROR],
            },
        );
        let Some((i, k)) = got else { return };
        if size == 0 || size > 1 << 24 {
            self.unexpected(format!("fmi2SerializedFMUstateSize gave {size}"));
            return;
        }
        let len = if short { size - 1 } else { size };
        let mut buf = vec![0u8; len];
        let c = self.insts[i].ptr as *mut c_void;
        let bp = buf.as_mut_ptr();
        let s = self.raw("fmi2SerializeFMUstate", |f| {
            // SAFETY: `len` writable bytes.
            unsafe { (f.serialize_fmu_state)(c, p as *mut c_void, bp.cast(), len) }
        });
        let want = if short { oracle::ERROR } else { oracle::OK };
        if s != want {
            self.unexpected(format!(
                "fmi2SerializeFMUstate into {len} of {size} bytes: {s}"
            ));
        }
        self.check_log(i, "fmi2SerializeFMUstate", s, false);
        if s == oracle::OK {
            if let Some(snap) = self.states[k].snap.clone() {
                if self.blobs.len() >= 16 {
                    let j = self.rng.gen_range(0..self.blobs.len());
                    self.blobs.swap_remove(j);
                }
                self.blobs.push(Blob { bytes: buf, snap });
            }
        }
    }

    fn deserialize(&mut self) {
        // 0: as serialized; 1: a byte flipped; 2: crafted (payload changed,
        // checksum recomputed); 3: random bytes; 4: truncated.
        let kind = if self.blobs.is_empty() {
            3
        } else {
            self.pick(&[0, 0, 1, 2, 2, 3, 4])
        };
        let (mut bytes, snap) = if kind == 3 {
            let n = self.rng.gen_range(0..200);
            ((0..n).map(|_| self.rng.gen()).collect::<Vec<u8>>(), None)
        } else {
            let j = self.rng.gen_range(0..self.blobs.len());
            (
                self.blobs[j].bytes.clone(),
                Some(self.blobs[j].snap.clone()),
            )
        };
        match kind {
            1 => {
                let at = self.rng.gen_range(0..bytes.len());
                bytes[at] ^= 1 << self.rng.gen_range(0..8);
            }
            2 if bytes.len() > fnv::HEADER => {
                for _ in 0..self.rng.gen_range(1..4) {
                    let at = self.rng.gen_range(fnv::HEADER..bytes.len());
                    bytes[at] = match self.rng.gen_range(0..4) {
                        0 => 0xff,
                        1 => 0x7f,
                        2 => 0,
                        _ => self.rng.gen(),
                    };
                }
                fnv::reseal(&mut bytes);
            }
            4 => {
                let n = self.rng.gen_range(0..bytes.len());
                bytes.truncate(n);
            }
            _ => {}
        }
        let overwrite = self.chance(0.15);
        let (p, rec) = if overwrite {
            self.state_arg()
        } else {
            (0, None)
        };
        let mut slot: Fmi2FmuState = p as *mut c_void;
        let sp: *mut Fmi2FmuState = &mut slot;
        let (bp, n) = (bytes.as_ptr(), bytes.len());
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: `n` readable bytes and a writable fmi2FMUstate.
            unsafe { (f.de_serialize_fmu_state)(c, bp.cast(), n, sp) }
        };
        self.call(
            Func::Deserialize,
            "fmi2DeSerializeFMUstate",
            make,
            |me, i, s| {
                let owner = me.insts[i].ptr;
                let slot_ok = p == 0 || rec.is_some_and(|k| me.states[k].owner == owner);
                if !slot_ok {
                    return vec![oracle::ERROR];
                }
                let expected = match kind {
                    0 => vec![oracle::OK],
                    2 => {
                        if s == oracle::OK {
                            me.totals.crafted_accepted += 1;
                        } else {
                            me.totals.crafted_refused += 1;
                        }
                        vec![oracle::OK, oracle::ERROR]
                    }
                    _ => vec![oracle::ERROR],
                };
                if s == oracle::OK {
                    let snap = if kind == 0 { snap } else { None };
                    if p == 0 {
                        me.totals.states += 1;
                        me.states.push(StateRec {
                            ptr: slot as usize,
                            owner,
                            live: true,
                            snap,
                        });
                    } else if let Some(k) = rec {
                        me.states[k].snap = snap;
                    }
                }
                expected
            },
        );
        self.forget_dead_states();
    }

    // ---------------------------------------------------------- the rest

    fn set_debug_logging(&mut self) {
        let on = self.chance(0.6);
        let mut names: Vec<String> = Vec::new();
        for _ in 0..self.pick(&[0usize, 1, 1, 2]) {
            if self.chance(0.1) || self.categories.is_empty() {
                names.push("logNope".into());
            } else {
                let c = self.rng.gen_range(0..self.categories.len());
                names.push(self.categories[c].clone());
            }
        }
        let (_keep, mut ptrs) = c_strings(&names);
        let null_entry = !ptrs.is_empty() && self.chance(0.05);
        if null_entry {
            ptrs[0] = ptr::null();
        }
        let n = ptrs.len();
        let pp = ptrs.as_ptr();
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            let b = if on { FMI2_TRUE } else { FMI2_FALSE };
            // SAFETY: `n` string pointers (NUL-terminated or NULL).
            unsafe { (f.set_debug_logging)(c, b, n, pp) }
        };
        self.call(
            Func::SetDebugLogging,
            "fmi2SetDebugLogging",
            make,
            |me, i, s| {
                if null_entry {
                    return vec![oracle::ERROR];
                }
                let mut filter = me.insts[i].filter.clone();
                if !filter.set(on, &names) {
                    return vec![oracle::ERROR];
                }
                if s == oracle::OK {
                    me.insts[i].filter = filter;
                }
                vec![oracle::OK]
            },
        );
    }

    /// Functions whose capability the description denies (and CancelStep,
    /// which has no step to cancel): always fmi2Error.
    fn unsupported(&mut self) {
        let which = self.rng.gen_range(0..4);
        let vr = [200u32];
        let order = [1i32];
        let val = [1.0f64];
        let mut outv = [0.0f64];
        let (vp, op, xp, yp) = (vr.as_ptr(), order.as_ptr(), val.as_ptr(), outv.as_mut_ptr());
        let (func, name) = match which {
            0 => (Func::DirectionalDerivative, "fmi2GetDirectionalDerivative"),
            1 => (Func::SetInputDerivatives, "fmi2SetRealInputDerivatives"),
            2 => (Func::GetOutputDerivatives, "fmi2GetRealOutputDerivatives"),
            _ => (Func::CancelStep, "fmi2CancelStep"),
        };
        let make = move |f: &fmi_import::raw::Functions, c: *mut c_void| {
            // SAFETY: one element at each pointer.
            unsafe {
                match which {
                    0 => (f.get_directional_derivative)(c, vp, 1, vp, 1, xp, yp),
                    1 => (f.set_real_input_derivatives)(c, vp, 1, op, xp),
                    2 => (f.get_real_output_derivatives)(c, vp, 1, op, yp),
                    _ => (f.cancel_step)(c),
                }
            }
        };
        let cs = &self.t.md.co_simulation;
        let capable = match which {
            0 => cs.provides_directional_derivative,
            1 => cs.can_interpolate_inputs,
            2 => cs.max_output_derivative_order > 0,
            _ => false,
        };
        self.call(func, name, make, move |_, _, _| {
            if capable {
                vec![oracle::OK, oracle::ERROR]
            } else {
                vec![oracle::ERROR]
            }
        });
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::path::PathBuf;

    fn fmu() -> Target {
        let path = std::env::var_os("WHEELBOT_FMU").map_or_else(
            || PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../target/fmu/WheelPendulum.fmu"),
            PathBuf::from,
        );
        Target::open(&path)
            .unwrap_or_else(|e| panic!("{e} (build it: `cargo run --release -p fmu`)"))
    }

    #[test]
    fn the_book_of_states_is_kept_while_the_oracle_knows_nothing_of_the_instance() {
        let t = fmu();
        let progress = Progress::default();
        let mut f = Fuzzer::new(&t, 7, false, &progress);
        while f.insts.is_empty() {
            f.instantiate();
        }
        // As after an accepted crafted state: the oracle expects nothing.
        f.insts[0].abs.known = false;
        f.next_who = Some(Who::Live(0));
        f.get_state_at(0, None);
        let made: Vec<usize> = f.states.iter().filter(|s| s.live).map(|s| s.ptr).collect();
        assert_eq!(made.len(), 1, "the state made is in the book");
        f.next_who = Some(Who::Live(0));
        f.free_state_at(false, made[0], Some(0));
        assert!(!f.states[0].live, "the state freed is marked freed");
        f.audit_states();
        assert_eq!(f.totals.unexpected, 0, "{:?}", f.totals.findings);
        assert_eq!(f.totals.state_calls_unknown, 2);
        f.run(0);
    }

    #[test]
    fn the_audit_finds_a_state_the_book_does_not_know() {
        let t = fmu();
        let progress = Progress::default();
        let mut f = Fuzzer::new(&t, 7, false, &progress);
        while f.insts.is_empty() {
            f.instantiate();
        }
        f.next_who = Some(Who::Live(0));
        f.get_state_at(0, None);
        let p = f.states[0].ptr;
        // The book says freed; the FMU still has it.
        f.states[0].live = false;
        f.audit_states();
        assert_eq!(f.totals.unexpected, 1, "{:?}", f.totals.findings);
        assert!(f.totals.findings[0].contains(&format!("{p:#x}")));
        f.run(0);
    }
}
