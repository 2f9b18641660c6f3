//! The campaign summary as data, made from the result rows only (so a merged run and a
//! single run give the same summary): counts per class, the tests worst first, and per
//! plant a matrix Δθ × (P_pre, SCR) of classes and the P_poi overlay. Formatting and plots
//! are [`crate::report::summary`]'s.

use super::Row;
use serde::Serialize;

/// Order of severity, worst first; `error` is a test that could not be checked.
pub const SEVERITY: &[&str] = &[
    "error",
    "control_deficiency",
    "data_inconsistent",
    "insufficient_margin",
    "inconclusive",
    "physical_limitation",
    "compliant",
];

/// One test in the summary.
#[derive(Debug, Clone, Serialize)]
pub struct Line {
    /// Test id.
    pub id: String,
    /// Plant.
    pub plant: String,
    /// Class, or `error`.
    pub class: String,
    /// Index in [`SEVERITY`] (0 = worst).
    pub severity: usize,
    /// Declared jump (deg).
    pub dtheta_deg: Option<f64>,
    /// Declared P_pre (pu).
    pub p_pre_pu: Option<f64>,
    /// Declared SCR.
    pub scr: Option<f64>,
    /// Declared X/R.
    pub xr: Option<f64>,
    /// Declared I_max (pu).
    pub i_max_declared_pu: Option<f64>,
    /// The I_mono the class uses (pu): the measured one for a filtered trace.
    pub i_mono_pu: Option<f64>,
    /// Equivalent current (pu).
    pub i_eq_pu: Option<f64>,
    /// I_mono − declared I_max (pu).
    pub margin_pu: Option<f64>,
    /// First reason (or the error).
    pub reason: String,
    /// Path of the HTML report (else Markdown, else JSON) relative to the output folder.
    pub report: Option<String>,
    /// Overlay points `(t_ms, p_poi_pu)`.
    #[serde(skip)]
    pub overlay: Vec<(f64, f64)>,
}

/// One line of a plant's matrix: a (P_pre, SCR) pair and, per Δθ, the tests there.
#[derive(Debug, Clone, Serialize)]
pub struct MatrixLine {
    /// P_pre (pu).
    pub p_pre_pu: Option<f64>,
    /// SCR.
    pub scr: Option<f64>,
    /// Per Δθ column: the indices (into [`Summary::lines`]) of the tests in that cell.
    pub cells: Vec<Vec<usize>>,
}

/// A plant's part of the summary.
#[derive(Debug, Clone, Serialize)]
pub struct Plant {
    /// Plant name (empty: tests without one).
    pub name: String,
    /// The Δθ columns (deg), ascending.
    pub dtheta_deg: Vec<Option<f64>>,
    /// Matrix lines, by P_pre then SCR.
    pub matrix: Vec<MatrixLine>,
    /// Indices of the plant's tests (worst first).
    pub tests: Vec<usize>,
}

/// The whole summary.
#[derive(Debug, Clone, Serialize)]
pub struct Summary {
    /// Number of tests.
    pub tests: usize,
    /// `(class, count)` in [`SEVERITY`] order, classes with no test omitted.
    pub counts: Vec<(String, usize)>,
    /// Every test, worst first, then by id.
    pub lines: Vec<Line>,
    /// Per plant, by name.
    pub plants: Vec<Plant>,
}

fn num(v: &serde_json::Value) -> Option<f64> {
    v.as_f64()
}

fn line(r: &Row) -> Line {
    let a = r.audit();
    let c = &a["conditions"];
    let class = r.class().unwrap_or("error").to_string();
    let severity = SEVERITY.iter().position(|s| *s == class).unwrap_or(0);
    let i_max = num(&c["i_max_declared_pu"]);
    let margin = r.0.get("margin_pu").and_then(num);
    let report = ["html", "md", "json"]
        .iter()
        .find_map(|e| a["reports"][*e].as_str().map(str::to_string));
    let overlay = match (
        a["overlay"]["t_ms"].as_array(),
        a["overlay"]["p_poi_pu"].as_array(),
    ) {
        (Some(t), Some(p)) => t
            .iter()
            .zip(p)
            .filter_map(|(t, p)| Some((t.as_f64()?, p.as_f64()?)))
            .collect(),
        _ => Vec::new(),
    };
    Line {
        id: r.id().to_string(),
        plant: a["plant"].as_str().unwrap_or("").to_string(),
        class,
        severity,
        dtheta_deg: num(&c["dtheta_deg"]),
        p_pre_pu: num(&c["p_pre_pu"]),
        scr: num(&c["scr"]),
        xr: num(&c["xr"]),
        i_max_declared_pu: i_max,
        i_mono_pu: margin.zip(i_max).map(|(m, i)| m + i),
        i_eq_pu: r.0.get("i_max_equivalent_pu").and_then(num),
        margin_pu: margin,
        reason: r.0["reasons"][0].as_str().unwrap_or("").to_string(),
        report,
        overlay,
    }
}

fn cmp_opt(a: Option<f64>, b: Option<f64>) -> std::cmp::Ordering {
    match (a, b) {
        (Some(x), Some(y)) => x.total_cmp(&y),
        (a, b) => a.is_some().cmp(&b.is_some()),
    }
}

/// `(class, count)` of `rows` in [`SEVERITY`] order (`error` for an error row), classes with
/// no test omitted.
pub fn counts(rows: &[Row]) -> Vec<(String, usize)> {
    SEVERITY
        .iter()
        .map(|s| {
            let n = rows
                .iter()
                .filter(|r| r.class().unwrap_or("error") == *s)
                .count();
            (s.to_string(), n)
        })
        .filter(|(_, n)| *n > 0)
        .collect()
}

impl Summary {
    /// The summary of `rows`.
    pub fn new(rows: &[Row]) -> Summary {
        let mut lines: Vec<Line> = rows.iter().map(line).collect();
        lines.sort_by(|a, b| a.severity.cmp(&b.severity).then_with(|| a.id.cmp(&b.id)));
        let counts = counts(rows);
        let mut names: Vec<String> = lines.iter().map(|l| l.plant.clone()).collect();
        names.sort();
        names.dedup();
        let plants = names.into_iter().map(|n| plant(&lines, n)).collect();
        Summary {
            tests: lines.len(),
            counts,
            lines,
            plants,
        }
    }
}

fn plant(lines: &[Line], name: String) -> Plant {
    let tests: Vec<usize> = (0..lines.len())
        .filter(|&i| lines[i].plant == name)
        .collect();
    let mut dthetas: Vec<Option<f64>> = tests.iter().map(|&i| lines[i].dtheta_deg).collect();
    dthetas.sort_by(|a, b| cmp_opt(*a, *b));
    dthetas.dedup_by(|a, b| a.map(f64::to_bits) == b.map(f64::to_bits));
    let mut keys: Vec<(Option<f64>, Option<f64>)> = tests
        .iter()
        .map(|&i| (lines[i].p_pre_pu, lines[i].scr))
        .collect();
    keys.sort_by(|a, b| cmp_opt(a.0, b.0).then(cmp_opt(a.1, b.1)));
    keys.dedup_by(|a, b| cmp_opt(a.0, b.0).is_eq() && cmp_opt(a.1, b.1).is_eq());
    let same = |a: Option<f64>, b: Option<f64>| cmp_opt(a, b).is_eq();
    let matrix = keys
        .into_iter()
        .map(|(p, s)| MatrixLine {
            p_pre_pu: p,
            scr: s,
            cells: dthetas
                .iter()
                .map(|&d| {
                    tests
                        .iter()
                        .copied()
                        .filter(|&i| {
                            let l = &lines[i];
                            same(l.p_pre_pu, p) && same(l.scr, s) && same(l.dtheta_deg, d)
                        })
                        .collect()
                })
                .collect(),
        })
        .collect();
    Plant {
        name,
        dtheta_deg: dthetas,
        matrix,
        tests,
    }
}
