//! Any text as a channel mapping over a CSV trace: the first line is the `p_poi` right-hand
//! side, the second the `i2` one (a channel, a description alone, or an expression), the rest
//! is the trace. An error or per-unit series, never a panic, and bounded time however the
//! expression is built (signs, factors, names holding operators).
#![no_main]
use gfmcheck::mapping::MappingSpec;
use gfmcheck::trace::{delimited, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let mut parts = text.splitn(3, '\n');
    let (Some(p), Some(i), Some(csv)) = (parts.next(), parts.next(), parts.next()) else {
        return;
    };
    let Ok(trace) = delimited::parse_bytes("fuzz.csv", csv.as_bytes(), &ReadOptions::default())
    else {
        return;
    };
    let spec = MappingSpec {
        map: vec![
            ("p_poi".into(), p.into()),
            ("i2".into(), i.into()),
            ("time".into(), "time".into()),
        ],
        p_unit: Some("pu".into()),
        i_unit: Some("pu".into()),
        ..MappingSpec::default()
    };
    let _ = spec.apply("fuzz.csv", &trace);
});
