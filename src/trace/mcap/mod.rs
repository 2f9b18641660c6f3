//! MCAP reader: numeric time series from JSON- or protobuf-encoded messages.
//!
//! [`parse`] streams every message of an in-memory MCAP file through the `mcap` crate's
//! sans-IO reader with chunk, data-section and summary CRCs checked and the end magic
//! required, so a truncated or damaged file is an error naming a byte offset, never a
//! shortened trace. Each topic's messages are flattened into fields named with dots, and a
//! numeric field becomes the channel `<topic>.<field>` (the topic exactly as recorded, e.g.
//! `/plant.p_poi` or `/plant.meas.v_pu`), in the unit the writer used (MCAP states none, so
//! [`Channel::unit`] is empty).
//!
//! - **json** (schema encoding `jsonschema` or none): a message is a JSON object. A number
//!   is one sample per message; arrays of numbers, all of one length, are a batch of samples
//!   per message (`{"t": [..], "p": [..]}`). `null` is a missing value: it is read as NaN,
//!   which [`super::finish`] reports.
//! - **protobuf** (schema encoding `protobuf`: a FileDescriptorSet whose schema name is the
//!   full message name), decoded with prost-reflect. Every field the schema declares is read,
//!   proto3 defaults included, so all messages have the same fields; float, double and
//!   integer fields are numbers and repeated ones a batch. `google.protobuf.Timestamp` and
//!   `google.protobuf.Duration` are seconds.
//!
//! Rules, in the order they apply:
//! 1. **Layout.** The first message of a topic fixes its channels. If it holds a numeric
//!    array, the topic is batched: its arrays are the channels, and single numbers beside them
//!    are listed in a warning, not read. Every later message must hold the same numeric fields
//!    in the same form, or reading fails naming the message. Bool, enum, string, bytes, map
//!    and non-numeric array fields are never channels. They are listed in a warning, and
//!    numbers written as strings (`"3.14"`) are not converted.
//! 2. **Time.** [`ReadOptions::mcap_time_field`] names the field holding time in seconds,
//!    either relative to the topic (`t`) or in full (`/topic.t`). That field is the time axis,
//!    not a channel. A `Timestamp` time field gives seconds after the first message's stamp.
//!    With no field named, time is the messages' `log_time` in seconds after the first
//!    message (a warning says so, since `log_time` is often wall-clock time). Batched topics
//!    need a time field. Samples keep file order and [`super::finish`] rejects time that does
//!    not increase.
//! 3. **Topics.** Channel names in [`ReadOptions::keep`] select the topics they start with;
//!    without `keep`, a time field given as `/topic.t` selects its topic. A selected topic
//!    must have a supported encoding and the named time field, or reading fails at that topic.
//!    With nothing selected every topic is read, and a topic that gives no channels (another
//!    encoding, no numeric field, no such time field) is skipped with a warning; reading fails,
//!    listing every topic and why, when none is left. A message that cannot be decoded is an
//!    error in any topic that is read. Each topic has its own time axis, and topics are merged
//!    into one trace only when their axes are identical. Otherwise the error lists the topics
//!    and asks for `--keep` with channels of one topic.
//!
//! Not done here: other message encodings (ros1, cdr/ROS 2, flatbuffer, cbor, msgpack) are
//! reported by topic, encoding and schema, not decoded. Attachments and metadata records are
//! ignored. Messages are not re-sorted by `log_time`. Recursive protobuf types are expanded
//! only once along a path, and 64-bit integers above 2⁵³ are rounded to the nearest `f64`.
//! [`write_json`] writes traces for round-trip tests and synthetic fixtures.
//!
//! Layout: this file holds [`parse`] and [`write_json`], the topic selection and the types the
//! parts share (decoder, message leaves, faults, skipped topics); `container` reads the MCAP
//! records, `json` and `proto` flatten one message into leaves, `table` collects a topic's
//! leaves into columns, `time` gives each topic its time axis and merges the topics, and
//! `write` is the JSON MCAP writer.
//!
//! [`Channel::unit`]: super::Channel::unit

mod container;
mod json;
mod lengths;
mod proto;
mod table;
mod time;
mod write;

use super::{finish, sanitize, InputError, InputResult, Location, ReadOptions, Trace};
use container::for_each_message;
pub use container::{MAX_EXPANSION, MIN_DECOMPRESSED_BYTES};
use json::json_leaves;
use prost_reflect::MessageDescriptor;
use proto::{descriptor, proto_leaves};
use std::collections::HashMap;
use std::io::Read;
use std::sync::Arc;
use table::Table;
use time::{merge, time_axes};
use write::write_into;

const HINT_ENCODING: &str = "gfmcheck decodes MCAP messages encoded as json or protobuf only: \
     re-record the signals as JSON or protobuf messages, or export CSV";
const HINT_NUMBERS: &str = "channels come from numeric fields: write numbers as JSON numbers \
     (not strings) or as numeric protobuf fields";
const HINT_TIME: &str = "name the message field that holds time in seconds with \
     `mcap_time_field` (e.g. t or /topic.t)";
const HINT_LAYOUT: &str = "every message on a topic must hold the same numeric fields as its \
     first message: one number each, or arrays of one common length";

/// Reads the MCAP file `bytes` (named `file` in messages) into a [`Trace`] by the rules in
/// the module documentation: the byte-level entry of the fuzz target and tests, over [`read`].
/// It never panics: damaged or unsupported input gives a [`InputError`].
pub fn parse(file: &str, bytes: &[u8], opts: &ReadOptions) -> InputResult<Trace> {
    read(file, bytes, bytes.len() as u64, opts)
}

/// Reads an MCAP file of `len` bytes from `input`, decoding each message as it arrives
/// (messages are never kept): memory is the decoded columns of the topics read, plus one
/// record. Once a topic named by the options appears, topics that are not named are no
/// longer decoded and their columns are dropped.
pub fn read(file: &str, input: impl Read, len: u64, opts: &ReadOptions) -> InputResult<Trace> {
    let names = selecting_names(opts);
    let mut topics: Vec<TopicState> = Vec::new();
    let mut by_id: HashMap<u16, usize> = HashMap::new();
    let mut any_named = false;
    for_each_message(file, input, len, |message| {
        let k = match by_id.get(&message.channel.id) {
            Some(&k) => k,
            None => {
                let topic = TopicState::new(file, message.channel.clone(), &names);
                if topic.named && !any_named {
                    any_named = true;
                    topics.iter_mut().for_each(|t| t.table = None);
                }
                topics.push(topic);
                by_id.insert(message.channel.id, topics.len() - 1);
                topics.len() - 1
            }
        };
        topics[k].take(file, &message, any_named);
        Ok(())
    })?;
    if topics.is_empty() {
        return Err(InputError::new(
            file,
            None,
            "the file holds no messages",
            "the recording is empty: record or export the test again",
        ));
    }
    let mut skipped = Vec::new();
    let mut tables = Vec::new();
    for topic in topics.into_iter().filter(|t| t.named || !any_named) {
        match topic.decoder {
            Err(e) => return Err(e),
            Ok(None) if any_named => {
                return Err(InputError::new(
                    file,
                    Some(Location::Channel(topic.channel.topic.clone())),
                    unsupported(&topic.channel, topic.messages),
                    HINT_ENCODING,
                ))
            }
            Ok(None) => skipped.push(Skip::new(
                Why::Encoding,
                unsupported(&topic.channel, topic.messages),
            )),
            Ok(Some(_)) => match (topic.fault, topic.table) {
                (Some(fault), _) => return Err(fault),
                (None, Some(table)) => tables.push(table),
                (None, None) => {}
            },
        }
    }
    let axes = time_axes(file, tables, opts, any_named, &mut skipped)?;
    let (time_s, channels, meta) = merge(file, axes, &skipped)?;
    finish(file, time_s, channels, meta, opts, |k| {
        Location::Record(k + 1)
    })
}

/// One topic as recorded, for a listing of a file whose channels cannot be read (`inspect`).
#[derive(Debug, Clone, serde::Serialize)]
pub struct TopicSummary {
    /// The topic name.
    pub topic: String,
    /// The message encoding (`json`, `protobuf`, `cdr`, …).
    pub message_encoding: String,
    /// The schema's name, when the channel has a schema.
    pub schema: Option<String>,
    /// The schema's encoding (`jsonschema`, `protobuf`, `ros2msg`, …).
    pub schema_encoding: Option<String>,
    /// Messages on the topic.
    pub messages: usize,
    /// Whether gfmcheck decodes this encoding (json, protobuf).
    pub decodable: bool,
}

/// The topics of the MCAP file `input` (`len` bytes) with their encodings and message
/// counts, without decoding any message (the container is checked as by [`read`]).
pub fn topics(file: &str, input: impl Read, len: u64) -> InputResult<Vec<TopicSummary>> {
    let mut out: Vec<TopicSummary> = Vec::new();
    let mut by_id: HashMap<u16, usize> = HashMap::new();
    for_each_message(file, input, len, |m| {
        let k = *by_id.entry(m.channel.id).or_insert_with(|| {
            let ch = &m.channel;
            out.push(TopicSummary {
                topic: sanitize(&ch.topic),
                message_encoding: sanitize(&ch.message_encoding),
                schema: ch.schema.as_ref().map(|s| sanitize(&s.name)),
                schema_encoding: ch.schema.as_ref().map(|s| sanitize(&s.encoding)),
                messages: 0,
                decodable: matches!(Decoder::for_channel(file, ch), Ok(Some(_))),
            });
            out.len() - 1
        });
        out[k].messages += 1;
        Ok(())
    })?;
    Ok(out)
}

/// One MCAP channel while the file is read: its decoder, its columns so far, and the first
/// message that could not be decoded (an error only if the topic is read).
struct TopicState {
    channel: Arc<mcap::Channel<'static>>,
    /// Whether the options name this topic.
    named: bool,
    decoder: InputResult<Option<Decoder>>,
    table: Option<Table>,
    fault: Option<InputError>,
    messages: usize,
}

impl TopicState {
    fn new(file: &str, channel: Arc<mcap::Channel<'static>>, names: &[&str]) -> Self {
        let named = names.iter().any(|n| field_of(n, &channel.topic).is_some());
        let decoder = Decoder::for_channel(file, &channel);
        let table = match &decoder {
            Ok(Some(d)) => Some(Table::new(&channel.topic, d.label())),
            _ => None,
        };
        Self {
            channel,
            named,
            decoder,
            table,
            fault: None,
            messages: 0,
        }
    }

    /// Decodes one message into the columns, unless the topic is set aside (another topic is
    /// named, or an earlier message failed).
    fn take(&mut self, file: &str, m: &mcap::Message, any_named: bool) {
        self.messages += 1;
        if any_named && !self.named {
            return;
        }
        let (Ok(Some(decoder)), Some(table)) = (&self.decoder, self.table.as_mut()) else {
            return;
        };
        if let Err(fault) = decoder
            .leaves(&m.data)
            .and_then(|leaves| table.push(leaves, m.log_time))
        {
            let at = fault.at(file, &self.channel.topic, self.messages - 1, m.log_time);
            self.fault = Some(at);
            self.table = None;
        }
    }
}

/// Writes `trace` as an MCAP file with JSON messages on `topic` (schema encoding
/// `jsonschema`, zstd chunks, summary and CRCs). Unbatched, each sample is one message
/// `{"t": t, "<channel>": value, …}`; batched, each message holds up to 1000 samples as
/// arrays `{"t": [..], "<channel>": [..]}`. A message's `log_time` is its first sample's time
/// after the trace's first sample, in ns. Channel names are used as JSON keys verbatim, so a
/// channel named `t` or two channels of one name overwrite each other; units are not written
/// (MCAP has no convention for them) and a non-finite value is written as `null`. Reading the
/// result with `mcap_time_field = "t"` gives back the trace with channels named
/// `<topic>.<channel>`.
pub fn write_json(trace: &Trace, topic: &str, batched: bool) -> Vec<u8> {
    let mut out = Vec::new();
    write_into(&mut out, trace, topic, batched).expect("writing MCAP to memory cannot fail");
    out
}

/// The names that select topics: channel names in `keep` or, without `keep`, a time field
/// given as `/topic.field`. A topic is named when one of them starts with it; when no topic
/// is named, every topic is read.
fn selecting_names(opts: &ReadOptions) -> Vec<&str> {
    match (&opts.keep, &opts.mcap_time_field) {
        (Some(keep), _) => keep.iter().map(String::as_str).collect(),
        (None, Some(field)) => vec![field.as_str()],
        (None, None) => Vec::new(),
    }
}

/// The field part of `name` if it is `<topic>.<field>`.
fn field_of<'a>(name: &'a str, topic: &str) -> Option<&'a str> {
    name.strip_prefix(topic)?.strip_prefix('.')
}

/// Why a topic cannot be read: it names the topic, its message count and encodings.
fn unsupported(ch: &mcap::Channel, messages_read: usize) -> String {
    let schema = match ch.schema.as_deref() {
        Some(s) => format!(
            "schema '{}' (encoding '{}')",
            sanitize(&s.name),
            sanitize(&s.encoding)
        ),
        None => "no schema".to_string(),
    };
    format!(
        "topic '{}' ({}): message encoding '{}' with {schema} is not supported",
        sanitize(&ch.topic),
        messages(messages_read),
        sanitize(&ch.message_encoding)
    )
}

/// `1 message`, `3 messages`.
fn messages(n: usize) -> String {
    format!("{n} message{}", if n == 1 { "" } else { "s" })
}

/// How the messages of a channel are decoded.
enum Decoder {
    Json,
    Protobuf(MessageDescriptor),
}

impl Decoder {
    /// The decoder for `ch`, or `None` for an unsupported encoding.
    fn for_channel(file: &str, ch: &mcap::Channel) -> InputResult<Option<Self>> {
        let schema = ch.schema.as_deref();
        let schema_encoding = schema.map_or("", |s| s.encoding.as_str());
        match (ch.message_encoding.as_str(), schema) {
            ("json", _) if matches!(schema_encoding, "" | "jsonschema") => Ok(Some(Self::Json)),
            ("protobuf", Some(s)) if s.encoding == "protobuf" => {
                descriptor(file, &ch.topic, s).map(|d| Some(Self::Protobuf(d)))
            }
            _ => Ok(None),
        }
    }

    /// The encoding in words, e.g. `json` or `protobuf pkg.Msg`.
    fn label(&self) -> String {
        match self {
            Self::Json => "json".to_string(),
            Self::Protobuf(d) => format!("protobuf {}", sanitize(d.full_name())),
        }
    }

    /// The flattened fields of one message.
    fn leaves(&self, data: &[u8]) -> Result<Vec<Leaf>, Fault> {
        match self {
            Self::Json => json_leaves(data),
            Self::Protobuf(d) => proto_leaves(d, data),
        }
    }
}

/// A message that cannot be read: what is wrong and how to fix it.
struct Fault {
    what: String,
    hint: &'static str,
}

impl Fault {
    fn layout(what: String) -> Self {
        Self {
            what,
            hint: HINT_LAYOUT,
        }
    }

    /// The error for message `k` (0-based) on `topic`.
    fn at(self, file: &str, topic: &str, k: usize, log_time: u64) -> InputError {
        InputError::new(
            file,
            Some(Location::Channel(topic.to_string())),
            format!("message {} (log_time {log_time} ns): {}", k + 1, self.what),
            self.hint,
        )
    }
}

/// One flattened field of a message; `name` is relative to the topic.
struct Leaf {
    name: String,
    value: LeafValue,
}

enum LeafValue {
    /// One number.
    Scalar(Num),
    /// Numbers of a batch.
    Array(Vec<f64>),
    /// Not numeric: the kind in words, e.g. `string "3.14"`.
    Other(String),
}

#[derive(Clone, Copy)]
enum Num {
    /// A number (s for a time field).
    Real(f64),
    /// A `google.protobuf.Timestamp` (ns since the epoch).
    Stamp(i128),
}

/// `prefix.key`, or `key` at the top.
fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// A string value for messages: quoted, escaped and cut to 24 characters.
fn preview(s: &str) -> String {
    let cut: String = s.chars().take(24).collect();
    let more = if cut.len() < s.len() { "…" } else { "" };
    format!("string {}{more}", sanitize(&format!("{cut:?}")))
}

/// A topic that gives no channels, and why.
struct Skip {
    why: Why,
    reason: String,
}

#[derive(Clone, Copy, PartialEq)]
enum Why {
    Encoding,
    NoNumbers,
    Time,
}

impl Skip {
    fn new(why: Why, reason: String) -> Self {
        Self { why, reason }
    }

    fn hint(&self) -> &'static str {
        match self.why {
            Why::Encoding => HINT_ENCODING,
            Why::NoNumbers => HINT_NUMBERS,
            Why::Time => HINT_TIME,
        }
    }
}
