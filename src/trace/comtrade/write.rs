//! The COMTRADE writer behind [`write`](fn@super::write): a 2013 `.cfg` (CRLF lines, no digital
//! channels, every channel primary) and its `.dat` in any of the four file types. Integer
//! formats get per-channel `a`, `b` that keep raw samples clear of the missing-value codes;
//! time is one sample rate when the axis is uniform, else `nrates = 0` with µs timestamps and a
//! `timemult` that keeps them within `u32`.
//!
//! It does not write `.cff`, `.hdr` or `.inf` files, digital channels or real dates (both time
//! stamps are 01/01/2000), and it does not check the trace: values must be finite.

use super::DatFormat;
use crate::trace::Trace;

/// How [`write`](fn@super::write) encodes time.
pub(super) struct WriteTiming {
    /// One sample rate when the axis is uniform.
    samp: Option<f64>,
    timemult: f64,
    stamps: Vec<u32>,
}

impl WriteTiming {
    pub(super) fn of(time: &[f64]) -> Self {
        let t0 = time.first().copied().unwrap_or(0.0);
        let span = time.last().map_or(0.0, |&t| t - t0);
        let dt = span / time.len().saturating_sub(1).max(1) as f64;
        let uniform = time.len() >= 2
            && dt > 0.0
            && time
                .iter()
                .enumerate()
                .all(|(k, &t)| (t - t0 - k as f64 * dt).abs() <= 1e-6 * dt);
        let timemult = if uniform {
            1.0
        } else {
            (span * 1e6 / f64::from(u32::MAX)).max(1.0)
        };
        let stamps = time
            .iter()
            .map(|&t| ((t - t0) * 1e6 / timemult).round() as u32)
            .collect();
        Self {
            samp: uniform.then(|| 1.0 / dt),
            timemult,
            stamps,
        }
    }
}

pub(super) fn write_scale(values: &[f64], format: DatFormat) -> (f64, f64) {
    if format == DatFormat::Float32 {
        return (1.0, 0.0);
    }
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    if !(lo.is_finite() && hi.is_finite()) {
        return (1.0, 0.0);
    }
    let half = (hi - lo) / 2.0;
    let a = if half > 0.0 && half.is_finite() {
        half / format.raw_limit()
    } else {
        1.0
    };
    (a, lo + half)
}

/// A cfg field: commas and line breaks become `_`, surrounding spaces go.
fn cfg_field(s: &str) -> String {
    s.trim().replace([',', '\r', '\n'], "_")
}

pub(super) fn write_cfg(
    trace: &Trace,
    station: &str,
    format: DatFormat,
    scales: &[(f64, f64)],
    timing: &WriteTiming,
) -> String {
    let n = trace.channels.len();
    let limit = if format == DatFormat::Float32 {
        "3.4028235e38".to_string()
    } else {
        format!("{}", format.raw_limit())
    };
    let mut lines = vec![
        format!("{},gfmcheck,2013", cfg_field(station)),
        format!("{n},{n}A,0D"),
    ];
    for (i, (c, (a, b))) in trace.channels.iter().zip(scales).enumerate() {
        lines.push(format!(
            "{},{},,,{},{a:e},{b:e},0,-{limit},{limit},1,1,P",
            i + 1,
            cfg_field(&c.name),
            cfg_field(&c.unit)
        ));
    }
    // The standard has no code for an unknown frequency: 0 states none.
    lines.push(
        trace
            .meta
            .line_frequency_hz
            .map_or("0".to_string(), |f| format!("{f}")),
    );
    let samples = trace.samples();
    match timing.samp {
        Some(samp) => lines.extend(["1".to_string(), format!("{samp:e},{samples}")]),
        None => lines.extend(["0".to_string(), format!("0,{samples}")]),
    }
    lines.push("01/01/2000,00:00:00.000000".into());
    lines.push("01/01/2000,00:00:00.000000".into());
    lines.push(format.name().into());
    lines.push(format!("{:e}", timing.timemult));
    lines.extend(["0,0".to_string(), "0,0".to_string()]);
    let mut text = lines.join("\r\n");
    text.push_str("\r\n");
    text
}

pub(super) fn write_dat(
    trace: &Trace,
    format: DatFormat,
    scales: &[(f64, f64)],
    timing: &WriteTiming,
) -> Vec<u8> {
    let limit = format.raw_limit();
    let raw = |v: f64, (a, b): (f64, f64)| ((v - b) / a).round().clamp(-limit, limit);
    let mut out = Vec::new();
    for (k, stamp) in timing.stamps.iter().enumerate() {
        let values = trace
            .channels
            .iter()
            .zip(scales)
            .map(|(c, &s)| (c.values.get(k).copied().unwrap_or(0.0), s));
        let number = u32::try_from(k + 1).unwrap_or(u32::MAX);
        if format == DatFormat::Ascii {
            out.extend_from_slice(format!("{number},{stamp}").as_bytes());
            for (v, s) in values {
                out.extend_from_slice(format!(",{}", raw(v, s) as i64).as_bytes());
            }
            out.extend_from_slice(b"\r\n");
            continue;
        }
        out.extend_from_slice(&number.to_le_bytes());
        out.extend_from_slice(&stamp.to_le_bytes());
        for (v, s) in values {
            match format {
                DatFormat::Binary => out.extend_from_slice(&(raw(v, s) as i16).to_le_bytes()),
                DatFormat::Binary32 => out.extend_from_slice(&(raw(v, s) as i32).to_le_bytes()),
                _ => out.extend_from_slice(&(v as f32).to_le_bytes()),
            }
        }
    }
    out
}
