//! Helpers shared by the integration tests.
#![allow(dead_code)]

use wheelbot::cli::run::{run, Row, Run};
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::sim::{Config, ContactModel, EventKind};

/// The paper's model and controller on one of its profiles.
pub fn paper(profile: Profile, rtol: f64) -> Config {
    Config {
        reference: Reference::Profile(profile),
        control: ControlMode::Proportional,
        contact: ContactModel::Paper,
        rtol,
        ..Config::default()
    }
}

/// The full model (slip, impacts, repeated jumps) on one of the paper's profiles.
pub fn full(profile: Profile, rtol: f64) -> Config {
    Config {
        contact: ContactModel::Full,
        ..paper(profile, rtol)
    }
}

pub fn vertical_jump(rtol: f64) -> Run {
    run(paper(Profile::VerticalJump, rtol), 1e-3, 6.0).unwrap()
}

pub fn event(rows: &[Row], kind: EventKind) -> Row {
    *rows
        .iter()
        .find(|r| r.event == Some(kind))
        .unwrap_or_else(|| panic!("no {kind:?} event"))
}
