//! Averaged (switching-free) EMT simulation of the paper's test circuit driven by open
//! reference implementations of the three generic GFM control philosophies: droop
//! (REGFM_A1-like, [`droop`]), virtual synchronous machine (REGFM_B1-like, [`vsm`]) and
//! hybrid grid-following ∥ VSM (REGFM_C1-like, [`hybrid`]). They give `check` traces from
//! actual current-limited controllers that the bound engine did not generate.
//!
//! The circuit is the crate's [`Plant`] (with an LC filter: the bridge voltage is the input),
//! integrated by classical fourth-order Runge–Kutta at a fixed step together with the
//! controller's states; the limiter and other switches are evaluated at every stage, bounded
//! states are projected onto their bounds after each step. The jump is applied at a step
//! boundary (`t0` is rounded to the step). Accuracy is verified against the closed-form
//! frozen-voltage response of [`crate::ideal`] and by step halving (tests/simulate.rs).
//!
//! These are re-implementations from the public positive-sequence specifications (see
//! `docs/models.md` and the provenance there), not PNNL's compiled models; they do not
//! model switching, PWM delay or the DC link.

pub mod blocks;
pub mod circuit;
pub mod droop;
pub mod hybrid;
pub mod model;
pub mod output;
pub mod stage;
pub mod validate;
pub mod vsm;

use crate::dq::Dq;
use crate::error::{Error, Result};
use crate::plant::Plant;
use circuit::{grid_voltage, Meas, Network};
use serde::Serialize;

/// Finest simulation step accepted (s).
pub const MIN_STEP_S: f64 = 1e-6;
/// Coarsest simulation step accepted (s): the filter resonance and the current loop need it.
pub const MAX_STEP_S: f64 = 5e-5;
/// Most integration steps a run may take (time is linear in it).
pub const MAX_STEPS: usize = 5_000_000;
/// Most samples a run may record (memory is linear in it: 12 channels × 8 bytes each).
pub const MAX_SAMPLES: usize = 1_000_000;

/// Something that drives the network: its state count, its rates and its output (the
/// bridge voltage; without a filter, the terminal voltage, which must not depend on `m`).
pub trait Source {
    /// Number of controller states.
    fn n_states(&self) -> usize;
    /// Output and controller rates `dx` at controller state `x`, measurements `m`.
    fn eval(&self, x: &[f64], m: &Meas, dx: &mut [f64]) -> Drive;
    /// Puts bounded states back inside their bounds after a step.
    fn project(&self, _x: &mut [f64]) {}
}

/// What a source puts out at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Drive {
    /// Bridge voltage (or terminal voltage without a filter) (pu).
    pub u: Dq,
    /// Whether its current limiter is active.
    pub limited: bool,
    /// Magnitude of its grid-side current reference after the limiter (pu; NaN: none).
    pub i_ref_pu: f64,
}

/// A state beyond this magnitude means the run diverged (per-unit states are O(1)).
pub const DIVERGED: f64 = 1e6;

/// Time settings of a run (s).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SimSettings {
    /// Integration step. Default 10 µs.
    pub step_s: f64,
    /// Simulated time from 0. Default 2 s (1.8 s after the jump: every built-in model settles
    /// within the two-tier pack's 0.02 pu band by then, the hybrid's slow VSM branch last, ≈ 1.1 s).
    pub duration_s: f64,
    /// Jump instant (rounded to the step). Default 0.2 s.
    pub t0_s: f64,
    /// Recording step (a multiple of the step, rounded). Default 50 µs.
    pub output_step_s: f64,
}

impl Default for SimSettings {
    fn default() -> Self {
        Self {
            step_s: 1e-5,
            duration_s: 2.0,
            t0_s: 0.2,
            output_step_s: 5e-5,
        }
    }
}

/// The integration grid of a run: step, number of steps, the jump's step, recording stride.
struct Grid {
    h: f64,
    steps: usize,
    k0: usize,
    every: usize,
}

impl SimSettings {
    fn grid(&self) -> Grid {
        let h = self.step_s;
        Grid {
            h,
            steps: (self.duration_s / h).round() as usize,
            k0: (self.t0_s / h).round() as usize,
            every: ((self.output_step_s / h).round() as usize).max(1),
        }
    }

    /// The sample instants a run records and its jump instant (s), exactly as [`run`]
    /// computes them.
    pub fn recorded_times(&self) -> (Vec<f64>, f64) {
        let g = self.grid();
        let t = (0..=g.steps)
            .step_by(g.every)
            .map(|k| k as f64 * g.h)
            .collect();
        (t, g.k0 as f64 * g.h)
    }

    /// Checks the ranges: step in `[1 µs, 50 µs]`, `0 < t0 < duration`, at most
    /// [`MAX_STEPS`] steps and [`MAX_SAMPLES`] samples, recording step between the step and a
    /// tenth of the duration.
    pub fn validate(&self) -> Result<()> {
        let bad = |field, value, reason: String| {
            Err(Error::Settings {
                field,
                value,
                reason,
            })
        };
        let s = self;
        if !(s.step_s.is_finite() && (MIN_STEP_S..=MAX_STEP_S).contains(&s.step_s)) {
            return bad(
                "step_s",
                s.step_s,
                format!("must be in [{MIN_STEP_S}, {MAX_STEP_S}] s"),
            );
        }
        if !(s.duration_s.is_finite() && s.duration_s > 0.0) {
            return bad(
                "duration_s",
                s.duration_s,
                "must be a number of s > 0".into(),
            );
        }
        if s.duration_s / s.step_s > MAX_STEPS as f64 {
            return bad(
                "duration_s",
                s.duration_s,
                format!("needs more than {MAX_STEPS} steps at this step; shorten it or coarsen the step"),
            );
        }
        if !(s.t0_s.is_finite() && s.t0_s > 0.0 && s.t0_s < s.duration_s) {
            return bad(
                "t0_s",
                s.t0_s,
                format!(
                    "must be inside the run, 0 < t0 < duration = {} s",
                    s.duration_s
                ),
            );
        }
        if !(s.output_step_s.is_finite()
            && s.output_step_s >= s.step_s
            && s.output_step_s <= s.duration_s / 10.0)
        {
            return bad(
                "output_step_s",
                s.output_step_s,
                format!(
                    "must be between the step ({} s) and a tenth of the duration ({} s)",
                    s.step_s,
                    s.duration_s / 10.0
                ),
            );
        }
        if s.duration_s / s.output_step_s > MAX_SAMPLES as f64 {
            return bad(
                "output_step_s",
                s.output_step_s,
                format!(
                    "would record more than {MAX_SAMPLES} samples; coarsen it or shorten the run"
                ),
            );
        }
        Ok(())
    }
}

/// A recorded run (per unit; time in s from the start of the run).
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    /// Jump instant actually used (a step boundary).
    pub t0_s: f64,
    /// Sample times.
    pub t_s: Vec<f64>,
    /// POI active power, eq. (vmeas)·i2.
    pub p_poi_pu: Vec<f64>,
    /// POI reactive power (generator convention).
    pub q_poi_pu: Vec<f64>,
    /// |v_poi|.
    pub v_poi_pu: Vec<f64>,
    /// |i2|.
    pub i2_pu: Vec<f64>,
    /// POI phase voltages a, b, c (instantaneous, pu peak).
    pub v_abc_pu: [Vec<f64>; 3],
    /// Grid-side phase currents a, b, c (instantaneous, pu peak).
    pub i_abc_pu: [Vec<f64>; 3],
    /// 1 while the current limiter is active, else 0.
    pub limited: Vec<f64>,
    /// The controller's grid-side current reference |i_ref| after its limiter.
    pub i_ref_pu: Vec<f64>,
}

/// Runs `source` on `plant` from state `x0` (network states first, then the source's).
pub fn run(plant: &Plant, source: &dyn Source, x0: &[f64], s: &SimSettings) -> Result<Record> {
    s.validate()?;
    let net = Network::new(plant);
    let (nn, nc) = (net.n, source.n_states());
    if x0.len() != nn + nc {
        return Err(Error::Settings {
            field: "initial state",
            value: x0.len() as f64,
            reason: format!("expected {} values", nn + nc),
        });
    }
    let Grid {
        h,
        steps,
        k0,
        every,
    } = s.grid();
    let dtheta = plant.conditions.dtheta_rad;
    let omega0 = plant.omega_b_rad_s;
    let mut rec = Record::with_capacity(k0 as f64 * h, steps / every + 1);
    let mut x = x0.to_vec();
    let mut u_prev = Dq::zeros();
    let n = nn + nc;
    let (mut k1, mut k2, mut k3, mut k4) = (vec![0.0; n], vec![0.0; n], vec![0.0; n], vec![0.0; n]);
    let mut tmp = vec![0.0; n];
    let f = |x: &[f64], vg: Dq, u_prev: Dq, dx: &mut [f64]| rates(&net, source, x, vg, u_prev, dx);
    for k in 0..=steps {
        let t = k as f64 * h;
        let vg = grid_voltage(t, rec.t0_s - 0.5 * h, dtheta);
        let d = f(&x, vg, u_prev, &mut k1);
        let u = d.u;
        if k % every == 0 {
            rec.push(plant, &net.meas(&x[..nn], u), vg, t, omega0, &d);
        }
        if k == steps {
            break;
        }
        stage(&x, &k1, 0.5 * h, &mut tmp);
        f(&tmp, vg, u, &mut k2);
        stage(&x, &k2, 0.5 * h, &mut tmp);
        f(&tmp, vg, u, &mut k3);
        stage(&x, &k3, h, &mut tmp);
        f(&tmp, vg, u, &mut k4);
        for i in 0..n {
            x[i] += h / 6.0 * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
        }
        source.project(&mut x[nn..]);
        if x.iter().any(|v| v.is_nan() || v.abs() >= DIVERGED) {
            return Err(Error::Settings {
                field: "step_s",
                value: h,
                reason: format!("the simulation diverged at t = {t} s; try a smaller step"),
            });
        }
        u_prev = u;
    }
    Ok(rec)
}

/// The rates `dx` of the whole state `x` (network first) under grid voltage `vg`; `u_prev`
/// is the terminal voltage without a filter. Returns what the source puts out.
pub fn rates(
    net: &Network,
    source: &dyn Source,
    x: &[f64],
    vg: Dq,
    u_prev: Dq,
    dx: &mut [f64],
) -> Drive {
    let nn = net.n;
    let m = net.meas(&x[..nn], u_prev);
    let d = source.eval(&x[nn..], &m, &mut dx[nn..]);
    net.derivative(&x[..nn], d.u, vg, &mut dx[..nn]);
    d
}

fn stage(x: &[f64], k: &[f64], a: f64, out: &mut [f64]) {
    for i in 0..x.len() {
        out[i] = x[i] + a * k[i];
    }
}

impl Record {
    fn with_capacity(t0_s: f64, n: usize) -> Self {
        let v = || Vec::with_capacity(n);
        Self {
            t0_s,
            t_s: v(),
            p_poi_pu: v(),
            q_poi_pu: v(),
            v_poi_pu: v(),
            i2_pu: v(),
            v_abc_pu: [v(), v(), v()],
            i_abc_pu: [v(), v(), v()],
            limited: v(),
            i_ref_pu: v(),
        }
    }

    fn push(&mut self, plant: &Plant, m: &Meas, vg: Dq, t: f64, omega0: f64, d: &Drive) {
        let v2 = plant.v_poi(m.vt, m.i2, vg);
        let (p, q) = circuit::powers(v2, m.i2);
        self.t_s.push(t);
        self.p_poi_pu.push(p);
        self.q_poi_pu.push(q);
        self.v_poi_pu.push(v2.norm());
        self.i2_pu.push(m.i2.norm());
        for (ph, (va, ia)) in self.v_abc_pu.iter_mut().zip(&mut self.i_abc_pu).enumerate() {
            let (s, c) = (omega0 * t - ph as f64 * std::f64::consts::TAU / 3.0).sin_cos();
            va.push(v2.x * c - v2.y * s);
            ia.push(m.i2.x * c - m.i2.y * s);
        }
        self.limited.push(if d.limited { 1.0 } else { 0.0 });
        self.i_ref_pu.push(d.i_ref_pu);
    }
}
