//! Speed of one full `check` (issue 8's target: ≤ 300 ms on 2 cores): the insufficient-margin
//! demo trace (−25°, I_max 1.3 pu) with the two-tier pack — reading and mapping, the
//! cross-checks, the optimum at I_max, the paper's and the measured I_mono, the equivalent
//! current, and the robustness study (8 variations, rayon over both cores).

use criterion::{criterion_group, criterion_main, Criterion};
use gfmcheck::check::{self, CheckInput, CheckRequest};
use gfmcheck::declaration::Declaration;
use std::hint::black_box;
use std::path::PathBuf;

fn benches(c: &mut Criterion) {
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("fixtures/demo");
    let input = CheckInput::resolve(CheckRequest {
        trace_path: root.join("insufficient_margin.csv"),
        conditions_path: Some(root.join("insufficient_margin.toml")),
        flags: Declaration::default(),
        ..CheckRequest::default()
    })
    .expect("demo case resolves");
    let mut g = c.benchmark_group("check");
    g.sample_size(10);
    g.bench_function("full_check_insufficient_margin", |b| {
        b.iter(|| check::run(black_box(&input)).expect("checks"))
    });
    g.finish();
}

criterion_group!(check_benches, benches);
criterion_main!(check_benches);
