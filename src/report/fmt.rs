//! Text pieces of the reports: Markdown escaping of input text, quantities with units (numbers
//! through [`crate::numfmt`]: four significant digits), and the leaves of a serde value as
//! dotted rows.

use crate::numfmt::sig;
use serde_json::Value as Json;

/// Markdown escaping of input text: HTML entities for `&`, `<`, `>`; `\|` for table cells;
/// line breaks become spaces.
pub(super) fn md_escape(s: &str) -> String {
    let mut out = String::with_capacity(s.len());
    for c in s.chars() {
        match c {
            '&' => out.push_str("&amp;"),
            '<' => out.push_str("&lt;"),
            '>' => out.push_str("&gt;"),
            '|' => out.push_str("\\|"),
            '\r' | '\n' => out.push(' '),
            c => out.push(c),
        }
    }
    out
}

/// Four significant digits ([`sig`]).
pub(super) fn num(x: f64) -> String {
    sig(x, 4)
}

/// `x` with its unit, or an em dash when absent.
pub(super) fn qty(x: Option<f64>, unit: &str) -> String {
    match x {
        Some(x) if unit.is_empty() => num(x),
        Some(x) => format!("{} {unit}", num(x)),
        None => "—".into(),
    }
}

/// A time in seconds shown in milliseconds.
pub(super) fn ms(t_s: f64) -> String {
    format!("{} ms", num(t_s * 1e3))
}

// ---------------------------------------------------------------------------------------------
// The view: everything the templates print, as strings

/// The leaves of a JSON value as `(dotted.key, value)` pairs, in key order.
pub fn flatten_value(v: &Json) -> Vec<(String, Json)> {
    let mut out = Vec::new();
    flatten("", v, &mut out);
    out
}

pub(super) fn flatten(prefix: &str, v: &Json, out: &mut Vec<(String, Json)>) {
    match v {
        Json::Object(m) => {
            for (k, x) in m {
                let key = if prefix.is_empty() {
                    k.clone()
                } else {
                    format!("{prefix}.{k}")
                };
                flatten(&key, x, out);
            }
        }
        other => out.push((prefix.to_string(), other.clone())),
    }
}
