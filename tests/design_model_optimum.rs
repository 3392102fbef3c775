//! On a model case whose optimum a second method establishes, the jump
//! designer's search method (CMA-ES, `design::minimize`) finds it from
//! several seeds.
//!
//! The case: the first apex of the paper's vertical jump as a function of
//! the jump speed alone, the other four parameters of the paper's family
//! held at the paper's values, on the full contact model. The apex grows
//! with the speed while the pendulum reaches it before lift-off, and past
//! that the jump lifts off on the way and the apex settles (the scan below
//! checks this shape: one maximum). The second method is a plain one: a
//! scan brackets the maximum, golden-section search narrows the bracket.

use wheelbot::control::Reference;
use wheelbot::design::family::{DEFAULT_PSI_DOT_MAX, PAPER_VERTICAL};
use wheelbot::design::{evaluate, minimize, Family, Objective, Parametrisation, SearchOptions};
use wheelbot::sim::Config;

const LO: f64 = 40.0;
const HI: f64 = 200.0;

fn first_apex(speed: f64) -> f64 {
    let par = Parametrisation {
        family: Family::Paper,
        psi_dot_max: DEFAULT_PSI_DOT_MAX,
    };
    let mut p = PAPER_VERTICAL;
    p[4] = speed;
    let cfg = Config {
        reference: Reference::Table(par.table(&p)),
        ..Config::default()
    };
    let obj = Objective::parse("first-apex").unwrap();
    evaluate(cfg, &obj, 1e-3, 8.0)
        .unwrap()
        .value
        .expect("every jump speed from 40 to 200 rad/s lifts off")
}

/// Golden-section search for the maximum of `f` on `[a, b]`.
fn golden_max(f: impl Fn(f64) -> f64, mut a: f64, mut b: f64, width: f64) -> f64 {
    let r = (5f64.sqrt() - 1.0) / 2.0;
    let (mut c, mut d) = (b - r * (b - a), a + r * (b - a));
    let (mut fc, mut fd) = (f(c), f(d));
    while b - a > width {
        if fc > fd {
            b = d;
            (d, fd) = (c, fc);
            c = b - r * (b - a);
            fc = f(c);
        } else {
            a = c;
            (c, fc) = (d, fd);
            d = a + r * (b - a);
            fd = f(d);
        }
    }
    0.5 * (a + b)
}

#[test]
fn cma_es_finds_the_best_jump_speed_that_a_scan_and_golden_section_find() {
    // The second method.
    let n = 64;
    let scan: Vec<(f64, f64)> = (0..=n)
        .map(|i| {
            let s = LO + (HI - LO) * i as f64 / n as f64;
            (s, first_apex(s))
        })
        .collect();
    let i_max = (0..=n)
        .max_by(|&i, &j| scan[i].1.total_cmp(&scan[j].1))
        .unwrap();
    assert!(0 < i_max && i_max < n, "an interior maximum: {scan:?}");
    // One maximum: the scan rises to it and does not rise again.
    for w in scan[..=i_max].windows(2) {
        assert!(w[1].1 > w[0].1, "rising before the maximum: {w:?}");
    }
    for w in scan[i_max..].windows(2) {
        assert!(w[1].1 <= w[0].1 + 1e-12, "not rising after it: {w:?}");
    }
    let s_star = golden_max(first_apex, scan[i_max - 1].0, scan[i_max + 1].0, 1e-6);
    let f_star = first_apex(s_star);
    // Near the maximum f = f* − κ (s − s*)² / 2; κ from the scan's three
    // points around it.
    let h = (HI - LO) / n as f64;
    let kappa = (2.0 * scan[i_max].1 - scan[i_max - 1].1 - scan[i_max + 1].1) / (h * h);
    assert!(kappa > 0.0);
    eprintln!("second method: best jump speed {s_star:.6} rad/s, first apex {f_star:.9} BL, curvature {kappa:e} BL/(rad/s)²");

    // The search, in a normalised variable (the family's box mapped to
    // [0, 1]), five seeds, from the middle of the box: from the paper's
    // 200 rad/s it would start on the plateau of jumps that lift off
    // before reaching their speed, where nothing tells it which way to go.
    let speed = |x: f64| LO + (HI - LO) * x.clamp(0.0, 1.0);
    for seed in 1..=5 {
        let o = SearchOptions {
            seed,
            sigma: 0.3,
            max_generations: 200,
            ..SearchOptions::default()
        };
        let r = minimize(|x| -first_apex(speed(x[0])), &[0.5], &o, |_| {}).unwrap();
        let s = speed(r.best_x[0]);
        let f = first_apex(s);
        eprintln!(
            "seed {seed}: {s:.6} rad/s, {f:.9} BL ({} generations)",
            r.generations
        );
        // Stated tolerance: the value to 1e-9 BL of the second method's
        // (the objective's own resolution: events located to 1e-12 s, the
        // rolling integrated at rtol 1e-9), and so the speed to
        // sqrt(2 · 1e-9 / κ).
        let tol_s = (2.0 * 1e-9 / kappa).sqrt();
        assert!(f >= f_star - 1e-9, "seed {seed}: {f} < {f_star}");
        assert!(
            (s - s_star).abs() < tol_s,
            "seed {seed}: {s} vs {s_star} (tolerance {tol_s})"
        );
    }
}
