//! Sweeps: I_max^mono over a grid of test conditions and bound settings, or P_min^ph2 over a
//! grid of current limits. Cases run in parallel (rayon, one Clarabel problem per thread).
//!
//! A case whose inputs are invalid or whose OCP is not solved yields a row with status
//! `error` and the message; the other rows are unaffected. Rows keep the grid's order.

use crate::bound::{self, BoundOutcome, BoundSettings};
use crate::conditions::TestConditions;
use crate::error::Result;
use crate::mono::{self, MonoSettings};
use crate::plant::Plant;
use rayon::prelude::*;
use serde::Serialize;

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
) -> Vec<MonoRow> {
    grid.cases()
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
        .collect()
}

/// P_min^ph2 for every case of `grid` and every limit in `i_max_pu`.
pub fn pmin_sweep(
    base: &TestConditions,
    s: &BoundSettings,
    grid: &SweepGrid,
    i_max_pu: &[f64],
) -> Vec<PminRow> {
    let jobs: Vec<(Case, f64)> = grid
        .cases()
        .into_iter()
        .flat_map(|c| i_max_pu.iter().map(move |&i| (c, i)))
        .collect();
    jobs.par_iter()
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
        .collect()
}
