//! Reading a pack's text: the schema gate first, then serde, with every error placed by the
//! document's own spans (the `toml` crate's spanned [`DeTable`]): the dotted key path
//! (`criteria[2].threshold.min.unit`, array indices from 0) and its 1-based line. No text is
//! scanned by hand, so comments, inline tables and quoted keys cannot mislead the placement.
//! Range checks beyond the types are `validate`'s.

use super::*;
use std::ops::Range as Span;
use toml::de::{DeTable, DeValue};
use toml::Spanned;

/// The spans of a parsed document, for placing errors.
pub(super) struct Spans<'a> {
    text: &'a str,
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
    pub(super) fn parse(text: &'a str) -> Self {
        Self {
            text,
            doc: DeTable::parse(text).ok(),
        }
    }

    /// 1-based line of a byte offset.
    pub(super) fn line_at(&self, offset: usize) -> usize {
        let end = offset.min(self.text.len());
        self.text.as_bytes()[..end]
            .iter()
            .filter(|&&b| b == b'\n')
            .count()
            + 1
    }

    /// The line of the deepest entry of `path` that exists: the key's own line for a key, the
    /// header's line for an array-of-tables element.
    pub(super) fn line(&self, path: &str) -> Option<usize> {
        let doc = self.doc.as_ref()?;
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
            let Some((s, v)) = next else { break };
            span = Some(s);
            value = Some(v.get_ref());
            table = v.get_ref().as_table();
        }
        span.map(|s| self.line_at(s.start))
    }

    /// The key path of the innermost entry at `at`: an entry whose key or value span contains
    /// it, else the table or array opened last before it (a `[header]` or `[[header]]` spans
    /// only its header line, and its keys follow it).
    pub(super) fn path_at(&self, at: &Span<usize>) -> String {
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
            let hit = entries
                .iter()
                .find(inside)
                .or_else(|| entries.iter().filter(opened_before).max_by_key(|e| e.start()));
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

/// The `schema` key must be present and equal to [`SCHEMA`] before anything else is read
/// (a newer schema may have keys this version would call unknown).
pub(super) fn check_schema(file: &str, text: &str, spans: &Spans) -> Result<(), InputError> {
    let table: toml::Table = toml::from_str(text).map_err(|e| de_error(file, spans, &e))?;
    let err = |message: String| {
        InputError::new(
            file,
            spans.line("schema").map(Location::Line),
            message,
            format!("the first line of a pack is `schema = \"{SCHEMA}\"`; see rules/README.md"),
        )
        .at_key("schema")
    };
    match table.get("schema") {
        None => Err(err("missing".into())),
        Some(toml::Value::String(s)) if s == SCHEMA => Ok(()),
        Some(toml::Value::String(s)) => Err(err(format!(
            "unsupported schema version `{s}`: this gfmcheck reads `{SCHEMA}`"
        ))),
        Some(v) => Err(err(format!(
            "must be the string \"{SCHEMA}\", found {}",
            v.type_str()
        ))),
    }
}

/// A serde/TOML error as an [`InputError`] with the key path and line at its span. For a
/// missing or unknown field the field's name (from serde's message) completes the path when
/// the span is the enclosing table.
pub(super) fn de_error(file: &str, spans: &Spans, e: &toml::de::Error) -> InputError {
    let message = e.message().trim().to_string();
    let (mut key, line) = match e.span() {
        Some(span) => (spans.path_at(&span), Some(spans.line_at(span.start))),
        None => (String::new(), None),
    };
    if let Some(f) = field_in_message(&message).filter(|f| !key.ends_with(f.as_str())) {
        key = join_key(&key, Some(f));
    }
    let fix = if message.contains("unknown field") {
        "remove or correct the key; every key is listed in rules/README.md"
    } else if message.contains("unknown variant") {
        "use one of the listed values (rules/README.md: metric catalogue, units)"
    } else {
        "see rules/README.md for the schema"
    };
    InputError::new(file, line.map(Location::Line), message, fix).at_key(key)
}

/// `` `x` `` from serde's "unknown field `x`" / "missing field `x`".
pub(super) fn field_in_message(message: &str) -> Option<String> {
    ["unknown field `", "missing field `"].iter().find_map(|p| {
        let rest = &message[message.find(p)? + p.len()..];
        Some(rest[..rest.find('`')?].to_string())
    })
}

/// `base.field`, or either alone when the other is empty.
pub(super) fn join_key(base: &str, field: Option<String>) -> String {
    match field {
        Some(f) if base.is_empty() => f,
        Some(f) => format!("{base}.{f}"),
        None => base.to_string(),
    }
}
