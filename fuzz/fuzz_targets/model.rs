//! Any text as a reference-model file (`gfmcheck.model/1`); when it parses, a short run of it
//! on the paper's base case. An error or a record, never a panic, and bounded time (the run is
//! 50 ms at 50 µs whatever the gains; a diverging one is stopped with an error).
#![no_main]
use gfmcheck::conditions::TestConditions;
use gfmcheck::sim::model::Model;
use gfmcheck::sim::SimSettings;
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let Ok(model) = Model::parse("fuzz.toml", text) else {
        return;
    };
    let s = SimSettings {
        step_s: 5e-5,
        duration_s: 0.05,
        t0_s: 0.02,
        output_step_s: 5e-5,
    };
    let _ = model.simulate(&TestConditions::new(), 1.5, &s);
});
