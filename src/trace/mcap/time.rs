//! Time across topics: every decoded topic gets its time axis (a named time field, or
//! `log_time` after the file's first message), topics without channels or time are set aside
//! with their reason, and the rest become one trace when their axes are identical, with the
//! read notes, skip reasons and revision in its metadata. Axes that differ, two channels of one
//! name, or no topic left are errors.
//!
//! It does not interpolate, re-sort or align axes that differ: a trace has one time axis.

use super::table::Table;
use super::{Skip, Why, HINT_TIME};
use crate::trace::{sanitize, Channel, InputError, InputResult, Location, ReadOptions, TraceMeta};
use std::collections::HashSet;

/// One topic's time axis and channels.
pub(super) struct Axis {
    pub(super) topic: String,
    pub(super) encoding: String,
    pub(super) time_s: Vec<f64>,
    pub(super) channels: Vec<Channel>,
    /// Warnings about how the topic was read.
    pub(super) notes: Vec<String>,
}

/// Time axes of the decoded topics. A named topic that lacks its time field is an error; any
/// other topic without channels is added to `skipped`.
pub(super) fn time_axes(
    file: &str,
    tables: Vec<Table>,
    opts: &ReadOptions,
    named: bool,
    skipped: &mut Vec<Skip>,
) -> InputResult<Vec<Axis>> {
    let t0 = tables
        .iter()
        .filter_map(|t| t.log_time_ns.iter().min())
        .min()
        .copied()
        .unwrap_or(0);
    let mut axes = Vec::new();
    for table in tables {
        let topic = table.topic.clone();
        match table.into_axis(opts.mcap_time_field.as_deref(), t0) {
            Ok(axis) => axes.push(axis),
            Err(skip) if named && skip.why == Why::Time => {
                return Err(InputError::new(
                    file,
                    Some(Location::Channel(topic)),
                    skip.reason,
                    HINT_TIME,
                ))
            }
            Err(skip) => skipped.push(skip),
        }
    }
    Ok(axes)
}

/// One trace from the topics' axes, which must be identical.
pub(super) fn merge(
    file: &str,
    axes: Vec<Axis>,
    skipped: &[Skip],
) -> InputResult<(Vec<f64>, Vec<Channel>, TraceMeta)> {
    let Some(first) = axes.first() else {
        return Err(nothing_read(file, skipped));
    };
    if axes.iter().any(|a| a.time_s != first.time_s) {
        return Err(axes_differ(file, &axes));
    }
    let mut meta = TraceMeta {
        revision: revision(&axes),
        ..TraceMeta::default()
    };
    for note in axes.iter().flat_map(|a| &a.notes) {
        if !meta.warnings.contains(note) {
            meta.warnings.push(note.clone());
        }
    }
    meta.warnings
        .extend(skipped.iter().map(|s| format!("skipped {}", s.reason)));
    let mut time_s = None;
    let mut channels = Vec::new();
    for axis in axes {
        time_s.get_or_insert(axis.time_s);
        channels.extend(axis.channels);
    }
    check_unique(file, &channels)?;
    Ok((time_s.unwrap_or_default(), channels, meta))
}

fn check_unique(file: &str, channels: &[Channel]) -> InputResult<()> {
    let mut seen = HashSet::new();
    match channels.iter().find(|c| !seen.insert(c.name.as_str())) {
        None => Ok(()),
        Some(c) => Err(InputError::new(
            file,
            Some(Location::Channel(c.name.clone())),
            "two fields are both read as this channel (a key with dots collides with a nested \
             object, or a topic is recorded on two channels)",
            "rename one of the fields, or record the topic once",
        )),
    }
}

/// No topic gave channels: every reason, with the hints that fit.
fn nothing_read(file: &str, skipped: &[Skip]) -> InputError {
    let reasons: Vec<&str> = skipped.iter().map(|s| s.reason.as_str()).collect();
    let mut hints: Vec<&str> = Vec::new();
    for hint in skipped.iter().map(Skip::hint) {
        if !hints.contains(&hint) {
            hints.push(hint);
        }
    }
    InputError::new(
        file,
        None,
        format!("no topic gives numeric channels: {}", reasons.join("; ")),
        hints.join("; "),
    )
}

fn axes_differ(file: &str, axes: &[Axis]) -> InputError {
    let list: Vec<String> = axes
        .iter()
        .map(|a| {
            let (t0, t1) = (
                a.time_s.first().copied().unwrap_or(0.0),
                a.time_s.last().copied().unwrap_or(0.0),
            );
            format!(
                "'{}' ({} samples, {t0} … {t1} s)",
                sanitize(&a.topic),
                a.time_s.len()
            )
        })
        .collect();
    let example = axes
        .iter()
        .flat_map(|a| &a.channels)
        .next()
        .map_or_else(String::new, |c| {
            format!(" (e.g. `keep` '{}')", sanitize(&c.name))
        });
    InputError::new(
        file,
        None,
        format!(
            "{} topics hold numeric fields on different time axes: {}",
            axes.len(),
            list.join(", ")
        ),
        format!(
            "a trace has one time axis: pass `keep` with channels of one topic{example}, or \
             record all signals on one topic"
        ),
    )
}

/// `MCAP (protobuf pkg.Msg)` for one protobuf topic, else e.g. `MCAP (json, 2 topics)`.
fn revision(axes: &[Axis]) -> String {
    if let [one] = axes {
        if one.encoding.starts_with("protobuf") {
            return format!("MCAP ({})", one.encoding);
        }
    }
    let mut families: Vec<&str> = Vec::new();
    for family in axes
        .iter()
        .map(|a| a.encoding.split(' ').next().unwrap_or(""))
    {
        if !families.contains(&family) {
            families.push(family);
        }
    }
    let s = if axes.len() == 1 { "" } else { "s" };
    format!("MCAP ({}, {} topic{s})", families.join("+"), axes.len())
}
