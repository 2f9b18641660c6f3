//! Speed of the bound engine on the paper's −25° case at the default (converged) step:
//! one Phase-2 OCP solve, one I_mono search, and the full paper sweep
//! (7 angles × 3 I_th × 2 horizons, rayon over both cores).

use criterion::{criterion_group, criterion_main, Criterion};
use gfmcheck::bound::{self, BoundSettings};
use gfmcheck::conditions::TestConditions;
use gfmcheck::mono::{self, MonoSettings};
use gfmcheck::plant::Plant;
use gfmcheck::sweep::{self, SweepGrid};
use std::hint::black_box;

fn benches(c: &mut Criterion) {
    let cond = TestConditions::new();
    let plant = Plant::new(&cond).expect("base case");
    let s = BoundSettings::default();
    let ms = MonoSettings::default();
    c.bench_function("ocp_solve_-25deg_imax1.4", |b| {
        b.iter(|| bound::compute(black_box(&plant), &s, Some(1.4)).expect("solves"))
    });
    c.bench_function("i_mono_-25deg", |b| {
        b.iter(|| mono::search(black_box(&plant), &s, &ms).expect("search"))
    });
    let mut g = c.benchmark_group("sweep");
    g.sample_size(10);
    let grid = SweepGrid::paper(&cond);
    g.bench_function("paper_sweep_42_cases", |b| {
        b.iter(|| sweep::mono_sweep(black_box(&cond), &s, &ms, &grid).expect("valid grid"))
    });
    g.finish();
}

criterion_group!(bound_benches, benches);
criterion_main!(bound_benches);
