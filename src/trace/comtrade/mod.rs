//! IEEE C37.111 COMTRADE reader (revisions 1991, 1999 and 2013): a `.cfg` with its `.dat`, or a
//! 2013 single-file `.cff`, read into one [`Trace`] of analog channels.
//!
//! **What it does.** It parses the configuration (station line, channel counts, analog lines
//! of 10 (1991) or 13 fields, digital lines, sample-rate segments, time stamps, file type,
//! time multiplier; the 2013 time-code lines are accepted and ignored) and decodes the analog
//! channels of ASCII, BINARY (i16), BINARY32 (i32) and FLOAT32 data. Values are `a·x + b` in
//! the unit `uu`, reported on the **primary** side: a channel flagged `S` is multiplied by
//! primary/secondary, and a warning names it and the ratio. FLOAT32 samples are scaled by
//! `a·x + b` too (as the standard says), with a warning when `a ≠ 1` or `b ≠ 0` because some
//! writers store engineering values there. Time is 0 at the first sample. With `nrates ≥ 1`
//! and every `samp > 0` it comes from the rates: consecutive samples of segment *i*, and the
//! first sample of segment *i* after the last of segment *i−1*, are `1/samp_i` apart. With
//! `nrates = 0` or a `samp` of 0 it is `(timestamp − first timestamp)·timemult` µs. Written
//! timestamps are checked against the rates: a segment that starts after a pause (segmented
//! fault records) starts at its timestamp, with a warning; timestamps that disagree with the
//! rates inside a segment (other units, garbage) are ignored, with a warning. The trigger
//! time, when start and trigger fall on the same date, is noted in [`TraceMeta::revision`].
//! Text quirks are tolerated: CRLF, a missing final newline, Ctrl-Z padding, blank lines
//! between ASCII records, spaces around fields, lowercase `p`/`s`, revision years other than
//! 1991/1999/2013 (warning). Names that are not UTF-8 (cp1251, GBK …) are decoded lossily,
//! with a warning; duplicate names get ` #2`, ` #3` … appended, with a warning.
//!
//! **What it does not do.** Digital (status) channels are only counted, for the record size.
//! Channel skew is not corrected (a warning names skewed channels). `lf`, the dates, the 2013
//! time-code lines and `.inf`/`.hdr` content are not interpreted. Only the channels kept by
//! [`ReadOptions::keep`] are decoded, so a problem in another channel does not stop the read.
//!
//! **Errors, never silent repairs.** A `.dat` shorter than `endsamp` says is an error naming
//! the first incomplete record and byte. A missing-value code in a decoded channel is an error
//! naming the channel and record: a blank ASCII field, ASCII `99999` in a 1991 file or outside
//! `min..max`, `0x8000` in BINARY, `0x80000000` in BINARY32, a NaN in FLOAT32 (infinite
//! values are rejected by [`super::finish`]). An unknown file type, a cfg with fewer lines
//! than it declares, or a field that is not a number is an error naming the cfg line. Records
//! past `endsamp` are ignored with a warning. No input makes the reader panic.
//!
//! **Layout.** This file holds the public API ([`DatFormat`], [`read`], [`parse`],
//! [`parse_cff`], [`write`](fn@write)), the parsed record shared by the parts, the file pairing
//! and the flow of a read; one file per part does the rest: `cfg` (the `.cfg` parser), `cff`
//! (the `.cff` splitter), `dat` (the ASCII and binary `.dat` decoders), `time` (the time axis),
//! `meta` (revision, rates and channel warnings) and `write` (the writer).
//!
//! [`TraceMeta::revision`]: super::TraceMeta::revision

mod cff;
mod cfg;
mod dat;
mod meta;
mod time;
mod write;

use super::source::Loaded;
use super::{finish_values, Channel, InputError, InputResult, Location, ReadOptions, Trace};
use cff::split_cff;
use cfg::{kept_channels, line_error, parse_cfg, unique_names};
use dat::{decode_ascii, decode_binary};
use meta::meta;
use std::path::{Path, PathBuf};
use time::time_axis;
use write::{write_cfg, write_dat, write_scale, WriteTiming};

/// Layout of the data (`.dat`) part, the cfg's `ft` field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DatFormat {
    /// Text, one record per line: `n,timestamp,A1..An,D1..Dn`.
    Ascii,
    /// Little-endian records with 16-bit signed analog samples.
    Binary,
    /// Little-endian records with 32-bit signed analog samples (2013).
    Binary32,
    /// Little-endian records with IEEE 754 single-precision analog samples (2013).
    Float32,
}

impl DatFormat {
    const ALL: [DatFormat; 4] = [
        DatFormat::Ascii,
        DatFormat::Binary,
        DatFormat::Binary32,
        DatFormat::Float32,
    ];

    fn name(self) -> &'static str {
        match self {
            DatFormat::Ascii => "ASCII",
            DatFormat::Binary => "BINARY",
            DatFormat::Binary32 => "BINARY32",
            DatFormat::Float32 => "FLOAT32",
        }
    }

    fn from_name(s: &str) -> Option<Self> {
        Self::ALL
            .into_iter()
            .find(|f| f.name().eq_ignore_ascii_case(s))
    }

    /// Bytes per analog sample in a binary record.
    fn width(self) -> usize {
        match self {
            DatFormat::Ascii | DatFormat::Binary => 2,
            DatFormat::Binary32 | DatFormat::Float32 => 4,
        }
    }

    /// Largest raw magnitude [`write`](fn@write) uses: clear of the missing-value codes.
    fn raw_limit(self) -> f64 {
        match self {
            DatFormat::Binary32 => f64::from(i32::MAX),
            _ => f64::from(i16::MAX),
        }
    }
}

/// Reads a COMTRADE record from a file: `path` is a `.cfg` (the `.dat` beside it, same stem,
/// `.dat` or `.DAT`, is read too), a `.cff`, or a `.dat` (then the `.cfg` beside it is read).
/// `main` is the content of `path`.
pub fn read(path: &Path, main: &Loaded, opts: &ReadOptions) -> InputResult<Trace> {
    let bytes = &main.bytes[..];
    if is_cff(path, bytes) {
        let mut trace = parse_cff(&path.display().to_string(), bytes, opts)?;
        trace.meta.files = vec![path.to_path_buf()];
        trace.meta.sha256 = main.sha256.iter().cloned().collect();
        return Ok(trace);
    }
    let given_dat = has_extension(path, "dat");
    let other_path = companion(path, if given_dat { "cfg" } else { "dat" })?;
    let other = super::source::load_with(&other_path, !opts.skip_sha256)?;
    let ((cfg_path, cfg), (dat_path, dat)) = if given_dat {
        ((other_path, &other), (path.to_path_buf(), main))
    } else {
        ((path.to_path_buf(), main), (other_path, &other))
    };
    let src = Src {
        cfg: cfg_path.display().to_string(),
        dat: dat_path.display().to_string(),
        files: vec![cfg_path, dat_path],
        sha256: [cfg, dat].iter().filter_map(|f| f.sha256.clone()).collect(),
        cff: false,
    };
    decode(&src, &cfg.bytes, 1, &dat.bytes, None, opts)
}

/// Reads a COMTRADE record from the bytes of its `.cfg` and `.dat`. `file` names the `.cfg`
/// in messages; the `.dat` is named as `file` with the extension `.dat`.
pub fn parse(file: &str, cfg: &[u8], dat: &[u8], opts: &ReadOptions) -> InputResult<Trace> {
    let dat_name = Path::new(file).with_extension("dat").display().to_string();
    let src = Src {
        cfg: file.to_string(),
        dat: dat_name.clone(),
        files: vec![PathBuf::from(file), PathBuf::from(dat_name)],
        sha256: Vec::new(),
        cff: false,
    };
    decode(&src, cfg, 1, dat, None, opts)
}

/// Reads a 2013 single-file record (`.cff`): sections `--- file type: CFG ---`, `INF`, `HDR`
/// (ignored) and `DAT ASCII` or `DAT BINARY|BINARY32|FLOAT32: <bytes>`, whose binary content
/// is exactly `<bytes>` bytes after its header line.
pub fn parse_cff(file: &str, bytes: &[u8], opts: &ReadOptions) -> InputResult<Trace> {
    let parts = split_cff(file, bytes)?;
    let src = Src {
        cfg: file.to_string(),
        dat: file.to_string(),
        files: vec![PathBuf::from(file)],
        sha256: Vec::new(),
        cff: true,
    };
    let first_line = 1 + bytes
        .iter()
        .take(parts.cfg_start)
        .filter(|&&b| b == b'\n')
        .count();
    let cfg = bytes
        .get(parts.cfg_start..parts.cfg_end)
        .unwrap_or_default();
    decode(&src, cfg, first_line, parts.dat, Some(parts.dat_kind), opts)
}

/// Writes `trace` as a 2013 `.cfg` text (CRLF lines, station `station`, device `gfmcheck`)
/// and `.dat` bytes in `dat_format`, with no digital channels, all channels on the primary
/// side. Values must be finite, as in every read [`Trace`].
///
/// Scaling: FLOAT32 stores `x = v as f32` with `a = 1, b = 0` (exact for f32 values). The
/// integer formats use per channel `b = (max + min)/2`, `a = (max − min)/2 / L` with
/// `L = 32767` (ASCII, BINARY) or `2147483647` (BINARY32), `x = round((v − b)/a)`, so
/// `|a·x + b − v| ≤ a/2` (plus f64 rounding) and `x` never hits a missing-value code; a
/// constant channel has `a = 1, b = v, x = 0` (exact). Time: a uniform axis (every step
/// within 1e-6 of the mean step) is written as one rate `samp = 1/Δt`, which reads back as
/// `t_k = k/samp`; any other axis as `nrates = 0` with µs timestamps (`timemult` 1, or larger
/// when the record exceeds `u32::MAX` µs), so it is quantized to `timemult` µs. Commas and line
/// breaks in the station, names and units are written as `_`; names and units are trimmed.
pub fn write(trace: &Trace, station: &str, dat_format: DatFormat) -> (String, Vec<u8>) {
    let scales: Vec<(f64, f64)> = trace
        .channels
        .iter()
        .map(|c| write_scale(&c.values, dat_format))
        .collect();
    let timing = WriteTiming::of(&trace.time_s);
    let cfg = write_cfg(trace, station, dat_format, &scales, &timing);
    let dat = write_dat(trace, dat_format, &scales, &timing);
    (cfg, dat)
}

/// File names for messages and metadata.
struct Src {
    cfg: String,
    dat: String,
    files: Vec<PathBuf>,
    /// SHA-256 of each of `files` (empty for the byte-level entries).
    sha256: Vec<String>,
    cff: bool,
}

/// One analog channel line.
struct Analog {
    name: String,
    unit: String,
    a: f64,
    b: f64,
    skew: Option<f64>,
    range: Option<(f64, f64)>,
    side: Side,
}

/// The PS field of an analog line.
enum Side {
    Primary,
    /// Primary and secondary ratings as written.
    Secondary(Option<f64>, Option<f64>),
    /// No PS field (10–12 fields, the 1991 layout).
    Unstated,
    /// A PS field that is neither `P` nor `S`.
    Odd(String),
}

impl Analog {
    /// The factor taking recorded values to the primary side (1 when they are there or when
    /// the ratio is unusable; warnings say which).
    fn ratio(&self) -> f64 {
        match self.side {
            Side::Secondary(Some(p), Some(s)) if p > 0.0 && s > 0.0 => p / s,
            _ => 1.0,
        }
    }
}

/// One sample-rate segment as written: rate and last sample number.
struct Rate {
    samp: f64,
    end: u64,
}

/// A parsed configuration.
struct Cfg {
    rev: String,
    analogs: Vec<Analog>,
    digitals: usize,
    rates: Vec<Rate>,
    samples: u64,
    format: DatFormat,
    timemult: f64,
    start: String,
    trigger: String,
    /// The `lf` line, when it is a positive number (Hz).
    line_frequency_hz: Option<f64>,
    warnings: Vec<String>,
}

impl Cfg {
    /// True when time comes from the timestamps rather than the sample rates.
    fn by_stamp(&self) -> bool {
        self.rates.is_empty() || self.rates.iter().any(|r| r.samp == 0.0)
    }

    /// Whether raw ASCII `x` of `analog` is the missing-value code 99999: always in a 1991
    /// file, and in later ones when it lies outside the declared `min..max`.
    fn is_ascii_missing(&self, analog: &Analog, x: f64) -> bool {
        x == 99999.0
            && (self.rev == "1991"
                || analog
                    .range
                    .is_some_and(|(lo, hi)| lo <= hi && !(lo..=hi).contains(&x)))
    }
}

/// Decoded samples.
struct Decoded {
    /// Raw timestamps, one per record; `None` when some are blank or missing (allowed when
    /// time comes from the rates).
    stamps: Option<Vec<f64>>,
    columns: Vec<Vec<f64>>,
    /// Whether the decoder checked every value finite.
    values: crate::trace::Values,
    /// Warning about records past `endsamp`.
    extra: Option<String>,
}

fn decode(
    src: &Src,
    cfg_bytes: &[u8],
    first_line: usize,
    dat: &[u8],
    dat_kind: Option<(DatFormat, usize)>,
    opts: &ReadOptions,
) -> InputResult<Trace> {
    let text = String::from_utf8_lossy(cfg_bytes);
    let mut cfg = parse_cfg(&src.cfg, text.trim_start_matches('\u{feff}'), first_line)?;
    if let Some((kind, line)) = dat_kind.filter(|(kind, _)| *kind != cfg.format) {
        return Err(line_error(
            &src.cfg,
            line,
            format!(
                "the DAT section is {} but the CFG section's file type says {}",
                kind.name(),
                cfg.format.name()
            ),
            "make the CFG's ft line and the DAT section header agree",
        ));
    }
    if std::str::from_utf8(cfg_bytes).is_err() {
        cfg.warnings.push(
            "the cfg is not UTF-8 (e.g. cp1251, GBK, ISO-8859-1): names were decoded lossily \
             (undecodable bytes show as U+FFFD or stray characters); use them as listed"
                .to_string(),
        );
    }
    let names = unique_names(&cfg.analogs, &mut cfg.warnings);
    let kept = kept_channels(&src.cfg, &names, opts)?;
    let decoded = match cfg.format {
        DatFormat::Ascii => decode_ascii(src, &cfg, &names, dat, &kept)?,
        _ => decode_binary(src, &cfg, &names, dat, &kept)?,
    };
    let n = usize::try_from(cfg.samples).unwrap_or(usize::MAX);
    let (time, time_note) = time_axis(&cfg, decoded.stamps.as_deref(), n);
    let notes = [time_note, decoded.extra].into_iter().flatten().collect();
    let meta = meta(src, &cfg, &names, &kept, notes);
    let channels = kept
        .iter()
        .zip(decoded.columns)
        .map(|(&c, values)| Channel {
            name: names[c].clone(),
            unit: cfg.analogs[c].unit.clone(),
            values,
        })
        .collect();
    let place = |k| Location::Record(k + 1);
    finish_values(&src.dat, time, channels, meta, opts, place, decoded.values)
}

// ---------------------------------------------------------------------------------------------
// file pairing

fn has_extension(path: &Path, ext: &str) -> bool {
    path.extension()
        .and_then(|e| e.to_str())
        .is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

fn is_cff(path: &Path, bytes: &[u8]) -> bool {
    has_extension(path, "cff") || bytes.trim_ascii_start().starts_with(b"---")
}

/// The file beside `path` with extension `ext` or its upper case.
fn companion(path: &Path, ext: &str) -> InputResult<PathBuf> {
    let lower = path.with_extension(ext);
    let upper = path.with_extension(ext.to_ascii_uppercase());
    [lower.clone(), upper.clone()]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            InputError::new(
                &path.display().to_string(),
                None,
                format!(
                    "the companion file {} (or {}) does not exist",
                    lower.display(),
                    upper.display()
                ),
                format!(
                    "a COMTRADE record is a .cfg and a .dat with the same name in the same \
                     folder; put the .{ext} beside it (or read a single-file .cff)"
                ),
            )
        })
}
