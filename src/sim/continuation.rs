//! What a step leaves behind for the points inside it: the integrator's
//! dense output, or, in the full model's flight, the exact arc.

use crate::integrator::dopri5::Dense;
use crate::physics::dynamics::{State, N};
use crate::physics::flight_arc::FlightArc;
use crate::physics::Params;
use serde::{Deserialize, Serialize};

// Not boxed: a step must not allocate (`tests/no_allocation.rs`), and the
// stepper holds one of these.
#[allow(clippy::large_enum_variant)]
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub(super) enum Continuation {
    Dopri(Dense<N>),
    Flight(FlightArc),
}

impl Continuation {
    #[inline]
    pub fn eval(&self, p: &Params, t: f64) -> State {
        match self {
            Continuation::Dopri(d) => d.eval(t),
            Continuation::Flight(a) => a.eval(p, t),
        }
    }

    pub fn t0(&self) -> f64 {
        match self {
            Continuation::Dopri(d) => d.t0,
            Continuation::Flight(a) => a.t0,
        }
    }

    pub fn t1(&self) -> f64 {
        match self {
            Continuation::Dopri(d) => d.t1(),
            Continuation::Flight(a) => a.t1(),
        }
    }

    pub fn is_finite(&self) -> bool {
        match self {
            Continuation::Dopri(d) => d.is_finite(),
            Continuation::Flight(a) => a.is_finite(),
        }
    }
}
