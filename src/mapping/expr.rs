//! What a mapping's right-hand side may be: a channel (its full name, or its description
//! alone when unambiguous: [`crate::trace::names`]), or a linear expression of channels with
//! constant factors: `Pa+Pb+Pc`, `P1-P2`, `2*P`, `P*0.5`, `P/1000`, `-P`, `0.5*P1 + 0.5*P2`.
//! A name is tried whole first, so channel names holding `+`, `-`, `*` or `/` still map as
//! themselves. Every term must have the same unit (the factors are plain numbers); the
//! result has that unit. No parentheses, products of channels or functions: the phase-power
//! keys (`p_abc`, `p_dq`, …) compute those.

use super::*;
use crate::trace::names::{Lookup, NameIndex};
use std::borrow::Cow;
use std::collections::HashMap;

/// Longest expression accepted (characters).
const MAX_EXPR_CHARS: usize = 1024;
/// Most operators (`+`, `-`, `*`, `/`) in one expression: with the length cap, this bounds
/// the parse (quadratic in the signs, linear in the factors of a term) to well under a second.
const MAX_OPERATORS: usize = 64;

/// Syntax reminder of every expression error.
const SYNTAX: &str = "a channel name (or its description alone), or channels with constant \
    factors joined by + and -: A+B+C, A-B, 2*A, A/1000, -A";

/// A trace with the index of its channel names, built once per mapping.
pub(super) struct Channels<'t> {
    trace: &'t Trace,
    index: NameIndex<'t>,
}

impl<'t> Channels<'t> {
    pub(super) fn new(trace: &'t Trace) -> Self {
        Self {
            trace,
            index: NameIndex::new(trace.channels.iter().map(|c| c.name.as_str())),
        }
    }

    /// The channel or expression `expr`, computed.
    pub(super) fn column(&self, file: &str, expr: &str) -> InputResult<Cow<'t, Chan>> {
        column(file, self.trace, &self.index, expr)
    }
}

/// The channel or expression `expr` of `trace` (whose names `index` holds), computed.
fn column<'t>(
    file: &str,
    trace: &'t Trace,
    index: &NameIndex<'_>,
    expr: &str,
) -> InputResult<Cow<'t, Chan>> {
    let expr = expr.trim();
    let found = || format!("channels found: {}", trace.channel_list());
    match index.find(expr) {
        Ok(k) => return Ok(Cow::Borrowed(&trace.channels[k])),
        Err(Lookup::Ambiguous(many)) => {
            return Err(err(
                file,
                format!(
                    "mapped channel '{}' is ambiguous: {}",
                    sanitize(expr),
                    many.iter()
                        .map(|n| sanitize(n))
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
                "give the full name, group prefix included",
            ))
        }
        Err(Lookup::Missing) => {}
    }
    let operators = expr
        .chars()
        .filter(|c| matches!(c, '+' | '-' | '*' | '/'))
        .count();
    if expr.chars().count() > MAX_EXPR_CHARS || operators > MAX_OPERATORS {
        return Err(err(
            file,
            format!(
                "mapping expression of {} characters and {operators} operators is too long",
                expr.chars().count()
            ),
            format!("at most {MAX_EXPR_CHARS} characters and {MAX_OPERATORS} operators"),
        ));
    }
    let Some(terms) = Parser::new(index, expr).from(0) else {
        return Err(err(
            file,
            format!(
                "mapped channel '{}' is not in the file, nor an expression of its channels",
                sanitize(expr)
            ),
            format!("write {SYNTAX}; {}", found()),
        ));
    };
    let chans: Vec<(f64, &Chan)> = terms
        .iter()
        .map(|&(f, k)| (f, &trace.channels[k]))
        .collect();
    let unit = &chans[0].1.unit;
    if let Some((_, other)) = chans
        .iter()
        .find(|(_, c)| normalize_unit(&c.unit) != normalize_unit(unit))
    {
        return Err(err(
            file,
            format!(
                "the terms of '{}' have different units ('{}' is in '{}', '{}' in '{}')",
                sanitize(expr),
                sanitize(&chans[0].1.name),
                sanitize(unit),
                sanitize(&other.name),
                sanitize(&other.unit)
            ),
            "combine channels of one unit; the factors are plain numbers",
        ));
    }
    let n = trace.time_s.len();
    let values: Vec<f64> = (0..n)
        .map(|k| chans.iter().map(|(f, c)| f * c.values[k]).sum())
        .collect();
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(InputError::new(
            file,
            Some(crate::error::Location::Record(k + 1)),
            format!(
                "the expression '{}' overflows to {} at sample {}",
                sanitize(expr),
                values[k],
                k + 1
            ),
            "use factors that keep the values finite",
        ));
    }
    Ok(Cow::Owned(Chan {
        name: expr.to_string(),
        unit: unit.clone(),
        values,
    }))
}

/// A linear expression as `(factor, channel index)` terms.
type Terms = Vec<(f64, usize)>;

/// Splits at `+`/`-` (memoised on the start of the rest, so the cost is quadratic in the
/// number of signs, not exponential) and resolves each term.
struct Parser<'i, 'a> {
    index: &'i NameIndex<'a>,
    text: &'i str,
    /// Byte positions of the `+`/`-` signs that may separate terms.
    signs: Vec<usize>,
    memo: HashMap<usize, Option<Terms>>,
}

impl<'i, 'a> Parser<'i, 'a> {
    fn new(index: &'i NameIndex<'a>, text: &'i str) -> Self {
        let signs = text
            .char_indices()
            .filter(|&(i, c)| i > 0 && matches!(c, '+' | '-'))
            .map(|(i, _)| i)
            .collect();
        Self {
            index,
            text,
            signs,
            memo: HashMap::new(),
        }
    }

    /// The terms of `text[start..]`.
    fn from(&mut self, start: usize) -> Option<Terms> {
        if let Some(done) = self.memo.get(&start) {
            return done.clone();
        }
        let mut parsed = self.term(&self.text[start..]).map(|t| vec![t]);
        let splits: Vec<usize> = self.signs.iter().copied().filter(|&p| p > start).collect();
        for p in splits {
            if parsed.is_some() {
                break;
            }
            let Some(left) = self.term(&self.text[start..p]) else {
                continue;
            };
            if let Some(mut right) = self.from(p + 1) {
                if self.text.as_bytes()[p] == b'-' {
                    right[0].0 = -right[0].0;
                }
                right.insert(0, left);
                parsed = Some(right);
            }
        }
        self.memo.insert(start, parsed.clone());
        parsed
    }

    /// One term: `NAME`, `-TERM`, `NUM*NAME`, `NAME*NUM`, `NAME/NUM`.
    fn term(&self, t: &str) -> Option<(f64, usize)> {
        let t = t.trim();
        if t.is_empty() {
            return None;
        }
        if let Ok(k) = self.index.find(t) {
            return Some((1.0, k));
        }
        if let Some(rest) = t.strip_prefix('-') {
            return self.term(rest).map(|(f, k)| (-f, k));
        }
        let number = |s: &str| s.trim().parse::<f64>().ok().filter(|x| x.is_finite());
        let name = |s: &str| self.index.find(s.trim()).ok();
        // Only at an ASCII `*` or `/`, so that `i + 1` is a character boundary.
        for (i, c) in t.char_indices().filter(|&(_, c)| matches!(c, '*' | '/')) {
            let (a, b) = (&t[..i], &t[i + 1..]);
            let found = match c {
                '*' => match (number(a), name(b)) {
                    (Some(f), Some(k)) => Some((f, k)),
                    _ => number(b).zip(name(a)),
                },
                '/' => number(b)
                    .filter(|d| *d != 0.0)
                    .zip(name(a))
                    .map(|(d, k)| (1.0 / d, k)),
                _ => None,
            };
            if found.is_some() {
                return found;
            }
        }
        None
    }
}
