//! The metadata of a read record: the revision in words (`COMTRADE <rev> <ft>`, `(.cff)`, and
//! the trigger time when the first-sample and trigger stamps share a date), the declared sample
//! rates when time comes from them, and the warnings about the decoded channels (PS = S values
//! converted to the primary side or left secondary, odd or absent PS flags, skew, FLOAT32
//! channels with `a ≠ 1` or `b ≠ 0`).
//!
//! It changes no value and no time: each warning describes what the decoders did.

use super::cfg::{clean, list};
use super::time::seconds;
use super::{Cfg, DatFormat, Side, Src};
use crate::trace::{sanitize, TraceMeta};

pub(super) fn meta(
    src: &Src,
    cfg: &Cfg,
    names: &[String],
    kept: &[usize],
    notes: Vec<String>,
) -> TraceMeta {
    let mut revision = format!(
        "COMTRADE {} {}{}",
        cfg.rev,
        cfg.format.name(),
        if src.cff { " (.cff)" } else { "" }
    );
    if let Some(t) = trigger_offset(&cfg.start, &cfg.trigger) {
        revision.push_str(&format!(", trigger at t = {t} s"));
    }
    let mut warnings = cfg.warnings.clone();
    warnings.extend(channel_warnings(cfg, names, kept));
    warnings.extend(notes);
    let mut sample_rates_hz: Vec<f64> = Vec::new();
    if !cfg.by_stamp() {
        for r in &cfg.rates {
            if !sample_rates_hz
                .iter()
                .any(|&x| ((x - r.samp) / x).abs() < 1e-6)
            {
                sample_rates_hz.push(r.samp);
            }
        }
    }
    TraceMeta {
        revision,
        files: src.files.clone(),
        sha256: src.sha256.clone(),
        sample_rates_hz,
        warnings,
        time_name: "time".into(),
        line_frequency_hz: cfg.line_frequency_hz,
    }
}

/// Trigger time after the first sample (s, to the ns), when both stamps share a date.
fn trigger_offset(start: &str, trigger: &str) -> Option<String> {
    let seconds_of_day = |stamp: &str| {
        let (date, time) = stamp.split_once(',')?;
        let mut hms = time.split(':').map(|p| clean(p).parse::<f64>().ok());
        let (h, m, s) = (hms.next()??, hms.next()??, hms.next()??);
        Some((clean(date).to_string(), h * 3600.0 + m * 60.0 + s))
    };
    let ((d0, t0), (d1, t1)) = (seconds_of_day(start)?, seconds_of_day(trigger)?);
    let dt = t1 - t0;
    (d0 == d1 && dt.is_finite()).then(|| seconds(dt))
}

/// Warnings about the decoded channels' side, skew and FLOAT32 scaling.
fn channel_warnings(cfg: &Cfg, names: &[String], kept: &[usize]) -> Vec<String> {
    let (mut converted, mut unusable, mut odd, mut unstated, mut skewed, mut scaled) =
        (vec![], vec![], vec![], vec![], vec![], vec![]);
    for &c in kept {
        let (a, name) = (&cfg.analogs[c], sanitize(&names[c]));
        match a.side {
            Side::Primary => {}
            Side::Secondary(Some(p), Some(s)) if p > 0.0 && s > 0.0 => {
                converted.push(format!("{name} ×{p}/{s}"))
            }
            Side::Secondary(p, s) => unusable.push(format!("{name} ({p:?}/{s:?})")),
            Side::Odd(ref flag) => odd.push(format!("{name} ('{flag}')")),
            Side::Unstated => unstated.push(name.clone()),
        }
        if let Some(skew) = a.skew.filter(|&s| s != 0.0) {
            skewed.push(format!("{name} {skew} µs"));
        }
        if cfg.format == DatFormat::Float32 && (a.a != 1.0 || a.b != 0.0) {
            scaled.push(format!("{name} (a = {}, b = {})", a.a, a.b));
        }
    }
    let mut out = Vec::new();
    let mut say = |items: &[String], text: &str| {
        if !items.is_empty() {
            out.push(format!("{text}: {}", list(items)));
        }
    };
    say(
        &converted,
        "recorded on the secondary side (PS = S): values multiplied by primary/secondary to \
         report the primary side",
    );
    say(
        &unusable,
        "recorded on the secondary side (PS = S) but primary/secondary is not usable: values \
         left on the SECONDARY side",
    );
    say(
        &odd,
        "PS flag is neither P nor S: values taken as recorded (primary)",
    );
    say(
        &unstated,
        "no primary/secondary fields (1991 layout): values reported as recorded, side not \
         stated by the file",
    );
    say(&skewed, "channel skew not corrected");
    say(
        &scaled,
        "FLOAT32 channels with a ≠ 1 or b ≠ 0: a·x + b applied as the standard says (some \
         writers store engineering values and ignore a, b)",
    );
    out
}
