//! Places a declared value that is out of range in the conditions file that declared it.
//!
//! The engine's range errors name the library field (`scr`, `dtheta_deg`, `dip_tol_pu`: the
//! conditions file's keys) and the binary shows them with the flag that sets it. When the value came
//! from a conditions file, not a flag, the message must name that file, the key and its line
//! instead. The declaring layer is the last one (files, then inline declarations, then the
//! flags, as [`Declaration::resolve`] applies them) whose own value fails the same check;
//! an error no single layer explains is returned unchanged. It does not validate anything
//! itself.

use crate::declaration::Declaration;
use crate::error::{num, Error, InputError, Location};
use crate::toml_spans::Spans;

/// A conditions file as read: its name and text.
pub(super) struct DeclaredFile {
    pub name: String,
    pub text: String,
}

/// Sections a conditions value lives in, searched in this order.
const SECTIONS: [&str; 5] = [
    "test",
    "network",
    "network.filter",
    "operating_point",
    "bound",
];

/// `e` (a conditions or settings range error) placed in the file of `layers` (the first
/// `files.len()` layers are `files`) that declares its value, when one does and no later
/// layer does; otherwise `e`.
pub(super) fn place(
    e: Error,
    layers: &[Declaration],
    files: &[DeclaredFile],
    declares: impl Fn(&Declaration, &str) -> bool,
) -> Error {
    let (field, value, reason) = match &e {
        Error::Conditions {
            field,
            value,
            reason,
        }
        | Error::Settings {
            field,
            value,
            reason,
        } => (*field, *value, reason),
        _ => return e,
    };
    let Some(k) = layers.iter().rposition(|d| declares(d, field)) else {
        return e;
    };
    let Some(file) = files.get(k) else {
        return e;
    };
    let spans = Spans::parse(&file.text);
    let Some((key, line)) = SECTIONS.iter().find_map(|s| {
        let key = format!("{s}.{field}");
        spans.line_of_key(&key).map(|l| (key, l))
    }) else {
        return e;
    };
    InputError::new(
        &file.name,
        Some(Location::Line(line)),
        format!("{} is out of range: {reason}", num(value)),
        format!("correct it in the file, or override it with `{field}`"),
    )
    .at_key(key)
    .into()
}

/// Whether `d` alone declares `field` with a value its range check refuses (the test
/// conditions' or the bound settings').
pub(super) fn declares_invalid(d: &Declaration, field: &str) -> bool {
    let r = Declaration::resolve([d]);
    let refuses = |e: Option<Error>| matches!(e, Some(Error::Conditions { field: f, .. } | Error::Settings { field: f, .. }) if f == field);
    refuses(r.conditions.validate().err()) || refuses(r.bound.validate().err())
}
