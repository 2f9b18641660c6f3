//! Runs one subcommand: resolve flags, call the library, render. No physics here.

use crate::cli::{Command, Common};
use crate::table::{self, object, Format};
use anyhow::{bail, Context, Result};
use gfmcheck::bound::{self, trajectory::Sample, BoundOutcome};
use gfmcheck::ideal::IdealResponse;
use gfmcheck::plant::Plant;
use gfmcheck::sweep::{self, SweepGrid};
use gfmcheck::{dip, mono};
use serde_json::{json, Value};
use std::path::Path;

/// Runs `cmd`, returning what to print on stdout and the exit code.
pub fn run(cmd: &Command) -> Result<(String, u8)> {
    match cmd {
        Command::Check(a) => check(a),
        Command::Audit(a) => crate::audit_cmd::run(a),
        Command::Simulate(a) => crate::sim_cmd::simulate(a),
        Command::Validate(a) => crate::sim_cmd::validate(a),
        Command::Demo {
            out,
            campaign: true,
            tests,
            condition_sets,
            plants,
        } => {
            let size = gfmcheck::synth::campaign::CampaignSize {
                tests: *tests,
                condition_sets: *condition_sets,
                plants: *plants,
            };
            let n = gfmcheck::synth::campaign::write(out, size)?;
            Ok((
                format!(
                    "gfmcheck demo: synthetic campaign of {n} tests written to {}
",
                    out.display()
                ),
                0,
            ))
        }
        Command::Demo { out, .. } => demo(out),
        other => run_simple(other).map(|s| (s, 0)),
    }
}

/// Commands whose success is always exit 0.
fn run_simple(cmd: &Command) -> Result<String> {
    match cmd {
        Command::Dip(c) => {
            let plant = plant(c)?;
            let d = dip::proposition1(&plant);
            let mut v = serde_json::to_value(&d)?;
            v["dtheta_deg"] = json!(d.dtheta_rad.to_degrees());
            render(&v, c.format)
        }
        Command::Ideal {
            common,
            trajectory,
            t_end,
        } => ideal(common, trajectory.as_deref(), *t_end),
        Command::Bound {
            common,
            i_max_pu,
            trajectory,
        } => bound_cmd(common, *i_max_pu, trajectory.as_deref()),
        Command::Mono {
            common,
            search,
            band: true,
        } => {
            let r = common.settings.resolve();
            let b = gfmcheck::variation::band(&r.conditions, &r.bound, &search.resolve())?;
            if common.format == Format::Text {
                let num = |x: Option<f64>| x.map_or("none".to_string(), |v| format!("{v:.3}"));
                let head = format!(
                    "I_mono {} pu ({}–{}), moved most by {}\n\n",
                    num(b.band.i_mono_pu),
                    num(b.band.low_pu),
                    num(b.band.high_pu),
                    b.band.most_sensitive.as_deref().unwrap_or("none")
                );
                return Ok(head + &table::rows(&b.variations, Format::Text)?);
            }
            render(&b, common.format)
        }
        Command::Mono { common, search, .. } => {
            let plant = plant(common)?;
            let m = mono::search(&plant, &common.settings.resolve().bound, &search.resolve())?;
            if common.format == Format::Text {
                let mut v = serde_json::to_value(&m)?;
                v.as_object_mut().map(|o| o.remove("evaluations"));
                let evals: Vec<Value> = m
                    .evaluations
                    .iter()
                    .map(|(i, p)| json!({"i_max_pu": i, "p_min_ph2_pu": p}))
                    .collect();
                return Ok(table::record(&v, Format::Text)?
                    + "\nevaluations:\n"
                    + &table::rows(&evals, Format::Text)?);
            }
            render(&m, common.format)
        }
        Command::Inspect {
            files,
            read,
            format,
        } => {
            // `inspect` reports no hash, so it computes none (check and audit do).
            let mut opts = gfmcheck::trace::ReadOptions {
                skip_sha256: true,
                ..Default::default()
            };
            read.apply(&mut opts);
            inspect(files, &opts, *format)
        }
        Command::Rules { command } => rules_cmd(command),
        Command::Completions { shell } => completions(*shell),
        Command::Man => man_page(),
        Command::Check(_)
        | Command::Audit(_)
        | Command::Simulate(_)
        | Command::Validate(_)
        | Command::Demo { .. } => {
            unreachable!("dispatched by run")
        }
        Command::Envelope(a) => {
            let env = gfmcheck::envelope::compute(&a.params(), a.t_end_s, a.dt_s, a.compat)?;
            if a.format == Format::Csv {
                return Ok(env.to_csv());
            }
            let rows: Vec<Value> = (0..env.time_s.len())
                .map(|k| json!({"time_s": env.time_s[k], "p_pcc_pu": env.p_pcc_pu[k], "p_down_pu": env.p_down_pu[k], "p_up_pu": env.p_up_pu[k]}))
                .collect();
            Ok(table::rows(&rows, a.format)?)
        }
        Command::Sweep {
            common,
            search,
            dtheta_list,
            i_th_list,
            horizon_tau_list,
            scr_list,
            xr_list,
            p_pre_list,
            i_max_list,
        } => {
            let resolved = common.settings.resolve();
            let (base, settings) = (resolved.conditions, resolved.bound);
            let mut grid =
                if dtheta_list.is_none() && i_th_list.is_none() && horizon_tau_list.is_none() {
                    SweepGrid::paper(&base)
                } else {
                    SweepGrid {
                        dtheta_deg: vec![base.dtheta_rad.to_degrees()],
                        i_th_pu: vec![settings.i_th_pu],
                        horizon_tau: vec![settings.horizon() / settings.tau_sync_s],
                        scr: vec![base.scr],
                        xr: vec![base.xr],
                        p_pre_pu: vec![base.p_pre_pu],
                    }
                };
            for (slot, list, flag) in [
                (&mut grid.dtheta_deg, dtheta_list, "--dtheta-list"),
                (&mut grid.i_th_pu, i_th_list, "--i-th-list"),
                (
                    &mut grid.horizon_tau,
                    horizon_tau_list,
                    "--horizon-tau-list",
                ),
                (&mut grid.scr, scr_list, "--scr-list"),
                (&mut grid.xr, xr_list, "--xr-list"),
                (&mut grid.p_pre_pu, p_pre_list, "--p-pre-list"),
            ] {
                if let Some(l) = list {
                    *slot = parse_list(l).with_context(|| format!("{flag} {l}"))?;
                }
            }
            match i_max_list {
                Some(l) => {
                    let i_max = parse_list(l).with_context(|| format!("--i-max-list {l}"))?;
                    let rows = sweep::pmin_sweep(&base, &settings, &grid, &i_max)?;
                    Ok(table::rows(&rows, common.format)?)
                }
                None => Ok(table::rows(
                    &sweep::mono_sweep(&base, &settings, &search.resolve(), &grid)?,
                    common.format,
                )?),
            }
        }
    }
}

fn plant(c: &Common) -> Result<Plant> {
    Ok(Plant::new(&c.settings.resolve().conditions)?)
}

fn render<T: serde::Serialize>(v: &T, f: Format) -> Result<String> {
    Ok(table::record(v, f)?)
}

fn ideal(c: &Common, trajectory: Option<&Path>, t_end: f64) -> Result<String> {
    let plant = plant(c)?;
    let s = c.settings.resolve().bound.validate()?;
    let ideal = IdealResponse::new(&plant);
    let (i_peak, t_peak) = ideal.peak();
    let t_lim = ideal.t_lim_s(s.i_th_pu);
    if let Some(path) = trajectory {
        if !(t_end.is_finite() && t_end > 0.0) {
            bail!("--t-end {t_end}: must be a positive number of seconds");
        }
        let n = 2000;
        let rows: Vec<Value> = (0..=n)
            .map(|k| {
                let t = t_end * k as f64 / n as f64;
                let p = ideal.powers_at(t);
                json!({"t_s": t, "p_poi_pu": p.p_poi_pu, "p_g_pu": p.p_g_pu, "p_c_pu": p.p_c_pu, "i2_mag_pu": ideal.i2_mag_at(t)})
            })
            .collect();
        write_file(path, &table::rows(&rows, Format::Csv)?)?;
    }
    let at = |t: f64| serde_json::to_value(ideal.powers_at(t)).unwrap_or(Value::Null);
    let v = object([
        ("i_max_ideal_pu", json!(i_peak)),
        ("t_peak_s", json!(t_peak)),
        ("i_th_pu", json!(s.i_th_pu)),
        ("t_lim_s", json!(t_lim)),
        ("i2_0plus_pu", json!(ideal.i2_0plus_pu.norm())),
        ("i2_inf_pu", json!(ideal.i2_inf_pu.norm())),
        ("powers_0plus", at(0.0)),
        ("powers_at_peak", at(t_peak)),
    ]);
    render(&v, c.format)
}

fn bound_cmd(c: &Common, i_max: f64, trajectory: Option<&Path>) -> Result<String> {
    let plant = plant(c)?;
    let s = c.settings.resolve().bound;
    match bound::compute(&plant, &s, Some(i_max))? {
        BoundOutcome::NoLimitingPhase { i_max_ideal_pu } => {
            if trajectory.is_some() {
                bail!("--trajectory: there is no Phase 2 to write (the current never reaches I_th = {} pu)", s.i_th_pu);
            }
            let v = json!({
                "status": "no_limiting_phase", "i_max_pu": i_max, "i_max_ideal_pu": i_max_ideal_pu,
                "p_min_ph2_pu": null, "t_lim_s": null, "solver_status": null, "iterations": null,
            });
            render(&v, c.format)
        }
        BoundOutcome::Limited(b) => {
            if let Some(path) = trajectory {
                write_file(path, &trajectory_csv(&b.trajectory)?)?;
            }
            let mut v = serde_json::to_value(&b)?;
            v["status"] = json!("solved");
            render(&v, c.format)
        }
    }
}

fn trajectory_csv(samples: &[Sample]) -> Result<String> {
    Ok(table::rows(samples, Format::Csv)?)
}

/// Writes `body` to `path`; `-` is standard output.
fn write_file(path: &Path, body: &str) -> Result<()> {
    if path == Path::new("-") {
        return crate::output::stdout(body);
    }
    match std::fs::write(path, body) {
        // A reader of a pipe (`--trajectory /dev/stdout | head`) that stopped reading.
        Err(e) if e.kind() == std::io::ErrorKind::BrokenPipe => std::process::exit(0),
        r => r.with_context(|| format!("cannot write {}", path.display())),
    }
}

/// `a,b,c` or `start:stop:step` (inclusive of stop within half a step).
fn parse_list(s: &str) -> Result<Vec<f64>> {
    let num = |x: &str| -> Result<f64> {
        let v: f64 = x
            .trim()
            .parse()
            .with_context(|| format!("`{x}` is not a number"))?;
        if !v.is_finite() {
            bail!("`{x}` is not a finite number");
        }
        Ok(v)
    };
    let parts: Vec<&str> = s.split(':').collect();
    match parts.as_slice() {
        [a, b, st] => {
            let (a, b, st) = (num(a)?, num(b)?, num(st)?);
            if st == 0.0 || (b - a) / st < 0.0 || (b - a) / st > 10_000.0 {
                bail!("range start:stop:step needs a nonzero step towards stop and at most 10000 points");
            }
            let n = ((b - a) / st + 0.5).floor() as usize;
            Ok((0..=n).map(|k| a + k as f64 * st).collect())
        }
        [_] => {
            let v: Result<Vec<f64>> = s.split(',').map(num).collect();
            let v = v?;
            if v.is_empty() {
                bail!("empty list");
            }
            Ok(v)
        }
        _ => bail!("expected `a,b,c` or `start:stop:step`"),
    }
}

/// One record per file; a file that does not read is reported on stderr and makes the
/// command fail (exit 2) after the others are printed.
fn inspect(
    files: &[std::path::PathBuf],
    opts: &gfmcheck::trace::ReadOptions,
    format: Format,
) -> Result<String> {
    let mut records = Vec::new();
    let mut failed = Vec::new();
    for f in files {
        match gfmcheck::trace::read(f, opts) {
            Ok(t) => records.push(inspect_record(&t)),
            Err(e) => match mcap_listing(f, &e) {
                Some(listing) => records.push(listing),
                None => failed.push(e.to_string()),
            },
        }
    }
    let out = match (format, records.len()) {
        (Format::Json, 1) => table::record(&records[0], format)?,
        (Format::Json, _) => table::rows(&records, format)?,
        (Format::Csv, _) => table::rows(&channel_rows(&records), format)?,
        (Format::Text, _) => records
            .iter()
            .map(|r| table::record(r, Format::Text))
            .collect::<gfmcheck::Result<Vec<_>>>()?
            .join("\n"),
    };
    if failed.is_empty() {
        return Ok(out);
    }
    crate::output::stdout(&out)?;
    bail!("{}", failed.join("\n"))
}

/// An MCAP file whose channels cannot be read is still listed: its topics, encodings and
/// message counts, with the reason (`None` when the file is no readable MCAP container).
fn mcap_listing(path: &std::path::Path, why: &gfmcheck::InputError) -> Option<Value> {
    let mut stream = gfmcheck::trace::source::Stream::open(path).ok()?;
    let len = stream.len;
    let file = path.display().to_string();
    let topics = gfmcheck::trace::mcap::topics(&file, &mut stream.reader, len).ok()?;
    (!topics.is_empty()).then(|| {
        json!({
            "format": "mcap",
            "revision": "MCAP (no readable channel)",
            "files": [file],
            "samples": 0,
            "channels": [],
            "topics": topics,
            "warnings": [format!("no channel read: {why}")],
        })
    })
}

/// `inspect --format csv`: one row per channel of every file read (a file's channels differ
/// in number, so a file per row would not share a header).
fn channel_rows(records: &[Value]) -> Vec<Value> {
    records
        .iter()
        .flat_map(|r| {
            let channels = r["channels"].as_array().cloned().unwrap_or_default();
            channels.into_iter().map(move |c| {
                json!({
                    "file": r["files"][0],
                    "format": r["format"],
                    "samples": r["samples"],
                    "t_start_s": r["t_start_s"],
                    "t_end_s": r["t_end_s"],
                    "channel": c["name"],
                    "unit": c["unit"],
                })
            })
        })
        .collect()
}

fn inspect_record(t: &gfmcheck::trace::Trace) -> Value {
    let propose = |k| json!(gfmcheck::mapping::propose(t, k));
    json!({
        "format": t.meta.revision.split_whitespace().next().unwrap_or("").to_ascii_lowercase(),
        "revision": t.meta.revision,
        "files": t.meta.files,
        "samples": t.samples(),
        "t_start_s": t.time_s.first(),
        "t_end_s": t.time_s.last(),
        "sample_rates_hz": t.meta.sample_rates_hz,
        "channels": t.channels.iter().map(|c| json!({"name": c.name, "unit": c.unit})).collect::<Vec<_>>(),
        "proposed_mapping": {"p_poi": propose("p_poi"), "i2": propose("i2")},
        "warnings": t.meta.warnings,
    })
}

/// `gfmcheck check`: the library resolves file, then flags, then defaults; returns the
/// rendered report and the exit code.
pub fn check(a: &crate::cli::CheckArgs) -> Result<(String, u8)> {
    let report = run_check(a)?;
    let text = gfmcheck::report::render(&report, a.format)?;
    let code = report.exit_code();
    let summary = verdict_line(&report, &a.trace);
    match &a.output {
        Some(path) => {
            write_report(&report, path, &text)?;
            if path != Path::new("-") {
                crate::output::note(&format!(
                    "{summary}\ngfmcheck: report written to {}",
                    path.display()
                ));
            } else {
                crate::output::note(&summary);
            }
            Ok((String::new(), code))
        }
        None => {
            crate::output::note(&summary);
            Ok((text, code))
        }
    }
}

/// `gfmcheck: <class> (<trace>): <first reason>`.
fn verdict_line(report: &gfmcheck::check::CheckReport, trace: &Path) -> String {
    format!(
        "gfmcheck: {} ({}): {}",
        report.class.as_str(),
        trace.display(),
        report.reasons.first().map(String::as_str).unwrap_or("")
    )
}

/// Writes a rendered report to `path`, never over a file the check read (the trace's
/// companion files included).
fn write_report(report: &gfmcheck::check::CheckReport, path: &Path, text: &str) -> Result<()> {
    let read: Vec<&str> = report
        .traceability
        .inputs
        .iter()
        .map(|(p, _)| p.as_str())
        .collect();
    crate::output::refuse_input("-o", path, &read)?;
    write_file(path, text)
}

/// Resolves the declaration of `check` (defaults, file, flags) and runs it; an `-o` naming a
/// declared input is refused before anything is read.
fn run_check(a: &crate::cli::CheckArgs) -> Result<gfmcheck::check::CheckReport> {
    let mut flags = a.settings.declaration();
    flags.trace = a.trace_settings.clone();
    flags.unit = a.unit;
    flags.test.i_max_pu = a.i_max_pu;
    flags.test.jump_time_s = a.jump_time_s;
    for m in &a.map {
        let (k, v) = m
            .split_once('=')
            .with_context(|| format!("--map {m}: expected KEY=EXPR, e.g. --map p_poi=P_POI"))?;
        flags
            .trace
            .map
            .insert(k.trim().to_string(), v.trim().to_string());
    }
    // The report is never written over a file the check reads: the trace, the conditions,
    // the pack (here), the trace's companion files (after reading, below).
    let companions = gfmcheck::trace::companion_paths(&a.trace);
    let declared_inputs: Vec<&Path> = std::iter::once(a.trace.as_path())
        .chain(a.conditions_file.as_deref())
        .chain(a.rules.as_deref().map(Path::new))
        .chain(companions.iter().map(|p| p.as_path()))
        .collect();
    if let Some(out) = &a.output {
        crate::output::refuse_input("-o", out, &declared_inputs)?;
    }
    let input = gfmcheck::check::CheckInput::resolve(gfmcheck::check::CheckRequest {
        trace_path: a.trace.clone(),
        conditions_path: a.conditions_file.clone(),
        flags,
        defaults_paths: Vec::new(),
        inline: Vec::new(),
        rules: a.rules.clone(),
        mono: a.search.resolve(),
    })?;
    Ok(gfmcheck::check::run(&input)?)
}

/// `gfmcheck completions SHELL`: the completion script, generated from the parser.
fn completions(shell: crate::cli::Shell) -> Result<String> {
    use clap_complete::Shell as S;
    let shell = match shell {
        crate::cli::Shell::Bash => S::Bash,
        crate::cli::Shell::Zsh => S::Zsh,
        crate::cli::Shell::Fish => S::Fish,
    };
    let mut cmd = <crate::cli::Cli as clap::CommandFactory>::command();
    let mut out = Vec::new();
    clap_complete::generate(shell, &mut cmd, "gfmcheck", &mut out);
    Ok(String::from_utf8(out)?)
}

/// `gfmcheck man`: the manual page (roff), generated from the parser.
fn man_page() -> Result<String> {
    let cmd = <crate::cli::Cli as clap::CommandFactory>::command();
    let mut out = Vec::new();
    clap_mangen::Man::new(cmd).render(&mut out)?;
    Ok(String::from_utf8(out)?)
}

/// `gfmcheck rules list|show|validate`.
fn rules_cmd(cmd: &crate::cli::RulesCommand) -> Result<String> {
    use crate::cli::RulesCommand;
    use gfmcheck::rules::{builtin, builtin_list, RulePack};
    match cmd {
        RulesCommand::List => {
            let rows: Vec<Value> = builtin_list()
                .into_iter()
                .filter_map(|id| RulePack::resolve(id).ok())
                .map(|p| json!({"id": p.id(), "name": p.name(), "version": p.version(), "criteria": p.criteria().len()}))
                .collect();
            Ok(table::rows(&rows, Format::Text)?)
        }
        RulesCommand::Show { pack, toml: true } => match builtin(pack.trim_end_matches(".toml")) {
            // The order of `RulePack::resolve`: a path first, then a built-in id.
            Some((_, text)) if !Path::new(pack).exists() => Ok(text.to_string()),
            _ => {
                RulePack::resolve(pack)?;
                Ok(String::from_utf8_lossy(&gfmcheck::trace::read_file(Path::new(pack))?).into())
            }
        },
        RulesCommand::Show { pack, toml: false } => rules_show(&RulePack::resolve(pack)?),
        RulesCommand::Validate { files } => {
            let mut out = String::new();
            for f in files {
                let p = RulePack::load(f)?;
                out.push_str(&format!(
                    "{}: ok ({} {} , {} criteria)\n",
                    f.display(),
                    p.id(),
                    p.version(),
                    p.criteria().len()
                ));
            }
            Ok(out)
        }
    }
}

/// `rules show`: the pack's identity and code revision, its criteria with their status, its
/// sources.
fn rules_show(p: &gfmcheck::rules::RulePack) -> Result<String> {
    let info = &p.document().pack;
    let mut out = format!(
        "{} {} ({}): {}\ntranscribes: {}, {} ({})\n\n",
        p.id(),
        p.version(),
        info.status.as_str(),
        p.name(),
        info.code_document,
        info.code_revision,
        info.code_date
    );
    let rows: Vec<Value> = p
        .criteria()
        .iter()
        .map(|c| {
            json!({
                "criterion": c.id,
                "metric": c.metric.as_str(),
                "status": c.status.as_str(),
                "on_fail": c.on_fail().as_str(),
                "maps_to": p.document().classification.class_of(&c.id).unwrap_or("-"),
                "source": c.source,
                "locator": c.locator,
            })
        })
        .collect();
    out.push_str(&table::rows(&rows, Format::Text)?);
    let sources: Vec<Value> = info
        .sources
        .iter()
        .map(|s| json!({"source": s.id, "read": s.read, "revision": s.revision, "title": s.title}))
        .collect();
    out.push('\n');
    out.push_str(&table::rows(&sources, Format::Text)?);
    Ok(out)
}

/// The bundled demo cases: (name, trace file name, trace bytes, conditions TOML, rule pack).
const DEMO: &[(&str, &str, &[u8], &str, &str)] = &[
    (
        "compliant",
        "compliant.csv",
        include_bytes!("../fixtures/demo/compliant.csv"),
        include_str!("../fixtures/demo/compliant.toml"),
        "two-tier",
    ),
    (
        "physical_limitation",
        "physical_limitation.csv",
        include_bytes!("../fixtures/demo/physical_limitation.csv"),
        include_str!("../fixtures/demo/physical_limitation.toml"),
        "strict-direction.toml",
    ),
    (
        "insufficient_margin",
        "insufficient_margin.csv",
        include_bytes!("../fixtures/demo/insufficient_margin.csv"),
        include_str!("../fixtures/demo/insufficient_margin.toml"),
        "two-tier",
    ),
    (
        "control_deficiency",
        "control_deficiency.csv",
        include_bytes!("../fixtures/demo/control_deficiency.csv"),
        include_str!("../fixtures/demo/control_deficiency.toml"),
        "two-tier",
    ),
    (
        "data_inconsistent",
        "data_inconsistent.csv",
        include_bytes!("../fixtures/demo/data_inconsistent.csv"),
        include_str!("../fixtures/demo/data_inconsistent.toml"),
        "two-tier",
    ),
    (
        "inconclusive",
        "inconclusive.csv",
        include_bytes!("../fixtures/demo/inconclusive.csv"),
        include_str!("../fixtures/demo/inconclusive.toml"),
        "two-tier",
    ),
];

/// The demo's extra rule pack (a strict, non-exempting direction criterion).
const DEMO_STRICT_PACK: &str = include_str!("../fixtures/demo/strict-direction.toml");

/// `gfmcheck demo`: writes the bundled inputs and their reports into `out`.
pub fn demo(out: &Path) -> Result<(String, u8)> {
    let inputs = out.join("inputs");
    std::fs::create_dir_all(&inputs)
        .with_context(|| format!("cannot create {}", inputs.display()))?;
    write_file(&inputs.join("strict-direction.toml"), DEMO_STRICT_PACK)?;
    let mut rows = Vec::new();
    for (name, trace_name, bytes, conditions, pack) in DEMO {
        let trace = inputs.join(trace_name);
        std::fs::write(&trace, bytes)
            .with_context(|| format!("cannot write {}", trace.display()))?;
        let cond = inputs.join(format!("{name}.toml"));
        write_file(&cond, conditions)?;
        let pack = if pack.ends_with(".toml") {
            inputs.join(pack).display().to_string()
        } else {
            pack.to_string()
        };
        let html = out.join(format!("{name}.html"));
        let args = [
            "gfmcheck",
            "check",
            &trace.display().to_string(),
            "--conditions",
            &cond.display().to_string(),
            "--rules",
            &pack,
        ];
        let parsed = <crate::cli::Cli as clap::Parser>::try_parse_from(args)?;
        let crate::cli::Command::Check(a) = parsed.command else {
            bail!("internal: demo arguments did not parse as check")
        };
        let report = run_check(&a)?;
        for (format, ext) in [
            (gfmcheck::report::ReportFormat::Md, "md"),
            (gfmcheck::report::ReportFormat::Html, "html"),
            (gfmcheck::report::ReportFormat::Json, "json"),
        ] {
            let text = gfmcheck::report::render(&report, format)?;
            write_report(&report, &out.join(format!("{name}.{ext}")), &text)?;
        }
        crate::output::note(&verdict_line(&report, &trace));
        let code = report.exit_code();
        rows.push(json!({"case": name, "exit_code": code, "report": html.display().to_string()}));
    }
    let table = table::rows(&rows, Format::Text)?;
    Ok((
        format!(
            "{table}\ngfmcheck demo: reports written to {}\n",
            out.display()
        ),
        0,
    ))
}
