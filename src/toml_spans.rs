//! Placing errors in TOML documents by the document's own spans (the `toml` crate's spanned
//! [`DeTable`]): the dotted key path of an error (`criteria[2].threshold.min.unit`, array
//! indices from 0) and the 1-based line of a key path. Used by every TOML input (rule packs,
//! conditions files). No text is scanned by hand, so comments, inline tables and quoted keys
//! cannot mislead the placement.

use crate::error::{InputError, Location};
use std::ops::Range as Span;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The spans of a parsed document, for placing errors.
pub struct Spans<'a> {
    /// Byte offset of every `\n` in the text, ascending (a line lookup is a binary search).
    newlines: Vec<usize>,
    doc: Option<Spanned<DeTable<'a>>>,
}

/// One step of a key path.
enum Step<'p> {
    Key(&'p str),
    Index(usize),
}

/// `a.b[2].c` → `a`, `b`, `[2]`, `c`.
fn steps(path: &str) -> Vec<Step<'_>> {
    let mut out = Vec::new();
    for part in path.split('.').filter(|p| !p.is_empty()) {
        let (name, rest) = part.split_once('[').unwrap_or((part, ""));
        if !name.is_empty() {
            out.push(Step::Key(name));
        }
        out.extend(
            rest.split('[')
                .filter_map(|i| i.trim_end_matches(']').parse().ok())
                .map(Step::Index),
        );
    }
    out
}

impl<'a> Spans<'a> {
    /// Parses `text` for its spans (a document that does not parse has none).
    pub fn parse(text: &'a str) -> Self {
        Self {
            newlines: text
                .bytes()
                .enumerate()
                .filter(|&(_, b)| b == b'\n')
                .map(|(i, _)| i)
                .collect(),
            doc: DeTable::parse(text).ok(),
        }
    }

    /// 1-based line of a byte offset.
    pub fn line_at(&self, offset: usize) -> usize {
        self.newlines.partition_point(|&n| n < offset) + 1
    }

    /// The line of the deepest entry of `path` that exists: the key's own line for a key, the
    /// header's line for an array-of-tables element.
    pub fn line(&self, path: &str) -> Option<usize> {
        self.walk(path).map(|(line, _)| line)
    }

    /// The line of `path`'s own entry, only when the whole path exists.
    pub fn line_of_key(&self, path: &str) -> Option<usize> {
        self.walk(path)
            .filter(|&(_, whole)| whole)
            .map(|(line, _)| line)
    }

    /// The line of the deepest entry of `path` that exists, and whether that is all of it.
    fn walk(&self, path: &str) -> Option<(usize, bool)> {
        let doc = self.doc.as_ref()?;
        let mut whole = true;
        let mut span: Option<Span<usize>> = None;
        let mut value: Option<&DeValue> = None;
        let mut table: Option<&DeTable> = Some(doc.get_ref());
        for step in steps(path) {
            let next = match (step, table, value) {
                (Step::Key(k), Some(t), _) => t
                    .iter()
                    .find(|(key, _)| key.get_ref().as_ref() == k)
                    .map(|(key, v)| (key.span(), v)),
                (Step::Index(i), _, Some(DeValue::Array(a))) => a.get(i).map(|v| (v.span(), v)),
                _ => None,
            };
            let Some((s, v)) = next else {
                whole = false;
                break;
            };
            span = Some(s);
            value = Some(v.get_ref());
            table = v.get_ref().as_table();
        }
        span.map(|s| (self.line_at(s.start), whole))
    }

    /// The key path of the innermost entry at `at`: an entry whose key or value span contains
    /// it, else the table or array opened last before it (a `[header]` or `[[header]]` spans
    /// only its header line, and its keys follow it).
    pub fn path_at(&self, at: &Span<usize>) -> String {
        let Some(doc) = self.doc.as_ref() else {
            return String::new();
        };
        let mut path = String::new();
        let mut entries = table_entries(doc.get_ref());
        loop {
            let inside = |e: &&Entry| contains(&e.key, at) || contains(&e.value.span(), at);
            let opened_before = |e: &&Entry| {
                matches!(e.value.get_ref(), DeValue::Table(_) | DeValue::Array(_))
                    && e.start() <= at.start
            };
            let hit = entries.iter().find(inside).or_else(|| {
                entries
                    .iter()
                    .filter(opened_before)
                    .max_by_key(|e| e.start())
            });
            let Some(e) = hit else { break };
            if !path.is_empty() && !e.step.starts_with('[') {
                path.push('.');
            }
            path.push_str(&e.step);
            if contains(&e.key, at) {
                break;
            }
            entries = match e.value.get_ref() {
                DeValue::Table(t) => table_entries(t),
                DeValue::Array(a) => a
                    .iter()
                    .enumerate()
                    .map(|(i, value)| Entry {
                        step: format!("[{i}]"),
                        value,
                        key: 0..0,
                    })
                    .collect(),
                _ => break,
            };
        }
        path
    }
}

/// A table entry or array element: its path step, value and key span (empty for elements).
struct Entry<'d, 'i> {
    step: String,
    value: &'d Spanned<DeValue<'i>>,
    key: Span<usize>,
}

impl Entry<'_, '_> {
    fn start(&self) -> usize {
        let v = self.value.span().start;
        if self.key.is_empty() {
            v
        } else {
            v.min(self.key.start)
        }
    }
}

fn table_entries<'d, 'i>(t: &'d DeTable<'i>) -> Vec<Entry<'d, 'i>> {
    t.iter()
        .map(|(k, value)| Entry {
            step: k.get_ref().to_string(),
            value,
            key: k.span(),
        })
        .collect()
}

fn contains(outer: &Span<usize>, inner: &Span<usize>) -> bool {
    outer.start <= inner.start && inner.end <= outer.end && outer.start < outer.end
}

impl Spans<'_> {
    /// A serde/TOML error as an [`InputError`] with the key path and line at its span; for a
    /// missing or unknown field the field's name (from serde's message) completes the path
    /// when the span is the enclosing table.
    pub fn error(&self, file: &str, e: &toml::de::Error, fix: &str) -> InputError {
        let message = e.message().trim().to_string();
        let (mut key, line) = match e.span() {
            Some(span) => (self.path_at(&span), Some(self.line_at(span.start))),
            None => (String::new(), None),
        };
        if let Some(f) = field_in_message(&message).filter(|f| !key.ends_with(f.as_str())) {
            key = join_key(&key, Some(f));
        }
        InputError::new(file, line.map(Location::Line), message, fix).at_key(key)
    }
}

/// `` `x` `` from serde's "unknown field `x`" / "missing field `x`".
pub fn field_in_message(message: &str) -> Option<String> {
    ["unknown field `", "missing field `"].iter().find_map(|p| {
        let rest = &message[message.find(p)? + p.len()..];
        Some(rest[..rest.find('`')?].to_string())
    })
}

/// `base.field`, or either alone when the other is empty.
pub fn join_key(base: &str, field: Option<String>) -> String {
    match field {
        Some(f) if base.is_empty() => f,
        Some(f) => format!("{base}.{f}"),
        None => base.to_string(),
    }
}
