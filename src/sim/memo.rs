//! The evaluation at a step's end, kept for the next step's start.
//!
//! The event search evaluates the switching functions at the ends of each
//! step. On the ground their costly part is [`Stepper::at`] (the torque and
//! the contact forces), which the integrator has just computed at the end
//! (the last stage of a Dormand–Prince step is `f(t1, y1)`), and which the
//! next step's start sample computes again at the same point. The stepper
//! keeps the end's evaluation, keyed by everything it reads (time, state,
//! mode, reference segment, held inputs) bit for bit: a hit gives exactly
//! what the evaluation would, so results do not change by a bit.

use super::config::Inputs;
use super::modes::Mode;
use super::stepper::{At, Stepper};
use crate::control::Segment;
use crate::physics::State;

#[derive(Debug, Clone, Copy, Default)]
pub(super) struct AtMemo(Option<(Key, At)>);

/// A cache is no part of the stepper's state: two steppers are equal
/// whatever their caches hold.
impl PartialEq for AtMemo {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

#[derive(Debug, Clone, Copy)]
struct Key {
    t: f64,
    y: State,
    mode: Mode,
    seg: Segment,
    held: Inputs,
}

#[inline]
fn same(a: f64, b: f64) -> bool {
    a.to_bits() == b.to_bits()
}

impl Key {
    #[inline]
    fn matches(&self, o: &Key) -> bool {
        same(self.t, o.t)
            && self.y.iter().zip(o.y.iter()).all(|(a, b)| same(*a, *b))
            && self.mode.contact == o.mode.contact
            && self.mode.sat == o.mode.sat
            && same(self.mode.iq, o.mode.iq)
            && same(self.seg.a, o.seg.a)
            && same(self.seg.b, o.seg.b)
            && same(self.held.psi_dot_ref, o.held.psi_dot_ref)
            && same(self.held.tau_cmd, o.held.tau_cmd)
            && same(self.held.psi_ddot, o.held.psi_ddot)
    }
}

impl Stepper {
    fn at_key(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> Key {
        Key {
            t,
            y: *y,
            mode,
            seg,
            held: self.held,
        }
    }

    /// The kept [`Stepper::at`]`(mode, seg, t, y)`, if it is this one.
    #[inline]
    pub(super) fn kept_at(&self, mode: Mode, seg: Segment, t: f64, y: &State) -> Option<At> {
        let AtMemo(Some((k, a))) = self.memo else {
            return None;
        };
        k.matches(&self.at_key(mode, seg, t, y)).then_some(a)
    }

    /// Keeps `at`, which is [`Stepper::at`]`(mode, seg, t, y)`.
    #[inline]
    pub(super) fn keep_at(&mut self, mode: Mode, seg: Segment, t: f64, y: &State, at: At) {
        self.memo = AtMemo(Some((self.at_key(mode, seg, t, y), at)));
    }
}
