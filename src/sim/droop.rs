//! Droop-controlled GFM, REGFM_A1-like (CERTS droop; the reference note's sec. 1), in its
//! specification's block order: measurement lags of P, Q, |v| → P-overload PI limiters →
//! P–f droop → angle integrator; Q–V droop (with the Q-overload PIs) → voltage PI → E
//! limits → EMF `E∠δ` behind the virtual impedance `Rv + jXv` → the shared output stage of
//! [`super::stage`](mod@super::stage) (circular current clamp = switched virtual impedance, inner current
//! loop). P, Q and |v| are measured at the inverter terminal (the filter capacitor node).
//!
//! States (after the network's): `Pf, Qf, Vf, xPmax, xPmin, xQmax, xQmin, δ, xv, iv_d, iv_q`.
//! Conventions: generator sign, δ in the plant frame (rad), frequency deviations in pu of ω0.

use super::blocks::{bounded_rate, lag_out, lag_rate};
use super::circuit::{powers, Meas};
use super::stage::{self, Stage, StageOut};
use super::{Drive, Source};
use crate::dq::{angle, Dq};
use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// REGFM_A1-like parameters (model TOML `[droop]`; defaults in `models/droop.toml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DroopParams {
    /// Virtual resistance Rv (pu).
    pub rv_pu: f64,
    /// Virtual reactance Xv (pu).
    pub xv_pu: f64,
    /// P measurement lag TPf (s, 0 = none).
    pub tpf_s: f64,
    /// Q measurement lag TQf (s).
    pub tqf_s: f64,
    /// |v| measurement lag TVf (s).
    pub tvf_s: f64,
    /// P–f droop mp (pu/pu).
    pub mp: f64,
    /// Q–V droop mq (pu/pu).
    pub mq: f64,
    /// P limits of the overload PIs (pu).
    pub pmax_pu: f64,
    /// Lower P limit (pu).
    pub pmin_pu: f64,
    /// P-limit PI gains.
    pub kppmax: f64,
    /// P-limit PI integral gain (1/s).
    pub kipmax: f64,
    /// Q limits (pu).
    pub qmax_pu: f64,
    /// Lower Q limit (pu).
    pub qmin_pu: f64,
    /// Q-limit PI gains.
    pub kpqmax: f64,
    /// Q-limit PI integral gain (1/s).
    pub kiqmax: f64,
    /// Voltage PI proportional gain.
    pub kpv: f64,
    /// Voltage PI integral gain (1/s).
    pub kiv: f64,
    /// `true`: voltage PI on |v| (VFlag 1); `false`: E = Vcmd directly.
    pub voltage_pi: bool,
    /// EMF limits (pu).
    pub emax_pu: f64,
    /// Lower EMF limit (pu).
    pub emin_pu: f64,
}

const PF: usize = 0;
const QF: usize = 1;
const VF: usize = 2;
const XPMAX: usize = 3;
const XPMIN: usize = 4;
const XQMAX: usize = 5;
const XQMIN: usize = 6;
const DELTA: usize = 7;
const XV: usize = 8;
const IV: usize = 9;
/// Number of droop states.
pub const N: usize = IV + stage::N;

/// The droop controller with its set-points.
#[derive(Debug, Clone)]
pub struct Droop {
    p: DroopParams,
    stage: Stage,
    omega0: f64,
    p_ref: f64,
    q_ref: f64,
    v_ref: f64,
}

impl Droop {
    /// Initialises from the steady state `m` (REGFM_A1 init, reference note sec. 1.4: `Pref
    /// = P0`, `Qref = 0` (QVFlag 1), `Vref = |v0| + mq Q0`, `xv = E0`); returns the controller
    /// and its initial states. Errors when the operating point is outside the limits.
    pub fn new(p: DroopParams, stage: Stage, omega0: f64, m: &Meas) -> Result<(Self, Vec<f64>)> {
        let (p0, q0) = powers(m.vt, m.i2);
        let v0 = m.vt.norm();
        let e0 = stage.emf_for(m.vt, m.i2);
        let within = |name: &'static str, x: f64, lo: f64, hi: f64| {
            if x >= lo && x <= hi {
                Ok(())
            } else {
                Err(Error::Settings {
                    field: name,
                    value: x,
                    reason: format!(
                        "the pre-jump operating point needs {x:.4} pu, outside the droop \
                         model's limits [{lo}, {hi}]; widen them in the model file"
                    ),
                })
            }
        };
        within("droop.pmax_pu/pmin_pu", p0, p.pmin_pu, p.pmax_pu)?;
        within("droop.qmax_pu/qmin_pu", q0, p.qmin_pu, p.qmax_pu)?;
        within("droop.emax_pu/emin_pu", e0.norm(), p.emin_pu, p.emax_pu)?;
        let mut x = vec![0.0; N];
        x[PF] = p0;
        x[QF] = q0;
        x[VF] = v0;
        x[DELTA] = angle(e0);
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

    /// The stage (for tests and probes).
    pub fn stage(&self) -> &Stage {
        &self.stage
    }

    fn eval_full(&self, x: &[f64], m: &Meas, dx: &mut [f64]) -> StageOut {
        let p = &self.p;
        let (pt, qt) = powers(m.vt, m.i2);
        let vt = m.vt.norm();
        let pf = lag_out(x[PF], pt, p.tpf_s);
        let qf = lag_out(x[QF], qt, p.tqf_s);
        let vf = lag_out(x[VF], vt, p.tvf_s);
        dx[PF] = lag_rate(x[PF], pt, p.tpf_s);
        dx[QF] = lag_rate(x[QF], qt, p.tqf_s);
        dx[VF] = lag_rate(x[VF], vt, p.tvf_s);
        // P overload PIs: one-sided, anti-windup at 0.
        dx[XPMAX] = bounded_rate(
            x[XPMAX],
            p.kipmax * (p.pmax_pu - pf),
            f64::NEG_INFINITY,
            0.0,
        );
        dx[XPMIN] = bounded_rate(x[XPMIN], p.kipmax * (p.pmin_pu - pf), 0.0, f64::INFINITY);
        let dpmax = (p.kppmax * (p.pmax_pu - pf) + x[XPMAX]).min(0.0);
        let dpmin = (p.kppmax * (p.pmin_pu - pf) + x[XPMIN]).max(0.0);
        dx[DELTA] = self.omega0 * (p.mp * (self.p_ref - pf) + dpmax + dpmin);
        // Q overload PIs and Q–V droop.
        dx[XQMAX] = bounded_rate(
            x[XQMAX],
            p.kiqmax * (p.qmax_pu - qf),
            f64::NEG_INFINITY,
            0.0,
        );
        dx[XQMIN] = bounded_rate(x[XQMIN], p.kiqmax * (p.qmin_pu - qf), 0.0, f64::INFINITY);
        let dqmax = (p.kpqmax * (p.qmax_pu - qf) + x[XQMAX]).min(0.0);
        let dqmin = (p.kpqmax * (p.qmin_pu - qf) + x[XQMIN]).max(0.0);
        let v_cmd = self.v_ref + p.mq * (self.q_ref - qf) + dqmax + dqmin;
        let e_mag = if p.voltage_pi {
            let err = v_cmd - vf;
            dx[XV] = bounded_rate(x[XV], p.kiv * err, p.emin_pu, p.emax_pu);
            (p.kpv * err + x[XV]).clamp(p.emin_pu, p.emax_pu)
        } else {
            dx[XV] = 0.0;
            v_cmd.clamp(p.emin_pu, p.emax_pu)
        };
        let e = Dq::new(x[DELTA].cos(), x[DELTA].sin()) * e_mag;
        self.stage.eval(e, &x[IV..], Dq::zeros(), m, &mut dx[IV..])
    }
}

impl Source for Droop {
    fn n_states(&self) -> usize {
        N
    }

    fn eval(&self, x: &[f64], m: &Meas, dx: &mut [f64]) -> Drive {
        let out = self.eval_full(x, m, dx);
        out.drive()
    }

    fn project(&self, x: &mut [f64]) {
        x[XPMAX] = x[XPMAX].min(0.0);
        x[XPMIN] = x[XPMIN].max(0.0);
        x[XQMAX] = x[XQMAX].min(0.0);
        x[XQMIN] = x[XQMIN].max(0.0);
        if self.p.voltage_pi {
            x[XV] = x[XV].clamp(self.p.emin_pu, self.p.emax_pu);
        }
    }
}
