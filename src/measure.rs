//! Measurements of a phase-jump response: pure functions of the mapped trace and the declared
//! test, each with its exact definition below. No thresholds are applied here (that is the
//! rule pack's job) and no verdict is drawn (that is [`crate::verdict`]).
//!
//! Notation: `t0` the jump instant; `P_pre` the mean of P_poi over `[t0 − pre_window, t0)`;
//! `dir = −sign(Δθ)` the opposing direction (a negative jump must raise P); the opposing
//! deviation `d(t) = dir·(P(t) − P_pre)`. Times are reported relative to `t0` (s).
//!
//! | field | definition |
//! |---|---|
//! | `initial_excursion_pu` | `max(0, −min d(t))` over `[t0, t0 + initial_window]`: the non-opposing excursion right after the jump (Proposition 1 predicts it) |
//! | `t_lim_s` | first `t ≥ t0` with `|i2| ≥ I_th` |
//! | `p_min_window_pu` | the non-opposing extreme of P over the Phase-2 window `[t0 + w_start, t0 + w_end]` (the bound's window): `min P(t)` after a negative jump, `max P(t)` after a positive one (where `d` is smallest) |
//! | `dip_window_pu` | `max(0, dir·(P_pre − p_min_window_pu))` = `max(0, −min d(t))` over the window: the Phase-2 dip, in the non-opposing direction |
//! | `phase2_from_s` (and both above) | a monotone rise at the window's start, from no deeper than the predicted geometric dip (`geometric_depth_pu`) and back at P_pre within `geometric_tail_s`, is the geometric dip's tail and left out: the dip is read from `phase2_from_s`, the window's start or the first sample back at P_pre after that climb ([`crate::series::phase2_start`], band: the pre-jump ripple) |
//! | `i2_max_pu` | `max |i2|` over `t ≥ t0` |
//! | `peak_opposing_change_pu` | `max d(t)` over `[t0, t0 + peak_window]`, at `t_peak_s` |
//! | `initial_change_pu` | the first local maximum of `d` after `t0 + exempt` (or the peak if `d` rises monotonically) |
//! | `rise_time_s` | first `t ≥ t0 + exempt` with `d ≥ 0.9·initial_change`, minus `t0` |
//! | `displaced_s` | from `rise_time_s`, how long `d > displaced_band` holds |
//! | `settling_time_s` | last time `|P − P_pre| > settle_band` (relative to `t0`); `None` if P is still outside at the end |
//! | `damping_ratio` | from the log decrement of the amplitudes `a_k` (largest `|P − P_pre|`) of successive half-waves of `P − P_pre` after the peak, a half-wave running between exits of the band `±max(0.05·settle_band, pre-jump ripple)` on opposite sides: `δ = 2·mean ln(a_k/a_{k+1})`, `ζ = δ/√(4π² + δ²)`; `None` with fewer than two complete half-waves; `damping_half_waves` counts the half-waves it read |
//! | `min_i2_pu` / `momentary_cessation` | `min |i2|` over `t ≥ t0`; cessation when it stays below `cessation_pu` for `cessation_min_s` (half a cycle) |
//! | `returns` | P is within `5·settle_band` of `P_pre` at the end of the trace (otherwise: no return / loss of synchronism) |

use crate::series::idx_at;
use serde::Serialize;

/// Parameters of the measurements (defaults documented per field).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct MeasureSpec {
    /// Phase jump (rad); only its sign is used (direction).
    pub dtheta_rad: f64,
    /// Nominal frequency (Hz), for cycle-based windows.
    pub f_nom_hz: f64,
    /// Pre-window length for P_pre (s). Default 0.1.
    pub pre_window_s: f64,
    /// Window after t0 for the initial (geometric) excursion (s). Default half a cycle.
    pub initial_window_s: f64,
    /// Rise-time exemption after t0 (s): the Proposition-1 dip. Default half a cycle.
    pub exempt_s: f64,
    /// Window after t0 for the peak opposing change (s). Default 0.5.
    pub peak_window_s: f64,
    /// Limiter engagement threshold I_th (pu).
    pub i_th_pu: f64,
    /// Phase-2 window start after t0 (s), from the bound.
    pub window_start_s: f64,
    /// Phase-2 window end after t0 (s), from the bound.
    pub window_end_s: f64,
    /// Band for "still displaced" (pu). Default 0.
    pub displaced_band_pu: f64,
    /// Band for settling (pu). Default 0.02.
    pub settle_band_pu: f64,
    /// |i2| below this is momentary cessation (pu). Default 0.05.
    pub cessation_pu: f64,
    /// ... for at least this long (s). Default half a cycle: where a unit's power reverses
    /// its current passes near zero for a moment while it keeps injecting (0.022 pu after
    /// +25° at P_pre 0.2); a unit that ceases stays there.
    pub cessation_min_s: f64,
    /// A monotone rise at the window's start, from no deeper than `geometric_depth_pu` and
    /// back at P_pre within this long, is the geometric dip's tail, not a Phase-2 dip (s;
    /// [`crate::series::phase2_extreme`]). Default 0; `check` sets the bound's
    /// `geometric_tail_s`, so that the trace and the optimum are read alike.
    pub geometric_tail_s: f64,
    /// The predicted geometric dip's depth as the trace shows it (pu). Default 0.
    pub geometric_depth_pu: f64,
}

/// The measured quantities (pu and s after t0); see the module table.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Measurements {
    /// Jump instant (s, trace time).
    pub t0_s: f64,
    /// Mean pre-disturbance P_poi (pu).
    pub p_pre_pu: f64,
    /// Non-opposing excursion right after the jump (pu, ≥ 0).
    pub initial_excursion_pu: f64,
    /// Measured limiter engagement (s after t0).
    pub t_lim_s: Option<f64>,
    /// Non-opposing extreme of P_poi in the Phase-2 window (pu): its minimum after a
    /// negative jump, its maximum after a positive one.
    pub p_min_window_pu: f64,
    /// Where the Phase-2 dip is read from (s after t0): the window's start, or the first
    /// sample back at P_pre after a climb out of the geometric dip left out
    /// ([`crate::series::phase2_start`]).
    pub phase2_from_s: f64,
    /// Phase-2 dip depth below P_pre (pu, ≥ 0).
    pub dip_window_pu: f64,
    /// Largest |i2| after the jump (pu); `None` for a power-only trace.
    pub i2_max_pu: Option<f64>,
    /// Peak opposing change (pu).
    pub peak_opposing_change_pu: f64,
    /// Time of the peak (s after t0).
    pub t_peak_s: f64,
    /// Initial change used for the rise time (pu).
    pub initial_change_pu: f64,
    /// Rise time to 90 % of the initial change (s after t0).
    pub rise_time_s: Option<f64>,
    /// Time the response stays displaced after the rise (s).
    pub displaced_s: Option<f64>,
    /// Settling time to the band around P_pre (s after t0).
    pub settling_time_s: Option<f64>,
    /// Damping ratio of the recovery oscillation.
    pub damping_ratio: Option<f64>,
    /// How many half-waves `damping_ratio` was read from (0 without one): with two, it rests on
    /// a single amplitude ratio.
    pub damping_half_waves: usize,
    /// Smallest |i2| after the jump (pu); `None` for a power-only trace.
    pub min_i2_pu: Option<f64>,
    /// |i2| fell below the cessation threshold; `None` for a power-only trace.
    pub momentary_cessation: Option<bool>,
    /// P is back near P_pre at the end of the trace.
    pub returns: bool,
}

/// Why a measurement could not be made (the verdict becomes `inconclusive`).
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct MeasureError(pub String);

/// Default pre-jump window of P_pre (s).
pub const DEFAULT_PRE_WINDOW_S: f64 = 0.1;

/// Default window of the peak opposing change after t0 (s).
pub const DEFAULT_PEAK_WINDOW_S: f64 = 0.5;

impl MeasureSpec {
    /// Defaults for a jump of `dtheta_rad` at `f_nom_hz`, with the bound's Phase-2 window.
    pub fn new(
        dtheta_rad: f64,
        f_nom_hz: f64,
        i_th_pu: f64,
        window_start_s: f64,
        window_end_s: f64,
    ) -> Self {
        let half_cycle = 0.5 / f_nom_hz;
        Self {
            dtheta_rad,
            f_nom_hz,
            pre_window_s: DEFAULT_PRE_WINDOW_S,
            initial_window_s: half_cycle,
            exempt_s: half_cycle,
            peak_window_s: DEFAULT_PEAK_WINDOW_S,
            i_th_pu,
            window_start_s,
            window_end_s,
            displaced_band_pu: 0.0,
            settle_band_pu: 0.02,
            cessation_pu: 0.05,
            cessation_min_s: half_cycle,
            geometric_tail_s: 0.0,
            geometric_depth_pu: 0.0,
        }
    }
}

/// Measures the response in `(time_s, p_pu, i2_pu)` to a jump at `t0_s`; without `i2_pu`
/// (a power-only trace) the current measurements are `None`.
pub fn measure(
    time_s: &[f64],
    p_pu: &[f64],
    i2_pu: Option<&[f64]>,
    t0_s: f64,
    s: &MeasureSpec,
) -> Result<Measurements, MeasureError> {
    let n = time_s.len();
    let too_short = |what: &str| MeasureError(format!("the trace is too short: {what}"));
    if n < 2 || p_pu.len() != n || i2_pu.is_some_and(|i| i.len() != n) {
        return Err(too_short("fewer than two samples"));
    }
    let (i0, i_pre) = (idx_at(time_s, t0_s), idx_at(time_s, t0_s - s.pre_window_s));
    if i0 == 0 || i_pre == i0 || time_s[0] > t0_s - s.pre_window_s + 1e-12 {
        return Err(too_short(&format!(
            "it needs {} s before the jump at {t0_s} s for P_pre",
            s.pre_window_s
        )));
    }
    if time_s[n - 1] < t0_s + s.window_end_s {
        return Err(too_short(&format!(
            "it ends at {} s, before the Phase-2 window ends at {} s",
            time_s[n - 1],
            t0_s + s.window_end_s
        )));
    }
    let p_pre = p_pu[i_pre..i0].iter().sum::<f64>() / (i0 - i_pre) as f64;
    // The pre-jump ripple (max − min): the band within which extrema are noise.
    let (lo, hi) = p_pu[i_pre..i0]
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    let ripple_pre = hi - lo;
    let dir = crate::conditions::opposing_sign(s.dtheta_rad);
    let d = |k: usize| dir * (p_pu[k] - p_pre);
    let range = |a: f64, b: f64| {
        idx_at(time_s, t0_s + a)
            ..idx_at(time_s, t0_s + b + 1e-12)
                .max(idx_at(time_s, t0_s + a) + 1)
                .min(n)
    };
    let initial = range(0.0, s.initial_window_s);
    let initial_excursion = initial
        .clone()
        .map(d)
        .fold(f64::INFINITY, f64::min)
        .min(0.0)
        .abs();
    let t_lim = i2_pu.and_then(|i| {
        (i0..n)
            .find(|&k| i[k] >= s.i_th_pu)
            .map(|k| time_s[k] - t0_s)
    });
    let window = range(s.window_start_s, s.window_end_s);
    let in_window: Vec<(f64, f64)> = window.map(|k| (time_s[k] - t0_s, p_pu[k])).collect();
    let tail = crate::series::GeometricTail {
        start_s: s.window_start_s,
        within_s: s.geometric_tail_s,
        depth_pu: s.geometric_depth_pu,
    };
    let from = crate::series::phase2_start(&in_window, p_pre, dir, tail, ripple_pre);
    let p_min_window =
        crate::conditions::non_opposing_extreme(dir, in_window[from..].iter().map(|x| x.1));
    let phase2_from_s = match from {
        0 => s.window_start_s,
        k => in_window[k].0,
    };
    let i2_max = i2_pu.map(|i| i[i0..].iter().copied().fold(0.0, f64::max));
    let peak_range = range(0.0, s.peak_window_s);
    let (k_peak, peak) =
        peak_range.map(|k| (k, d(k))).fold(
            (i0, f64::NEG_INFINITY),
            |a, b| if b.1 > a.1 { b } else { a },
        );
    let k_ex = idx_at(time_s, t0_s + s.exempt_s).min(n - 1);
    let initial_change = (k_ex + 1..n.saturating_sub(1))
        .find(|&k| d(k) >= d(k - 1) && d(k) > d(k + 1) && d(k) > 0.0)
        .map_or(peak, d);
    let k_rise = (k_ex..n).find(|&k| initial_change > 0.0 && d(k) >= 0.9 * initial_change);
    let displaced = k_rise.map(|kr| {
        let end = (kr..n)
            .find(|&k| d(k) <= s.displaced_band_pu)
            .unwrap_or(n - 1);
        time_s[end] - time_s[kr]
    });
    let outside = |k: usize| (p_pu[k] - p_pre).abs() > s.settle_band_pu;
    let settling = if outside(n - 1) {
        None
    } else {
        Some(
            (i0..n)
                .rev()
                .find(|&k| outside(k))
                .map_or(0.0, |k| time_s[k] - t0_s),
        )
    };
    let min_i2 = i2_pu.map(|i| i[i0..].iter().copied().fold(f64::INFINITY, f64::min));
    let damping = damping_ratio(
        &p_pu[k_peak..],
        p_pre,
        (s.settle_band_pu * 0.05).max(ripple_pre),
    );
    Ok(Measurements {
        t0_s,
        p_pre_pu: p_pre,
        initial_excursion_pu: initial_excursion,
        t_lim_s: t_lim,
        p_min_window_pu: p_min_window,
        phase2_from_s,
        dip_window_pu: (dir * (p_pre - p_min_window)).max(0.0),
        i2_max_pu: i2_max,
        peak_opposing_change_pu: peak,
        t_peak_s: time_s[k_peak] - t0_s,
        initial_change_pu: initial_change,
        rise_time_s: k_rise.map(|k| time_s[k] - t0_s),
        displaced_s: displaced,
        settling_time_s: settling,
        damping_ratio: damping.map(|d| d.ratio),
        damping_half_waves: damping.map_or(0, |d| d.half_waves),
        min_i2_pu: min_i2,
        momentary_cessation: i2_pu.map(|i| {
            crate::series::longest_below(time_s, i, i0, s.cessation_pu)
                .is_some_and(|d| d >= s.cessation_min_s)
        }),
        returns: (p_pu[n - 1] - p_pre).abs() <= 5.0 * s.settle_band_pu,
    })
}

/// Damping ratio from the amplitudes of successive half-waves of `e = p − p_ref`: a
/// half-wave runs from where `e` leaves the band `±band` on one side to where it leaves it on
/// the other, and its amplitude is its largest `|e|`. Noise inside the band makes no
/// half-wave and ripple on a half-wave does not split it (a local-extremum reading counts
/// every ripple as a peak). The last half-wave counts once it has peaked: when one of the
/// other sign follows it, or `|e|` has come back from its largest value by more than the band
/// (a trace that ends while `|e|` still grows has not shown that amplitude). `δ = 2·mean ln(a_k/a_{k+1})`,
/// `ζ = δ/√(4π² + δ²)`; `None` with fewer than two complete half-waves. One pass, no copy.
pub fn damping_ratio(p: &[f64], p_ref: f64, band: f64) -> Option<Damping> {
    let (mut sign, mut amp) = (0.0f64, 0.0f64);
    let (mut prev, mut sum, mut count) = (None::<f64>, 0.0, 0usize);
    let mut last = 0.0f64;
    for &x in p {
        let e = x - p_ref;
        last = e;
        if e.abs() <= band {
            continue;
        }
        if e.signum() == sign {
            amp = amp.max(e.abs());
            continue;
        }
        // A half-wave of the other sign starts: the one before it is complete.
        if sign != 0.0 {
            if let Some(a) = prev {
                sum += (a / amp).ln();
                count += 1;
            }
            prev = Some(amp);
        }
        (sign, amp) = (e.signum(), e.abs());
    }
    let peaked = sign != 0.0 && (last.abs() < amp - band || last.signum() != sign);
    if let (Some(a), true) = (prev, peaked) {
        sum += (a / amp).ln();
        count += 1;
    }
    if count == 0 {
        return None;
    }
    let delta = 2.0 * sum / count as f64;
    Some(Damping {
        ratio: delta / (4.0 * std::f64::consts::PI.powi(2) + delta * delta).sqrt(),
        half_waves: count + 1,
    })
}

/// A damping ratio and what it rests on.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Damping {
    /// ζ.
    pub ratio: f64,
    /// Half-waves read (≥ 2): `half_waves − 1` amplitude ratios were averaged.
    pub half_waves: usize,
}
