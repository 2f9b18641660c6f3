//! Hybrid GFM, REGFM_C1-like (the reference note's sec. 3; its evidence is the weakest: the
//! structure follows the public parameter lists and a third-party work-in-progress
//! implementation, the defaults are placeholders there). Two branches in parallel:
//!
//! - a **grid-following** current branch in the PLL frame carrying the dispatch:
//!   `Ip = P0/Vf`, `Iq = Q0/Vf + kqv·db(Vref0 − Vf)`, lag TIf, P-priority circular limit;
//! - a **VSM** branch starting at zero current: `2H Δωm' = Pcmd − P_GFM − D1 Δωm −
//!   D2·s/(s+ωD)·Δωm`, `Pcmd = clamp(−Δωm,f/mp, ±ΔP_GFM)` (Δωm,f: lag Tωm), `δ' = ω0 Δωm`;
//!   voltage PI on `Vref − Vf − mq·Q_GFM` with output limits ±ΔE and lag TVSM, EMF behind
//!   `Rs + jXs` (the shared stage's virtual inductor).
//!
//! The total current reference is clamped uniformly at I_max by the shared output stage
//! (both branch currents divided by `|I_tot|/I_max`, angle kept), the paper's description.
//! States: `Pg, Qg, Vf, xPLL, δPLL, Δωm, xD, Δωm,f, δ, xE, Ef, Ipf, Iqf, iv_d, iv_q`.

use super::blocks::{bounded_rate, from_frame, lag_out, lag_rate, Pll};
use super::circuit::{powers, Meas};
use super::stage::{self, Stage};
use super::{Drive, Source};
use crate::dq::{angle, Dq};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// REGFM_C1-like parameters (model TOML `[hybrid]`; defaults in `models/hybrid.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct HybridParams {
    /// GFM branch source resistance Rs (pu).
    pub rv_pu: f64,
    /// GFM branch source reactance Xs (pu).
    pub xv_pu: f64,
    /// GFM-branch P and Q lags, |v| lag (s).
    pub tpf_s: f64,
    /// |v| lag (s).
    pub tvf_s: f64,
    /// GFL current lag TIf (s).
    pub tif_s: f64,
    /// The GFL branch's PLL.
    pub pll: Pll,
    /// VSM droop mp (pu/pu).
    pub mp: f64,
    /// VSM droop output limit ΔP_GFM (pu, symmetric).
    pub dp_gfm_max_pu: f64,
    /// Speed lag of the droop Tωm (s).
    pub twm_s: f64,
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
    /// Q droop of the GFM branch mq.
    pub mq: f64,
    /// Voltage PI gains kpE, kiE.
    pub kpe: f64,
    /// Integral gain (1/s).
    pub kie: f64,
    /// Voltage PI output limit ΔE (pu, symmetric).
    pub de_max_pu: f64,
    /// EMF lag TVSM (s).
    pub tvsm_s: f64,
    /// GFL reactive-current gain kqv on the voltage deadband.
    pub kqv: f64,
    /// Voltage deadband half-width (pu).
    pub deadband_pu: f64,
    /// Lowest |v| used to turn power into current (pu).
    pub vmin_pu: f64,
}

const PG: usize = 0;
const QG: usize = 1;
const VF: usize = 2;
const XPLL: usize = 3;
const DPLL: usize = 4;
const DWM: usize = 5;
const XD: usize = 6;
const DWF: usize = 7;
const DELTA: usize = 8;
const XE: usize = 9;
const EF: usize = 10;
const IPF: usize = 11;
const IQF: usize = 12;
const IV: usize = 13;
/// Number of hybrid states.
pub const N: usize = IV + stage::N;

/// The hybrid controller with its set-points.
#[derive(Debug, Clone)]
pub struct Hybrid {
    p: HybridParams,
    stage: Stage,
    omega0: f64,
    p_gfl: f64,
    q_gfl: f64,
    v_ref: f64,
}

/// Symmetric deadband: 0 inside `±db`, the excess outside.
fn deadband(x: f64, db: f64) -> f64 {
    if x > db {
        x - db
    } else if x < -db {
        x + db
    } else {
        0.0
    }
}

impl Hybrid {
    /// Initialises from the steady state: the GFL branch carries P0, Q0; the VSM branch
    /// starts at zero current (`E = |v0|`, `δ = θ`).
    pub fn new(p: HybridParams, stage: Stage, omega0: f64, m: &Meas) -> Result<(Self, Vec<f64>)> {
        let (p0, q0) = powers(m.vt, m.i2);
        let v0 = m.vt.norm();
        if v0 < p.vmin_pu {
            return Err(Error::Settings {
                field: "hybrid.vmin_pu",
                value: p.vmin_pu,
                reason: format!("the pre-jump terminal voltage {v0:.4} pu is below it"),
            });
        }
        let th = angle(m.vt);
        let mut x = vec![0.0; N];
        x[PG] = 0.0;
        x[QG] = 0.0;
        x[VF] = v0;
        x[DPLL] = th;
        x[DELTA] = th;
        x[EF] = v0;
        x[IPF] = p0 / v0;
        x[IQF] = q0 / v0;
        x[IV..].copy_from_slice(&Stage::init(Dq::zeros(), m.vcap));
        let c = Self {
            p,
            stage,
            omega0,
            p_gfl: p0,
            q_gfl: q0,
            v_ref: v0,
        };
        Ok((c, x))
    }

    /// The GFL branch current command in its PLL frame `(Ip, Iq)`, P priority at I_max.
    fn gfl_command(&self, vf: f64) -> (f64, f64) {
        let p = &self.p;
        let v = vf.max(p.vmin_pu);
        let ip = (self.p_gfl / v).clamp(-self.stage.i_max_pu, self.stage.i_max_pu);
        let iq_room = (self.stage.i_max_pu.powi(2) - ip * ip).max(0.0).sqrt();
        let iq = self.q_gfl / v + p.kqv * deadband(self.v_ref - vf, p.deadband_pu);
        (ip, iq.clamp(-iq_room, iq_room))
    }
}

impl Source for Hybrid {
    fn n_states(&self) -> usize {
        N
    }

    fn eval(&self, x: &[f64], m: &Meas, dx: &mut [f64]) -> Drive {
        let p = &self.p;
        let iv = Dq::new(x[IV], x[IV + 1]);
        let (pg, qg) = powers(m.vt, iv);
        let vt = m.vt.norm();
        let pgf = lag_out(x[PG], pg, p.tpf_s);
        let qgf = lag_out(x[QG], qg, p.tpf_s);
        let vf = lag_out(x[VF], vt, p.tvf_s);
        dx[PG] = lag_rate(x[PG], pg, p.tpf_s);
        dx[QG] = lag_rate(x[QG], qg, p.tpf_s);
        dx[VF] = lag_rate(x[VF], vt, p.tvf_s);
        let pll = p.pll.rates(x[XPLL], x[DPLL], m.vt, self.omega0);
        dx[XPLL] = pll.dx;
        dx[DPLL] = pll.ddelta;
        // GFL branch: (Ip, Iq) lagged in the PLL frame; Q = V·Iq ⇒ frame q current = −Iq.
        let (ip, iq) = self.gfl_command(vf);
        dx[IPF] = lag_rate(x[IPF], ip, p.tif_s);
        dx[IQF] = lag_rate(x[IQF], iq, p.tif_s);
        let (ipf, iqf) = (lag_out(x[IPF], ip, p.tif_s), lag_out(x[IQF], iq, p.tif_s));
        let i_gfl = from_frame(Dq::new(ipf, -iqf), x[DPLL]);
        // VSM branch.
        let dwm = x[DWM];
        dx[DWF] = lag_rate(x[DWF], dwm, p.twm_s);
        let dwf = lag_out(x[DWF], dwm, p.twm_s);
        let p_cmd = (-dwf / p.mp).clamp(-p.dp_gfm_max_pu, p.dp_gfm_max_pu);
        dx[XD] = p.wd_rad_s * (dwm - x[XD]);
        let accel = (p_cmd - pgf - p.d1 * dwm - p.d2 * (dwm - x[XD])) / (2.0 * p.h_s);
        dx[DWM] = bounded_rate(dwm, accel, p.dw_min_pu, p.dw_max_pu);
        dx[DELTA] = self.omega0 * dwm;
        let err = self.v_ref - vf - p.mq * qgf;
        dx[XE] = bounded_rate(x[XE], p.kie * err, -p.de_max_pu, p.de_max_pu);
        let de = (p.kpe * err + x[XE]).clamp(-p.de_max_pu, p.de_max_pu);
        let e_cmd = self.v_ref + de;
        dx[EF] = lag_rate(x[EF], e_cmd, p.tvsm_s);
        let e_mag = lag_out(x[EF], e_cmd, p.tvsm_s);
        let e = Dq::new(x[DELTA].cos(), x[DELTA].sin()) * e_mag;
        let out = self.stage.eval(e, &x[IV..], i_gfl, m, &mut dx[IV..]);
        out.drive()
    }

    fn project(&self, x: &mut [f64]) {
        let p = &self.p;
        x[DWM] = x[DWM].clamp(p.dw_min_pu, p.dw_max_pu);
        x[XE] = x[XE].clamp(-p.de_max_pu, p.de_max_pu);
    }
}

#[cfg(test)]
mod tests {
    use super::deadband;

    #[test]
    fn deadband_by_hand() {
        assert_eq!(deadband(0.05, 0.12), 0.0);
        assert!((deadband(0.2, 0.12) - 0.08).abs() < 1e-15);
        assert!((deadband(-0.2, 0.12) + 0.08).abs() < 1e-15);
    }
}
