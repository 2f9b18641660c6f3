//! The physical bound: the Phase-2 optimal-control problem of eq. (ocp) at one current limit.
//!
//! Phase 1 (`0 ≤ t < t_lim`) is the frozen-voltage response of [`crate::ideal`]; at `t_lim`
//! (eq. tlim) the OCP takes over from `i2(t_lim)`, treating the terminal voltage `vc` as the
//! control of the reduced grid-side model, eq. (i2_frozen). The OCP is convex, so its optimum
//! is the best P_poi trajectory any controller can produce under `|i2| ≤ I_max` and
//! `|vc| ≤ V_max` with the GFM voltage-tracking objective. From it, P_min^ph2 (eq. Pmin).
//!
//! Submodules: [`settings`] (weights and open conventions), [`mesh`] (graded time grid),
//! [`zoh`] (exact discretisation), [`formulation`] (the SOCP data), [`solve`] (Clarabel,
//! the only caller), [`trajectory`] (reconstruction and windows). This module does not search
//! over I_max (see [`crate::mono`]).

pub mod cache;
pub mod formulation;
pub mod mesh;
pub mod settings;
pub mod solve;
pub mod trajectory;
pub mod zoh;

use crate::dq::Dq;
use crate::error::{Error, Result};
use crate::ideal::IdealResponse;
use crate::plant::Plant;
use formulation::{i2_index, vc_index, Phase2Problem};
use nalgebra::Matrix2;
use serde::{Deserialize, Serialize};
pub use settings::{BoundSettings, RefOrigin, WindowStart};
pub use solve::SolveStatus;
use trajectory::Sample;
use zoh::GridSide;

/// Result of a bound computation that needed no solver failure to be reported.
#[derive(Debug, Clone)]
pub enum BoundOutcome {
    /// The frozen-voltage current never reaches I_th: there is no Phase 2 (small jumps, and
    /// positive ones that lower the current). No P_min^ph2 exists.
    NoLimitingPhase {
        /// Peak of the frozen-voltage current (pu).
        i_max_ideal_pu: f64,
    },
    /// The OCP was solved.
    Limited(Box<Bound>),
}

/// How well the returned solution satisfies the discretised problem (pu; 0 is exact).
#[derive(Debug, Clone, Copy, Serialize, Deserialize)]
pub struct Residuals {
    /// max_k |i2_{k+1} − Φ i2_k − Γ (vc_k − vg)|.
    pub dynamics_pu: f64,
    /// max_k (|i2_k| − I_max)⁺.
    pub current_violation_pu: f64,
    /// max_k (|vc_k| − V_max)⁺.
    pub voltage_violation_pu: f64,
}

/// The solved Phase-2 bound at one current limit.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Bound {
    /// Current limit (pu); `None` for the unconstrained problem.
    pub i_max_pu: Option<f64>,
    /// Engagement threshold I_th (pu).
    pub i_th_pu: f64,
    /// Engagement time t_lim after the jump (s).
    pub t_lim_s: f64,
    /// OCP horizon T (s).
    pub horizon_s: f64,
    /// Number of mesh intervals.
    pub intervals: usize,
    /// P_poi(0−), the pre-disturbance reference of eq. (Imono) (pu).
    pub p_pre_pu: f64,
    /// P_min^ph2 over the window (pu): eq. (Pmin) for a negative jump. For a positive jump
    /// the same quantity in the opposing frame, the *largest* P_poi (the non-opposing
    /// extreme; the paper treats negative jumps only, this is the convention gfmcheck
    /// extends it by, [`crate::conditions::opposing_sign`]).
    pub p_min_ph2_pu: f64,
    /// Time of P_min^ph2 after the jump (s).
    pub t_p_min_s: f64,
    /// Window start after the jump (s).
    pub window_start_s: f64,
    /// Window end after the jump (s).
    pub window_end_s: f64,
    /// First time P_poi is back at P_pre (s); `None` if it never is within the horizon.
    pub recovery_s: Option<f64>,
    /// First time the frozen-voltage P_poi is back at P_pre (s): the end of the geometric dip.
    pub ideal_recovery_s: Option<f64>,
    /// Whether t_lim comes before `ideal_recovery_s`: the geometric and Phase-2 dips overlap
    /// and P_min^ph2 is convention-sensitive (see the note).
    pub limits_during_geometric_dip: bool,
    /// The jump's opposing direction `dir` ([`crate::conditions::opposing_sign`]): `+1` for a
    /// negative jump, `−1` for a positive one.
    pub opposing_sign: f64,
    /// Whether `dir·(P_pre − P_min^ph2) > dip_tol` (a Phase-2 dip: below P_pre after a
    /// negative jump, above it after a positive one).
    pub dip: bool,
    /// Accepted solver status.
    pub solver_status: SolveStatus,
    /// Interior-point iterations.
    pub iterations: u32,
    /// Clarabel's solve time (s).
    pub solve_time_s: f64,
    /// Residuals of the solution in the discretised problem.
    pub residuals: Residuals,
    /// Largest |i2| over the Phase-2 samples (knots and interval midpoints) (pu).
    pub i2_peak_pu: f64,
    /// Whether |vc| ≤ V_max is active somewhere (within 1e-6 pu).
    pub v_max_active: bool,
    /// Notes that qualify the numbers (e.g. AlmostSolved, no recovery).
    pub notes: Vec<String>,
    /// The full trajectory: pre-jump sample, Phase 1, Phase 2.
    #[serde(skip)]
    pub trajectory: Vec<Sample>,
}

/// Cartesian Q_T equivalent to the paper's polar `diag(q_|i|, q_∠)` at `i2_ss`:
/// `q_r e_r e_rᵀ + (q_∠/|i2_ss|²) e_t e_tᵀ` (angle error ≈ tangential error / |i2_ss|).
/// At `i2_ss = 0` the radial direction is undefined and `q_r I` is used.
pub fn terminal_matrix(i2_ss: Dq, q_radial: f64, q_tangential: f64) -> Matrix2<f64> {
    let m = i2_ss.norm();
    if m < 1e-9 {
        return Matrix2::identity() * q_radial;
    }
    let er = i2_ss / m;
    let et = Dq::new(-er.y, er.x);
    er * er.transpose() * q_radial + et * et.transpose() * (q_tangential / (m * m))
}

/// A current no Phase-2 trajectory can exceed: with `|vc| ≤ V_max`, `|vc − vg| ≤ V_max + 1`
/// and, because `e^{A_g t}` is `e^{−σt}` times a rotation,
/// `|i2(t)| ≤ e^{−σt}|i2(0)| + (1 − e^{−σt})(V_max + 1)/Rt ≤ max(|i2(0)|, (V_max + 1)/Rt)`.
/// A limit at or above it can never bind, so its cones are dropped rather than written with a
/// huge radius (which would only degrade Clarabel's scaling).
pub fn current_ceiling_pu(plant: &Plant, i2_0_pu: f64, v_max_pu: f64) -> f64 {
    i2_0_pu.max((v_max_pu + 1.0) / plant.rt_pu())
}

/// A Phase-2 problem ready to formulate, or the reason there is none.
#[derive(Debug, Clone)]
pub enum Setup {
    /// The problem and its engagement time t_lim (s).
    Limited(Box<Phase2Problem>, f64),
    /// No limiting phase; the frozen-voltage peak current (pu).
    NoLimitingPhase(f64),
}

/// Builds the Phase-2 problem at `i_max_pu` (`None`: no current cones).
pub fn problem(plant: &Plant, settings: &BoundSettings, i_max_pu: Option<f64>) -> Result<Setup> {
    let s = settings.clone().validate()?;
    if let Some(i_max) = i_max_pu {
        if !(i_max.is_finite() && i_max >= s.i_th_pu) {
            return Err(Error::Settings {
                field: "i_max_pu",
                value: i_max,
                reason: format!(
                    "must be ≥ I_th = {} pu (Phase 2 starts at |i2| = I_th)",
                    s.i_th_pu
                ),
            });
        }
    }
    let vc_ss = plant.steady.vc_pu;
    if vc_ss.norm() > s.v_max_pu {
        return Err(Error::Settings {
            field: "v_max_pu",
            value: s.v_max_pu,
            reason: format!(
                "below the pre-disturbance |vc| = {:.4} pu; raise `v_max_pu`",
                vc_ss.norm()
            ),
        });
    }
    let ideal = IdealResponse::new(plant);
    let Some(t_lim) = ideal.t_lim_s(s.i_th_pu) else {
        return Ok(Setup::NoLimitingPhase(ideal.peak().0));
    };
    let i2_0 = ideal.i2_at(t_lim);
    let ceiling = current_ceiling_pu(plant, i2_0.norm(), s.v_max_pu);
    let ref_age_s = match s.ref_origin {
        RefOrigin::Tlim => 0.0,
        RefOrigin::Jump => t_lim,
    };
    let p = Phase2Problem {
        grid: GridSide::of(plant),
        hs: mesh::graded(s.horizon(), s.step_s, s.grading_s),
        i2_0_pu: i2_0,
        vc_0plus_pu: ideal.vc_0plus_pu,
        vc_ss_pu: vc_ss,
        i2_ss_pu: plant.steady.i2_pu,
        tau_sync_s: s.tau_sync_s,
        ref_age_s,
        i_max_pu: i_max_pu.filter(|&i| i < ceiling),
        v_max_pu: Some(s.v_max_pu),
        w_t: s.w_t,
        w_r: s.w_r,
        q_t: terminal_matrix(plant.steady.i2_pu, s.q_radial, s.q_tangential),
        rate_anchor: s.rate_anchor,
    };
    Ok(Setup::Limited(Box::new(p), t_lim))
}

/// Solves the bound at `i_max_pu` (`None`: the unconstrained problem).
///
/// Errors: invalid settings, `I_max < I_th`, `V_max < |vc_ss|`, or a solver status other than
/// Solved/AlmostSolved ([`Error::Solver`]).
pub fn compute(
    plant: &Plant,
    settings: &BoundSettings,
    i_max_pu: Option<f64>,
) -> Result<BoundOutcome> {
    let (prob, t_lim) = match problem(plant, settings, i_max_pu)? {
        Setup::Limited(p, t) => (p, t),
        Setup::NoLimitingPhase(i_max_ideal_pu) => {
            return Ok(BoundOutcome::NoLimitingPhase { i_max_ideal_pu })
        }
    };
    let qp = prob.formulate();
    let out = solve::solve(&qp, i_max_pu.unwrap_or(f64::INFINITY))?;
    let ideal = IdealResponse::new(plant);
    let p_pre = plant.p_poi_pu(plant.steady.vc_pu, plant.steady.i2_pu, plant.steady.vg_pu);
    let ph1 = trajectory::phase1(&ideal, p_pre, t_lim, settings.step_s.max(1e-5));
    let ph2 = trajectory::phase2(plant, &prob, &out.x, t_lim);
    let recovery_s = trajectory::recovery_time(&ideal, p_pre, t_lim, &ph2);
    let mut notes = Vec::new();
    if out.status == SolveStatus::AlmostSolved {
        notes.push("Clarabel returned AlmostSolved: numbers hold to reduced tolerances (gap 5e-5, feasibility 1e-4)".into());
    }
    let ideal_recovery_s = trajectory::recovery_time(&ideal, p_pre, ideal_search_end(&ideal), &[]);
    let limits_during_geometric_dip = ideal_recovery_s.is_none_or(|t| t > t_lim);
    if limits_during_geometric_dip {
        notes.push(format!(
            "the limiter engages (t_lim = {:.3} ms) before the frozen-voltage P_poi has recovered from the \
             Proposition-1 dip: the Phase-2 dip and the geometric dip overlap, P_min^ph2 depends on the \
             --window-start convention, and a near-tie with P_pre can flip with --step",
            t_lim * 1e3
        ));
    }
    let window_start_s = match settings.window_start {
        WindowStart::Tlim => t_lim,
        WindowStart::Recovery => match recovery_s {
            Some(t) => t.max(t_lim),
            None => {
                notes.push(
                    "P_poi never returns to P_pre within the horizon: window starts at t_lim"
                        .into(),
                );
                t_lim
            }
        },
        WindowStart::IdealRecovery => match ideal_recovery_s {
            Some(t) => t.max(t_lim),
            None => {
                notes.push(
                    "the frozen-voltage P_poi never returns to P_pre: window starts at t_lim"
                        .into(),
                );
                t_lim
            }
        },
    };
    let window_end_s = t_lim + settings.horizon() - settings.window_tail_s;
    let edges = [window_start_s, window_end_s]
        .map(|t| trajectory::phase2_at(plant, &prob, &out.x, t_lim, t));
    let dir = plant.conditions.opposing_sign();
    let (p_min, t_p_min) =
        trajectory::window_extreme(ph2.iter().chain(&edges), window_start_s, window_end_s, dir)
            .ok_or(Error::Settings {
                field: "window_tail_s",
                value: settings.window_tail_s,
                reason: "leaves an empty P_min window; shorten it or lengthen `horizon_s`".into(),
            })?;
    let residuals = residuals(&prob, &out.x);
    let i2_peak_pu = ph2.iter().map(|s| s.i2_mag_pu).fold(0.0, f64::max);
    let v_max_active = ph2.iter().any(|s| s.vc_mag_pu > settings.v_max_pu - 1e-6);
    let mut trajectory = ph1;
    trajectory.extend(ph2);
    Ok(BoundOutcome::Limited(Box::new(Bound {
        i_max_pu,
        i_th_pu: settings.i_th_pu,
        t_lim_s: t_lim,
        horizon_s: settings.horizon(),
        intervals: prob.intervals(),
        p_pre_pu: p_pre,
        p_min_ph2_pu: p_min,
        t_p_min_s: t_p_min,
        window_start_s,
        window_end_s,
        recovery_s,
        ideal_recovery_s,
        limits_during_geometric_dip,
        opposing_sign: dir,
        dip: dir * (p_pre - p_min) > settings.dip_tol_pu,
        solver_status: out.status,
        iterations: out.iterations,
        solve_time_s: out.solve_time_s,
        residuals,
        i2_peak_pu,
        v_max_active,
        notes,
        trajectory,
    })))
}

/// How long the frozen-voltage recovery is searched: one line cycle.
fn ideal_search_end(ideal: &IdealResponse) -> f64 {
    std::f64::consts::TAU / ideal.plant().omega_b_rad_s
}

/// Residuals of `x` in the discretised problem `prob`.
pub fn residuals(prob: &Phase2Problem, x: &[f64]) -> Residuals {
    let at = |j: usize| Dq::new(x[j], x[j + 1]);
    let mut r = Residuals {
        dynamics_pu: 0.0,
        current_violation_pu: 0.0,
        voltage_violation_pu: 0.0,
    };
    let mut i_k = prob.i2_0_pu;
    for (k, &h) in prob.hs.iter().enumerate() {
        let vc = at(vc_index(k));
        let i_next = at(i2_index(k + 1));
        r.dynamics_pu = r
            .dynamics_pu
            .max((i_next - prob.grid.advance(i_k, vc, h)).norm());
        if let Some(im) = prob.i_max_pu {
            r.current_violation_pu = r.current_violation_pu.max(i_next.norm() - im);
        }
        if let Some(vm) = prob.v_max_pu {
            r.voltage_violation_pu = r.voltage_violation_pu.max(vc.norm() - vm);
        }
        i_k = i_next;
    }
    r
}
