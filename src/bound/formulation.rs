//! Transcription of the Phase-2 OCP, eq. (ocp), into a second-order-cone program.
//!
//! Decision vector, interleaved per interval for a banded KKT system:
//! `x = [vc_0, i2_1, vc_1, i2_2, …, vc_{N−1}, i2_N]`, each a dq pair (pu). `vc_k` is held on
//! interval `k` (length `h_k`); `i2_0 = i2(t_lim)` is data. The program is
//! `min ½xᵀPx + qᵀx  s.t.  A x + s = b,  s ∈ K` (Clarabel's form), with:
//!
//! * dynamics (zero cone): `i2_{k+1} − Φ_k i2_k − Γ_k vc_k = −Γ_k vg` (exact ZOH, [`super::zoh`]);
//! * `|i2_k| ≤ I_max`, `k = 1…N` (second-order cones, omitted for the unconstrained problem);
//! * `|vc_k| ≤ V_max`, `k = 0…N−1` (second-order cones);
//! * tracking `∫|vc − vc_ref|² dt`, integrated exactly per interval against eq. (vc_ref);
//! * rate `w_r ∫|dvc/dt|² dt ≈ w_r Σ |vc_k − vc_{k−1}|² / ((h_{k−1}+h_k)/2)`, plus, with the
//!   rate anchor, `w_r |vc_0 − vc(0+)|² / (h_0/2)`;
//! * terminal `w_T (i2_N − i2_ss)ᵀ Q_T (i2_N − i2_ss)`.
//!
//! Constants of the objective are dropped. This module only builds data; it never calls the
//! solver (see [`super::solve`]).

use super::zoh::GridSide;
use crate::dq::Dq;
use nalgebra::Matrix2;

/// Everything that defines one Phase-2 problem, in OCP time (τ = 0 at t_lim).
#[derive(Debug, Clone)]
pub struct Phase2Problem {
    /// Reduced grid-side model.
    pub grid: GridSide,
    /// Interval lengths h_k (s).
    pub hs: Vec<f64>,
    /// Initial current i2(t_lim) (pu).
    pub i2_0_pu: Dq,
    /// Voltage held during Phase 1, vc(0+) (pu).
    pub vc_0plus_pu: Dq,
    /// Post-disturbance steady state vc_ss (pu).
    pub vc_ss_pu: Dq,
    /// Post-disturbance steady current i2_ss (pu).
    pub i2_ss_pu: Dq,
    /// Reference relaxation time constant (s).
    pub tau_sync_s: f64,
    /// Age of the reference at τ = 0 (s): 0 with origin `tlim`, `t_lim` with origin `jump`.
    pub ref_age_s: f64,
    /// Current limit (pu); `None` drops the current cones (the unconstrained LQ problem).
    pub i_max_pu: Option<f64>,
    /// Voltage limit (pu); `None` drops the voltage cones.
    pub v_max_pu: Option<f64>,
    /// Terminal weight w_T.
    pub w_t: f64,
    /// Rate weight w_r.
    pub w_r: f64,
    /// Terminal matrix Q_T (Cartesian).
    pub q_t: Matrix2<f64>,
    /// Whether vc_0 is tied to vc(0+) by the rate term.
    pub rate_anchor: bool,
}

/// A cone block of consecutive constraint rows.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Cone {
    /// `s = 0` on this many rows.
    Zero(usize),
    /// `s = (t, x)`, `‖x‖ ≤ t`, on this many rows.
    Soc(usize),
}

/// A conic QP in Clarabel's form, as triplets (P upper triangle only).
#[derive(Debug, Clone, Default)]
pub struct Qp {
    /// Number of variables.
    pub n: usize,
    /// Upper-triangular entries of P as (row, col, value); repeats add.
    pub p: Vec<(usize, usize, f64)>,
    /// Linear cost.
    pub q: Vec<f64>,
    /// Entries of A as (row, col, value); repeats add.
    pub a: Vec<(usize, usize, f64)>,
    /// Right-hand side b.
    pub b: Vec<f64>,
    /// Cone blocks, in row order.
    pub cones: Vec<Cone>,
}

/// Index of `vc_k`'s d component.
pub fn vc_index(k: usize) -> usize {
    4 * k
}

/// Index of `i2_k`'s d component, `k ≥ 1`.
pub fn i2_index(k: usize) -> usize {
    4 * (k - 1) + 2
}

impl Phase2Problem {
    /// Number of intervals N.
    pub fn intervals(&self) -> usize {
        self.hs.len()
    }

    /// vc_ref at OCP time τ, eq. (vc_ref) (pu).
    pub fn vc_ref(&self, tau_s: f64) -> Dq {
        let e = (-(tau_s + self.ref_age_s) / self.tau_sync_s).exp();
        self.vc_ss_pu + (self.vc_0plus_pu - self.vc_ss_pu) * e
    }

    /// ∫ vc_ref dτ over [a, b], exact.
    fn vc_ref_integral(&self, a: f64, b: f64) -> Dq {
        let ts = self.tau_sync_s;
        let ea = (-(a + self.ref_age_s) / ts).exp();
        let eb = (-(b + self.ref_age_s) / ts).exp();
        self.vc_ss_pu * (b - a) + (self.vc_0plus_pu - self.vc_ss_pu) * (ts * (ea - eb))
    }

    /// Builds the conic QP.
    pub fn formulate(&self) -> Qp {
        let n_int = self.intervals();
        let mut qp = Qp {
            n: 4 * n_int,
            q: vec![0.0; 4 * n_int],
            ..Qp::default()
        };
        self.add_tracking(&mut qp);
        self.add_rate(&mut qp);
        self.add_terminal(&mut qp);
        self.add_dynamics(&mut qp);
        if let Some(i_max) = self.i_max_pu {
            add_ball(&mut qp, (1..=n_int).map(i2_index), i_max);
        }
        if let Some(v_max) = self.v_max_pu {
            add_ball(&mut qp, (0..n_int).map(vc_index), v_max);
        }
        qp
    }

    fn add_tracking(&self, qp: &mut Qp) {
        let mut tau = 0.0;
        for (k, &h) in self.hs.iter().enumerate() {
            let r = self.vc_ref_integral(tau, tau + h);
            for c in 0..2 {
                let j = vc_index(k) + c;
                qp.p.push((j, j, 2.0 * h));
                qp.q[j] -= 2.0 * r[c];
            }
            tau += h;
        }
    }

    fn add_rate(&self, qp: &mut Qp) {
        if self.w_r == 0.0 {
            return;
        }
        for k in 1..self.intervals() {
            let w = 2.0 * self.w_r / (0.5 * (self.hs[k - 1] + self.hs[k]));
            for c in 0..2 {
                let (a, b) = (vc_index(k - 1) + c, vc_index(k) + c);
                qp.p.push((a, a, w));
                qp.p.push((b, b, w));
                qp.p.push((a, b, -w));
            }
        }
        if self.rate_anchor {
            let w = 2.0 * self.w_r / (0.5 * self.hs[0]);
            for c in 0..2 {
                let j = vc_index(0) + c;
                qp.p.push((j, j, w));
                qp.q[j] -= w * self.vc_0plus_pu[c];
            }
        }
    }

    fn add_terminal(&self, qp: &mut Qp) {
        let j = i2_index(self.intervals());
        let g = self.q_t * (2.0 * self.w_t);
        for r in 0..2 {
            for c in r..2 {
                qp.p.push((j + r, j + c, g[(r, c)]));
            }
        }
        let lin = g * self.i2_ss_pu;
        qp.q[j] -= lin[0];
        qp.q[j + 1] -= lin[1];
    }

    fn add_dynamics(&self, qp: &mut Qp) {
        let row0 = qp.b.len();
        let vg = self.grid.vg_pu;
        for (k, &h) in self.hs.iter().enumerate() {
            let s = self.grid.step(h);
            let row = row0 + 2 * k;
            // i_{k+1} − Φ i_k − Γ vc_k = −Γ vg   (i_0 known: moved to the right-hand side)
            let mut rhs = -(s.gam * vg);
            if k == 0 {
                rhs += s.phi * self.i2_0_pu;
            }
            for r in 0..2 {
                qp.a.push((row + r, i2_index(k + 1) + r, 1.0));
                for c in 0..2 {
                    qp.a.push((row + r, vc_index(k) + c, -s.gam[(r, c)]));
                    if k > 0 {
                        qp.a.push((row + r, i2_index(k) + c, -s.phi[(r, c)]));
                    }
                }
                qp.b.push(rhs[r]);
            }
        }
        qp.cones.push(Cone::Zero(2 * self.intervals()));
    }
}

/// `‖(x_j, x_{j+1})‖ ≤ radius` for each start index j: rows `(radius, x_j, x_{j+1})`.
fn add_ball(qp: &mut Qp, starts: impl Iterator<Item = usize>, radius: f64) {
    for j in starts {
        let row = qp.b.len();
        qp.b.extend_from_slice(&[radius, 0.0, 0.0]);
        qp.a.push((row + 1, j, -1.0));
        qp.a.push((row + 2, j + 1, -1.0));
        qp.cones.push(Cone::Soc(3));
    }
}
