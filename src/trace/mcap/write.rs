//! The JSON MCAP writer behind [`super::write_json`]: one `jsonschema` schema and one channel
//! through the `mcap` crate's writer (zstd chunks, summary and CRCs), each message one sample
//! or up to a batch of samples as arrays, its `log_time` the ns after the trace's first sample.
//!
//! It writes no units and no protobuf: it serves round-trip tests and synthetic fixtures, it is
//! not a general MCAP exporter.

use crate::trace::Trace;
use mcap::records::MessageHeader;
use serde_json::{Map, Value as Json};
use std::collections::BTreeMap;
use std::io::Cursor;

/// Most samples per message written by [`super::write_json`] when batched.
const BATCH: usize = 1000;

pub(super) fn write_into(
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

/// The JSON schema of the messages [`super::write_json`] writes.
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
