//! Ideal frozen-voltage response (paper sec. IV): Phase 1 of every causal GFM controller.
//!
//! With the terminal voltage held at `vc(0+) = R(Δθ) vc_ss`, the grid-side current obeys
//! eq. (i2_frozen), `di2/dt = A_g i2 + b_g`, `A_g = [[−σ, ω0], [−ω0, −σ]]`, whose solution is
//!
//! `i2(t) = i2∞ + e^{−σt} R(ω0 t) (i2(0+) − i2∞)`, with `R` the paper's eq. (rot).
//!
//! **Rotation sense.** `e^{A_g t} = e^{−σt} [[cos ω0t, sin ω0t], [−sin ω0t, cos ω0t]] =
//! e^{−σt} R(+ω0 t)`. The paper's eq. (i2_soln) prints `R(−ω0 t)`, which is the transpose and
//! solves `di2/dt` with the opposite cross-coupling; with the paper's own eq. (rot) and eq.
//! (di2) the sign is `+`. `tests/ideal_response.rs` confirms this against an RK4 integration of
//! the ODE (agreement 1e-9 with `+`, errors of order |i2(0+) − i2∞| with `−`).
//!
//! This module also finds the peak current `I_max^ideal` (eq. Imax_ideal) and the limiter
//! engagement time `t_lim` (eq. tlim). It does not model any limiter (see [`crate::bound`]).

use crate::dq::{rot, zmul, Dq};
use crate::plant::Plant;
use serde::Serialize;

/// Closed-form frozen-voltage response of one plant to its declared jump.
#[derive(Debug, Clone)]
pub struct IdealResponse<'a> {
    plant: &'a Plant,
    /// Held terminal voltage vc(0+) (post-jump frame, pu).
    pub vc_0plus_pu: Dq,
    /// Grid current just after the jump, i2(0+) (pu).
    pub i2_0plus_pu: Dq,
    /// Frozen-voltage equilibrium i2∞ = −A_g⁻¹ b_g = (vc(0+) − vg)/Zt (pu).
    pub i2_inf_pu: Dq,
    sigma_per_s: f64,
    omega0_rad_s: f64,
}

/// Powers at the three measurement points at one instant (pu).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Powers {
    /// Inverter terminal, `vc·i2`.
    pub p_c_pu: f64,
    /// POI, eq. (vmeas)·i2.
    pub p_poi_pu: f64,
    /// Infinite bus, `vg·i2`.
    pub p_g_pu: f64,
}

impl<'a> IdealResponse<'a> {
    /// Sets up the response of `plant` to its declared jump.
    pub fn new(plant: &'a Plant) -> Self {
        let r = rot(plant.conditions.dtheta_rad);
        let vc0p = r * plant.steady.vc_pu;
        let i20p = r * plant.steady.i2_pu;
        // (vc − vg) = Zt i2∞  ⇒  i2∞ = (vc − vg)/Zt, Zt = Rt + j Lt
        let (rt, lt) = (plant.rt_pu(), plant.lt_pu());
        let dv = vc0p - plant.steady.vg_pu;
        let i_inf = zmul(rt, -lt, dv) / (rt * rt + lt * lt);
        Self {
            plant,
            vc_0plus_pu: vc0p,
            i2_0plus_pu: i20p,
            i2_inf_pu: i_inf,
            sigma_per_s: plant.sigma_per_s(),
            omega0_rad_s: plant.omega_b_rad_s,
        }
    }

    /// The plant this response belongs to.
    pub fn plant(&self) -> &'a Plant {
        self.plant
    }

    /// i2(t) from eq. (i2_soln) with the corrected rotation sense `R(+ω0 t)` (pu; t ≥ 0 s).
    pub fn i2_at(&self, t_s: f64) -> Dq {
        let decay = (-self.sigma_per_s * t_s).exp();
        self.i2_inf_pu + rot(self.omega0_rad_s * t_s) * (self.i2_0plus_pu - self.i2_inf_pu) * decay
    }

    /// |i2(t)| (pu).
    pub fn i2_mag_at(&self, t_s: f64) -> f64 {
        self.i2_at(t_s).norm()
    }

    /// Powers at the terminal, the POI and the infinite bus at time `t_s` after the jump.
    pub fn powers_at(&self, t_s: f64) -> Powers {
        let i2 = self.i2_at(t_s);
        let vg = self.plant.steady.vg_pu;
        Powers {
            p_c_pu: self.vc_0plus_pu.dot(&i2),
            p_poi_pu: self.plant.p_poi_pu(self.vc_0plus_pu, i2, vg),
            p_g_pu: vg.dot(&i2),
        }
    }

    /// Upper bound on |i2(t')| for all t' ≥ t: `|i2∞| + e^{−σt}|i2(0+) − i2∞|`.
    fn envelope(&self, t_s: f64) -> f64 {
        self.i2_inf_pu.norm()
            + (-self.sigma_per_s * t_s).exp() * (self.i2_0plus_pu - self.i2_inf_pu).norm()
    }

    /// Scan step: 1/400 of a line cycle, so that no extremum of |i2| is stepped over.
    fn scan_step_s(&self) -> f64 {
        std::f64::consts::TAU / self.omega0_rad_s / 400.0
    }

    /// Peak current over the whole transient, eq. (Imax_ideal): `(I_max^ideal, t_peak)`.
    ///
    /// Scans until the decay envelope can no longer exceed the best value, then refines the
    /// bracket by golden-section search to 1e-12 s.
    pub fn peak(&self) -> (f64, f64) {
        let h = self.scan_step_s();
        let (mut best, mut t_best) = (self.i2_mag_at(0.0), 0.0);
        let mut k = 1usize;
        while self.envelope((k - 1) as f64 * h) > best && k < 4_000_000 {
            let t = k as f64 * h;
            let m = self.i2_mag_at(t);
            if m > best {
                (best, t_best) = (m, t);
            }
            k += 1;
        }
        if t_best == 0.0 {
            return (best, 0.0);
        }
        let (mut a, mut b) = (t_best - h, t_best + h);
        let g = 0.5 * (5f64.sqrt() - 1.0);
        while b - a > 1e-12 {
            let (c, d) = (b - g * (b - a), a + g * (b - a));
            if self.i2_mag_at(c) > self.i2_mag_at(d) {
                b = d;
            } else {
                a = c;
            }
        }
        let t = 0.5 * (a + b);
        (self.i2_mag_at(t), t)
    }

    /// Limiter engagement time, eq. (tlim): the first `t ≥ 0` with `|i2(t)| ≥ I_th`.
    ///
    /// `Some(0.0)` when the pre-jump current already reaches `I_th`; `None` when the frozen
    /// response never reaches it (positive jumps, small jumps): no current-limiting phase.
    pub fn t_lim_s(&self, i_th_pu: f64) -> Option<f64> {
        if self.i2_mag_at(0.0) >= i_th_pu {
            return Some(0.0);
        }
        let h = self.scan_step_s();
        let mut k = 1usize;
        while self.envelope((k - 1) as f64 * h) >= i_th_pu && k < 4_000_000 {
            let t = k as f64 * h;
            if self.i2_mag_at(t) >= i_th_pu {
                let (mut a, mut b) = (t - h, t);
                while b - a > 1e-13 {
                    let m = 0.5 * (a + b);
                    if self.i2_mag_at(m) >= i_th_pu {
                        b = m;
                    } else {
                        a = m;
                    }
                }
                return Some(b);
            }
            k += 1;
        }
        None
    }
}
