//! Sweeps: I_max^mono over a grid of test conditions and bound settings, or P_min^ph2 over a
//! grid of current limits. Cases run in parallel (rayon, one Clarabel problem per thread).
//!
//! A case whose inputs are invalid or whose OCP is not solved yields a row with status
//! `error` and the message; the other rows are unaffected. Rows keep the grid's order.

use crate::bound::{self, BoundOutcome, BoundSettings};
use crate::conditions::TestConditions;
use crate::error::{Error, Result};
use crate::mono::{self, MonoSettings};
use crate::plant::Plant;
use rayon::prelude::*;
use serde::Serialize;

/// The most solves one sweep may ask for (cases × solves per case): beyond it the lists are
/// refused before anything is solved, since memory and time grow with the product.
pub const MAX_SWEEP_CASES: usize = 10_000;

/// The axes of a sweep; the cases are their Cartesian product (in this field order).
#[derive(Debug, Clone, Serialize)]
pub struct SweepGrid {
    /// Phase jumps (deg; converted at this edge).
    pub dtheta_deg: Vec<f64>,
    /// Engagement thresholds (pu).
    pub i_th_pu: Vec<f64>,
    /// Horizons as multiples of τ_sync.
    pub horizon_tau: Vec<f64>,
    /// Short-circuit ratios.
    pub scr: Vec<f64>,
    /// X/R ratios.
    pub xr: Vec<f64>,
    /// Pre-disturbance active powers (pu).
    pub p_pre_pu: Vec<f64>,
}

impl SweepGrid {
    /// The paper's sweep (sec. V-D/E): Δθ ∈ {−10, −20, −25, −30, −40, −50, −60}°,
    /// I_th ∈ {1.1, 1.2, 1.3}, T ∈ {3, 6}·τ_sync, at the base case's SCR, X/R and P_pre.
    pub fn paper(base: &TestConditions) -> Self {
        Self {
            dtheta_deg: vec![-10.0, -20.0, -25.0, -30.0, -40.0, -50.0, -60.0],
            i_th_pu: vec![1.1, 1.2, 1.3],
            horizon_tau: vec![3.0, 6.0],
            scr: vec![base.scr],
            xr: vec![base.xr],
            p_pre_pu: vec![base.p_pre_pu],
        }
    }

    /// Number of cases (the product of the axis lengths), saturating.
    pub fn len(&self) -> usize {
        [
            &self.dtheta_deg,
            &self.i_th_pu,
            &self.horizon_tau,
            &self.scr,
            &self.xr,
            &self.p_pre_pu,
        ]
        .iter()
        .fold(1usize, |n, axis| n.saturating_mul(axis.len()))
    }

    /// Whether the grid has no case.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Checks the grid before anything is solved: no axis empty, at most
    /// [`MAX_SWEEP_CASES`] solves (cases × `per_case`), and every value of every axis,
    /// applied alone to `base` and `s`, valid under the same ranges as a single run. An
    /// invalid value is reported under its list's name (`dtheta_list`, …).
    fn validate(&self, base: &TestConditions, s: &BoundSettings, per_case: usize) -> Result<()> {
        let jobs = self.len().saturating_mul(per_case);
        if jobs == 0 || jobs > MAX_SWEEP_CASES {
            return Err(Error::Settings {
                field: "sweep_cases",
                value: jobs as f64,
                reason: format!(
                    "a sweep needs between 1 and {MAX_SWEEP_CASES} solves (the product of the \
                     list lengths); give every list at least one value, or split the sweep"
                ),
            });
        }
        type Set = fn(&mut Case, f64);
        let axes: [(&'static str, &[f64], Set); 6] = [
            ("dtheta_list", &self.dtheta_deg, |c, v| c.dtheta_deg = v),
            ("i_th_list", &self.i_th_pu, |c, v| c.i_th_pu = v),
            ("horizon_tau_list", &self.horizon_tau, |c, v| {
                c.horizon_tau = v
            }),
            ("scr_list", &self.scr, |c, v| c.scr = v),
            ("xr_list", &self.xr, |c, v| c.xr = v),
            ("p_pre_list", &self.p_pre_pu, |c, v| c.p_pre_pu = v),
        ];
        for (field, values, set) in axes {
            for &v in values {
                let mut case = self.cases_first();
                set(&mut case, v);
                case.apply(base, s)
                    .and_then(|(_, s)| s.validate())
                    .map_err(|e| Error::Settings {
                        field,
                        value: v,
                        reason: e.to_string(),
                    })?;
            }
        }
        Ok(())
    }

    /// The first case (the first value of every axis); only called on a non-empty grid.
    fn cases_first(&self) -> Case {
        Case {
            dtheta_deg: self.dtheta_deg[0],
            i_th_pu: self.i_th_pu[0],
            horizon_tau: self.horizon_tau[0],
            scr: self.scr[0],
            xr: self.xr[0],
            p_pre_pu: self.p_pre_pu[0],
        }
    }

    fn cases(&self) -> Vec<Case> {
        let mut out = Vec::new();
        for &dtheta_deg in &self.dtheta_deg {
            for &i_th_pu in &self.i_th_pu {
                for &horizon_tau in &self.horizon_tau {
                    for &scr in &self.scr {
                        for &xr in &self.xr {
                            for &p_pre_pu in &self.p_pre_pu {
                                out.push(Case {
                                    dtheta_deg,
                                    i_th_pu,
                                    horizon_tau,
                                    scr,
                                    xr,
                                    p_pre_pu,
                                });
                            }
                        }
                    }
                }
            }
        }
        out
    }
}

/// The inputs of one case.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Case {
    /// Phase jump (deg).
    pub dtheta_deg: f64,
    /// I_th (pu).
    pub i_th_pu: f64,
    /// Horizon / τ_sync.
    pub horizon_tau: f64,
    /// SCR.
    pub scr: f64,
    /// X/R.
    pub xr: f64,
    /// P_pre (pu).
    pub p_pre_pu: f64,
}

impl Case {
    fn apply(&self, base: &TestConditions, s: &BoundSettings) -> Result<(Plant, BoundSettings)> {
        let mut c = base.clone().with_dtheta_deg(self.dtheta_deg);
        c.scr = self.scr;
        c.xr = self.xr;
        c.p_pre_pu = self.p_pre_pu;
        let mut s = s.clone();
        s.i_th_pu = self.i_th_pu;
        s.horizon_s = Some(self.horizon_tau * s.tau_sync_s);
        Ok((Plant::new(&c)?, s))
    }
}

/// One row of an I_mono sweep.
#[derive(Debug, Clone, Serialize)]
pub struct MonoRow {
    /// Inputs.
    #[serde(flatten)]
    pub case: Case,
    /// I_max^mono (pu), `None` unless found.
    pub i_mono_pu: Option<f64>,
    /// `found` | `not_needed` | `none_in_range` | `no_limiting_phase` | `error`.
    pub status: String,
    /// t_lim (s) when there is a limiting phase.
    pub t_lim_s: Option<f64>,
    /// Whether the limiter engages before the geometric dip is over (result convention-sensitive).
    pub limits_during_geometric_dip: Option<bool>,
    /// Number of OCP solves the search took.
    pub solves: usize,
    /// The error message for status `error`.
    pub error: Option<String>,
}

/// One row of a P_min^ph2-over-I_max sweep.
#[derive(Debug, Clone, Serialize)]
pub struct PminRow {
    /// Inputs.
    #[serde(flatten)]
    pub case: Case,
    /// Current limit (pu).
    pub i_max_pu: f64,
    /// P_min^ph2 (pu), `None` without a solved Phase 2.
    pub p_min_ph2_pu: Option<f64>,
    /// P_poi(0−) (pu).
    pub p_pre_pu: Option<f64>,
    /// `Solved` | `AlmostSolved` | `no_limiting_phase` | `error`.
    pub solver_status: String,
    /// Interior-point iterations.
    pub iterations: Option<u32>,
    /// The error message for status `error`.
    pub error: Option<String>,
}

/// I_max^mono for every case of `grid`.
pub fn mono_sweep(
    base: &TestConditions,
    s: &BoundSettings,
    ms: &MonoSettings,
    grid: &SweepGrid,
) -> Result<Vec<MonoRow>> {
    grid.validate(base, s, 1)?;
    for &i_th in &grid.i_th_pu {
        ms.validate(i_th)?;
    }
    Ok(grid
        .cases()
        .par_iter()
        .map(|case| {
            let run = case
                .apply(base, s)
                .and_then(|(p, s)| mono::search(&p, &s, ms));
            match run {
                Ok(m) => MonoRow {
                    case: *case,
                    i_mono_pu: m.i_mono_pu,
                    status: m.status.as_str().into(),
                    t_lim_s: m.t_lim_s,
                    limits_during_geometric_dip: m.limits_during_geometric_dip,
                    solves: m.evaluations.len(),
                    error: None,
                },
                Err(e) => MonoRow {
                    case: *case,
                    i_mono_pu: None,
                    status: "error".into(),
                    t_lim_s: None,
                    limits_during_geometric_dip: None,
                    solves: 0,
                    error: Some(e.to_string()),
                },
            }
        })
        .collect())
}

/// P_min^ph2 for every case of `grid` and every limit in `i_max_pu`.
pub fn pmin_sweep(
    base: &TestConditions,
    s: &BoundSettings,
    grid: &SweepGrid,
    i_max_pu: &[f64],
) -> Result<Vec<PminRow>> {
    grid.validate(base, s, i_max_pu.len())?;
    if let Some(&bad) = i_max_pu.iter().find(|i| !(i.is_finite() && **i > 0.0)) {
        return Err(Error::Settings {
            field: "i_max_list",
            value: bad,
            reason: "every current limit must be a finite number > 0 pu".into(),
        });
    }
    let jobs: Vec<(Case, f64)> = grid
        .cases()
        .into_iter()
        .flat_map(|c| i_max_pu.iter().map(move |&i| (c, i)))
        .collect();
    Ok(jobs
        .par_iter()
        .map(|&(case, i_max)| {
            let mut row = PminRow {
                case,
                i_max_pu: i_max,
                p_min_ph2_pu: None,
                p_pre_pu: None,
                solver_status: "error".into(),
                iterations: None,
                error: None,
            };
            match case
                .apply(base, s)
                .and_then(|(p, s)| bound::compute(&p, &s, Some(i_max)))
            {
                Ok(BoundOutcome::Limited(b)) => {
                    row.p_min_ph2_pu = Some(b.p_min_ph2_pu);
                    row.p_pre_pu = Some(b.p_pre_pu);
                    row.solver_status = format!("{:?}", b.solver_status);
                    row.iterations = Some(b.iterations);
                }
                Ok(BoundOutcome::NoLimitingPhase { .. }) => {
                    row.solver_status = "no_limiting_phase".into()
                }
                Err(e) => row.error = Some(e.to_string()),
            }
            row
        })
        .collect())
}
