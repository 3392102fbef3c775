//! `advance` allocates nothing: a counting global allocator watches a
//! stretch of rolling and the whole jump with its events.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::atomic::{AtomicUsize, Ordering};
use wheelbot::control::{Profile, Reference};
use wheelbot::sim::{Config, Stepper};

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

#[test]
fn advance_does_not_touch_the_heap() {
    let cfg = Config {
        reference: Reference::Profile(Profile::VerticalJump),
        ..Config::default()
    };
    let mut st = Stepper::new(cfg).unwrap();
    let before = ALLOCS.load(Ordering::SeqCst);
    let mut steps = 0;
    while !st.advance(1e-3).unwrap().terminated {
        std::hint::black_box(st.outputs());
        steps += 1;
    }
    let after = ALLOCS.load(Ordering::SeqCst);
    assert!(steps > 5000 && !st.events().is_empty());
    assert_eq!(
        after - before,
        0,
        "{} allocations in {steps} steps",
        after - before
    );
}
