//! Two-dimensional dq vectors and the paper's rotation matrix.
//!
//! A dq vector `[d, q]` stands for the space phasor `d + j q`. The frame rotates at the
//! nominal angular frequency with `d` on the infinite-bus voltage. This module only holds the
//! small linear-algebra helpers shared by the physics modules; it knows no circuit.

use nalgebra::{Matrix2, Vector2};

/// A dq vector (pu).
pub type Dq = Vector2<f64>;

/// The paper's passive rotation, eq. (rot): `R(θ) = [[cos θ, sin θ], [−sin θ, cos θ]]`.
///
/// Applied to a dq vector it multiplies the phasor by `e^{−jθ}`: it gives the coordinates of a
/// fixed physical vector in a frame advanced by `θ`. The phase jump of eq. (x0) is `R(Δθ)`.
pub fn rot(theta_rad: f64) -> Matrix2<f64> {
    let (s, c) = theta_rad.sin_cos();
    Matrix2::new(c, s, -s, c)
}

/// Impedance times current, `(r + j x)·i`, as a dq vector.
pub fn zmul(r_pu: f64, x_pu: f64, i: Dq) -> Dq {
    Dq::new(r_pu * i.x - x_pu * i.y, r_pu * i.y + x_pu * i.x)
}

/// Angle of a dq vector (rad), `atan2(q, d)`.
pub fn angle(v: Dq) -> f64 {
    v.y.atan2(v.x)
}
