//! Settings of the Phase-2 bound: the OCP weights of eq. (ocp) and every convention the paper
//! leaves open, each with its documented default.
//!
//! | setting | default | paper | why this default |
//! |---|---|---|---|
//! | `i_th_pu` | 1.2 | sec. V, "e.g. 1.2 pu" | paper's value |
//! | `tau_sync_s` | 0.020 | sec. V-D | paper's value |
//! | `horizon_s` | 3·τ_sync | sec. V-D | paper's value |
//! | `w_t`, `w_r` | 10, 1e-4 | sec. V-D | paper's values (cost in pu²·s, rate in pu²/s) |
//! | `q_radial`, `q_tangential` | 1, 0.5 | sec. V-D polar `Q_T` | paper's values, mapped to Cartesian at i2_ss |
//! | `v_max_pu` | 1.3 | not stated | above |vc_ss| of every paper case; reported when active |
//! | `rate_anchor` | on | not stated | vc cannot jump at t_lim either: the rate term also prices `vc_0 − vc(0+)` |
//! | `ref_origin` | `tlim` | eq. (vc_ref) ambiguous | the OCP clock starts at t_lim, where vc = vc(0+) |
//! | `window_start` | `ideal-recovery` | eq. (Pmin) says t_lim; the paper's figures start at recovery | exempts exactly the Proposition-1 dip, at an instant that does not move with I_max |
//! | `window_tail_s` | τ_sync/2 = 10 ms | not stated | excludes the terminal-penalty pull-down (see docs/paper-reproduction.md) |
//! | `step_s`, `grading_s` | 50 µs, 5 ms | RK4, N unstated | converged: halving `step` moves I_mono < 0.2 % |
//! | `dip_tol_pu` | 1e-4 | "beyond numerical noise" | 100× the measured discretisation noise of P_min |
//! | `geometric_tail_s` | 0.1 ms (at most 0.5 ms) | not stated (the paper reads raw trajectories) | a trace, and the optimum read like it, may still climb out of the geometric dip at the window start, from no deeper than that dip (`series::phase2_start`); the reference models climb out 0.02–0.05 ms late, the optimum at SCR 5, X/R 10 within 0.1 ms; a unit 0.45 ms late is not exempt |
//!
//! Ranges (checked by [`BoundSettings::validate`], before anything is built): `step_s` ≥ 1 µs
//! and ≤ T/10, `grading_s` ≥ `step_s`, T ≤ 10 s, at most [`MAX_OCP_INTERVALS`] mesh intervals,
//! `window_tail_s` ≤ T/2 (a longer tail would shrink the P_min window until no dip is seen).
//!
//! This module validates ranges; it does not build or solve anything.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// Finest discretisation step accepted (s): 1 µs, 50× finer than the converged default.
pub const MIN_STEP_S: f64 = 1e-6;
/// Longest OCP horizon accepted (s).
pub const MAX_HORIZON_S: f64 = 10.0;
/// Longest geometric-dip tail allowance accepted (s).
pub const MAX_GEOMETRIC_TAIL_S: f64 = 0.5e-3;
/// Most OCP intervals a mesh may have (the defaults give about 260): solver memory and time
/// grow with it, so a finer mesh is refused before anything is built.
pub const MAX_OCP_INTERVALS: usize = 100_000;

/// Time origin of the voltage reference of eq. (vc_ref).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum RefOrigin {
    /// The reference starts relaxing at `t_lim` (OCP time 0). Default.
    Tlim,
    /// The reference started relaxing at the jump: at `t_lim` it has already moved.
    Jump,
}

impl std::fmt::Display for RefOrigin {
    /// The value as the command line spells it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Tlim => "tlim",
            Self::Jump => "jump",
        })
    }
}

/// Where the P_min window of eq. (Pmin) starts.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum WindowStart {
    /// At `t_lim`, as eq. (Pmin) is written. When t_lim comes before the geometric dip has
    /// ended, that dip is counted as a Phase-2 dip.
    Tlim,
    /// At the first time after the jump that this trajectory's P_poi is back at P_pre (never
    /// before `t_lim`); the paper's Fig. of optimal trajectories is drawn from there. Caveat: a
    /// trajectory that dips in Phase 2 before it ever recovers has its dip excluded.
    Recovery,
    /// At the first time the *frozen-voltage* response's P_poi is back at P_pre (the end of
    /// the Proposition-1 geometric dip; never before `t_lim`). The same instant for every
    /// I_max, so the window cannot move to hide a Phase-2 dip. Default.
    #[serde(alias = "ideal-recovery")]
    IdealRecovery,
}

impl std::fmt::Display for WindowStart {
    /// The value as the command line spells it.
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Self::Tlim => "tlim",
            Self::Recovery => "recovery",
            Self::IdealRecovery => "ideal-recovery",
        })
    }
}

/// Settings of the bound computation. See the module table for defaults and reasons.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct BoundSettings {
    /// Limiter engagement threshold I_th (pu).
    pub i_th_pu: f64,
    /// Re-synchronisation time constant τ_sync of eq. (vc_ref) (s).
    pub tau_sync_s: f64,
    /// OCP horizon T (s); `None` means `3·τ_sync`.
    pub horizon_s: Option<f64>,
    /// Finest discretisation step, at `t_lim` (s).
    pub step_s: f64,
    /// Grading length: the step has doubled `grading_s` after `t_lim` (s).
    pub grading_s: f64,
    /// Terminal-voltage limit V_max (pu).
    pub v_max_pu: f64,
    /// Terminal-penalty weight w_T.
    pub w_t: f64,
    /// Rate-regulariser weight w_r (s²).
    pub w_r: f64,
    /// Radial weight of Q_T (current magnitude error).
    pub q_radial: f64,
    /// Tangential weight of Q_T (current angle error, per rad²).
    pub q_tangential: f64,
    /// Whether the rate term also prices the step from vc(0+) to the first Phase-2 voltage.
    pub rate_anchor: bool,
    /// Time origin of vc_ref.
    pub ref_origin: RefOrigin,
    /// Start of the P_min window.
    pub window_start: WindowStart,
    /// Length excluded at the end of the horizon from the P_min window (s).
    pub window_tail_s: f64,
    /// A Phase-2 excursion below `P_poi(0−) − dip_tol_pu` counts as a dip (pu).
    pub dip_tol_pu: f64,
    /// Where P is read like a trace (the trace itself, and the optimum through its filter at
    /// its samples; not the raw `P_min^ph2` of eq. Pmin): a monotone rise at the Phase-2
    /// window's start that is back at P_pre within this long is the geometric dip's tail,
    /// not a Phase-2 dip (s; [`crate::series::phase2_extreme`]).
    pub geometric_tail_s: f64,
}

impl Default for BoundSettings {
    fn default() -> Self {
        Self {
            i_th_pu: 1.2,
            tau_sync_s: 0.020,
            horizon_s: None,
            step_s: 50e-6,
            grading_s: 5e-3,
            v_max_pu: 1.3,
            w_t: 10.0,
            w_r: 1e-4,
            q_radial: 1.0,
            q_tangential: 0.5,
            rate_anchor: true,
            ref_origin: RefOrigin::Tlim,
            window_start: WindowStart::IdealRecovery,
            window_tail_s: 0.010,
            dip_tol_pu: 1e-4,
            geometric_tail_s: 0.1e-3,
        }
    }
}

impl BoundSettings {
    /// The horizon T actually used (s).
    pub fn horizon(&self) -> f64 {
        self.horizon_s.unwrap_or(3.0 * self.tau_sync_s)
    }

    /// Checks every range; returns the settings unchanged when valid.
    pub fn validate(self) -> Result<Self> {
        let t = self.horizon();
        let intervals = super::mesh::count(t, self.step_s, self.grading_s);
        let checks: [(&'static str, f64, bool, &str); 14] = [
            (
                "i_th_pu",
                self.i_th_pu,
                self.i_th_pu > 0.0,
                "must be > 0 pu",
            ),
            (
                "tau_sync_s",
                self.tau_sync_s,
                self.tau_sync_s > 0.0,
                "must be > 0 s",
            ),
            (
                "horizon_s",
                t,
                t > 0.0 && t <= MAX_HORIZON_S,
                "must be > 0 s and at most 10 s (the OCP covers re-synchronisation, τ_sync scale)",
            ),
            (
                "step_s",
                self.step_s,
                self.step_s >= MIN_STEP_S && self.step_s <= t / 10.0,
                "must be at least 1 µs and at most a tenth of the horizon",
            ),
            (
                "grading_s",
                self.grading_s,
                self.grading_s >= self.step_s,
                "must be at least the step",
            ),
            (
                "step_s",
                self.step_s,
                intervals <= MAX_OCP_INTERVALS as f64,
                "with this horizon and grading gives more than 100,000 OCP intervals (the cap \
                 on solver memory and time); lengthen the step or the grading",
            ),
            (
                "v_max_pu",
                self.v_max_pu,
                self.v_max_pu > 0.0,
                "must be > 0 pu",
            ),
            ("w_t", self.w_t, self.w_t >= 0.0, "must be ≥ 0"),
            ("w_r", self.w_r, self.w_r >= 0.0, "must be ≥ 0"),
            (
                "q_radial",
                self.q_radial,
                self.q_radial >= 0.0,
                "must be ≥ 0",
            ),
            (
                "q_tangential",
                self.q_tangential,
                self.q_tangential >= 0.0,
                "must be ≥ 0",
            ),
            (
                "window_tail_s",
                self.window_tail_s,
                self.window_tail_s >= 0.0 && self.window_tail_s <= 0.5 * t,
                "must be ≥ 0 and at most half the horizon: a longer tail leaves a P_min window \
                 too short to see a Phase-2 dip",
            ),
            (
                "dip_tol_pu",
                self.dip_tol_pu,
                self.dip_tol_pu >= 0.0,
                "must be ≥ 0 pu",
            ),
            (
                "geometric_tail_s",
                self.geometric_tail_s,
                (0.0..=MAX_GEOMETRIC_TAIL_S).contains(&self.geometric_tail_s),
                "must be ≥ 0 s and at most 0.5 ms: a longer allowance would take a slow Phase-2 \
                 recovery for the geometric dip's tail",
            ),
        ];
        for (field, value, ok, reason) in checks {
            if !(value.is_finite() && ok) {
                return Err(Error::Settings {
                    field,
                    value,
                    reason: reason.into(),
                });
            }
        }
        Ok(self)
    }
}
