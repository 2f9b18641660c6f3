//! MCAP reader (`gfmcheck::trace::mcap`): the real files in `fixtures/external` (what each
//! holds is checked against its oracle: the conformance `.json` twins, the rosbag2
//! `metadata.yaml` files, the SOURCE.md notes), synthetic JSON and protobuf files built here,
//! damaged files, and property tests (round trip through `write_json`, no panic on any bytes).

use gfmcheck::trace::mcap::{parse, write_json};
use gfmcheck::trace::{Channel, ReadOptions, Trace, TraceMeta};
use gfmcheck::{InputError, Location};
use mcap::records::MessageHeader;
use proptest::prelude::*;
use prost_reflect::prost::Message as _;
use prost_reflect::prost_types::field_descriptor_proto::{Label, Type};
use prost_reflect::prost_types::{
    DescriptorProto, EnumDescriptorProto, EnumValueDescriptorProto, FieldDescriptorProto,
    FileDescriptorProto, FileDescriptorSet,
};
use prost_reflect::{DescriptorPool, DynamicMessage, Value};
use serde_json::json;
use std::collections::BTreeMap;
use std::io::Cursor;
use std::path::Path;

// ---------------------------------------------------------------------------------------------
// Helpers

fn fixture(rel: &str) -> Vec<u8> {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/external")
        .join(rel);
    std::fs::read(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

fn read_fixture(rel: &str, opts: &ReadOptions) -> Result<Trace, InputError> {
    parse(rel, &fixture(rel), opts)
}

fn time_field(field: &str) -> ReadOptions {
    ReadOptions {
        mcap_time_field: Some(field.to_string()),
        ..ReadOptions::default()
    }
}

fn keep(channels: &[&str], field: Option<&str>) -> ReadOptions {
    ReadOptions {
        keep: Some(channels.iter().map(|c| c.to_string()).collect()),
        mcap_time_field: field.map(str::to_string),
        ..ReadOptions::default()
    }
}

/// One channel of a synthetic file: topic, message encoding, optional schema
/// (name, encoding, data) and messages (log_time ns, payload).
struct Topic {
    topic: &'static str,
    encoding: &'static str,
    schema: Option<(String, &'static str, Vec<u8>)>,
    messages: Vec<(u64, Vec<u8>)>,
}

fn json_topic(topic: &'static str, messages: Vec<(u64, serde_json::Value)>) -> Topic {
    Topic {
        topic,
        encoding: "json",
        schema: Some((
            "sample".to_string(),
            "jsonschema",
            br#"{"type":"object"}"#.to_vec(),
        )),
        messages: messages
            .into_iter()
            .map(|(t, v)| (t, v.to_string().into_bytes()))
            .collect(),
    }
}

/// A JSON topic with one message per entry, log_time 1 ms apart.
fn json_samples(topic: &'static str, messages: Vec<serde_json::Value>) -> Topic {
    let timed = messages
        .into_iter()
        .enumerate()
        .map(|(k, v)| (k as u64 * 1_000_000, v))
        .collect();
    json_topic(topic, timed)
}

/// An MCAP file (zstd chunks, summary) holding `topics`, written topic after topic.
fn write_mcap(topics: &[Topic]) -> Vec<u8> {
    let mut out = Vec::new();
    {
        let mut w = mcap::Writer::new(Cursor::new(&mut out)).expect("writer");
        for t in topics {
            let schema_id = match &t.schema {
                Some((name, encoding, data)) => w.add_schema(name, encoding, data).expect("schema"),
                None => 0,
            };
            let channel_id = w
                .add_channel(schema_id, t.topic, t.encoding, &BTreeMap::new())
                .expect("channel");
            for (k, (log_time, data)) in t.messages.iter().enumerate() {
                let header = MessageHeader {
                    channel_id,
                    sequence: k as u32,
                    log_time: *log_time,
                    publish_time: *log_time,
                };
                w.write_to_known_channel(&header, data).expect("message");
            }
        }
        w.finish().expect("finish");
    }
    out
}

fn parse_ok(bytes: &[u8], opts: &ReadOptions) -> Trace {
    parse("test.mcap", bytes, opts).unwrap_or_else(|e| panic!("{e}"))
}

fn parse_err(bytes: &[u8], opts: &ReadOptions) -> InputError {
    match parse("test.mcap", bytes, opts) {
        Ok(t) => panic!(
            "expected an error, got {} samples of {:?}",
            t.samples(),
            names(&t)
        ),
        Err(e) => e,
    }
}

fn names(t: &Trace) -> Vec<&str> {
    t.channels.iter().map(|c| c.name.as_str()).collect()
}

fn values<'a>(t: &'a Trace, name: &str) -> &'a [f64] {
    &t.channel(name)
        .unwrap_or_else(|| panic!("no channel {name} in {:?}", names(t)))
        .values
}

fn topic_loc(topic: &str) -> Option<Location> {
    Some(Location::Channel(topic.to_string()))
}

/// A trace with `time_s` and channels `(name, values)`.
fn trace(time_s: Vec<f64>, channels: Vec<(&str, Vec<f64>)>) -> Trace {
    Trace::from_columns(
        time_s,
        channels
            .into_iter()
            .map(|(n, v)| (n.to_string(), String::new(), v)),
    )
}

// ---------------------------------------------------------------------------------------------
// Real files

/// The Message records of a conformance `.json` twin and its channel and schema fields.
struct Oracle {
    messages: usize,
    log_times: Vec<u64>,
    data: Vec<Vec<u8>>,
    topic: String,
    message_encoding: String,
    schema: (String, String),
}

fn oracle(rel: &str) -> Oracle {
    let doc: serde_json::Value =
        serde_json::from_slice(&fixture(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"));
    let records = doc["records"].as_array().expect("records");
    let field = |r: &serde_json::Value, name: &str| -> serde_json::Value {
        let fields = r["fields"].as_array().expect("fields");
        let pair = fields
            .iter()
            .find(|f| f[0] == name)
            .unwrap_or_else(|| panic!("no {name}"));
        pair[1].clone()
    };
    let text = |v: serde_json::Value| v.as_str().expect("string").to_string();
    let of_type = |ty: &'static str| records.iter().filter(move |r| r["type"] == ty);
    let messages: Vec<&serde_json::Value> = of_type("Message").collect();
    let channel = of_type("Channel").next().expect("channel");
    let schema = of_type("Schema").next().expect("schema");
    Oracle {
        messages: messages.len(),
        log_times: messages
            .iter()
            .map(|m| text(field(m, "log_time")).parse().expect("u64"))
            .collect(),
        data: messages
            .iter()
            .map(|m| {
                let bytes = field(m, "data");
                bytes
                    .as_array()
                    .expect("data")
                    .iter()
                    .map(|b| text(b.clone()).parse().expect("u8"))
                    .collect()
            })
            .collect(),
        topic: text(field(channel, "topic")),
        message_encoding: text(field(channel, "message_encoding")),
        schema: (text(field(schema, "name")), text(field(schema, "encoding"))),
    }
}

/// The four TenMessages variants (plain, chunked, summary, everything incl. padding) are read
/// as containers; their message encoding `a` is not decodable, so each gives the same error,
/// which states what the `.json` oracle says: 10 messages on `example`, encoding `a`, schema
/// `Example` with encoding `c`.
#[test]
fn conformance_ten_messages_report_their_unknown_encoding() {
    for variant in [
        "TenMessages",
        "TenMessages-ch",
        "TenMessages-st-sum",
        "TenMessages-ch-chx-mx-pad-rch-rsh-st-sum",
    ] {
        let o = oracle(&format!("foxglove-mcap-conformance/{variant}.json"));
        assert_eq!(o.messages, 10, "{variant}");
        assert!(o.data.iter().all(|d| d == &[1, 2, 3]), "{variant}");
        assert_eq!(o.log_times, [0, 2, 1, 3, 3, 5, 4, 7, 8, 9], "{variant}");
        let rel = format!("foxglove-mcap-conformance/{variant}.mcap");
        let e = read_fixture(&rel, &ReadOptions::default()).expect_err(&rel);
        let expected = format!(
            "no topic gives numeric channels: topic '{}' ({} messages): message encoding '{}' with \
             schema '{}' (encoding '{}') is not supported",
            o.topic, o.messages, o.message_encoding, o.schema.0, o.schema.1
        );
        assert_eq!(e.message, expected, "{variant}");
        assert_eq!(e.location, None, "{variant}");
        assert!(
            e.fix.contains("json or protobuf") && e.fix.contains("export CSV"),
            "{}",
            e.fix
        );
    }
}

/// Selecting the topic with `--keep` makes the unsupported encoding an error at that topic.
#[test]
fn conformance_selected_topic_is_an_error_at_the_topic() {
    let e = read_fixture(
        "foxglove-mcap-conformance/TenMessages-ch.mcap",
        &keep(&["example.x"], None),
    )
    .expect_err("encoding a");
    assert_eq!(e.location, topic_loc("example"));
    assert_eq!(
        e.message,
        "topic 'example' (10 messages): message encoding 'a' with schema 'Example' (encoding 'c') \
         is not supported"
    );
}

/// ROS 2 bags (CDR + ros2msg): every topic is named with its message count (as in the bag's
/// metadata.yaml), encoding and schema, and the hint says how to get a readable file.
#[test]
fn ros2_cdr_bags_are_rejected_naming_topics_and_encodings() {
    let cases = [
        (
            "ros2-rosbag2/cdr_test/cdr_test_0.mcap",
            // metadata.yaml: /test_topic 3 messages, /array_topic 4 (file order: /test_topic first)
            "topic '/test_topic' (3 messages): message encoding 'cdr' with schema \
             'test_msgs/msg/BasicTypes' (encoding 'ros2msg') is not supported; topic \
             '/array_topic' (4 messages): message encoding 'cdr' with schema \
             'test_msgs/msg/Arrays' (encoding 'ros2msg') is not supported",
        ),
        (
            "ros2-rosbag2/convert_a/rewriter_a_0.mcap",
            // metadata.yaml: a_empty 100, b_basictypes 50
            "topic 'a_empty' (100 messages): message encoding 'cdr' with schema \
             'test_msgs/msg/Empty' (encoding 'ros2msg') is not supported; topic 'b_basictypes' \
             (50 messages): message encoding 'cdr' with schema 'test_msgs/msg/BasicTypes' \
             (encoding 'ros2msg') is not supported",
        ),
        (
            "ros2-rosbag2/test_bag_for_seek/test_bag_for_seek_0.mcap",
            // metadata.yaml: topic1 5 messages; legacy schema name without /msg/
            "topic 'topic1' (5 messages): message encoding 'cdr' with schema \
             'test_msgs/BasicTypes' (encoding 'ros2msg') is not supported",
        ),
    ];
    for (rel, reasons) in cases {
        let e = read_fixture(rel, &ReadOptions::default()).expect_err(rel);
        assert_eq!(
            e.message,
            format!("no topic gives numeric channels: {reasons}"),
            "{rel}"
        );
        assert!(e.fix.contains("re-record"), "{rel}: {}", e.fix);
        assert!(e.to_string().starts_with(rel), "{e}");
    }
    let e = read_fixture(
        "ros2-rosbag2/cdr_test/cdr_test_0.mcap",
        &keep(&["/test_topic.int32_value"], None),
    )
    .expect_err("cdr");
    assert_eq!(e.location, topic_loc("/test_topic"));
    assert!(
        e.message.contains("'cdr'") && e.message.contains("ros2msg"),
        "{}",
        e.message
    );
}

/// The protobuf example is decoded with its embedded descriptors (the string previews are
/// message 1's decoded fields), but it holds strings only: the error lists every field.
#[test]
fn protobuf_example_has_no_numeric_field() {
    let e = read_fixture(
        "foxglove-python-mcap-protobuf-example/example.mcap",
        &ReadOptions::default(),
    )
    .expect_err("strings only");
    assert_eq!(
        e.message,
        "no topic gives numeric channels: topic '/simple_message' (10 messages, protobuf \
         SimpleMessage): no numeric field; fields: data (string \"Hello MCAP protobuf worl\"…); \
         topic '/complex_message' (10 messages, protobuf ComplexMessage): no numeric field; \
         fields: fieldA (string \"Field A 1\"), fieldB (string \"Field B {i}\")"
    );
    assert!(e.fix.contains("numeric protobuf fields"), "{}", e.fix);
}

/// `{"sample": "3.14"}`: numbers carried as strings (as its schema says) are refused, not
/// converted, and the error shows the value.
#[test]
fn json_fixture_with_numbers_as_strings_is_refused() {
    let e = read_fixture("pktrigg-ggoutlier-json/pkpk.mcap", &ReadOptions::default())
        .expect_err("strings");
    assert_eq!(
        e.message,
        "no topic gives numeric channels: topic 'sample_topic' (3 messages, json): no numeric \
         field; fields: sample (string \"3.14\")"
    );
    assert!(e.fix.contains("not strings"), "{}", e.fix);
    let e = read_fixture(
        "pktrigg-ggoutlier-json/pkpk.mcap",
        &keep(&["sample_topic.sample"], None),
    )
    .expect_err("strings");
    assert!(e.message.contains("no numeric field"), "{}", e.message);
}

/// Header, summary and footer only.
#[test]
fn empty_recording_says_no_messages() {
    let e = read_fixture("rise-maritime-keelson/test.mcap", &ReadOptions::default())
        .expect_err("empty");
    assert_eq!(e.message, "the file holds no messages");
    assert_eq!(e.location, None);
}

/// Every real file, truncated anywhere, is an error (never a shorter trace) and never panics.
#[test]
fn real_files_truncated_anywhere_are_errors() {
    for rel in [
        "foxglove-mcap-conformance/TenMessages-ch-chx-mx-pad-rch-rsh-st-sum.mcap",
        "foxglove-python-mcap-protobuf-example/example.mcap",
        "pktrigg-ggoutlier-json/pkpk.mcap",
        "rise-maritime-keelson/test.mcap",
    ] {
        let bytes = fixture(rel);
        for cut in 0..bytes.len() {
            let e = parse(rel, &bytes[..cut], &ReadOptions::default()).expect_err("truncated");
            assert!(
                e.message.contains("truncated") || e.message.contains("magic"),
                "{rel} cut at {cut}: {e}"
            );
        }
    }
}

// ---------------------------------------------------------------------------------------------
// Synthetic JSON

fn plant_messages(n: usize) -> Vec<serde_json::Value> {
    (0..n)
        .map(|k| {
            let k = k as f64;
            json!({"t": k * 1e-3, "p": 0.5 + k, "meas": {"v": 1.0 - k / 8.0, "i": {"d": -k}},
                   "label": "run 1", "ok": true})
        })
        .collect()
}

#[test]
fn json_one_sample_per_message_nested_fields_flattened() {
    let bytes = write_mcap(&[json_samples("/plant", plant_messages(5))]);
    for field in ["t", "/plant.t"] {
        let t = parse_ok(&bytes, &time_field(field));
        assert_eq!(t.time_s, [0.0, 1e-3, 2e-3, 3e-3, 4e-3], "{field}");
        assert_eq!(names(&t), ["/plant.p", "/plant.meas.v", "/plant.meas.i.d"]);
        assert_eq!(values(&t, "/plant.p"), [0.5, 1.5, 2.5, 3.5, 4.5]);
        assert_eq!(values(&t, "/plant.meas.v"), [1.0, 0.875, 0.75, 0.625, 0.5]);
        assert_eq!(
            values(&t, "/plant.meas.i.d"),
            [-0.0, -1.0, -2.0, -3.0, -4.0]
        );
        assert!(t.channels.iter().all(|c| c.unit.is_empty()));
        assert_eq!(t.meta.revision, "MCAP (json, 1 topic)");
        assert_eq!(
            t.meta.warnings,
            ["topic '/plant': fields that are not channels: label (string \"run 1\"), ok (a bool)"]
        );
        assert!(t.meta.files.is_empty());
    }
}

/// zstd, lz4 and uncompressed chunks, and no chunks at all, read alike.
#[test]
fn compression_and_chunking_variants_read_alike() {
    let options = [
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Zstd)),
        mcap::WriteOptions::new().compression(Some(mcap::Compression::Lz4)),
        mcap::WriteOptions::new()
            .compression(None)
            .chunk_size(Some(200)),
        mcap::WriteOptions::new().use_chunks(false),
    ];
    for options in options {
        let mut bytes = Vec::new();
        {
            let mut w = options.create(Cursor::new(&mut bytes)).expect("writer");
            let channel = w
                .add_channel(0, "/c", "json", &BTreeMap::new())
                .expect("channel");
            for k in 0..50u32 {
                let header = MessageHeader {
                    channel_id: channel,
                    sequence: k,
                    log_time: u64::from(k),
                    publish_time: 0,
                };
                let body = json!({"t": f64::from(k) * 0.5, "x": k * k}).to_string();
                w.write_to_known_channel(&header, body.as_bytes())
                    .expect("message");
            }
            w.finish().expect("finish");
        }
        let t = parse_ok(&bytes, &time_field("t"));
        assert_eq!(t.samples(), 50);
        assert_eq!((t.time_s[49], values(&t, "/c.x")[49]), (24.5, 2401.0));
    }
}

#[test]
fn json_without_time_field_uses_log_time_with_a_warning() {
    let messages = (0..4u64)
        .map(|k| (1_700_000_000_000_000_000 + k * 20_000, json!({"p": k})))
        .collect();
    let t = parse_ok(
        &write_mcap(&[json_topic("/plant", messages)]),
        &ReadOptions::default(),
    );
    assert_eq!(t.time_s, [0.0, 2e-5, 4e-5, 6e-5]);
    assert_eq!(values(&t, "/plant.p"), [0.0, 1.0, 2.0, 3.0]);
    assert_eq!(t.meta.warnings.len(), 1);
    assert!(
        t.meta.warnings[0].contains("log_time"),
        "{:?}",
        t.meta.warnings
    );
    assert_eq!(t.meta.sample_rates_hz.len(), 1);
    assert!((t.meta.sample_rates_hz[0] - 50e3).abs() < 1e-6);
}

#[test]
fn json_batched_arrays_give_one_sample_per_element() {
    let messages = vec![
        json!({"t": [0.0, 0.1, 0.2, 0.3], "v": [1, 2, 3, 4], "seq": 0}),
        json!({"t": [0.4, 0.5, 0.6, 0.7], "v": [5, 6, 7, 8], "seq": 1}),
        json!({"t": [0.8, 0.9], "v": [9, null], "seq": 2}),
    ];
    let bytes = write_mcap(&[json_samples("/batch", messages)]);
    let e = parse_err(&bytes, &time_field("t"));
    // the null in the last message is a missing value: sample 10
    assert_eq!(e.location, Some(Location::Record(10)));
    assert!(
        e.message.contains("NaN") && e.message.contains("/batch.v"),
        "{}",
        e.message
    );

    let messages = vec![
        json!({"t": [0.0, 0.1, 0.2, 0.3], "v": [1, 2, 3, 4], "seq": 0}),
        json!({"t": [0.4, 0.5], "v": [5, 6], "seq": 1}),
    ];
    let t = parse_ok(
        &write_mcap(&[json_samples("/batch", messages)]),
        &time_field("t"),
    );
    assert_eq!(t.time_s, [0.0, 0.1, 0.2, 0.3, 0.4, 0.5]);
    assert_eq!(names(&t), ["/batch.v"]);
    assert_eq!(values(&t, "/batch.v"), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]);
    assert_eq!(
        t.meta.warnings,
        ["topic '/batch': fields that are not channels: seq (a single number beside arrays)"]
    );
}

#[test]
fn json_batched_without_time_field_is_an_error() {
    let bytes = write_mcap(&[json_samples(
        "/batch",
        vec![json!({"t": [0.0, 1.0], "v": [1, 2]})],
    )]);
    let e = parse_err(&bytes, &ReadOptions::default());
    assert!(e.message.contains("batches of samples"), "{}", e.message);
    assert!(e.fix.contains("`mcap_time_field`"), "{}", e.fix);
}

#[test]
fn missing_time_field_is_an_error_listing_numeric_fields() {
    let bytes = write_mcap(&[json_samples("/plant", plant_messages(3))]);
    let e = parse_err(&bytes, &time_field("time"));
    assert_eq!(e.location, None);
    assert_eq!(
        e.message,
        "no topic gives numeric channels: topic '/plant' (3 messages, json): no numeric field \
         'time' for time (numeric fields: t, p, meas.v, meas.i.d)"
    );
    assert!(e.fix.contains("`mcap_time_field`"), "{}", e.fix);
    // named with its topic, the field must be there
    let e = parse_err(&bytes, &time_field("/plant.time"));
    assert_eq!(e.location, topic_loc("/plant"));
    assert!(
        e.message
            .contains("no numeric field '/plant.time' for time"),
        "{}",
        e.message
    );
    // a string field is not a time field
    let e = parse_err(&bytes, &time_field("/plant.label"));
    assert!(
        e.message.contains("no numeric field '/plant.label'"),
        "{}",
        e.message
    );
}

#[test]
fn topics_on_one_time_axis_are_merged() {
    let a = json_samples("/a", (0..3).map(|k| json!({"t": k, "x": k * 10})).collect());
    let b = json_samples("/b", (0..3).map(|k| json!({"t": k, "y": -k})).collect());
    let t = parse_ok(&write_mcap(&[a, b]), &time_field("t"));
    assert_eq!(t.time_s, [0.0, 1.0, 2.0]);
    assert_eq!(names(&t), ["/a.x", "/b.y"]);
    assert_eq!(values(&t, "/b.y"), [0.0, -1.0, -2.0]);
    assert_eq!(t.meta.revision, "MCAP (json, 2 topics)");
}

#[test]
fn topics_on_different_time_axes_need_keep() {
    let a = json_samples("/a", (0..3).map(|k| json!({"t": k, "x": k * 10})).collect());
    let b = json_samples("/b", (0..2).map(|k| json!({"t": k, "y": -k})).collect());
    let bytes = write_mcap(&[a, b]);
    let e = parse_err(&bytes, &time_field("t"));
    assert_eq!(
        e.message,
        "2 topics hold numeric fields on different time axes: '/a' (3 samples, 0 … 2 s), '/b' \
         (2 samples, 0 … 1 s)"
    );
    assert!(e.fix.contains("`keep` '/a.x'"), "{}", e.fix);
    let t = parse_ok(&bytes, &keep(&["/b.y"], Some("t")));
    assert_eq!(
        (t.time_s.as_slice(), names(&t)),
        ([0.0, 1.0].as_slice(), vec!["/b.y"])
    );
    // the time field named with its topic selects that topic too
    let t = parse_ok(&bytes, &time_field("/a.t"));
    assert_eq!(names(&t), ["/a.x"]);
    // an unknown channel of a known topic is reported by finish()
    let e = parse_err(&bytes, &keep(&["/a.nope"], Some("t")));
    assert_eq!(e.location, topic_loc("/a.nope"));
    assert!(e.fix.contains("/a.x"), "{}", e.fix);
}

#[test]
fn unsupported_topics_beside_readable_ones_are_skipped_with_a_warning() {
    let ros = Topic {
        topic: "/ros",
        encoding: "cdr",
        schema: Some((
            "std_msgs/msg/Float64".to_string(),
            "ros2msg",
            b"float64 data".to_vec(),
        )),
        messages: vec![(0, vec![0, 1, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0])],
    };
    let bytes = write_mcap(&[ros, json_samples("/plant", plant_messages(3))]);
    let t = parse_ok(&bytes, &time_field("t"));
    assert_eq!(names(&t), ["/plant.p", "/plant.meas.v", "/plant.meas.i.d"]);
    assert!(t.meta.warnings.contains(
        &"skipped topic '/ros' (1 message): message encoding 'cdr' with schema \
          'std_msgs/msg/Float64' (encoding 'ros2msg') is not supported"
            .to_string()
    ));
    let e = parse_err(&bytes, &keep(&["/ros.data"], Some("t")));
    assert_eq!(e.location, topic_loc("/ros"));
}

#[test]
fn other_encodings_are_rejected_by_name() {
    for (encoding, schema) in [
        ("ros1", Some(("std_msgs/Float64", "ros1msg"))),
        ("flatbuffer", Some(("Sample", "flatbuffer"))),
        ("cbor", None),
        ("msgpack", None),
        ("protobuf", None),
        ("json", Some(("Sample", "protobuf"))),
    ] {
        let t = Topic {
            topic: "/x",
            encoding,
            schema: schema.map(|(n, e)| (n.to_string(), e, b"x".to_vec())),
            messages: vec![(0, b"{}".to_vec())],
        };
        let e = parse_err(&write_mcap(&[t]), &ReadOptions::default());
        let with = schema.map_or("no schema".to_string(), |(n, e)| {
            format!("schema '{n}' (encoding '{e}')")
        });
        assert_eq!(
            e.message,
            format!(
                "no topic gives numeric channels: topic '/x' (1 message): message encoding \
                 '{encoding}' with {with} is not supported"
            )
        );
    }
}

#[test]
fn schemaless_json_is_read() {
    let mut t = json_samples(
        "/raw",
        vec![json!({"t": 0, "v": 1}), json!({"t": 1, "v": 2})],
    );
    t.schema = None;
    let t = parse_ok(&write_mcap(&[t]), &time_field("t"));
    assert_eq!(values(&t, "/raw.v"), [1.0, 2.0]);
}

#[test]
fn messages_must_keep_the_first_messages_fields() {
    let cases: [(Vec<serde_json::Value>, &str); 6] = [
        (
            vec![json!({"t": 0, "p": 1}), json!({"t": 1})],
            "message 2 (log_time 1000000 ns): field 'p' of message 1 is missing",
        ),
        (
            vec![json!({"t": 0}), json!({"t": 1, "p": 1})],
            "message 2 (log_time 1000000 ns): numeric field 'p' is not a numeric field of \
             message 1",
        ),
        (
            vec![json!({"t": 0, "p": 1}), json!({"t": 1, "p": "2"})],
            "message 2 (log_time 1000000 ns): field 'p' is string \"2\" here but a number in \
             message 1",
        ),
        (
            vec![json!({"t": 0, "p": 1}), json!({"t": [1, 2], "p": [1, 2]})],
            "message 2 (log_time 1000000 ns): field 't' is an array of 2 numbers here but a \
             number in message 1",
        ),
        (
            vec![json!({"t": [0, 1], "p": [1, 2, 3]})],
            "message 1 (log_time 0 ns): arrays of different lengths: 't' has 2 values, 'p' has 3",
        ),
        (
            vec![json!({"t": 0, "a.b": 1, "a": {"b": 2}})],
            "message 1 (log_time 0 ns): two fields are both named 'a.b'",
        ),
    ];
    for (messages, expected) in cases {
        let e = parse_err(
            &write_mcap(&[json_samples("/m", messages)]),
            &time_field("t"),
        );
        assert_eq!(e.location, topic_loc("/m"));
        assert_eq!(e.message, expected);
    }
}

#[test]
fn invalid_json_messages_are_errors() {
    let mut t = json_samples("/m", vec![json!({"t": 0, "p": 1})]);
    t.messages.push((5, b"{\"t\": 1, \"p\": NaN}".to_vec()));
    t.messages.push((6, b"[1, 2]".to_vec()));
    let e = parse_err(&write_mcap(&[t]), &time_field("t"));
    assert_eq!(e.location, topic_loc("/m"));
    assert!(
        e.message
            .starts_with("message 2 (log_time 5 ns): not valid JSON"),
        "{}",
        e.message
    );
    assert!(e.fix.contains("NaN and Infinity are not JSON"), "{}", e.fix);
    let t = json_samples("/m", vec![json!([1, 2])]);
    let e = parse_err(&write_mcap(&[t]), &time_field("t"));
    assert_eq!(
        e.message,
        "message 1 (log_time 0 ns): JSON an array instead of an object"
    );
}

#[test]
fn time_must_increase() {
    let messages = vec![
        json!({"t": 0.0, "p": 1}),
        json!({"t": 0.2, "p": 2}),
        json!({"t": 0.1, "p": 3}),
    ];
    let e = parse_err(
        &write_mcap(&[json_samples("/m", messages)]),
        &time_field("t"),
    );
    assert_eq!(e.location, Some(Location::Record(3)));
    assert!(e.message.contains("goes backwards"), "{}", e.message);
}

// ---------------------------------------------------------------------------------------------
// Synthetic protobuf

fn field(name: &str, number: i32, ty: Type, type_name: Option<&str>) -> FieldDescriptorProto {
    FieldDescriptorProto {
        name: Some(name.to_string()),
        number: Some(number),
        label: Some(Label::Optional as i32),
        r#type: Some(ty as i32),
        type_name: type_name.map(str::to_string),
        ..FieldDescriptorProto::default()
    }
}

fn repeated(name: &str, number: i32, ty: Type) -> FieldDescriptorProto {
    FieldDescriptorProto {
        label: Some(Label::Repeated as i32),
        ..field(name, number, ty, None)
    }
}

fn message_type(name: &str, field: Vec<FieldDescriptorProto>) -> DescriptorProto {
    DescriptorProto {
        name: Some(name.to_string()),
        field,
        ..DescriptorProto::default()
    }
}

/// `gfm.proto`: `Inner {q}`, `Sample` (numbers, nested, Timestamp, Duration, string, bool,
/// enum, a recursive field) and `Batch` (repeated numbers beside a scalar). With `wkt`, the
/// set also holds the well-known type files, as MCAP writers embed them.
fn gfm_descriptor_set(wkt: bool) -> FileDescriptorSet {
    let sample = message_type(
        "Sample",
        vec![
            field("t", 1, Type::Double, None),
            field("p", 2, Type::Float, None),
            field("n", 3, Type::Sint64, None),
            field("inner", 4, Type::Message, Some(".gfm.Inner")),
            field("label", 5, Type::String, None),
            field("on", 6, Type::Bool, None),
            field(
                "stamp",
                7,
                Type::Message,
                Some(".google.protobuf.Timestamp"),
            ),
            field("sim", 8, Type::Message, Some(".google.protobuf.Duration")),
            field("mode", 9, Type::Enum, Some(".gfm.Mode")),
            field("next", 10, Type::Message, Some(".gfm.Sample")),
        ],
    );
    let batch = message_type(
        "Batch",
        vec![
            repeated("t", 1, Type::Double),
            repeated("v", 2, Type::Float),
            field("seq", 3, Type::Uint32, None),
        ],
    );
    let mode = EnumDescriptorProto {
        name: Some("Mode".to_string()),
        value: ["MODE_IDLE", "MODE_RUN"]
            .iter()
            .zip(0..)
            .map(|(n, k)| EnumValueDescriptorProto {
                name: Some(n.to_string()),
                number: Some(k),
                options: None,
            })
            .collect(),
        ..EnumDescriptorProto::default()
    };
    let deps = [
        "google/protobuf/timestamp.proto",
        "google/protobuf/duration.proto",
    ];
    let gfm = FileDescriptorProto {
        name: Some("gfm.proto".to_string()),
        package: Some("gfm".to_string()),
        dependency: deps.iter().map(|d| d.to_string()).collect(),
        message_type: vec![
            message_type("Inner", vec![field("q", 1, Type::Double, None)]),
            sample,
            batch,
        ],
        enum_type: vec![mode],
        syntax: Some("proto3".to_string()),
        ..FileDescriptorProto::default()
    };
    let global = DescriptorPool::global();
    let mut file: Vec<FileDescriptorProto> = if wkt {
        deps.iter()
            .map(|d| {
                global
                    .get_file_by_name(d)
                    .expect("wkt")
                    .file_descriptor_proto()
                    .clone()
            })
            .collect()
    } else {
        Vec::new()
    };
    file.push(gfm);
    FileDescriptorSet { file }
}

fn pool(set: &FileDescriptorSet) -> DescriptorPool {
    let mut pool = DescriptorPool::global();
    pool.add_file_descriptor_set(set.clone())
        .expect("valid set");
    pool
}

/// A protobuf topic of `schema` (full name) in `set` with one message per entry.
fn proto_topic(
    topic: &'static str,
    set: &FileDescriptorSet,
    schema: &str,
    messages: Vec<DynamicMessage>,
) -> Topic {
    Topic {
        topic,
        encoding: "protobuf",
        schema: Some((schema.to_string(), "protobuf", set.encode_to_vec())),
        messages: messages
            .iter()
            .enumerate()
            .map(|(k, m)| (k as u64 * 1000, m.encode_to_vec()))
            .collect(),
    }
}

fn sub(pool: &DescriptorPool, name: &str, fields: &[(&str, Value)]) -> DynamicMessage {
    let mut m = DynamicMessage::new(pool.get_message_by_name(name).expect("message"));
    for (f, v) in fields {
        m.set_field_by_name(f, v.clone());
    }
    m
}

/// Sample k: t = 20 µs·k, p = k/4 (f32), n = −k, inner.q = 2k, stamp = 1.7e9 s + 20 µs·k,
/// sim = 0.5 s + k ms; message 0 leaves everything at proto3 defaults except the stamps.
fn samples(pool: &DescriptorPool, count: i64) -> Vec<DynamicMessage> {
    (0..count)
        .map(|k| {
            let stamp = sub(
                pool,
                "google.protobuf.Timestamp",
                &[
                    ("seconds", Value::I64(1_700_000_000)),
                    ("nanos", Value::I32(20_000 * k as i32)),
                ],
            );
            let sim = sub(
                pool,
                "google.protobuf.Duration",
                &[("nanos", Value::I32(500_000_000 + 1_000_000 * k as i32))],
            );
            let mut fields = vec![
                ("stamp", Value::Message(stamp)),
                ("sim", Value::Message(sim)),
            ];
            if k > 0 {
                let inner = sub(pool, "gfm.Inner", &[("q", Value::F64(2.0 * k as f64))]);
                fields.extend([
                    ("t", Value::F64(20e-6 * k as f64)),
                    ("p", Value::F32(k as f32 / 4.0)),
                    ("n", Value::I64(-k)),
                    ("inner", Value::Message(inner)),
                    ("label", Value::String(format!("sample {k}"))),
                    ("on", Value::Bool(true)),
                    ("mode", Value::EnumNumber(1)),
                ]);
            }
            sub(pool, "gfm.Sample", &fields)
        })
        .collect()
}

#[test]
fn protobuf_scalars_nested_and_well_known_types() {
    for wkt in [true, false] {
        let set = gfm_descriptor_set(wkt);
        let pool = pool(&set);
        let bytes = write_mcap(&[proto_topic("/pb", &set, "gfm.Sample", samples(&pool, 4))]);
        let t = parse_ok(&bytes, &time_field("t"));
        let time_s: Vec<f64> = (0..4).map(|k| 20e-6 * k as f64).collect();
        assert_eq!(t.time_s, time_s, "wkt {wkt}");
        assert_eq!(
            names(&t),
            ["/pb.p", "/pb.n", "/pb.inner.q", "/pb.stamp", "/pb.sim"]
        );
        assert_eq!(values(&t, "/pb.p"), [0.0, 0.25, 0.5, 0.75]);
        assert_eq!(values(&t, "/pb.n"), [0.0, -1.0, -2.0, -3.0]);
        assert_eq!(values(&t, "/pb.inner.q"), [0.0, 2.0, 4.0, 6.0]);
        assert_eq!(values(&t, "/pb.sim"), [0.5, 0.501, 0.502, 0.503]);
        assert_eq!(values(&t, "/pb.stamp")[0], 1.7e9);
        assert_eq!(t.meta.revision, "MCAP (protobuf gfm.Sample)");
        assert_eq!(
            t.meta.warnings,
            [
                "topic '/pb': fields that are not channels: label (string \"\"), on (bool), \
              mode (enum)"
            ]
        );
    }
}

#[test]
fn protobuf_timestamp_time_field_is_relative_to_the_first_stamp() {
    let set = gfm_descriptor_set(true);
    let pool = pool(&set);
    let bytes = write_mcap(&[proto_topic("/pb", &set, "gfm.Sample", samples(&pool, 4))]);
    let t = parse_ok(&bytes, &time_field("/pb.stamp"));
    assert_eq!(t.time_s, [0.0, 2e-5, 4e-5, 6e-5]);
    assert!(
        t.meta.warnings[0].contains("google.protobuf.Timestamp"),
        "{:?}",
        t.meta.warnings
    );
    assert_eq!(
        names(&t),
        ["/pb.t", "/pb.p", "/pb.n", "/pb.inner.q", "/pb.sim"]
    );
    let t = parse_ok(&bytes, &time_field("sim"));
    assert_eq!(t.time_s, [0.5, 0.501, 0.502, 0.503]);
}

#[test]
fn protobuf_repeated_fields_are_batches() {
    let set = gfm_descriptor_set(true);
    let pool = pool(&set);
    let batch = |t: &[f64], v: &[f32], seq: u32| {
        sub(
            &pool,
            "gfm.Batch",
            &[
                ("t", Value::List(t.iter().map(|&x| Value::F64(x)).collect())),
                ("v", Value::List(v.iter().map(|&x| Value::F32(x)).collect())),
                ("seq", Value::U32(seq)),
            ],
        )
    };
    let messages = vec![
        batch(&[0.0, 0.5, 1.0], &[1.0, 2.0, 3.0], 0),
        batch(&[1.5, 2.0], &[4.0, 5.5], 1),
    ];
    let bytes = write_mcap(&[proto_topic("/batch", &set, "gfm.Batch", messages)]);
    let t = parse_ok(&bytes, &time_field("t"));
    assert_eq!(t.time_s, [0.0, 0.5, 1.0, 1.5, 2.0]);
    assert_eq!(values(&t, "/batch.v"), [1.0, 2.0, 3.0, 4.0, 5.5]);
    assert_eq!(
        t.meta.warnings,
        ["topic '/batch': fields that are not channels: seq (a single number beside arrays)"]
    );
}

#[test]
fn protobuf_schema_and_payload_errors() {
    let set = gfm_descriptor_set(true);
    let pool = pool(&set);
    let mut topic = proto_topic("/pb", &set, "gfm.Sample", samples(&pool, 2));
    topic.messages.push((9, vec![0x0a, 0xff]));
    let e = parse_err(&write_mcap(&[topic]), &time_field("t"));
    assert_eq!(e.location, topic_loc("/pb"));
    assert!(
        e.message
            .starts_with("message 3 (log_time 9 ns): not a valid protobuf gfm.Sample"),
        "{}",
        e.message
    );

    let topic = proto_topic("/pb", &set, "gfm.Missing", samples(&pool, 2));
    let e = parse_err(&write_mcap(&[topic]), &time_field("t"));
    assert_eq!(
        e.message,
        "protobuf schema 'gfm.Missing' does not define a message of that name"
    );

    let mut topic = proto_topic("/pb", &set, "gfm.Sample", samples(&pool, 2));
    topic.schema = Some(("gfm.Sample".to_string(), "protobuf", vec![0x0a, 0x05, 1]));
    let e = parse_err(&write_mcap(&[topic]), &time_field("t"));
    assert!(
        e.message
            .starts_with("protobuf schema 'gfm.Sample' is not a valid FileDescriptorSet"),
        "{}",
        e.message
    );
}

/// A schema whose nesting doubles at each of 20 levels (2²⁰ leaves) is refused, not walked.
#[test]
fn protobuf_schema_blowup_is_bounded() {
    let mut message_type: Vec<DescriptorProto> = (0..20)
        .map(|k| {
            let next = format!(".b.L{}", k + 1);
            self::message_type(
                &format!("L{k}"),
                vec![
                    field("a", 1, Type::Message, Some(&next)),
                    field("b", 2, Type::Message, Some(&next)),
                ],
            )
        })
        .collect();
    message_type.push(self::message_type(
        "L20",
        vec![field("x", 1, Type::Double, None)],
    ));
    let file = FileDescriptorProto {
        name: Some("b.proto".to_string()),
        package: Some("b".to_string()),
        message_type,
        syntax: Some("proto3".to_string()),
        ..FileDescriptorProto::default()
    };
    let set = FileDescriptorSet { file: vec![file] };
    let message = DynamicMessage::new(pool(&set).get_message_by_name("b.L0").expect("L0"));
    let e = parse_err(
        &write_mcap(&[proto_topic("/b", &set, "b.L0", vec![message])]),
        &ReadOptions::default(),
    );
    assert_eq!(
        e.message,
        "message 1 (log_time 0 ns): the schema nests more than 100000 fields"
    );
}

/// prost-reflect 0.16 panics on an unknown `syntax`; the reader refuses it first.
#[test]
fn protobuf_unknown_syntax_is_an_error() {
    let mut set = gfm_descriptor_set(true);
    let pool = pool(&set);
    set.file.last_mut().expect("gfm.proto").syntax = Some("editions".to_string());
    let e = parse_err(
        &write_mcap(&[proto_topic("/pb", &set, "gfm.Sample", samples(&pool, 2))]),
        &time_field("t"),
    );
    assert_eq!(
        e.message,
        "protobuf schema 'gfm.Sample' is not a valid FileDescriptorSet: unknown syntax 'editions'"
    );
}

// ---------------------------------------------------------------------------------------------
// Damaged files

fn valid_file() -> Vec<u8> {
    let n = 400;
    let time_s: Vec<f64> = (0..n).map(|k| k as f64 * 1e-4).collect();
    let v: Vec<f64> = time_s.iter().map(|t| (t * 314.0).sin()).collect();
    write_json(&trace(time_s, vec![("v", v)]), "/v", false)
}

#[test]
fn write_json_output_reads_back() {
    let t = parse_ok(&valid_file(), &time_field("t"));
    assert_eq!(t.samples(), 400);
    assert_eq!(t.time_s[399], 399.0 * 1e-4);
    assert_eq!(values(&t, "/v.v")[100], (100.0 * 1e-4 * 314.0f64).sin());
}

#[test]
fn truncated_file_is_an_error_naming_where_it_ends() {
    let bytes = valid_file();
    for cut in [bytes.len() / 2, bytes.len() - 1, bytes.len() - 9, 8, 30] {
        let e = parse_err(&bytes[..cut], &time_field("t"));
        assert!(e.message.contains("truncated"), "cut {cut}: {e}");
        assert_eq!(e.location, Some(Location::Byte(cut as u64)), "cut {cut}");
    }
    for cut in 0..bytes.len() {
        assert!(
            parse("cut.mcap", &bytes[..cut], &time_field("t")).is_err(),
            "cut at {cut} was read"
        );
    }
}

#[test]
fn wrong_magic_is_an_error_at_byte_0() {
    let mut bytes = valid_file();
    bytes[1] = b'X';
    let e = parse_err(&bytes, &ReadOptions::default());
    assert_eq!(e.location, Some(Location::Byte(0)));
    assert!(e.message.contains("no MCAP magic"), "{}", e.message);
    let e = parse_err(b"time,p\n0,1\n", &ReadOptions::default());
    assert_eq!(e.location, Some(Location::Byte(0)));
}

#[test]
fn damaged_end_magic_chunk_and_trailing_bytes_are_errors() {
    let bytes = valid_file();
    let len = bytes.len();
    let mut end = bytes.clone();
    end[len - 3] ^= 0xff;
    let e = parse_err(&end, &ReadOptions::default());
    assert_eq!(
        (e.location, e.message.as_str()),
        (
            Some(Location::Byte(len as u64 - 8)),
            "no MCAP end magic after the footer"
        )
    );

    let mut longer = bytes.clone();
    longer.extend_from_slice(b"junk");
    let e = parse_err(&longer, &ReadOptions::default());
    assert_eq!(
        (e.location, e.message.as_str()),
        (
            Some(Location::Byte(len as u64)),
            "4 byte(s) after the MCAP end magic"
        )
    );

    // a byte inside the zstd chunk: decompression or the chunk CRC fails
    let mut chunk = bytes.clone();
    chunk[len / 4] ^= 0x55;
    let e = parse_err(&chunk, &time_field("t"));
    assert!(
        e.message
            .starts_with("damaged MCAP data at or before this byte"),
        "{e}"
    );
    assert!(
        matches!(e.location, Some(Location::Byte(b)) if b > 0 && b <= len as u64),
        "{:?}",
        e.location
    );
}

// ---------------------------------------------------------------------------------------------
// Properties

/// 1–5 channels, 2–300 samples, finite values of both signs (normal, subnormal, zero),
/// strictly increasing time.
fn random_trace() -> impl Strategy<Value = Trace> {
    use prop::num::f64::{NEGATIVE, NORMAL, POSITIVE, SUBNORMAL, ZERO};
    let finite = POSITIVE | NEGATIVE | NORMAL | SUBNORMAL | ZERO;
    (1usize..=5, 2usize..=300, -1e3..1e3f64).prop_flat_map(move |(channels, n, t0)| {
        let steps = prop::collection::vec(1e-9..1.0f64, n - 1);
        let columns = prop::collection::vec(prop::collection::vec(finite, n), channels);
        (steps, columns).prop_map(move |(steps, columns)| {
            let later = steps.into_iter().scan(t0, |t, dt| {
                *t += dt;
                Some(*t)
            });
            let channels = columns
                .into_iter()
                .enumerate()
                .map(|(k, values)| Channel {
                    name: format!("ch{k}"),
                    unit: String::new(),
                    values,
                })
                .collect();
            Trace {
                time_s: std::iter::once(t0).chain(later).collect(),
                channels,
                meta: TraceMeta::default(),
            }
        })
    })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 64, ..ProptestConfig::default() })]

    /// write_json → parse gives the trace back exactly (JSON f64 round-trips), unbatched and
    /// batched.
    #[test]
    fn json_round_trip_is_exact(t in random_trace(), batched in any::<bool>()) {
        let bytes = write_json(&t, "/rt", batched);
        let back = parse("rt.mcap", &bytes, &time_field("t"))
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back.time_s, &t.time_s);
        prop_assert_eq!(back.channels.len(), t.channels.len());
        for (b, c) in back.channels.iter().zip(&t.channels) {
            prop_assert_eq!(&b.name, &format!("/rt.{}", c.name));
            prop_assert_eq!(&b.values, &c.values);
        }
        prop_assert!(back.meta.warnings.is_empty(), "{:?}", back.meta.warnings);
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 512, ..ProptestConfig::default() })]

    /// Arbitrary bytes, with or without the magic in front, give Ok or Err, never a panic.
    #[test]
    fn random_bytes_never_panic(
        tail in prop::collection::vec(any::<u8>(), 0..600),
        magic in any::<bool>(),
    ) {
        let mut bytes = if magic { b"\x89MCAP0\r\n".to_vec() } else { Vec::new() };
        bytes.extend(tail);
        let _ = parse("fuzz", &bytes, &ReadOptions::default());
    }

    /// A valid file with random bytes changed and a random cut never panics; a strict
    /// prefix is never read as a trace.
    #[test]
    fn damaged_valid_files_never_panic(
        edits in prop::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 0..4),
        cut in any::<prop::sample::Index>(),
    ) {
        let mut bytes = valid_file();
        for (at, b) in edits {
            let i = at.index(bytes.len());
            bytes[i] = b;
        }
        let _ = parse("fuzz", &bytes, &time_field("t"));
        let cut = cut.index(bytes.len());
        prop_assert!(parse("fuzz", &bytes[..cut], &time_field("t")).is_err());
    }
}

/// A decompression bomb: `chunks` zstd chunks, each of `per_chunk` JSON messages padded with
/// `pad` spaces (valid JSON, compressing to almost nothing).
fn bomb(chunks: u32, per_chunk: u32, pad: usize) -> Vec<u8> {
    let mut bytes = Vec::new();
    {
        let options = mcap::WriteOptions::new()
            .compression(Some(mcap::Compression::Zstd))
            .chunk_size(Some(u64::from(per_chunk) * (pad as u64 + 20)));
        let mut w = options.create(Cursor::new(&mut bytes)).expect("writer");
        let channel = w
            .add_channel(0, "/bomb", "json", &BTreeMap::new())
            .expect("channel");
        let body = format!("{{\"t\": 0, \"p\": 1{}}}", " ".repeat(pad));
        for k in 0..chunks * per_chunk {
            let header = MessageHeader {
                channel_id: channel,
                sequence: k,
                log_time: u64::from(k),
                publish_time: 0,
            };
            w.write_to_known_channel(&header, body.as_bytes())
                .expect("message");
        }
        w.finish().expect("finish");
    }
    bytes
}

/// A small file whose messages decompress beyond its allowance (100 × its size, at least
/// 32 MiB) is refused with the reason and the byte reached, before its content is held.
#[test]
fn a_decompression_bomb_is_refused() {
    let b = bomb(16, 40, 64 << 10); // 16 chunks of 40 × 64 KiB = 40 MiB decompressed
    assert!(b.len() < 200_000, "the bomb is small: {} bytes", b.len());
    let e = parse_err(&b, &ReadOptions::default());
    assert!(
        e.message.contains("decompression bomb") && e.message.contains("32 MiB"),
        "{e}"
    );
    assert!(
        matches!(e.location, Some(Location::Byte(n)) if n < b.len() as u64),
        "{e}"
    );
    // The same content in a file large enough for its ratio reads (only the ratio is refused).
    let fine = bomb(2, 4, 1 << 10);
    let t = parse_ok(&fine, &ReadOptions::default());
    assert_eq!(t.samples(), 8);
}

/// Writes the review's bomb (16 zstd chunks expanding to ~3.3 GB) to `$GFMCHECK_BOMB_OUT`,
/// for the peak-RSS measurement in `scripts/rss.sh`.
#[test]
#[ignore = "writes a file for scripts/rss.sh"]
fn write_review_bomb() {
    let out = std::env::var("GFMCHECK_BOMB_OUT").expect("GFMCHECK_BOMB_OUT");
    std::fs::write(out, bomb(16, 3200, 64 << 10)).unwrap();
}

/// Inputs the fuzzer found (fixtures/fuzz/mcap/, see its README): each is a located error.
#[test]
fn fuzz_found_inputs_are_errors() {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/fuzz/mcap/oom-4519b029.mcap");
    let e = parse_err(&std::fs::read(path).unwrap(), &ReadOptions::default());
    assert_eq!(e.location, Some(Location::Byte(158)), "{e}");
    assert!(e.message.contains("damaged MCAP data"), "{e}");
    // Its channel's topic claims 4 GiB: refused before the crate allocates for it (that
    // aborted the process under a 4 GB address-space limit).
    assert!(
        e.message
            .contains("a length inside the record (opcode 0x04)"),
        "{e}"
    );
}
