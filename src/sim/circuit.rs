//! The test circuit as the simulator integrates it: the crate's [`Plant`] state space
//! (paper eqs. di1, dvc, di2 and ss, with the Rf correction of [`crate::plant`]) copied into
//! fixed-size arrays, the infinite bus with its phase jump, and the terminal and POI
//! quantities a controller measures or a trace records. No second copy of the circuit: the
//! matrices are the plant's own.
//!
//! Frame: the plant's dq frame, rotating at ω0 with `d` on the pre-jump infinite-bus voltage.
//! The jump does not move the frame: from `t0` on the infinite bus is `vg = 1∠Δθ` (the
//! ideal response of [`crate::ideal`] is the same event seen from the post-jump frame).

use crate::dq::Dq;
use crate::plant::{Plant, StateSpace};

/// Most network states (with an LC filter).
pub const MAX_NET: usize = 6;

/// The network's linear dynamics `dx/dt = A x + B u + Bg vg` in flat arrays.
#[derive(Debug, Clone)]
pub struct Network {
    /// Number of network states: 6 with an LC filter, 2 without.
    pub n: usize,
    a: [[f64; MAX_NET]; MAX_NET],
    b: [[f64; 2]; MAX_NET],
    bg: [[f64; 2]; MAX_NET],
    /// Capacitor series resistance Rf (pu), 0 without a filter.
    rf_pu: f64,
}

/// What a controller can measure at one instant (pu, plant frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Meas {
    /// Terminal voltage vt (the capacitor node, behind Rf) = the paper's v_c.
    pub vt: Dq,
    /// Capacitor voltage behind its ESR (equals `vt` when Rf = 0 or without a filter).
    pub vcap: Dq,
    /// Inverter-side current i1 (equals `i2` without a filter).
    pub i1: Dq,
    /// Grid-side current i2, terminal towards the grid.
    pub i2: Dq,
}

impl Network {
    /// The plant's matrices.
    pub fn new(plant: &Plant) -> Self {
        let StateSpace { a, b, bg, .. } = plant.state_space();
        let n = a.nrows();
        let mut net = Self {
            n,
            a: [[0.0; MAX_NET]; MAX_NET],
            b: [[0.0; 2]; MAX_NET],
            bg: [[0.0; 2]; MAX_NET],
            rf_pu: plant.conditions.filter.map_or(0.0, |f| f.rf_pu),
        };
        for r in 0..n {
            for c in 0..n {
                net.a[r][c] = a[(r, c)];
            }
            for c in 0..2 {
                net.b[r][c] = b[(r, c)];
                net.bg[r][c] = bg[(r, c)];
            }
        }
        net
    }

    /// Whether the network has an LC filter (the input is then the bridge voltage).
    pub fn has_filter(&self) -> bool {
        self.n == MAX_NET
    }

    /// `dx/dt` for network state `x`, input `u` (bridge voltage, or the terminal voltage
    /// without a filter) and infinite-bus voltage `vg` (1/s).
    pub fn derivative(&self, x: &[f64], u: Dq, vg: Dq, dx: &mut [f64]) {
        let n = self.n;
        for (r, out) in dx[..n].iter_mut().enumerate() {
            let mut s = self.b[r][0] * u.x + self.b[r][1] * u.y;
            s += self.bg[r][0] * vg.x + self.bg[r][1] * vg.y;
            s += self.a[r][..n]
                .iter()
                .zip(&x[..n])
                .map(|(a, v)| a * v)
                .sum::<f64>();
            *out = s;
        }
    }

    /// The measurable quantities of state `x`; without a filter the terminal voltage is the
    /// input `u` itself.
    pub fn meas(&self, x: &[f64], u_no_filter: Dq) -> Meas {
        let at = |k: usize| Dq::new(x[k], x[k + 1]);
        if self.has_filter() {
            let (i1, vcap, i2) = (at(0), at(2), at(4));
            Meas {
                vt: vcap + (i1 - i2) * self.rf_pu,
                vcap,
                i1,
                i2,
            }
        } else {
            let i2 = at(0);
            Meas {
                vt: u_no_filter,
                vcap: u_no_filter,
                i1: i2,
                i2,
            }
        }
    }
}

/// The infinite-bus voltage at time `t_s`: `1∠0` before the jump at `t0_s`, `1∠Δθ` from it.
pub fn grid_voltage(t_s: f64, t0_s: f64, dtheta_rad: f64) -> Dq {
    if t_s < t0_s {
        Dq::new(1.0, 0.0)
    } else {
        Dq::new(dtheta_rad.cos(), dtheta_rad.sin())
    }
}

/// Generator-convention powers `S = v·conj(i)`: `(P, Q) = (v·i, vq id − vd iq)` (pu).
pub fn powers(v: Dq, i: Dq) -> (f64, f64) {
    (v.dot(&i), v.y * i.x - v.x * i.y)
}

/// The initial network state of the plant's exact steady state (pre-jump frame).
pub fn steady_state(plant: &Plant) -> Vec<f64> {
    let s = &plant.steady;
    match &s.filter {
        Some(f) => vec![
            f.i1_pu.x,
            f.i1_pu.y,
            f.vcap_pu.x,
            f.vcap_pu.y,
            s.i2_pu.x,
            s.i2_pu.y,
        ],
        None => vec![s.i2_pu.x, s.i2_pu.y],
    }
}
