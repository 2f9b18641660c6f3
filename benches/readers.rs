//! Reader throughput on 1 M rows × 10 channels (+ time): a numeric CSV and a PSCAD `.out`
//! in PSCAD's own number format, and COMTRADE BINARY32/FLOAT32 `.dat` records. Reported as
//! bytes/s of input. Memory is measured on the CLI (`/usr/bin/time -v gfmcheck inspect`),
//! see the closing note of issue 3.

use criterion::{criterion_group, criterion_main, Criterion, Throughput};
use gfmcheck::trace::comtrade::{self, DatFormat};
use gfmcheck::trace::{delimited, pscad, Channel, ReadOptions, Trace, TraceMeta};
use std::hint::black_box;

const ROWS: usize = 1_000_000;
const CHANNELS: usize = 10;

fn synthetic() -> Trace {
    let time_s: Vec<f64> = (0..ROWS).map(|k| k as f64 * 2e-5).collect();
    let channels = (0..CHANNELS)
        .map(|c| Channel {
            name: format!("Main:ch{c}"),
            unit: "pu".into(),
            values: time_s
                .iter()
                .map(|t| (377.0 * t + c as f64).sin() * (1.0 + 0.1 * c as f64))
                .collect(),
        })
        .collect();
    Trace {
        time_s,
        channels,
        meta: TraceMeta::default(),
    }
}

/// PSCAD-style `.out` text: title line, then Fortran-like `0.12345678901234E-03` columns.
fn pscad_out(t: &Trace) -> String {
    let mut s = String::with_capacity(ROWS * (CHANNELS + 1) * 24);
    s.push_str("                                                                        \n");
    for k in 0..t.samples() {
        s.push_str(&format!("  {:22.14E}", t.time_s[k]));
        for c in &t.channels {
            s.push_str(&format!("  {:22.14E}", c.values[k]));
        }
        s.push('\n');
    }
    s
}

fn benches(c: &mut Criterion) {
    let t = synthetic();
    let opts = ReadOptions::default();
    let mut g = c.benchmark_group("readers_1M_rows_10_channels");
    g.sample_size(10);
    let text = delimited::write(&t, ',', false);
    g.throughput(Throughput::Bytes(text.len() as u64));
    g.bench_function("csv", |b| {
        b.iter(|| {
            delimited::parse_bytes("bench.csv", black_box(text.as_bytes()), &opts).expect("reads")
        })
    });
    let out = pscad_out(&t);
    g.throughput(Throughput::Bytes(out.len() as u64));
    let cols: Vec<usize> = (1..=CHANNELS).collect();
    g.bench_function("pscad_out", |b| {
        b.iter(|| {
            pscad::parse_out(
                "bench_01.out",
                black_box(out.as_bytes()),
                out.len() as u64,
                CHANNELS + 1,
                &cols,
            )
            .expect("reads")
        })
    });
    let two = ReadOptions {
        keep: Some(vec!["Main:ch0".into(), "Main:ch1".into()]),
        ..ReadOptions::default()
    };
    for (name, fmt) in [
        ("comtrade_binary32", DatFormat::Binary32),
        ("comtrade_float32", DatFormat::Float32),
    ] {
        let (cfg, dat) = comtrade::write(&t, "BENCH", fmt);
        g.throughput(Throughput::Bytes(dat.len() as u64));
        g.bench_function(name, |b| {
            b.iter(|| {
                comtrade::parse("bench.cfg", cfg.as_bytes(), black_box(&dat), &opts).expect("reads")
            })
        });
        // Only the two channels a check maps (P_poi, |i2|) are decoded and kept.
        g.bench_function(format!("{name}_keep2"), |b| {
            b.iter(|| {
                comtrade::parse("bench.cfg", cfg.as_bytes(), black_box(&dat), &two).expect("reads")
            })
        });
    }
    g.finish();
}

criterion_group!(reader_benches, benches);
criterion_main!(reader_benches);
