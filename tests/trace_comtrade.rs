//! COMTRADE reader: real files from `fixtures/external` (values checked against the raw `.dat`
//! numbers and the cfg's `a·x + b`), the error paths, a write→parse round trip in every data
//! format, and panic-freedom on random and mutated input.

use gfmcheck::trace::comtrade::{self, DatFormat};
use gfmcheck::trace::source::Loaded;
use gfmcheck::trace::{Channel, ReadOptions, Trace};
use gfmcheck::{InputError, Location};
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/external")
        .join(rel)
}

fn bytes(rel: &str) -> Vec<u8> {
    std::fs::read(fixture(rel)).unwrap_or_else(|e| panic!("{rel}: {e}"))
}

fn read_with(rel: &str, opts: &ReadOptions) -> Result<Trace, InputError> {
    let path = fixture(rel);
    comtrade::read(&path, &Loaded::from(bytes(rel)), opts)
}

fn read(rel: &str) -> Trace {
    read_with(rel, &ReadOptions::default()).unwrap_or_else(|e| panic!("{e}"))
}

fn values<'a>(t: &'a Trace, name: &str) -> &'a [f64] {
    &t.channel(name)
        .unwrap_or_else(|| panic!("no channel {name}"))
        .values
}

fn close(what: &str, a: f64, b: f64, tol: f64) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol:e})");
}

fn has_warning(t: &Trace, needle: &str) -> bool {
    t.meta.warnings.iter().any(|w| w.contains(needle))
}

const DPARRINI: &str = "dparrini-python-comtrade";

/// IA..3I0 of the dparrini sample: a = 0.1138916015625, b = 0.05694580078125, PS = s,
/// primary/secondary = 933/1.
fn dparrini_ia(raw: f64) -> f64 {
    (raw * 0.1138916015625 + 0.05694580078125) * 933.0
}

fn check_dparrini_ascii(t: &Trace) {
    // 40 records at 1200 Hz: t = 0 … 39/1200 = 0.0325 s.
    assert_eq!(t.samples(), 40);
    assert_eq!(t.time_s[0], 0.0);
    close("t_last", t.time_s[39], 39.0 / 1200.0, 1e-12);
    assert_eq!(t.meta.sample_rates_hz, vec![1200.0]);
    let names: Vec<&str> = t.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["IA", "IB", "IC", "3I0"]);
    assert!(
        t.channels.iter().all(|c| c.unit == "A"),
        "unit ' A' trimmed"
    );
    // Record 1 is `1,72500,-83,68,7,-8,…`: IA = (−83·0.1138916015625 + 0.05694580078125)·933
    // = −9.39605712890625·933 = −8766.521301269531 A (primary side).
    close("IA[1]", values(t, "IA")[0], -8766.521301269531, 1e-9);
    close(
        "IA[1] formula",
        values(t, "IA")[0],
        dparrini_ia(-83.0),
        1e-9,
    );
    // Record 40 is `40,105000,-169,41,18,-110,…`: IB = (41·a + b)·933 = 4409.825866699219,
    // 3I0 = (−110·a + b)·933 = −11635.564636230469.
    close("IB[40]", values(t, "IB")[39], 4409.825866699219, 1e-9);
    close("3I0[40]", values(t, "3I0")[39], -11635.564636230469, 1e-9);
    assert!(
        has_warning(t, "secondary side (PS = S)") && has_warning(t, "IA ×933/1"),
        "{:?}",
        t.meta.warnings
    );
}

#[test]
fn dparrini_ascii_2013_pair() {
    let t = read("dparrini-python-comtrade/sample_ascii.cfg");
    check_dparrini_ascii(&t);
    // Start 05:55:30.075011, trigger 05:55:30.078261: 3.25 ms.
    assert_eq!(
        t.meta.revision,
        "COMTRADE 2013 ASCII, trigger at t = 0.00325 s"
    );
    assert_eq!(
        t.meta.files,
        [
            fixture("dparrini-python-comtrade/sample_ascii.cfg"),
            fixture("dparrini-python-comtrade/sample_ascii.dat")
        ]
    );
}

/// The cfg's line frequency is kept (60 Hz in dparrini's sample), written back as the trace
/// states it, and `0` (no frequency) when it states none.
#[test]
fn the_line_frequency_is_read_and_written() {
    let t = read("dparrini-python-comtrade/sample_ascii.cfg");
    assert_eq!(t.meta.line_frequency_hz, Some(60.0));
    let mut u = Trace::from_columns(
        vec![0.0, 1e-3, 2e-3],
        [("v".to_string(), "V".to_string(), vec![1.0, 2.0, 3.0])],
    );
    assert_eq!(
        round_trip(&u, DatFormat::Ascii).meta.line_frequency_hz,
        None
    );
    u.meta.line_frequency_hz = Some(50.0);
    assert_eq!(
        round_trip(&u, DatFormat::Ascii).meta.line_frequency_hz,
        Some(50.0)
    );
}

#[test]
fn dparrini_ascii_cff_equals_the_pair() {
    let cff = read("dparrini-python-comtrade/sample_ascii.cff");
    check_dparrini_ascii(&cff);
    assert!(cff.meta.revision.starts_with("COMTRADE 2013 ASCII (.cff)"));
    let pair = read("dparrini-python-comtrade/sample_ascii.cfg");
    assert_eq!(cff.time_s, pair.time_s);
    assert_eq!(cff.channels, pair.channels);
}

#[test]
fn utf8_station_and_ctrl_z_cfgs_read_with_the_ascii_dat() {
    // Upstream pairs both variants with sample_ascii.dat (no own .dat exists).
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    for cfg in ["sample_ascii_utf-8.cfg", "sample_sub_char.cfg"] {
        let t = comtrade::parse(
            cfg,
            &bytes(&format!("{DPARRINI}/{cfg}")),
            &dat,
            &ReadOptions::default(),
        )
        .unwrap_or_else(|e| panic!("{e}"));
        check_dparrini_ascii(&t);
        assert!(
            !has_warning(&t, "not UTF-8"),
            "{cfg}: {:?}",
            t.meta.warnings
        );
    }
}

#[test]
fn dparrini_binary_1999() {
    let t = read("dparrini-python-comtrade/sample_bin.cfg");
    // 5 records of 8 + 4·2 + 2 (16 digitals = 1 word) = 18 bytes; every timestamp is 0, so time
    // comes from 15360 Hz: t_last = 4/15360 s.
    assert_eq!(t.samples(), 5);
    close("t_last", t.time_s[4], 4.0 / 15360.0, 1e-15);
    assert_eq!(
        t.meta.revision,
        "COMTRADE 1999 BINARY, trigger at t = 0.000065 s"
    );
    assert!(t.meta.warnings.is_empty(), "{:?}", t.meta.warnings);
    // Record 1 bytes 8..10 = 6d 9e → i16 0x9e6d = −24979; VA = −24979·0.000361849 kV (PS = P).
    close("VA[1]", values(&t, "VA")[0], -9.038626171, 1e-12);
    // Record 1 VN = 0x3019 = 12313 → 12313·0.000016493 = 0.203078309 kV.
    close("VN[1]", values(&t, "VN")[0], 0.203078309, 1e-12);
    // Record 5 VC = 0x6dcd = 28109 → 28109·0.000371569 = 10.444433021 kV.
    close("VC[5]", values(&t, "VC")[4], 10.444433021, 1e-12);
    assert_eq!(t.channel("VA").map(|c| c.unit.as_str()), Some("kV"));
}

#[test]
fn dparrini_float32_cff() {
    let t = read("dparrini-python-comtrade/sample_float32.cff");
    // DAT FLOAT32: 4214 bytes = 301 records of 4 + 4 + 4 + 2; 100 Hz → t_last = 3.0 s.
    assert_eq!(t.samples(), 301);
    close("t_last", t.time_s[300], 3.0, 1e-12);
    assert_eq!(
        t.meta.revision,
        "COMTRADE 2013 FLOAT32 (.cff), trigger at t = 1.5 s"
    );
    let c = &t.channels[0];
    assert_eq!((c.name.as_str(), c.unit.as_str()), ("test/out1", "none"));
    // Record 1 f32 bytes 03 d2 33 40 = 2.8096930980682373; a = 1, b = 0.
    assert_eq!(
        c.values[0],
        f64::from(f32::from_le_bytes([0x03, 0xd2, 0x33, 0x40]))
    );
    close("out1[1]", c.values[0], 2.8096930980682373, 0.0);
    // Record 301 f32 bytes cd b9 33 42 = 44.93144607543945.
    close("out1[301]", c.values[300], 44.93144607543945, 0.0);
    // Its timestamps step by 10 (µs with timemult 1) against a 10 ms sample interval.
    assert!(
        has_warning(&t, "timestamps disagree"),
        "{:?}",
        t.meta.warnings
    );
}

#[test]
fn float32_a_and_b_are_applied_with_a_warning() {
    let cff = bytes("dparrini-python-comtrade/sample_float32.cff");
    let line = b"none,1.000000,0.000000,";
    let at = cff
        .windows(line.len())
        .position(|w| w == line)
        .expect("analog line");
    let mut edited = cff[..at].to_vec();
    edited.extend_from_slice(b"none,2.000000,0.500000,");
    edited.extend_from_slice(&cff[at + line.len()..]);
    let t = comtrade::parse_cff("x.cff", &edited, &ReadOptions::default()).unwrap();
    // 2·2.8096930980682373 + 0.5
    close("out1[1]", t.channels[0].values[0], 6.119386196136475, 1e-12);
    assert!(has_warning(&t, "FLOAT32 channels with a ≠ 1 or b ≠ 0"));
}

#[test]
fn zhangsonggui_1991_gbk_segmented_record() {
    let t = read("zhangsonggui-comtrade-io/ascii_1991.cfg");
    assert_eq!(t.samples(), 2131);
    assert_eq!(t.channels.len(), 24);
    assert!(t.meta.revision.starts_with("COMTRADE 1991 ASCII"));
    // Eight segments, all 1200 Hz.
    assert_eq!(t.meta.sample_rates_hz, vec![1200.0]);
    // Samples 1–289 are contiguous: t_289 = 288/1200 s.
    close("t_289", t.time_s[288], 288.0 / 1200.0, 1e-12);
    // The recorder paused between segments: record 290's timestamp is 3444166 µs, record 1's
    // −77500 µs, so record 290 is at 3.521666 s (not 289/1200 s).
    close("t_290", t.time_s[289], 3.521666, 1e-9);
    // Record 1452 (a segment start, after endsamp 1451) is contiguous with 1451 …
    close(
        "t_1452-t_1451",
        t.time_s[1451] - t.time_s[1450],
        1.0 / 1200.0,
        1e-9,
    );
    // … and the last segment starts at record 2100, stamp 17232500 µs: t_2131 =
    // (17232500 + 77500) µs + 31/1200 s = 17.335833… s (its own stamp: 17258333 µs).
    close("t_2131", t.time_s[2130], 17.31 + 31.0 / 1200.0, 1e-9);
    assert!(
        has_warning(&t, "5 pause(s) between sample-rate segments"),
        "{:?}",
        t.meta.warnings
    );
    // Record 1: `1,-77500,-000001,…,+000025,…`: Ia1 = −1·0.001 A, Ua1 = 25·0.001 V.
    close("Ia1[1]", values(&t, "Ia1")[0], -0.001, 1e-15);
    close("Ua1[1]", values(&t, "Ua1")[0], 0.025, 1e-15);
    // Record 2131: Ux (9th analog) = −000008 → −0.008 V; 1991 has no PS: as recorded.
    close("Ux[2131]", values(&t, "Ux")[2130], -0.008, 1e-15);
    assert!(has_warning(&t, "no primary/secondary fields (1991 layout)"));
    // GBK names (Ua对侧 = "Ua" b6 d4 b2 e0) decode lossily and stay distinct.
    assert!(has_warning(&t, "not UTF-8"));
    let remote: Vec<&Channel> = t
        .channels
        .iter()
        .filter(|c| c.name.starts_with("Ua") && c.name.contains('\u{fffd}'))
        .collect();
    assert_eq!(remote.len(), 2, "Ua对侧 and Ua本侧");
    assert_ne!(remote[0].name, remote[1].name);
}

#[test]
fn wisp_cp1251_ascii_83_segments_secondary_side() {
    let t = read("wisp-comtrade-relay-recordings/1.cfg");
    assert_eq!(t.samples(), 5316);
    assert!(t.meta.revision.starts_with("COMTRADE 2000 ASCII"));
    assert!(has_warning(&t, "revision year '2000'"));
    assert!(has_warning(&t, "not UTF-8"));
    // Rate segments 2401.509521 Hz up to 708 …: t_2 = 1/2401.509521 s.
    close("t_2", t.time_s[1], 1.0 / 2401.509521, 1e-15);
    // t_last = Σ n_i/samp_i − 1/samp_1 over the 83 segments = 2.2114198760473855 s (the
    // recorder's own timestamps step 416 µs instead of 416.4 and end at 2.209084 s).
    close("t_last", t.time_s[5315], 2.2114198760473855, 1e-9);
    assert!(!has_warning(&t, "timestamps"), "{:?}", t.meta.warnings);
    // Record 1 `1,0,-3188,4760,-1588,-13,…`; UA: a = 0.016552, PS = S, 100/1:
    // −3188·0.016552·100 = −5276.7776 V on the primary side.
    close("UA[1]", values(&t, "UA")[0], -5276.7776, 1e-9);
    // Record 5316 `5316,2209084,4751,-2577,…`: UB = −2577·0.016552·100 = −4265.4504 V.
    close("UB[5316]", values(&t, "UB")[5315], -4265.4504, 1e-9);
    assert!(has_warning(&t, "UA ×100/1"));
}

#[test]
fn wisp_nrates_zero_time_from_timestamps() {
    let t = read("wisp-comtrade-relay-recordings/3.cfg");
    // 1360 records of 8 + 24·2 + 64/16·2 = 64 bytes (87040 bytes); nrates = 0.
    assert_eq!(t.samples(), 1360);
    // Timestamps (timemult 1.00): record 2 = 1249 µs, record 1360 = 1698295 µs.
    close("t_2", t.time_s[1], 1249e-6, 1e-12);
    close("t_last", t.time_s[1359], 1.698295, 1e-12);
    assert!(!t.meta.sample_rates_hz.is_empty(), "measured from the axis");
    // Names and units are space-padded: 'F1-IA               ', 'A     '.
    let ia = t.channel("F1-IA").expect("trimmed name");
    assert_eq!(ia.unit, "A");
    // Record 1 raw 17: 17·0.001953 A ·1000/1 (S) = 33.201 A.
    close("F1-IA[1]", ia.values[0], 33.201, 1e-9);
}

#[test]
fn wisp_binary32_2013() {
    let t = read("wisp-comtrade-relay-recordings/5.cfg");
    // 202 records of 8 + 37·4 + ⌈300/16⌉·2 = 194 bytes; 2000 Hz; sample numbers start at 0.
    assert_eq!(t.samples(), 202);
    close("t_last", t.time_s[201], 201.0 / 2000.0, 1e-12);
    assert!(t.meta.revision.starts_with("COMTRADE 2013 BINARY32"));
    // Record 1 raw Id = 15, Ie = −1041, In1 = −1839; a = 1e-6; Id, Ie 1/1 S, In1 1000/1 S.
    close("Id[1]", values(&t, "Id")[0], 15e-6, 1e-15);
    close("Ie[1]", values(&t, "Ie")[0], -1041e-6, 1e-15);
    close("In1[1]", values(&t, "In1")[0], -1.839, 1e-12);
    // Record 202 raw Ub = 6423: 6423e-6 · 10000/100 = 0.6423 V.
    close("Ub[202]", values(&t, "Ub")[201], 0.6423, 1e-12);
}

#[test]
fn keep_decodes_only_the_named_channels() {
    let opts = ReadOptions {
        keep: Some(vec!["IB".into()]),
        ..ReadOptions::default()
    };
    let t = read_with("dparrini-python-comtrade/sample_ascii.cfg", &opts).unwrap();
    assert_eq!(t.channels.len(), 1);
    close("IB[40]", values(&t, "IB")[39], 4409.825866699219, 1e-9);
    let opts = ReadOptions {
        keep: Some(vec!["IZ".into()]),
        ..ReadOptions::default()
    };
    let e = read_with("dparrini-python-comtrade/sample_ascii.cfg", &opts).unwrap_err();
    assert_eq!(e.location, Some(Location::Channel("IZ".into())));
    assert!(e.fix.contains("IA, IB, IC, 3I0"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// errors

fn ascii_cfg() -> String {
    String::from_utf8(bytes("dparrini-python-comtrade/sample_ascii.cfg")).unwrap()
}

fn parse_ascii(cfg: &str, dat: &[u8]) -> Result<Trace, InputError> {
    comtrade::parse("rec.cfg", cfg.as_bytes(), dat, &ReadOptions::default())
}

#[test]
fn truncated_binary_dat_names_the_record_and_byte() {
    let cfg = bytes("dparrini-python-comtrade/sample_bin.cfg");
    let dat = bytes("dparrini-python-comtrade/sample_bin.dat");
    let e = comtrade::parse("bin.cfg", &cfg, &dat[..80], &ReadOptions::default()).unwrap_err();
    // 80 bytes = 4 whole records of 18 bytes + 8: record 5 (from byte 72) is incomplete.
    assert_eq!(e.file, "bin.dat");
    assert_eq!(e.location, Some(Location::Record(5)));
    assert!(
        e.message.contains("from byte 72") && e.message.contains("ends at byte 80"),
        "{e}"
    );
}

#[test]
fn truncated_ascii_dat_names_the_record() {
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    let text = String::from_utf8(dat).unwrap();
    let cut: String = text.lines().take(37).map(|l| format!("{l}\n")).collect();
    let e = parse_ascii(&ascii_cfg(), cut.as_bytes()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(38)));
    assert!(e.message.contains("after 37 record(s)"), "{e}");
}

#[test]
fn extra_records_are_ignored_with_a_warning() {
    let mut dat = bytes("dparrini-python-comtrade/sample_bin.dat");
    let first = dat[..18].to_vec();
    dat.extend_from_slice(&first);
    let cfg = bytes("dparrini-python-comtrade/sample_bin.cfg");
    let t = comtrade::parse("bin.cfg", &cfg, &dat, &ReadOptions::default()).unwrap();
    assert_eq!(t.samples(), 5);
    assert!(
        has_warning(&t, "18 byte(s) past endsamp 5"),
        "{:?}",
        t.meta.warnings
    );
}

#[test]
fn missing_dat_companion_names_the_file() {
    let dir = std::env::temp_dir().join(format!("gfm-comtrade-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cfg = dir.join("lonely.cfg");
    std::fs::write(&cfg, ascii_cfg()).unwrap();
    let e = comtrade::read(
        &cfg,
        &Loaded::from(ascii_cfg().into_bytes()),
        &ReadOptions::default(),
    )
    .unwrap_err();
    assert!(
        e.message
            .contains(&dir.join("lonely.dat").display().to_string()),
        "{e}"
    );
    assert!(e.message.contains("lonely.DAT"), "{e}");
    // An upper-case .DAT is found, and a .dat path finds its .cfg.
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    std::fs::write(dir.join("lonely.DAT"), &dat).unwrap();
    check_dparrini_ascii(
        &comtrade::read(
            &cfg,
            &Loaded::from(ascii_cfg().into_bytes()),
            &ReadOptions::default(),
        )
        .unwrap(),
    );
    let t = comtrade::read(
        &dir.join("lonely.DAT"),
        &Loaded::from(dat.clone()),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(t.meta.files, [cfg.clone(), dir.join("lonely.DAT")]);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn unknown_file_type_is_an_error_at_its_line() {
    let cfg = ascii_cfg().replace("\nASCII\n", "\nBINARY16\n");
    let e = parse_ascii(&cfg, b"").unwrap_err();
    assert_eq!(e.file, "rec.cfg");
    assert_eq!(e.location, Some(Location::Line(16)));
    assert!(
        e.message.contains("unknown data file type 'BINARY16'"),
        "{e}"
    );
}

#[test]
fn fewer_analog_lines_than_declared_is_an_error() {
    // Declares 5 analog channels but lists 4: the 5th "analog" line is digital line 1.
    let cfg = ascii_cfg().replace("8,4A,4D", "9,5A,4D");
    let e = parse_ascii(&cfg, b"").unwrap_err();
    assert_eq!(e.location, Some(Location::Line(7)));
    assert!(
        e.message.contains("analog channel 5 of 5: 5 field(s)"),
        "{e}"
    );
    // A cfg that stops inside the channel lines.
    let short: String = ascii_cfg()
        .lines()
        .take(5)
        .map(|l| format!("{l}\n"))
        .collect();
    let e = parse_ascii(&short, b"").unwrap_err();
    assert_eq!(e.location, Some(Location::Line(6)));
    assert!(e.message.contains("analog channel line 4 of 4"), "{e}");
}

#[test]
fn missing_samples_are_errors_naming_channel_and_record() {
    // ASCII: a blank field (record 3, IB).
    let dat = String::from_utf8(bytes("dparrini-python-comtrade/sample_ascii.dat")).unwrap();
    let blank = dat.replace("3,74167,55,-53,", "3,74167,55,,");
    let e = parse_ascii(&ascii_cfg(), blank.as_bytes()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(3)));
    assert!(e.message.contains("'IB' has a blank field"), "{e}");
    // …but not when that channel is not kept.
    let opts = ReadOptions {
        keep: Some(vec!["IA".into()]),
        ..ReadOptions::default()
    };
    assert!(comtrade::parse("rec.cfg", ascii_cfg().as_bytes(), blank.as_bytes(), &opts).is_ok());
    // BINARY: 0x8000 in VB of record 2 (bytes 18 + 10..12).
    let cfg = bytes("dparrini-python-comtrade/sample_bin.cfg");
    let mut bin = bytes("dparrini-python-comtrade/sample_bin.dat");
    bin[28..30].copy_from_slice(&i16::MIN.to_le_bytes());
    let e = comtrade::parse("bin.cfg", &cfg, &bin, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(2)));
    assert!(
        e.message
            .contains("'VB' has the missing-value code 0x8000 at byte 28"),
        "{e}"
    );
    // BINARY32: 0x80000000 in Ia of record 1.
    let cfg5 = bytes("wisp-comtrade-relay-recordings/5.cfg");
    let mut b32 = bytes("wisp-comtrade-relay-recordings/5.dat");
    b32[8..12].copy_from_slice(&i32::MIN.to_le_bytes());
    let e = comtrade::parse("5.cfg", &cfg5, &b32, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(1)));
    assert!(
        e.message
            .contains("'Ia' has the missing-value code 0x80000000"),
        "{e}"
    );
    // FLOAT32: a NaN in record 3 (the DAT section is the last 4214 bytes; records of 14 bytes,
    // the value at offset 8).
    let mut cff = bytes("dparrini-python-comtrade/sample_float32.cff");
    let at = cff.len() - 4214 + 2 * 14 + 8;
    cff[at..at + 4].copy_from_slice(&f32::NAN.to_le_bytes());
    let e = comtrade::parse_cff("f.cff", &cff, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(3)));
    assert!(e.message.contains("'test/out1' has a NaN"), "{e}");
}

#[test]
fn infinite_binary_samples_are_errors_naming_channel_record_and_byte() {
    // FLOAT32: +inf in record 5 (checked as decoded, not after).
    let mut cff = bytes("dparrini-python-comtrade/sample_float32.cff");
    let at = cff.len() - 4214 + 4 * 14 + 8;
    cff[at..at + 4].copy_from_slice(&f32::INFINITY.to_le_bytes());
    let e = comtrade::parse_cff("f.cff", &cff, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(5)));
    assert!(
        e.message.contains("'test/out1' decodes to inf at byte"),
        "{e}"
    );
    // BINARY32: a finite sample that the cfg's scale overflows (a = 1e308, sample 2^30).
    let cfg5 = String::from_utf8(bytes("wisp-comtrade-relay-recordings/5.cfg")).unwrap();
    let mut b32 = bytes("wisp-comtrade-relay-recordings/5.dat");
    b32[8..12].copy_from_slice(&(1i32 << 30).to_le_bytes());
    let line = cfg5.lines().nth(2).unwrap();
    let mut fields: Vec<&str> = line.split(',').collect();
    fields[5] = "1e308";
    let huge = cfg5.replacen(line, &fields.join(","), 1);
    let e = comtrade::parse("5.cfg", huge.as_bytes(), &b32, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Record(1)));
    assert!(e.message.contains("'Ia' decodes to inf"), "{e}");
    assert!(e.message.contains("overflows"), "{e}");
}

/// A minimal 1991 cfg: no revision field, 10-field analog lines, no timemult line.
const CFG_1991: &str = "ST,DEV\n1,1A,0D\n1,V1,A,,kV,0.5,1,0,-32767,32767\n50\n1\n1000,3\n\
                        01/01/91,00:00:00.000000\n01/01/91,00:00:00.001000\nASCII\n";

#[test]
fn ascii_1991_minimal_and_its_99999_code() {
    let t = parse_ascii(CFG_1991, b"1,0,10\n2,1000,20\n3,2000,-4\n").unwrap();
    // V1 = 0.5·x + 1: 6, 11, −1 kV at 0, 1, 2 ms.
    assert_eq!(t.channels[0].values, [6.0, 11.0, -1.0]);
    assert_eq!(t.time_s, [0.0, 0.001, 0.002]);
    assert_eq!(
        t.meta.revision,
        "COMTRADE 1991 ASCII, trigger at t = 0.001 s"
    );
    let e = parse_ascii(CFG_1991, b"1,0,10\n2,1000,99999\n3,2000,-4\n").unwrap_err();
    assert_eq!(e.location, Some(Location::Record(2)));
    assert!(e.message.contains("missing-value code 99999"), "{e}");
}

#[test]
fn duplicate_and_empty_names_are_made_unique() {
    let cfg = ascii_cfg()
        .replace("2,IB ,", "2,IA,")
        .replace("3,IC ,", "3, ,");
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    let t = parse_ascii(&cfg, &dat).unwrap();
    let names: Vec<&str> = t.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["IA", "IA #2", "A3", "3I0"]);
    assert!(
        has_warning(&t, "analog 2 'IA' → 'IA #2'"),
        "{:?}",
        t.meta.warnings
    );
}

#[test]
fn cff_errors() {
    let cff = bytes("dparrini-python-comtrade/sample_float32.cff");
    // Byte count larger than the file.
    let at = cff.windows(4).position(|w| w == b"4214").unwrap();
    let mut longer = cff.clone();
    longer[at + 3] = b'5';
    let e = comtrade::parse_cff("f.cff", &longer, &ReadOptions::default()).unwrap_err();
    assert_eq!(e.location, Some(Location::Byte(cff.len() as u64)));
    assert!(e.message.contains("announces 4215 bytes"), "{e}");
    // DAT section type disagrees with the CFG's ft.
    let mut other = cff.clone();
    other.splice(at - 9..at - 2, b"BINARY ".iter().copied());
    let e = comtrade::parse_cff("f.cff", &other, &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("DAT section is BINARY but"), "{e}");
    assert_eq!(e.location, Some(Location::Line(23)));
    // No DAT section at all.
    let e = comtrade::parse_cff("f.cff", &cff[..at - 30], &ReadOptions::default()).unwrap_err();
    assert!(e.message.contains("no '--- file type: DAT"), "{e}");
}

// ---------------------------------------------------------------------------------------------
// write → parse round trip

fn trace(time_s: Vec<f64>, columns: Vec<Vec<f64>>) -> Trace {
    let unit = |i: usize| if i.is_multiple_of(2) { "V" } else { "A" };
    Trace::from_columns(
        time_s,
        columns
            .into_iter()
            .enumerate()
            .map(|(i, v)| (format!("ch{i}"), unit(i).to_string(), v)),
    )
}

fn round_trip(t: &Trace, format: DatFormat) -> Trace {
    let (cfg, dat) = comtrade::write(t, "ST", format);
    comtrade::parse("rt.cfg", cfg.as_bytes(), &dat, &ReadOptions::default())
        .unwrap_or_else(|e| panic!("{format:?}: {e}\n{cfg}"))
}

/// The writer's quantization bound: a/2 with a = (max − min)/2/L, plus f64 rounding.
fn quantization(values: &[f64], format: DatFormat) -> f64 {
    let limit = match format {
        DatFormat::Binary32 => f64::from(i32::MAX),
        _ => f64::from(i16::MAX),
    };
    let lo = values.iter().copied().fold(f64::INFINITY, f64::min);
    let hi = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
    (hi - lo) / 2.0 / limit / 2.0 * (1.0 + 1e-9) + 1e-12 * (lo.abs() + hi.abs())
}

fn samples() -> impl Strategy<Value = (f64, Vec<Vec<f32>>)> {
    (1usize..=6, 2usize..=200, 1e-6f64..1e-2).prop_flat_map(|(channels, n, dt)| {
        let value = prop_oneof![-1e6f32..1e6f32, -1.0f32..1.0f32, Just(0.0f32)];
        (
            Just(dt),
            proptest::collection::vec(proptest::collection::vec(value, n), channels),
        )
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(96))]

    #[test]
    fn write_then_parse_round_trips((dt, columns) in samples()) {
        let n = columns[0].len();
        let time: Vec<f64> = (0..n).map(|k| k as f64 * dt).collect();
        let values = columns.iter().map(|c| c.iter().map(|&v| f64::from(v)).collect());
        let t = trace(time, values.collect());
        use DatFormat::{Ascii, Binary, Binary32, Float32};
        for format in [Ascii, Binary, Binary32, Float32] {
            let back = round_trip(&t, format);
            prop_assert_eq!(back.samples(), n);
            for (a, b) in back.time_s.iter().zip(&t.time_s) {
                let tol = 1e-12 * (1.0 + b.abs());
                prop_assert!((a - b).abs() <= tol, "{:?}: t {} vs {}", format, a, b);
            }
            prop_assert_eq!(back.meta.sample_rates_hz.len(), 1);
            for (c, orig) in back.channels.iter().zip(&t.channels) {
                prop_assert_eq!(&c.name, &orig.name);
                prop_assert_eq!(&c.unit, &orig.unit);
                if format == DatFormat::Float32 {
                    prop_assert_eq!(&c.values, &orig.values);
                    continue;
                }
                let tol = quantization(&orig.values, format);
                for (a, b) in c.values.iter().zip(&orig.values) {
                    prop_assert!(
                        (a - b).abs() <= tol,
                        "{:?} {}: {} vs {} (tol {:e})", format, c.name, a, b, tol
                    );
                }
            }
        }
    }

}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(1024))]

    #[test]
    fn random_bytes_never_panic(
        cfg in proptest::collection::vec(any::<u8>(), 0..600),
        dat in proptest::collection::vec(any::<u8>(), 0..600),
    ) {
        let opts = ReadOptions::default();
        let _ = comtrade::parse("f.cfg", &cfg, &dat, &opts);
        let _ = comtrade::parse_cff("f.cff", &cfg, &opts);
    }

    #[test]
    fn mutated_real_files_never_panic(
        which in 0usize..4,
        edits in proptest::collection::vec((any::<prop::sample::Index>(), any::<u8>()), 1..8),
        cut in any::<prop::sample::Index>(),
    ) {
        let (cfg, dat) = [
            ("sample_ascii.cfg", "sample_ascii.dat"),
            ("sample_bin.cfg", "sample_bin.dat"),
            ("sample_ascii.cff", ""),
            ("sample_float32.cff", ""),
        ][which];
        let mut a = bytes(&format!("{DPARRINI}/{cfg}"));
        let b = if dat.is_empty() { Vec::new() } else { bytes(&format!("{DPARRINI}/{dat}")) };
        for (i, v) in &edits {
            let k = i.index(a.len());
            a[k] = *v;
        }
        let opts = ReadOptions::default();
        if dat.is_empty() {
            let _ = comtrade::parse_cff("f.cff", &a, &opts);
            let _ = comtrade::parse_cff("f.cff", &a[..cut.index(a.len())], &opts);
        } else {
            let _ = comtrade::parse("f.cfg", &a, &b, &opts);
            let _ = comtrade::parse("f.cfg", &a, &b[..cut.index(b.len())], &opts);
        }
    }
}

#[test]
fn non_uniform_time_is_written_as_timestamps() {
    let t = trace(
        vec![0.0, 0.001, 0.0025, 0.004],
        vec![vec![1.0, 2.0, 3.0, 4.0]],
    );
    for format in [DatFormat::Ascii, DatFormat::Binary] {
        let back = round_trip(&t, format);
        assert_eq!(back.time_s, [0.0, 0.001, 0.0025, 0.004]);
        let tol = quantization(&t.channels[0].values, format);
        close("v", back.channels[0].values[2], 3.0, tol);
    }
}

/// Real-world tolerance: rate lines whose endsamp does not grow are read as per-rate sample
/// counts (cumulative 20, 40), with a warning; a zero count is refused. A revision year that
/// C37.111 never had (2001) is read with the 1999/2013 rules, with a warning.
#[test]
fn non_growing_endsamp_is_read_as_counts_with_a_warning() {
    let cfg = ascii_cfg()
        .replace("\n1\n1200,40\n", "\n2\n1200,20\n600,20\n")
        .replace("IED123,2013", "IED123,2001");
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    let t = parse_ascii(&cfg, &dat).unwrap();
    assert_eq!(t.samples(), 40);
    assert!(
        has_warning(&t, "read as sample counts per rate (last samples 20, 40)"),
        "{:?}",
        t.meta.warnings
    );
    assert!(
        has_warning(&t, "revision year '2001'"),
        "{:?}",
        t.meta.warnings
    );
    // 20 samples at 1200 Hz, then 20 at 600 Hz.
    let dt = |k: usize| t.time_s[k + 1] - t.time_s[k];
    assert!((dt(5) - 1.0 / 1200.0).abs() < 1e-9 && (dt(30) - 1.0 / 600.0).abs() < 1e-9);
    let zero = ascii_cfg().replace("\n1\n1200,40\n", "\n2\n1200,40\n600,0\n");
    let e = parse_ascii(&zero, &dat).unwrap_err();
    assert!(e.message.contains("neither grow"), "{e}");
}

/// A sample rate no recording has (1e308 Hz) collapses the time axis to nothing; it is
/// refused at its line, with the accepted range.
#[test]
fn an_absurd_sample_rate_is_refused_at_its_line() {
    let dat = bytes("dparrini-python-comtrade/sample_ascii.dat");
    let cfg = ascii_cfg().replace("\n1\n1200,40\n", "\n1\n1e308,40\n");
    let e = parse_ascii(&cfg, &dat).unwrap_err();
    assert!(e.message.contains("'1e308,40' is not samp,endsamp"), "{e}");
    assert!(e.fix.contains("0 to 1e9"), "{e}");
}
