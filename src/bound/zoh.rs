//! Exact zero-order-hold discretisation of the grid-side model, eq. (i2_frozen).
//!
//! With the terminal voltage `vc` held constant over an interval of length `h`,
//! `di2/dt = A_g i2 + g (vc − vg)` (`g = ωb/Lt`) integrates exactly to
//! `i2(h) = Φ(h) i2(0) + Γ(h) g (vc − vg)` with `Φ = e^{A_g h} = e^{−σh} R(ω0 h)` and
//! `Γ = A_g⁻¹ (Φ − I)`. No approximation is made, so the step length only limits how finely
//! the control may change, not how accurately the state follows it.

use crate::dq::{rot, Dq};
use crate::plant::Plant;
use nalgebra::Matrix2;

/// The grid-side model in the form the transcription needs.
#[derive(Debug, Clone, Copy)]
pub struct GridSide {
    /// Damping rate σ (1/s).
    pub sigma_per_s: f64,
    /// Frame angular frequency ω0 (rad/s).
    pub omega0_rad_s: f64,
    /// Input gain g = ωb/Lt (1/(pu·s)).
    pub gain: f64,
    /// Infinite-bus voltage in the post-jump frame (pu).
    pub vg_pu: Dq,
}

/// One interval's exact transition: `i⁺ = phi·i + gam·(vc − vg)`.
#[derive(Debug, Clone, Copy)]
pub struct Step {
    /// State transition Φ(h).
    pub phi: Matrix2<f64>,
    /// Input map Γ(h)·g.
    pub gam: Matrix2<f64>,
}

impl GridSide {
    /// The reduced model of `plant`.
    pub fn of(plant: &Plant) -> Self {
        Self {
            sigma_per_s: plant.sigma_per_s(),
            omega0_rad_s: plant.omega_b_rad_s,
            gain: plant.grid_side_gain(),
            vg_pu: plant.steady.vg_pu,
        }
    }

    /// A_g of eq. (i2_frozen).
    pub fn a(&self) -> Matrix2<f64> {
        let (s, w) = (self.sigma_per_s, self.omega0_rad_s);
        Matrix2::new(-s, w, -w, -s)
    }

    /// Exact ZOH transition over `h_s` seconds.
    pub fn step(&self, h_s: f64) -> Step {
        let phi = rot(self.omega0_rad_s * h_s) * (-self.sigma_per_s * h_s).exp();
        // A_g is a nonzero multiple of a rotation (σ > 0), hence always invertible.
        let a_inv = self.a().try_inverse().unwrap_or_else(Matrix2::zeros);
        let gam = a_inv * (phi - Matrix2::identity()) * self.gain;
        Step { phi, gam }
    }

    /// i2 after `h_s` seconds from `i0` with `vc` held.
    pub fn advance(&self, i0: Dq, vc: Dq, h_s: f64) -> Dq {
        let s = self.step(h_s);
        s.phi * i0 + s.gam * (vc - self.vg_pu)
    }
}
