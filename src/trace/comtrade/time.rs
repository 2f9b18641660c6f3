//! The time axis of a record, 0 at the first sample. With `nrates ≥ 1` and every `samp > 0` it
//! comes from the sample rates: consecutive samples of segment *i*, and the first sample of
//! segment *i* after the last of segment *i−1*, are `1/samp_i` apart. Otherwise it is
//! `(timestamp − first timestamp)·timemult` µs. Written timestamps are checked against the
//! rates: a segment that starts after a pause starts at its timestamp (with a note naming the
//! pauses), and timestamps that disagree with the rates inside a segment are ignored (with a
//! note).
//!
//! It does not correct channel skew, read the start and trigger dates, or check that time
//! increases (that is [`crate::trace::finish`]).

use super::{Cfg, Rate};

/// The time axis (s) of `n` samples, and a warning when the timestamps changed it or were
/// ignored. By timestamps (`nrates = 0` or `samp = 0`): `(stamp − first)·timemult` µs. By
/// rates: see [`rate_time`]; timestamps that are all equal are taken as not written.
pub(super) fn time_axis(cfg: &Cfg, stamps: Option<&[f64]>, n: usize) -> (Vec<f64>, Option<String>) {
    let tick = cfg.timemult * 1e-6;
    let stamps = stamps.filter(|s| s.len() == n).unwrap_or_default();
    if cfg.by_stamp() {
        let first = stamps.first().copied().unwrap_or(0.0);
        return (stamps.iter().map(|&t| (t - first) * tick).collect(), None);
    }
    let segments = segments(&cfg.rates, n);
    let written = stamps
        .first()
        .is_some_and(|f| stamps.iter().any(|t| t != f));
    let (starts, note) = match written.then(|| segment_starts(&segments, stamps, tick)) {
        None => (Vec::new(), None),
        Some(Ok(starts)) => {
            let note = gap_note(&segments, &starts, stamps, tick);
            (starts, note)
        }
        Some(Err(note)) => (Vec::new(), Some(note)),
    };
    (rate_time(&segments, &starts, n), note)
}

/// A rate segment as 0-based record range `start..end` and its rate (Hz).
struct Segment {
    start: usize,
    end: usize,
    samp: f64,
}

fn segments(rates: &[Rate], n: usize) -> Vec<Segment> {
    let mut start = 0;
    rates
        .iter()
        .map(|r| {
            let end = usize::try_from(r.end)
                .unwrap_or(usize::MAX)
                .min(n)
                .max(start);
            let seg = Segment {
                start,
                end,
                samp: r.samp,
            };
            start = end;
            seg
        })
        .collect()
}

/// Time from the rates: samples of a segment are `1/samp` apart, and its first sample comes
/// `1/samp` after the last of the previous segment, unless `starts` places it (a pause).
fn rate_time(segments: &[Segment], starts: &[Option<f64>], n: usize) -> Vec<f64> {
    let mut time: Vec<f64> = crate::trace::buffer::column(n);
    for (i, seg) in segments.iter().enumerate() {
        let step = 1.0 / seg.samp;
        let base = match (starts.get(i).copied().flatten(), time.last()) {
            (Some(t), _) => t,
            (None, Some(&last)) => last + step,
            (None, None) => 0.0,
        };
        time.extend((0..seg.end - seg.start).map(|j| base + j as f64 * step));
    }
    time
}

/// Checks written timestamps (`stamps.len()` = records) against the rates. Every step inside
/// a segment must match `1/samp` within half a step plus one timestamp tick, else the
/// timestamps are ignored (`Err(warning)`). A segment whose first step is longer (the recorder
/// paused between segments) starts at its timestamp: `Some(t)` in the result.
fn segment_starts(
    segments: &[Segment],
    stamps: &[f64],
    tick: f64,
) -> Result<Vec<Option<f64>>, String> {
    let step = |k: usize| (stamps[k] - stamps[k - 1]) * tick;
    let fits = |k: usize, samp: f64| (step(k) - 1.0 / samp).abs() <= 0.5 / samp + tick;
    let mismatch = |k: usize, samp: f64| {
        format!(
            "timestamps disagree with the declared sample rate at record {} (step {} s, \
             1/samp = {} s): timestamps ignored, time from the sample rates",
            k + 1,
            seconds(step(k)),
            seconds(1.0 / samp)
        )
    };
    for seg in segments {
        if let Some(k) = (seg.start + 1..seg.end).find(|&k| !fits(k, seg.samp)) {
            return Err(mismatch(k, seg.samp));
        }
    }
    let mut starts = vec![None; segments.len()];
    for (i, seg) in segments.iter().enumerate().skip(1) {
        let k = seg.start;
        if k == 0 || k >= seg.end || fits(k, seg.samp) {
            continue;
        }
        if step(k) < 1.0 / seg.samp {
            return Err(mismatch(k, seg.samp));
        }
        starts[i] = Some((stamps[k] - stamps[0]) * tick);
    }
    Ok(starts)
}

fn gap_note(
    segments: &[Segment],
    starts: &[Option<f64>],
    stamps: &[f64],
    tick: f64,
) -> Option<String> {
    let gaps: Vec<usize> = segments
        .iter()
        .zip(starts)
        .filter(|(_, s)| s.is_some())
        .map(|(seg, _)| seg.start)
        .collect();
    let &k = gaps.first()?;
    Some(format!(
        "the timestamps show {} pause(s) between sample-rate segments (first: {} s between \
         records {k} and {}): each such segment starts at its timestamp, time within a segment \
         comes from its rate",
        gaps.len(),
        seconds((stamps[k] - stamps[k - 1]) * tick),
        k + 1
    ))
}

/// Seconds to the ns, without trailing zeros.
pub(super) fn seconds(t: f64) -> String {
    let s = format!("{t:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}
