//! Runs one subcommand: resolve flags, call the library, render. No physics here.

use crate::cli::{Command, Common};
use anyhow::{bail, Context, Result};
use gfmcheck::bound::{self, trajectory::Sample, BoundOutcome};
use gfmcheck::ideal::IdealResponse;
use gfmcheck::plant::Plant;
use gfmcheck::sweep::{self, SweepGrid};
use gfmcheck::table::{self, object, Format};
use gfmcheck::{dip, mono};
use serde_json::{json, Value};
use std::path::Path;

/// Runs `cmd`, returning what to print on stdout.
pub fn run(cmd: &Command) -> Result<String> {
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
            i_max,
            trajectory,
        } => bound_cmd(common, *i_max, trajectory.as_deref()),
        Command::Mono { common, search } => {
            let plant = plant(common)?;
            let m = mono::search(&plant, &common.conventions.resolve(), &search.resolve())?;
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
            let base = common.conditions.resolve();
            let settings = common.conventions.resolve();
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
                    let rows = sweep::pmin_sweep(&base, &settings, &grid, &i_max);
                    Ok(table::rows(&rows, common.format)?)
                }
                None => Ok(table::rows(
                    &sweep::mono_sweep(&base, &settings, &search.resolve(), &grid),
                    common.format,
                )?),
            }
        }
    }
}

fn plant(c: &Common) -> Result<Plant> {
    Ok(Plant::new(&c.conditions.resolve())?)
}

fn render<T: serde::Serialize>(v: &T, f: Format) -> Result<String> {
    Ok(table::record(v, f)?)
}

fn ideal(c: &Common, trajectory: Option<&Path>, t_end: f64) -> Result<String> {
    let plant = plant(c)?;
    let s = c.conventions.resolve().validate()?;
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
    let s = c.conventions.resolve();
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

fn write_file(path: &Path, body: &str) -> Result<()> {
    std::fs::write(path, body).with_context(|| format!("cannot write {}", path.display()))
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
