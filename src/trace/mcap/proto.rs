//! Protobuf message payloads flattened into leaves: the schema's FileDescriptorSet gives the
//! message descriptor (its syntax checked first, since prost-reflect panics on an unknown one),
//! and each message is decoded with prost-reflect and walked field by field in schema order,
//! proto3 defaults included. Float, double and integer fields are numbers, repeated ones a
//! batch; `google.protobuf.Timestamp` (kept exact, in ns) and `google.protobuf.Duration` are
//! seconds.
//!
//! It does not expand a recursive type twice along one path, walks a bounded number of fields
//! per message, and rounds 64-bit integers above 2⁵³ to the nearest `f64`. Bool, enum, string,
//! bytes and map fields are never numbers.

use super::{join, preview, Fault, Leaf, LeafValue, Num};
use crate::trace::{sanitize, InputError, InputResult, Location};
use mcap::Schema;
use prost_reflect::prost::Message as _;
use prost_reflect::prost_types::FileDescriptorSet;
use prost_reflect::{
    DescriptorPool, DynamicMessage, FieldDescriptor, Kind, MessageDescriptor, ReflectMessage,
    Value as Proto,
};

/// Most fields walked in one protobuf message, nested fields included: a damaged or
/// adversarial schema cannot make one message take unbounded time.
const FIELD_LIMIT: usize = 100_000;
/// Protobuf well-known types read as seconds.
pub(super) const TIMESTAMP: &str = "google.protobuf.Timestamp";
const DURATION: &str = "google.protobuf.Duration";
const HINT_PROTO: &str = "the message does not match its protobuf schema; re-record the file";

/// The message descriptor named by a protobuf schema (well-known types need not be included).
pub(super) fn descriptor(
    file: &str,
    topic: &str,
    schema: &Schema,
) -> InputResult<MessageDescriptor> {
    let name = sanitize(&schema.name);
    let broken = |why: String| {
        InputError::new(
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
        InputError::new(
            file,
            Some(Location::Channel(topic.to_string())),
            format!("protobuf schema '{name}' does not define a message of that name"),
            "the schema name must be the full message name (package.Message)",
        )
    })
}

pub(super) fn proto_leaves(desc: &MessageDescriptor, data: &[u8]) -> Result<Vec<Leaf>, Fault> {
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
