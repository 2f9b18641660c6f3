//! (Binary module.) Renders command results for a person (`text`) or a script (`json`, `csv`).
//!
//! Results arrive as serde values: one record (a JSON object) or many rows (objects with the
//! same keys). JSON is the serde rendering itself; CSV flattens nested objects with dotted
//! keys and writes `null` as an empty cell; text aligns `key  value` pairs or columns with
//! numbers rounded for reading (JSON and CSV keep 15 significant digits, `numfmt::tidy`: no
//! binary noise). This module makes no
//! decisions about content.

use gfmcheck::report::flatten_value;
use gfmcheck::{Error, Result};
use serde::Serialize;
use serde_json::{Map, Value};

/// Output format of the bound commands.
#[derive(Debug, Clone, Copy, PartialEq, Eq, clap::ValueEnum)]
pub enum Format {
    /// Aligned table for a person.
    Text,
    /// JSON (pretty-printed, snake_case keys with units).
    Json,
    /// CSV with a header row.
    Csv,
}

fn cell(v: &Value, rounded: bool) -> String {
    match v {
        Value::Null => String::new(),
        Value::String(s) => s.clone(),
        Value::Number(n) if rounded => match n.as_f64() {
            Some(x) if n.is_f64() => format_sig(x),
            _ => n.to_string(),
        },
        // Numbers read as a list apart by spaces; sentences (warnings, notes) need a mark.
        Value::Array(a) => a.iter().map(|x| cell(x, rounded)).collect::<Vec<_>>().join(
            if a.iter().any(Value::is_string) {
                "; "
            } else {
                " "
            },
        ),
        other => other.to_string(),
    }
}

/// Six significant digits, without exponent for ordinary magnitudes.
fn format_sig(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !(1e-4..1e6).contains(&x.abs()) {
        return format!("{x:.5e}");
    }
    let digits = (5 - x.abs().log10().floor() as i32).clamp(0, 9) as usize;
    let s = format!("{x:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn rows_of<T: Serialize>(rows: &[T]) -> Result<Vec<Vec<(String, Value)>>> {
    rows.iter()
        .map(|r| {
            let mut v = serde_json::to_value(r).map_err(render)?;
            gfmcheck::numfmt::tidy_json(&mut v);
            Ok(flatten_value(&v))
        })
        .collect()
}

/// Renders one record.
pub fn record<T: Serialize>(value: &T, format: Format) -> Result<String> {
    match format {
        Format::Json => Ok(gfmcheck::numfmt::to_json_pretty(value).map_err(render)? + "\n"),
        Format::Csv => rows(std::slice::from_ref(value), Format::Csv),
        Format::Text => {
            let fields = rows_of(std::slice::from_ref(value))?
                .pop()
                .unwrap_or_default();
            let w = fields.iter().map(|(k, _)| k.len()).max().unwrap_or(0);
            Ok(fields
                .iter()
                .map(|(k, v)| format!("{k:<w$}  {}\n", cell(v, true)))
                .collect())
        }
    }
}

/// Renders rows that share keys.
pub fn rows<T: Serialize>(rows: &[T], format: Format) -> Result<String> {
    if format == Format::Json {
        return Ok(gfmcheck::numfmt::to_json_pretty(rows).map_err(render)? + "\n");
    }
    let flat = rows_of(rows)?;
    let header: Vec<String> = flat
        .first()
        .map(|r| r.iter().map(|(k, _)| k.clone()).collect())
        .unwrap_or_default();
    let body: Vec<Vec<String>> = flat
        .iter()
        .map(|r| {
            r.iter()
                .map(|(_, v)| cell(v, format == Format::Text))
                .collect()
        })
        .collect();
    if format == Format::Csv {
        return csv_text(&header, &body);
    }
    let widths: Vec<usize> = (0..header.len())
        .map(|c| {
            std::iter::once(&header[c])
                .chain(body.iter().map(|r| &r[c]))
                .map(|s| s.chars().count())
                .max()
                .unwrap_or(0)
        })
        .collect();
    let line = |cells: &[String]| {
        cells
            .iter()
            .zip(&widths)
            .map(|(s, w)| format!("{s:>w$}"))
            .collect::<Vec<_>>()
            .join("  ")
            .trim_end()
            .to_string()
            + "\n"
    };
    Ok(std::iter::once(line(&header))
        .chain(body.iter().map(|r| line(r)))
        .collect())
}

fn render(e: impl std::fmt::Display) -> Error {
    Error::Render(e.to_string())
}

/// CSV text of a header and rows (RFC 4180 quoting by the csv crate).
pub fn csv_text(header: &[String], body: &[Vec<String>]) -> Result<String> {
    let mut w = csv::Writer::from_writer(Vec::new());
    for rec in std::iter::once(header).chain(body.iter().map(Vec::as_slice)) {
        w.write_record(rec).map_err(render)?;
    }
    let bytes = w.into_inner().map_err(render)?;
    String::from_utf8(bytes).map_err(render)
}

/// A JSON object from key/value pairs, for command outputs assembled from several results.
pub fn object(pairs: impl IntoIterator<Item = (&'static str, Value)>) -> Value {
    Value::Object(
        pairs
            .into_iter()
            .map(|(k, v)| (k.to_string(), v))
            .collect::<Map<_, _>>(),
    )
}
