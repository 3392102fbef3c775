//! `wheelbot.BatchSim`: N simulators stepped in lock-step on rayon's
//! threads with the GIL released, their observations written into arrays
//! the caller reads without a copy.

use crate::arrays;
use crate::batch::configs;
use crate::core::{failure_message, Action, Core, StepFailure, N_OUT};
use crate::errors::{err, Kind};
use crate::parallel::{check_threads, install};
use numpy::{PyArray1, PyArray2, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyBytes;
use rayon::prelude::*;

/// Simulators per rayon task: a step of one takes about a microsecond,
/// so smaller tasks would cost more to hand out than to run.
const MIN_PER_TASK: usize = 32;

/// `n` simulators of the robot, each with its own parameters, stepped
/// together: `step(actions)` sets each one's action (an (n,) array) and
/// advances all by `h`, writing every observation into `obs`.
#[pyclass(module = "wheelbot._native", name = "BatchSim")]
pub struct BatchSim {
    cores: Vec<Core>,
    /// Each one's configuration, for reset().
    cfgs: Vec<wheelbot::sim::Config>,
    obs: Py<PyArray2<f64>>,
    /// Per simulator: first apex, highest apex, flight distance (m).
    figures: Py<PyArray2<f64>>,
    terminated: Py<PyArray1<bool>>,
    dt: f64,
    threads: Option<usize>,
}

impl BatchSim {
    fn n(&self) -> usize {
        self.cores.len()
    }

    /// The simulators `which` names: `None` (all), indices, or a bool mask.
    fn indices(&self, which: Option<&Bound<'_, PyAny>>) -> PyResult<Vec<usize>> {
        let n = self.n();
        let Some(w) = which.filter(|w| !w.is_none()) else {
            return Ok((0..n).collect());
        };
        let np = w.py().import("numpy")?;
        let a = np.call_method1("asarray", (w,))?;
        let kind = a.getattr("dtype")?.getattr("kind")?.extract::<String>()?;
        let shape: Vec<usize> = a.getattr("shape")?.extract()?;
        match kind.as_str() {
            "b" => {
                if shape != [n] {
                    return Err(err(
                        Kind::Input,
                        format!("a mask of simulators has shape ({n},), got {shape:?}"),
                    ));
                }
                let m: Vec<bool> = a.call_method0("tolist")?.extract()?;
                Ok((0..n).filter(|&i| m[i]).collect())
            }
            "i" | "u" if shape.len() <= 1 => {
                let v: Vec<i64> = a
                    .call_method1("reshape", (-1,))?
                    .call_method0("tolist")?
                    .extract()?;
                let mut out = Vec::with_capacity(v.len());
                for i in v {
                    let j = if i < 0 { i + n as i64 } else { i };
                    if !(0..n as i64).contains(&j) {
                        return Err(err(
                            Kind::Input,
                            format!("simulator index {i} is out of range for {n} simulators"),
                        ));
                    }
                    out.push(j as usize);
                }
                Ok(out)
            }
            _ => Err(err(
                Kind::InputType,
                format!(
                    "simulators are chosen by indices (integers) or a bool mask of shape ({n},), \
                     got dtype kind {kind:?} and shape {shape:?}"
                ),
            )),
        }
    }

    fn index(&self, i: i64) -> PyResult<usize> {
        let n = self.n() as i64;
        let j = if i < 0 { i + n } else { i };
        if (0..n).contains(&j) {
            Ok(j as usize)
        } else {
            Err(err(
                Kind::Input,
                format!("simulator index {i} is out of range for {n} simulators"),
            ))
        }
    }

    /// Writes the rows of `which` into the live arrays.
    fn publish(&self, py: Python<'_>, which: &[usize]) -> PyResult<()> {
        let obs = self.obs.bind(py);
        let mut o = obs
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("obs: {e}")))?;
        let o = o.as_slice_mut().expect("contiguous");
        let fig = self.figures.bind(py);
        let mut f = fig
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("figures: {e}")))?;
        let f = f.as_slice_mut().expect("contiguous");
        let term = self.terminated.bind(py);
        let mut t = term
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("terminated: {e}")))?;
        let t = t.as_slice_mut().expect("contiguous");
        for &i in which {
            let c = &self.cores[i];
            c.write(&mut o[i * N_OUT..(i + 1) * N_OUT]);
            f[i * 3..i * 3 + 3].copy_from_slice(&[
                c.figures.first_apex,
                c.figures.max_apex,
                c.figures.distance,
            ]);
            t[i] = c.ended;
        }
        Ok(())
    }
}

#[pymethods]
impl BatchSim {
    /// `BatchSim(n, params=None, reference=None, dt=0.01, threads=None)`:
    /// `params` a `Params` for all, a list of n, or a dict of columns
    /// (`{"mu": array of n}`) over the defaults.
    #[new]
    #[pyo3(signature = (n, params=None, reference=None, dt=0.01, threads=None))]
    fn new(
        py: Python<'_>,
        n: i64,
        params: Option<&Bound<'_, PyAny>>,
        reference: Option<&Bound<'_, PyAny>>,
        dt: f64,
        threads: Option<i64>,
    ) -> PyResult<BatchSim> {
        if !(1..=100_000_000).contains(&n) {
            return Err(err(
                Kind::Input,
                format!("n must be within [1, 100000000] simulators, got {n}"),
            ));
        }
        let n = n as usize;
        arrays::step_size(dt)?;
        let threads = check_threads(threads)?;
        let reference = crate::reference::parse(reference)?;
        let mut cfgs = configs(params, None, Some(n))?;
        for c in &mut cfgs {
            c.reference = reference.clone();
        }
        let cores = cfgs
            .iter()
            .enumerate()
            .map(|(i, c)| {
                Core::new(c.clone()).map_err(|e| err(Kind::Parameter, format!("params[{i}]: {e}")))
            })
            .collect::<PyResult<Vec<_>>>()?;
        let b = BatchSim {
            obs: PyArray2::zeros(py, [n, N_OUT], false).unbind(),
            figures: PyArray2::zeros(py, [n, 3], false).unbind(),
            terminated: PyArray1::from_vec(py, vec![false; n]).unbind(),
            cores,
            cfgs,
            dt,
            threads,
        };
        b.publish(py, &(0..n).collect::<Vec<_>>())?;
        Ok(b)
    }

    /// Number of simulators.
    fn __len__(&self) -> usize {
        self.n()
    }

    /// The observations, (n, len(OUTPUTS)) float64, updated in place by
    /// every step() and reset(): a live view (copy it to keep a step's).
    #[getter]
    fn obs<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.obs.bind(py).clone()
    }

    /// Per simulator, (n, 3): the first flight's apex, the highest apex
    /// (m; NaN before a flight) and the landed flights' distance (m). Live.
    #[getter]
    fn figures<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        self.figures.bind(py).clone()
    }

    /// Per simulator: its run has ended (contact_model = 0 at the first
    /// landing); such a simulator holds still until reset. Live.
    #[getter]
    fn terminated<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<bool>> {
        self.terminated.bind(py).clone()
    }

    #[getter]
    fn dt(&self) -> f64 {
        self.dt
    }

    /// Each simulator's action: "psi_dot_ref", "tau_cmd" or None.
    #[getter]
    fn action_names(&self) -> Vec<Option<&'static str>> {
        self.cores.iter().map(|c| c.action().name()).collect()
    }

    /// Sets each simulator's action (an (n,) array; `None` when they follow
    /// their reference) and advances all by `h` (default `dt`); returns
    /// `obs`. Arguments are checked before anything moves. Simulators whose
    /// run has ended hold still. If the model fails in some, those stay as
    /// they were before the step, the others advance, and
    /// `SimulationError` names them. `which` (indices or a bool mask)
    /// advances only those; the others hold still.
    #[pyo3(signature = (actions=None, h=None, which=None))]
    fn step<'py>(
        &mut self,
        py: Python<'py>,
        actions: Option<&Bound<'py, PyAny>>,
        h: Option<f64>,
        which: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let n = self.n();
        let active: Option<Vec<bool>> = match which.filter(|w| !w.is_none()) {
            Some(w) => {
                let mut m = vec![false; n];
                for i in self.indices(Some(w))? {
                    m[i] = true;
                }
                Some(m)
            }
            None => None,
        };
        let h = arrays::step_size(h.unwrap_or(self.dt))?;
        let acts: Option<Vec<f64>> = match actions.filter(|a| !a.is_none()) {
            Some(a) => Some(arrays::per_sim(a, n, "actions")?),
            None => None,
        };
        let takes = self.cores.iter().position(|c| c.action() != Action::None);
        match (&acts, takes) {
            (None, Some(i)) => {
                return Err(err(
                    Kind::Input,
                    format!(
                        "step() needs actions: simulator {i} takes `{}`",
                        self.cores[i].action().name().unwrap_or("")
                    ),
                ))
            }
            (Some(_), None) => {
                return Err(err(
                    Kind::Input,
                    "these simulators follow their reference: actions must be None",
                ))
            }
            _ => {}
        }
        let obs = self.obs.bind(py).clone();
        let fig = self.figures.bind(py).clone();
        let term = self.terminated.bind(py).clone();
        let mut o = obs
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("obs: {e}")))?;
        let mut f = fig
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("figures: {e}")))?;
        let mut t = term
            .try_readwrite()
            .map_err(|e| err(Kind::Input, format!("terminated: {e}")))?;
        let (o, f, t) = (
            o.as_slice_mut().expect("contiguous"),
            f.as_slice_mut().expect("contiguous"),
            t.as_slice_mut().expect("contiguous"),
        );
        let cores = &mut self.cores;
        let failed: Vec<(usize, String)> = install(py, self.threads, || {
            cores
                .par_iter_mut()
                .zip(o.par_chunks_mut(N_OUT))
                .zip(f.par_chunks_mut(3))
                .zip(t.par_iter_mut())
                .enumerate()
                .with_min_len(MIN_PER_TASK)
                .filter_map(|(i, (((c, o), f), t))| {
                    let a = acts.as_ref().map(|a| a[i]);
                    let r = if c.ended || active.as_ref().is_some_and(|m| !m[i]) {
                        Ok(())
                    } else {
                        c.step_caught(a, h)
                    };
                    c.write(o);
                    f.copy_from_slice(&[
                        c.figures.first_apex,
                        c.figures.max_apex,
                        c.figures.distance,
                    ]);
                    *t = c.ended;
                    match r {
                        Ok(()) | Err(StepFailure::Ended(_)) => None,
                        Err(e) => Some((i, failure_message(&e))),
                    }
                })
                .collect()
        })?;
        if let Some((i, m)) = failed.first() {
            let which: Vec<usize> = failed.iter().map(|(i, _)| *i).collect();
            return Err(err(
                Kind::Simulation,
                format!(
                    "{} of {n} simulators failed in this step ({which:?}); the first, {i}: {m}",
                    failed.len()
                ),
            ));
        }
        Ok(obs)
    }

    /// Puts the chosen simulators (None: all; indices or a bool mask) back
    /// at rest at t = 0, with new parameters if `params` is given (a
    /// `Params`, a list or a dict of columns, one per chosen simulator).
    /// Returns `obs`.
    #[pyo3(signature = (which=None, params=None))]
    fn reset<'py>(
        &mut self,
        py: Python<'py>,
        which: Option<&Bound<'py, PyAny>>,
        params: Option<&Bound<'py, PyAny>>,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let idx = self.indices(which)?;
        let reference = self.cfgs[0].reference.clone();
        let new_cfgs: Option<Vec<wheelbot::sim::Config>> = match params.filter(|p| !p.is_none()) {
            Some(p) => {
                let mut c = configs(Some(p), None, Some(idx.len()))?;
                for c in &mut c {
                    c.reference = reference.clone();
                }
                Some(c)
            }
            None => None,
        };
        let mut fresh = Vec::with_capacity(idx.len());
        for (k, &i) in idx.iter().enumerate() {
            let cfg = new_cfgs.as_ref().map_or(&self.cfgs[i], |c| &c[k]).clone();
            let core = Core::new(cfg.clone())
                .map_err(|e| err(Kind::Parameter, format!("params[{k}]: {e}")))?;
            fresh.push((i, cfg, core));
        }
        for (i, cfg, core) in fresh {
            self.cfgs[i] = cfg;
            self.cores[i] = core;
        }
        self.publish(py, &idx)?;
        Ok(self.obs.bind(py).clone())
    }

    /// Simulator `i`'s state (as `Sim.get_state()`: `Sim.from_state` reads it).
    fn get_state<'py>(&self, py: Python<'py>, i: i64) -> PyResult<Bound<'py, PyBytes>> {
        let i = self.index(i)?;
        Ok(PyBytes::new(py, &crate::state::encode(&self.cores[i])?))
    }

    /// Restores simulator `i` from a state of a simulator with its
    /// parameters and reference (a `Sim`'s or another of the batch's).
    fn set_state(&mut self, py: Python<'_>, i: i64, state: &[u8]) -> PyResult<()> {
        let i = self.index(i)?;
        let c = crate::state::decode(state)?;
        if c.stepper.config() != &self.cfgs[i] {
            return Err(err(
                Kind::State,
                format!("the state is of a simulator with other parameters or another reference than simulator {i}'s"),
            ));
        }
        self.cores[i] = c;
        self.publish(py, &[i])
    }

    /// Simulator `i`'s parameters.
    fn params(&self, i: i64) -> PyResult<crate::params::Params> {
        let i = self.index(i)?;
        let mut cfg = self.cfgs[i].clone();
        cfg.reference = wheelbot::control::Reference::Input;
        Ok(crate::params::Params { cfg })
    }

    /// Simulator `i` as a `Sim` of its own (a copy).
    fn sim(&self, i: i64) -> PyResult<crate::sim::Sim> {
        let i = self.index(i)?;
        Ok(crate::sim::Sim {
            core: self.cores[i].clone(),
            dt: self.dt,
        })
    }

    fn __repr__(&self) -> String {
        format!("BatchSim(n={}, dt={})", self.n(), self.dt)
    }
}
