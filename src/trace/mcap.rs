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

use super::{
    finish, sanitize, Channel, Location, ReadOptions, Trace, TraceError, TraceMeta, TraceResult,
};
use mcap::records::MessageHeader;
use mcap::sans_io::{LinearReaderOptions, MessageReadEvent, MessageReader};
use mcap::{McapError, Message, Schema, MAGIC};
use prost_reflect::prost::Message as _;
use prost_reflect::prost_types::FileDescriptorSet;
use prost_reflect::{
    DescriptorPool, DynamicMessage, FieldDescriptor, Kind, MessageDescriptor, ReflectMessage,
    Value as Proto,
};
use serde_json::{Map, Value as Json};
use std::collections::{BTreeMap, HashMap, HashSet};
use std::io::Cursor;
use std::sync::Arc;

/// Largest record, or record inside a chunk, that is read (bytes): a damaged length cannot
/// make the reader allocate more.
const RECORD_LIMIT: usize = 256 << 20;
/// Most fields walked in one protobuf message, nested fields included: a damaged or
/// adversarial schema cannot make one message take unbounded time.
const FIELD_LIMIT: usize = 100_000;
/// Most samples per message written by [`write_json`] when batched.
const BATCH: usize = 1000;
/// Protobuf well-known types read as seconds.
const TIMESTAMP: &str = "google.protobuf.Timestamp";
const DURATION: &str = "google.protobuf.Duration";

const HINT_ENCODING: &str = "gfmcheck decodes MCAP messages encoded as json or protobuf only: \
     re-record the signals as JSON or protobuf messages, or export CSV";
const HINT_NUMBERS: &str = "channels come from numeric fields: write numbers as JSON numbers \
     (not strings) or as numeric protobuf fields";
const HINT_TIME: &str = "name the message field that holds time in seconds with \
     --mcap-time-field (e.g. t or /topic.t)";
const HINT_LAYOUT: &str = "every message on a topic must hold the same numeric fields as its \
     first message: one number each, or arrays of one common length";
const HINT_JSON: &str = "each message must be one JSON object (NaN and Infinity are not JSON; \
     write null for a missing value)";
const HINT_PROTO: &str = "the message does not match its protobuf schema; re-record the file";
const HINT_DAMAGED: &str = "the file is damaged: copy or export it again";
const LOG_TIME_NOTE: &str = "no time field given (--mcap-time-field): time is the messages' \
     log_time in s after the first message; log_time is when a message was logged (often \
     wall-clock time), not simulation time";

/// Reads the MCAP file `bytes` (named `file` in messages) into a [`Trace`] by the rules in
/// the module documentation. This is the byte-level entry used by [`super::read`] and the
/// fuzz target. It never panics: damaged or unsupported input gives a [`TraceError`].
pub fn parse(file: &str, bytes: &[u8], opts: &ReadOptions) -> TraceResult<Trace> {
    check_magic(file, bytes)?;
    let topics = read_topics(file, bytes)?;
    if topics.is_empty() {
        return Err(TraceError::new(
            file,
            None,
            "the file holds no messages",
            "the recording is empty: record or export the test again",
        ));
    }
    let (chosen, named) = select(&topics, opts);
    let mut skipped = Vec::new();
    let mut tables = Vec::new();
    for topic in chosen {
        match decode(file, topic)? {
            Some(table) => tables.push(table),
            None if named => {
                return Err(TraceError::new(
                    file,
                    Some(Location::Channel(topic.channel.topic.clone())),
                    unsupported(topic),
                    HINT_ENCODING,
                ))
            }
            None => skipped.push(Skip::new(Why::Encoding, unsupported(topic))),
        }
    }
    let axes = time_axes(file, tables, opts, named, &mut skipped)?;
    let (time_s, channels, meta) = merge(file, axes, &skipped)?;
    finish(file, time_s, channels, meta, opts, |k| {
        Location::Record(k + 1)
    })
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

fn write_into(
    out: &mut Vec<u8>,
    trace: &Trace,
    topic: &str,
    batched: bool,
) -> mcap::McapResult<()> {
    let library = concat!("gfmcheck ", env!("CARGO_PKG_VERSION"));
    let mut writer = mcap::WriteOptions::new()
        .library(library)
        .create(Cursor::new(out))?;
    let (name, step) = if batched {
        ("gfmcheck.Batch", BATCH)
    } else {
        ("gfmcheck.Sample", 1)
    };
    let schema_id =
        writer.add_schema(name, "jsonschema", json_schema(trace, batched).as_bytes())?;
    let channel_id = writer.add_channel(schema_id, topic, "json", &BTreeMap::new())?;
    let n = trace.samples();
    let t0 = trace.time_s.first().copied().unwrap_or(0.0);
    for (sequence, start) in (0..n).step_by(step).enumerate() {
        let body = if batched {
            batch_json(trace, start, (start + step).min(n))
        } else {
            sample_json(trace, start)
        };
        let log_time = ns_after(trace.time_s[start], t0);
        let header = MessageHeader {
            channel_id,
            sequence: u32::try_from(sequence).unwrap_or(u32::MAX),
            log_time,
            publish_time: log_time,
        };
        writer.write_to_known_channel(&header, body.as_bytes())?;
    }
    writer.finish()?;
    Ok(())
}

/// The JSON schema of the messages [`write_json`] writes.
fn json_schema(trace: &Trace, batched: bool) -> String {
    let number = serde_json::json!({ "type": "number" });
    let field = if batched {
        serde_json::json!({ "type": "array", "items": number })
    } else {
        number
    };
    let mut properties = Map::new();
    properties.insert("t".to_string(), field.clone());
    for c in &trace.channels {
        properties.insert(c.name.clone(), field.clone());
    }
    serde_json::json!({ "type": "object", "properties": properties }).to_string()
}

fn sample_json(trace: &Trace, k: usize) -> String {
    let mut map = Map::new();
    map.insert("t".to_string(), number(&trace.time_s, k));
    for c in &trace.channels {
        map.insert(c.name.clone(), number(&c.values, k));
    }
    Json::Object(map).to_string()
}

fn batch_json(trace: &Trace, start: usize, end: usize) -> String {
    let array = |values: &[f64]| Json::Array((start..end).map(|k| number(values, k)).collect());
    let mut map = Map::new();
    map.insert("t".to_string(), array(&trace.time_s));
    for c in &trace.channels {
        map.insert(c.name.clone(), array(&c.values));
    }
    Json::Object(map).to_string()
}

/// `values[k]` as JSON: `null` when missing or not finite.
fn number(values: &[f64], k: usize) -> Json {
    values.get(k).map_or(Json::Null, |&v| Json::from(v))
}

/// Whole nanoseconds from `t0` to `t` (s), saturating at 0 and `u64::MAX`.
fn ns_after(t: f64, t0: f64) -> u64 {
    ((t - t0) * 1e9).round() as u64
}

/// Rejects a file that does not start with the MCAP magic (byte 0), or is cut inside it.
fn check_magic(file: &str, bytes: &[u8]) -> TraceResult<()> {
    if bytes.starts_with(MAGIC) {
        Ok(())
    } else if MAGIC.starts_with(bytes) {
        Err(truncated(file, bytes.len()))
    } else {
        Err(TraceError::new(
            file,
            Some(Location::Byte(0)),
            "no MCAP magic (\\x89MCAP0\\r\\n) at the start of the file",
            "the file is not MCAP or is damaged; re-export it",
        ))
    }
}

fn truncated(file: &str, len: usize) -> TraceError {
    TraceError::new(
        file,
        Some(Location::Byte(len as u64)),
        "the file ends before the MCAP end magic: it is truncated (cut inside a record or \
         before the footer)",
        "copy or export the file again; the recording was cut short",
    )
}

/// The messages of one MCAP channel, in file order.
struct Topic {
    channel: Arc<mcap::Channel<'static>>,
    messages: Vec<Message<'static>>,
}

/// Reads every message, grouped by channel in order of first appearance.
fn read_topics(file: &str, bytes: &[u8]) -> TraceResult<Vec<Topic>> {
    let options = LinearReaderOptions::default()
        .with_validate_chunk_crcs(true)
        .with_validate_data_section_crc(true)
        .with_validate_summary_section_crc(true)
        .with_check_finishes_after_end_magic(true)
        .with_record_length_limit(RECORD_LIMIT);
    let mut reader = MessageReader::new_with_options(options);
    let mut topics: Vec<Topic> = Vec::new();
    let mut by_id: HashMap<u16, usize> = HashMap::new();
    let mut rest = bytes;
    while let Some(event) = reader.next_event() {
        let read = bytes.len() - rest.len();
        match event.map_err(|e| container_error(file, bytes.len(), read, &e))? {
            MessageReadEvent::ReadRequest(want) => {
                let n = want.min(rest.len());
                reader.insert(n).copy_from_slice(&rest[..n]);
                reader.notify_read(n);
                rest = &rest[n..];
            }
            MessageReadEvent::Message(message) => {
                let k = *by_id.entry(message.channel.id).or_insert_with(|| {
                    topics.push(Topic {
                        channel: message.channel.clone(),
                        messages: Vec::new(),
                    });
                    topics.len() - 1
                });
                topics[k].messages.push(message);
            }
        }
    }
    Ok(topics)
}

/// An error of the container, with the byte offset the reader had reached (`read`).
fn container_error(file: &str, len: usize, read: usize, e: &McapError) -> TraceError {
    let at = |offset: usize| Some(Location::Byte(offset as u64));
    match e {
        McapError::UnexpectedEof => truncated(file, len),
        McapError::BadMagic => TraceError::new(
            file,
            at(read.saturating_sub(MAGIC.len())),
            "no MCAP end magic after the footer",
            HINT_DAMAGED,
        ),
        McapError::BytesAfterEndMagic => {
            let end = read.saturating_sub(1);
            TraceError::new(
                file,
                at(end),
                format!("{} byte(s) after the MCAP end magic", len - end),
                "the file has data appended after its end; copy or export it again",
            )
        }
        e => TraceError::new(
            file,
            at(read),
            format!(
                "damaged MCAP data at or before this byte: {}",
                sanitize(&e.to_string())
            ),
            HINT_DAMAGED,
        ),
    }
}

/// The topics to read, and whether the options named them: through channel names in `keep`
/// or, without `keep`, a time field given as `/topic.field`. Nothing named means every topic.
fn select<'a>(topics: &'a [Topic], opts: &ReadOptions) -> (Vec<&'a Topic>, bool) {
    let names: Vec<&str> = match (&opts.keep, &opts.mcap_time_field) {
        (Some(keep), _) => keep.iter().map(String::as_str).collect(),
        (None, Some(field)) => vec![field.as_str()],
        (None, None) => Vec::new(),
    };
    let named: Vec<&Topic> = topics
        .iter()
        .filter(|t| {
            names
                .iter()
                .any(|n| field_of(n, &t.channel.topic).is_some())
        })
        .collect();
    if named.is_empty() {
        (topics.iter().collect(), false)
    } else {
        (named, true)
    }
}

/// The field part of `name` if it is `<topic>.<field>`.
fn field_of<'a>(name: &'a str, topic: &str) -> Option<&'a str> {
    name.strip_prefix(topic)?.strip_prefix('.')
}

/// Why a topic cannot be read: it names the topic, its message count and encodings.
fn unsupported(topic: &Topic) -> String {
    let ch = &topic.channel;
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
        messages(topic.messages.len()),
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
    fn for_channel(file: &str, ch: &mcap::Channel) -> TraceResult<Option<Self>> {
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

/// The message descriptor named by a protobuf schema (well-known types need not be included).
fn descriptor(file: &str, topic: &str, schema: &Schema) -> TraceResult<MessageDescriptor> {
    let name = sanitize(&schema.name);
    let broken = |why: String| {
        TraceError::new(
            file,
            Some(Location::Channel(topic.to_string())),
            format!("protobuf schema '{name}' is not a valid FileDescriptorSet: {why}"),
            "the recorder wrote a broken schema; re-record the file",
        )
    };
    let set = FileDescriptorSet::decode(&schema.data[..])
        .map_err(|e| broken(sanitize(&e.to_string())))?;
    // prost-reflect 0.16 panics on a syntax it does not know, so that is checked here.
    if let Some(syntax) = set
        .file
        .iter()
        .filter_map(|f| f.syntax.as_deref())
        .find(|s| !matches!(*s, "proto2" | "proto3"))
    {
        return Err(broken(format!("unknown syntax '{}'", sanitize(syntax))));
    }
    let mut pool = DescriptorPool::global();
    pool.add_file_descriptor_set(set)
        .map_err(|e| broken(sanitize(&e.to_string())))?;
    pool.get_message_by_name(&schema.name).ok_or_else(|| {
        TraceError::new(
            file,
            Some(Location::Channel(topic.to_string())),
            format!("protobuf schema '{name}' does not define a message of that name"),
            "the schema name must be the full message name (package.Message)",
        )
    })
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
    fn at(self, file: &str, topic: &str, k: usize, log_time: u64) -> TraceError {
        TraceError::new(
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

impl Num {
    fn seconds(self) -> f64 {
        match self {
            Num::Real(x) => x,
            Num::Stamp(ns) => ns as f64 / 1e9,
        }
    }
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

fn json_leaves(data: &[u8]) -> Result<Vec<Leaf>, Fault> {
    let fault = |what: String| Fault {
        what,
        hint: HINT_JSON,
    };
    let value: Json = serde_json::from_slice(data)
        .map_err(|e| fault(format!("not valid JSON: {}", sanitize(&e.to_string()))))?;
    let Json::Object(map) = &value else {
        return Err(fault(format!(
            "JSON {} instead of an object",
            json_kind(&value)
        )));
    };
    let mut out = Vec::new();
    json_object(map, "", &mut out);
    Ok(out)
}

fn json_object(map: &Map<String, Json>, prefix: &str, out: &mut Vec<Leaf>) {
    for (key, value) in map {
        let name = join(prefix, key);
        match value {
            Json::Object(inner) => json_object(inner, &name, out),
            v => out.push(Leaf {
                name,
                value: json_value(v),
            }),
        }
    }
}

fn json_value(v: &Json) -> LeafValue {
    match v {
        Json::Array(items) => match items.iter().find(|x| json_number(x).is_none()) {
            None => LeafValue::Array(items.iter().filter_map(json_number).collect()),
            Some(x) => LeafValue::Other(format!("array holding {}", json_kind(x))),
        },
        Json::String(s) => LeafValue::Other(preview(s)),
        v => match json_number(v) {
            Some(x) => LeafValue::Scalar(Num::Real(x)),
            None => LeafValue::Other(json_kind(v).to_string()),
        },
    }
}

/// A number, or NaN for `null`; `None` for anything else.
fn json_number(v: &Json) -> Option<f64> {
    match v {
        Json::Number(n) => Some(n.as_f64().unwrap_or(f64::NAN)),
        Json::Null => Some(f64::NAN),
        _ => None,
    }
}

fn json_kind(v: &Json) -> &'static str {
    match v {
        Json::Null => "null",
        Json::Bool(_) => "a bool",
        Json::Number(_) => "a number",
        Json::String(_) => "a string",
        Json::Array(_) => "an array",
        Json::Object(_) => "an object",
    }
}

fn proto_leaves(desc: &MessageDescriptor, data: &[u8]) -> Result<Vec<Leaf>, Fault> {
    let message = DynamicMessage::decode(desc.clone(), data).map_err(|e| Fault {
        what: format!(
            "not a valid protobuf {}: {}",
            sanitize(desc.full_name()),
            sanitize(&e.to_string())
        ),
        hint: HINT_PROTO,
    })?;
    let mut walk = Walk {
        fields: 0,
        path: Vec::new(),
        out: Vec::new(),
    };
    walk.message(&message, "")?;
    Ok(walk.out)
}

/// Flattens a protobuf message field by field, schema order.
struct Walk {
    /// Fields visited so far (bounded by [`FIELD_LIMIT`]).
    fields: usize,
    /// Message types being expanded, outermost first (a type on it is not expanded again).
    path: Vec<String>,
    out: Vec<Leaf>,
}

impl Walk {
    fn message(&mut self, message: &DynamicMessage, prefix: &str) -> Result<(), Fault> {
        let desc = message.descriptor();
        if self.path.iter().any(|p| p == desc.full_name()) {
            return Ok(());
        }
        self.path.push(desc.full_name().to_string());
        for field in desc.fields() {
            self.fields += 1;
            if self.fields > FIELD_LIMIT {
                return Err(Fault {
                    what: format!("the schema nests more than {FIELD_LIMIT} fields"),
                    hint: HINT_PROTO,
                });
            }
            let name = join(prefix, field.name());
            let value = message.get_field(&field);
            match &*value {
                Proto::Message(inner) if !is_time_type(inner) => self.message(inner, &name)?,
                v => self.out.push(Leaf {
                    name,
                    value: proto_value(&field, v),
                }),
            }
        }
        self.path.pop();
        Ok(())
    }
}

fn is_time_type(m: &DynamicMessage) -> bool {
    matches!(m.descriptor().full_name(), TIMESTAMP | DURATION)
}

fn proto_value(field: &FieldDescriptor, v: &Proto) -> LeafValue {
    let kind = field.kind();
    match v {
        Proto::List(items) if numeric_kind(&kind) => {
            LeafValue::Array(items.iter().filter_map(proto_number).collect())
        }
        Proto::List(_) => LeafValue::Other(format!("repeated {}", kind_name(&kind))),
        Proto::Map(_) => LeafValue::Other("map".to_string()),
        Proto::Message(m) => time_value(m),
        Proto::String(s) => LeafValue::Other(preview(s)),
        v => match proto_number(v) {
            Some(x) => LeafValue::Scalar(Num::Real(x)),
            None => LeafValue::Other(kind_name(&kind).to_string()),
        },
    }
}

/// A `Timestamp` (kept exact, in ns) or a `Duration` (s).
fn time_value(m: &DynamicMessage) -> LeafValue {
    let part = |name: &str| {
        m.get_field_by_name(name)
            .and_then(|v| v.as_i64().or(v.as_i32().map(i64::from)))
    };
    let ns = i128::from(part("seconds").unwrap_or(0)) * 1_000_000_000
        + i128::from(part("nanos").unwrap_or(0));
    if m.descriptor().full_name() == TIMESTAMP {
        LeafValue::Scalar(Num::Stamp(ns))
    } else {
        LeafValue::Scalar(Num::Real(ns as f64 / 1e9))
    }
}

fn proto_number(v: &Proto) -> Option<f64> {
    match *v {
        Proto::F64(x) => Some(x),
        Proto::F32(x) => Some(f64::from(x)),
        Proto::I32(x) => Some(f64::from(x)),
        Proto::U32(x) => Some(f64::from(x)),
        Proto::I64(x) => Some(x as f64),
        Proto::U64(x) => Some(x as f64),
        _ => None,
    }
}

fn numeric_kind(kind: &Kind) -> bool {
    !matches!(
        kind,
        Kind::Bool | Kind::String | Kind::Bytes | Kind::Message(_) | Kind::Enum(_)
    )
}

fn kind_name(kind: &Kind) -> &'static str {
    match kind {
        Kind::Bool => "bool",
        Kind::String => "string",
        Kind::Bytes => "bytes",
        Kind::Message(_) => "message",
        Kind::Enum(_) => "enum",
        _ => "number",
    }
}

/// The numeric fields of one topic, column by column.
struct Table {
    topic: String,
    /// The encoding in words (see [`Decoder::label`]).
    encoding: String,
    /// Whether the channels are arrays (batches of samples per message).
    batched: bool,
    /// Numeric field names, relative to the topic, as in the first message.
    names: Vec<String>,
    /// Position of each name in `names`.
    index: HashMap<String, usize>,
    columns: Vec<Vec<Num>>,
    /// `log_time` of each sample (ns).
    log_time_ns: Vec<u64>,
    /// Fields of the first message that are not channels, with their kind.
    other: Vec<String>,
    messages: usize,
}

/// Decodes every message of `topic`; `None` when its encoding is not supported.
fn decode(file: &str, topic: &Topic) -> TraceResult<Option<Table>> {
    let Some(decoder) = Decoder::for_channel(file, &topic.channel)? else {
        return Ok(None);
    };
    let mut table = Table::new(&topic.channel.topic, decoder.label());
    for (k, m) in topic.messages.iter().enumerate() {
        decoder
            .leaves(&m.data)
            .and_then(|leaves| table.push(leaves, m.log_time))
            .map_err(|fault| fault.at(file, &topic.channel.topic, k, m.log_time))?;
    }
    Ok(Some(table))
}

impl Table {
    fn new(topic: &str, encoding: String) -> Self {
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
    fn push(&mut self, leaves: Vec<Leaf>, log_time: u64) -> Result<(), Fault> {
        if self.messages == 0 {
            self.set_layout(&leaves)?;
        }
        self.messages += 1;
        let row = self.row(leaves)?;
        let n = self.samples_in(&row)?;
        for (column, value) in self.columns.iter_mut().zip(row) {
            match value {
                LeafValue::Scalar(x) => column.push(x),
                LeafValue::Array(v) => column.extend(v.into_iter().map(Num::Real)),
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
        self.columns = vec![Vec::new(); self.names.len()];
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
    fn into_axis(mut self, time_field: Option<&str>, t0: u64) -> Result<Axis, Skip> {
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
                values: column.into_iter().map(Num::seconds).collect(),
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
        let (time_s, stamped) = seconds_of(&self.columns.remove(i));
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

/// Seconds of a time column, and whether it held `Timestamp`s (then relative to the first).
fn seconds_of(column: &[Num]) -> (Vec<f64>, bool) {
    let first = column.iter().find_map(|x| match x {
        Num::Stamp(ns) => Some(*ns),
        Num::Real(_) => None,
    });
    let seconds = column
        .iter()
        .map(|&x| match (x, first) {
            (Num::Stamp(ns), Some(ns0)) => (ns - ns0) as f64 / 1e9,
            (x, _) => x.seconds(),
        })
        .collect();
    (seconds, first.is_some())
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

/// One topic's time axis and channels.
struct Axis {
    topic: String,
    encoding: String,
    time_s: Vec<f64>,
    channels: Vec<Channel>,
    /// Warnings about how the topic was read.
    notes: Vec<String>,
}

/// Time axes of the decoded topics. A named topic that lacks its time field is an error; any
/// other topic without channels is added to `skipped`.
fn time_axes(
    file: &str,
    tables: Vec<Table>,
    opts: &ReadOptions,
    named: bool,
    skipped: &mut Vec<Skip>,
) -> TraceResult<Vec<Axis>> {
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
                return Err(TraceError::new(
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
fn merge(
    file: &str,
    axes: Vec<Axis>,
    skipped: &[Skip],
) -> TraceResult<(Vec<f64>, Vec<Channel>, TraceMeta)> {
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

fn check_unique(file: &str, channels: &[Channel]) -> TraceResult<()> {
    let mut seen = HashSet::new();
    match channels.iter().find(|c| !seen.insert(c.name.as_str())) {
        None => Ok(()),
        Some(c) => Err(TraceError::new(
            file,
            Some(Location::Channel(c.name.clone())),
            "two fields are both read as this channel (a key with dots collides with a nested \
             object, or a topic is recorded on two channels)",
            "rename one of the fields, or record the topic once",
        )),
    }
}

/// No topic gave channels: every reason, with the hints that fit.
fn nothing_read(file: &str, skipped: &[Skip]) -> TraceError {
    let reasons: Vec<&str> = skipped.iter().map(|s| s.reason.as_str()).collect();
    let mut hints: Vec<&str> = Vec::new();
    for hint in skipped.iter().map(Skip::hint) {
        if !hints.contains(&hint) {
            hints.push(hint);
        }
    }
    TraceError::new(
        file,
        None,
        format!("no topic gives numeric channels: {}", reasons.join("; ")),
        hints.join("; "),
    )
}

fn axes_differ(file: &str, axes: &[Axis]) -> TraceError {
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
            format!(" (e.g. --keep '{}')", sanitize(&c.name))
        });
    TraceError::new(
        file,
        None,
        format!(
            "{} topics hold numeric fields on different time axes: {}",
            axes.len(),
            list.join(", ")
        ),
        format!(
            "a trace has one time axis: pass --keep with channels of one topic{example}, or \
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
