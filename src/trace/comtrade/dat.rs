//! The `.dat` decoders: ASCII records (one line `n,timestamp,A1..An,D1..Dn` each, blank lines
//! between them tolerated) and little-endian binary records (u32 sample number, u32 timestamp,
//! analog samples as i16 BINARY, i32 BINARY32 or f32 FLOAT32, then the 16-bit digital words).
//! Only the kept channels are decoded, as `(a·x + b)·ratio`, i.e. on the primary side.
//!
//! A missing-value code in a decoded channel (a blank ASCII field, ASCII `99999` in a 1991 file
//! or outside `min..max`, `0x8000` in BINARY, `0x80000000` in BINARY32, a NaN in FLOAT32) and a
//! `.dat` shorter than `endsamp` are errors naming the record; a blank or missing-code timestamp
//! is one only when time comes from the timestamps. Records past `endsamp` are ignored with a
//! note. It does not decode digital channels or build the time axis (the raw timestamps go to
//! `time`).

use super::cfg::{clean, finite};
use super::{Cfg, DatFormat, Decoded, Src};
use crate::trace::buffer::column;
use crate::trace::Values;
use crate::trace::{sanitize, InputError, InputResult, Location};
use rayon::prelude::*;

pub(super) fn decode_ascii(
    src: &Src,
    cfg: &Cfg,
    names: &[String],
    dat: &[u8],
    kept: &[usize],
) -> InputResult<Decoded> {
    let text = String::from_utf8_lossy(dat);
    let need = usize::try_from(cfg.samples).unwrap_or(usize::MAX);
    let width = 2 + cfg.analogs.len() + cfg.digitals;
    // Each field takes at least 2 bytes (digit and comma): bounds the preallocation.
    let cap = need.min(dat.len() / (2 * width) + 1);
    let mut columns: Vec<Vec<f64>> = kept.iter().map(|_| Vec::with_capacity(cap)).collect();
    let mut stamps = Some(Vec::with_capacity(cap));
    let mut records = text
        .lines()
        .enumerate()
        .filter(|(_, l)| !clean(l).is_empty());
    let mut fields: Vec<&str> = Vec::with_capacity(width);
    for k in 0..need {
        let Some((i, line)) = records.next() else {
            return Err(ascii_truncated(src, cfg, k, dat.len()));
        };
        let at = AsciiAt {
            src,
            k,
            line: i + 1,
        };
        fields.clear();
        fields.extend(line.split(',').map(clean));
        if fields.len() < width || fields.iter().skip(width).any(|f| !f.is_empty()) {
            return Err(at.error(
                format!(
                    "{} fields; the cfg declares {width} (sample number, timestamp, {} analog, \
                     {} digital)",
                    fields.len(),
                    cfg.analogs.len(),
                    cfg.digitals
                ),
                "the .dat does not match the cfg's channel counts; re-export the pair",
            ));
        }
        if let Some(s) = stamps.as_mut() {
            match at.stamp(fields.get(1).copied().unwrap_or("")) {
                Ok(t) => s.push(t),
                Err(e) if cfg.by_stamp() => return Err(e),
                Err(_) => stamps = None,
            }
        }
        for (col, &c) in columns.iter_mut().zip(kept) {
            let raw = fields.get(2 + c).copied().unwrap_or("");
            col.push(at.value(cfg, c, &names[c], raw)?);
        }
    }
    let extra = records.count();
    Ok(Decoded {
        stamps,
        columns,
        values: Values::Unchecked,
        extra: (extra > 0).then(|| {
            format!(
                "{extra} record line(s) past endsamp {need} in the .dat ignored (the cfg declares \
                 {need} samples)"
            )
        }),
    })
}

/// Record `k` (0-based) at text line `line` of an ASCII `.dat`.
struct AsciiAt<'a> {
    src: &'a Src,
    k: usize,
    line: usize,
}

impl AsciiAt<'_> {
    fn error(&self, what: String, hint: &str) -> InputError {
        InputError::new(
            &self.src.dat,
            Some(Location::Record(self.k + 1)),
            format!("(line {}) {what}", self.line),
            hint,
        )
    }

    fn stamp(&self, field: &str) -> InputResult<f64> {
        finite(field).ok_or_else(|| {
            self.error(
                format!("timestamp '{}' is blank or not a number", sanitize(field)),
                "time comes from the timestamps here (nrates = 0 or samp = 0), so every \
                 record needs one; fix the export or declare the sample rate in the cfg",
            )
        })
    }

    fn value(&self, cfg: &Cfg, c: usize, name: &str, field: &str) -> InputResult<f64> {
        let analog = &cfg.analogs[c];
        let missing = |what: &str| {
            self.error(
                format!(
                    "channel '{}' has {what}: the sample is missing",
                    sanitize(name)
                ),
                "the recorder lost this sample; cut the trace before it or leave the channel \
                 out with `keep`",
            )
        };
        if field.is_empty() {
            return Err(missing("a blank field"));
        }
        let Some(x) = finite(field) else {
            return Err(self.error(
                format!(
                    "channel '{}' value '{}' is not a number",
                    sanitize(name),
                    sanitize(field)
                ),
                "the .dat is damaged or does not match the cfg; re-export it",
            ));
        };
        if cfg.is_ascii_missing(analog, x) {
            return Err(missing("the missing-value code 99999"));
        }
        Ok((analog.a * x + analog.b) * analog.ratio())
    }
}

fn ascii_truncated(src: &Src, cfg: &Cfg, k: usize, len: usize) -> InputError {
    InputError::new(
        &src.dat,
        Some(Location::Record(k + 1)),
        format!(
            "the .dat ends (byte {len}) after {k} record(s); the cfg declares {} (endsamp)",
            cfg.samples
        ),
        "the .dat is truncated or the cfg's endsamp is wrong; re-export the recording",
    )
}

/// A decoded channel in a binary record: byte offset and scaling.
struct Col {
    off: usize,
    a: f64,
    b: f64,
    ratio: f64,
}

pub(super) fn decode_binary(
    src: &Src,
    cfg: &Cfg,
    names: &[String],
    dat: &[u8],
    kept: &[usize],
) -> InputResult<Decoded> {
    let w = cfg.format.width();
    let rec = 8 + cfg.analogs.len() * w + 2 * cfg.digitals.div_ceil(16);
    let need = usize::try_from(cfg.samples).unwrap_or(usize::MAX);
    let body = need
        .checked_mul(rec)
        .and_then(|n| dat.get(..n))
        .ok_or_else(|| binary_truncated(src, cfg, rec, dat.len()))?;
    let cols: Vec<Col> = kept
        .iter()
        .map(|&c| {
            let a = &cfg.analogs[c];
            Col {
                off: 8 + c * w,
                a: a.a,
                b: a.b,
                ratio: a.ratio(),
            }
        })
        .collect();
    let columns = match cfg.format {
        DatFormat::Binary => columns(body, rec, &cols, |b: [u8; 2]| {
            let x = i16::from_le_bytes(b);
            if x == i16::MIN {
                f64::NAN
            } else {
                f64::from(x)
            }
        }),
        DatFormat::Binary32 => columns(body, rec, &cols, |b: [u8; 4]| {
            let x = i32::from_le_bytes(b);
            if x == i32::MIN {
                f64::NAN
            } else {
                f64::from(x)
            }
        }),
        _ => columns(body, rec, &cols, |b: [u8; 4]| {
            f64::from(f32::from_le_bytes(b))
        }),
    }
    .map_err(|(k, j, v)| {
        let (name, byte) = (&names[kept[j]], k * rec + cols[j].off);
        if v.is_nan() {
            binary_missing(src, cfg, name, k, byte)
        } else {
            binary_infinite(src, &cfg.analogs[kept[j]], name, (k, byte), v)
        }
    })?;
    let stamps = match binary_stamps(src, body, rec) {
        Ok(s) => Some(s),
        Err(e) if cfg.by_stamp() => return Err(e),
        Err(_) => None,
    };
    let extra = dat.len() - body.len();
    Ok(Decoded {
        stamps,
        columns,
        values: Values::Finite,
        extra: (extra > 0).then(|| {
            format!(
                "{extra} byte(s) past endsamp {need} in the .dat ignored ({} whole record(s) of \
                 {rec} bytes{})",
                extra / rec,
                if !extra.is_multiple_of(rec) {
                    " and a partial one"
                } else {
                    ""
                }
            )
        }),
    })
}

/// Decodes the kept channels; `raw` returns NaN for a missing-value code (and FLOAT32 NaN
/// stays NaN). The first value that is not finite is reported as the 0-based record, the
/// index in `cols` and the value (the first in file order, blocks before channels). The channels are split into one group per thread
/// (rayon); each group walks the data in blocks that stay in cache, channel by channel within
/// a block, so each output column is written sequentially.
fn columns<const W: usize>(
    body: &[u8],
    rec: usize,
    cols: &[Col],
    raw: impl Fn([u8; W]) -> f64 + Sync,
) -> Decode {
    let per_block = (DECODE_BLOCK_BYTES / rec).max(1);
    let threads = rayon::current_num_threads().max(1);
    let group = cols.len().div_ceil(threads).max(1);
    let groups: Vec<Decode> = cols
        .par_chunks(group)
        .enumerate()
        .map(|(g, part)| {
            decode_group(body, rec, per_block, part, &raw)
                .map_err(|(k, j, v)| (k, g * group + j, v))
        })
        .collect();
    let mut out = Vec::with_capacity(cols.len());
    let mut first: Option<(usize, usize, f64)> = None;
    for result in groups {
        match result {
            Ok(part) => out.extend(part),
            Err((k, j, v)) => {
                let key = |k: usize, j: usize| (k / per_block, j);
                if first.is_none_or(|f| key(k, j) < key(f.0, f.1)) {
                    first = Some((k, j, v));
                }
            }
        }
    }
    first.map_or(Ok(out), Err)
}

/// Decoded columns, or the first value that is not finite as `(record, column index,
/// value)`: NaN for a missing-value code, ±inf for an infinite FLOAT32 sample or a scale
/// that overflows.
type Decode = Result<Vec<Vec<f64>>, (usize, usize, f64)>;

/// Bytes of records decoded at a time by one thread (stays in its L2 cache).
const DECODE_BLOCK_BYTES: usize = 1 << 16;

/// The columns `cols` of every record, block by block, each block checked for values that
/// are not finite while it is in cache (so the trace's final checks need not read the columns
/// again); the first such value as `(record, index in cols, value)`.
fn decode_group<const W: usize>(
    body: &[u8],
    rec: usize,
    per_block: usize,
    cols: &[Col],
    raw: &impl Fn([u8; W]) -> f64,
) -> Decode {
    let n = body.len() / rec;
    let mut out: Vec<Vec<f64>> = cols.iter().map(|_| column(n)).collect();
    for (b, block) in body.chunks(per_block * rec).enumerate() {
        for (j, (col, c)) in out.iter_mut().zip(cols).enumerate() {
            let start = col.len();
            col.extend(block.chunks_exact(rec).map(|r| {
                let x = r
                    .get(c.off..c.off + W)
                    .and_then(|b| <[u8; W]>::try_from(b).ok())
                    .map_or(f64::NAN, raw);
                (c.a * x + c.b) * c.ratio
            }));
            if let Some(i) = col[start..].iter().position(|v| !v.is_finite()) {
                return Err((b * per_block + i, j, col[start + i]));
            }
        }
    }
    Ok(out)
}

/// The u32 timestamps of the records; the missing-value code 0xFFFFFFFF is an error.
fn binary_stamps(src: &Src, body: &[u8], rec: usize) -> InputResult<Vec<f64>> {
    let mut out = column(body.len() / rec);
    for (k, r) in body.chunks_exact(rec).enumerate() {
        let stamp = r
            .get(4..8)
            .and_then(|b| <[u8; 4]>::try_from(b).ok())
            .map(u32::from_le_bytes)
            .filter(|&t| t != u32::MAX)
            .ok_or_else(|| {
                InputError::new(
                    &src.dat,
                    Some(Location::Record(k + 1)),
                    format!(
                        "timestamp is the missing-value code 0xFFFFFFFF (byte {})",
                        k * rec + 4
                    ),
                    "time comes from the timestamps here (nrates = 0 or samp = 0); fix the \
                     export or declare the sample rate in the cfg",
                )
            })?;
        out.push(f64::from(stamp));
    }
    Ok(out)
}

fn binary_truncated(src: &Src, cfg: &Cfg, rec: usize, len: usize) -> InputError {
    let whole = len / rec;
    InputError::new(
        &src.dat,
        Some(Location::Record(whole + 1)),
        format!(
            "record {} (from byte {}) is incomplete: the .dat ends at byte {len} after {whole} \
             whole record(s) of {rec} bytes; the cfg declares {} (endsamp)",
            whole + 1,
            whole * rec,
            cfg.samples
        ),
        format!(
            "the .dat is truncated, or the cfg does not describe it (a {} record is 8 + {}×{} \
             analog + 2×{} digital-word bytes); re-export the recording",
            cfg.format.name(),
            cfg.analogs.len(),
            cfg.format.width(),
            cfg.digitals.div_ceil(16)
        ),
    )
}

fn binary_infinite(
    src: &Src,
    analog: &super::Analog,
    name: &str,
    (k, byte): (usize, usize),
    v: f64,
) -> InputError {
    InputError::new(
        &src.dat,
        Some(Location::Record(k + 1)),
        format!(
            "channel '{}' decodes to {v} at byte {byte} (the sample is infinite, or the cfg's \
             scale a = {}, b = {} overflows it)",
            sanitize(name),
            analog.a,
            analog.b
        ),
        "fix the channel's a and b in the cfg, or cut the trace before this record",
    )
}

fn binary_missing(src: &Src, cfg: &Cfg, name: &str, k: usize, byte: usize) -> InputError {
    let what = match cfg.format {
        DatFormat::Binary => "the missing-value code 0x8000",
        DatFormat::Binary32 => "the missing-value code 0x80000000",
        _ => "a NaN (not-a-number) sample",
    };
    InputError::new(
        &src.dat,
        Some(Location::Record(k + 1)),
        format!(
            "channel '{}' has {what} at byte {byte}: the sample is missing",
            sanitize(name)
        ),
        "the recorder lost this sample; cut the trace before it or leave the channel out with \
         `keep`",
    )
}
