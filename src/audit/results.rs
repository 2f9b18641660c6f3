//! The result rows of a campaign and the files made from them.
//!
//! A row is the JSON object `check --format json` prints for the test, with `test_id` first
//! and one more key, `audit` (docs/audit.md has the schema): the test's plant, status
//! (`checked` or `error`), exit code, error, declared conditions, the inputs it read with
//! their SHA-256, the key that decides whether a rerun may keep the row, the per-test report
//! files and the P_poi overlay data of the summary plot. An error row has `test_id`, `class`
//! = null, `reasons` = [the error] and `audit`. Rows are written sorted by id, one per line.

use super::{AuditOptions, RowError, TestSpec};
use crate::check::{CheckInput, CheckReport};
use crate::error::{Error, InputError, Result};
use crate::mono::MonoSettings;
use crate::report::ReportFormat;
use crate::trace::source::{sha256_hex, Stream};
use serde_json::{json, Map, Value};
use std::collections::HashMap;
use std::path::{Path, PathBuf};

/// Results file (JSON lines).
pub const RESULTS_JSONL: &str = "results.jsonl";

/// One test's result row (a JSON object).
#[derive(Debug, Clone, PartialEq)]
pub struct Row(pub Map<String, Value>);

impl Row {
    /// The test id.
    pub fn id(&self) -> &str {
        self.0.get("test_id").and_then(Value::as_str).unwrap_or("")
    }

    /// The class, `None` for an error row.
    pub fn class(&self) -> Option<&str> {
        self.0.get("class").and_then(Value::as_str)
    }

    /// The row's `audit` object.
    pub fn audit(&self) -> &Value {
        self.0.get("audit").unwrap_or(&Value::Null)
    }

    /// The exit code `check` gives this test (2 or 3 for an error row).
    pub fn exit_code(&self) -> u8 {
        self.audit()["exit_code"]
            .as_u64()
            .map_or(2, |c| c.min(255) as u8)
    }

    /// A row with its floats [`crate::numfmt::tidy`] (as `check --format json` writes them).
    fn tidy(mut row: Map<String, Value>) -> Row {
        row.values_mut().for_each(crate::numfmt::tidy_json);
        Row(row)
    }

    /// The row as one line of JSON.
    pub fn to_line(&self) -> String {
        serde_json::to_string(&self.0).unwrap_or_default()
    }
}

/// The campaign's exit code: 2 when a test's input could not be used, else 1 when a test
/// fails, else 3 when a test is inconclusive (or its OCP unsolved), else 0.
pub fn exit_code(rows: &[Row]) -> u8 {
    let codes: Vec<u8> = rows.iter().map(Row::exit_code).collect();
    [2, 1, 3]
        .into_iter()
        .find(|c| codes.contains(c))
        .unwrap_or(0)
}

fn out_err(path: &Path, what: &str, e: impl std::fmt::Display) -> Error {
    Error::Input(InputError::new(
        &path.display().to_string(),
        None,
        format!("cannot {what}: {e}"),
        "choose an output folder you can write to (-o DIR)",
    ))
}

/// Creates the output folder.
pub fn prepare(out_dir: &Path) -> Result<()> {
    std::fs::create_dir_all(out_dir).map_err(|e| out_err(out_dir, "create the folder", e))
}

/// The lock a run holds on its output folder (`DIR/.lock`, released when dropped): two runs
/// writing one folder would interleave their rows and reports.
pub struct OutputLock {
    _file: std::fs::File,
}

/// Takes the output folder's lock, or refuses when another run holds it.
pub fn lock(out_dir: &Path) -> Result<OutputLock> {
    let path = out_dir.join(".lock");
    let file = std::fs::OpenOptions::new()
        .create(true)
        .truncate(false)
        .write(true)
        .open(&path)
        .map_err(|e| out_err(&path, "open the folder's lock", e))?;
    match file.try_lock() {
        Ok(()) => Ok(OutputLock { _file: file }),
        Err(std::fs::TryLockError::WouldBlock) => Err(Error::Input(InputError::new(
            &out_dir.display().to_string(),
            None,
            "another gfmcheck audit is writing this folder",
            "wait for it to finish, or give this run another -o folder",
        ))),
        Err(std::fs::TryLockError::Error(e)) => Err(out_err(&path, "lock the folder", e)),
    }
}

/// The rows of a previous run in `out_dir`, by id (none when there is no readable file;
/// unreadable lines are dropped, so those tests are checked again).
pub fn previous(out_dir: &Path) -> HashMap<String, Row> {
    read_rows(&out_dir.join(RESULTS_JSONL))
        .unwrap_or_default()
        .into_iter()
        .map(|r| (r.id().to_string(), r))
        .collect()
}

fn read_rows(path: &Path) -> std::io::Result<Vec<Row>> {
    let text = std::fs::read_to_string(path)?;
    Ok(text
        .lines()
        .filter_map(|l| match serde_json::from_str(l) {
            Ok(Value::Object(m)) => Some(Row(m)),
            _ => None,
        })
        .collect())
}

/// The SHA-256 of a file, streamed; `missing` when it cannot be read.
fn file_sha(path: &Path) -> String {
    Stream::open(path)
        .and_then(Stream::finish)
        .ok()
        .flatten()
        .unwrap_or_else(|| "missing".into())
}

/// The pack a test uses and the SHA-256 of its text (a file's bytes, a built-in's text).
fn pack_identity(t: &TestSpec, default_pack: Option<&str>) -> (String, String) {
    let arg = t
        .rules
        .clone()
        .or(default_pack.map(str::to_string))
        .unwrap_or_else(|| crate::rules::DEFAULT_PACK.to_string());
    let sha = if Path::new(&arg).exists() {
        file_sha(Path::new(&arg))
    } else {
        match crate::rules::builtin(arg.trim_end_matches(".toml")) {
            Some((_, text)) => sha256_hex(text.as_bytes()),
            None => "unresolved".into(),
        }
    };
    (arg, sha)
}

/// What decides whether a row may be kept: the gfmcheck build, the test's description, its
/// pack, every input file with its SHA-256, and the run's I_mono search settings (the
/// `audit` flags that change a result).
fn input_key(
    t: &TestSpec,
    pack_sha: &str,
    inputs: &[(String, String)],
    mono: &MonoSettings,
) -> String {
    let material = json!({
        "mono": mono,
        "gfmcheck": env!("CARGO_PKG_VERSION"),
        "git_commit": option_env!("GFMCHECK_GIT_COMMIT").unwrap_or("unknown"),
        "test": {"id": t.id, "plant": t.plant, "trace": t.trace, "conditions_files": t.conditions_files,
                 "inline": t.inline, "rules": t.rules},
        "pack_sha256": pack_sha,
        "inputs": inputs,
    });
    sha256_hex(&serde_json::to_vec(&material).unwrap_or_default())
}

fn recorded_inputs(row: &Row) -> Vec<(String, String)> {
    row.audit()["inputs"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter_map(|p| Some((p[0].as_str()?.to_string(), p[1].as_str()?.to_string())))
                .collect()
        })
        .unwrap_or_default()
}

/// Whether `row` (a previous run's) still holds for `t`: every input it read hashes as
/// before, the description and pack are the same, and its reports in the requested formats
/// exist. Reads nothing but the bytes it hashes.
pub fn unchanged(row: &Row, t: &TestSpec, default_pack: Option<&str>, opts: &AuditOptions) -> bool {
    let recorded = recorded_inputs(row);
    let now: Vec<(String, String)> = recorded
        .iter()
        .map(|(p, _)| (p.clone(), file_sha(Path::new(p))))
        .collect();
    let (_, pack_sha) = pack_identity(t, default_pack);
    // An error row has no reports to look for.
    let failed = row.audit()["status"].as_str() == Some("error");
    let reports_exist = failed
        || opts.formats.iter().all(|f| {
            row.audit()["reports"][ext(*f)]
                .as_str()
                .is_some_and(|r| opts.out_dir.join(r).is_file())
        });
    now == recorded
        && reports_exist
        && row.audit()["input_key"].as_str()
            == Some(input_key(t, &pack_sha, &now, &opts.mono).as_str())
}

/// File extension of a report format.
pub fn ext(f: ReportFormat) -> &'static str {
    match f {
        ReportFormat::Md => "md",
        ReportFormat::Html => "html",
        ReportFormat::Json => "json",
    }
}

/// The declared conditions the summary groups by.
fn declared(input: Option<&CheckInput>) -> Value {
    match input {
        Some(i) => json!({
            "dtheta_deg": i.conditions.dtheta_rad.to_degrees(),
            "p_pre_pu": i.conditions.p_pre_pu,
            "scr": i.conditions.scr,
            "xr": i.conditions.xr,
            "i_max_declared_pu": i.i_max_pu,
        }),
        None => {
            json!({"dtheta_deg": null, "p_pre_pu": null, "scr": null, "xr": null, "i_max_declared_pu": null})
        }
    }
}

/// Columns of the overlay plot data (a min/max pair per column).
const OVERLAY_COLUMNS: usize = 160;

/// P_poi after the jump for the summary's overlay: −20 ms to the Phase-2 window's end plus a
/// quarter (at least 100 ms), min/max-decimated, rounded to 1e-6 pu and 0.1 µs (plot data).
fn overlay(r: &CheckReport) -> Value {
    let Some(s) = &r.series else {
        return Value::Null;
    };
    let window_end_ms = r.bound.as_ref().map_or(0.0, |b| b.window_s.1 * 1e3);
    let last_ms = s.t_s.last().map_or(0.0, |t| t * 1e3);
    let end = (1.25 * window_end_ms).max(100.0).min(last_ms.max(-19.0));
    let pts = crate::series::decimate(&s.t_s, &s.p_poi_pu, (-20.0, end), OVERLAY_COLUMNS);
    let round = |v: f64, q: f64| (v / q).round() * q;
    json!({
        "t_ms": pts.iter().map(|p| round(p.0, 1e-4)).collect::<Vec<_>>(),
        "p_poi_pu": pts.iter().map(|p| round(p.1, 1e-6)).collect::<Vec<_>>(),
    })
}

/// What a row's `audit` object says beyond the test's description.
struct Meta<'a> {
    status: &'static str,
    exit_code: u8,
    error: Value,
    input: Option<&'a CheckInput>,
    inputs: Vec<(String, String)>,
    reports: Value,
    overlay: Value,
}

impl Meta<'_> {
    /// The `audit` object (docs/audit.md), with the key that decides whether a rerun keeps it.
    fn into_value(self, t: &TestSpec, default_pack: Option<&str>, mono: &MonoSettings) -> Value {
        let (pack, pack_sha) = pack_identity(t, default_pack);
        let key = input_key(t, &pack_sha, &self.inputs, mono);
        json!({
            "plant": t.plant,
            "status": self.status,
            "exit_code": self.exit_code,
            "error": self.error,
            "declared_at": t.declared_at,
            "trace": t.trace,
            "conditions": declared(self.input),
            "pack": {"arg": pack, "sha256": pack_sha},
            "inputs": self.inputs,
            "input_key": key,
            "settings": {"mono": mono},
            "reports": self.reports,
            "overlay": self.overlay,
        })
    }
}

/// The row of a checked test; renders and writes its reports (a write failure makes it an
/// error row).
pub fn checked_row(
    t: &TestSpec,
    default_pack: Option<&str>,
    opts: &AuditOptions,
    input: &CheckInput,
    r: &CheckReport,
) -> Row {
    let mut reports = Map::new();
    for &f in &opts.formats {
        let rel = format!("tests/{}.{}", t.id, ext(f));
        let path = opts.out_dir.join(&rel);
        let written = crate::report::render_test(r, f, &t.id)
            .map_err(|e| e.to_string())
            .and_then(|text| write_atomic(&path, text.as_bytes()).map_err(|e| e.to_string()));
        if let Err(e) = written {
            let e = RowError {
                kind: "output",
                message: format!("cannot write {}: {e}", path.display()),
            };
            return error_row(t, opts, Some(input), &e);
        }
        reports.insert(ext(f).into(), Value::String(rel));
    }
    let mut row = Map::new();
    row.insert("test_id".into(), Value::String(t.id.clone()));
    if let Ok(Value::Object(m)) = serde_json::to_value(r) {
        row.extend(m);
    }
    let inputs = r.traceability.inputs.clone();
    let meta = Meta {
        status: "checked",
        exit_code: r.exit_code(),
        error: Value::Null,
        input: Some(input),
        inputs,
        reports: Value::Object(reports),
        overlay: overlay(r),
    };
    row.insert("audit".into(), meta.into_value(t, default_pack, &opts.mono));
    Row::tidy(row)
}

/// The row of a test that could not be checked: its error, and what it would have read.
pub fn error_row(
    t: &TestSpec,
    opts: &AuditOptions,
    input: Option<&CheckInput>,
    e: &RowError,
) -> Row {
    let inputs: Vec<(String, String)> = std::iter::once(&t.trace)
        .chain(&t.conditions_files)
        .filter(|p| p.is_file())
        .map(|p| (p.display().to_string(), file_sha(p)))
        .collect();
    let mut row = Map::new();
    row.insert("test_id".into(), Value::String(t.id.clone()));
    row.insert("class".into(), Value::Null);
    row.insert("reasons".into(), json!([e.message]));
    let meta = Meta {
        status: "error",
        exit_code: if e.kind == "solver" { 3 } else { 2 },
        error: json!({"kind": e.kind, "message": e.message}),
        input,
        inputs,
        reports: json!({}),
        overlay: Value::Null,
    };
    row.insert(
        "audit".into(),
        meta.into_value(t, opts.rules.as_deref(), &opts.mono),
    );
    Row::tidy(row)
}

/// Writes beside and renames (a reader never sees half a file); creates the parent.
fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    if let Some(parent) = path.parent() {
        std::fs::create_dir_all(parent)?;
    }
    let tmp = path.with_extension(format!("part{}", std::process::id()));
    std::fs::write(&tmp, bytes)?;
    std::fs::rename(&tmp, path)
}

/// Columns of `results.csv` (the row's keys they come from are in docs/audit.md).
const CSV_COLUMNS: &[&str] = &[
    "test_id",
    "plant",
    "status",
    "class",
    "exit_code",
    "dtheta_deg",
    "p_pre_pu",
    "scr",
    "xr",
    "i_max_declared_pu",
    "i_mono_pu",
    "i_mono_measured_pu",
    "i_max_equivalent_pu",
    "margin_pu",
    "dip_measured_pu",
    "dip_bound_pu",
    "reason",
    "trace",
];

fn csv_cell(row: &Row, col: &str) -> String {
    let a = row.audit();
    let v = match col {
        "plant" | "status" | "exit_code" | "trace" => a[col].clone(),
        "dtheta_deg" | "p_pre_pu" | "scr" | "xr" | "i_max_declared_pu" => {
            a["conditions"][col].clone()
        }
        "reason" => row.0.get("reasons").map_or(Value::Null, |r| r[0].clone()),
        _ => row.0.get(col).cloned().unwrap_or(Value::Null),
    };
    match v {
        Value::Null => String::new(),
        Value::String(s) => s,
        other => other.to_string(),
    }
}

fn results_csv(rows: &[Row]) -> Result<Vec<u8>> {
    let mut w = csv::Writer::from_writer(Vec::new());
    let err = |e: csv::Error| Error::Render(e.to_string());
    w.write_record(CSV_COLUMNS).map_err(err)?;
    for r in rows {
        w.write_record(CSV_COLUMNS.iter().map(|c| csv_cell(r, c)))
            .map_err(err)?;
    }
    w.into_inner().map_err(|e| Error::Render(e.to_string()))
}

/// Writes `results.jsonl`, `results.csv`, `summary.md` and `summary.html` from `rows`
/// (sorted here by id).
pub fn write_all(out_dir: &Path, rows: &[Row]) -> Result<()> {
    let mut sorted: Vec<&Row> = rows.iter().collect();
    sorted.sort_by(|a, b| a.id().cmp(b.id()));
    let owned: Vec<Row> = sorted.into_iter().cloned().collect();
    let jsonl: String = owned.iter().map(|r| r.to_line() + "\n").collect();
    let summary = super::summary::Summary::new(&owned);
    let files: [(&str, Vec<u8>); 4] = [
        (RESULTS_JSONL, jsonl.into_bytes()),
        ("results.csv", results_csv(&owned)?),
        (
            "summary.md",
            crate::report::summary::render(&summary, ReportFormat::Md)?.into_bytes(),
        ),
        (
            "summary.html",
            crate::report::summary::render(&summary, ReportFormat::Html)?.into_bytes(),
        ),
    ];
    for (name, bytes) in files {
        let p = out_dir.join(name);
        write_atomic(&p, &bytes).map_err(|e| out_err(&p, "write", e))?;
    }
    Ok(())
}

/// Reads the rows of every shard folder, copies their per-test reports into `out_dir`, and
/// writes the combined outputs. A test found in two folders with different rows is an error
/// (the shards were of different campaigns or runs).
pub fn merge(dirs: &[PathBuf], out_dir: &Path) -> Result<Vec<Row>> {
    let same = |a: &Path| match (a.canonicalize(), out_dir.canonicalize()) {
        (Ok(a), Ok(b)) => a == b,
        _ => false,
    };
    if let Some(d) = dirs.iter().find(|d| same(d)) {
        return Err(Error::Input(InputError::new(
            &d.display().to_string(),
            None,
            "-o is one of the shard folders being merged: its results would be overwritten",
            "merge into a new folder",
        )));
    }
    prepare(out_dir)?;
    let _lock = lock(out_dir)?;
    let mut by_id: HashMap<String, (Row, PathBuf)> = HashMap::new();
    let mut settings: Option<(Value, PathBuf)> = None;
    for d in dirs {
        let path = d.join(RESULTS_JSONL);
        let rows = read_rows(&path).map_err(|e| {
            Error::Input(InputError::new(
                &path.display().to_string(),
                None,
                format!("cannot read the shard's results: {e}"),
                "name the -o folders of the shard runs",
            ))
        })?;
        for r in rows {
            let these = r.audit()["settings"].clone();
            match &settings {
                Some((s, from)) if s != &these => {
                    return Err(Error::Input(InputError::new(
                        &path.display().to_string(),
                        None,
                        format!(
                            "test `{}` was checked with other I_mono settings than {} ({these} \
                             vs {s})",
                            r.id(),
                            from.display()
                        ),
                        "run every shard with the same audit flags",
                    )))
                }
                Some(_) => {}
                None => settings = Some((these, d.clone())),
            }
            if let Some((other, from)) = by_id.get(r.id()) {
                if other != &r {
                    return Err(Error::Input(InputError::new(
                        &path.display().to_string(),
                        None,
                        format!(
                            "test `{}` is also in {} with another result",
                            r.id(),
                            from.display()
                        ),
                        "merge the shards of one run (rerun the shard that is out of date)",
                    )));
                }
                continue;
            }
            for rel in r.audit()["reports"].as_object().into_iter().flatten() {
                let Some(rel) = rel.1.as_str() else { continue };
                let (src, dst) = (d.join(rel), out_dir.join(rel));
                if src != dst {
                    let bytes = std::fs::read(&src).map_err(|e| out_err(&src, "read", e))?;
                    write_atomic(&dst, &bytes).map_err(|e| out_err(&dst, "write", e))?;
                }
            }
            by_id.insert(r.id().to_string(), (r, d.clone()));
        }
    }
    let mut rows: Vec<Row> = by_id.into_values().map(|(r, _)| r).collect();
    rows.sort_by(|a, b| a.id().cmp(b.id()));
    write_all(out_dir, &rows)?;
    Ok(rows)
}
