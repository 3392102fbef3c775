//! `advance` allocates nothing: a counting global allocator watches a
//! stretch of rolling and the whole jump with its events, in the paper's
//! model and through 8 s of slips, impacts and flights in the full one;
//! and a whole run without its output grid (`run::summary`) allocates per
//! event row, never per step or grid point.

use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;
use wheelbot::control::{Profile, Reference};
use wheelbot::sim::{Config, ContactModel, Stepper};

struct Counting;

thread_local! {
    /// Allocations on this thread (the test harness allocates on its own
    /// threads while a test runs; a const-initialised `Cell` needs no
    /// allocation of its own).
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

fn allocs() -> usize {
    ALLOCS.with(Cell::get)
}

fn count_one() {
    // `try_with`: nothing to count once the thread's locals are gone.
    let _ = ALLOCS.try_with(|n| n.set(n.get() + 1));
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        count_one();
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        count_one();
        unsafe { System.realloc(p, l, n) }
    }
}

#[global_allocator]
static A: Counting = Counting;

/// Counts allocations over a run to `t_end` (or its end) in 1 ms steps;
/// returns (allocations, steps, events seen).
fn count(contact: ContactModel, t_end: f64) -> (usize, u32, usize) {
    let cfg = Config {
        reference: Reference::Profile(Profile::VerticalJump),
        contact,
        ..Config::default()
    };
    let mut st = Stepper::new(cfg).unwrap();
    let before = allocs();
    let mut steps = 0;
    let mut events = 0;
    while steps < (t_end * 1e3) as u32 && !st.advance(1e-3).unwrap().terminated {
        std::hint::black_box(st.outputs());
        events += st.new_events().len();
        steps += 1;
    }
    (allocs() - before, steps, events)
}

#[test]
fn advance_does_not_touch_the_heap() {
    let (allocs, steps, events) = count(ContactModel::Paper, 100.0);
    assert!(steps > 5000 && events > 0);
    assert_eq!(allocs, 0, "{allocs} allocations in {steps} steps");
    // The full model: many more events (slips, landings, bounces), and
    // the event list must not grow with them.
    let (allocs, steps, events) = count(ContactModel::Full, 8.0);
    assert!(
        steps == 8000 && events > 10,
        "{steps} steps, {events} events"
    );
    assert_eq!(allocs, 0, "{allocs} allocations in {steps} steps");
}

/// Allocations of one `run::summary` (what `wheelbot sweep` runs per row).
fn summary_allocs(cfg: &Config, dt: f64) -> (usize, u32) {
    let cfg = cfg.clone();
    let before = allocs();
    let s = wheelbot::cli::run::summary(cfg, dt, 8.0).unwrap();
    let n = allocs() - before;
    (n, s.jumps + s.landings)
}

/// A run without its output grid allocates for its set-up and its event
/// rows and flights (a vector that doubles), never per step or per grid
/// point: the same count at any grid, a handful in all.
#[test]
fn a_summary_run_allocates_per_event_not_per_step() {
    for contact in [ContactModel::Paper, ContactModel::Full] {
        let cfg = Config {
            reference: Reference::Profile(Profile::VerticalJump),
            contact,
            ..Config::default()
        };
        let (coarse, events) = summary_allocs(&cfg, 1e-3);
        let (fine, _) = summary_allocs(&cfg, 1e-5);
        assert_eq!(coarse, fine, "{contact:?}: allocations depend on the grid");
        assert!(events > 0);
        assert!(
            coarse <= 16,
            "{contact:?}: {coarse} allocations for {events} lift-offs and landings in ~750 steps"
        );
    }
}
