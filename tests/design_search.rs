//! The jump designer's search: CMA-ES finds known optima of analytic test
//! functions from several seeds, the same seed gives the same result, one
//! thread gives what two give, and on the model it beats the paper's
//! vertical jump on the paper's own objective under the same limits.

use wheelbot::cli::optimize::{search, Found, Problem};
use wheelbot::cli::run;
use wheelbot::control::{Profile, Reference};
use wheelbot::design::family::{DEFAULT_PSI_DOT_MAX, PAPER_VERTICAL};
use wheelbot::design::{evaluate, minimize, Family, Objective, Parametrisation, SearchOptions};
use wheelbot::sim::Config;

fn opts(seed: u64, gens: usize) -> SearchOptions {
    SearchOptions {
        seed,
        max_generations: gens,
        ..SearchOptions::default()
    }
}

#[test]
fn finds_the_minimum_of_a_shifted_sphere_from_several_seeds() {
    // Minimum 0 at c; from 0 with step 1 in 4-D, 300 generations are far
    // more than CMA-ES needs (it converges linearly on a sphere).
    let c = [0.3, -1.2, 2.0, 0.7];
    let f = |x: &[f64]| x.iter().zip(c).map(|(a, b)| (a - b) * (a - b)).sum::<f64>();
    for seed in 1..=5 {
        let o = SearchOptions {
            sigma: 1.0,
            max_generations: 300,
            ..opts(seed, 300)
        };
        let r = minimize(f, &[0.0; 4], &o, |_| {}).unwrap();
        for (x, c) in r.best_x.iter().zip(c) {
            assert!((x - c).abs() < 1e-5, "seed {seed}: {:?}", r.best_x);
        }
    }
}

#[test]
fn finds_the_minimum_of_rosenbrock_from_several_seeds() {
    // 3-D Rosenbrock: minimum 0 at (1, 1, 1), in a curved valley.
    let f = |x: &[f64]| {
        (0..x.len() - 1)
            .map(|i| 100.0 * (x[i + 1] - x[i] * x[i]).powi(2) + (1.0 - x[i]).powi(2))
            .sum::<f64>()
    };
    for seed in 1..=5 {
        let o = SearchOptions {
            sigma: 0.5,
            ..opts(seed, 2000)
        };
        let r = minimize(f, &[-1.0, 0.5, 0.0], &o, |_| {}).unwrap();
        for x in &r.best_x {
            assert!((x - 1.0).abs() < 1e-4, "seed {seed}: {:?}", r.best_x);
        }
    }
}

fn first_apex_problem() -> Problem {
    Problem {
        base: Config::default(),
        par: Parametrisation {
            family: Family::Paper,
            psi_dot_max: DEFAULT_PSI_DOT_MAX,
        },
        objective: Objective::parse("first-apex").unwrap(),
        dt: 1e-3,
        t_end: 8.0,
    }
}

fn on_pool(threads: usize, prob: &Problem, o: &SearchOptions) -> Found {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(|| search(prob, o, || {})).unwrap()
}

#[test]
fn the_same_seed_gives_the_same_result_and_another_seed_another() {
    let prob = first_apex_problem();
    let a = on_pool(2, &prob, &opts(7, 6));
    let b = on_pool(2, &prob, &opts(7, 6));
    assert_eq!(a.parameters, b.parameters);
    assert_eq!(a.log, b.log);
    let c = on_pool(2, &prob, &opts(8, 6));
    assert_ne!(a.log, c.log);
}

#[test]
fn one_thread_gives_what_two_threads_give() {
    let prob = first_apex_problem();
    let one = on_pool(1, &prob, &opts(3, 6));
    let two = on_pool(2, &prob, &opts(3, 6));
    assert_eq!(one.parameters, two.parameters);
    assert_eq!(one.score.to_bits(), two.score.to_bits());
    assert_eq!(one.value.map(f64::to_bits), two.value.map(f64::to_bits));
    assert_eq!(one.log, two.log);
}

#[test]
fn the_cheap_evaluation_equals_a_whole_run() {
    // evaluate() keeps only event rows and may stop early; its flights
    // must be those of the full run that `simulate` makes.
    for obj in [
        "first-apex",
        "flight-distance:3",
        "total-distance",
        "max-apex",
    ] {
        let obj = Objective::parse(obj).unwrap();
        let cfg = Config {
            reference: Reference::Profile(Profile::HorizontalJump),
            ..Config::default()
        };
        let e = evaluate(cfg.clone(), &obj, 1e-3, 8.0).unwrap();
        let full = run::run(cfg, 1e-3, 8.0).unwrap();
        assert_eq!(e.value, obj.value(&full.summary.flights), "{}", obj.name());
        let n = e
            .flights
            .iter()
            .filter(|f| f.landing_time.is_some())
            .count();
        assert_eq!(e.flights[..n], full.summary.flights[..n]);
    }
}

#[test]
fn beats_the_papers_vertical_jump_on_its_first_apex() {
    let prob = first_apex_problem();
    let paper = prob
        .paper_vertical_value()
        .unwrap()
        .expect("the paper's vertical jump lifts off");
    assert!(paper > 0.0);
    // The search starts at the paper's profile; 25 generations of 16.
    let o = SearchOptions {
        population: Some(16),
        ..opts(1, 25)
    };
    let found = on_pool(2, &prob, &o);
    let p: Vec<f64> = found.parameters.iter().map(|(_, v)| *v).collect();
    let value = found.value.expect("the best run lifts off");
    eprintln!(
        "first apex: optimised {:.4} BL, paper {:.4} BL (+{:.1} %) at {:?}",
        value,
        paper,
        100.0 * (value / paper - 1.0),
        found.parameters
    );
    // Under the same limits: the reference stays within the speed limit and
    // the model (tau_max, mu, e_n) is the paper profile's.
    let r = Reference::Table(prob.par.table(&p));
    for i in 0..8000 {
        assert!(r.value(i as f64 * 1e-3, 0.0).abs() <= DEFAULT_PSI_DOT_MAX);
    }
    assert!(value > paper, "{value} <= {paper}");
    // The paper's own point is in the family and scores the paper's value.
    let own = evaluate(
        prob.config(&PAPER_VERTICAL).unwrap(),
        &prob.objective,
        1e-3,
        8.0,
    )
    .unwrap();
    assert!((own.value.unwrap() - paper).abs() < 1e-9);
}
