//! The full contact model (slip, impacts, repeated jumps) against physics
//! that does not come from its code: the energy balance with its losses,
//! the sign of the friction power, the conservation laws of an impulsive
//! impact over random pre-impact states, Coulomb's sliding hoop, the
//! parabola of a flight, and the paper's qualitative result.

mod common;
use common::*;
use std::f64::consts::PI;
use wheelbot::control::{ControlMode, Profile, Reference};
use wheelbot::physics::dynamics::{self, ix};
use wheelbot::physics::{impact, Params, State};
use wheelbot::sim::{Config, EventKind, InitialState, Inputs, Outputs, Phase, Stepper};

/// A small deterministic generator (xorshift64*), so that the random
/// cases are the same on every run.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> f64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        (self.0.wrapping_mul(0x2545_f491_4f6c_dd1d) >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.next()
    }
}

fn state_of(o: &Outputs) -> State {
    let mut s = State::zeros();
    s[ix::PHI] = o.phi;
    s[ix::THETA] = o.theta;
    s[ix::X] = o.x;
    s[ix::Y] = o.y;
    s[ix::PHI_D] = o.phi_dot;
    s[ix::THETA_D] = o.theta_dot;
    s[ix::X_D] = o.x_dot;
    s[ix::Y_D] = o.y_dot;
    s
}

/// The outputs at every 1 ms communication point and at every event (with
/// its kind), in time order, to `t_end`.
fn trace(cfg: Config, t_end: f64) -> Vec<(Option<EventKind>, Outputs)> {
    let mut st = Stepper::new(cfg).unwrap();
    let mut out = vec![(None, st.outputs())];
    // Events at the start (a frictionless floor slides from t = 0).
    out.extend(st.new_events().iter().map(|e| (Some(e.kind), e.outputs)));
    for i in 1..=(t_end * 1e3).round() as u64 {
        st.advance(i as f64 * 1e-3 - st.time()).unwrap();
        out.extend(st.new_events().iter().map(|e| (Some(e.kind), e.outputs)));
        out.push((None, st.outputs()));
    }
    out
}

fn count(trace: &[(Option<EventKind>, Outputs)], kind: EventKind) -> usize {
    trace.iter().filter(|e| e.0 == Some(kind)).count()
}

#[test]
fn energy_balance_holds_through_slips_impacts_and_flights() {
    let tr = trace(full(Profile::VerticalJump, 1e-12), 8.0);
    // The run must contain what the balance is about.
    assert!(count(&tr, EventKind::SlipStart) >= 3, "slips");
    assert!(count(&tr, EventKind::Landing) >= 3, "impacts");
    let flights = count(&tr, EventKind::Liftoff) + count(&tr, EventKind::Bounce);
    assert!(flights >= 3, "flights");
    let out: Vec<Outputs> = tr.iter().map(|e| e.1).collect();
    let e0 = out[0].energy_balance();
    let worst = out
        .iter()
        .map(|o| (o.energy_balance() - e0).abs())
        .fold(0.0, f64::max);
    eprintln!("energy balance: worst drift {worst:e} J over 8 s");
    // The README's figure at rtol = 1e-12 (a stick used to set the slip
    // speed to zero by editing x' alone, a 1e-9 J step each time).
    assert!(
        worst < 1e-10,
        "energy − work + losses drifts by {worst:e} J"
    );
    let last = out.last().unwrap();
    assert!(last.friction_loss > 0.0 && last.impact_loss > 0.0);
    // Both losses only ever grow (friction power is never positive, an
    // impact never creates energy).
    for w in out.windows(2) {
        assert!(w[1].friction_loss >= w[0].friction_loss, "{:?}", w[1].time);
        assert!(w[1].impact_loss >= w[0].impact_loss, "{:?}", w[1].time);
    }
}

#[test]
fn friction_power_is_never_positive_while_slipping() {
    let mut rng = Rng(7);
    for _ in 0..10_000 {
        let p = Params {
            mu: rng.range(0.0, 2.0),
            ..Params::default()
        };
        let mut s = State::zeros();
        s[ix::THETA] = rng.range(-PI, PI);
        s[ix::PHI_D] = rng.range(-50.0, 50.0);
        s[ix::THETA_D] = rng.range(-300.0, 300.0);
        s[ix::X_D] = rng.range(-5.0, 5.0);
        let tau = rng.range(-p.tau_max, p.tau_max);
        let v_c = dynamics::contact_velocity(&p, &s);
        let sigma = v_c.signum();
        if dynamics::slip_denominator(&p, &s, sigma) <= 0.0 {
            continue; // Painlevé: the model refuses this state
        }
        let a = dynamics::slipping(&p, &s, tau, sigma);
        // Friction opposes the contact point's velocity while pressed.
        if a.lambda_2 > 0.0 {
            assert!(a.friction_power >= 0.0, "loss rate {}", a.friction_power);
            // lambda_1 is minus the horizontal force: Coulomb's law.
            assert!((a.lambda_1 - p.mu * sigma * a.lambda_2).abs() <= 1e-12 * a.lambda_2.abs());
        }
    }
}

/// Angular momentum of hoop and pendulum about the contact point (0 at the
/// hoop's lowest point, z out of the page; the hoop spins at −phi').
fn angular_momentum_about_contact(p: &Params, s: &State) -> f64 {
    let (sn, cs) = s[ix::THETA].sin_cos();
    // Hoop centre R above the contact point; pendulum mass l_p from it.
    let (rox, roy) = (0.0, p.r);
    let (vox, voy) = (s[ix::X_D], s[ix::Y_D]);
    let (rpx, rpy) = (rox - p.l_p * sn, roy - p.l_p * cs);
    let (vpx, vpy) = (
        vox - p.l_p * cs * s[ix::THETA_D],
        voy + p.l_p * sn * s[ix::THETA_D],
    );
    p.m_o * (rox * voy - roy * vox) + p.m_p * (rpx * vpy - rpy * vpx) - p.i_o * s[ix::PHI_D]
}

#[test]
fn random_impacts_conserve_what_they_must_and_never_create_energy() {
    let mut rng = Rng(42);
    let (mut jams, mut stuck_through, mut slid) = (0, 0, 0);
    for case in 0..10_000 {
        let mu = if case % 10 == 0 {
            0.0
        } else {
            rng.range(0.0, 3.0)
        };
        let p = Params {
            mu,
            e_n: rng.range(0.0, 1.0),
            ..Params::default()
        };
        let mut s = State::zeros();
        s[ix::THETA] = rng.range(-PI, PI);
        s[ix::PHI_D] = rng.range(-100.0, 100.0);
        s[ix::THETA_D] = rng.range(-300.0, 300.0);
        s[ix::X_D] = rng.range(-5.0, 5.0);
        s[ix::Y_D] = -rng.range(1e-3, 5.0);
        let w = impact::inverse_mass(&p, &s);
        let v_t = dynamics::contact_velocity(&p, &s);
        let r = match impact::impact(w, v_t, s[ix::Y_D], p.mu, p.e_n) {
            Ok(r) => r,
            Err(impact::ImpactError::Jam { .. }) => {
                jams += 1;
                continue;
            }
            Err(e) => panic!("case {case}: {e}"),
        };
        let s1 = impact::apply_impulse(&p, &s, r.p_t, r.p_n);
        let scale = 1.0 + r.p_t.abs() + r.p_n.abs();
        // Kinetic energy never grows (the configuration is fixed, so the
        // energy's change is the kinetic energy's).
        let (e0, e1) = (dynamics::energy(&p, &s), dynamics::energy(&p, &s1));
        assert!(
            e1 <= e0 + 1e-12 * e0.abs().max(1.0),
            "case {case}: {e0} -> {e1}"
        );
        assert!(r.work_t <= 1e-12 && r.work_n <= 1e-12);
        assert!(((e1 - e0) - (r.work_t + r.work_n)).abs() < 1e-9 * e0.abs().max(1.0));
        // The impulse acts at the contact point: no moment about it.
        let (l0, l1) = (
            angular_momentum_about_contact(&p, &s),
            angular_momentum_about_contact(&p, &s1),
        );
        assert!(
            (l1 - l0).abs() < 1e-12 * scale.max(l0.abs()),
            "case {case}: L {l0} -> {l1}"
        );
        // m Δv_com = P.
        let ((a0, b0), (a1, b1)) = (
            dynamics::com_velocity(&p, &s),
            dynamics::com_velocity(&p, &s1),
        );
        let m = p.m_o + p.m_p;
        assert!((m * (a1 - a0) - r.p_t).abs() < 1e-12 * scale, "case {case}");
        assert!((m * (b1 - b0) - r.p_n).abs() < 1e-12 * scale, "case {case}");
        // The contact point's velocity after it is what the law says.
        assert!((dynamics::contact_velocity(&p, &s1) - r.v_t).abs() < 1e-9 * scale);
        assert!((s1[ix::Y_D] - r.v_n).abs() < 1e-9 * scale);
        // Coulomb within the impulse, never pulling on the ground.
        assert!(r.p_n > 0.0 && r.p_t.abs() <= p.mu * r.p_n * (1.0 + 1e-12) + 1e-15);
        if p.mu == 0.0 {
            assert_eq!(r.p_t, 0.0, "case {case}: frictionless");
        }
        if v_t == 0.0 && !r.slid {
            stuck_through += 1;
        }
        slid += r.slid as u32;
    }
    eprintln!("{jams} jams, {slid} sliding impacts, {stuck_through} stuck through");
    assert!(slid > 1000, "the cases cover sliding impacts");
}

/// Sticking through the impact, Stronge's law is Newton's: v_n+ = −e v_n−,
/// v_t+ = 0.
#[test]
fn an_impact_that_sticks_throughout_is_newton_s() {
    let mut rng = Rng(3);
    let mut n = 0;
    for _ in 0..2000 {
        let p = Params {
            mu: 10.0, // inside the cone for every configuration here
            e_n: rng.range(0.0, 1.0),
            ..Params::default()
        };
        let mut s = State::zeros();
        s[ix::THETA] = rng.range(-PI, PI);
        s[ix::PHI_D] = rng.range(-50.0, 50.0);
        s[ix::X_D] = p.r * s[ix::PHI_D]; // arrives rolling: v_t = 0
        s[ix::THETA_D] = rng.range(-300.0, 300.0);
        s[ix::Y_D] = -rng.range(1e-3, 5.0);
        let w = impact::inverse_mass(&p, &s);
        if w.tn.abs() > p.mu * w.tt {
            continue;
        }
        let v_t = dynamics::contact_velocity(&p, &s);
        assert!(v_t.abs() < 1e-12);
        let r = impact::impact(w, 0.0, s[ix::Y_D], p.mu, p.e_n).unwrap();
        assert!(!r.slid && r.stuck_at_end);
        assert!(
            (r.v_n + p.e_n * s[ix::Y_D]).abs() < 1e-12,
            "{} vs {}",
            r.v_n,
            -p.e_n * s[ix::Y_D]
        );
        assert_eq!(r.v_t, 0.0);
        let s1 = impact::apply_impulse(&p, &s, r.p_t, r.p_n);
        assert!(dynamics::contact_velocity(&p, &s1).abs() < 1e-12);
        n += 1;
    }
    assert!(n > 1000);
}

/// Coulomb's sliding hoop: a thin hoop (I_o = m_o R²) thrown along the
/// floor at v0 without spin slides with x'' = −mu g while friction spins it
/// up with R phi'' = mu g, and rolls from t = v0 / (2 mu g) at v0 / 2. The
/// pendulum is removed (m_p at its floor, 1e-9 kg) and the motor is idle.
#[test]
fn a_hoop_thrown_sliding_sticks_when_and_where_coulomb_says() {
    let v0 = 1.5;
    let mut cfg = Config {
        reference: Reference::Input,
        control: ControlMode::Torque,
        ..full(Profile::VerticalJump, 1e-12)
    };
    cfg.params.m_p = 1e-9;
    cfg.params.i_o = cfg.params.m_o * cfg.params.r * cfg.params.r;
    let p = cfg.params;
    let init = InitialState {
        x_dot: v0,
        ..InitialState::default()
    };
    let mut st = Stepper::with_initial(cfg, Inputs::default(), init).unwrap();
    assert_eq!(st.outputs().phase, Phase::Slipping);
    let events = st.run_until(1.0, 1e-3).unwrap();
    let stick = events
        .iter()
        .find(|e| e.kind == EventKind::Stick)
        .expect("the hoop sticks");
    let t_stick = v0 / (2.0 * p.mu * p.g);
    eprintln!(
        "stick at {} (Coulomb {t_stick}), speed {}",
        stick.outputs.time, stick.outputs.x_dot
    );
    // m_p / m_o ≈ 2e-9 is the only departure from the analytic case.
    assert!((stick.outputs.time - t_stick).abs() < 1e-7 * t_stick);
    assert!((stick.outputs.x_dot - v0 / 2.0).abs() < 1e-7 * v0);
    assert!((stick.outputs.phi_dot * p.r - v0 / 2.0).abs() < 1e-7 * v0);
    // The energy friction took: ½ m v0² − (½ m (v0/2)² + ½ I (v0/2R)²) = ¼ m v0².
    let want = 0.25 * (p.m_o + p.m_p) * v0 * v0;
    assert!((stick.outputs.friction_loss - want).abs() < 1e-7 * want);
    // And then it rolls on at v0 / 2.
    assert_eq!(st.outputs().phase, Phase::Rolling);
    assert!((st.outputs().x_dot - v0 / 2.0).abs() < 1e-7 * v0);
}

/// Between lift-off and landing only gravity acts on the whole robot: its
/// centre of mass flies the parabola its lift-off state defines.
#[test]
fn in_flight_the_centre_of_mass_stays_on_a_parabola() {
    let cfg = full(Profile::VerticalJump, 1e-12);
    let g = cfg.params.g;
    let p = cfg.params;
    let tr = trace(cfg, 8.0);
    let mut flights = 0;
    let mut start: Option<Outputs> = None;
    let mut worst = 0.0f64;
    for (kind, o) in &tr {
        if let Some(s0) = start {
            let (vx, vy) = dynamics::com_velocity(&p, &state_of(&s0));
            let dt = o.time - s0.time;
            let x = s0.x_com + vx * dt;
            let y = s0.y_com + vy * dt - 0.5 * g * dt * dt;
            worst = worst.max((o.x_com - x).abs()).max((o.y_com - y).abs());
        }
        match kind {
            // A flight starts after the lift-off or the impact that
            // bounced, and ends at the landing (before its impulse).
            Some(EventKind::Liftoff | EventKind::Bounce) => start = Some(*o),
            Some(EventKind::Landing) => {
                flights += 1;
                start = None;
            }
            _ => {}
        }
    }
    eprintln!("{flights} flights; worst distance from the parabola {worst:e} m");
    assert!(flights >= 3);
    assert!(worst < 1e-9, "{worst:e} m");
}

/// The paper's experiments: a hop, a small jump, then a larger one. With
/// the defaults, the vertical profile makes more than one flight by 8 s and
/// a later flight goes higher than the first.
#[test]
fn the_vertical_profile_jumps_again_and_higher() {
    let r = wheelbot::cli::run::run(full(Profile::VerticalJump, 1e-9), 1e-3, 8.0).unwrap();
    let flights = wheelbot::cli::run::flights(&r.rows, Params::default().r);
    assert!(flights.len() > 1, "{flights:?}");
    let first = flights[0].apex_y;
    assert!(
        flights[1..].iter().any(|f| f.apex_y > first),
        "a later flight is higher: {flights:?}"
    );
    // Every flight ends at a landing after it began.
    for f in &flights {
        assert!(f.landing_time.is_none_or(|l| l > f.liftoff_time));
        assert!(f.apex_y > 0.0);
    }
}

/// Shrinking bounces end in contact in finite time: a hoop dropped with
/// the motor idle bounces, each rebound slower by e_n, until one is slower
/// than v_bounce; then it stays on the ground.
#[test]
fn bounces_end_in_contact() {
    let mut cfg = Config {
        reference: Reference::Input,
        control: ControlMode::Torque,
        ..full(Profile::VerticalJump, 1e-12)
    };
    cfg.params.e_n = 0.5;
    let p = cfg.params;
    let init = InitialState {
        y: 0.05,
        ..InitialState::default()
    };
    let mut st = Stepper::with_initial(cfg, Inputs::default(), init).unwrap();
    let events = st.run_until(2.0, 1e-3).unwrap();
    let landings: Vec<&Outputs> = events
        .iter()
        .filter(|e| e.kind == EventKind::Landing)
        .map(|e| &e.outputs)
        .collect();
    let bounces = count_kind(&events, EventKind::Bounce);
    // From 5 cm: v = 0.99 m/s, e^k v > v_bounce = 0.01 for k <= 6.
    let v1 = (2.0 * p.g * 0.05f64).sqrt();
    let want = ((p.v_bounce / v1).ln() / p.e_n.ln()).floor() as usize;
    eprintln!(
        "{} landings, {bounces} bounces (Newton: {want})",
        landings.len()
    );
    assert_eq!(bounces, want);
    assert_eq!(landings.len(), want + 1);
    assert_eq!(count_kind(&events, EventKind::Touchdown), 1);
    assert_eq!(st.outputs().phase, Phase::Rolling);
    // Each landing speed is e_n times the one before (pendulum hanging
    // still and the hoop not spinning: a point mass's bounce).
    for w in landings.windows(2) {
        let ratio = w[1].y_dot / w[0].y_dot;
        assert!((ratio - p.e_n).abs() < 1e-6, "{ratio}");
    }
}

fn count_kind(events: &[wheelbot::sim::Event], kind: EventKind) -> usize {
    events.iter().filter(|e| e.kind == kind).count()
}

/// Red team: after a bounce the controller's saturation was not decided
/// again, so the torque went past `tau_max` (up to 17 times it) until the
/// next switch. The limit holds at every row, events included.
#[test]
fn the_torque_limit_holds_through_impacts() {
    for profile in [Profile::VerticalJump, Profile::HorizontalJump] {
        let cfg = full(profile, 1e-9);
        let tmax = cfg.params.tau_max;
        let tr = trace(cfg, 8.0);
        assert!(count(&tr, EventKind::Bounce) >= 2);
        for (kind, o) in &tr {
            assert!(
                o.tau.abs() <= tmax * (1.0 + 1e-12),
                "{profile:?} t = {} ({kind:?}): tau = {}",
                o.time,
                o.tau
            );
        }
    }
}

/// Red team: a touchdown (a rebound too slow to fly) zeroed y' alone,
/// leaving the pendulum's share of the impulse out, and could create
/// energy that the balance then showed. Now it is a plastic impact: the
/// energy never grows at a landing, and the balance holds through many.
#[test]
fn a_touchdown_never_creates_energy() {
    let mut cfg = full(Profile::VerticalJump, 1e-11);
    cfg.params.m_p = 0.3;
    cfg.params.v_bounce = 0.1;
    let tr = trace(cfg, 8.0);
    let mut touchdowns = 0;
    for w in tr.windows(2) {
        if let (Some(EventKind::Landing), Some(EventKind::Touchdown)) = (w[0].0, w[1].0) {
            touchdowns += 1;
            assert!(
                w[1].1.energy <= w[0].1.energy + 1e-12,
                "t = {}: energy {} -> {}",
                w[0].1.time,
                w[0].1.energy,
                w[1].1.energy
            );
        }
    }
    assert!(touchdowns >= 1, "the case has touchdowns");
    let e0 = tr[0].1.energy_balance();
    let worst = tr
        .iter()
        .map(|e| (e.1.energy_balance() - e0).abs())
        .fold(0.0, f64::max);
    assert!(worst < 1e-7, "energy balance drifts by {worst:e} J");
}

/// Red team: with `mu = 0` the hoop "rolled" for 5 s on a frictionless
/// floor, carrying a friction force, because the stick-slip switching
/// functions start at exactly zero there. A frictionless floor holds no
/// friction: the hoop slides from the start and lambda_1 is zero in
/// contact.
#[test]
fn a_frictionless_floor_carries_no_friction() {
    let mut cfg = full(Profile::VerticalJump, 1e-9);
    cfg.params.mu = 0.0;
    let tr = trace(cfg, 5.5);
    let first_slip = tr
        .iter()
        .find(|e| e.0 == Some(EventKind::SlipStart))
        .expect("slides");
    assert!(
        first_slip.1.time < 1e-3,
        "slides from t = {}",
        first_slip.1.time
    );
    for (_, o) in &tr {
        if o.phase != Phase::Flight {
            assert_eq!(o.phase, Phase::Slipping, "t = {}", o.time);
            assert!(
                o.lambda_1.abs() < 1e-12,
                "t = {}: lambda_1 = {}",
                o.time,
                o.lambda_1
            );
        }
    }
}

/// Red team: with `v_bounce = 1` a slip reversal at t ≈ 6.8646 s was
/// followed at once by a second one back, and the hoop then slid backward
/// for 5 ms under the forward slip's friction (the loss fell by 0.027 J).
/// In every slipping row the friction opposes the contact point's motion
/// (`lambda_1 = mu lambda_2 sign(v_c)`), and the friction loss never falls,
/// for bounce thresholds that send the run through many different slips.
#[test]
fn friction_opposes_every_slide_after_every_reversal() {
    for v_bounce in [0.01, 0.1, 0.3, 0.6, 1.0] {
        let cfg = Config {
            params: Params {
                v_bounce,
                ..Params::default()
            },
            ..full(Profile::VerticalJump, 1e-9)
        };
        let tr = trace(cfg, 8.0);
        let mut slipping_rows = 0;
        for (_, o) in &tr {
            if o.phase == Phase::Slipping && o.v_slip.abs() > 1e-6 {
                slipping_rows += 1;
                assert!(
                    o.lambda_1 * o.v_slip > 0.0,
                    "v_bounce {v_bounce}, t = {}: lambda_1 {} while v_slip {}",
                    o.time,
                    o.lambda_1,
                    o.v_slip
                );
            }
        }
        assert!(slipping_rows > 10, "v_bounce {v_bounce}: the run slips");
        for w in tr.windows(2) {
            let (a, b) = (w[0].1.friction_loss, w[1].1.friction_loss);
            assert!(
                b >= a - 1e-8 * (1.0 + a),
                "v_bounce {v_bounce}, t = {}: friction loss {a} -> {b}",
                w[1].1.time
            );
        }
    }
}

/// Red team, third round: (1) at rtol 1e-8 a slip start located a hair
/// before its root stuck again at once, and the exemption of the event just
/// located hid the real crossing: the hoop rolled for 34 ms needing up to
/// 4 % more friction than mu lambda_2; (2) with a light hoop a slip
/// reversal was undone and redone at one instant (the contact point's
/// speed at the located root, 5e-8 m/s, was read as sliding back).
/// Rolling rows stay inside the friction cone, slipping rows on its edge
/// against the motion, and no instant has two reversals, over tolerances
/// and hoop masses that produce both.
#[test]
fn rolling_stays_in_the_cone_and_a_reversal_is_not_undone() {
    let cases = [
        (1e-9, 0.475),
        (1e-8, 0.475),
        (1e-7, 0.475),
        (1e-6, 0.01),
        (1e-9, 0.01),
    ];
    for (rtol, m_o) in cases {
        let cfg = Config {
            params: Params {
                m_o,
                i_o: m_o * 0.076 * 0.076,
                ..Params::default()
            },
            ..full(Profile::VerticalJump, rtol)
        };
        let p = cfg.params;
        let tr = trace(cfg, 8.0);
        for (kind, o) in &tr {
            if kind.is_some() {
                continue; // event rows are the instants of switching
            }
            let slack = 1e-6 * (1.0 + o.lambda_2.abs());
            match o.phase {
                Phase::Rolling => assert!(
                    o.lambda_1.abs() <= p.mu * o.lambda_2 + slack,
                    "rtol {rtol}, m_o {m_o}, t = {}: rolling with lambda_1 {} against mu lambda_2 {}",
                    o.time,
                    o.lambda_1,
                    p.mu * o.lambda_2
                ),
                Phase::Slipping if o.v_slip.abs() > 1e-6 => assert!(
                    o.lambda_1 * o.v_slip > 0.0,
                    "rtol {rtol}, m_o {m_o}, t = {}: lambda_1 {} while v_slip {}",
                    o.time,
                    o.lambda_1,
                    o.v_slip
                ),
                _ => {}
            }
        }
        let reversals: Vec<f64> = tr
            .iter()
            .filter(|e| e.0 == Some(EventKind::SlipReversal))
            .map(|e| e.1.time)
            .collect();
        for w in reversals.windows(2) {
            assert!(
                w[1] - w[0] > 1e-9,
                "rtol {rtol}, m_o {m_o}: reversals at {} and {}",
                w[0],
                w[1]
            );
        }
    }
}
