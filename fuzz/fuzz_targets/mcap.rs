//! Any bytes into the MCAP reader, with and without a time field: Ok or Err, never a panic,
//! an abort or a hang.
#![no_main]

use gfmcheck::trace::{mcap, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = mcap::parse("fuzz", data, &Default::default());
    let opts = ReadOptions {
        mcap_time_field: Some("t".to_string()),
        ..ReadOptions::default()
    };
    let _ = mcap::parse("fuzz", data, &opts);
});
