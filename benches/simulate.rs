//! Speed of the reference-model simulator: 300 ms of simulated time at a 10 µs step (30,000
//! RK4 steps of the 6 network + 15–20 controller states, recording every 50 µs), per model.
//! Target (issue 11): ≤ 50 ms wall per model.

use criterion::{criterion_group, criterion_main, Criterion};
use gfmcheck::conditions::TestConditions;
use gfmcheck::sim::model::Model;
use gfmcheck::sim::SimSettings;
use std::hint::black_box;

fn simulate(c: &mut Criterion) {
    let s = SimSettings {
        step_s: 1e-5,
        duration_s: 0.3,
        t0_s: 0.1,
        output_step_s: 5e-5,
    };
    let conditions = TestConditions::new();
    let mut g = c.benchmark_group("simulate_300ms_at_10us");
    g.sample_size(20);
    for kind in ["droop", "vsm", "hybrid"] {
        let model = Model::resolve(kind).unwrap();
        g.bench_function(kind, |b| {
            b.iter(|| black_box(model.simulate(&conditions, 1.4, &s).unwrap()))
        });
    }
    g.finish();
}

criterion_group!(benches, simulate);
criterion_main!(benches);
