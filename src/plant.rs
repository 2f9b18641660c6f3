//! The test network as a linear plant: impedances, state space and the exact steady state.
//!
//! From validated [`TestConditions`] this module derives the grid impedance (`Lg`, `Rg`), the
//! lumped series path `Lt = L2 + Lg`, `Rt = R2 + Rg`, the state-space matrices `A, B, Bg` of
//! paper eqs. (di1), (dvc), (di2) and (ss), the reduced grid-side model of eq. (i2_frozen), the
//! POI voltage divider of eq. (vmeas), and the pre-disturbance steady state. It does not apply
//! the jump (see [`crate::dip`]) or solve any optimisation.
//!
//! Conventions: per unit, time in seconds, dq frame rotating at `ω0 = ωb = 2π f_nom` with `d`
//! on `vg = [1, 0]`, generator sign convention (`P = v·i` flows towards the grid).
//!
//! **Correction to the paper.** With a filter capacitor ESR `Rf` in series with `Cf`, the
//! terminal node voltage is `vt = vcap + Rf (i1 − i2)`, so Kirchhoff gives
//! `L1/ωb (di1/dt) = vi − (R1+Rf) i1 − vcap + Rf i2` and
//! `Lt/ωb (di2/dt) = vcap + Rf i1 − (Rt+Rf) i2 − vg` (plus the `Ω` terms). The paper's eq. (di2)
//! prints `(Rt − Rf)` and drops both `Rf` cross terms; this module implements the circuit. With
//! `Rf = 0` the two agree.

use crate::conditions::{GridImpedance, PqReference, TestConditions};
use crate::dq::{zmul, Dq};
use crate::error::{Error, Result};
use nalgebra::{DMatrix, DVector};
use serde::Serialize;

/// The derived plant. All fields are per unit unless named otherwise.
#[derive(Debug, Clone, Serialize)]
pub struct Plant {
    /// The conditions this plant was built from.
    pub conditions: TestConditions,
    /// Base (= frame) angular frequency ωb = ω0 (rad/s).
    pub omega_b_rad_s: f64,
    /// Grid reactance Lg (pu), from the SCR by the declared convention.
    pub lg_pu: f64,
    /// Grid resistance Rg = Lg/(X/R) (pu).
    pub rg_pu: f64,
    /// Transformer reactance L2 (pu).
    pub l2_pu: f64,
    /// Transformer resistance R2 (pu).
    pub r2_pu: f64,
    /// Pre-disturbance steady state (pre-jump frame).
    pub steady: SteadyState,
}

/// The exact pre-disturbance steady state, solved from `0 = A x + B u + Bg w`.
#[derive(Debug, Clone, Serialize)]
pub struct SteadyState {
    /// Grid-side current i2 (pu), flowing from the terminal towards the grid.
    pub i2_pu: Dq,
    /// Terminal (capacitor node) voltage, the paper's v_c (pu).
    pub vc_pu: Dq,
    /// POI voltage v2 (pu).
    pub v2_pu: Dq,
    /// Infinite-bus voltage vg = [1, 0] (pu).
    pub vg_pu: Dq,
    /// Inverter-side quantities when an LC filter is declared.
    pub filter: Option<FilterSteadyState>,
}

/// Steady state of the LC-filter states.
#[derive(Debug, Clone, Serialize)]
pub struct FilterSteadyState {
    /// Inverter-side current i1 (pu).
    pub i1_pu: Dq,
    /// Capacitor voltage (behind Rf) (pu).
    pub vcap_pu: Dq,
    /// Inverter bridge voltage vi = u (pu).
    pub vi_pu: Dq,
}

/// State-space matrices of eq. (ss): `dx/dt = A x + B u + Bg w` (1/s).
///
/// State order `[i1d, i1q, vcd, vcq, i2d, i2q]` with a filter, `[i2d, i2q]` without; in the
/// latter case the input `u` is the terminal voltage itself.
#[derive(Debug, Clone)]
pub struct StateSpace {
    /// System matrix A.
    pub a: DMatrix<f64>,
    /// Input matrix B (input u = vi, or vc without filter).
    pub b: DMatrix<f64>,
    /// Grid-voltage input matrix Bg (input w = vg).
    pub bg: DMatrix<f64>,
    /// Index of i2d in the state vector (i2q follows).
    pub i2_index: usize,
}

impl Plant {
    /// Builds the plant and solves its steady state.
    ///
    /// Errors: invalid conditions, or an operating point that this network cannot carry
    /// (e.g. P beyond the static transfer limit).
    pub fn new(conditions: &TestConditions) -> Result<Self> {
        let c = conditions.clone().validate()?;
        let z_pu = 1.0 / c.scr;
        let lg_pu = match c.zg {
            GridImpedance::Reactance => z_pu,
            GridImpedance::Magnitude => z_pu * c.xr / (1.0 + c.xr * c.xr).sqrt(),
        };
        let rg_pu = lg_pu / c.xr;
        let r2_pu = c.r2_pu.unwrap_or(c.l2_pu / c.xr);
        let mut plant = Self {
            omega_b_rad_s: 2.0 * std::f64::consts::PI * c.f_nom_hz,
            lg_pu,
            rg_pu,
            l2_pu: c.l2_pu,
            r2_pu,
            conditions: c,
            steady: SteadyState {
                i2_pu: Dq::zeros(),
                vc_pu: Dq::zeros(),
                v2_pu: Dq::zeros(),
                vg_pu: Dq::new(1.0, 0.0),
                filter: None,
            },
        };
        let i2 = plant.i2_from_operating_point()?;
        plant.steady = plant.solve_steady_state(i2)?;
        Ok(plant)
    }

    /// Lt = L2 + Lg (pu).
    pub fn lt_pu(&self) -> f64 {
        self.l2_pu + self.lg_pu
    }

    /// Rt = R2 + Rg (pu).
    pub fn rt_pu(&self) -> f64 {
        self.r2_pu + self.rg_pu
    }

    /// Divider ratio γ = L2/Lt (paper Remark after eq. vmeas).
    pub fn gamma(&self) -> f64 {
        self.l2_pu / self.lt_pu()
    }

    /// Resistive correction coefficient `(L2 Rg − Lg R2)/Lt` of eq. (vmeas) (pu).
    pub fn eps_coeff_pu(&self) -> f64 {
        (self.l2_pu * self.rg_pu - self.lg_pu * self.r2_pu) / self.lt_pu()
    }

    /// POI voltage from the divider, eq. (vmeas): `v2 = Lg/Lt·vc + L2/Lt·vg + ε i2`.
    /// Exact at every instant for the grid-side dynamics (it eliminates di2/dt).
    pub fn v_poi(&self, vc: Dq, i2: Dq, vg: Dq) -> Dq {
        let lt = self.lt_pu();
        vc * (self.lg_pu / lt) + vg * (self.l2_pu / lt) + i2 * self.eps_coeff_pu()
    }

    /// Active power at the POI, `P_poi = v2·i2` with v2 from eq. (vmeas) (pu).
    pub fn p_poi_pu(&self, vc: Dq, i2: Dq, vg: Dq) -> f64 {
        self.v_poi(vc, i2, vg).dot(&i2)
    }

    /// Grid-side damping rate σ = ωb Rt/Lt of eq. (i2_frozen) (1/s).
    pub fn sigma_per_s(&self) -> f64 {
        self.omega_b_rad_s * self.rt_pu() / self.lt_pu()
    }

    /// Input gain ωb/Lt of the reduced grid-side model, eq. (i2_frozen) (1/(pu·s)).
    pub fn grid_side_gain(&self) -> f64 {
        self.omega_b_rad_s / self.lt_pu()
    }

    /// State-space matrices of eq. (ss), built from the circuit (see the module note on Rf).
    pub fn state_space(&self) -> StateSpace {
        let w = self.omega_b_rad_s;
        let (lt, rt) = (self.lt_pu(), self.rt_pu());
        // Ω x, with Ω = [[0, ω0], [−ω0, 0]] acting on each dq pair.
        let omega = |a: &mut DMatrix<f64>, k: usize| {
            a[(k, k + 1)] += w;
            a[(k + 1, k)] -= w;
        };
        match &self.conditions.filter {
            None => {
                let mut a = DMatrix::zeros(2, 2);
                let mut b = DMatrix::zeros(2, 2);
                let mut bg = DMatrix::zeros(2, 2);
                for k in 0..2 {
                    a[(k, k)] = -w * rt / lt;
                    b[(k, k)] = w / lt;
                    bg[(k, k)] = -w / lt;
                }
                omega(&mut a, 0);
                StateSpace {
                    a,
                    b,
                    bg,
                    i2_index: 0,
                }
            }
            Some(f) => {
                let mut a = DMatrix::zeros(6, 6);
                let mut b = DMatrix::zeros(6, 2);
                let mut bg = DMatrix::zeros(6, 2);
                for k in 0..2 {
                    let (i1, vc, i2) = (k, 2 + k, 4 + k);
                    // eq. (di1), corrected for Rf
                    a[(i1, i1)] = -w * (f.r1_pu + f.rf_pu) / f.l1_pu;
                    a[(i1, vc)] = -w / f.l1_pu;
                    a[(i1, i2)] = w * f.rf_pu / f.l1_pu;
                    b[(i1, k)] = w / f.l1_pu;
                    // eq. (dvc)
                    a[(vc, i1)] = w / f.cf_pu;
                    a[(vc, i2)] = -w / f.cf_pu;
                    // eq. (di2), corrected for Rf
                    a[(i2, vc)] = w / lt;
                    a[(i2, i1)] = w * f.rf_pu / lt;
                    a[(i2, i2)] = -w * (rt + f.rf_pu) / lt;
                    bg[(i2, k)] = -w / lt;
                }
                for k in [0, 2, 4] {
                    omega(&mut a, k);
                }
                StateSpace {
                    a,
                    b,
                    bg,
                    i2_index: 4,
                }
            }
        }
    }

    /// i2 that realises the declared P at its reference point and Q at its own, |vg| = 1.
    ///
    /// At a point behind impedance `Z = zr + j zx` from the infinite bus, `S = (vg + Z i) i*`,
    /// so with `m = |i|²`: `P = Re(i*) + zr m` and `Q = Im(i*) + zx m`. P referenced behind
    /// `Zp` and Q behind `Zq` give `i* = (P − zr_p m) + j(Q − zx_q m)` and, from `|i*|² = m`,
    /// `(zr_p² + zx_q²) m² − (1 + 2(P zr_p + Q zx_q)) m + P² + Q² = 0`, whose smaller root is
    /// the normal (high-voltage) operating point. With one reference point this is the usual
    /// `|S − Z m|² = m`.
    fn i2_from_operating_point(&self) -> Result<Dq> {
        let c = &self.conditions;
        let z = |r: PqReference| match r {
            PqReference::Grid => (0.0, 0.0),
            PqReference::Poi => (self.rg_pu, self.lg_pu),
            PqReference::Terminal => (self.rt_pu(), self.lt_pu()),
        };
        let (zr, zx) = (z(c.p_ref).0, z(c.q_ref).1);
        let (p, q) = (c.p_pre_pu, c.q_pre_pu);
        let s2 = p * p + q * q;
        let a = zr * zr + zx * zx;
        let b = 1.0 + 2.0 * (p * zr + q * zx);
        let disc = b * b - 4.0 * a * s2;
        if b <= 0.0 || disc < 0.0 {
            return Err(Error::NoSteadyState(format!(
                "P = {p} pu at the {} and Q = {q} pu at the {} exceed what SCR {} and X/R {} \
                 can carry with |vg| = 1; lower P_pre or Q_pre, or raise the SCR",
                c.p_ref, c.q_ref, c.scr, c.xr
            )));
        }
        let m = 2.0 * s2 / (b + disc.sqrt());
        // conj(i) = S − Z m  ⇒  i = (P − zr m) − j(Q − zx m)
        Ok(Dq::new(p - zr * m, -(q - zx * m)))
    }

    /// Solves `0 = A x + B u + Bg w` with `i2` fixed, by LU on the stacked linear system.
    fn solve_steady_state(&self, i2: Dq) -> Result<SteadyState> {
        let ss = self.state_space();
        let n = ss.a.nrows();
        let vg = Dq::new(1.0, 0.0);
        // Unknowns [x (n); u (2)]; equations: dynamics (n) and i2 = given (2).
        let mut m = DMatrix::zeros(n + 2, n + 2);
        m.view_mut((0, 0), (n, n)).copy_from(&ss.a);
        m.view_mut((0, n), (n, 2)).copy_from(&ss.b);
        m[(n, ss.i2_index)] = 1.0;
        m[(n + 1, ss.i2_index + 1)] = 1.0;
        let mut rhs = DVector::zeros(n + 2);
        let bgw = &ss.bg * nalgebra::DVector::from_column_slice(vg.as_slice());
        for k in 0..n {
            rhs[k] = -bgw[k];
        }
        rhs[n] = i2.x;
        rhs[n + 1] = i2.y;
        let sol = m.lu().solve(&rhs).ok_or_else(|| {
            Error::NoSteadyState("the network's steady-state equations are singular".into())
        })?;
        let at = |k: usize| Dq::new(sol[k], sol[k + 1]);
        let (vc, filter) = match &self.conditions.filter {
            None => (at(n), None),
            Some(f) => {
                let (i1, vcap) = (at(0), at(2));
                let vt = vcap + (i1 - i2) * f.rf_pu;
                let fs = FilterSteadyState {
                    i1_pu: i1,
                    vcap_pu: vcap,
                    vi_pu: at(n),
                };
                (vt, Some(fs))
            }
        };
        let v2 = vg + zmul(self.rg_pu, self.lg_pu, i2);
        Ok(SteadyState {
            i2_pu: i2,
            vc_pu: vc,
            v2_pu: v2,
            vg_pu: vg,
            filter,
        })
    }
}
