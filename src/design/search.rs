//! Seeded CMA-ES (the `cmaes` crate) with each generation evaluated in
//! parallel on the current rayon pool.
//!
//! Reproducible at any thread count: the crate samples a generation from
//! its seeded generator on one thread, evaluates the points with rayon and
//! collects the values in sample order (`collect` on an indexed parallel
//! iterator keeps the order), then ranks and updates on one thread. A
//! point's value depends on the point alone, so the same seed gives the
//! same generations, bit for bit, on 1 or N threads. The covariance update
//! is kept serial (`parallel_update(false)`): a parallel sum could be
//! reduced in a different order.
//!
//! A search can be stopped from outside (a signal): it then ends after the
//! generations completed, with their best.

use cmaes::{CMAESOptions, DVector, TerminationReason};

#[derive(Debug, Clone, PartialEq)]
pub struct SearchOptions {
    pub seed: u64,
    /// Points per generation; `None`: the crate's default `4 + 3 ln n`.
    pub population: Option<usize>,
    pub max_generations: usize,
    /// Initial step size, in the units of the (normalised) variables.
    pub sigma: f64,
    /// Stop when the spread of the best values over recent generations and
    /// of the current one falls below this.
    pub tol_fun: f64,
}

impl Default for SearchOptions {
    fn default() -> Self {
        SearchOptions {
            seed: 1,
            population: None,
            max_generations: 100,
            sigma: 0.3,
            tol_fun: 1e-12,
        }
    }
}

/// One generation, for the convergence log.
#[derive(Debug, Clone, PartialEq)]
pub struct Generation {
    pub index: usize,
    pub evals: usize,
    /// Best value of this generation, and where.
    pub best: f64,
    pub x: Vec<f64>,
    /// Best value so far, and where.
    pub best_so_far: f64,
    pub best_x: Vec<f64>,
    pub sigma: f64,
}

#[derive(Debug, Clone, PartialEq)]
pub struct SearchResult {
    pub best_x: Vec<f64>,
    pub best_f: f64,
    pub evals: usize,
    pub generations: usize,
    /// Why it stopped (the crate's termination reasons, or `Interrupted`).
    pub stopped: Vec<String>,
    /// `stop` asked it to end: the result is of the generations completed
    /// before (none: the start point, `best_f` infinite).
    pub interrupted: bool,
}

/// What the objective returns for the points of a generation that `stop`
/// cut short: finite, as the crate requires, and never used (the
/// generation is dropped).
const CUT_SHORT: f64 = 1e30;

/// Minimises `f` from `x0`, calling `on_generation` after each generation.
/// `f` must return finite values (the crate stops at a non-finite one).
pub fn minimize<F>(
    f: F,
    x0: &[f64],
    opts: &SearchOptions,
    on_generation: impl FnMut(&Generation),
) -> Result<SearchResult, String>
where
    F: Fn(&[f64]) -> f64 + Sync,
{
    minimize_until(f, x0, opts, || false, on_generation)
}

/// [`minimize`] that ends early once `stop()` is true: the points not yet
/// evaluated are skipped, the generation they belong to is dropped (some
/// of its values are not the objective's), and the result is that of the
/// generations completed.
pub fn minimize_until<F, S>(
    f: F,
    x0: &[f64],
    opts: &SearchOptions,
    stop: S,
    mut on_generation: impl FnMut(&Generation),
) -> Result<SearchResult, String>
where
    F: Fn(&[f64]) -> f64 + Sync,
    S: Fn() -> bool + Sync,
{
    let mut o = CMAESOptions::new(x0.to_vec(), opts.sigma)
        .seed(opts.seed)
        .parallel_update(false)
        .max_generations(opts.max_generations)
        .tol_fun(opts.tol_fun);
    if let Some(p) = opts.population {
        o = o.population_size(p);
    }
    let objective = |x: &DVector<f64>| {
        if stop() {
            CUT_SHORT
        } else {
            f(x.as_slice())
        }
    };
    let mut es = o
        .build(objective)
        .map_err(|e| format!("CMA-ES options: {e:?}"))?;
    let mut best_so_far = f64::INFINITY;
    let mut best_x = x0.to_vec();
    let (mut generations, mut evals) = (0, 0);
    let mut interrupted = false;
    let reasons: Vec<TerminationReason> = loop {
        if stop() {
            interrupted = true;
            break Vec::new();
        }
        let done = es.next_parallel();
        // Set at any time during the generation, the flag is still set
        // now: a generation with a cut-short value never counts.
        if stop() {
            interrupted = true;
            break Vec::new();
        }
        generations = es.generation();
        evals = es.function_evals();
        if let Some(b) = es.current_best_individual() {
            if b.value < best_so_far {
                best_so_far = b.value;
                best_x = b.point.as_slice().to_vec();
            }
            on_generation(&Generation {
                index: es.generation(),
                evals: es.function_evals(),
                best: b.value,
                x: b.point.as_slice().to_vec(),
                best_so_far,
                best_x: best_x.clone(),
                sigma: es.sigma(),
            });
        }
        if let Some(d) = done {
            break d.reasons;
        }
    };
    let mut stopped: Vec<String> = reasons.iter().map(|r| format!("{r:?}")).collect();
    if interrupted {
        stopped.push("Interrupted".into());
    }
    Ok(SearchResult {
        best_x,
        best_f: best_so_far,
        evals,
        generations,
        stopped,
        interrupted,
    })
}
