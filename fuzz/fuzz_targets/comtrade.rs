//! Fuzzes the COMTRADE reader: the input up to its first 0 byte is a `.cfg`, the rest the
//! `.dat`; the whole input is also tried as a `.cff`. Any `Ok` or `Err` is fine; a panic, an
//! abort or a hang is a bug.
#![no_main]

use gfmcheck::trace::{comtrade, ReadOptions};
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let opts = ReadOptions::default();
    let (cfg, dat) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &[][..]),
    };
    let _ = comtrade::parse("fuzz.cfg", cfg, dat, &opts);
    let _ = comtrade::parse_cff("fuzz.cff", data, &opts);
});
