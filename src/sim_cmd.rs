//! (Binary module.) `gfmcheck simulate` and `gfmcheck validate`: flags in, the library's
//! reference-model simulation and validation table out (see `gfmcheck::sim`).

use crate::cli::{SimulateArgs, ValidateArgs};
use crate::table::Format;
use anyhow::{bail, Context, Result};
use gfmcheck::error::sanitize;
use gfmcheck::sim::model::Model;
use gfmcheck::sim::output::{
    conditions_toml, to_trace, Declared, I2, I_ABC, P_POI, Q_POI, V_ABC, V_POI,
};
use gfmcheck::sim::validate::{self, ValidateSettings};
use gfmcheck::sim::SimSettings;
use gfmcheck::trace::save::{save, SaveFormat};
use std::path::Path;

/// The command line as typed, for the conditions file's comment (control characters escaped).
fn command_line() -> String {
    let args: Vec<String> = std::env::args()
        .skip(1)
        .map(|a| {
            if a.is_empty() || a.contains(|c: char| c.is_whitespace() || "'\"\\$`".contains(c)) {
                format!("'{}'", a.replace('\'', "'\\''"))
            } else {
                a
            }
        })
        .collect();
    sanitize(&format!("gfmcheck {}", args.join(" ")))
}

fn check_filter(ms: Option<f64>) -> Result<()> {
    if let Some(m) = ms {
        if !(m.is_finite() && m > 0.0 && m <= 100.0) {
            bail!("invalid setting `--filter-ms` = {m}: must be a time constant in (0, 100] ms");
        }
    }
    Ok(())
}

/// `gfmcheck simulate`.
pub fn simulate(a: &SimulateArgs) -> Result<(String, u8)> {
    let Some(format) = SaveFormat::of(&a.output) else {
        bail!(
            "-o {}: unknown output format (fix: end the name in .csv, .inf (PSCAD), .cfg (COMTRADE) or .mcap)",
            sanitize(&a.output.display().to_string())
        );
    };
    check_filter(a.filter_ms)?;
    let model = Model::resolve(&a.model)?;
    let conditions_path = a.output.with_extension("toml");
    let model_path = Path::new(&a.model);
    let inputs: Vec<&Path> = if model_path.exists() {
        vec![model_path]
    } else {
        vec![]
    };
    crate::output::refuse_input("-o", &a.output, &inputs)?;
    crate::output::refuse_input("-o (its .toml conditions file)", &conditions_path, &inputs)?;
    let resolved = a.resolve();
    let bound = resolved.bound.validate()?;
    // The conditions file beside the trace must be one `check` takes as it is.
    let top = gfmcheck::mono::MAX_I_MAX_HI_PU;
    if !(a.i_max_pu.is_finite() && a.i_max_pu >= bound.i_th_pu && a.i_max_pu <= top) {
        bail!(
            "--i-max {}: must be a finite number from I_th = {} pu (Phase 2 starts at |i2| = I_th; `check` bounds no limit below it) to {top} pu (fix: a larger --i-max, or --i-th at most --i-max)",
            a.i_max_pu,
            bound.i_th_pu
        );
    }
    let sim = a.run.resolve(SimSettings::default());
    let (plant, rec) = model.simulate(&resolved.conditions, a.i_max_pu, &sim)?;
    let mut trace = to_trace(&rec, a.filter_ms);
    trace.meta.line_frequency_hz = Some(resolved.conditions.f_nom_hz);
    let files = save(&a.output, &trace, format)
        .with_context(|| format!("cannot write {}", a.output.display()))?;
    let declared = Declared {
        command: &command_line(),
        model_name: &model.name,
        i_max_pu: a.i_max_pu,
        i_th_pu: bound.i_th_pu,
        t0_s: rec.t0_s,
        trace_lines: format.trace_lines(&[
            ("p_poi", P_POI),
            ("i2", I2),
            ("q_poi", Q_POI),
            ("v_poi", V_POI),
            ("v_abc", &V_ABC.join(",")),
            ("i_abc", &I_ABC.join(",")),
        ]),
        filter_ms: a.filter_ms,
    };
    let toml = conditions_toml(&model.declared(&plant.conditions), &declared);
    std::fs::write(&conditions_path, toml)
        .with_context(|| format!("cannot write {}", conditions_path.display()))?;
    let k0 = rec.t_s.partition_point(|t| *t < rec.t0_s);
    let p_min = rec.p_poi_pu[k0..]
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    let i2_max = rec.i2_pu[k0..].iter().copied().fold(0.0, f64::max);
    let limited_ms = rec.limited.iter().sum::<f64>() * sim.output_step_s.max(sim.step_s) * 1e3;
    let shown: Vec<String> = files
        .iter()
        .map(|f| sanitize(&f.display().to_string()))
        .collect();
    Ok((
        format!(
            "gfmcheck simulate: {} at I_max = {} pu, Δθ = {}°: {} samples over {} s, jump at {} s\n\
             wrote {} and {}\nraw P_poi min after the jump {:.4} pu, |i2| max {:.4} pu, limiter active {:.1} ms\n",
            model.name,
            a.i_max_pu,
            resolved.conditions.dtheta_rad.to_degrees(),
            rec.t_s.len(),
            sim.duration_s,
            rec.t0_s,
            shown.join(", "),
            sanitize(&conditions_path.display().to_string()),
            p_min,
            i2_max,
            limited_ms
        ),
        0,
    ))
}

/// `gfmcheck validate`.
pub fn validate(a: &ValidateArgs) -> Result<(String, u8)> {
    let names = a.models.as_deref().unwrap_or("droop,vsm,hybrid");
    let models: Vec<(String, Model)> = names
        .split(',')
        .map(str::trim)
        .filter(|n| !n.is_empty())
        .map(|n| Ok((n.to_string(), Model::resolve(n)?)))
        .collect::<Result<_>>()?;
    if models.is_empty() {
        bail!("--models is empty (fix: name at least one of droop, vsm, hybrid or a model file)");
    }
    let resolved = a.settings.resolve();
    let bound = resolved.bound.validate()?;
    let mono = a.search.resolve();
    let d = ValidateSettings::default();
    let vs = ValidateSettings {
        i_lo_pu: a.sweep.i_lo_pu.unwrap_or(d.i_lo_pu),
        i_hi_pu: a.sweep.i_hi_pu.unwrap_or(d.i_hi_pu),
        i_step_pu: a.sweep.i_step_pu.unwrap_or(d.i_step_pu),
        bracket_pu: a.sweep.bracket_pu.unwrap_or(d.bracket_pu),
        filter_ms: match a.sweep.filter_ms {
            Some(0.0) => None,
            Some(m) => Some(m),
            None => d.filter_ms,
        },
        ..d
    };
    let v = validate::run(&models, &resolved.conditions, &bound, &mono, &vs)?;
    if let Some(dir) = &a.out {
        std::fs::create_dir_all(dir).with_context(|| format!("cannot create {}", dir.display()))?;
        let put = |name: &str, body: &str| {
            let p = dir.join(name);
            std::fs::write(&p, body).with_context(|| format!("cannot write {}", p.display()))
        };
        put(
            "trajectories.csv",
            &gfmcheck::report::validation::trajectories_csv(&v)?,
        )?;
        put("validation.html", &gfmcheck::report::validation::html(&v)?)?;
        put(
            "validation.json",
            &(gfmcheck::numfmt::to_json_pretty(&v)? + "\n"),
        )?;
    }
    let out = match a.format {
        Format::Json => gfmcheck::numfmt::to_json_pretty(&v)? + "\n",
        Format::Csv => table_csv(&v)?,
        Format::Text => table_text(&v),
    };
    Ok((out, 0))
}

fn f3(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:.3}"))
}

fn pct(x: Option<f64>) -> String {
    x.map_or("—".into(), |v| format!("{v:+.1} %"))
}

fn paper_gap(v: &validate::Validation, p: Option<f64>) -> Option<f64> {
    p.map(|p| (p - v.paper_bound_pu) / v.paper_bound_pu * 100.0)
}

fn table_text(v: &validate::Validation) -> String {
    let c = &v.conditions;
    let mut s = format!(
        "Minimum overload for monotonic P_poi recovery: Δθ = {}°, SCR {}, X/R {}, L2 {} pu, P_pre {} pu, Q_pre {} pu\n\
         P_poi read through {}; Phase-2 window {}\n\n",
        c.dtheta_rad.to_degrees(), c.scr, c.xr, c.l2_pu, c.p_pre_pu, c.q_pre_pu,
        v.filter_ms.map_or("no filter".into(), |m| format!("a first-order filter τ = {m} ms")),
        v.window_ms.map_or("—".into(), |(a, b)| format!("{a:.2}–{b:.2} ms after the jump")),
    );
    s += &format!(
        "{:<28} {:<14} {:>10} {:>9} {:>10} {:>11}\n",
        "", "status", "ours (pu)", "gap", "paper (pu)", "paper gap"
    );
    s += &format!(
        "{:<28} {:<14} {:>10} {:>9} {:>10} {:>11}\n",
        "bound (OCP, read like runs)",
        v.bound_status.as_str(),
        f3(v.bound_i_mono_pu),
        "—",
        f3(Some(v.paper_bound_pu)),
        "—"
    );
    for m in &v.models {
        s += &format!(
            "{:<28} {:<14} {:>10} {:>9} {:>10} {:>11}\n",
            sanitize(&m.name),
            m.status,
            f3(m.i_mono_pu),
            pct(m.gap_pct),
            f3(m.paper_i_mono_pu),
            pct(paper_gap(v, m.paper_i_mono_pu))
        );
    }
    s += &format!(
        "\nbound on its raw optimum, eq. (Imono): {} pu\n",
        f3(v.bound_i_mono_raw_pu)
    );
    for n in &v.notes {
        s += &format!("note: {}\n", sanitize(n));
    }
    s += &format!("{}\n", v.caveat);
    s
}

fn table_csv(v: &validate::Validation) -> Result<String> {
    let num = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let header = [
        "row",
        "status",
        "i_mono_pu",
        "gap_pct",
        "paper_i_mono_pu",
        "paper_gap_pct",
    ];
    let mut body = vec![vec![
        "bound".into(),
        v.bound_status.as_str().into(),
        num(v.bound_i_mono_pu),
        String::new(),
        num(Some(v.paper_bound_pu)),
        String::new(),
    ]];
    for m in &v.models {
        body.push(vec![
            m.model.clone(),
            m.status.clone(),
            num(m.i_mono_pu),
            num(m.gap_pct),
            num(m.paper_i_mono_pu),
            num(paper_gap(v, m.paper_i_mono_pu)),
        ]);
    }
    Ok(crate::table::csv_text(&header.map(String::from), &body)?)
}
