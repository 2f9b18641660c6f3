//! Trace ingestion: vendor EMT results in any supported format, read into one [`Trace`].
//!
//! A `Trace` is a strictly increasing time axis in seconds plus named channels (values in the
//! unit the file states), with metadata saying what was read and what was odd about it. One
//! module per format produces it: [`delimited`] (generic CSV, PowerFactory, PSCAD graph export),
//! [`pscad`] (`.inf` + `.out` sets), [`comtrade`] (C37.111 1991/1999/2013, `.cfg`+`.dat` or
//! `.cff`) and [`mcap`] (JSON and protobuf messages). Every reader has a byte-level entry
//! point (`parse…`) used by the file-level [`read`] and by the fuzz targets.
//!
//! This module does not interpret channels (which one is P_poi, in which unit): that is
//! [`crate::mapping`]. Inputs are opened read-only and never modified; a reader returns a
//! [`InputError`] naming the file, the place (line, record, byte or channel) and the fix, and
//! never a shortened or silently repaired trace.

mod buffer;
pub mod comtrade;
pub mod delimited;
pub mod mcap;
pub mod names;
mod number;
pub mod pscad;
mod rows;
pub mod save;
pub mod source;

use crate::error::{sanitize, InputError, InputResult, Location};
use serde::{Deserialize, Serialize};
use std::path::{Path, PathBuf};

/// A time series of named channels read from one test result.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Trace {
    /// Time (s), strictly increasing.
    pub time_s: Vec<f64>,
    /// Channels, each with one value per time sample.
    pub channels: Vec<Channel>,
    /// What was read.
    pub meta: TraceMeta,
}

/// One named channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Channel {
    /// Name as the file spells it (PSCAD: `Group:Desc`; MCAP: `/topic.field`).
    pub name: String,
    /// Unit as the file states it (may be empty).
    pub unit: String,
    /// Values, one per time sample, in `unit`.
    #[serde(skip)]
    pub values: Vec<f64>,
}

/// Supported input formats.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[cfg_attr(feature = "cli", derive(clap::ValueEnum))]
#[serde(rename_all = "snake_case")]
pub enum Format {
    /// Delimited text (generic, PowerFactory, PSCAD graph export).
    Csv,
    /// PSCAD legacy `.inf` + `.out` set.
    Pscad,
    /// IEEE C37.111 COMTRADE (`.cfg` + `.dat`, or `.cff`).
    Comtrade,
    /// MCAP container (JSON or protobuf messages).
    Mcap,
}

/// Metadata of a read trace.
#[derive(Debug, Clone, PartialEq, Default, Serialize)]
pub struct TraceMeta {
    /// Format and revision in words, e.g. `COMTRADE 1999 BINARY` or `CSV (';', decimal comma)`.
    pub revision: String,
    /// Every file that was read, in order (empty for the byte-level `parse…` entries).
    pub files: Vec<PathBuf>,
    /// SHA-256 (lowercase hex) of each of `files`, of exactly the bytes that were parsed.
    #[serde(skip)]
    pub sha256: Vec<String>,
    /// Declared sample rates (Hz) where the format declares them; otherwise measured from the
    /// time axis (distinct rates, rounded to 1e-6 relative).
    pub sample_rates_hz: Vec<f64>,
    /// Oddities that did not prevent reading (each says what was done about it).
    pub warnings: Vec<String>,
    /// Name of the time axis as the file spells it (a CSV's time column, MCAP's time field;
    /// `time` for PSCAD and COMTRADE, whose time axis is no named channel): `time=<it>`
    /// maps the reader's own axis.
    pub time_name: String,
    /// The nominal line frequency the file states (COMTRADE's `lf`), when it states a
    /// positive one; `check` warns when it is not the declared f_nom.
    pub line_frequency_hz: Option<f64>,
}

/// What to read.
#[derive(Debug, Clone, Default)]
pub struct ReadOptions {
    /// Force a format instead of detecting it from extension and magic bytes.
    pub format: Option<Format>,
    /// Keep only these channels (by name); `None` keeps all. Unknown names are an error.
    pub keep: Option<Vec<String>>,
    /// MCAP: the message field holding simulation time (s); `None` uses `log_time`.
    pub mcap_time_field: Option<String>,
    /// On repeated time stamps keep the last sample instead of failing.
    pub dedupe_time: bool,
    /// Do not hash the files read ([`TraceMeta::sha256`] is then empty): for a caller that
    /// reports no hash (`inspect`). Default `false`: every file read is hashed.
    pub skip_sha256: bool,
}

/// Detects the format of `path` from its extension, then its first bytes.
pub fn detect(path: &Path, head: &[u8]) -> InputResult<Format> {
    let file = path.display().to_string();
    if head.starts_with(b"\x89MCAP") {
        return Ok(Format::Mcap);
    }
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .unwrap_or("")
        .to_ascii_lowercase();
    match ext.as_str() {
        "mcap" => Err(InputError::new(&file, Some(Location::Byte(0)), "extension .mcap but no MCAP magic (\\x89MCAP0)", "the file is not MCAP or is damaged; re-export it")),
        "cfg" | "cff" | "dat" => Ok(Format::Comtrade),
        "inf" | "out" => Ok(Format::Pscad),
        "csv" | "txt" | "tsv" => Ok(Format::Csv),
        "psout" => Err(InputError::new(&file, None, "PSCAD .psout is a closed binary format", "convert it with PSCAD's PSOUT Reader to .inf/.out, or export CSV (e.g. with mhi-psout on Windows)")),
        _ if looks_textual(head) => Ok(Format::Csv),
        _ => Err(InputError::new(&file, Some(Location::Byte(0)), "unknown format: no known extension and binary content", "name the file .csv/.inf/.cfg/.cff/.mcap or pass `input_format`")),
    }
}

fn looks_textual(head: &[u8]) -> bool {
    !head.is_empty()
        && head
            .iter()
            .take(4096)
            .all(|&b| b >= 0x20 || b == b'\n' || b == b'\r' || b == b'\t')
}

/// Reads a trace from `path` (for PSCAD the `.inf` or any of its `.out`; for COMTRADE the
/// `.cfg` or `.cff`). CSV, PSCAD and MCAP are streamed, so only the kept channels stay in
/// memory.
/// Every file read is listed in [`TraceMeta::files`] with the SHA-256 of the bytes parsed
/// ([`TraceMeta::sha256`], unless [`ReadOptions::skip_sha256`]); `path` itself is opened once
/// (see [`source`]).
pub fn read(path: &Path, opts: &ReadOptions) -> InputResult<Trace> {
    let file = path.display().to_string();
    let mut stream = source::Stream::open_with(path, !opts.skip_sha256)?;
    let format = match opts.format {
        Some(f) => f,
        None => detect(path, stream.head()?)?,
    };
    Ok(match format {
        Format::Csv => {
            let len = stream.len;
            let t = delimited::parse(&file, &mut stream.reader, len, opts)?;
            let sha = stream.finish()?;
            with_files(t, vec![(path.to_path_buf(), sha)])
        }
        Format::Pscad => pscad::read(path, stream, opts)?,
        Format::Comtrade => comtrade::read(path, &stream.into_loaded()?, opts)?,
        Format::Mcap => {
            let len = stream.len;
            let t = mcap::read(&file, &mut stream.reader, len, opts)?;
            let sha = stream.finish()?;
            with_files(t, vec![(path.to_path_buf(), sha)])
        }
    })
}

/// `trace` with `files` (path, SHA-256 if hashed) as the files read.
fn with_files(mut trace: Trace, files: Vec<(PathBuf, Option<String>)>) -> Trace {
    trace.meta.sha256 = files.iter().filter_map(|(_, h)| h.clone()).collect();
    trace.meta.files = files.into_iter().map(|(p, _)| p).collect();
    trace
}

/// The files beside `trace` that belong to it, whether a read opens them or not (`--keep`
/// may skip a PSCAD `.out`): PSCAD's `<stem>_NN.out`, COMTRADE's `<stem>.cfg/.dat/.hdr/.inf/
/// .cff`. Outputs must not be written there.
pub fn companion_paths(trace: &Path) -> Vec<PathBuf> {
    let (Some(stem), Some(dir)) = (trace.file_stem().and_then(|s| s.to_str()), trace.parent())
    else {
        return Vec::new();
    };
    let dir = if dir.as_os_str().is_empty() {
        Path::new(".")
    } else {
        dir
    };
    let belongs = |name: &str| {
        let lower = name.to_ascii_lowercase();
        let Some((base, ext)) = lower.rsplit_once('.') else {
            return false;
        };
        let stem = stem.to_ascii_lowercase();
        let pscad = ext == "out"
            && base
                .strip_prefix(&stem)
                .and_then(|r| r.strip_prefix('_'))
                .is_some_and(|n| !n.is_empty() && n.bytes().all(|b| b.is_ascii_digit()));
        let comtrade = base == stem && ["cfg", "dat", "hdr", "inf", "cff"].contains(&ext);
        pscad || comtrade
    };
    std::fs::read_dir(dir)
        .map(|entries| {
            entries
                .flatten()
                .filter(|e| e.file_name().to_str().is_some_and(belongs))
                .map(|e| dir.join(e.file_name()))
                .collect()
        })
        .unwrap_or_default()
}

/// Reads a whole file, read-only, with an error naming it (see [`source::load`]).
pub fn read_file(path: &Path) -> InputResult<Vec<u8>> {
    Ok(source::load(path)?.bytes)
}

impl Trace {
    /// A trace from a time axis and `(name, unit, values)` columns, with empty metadata
    /// (synthetic traces and the writers' inputs). Not validated: readers go through `finish`.
    pub fn from_columns(
        time_s: Vec<f64>,
        columns: impl IntoIterator<Item = (String, String, Vec<f64>)>,
    ) -> Self {
        let channels = columns
            .into_iter()
            .map(|(name, unit, values)| Channel { name, unit, values })
            .collect();
        Self {
            time_s,
            channels,
            meta: TraceMeta::default(),
        }
    }

    /// The first 30 channel names, escaped and comma-separated, for error hints.
    pub fn channel_list(&self) -> String {
        self.channels
            .iter()
            .take(30)
            .map(|c| sanitize(&c.name))
            .collect::<Vec<_>>()
            .join(", ")
    }

    /// The channel named `name`.
    pub fn channel(&self, name: &str) -> Option<&Channel> {
        self.channels.iter().find(|c| c.name == name)
    }

    /// Number of samples.
    pub fn samples(&self) -> usize {
        self.time_s.len()
    }
}

/// Final checks every reader applies: at least two samples, equal lengths, finite values,
/// strictly increasing time (or keep-last on exact repeats with `dedupe`), then channel
/// selection. `place(k)` turns a 0-based sample index into a location for messages.
pub fn finish(
    file: &str,
    time_s: Vec<f64>,
    channels: Vec<Channel>,
    meta: TraceMeta,
    opts: &ReadOptions,
    place: impl Fn(usize) -> Location,
) -> InputResult<Trace> {
    finish_values(file, time_s, channels, meta, opts, place, Values::Unchecked)
}

/// What a reader already knows of its channel values.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) enum Values {
    /// Not checked: [`finish`] scans them for NaN and infinities.
    Unchecked,
    /// Every value is finite (checked as it was decoded, while in cache).
    Finite,
}

/// [`finish`], told what the reader already checked.
pub(crate) fn finish_values(
    file: &str,
    mut time_s: Vec<f64>,
    mut channels: Vec<Channel>,
    mut meta: TraceMeta,
    opts: &ReadOptions,
    place: impl Fn(usize) -> Location,
    values: Values,
) -> InputResult<Trace> {
    if time_s.len() < 2 {
        return Err(InputError::new(
            file,
            None,
            format!("{} sample(s): a trace needs at least two", time_s.len()),
            "check that the export contains data rows",
        ));
    }
    // The finiteness scan reads every value once more: one channel per thread.
    let non_finite: Vec<Option<usize>> = {
        use rayon::prelude::*;
        channels
            .par_iter()
            .map(|c| match values {
                Values::Unchecked => c.values.iter().position(|v| !v.is_finite()),
                Values::Finite => None,
            })
            .collect()
    };
    for (c, non_finite) in channels.iter().zip(non_finite) {
        if c.values.len() != time_s.len() {
            return Err(InputError::new(
                file,
                Some(Location::Channel(c.name.clone())),
                format!(
                    "{} values for {} time samples",
                    c.values.len(),
                    time_s.len()
                ),
                "the file is truncated or its columns are misaligned; re-export it",
            ));
        }
        if let Some(k) = non_finite {
            return Err(InputError::new(
                file,
                Some(place(k)),
                format!(
                    "channel '{}' is {} at t = {} s",
                    sanitize(&c.name),
                    c.values[k],
                    time_s[k]
                ),
                "the export holds NaN/inf or blank values; fix the source or cut the trace",
            ));
        }
    }
    if let Some(k) = time_s.iter().position(|v| !v.is_finite()) {
        return Err(InputError::new(
            file,
            Some(place(k)),
            format!("time is {}", time_s[k]),
            "every sample needs a finite time",
        ));
    }
    let mut drop = Vec::new();
    for k in 1..time_s.len() {
        let (a, b) = (time_s[k - 1], time_s[k]);
        if b > a {
            continue;
        }
        if b == a && opts.dedupe_time {
            drop.push(k - 1);
            continue;
        }
        let what = if b == a { "repeats" } else { "goes backwards" };
        return Err(InputError::new(
            file,
            Some(place(k)),
            format!("time {what}: {b} s after {a} s"),
            if b == a {
                "pass `dedupe_time` to keep the last of repeated samples, or fix the export"
            } else {
                "time must be strictly increasing; split the file or fix the export"
            },
        ));
    }
    if !drop.is_empty() {
        meta.warnings.push(format!(
            "{} repeated time stamp(s): kept the last sample of each (--dedupe-time)",
            drop.len()
        ));
        let keep = |k: &usize| drop.binary_search(k).is_err();
        time_s = (0..time_s.len()).filter(keep).map(|k| time_s[k]).collect();
        for c in &mut channels {
            c.values = (0..c.values.len())
                .filter(keep)
                .map(|k| c.values[k])
                .collect();
        }
    }
    if time_s.len() < 2 {
        return Err(InputError::new(
            file,
            None,
            format!(
                "{} distinct time stamp(s) after keeping the last of repeated ones: a trace needs at least two",
                time_s.len()
            ),
            "check that the export contains data rows with distinct times",
        ));
    }
    if let Some(keep) = resolve_keep(file, opts, channels.iter().map(|c| c.name.as_str()))? {
        channels.retain(|c| keep.contains(c.name.as_str()));
    }
    if meta.sample_rates_hz.is_empty() {
        meta.sample_rates_hz = measured_rates(&time_s);
    }
    if meta.time_name.is_empty() {
        meta.time_name = "time".into();
    }
    Ok(Trace {
        time_s,
        channels,
        meta,
    })
}

/// The full names of the channels to keep (a set, for lookups in linear total time); `None`
/// keeps every channel.
pub type KeepSet = std::collections::HashSet<String>;

/// Resolves `opts.keep` among the `available` channel names, each entry by its full name or
/// its description alone ([`names`]); an entry that names no channel, or several, is an
/// error listing what was found.
pub fn resolve_keep<'a>(
    file: &str,
    opts: &ReadOptions,
    available: impl Iterator<Item = &'a str> + Clone,
) -> InputResult<Option<KeepSet>> {
    let Some(keep) = &opts.keep else {
        return Ok(None);
    };
    let index = names::NameIndex::new(available.clone());
    let mut set = KeepSet::with_capacity(keep.len());
    for name in keep {
        match index.full_name(name) {
            Ok(full) => {
                set.insert(full.to_string());
            }
            Err(e) => {
                let found: Vec<String> = available.clone().take(30).map(sanitize).collect();
                let (msg, hint) = match e {
                    names::Lookup::Missing => (
                        "channel not found".to_string(),
                        format!("channels found: {}", found.join(", ")),
                    ),
                    names::Lookup::Ambiguous(many) => (
                        format!(
                            "channel name is ambiguous: {}",
                            many.iter()
                                .map(|n| sanitize(n))
                                .collect::<Vec<_>>()
                                .join(", ")
                        ),
                        "give the full name, group prefix included".to_string(),
                    ),
                };
                return Err(InputError::new(
                    file,
                    Some(Location::Channel(name.clone())),
                    msg,
                    hint,
                ));
            }
        }
    }
    Ok(Some(set))
}

/// Distinct sample rates of a time axis (Hz), merged within 1e-6 relative.
pub fn measured_rates(time_s: &[f64]) -> Vec<f64> {
    let mut rates: Vec<f64> = Vec::new();
    for w in time_s.windows(2) {
        let r = 1.0 / (w[1] - w[0]);
        if !rates.iter().any(|&x| ((x - r) / x).abs() < 1e-6) {
            rates.push(r);
            if rates.len() > 16 {
                break;
            }
        }
    }
    rates
}
