//! Signal helpers on sampled series (time in seconds, strictly increasing): index lookup,
//! held-above detection, the first-order low-pass every filter in gfmcheck uses, jump
//! detection on an angle channel and the non-opposing excursion. They know nothing of
//! channels, units or packs; callers pass plain slices.

/// `max − min` of `v` over the samples with `from ≤ t < to` (≤ 0 when there are none).
pub fn ripple(time: &[f64], v: &[f64], from: f64, to: f64) -> f64 {
    let w = &v[idx_at(time, from)..idx_at(time, to).max(idx_at(time, from))];
    w.iter().copied().fold(f64::NEG_INFINITY, f64::max)
        - w.iter().copied().fold(f64::INFINITY, f64::min)
}

/// First index with `time[k] ≥ t` (`time.len()` when none).
pub fn idx_at(time: &[f64], t: f64) -> usize {
    time.partition_point(|&x| x < t)
}

/// |i2| ≥ `level` on consecutive samples spanning at least `min_duration_s`, after `t0_s`.
pub fn held_above(
    time_s: &[f64],
    i2_pu: &[f64],
    t0_s: f64,
    level: f64,
    min_duration_s: f64,
) -> bool {
    held_above_where(time_s, i2_pu, t0_s, level, min_duration_s, 0.0, |_| true)
}

/// [`held_above`] on a run of samples during which `at(k)` (sample index) holds over at
/// least `overlap_s` (from the first such sample of the run to its last): e.g. a current held
/// while the power dips, not one that reaches its level as the power comes back.
pub fn held_above_where(
    time_s: &[f64],
    i2_pu: &[f64],
    t0_s: f64,
    level: f64,
    min_duration_s: f64,
    overlap_s: f64,
    at: impl Fn(usize) -> bool,
) -> bool {
    let n = time_s.len().min(i2_pu.len());
    // (start of the run, first and last sample of it where `at` holds)
    let mut run: Option<(usize, Option<(usize, usize)>)> = None;
    for k in idx_at(&time_s[..n], t0_s)..n {
        if i2_pu[k] >= level {
            let (s, seen) = run.get_or_insert((k, None));
            if at(k) {
                *seen = Some(seen.map_or((k, k), |(a, _)| (a, k)));
            }
            let long = time_s[k] - time_s[*s] >= min_duration_s - 1e-12;
            let overlaps = seen.is_some_and(|(a, b)| time_s[b] - time_s[a] >= overlap_s - 1e-12);
            if long && overlaps {
                return true;
            }
        } else {
            run = None;
        }
    }
    false
}

/// The longest run of samples from index `from` on with `x < level`, as the time from its
/// first sample to its last (s; 0 for a single sample, `None` when no sample is below).
pub fn longest_below(time_s: &[f64], x: &[f64], from: usize, level: f64) -> Option<f64> {
    let n = time_s.len().min(x.len());
    let (mut best, mut start): (Option<f64>, Option<usize>) = (None, None);
    for k in from.min(n)..n {
        if x[k] < level {
            let s = *start.get_or_insert(k);
            let d = time_s[k] - time_s[s];
            best = Some(best.map_or(d, |b| b.max(d)));
        } else {
            start = None;
        }
    }
    best
}

/// First-order low-pass `τ dy/dt = x − y` with `y(t0) = x(t0)`, exact for an input that is
/// linear between samples (any step length):
/// `y_k = x_k − τs + (y_{k−1} − x_{k−1} + τs) e^{−h/τ}`, `s = (x_k − x_{k−1})/h`.
pub fn low_pass(time_s: &[f64], x: &mut [f64], tau_s: f64) {
    let Some(&first) = x.first() else { return };
    let (mut y, mut x_prev) = (first, first);
    // exp(−h/τ) for the last step length: a uniform axis needs it once (same bits).
    let (mut h_prev, mut e) = (f64::NAN, f64::NAN);
    for k in 1..x.len() {
        let h = time_s[k] - time_s[k - 1];
        let slope = (x[k] - x_prev) / h;
        if h.to_bits() != h_prev.to_bits() {
            (h_prev, e) = (h, (-h / tau_s).exp());
        }
        let y_new = x[k] - tau_s * slope + (y - x_prev + tau_s * slope) * e;
        x_prev = x[k];
        y = y_new;
        x[k] = y;
    }
}

/// Time of the largest step of an angle channel (deg, unwrapped across ±180°).
pub fn detect_jump(time_s: &[f64], angle_deg: &[f64]) -> Option<f64> {
    let step = |k: usize| {
        let d = angle_deg[k] - angle_deg[k - 1];
        (d + 180.0).rem_euclid(360.0) - 180.0
    };
    (1..angle_deg.len())
        .max_by(|&a, &b| step(a).abs().total_cmp(&step(b).abs()))
        .map(|k| time_s[k])
}

/// The non-opposing excursion of `p` below `p_pre` over `[t0, t0 + end_s]` (≥ 0).
pub fn excursion(time_s: &[f64], p: &[f64], p_pre: f64, t0: f64, end_s: f64, dir: f64) -> f64 {
    time_s
        .iter()
        .zip(p)
        .filter(|(&t, _)| t >= t0 && t <= t0 + end_s)
        .map(|(_, &v)| dir * (v - p_pre))
        .fold(0.0, f64::min)
        .abs()
}

/// Min/max decimation: for each of `columns` columns of `x` (ms), the smallest and the
/// largest finite sample, in time order, as `(t_ms, y)`. Samples outside `x` and non-finite ones are dropped.
pub fn decimate(t_s: &[f64], y: &[f64], x: (f64, f64), columns: usize) -> Vec<(f64, f64)> {
    let columns = columns.max(1);
    let mut cols: Vec<Option<[(usize, f64, f64); 2]>> = vec![None; columns];
    let width = x.1 - x.0;
    for (k, (&t, &v)) in t_s.iter().zip(y).enumerate() {
        let t_ms = t * 1e3;
        if !(t_ms.is_finite() && v.is_finite()) || t_ms < x.0 || t_ms > x.1 {
            continue;
        }
        let c = (((t_ms - x.0) / width * columns as f64) as usize).min(columns - 1);
        let slot = cols[c].get_or_insert([(k, t_ms, v), (k, t_ms, v)]);
        if v < slot[0].2 {
            slot[0] = (k, t_ms, v);
        }
        if v > slot[1].2 {
            slot[1] = (k, t_ms, v);
        }
    }
    let mut out = Vec::with_capacity(2 * columns);
    for [lo, hi] in cols.into_iter().flatten() {
        let (a, b) = if lo.0 <= hi.0 { (lo, hi) } else { (hi, lo) };
        out.push((a.1, a.2));
        if b.0 != a.0 {
            out.push((b.1, b.2));
        }
    }
    out
}

/// Where a Phase-2 window starts and how a climb out of the geometric dip there is told
/// apart from a Phase-2 dip ([`phase2_extreme`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GeometricTail {
    /// The window's start (s, on the samples' clock).
    pub start_s: f64,
    /// How soon after it the climb must be back at P_pre (s).
    pub within_s: f64,
    /// How deep below P_pre the climb may start (pu): the predicted geometric dip's depth.
    pub depth_pu: f64,
}

/// The non-opposing extreme of P over a Phase-2 window (`min P` after a negative jump, `max P`
/// after a positive one; `dir = −sign(Δθ)`), not counting the tail of the geometric dip:
/// the extreme of `samples[phase2_start(..)..]`. Not finite when `samples` is empty.
pub fn phase2_extreme(
    samples: &[(f64, f64)],
    p_pre: f64,
    dir: f64,
    tail: GeometricTail,
    band: f64,
) -> f64 {
    let start = phase2_start(samples, p_pre, dir, tail, band);
    dir * samples[start..]
        .iter()
        .map(|&(_, p)| dir * p)
        .fold(f64::INFINITY, f64::min)
}

/// The first of a Phase-2 window's `samples` (`(t, P)` in time order) that counts: 0, or the
/// first sample back at P_pre after the tail of the geometric dip.
///
/// The window starts at the *predicted* end of the Proposition-1 dip (a frozen voltage behind
/// the declared source impedance, read through the trace's filter). A unit whose own source
/// dynamics make it recover a few hundredths of a millisecond later is still climbing out of
/// that dip there: when P is on the non-opposing side at the window's first sample, no deeper
/// than the predicted dip (`depth_pu`), and rises monotonically (no fall by more than `band`
/// from its running best) back to P_pre, crossing it (interpolated between samples) no later
/// than `start_s + within_s`, the samples before the crossing are that dip's tail. A climb
/// from deeper, one that turns back, or one back later counts in full, so the window moves by
/// at most `within_s`, never past a dip, and hides no more than the geometric dip's own depth.
pub fn phase2_start(
    samples: &[(f64, f64)],
    p_pre: f64,
    dir: f64,
    tail: GeometricTail,
    band: f64,
) -> usize {
    let d = |k: usize| dir * (samples[k].1 - p_pre);
    if samples.is_empty() || d(0) >= 0.0 || -d(0) > tail.depth_pu {
        return 0;
    }
    let mut best = d(0);
    for k in 1..samples.len() {
        if d(k) >= 0.0 {
            let (a, b) = (samples[k - 1], samples[k]);
            let crossing = a.0 + (b.0 - a.0) * (-d(k - 1)) / (d(k) - d(k - 1));
            return if crossing <= tail.start_s + tail.within_s {
                k
            } else {
                0
            };
        }
        if d(k) < best - band {
            return 0;
        }
        best = best.max(d(k));
    }
    0
}
