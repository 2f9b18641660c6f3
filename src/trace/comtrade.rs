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

use super::{
    finish, sanitize, Channel, Location, ReadOptions, Trace, TraceError, TraceMeta, TraceResult,
};
use std::collections::HashSet;
use std::path::{Path, PathBuf};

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

    /// Largest raw magnitude [`write`] uses: clear of the missing-value codes.
    fn raw_limit(self) -> f64 {
        match self {
            DatFormat::Binary32 => f64::from(i32::MAX),
            _ => f64::from(i16::MAX),
        }
    }
}

/// Reads a COMTRADE record from a file: `path` is a `.cfg` (the `.dat` beside it, same stem,
/// `.dat` or `.DAT`, is read too), a `.cff`, or a `.dat` (then the `.cfg` beside it is read).
/// `bytes` are the bytes of `path`.
pub fn read(path: &Path, bytes: &[u8], opts: &ReadOptions) -> TraceResult<Trace> {
    if is_cff(path, bytes) {
        let mut trace = parse_cff(&path.display().to_string(), bytes, opts)?;
        trace.meta.files = vec![path.to_path_buf()];
        return Ok(trace);
    }
    let given_dat = has_extension(path, "dat");
    let other_path = companion(path, if given_dat { "cfg" } else { "dat" })?;
    let other = super::read_file(&other_path)?;
    let ((cfg_path, cfg), (dat_path, dat)) = if given_dat {
        ((other_path, &other[..]), (path.to_path_buf(), bytes))
    } else {
        ((path.to_path_buf(), bytes), (other_path, &other[..]))
    };
    let src = Src {
        cfg: cfg_path.display().to_string(),
        dat: dat_path.display().to_string(),
        files: vec![cfg_path, dat_path],
        cff: false,
    };
    decode(&src, cfg, 1, dat, None, opts)
}

/// Reads a COMTRADE record from the bytes of its `.cfg` and `.dat`. `file` names the `.cfg`
/// in messages; the `.dat` is named as `file` with the extension `.dat`.
pub fn parse(file: &str, cfg: &[u8], dat: &[u8], opts: &ReadOptions) -> TraceResult<Trace> {
    let dat_name = Path::new(file).with_extension("dat").display().to_string();
    let src = Src {
        cfg: file.to_string(),
        dat: dat_name.clone(),
        files: vec![PathBuf::from(file), PathBuf::from(dat_name)],
        cff: false,
    };
    decode(&src, cfg, 1, dat, None, opts)
}

/// Reads a 2013 single-file record (`.cff`): sections `--- file type: CFG ---`, `INF`, `HDR`
/// (ignored) and `DAT ASCII` or `DAT BINARY|BINARY32|FLOAT32: <bytes>`, whose binary content
/// is exactly `<bytes>` bytes after its header line.
pub fn parse_cff(file: &str, bytes: &[u8], opts: &ReadOptions) -> TraceResult<Trace> {
    let parts = split_cff(file, bytes)?;
    let src = Src {
        cfg: file.to_string(),
        dat: file.to_string(),
        files: vec![PathBuf::from(file)],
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
) -> TraceResult<Trace> {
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
    finish(&src.dat, time, channels, meta, opts, |k| {
        Location::Record(k + 1)
    })
}

// ---------------------------------------------------------------------------------------------
// .cfg

/// Numbered lines of a cfg, with errors naming where it ended.
struct Lines<'a> {
    file: &'a str,
    iter: std::str::Lines<'a>,
    /// Line number of the last line returned (1-based, in the whole file).
    no: usize,
}

impl<'a> Lines<'a> {
    fn new(file: &'a str, text: &'a str, first_line: usize) -> Self {
        Self {
            file,
            iter: text.lines(),
            no: first_line.saturating_sub(1),
        }
    }

    fn optional(&mut self) -> Option<(usize, &'a str)> {
        let line = self.iter.next()?;
        self.no += 1;
        Some((self.no, line))
    }

    fn next(&mut self, what: impl FnOnce() -> String) -> TraceResult<(usize, &'a str)> {
        let at = self.no + 1;
        self.optional().ok_or_else(|| {
            line_error(
                self.file,
                at,
                format!("the cfg ends before {}", what()),
                "the cfg is truncated or declares more channels or rates than it lists; \
                 re-export it or fix the counts (line 2, nrates)",
            )
        })
    }
}

fn parse_cfg(file: &str, text: &str, first_line: usize) -> TraceResult<Cfg> {
    let mut lines = Lines::new(file, text, first_line);
    let mut warnings = Vec::new();
    let (_, line) = lines.next(|| "the station line".into())?;
    let rev = revision(&fields(line), &mut warnings);
    let (no, line) = lines.next(|| "the channel-count line (TT,##A,##D)".into())?;
    let (na, nd) = counts(file, no, line, &mut warnings)?;
    let mut analogs = Vec::new();
    for k in 1..=na {
        let (no, line) = lines.next(|| format!("analog channel line {k} of {na}"))?;
        analogs.push(analog(file, no, line, k, na)?);
    }
    for k in 1..=nd {
        lines.next(|| format!("digital channel line {k} of {nd}"))?;
    }
    lines.next(|| "the line-frequency line (lf)".into())?;
    let (rates, samples) = rates(&mut lines)?;
    let (_, start) = lines.next(|| "the first-sample time stamp".into())?;
    let (_, trigger) = lines.next(|| "the trigger time stamp".into())?;
    let (no, line) = lines.next(|| "the file-type line (ft)".into())?;
    let format = file_type(file, no, line)?;
    let timemult = timemult(&mut lines)?;
    Ok(Cfg {
        rev,
        analogs,
        digitals: nd,
        rates,
        samples,
        format,
        timemult,
        start: clean(start).to_string(),
        trigger: clean(trigger).to_string(),
        warnings,
    })
}

/// Trims spaces, tabs and Ctrl-Z (DOS end-of-file padding).
fn clean(s: &str) -> &str {
    s.trim_matches(|c: char| c.is_whitespace() || c == '\u{1a}')
}

fn fields(line: &str) -> Vec<&str> {
    line.split(',').map(clean).collect()
}

fn line_error(file: &str, line: usize, message: String, hint: &str) -> TraceError {
    TraceError::new(file, Some(Location::Line(line)), message, hint)
}

fn finite(s: &str) -> Option<f64> {
    s.parse::<f64>().ok().filter(|v| v.is_finite())
}

/// The revision year (`1991` when absent), with a warning for unknown years.
fn revision(station: &[&str], warnings: &mut Vec<String>) -> String {
    match station.get(2).copied().filter(|s| !s.is_empty()) {
        None => "1991".to_string(),
        Some(y @ ("1991" | "1999" | "2013")) => y.to_string(),
        Some(y) => {
            let y = sanitize(y);
            warnings.push(format!(
                "revision year '{y}' is not 1991, 1999 or 2013: read with the 1999/2013 rules"
            ));
            y
        }
    }
}

fn counts(
    file: &str,
    no: usize,
    line: &str,
    warnings: &mut Vec<String>,
) -> TraceResult<(usize, usize)> {
    let f = fields(line);
    let count = |s: &str, suffix: char| {
        s.strip_suffix([suffix, suffix.to_ascii_lowercase()])
            .and_then(|n| clean(n).parse::<usize>().ok())
    };
    let (Some(tt), Some(na), Some(nd)) = (
        f.first().and_then(|s| s.parse::<usize>().ok()),
        f.get(1).and_then(|s| count(s, 'A')),
        f.get(2).and_then(|s| count(s, 'D')),
    ) else {
        return Err(line_error(
            file,
            no,
            format!("channel counts '{}' are not TT,##A,##D", sanitize(line)),
            "line 2 must read e.g. '8,4A,4D' (total, analog, digital)",
        ));
    };
    if na.checked_add(nd) != Some(tt) {
        warnings.push(format!(
            "channel total {tt} ≠ {na} analog + {nd} digital: used {na}A and {nd}D"
        ));
    }
    Ok((na, nd))
}

fn analog(file: &str, no: usize, line: &str, k: usize, na: usize) -> TraceResult<Analog> {
    let f = fields(line);
    if f.len() < 10 {
        return Err(line_error(
            file,
            no,
            format!(
                "analog channel {k} of {na}: {} field(s), an analog line needs 10 (1991) or 13 \
                 (An,ch_id,ph,ccbm,uu,a,b,skew,min,max,primary,secondary,PS)",
                f.len()
            ),
            "the cfg declares more analog channels (line 2) than it lists, or this line is \
             damaged; fix the count or the line",
        ));
    }
    let field = |i: usize| f.get(i).copied().unwrap_or("");
    let number = |i: usize, what: &str| {
        finite(field(i)).ok_or_else(|| {
            line_error(
                file,
                no,
                format!(
                    "analog channel {k} ('{}'): {what} '{}' is not a finite number",
                    sanitize(field(1)),
                    sanitize(field(i))
                ),
                "fix the multiplier/offset of this channel line",
            )
        })
    };
    Ok(Analog {
        name: field(1).to_string(),
        unit: field(4).to_string(),
        a: number(5, "multiplier a")?,
        b: number(6, "offset b")?,
        skew: finite(field(7)),
        range: finite(field(8)).zip(finite(field(9))),
        side: side(&f),
    })
}

fn side(f: &[&str]) -> Side {
    let Some(flag) = f.get(12) else {
        return Side::Unstated;
    };
    match *flag {
        "P" | "p" => Side::Primary,
        "S" | "s" => Side::Secondary(
            f.get(10).and_then(|s| finite(s)),
            f.get(11).and_then(|s| finite(s)),
        ),
        other => Side::Odd(sanitize(other)),
    }
}

/// `nrates`, then its `samp,endsamp` lines (one `0,endsamp` line when `nrates = 0`).
fn rates(lines: &mut Lines<'_>) -> TraceResult<(Vec<Rate>, u64)> {
    let file = lines.file;
    let (no, line) = lines.next(|| "the number of sample rates (nrates)".into())?;
    let nrates = clean(line).parse::<u64>().map_err(|_| {
        line_error(
            file,
            no,
            format!("nrates '{}' is not a whole number", sanitize(line)),
            "this line must hold the number of sample rates (0 when time comes from timestamps)",
        )
    })?;
    if nrates == 0 {
        let (no, line) = lines.next(|| "the '0,endsamp' line (nrates = 0)".into())?;
        return Ok((Vec::new(), rate_line(file, no, line)?.end));
    }
    let mut rates: Vec<Rate> = Vec::new();
    for i in 1..=nrates {
        let (no, line) = lines.next(|| format!("sample-rate line {i} of {nrates}"))?;
        let rate = rate_line(file, no, line)?;
        let last = rates.last().map_or(0, |r| r.end);
        if rate.end <= last {
            return Err(line_error(
                file,
                no,
                format!("endsamp {} does not exceed the previous {last}", rate.end),
                "endsamp is the number of the last sample at this rate (cumulative); fix it",
            ));
        }
        rates.push(rate);
    }
    let samples = rates.last().map_or(0, |r| r.end);
    Ok((rates, samples))
}

fn rate_line(file: &str, no: usize, line: &str) -> TraceResult<Rate> {
    let f = fields(line);
    let samp = f.first().and_then(|s| finite(s)).filter(|&s| s >= 0.0);
    let end = f.get(1).and_then(|s| {
        s.parse::<u64>().ok().or_else(|| {
            finite(s)
                .filter(|v| *v >= 0.0 && v.fract() == 0.0)
                .map(|v| v as u64)
        })
    });
    match (samp, end) {
        (Some(samp), Some(end)) => Ok(Rate { samp, end }),
        _ => Err(line_error(
            file,
            no,
            format!("sample-rate line '{}' is not samp,endsamp", sanitize(line)),
            "write the rate in Hz (≥ 0) and the last sample number, e.g. '1200,40'",
        )),
    }
}

fn file_type(file: &str, no: usize, line: &str) -> TraceResult<DatFormat> {
    DatFormat::from_name(clean(line)).ok_or_else(|| {
        line_error(
            file,
            no,
            format!("unknown data file type '{}'", sanitize(clean(line))),
            "ft must be ASCII, BINARY, BINARY32 or FLOAT32 (any case); check that the lines \
             above (rates, time stamps) are complete",
        )
    })
}

/// The optional `timemult` line (absent in 1991 files): 1 when absent or blank.
fn timemult(lines: &mut Lines<'_>) -> TraceResult<f64> {
    let file = lines.file;
    match lines.optional() {
        Some((no, line)) if !clean(line).is_empty() => {
            finite(clean(line)).filter(|&v| v > 0.0).ok_or_else(|| {
                line_error(
                    file,
                    no,
                    format!("timemult '{}' is not a positive number", sanitize(line)),
                    "the line after the file type is the timestamp multiplier (e.g. 1)",
                )
            })
        }
        _ => Ok(1.0),
    }
}

/// Channel names: `ch_id` trimmed (`A<n>` when empty), duplicates suffixed ` #2`, ` #3` ….
fn unique_names(analogs: &[Analog], warnings: &mut Vec<String>) -> Vec<String> {
    let mut used = HashSet::new();
    let mut renamed = Vec::new();
    let names = analogs
        .iter()
        .enumerate()
        .map(|(i, a)| {
            let base = if a.name.is_empty() {
                renamed.push(format!("analog {} has no name: 'A{}'", i + 1, i + 1));
                format!("A{}", i + 1)
            } else {
                a.name.clone()
            };
            let mut name = base.clone();
            let mut n = 1;
            while !used.insert(name.clone()) {
                n += 1;
                name = format!("{base} #{n}");
            }
            if n > 1 {
                renamed.push(format!(
                    "analog {} '{}' → '{}'",
                    i + 1,
                    sanitize(&base),
                    sanitize(&name)
                ));
            }
            name
        })
        .collect();
    if !renamed.is_empty() {
        warnings.push(format!("channel names made unique: {}", list(&renamed)));
    }
    names
}

/// Indices of the channels to decode; unknown `--keep` names are an error listing all names.
fn kept_channels(file: &str, names: &[String], opts: &ReadOptions) -> TraceResult<Vec<usize>> {
    let Some(keep) = &opts.keep else {
        return Ok((0..names.len()).collect());
    };
    if let Some(missing) = keep.iter().find(|k| !names.contains(k)) {
        let found: Vec<String> = names.iter().take(20).map(|n| sanitize(n)).collect();
        return Err(TraceError::new(
            file,
            Some(Location::Channel(missing.clone())),
            "channel not found",
            format!("analog channels found: {}", found.join(", ")),
        ));
    }
    Ok((0..names.len())
        .filter(|&i| keep.contains(&names[i]))
        .collect())
}

/// Up to eight items, then a count of the rest.
fn list(items: &[String]) -> String {
    let mut s = items.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
    if items.len() > 8 {
        s.push_str(&format!(" … ({} more)", items.len() - 8));
    }
    s
}

// ---------------------------------------------------------------------------------------------
// .cff

/// Where the parts of a `.cff` are.
struct CffParts<'a> {
    cfg_start: usize,
    cfg_end: usize,
    dat: &'a [u8],
    /// DAT section type and the line of its header.
    dat_kind: (DatFormat, usize),
}

/// A `--- file type: … ---` header: section name, DAT type and byte count.
struct Header {
    section: String,
    kind: Option<String>,
    bytes: Option<String>,
}

/// A `.cff` section being read, from its first byte.
enum Open {
    Cfg(usize),
    Dat(usize),
}

fn header(line: &[u8]) -> Option<Header> {
    let text = std::str::from_utf8(line).ok()?;
    let inner = clean(clean(text).strip_prefix("---")?.strip_suffix("---")?);
    let rest = inner
        .get(..10)
        .filter(|p| p.eq_ignore_ascii_case("file type:"))
        .and(inner.get(10..))?;
    let (words, bytes) = match rest.split_once(':') {
        Some((w, n)) => (w, Some(clean(n).to_string())),
        None => (rest, None),
    };
    let mut words = words.split_whitespace();
    Some(Header {
        section: words.next()?.to_ascii_uppercase(),
        kind: words.next().map(str::to_string),
        bytes,
    })
}

fn split_cff<'a>(file: &str, bytes: &'a [u8]) -> TraceResult<CffParts<'a>> {
    let mut cfg: Option<(usize, usize)> = None;
    let mut dat: Option<(&'a [u8], DatFormat, usize)> = None;
    let mut open: Option<Open> = None;
    let (mut pos, mut line_no) = (0, 0);
    while let Some(rest) = bytes.get(pos..).filter(|r| !r.is_empty()) {
        let end = rest
            .iter()
            .position(|&b| b == b'\n')
            .map_or(bytes.len(), |i| pos + i + 1);
        line_no += 1;
        let Some(h) = bytes.get(pos..end).and_then(header) else {
            pos = end;
            continue;
        };
        close_section(open.take(), pos, bytes, &mut cfg, &mut dat);
        pos = end;
        match h.section.as_str() {
            "CFG" if cfg.is_none() => open = Some(Open::Cfg(end)),
            "DAT" if dat.is_none() => {
                let kind = dat_section(file, line_no, &h)?;
                if kind == DatFormat::Ascii {
                    dat = Some((&[], kind, line_no));
                    open = Some(Open::Dat(end));
                } else {
                    let body = binary_section(file, line_no, &h, bytes, end)?;
                    dat = Some((body, kind, line_no));
                    pos = end + body.len();
                }
            }
            _ => {}
        }
    }
    close_section(open, bytes.len(), bytes, &mut cfg, &mut dat);
    match (cfg, dat) {
        (Some((cfg_start, cfg_end)), Some((dat, kind, line))) => Ok(CffParts {
            cfg_start,
            cfg_end,
            dat,
            dat_kind: (kind, line),
        }),
        (None, _) => Err(missing_section(file, "--- file type: CFG ---")),
        (_, None) => Err(missing_section(
            file,
            "--- file type: DAT ASCII ---' or '--- file type: DAT BINARY: <bytes> ---",
        )),
    }
}

/// Ends the open section at `end`: records the CFG range or the ASCII DAT bytes.
fn close_section<'a>(
    open: Option<Open>,
    end: usize,
    bytes: &'a [u8],
    cfg: &mut Option<(usize, usize)>,
    dat: &mut Option<(&'a [u8], DatFormat, usize)>,
) {
    match (open, dat.as_mut()) {
        (Some(Open::Cfg(start)), _) => *cfg = Some((start, end)),
        (Some(Open::Dat(start)), Some(d)) => d.0 = bytes.get(start..end).unwrap_or_default(),
        _ => {}
    }
}

fn dat_section(file: &str, line: usize, h: &Header) -> TraceResult<DatFormat> {
    h.kind
        .as_deref()
        .and_then(DatFormat::from_name)
        .ok_or_else(|| {
            line_error(
                file,
                line,
                format!(
                    "DAT section type '{}' is not ASCII, BINARY, BINARY32 or FLOAT32",
                    sanitize(h.kind.as_deref().unwrap_or(""))
                ),
                "the header must read e.g. '--- file type: DAT BINARY: 1234 ---'",
            )
        })
}

fn binary_section<'a>(
    file: &str,
    line: usize,
    h: &Header,
    bytes: &'a [u8],
    start: usize,
) -> TraceResult<&'a [u8]> {
    let Some(n) = h.bytes.as_deref().and_then(|n| n.parse::<usize>().ok()) else {
        return Err(line_error(
            file,
            line,
            "binary DAT section header has no byte count".to_string(),
            "the header must read e.g. '--- file type: DAT BINARY: 1234 ---'",
        ));
    };
    start
        .checked_add(n)
        .and_then(|end| bytes.get(start..end))
        .ok_or_else(|| {
            TraceError::new(
                file,
                Some(Location::Byte(bytes.len() as u64)),
                format!(
                    "the DAT section header (line {line}) announces {n} bytes from byte {start}, \
                     but the file ends after {} bytes",
                    bytes.len().saturating_sub(start)
                ),
                "the .cff is truncated; re-export it",
            )
        })
}

fn missing_section(file: &str, what: &str) -> TraceError {
    TraceError::new(
        file,
        None,
        format!("no '{what}' section"),
        "a .cff needs a CFG and a DAT section; check that this is a COMTRADE 2013 .cff",
    )
}

// ---------------------------------------------------------------------------------------------
// .dat

fn decode_ascii(
    src: &Src,
    cfg: &Cfg,
    names: &[String],
    dat: &[u8],
    kept: &[usize],
) -> TraceResult<Decoded> {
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
    fn error(&self, what: String, hint: &str) -> TraceError {
        TraceError::new(
            &self.src.dat,
            Some(Location::Record(self.k + 1)),
            format!("(line {}) {what}", self.line),
            hint,
        )
    }

    fn stamp(&self, field: &str) -> TraceResult<f64> {
        finite(field).ok_or_else(|| {
            self.error(
                format!("timestamp '{}' is blank or not a number", sanitize(field)),
                "time comes from the timestamps here (nrates = 0 or samp = 0), so every \
                 record needs one; fix the export or declare the sample rate in the cfg",
            )
        })
    }

    fn value(&self, cfg: &Cfg, c: usize, name: &str, field: &str) -> TraceResult<f64> {
        let analog = &cfg.analogs[c];
        let missing = |what: &str| {
            self.error(
                format!(
                    "channel '{}' has {what}: the sample is missing",
                    sanitize(name)
                ),
                "the recorder lost this sample; cut the trace before it or leave the channel \
                 out with --keep",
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

fn ascii_truncated(src: &Src, cfg: &Cfg, k: usize, len: usize) -> TraceError {
    TraceError::new(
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

fn decode_binary(
    src: &Src,
    cfg: &Cfg,
    names: &[String],
    dat: &[u8],
    kept: &[usize],
) -> TraceResult<Decoded> {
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
    .map_err(|(k, j)| binary_missing(src, cfg, &names[kept[j]], k, k * rec + cols[j].off))?;
    let stamps = match binary_stamps(src, body, rec) {
        Ok(s) => Some(s),
        Err(e) if cfg.by_stamp() => return Err(e),
        Err(_) => None,
    };
    let extra = dat.len() - body.len();
    Ok(Decoded {
        stamps,
        columns,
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
/// stays NaN), which is reported as the 0-based record and the index in `cols`. The data is
/// walked in blocks that stay in cache, channel by channel within a block, so each output
/// column is written sequentially.
fn columns<const W: usize>(
    body: &[u8],
    rec: usize,
    cols: &[Col],
    raw: impl Fn([u8; W]) -> f64,
) -> Result<Vec<Vec<f64>>, (usize, usize)> {
    const BLOCK_BYTES: usize = 1 << 16;
    let per_block = (BLOCK_BYTES / rec).max(1);
    let n = body.len() / rec;
    let mut out: Vec<Vec<f64>> = cols.iter().map(|_| Vec::with_capacity(n)).collect();
    for (b, block) in body.chunks(per_block * rec).enumerate() {
        for (j, (col, c)) in out.iter_mut().zip(cols).enumerate() {
            let start = col.len();
            col.extend(block.chunks_exact(rec).map(|r| {
                let x = r
                    .get(c.off..c.off + W)
                    .and_then(|b| <[u8; W]>::try_from(b).ok())
                    .map_or(f64::NAN, &raw);
                (c.a * x + c.b) * c.ratio
            }));
            if let Some(i) = col
                .get(start..)
                .and_then(|s| s.iter().position(|v| v.is_nan()))
            {
                return Err((b * per_block + i, j));
            }
        }
    }
    Ok(out)
}

/// The u32 timestamps of the records; the missing-value code 0xFFFFFFFF is an error.
fn binary_stamps(src: &Src, body: &[u8], rec: usize) -> TraceResult<Vec<f64>> {
    body.chunks_exact(rec)
        .enumerate()
        .map(|(k, r)| {
            r.get(4..8)
                .and_then(|b| <[u8; 4]>::try_from(b).ok())
                .map(u32::from_le_bytes)
                .filter(|&t| t != u32::MAX)
                .map(f64::from)
                .ok_or_else(|| {
                    TraceError::new(
                        &src.dat,
                        Some(Location::Record(k + 1)),
                        format!(
                            "timestamp is the missing-value code 0xFFFFFFFF (byte {})",
                            k * rec + 4
                        ),
                        "time comes from the timestamps here (nrates = 0 or samp = 0); fix the \
                         export or declare the sample rate in the cfg",
                    )
                })
        })
        .collect()
}

fn binary_truncated(src: &Src, cfg: &Cfg, rec: usize, len: usize) -> TraceError {
    let whole = len / rec;
    TraceError::new(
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

fn binary_missing(src: &Src, cfg: &Cfg, name: &str, k: usize, byte: usize) -> TraceError {
    let what = match cfg.format {
        DatFormat::Binary => "the missing-value code 0x8000",
        DatFormat::Binary32 => "the missing-value code 0x80000000",
        _ => "a NaN (not-a-number) sample",
    };
    TraceError::new(
        &src.dat,
        Some(Location::Record(k + 1)),
        format!(
            "channel '{}' has {what} at byte {byte}: the sample is missing",
            sanitize(name)
        ),
        "the recorder lost this sample; cut the trace before it or leave the channel out with \
         --keep",
    )
}

// ---------------------------------------------------------------------------------------------
// time

/// The time axis (s) of `n` samples, and a warning when the timestamps changed it or were
/// ignored. By timestamps (`nrates = 0` or `samp = 0`): `(stamp − first)·timemult` µs. By
/// rates: see [`rate_time`]; timestamps that are all equal are taken as not written.
fn time_axis(cfg: &Cfg, stamps: Option<&[f64]>, n: usize) -> (Vec<f64>, Option<String>) {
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
    let mut time: Vec<f64> = Vec::with_capacity(n);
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
fn seconds(t: f64) -> String {
    let s = format!("{t:.9}");
    s.trim_end_matches('0').trim_end_matches('.').to_string()
}

// ---------------------------------------------------------------------------------------------
// metadata

fn meta(src: &Src, cfg: &Cfg, names: &[String], kept: &[usize], notes: Vec<String>) -> TraceMeta {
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
        sample_rates_hz,
        warnings,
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
fn companion(path: &Path, ext: &str) -> TraceResult<PathBuf> {
    let lower = path.with_extension(ext);
    let upper = path.with_extension(ext.to_ascii_uppercase());
    [lower.clone(), upper.clone()]
        .into_iter()
        .find(|p| p.is_file())
        .ok_or_else(|| {
            TraceError::new(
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

// ---------------------------------------------------------------------------------------------
// writer

/// How [`write`] encodes time.
struct WriteTiming {
    /// One sample rate when the axis is uniform.
    samp: Option<f64>,
    timemult: f64,
    stamps: Vec<u32>,
}

impl WriteTiming {
    fn of(time: &[f64]) -> Self {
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

fn write_scale(values: &[f64], format: DatFormat) -> (f64, f64) {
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

fn write_cfg(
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
    lines.push("50".into());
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

fn write_dat(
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
