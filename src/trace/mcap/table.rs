//! One topic's messages as a table of numeric columns: the first message fixes the layout
//! (single numbers, or arrays when any numeric field is one), every later message must hold the
//! same numeric fields in the same form, and the time field (or `log_time`) is split off to
//! give the topic's [`Axis`] of channels named `<topic>.<field>`.
//!
//! It does not decode payloads (`json`, `proto`), merge topics (`time`) or check that time
//! increases ([`crate::trace::finish`]).

use super::proto::TIMESTAMP;
use super::time::Axis;
use super::{field_of, messages, Fault, Leaf, LeafValue, Num, Skip, Why};
use crate::trace::{sanitize, Channel};
use std::collections::HashMap;

const LOG_TIME_NOTE: &str = "no time field given (--mcap-time-field): time is the messages' \
     log_time in s after the first message; log_time is when a message was logged (often \
     wall-clock time), not simulation time";

/// The numeric fields of one topic, column by column.
pub(super) struct Table {
    pub(super) topic: String,
    /// The encoding in words (see [`super::Decoder::label`]).
    encoding: String,
    /// Whether the channels are arrays (batches of samples per message).
    batched: bool,
    /// Numeric field names, relative to the topic, as in the first message.
    names: Vec<String>,
    /// Position of each name in `names`.
    index: HashMap<String, usize>,
    columns: Vec<Column>,
    /// `log_time` of each sample (ns).
    pub(super) log_time_ns: Vec<u64>,
    /// Fields of the first message that are not channels, with their kind.
    other: Vec<String>,
    messages: usize,
}

/// One numeric column, 8 bytes a sample: numbers as read; `Timestamp`s as seconds after the
/// column's first stamp (`stamp0_ns`), which keeps their nanosecond resolution.
#[derive(Clone, Default)]
struct Column {
    values: Vec<f64>,
    stamp0_ns: Option<i128>,
}

impl Column {
    fn push(&mut self, x: Num) {
        match x {
            Num::Real(v) => self.values.push(v),
            Num::Stamp(ns) => {
                let ns0 = *self.stamp0_ns.get_or_insert(ns);
                self.values.push((ns - ns0) as f64 / 1e9);
            }
        }
    }

    /// As a time axis: seconds (after the first stamp for `Timestamp`s), and whether stamped.
    fn into_time(self) -> (Vec<f64>, bool) {
        (self.values, self.stamp0_ns.is_some())
    }

    /// As a channel: seconds since the epoch for `Timestamp`s.
    fn into_values(self) -> Vec<f64> {
        match self.stamp0_ns {
            None => self.values,
            Some(ns0) => {
                let s0 = ns0 as f64 / 1e9;
                self.values.into_iter().map(|v| s0 + v).collect()
            }
        }
    }
}

impl Table {
    pub(super) fn new(topic: &str, encoding: String) -> Self {
        Self {
            topic: topic.to_string(),
            encoding,
            batched: false,
            names: Vec::new(),
            index: HashMap::new(),
            columns: Vec::new(),
            log_time_ns: Vec::new(),
            other: Vec::new(),
            messages: 0,
        }
    }

    /// Adds the samples of one message.
    pub(super) fn push(&mut self, leaves: Vec<Leaf>, log_time: u64) -> Result<(), Fault> {
        if self.messages == 0 {
            self.set_layout(&leaves)?;
        }
        self.messages += 1;
        let row = self.row(leaves)?;
        let n = self.samples_in(&row)?;
        for (column, value) in self.columns.iter_mut().zip(row) {
            match value {
                LeafValue::Scalar(x) => column.push(x),
                LeafValue::Array(v) => column.values.extend(v),
                LeafValue::Other(_) => {}
            }
        }
        self.log_time_ns.extend(std::iter::repeat_n(log_time, n));
        Ok(())
    }

    /// Takes the channels from the first message.
    fn set_layout(&mut self, leaves: &[Leaf]) -> Result<(), Fault> {
        self.batched = leaves
            .iter()
            .any(|l| matches!(l.value, LeafValue::Array(_)));
        for leaf in leaves {
            if !self.is_sample(&leaf.value) {
                self.other.push(format!(
                    "{} ({})",
                    sanitize(&leaf.name),
                    self.describe(&leaf.value)
                ));
            } else if self
                .index
                .insert(leaf.name.clone(), self.names.len())
                .is_some()
            {
                return Err(Fault::layout(format!(
                    "two fields are both named '{}'",
                    sanitize(&leaf.name)
                )));
            } else {
                self.names.push(leaf.name.clone());
            }
        }
        self.columns = vec![Column::default(); self.names.len()];
        Ok(())
    }

    /// Whether `value` has the form of a channel of this topic.
    fn is_sample(&self, value: &LeafValue) -> bool {
        match value {
            LeafValue::Scalar(_) => !self.batched,
            LeafValue::Array(_) => self.batched,
            LeafValue::Other(_) => false,
        }
    }

    fn describe(&self, value: &LeafValue) -> String {
        match value {
            LeafValue::Scalar(_) if self.batched => "a single number beside arrays".to_string(),
            LeafValue::Scalar(_) => "a number".to_string(),
            LeafValue::Array(v) => format!("an array of {} numbers", v.len()),
            LeafValue::Other(kind) => kind.clone(),
        }
    }

    /// The message's values in channel order; an error when its fields differ from message 1.
    fn row(&self, leaves: Vec<Leaf>) -> Result<Vec<LeafValue>, Fault> {
        let mut row: Vec<Option<LeafValue>> = std::iter::repeat_with(|| None)
            .take(self.names.len())
            .collect();
        let mut next = 0;
        for leaf in leaves {
            let found = if self.names.get(next) == Some(&leaf.name) {
                Some(next)
            } else {
                self.index.get(&leaf.name).copied()
            };
            let Some(i) = found else {
                if matches!(leaf.value, LeafValue::Array(_))
                    || (!self.batched && matches!(leaf.value, LeafValue::Scalar(_)))
                {
                    return Err(Fault::layout(format!(
                        "numeric field '{}' is not a numeric field of message 1",
                        sanitize(&leaf.name)
                    )));
                }
                continue;
            };
            if !self.is_sample(&leaf.value) {
                let want = if self.batched {
                    "an array of numbers"
                } else {
                    "a number"
                };
                return Err(Fault::layout(format!(
                    "field '{}' is {} here but {want} in message 1",
                    sanitize(&leaf.name),
                    self.describe(&leaf.value)
                )));
            }
            if row[i].replace(leaf.value).is_some() {
                return Err(Fault::layout(format!(
                    "two fields are both named '{}'",
                    sanitize(&leaf.name)
                )));
            }
            next = i + 1;
        }
        row.into_iter()
            .zip(&self.names)
            .map(|(value, name)| {
                value.ok_or_else(|| {
                    Fault::layout(format!(
                        "field '{}' of message 1 is missing",
                        sanitize(name)
                    ))
                })
            })
            .collect()
    }

    /// Samples in a message: 1, or the common length of its arrays.
    fn samples_in(&self, row: &[LeafValue]) -> Result<usize, Fault> {
        if !self.batched {
            return Ok(1);
        }
        let len = |v: &LeafValue| {
            if let LeafValue::Array(a) = v {
                a.len()
            } else {
                0
            }
        };
        let n = row.first().map_or(0, len);
        match row.iter().position(|v| len(v) != n) {
            None => Ok(n),
            Some(i) => Err(Fault::layout(format!(
                "arrays of different lengths: '{}' has {n} values, '{}' has {}",
                sanitize(&self.names[0]),
                sanitize(&self.names[i]),
                len(&row[i])
            ))),
        }
    }

    /// The topic as it appears in skip reasons: name, message count, encoding.
    fn title(&self) -> String {
        format!(
            "topic '{}' ({}, {})",
            sanitize(&self.topic),
            messages(self.messages),
            self.encoding
        )
    }

    /// Splits off the time axis and turns the other columns into channels.
    pub(super) fn into_axis(mut self, time_field: Option<&str>, t0: u64) -> Result<Axis, Skip> {
        let (time_s, note) = self.take_time(time_field, t0)?;
        if self.names.is_empty() {
            return Err(self.no_numbers(time_field.is_some()));
        }
        let mut notes: Vec<String> = note.into_iter().collect();
        if !self.other.is_empty() {
            notes.push(format!(
                "topic '{}': fields that are not channels: {}",
                sanitize(&self.topic),
                self.other.join(", ")
            ));
        }
        let channels = self
            .names
            .iter()
            .zip(self.columns)
            .map(|(name, column)| Channel {
                name: format!("{}.{}", self.topic, name),
                unit: String::new(),
                values: column.into_values(),
            })
            .collect();
        Ok(Axis {
            topic: self.topic,
            encoding: self.encoding,
            time_s,
            channels,
            notes,
        })
    }

    /// Takes out the time field's column (or takes `log_time` when no field is named): time in
    /// seconds, and a note for the warnings on how it was read.
    fn take_time(
        &mut self,
        time_field: Option<&str>,
        t0: u64,
    ) -> Result<(Vec<f64>, Option<String>), Skip> {
        let Some(field) = time_field else {
            if self.batched {
                let why = "messages hold arrays (batches of samples), so time must come from \
                           a field, and none is named";
                return Err(Skip::new(Why::Time, format!("{}: {why}", self.title())));
            }
            let time_s = self
                .log_time_ns
                .iter()
                .map(|&ns| (i128::from(ns) - i128::from(t0)) as f64 / 1e9)
                .collect();
            return Ok((time_s, Some(LOG_TIME_NOTE.to_string())));
        };
        let i = self.time_column(field)?;
        let name = self.names.remove(i);
        let (time_s, stamped) = self.columns.remove(i).into_time();
        let note = stamped.then(|| {
            format!(
                "time field '{}.{}' is a {TIMESTAMP}: time is s after the first message's stamp",
                sanitize(&self.topic),
                sanitize(&name)
            )
        });
        Ok((time_s, note))
    }

    /// Why the topic gives no channel, listing its other fields.
    fn no_numbers(&self, has_time: bool) -> Skip {
        let besides = if has_time { " besides time" } else { "" };
        let fields = if self.other.is_empty() {
            "no other fields".to_string()
        } else {
            format!("fields: {}", self.other.join(", "))
        };
        Skip::new(
            Why::NoNumbers,
            format!("{}: no numeric field{besides}; {fields}", self.title()),
        )
    }

    /// The column of the time field (`t` or `/topic.t`).
    fn time_column(&self, field: &str) -> Result<usize, Skip> {
        let found = field_of(field, &self.topic)
            .into_iter()
            .chain([field])
            .find_map(|f| self.names.iter().position(|n| n == f));
        found.ok_or_else(|| {
            let numeric: Vec<String> = self.names.iter().take(20).map(|n| sanitize(n)).collect();
            Skip::new(
                Why::Time,
                format!(
                    "{}: no numeric field '{}' for time (numeric fields: {})",
                    self.title(),
                    sanitize(field),
                    if numeric.is_empty() {
                        "none".to_string()
                    } else {
                        numeric.join(", ")
                    }
                ),
            )
        })
    }
}
