//! The one table of the FMU's variables. Value references, the getters and
//! setters, modelDescription.xml and the HTML documentation are all derived
//! from it, so they cannot drift apart.
//!
//! Names are a public interface (docs/src/variables.md): add rows freely,
//! rename none. Value references are written out rather than counted, so that
//! a row added later leaves the others' references where they were; they are
//! grouped by causality (parameters 0.., inputs 100.., outputs 200..).

/// FMI 2.0 scalar variable types used by this FMU.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum VarType {
    Real,
    Integer,
    String,
}

impl VarType {
    pub fn xml_name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::String => "String",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Causality {
    Parameter,
    Input,
    Output,
}

impl Causality {
    pub fn xml_name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Variability {
    Fixed,
    Discrete,
    Continuous,
}

impl Variability {
    pub fn xml_name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// Where a variable's value lives in the model.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Slot {
    /// A field of `wheelbot::physics::Params`, by the variable's name.
    Param,
    Rtol,
    HMax,
    MaxSteps,
    Reference,
    ControlMode,
    PsiDotRef,
    TauCmd,
    /// A real output of `wheelbot::sim::Outputs`, by the variable's name.
    Output,
    LiftoffTime,
    LandingTime,
    Phase,
    Jumps,
    Landings,
    ContactModel,
    Hil,
    HilInterface,
    HilNode,
    HilWatchdog,
    HilCanLog,
    ReferenceFile,
    Measured,
}

/// An inclusive range of values.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Range {
    Integer(i32, i32),
    Real(f64, f64),
}

impl Range {
    /// `min` and `max` as modelDescription.xml writes them (floats as the
    /// shortest text that reads back as the same f64).
    pub fn xml(&self) -> (String, String) {
        match *self {
            Range::Integer(lo, hi) => (lo.to_string(), hi.to_string()),
            Range::Real(lo, hi) => (format!("{lo:?}"), format!("{hi:?}")),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Variable {
    pub name: &'static str,
    pub vr: u32,
    pub ty: VarType,
    pub causality: Causality,
    pub variability: Variability,
    /// Unit of a Real (a name from [`UNITS`]); Integers carry none in FMI 2.0.
    pub unit: Option<&'static str>,
    /// Inclusive range of a parameter: declared as `min`/`max` in
    /// modelDescription.xml and enforced by fmi2SetReal/fmi2SetInteger.
    pub range: Option<Range>,
    pub description: &'static str,
    pub slot: Slot,
}

impl Variable {
    /// FMI 2.0 `initial`: parameters are `exact` (they carry a start value),
    /// outputs `calculated` (no start value); inputs have no `initial`.
    pub fn initial(&self) -> Option<&'static str> {
        match self.causality {
            Causality::Parameter => Some("exact"),
            Causality::Output => Some("calculated"),
            Causality::Input => None,
        }
    }

    /// Parameters and inputs carry a start value; outputs do not.
    pub fn has_start(&self) -> bool {
        self.causality != Causality::Output
    }
}

// One argument per column of the table reads best here.
#[allow(clippy::too_many_arguments)]
const fn v(
    name: &'static str,
    vr: u32,
    ty: VarType,
    causality: Causality,
    variability: Variability,
    unit: Option<&'static str>,
    description: &'static str,
    slot: Slot,
) -> Variable {
    Variable {
        name,
        vr,
        ty,
        causality,
        variability,
        unit,
        range: None,
        description,
        slot,
    }
}

/// A physical parameter; its range is the core's (`wheelbot::physics::params::RANGES`,
/// which `Params::validate` enforces), so both say the same.
const fn param(i: usize, vr: u32, unit: &'static str, description: &'static str) -> Variable {
    let r = &RANGES[i];
    real_param(r, vr, unit, description, Slot::Param)
}

const fn real_param(
    r: &CoreRange,
    vr: u32,
    unit: &'static str,
    description: &'static str,
    slot: Slot,
) -> Variable {
    let mut x = v(
        r.name,
        vr,
        VarType::Real,
        Causality::Parameter,
        Variability::Fixed,
        Some(unit),
        description,
        slot,
    );
    x.range = Some(Range::Real(r.min, r.max));
    x
}

const fn output(
    name: &'static str,
    vr: u32,
    unit: &'static str,
    description: &'static str,
) -> Variable {
    v(
        name,
        vr,
        VarType::Real,
        Causality::Output,
        Variability::Continuous,
        Some(unit),
        description,
        Slot::Output,
    )
}

const fn int_param(
    name: &'static str,
    vr: u32,
    range: (i32, i32),
    description: &'static str,
    slot: Slot,
) -> Variable {
    let mut x = v(
        name,
        vr,
        VarType::Integer,
        Causality::Parameter,
        Variability::Fixed,
        None,
        description,
        slot,
    );
    x.range = Some(Range::Integer(range.0, range.1));
    x
}

use wheelbot::physics::params::{Range as CoreRange, RANGES};
use wheelbot::sim::config::{H_MAX_RANGE, MAX_STEPS_RANGE, RTOL_RANGE};
use Causality as C;

/// The driver's watchdog timeout: the one range the host driver enforces
/// (`wheelbot_hil::driver::WATCHDOG_RANGE`, what the firmware's counter
/// holds), declared as it is enforced.
const HIL_WATCHDOG_RANGE: CoreRange = wheelbot::physics::params::range(
    "hil_watchdog",
    wheelbot_hil::driver::WATCHDOG_RANGE.0,
    wheelbot_hil::driver::WATCHDOG_RANGE.1,
);
/// The driver's CAN node id, as the host driver takes it
/// (`wheelbot_hil::driver::NODE_RANGE`: the firmware refuses 0).
const HIL_NODE_RANGE: (i32, i32) = (
    wheelbot_hil::driver::NODE_RANGE.0 as i32,
    wheelbot_hil::driver::NODE_RANGE.1 as i32,
);
use Slot as S;
use VarType as T;
use Variability as V;

/// Every variable of the FMU, in modelDescription.xml order.
pub const VARIABLES: &[Variable] = &[
    // Physical parameters (wheelbot::physics::Params, defaults of docs/src/model.md).
    param(0, 0, "kg", "Hoop mass"),
    param(1, 1, "kg", "Pendulum point mass"),
    param(2, 2, "m", "Hoop radius"),
    param(3, 3, "m", "Pendulum arm length (shorter than R)"),
    param(4, 4, "kg.m2", "Hoop moment of inertia about its centre"),
    param(5, 5, "m/s2", "Gravitational acceleration"),
    param(6, 6, "N.m.s/rad", "Proportional gain of the psi_dot controller"),
    param(7, 7, "N.m", "Motor torque limit (every control mode)"),
    param(8, 8, "N.m/A", "Motor torque constant, I_q = tau / K_t"),
    int_param(
        "contact_model",
        19,
        (0, 1),
        "0 the paper's model (rolling without slip; the run ends at the first landing), 1 slip, impacts and repeated jumps",
        S::ContactModel,
    ),
    param(9, 20, "1", "Coulomb friction coefficient between hoop and floor (contact_model = 1)"),
    param(10, 21, "1", "Normal restitution at an impact (Stronge's, energetic), 0 plastic to 1 elastic"),
    param(11, 22, "m/s", "A rebound slower than this ends in contact, not another bounce"),
    // The driver's velocity loop (control_mode = 2), in its own units.
    param(12, 23, "A/(tick/s)", "Driver velocity loop P gain (8192 ticks per turn), control_mode = 2"),
    param(13, 24, "A/tick", "Driver velocity loop I gain, control_mode = 2"),
    param(14, 25, "tick/s", "Driver velocity limit (the current is clamped towards it), control_mode = 2"),
    param(15, 26, "A", "Driver current limit, control_mode = 2"),
    param(16, 27, "tick", "Driver velocity set-point ramp per 50 us period (0: none), control_mode = 2"),
    param(17, 28, "rad/s", "Driver velocity observer (PLL) bandwidth, control_mode = 2"),
    real_param(
        &RTOL_RANGE,
        9,
        "1",
        "Relative tolerance of the integrator",
        S::Rtol,
    ),
    real_param(
        &H_MAX_RANGE,
        17,
        "s",
        "Largest internal integration step",
        S::HMax,
    ),
    int_param(
        "max_steps",
        18,
        (MAX_STEPS_RANGE.0 as i32, MAX_STEPS_RANGE.1 as i32),
        "Most integrator step attempts in one fmi2DoStep; when they run out the step ends early with fmi2Discard (fmi2LastSuccessfulTime says where)",
        S::MaxSteps,
    ),
    int_param(
        "reference",
        10,
        (0, 3),
        "Source of psi_dot_ref: 0 the input psi_dot_ref, 1 the paper's vertical jump, 2 the paper's horizontal jump, 3 the table in reference_file",
        S::Reference,
    ),
    v(
        "reference_file",
        29,
        T::String,
        C::Parameter,
        V::Fixed,
        None,
        "CSV file of a psi_dot reference table (rows time,psi_dot_ref, linear between rows, a repeated time a step: what `wheelbot simulate --reference-file` reads), used when reference = 3; read at fmi2ExitInitializationMode",
        S::ReferenceFile,
    ),
    int_param(
        "control_mode",
        11,
        (0, 2),
        "0 torque from the input tau_cmd, 1 proportional on psi_dot (the paper's controller), 2 the driver's velocity mode (the Tinymovr's 20 kHz PI cascade, tau = K_t I_q)",
        S::ControlMode,
    ),
    // Inputs, held over each communication step.
    v(
        "psi_dot_ref",
        100,
        T::Real,
        C::Input,
        V::Continuous,
        Some("rad/s"),
        "Reference for psi_dot (used when reference = 0)",
        S::PsiDotRef,
    ),
    v(
        "tau_cmd",
        101,
        T::Real,
        C::Input,
        V::Continuous,
        Some("N.m"),
        "Torque set-point (used when control_mode = 0), clamped to tau_max",
        S::TauCmd,
    ),
    // Outputs (wheelbot::sim::Outputs).
    output("x", 200, "m", "Hoop centre, horizontal"),
    output("y", 201, "m", "Hoop centre height above touching the ground"),
    output("phi", 202, "rad", "Hoop angle"),
    output("theta", 203, "rad", "Pendulum angle (0 hanging down)"),
    output("psi", 204, "rad", "Relative pendulum angle theta - phi (motor encoder)"),
    output("x_dot", 205, "m/s", "Hoop centre velocity, horizontal"),
    output("y_dot", 206, "m/s", "Hoop centre velocity, vertical"),
    output("phi_dot", 207, "rad/s", "Hoop angular velocity"),
    output("theta_dot", 208, "rad/s", "Pendulum angular velocity"),
    output("psi_dot", 209, "rad/s", "Relative pendulum angular velocity"),
    output("x_com", 210, "m", "Centre of mass, horizontal"),
    output("y_com", 211, "m", "Centre of mass, vertical"),
    output("tau", 212, "N.m", "Motor torque on the pendulum"),
    output("I_q", 213, "A", "Motor current tau / K_t"),
    output("lambda_1", 214, "N", "Friction force at the contact (0 in flight)"),
    output("lambda_2", 215, "N", "Normal force at the contact (0 in flight)"),
    output("energy", 216, "J", "Kinetic plus potential energy"),
    output("motor_work", 217, "J", "Work of the motor, integral of tau psi_dot"),
    output("psi_dot_target", 218, "rad/s", "The psi_dot reference the controller tracks (0 in torque mode)"),
    v(
        "liftoff_time",
        219,
        T::Real,
        C::Output,
        V::Discrete,
        Some("s"),
        "Time of the first lift-off (exact, located as an event); -1 until then",
        S::LiftoffTime,
    ),
    v(
        "landing_time",
        220,
        T::Real,
        C::Output,
        V::Discrete,
        Some("s"),
        "Time of the first landing (with contact_model = 0 the run ends there); -1 until then",
        S::LandingTime,
    ),
    v(
        "phase",
        221,
        T::Integer,
        C::Output,
        V::Discrete,
        None,
        "0 rolling, 1 slipping, 2 flight",
        S::Phase,
    ),
    v(
        "jumps",
        222,
        T::Integer,
        C::Output,
        V::Discrete,
        None,
        "Number of lift-offs so far",
        S::Jumps,
    ),
    // Hardware in the loop (off unless `hil` = 1 and an interface is named).
    int_param(
        "hil",
        12,
        (0, 1),
        "1: the motor is the real Tinymovr driver on `hil_interface` (hardware in the loop); 0: simulated",
        S::Hil,
    ),
    v(
        "hil_interface",
        13,
        T::String,
        C::Parameter,
        V::Fixed,
        None,
        "SocketCAN interface of the driver (e.g. can0); must be given when hil = 1",
        S::HilInterface,
    ),
    int_param("hil_node", 14, HIL_NODE_RANGE, "CAN node id of the driver", S::HilNode),
    real_param(
        &HIL_WATCHDOG_RANGE,
        15,
        "s",
        "Watchdog timeout set in the driver: it goes IDLE when the host is silent this long",
        S::HilWatchdog,
    ),
    v(
        "hil_can_log",
        16,
        T::String,
        C::Parameter,
        V::Fixed,
        None,
        "File to write every CAN frame to, in candump log format (empty: none)",
        S::HilCanLog,
    ),
    output("v_slip", 224, "m/s", "Contact-point velocity x_dot - R phi_dot on the ground (0 in flight)"),
    output("friction_loss", 225, "J", "Work friction dissipated while slipping (never negative)"),
    output("impact_loss", 226, "J", "Kinetic energy the impacts took (never negative)"),
    v(
        "landings",
        227,
        T::Integer,
        C::Output,
        V::Discrete,
        None,
        "Number of landings so far",
        S::Landings,
    ),
    v(
        "measured",
        223,
        T::Integer,
        C::Output,
        V::Discrete,
        None,
        "1 when psi, psi_dot, I_q and tau are measured by the driver (hardware in the loop), 0 when simulated",
        S::Measured,
    ),
];

/// The variable with value reference `vr`, if any.
pub fn by_vr(vr: u32) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.vr == vr)
}

pub fn by_name(name: &str) -> Option<&'static Variable> {
    VARIABLES.iter().find(|v| v.name == name)
}

/// A unit and its exponents of the SI base units (FMI 2.0 `BaseUnit`).
#[derive(Debug, Clone, Copy)]
pub struct UnitDef {
    pub name: &'static str,
    /// Exponents of kg, m, s, A, K, mol, cd, rad.
    pub exponents: [i32; 8],
    /// The value in base units is `factor` times the value in this unit
    /// (1 for SI units; the driver's encoder tick is 2π/8192 rad).
    pub factor: f64,
}

/// Attribute names of `BaseUnit`, in [`UnitDef::exponents`] order.
pub const BASE_UNITS: [&str; 8] = ["kg", "m", "s", "A", "K", "mol", "cd", "rad"];

const fn u(name: &'static str, kg: i32, m: i32, s: i32, a: i32, rad: i32) -> UnitDef {
    UnitDef {
        name,
        exponents: [kg, m, s, a, 0, 0, 0, rad],
        factor: 1.0,
    }
}

/// Radians per encoder tick (8192 per turn).
const RAD_PER_TICK: f64 = std::f64::consts::TAU / 8192.0;

/// A unit in driver ticks: the SI unit's exponents and a factor.
const fn ticks(name: &'static str, s: i32, a: i32, rad: i32, factor: f64) -> UnitDef {
    UnitDef {
        name,
        exponents: [0, 0, s, a, 0, 0, 0, rad],
        factor,
    }
}

/// Every unit a variable uses.
pub const UNITS: &[UnitDef] = &[
    u("1", 0, 0, 0, 0, 0),
    u("m", 0, 1, 0, 0, 0),
    u("s", 0, 0, 1, 0, 0),
    u("rad", 0, 0, 0, 0, 1),
    u("m/s", 0, 1, -1, 0, 0),
    u("rad/s", 0, 0, -1, 0, 1),
    u("m/s2", 0, 1, -2, 0, 0),
    u("kg", 1, 0, 0, 0, 0),
    u("kg.m2", 1, 2, 0, 0, 0),
    u("N", 1, 1, -2, 0, 0),
    u("N.m", 1, 2, -2, 0, 0),
    u("J", 1, 2, -2, 0, 0),
    u("A", 0, 0, 0, 1, 0),
    u("N.m.s/rad", 1, 2, -1, 0, -1),
    u("N.m/A", 1, 2, -2, -1, 0),
    ticks("tick", 0, 0, 1, RAD_PER_TICK),
    ticks("tick/s", -1, 0, 1, RAD_PER_TICK),
    ticks("A/tick", 0, 1, -1, 1.0 / RAD_PER_TICK),
    ticks("A/(tick/s)", 1, 1, -1, 1.0 / RAD_PER_TICK),
];

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashSet;
    use wheelbot::physics::Params;
    use wheelbot::sim::Outputs;

    #[test]
    fn names_and_value_references_are_unique() {
        let names: HashSet<_> = VARIABLES.iter().map(|v| v.name).collect();
        let vrs: HashSet<_> = VARIABLES.iter().map(|v| v.vr).collect();
        assert_eq!(names.len(), VARIABLES.len());
        assert_eq!(vrs.len(), VARIABLES.len());
    }

    #[test]
    fn table_covers_the_core_interface() {
        for n in Params::NAMES {
            let v = by_name(n).unwrap_or_else(|| panic!("parameter {n} missing"));
            assert_eq!(v.slot, Slot::Param);
        }
        for n in Outputs::REAL_NAMES {
            let v = by_name(n).unwrap_or_else(|| panic!("output {n} missing"));
            assert_eq!(v.slot, Slot::Output);
        }
        for v in VARIABLES {
            match v.slot {
                Slot::Param => assert!(Params::NAMES.contains(&v.name), "{}", v.name),
                Slot::Output => assert!(Outputs::REAL_NAMES.contains(&v.name), "{}", v.name),
                _ => {}
            }
        }
    }

    #[test]
    fn every_real_has_a_declared_unit_and_integers_none() {
        for v in VARIABLES {
            match v.ty {
                VarType::Real => {
                    let u = v.unit.expect("Real without unit");
                    assert!(
                        UNITS.iter().any(|d| d.name == u),
                        "{}: unit {u} undeclared",
                        v.name
                    );
                }
                VarType::Integer | VarType::String => assert!(v.unit.is_none()),
            }
        }
    }
}
