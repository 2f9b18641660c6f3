//! Any bytes as a campaign manifest (TOML) and as a case sheet (CSV): an error or a list of
//! tests, never a panic. Paths resolve against a fixed empty folder.
#![no_main]
use libfuzzer_sys::fuzz_target;

fuzz_target!(|data: &[u8]| {
    let root = std::env::temp_dir().join("gfmcheck-fuzz-campaign-root");
    let _ = std::fs::create_dir_all(&root);
    if let Ok(text) = std::str::from_utf8(data) {
        for is_toml in [true, false] {
            let _ = gfmcheck::audit::manifest::parse(&root, "fuzz", text, is_toml);
        }
    }
});
