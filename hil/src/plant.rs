//! The HIL plant: the real motor driver in place of the simulated motor.
//!
//! Each `advance(h)` sends the set-point of the control mode (velocity
//! mode: `psi_dot_ref` as ticks/s; torque mode: `tau / K_t` as the Iq
//! set-point), waits until the step's end on the wall clock, and reads the
//! driver's position, velocity and Iq estimates. Those are reported as
//! `psi`, `psi_dot`, `I_q` and `tau = K_t I_q`. The bodies stay defined:
//! the wheel–pendulum model is driven by the measured relative motion
//! (over each step `psi''` is the constant that takes the model's `psi'`
//! to the measured one: the simulation's own stepper in
//! `ControlMode::Relative`), and it gives the hoop, the centre of mass and
//! the contact forces. Lift-off, slip, landing impacts and bounces are
//! located on it exactly as in the simulation, with the contact model
//! the configuration names (the paper's ends the run at the first
//! landing; the full one goes on).
//!
//! Time is `i h` (counted, not summed: the reference switches on the step
//! it should), and the schedule is `start + i h` on CLOCK_MONOTONIC with
//! absolute sleeps. A step that wakes later than `max_lateness` behind
//! that schedule ends the run with the driver in IDLE: a loop that cannot
//! keep pace is not measuring what the model assumes.

use crate::clock;
use crate::driver::{Estimates, HilError, Tinymovr};
pub use crate::loop_stats::LoopStats;
use std::time::Duration;
use wheelbot::control::ControlMode;
use wheelbot::physics::Params;
use wheelbot::sim::{
    Advance, Config, InitialState, Inputs, Measured, Outputs, Plant, PlantError, Stepper,
};

/// Settings of the wall-clock loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct HilOptions {
    /// A step that wakes later than this behind its schedule ends the run
    /// (IDLE). `None`: half the driver's watchdog timeout as read back
    /// (49 ms for the default 100 ms): a loop that late is one more such
    /// stall away from the watchdog tripping. A run that compares with a
    /// simulation wants a tighter bound: the body model takes each measured
    /// change of `psi'` to have happened within its step, so a late step
    /// has held its set-point longer than the model assumes.
    pub max_lateness: Option<Duration>,
    /// Steps to reserve room for in the loop figures (no allocation while
    /// the run is within it).
    pub expected_steps: usize,
}

impl Default for HilOptions {
    fn default() -> Self {
        HilOptions {
            max_lateness: None,
            expected_steps: 8192,
        }
    }
}

pub use crate::driver::AT_REST_PSI_DOT;

/// Time as a count of steps: `base + n h`. A step of another size starts
/// a new count from the time reached (an FMU master's `t_{n+1} - t_n`
/// differs from `h` by rounding only, which is the same step).
#[derive(Debug, Clone, Copy, PartialEq)]
struct StepClock {
    base: f64,
    h: f64,
    n: u64,
}

impl StepClock {
    fn time(&self) -> f64 {
        self.base + self.n as f64 * self.h
    }

    /// The time after one more step of `h`.
    fn after(&self, h: f64) -> StepClock {
        let same = (h - self.h).abs() <= 1e-9 * h.abs().max(self.h.abs());
        if same {
            StepClock {
                n: self.n + 1,
                ..*self
            }
        } else {
            StepClock {
                base: self.time(),
                h,
                n: 1,
            }
        }
    }
}

pub struct HilPlant {
    driver: Tinymovr,
    cfg: Config,
    inputs: Inputs,
    clock: StepClock,
    /// CLOCK_MONOTONIC (ns) of t = 0: the first `advance`.
    start: Option<u64>,
    opts: HilOptions,
    max_lateness: Duration,
    /// The bodies, driven by the measured relative motion.
    model: Stepper,
    meas: Estimates,
    /// The `psi_dot_ref` input over the last step (what the simulation
    /// calls its held input: the reference `Input` reports it).
    held_psi_dot_ref: f64,
    terminated: bool,
    pub stats: LoopStats,
    /// CLOCK_MONOTONIC (ns) of the last measurement round's start and end.
    last_round: (u64, u64),
    /// The largest relative acceleration a measurement may show
    /// ([`crate::consistency`]).
    max_accel: f64,
}

impl HilPlant {
    /// `driver` must be connected (in closed loop). The robot starts at
    /// rest with the pendulum where the encoder says it is.
    pub fn new(driver: Tinymovr, cfg: Config) -> Result<HilPlant, HilError> {
        HilPlant::with_options(driver, cfg, HilOptions::default())
    }

    pub fn with_options(
        mut driver: Tinymovr,
        cfg: Config,
        opts: HilOptions,
    ) -> Result<HilPlant, HilError> {
        if let Err(e) = cfg.validate() {
            return Err(driver.abort(HilError::BadOption(format!("parameters: {e}"))));
        }
        if cfg.control == ControlMode::Relative {
            return Err(driver.abort(HilError::BadOption(
                "the driver takes a velocity or a torque command, not a prescribed motion".into(),
            )));
        }
        let max_lateness = opts.max_lateness.unwrap_or(driver.limits().watchdog / 2);
        if max_lateness.is_zero() {
            return Err(driver.abort(HilError::BadOption("max_lateness must be positive".into())));
        }
        let round_start = clock::now_ns();
        let meas = driver.measure()?;
        let last_round = (round_start, clock::now_ns());
        let max_accel =
            crate::consistency::max_acceleration(&cfg.params, f64::from(driver.limits().current));
        // The body model starts at rest: a pendulum already turning would
        // show it, at the first step, an acceleration that did not happen.
        // (Connect checked it before writing anything; this is in closed
        // loop, after the settings: the message says IDLE was sent.)
        if meas.psi_dot.abs() > AT_REST_PSI_DOT {
            return Err(driver.abort(HilError::NotAtRest {
                psi_dot: meas.psi_dot,
            }));
        }
        let body = Config {
            control: ControlMode::Relative,
            ..cfg.clone()
        };
        let at_rest = InitialState {
            theta: meas.psi,
            ..InitialState::default()
        };
        let model = match Stepper::with_initial(body, Inputs::default(), at_rest) {
            Ok(m) => m,
            Err(e) => return Err(driver.abort(HilError::BadOption(format!("body model: {e}")))),
        };
        Ok(HilPlant {
            driver,
            cfg,
            inputs: Inputs::default(),
            clock: StepClock {
                base: 0.0,
                h: 0.0,
                n: 0,
            },
            start: None,
            opts,
            max_lateness,
            model,
            meas,
            held_psi_dot_ref: 0.0,
            terminated: false,
            stats: LoopStats::with_capacity(opts.expected_steps),
            last_round,
            max_accel,
        })
    }

    pub fn driver(&mut self) -> &mut Tinymovr {
        &mut self.driver
    }

    pub fn options(&self) -> HilOptions {
        self.opts
    }

    /// The lateness bound in force.
    pub fn max_lateness(&self) -> Duration {
        self.max_lateness
    }

    fn params(&self) -> &Params {
        &self.cfg.params
    }

    /// Moves the bodies to `t` with `psi''` = `psi_dd` (the model's clock
    /// follows the plant's count of steps, not a sum of them).
    fn integrate(&mut self, t: f64, psi_dd: f64) -> Result<(), PlantError> {
        let inputs = Inputs {
            psi_ddot: psi_dd,
            ..Inputs::default()
        };
        self.model.set_inputs(inputs)?;
        let a = self.model.advance(t - self.model.time())?;
        if !a.complete {
            return Err(PlantError::Hardware(format!(
                "the body model ran out of steps at t = {} s (max_steps)",
                a.time
            )));
        }
        self.terminated = a.terminated;
        Ok(())
    }

    /// A measurement that cannot follow the previous one is a fault (IDLE).
    fn check_consistent(&mut self, m: &Estimates, round: (u64, u64)) -> Result<(), HilError> {
        use crate::consistency::{check, Sample};
        let secs = |ns: u64| ns as f64 * 1e-9;
        let t_lo = secs(round.0.saturating_sub(self.last_round.1));
        let t_hi = secs(round.1.saturating_sub(self.last_round.0));
        let (a, b) = (
            Sample {
                psi: self.meas.psi,
                psi_dot: self.meas.psi_dot,
            },
            Sample {
                psi: m.psi,
                psi_dot: m.psi_dot,
            },
        );
        match check(a, b, t_lo, t_hi, self.max_accel) {
            Ok(()) => Ok(()),
            Err(why) => Err(self.driver.abort(HilError::BadMeasurement {
                endpoint: crate::tinymovr::spec::def(crate::tinymovr::spec::Ep::VelEstimate).name,
                value: crate::driver::rad_to_ticks(m.psi_dot),
                why: format!("inconsistent with the position and the previous reading: {why}"),
            })),
        }
    }

    fn hw(e: HilError) -> PlantError {
        PlantError::Hardware(e.to_string())
    }
}

impl Plant for HilPlant {
    fn set_inputs(&mut self, inputs: Inputs) -> Result<(), PlantError> {
        if !(inputs.psi_dot_ref.is_finite() && inputs.tau_cmd.is_finite()) {
            return Err(PlantError::Hardware("inputs must be finite".into()));
        }
        self.inputs = inputs;
        Ok(())
    }

    fn advance(&mut self, h: f64) -> Result<Advance, PlantError> {
        let t = self.clock.time();
        if self.terminated {
            return Err(PlantError::Step(wheelbot::sim::StepError::Terminated(t)));
        }
        if !(h.is_finite() && h > 0.0) {
            return Err(PlantError::Step(wheelbot::sim::StepError::BadStepSize(h)));
        }
        let next = self.clock.after(h);
        let start = *self.start.get_or_insert_with(clock::now_ns);
        let step_start = start + clock::secs_to_ns(t);
        let deadline = start + clock::secs_to_ns(next.time());
        // The set-point, held over the step, from the reference at i h.
        let p = *self.params();
        let (seg, _) = self.cfg.reference.segment(t, self.inputs.psi_dot_ref);
        let (psi_dot_ref, iq) = match self.cfg.control {
            // The driver runs its own velocity loop on the set-point.
            ControlMode::Proportional | ControlMode::Velocity => (seg.at(t), 0.0),
            ControlMode::Torque => (
                0.0,
                self.inputs.tau_cmd.clamp(-p.tau_max, p.tau_max) / p.k_t,
            ),
            // Refused in `with_options`: the driver runs velocity or current.
            ControlMode::Relative => (0.0, 0.0),
        };
        let sent = clock::now_ns();
        self.driver.command(psi_dot_ref, iq).map_err(Self::hw)?;
        // Keep wall-clock pace: the measurement belongs to the step's end.
        clock::sleep_until_ns(deadline);
        let woke = clock::now_ns();
        let late = Duration::from_nanos(woke.saturating_sub(deadline));
        if late > self.max_lateness {
            // The step that ends the run counts in the figures too.
            self.stats.record(
                late,
                Duration::from_nanos(sent.saturating_sub(step_start)),
                Duration::ZERO,
                Duration::from_secs_f64(h),
            );
            let e = HilError::FellBehind {
                time: next.time(),
                late,
                bound: self.max_lateness,
            };
            return Err(Self::hw(self.driver.abort(e)));
        }
        let round_start = clock::now_ns();
        let m = self.driver.measure().map_err(Self::hw)?;
        let round = (round_start, clock::now_ns());
        self.check_consistent(&m, round).map_err(Self::hw)?;
        self.last_round = round;
        let psi_dd = (m.psi_dot - self.model.outputs().psi_dot) / h;
        if let Err(e) = self.integrate(next.time(), psi_dd) {
            // The bodies cannot go on: neither may the motor.
            self.driver.close();
            return Err(e);
        }
        self.meas = m;
        self.clock = next;
        self.held_psi_dot_ref = self.inputs.psi_dot_ref;
        self.stats.record(
            late,
            Duration::from_nanos(sent.saturating_sub(step_start)),
            Duration::from_nanos(clock::now_ns().saturating_sub(woke)),
            Duration::from_secs_f64(h),
        );
        if self.terminated {
            self.driver.close();
        }
        Ok(Advance {
            time: self.clock.time(),
            terminated: self.terminated,
            complete: true,
        })
    }

    fn outputs(&self) -> Outputs {
        let p = self.params();
        let mut o = self.model.outputs();
        let t = self.clock.time();
        o.time = t;
        // The simulation's meaning of the name (`Outputs::psi_dot_target`,
        // "the reference the controller tracks at this instant"): the
        // reference at the output's time, i.e. the set-point the next step
        // sends; the driver followed the previous one, sent at t - h,
        // during the step that ends here.
        o.psi_dot_target = match self.cfg.control {
            ControlMode::Proportional | ControlMode::Velocity => {
                self.cfg.reference.value(t, self.held_psi_dot_ref)
            }
            ControlMode::Torque | ControlMode::Relative => 0.0,
        };
        // The motor's outputs are what the driver measured.
        o.psi = self.meas.psi;
        o.psi_dot = self.meas.psi_dot;
        o.i_q = self.meas.iq;
        o.tau = p.k_t * self.meas.iq;
        o
    }

    fn time(&self) -> f64 {
        self.clock.time()
    }

    fn terminated(&self) -> bool {
        self.terminated
    }

    fn measured(&self) -> Measured {
        Measured { motor: true }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn time_is_counted_not_summed() {
        let mut c = StepClock {
            base: 0.0,
            h: 0.0,
            n: 0,
        };
        let (mut summed, h) = (0.0, 5e-3);
        for _ in 0..1000 {
            c = c.after(h);
            summed += h;
        }
        // Summing 5 ms a thousand times falls short of 5 s; counting does not.
        assert!(summed < 5.0);
        assert_eq!(c.time(), 5.0);
        // A master's t_{n+1} - t_n, off by rounding: the same step.
        c = c.after(5.005 - 5.0);
        assert_eq!((c.n, c.h), (1001, h));
        // Another step size counts on from the time reached.
        c = c.after(1e-3);
        assert_eq!((c.base, c.n), (5.005, 1));
    }
}
