//! Proposition 1: the geometric power step at the instant of the phase jump.
//!
//! The jump rotates every dq state by `R(Δθ)` (eq. x0) while the infinite bus stays at
//! `vg = [1, 0]` in the post-jump frame. This module evaluates the active power at the inverter
//! terminal (`P_c = vc·i2`), at the infinite bus (`P_g = vg·i2`) and at the POI (eq. vmeas,
//! including the resistive term `ε|i2|²`) at `0−` and `0+`, exactly, for any pre-disturbance
//! reactive current. It also gives the paper's simplified statements (ii) and (iii), which are
//! exact only when `i2q(0−) = 0` (Q referenced at the infinite bus, `--pq-ref grid`).
//!
//! Exact forms (with `i2(0−) = [id, iq]`):
//! `P_g(0+) = cos Δθ·id + sin Δθ·iq` and `P_poi(0+) − P_poi(0−) = γ (P_g(0+) − P_g(0−))`,
//! because `vc·i2` and `|i2|²` are rotation invariant. It does not model measurement filters.

use crate::dq::rot;
use crate::plant::Plant;
use serde::Serialize;

/// Powers at `0−`/`0+` and the geometric dip (all pu; fractions are dimensionless).
#[derive(Debug, Clone, Serialize)]
pub struct Dip {
    /// Divider ratio γ = L2/Lt.
    pub gamma: f64,
    /// Phase jump (rad).
    pub dtheta_rad: f64,
    /// Pre-jump reactive-axis grid current i2q(0−) (pu); zero when Q is referenced at the grid.
    pub i2q_0minus_pu: f64,
    /// P_poi(0−) (pu).
    pub p_poi_0minus_pu: f64,
    /// P_poi(0+) (pu), exact.
    pub p_poi_0plus_pu: f64,
    /// P_g(0−) (pu).
    pub p_g_0minus_pu: f64,
    /// P_g(0+) (pu), exact.
    pub p_g_0plus_pu: f64,
    /// P_c(0−) (pu).
    pub p_c_0minus_pu: f64,
    /// P_c(0+) (pu); equals P_c(0−) (statement i).
    pub p_c_0plus_pu: f64,
    /// Statement (ii) as printed: `cos Δθ·P_g(0−)` (pu).
    pub p_g_0plus_simplified_pu: f64,
    /// Statement (iii) as printed: `P_poi(0−) − γ(1 − cos Δθ) P_g(0−)` (pu).
    pub p_poi_0plus_simplified_pu: f64,
    /// Exact POI step `P_poi(0+) − P_poi(0−)` (pu); negative is a dip.
    pub dp_poi_pu: f64,
    /// Infinite-bus drop as a fraction of P_g(0−): `(P_g(0−) − P_g(0+))/P_g(0−)`;
    /// `None` when P_g(0−) = 0.
    pub drop_grid_frac: Option<f64>,
    /// POI drop as a fraction of P_g(0−) (the paper's "2.9%" normalisation).
    pub drop_poi_frac_of_p_g: Option<f64>,
    /// POI drop as a fraction of P_poi(0−).
    pub drop_poi_frac_of_p_poi: Option<f64>,
}

/// Evaluates Proposition 1 for the plant's declared jump.
pub fn proposition1(plant: &Plant) -> Dip {
    let ss = &plant.steady;
    let dtheta = plant.conditions.dtheta_rad;
    let r = rot(dtheta);
    let (vc0p, i20p) = (r * ss.vc_pu, r * ss.i2_pu);
    let vg = ss.vg_pu;
    let p_g_0m = vg.dot(&ss.i2_pu);
    let p_g_0p = vg.dot(&i20p);
    let p_poi_0m = plant.p_poi_pu(ss.vc_pu, ss.i2_pu, vg);
    let p_poi_0p = plant.p_poi_pu(vc0p, i20p, vg);
    let gamma = plant.gamma();
    let frac = |num: f64, den: f64| (den != 0.0).then(|| num / den);
    Dip {
        gamma,
        dtheta_rad: dtheta,
        i2q_0minus_pu: ss.i2_pu.y,
        p_poi_0minus_pu: p_poi_0m,
        p_poi_0plus_pu: p_poi_0p,
        p_g_0minus_pu: p_g_0m,
        p_g_0plus_pu: p_g_0p,
        p_c_0minus_pu: ss.vc_pu.dot(&ss.i2_pu),
        p_c_0plus_pu: vc0p.dot(&i20p),
        p_g_0plus_simplified_pu: dtheta.cos() * p_g_0m,
        p_poi_0plus_simplified_pu: p_poi_0m - gamma * (1.0 - dtheta.cos()) * p_g_0m,
        dp_poi_pu: p_poi_0p - p_poi_0m,
        drop_grid_frac: frac(p_g_0m - p_g_0p, p_g_0m),
        drop_poi_frac_of_p_g: frac(p_poi_0m - p_poi_0p, p_g_0m),
        drop_poi_frac_of_p_poi: frac(p_poi_0m - p_poi_0p, p_poi_0m),
    }
}
