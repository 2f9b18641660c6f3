//! Any bytes into the CSV reader: Ok or Err, never a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let _ = gfmcheck::trace::delimited::parse_bytes("fuzz.csv", data, &Default::default());
});
