//! Virtual synchronous machine, REGFM_B1-like (the reference note's sec. 2), in its
//! specification's block order: measurement lags (P, Q, |v|, and the current in the PLL
//! frame) → PLL as an observer → P–f droop → swing equation with damping `D1` and washout
//! damping `D2·s/(s+ωD)` → relative angle `δIT` (between the VSM and the PLL) bounded by the
//! steady-state angle limits `δITmax`, `δITmin` → Q–V droop → voltage PI with the moving
//! `Emin`/`Emax` → EMF `E∠(δPLL + δIT)` behind `Re + jXe` → the shared output stage (the
//! fast `ImaxF` circular clamp and the inner current loop).
//!
//! The steady-state limit acts on the angle `δIT`, not on the current: its outer bound
//! `asin(Xe·ImaxSS)` is static (it binds at once, as fast as the PLL moves), and only its
//! tightening below that, while the active current exceeds `kf·ImaxSS`, is the slow
//! `kI`-rate integral (the paper's "limiting-loop lag"). The fast clamp is the only limit on
//! the current itself. States: `Pf, Qf, Vf, Idf, Iqf, xPLL, δPLL, xTp, Δωm, xD, δIT,
//! δITmax, δITmin, xv, iv_d, iv_q` (δ in the plant frame, rad; Δω in pu of ω0).

use super::blocks::{bounded_rate, lag_out, lag_rate, to_frame, Pll};
use super::circuit::{powers, Meas};
use super::stage::{self, Stage};
use super::{Drive, Source};
use crate::dq::{angle, Dq};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// REGFM_B1-like parameters (model TOML `[vsm]`; defaults in `models/vsm.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VsmParams {
    /// Virtual resistance Re (pu).
    pub rv_pu: f64,
    /// Virtual reactance Xe (pu).
    pub xv_pu: f64,
    /// Lags TPf, TQf, TVf, TIf (s).
    pub tpf_s: f64,
    /// Q lag (s).
    pub tqf_s: f64,
    /// |v| lag (s).
    pub tvf_s: f64,
    /// Current lag in the PLL frame (s).
    pub tif_s: f64,
    /// The observer PLL.
    pub pll: Pll,
    /// P–f droop mp (pu/pu).
    pub mp: f64,
    /// Droop filter Tp (s).
    pub tp_s: f64,
    /// Inertia constant H (s).
    pub h_s: f64,
    /// Damping D1 (pu).
    pub d1: f64,
    /// Washout damping D2 (pu).
    pub d2: f64,
    /// Washout corner ωD (rad/s).
    pub wd_rad_s: f64,
    /// Δωm limits (pu).
    pub dw_max_pu: f64,
    /// Lower Δωm limit (pu).
    pub dw_min_pu: f64,
    /// Steady-state current limit ImaxSS (pu).
    pub imax_ss_pu: f64,
    /// `true`: ImaxSS is the run's I_max (the value above is then unused), so a sweep of
    /// I_max moves the steady-state and the fast limit together.
    pub imax_ss_follows_i_max: bool,
    /// IdmaxSS = kf·ImaxSS.
    pub kf: f64,
    /// Rate of the angle-limit integrators kI (1/s).
    pub ki_lim: f64,
    /// Negative-Id scaling Ke.
    pub ke: f64,
    /// `true`: storage (negative Id allowed, ESFlag 1).
    pub storage: bool,
    /// Q–V droop mq.
    pub mq: f64,
    /// Voltage PI gains.
    pub kpv: f64,
    /// Voltage PI integral gain (1/s).
    pub kiv: f64,
}

const PF: usize = 0;
const QF: usize = 1;
const VF: usize = 2;
const IDF: usize = 3;
const IQF: usize = 4;
const XPLL: usize = 5;
const DPLL: usize = 6;
const XTP: usize = 7;
const DWM: usize = 8;
const XD: usize = 9;
const DIT: usize = 10;
const DITMAX: usize = 11;
const DITMIN: usize = 12;
const XV: usize = 13;
const IV: usize = 14;
/// Number of VSM states.
pub const N: usize = IV + stage::N;

/// The VSM with its set-points.
#[derive(Debug, Clone)]
pub struct Vsm {
    p: VsmParams,
    stage: Stage,
    omega0: f64,
    p_ref: f64,
    q_ref: f64,
    v_ref: f64,
}

impl VsmParams {
    fn delta_max(&self) -> f64 {
        (self.xv_pu * self.imax_ss_pu).min(1.0).asin()
    }

    /// Emin, Emax of the voltage PI for |v| = `vf` and PLL-frame current `idf`.
    fn e_bounds(&self, vf: f64, idf: f64) -> (f64, f64) {
        let iq = (self.imax_ss_pu.powi(2) - idf * idf).max(0.0).sqrt();
        let x = self.xv_pu;
        let b = |s: f64| ((vf + s * iq * x).powi(2) + (idf * x).powi(2)).sqrt();
        (b(-1.0), b(1.0))
    }
}

impl Vsm {
    /// Initialises from the steady state (reference note sec. 2.3, bumpless): `δPLL = θ`,
    /// `δIT = ∠E0 − θ`, `Pref = P0`, `Qref = 0`, `Vref = |v0| + mq Q0`, `xv = E0`, angle
    /// limits pegged at `±δmax`. Errors when the operating point violates a limit.
    pub fn new(mut p: VsmParams, stage: Stage, omega0: f64, m: &Meas) -> Result<(Self, Vec<f64>)> {
        if p.imax_ss_follows_i_max {
            p.imax_ss_pu = stage.i_max_pu;
        }
        let (p0, q0) = powers(m.vt, m.i2);
        let v0 = m.vt.norm();
        let e0 = stage.emf_for(m.vt, m.i2);
        let th = angle(m.vt);
        let i_pll = to_frame(m.i2, th);
        let dmax = p.delta_max();
        let dit = angle(e0) - th;
        let fail = |field, value, reason: String| {
            Err(Error::Settings {
                field,
                value,
                reason,
            })
        };
        if dit.abs() >= dmax {
            return fail(
                "vsm.imax_ss_pu",
                p.imax_ss_pu,
                format!(
                    "the pre-jump angle across Xe ({dit:.4} rad) reaches the steady-state \
                     angle limit asin(Xe·ImaxSS) = {dmax:.4} rad; raise imax_ss_pu"
                ),
            );
        }
        if i_pll.x > p.kf * p.imax_ss_pu {
            return fail(
                "vsm.kf",
                p.kf,
                format!(
                    "the pre-jump active current {:.4} pu exceeds kf·ImaxSS = {:.4} pu",
                    i_pll.x,
                    p.kf * p.imax_ss_pu
                ),
            );
        }
        let (emin, emax) = p.e_bounds(v0, i_pll.x);
        if e0.norm() < emin || e0.norm() > emax {
            return fail(
                "vsm.imax_ss_pu",
                p.imax_ss_pu,
                format!(
                    "the pre-jump EMF {:.4} pu is outside [Emin, Emax] = [{emin:.4}, {emax:.4}]",
                    e0.norm()
                ),
            );
        }
        let mut x = vec![0.0; N];
        x[PF] = p0;
        x[QF] = q0;
        x[VF] = v0;
        x[IDF] = i_pll.x;
        x[IQF] = i_pll.y;
        x[DPLL] = th;
        x[DIT] = dit;
        x[DITMAX] = dmax;
        x[DITMIN] = if p.storage { -dmax } else { 0.0 };
        x[XV] = e0.norm();
        x[IV..].copy_from_slice(&Stage::init(m.i2, m.vcap));
        let c = Self {
            p,
            stage,
            omega0,
            p_ref: p0,
            q_ref: 0.0,
            v_ref: v0 + p.mq * q0,
        };
        Ok((c, x))
    }
}

impl Source for Vsm {
    fn n_states(&self) -> usize {
        N
    }

    fn eval(&self, x: &[f64], m: &Meas, dx: &mut [f64]) -> Drive {
        let p = &self.p;
        let (pt, qt) = powers(m.vt, m.i2);
        let vt = m.vt.norm();
        let i_pll = to_frame(m.i2, x[DPLL]);
        let pf = lag_out(x[PF], pt, p.tpf_s);
        let qf = lag_out(x[QF], qt, p.tqf_s);
        let vf = lag_out(x[VF], vt, p.tvf_s);
        let idf = lag_out(x[IDF], i_pll.x, p.tif_s);
        dx[PF] = lag_rate(x[PF], pt, p.tpf_s);
        dx[QF] = lag_rate(x[QF], qt, p.tqf_s);
        dx[VF] = lag_rate(x[VF], vt, p.tvf_s);
        dx[IDF] = lag_rate(x[IDF], i_pll.x, p.tif_s);
        dx[IQF] = lag_rate(x[IQF], i_pll.y, p.tif_s);
        let pll = p.pll.rates(x[XPLL], x[DPLL], m.vt, self.omega0);
        dx[XPLL] = pll.dx;
        dx[DPLL] = pll.ddelta;
        // Droop (wFlag 0: on the VSM speed) and swing equation.
        let dwm = x[DWM];
        let dw_dr = lag_out(x[XTP], dwm, p.tp_s);
        dx[XTP] = lag_rate(x[XTP], dwm, p.tp_s);
        let p_cmd = self.p_ref - dw_dr / p.mp;
        let p_d2 = p.d2 * (dwm - x[XD]);
        dx[XD] = p.wd_rad_s * (dwm - x[XD]);
        let accel = (p_cmd - pf - p.d1 * dwm - p_d2) / (2.0 * p.h_s);
        dx[DWM] = bounded_rate(dwm, accel, p.dw_min_pu, p.dw_max_pu);
        // Relative angle and its limits: static at ±δmax, tightened by the slow integrals.
        let dmax = p.delta_max();
        let id_max = p.kf * p.imax_ss_pu;
        dx[DITMAX] = bounded_rate(x[DITMAX], p.ki_lim * (id_max - idf), 0.0, dmax);
        dx[DITMIN] = if p.storage {
            bounded_rate(x[DITMIN], p.ki_lim * (-p.ke * id_max - idf), -dmax, 0.0)
        } else {
            0.0
        };
        let rel_rate = self.omega0 * (dwm - pll.dw_pu);
        dx[DIT] = bounded_rate(x[DIT], rel_rate, x[DITMIN], x[DITMAX]);
        // Voltage.
        let v_cmd = self.v_ref + p.mq * (self.q_ref - qf);
        let (emin, emax) = p.e_bounds(vf, idf);
        let err = v_cmd - vf;
        dx[XV] = bounded_rate(x[XV], p.kiv * err, emin, emax);
        let e_mag = p.kpv * err + x[XV].clamp(emin, emax);
        let d = x[DPLL] + x[DIT].clamp(x[DITMIN], x[DITMAX]);
        let e = Dq::new(d.cos(), d.sin()) * e_mag;
        let out = self.stage.eval(e, &x[IV..], Dq::zeros(), m, &mut dx[IV..]);
        out.drive()
    }

    fn project(&self, x: &mut [f64]) {
        let p = &self.p;
        let dmax = p.delta_max();
        x[DWM] = x[DWM].clamp(p.dw_min_pu, p.dw_max_pu);
        x[DITMAX] = x[DITMAX].clamp(0.0, dmax);
        x[DITMIN] = x[DITMIN].clamp(-dmax, 0.0);
        x[DIT] = x[DIT].clamp(x[DITMIN], x[DITMAX]);
    }
}
