//! `gfmcheck audit`: a whole test campaign through [`crate::check`], one result row per test.
//!
//! A [`Campaign`] (a folder by convention, a TOML manifest or a CSV case sheet) is checked
//! in parallel (rayon, every core), every OCP solved once for the campaign through one
//! [`BoundCache`] (in memory, and under `OUT/cache/bounds/` so that a rerun or another shard
//! reuses it). A test that cannot be checked (a bad file, a solver failure) is a row with its
//! error, never the end of the campaign. A rerun skips a test whose inputs are unchanged
//! (the SHA-256 of every file it read, its description, its pack and the gfmcheck version),
//! reading nothing beyond hashing and solving nothing. `--shard K/N` checks a deterministic
//! subset; [`merge`] combines shard outputs into the outputs one run gives, byte for byte.
//!
//! The outputs (`results.jsonl`, `results.csv`, `summary.md`, `summary.html`, per-test
//! reports under `tests/`) are a function of the result rows only: no time, no machine, no
//! shard enters them. This module schedules nothing: a cluster's scheduler runs the shards.
//! Rendering is [`crate::report`]'s; the classes are [`crate::check`]'s.

pub mod campaign;
pub mod manifest;
pub mod results;
pub mod summary;

pub use campaign::{Campaign, TestSpec};
pub use results::Row;

use crate::bound::cache::{BoundCache, CacheStats};
use crate::check::{self, CheckInput, CheckRequest, StageTimes};
use crate::error::{Error, Result};
use crate::mono::MonoSettings;
use crate::report::ReportFormat;
use rayon::prelude::*;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

/// How to run a campaign.
#[derive(Debug, Clone)]
pub struct AuditOptions {
    /// Output folder (created).
    pub out_dir: PathBuf,
    /// Per-test report formats.
    pub formats: Vec<ReportFormat>,
    /// The pack of tests that name none (`None`: [`crate::rules::DEFAULT_PACK`]).
    pub rules: Option<String>,
    /// `(k, n)`: check only shard `k` of `n` (1-based).
    pub shard: Option<(usize, usize)>,
    /// Check every test again, unchanged or not.
    pub force: bool,
    /// I_mono search settings of every check.
    pub mono: MonoSettings,
}

/// Where a campaign's progress is reported (the binary draws a bar or prints lines).
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// Tests finished so far (checked, failed or skipped).
    pub done: usize,
    /// Tests in this run (this shard).
    pub total: usize,
    /// The test just finished.
    pub test_id: &'a str,
    /// Its class, `error`, or `unchanged` when skipped.
    pub outcome: &'a str,
}

/// What a run did, for the closing line and the benchmark (not part of the outputs).
#[derive(Debug, Clone, Default)]
pub struct AuditStats {
    /// Tests in this run.
    pub tests: usize,
    /// Tests checked now.
    pub checked: usize,
    /// Tests whose previous row was kept (inputs unchanged).
    pub unchanged: usize,
    /// Tests whose row is an error.
    pub errors: usize,
    /// How the OCP solves were served.
    pub cache: CacheStats,
    /// Summed stage times of the checks (s), and rendering (s).
    pub times: StageTimes,
    /// Rendering of per-test reports and the summary (s).
    pub render_s: f64,
    /// Wall time (s).
    pub wall_s: f64,
}

/// The result of a run: its rows (sorted by test id), the exit code and the statistics.
#[derive(Debug, Clone)]
pub struct AuditOutcome {
    /// Every row of the output folder (this run's tests).
    pub rows: Vec<Row>,
    /// Worst row's exit code (see [`results::exit_code`]).
    pub exit_code: u8,
    /// What the run did.
    pub stats: AuditStats,
}

/// Checks the campaign (or its shard) and writes the outputs under `opts.out_dir`.
/// Errors only for what stops every test: an unwritable output folder, a bad shard.
pub fn run(
    campaign: &Campaign,
    opts: &AuditOptions,
    progress: &(dyn Fn(Progress) + Sync),
) -> Result<AuditOutcome> {
    let start = Instant::now();
    let tests: Vec<&TestSpec> = match opts.shard {
        Some((k, n)) => {
            check_shard(k, n)?;
            campaign.shard(k, n)
        }
        None => campaign.tests.iter().collect(),
    };
    results::prepare(&opts.out_dir)?;
    let _lock = results::lock(&opts.out_dir)?;
    let previous = if opts.force {
        Default::default()
    } else {
        results::previous(&opts.out_dir)
    };
    let store = BoundCache::on_disk(&opts.out_dir.join("cache").join("bounds"));
    let done = AtomicUsize::new(0);
    let total = tests.len();
    let default_pack = opts.rules.as_deref();
    let report = |t: &TestSpec, outcome: &str| {
        progress(Progress {
            done: done.fetch_add(1, Ordering::Relaxed) + 1,
            total,
            test_id: &t.id,
            outcome,
        })
    };
    // Rows whose inputs are unchanged are kept (hashing only).
    let kept: Vec<Option<Row>> = tests
        .par_iter()
        .map(|t| {
            let row = previous
                .get(&t.id)
                .filter(|row| results::unchanged(row, t, default_pack, opts))
                .cloned();
            if row.is_some() {
                report(t, "unchanged");
            }
            row
        })
        .collect();
    let todo: Vec<usize> = (0..tests.len()).filter(|&k| kept[k].is_none()).collect();
    let inputs: Vec<Result<CheckInput>> = todo
        .par_iter()
        .map(|&k| resolve(tests[k], default_pack, &opts.mono))
        .collect();
    // The first test of each set of conditions runs first, the sets side by side: it solves
    // the searches every test of its set shares, while the other threads solve other sets'
    // (the rest would otherwise wait for those solves). Then the rest, in parallel.
    let (lead, rest) = waves(&inputs);
    let mut checked: Vec<Option<(Row, StageTimes, f64)>> = vec![None; todo.len()];
    for wave in [lead, rest] {
        let out: Vec<(usize, (Row, StageTimes, f64))> = wave
            .par_iter()
            .map(|&j| {
                let t = tests[todo[j]];
                let r = check_one(t, &inputs[j], opts, &store);
                report(t, r.0.class().unwrap_or("error"));
                (j, r)
            })
            .collect();
        for (j, r) in out {
            checked[j] = Some(r);
        }
    }
    let mut checked = checked.into_iter().flatten();
    let outcomes: Vec<(Row, Option<(StageTimes, f64)>)> = kept
        .into_iter()
        .map(|k| match k {
            Some(row) => Some((row, None)),
            None => checked.next().map(|(row, t, r)| (row, Some((t, r)))),
        })
        .collect::<Option<_>>()
        .unwrap_or_default();
    let mut stats = AuditStats {
        tests: total,
        ..AuditStats::default()
    };
    let mut rows = Vec::with_capacity(outcomes.len());
    let mut rendered = 0.0;
    for (row, times) in outcomes {
        match times {
            Some((t, render_s)) => {
                rendered += render_s;
                stats.checked += 1;
                stats.times.read_s += t.read_s;
                stats.times.bound_s += t.bound_s;
                stats.times.classify_s += t.classify_s;
            }
            None => stats.unchanged += 1,
        }
        stats.errors += usize::from(row.class().is_none());
        rows.push(row);
    }
    let render_start = Instant::now();
    results::write_all(&opts.out_dir, &rows)?;
    stats.render_s = rendered + render_start.elapsed().as_secs_f64();
    stats.cache = store.stats();
    stats.wall_s = start.elapsed().as_secs_f64();
    Ok(AuditOutcome {
        exit_code: results::exit_code(&rows),
        rows,
        stats,
    })
}

/// Combines the outputs of shard runs (`dirs`) into `out_dir`: the rows (each test once),
/// their per-test reports, and the summaries one run of the whole campaign gives.
pub fn merge(dirs: &[PathBuf], out_dir: &Path) -> Result<AuditOutcome> {
    let start = Instant::now();
    let rows = results::merge(dirs, out_dir)?;
    let stats = AuditStats {
        tests: rows.len(),
        unchanged: rows.len(),
        errors: rows.iter().filter(|r| r.class().is_none()).count(),
        wall_s: start.elapsed().as_secs_f64(),
        ..AuditStats::default()
    };
    Ok(AuditOutcome {
        exit_code: results::exit_code(&rows),
        rows,
        stats,
    })
}

fn check_shard(k: usize, n: usize) -> Result<()> {
    if n == 0 || k == 0 || k > n {
        return Err(Error::Settings {
            field: "shard",
            value: k as f64,
            reason: format!(
                "shard {k}/{n}: K counts from 1 to N (a 0-based index such as \
                 $JOB_COMPLETION_INDEX needs +1)"
            ),
        });
    }
    Ok(())
}

/// Checks one test and renders its reports: the row, the stage times and the render time.
fn check_one(
    t: &TestSpec,
    input: &Result<CheckInput>,
    opts: &AuditOptions,
    store: &BoundCache,
) -> (Row, StageTimes, f64) {
    let pack = opts.rules.as_deref();
    let failed = |input: Option<&CheckInput>, e: &Error| {
        let row = results::error_row(t, opts, input, &RowError::from_error(e));
        (row, StageTimes::default(), 0.0)
    };
    let input = match input {
        Ok(i) => i,
        Err(e) => return failed(None, e),
    };
    match check::run_sharing(input, store) {
        Ok(r) => {
            let render = Instant::now();
            let row = results::checked_row(t, pack, opts, input, &r);
            (row, r.timings, render.elapsed().as_secs_f64())
        }
        Err(e) => failed(Some(input), &e),
    }
}

/// Indices of `inputs` in two waves: the first test of each set of conditions and
/// conventions (what determines its OCPs), then every other one.
fn waves(inputs: &[Result<CheckInput>]) -> (Vec<usize>, Vec<usize>) {
    let mut seen = std::collections::HashSet::new();
    let (mut lead, mut rest) = (Vec::new(), Vec::new());
    for (j, i) in inputs.iter().enumerate() {
        let key = i.as_ref().ok().map(|i| {
            serde_json::to_string(&(&i.conditions, &i.bound, i.i_max_pu.to_bits()))
                .unwrap_or_default()
        });
        if key.is_some_and(|k| seen.insert(k)) {
            lead.push(j);
        } else {
            rest.push(j);
        }
    }
    (lead, rest)
}

/// An error as a row records it: its kind and its message.
#[derive(Debug, Clone)]
pub struct RowError {
    /// `input` (a file or a declaration), `solver` (an OCP not solved), `output` (a report
    /// that could not be written) or `other`.
    pub kind: &'static str,
    /// The message, as `check` prints it.
    pub message: String,
}

impl RowError {
    fn from_error(e: &Error) -> Self {
        let kind = match e {
            Error::Input(_) => "input",
            Error::Solver { .. } => "solver",
            _ => "other",
        };
        RowError {
            kind,
            message: e.to_string(),
        }
    }
}

/// The check input of a test: its layers, its pack (the test's, else the campaign's).
pub fn resolve(
    t: &TestSpec,
    default_pack: Option<&str>,
    mono: &MonoSettings,
) -> Result<CheckInput> {
    if let Some(p) = &t.problem {
        return Err(Error::Input(p.clone()));
    }
    let inline = t.declarations().map_err(Error::Input)?;
    CheckInput::resolve(CheckRequest {
        trace_path: t.trace.clone(),
        defaults_paths: t.conditions_files.clone(),
        conditions_path: None,
        inline,
        flags: Default::default(),
        rules: t.rules.clone().or(default_pack.map(str::to_string)),
        mono: mono.clone(),
    })
}
