//! The output stage every reference model shares: an internal EMF `e` behind a virtual
//! impedance, the current limiter, and the inner current loop that drives the LC filter.
//!
//! - **Virtual impedance** `Zv = Rv + jXv` as a dynamic virtual inductor, state `iv`:
//!   `(Xv/ωb) div/dt = e − vt − Zv·iv` (the `jXv` term is the rotating-frame one), so `e`
//!   behind `Zv` behaves like a voltage source behind a real reactance, DC offset included.
//! - **Current limiter**: the slow reference `iv + i_extra` (`i_extra`: a parallel
//!   grid-following branch, the hybrid's) is clamped to `|·| ≤ I_max` with its angle kept, the
//!   circular clamp of all three WECC specifications. `iv` itself is not clamped: as in
//!   REGFM_A1 the states keep following the unlimited EMF, so the clamp acts as a switched
//!   virtual impedance `Zv·|i_raw|/I_max`.
//! - **Active damping**: a high-passed virtual conductance on the filter capacitor,
//!   `i_ad = −Gad·(vcap − vcap_lp)` (`vcap_lp` a first-order low-pass at `damping_corner_hz`),
//!   zero in steady state, added after the clamp and clamped once more with it:
//!   `i_ref = clamp(clamp(iv + i_extra) + i_ad)`. It damps the capacitor's resonance with the
//!   grid-side inductance (≈ 1.6 kHz on the paper's circuit) while the limiter holds the
//!   current; inside a single clamp only its component across the reference survived and the
//!   resonance rang through the limiting phase. The second clamp keeps `|i_ref| ≤ I_max`.
//! - **Inner current loop** (P type, as the PNNL EMT forms): `i1_ref = i_ref + jB·vcap`
//!   (capacitor-current feed-forward, so the *grid-side* current i2, which the bound limits,
//!   follows `i_ref`), `vi = vt + Z1·i1 + Kc (i1_ref − i1)` with `Kc = X1/(ωb τc)`, which
//!   makes `i1` a first-order lag of `i1_ref` with time constant τc.
//!
//! What it does not do: switching, dead time, PWM delay or DC-link dynamics (an averaged
//! model), and it needs an LC filter (the bridge voltage is its output).

use super::blocks::{clamp_magnitude, j};
use super::circuit::Meas;
use crate::conditions::LcFilter;
use crate::dq::{zmul, Dq};
use serde::{Deserialize, Serialize};

/// Settings of the inner loops (model TOML `[inner]`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Inner {
    /// Closed-loop time constant τc of the current loop (s). Default 0.1 ms.
    pub current_tau_s: f64,
    /// Active-damping conductance Gad (pu): `i_ad = −Gad·(vcap − vcap_lp)`; 0 turns the
    /// damping off. Default 0.5 pu (ζ ≈ 0.7 for the paper's base case).
    pub damping_g_pu: f64,
    /// Corner of the low-pass `vcap_lp` that makes the damping a high-pass (Hz). Default 50.
    pub damping_corner_hz: f64,
}

impl Default for Inner {
    fn default() -> Self {
        Self {
            current_tau_s: 1e-4,
            damping_g_pu: 0.5,
            damping_corner_hz: 50.0,
        }
    }
}

/// The stage with everything it needs at run time.
#[derive(Debug, Clone, Copy)]
pub struct Stage {
    /// Virtual resistance Rv (pu).
    pub rv_pu: f64,
    /// Virtual reactance Xv (pu, > 0).
    pub xv_pu: f64,
    /// Current limit I_max (pu).
    pub i_max_pu: f64,
    /// Inner-loop settings.
    pub inner: Inner,
    /// The LC filter the bridge drives.
    pub filter: LcFilter,
    /// ωb (rad/s).
    pub omega_b_rad_s: f64,
}

/// Number of stage states, kept at the end of each model's vector: `iv_d, iv_q` (virtual
/// inductor), `vlp_d, vlp_q` (the damping's low-passed capacitor voltage).
pub const N: usize = 4;

/// The stage's output at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StageOut {
    /// Bridge voltage vi (pu).
    pub vi: Dq,
    /// Grid-side current reference after the clamp (pu).
    pub i_ref: Dq,
    /// Whether the clamp is active.
    pub limited: bool,
}

impl StageOut {
    /// What the simulator needs of it.
    pub fn drive(&self) -> super::Drive {
        super::Drive {
            u: self.vi,
            limited: self.limited,
            i_ref_pu: self.i_ref.norm(),
        }
    }
}

impl Stage {
    /// Evaluates the stage for EMF `e`, its states `xs` (rates into `dxs`), a parallel
    /// current `i_extra`, and the measurements.
    pub fn eval(&self, e: Dq, xs: &[f64], i_extra: Dq, m: &Meas, dxs: &mut [f64]) -> StageOut {
        let iv = Dq::new(xs[0], xs[1]);
        let vlp = Dq::new(xs[2], xs[3]);
        let div = (e - m.vt - zmul(self.rv_pu, self.xv_pu, iv)) * (self.omega_b_rad_s / self.xv_pu);
        let w_lp = std::f64::consts::TAU * self.inner.damping_corner_hz;
        let dvlp = (m.vcap - vlp) * w_lp;
        dxs[..4].copy_from_slice(&[div.x, div.y, dvlp.x, dvlp.y]);
        let i_ad = (vlp - m.vcap) * self.inner.damping_g_pu;
        let (i_slow, slow_limited) = clamp_magnitude(iv + i_extra, self.i_max_pu);
        let (i_ref, damp_limited) = clamp_magnitude(i_slow + i_ad, self.i_max_pu);
        let limited = slow_limited || damp_limited;
        let f = &self.filter;
        let i_cap = j(m.vcap) * f.cf_pu;
        let kc = f.l1_pu / (self.omega_b_rad_s * self.inner.current_tau_s);
        let vi = m.vt + zmul(f.r1_pu, f.l1_pu, m.i1) + (i_ref + i_cap - m.i1) * kc;
        StageOut { vi, i_ref, limited }
    }

    /// The EMF that carries grid-side current `i2` from terminal voltage `vt` in steady
    /// state: `e = vt + Zv·i2`.
    pub fn emf_for(&self, vt: Dq, i2: Dq) -> Dq {
        vt + zmul(self.rv_pu, self.xv_pu, i2)
    }

    /// The stage states of a steady state carrying `i2` at capacitor voltage `vcap`.
    pub fn init(i2: Dq, vcap: Dq) -> [f64; N] {
        [i2.x, i2.y, vcap.x, vcap.y]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn stage(i_max: f64) -> Stage {
        Stage {
            rv_pu: 0.03,
            xv_pu: 0.15,
            i_max_pu: i_max,
            inner: Inner::default(),
            filter: LcFilter {
                l1_pu: 0.15,
                r1_pu: 0.005,
                cf_pu: 0.003,
                rf_pu: 0.0,
            },
            omega_b_rad_s: 377.0,
        }
    }

    fn meas(vt: Dq, i1: Dq, i2: Dq) -> Meas {
        Meas {
            vt,
            vcap: vt,
            i1,
            i2,
        }
    }

    #[test]
    fn steady_state_is_an_equilibrium() {
        // e = vt + Zv i2, i1 = i2 + jB vt, vlp = vcap: every rate 0 and vi = vt + Z1 i1.
        let s = stage(2.0);
        let (vt, i2) = (Dq::new(1.0, 0.1), Dq::new(0.9, -0.2));
        let i1 = i2 + j(vt) * 0.003;
        let mut d = [1.0; N];
        let out = s.eval(
            s.emf_for(vt, i2),
            &Stage::init(i2, vt),
            Dq::zeros(),
            &meas(vt, i1, i2),
            &mut d,
        );
        assert!(d.iter().all(|r| r.abs() < 1e-12) && !out.limited);
        assert!((out.vi - (vt + zmul(0.005, 0.15, i1))).norm() < 1e-12);
    }

    #[test]
    fn clamp_scales_to_i_max() {
        // iv = 3 + 4j with no drop and no damping current: i_ref = 1.2 + 1.6j at I_max = 2.
        let s = stage(2.0);
        let (vt, iv) = (Dq::new(1.0, 0.0), Dq::new(3.0, 4.0));
        let mut d = [0.0; N];
        let out = s.eval(
            s.emf_for(vt, iv),
            &Stage::init(iv, vt),
            Dq::zeros(),
            &meas(vt, iv, iv),
            &mut d,
        );
        assert!(out.limited && (out.i_ref - Dq::new(1.2, 1.6)).norm() < 1e-12);
    }

    #[test]
    fn damping_acts_while_the_clamp_holds() {
        // iv = 3 + 4j clamps to 1.2 + 1.6j at I_max = 2; a damping current of 0.1 pu pointing
        // inwards along it (vlp − vcap = −0.2·(0.6, 0.8), Gad 0.5) leaves 1.9 pu on the same
        // angle, 1.14 + 1.52j (inside one clamp of iv + i_ad it was lost: 2.94 + 3.92j clamps
        // back to 1.2 + 1.6j). Pointing outwards it is clipped at I_max.
        let s = stage(2.0);
        let (vt, iv) = (Dq::new(1.0, 0.0), Dq::new(3.0, 4.0));
        let mut d = [0.0; N];
        for (sign, want) in [(-1.0, Dq::new(1.14, 1.52)), (1.0, Dq::new(1.2, 1.6))] {
            let vlp = vt + Dq::new(0.6, 0.8) * (0.2 * sign);
            let xs = [iv.x, iv.y, vlp.x, vlp.y];
            let out = s.eval(
                s.emf_for(vt, iv),
                &xs,
                Dq::zeros(),
                &meas(vt, iv, iv),
                &mut d,
            );
            assert!(
                out.limited && (out.i_ref - want).norm() < 1e-12,
                "{:?}",
                out.i_ref
            );
        }
    }

    #[test]
    fn rates_and_gains_by_hand() {
        // A 0.01 pu d-axis drop across the virtual inductor: iv' = 377/0.15·0.01 = 25.1333 pu/s.
        // vlp 0.02 pu below vcap (d): vlp' = 2π·50·0.02 = 6.28319 pu/s and the damping draws
        // −0.5·0.02 = −0.01 pu. An i1 error: vi − (vt + Z1 i1) = Kc (i1_ref − i1) with
        // Kc = 0.15/(377·1e-4).
        let s = stage(2.0);
        let vt = Dq::new(1.0, 0.0);
        let iv = Dq::new(0.5, 0.0);
        let e = s.emf_for(vt, iv) + Dq::new(0.01, 0.0);
        let i1 = iv + j(vt) * 0.003 - Dq::new(0.1, 0.0);
        let xs = [iv.x, iv.y, 0.98, 0.0];
        let mut d = [0.0; N];
        let out = s.eval(e, &xs, Dq::zeros(), &meas(vt, i1, iv), &mut d);
        assert!((d[0] - 377.0 / 0.15 * 0.01).abs() < 1e-9 && d[1].abs() < 1e-12);
        assert!((d[2] - std::f64::consts::TAU * 50.0 * 0.02).abs() < 1e-9);
        let i1_ref = iv - Dq::new(0.01, 0.0) + j(vt) * 0.003;
        let want = vt + zmul(0.005, 0.15, i1) + (i1_ref - i1) * (0.15 / (377.0 * 1e-4));
        assert!((out.vi - want).norm() < 1e-12);
    }
}
