//! The `.cfg` parser (C37.111 1991, 1999 and 2013 configuration file): the station line with
//! the revision year (`1991` when absent), the channel counts `TT,##A,##D`, analog lines of 10
//! (1991) or 13 fields (`An,ch_id,ph,ccbm,uu,a,b,skew,min,max,primary,secondary,PS`), the digital
//! lines, `lf`, `nrates` with its `samp,endsamp` lines, the first-sample and trigger time stamps,
//! the file type `ft` and the optional `timemult`; then unique channel names (` #2`, ` #3` …)
//! and the channels kept by [`ReadOptions::keep`].
//!
//! It does not read the `.dat` (`dat`) or build the time axis (`time`). Digital lines are only
//! counted, `lf` is kept when it is a positive number (`check` compares it with the declared
//! f_nom), and the dates and the 2013 time-code lines are not interpreted. A cfg with
//! fewer lines than it declares, or a field that is not a number, is an error naming the line.

use super::{Analog, Cfg, DatFormat, Rate, Side};
use crate::trace::{sanitize, InputError, InputResult, Location, ReadOptions};
use std::collections::HashSet;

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

    fn next(&mut self, what: impl FnOnce() -> String) -> InputResult<(usize, &'a str)> {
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

pub(super) fn parse_cfg(file: &str, text: &str, first_line: usize) -> InputResult<Cfg> {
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
    let (_, lf) = lines.next(|| "the line-frequency line (lf)".into())?;
    let line_frequency_hz = clean(lf)
        .parse::<f64>()
        .ok()
        .filter(|f| f.is_finite() && *f > 0.0);
    let (rates, samples) = rates(&mut lines, &mut warnings)?;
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
        line_frequency_hz,
        warnings,
    })
}

/// Trims spaces, tabs and Ctrl-Z (DOS end-of-file padding).
pub(super) fn clean(s: &str) -> &str {
    s.trim_matches(|c: char| c.is_whitespace() || c == '\u{1a}')
}

fn fields(line: &str) -> Vec<&str> {
    line.split(',').map(clean).collect()
}

pub(super) fn line_error(file: &str, line: usize, message: String, hint: &str) -> InputError {
    InputError::new(file, Some(Location::Line(line)), message, hint)
}

pub(super) fn finite(s: &str) -> Option<f64> {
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
) -> InputResult<(usize, usize)> {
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

fn analog(file: &str, no: usize, line: &str, k: usize, na: usize) -> InputResult<Analog> {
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
fn rates(lines: &mut Lines<'_>, warnings: &mut Vec<String>) -> InputResult<(Vec<Rate>, u64)> {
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
        rates.push(rate_line(file, no, line)?);
    }
    if rates.windows(2).any(|w| w[1].end <= w[0].end) {
        rates = counts_as_cumulative(file, &rates, warnings)?;
    }
    let samples = rates.last().map_or(0, |r| r.end);
    Ok((rates, samples))
}

/// Rate lines whose `endsamp` does not grow: some writers put the number of samples at each
/// rate there instead of the cumulative last sample number. That reading is taken (with a
/// warning) when every count is positive; otherwise the lines are refused.
fn counts_as_cumulative(
    file: &str,
    rates: &[Rate],
    warnings: &mut Vec<String>,
) -> InputResult<Vec<Rate>> {
    let listed: Vec<String> = rates.iter().map(|r| r.end.to_string()).collect();
    if rates.iter().any(|r| r.end == 0) {
        return Err(InputError::new(
            file,
            None,
            format!(
                "the endsamp values ({}) neither grow (cumulative, as C37.111 asks) nor are all \
                 positive sample counts",
                listed.join(", ")
            ),
            "endsamp is the number of the last sample at each rate (cumulative); fix the rate \
             lines",
        ));
    }
    let mut end = 0u64;
    let out: Vec<Rate> = rates
        .iter()
        .map(|r| {
            end = end.saturating_add(r.end);
            Rate { samp: r.samp, end }
        })
        .collect();
    let cumulative: Vec<String> = out.iter().map(|r| r.end.to_string()).collect();
    warnings.push(format!(
        "the endsamp values ({}) do not grow, as C37.111's cumulative sample numbers must: read \
         as sample counts per rate (last samples {}); check the time axis",
        listed.join(", "),
        cumulative.join(", ")
    ));
    Ok(out)
}

/// The highest sample rate a rate line may give (Hz).
const MAX_RATE_HZ: f64 = 1e9;

fn rate_line(file: &str, no: usize, line: &str) -> InputResult<Rate> {
    let f = fields(line);
    // Above 1 GHz a rate is no recording's: its time axis would collapse to nothing.
    let samp = f
        .first()
        .and_then(|s| finite(s))
        .filter(|&s| (0.0..=MAX_RATE_HZ).contains(&s));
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
            "write the rate in Hz (0 to 1e9) and the last sample number, e.g. '1200,40'",
        )),
    }
}

fn file_type(file: &str, no: usize, line: &str) -> InputResult<DatFormat> {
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
fn timemult(lines: &mut Lines<'_>) -> InputResult<f64> {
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
pub(super) fn unique_names(analogs: &[Analog], warnings: &mut Vec<String>) -> Vec<String> {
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
pub(super) fn kept_channels(
    file: &str,
    names: &[String],
    opts: &ReadOptions,
) -> InputResult<Vec<usize>> {
    let keep = super::super::resolve_keep(file, opts, names.iter().map(String::as_str))?;
    Ok((0..names.len())
        .filter(|&i| keep.as_ref().is_none_or(|k| k.contains(&names[i])))
        .collect())
}

/// Up to eight items, then a count of the rest.
pub(super) fn list(items: &[String]) -> String {
    let mut s = items.iter().take(8).cloned().collect::<Vec<_>>().join(", ");
    if items.len() > 8 {
        s.push_str(&format!(" … ({} more)", items.len() - 8));
    }
    s
}
