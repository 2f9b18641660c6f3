//! Any bytes into the PSCAD readers: the first NUL splits `.inf` text from `.out` text.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let (inf, out) = match data.iter().position(|&b| b == 0) {
        Some(i) => (&data[..i], &data[i + 1..]),
        None => (data, &data[..0]),
    };
    if let Ok(chans) = gfmcheck::trace::pscad::parse_inf("fuzz.inf", inf) {
        let _ = gfmcheck::trace::pscad::parse("fuzz.inf", &chans, &[("fuzz_01.out", 1, out)], &Default::default());
    }
    let _ = gfmcheck::trace::pscad::parse_out("fuzz.out", out, out.len() as u64, 11, &[1, 2]);
});
