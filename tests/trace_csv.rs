//! CSV reader: the real DyCoV export, PowerFactory-style and generic dialects, round trips,
//! hostile bytes, and each bad-input error naming its line.

mod common;

use gfmcheck::trace::{delimited, ReadOptions, Trace};
use gfmcheck::Location;
use proptest::prelude::*;

fn fixture(rel: &str) -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures")
        .join(rel)
}

fn parse(text: &str) -> Result<Trace, gfmcheck::InputError> {
    delimited::parse_bytes("t.csv", text.as_bytes(), &ReadOptions::default())
}

#[test]
fn dycov_phase_jump_export_reads_as_the_file_says() {
    // fixtures/external/dynawo-dycov-gfm-phase-jump: 264 rows, 5 ms step, ';', %.3e numbers.
    let t = gfmcheck::trace::read(
        &fixture("external/dynawo-dycov-gfm-phase-jump/Underdamped_PhaseJump_DeltaP_event.csv"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(t.samples(), 264);
    assert_eq!((t.time_s[0], *t.time_s.last().unwrap()), (0.0, 1.315));
    assert_eq!(t.meta.sample_rates_hz, vec![200.0]);
    let p = t.channel("P PCC (pu)").unwrap();
    assert_eq!(p.unit, "pu");
    // Line 46 of the file: "2.200e-01;6.067e-01;…" (SOURCE.md rounds it to 0.607).
    let k = t
        .time_s
        .iter()
        .position(|&x| (x - 0.22).abs() < 1e-12)
        .unwrap();
    assert_eq!(p.values[k], 0.6067);
    assert_eq!(p.values[0], 0.8);
    assert_eq!(t.channels.len(), 3);
}

#[test]
fn powerfactory_two_header_rows_decimal_comma_and_bom() {
    let text = "\u{feff}All calculations;Grid;Grid\r\nb:tnow in s;m:P:bus1 in MW;m:i1:bus1 in kA\r\n0,000;12,5;0,1\r\n0,001;13,5;0,2\r\n";
    let t = parse(text).unwrap();
    assert_eq!(t.time_s, vec![0.0, 0.001]);
    let p = t.channel("m:P:bus1 in MW").unwrap();
    assert_eq!(
        (p.unit.as_str(), p.values.clone()),
        ("MW", vec![12.5, 13.5])
    );
    assert_eq!(t.channel("m:i1:bus1 in kA").unwrap().unit, "kA");
    assert!(t.meta.revision.contains("decimal comma") && t.meta.revision.contains("2 header"));
}

#[test]
fn units_row_comments_tabs_and_milliseconds() {
    let text = "# exported by a tool\nTime\tP_poi\tI2\nms\tpu\tpu\n0\t1.0\t1.0\n\n0.5\t1.1\t1.2\n1.0\t1.2\t1.3\n";
    let t = parse(text).unwrap();
    assert_eq!(t.time_s, vec![0.0, 0.0005, 0.001]);
    assert_eq!(t.channel("P_poi").unwrap().unit, "pu");
    assert!(t
        .meta
        .warnings
        .iter()
        .any(|w| w.contains("converted to seconds")));
}

#[test]
fn bad_inputs_name_the_line_and_the_fix() {
    let cases = [
        ("", None, "empty"),
        ("t,p\n", None, "no numeric"),
        ("t,p\n0,1\n1,\n", Some(Location::Line(3)), "blank value"),
        ("t,p\n0,1\n1,abc\n", Some(Location::Line(3)), "not a number"),
        ("t,p\n0,1\n1,2,3\n", Some(Location::Line(3)), "fields"),
        ("t,p\n0,1\n0,2\n", Some(Location::Line(3)), "repeats"),
        (
            "t,p\n0,1\n1,2\n0.5,3\n",
            Some(Location::Line(4)),
            "backwards",
        ),
        ("t,p\n0,1\n1,NaN\n", Some(Location::Line(3)), "NaN"),
        ("t,p\n0,1\n1,inf\n", Some(Location::Line(3)), "inf"),
        ("t;p\n0;1\n", None, "at least two"),
    ];
    for (text, at, needle) in cases {
        let e = parse(text).unwrap_err();
        assert!(e.to_string().contains(needle), "{text:?}: {e}");
        if at.is_some() {
            assert_eq!(e.location, at, "{text:?}: {e}");
        }
        assert!(!e.fix.is_empty(), "{text:?} has a fix");
    }
}

#[test]
fn dedupe_keeps_the_last_repeated_sample() {
    let opts = ReadOptions {
        dedupe_time: true,
        ..ReadOptions::default()
    };
    let t = delimited::parse_bytes("t.csv", b"t,p\n0,1\n1,2\n1,3\n2,4\n", &opts).unwrap();
    assert_eq!(t.time_s, vec![0.0, 1.0, 2.0]);
    assert_eq!(t.channels[0].values, vec![1.0, 3.0, 4.0]);
}

#[test]
fn keep_selects_channels_and_rejects_unknown_names() {
    let opts = ReadOptions {
        keep: Some(vec!["b".into()]),
        ..ReadOptions::default()
    };
    let t = delimited::parse_bytes("t.csv", b"t,a,b\n0,1,2\n1,3,4\n", &opts).unwrap();
    assert_eq!(t.channels.len(), 1);
    assert_eq!(t.channels[0].values, vec![2.0, 4.0]);
    let opts = ReadOptions {
        keep: Some(vec!["zz".into()]),
        ..ReadOptions::default()
    };
    let e = delimited::parse_bytes("t.csv", b"t,a,b\n0,1,2\n1,3,4\n", &opts).unwrap_err();
    assert!(e.fix.contains("a, b"), "{e}");
}

fn synthetic() -> impl Strategy<Value = Trace> {
    common::random_trace(6, 80, |i| format!("Main:ch{i}"), &["pu", ""])
}

proptest! {
    #[test]
    fn csv_round_trips_exactly(t in synthetic(), dialect in 0usize..3) {
        let (sep, comma) = [(',', false), (';', true), ('\t', false)][dialect];
        let text = delimited::write(&t, sep, comma);
        let back = delimited::parse_bytes("rt.csv", text.as_bytes(), &ReadOptions::default()).unwrap();
        prop_assert_eq!(&back.time_s, &t.time_s);
        prop_assert_eq!(back.channels.len(), t.channels.len());
        for (a, b) in back.channels.iter().zip(&t.channels) {
            prop_assert_eq!(&a.values, &b.values);
            prop_assert_eq!(&a.unit, &b.unit);
        }
    }

    #[test]
    fn random_bytes_never_panic(bytes in proptest::collection::vec(any::<u8>(), 0..400)) {
        let _ = delimited::parse_bytes("fuzz.csv", &bytes, &ReadOptions::default());
    }

    #[test]
    fn random_text_never_panics(text in "[0-9a-z,;\t .\n\r#eE+-]{0,300}") {
        let _ = delimited::parse_bytes("fuzz.csv", text.as_bytes(), &ReadOptions::default());
    }
}

/// A file of several blocks and batches (the body is parsed in 256 KiB blocks, two in the first
/// batch, then sixteen at a time; a block after a comment line moves its rows up):
/// every value read, the line of an error in a late block exact, and blank and comment lines
/// between blocks counted.
#[test]
fn large_files_are_read_across_blocks_with_exact_lines() {
    let rows = 120_000; // ~6 MB: about 24 blocks, three batches
    let mut text = String::from("time,a,b\n");
    for k in 0..rows {
        if k == 50_000 {
            text.push_str("# a comment\n\n");
        }
        text.push_str(&format!(
            "{:e},{:.8e},{}\n",
            k as f64 * 1e-4,
            (k as f64).sin(),
            k
        ));
    }
    let t = parse(&text).unwrap();
    assert_eq!(t.samples(), rows);
    assert_eq!(t.channel("b").unwrap().values[rows - 1], (rows - 1) as f64);
    let a = &t.channel("a").unwrap().values;
    assert_eq!(
        a[77_777],
        format!("{:.8e}", 77_777f64.sin()).parse::<f64>().unwrap()
    );
    // Row k is on line k + 2, plus 2 after the comment and blank line.
    let bad_row = 100_000;
    let line = bad_row + 2 + 2;
    let broken = text.replacen(
        &format!("\n{:e},", bad_row as f64 * 1e-4),
        &format!("\n{:e},x", bad_row as f64 * 1e-4),
        1,
    );
    let e = parse(&broken).unwrap_err();
    assert_eq!(e.location, Some(Location::Line(line)), "{e}");
    assert!(e.message.contains("column 'a'"), "{e}");
    let short = text.replacen(&format!("\n{:e},", bad_row as f64 * 1e-4), "\n1,", 1);
    let e = parse(&short).unwrap_err();
    assert_eq!(e.location, Some(Location::Line(line)), "{e}");
    // A time step that goes back is reported on its own line, across the comment.
    let back = text.replacen(&format!("\n{:e},", 90_000f64 * 1e-4), "\n0,", 1);
    let e = parse(&back).unwrap_err();
    assert_eq!(e.location, Some(Location::Line(90_000 + 4)), "{e}");
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    /// Every number is read as the standard library's correctly rounded parser reads it, in
    /// any notation the writers use (exponent forms, plain decimals, many digits, signs,
    /// decimal commas with `;`).
    #[test]
    fn numbers_are_correctly_rounded(values in prop::collection::vec(any::<f64>().prop_filter("finite", |v| v.is_finite()), 2..40), digits in 0usize..20, comma in any::<bool>()) {
        let forms = |v: f64, k: usize| match k % 4 {
            0 => format!("{v:e}"),
            1 => format!("{v:.digits$e}"),
            2 => format!("{:.digits$}", v.clamp(-1e30, 1e30)),
            _ => format!("{v:+}"),
        };
        let (sep, mut text) = if comma { (';', String::from("t;x\n")) } else { (',', String::from("t,x\n")) };
        let mut expect = Vec::new();
        for (k, &v) in values.iter().enumerate() {
            let s = forms(v, k);
            expect.push(s.parse::<f64>().unwrap());
            let s = if comma { s.replace('.', ",") } else { s };
            // Padded fields take the general parser, bare ones the fused fast path.
            if k % 2 == 0 {
                text.push_str(&format!("{k}{sep} {s} \n"));
            } else {
                text.push_str(&format!("{k}{sep}{s}\n"));
            }
        }
        let t = parse(&text).unwrap();
        let got = &t.channel("x").unwrap().values;
        for (g, e) in got.iter().zip(&expect) {
            prop_assert_eq!(g.to_bits(), e.to_bits());
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(128))]

    /// Rows are read alike whatever their layout: plain rows (parsed straight from the block)
    /// and rows with CRLF, padding, quoted numbers, a quoted separator in an unkept text column,
    /// or comment and blank lines before them (split line by line) give the same values, and a
    /// bad value after them is still reported on its own line.
    #[test]
    fn every_row_layout_reads_the_same(
        rows in prop::collection::vec((any::<f64>().prop_filter("finite", |v| v.is_finite()), 0u8..6), 1..50),
        bad in any::<bool>(),
    ) {
        // The first data row is plain: the header detection needs a row of numbers.
        let mut text = String::from("t,x,label\n-1,0,0\n");
        let mut line = 2;
        for (k, &(v, layout)) in rows.iter().enumerate() {
            let row = match layout {
                0 => format!("{k},{v:e},7\n"),
                1 => format!("{k},{v:e},7\r\n"),
                2 => format!("{k}, {v:e} ,7\n"),
                3 => format!("{k},\"{v:e}\",7\n"),
                4 => format!("{k},{v:e},\"a,b\"\n"),
                _ => {
                    line += 2;
                    format!("# note\n\n{k},{v:e},7\n")
                }
            };
            line += 1;
            text.push_str(&row);
        }
        if bad {
            text.push_str(&format!("{},1e,7\n", rows.len()));
        }
        let opts = ReadOptions { keep: Some(vec!["x".into()]), ..ReadOptions::default() };
        let got = delimited::parse_bytes("layouts.csv", text.as_bytes(), &opts);
        if bad {
            let e = got.unwrap_err();
            prop_assert_eq!(&e.location, &Some(Location::Line(line + 1)), "{}", e);
        } else {
            let t = got.unwrap();
            let want: Vec<u64> = std::iter::once(0.0).chain(rows.iter().map(|&(v, _)| format!("{v:e}").parse::<f64>().unwrap())).map(f64::to_bits).collect();
            let got: Vec<u64> = t.channel("x").unwrap().values.iter().map(|v| v.to_bits()).collect();
            prop_assert_eq!(got, want);
            let time: Vec<f64> = (-1..rows.len() as i64).map(|k| k as f64).collect();
            prop_assert_eq!(&t.time_s, &time);
        }
    }
}

/// Every file a trace is read from is hashed unless the caller asks not to (`inspect`, which
/// reports no hash): the same samples either way, the SHA-256 of each file's bytes by default,
/// none with `skip_sha256`. CSV, COMTRADE (`.cfg` + `.dat`), PSCAD (`.inf` + `.out`) and MCAP.
#[test]
fn files_are_hashed_unless_the_caller_skips_it() {
    use gfmcheck::trace::source::sha256_hex;
    for (rel, keep, time) in [
        ("demo/insufficient_margin.csv", None, None),
        ("models/droop-1.4.cfg", None, None),
        // A partial output set: the channel kept is in one of the .out files present.
        (
            "external/wangziwei-pnnl39-3ibr-partial/3IBR.inf",
            Some(vec!["Erc_1".to_string()]),
            None,
        ),
        ("models/hybrid-1.3.mcap", None, Some("t".to_string())),
    ] {
        let path = fixture(rel);
        let hashed_opts = ReadOptions {
            keep,
            mcap_time_field: time,
            ..ReadOptions::default()
        };
        let hashed = gfmcheck::trace::read(&path, &hashed_opts).unwrap();
        let want: Vec<String> = hashed
            .meta
            .files
            .iter()
            .map(|f| sha256_hex(&std::fs::read(f).unwrap()))
            .collect();
        assert_eq!(hashed.meta.sha256, want, "{rel}");
        let opts = ReadOptions {
            skip_sha256: true,
            ..hashed_opts
        };
        let bare = gfmcheck::trace::read(&path, &opts).unwrap();
        assert!(bare.meta.sha256.is_empty(), "{rel}");
        assert_eq!(bare.meta.files, hashed.meta.files, "{rel}");
        assert_eq!(bare.time_s, hashed.time_s, "{rel}");
        for (a, b) in bare.channels.iter().zip(&hashed.channels) {
            assert_eq!(a.values, b.values, "{rel}");
        }
    }
}

/// A last line without a line end is left out with a warning naming it: a file cut while it
/// was written ends so, and a number cut inside its digits still parses (here `5.0915` of
/// `5.0915e-1`, ten times the value). A final blank line without one changes nothing, nor
/// does DOS end-of-file padding.
#[test]
fn an_unterminated_last_line_is_left_out_with_a_warning() {
    let whole = "t,p\n0,5.0915e-1\n0.1,5.0915e-1\n0.2,5.0915e-1\n";
    let t = parse(whole).unwrap();
    assert_eq!((t.samples(), t.meta.warnings.len()), (3, 0));
    let cut = parse(&whole[..whole.len() - 4]).unwrap();
    assert_eq!(cut.samples(), 2);
    assert!(cut
        .channel("p")
        .unwrap()
        .values
        .iter()
        .all(|&v| v == 0.50915));
    assert!(
        cut.meta
            .warnings
            .iter()
            .any(|w| w.starts_with("line 4, the last, has no line end")),
        "{:?}",
        cut.meta.warnings
    );
    // Nor does DOS end-of-file padding (Ctrl-Z) after the last line end.
    for tail in ["   ", "\u{1a}", " \u{1a}\u{1a}"] {
        let padded = parse(&format!("{whole}{tail}")).unwrap();
        assert_eq!(
            (padded.samples(), padded.meta.warnings.len()),
            (3, 0),
            "{tail:?}: {:?}",
            padded.meta.warnings
        );
    }
}

/// A time column named with its unit as a suffix (`time_ms`, `t_us`, `time_s`) is read in
/// that unit: `time_ms` read as seconds stretched the trace a thousandfold.
#[test]
fn time_unit_suffixes_are_read() {
    for (name, scale) in [
        ("time_ms", 1e-3),
        ("t_ms", 1e-3),
        ("time_us", 1e-6),
        ("t_us", 1e-6),
        ("time_s", 1.0),
    ] {
        let t = parse(&format!("{name},p\n0,1\n200,1\n400,1\n")).unwrap();
        assert_eq!(t.time_s[1], 200.0 * scale, "{name}");
    }
}
