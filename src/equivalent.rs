//! The bound as a test measures it, and the trace's **equivalent current**.
//!
//! A check compares a measured Phase-2 dip with the GFM-optimal one. The depth of a small dip
//! moves with discretisation and formulation details by tens of percent near I_mono, while the
//! current at which it occurs does not; so the classification is made in current. This module
//! holds, for one set of conditions, the curve `I_max ↦` optimal Phase-2 trajectory, solved on
//! demand and cached ([`DipCurve`]), read the way the trace is read: passed through the
//! trace's first-order filter and sampled at the trace's own sample instants inside the
//! Phase-2 window (`p_min_seen`). The window starts no earlier than the end of the
//! Proposition-1 geometric dip *as the filter shows it* (the frozen-voltage P_poi, filtered,
//! back at P_pre at the same instants): a filter drags the tail of that dip past the raw
//! window start, and physics seen through a filter is not a Phase-2 dip (the trace's window
//! starts there too, `check`). From it:
//!
//! - `i_mono_measured_pu` ([`DipCurve::i_mono_measured`]): the smallest I_max whose optimum,
//!   seen that way, has no Phase-2 dip (`P_pre − min ≤ dip_tol_pu`). A filter smooths the
//!   dip, so it is ≤ the paper's I_mono (eq. Imono, on the raw trajectory).
//! - `i_max_equivalent_pu` ([`DipCurve::equivalent`]): the I_max at which the optimum, seen
//!   the same way, dips exactly as deep as the trace, `dip_seen(I_eq) = dip_measured`, found
//!   by Illinois false position between I_th and `i_mono_measured_pu`, on a grid of limits
//!   shared by every trace under the same conditions. Its tolerance is the
//!   pack's `i_eq_tol_pu` widened by the trace's noise through the curve's slope,
//!   `tol = i_eq_tol_pu + noise/|d dip_seen/dI|`.
//!
//! Caveat, stated wherever I_eq is reported: the optimum minimises voltage-tracking error
//! (eq. ocp); a controller that gives up voltage-source stiffness can dip less. I_eq is the
//! current a *voltage-source* inverter would need to dip as the trace does, not a bound on
//! every controller. This module classifies nothing.

use crate::bound::cache::{self, BoundCache};
use crate::bound::{trajectory::Sample, Bound, BoundSettings};
use crate::error::Result;
use crate::mono::{self, Mono, MonoSettings, MonoStatus};
use crate::plant::Plant;
use crate::series::low_pass;
use serde::Serialize;
use std::sync::{Arc, Mutex};

/// Resampling step of the optimum before the filter (s).
const RESAMPLE_S: f64 = 20e-6;

/// The optimal P_poi after the jump (s, pu) as a trace would show it: the trajectory with the
/// pre-jump value before t = 0, resampled every 20 µs up to `t_end_s` and passed through the
/// first-order filter `filter_ms`; without a filter, the trajectory's own samples.
pub fn p_seen(
    trajectory: &[Sample],
    p_pre_pu: f64,
    filter_ms: Option<f64>,
    t_end_s: f64,
) -> (Vec<f64>, Vec<f64>) {
    let traj: Vec<(f64, f64)> = trajectory
        .iter()
        .filter(|x| x.phase > 0)
        .map(|x| (x.t_s, x.p_poi_pu))
        .collect();
    let Some(tau_s) = filter_ms.filter(|&m| m > 0.0).map(|m| m * 1e-3) else {
        return traj.into_iter().unzip();
    };
    let t_start = -10.0 * tau_s;
    let n = ((t_end_s - t_start) / RESAMPLE_S).ceil().max(1.0) as usize + 1;
    let t: Vec<f64> = (0..n).map(|k| t_start + k as f64 * RESAMPLE_S).collect();
    let mut p: Vec<f64> = t
        .iter()
        .map(|&tk| {
            if tk < 0.0 {
                p_pre_pu
            } else {
                interp(&traj, tk)
            }
        })
        .collect();
    low_pass(&t, &mut p, tau_s);
    (t, p)
}

/// Linear interpolation in `(t, y)` pairs (held at the ends).
fn interp(xy: &[(f64, f64)], t: f64) -> f64 {
    let k = xy.partition_point(|x| x.0 <= t);
    match (k.checked_sub(1).and_then(|j| xy.get(j)), xy.get(k)) {
        (Some(a), Some(b)) if b.0 > a.0 => a.1 + (b.1 - a.1) * (t - a.0) / (b.0 - a.0),
        (Some(a), _) => a.1,
        (None, Some(b)) => b.1,
        (None, None) => f64::NAN,
    }
}

/// How the trace is read: its filter and its sample instants. Cheap to clone (the instants
/// are the measured time axis itself, shared), so every check of the robustness study reads
/// the one copy; its fingerprint is computed once.
#[derive(Debug, Clone)]
pub struct Reading {
    filter_ms: Option<f64>,
    sample_t_s: std::sync::Arc<Vec<f64>>,
    t0_s: f64,
    /// SHA-256 of the three above, to share readings in a store.
    fingerprint: [u8; 32],
}

impl Reading {
    /// A trace read through a first-order low-pass of `filter_ms` (`None` or 0: none), at the
    /// sample instants `sample_t_s` on its own clock (empty: the optimum's own fine samples),
    /// whose jump is at `t0_s` (a sample is at `t − t0_s` after the jump).
    pub fn new(filter_ms: Option<f64>, sample_t_s: std::sync::Arc<Vec<f64>>, t0_s: f64) -> Self {
        use sha2::{Digest, Sha256};
        let mut h = Sha256::new();
        h.update(filter_ms.map_or(u64::MAX, f64::to_bits).to_le_bytes());
        h.update(t0_s.to_bits().to_le_bytes());
        let mut block = [0u8; 8 * 512];
        for chunk in sample_t_s.chunks(512) {
            for (b, t) in block.chunks_exact_mut(8).zip(chunk) {
                b.copy_from_slice(&t.to_bits().to_le_bytes());
            }
            h.update(&block[..8 * chunk.len()]);
        }
        Self {
            filter_ms,
            sample_t_s,
            t0_s,
            fingerprint: h.finalize().into(),
        }
    }

    /// The filter's time constant (ms), `None` for none.
    pub fn filter_ms(&self) -> Option<f64> {
        self.filter_ms
    }

    /// When the frozen-voltage P_poi of `plant`, read this way (through the filter, at the
    /// sample instants, or on a 20 µs grid without), is back at P_pre (s after the jump): the
    /// end of the geometric dip as the test shows it. 0 without a filter, where the bound's
    /// own window start already exempts the raw dip.
    pub fn geometric_end_s(&self, plant: &Plant) -> f64 {
        self.geometric_dip(plant).0
    }

    /// [`Self::geometric_end_s`], and the depth of that dip read this way (pu, ≥ 0): how deep
    /// a climb out of it may start ([`crate::series::GeometricTail`]).
    pub fn geometric_dip(&self, plant: &Plant) -> (f64, f64) {
        let grid: Vec<f64>;
        let times = if self.sample_t_s.is_empty() {
            let cycle = 1.0 / plant.conditions.f_nom_hz;
            let n = ((cycle + 0.01) / RESAMPLE_S).ceil() as usize;
            grid = (0..=n)
                .map(|k| self.t0_s - 0.01 + k as f64 * RESAMPLE_S)
                .collect();
            &grid
        } else {
            &self.sample_t_s[..]
        };
        let (end, depth) =
            crate::geometric::filtered_geometric_dip(plant, times, self.t0_s, self.filter_ms);
        let filtered = self.filter_ms.is_some_and(|m| m > 0.0);
        (if filtered { end } else { 0.0 }, depth)
    }
}

/// Status of the equivalent-current inversion.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum EquivalentStatus {
    /// `dip_seen(I_eq) = dip_measured` inside `[I_th, i_mono_measured]`.
    Found,
    /// The trace dips deeper than the optimum at I_th: `I_eq < I_th`.
    BelowIth,
    /// The trace has no Phase-2 dip: `I_eq ≥ i_mono_measured` (the value given is that bound).
    AtLeastMono,
    /// No Phase 2 or no dip anywhere: there is no curve to invert.
    NoCurve,
}

/// The equivalent current of a trace.
#[derive(Debug, Clone, Serialize)]
pub struct Equivalent {
    /// How the inversion ended.
    pub status: EquivalentStatus,
    /// I_eq (pu): the value for `found`, I_th for `below_i_th`, `i_mono_measured` for
    /// `at_least_mono`; `None` without a curve.
    pub i_max_equivalent_pu: Option<f64>,
    /// Tolerance on I_eq (pu): the pack's, widened by the noise through the slope.
    pub tolerance_pu: f64,
    /// `|d dip_seen / d I_max|` at I_eq (pu of power per pu of current), when known.
    pub slope: Option<f64>,
}

/// One point of the curve, for the report's plot.
#[derive(Debug, Clone, Copy, Serialize)]
pub struct CurvePoint {
    /// Current limit (pu).
    pub i_max_pu: f64,
    /// Raw `P_min^ph2` (pu).
    pub p_min_ph2_pu: f64,
    /// The optimum's dip as the trace would show it (pu).
    pub dip_seen_pu: f64,
}

/// The optimum as a function of I_max for one set of conditions, solved on demand and cached,
/// read like the trace. Shared between threads (the cache is behind a mutex).
pub struct DipCurve<'a> {
    plant: &'a Plant,
    settings: &'a BoundSettings,
    reading: Reading,
    /// End of the geometric dip as the reading shows it (s after the jump); 0 unfiltered.
    geo_end_s: f64,
    /// Depth of that dip as the reading shows it (pu).
    geo_depth_pu: f64,
    /// Solved points: the limit, the bound and its `p_min_seen` (computed once).
    cache: Mutex<Vec<(f64, Arc<Bound>, f64)>>,
    store: Option<&'a BoundCache>,
    /// SHA-256 of the reading (filter and sample instants), to share readings in a store.
    fingerprint: [u8; 32],
}

impl<'a> DipCurve<'a> {
    /// A curve for `plant` under `settings`, read as `reading` says.
    pub fn new(plant: &'a Plant, settings: &'a BoundSettings, reading: Reading) -> Self {
        let (geo_end_s, geo_depth_pu) = reading.geometric_dip(plant);
        Self {
            plant,
            settings,
            geo_end_s,
            geo_depth_pu,
            fingerprint: reading.fingerprint,
            reading,
            cache: Mutex::new(Vec::new()),
            store: None,
        }
    }

    /// Where this reading's Phase-2 window starts at the earliest (s after the jump): the end
    /// of the geometric dip as the reading shows it ([`Reading::geometric_end_s`]).
    pub fn geometric_end_s(&self) -> f64 {
        self.geo_end_s
    }

    /// The same curve, its solves served by (and added to) a store shared with other curves
    /// (a campaign's checks); the results are the same bits.
    pub fn sharing(self, store: &'a BoundCache) -> Self {
        Self {
            store: Some(store),
            ..self
        }
    }

    /// The bound at `i_max_pu` (solved once).
    pub fn solve(&self, i_max_pu: f64) -> Result<Arc<Bound>> {
        let hit = |c: &Vec<(f64, Arc<Bound>, f64)>| {
            c.iter()
                .find(|(i, _, _)| i.to_bits() == i_max_pu.to_bits())
                .map(|(_, b, _)| b.clone())
        };
        if let Some(b) = self.cache.lock().ok().as_deref().and_then(hit) {
            return Ok(b);
        }
        let direct = || mono::solve_direct(self.plant, self.settings, i_max_pu);
        let (b, seen) = match self.store {
            Some(store) => {
                let key = cache::key(&self.plant.conditions, self.settings, i_max_pu);
                let b = store.get_or_solve(&key, direct)?;
                let seen = store.reading_or(&key, self.fingerprint, || self.compute_p_min_seen(&b));
                (b, seen)
            }
            None => {
                let b = direct()?;
                let seen = self.compute_p_min_seen(&b);
                (b, seen)
            }
        };
        // Two searches running side by side may have solved the same limit: keep one, so that
        // the cached points (and the report's curve) do not depend on thread timing.
        if let Ok(mut c) = self.cache.lock() {
            if let Some(first) = hit(&c) {
                return Ok(first);
            }
            c.push((i_max_pu, b.clone(), seen));
        }
        Ok(b)
    }

    /// Solves the limits not yet in the cache, in parallel (e.g. the first points every
    /// search of this curve will ask for), so that searches run side by side do not solve
    /// them twice. A point that fails to solve is left for its search to report.
    pub fn prefetch(&self, limits: &[f64]) {
        use rayon::prelude::*;
        limits.par_iter().for_each(|&i| {
            let _ = self.solve(i);
        });
    }

    /// Every point solved so far, by current.
    pub fn points(&self) -> Vec<CurvePoint> {
        let mut pts: Vec<CurvePoint> = self
            .cache
            .lock()
            .map(|c| {
                c.iter()
                    .map(|(i, b, seen)| CurvePoint {
                        i_max_pu: *i,
                        p_min_ph2_pu: b.p_min_ph2_pu,
                        dip_seen_pu: (b.opposing_sign * (b.p_pre_pu - seen)).max(0.0),
                    })
                    .collect()
            })
            .unwrap_or_default();
        pts.sort_by(|a, b| a.i_max_pu.total_cmp(&b.i_max_pu));
        pts
    }

    /// The optimum's non-opposing extreme of P_poi in its Phase-2 window (its smallest P_poi
    /// after a negative jump, its largest after a positive one) as the trace would show it: through
    /// the trace's filter, at the trace's sample instants in the window (the window's own
    /// fine samples when the trace has none there).
    pub fn p_min_seen(&self, b: &Bound) -> f64 {
        let known = self.cache.lock().ok().and_then(|c| {
            c.iter()
                .find(|(_, x, _)| std::ptr::eq(&**x, b))
                .map(|(_, _, seen)| *seen)
        });
        known.unwrap_or_else(|| self.compute_p_min_seen(b))
    }

    fn compute_p_min_seen(&self, b: &Bound) -> f64 {
        let filtered = self.reading.filter_ms.is_some_and(|m| m > 0.0);
        if !filtered && self.reading.sample_t_s.is_empty() {
            return b.p_min_ph2_pu;
        }
        let w1 = b.window_end_s;
        let w0 = b.window_start_s.max(self.geo_end_s).min(w1);
        let (t, p) = p_seen(&b.trajectory, b.p_pre_pu, self.reading.filter_ms, w1);
        let xy: Vec<(f64, f64)> = t.into_iter().zip(p).collect();
        let t0 = self.reading.t0_s;
        // The non-opposing extreme (the minimum after a negative jump, the maximum after a
        // positive one) at the trace's samples, else on the fine grid.
        let at_samples: Vec<(f64, f64)> = self
            .reading
            .sample_t_s
            .iter()
            .map(|&t| t - t0)
            .filter(|x| *x >= w0 && *x <= w1)
            .map(|x| (x, interp(&xy, x)))
            .collect();
        let fine: Vec<(f64, f64)>;
        let samples = if at_samples.is_empty() {
            fine = xy
                .into_iter()
                .filter(|(x, _)| *x >= w0 && *x <= w1)
                .collect();
            &fine
        } else {
            &at_samples
        };
        let tail = crate::series::GeometricTail {
            start_s: w0,
            within_s: self.settings.geometric_tail_s,
            depth_pu: self.geo_depth_pu,
        };
        let seen = crate::series::phase2_extreme(samples, b.p_pre_pu, b.opposing_sign, tail, 0.0);
        if seen.is_finite() {
            seen
        } else {
            b.p_min_ph2_pu
        }
    }

    /// The optimum's Phase-2 dip as the trace would show it (pu, ≥ 0): its non-opposing
    /// excursion `dir·(P_pre − P_min seen)`.
    pub fn dip_seen(&self, b: &Bound) -> f64 {
        (b.opposing_sign * (b.p_pre_pu - self.p_min_seen(b))).max(0.0)
    }

    /// The paper's I_mono (eq. Imono) on the raw optimum, sharing this curve's solves.
    pub fn i_mono(&self, ms: &MonoSettings) -> Result<Mono> {
        let mut solve = |i| self.solve(i);
        mono::search_by(self.plant, self.settings, ms, &mut solve, &|b: &Bound| {
            b.p_min_ph2_pu
        })
    }

    /// I_mono as the test measures it: the optimum read like the trace.
    pub fn i_mono_measured(&self, ms: &MonoSettings) -> Result<Mono> {
        let mut solve = |i| self.solve(i);
        mono::search_by(self.plant, self.settings, ms, &mut solve, &|b: &Bound| {
            self.p_min_seen(b)
        })
    }

    /// The equivalent current of a trace whose Phase-2 dip is `dip_measured_pu` with noise
    /// `noise_pu`, given this curve's measured I_mono search and the pack's tolerance. A
    /// `hint` (where I_eq is expected) is tried first.
    ///
    /// Inside the curve the optimum is solved only on the grid `I_th + k·grid_pu` (and at the
    /// points the searches solved): false position picks the grid point nearest its trial, down
    /// to a bracket with no grid point inside, in which I_eq is interpolated linearly. The grid
    /// is the same for every trace under the same conditions, so a campaign's traces share
    /// their solves (a trial anywhere would give each trace its own); the interpolation error,
    /// `≈ grid_pu²/8 · |dip''/dip'|`, is below 1e-4 pu for a 5e-3 pu grid and 1e-3 pu for a
    /// 0.02 pu grid on the paper's case (`tests/equivalent.rs`: the dip of the optimum at a
    /// known limit off the grid inverts back to that limit).
    pub fn equivalent(
        &self,
        dip_measured_pu: f64,
        noise_pu: f64,
        measured: &Mono,
        tol_pu: f64,
        (hint, grid_pu): (Option<f64>, f64),
    ) -> Result<Equivalent> {
        let i_th = self.settings.i_th_pu;
        let out = |status, i: Option<f64>, slope: Option<f64>| Equivalent {
            status,
            i_max_equivalent_pu: i,
            tolerance_pu: tol_pu + slope.filter(|s| *s > 0.0).map_or(0.0, |s| noise_pu / s),
            slope,
        };
        // The curve's upper end: I_mono, or the largest limit searched when every limit dips.
        let hi = match (measured.status, measured.i_mono_pu, measured.i_dip_pu) {
            (MonoStatus::Found, Some(m), _) => m,
            (MonoStatus::NoneInRange, _, Some(top)) if top > i_th => top,
            _ => return Ok(out(EquivalentStatus::NoCurve, None, None)),
        };
        if dip_measured_pu <= noise_pu {
            return Ok(out(EquivalentStatus::AtLeastMono, Some(hi), None));
        }
        // g(I) = dip_measured − dip_seen(I): negative below I_eq (the optimum dips deeper).
        let g = |i: f64| -> Result<(f64, ())> {
            Ok((dip_measured_pu - self.dip_seen(&*self.solve(i)?), ()))
        };
        let (b, gb) = (hi, g(hi)?.0);
        if gb < 0.0 {
            // Every limit searched dips deeper than the trace: I_eq is above the range.
            return Ok(out(EquivalentStatus::AtLeastMono, Some(hi), None));
        }
        // A hint: solve at the grid point nearest it, then at the one nearest 0.02 pu towards
        // the root, so that one step brackets it.
        let grid = Grid::new(i_th, grid_pu);
        if let Some(h) = hint.and_then(|h| grid.inside(i_th, b, h)) {
            let next = if g(h)?.0 < 0.0 { h + 0.02 } else { h - 0.02 };
            if let Some(n) = grid.inside(i_th, b, next).filter(|&n| n != h) {
                g(n)?;
            }
        }
        // The tightest bracket among the points solved so far: g(lo) < 0 ≤ g(up).
        let (mut lo, mut up) = (None::<(f64, f64)>, (b, gb));
        for p in self.points().into_iter().filter(|p| p.i_max_pu <= b) {
            let v = dip_measured_pu - p.dip_seen_pu;
            if v < 0.0 && lo.is_none_or(|l| p.i_max_pu > l.0) {
                lo = Some((p.i_max_pu, v));
            } else if v >= 0.0 && p.i_max_pu < up.0 && lo.is_none_or(|l| p.i_max_pu > l.0) {
                up = (p.i_max_pu, v);
            }
        }
        let lo = match lo {
            Some(l) if l.0 < up.0 => l,
            _ => {
                let v = g(i_th)?.0;
                if v >= 0.0 {
                    let slope = self.slope_at(i_th, b)?;
                    return Ok(out(EquivalentStatus::BelowIth, Some(i_th), slope));
                }
                (i_th, v)
            }
        };
        let mut f = |i: f64| g(i);
        let trial = |a: f64, c: f64, x: f64| grid.inside(a, c, x);
        let (a, c) = mono::bracket_root((lo.0, lo.1, ()), (up.0, up.1, ()), &trial, &mut f)?;
        let i_eq = a.0 + (c.0 - a.0) * (-a.1) / (c.1 - a.1);
        let slope = self.slope_at(a.0, c.0)?;
        Ok(out(EquivalentStatus::Found, Some(i_eq), slope))
    }

    /// `|d dip_seen/dI|` from the secant between two solved limits.
    fn slope_at(&self, a: f64, b: f64) -> Result<Option<f64>> {
        if b <= a {
            return Ok(None);
        }
        let (da, db) = (
            self.dip_seen(&*self.solve(a)?),
            self.dip_seen(&*self.solve(b)?),
        );
        Ok(Some(((da - db) / (b - a)).abs()))
    }
}

/// The points `origin + k·step` (the same bits whoever asks).
struct Grid {
    origin: f64,
    step: f64,
}

impl Grid {
    fn new(origin: f64, step: f64) -> Self {
        Self { origin, step }
    }

    /// The grid point nearest `x` among those inside `(a, b)` (either order) by more than a
    /// quarter step from both ends, so that no solve falls next to one already made; `None`
    /// when there is none.
    fn inside(&self, a: f64, b: f64, x: f64) -> Option<f64> {
        let (a, b) = (a.min(b), a.max(b));
        let margin = 0.25 * self.step;
        let index = |v: f64| (v - self.origin) / self.step;
        let (first, last) = (index(a + margin).ceil(), index(b - margin).floor());
        if first.is_nan() || last.is_nan() || first > last {
            return None;
        }
        let k = index(x).round();
        let k = if k.is_nan() {
            first
        } else {
            k.clamp(first, last)
        };
        Some(self.origin + k * self.step)
    }
}
