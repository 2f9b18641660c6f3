//! Comparing a measured trace with the band ([`check()`]), by **gfmcheck's own** pass rule: DyCoV
//! defines none (reference note §4).

use super::*;

/// Outcome of [`check()`].
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct EnvelopeCheck {
    /// `true` when at least one sample was checked and none violated the band.
    pub pass: bool,
    /// Time (s) of the first violating sample, in the order given.
    pub first_violation_s: Option<f64>,
    /// Largest distance outside `[p_down − tol, p_up + tol]` over the checked samples (pu);
    /// 0 when all are inside. Non-finite measured values count as violations but not here.
    pub worst_excursion_pu: f64,
    /// Time (s) of the largest excursion, `None` when there is none.
    pub worst_excursion_s: Option<f64>,
    /// Measured samples inside the checked window.
    pub samples_checked: usize,
    /// Checked samples outside the band (or not finite).
    pub violations: usize,
    /// Indices (into the measured series) of the checked samples outside the band, in order;
    /// the plots mark them. Not serialised: `violations` counts them.
    #[serde(skip)]
    pub outside: Vec<usize>,
    /// Measured samples not checked: before `start_s`, after the envelope's end, or with a
    /// non-finite time.
    pub samples_not_checked: usize,
    /// Start of the checked window (s).
    pub start_s: f64,
    /// End of the checked window (s): the envelope's last time.
    pub end_s: f64,
    /// Tolerance used (pu).
    pub tol_pu: f64,
}

/// The start of the check window gfmcheck recommends: `te + emt_delay`, the instant the band
/// leaves its zero-width pre-event value `P0` (note §4). Pass a later start to tolerate the
/// samples at the jump itself (an EMT trace sampled exactly at the jump may show the pre-jump
/// value).
pub fn default_check_start_s(p: &EnvelopeParams) -> f64 {
    p.event_time_s + p.emt_delay_s
}

/// Checks a measured active power trace against the envelope.
///
/// **This is gfmcheck's own rule, not DyCoV's** (DyCoV issues no pass/fail verdict for GFM
/// tests, note §4): every measured sample with `start_s ≤ t ≤ t_end` (the envelope's last
/// time) must satisfy `p_down(t) − tol_pu ≤ p ≤ p_up(t) + tol_pu`, where the band is linearly
/// interpolated between envelope samples onto the measured time. Envelope samples before
/// `start_s` are not used: a measured sample between `start_s` and the first envelope sample
/// at or after it takes that sample's band (so the zero-width pre-event band never leaks into
/// the window through interpolation). A non-finite measured value in the window is a
/// violation. Samples outside the window are counted, not checked. The verdict passes when at
/// least one sample was checked and none violated. [`default_check_start_s`] gives the
/// recommended `start_s`; `tol_pu` defaults to 0 on the command line.
///
/// Errors ([`Error::Envelope`]): `time_s` and `p_pu` of different lengths (field `p`), a
/// non-finite `start_s` (field `start`), a negative or non-finite `tol_pu` (field `tol`), or an
/// envelope with fewer than two samples or columns of different lengths (field `envelope`).
pub fn check(
    env: &Envelope,
    time_s: &[f64],
    p_pu: &[f64],
    start_s: f64,
    tol_pu: f64,
) -> Result<EnvelopeCheck> {
    let m = env.time_s.len();
    if m < 2 || env.p_down_pu.len() != m || env.p_up_pu.len() != m || env.p_pcc_pu.len() != m {
        return Err(Error::Envelope {
            param: "envelope",
            value: m as f64,
            reason: "the envelope needs at least two samples and columns of equal length".into(),
        });
    }
    if time_s.len() != p_pu.len() {
        return Err(Error::Envelope {
            param: "p_pu",
            value: p_pu.len() as f64,
            reason: format!(
                "the measured power has {} samples but its time axis has {}",
                p_pu.len(),
                time_s.len()
            ),
        });
    }
    if !start_s.is_finite() {
        return Err(Error::Envelope {
            param: "start_s",
            value: start_s,
            reason: "the check window start must be a finite time".into(),
        });
    }
    if !(tol_pu.is_finite() && tol_pu >= 0.0) {
        return Err(Error::Envelope {
            param: "tol_pu",
            value: tol_pu,
            reason: "the tolerance must be a finite number ≥ 0 pu".into(),
        });
    }
    let et = &env.time_s;
    let end_s = et[m - 1];
    // First envelope sample usable for interpolation (at or after start_s).
    let first_used = et.partition_point(|&x| x < start_s);
    let band_at = |t: f64| -> (f64, f64) {
        let j = et.partition_point(|&x| x <= t); // et[j-1] ≤ t < et[j]
        if j >= m {
            return (env.p_down_pu[m - 1], env.p_up_pu[m - 1]);
        }
        if j == 0 || j - 1 < first_used {
            return (env.p_down_pu[j], env.p_up_pu[j]);
        }
        let (t0, t1) = (et[j - 1], et[j]);
        let w = (t - t0) / (t1 - t0);
        let lerp = |v: &[f64]| v[j - 1] + w * (v[j] - v[j - 1]);
        (lerp(&env.p_down_pu), lerp(&env.p_up_pu))
    };
    let mut out = EnvelopeCheck {
        pass: false,
        first_violation_s: None,
        worst_excursion_pu: 0.0,
        worst_excursion_s: None,
        samples_checked: 0,
        violations: 0,
        outside: Vec::new(),
        samples_not_checked: 0,
        start_s,
        end_s,
        tol_pu,
    };
    for (k, (&t, &p)) in time_s.iter().zip(p_pu).enumerate() {
        if !(t >= start_s && t <= end_s) {
            out.samples_not_checked += 1;
            continue;
        }
        out.samples_checked += 1;
        let (lo, hi) = band_at(t);
        let excursion = if p.is_finite() {
            (lo - tol_pu - p).max(p - hi - tol_pu)
        } else {
            f64::INFINITY
        };
        if excursion > 0.0 {
            out.violations += 1;
            out.outside.push(k);
            out.first_violation_s.get_or_insert(t);
            if excursion.is_finite() && excursion > out.worst_excursion_pu {
                out.worst_excursion_pu = excursion;
                out.worst_excursion_s = Some(t);
            }
        }
    }
    out.pass = out.samples_checked > 0 && out.violations == 0;
    Ok(out)
}
