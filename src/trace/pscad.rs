//! PSCAD/EMTDC legacy output: an `.inf` channel list plus `name_01.out`, `name_02.out`, ….
//!
//! The `.inf` has one line per channel, `PGB(N) Output Desc="…" Group="…" Max=… Min=…
//! Units="…"`, read with a tolerant `key=value` / `key="quoted value"` tokenizer (spaces in
//! `Desc`, `:k` array suffixes, empty units, missing Max/Min, unsorted lines). Channel `N`
//! lives in file `ceil(N/10)`, column `((N−1) mod 10) + 1`; column 0 of every `.out` is time
//! and the first line of every `.out` is a free-text title that is skipped. Channels are
//! named `Group:Desc`; a repeated name gets `#N` (its PGB index) appended. Multi-run sets
//! (`name_r00001.inf`) follow the same rule with their own stem.
//!
//! Only the `.out` files holding requested channels are read. A missing `.out`, a text report
//! saved as `.out`, a row with the wrong column count, a kept value that is not finite, time
//! that does not increase, or time columns that disagree between files are errors naming the
//! `.out` and its line. `.psout` is closed binary: convert it first.

use super::delimited::MAX_LINE_BYTES;
use super::rows::{self, Block, RowParser};
use super::source::{load_with, Stream};
use super::{
    finish_values, sanitize, Channel, InputError, InputResult, KeepSet, Location, ReadOptions,
    Trace, TraceMeta, Values,
};
use std::io::{BufRead, Read};
use std::path::Path;

/// One `.inf` line.
#[derive(Debug, Clone, PartialEq)]
pub struct InfChannel {
    /// PGB index (1-based).
    pub pgb: usize,
    /// `Group:Desc`, made unique.
    pub name: String,
    /// `Units` (may be empty).
    pub unit: String,
}

/// Reads the set whose `.inf` is `path` (an `.out` path is mapped to its `.inf`); the `.out`
/// files are streamed and only requested channels are kept. `given` is `path` opened: it is
/// read as the `.inf` when it is one, so a piped `.inf` is read once.
pub fn read(path: &Path, given: Stream, opts: &ReadOptions) -> InputResult<Trace> {
    let is_out = path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("out"));
    let inf_path = if is_out {
        inf_for_out(path)
    } else {
        path.to_path_buf()
    };
    let inf_file = inf_path.display().to_string();
    let inf = if is_out {
        drop(given);
        load_with(&inf_path, !opts.skip_sha256).map_err(|e| {
            InputError::new(
                &path.display().to_string(),
                None,
                format!(
                    "no channel list {} beside this .out ({})",
                    sanitize(&inf_file),
                    e.message
                ),
                "point to the run's .inf; an .out without one may be a report, not channel data",
            )
        })?
    } else {
        given.into_loaded()?
    };
    let inf_bytes = inf.bytes;
    let chans = parse_inf(&inf_file, &inf_bytes)?;
    let keep = super::resolve_keep(&inf_file, opts, chans.iter().map(|c| c.name.as_str()))?;
    let stem = inf_path.with_extension("");
    let mut time: Option<Time> = None;
    let mut channels = Vec::new();
    let mut files = vec![inf_path.clone()];
    let mut sha256: Vec<String> = inf.sha256.into_iter().collect();
    let mut warnings = Vec::new();
    for k in needed_files(&chans, keep.as_ref()) {
        let p = out_path(&stem, k);
        let single = stem.with_extension("out");
        let p = if !p.is_file() && k == 1 && single.is_file() {
            single
        } else {
            p
        };
        let mut out = Stream::open_with(&p, !opts.skip_sha256).map_err(|e| {
            let names: Vec<String> = in_file(&chans, k).iter().map(|c| sanitize(&c.name)).collect();
            InputError::new(&e.file, None, format!("declared by {} but {}; it holds {}", sanitize(&inf_file), e.message, names.join(", ")), "copy the whole output set, or pass `map`/`keep` with channels from the files that are present")
        })?;
        let name = p.display().to_string();
        let len = out.len;
        let (t, mut chs) = read_out(&name, &mut out.reader, len, k, &chans, keep.as_ref())?;
        warnings.extend(
            t.lines
                .cut_warning()
                .map(|w| format!("{}: {w}", sanitize(&name))),
        );
        sha256.extend(out.finish()?);
        merge_time(&mut time, t)?;
        channels.append(&mut chs);
        files.push(p);
    }
    let meta = TraceMeta {
        revision: format!(
            "PSCAD .inf/.out ({} channels declared, {} file(s) read)",
            chans.len(),
            files.len() - 1
        ),
        files,
        sha256,
        warnings,
        ..TraceMeta::default()
    };
    assemble(&inf_file, time, channels, meta, opts)
}

/// The time column of a set: from its first `.out` (`file`), with the line of each row.
struct Time {
    file: String,
    t: Vec<f64>,
    lines: rows::Lines,
}

/// The trace of a set: its time and channel values were checked finite as they were parsed,
/// so what is left (time order, length) is reported on the line of the first `.out`, where
/// the time column is read (the `.inf` when no `.out` was read).
fn assemble(
    inf_file: &str,
    time: Option<Time>,
    channels: Vec<Channel>,
    meta: TraceMeta,
    opts: &ReadOptions,
) -> InputResult<Trace> {
    let (file, t, lines) = match time {
        Some(time) => (time.file, time.t, Some(time.lines)),
        None => (inf_file.to_string(), Vec::new(), None),
    };
    let place = |k| Location::Line(lines.as_ref().map_or(1, |l| l.line_of(k)));
    finish_values(&file, t, channels, meta, opts, place, Values::Finite)
}

/// Reads `.out` number `k` and returns its time column and the requested channels in it.
fn read_out(
    name: &str,
    input: impl BufRead + Send,
    len: u64,
    k: usize,
    chans: &[InfChannel],
    keep: Option<&KeepSet>,
) -> InputResult<(Time, Vec<Channel>)> {
    let in_file = in_file(chans, k);
    let cols = 1 + in_file.iter().map(|c| column_of(c.pgb)).max().unwrap_or(0);
    let wanted: Vec<&InfChannel> = in_file
        .iter()
        .filter(|c| keep.is_none_or(|k| k.contains(c.name.as_str())))
        .collect();
    let columns: Vec<usize> = wanted.iter().map(|c| column_of(c.pgb)).collect();
    let (t, values, lines) = read_rows(name, input, len, cols, &columns)?;
    let chs = wanted
        .iter()
        .zip(values)
        .map(|(c, v)| Channel {
            name: c.name.clone(),
            unit: c.unit.clone(),
            values: v,
        })
        .collect();
    let time = Time {
        file: name.to_string(),
        t,
        lines,
    };
    Ok((time, chs))
}

/// The channels of file `k`: a slice, since `chans` is sorted by PGB index ([`parse_inf`]).
fn in_file(chans: &[InfChannel], k: usize) -> &[InfChannel] {
    let a = chans.partition_point(|c| file_of(c.pgb) < k);
    let b = chans.partition_point(|c| file_of(c.pgb) <= k);
    &chans[a..b]
}

/// Column (1-based after time) of PGB `n` in its file.
fn column_of(pgb: usize) -> usize {
    (pgb - 1) % 10 + 1
}

/// Keeps the first file's time column and checks every later one against it.
fn merge_time(time: &mut Option<Time>, next: Time) -> InputResult<()> {
    match time {
        None => *time = Some(next),
        Some(first) => {
            let (t0, t) = (&first.t, &next.t);
            if let Some(i) = (0..t0.len().max(t.len())).find(|&i| t0.get(i) != t.get(i)) {
                return Err(InputError::new(
                    &next.file,
                    Some(Location::Line(next.lines.line_of(i))),
                    format!(
                        "time column differs from {} ({} vs {} rows)",
                        sanitize(&first.file),
                        t.len(),
                        t0.len()
                    ),
                    "the files are from different runs or one is truncated; re-export the set",
                ));
            }
        }
    }
    Ok(())
}

/// `name_01.out` → `name.inf`; `name.out` → `name.inf`.
fn inf_for_out(out: &Path) -> std::path::PathBuf {
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("");
    let base = match stem.rsplit_once('_') {
        Some((b, n)) if !n.is_empty() && n.bytes().all(|c| c.is_ascii_digit()) => b,
        _ => stem,
    };
    out.with_file_name(format!("{base}.inf"))
}

/// File number (1-based) holding PGB `n`.
fn file_of(pgb: usize) -> usize {
    pgb.div_ceil(10)
}

/// `stem_NN.out` (at least two digits); a one-file set may also be `stem.out`.
fn out_path(stem: &Path, k: usize) -> std::path::PathBuf {
    let name = stem.file_name().and_then(|s| s.to_str()).unwrap_or("");
    stem.with_file_name(format!("{name}_{k:02}.out"))
}

fn needed_files(chans: &[InfChannel], keep: Option<&KeepSet>) -> Vec<usize> {
    let mut ks: Vec<usize> = chans
        .iter()
        .filter(|c| keep.as_ref().is_none_or(|k| k.contains(c.name.as_str())))
        .map(|c| file_of(c.pgb))
        .collect();
    if ks.is_empty() {
        ks.push(1);
    }
    ks.sort_unstable();
    ks.dedup();
    ks
}

/// Parses the `.inf` channel list.
pub fn parse_inf(file: &str, bytes: &[u8]) -> InputResult<Vec<InfChannel>> {
    let text = String::from_utf8_lossy(bytes);
    let mut chans: Vec<InfChannel> = Vec::new();
    let mut seen = std::collections::HashSet::new();
    for (i, raw) in text.lines().enumerate() {
        let line = raw.trim();
        if line.is_empty() {
            continue;
        }
        let at = Some(Location::Line(i + 1));
        let rest = line.strip_prefix("PGB(").ok_or_else(|| {
            InputError::new(
                file,
                at.clone(),
                format!(
                    "expected `PGB(N) Output …`, found '{}'",
                    sanitize(&line.chars().take(40).collect::<String>())
                ),
                "this is not a PSCAD .inf file",
            )
        })?;
        let (num, rest) = rest.split_once(')').ok_or_else(|| {
            InputError::new(file, at.clone(), "unclosed `PGB(`", "repair the .inf line")
        })?;
        let pgb: usize = num.trim().parse().ok().filter(|&n| n > 0).ok_or_else(|| {
            InputError::new(
                file,
                at.clone(),
                format!("PGB index '{}' is not a positive integer", sanitize(num)),
                "repair the .inf line",
            )
        })?;
        if !seen.insert(pgb) {
            return Err(InputError::new(
                file,
                at,
                format!("PGB({pgb}) declared twice"),
                "each PGB index must appear once",
            ));
        }
        let kv = tokens(rest);
        let get = |k: &str| {
            kv.iter()
                .find(|(key, _)| key.eq_ignore_ascii_case(k))
                .map(|(_, v)| v.clone())
                .unwrap_or_default()
        };
        let (desc, group) = (get("Desc"), get("Group"));
        let name = if group.is_empty() {
            desc
        } else {
            format!("{group}:{desc}")
        };
        chans.push(InfChannel {
            pgb,
            name,
            unit: get("Units"),
        });
    }
    if chans.is_empty() {
        return Err(InputError::new(
            file,
            None,
            "no PGB(N) lines",
            "this .inf declares no channels",
        ));
    }
    chans.sort_by_key(|c| c.pgb);
    let mut count: std::collections::HashMap<String, usize> = std::collections::HashMap::new();
    for c in &chans {
        *count.entry(c.name.clone()).or_default() += 1;
    }
    for c in chans.iter_mut() {
        if count[&c.name] > 1 {
            c.name = format!("{}#{}", c.name, c.pgb);
        }
    }
    Ok(chans)
}

/// `key=value` and `key="quoted value"` pairs; bare words (like `Output`) are skipped.
fn tokens(s: &str) -> Vec<(String, String)> {
    let mut out = Vec::new();
    let mut rest = s.trim_start();
    while !rest.is_empty() {
        let end = rest
            .find(|c: char| c == '=' || c.is_whitespace())
            .unwrap_or(rest.len());
        let key = &rest[..end];
        rest = &rest[end..];
        if let Some(r) = rest.strip_prefix('=') {
            let (val, after) = match r.strip_prefix('"') {
                Some(q) => match q.find('"') {
                    Some(e) => (&q[..e], &q[e + 1..]),
                    None => (q, ""),
                },
                None => {
                    let e = r.find(char::is_whitespace).unwrap_or(r.len());
                    (&r[..e], &r[e..])
                }
            };
            out.push((key.to_string(), val.trim().to_string()));
            rest = after;
        }
        rest = rest.trim_start();
    }
    out
}

/// Assembles a trace from parsed `.inf` channels and in-memory `.out` contents
/// `(name, file number, bytes)`: the byte-level twin of [`read`] (fuzzing, tests).
pub fn parse(
    inf_file: &str,
    chans: &[InfChannel],
    outs: &[(&str, usize, &[u8])],
    opts: &ReadOptions,
) -> InputResult<Trace> {
    let mut time = None;
    let mut channels = Vec::new();
    let keep = super::resolve_keep(inf_file, opts, chans.iter().map(|c| c.name.as_str()))?;
    for &(name, k, bytes) in outs {
        let (t, mut chs) = read_out(name, bytes, bytes.len() as u64, k, chans, keep.as_ref())?;
        merge_time(&mut time, t)?;
        channels.append(&mut chs);
    }
    let meta = TraceMeta {
        revision: format!(
            "PSCAD .inf/.out ({} channels declared, {} file(s) read)",
            chans.len(),
            outs.len()
        ),
        ..TraceMeta::default()
    };
    assemble(inf_file, time, channels, meta, opts)
}

/// Parses one `.out` from `input` (streamed; `len` sizes the columns): skips the title line,
/// checks `cols` numbers per row, every kept one finite, returns time and the requested
/// columns. The rows are read in blocks parsed in parallel (the crate's `trace::rows`); a
/// line longer than [`super::delimited::MAX_LINE_BYTES`] is refused.
pub fn parse_out(
    file: &str,
    input: impl BufRead + Send,
    len: u64,
    cols: usize,
    wanted: &[usize],
) -> InputResult<(Vec<f64>, Vec<Vec<f64>>)> {
    read_rows(file, input, len, cols, wanted).map(|(t, v, _)| (t, v))
}

/// [`parse_out`], with the line of each row.
fn read_rows(
    file: &str,
    mut input: impl BufRead + Send,
    len: u64,
    cols: usize,
    wanted: &[usize],
) -> InputResult<(Vec<f64>, Vec<Vec<f64>>, rows::Lines)> {
    let rows = OutRows { file, cols, wanted };
    let mut title = Vec::new();
    let got = (&mut input)
        .take(MAX_LINE_BYTES + 1)
        .read_until(b'\n', &mut title)
        .map_err(|e| {
            InputError::new(
                file,
                Some(Location::Line(1)),
                format!("read error: {}", sanitize(&e.to_string())),
                "check the file",
            )
        })?;
    if got as u64 > MAX_LINE_BYTES {
        return Err(rows.long_line(1));
    }
    let src = rows::Input {
        file,
        first_line: 2,
        len_hint: len,
        columns: 1 + wanted.len(),
    };
    let guess = (len / (cols as u64 * 20).max(1)) as usize + 16;
    let (mut out, lines) = rows::read(&src, input, guess, &rows)?;
    let time = out.remove(0);
    Ok((time, out, lines))
}

/// The rows of one `.out`: `cols` whitespace-separated numbers (time first), of which time
/// and the `wanted` columns are kept.
struct OutRows<'a> {
    file: &'a str,
    cols: usize,
    wanted: &'a [usize],
}

impl RowParser for OutRows<'_> {
    fn parse_block(&self, b: &[u8], dst: &mut [&mut [f64]], first: bool) -> Block {
        let mut block = Block::new();
        let mut row = vec![0.0; self.cols];
        let mut pos = 0;
        while pos < b.len() {
            let end = memchr::memchr(b'\n', &b[pos..]).map_or(b.len(), |i| pos + i + 1);
            let line = &b[pos..end];
            pos = end;
            let text = match std::str::from_utf8(line) {
                Ok(t) => t,
                Err(e) => {
                    return block.fail(
                        format!(
                            "not text at column {}: a PSCAD .out is ASCII numbers",
                            e.valid_up_to() + 1
                        ),
                        "this file is binary or damaged; use the .inf/.out set PSCAD wrote",
                    )
                }
            };
            let mut n = 0;
            for tok in text.split_ascii_whitespace() {
                let Some(v) = fortran_f64(tok) else {
                    // Nothing read yet: the file may be one of PSCAD's text reports.
                    let report = first && block.rows == 0;
                    let cell = sanitize(&tok.chars().take(30).collect::<String>());
                    return if report {
                        block.fail(format!("'{cell}' is not a number (this looks like a text report, not PSCAD channel data)"), "point to the run's data files (name_01.out …); other .out files in the folder may be reports")
                    } else {
                        block.fail(
                            format!("'{cell}' is not a number"),
                            "the file is damaged; re-export it",
                        )
                    };
                };
                if n < self.cols {
                    row[n] = v;
                }
                n += 1;
            }
            if n == 0 {
                block.skip();
                continue;
            }
            if n != self.cols {
                return block.fail(
                    format!(
                        "{n} numbers where the .inf implies {} (time + channels)",
                        self.cols
                    ),
                    "the file is truncated or does not belong to this .inf",
                );
            }
            let kept = std::iter::once(0).chain(self.wanted.iter().copied());
            if let Some(c) = kept.clone().find(|&c| !row[c].is_finite()) {
                let what = if c == 0 {
                    "time (the line's first number)".to_string()
                } else {
                    format!("number {} on the line", c + 1)
                };
                return block.fail(
                    format!("{what} is {}: every value kept must be finite", row[c]),
                    "the export holds NaN/inf values; fix the source or cut the trace",
                );
            }
            let r = block.rows;
            for (out, c) in dst.iter_mut().zip(kept) {
                out[r] = row[c];
            }
            block.row();
        }
        block
    }

    fn long_line(&self, line: usize) -> InputError {
        rows::long_line(
            self.file,
            line,
            "a PSCAD .out",
            "this file is binary or damaged; use the .inf/.out set PSCAD wrote",
        )
    }
}

/// Fortran-formatted number: also `1.0D+03` and the exponent-letter-less `0.123-104`.
fn fortran_f64(tok: &str) -> Option<f64> {
    if let Some((v, _)) = super::number::prefix(tok.as_bytes()).filter(|&(_, n)| n == tok.len()) {
        return Some(v);
    }
    if let Ok(v) = tok.parse::<f64>() {
        return Some(v);
    }
    let t = tok.replace(['D', 'd'], "E");
    if let Ok(v) = t.parse::<f64>() {
        return Some(v);
    }
    let i = t
        .char_indices()
        .skip(1)
        .find(|&(i, c)| (c == '-' || c == '+') && !t[..i].ends_with(['E', 'e']))?
        .0;
    format!("{}E{}", &t[..i], &t[i..]).parse().ok()
}

/// Writes `trace` as a PSCAD set named `stem`: the `.inf` text and `(file name, text)` of each
/// `.out` (10 channels per file, time first, a title line). Names `Group:Desc` are split at the
/// first `:` (no `:` → group `Main`). The inverse of [`parse`] for such names.
pub fn write(trace: &Trace, stem: &str) -> (String, Vec<(String, String)>) {
    let mut inf = String::new();
    for (i, c) in trace.channels.iter().enumerate() {
        let (group, desc) = c.name.split_once(':').unwrap_or(("Main", &c.name));
        inf.push_str(&format!("PGB({})  Output  Desc=\"{desc}\"  Group=\"{group}\"  Max=2.0  Min=-2.0  Units=\"{}\"\n", i + 1, c.unit));
    }
    let outs = trace
        .channels
        .chunks(10)
        .enumerate()
        .map(|(k, chunk)| {
            let mut text = String::from("  Written by gfmcheck\n");
            for (r, t) in trace.time_s.iter().enumerate() {
                text.push_str(&format!(" {t:e}"));
                for c in chunk {
                    text.push_str(&format!(" {:e}", c.values[r]));
                }
                text.push('\n');
            }
            (format!("{stem}_{:02}.out", k + 1), text)
        })
        .collect();
    (inf, outs)
}
