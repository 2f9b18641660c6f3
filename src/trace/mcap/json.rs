//! JSON message payloads flattened into leaves: a message must be one JSON object, nested
//! objects give dotted names, a number is one sample, an array of numbers a batch, and `null`
//! is a missing value read as NaN (which [`crate::trace::finish`] reports).
//!
//! It does not convert numbers written as strings and does not decide which leaves are
//! channels (that is `table`): strings, bools and arrays holding anything but numbers are
//! leaves of another kind, described for the warnings.

use super::{join, preview, Fault, Leaf, LeafValue, Num};
use crate::trace::sanitize;
use serde_json::{Map, Value as Json};

const HINT_JSON: &str = "each message must be one JSON object (NaN and Infinity are not JSON; \
     write null for a missing value)";

pub(super) fn json_leaves(data: &[u8]) -> Result<Vec<Leaf>, Fault> {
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
