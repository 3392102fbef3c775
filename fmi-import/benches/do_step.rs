//! Cost of one fmi2DoStep through fmi-import, for WheelPendulum (built-in
//! vertical jump, 1 ms steps while rolling, from t = 1 s) next to the
//! trivial FMU (tests/trivial, whose DoStep only adds h to the time), so
//! the importer's own overhead and the model's cost can be told apart.
//!
//! Each iteration is one step. Steps run in batches of 1000 starting from a
//! state saved at t = 1 s, restored (untimed) before each batch, so every
//! batch simulates the same stretch 1 s ≤ t < 2 s.
//!
//! `cargo bench -p fmi-import --bench do_step`; compare with
//! `benches/fmpy_do_step.py`, which times the same through fmpy.

#[path = "../tests/support/mod.rs"]
mod support;

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use fmi_import::{Fmu, FmuState, Instance, StepStatus};

const H: f64 = 1e-3;
const T0: f64 = 1.0;
const BATCH: u64 = 1000;

/// An instance stepped to T0, and its state there.
fn prepare(fmu: &Fmu, setup: impl Fn(&Instance)) -> Instance {
    let inst = fmu.instantiate("bench", false, false).unwrap();
    setup(&inst);
    inst.initialize(0.0, None).unwrap();
    let n = (T0 / H).round() as u32;
    for k in 0..n {
        assert_eq!(
            inst.do_step(k as f64 * H, H, false).unwrap(),
            StepStatus::Ok
        );
    }
    inst
}

fn time_steps(inst: &Instance, saved: &FmuState<'_>, iters: u64) -> Duration {
    let mut total = Duration::ZERO;
    let mut left = iters;
    while left > 0 {
        let n = left.min(BATCH);
        inst.set_fmu_state(saved).unwrap();
        let start = Instant::now();
        for k in 0..n {
            let status = inst.do_step(black_box(T0 + k as f64 * H), H, false);
            black_box(status.unwrap());
        }
        total += start.elapsed();
        left -= n;
    }
    total
}

fn do_step(c: &mut Criterion) {
    let wheel = Fmu::open(support::wheel_pendulum_fmu()).unwrap();
    let trivial = Fmu::open(support::trivial_fmu()).unwrap();
    let wheel_inst = prepare(&wheel, |i| i.set_integer_by_name("reference", 1).unwrap());
    let trivial_inst = prepare(&trivial, |_| {});
    let wheel_at_t0 = wheel_inst.get_fmu_state().unwrap();
    let trivial_at_t0 = trivial_inst.get_fmu_state().unwrap();

    let mut group = c.benchmark_group("do_step");
    group.throughput(Throughput::Elements(1));
    group.bench_function("WheelPendulum", |b| {
        b.iter_custom(|iters| time_steps(&wheel_inst, &wheel_at_t0, iters))
    });
    group.bench_function("Trivial", |b| {
        b.iter_custom(|iters| time_steps(&trivial_inst, &trivial_at_t0, iters))
    });
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default()
        .sample_size(40)
        .warm_up_time(Duration::from_secs(2))
        .measurement_time(Duration::from_secs(6));
    targets = do_step
}
criterion_main!(benches);
