//! `advance` allocates nothing: a counting global allocator watches a
//! stretch of rolling and the whole jump with its events, in the paper's
//! model and through 8 s of slips, impacts and flights in the full one.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use wheelbot::control::{Profile, Reference};
use wheelbot::sim::{Config, ContactModel, Stepper};

struct Counting;
static ALLOCS: AtomicUsize = AtomicUsize::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, l: Layout) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
        unsafe { System.alloc(l) }
    }
    unsafe fn dealloc(&self, p: *mut u8, l: Layout) {
        unsafe { System.dealloc(p, l) }
    }
    unsafe fn realloc(&self, p: *mut u8, l: Layout, n: usize) -> *mut u8 {
        ALLOCS.fetch_add(1, Ordering::SeqCst);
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
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut steps = 0;
    let mut events = 0;
    while steps < (t_end * 1e3) as u32 && !st.advance(1e-3).unwrap().terminated {
        std::hint::black_box(st.outputs());
        events += st.new_events().len();
        steps += 1;
    }
    (ALLOCS.load(Ordering::SeqCst) - before, steps, events)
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
