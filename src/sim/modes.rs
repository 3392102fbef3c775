//! The discrete modes of the hybrid system, their switching functions, and
//! what happens at each switch: lift-off, landing (the paper's end of the
//! run, or an impact with friction and restitution), the stick–slip
//! transitions, and the controller's saturation. The equations are in
//! `physics`; their derivation in `docs/src/contact.md`.

use super::config::ContactModel;
use super::events::{EventKind, StepError};
use super::stepper::{At, Stepper, PENETRATION_LIMIT};
use crate::control::{ControlMode, Saturation, Segment};
use crate::physics::dynamics::{self, ix};
use crate::physics::{impact, Contact, State};
use serde::{Deserialize, Serialize};

/// While slipping, the normal force's denominator (`slip_denominator`)
/// must stay above this: at zero the rigid contact problem has no unique
/// solution (Painlevé), and near it the normal force grows without bound.
pub const PAINLEVE_MARGIN: f64 = 1e-6;
/// Most switching functions a mode watches at once (contact 3, saturation 2).
pub(super) const MAX_SWITCHES: usize = 5;

#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) struct Mode {
    pub contact: Contact,
    pub sat: Saturation,
    /// Velocity mode: the current the driver holds over this 50 µs period
    /// (A); a discrete state like the others (0 in the other modes).
    pub iq: f64,
}

/// A switching function's name: positive while its mode holds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) enum Switch {
    Liftoff,
    Landing,
    Apex,
    SatUp,
    SatLo,
    SatExit,
    /// Rolling: the friction needed, `lambda_1`, stays below `mu lambda_2`
    /// (slip would start forward) / above `−mu lambda_2` (backward).
    SlipForward,
    SlipBackward,
    /// Slipping: the contact point keeps moving in the slip direction.
    SlipEnd,
    /// Slipping: the normal force stays determined.
    Painleve,
}

impl Stepper {
    fn full(&self) -> bool {
        self.cfg.contact == ContactModel::Full
    }

    pub(super) fn switches(&self, mode: Mode) -> ([Switch; MAX_SWITCHES], usize) {
        let mut out = [Switch::Liftoff; MAX_SWITCHES];
        let mut n = 0;
        let mut push = |s| {
            out[n] = s;
            n += 1;
        };
        match mode.contact {
            Contact::Rolling => {
                push(Switch::Liftoff);
                if self.full() {
                    push(Switch::SlipForward);
                    push(Switch::SlipBackward);
                }
            }
            Contact::Slipping { .. } => {
                push(Switch::Liftoff);
                push(Switch::SlipEnd);
                push(Switch::Painleve);
            }
            Contact::Flight => {
                push(Switch::Landing);
                push(Switch::Apex);
            }
        }
        if self.cfg.control == ControlMode::Proportional {
            match mode.sat {
                Saturation::Free => {
                    push(Switch::SatUp);
                    push(Switch::SatLo);
                }
                _ => push(Switch::SatExit),
            }
        }
        (out, n)
    }

    /// Switching function: positive while the mode holds.
    #[inline]
    pub(super) fn switch_value(
        &self,
        sw: Switch,
        mode: Mode,
        seg: Segment,
        t: f64,
        y: &State,
    ) -> f64 {
        let p = &self.cfg.params;
        let tmax = p.tau_max;
        match sw {
            Switch::Liftoff => {
                let tau = self.torque(mode, seg, t, y);
                match mode.contact {
                    Contact::Slipping { .. } => {
                        dynamics::slipping(p, y, tau, mode.contact.sigma()).lambda_2
                    }
                    _ if self.full() => dynamics::rolling(p, y, tau).lambda_2,
                    _ => {
                        // Paper: the normal force vanishes *and* the centre
                        // of mass moves up. max(.,.) <= 0 exactly when both hold.
                        let l2 = dynamics::rolling(p, y, tau).lambda_2;
                        let (_, vyc) = dynamics::com_velocity(p, y);
                        l2.max(-vyc)
                    }
                }
            }
            Switch::SlipForward | Switch::SlipBackward => {
                let tau = self.torque(mode, seg, t, y);
                let a = dynamics::rolling(p, y, tau);
                let side = if sw == Switch::SlipForward { -1.0 } else { 1.0 };
                p.mu * a.lambda_2 + side * a.lambda_1
            }
            // Shifted by the velocity that counts as zero: a slip that starts
            // at v_c = 0 (at a time event) and turns back at once crosses
            // this from above, where the unshifted function would start at
            // zero and never be seen to cross.
            Switch::SlipEnd => {
                mode.contact.sigma() * dynamics::contact_velocity(p, y) + slip_zero(p, y)
            }
            Switch::Painleve => {
                dynamics::slip_denominator(p, y, mode.contact.sigma()) - PAINLEVE_MARGIN
            }
            Switch::Landing => self.landing_value(y),
            Switch::Apex => y[ix::Y_D],
            Switch::SatUp | Switch::SatLo | Switch::SatExit => {
                sat_value(sw, mode, tmax, self.demand(seg, t, y))
            }
        }
    }

    /// The landing's switching function: the hoop centre's height, less
    /// the dip a no-slip lift-off may start with before the hoop has risen.
    #[inline]
    fn landing_value(&self, y: &State) -> f64 {
        if self.cur.risen {
            y[ix::Y]
        } else {
            y[ix::Y] + PENETRATION_LIMIT * self.cfg.params.r
        }
    }

    /// The switching functions `sws` at one point: each the value
    /// [`Self::switch_value`] gives (bit for bit: the same operations), but
    /// with `sin θ`, the demand, the torque and the contact forces (what
    /// the lift-off, both slip onsets and the Painlevé check need, and the
    /// costly part) computed once for all of them. The event search
    /// samples every function at the same points, so this is what it calls;
    /// `known` is [`Stepper::at`] at this point when the caller has it.
    #[inline]
    pub(super) fn switch_values(
        &self,
        sws: &[Switch],
        mode: Mode,
        seg: Segment,
        t: f64,
        y: &State,
        known: Option<At>,
    ) -> [f64; MAX_SWITCHES] {
        let p = &self.cfg.params;
        let mut out = [0.0; MAX_SWITCHES];
        if mode.contact == Contact::Flight {
            // Nothing here reads the contact forces (there are none).
            for (v, &sw) in out.iter_mut().zip(sws) {
                *v = match sw {
                    Switch::Landing => self.landing_value(y),
                    Switch::Apex => y[ix::Y_D],
                    Switch::SatUp | Switch::SatLo | Switch::SatExit => {
                        sat_value(sw, mode, p.tau_max, self.demand(seg, t, y))
                    }
                    _ => self.switch_value(sw, mode, seg, t, y),
                };
            }
            return out;
        }
        let at = known.unwrap_or_else(|| self.at(mode, seg, t, y));
        let sigma = mode.contact.sigma();
        for (v, &sw) in out.iter_mut().zip(sws) {
            *v = match sw {
                Switch::Liftoff => match mode.contact {
                    Contact::Rolling if !self.full() => {
                        let (_, vyc) = dynamics::com_velocity_sc(p, y, at.sin, at.cos);
                        at.accel.lambda_2.max(-vyc)
                    }
                    _ => at.accel.lambda_2,
                },
                Switch::SlipForward => p.mu * at.accel.lambda_2 - at.accel.lambda_1,
                Switch::SlipBackward => p.mu * at.accel.lambda_2 + at.accel.lambda_1,
                Switch::Painleve => {
                    dynamics::slip_denominator_sc(p, at.sin, at.cos, sigma) - PAINLEVE_MARGIN
                }
                Switch::SatUp | Switch::SatLo | Switch::SatExit => {
                    sat_value(sw, mode, p.tau_max, at.demand)
                }
                _ => self.switch_value(sw, mode, seg, t, y),
            };
        }
        out
    }

    /// Re-derives the discrete mode at `cur` from the state and the current
    /// segment (after a breakpoint, a restart or an event): saturation from
    /// the demanded torque, then the contact (see [`Self::settle_contact`]).
    pub(super) fn settle_mode(&mut self) -> Result<(), StepError> {
        let (seg, _) = self.segment(self.cur.t);
        let u = self.demand(seg, self.cur.t, &self.cur.y);
        self.cur.mode.sat = Saturation::of(u, self.cfg.params.tau_max);
        self.settle_contact(seg, false)?;
        self.cur.f = self.rhs(self.cur.mode, seg, self.cur.t, &self.cur.y);
        self.stats.rhs_evals += 1;
        Ok(())
    }

    /// Makes the contact mode one the state and the torque allow, now: a
    /// time event (a torque step at a breakpoint or an input change) can
    /// take the friction out of its cone or the normal force below zero
    /// at once. Rolling may give way to slipping, either to flight.
    fn settle_contact(&mut self, seg: Segment, at_rest: bool) -> Result<(), StepError> {
        for _ in 0..3 {
            let mode = self.cur.mode;
            let (t, y) = (self.cur.t, self.cur.y);
            match mode.contact {
                Contact::Flight => return Ok(()),
                Contact::Rolling => {
                    if self.switch_value(Switch::Liftoff, mode, seg, t, &y) <= 0.0 {
                        self.lift_off();
                    } else if self.full() && self.cfg.params.mu == 0.0 {
                        // A frictionless floor holds no rolling: the stick
                        // cone is the single point lambda_1 = 0, whose
                        // switching functions start at zero and would never
                        // be seen to cross it. The hoop slides from the
                        // start (which way only names the mode: the
                        // friction is zero both ways).
                        let tau = self.torque(mode, seg, t, &y);
                        let forward = dynamics::rolling(&self.cfg.params, &y, tau).lambda_1 >= 0.0;
                        self.start_slip(forward, seg)?;
                    } else if self.full()
                        && self.switch_value(Switch::SlipForward, mode, seg, t, &y) < 0.0
                    {
                        self.start_slip(true, seg)?;
                    } else if self.full()
                        && self.switch_value(Switch::SlipBackward, mode, seg, t, &y) < 0.0
                    {
                        self.start_slip(false, seg)?;
                    } else {
                        return Ok(());
                    }
                }
                Contact::Slipping { .. } => {
                    if self.switch_value(Switch::Painleve, mode, seg, t, &y) <= 0.0 {
                        return Err(self.painleve());
                    }
                    if self.switch_value(Switch::Liftoff, mode, seg, t, &y) <= 0.0 {
                        self.lift_off();
                    } else if let Some(forward) = self.slides_against(mode).filter(|_| !at_rest) {
                        // The contact point moves against the slip's
                        // direction: a crossing of v_c = 0 went unseen
                        // (a tangency between samples). The slip goes the
                        // way the point moves.
                        self.cur.mode.contact = Contact::Slipping { forward };
                        self.reverse_slip();
                    } else if !self.slip_direction_holds(mode, seg, at_rest) {
                        // A new torque (a time event) can turn the contact
                        // point back the instant it started to slide, when
                        // its velocity is still zero: the slip-end switch
                        // starts at zero there and would not see it.
                        self.end_slip(seg)?;
                        let mode = self.cur.mode;
                        if matches!(mode.contact, Contact::Slipping { .. })
                            && !self.slip_direction_holds(mode, seg, at_rest)
                        {
                            return Err(StepError::Contact {
                                what: "the contact point can slide neither way and rolling needs \
                                       more friction than mu gives: the rigid contact problem has \
                                       no solution here"
                                    .into(),
                                t: self.cur.t,
                            });
                        }
                    } else {
                        return Ok(());
                    }
                }
            }
        }
        Ok(())
    }

    /// While slipping: `Some(direction of motion)` if the contact point
    /// clearly moves against the slip direction (more than rounding).
    fn slides_against(&self, mode: Mode) -> Option<bool> {
        let p = &self.cfg.params;
        let y = &self.cur.y;
        let v_c = dynamics::contact_velocity(p, y);
        (mode.contact.sigma() * v_c < -at_rest(p, y)).then_some(v_c > 0.0)
    }

    /// The slip direction agrees with the contact point's motion: it
    /// moves that way, or it is at rest (to rounding) and accelerates that
    /// way.
    fn slip_direction_holds(&self, mode: Mode, seg: Segment, at_rest_now: bool) -> bool {
        let p = &self.cfg.params;
        let y = &self.cur.y;
        let sigma = mode.contact.sigma();
        let v = sigma * dynamics::contact_velocity(p, y);
        let tiny = at_rest(p, y);
        if !at_rest_now {
            if v > tiny {
                return true;
            }
            if v < -tiny {
                return false;
            }
        }
        let tau = self.torque(mode, seg, self.cur.t, y);
        let a = dynamics::slipping(p, y, tau, sigma);
        // At a slip start located on the dense output the contact point's
        // acceleration passes through zero (the friction needed is on the
        // cone's edge): only a clearly opposite one is a contradiction.
        let a_c = a.x_dd - p.r * a.phi_dd;
        let scale_a = p.g + a.x_dd.abs() + p.r * a.phi_dd.abs();
        sigma * a_c >= -1e-8 * scale_a
    }

    fn painleve(&self) -> StepError {
        let p = &self.cfg.params;
        StepError::Contact {
            what: format!(
                "Painlevé's paradox: slipping with mu = {} at theta = {:.6} rad, the normal \
                 force of the rigid contact has no unique solution (1 + (m_p/m_o)(sin²θ + mu \
                 sigma sinθ cosθ) <= 0); lower mu or change the masses",
                p.mu,
                self.cur.y[ix::THETA]
            ),
            t: self.cur.t,
        }
    }

    pub(super) fn lift_off(&mut self) {
        let r = self.cfg.params.r;
        if self.cur.mode.contact == Contact::Rolling {
            // Velocities are continuous at lift-off: the rolling constraint's.
            self.cur.y[ix::X_D] = r * self.cur.y[ix::PHI_D];
        }
        self.cur.mode.contact = Contact::Flight;
        self.cur.risen = false;
        self.cur.counters.jumps += 1;
        self.cur.y[ix::Y_D] = 0.0;
        self.cur.y[ix::Y] = 0.0;
        self.record(EventKind::Liftoff);
    }

    /// Rolling gives way to slipping in the direction of the friction that
    /// was needed. The contact point starts from rest relative to the
    /// ground, so it must then accelerate that way (else the contact
    /// problem is inconsistent, which Coulomb friction rules out unless
    /// it is Painlevé's case).
    fn start_slip(&mut self, forward: bool, seg: Segment) -> Result<(), StepError> {
        self.cur.mode.contact = Contact::Slipping { forward };
        let mode = self.cur.mode;
        if self.switch_value(Switch::Painleve, mode, seg, self.cur.t, &self.cur.y) <= 0.0 {
            return Err(self.painleve());
        }
        self.record(EventKind::SlipStart);
        Ok(())
    }

    /// The contact point stopped while slipping: it sticks if the friction
    /// rolling needs is inside the cone, else it slides the way that
    /// friction points.
    fn end_slip(&mut self, seg: Segment) -> Result<(), StepError> {
        let p = self.cfg.params;
        let rolling = Mode {
            contact: Contact::Rolling,
            ..self.cur.mode
        };
        let tau = self.torque(rolling, seg, self.cur.t, &self.cur.y);
        let a = dynamics::rolling(&p, &self.cur.y, tau);
        if a.lambda_1.abs() <= p.mu * a.lambda_2 {
            self.cur.mode.contact = Contact::Rolling;
            self.come_to_rest();
            self.record(EventKind::Stick);
            return Ok(());
        }
        let forward = a.lambda_1 > 0.0;
        let was = self.cur.mode.contact;
        self.cur.mode.contact = Contact::Slipping { forward };
        if self.cur.mode.contact != was {
            self.reverse_slip();
        }
        Ok(())
    }

    /// Rolling begins: the contact point's velocity left at the located
    /// root (about `slip_zero`) is removed by the friction impulse that
    /// brings it to rest, not by setting `x'` alone, which would change the
    /// whole body's momentum and its energy by about `m x' δv` (1e-9 J, seen
    /// as steps of the energy balance at every stick). The impulse
    /// `P = −W⁻¹ v` dissipates `½ vᵀ W⁻¹ v = −½ P·v` (about 1e-18 J),
    /// booked as friction.
    fn come_to_rest(&mut self) {
        let p = self.cfg.params;
        let y = self.cur.y;
        let w = impact::inverse_mass(&p, &y);
        let (v_t, v_n) = (dynamics::contact_velocity(&p, &y), y[ix::Y_D]);
        let det = w.tt * w.nn - w.tn * w.tn;
        let p_t = (-v_t * w.nn + v_n * w.tn) / det;
        let p_n = (-v_n * w.tt + v_t * w.tn) / det;
        let mut y1 = impact::apply_impulse(&p, &y, p_t, p_n);
        // At rest exactly, as rolling requires (the impulse gives it to
        // rounding).
        y1[ix::X_D] = p.r * y1[ix::PHI_D];
        y1[ix::Y_D] = 0.0;
        y1[ix::FRICTION] += (-0.5 * (p_t * v_t + p_n * v_n)).max(0.0);
        self.cur.y = y1;
    }

    /// The slip has just changed direction: its slip-end function is a new
    /// one (the other sign of `v_c`), which starts well away from its root,
    /// so the exemption of the event just located must not carry over to
    /// it (it hid the crossing when the contact point turned back at once).
    fn reverse_slip(&mut self) {
        self.cur.just = None;
        self.record(EventKind::SlipReversal);
    }

    /// The hoop reaches the ground. The paper's model ends the run here;
    /// the full model applies the impact law and goes on: a bounce if the
    /// rebound is faster than `v_bounce`, else contact, rolling or
    /// slipping as the impact leaves the contact point.
    fn land(&mut self) -> Result<(), StepError> {
        self.cur.counters.landings += 1;
        self.record(EventKind::Landing);
        if !self.full() {
            self.cur.ended = true;
            return Ok(());
        }
        let p = self.cfg.params;
        let y = self.cur.y;
        let w = impact::inverse_mass(&p, &y);
        let v_t = dynamics::contact_velocity(&p, &y);
        let r =
            impact::impact(w, v_t, y[ix::Y_D], p.mu, p.e_n).map_err(|e| StepError::Contact {
                what: e.to_string(),
                t: self.cur.t,
            })?;
        let bounce = r.v_n > p.v_bounce;
        // Too slow to fly: the impact is completed as a plastic one
        // (e_n = 0, compression only), so the normal velocity ends at zero
        // through the impulse itself and every velocity stays consistent
        // with it (zeroing y' alone would leave the pendulum's share and
        // could create energy).
        let r = if bounce {
            r
        } else {
            impact::impact(w, v_t, y[ix::Y_D], p.mu, 0.0).map_err(|e| StepError::Contact {
                what: e.to_string(),
                t: self.cur.t,
            })?
        };
        let mut y1 = impact::apply_impulse(&p, &y, r.p_t, r.p_n);
        y1[ix::Y] = 0.0;
        let kind = if bounce {
            self.cur.mode.contact = Contact::Flight;
            // The rebound leaves upward at v_n > v_bounce > 0: the hoop is
            // above the ground from the first instant (unlike a no-slip
            // lift-off, whose flight can start with a dip), so the landing
            // is y = 0 from here.
            self.cur.risen = true;
            self.cur.counters.jumps += 1;
            EventKind::Bounce
        } else {
            // v_n is zero to rounding after the plastic impact: make it so.
            y1[ix::Y_D] = 0.0;
            self.cur.mode.contact = if r.stuck_at_end {
                y1[ix::X_D] = p.r * y1[ix::PHI_D];
                Contact::Rolling
            } else {
                Contact::Slipping {
                    forward: r.v_t > 0.0,
                }
            };
            EventKind::Touchdown
        };
        // The loss is the kinetic energy taken (the configuration does not
        // change, so neither does the potential energy). Never negative:
        // the impact law cannot create energy, and a rounding-level gain
        // is not a loss.
        let loss = dynamics::energy(&p, &y) - dynamics::energy(&p, &y1);
        self.cur.counters.impact_loss += loss.max(0.0);
        self.cur.y = y1;
        // The impulse changed the rates, so the controller's demand jumped:
        // its saturation must be decided again (the torque limit holds
        // through an impact).
        let (seg, _) = self.segment(self.cur.t);
        let u = self.demand(seg, self.cur.t, &self.cur.y);
        self.cur.mode.sat = Saturation::of(u, p.tau_max);
        self.record(kind);
        Ok(())
    }

    pub(super) fn apply_switch(&mut self, sw: Switch) -> Result<(), StepError> {
        self.cur.just = Some(sw);
        let contact_before = self.cur.mode.contact;
        let (seg, _) = self.segment(self.cur.t);
        match sw {
            Switch::Liftoff => self.lift_off(),
            Switch::Landing => self.land()?,
            Switch::Apex => {
                // A located apex above the ground proves the hoop has risen
                // even when a whole low hop falls inside one step, where
                // the step-end samples can miss it.
                if self.cur.y[ix::Y] > 0.0 {
                    self.cur.risen = true;
                }
                self.record(EventKind::Apex)
            }
            Switch::SatUp => self.cur.mode.sat = Saturation::Upper,
            Switch::SatLo => self.cur.mode.sat = Saturation::Lower,
            Switch::SatExit => self.cur.mode.sat = Saturation::Free,
            Switch::SlipForward => self.start_slip(true, seg)?,
            Switch::SlipBackward => self.start_slip(false, seg)?,
            Switch::SlipEnd => self.end_slip(seg)?,
            Switch::Painleve => return Err(self.painleve()),
        }
        if !self.cur.ended {
            // A torque change (saturation), a new contact mode or an
            // impact can itself change the contact at once. At a slip's
            // end the contact point is at rest by construction, to the
            // root's accuracy: which way it slides next is the forces'
            // call (`end_slip`), not that of its leftover speed.
            self.settle_contact(seg, sw == Switch::SlipEnd)?;
        }
        // A contact switch that came back to the contact it left (a slip
        // start located a hair before its root, whose slip the forces then
        // refused: it sticks again) has not used up its root: the crossing
        // is still ahead, and exempting the switch would hide it (the hoop
        // rolled on outside the friction cone).
        let contact_switch = matches!(
            sw,
            Switch::Liftoff | Switch::SlipForward | Switch::SlipBackward | Switch::SlipEnd
        );
        if contact_switch && self.cur.mode.contact == contact_before {
            self.cur.just = None;
        }
        self.cur.f = self.rhs(self.cur.mode, seg, self.cur.t, &self.cur.y);
        self.stats.rhs_evals += 1;
        Ok(())
    }
}

/// A saturation switch's value for the controller's demand `u`.
#[inline]
fn sat_value(sw: Switch, mode: Mode, tmax: f64, u: f64) -> f64 {
    match sw {
        Switch::SatUp => tmax - u,
        Switch::SatLo => tmax + u,
        _ => mode.sat.margin(u, tmax),
    }
}

/// The contact-point velocity that counts as zero (m/s): slip-end roots are
/// located to rounding, not to zero, and a nanometre per second of sliding
/// is below anything the model resolves.
#[inline]
fn slip_zero(p: &crate::physics::Params, y: &State) -> f64 {
    1e-9 + 1e-12 * (y[ix::X_D].abs() + p.r * y[ix::PHI_D].abs())
}

/// A contact point this slow is at rest for deciding which way it slides.
/// A slip-end event is located where `|v_c|` is `slip_zero` (to rounding),
/// so the point stands at about that speed just after it: judging its
/// direction by that speed (instead of by the friction it needs) turned a
/// reversal straight back.
#[inline]
fn at_rest(p: &crate::physics::Params, y: &State) -> f64 {
    2.0 * slip_zero(p, y)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::ControlMode;
    use crate::control::{Profile, Reference};
    use crate::physics::flight_arc::{ArcTorque, FlightArc};
    use crate::sim::{Config, EventKind};

    /// The event search samples an exact flight arc for only the
    /// components the flight's switching functions read: every one of them
    /// gives on that partial state what it gives on the whole state.
    #[test]
    fn the_flight_s_switching_functions_read_only_the_sampled_components() {
        let cfg = Config {
            reference: Reference::Profile(Profile::VerticalJump),
            ..Config::default()
        };
        let mut st = Stepper::new(cfg).unwrap();
        let events = st.run_until(5.4, 1e-3).unwrap();
        assert!(events.iter().any(|e| e.kind == EventKind::Liftoff));
        let p = st.cfg.params;
        let mut checked = 0;
        for sat in [Saturation::Free, Saturation::Upper, Saturation::Lower] {
            let mode = Mode {
                contact: Contact::Flight,
                sat,
                iq: 0.0,
            };
            let (seg, _) = st.segment(st.cur.t);
            let y0 = st.cur.y;
            let arc = FlightArc::new(st.cur.t, 0.05, y0, ArcTorque::proportional(&p, 0.2, seg.b));
            let fast = arc.prepare(&p);
            for k in 0..10 {
                let t = st.cur.t + 0.005 * k as f64;
                let whole = arc.eval(&p, t);
                // A base state unlike the sampled one in every other component.
                let base = whole.map(|x| -3.0 * x + 1.0);
                let partial = fast.sample(t).into_state(&base);
                let (sws, n) = st.switches(mode);
                for &sw in &sws[..n] {
                    for risen in [false, true] {
                        st.cur.risen = risen;
                        let a = st.switch_value(sw, mode, seg, t, &whole);
                        let b = st.switch_value(sw, mode, seg, t, &partial);
                        assert_eq!(a, b, "{sw:?} {sat:?} at {t}");
                        checked += 1;
                    }
                }
            }
        }
        assert!(checked > 50);
    }

    /// The event search's shared evaluation gives every switching function
    /// bit for bit what the function alone gives (the same operations on
    /// the same numbers), and the right-hand side through it what the
    /// torque and the accelerations give computed apart: on states across
    /// the swing, the slips and the flights of both models and every mode.
    #[test]
    fn shared_evaluations_give_each_function_bit_for_bit() {
        let mut checked = 0;
        for contact in [ContactModel::Paper, ContactModel::Full] {
            for control in [
                ControlMode::Proportional,
                ControlMode::Torque,
                ControlMode::Velocity,
            ] {
                let cfg = Config {
                    reference: Reference::Profile(Profile::VerticalJump),
                    contact,
                    control,
                    ..Config::default()
                };
                let mut st = Stepper::new(cfg).unwrap();
                st.held.tau_cmd = 0.17;
                let p = st.cfg.params;
                for k in 0..40 {
                    let t = 0.13 * k as f64;
                    let f = k as f64;
                    let y = State::from([
                        0.3 * f,
                        -2.0 + 0.41 * f,
                        0.02 * f,
                        0.0,
                        3.0 - 0.7 * f,
                        -40.0 + 9.0 * f,
                        0.1 - 0.01 * f,
                        0.0,
                        0.5,
                        0.01 * f,
                    ]);
                    let (seg, _) = st.segment(t);
                    for c in [
                        Contact::Rolling,
                        Contact::Slipping { forward: true },
                        Contact::Slipping { forward: false },
                        Contact::Flight,
                    ] {
                        for sat in [Saturation::Free, Saturation::Upper, Saturation::Lower] {
                            let mode = Mode {
                                contact: c,
                                sat,
                                iq: 0.3 - 0.05 * f,
                            };
                            let (sws, n) = st.switches(mode);
                            let sws = &sws[..n];
                            let at = st.at(mode, seg, t, &y);
                            let shared = st.switch_values(sws, mode, seg, t, &y, None);
                            let known = st.switch_values(sws, mode, seg, t, &y, Some(at));
                            for (i, &sw) in sws.iter().enumerate() {
                                let alone = st.switch_value(sw, mode, seg, t, &y);
                                assert_eq!(shared[i].to_bits(), alone.to_bits(), "{sw:?} {mode:?}");
                                if c != Contact::Flight {
                                    assert_eq!(
                                        known[i].to_bits(),
                                        alone.to_bits(),
                                        "{sw:?} {mode:?}"
                                    );
                                }
                                checked += 1;
                            }
                            let tau = st.torque(mode, seg, t, &y);
                            let a = dynamics::accel(&p, c, &y, tau);
                            let apart = dynamics::derivative(&y, &a, tau);
                            let rhs = st.rhs(mode, seg, t, &y);
                            for i in 0..dynamics::N {
                                assert_eq!(rhs[i].to_bits(), apart[i].to_bits(), "{mode:?} {i}");
                            }
                        }
                    }
                }
            }
        }
        assert!(checked > 3000, "{checked}");
    }
}
