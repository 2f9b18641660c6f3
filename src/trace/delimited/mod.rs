//! Delimited-text traces: generic CSV, PowerFactory `ComRes` exports and PSCAD graph exports.
//!
//! Handles `,` `;` and tab separators (detected from the first rows), decimal commas (with `;`
//! or tab), a UTF-8 BOM, CRLF, comment lines (`#`, `//`, `%`) and blank lines, one or more
//! header rows (PowerFactory writes an object row above the variable row) and an optional units
//! row. The first column whose header names time (`time`, `t`, `b:tnow`, `domain`, …) is the
//! time axis, else the first column; a time unit of ms or µs is converted to seconds.
//! Channel names are the header text as written (rows joined with ` / ` when one row alone is
//! not unique); units come from a units row, a `[unit]`/`(unit)` suffix or PowerFactory's
//! ` in unit` suffix. It does not guess what a channel means (see [`crate::mapping`]).

use super::rows;
use super::{
    finish, sanitize, Channel, InputError, InputResult, Location, ReadOptions, Trace, TraceMeta,
};
use body::Body;
use std::io::{BufRead, Read};

mod body;

/// Reads delimited text `bytes` from `file` (in-memory convenience over [`parse`]).
pub fn parse_bytes(file: &str, bytes: &[u8], opts: &ReadOptions) -> InputResult<Trace> {
    parse(file, bytes, bytes.len() as u64, opts)
}

/// Reads delimited text from `input` (streamed: the body is never held in memory);
/// `len_hint` is the input size in bytes, used to size the kept columns once.
pub fn parse(
    file: &str,
    mut input: impl BufRead + Send,
    len_hint: u64,
    opts: &ReadOptions,
) -> InputResult<Trace> {
    let head = head_lines(file, &mut input)?;
    let Some(n_header) = head.n_header else {
        let msg = if head.lines.is_empty() {
            "empty file: no header and no data"
        } else {
            "no numeric data row found"
        };
        let at = head.lines.last().map(|(n, _)| Location::Line(*n));
        return Err(InputError::new(
            file,
            at,
            msg,
            "the file must hold rows of numbers below its header",
        ));
    };
    let dialect = head.dialect;
    let header_rows: Vec<(usize, Vec<String>)> = head.lines[..n_header]
        .iter()
        .map(|(n, l)| (*n, dialect.split(l)))
        .collect();
    let (first_data_line, first_data) = &head.lines[n_header];
    let width = dialect.split(first_data).len();
    if width < 2 {
        return Err(InputError::new(
            file,
            Some(Location::Line(*first_data_line)),
            format!(
                "one column only; separator {} found no second column",
                dialect.sep_name()
            ),
            "use ',', ';' or tab between columns",
        ));
    }
    let header = Header::build(&header_rows, width, file)?;
    let time_col = header.time_column();
    let keep = super::resolve_keep(
        file,
        opts,
        header
            .names
            .iter()
            .enumerate()
            .filter(|&(c, _)| c != time_col)
            .map(|(_, n)| n.as_str()),
    )?;
    let keep_col = |c: usize| {
        c == time_col
            || keep
                .as_ref()
                .is_none_or(|k| k.contains(header.names[c].as_str()))
    };
    let kept: Vec<usize> = (0..width).filter(|&c| keep_col(c)).collect();
    let rows_hint = (len_hint / (first_data.len() as u64 + 1).max(8)) as usize;
    let body_input = std::io::Cursor::new(head.rest.into_bytes()).chain(input);
    let body = Body {
        file,
        d: dialect,
        width,
        kept: &kept,
        header: &header,
    };
    let src = rows::Input {
        file,
        first_line: *first_data_line,
        len_hint,
        columns: kept.len(),
    };
    let (mut cols, lines) = rows::read(&src, body_input, rows_hint + rows_hint / 20 + 16, &body)?;
    let time_pos = kept.iter().position(|&c| c == time_col).unwrap_or(0);
    let scale = header.time_scale(time_col);
    let mut meta = TraceMeta {
        revision: format!(
            "CSV ({}{}, {} header row(s))",
            dialect.sep_name(),
            if dialect.decimal_comma {
                ", decimal comma"
            } else {
                ""
            },
            n_header
        ),
        time_name: header.names[time_col].clone(),
        ..TraceMeta::default()
    };
    if n_header == 0 {
        meta.warnings.push(
            "no header row: columns named column_1, column_2, …; the first column is time".into(),
        );
    }
    if scale != 1.0 {
        meta.warnings.push(format!(
            "time column '{}' in {}: converted to seconds",
            sanitize(&header.names[time_col]),
            header.units[time_col]
        ));
    }
    meta.warnings.extend(header.warnings.iter().cloned());
    meta.warnings.extend(lines.cut_warning());
    let mut time_s = std::mem::take(&mut cols[time_pos]);
    if scale != 1.0 {
        time_s.iter_mut().for_each(|t| *t *= scale);
    }
    let channels = kept
        .iter()
        .zip(cols)
        .filter(|(&c, _)| c != time_col)
        .map(|(&c, values)| Channel {
            name: header.names[c].clone(),
            unit: header.units[c].clone(),
            values,
        })
        .collect();
    finish(file, time_s, channels, meta, opts, |k| {
        Location::Line(lines.line_of(k))
    })
}

/// Longest line read (bytes, 16 MiB): a header of 200,000 columns fits; a longer line is
/// refused rather than buffered, since a file without line breaks could be any size.
pub const MAX_LINE_BYTES: u64 = 16 << 20;

pub(super) fn long_line(file: &str, line: usize) -> InputError {
    rows::long_line(
        file,
        line,
        "a delimited trace",
        "check that the file is delimited text with line breaks (or choose --input-format)",
    )
}

/// The header lines, the first data line, the dialect, and the unread text after them.
struct Head {
    /// Non-comment lines up to and including the first data row (1-based line numbers).
    lines: Vec<(usize, String)>,
    /// Index of the first data row in `lines`; `None` when there is none.
    n_header: Option<usize>,
    dialect: Dialect,
    /// Raw text from the first data row on, read ahead for dialect detection: the body starts here.
    rest: String,
}

/// Reads header lines, the first data row and up to 20 raw lines beyond it (for the
/// dialect) from `input`; the raw text from the first data row on is kept for the body.
fn head_lines(file: &str, input: &mut impl BufRead) -> InputResult<Head> {
    let mut lines: Vec<(usize, String)> = Vec::new();
    let mut rest = String::new();
    let mut extra = 0usize;
    let mut buf = Vec::new();
    let mut n = 0usize;
    let mut found = false;
    loop {
        buf.clear();
        let got = (&mut *input)
            .take(MAX_LINE_BYTES + 1)
            .read_until(b'\n', &mut buf)
            .map_err(|e| {
                InputError::new(
                    file,
                    Some(Location::Line(n + 1)),
                    format!("read error: {e}"),
                    "check the file",
                )
            })?;
        if got == 0 {
            break;
        }
        n += 1;
        if buf.len() as u64 > MAX_LINE_BYTES {
            return Err(long_line(file, n));
        }
        let bytes = if n == 1 {
            buf.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(&buf)
        } else {
            &buf[..]
        };
        let text = String::from_utf8_lossy(bytes).into_owned();
        let l = text.trim_end_matches(['\n', '\r']).to_string();
        if found {
            rest.push_str(&text);
            extra += 1;
        } else if !is_comment_or_blank(&l) {
            found = Dialect::any_numeric_row(&l);
            if !found && l.chars().any(|c| c.is_control() && c != '\t') {
                return Err(InputError::new(
                    file,
                    Some(Location::Line(n)),
                    "control characters (NUL or other bytes below 0x20) in a row that is not \
                     numbers, so it would be read as a header row: this is binary data or a \
                     corrupted file, not a text header",
                    "repair or re-export the file; a header row holds printable channel names",
                ));
            }
            if found {
                rest.push_str(&text);
                if !text.ends_with('\n') {
                    rest.push('\n');
                }
            }
            lines.push((n, l));
        }
        if extra >= 20 || lines.len() >= 2000 {
            break;
        }
    }
    let probe: Vec<(usize, &str)> = lines
        .iter()
        .map(|(n, l)| (*n, l.as_str()))
        .chain(rest.lines().skip(1).map(|l| (0, l.trim_end())))
        .filter(|(_, l)| !is_comment_or_blank(l))
        .collect();
    let dialect = Dialect::detect(&probe);
    let n_header = lines
        .last()
        .filter(|_| found)
        .filter(|(_, l)| dialect.split(l).iter().all(|c| dialect.number(c).is_some()))
        .map(|_| lines.len() - 1);
    Ok(Head {
        lines,
        n_header,
        dialect,
        rest,
    })
}

fn is_comment_or_blank(l: &str) -> bool {
    let t = l.trim();
    t.is_empty() || t.starts_with('#') || t.starts_with("//") || t.starts_with('%')
}

/// Separator and decimal mark.
#[derive(Debug, Clone, Copy)]
struct Dialect {
    sep: u8,
    decimal_comma: bool,
}

impl Dialect {
    /// The separator giving the most consistent multi-field split of the first rows; a decimal
    /// comma when the separator is not a comma and numbers contain commas.
    fn detect(lines: &[(usize, &str)]) -> Self {
        let sample: Vec<&str> = lines.iter().take(20).map(|&(_, l)| l).collect();
        let score = |sep: u8| {
            let counts: Vec<usize> = sample
                .iter()
                .map(|l| {
                    Self {
                        sep,
                        decimal_comma: false,
                    }
                    .split(l)
                    .len()
                })
                .collect();
            let last = *counts.last().unwrap_or(&1);
            if last < 2 {
                0
            } else {
                counts.iter().filter(|&&c| c == last).count() * 1000 + last
            }
        };
        let sep = [b',', b';', b'\t']
            .into_iter()
            .max_by_key(|&s| (score(s), s == b','))
            .unwrap_or(b',');
        let decimal_comma = sep != b',' && sample.iter().any(|l| l.contains(','));
        Self { sep, decimal_comma }
    }

    /// Whether some separator splits `line` into two or more numbers only.
    fn any_numeric_row(line: &str) -> bool {
        [
            (b',', false),
            (b';', true),
            (b'\t', true),
            (b';', false),
            (b'\t', false),
        ]
        .into_iter()
        .any(|(sep, decimal_comma)| {
            let d = Self { sep, decimal_comma };
            let cells = d.split(line);
            cells.len() >= 2 && cells.iter().all(|c| d.number(c).is_some())
        })
    }

    fn sep_name(&self) -> &'static str {
        match self.sep {
            b';' => "';'",
            b'\t' => "tab",
            _ => "','",
        }
    }

    /// Splits one line, honouring double quotes.
    fn split(&self, line: &str) -> Vec<String> {
        let mut rdr = ::csv::ReaderBuilder::new()
            .delimiter(self.sep)
            .has_headers(false)
            .flexible(true)
            .from_reader(line.as_bytes());
        match rdr.records().next() {
            Some(Ok(r)) => r.iter().map(|f| f.trim().to_string()).collect(),
            _ => line
                .split(self.sep as char)
                .map(|f| f.trim().to_string())
                .collect(),
        }
    }

    /// A number from raw field bytes: surrounding ASCII whitespace ignored, a decimal comma
    /// read as a point when the dialect has one. Correctly rounded: Clinger's exact fast path
    /// ([`super::number::prefix`]) or `fast-float2` (Eisel–Lemire with an exact fallback, like the
    /// standard library's parser).
    fn number_bytes(&self, field: &[u8]) -> Option<f64> {
        let t = field.trim_ascii();
        if t.is_empty() {
            return None;
        }
        if let Some((v, _)) = super::number::prefix(t).filter(|&(_, n)| n == t.len()) {
            return Some(v);
        }
        if self.decimal_comma && t.contains(&b',') {
            let point: Vec<u8> = t
                .iter()
                .map(|&b| if b == b',' { b'.' } else { b })
                .collect();
            return fast_float2::parse(&point).ok();
        }
        fast_float2::parse(t).ok()
    }

    fn number(&self, cell: &str) -> Option<f64> {
        self.number_bytes(cell.as_bytes())
    }
}

/// Column names and units from the header rows.
struct Header {
    names: Vec<String>,
    units: Vec<String>,
    warnings: Vec<String>,
}

impl Header {
    fn build(rows: &[(usize, Vec<String>)], width: usize, file: &str) -> InputResult<Self> {
        if rows.is_empty() {
            return Ok(Self {
                names: (1..=width).map(|k| format!("column_{k}")).collect(),
                units: vec![String::new(); width],
                warnings: Vec::new(),
            });
        }
        for (line, r) in rows {
            if r.len() < width {
                return Err(InputError::new(
                    file,
                    Some(Location::Line(*line)),
                    format!("header row has {} fields, data rows have {width}", r.len()),
                    "every header row must name every column",
                ));
            }
        }
        let cell = |r: &Vec<String>, c: usize| r.get(c).cloned().unwrap_or_default();
        let (name_rows, units_row) = match rows.split_last() {
            Some((last, above))
                if !above.is_empty() && last.1.iter().take(width).all(|c| looks_like_unit(c)) =>
            {
                (above, Some(last))
            }
            _ => (rows, None),
        };
        let last = &name_rows[name_rows.len() - 1].1;
        let mut names: Vec<String> = (0..width).map(|c| cell(last, c)).collect();
        let mut warnings = Vec::new();
        if has_duplicates(&names) && name_rows.len() > 1 {
            names = (0..width)
                .map(|c| {
                    name_rows
                        .iter()
                        .map(|(_, r)| cell(r, c))
                        .filter(|s| !s.is_empty())
                        .collect::<Vec<_>>()
                        .join(" / ")
                })
                .collect();
        }
        dedupe(&mut names, &mut warnings);
        let units = (0..width)
            .map(|c| match units_row {
                Some((_, r)) => strip_brackets(&cell(r, c)),
                None => unit_of(&names[c]),
            })
            .collect();
        Ok(Self {
            names,
            units,
            warnings,
        })
    }

    fn time_column(&self) -> usize {
        self.names.iter().position(|n| is_time_name(n)).unwrap_or(0)
    }

    /// Factor from the time column's unit to seconds.
    fn time_scale(&self, c: usize) -> f64 {
        match self.units[c].as_str() {
            "ms" => 1e-3,
            "us" | "µs" | "μs" => 1e-6,
            _ => 1.0,
        }
    }
}

fn is_time_name(n: &str) -> bool {
    let base = n
        .split(['[', '('])
        .next()
        .unwrap_or("")
        .trim()
        .to_ascii_lowercase();
    let base = base
        .strip_suffix(" in s")
        .or(base.strip_suffix(" in ms"))
        .unwrap_or(&base)
        .trim();
    matches!(
        base,
        "time"
            | "t"
            | "b:tnow"
            | "tnow"
            | "domain"
            | "time_s"
            | "t_s"
            | "time_ms"
            | "t_ms"
            | "time_us"
            | "t_us"
            | "seconds"
            | "sec"
            | "zeit"
    )
}

fn looks_like_unit(c: &str) -> bool {
    let t = strip_brackets(c);
    t.is_empty()
        || (t.len() <= 8
            && !t.contains(' ')
            && t.chars()
                .all(|ch| ch.is_alphabetic() || "./%°µ²-".contains(ch))
            && c.parse::<f64>().is_err())
}

fn strip_brackets(c: &str) -> String {
    c.trim()
        .trim_start_matches(['[', '('])
        .trim_end_matches([']', ')'])
        .trim()
        .to_string()
}

/// Unit from `name [u]`, `name (u)` or PowerFactory `name in u`.
fn unit_of(name: &str) -> String {
    let n = name.trim();
    for (open, close) in [('[', ']'), ('(', ')')] {
        if let Some(body) = n.strip_suffix(close) {
            if let Some(i) = body.rfind(open) {
                return body[i + 1..].trim().to_string();
            }
        }
    }
    if let Some((_, u)) = n.rsplit_once(" in ") {
        return u.trim().to_string();
    }
    // `time_ms`, `t_us`: the unit as a suffix of a time column's name.
    let lower = n.to_ascii_lowercase();
    match lower.rsplit_once('_') {
        Some(("time" | "t", u @ ("s" | "ms" | "us"))) => u.to_string(),
        _ => String::new(),
    }
}

fn has_duplicates(names: &[String]) -> bool {
    let mut seen = std::collections::HashSet::with_capacity(names.len());
    !names.iter().all(|n| seen.insert(n.as_str()))
}

/// Makes names unique by appending ` #k` to repeats (k = column number), with a warning.
fn dedupe(names: &mut [String], warnings: &mut Vec<String>) {
    let mut seen: std::collections::HashSet<String> =
        std::collections::HashSet::with_capacity(names.len());
    for (i, name) in names.iter_mut().enumerate() {
        if name.is_empty() || seen.contains(name.as_str()) {
            let new = format!("{name} #{}", i + 1);
            warnings.push(format!(
                "column {} header '{}' is empty or repeated: named '{}'",
                i + 1,
                sanitize(name),
                sanitize(&new)
            ));
            *name = new;
        }
        seen.insert(name.clone());
    }
}

/// Writes `trace` as delimited text with a `time_s` column and one header row of
/// `name [unit]` cells (numbers in shortest round-trip form); the inverse of [`parse`].
pub fn write(trace: &Trace, sep: char, decimal_comma: bool) -> String {
    let num = |v: f64| {
        let s = format!("{v:e}");
        if decimal_comma {
            s.replace('.', ",")
        } else {
            s
        }
    };
    let mut out = String::from("time_s");
    for c in &trace.channels {
        out.push(sep);
        if c.unit.is_empty() {
            out.push_str(&c.name)
        } else {
            out.push_str(&format!("{} [{}]", c.name, c.unit))
        }
    }
    out.push('\n');
    for (k, t) in trace.time_s.iter().enumerate() {
        out.push_str(&num(*t));
        for c in &trace.channels {
            out.push(sep);
            out.push_str(&num(c.values[k]));
        }
        out.push('\n');
    }
    out
}
