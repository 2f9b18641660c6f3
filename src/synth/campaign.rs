//! A synthetic test campaign for `gfmcheck audit` tests and benchmarks: the directory
//! convention `ROOT/<plant>/<test>/` (one trace and `conditions.toml` per test, shared
//! defaults in `ROOT/<plant>/conditions.toml`), traces from [`super::trace`] over a list of
//! condition sets (Δθ × P_pre × SCR), written in turn as CSV, PSCAD `.inf`/`.out`, COMTRADE
//! (binary 2013) and MCAP, each test spoiled in one of five ways so that the campaign holds
//! every class the generator can make by construction. Nothing here judges a trace.

use super::{trace, Degrade, Sampling};
use crate::bound::BoundSettings;
use crate::conditions::TestConditions;
use crate::error::{Error, Result};
use crate::plant::Plant;
use crate::trace::save::{save, SaveFormat};
use crate::trace::Trace;
use rayon::prelude::*;
use std::path::Path;

/// The size of a synthetic campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CampaignSize {
    /// Number of tests.
    pub tests: usize,
    /// Number of distinct condition sets the tests are spread over (at most 48).
    pub condition_sets: usize,
    /// Number of plants (folders) the tests are spread over.
    pub plants: usize,
}

/// Jump angles, pre-jump powers and SCRs the condition sets are drawn from (in this order:
/// Δθ fastest).
const DTHETA_DEG: [f64; 4] = [-10.0, -25.0, -30.0, -60.0];
const P_PRE_PU: [f64; 2] = [1.0, 0.5];
const SCR: [f64; 6] = [3.0, 5.0, 10.0, 4.0, 2.5, 6.0];

/// Declared current capability of every test (pu).
const I_MAX_PU: f64 = 1.3;

/// The `k`-th condition set: (Δθ in deg, P_pre in pu, SCR).
fn condition_set(k: usize) -> (f64, f64, f64) {
    let d = DTHETA_DEG[k % 4];
    let p = P_PRE_PU[(k / 4) % 2];
    let s = SCR[(k / 8) % 6];
    (d, p, s)
}

/// How the `j`-th test of a condition set is made: (trace I_max, degradation, trace end).
fn variant(j: usize) -> (f64, Degrade, f64, &'static str) {
    match j % 5 {
        0 => (
            I_MAX_PU,
            Degrade::ScaleDip(1.0 - 0.002 * (j / 5) as f64),
            0.5,
            "near-optimum",
        ),
        1 => (
            I_MAX_PU,
            Degrade::ScaleDip(1.6 + 0.01 * (j / 5) as f64),
            0.5,
            "deeper-dip",
        ),
        2 => (1.6, Degrade::None, 0.5, "more-current-than-declared"),
        3 => (I_MAX_PU, Degrade::None, 0.23, "too-short"),
        // Every repetition of a set is another trace (its dip 0.3 % deeper than the last).
        _ => (
            I_MAX_PU,
            Degrade::ScaleDip(1.0 + 0.003 * (j / 5) as f64),
            0.5,
            "scaled-dip",
        ),
    }
}

fn io(path: &Path, e: std::io::Error) -> Error {
    Error::Render(format!("cannot write {}: {e}", path.display()))
}

/// Writes a campaign of `size` under `root` (created); returns the number of tests written.
pub fn write(root: &Path, size: CampaignSize) -> Result<usize> {
    let sets = size.condition_sets.clamp(1, 48);
    let plants = size.plants.max(1);
    std::fs::create_dir_all(root).map_err(|e| io(root, e))?;
    for p in 0..plants {
        let dir = root.join(plant_name(p));
        std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
        let shared = format!(
            "# Shared defaults of this plant (synthetic campaign).\nschema = \"gfmcheck.conditions/1\"\n\n[test]\njump_time_s = 0.2\ni_max_pu = {I_MAX_PU:?}\ni_th_pu = 1.2\n\n[network]\nxr = 6.0\nl2_pu = 0.15\nf_nom_hz = 60.0\n\n[operating_point]\nq_pre_pu = 0.0\npq_ref = \"poi\"\n"
        );
        let f = dir.join("conditions.toml");
        std::fs::write(&f, shared).map_err(|e| io(&f, e))?;
    }
    (0..size.tests)
        .into_par_iter()
        .map(|n| write_test(root, n, sets, plants))
        .collect::<Result<Vec<()>>>()?;
    Ok(size.tests)
}

fn plant_name(p: usize) -> String {
    format!("plant-{}", (b'a' + (p % 26) as u8) as char)
}

fn write_test(root: &Path, n: usize, sets: usize, plants: usize) -> Result<()> {
    let (set, j) = (n % sets, n / sets);
    let (dtheta, p_pre, scr) = condition_set(set);
    let (trace_i_max, deg, t_end, how) = variant(j);
    let mut c = TestConditions::new().with_dtheta_deg(dtheta);
    c.p_pre_pu = p_pre;
    c.scr = scr;
    let sm = Sampling {
        t0_s: 0.2,
        dt_s: 1e-4,
        t_end_s: t_end,
    };
    let t = trace(
        &Plant::new(&c)?,
        &BoundSettings::default(),
        trace_i_max,
        deg,
        sm,
    )?;
    let name = format!("t{n:04}-dth{}-p{}-scr{}-{how}", -dtheta, p_pre, scr);
    let dir = root.join(plant_name(n % plants)).join(&name);
    std::fs::create_dir_all(&dir).map_err(|e| io(&dir, e))?;
    let (file, map) = write_trace(&dir, &t, n % 4)?;
    let conditions = format!(
        "# Synthetic test {n}: {how} ({file}).\nschema = \"gfmcheck.conditions/1\"\n\n[test]\ndtheta_deg = {dtheta:?}\n\n[network]\nscr = {scr:?}\n\n[operating_point]\np_pre_pu = {p_pre:?}\n\n[trace]\n{map}\n"
    );
    let f = dir.join("conditions.toml");
    std::fs::write(&f, conditions).map_err(|e| io(&f, e))
}

/// Writes `t` in format `k` (0 CSV, 1 PSCAD, 2 COMTRADE, 3 MCAP); returns the file name and
/// the `map`/reader lines of its conditions file.
fn write_trace(dir: &Path, t: &Trace, k: usize) -> Result<(String, String)> {
    let (file, format) = [
        ("trace.csv", SaveFormat::Csv),
        ("trace.inf", SaveFormat::Pscad),
        ("trace.cfg", SaveFormat::Comtrade),
        ("trace.mcap", SaveFormat::Mcap),
    ][k.min(3)];
    let p = dir.join(file);
    save(&p, t, format).map_err(|e| io(&p, e))?;
    Ok((
        file.into(),
        format.trace_lines(&[("p_poi", "P_POI"), ("i2", "I2")]),
    ))
}
