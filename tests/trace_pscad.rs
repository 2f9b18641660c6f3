//! PSCAD .inf/.out reader: the complete 24-channel SIM3 set, the partial 342-channel set with a
//! decoy report, tokenizer traps, round trips and hostile bytes.

mod common;

use gfmcheck::trace::{pscad, read, ReadOptions, Trace};
use gfmcheck::Location;
use proptest::prelude::*;
use std::path::{Path, PathBuf};

fn fixture(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("fixtures/external")
        .join(rel)
}

#[test]
fn sim3_three_file_set_reads_as_the_files_say() {
    let t = read(
        &fixture("cleitoncmf-minicurso-sim3/SIM3.inf"),
        &ReadOptions::default(),
    )
    .unwrap();
    // SOURCE.md: 24 channels over _01 (10), _02 (10), _03 (4); 385 rows, 0 … 0.09984 s.
    assert_eq!(t.channels.len(), 24);
    assert_eq!(t.samples(), 385);
    assert_eq!((t.time_s[0], *t.time_s.last().unwrap()), (0.0, 0.09984));
    assert_eq!(t.meta.files.len(), 4);
    // Row 2 of SIM3_01.out: "0.26000000000000E-03  0.25542561357753E-04 …" → PGB(1) = Main:Ia:1.
    assert_eq!(
        t.channel("Main:Ia:1").unwrap().values[1],
        0.25542561357753e-4
    );
    // Last row of SIM3_01.out, column 10 (PGB 10 = Main:Va:1): -14.582866541659.
    assert_eq!(
        t.channel("Main:Va:1").unwrap().values[384],
        -14.582866541659
    );
    // SIM3_03.out row 2, first channel (PGB 21 = Main:Pc): 0.57924800074748E-06.
    assert_eq!(t.channel("Main:Pc").unwrap().values[1], 0.57924800074748e-6);
    assert!((t.meta.sample_rates_hz[0] - 1.0 / 0.26e-3).abs() < 1e-6);
}

#[test]
fn an_out_path_finds_its_inf() {
    let a = read(
        &fixture("cleitoncmf-minicurso-sim3/SIM3_02.out"),
        &ReadOptions::default(),
    )
    .unwrap();
    assert_eq!(a.channels.len(), 24);
}

#[test]
fn partial_set_names_the_missing_file_and_reads_what_is_asked() {
    let inf = fixture("wangziwei-pnnl39-3ibr-partial/3IBR.inf");
    let e = read(&inf, &ReadOptions::default()).unwrap_err();
    assert!(e.file.ends_with("3IBR_01.out"), "{e}");
    assert!(e.fix.contains("`keep`") || e.fix.contains("`map`"), "{e}");
    // PGB 341/342 live in 3IBR_35.out, which is present.
    let keep = vec![
        "ConvBridge_Avg:Erc_1".to_string(),
        "ConvBridge_Avg:PinsR_1".to_string(),
    ];
    let t = read(
        &inf,
        &ReadOptions {
            keep: Some(keep),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    assert_eq!(t.samples(), 4820);
    assert_eq!(*t.time_s.last().unwrap(), 19.99885);
    // Last line of 3IBR_35.out: "19.998850000000  0.99101985063681E-01  0.45954568434300E-01".
    assert_eq!(
        t.channel("ConvBridge_Avg:Erc_1").unwrap().values[4819],
        0.99101985063681e-1
    );
    assert_eq!(
        t.channel("ConvBridge_Avg:PinsR_1").unwrap().values[4819],
        0.45954568434300e-1
    );
    // The same channels kept by their descriptions alone (`Desc=` without `Group=`).
    let by_desc = read(
        &inf,
        &ReadOptions {
            keep: Some(vec!["Erc_1".into(), "pinsr_1".into()]),
            ..ReadOptions::default()
        },
    )
    .unwrap();
    let names: Vec<&str> = by_desc.channels.iter().map(|c| c.name.as_str()).collect();
    assert_eq!(names, ["ConvBridge_Avg:Erc_1", "ConvBridge_Avg:PinsR_1"]);
    // A description several groups share is ambiguous; the message lists the full names.
    let e = read(
        &inf,
        &ReadOptions {
            keep: Some(vec!["Iq".into()]),
            ..ReadOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("ambiguous") && e.matches(":Iq").count() >= 2,
        "{e}"
    );
}

#[test]
fn duplicate_names_are_keyed_by_pgb() {
    let chans = pscad::parse_inf(
        "3IBR.inf",
        &std::fs::read(fixture("wangziwei-pnnl39-3ibr-partial/3IBR.inf")).unwrap(),
    )
    .unwrap();
    assert_eq!(chans.len(), 342);
    let dups: Vec<&str> = chans
        .iter()
        .filter(|c| c.name.starts_with("Type3_WTG_Avg:Qg_pu"))
        .map(|c| c.name.as_str())
        .collect();
    assert_eq!(dups.len(), 2, "{dups:?}");
    assert!(dups.iter().all(|n| n.contains('#')));
}

#[test]
fn decoy_report_is_refused_with_a_reason() {
    let bytes = std::fs::read(fixture("wangziwei-pnnl39-3ibr-partial/E_13_14_1.out")).unwrap();
    let e = pscad::parse_out("E_13_14_1.out", &bytes[..], bytes.len() as u64, 3, &[1]).unwrap_err();
    assert!(e.message.contains("text report"), "{e}");
    assert!(matches!(e.location, Some(Location::Line(_))));
}

#[test]
fn tokenizer_survives_spaces_unsorted_lines_and_missing_fields() {
    let inf = b"PGB(2) Output Desc=\"P poi total\" Group=\"Meters\" Units=\"MW\"\nPGB(1)  Output  Desc=\"Ia:1\" Group=\"Main\" Max=2.0 Min=-2.0 Units=\"\"\n\n";
    let c = pscad::parse_inf("x.inf", inf).unwrap();
    assert_eq!(c[0].pgb, 1);
    assert_eq!(c[1].name, "Meters:P poi total");
    assert_eq!(c[1].unit, "MW");
    let e = pscad::parse_inf(
        "x.inf",
        b"PGB(1) Output Desc=\"a\"\nPGB(1) Output Desc=\"b\"\n",
    )
    .unwrap_err();
    assert!(e.message.contains("twice"), "{e}");
    let e = pscad::parse_inf("x.inf", b"hello\n").unwrap_err();
    assert_eq!(e.location, Some(Location::Line(1)));
}

#[test]
fn out_rows_with_wrong_counts_and_fortran_exponents() {
    let (t, v) = pscad::parse_out(
        "a.out",
        &b"title\n 0.0 1.0D+00\n 0.1 0.5-104\n"[..],
        40,
        2,
        &[1],
    )
    .unwrap();
    assert_eq!(t, vec![0.0, 0.1]);
    assert_eq!(v[0], vec![1.0, 0.5e-104]);
    let e = pscad::parse_out("a.out", &b"title\n 0.0 1.0\n 0.1\n"[..], 20, 2, &[1]).unwrap_err();
    assert_eq!(e.location, Some(Location::Line(3)));
}

#[test]
fn psout_is_refused_with_the_conversion_recipe() {
    let e = gfmcheck::trace::detect(Path::new("run.psout"), b"\x00\x01").unwrap_err();
    assert!(e.fix.contains("PSOUT Reader"), "{e}");
}

fn synthetic() -> impl Strategy<Value = Trace> {
    common::random_trace(25, 40, |i| format!("G{}:s {i}", i % 3), &["", "kA", "pu"])
}

proptest! {
    #[test]
    fn pscad_round_trips_exactly(t in synthetic()) {
        let dir = std::env::temp_dir().join(format!("gfmcheck-pscad-{}-{}", std::process::id(), t.channels.len() * 1000 + t.samples()));
        std::fs::create_dir_all(&dir).unwrap();
        let (inf, outs) = pscad::write(&t, "case_r00001");
        std::fs::write(dir.join("case_r00001.inf"), inf).unwrap();
        for (name, text) in &outs {
            std::fs::write(dir.join(name), text).unwrap();
        }
        let back = read(&dir.join("case_r00001.inf"), &ReadOptions::default()).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        prop_assert_eq!(&back.time_s, &t.time_s);
        prop_assert_eq!(back.channels.len(), t.channels.len());
        for (a, b) in back.channels.iter().zip(&t.channels) {
            prop_assert_eq!(&a.name, &b.name);
            prop_assert_eq!(&a.unit, &b.unit);
            prop_assert_eq!(&a.values, &b.values);
        }
    }

    #[test]
    fn random_bytes_never_panic(inf in proptest::collection::vec(any::<u8>(), 0..300), out in proptest::collection::vec(any::<u8>(), 0..300), cols in 0usize..12) {
        if let Ok(chans) = pscad::parse_inf("f.inf", &inf) {
            let _ = pscad::parse("f.inf", &chans, &[("f_01.out", 1, &out)], &ReadOptions::default());
        }
        let _ = pscad::parse_out("f.out", &out[..], out.len() as u64, cols, &[]);
    }
}

/// A `.out` of several blocks and batches (rows are parsed in 256 KiB blocks in parallel):
/// every value read across a blank line, the line of a bad value in a late block exact (and
/// not taken for a text report), and a line without end refused instead of buffered.
#[test]
fn large_out_files_are_read_across_blocks_with_exact_lines() {
    let rows = 30_000; // ~2 MB: about 8 blocks, two batches
    let mut text = String::from(" PSCAD title line\n");
    for k in 0..rows {
        if k == 12_345 {
            text.push('\n');
        }
        let t = k as f64 * 5e-5;
        text.push_str(&format!(
            "  {:.12E}  {:.10E}  {:.10E}\n",
            t,
            t.sin(),
            (k as f64).sqrt()
        ));
    }
    let (t, v) = pscad::parse_out("big.out", text.as_bytes(), text.len() as u64, 3, &[2]).unwrap();
    assert_eq!(t.len(), rows);
    assert_eq!(v[0].len(), rows);
    let k = 20_000;
    let want: f64 = format!("{:.10E}", (k as f64).sqrt()).parse().unwrap();
    assert_eq!(v[0][k].to_bits(), want.to_bits());
    assert_eq!(
        t[rows - 1],
        format!("{:.12E}", (rows - 1) as f64 * 5e-5)
            .parse::<f64>()
            .unwrap()
    );
    // Row k is on line k + 2, plus 1 after the blank line.
    let bad = 25_000;
    let needle = format!("  {:.12E}  ", bad as f64 * 5e-5);
    let broken = text.replacen(&needle, &format!("{needle}x"), 1);
    let e = pscad::parse_out("big.out", broken.as_bytes(), 0, 3, &[2]).unwrap_err();
    assert_eq!(e.location, Some(Location::Line(bad + 3)), "{e}");
    assert!(!e.message.contains("text report"), "{e}");
    let endless = format!("title\n 0.0 1.0 2.0\n{}", " 1.0".repeat(5 << 20));
    let e = pscad::parse_out("endless.out", endless.as_bytes(), 0, 3, &[2]).unwrap_err();
    assert!(e.message.contains("line longer than 16 MiB"), "{e}");
    assert_eq!(e.location, Some(Location::Line(3)), "{e}");
}

/// An error in a set's values names the `.out` that holds them and its exact line (blank
/// lines counted), not the `.inf`: time going backwards (time is read from the first `.out`),
/// a NaN in a kept channel (an unkept one is not read), and a second file whose time column
/// differs from the first.
#[test]
fn value_errors_name_the_out_file_and_its_line() {
    let inf: String = (1..=11)
        .map(|n| format!("PGB({n}) Output Desc=\"c{n}\" Group=\"G\" Units=\"pu\"\n"))
        .collect();
    let chans = pscad::parse_inf("s.inf", inf.as_bytes()).unwrap();
    let row = |t: f64, v: &str| format!(" {t:.4E}{}\n", format!(" {v}").repeat(10));
    let first = format!(
        "title\n{}{}\n{}",
        row(0.0, "1.0"),
        row(0.2, "1.0"),
        row(0.1, "1.0")
    );
    let opts = ReadOptions::default();
    let e = pscad::parse("s.inf", &chans, &[("s_01.out", 1, first.as_bytes())], &opts).unwrap_err();
    assert_eq!(
        (e.file.as_str(), &e.location),
        ("s_01.out", &Some(Location::Line(5))),
        "{e}"
    );
    assert!(e.message.contains("backwards"), "{e}");

    // Channel c1 (the line's second number) is NaN on line 3.
    let nan = format!(
        "title\n{} 1.0000E-1 NaN{}\n",
        row(0.0, "1.0"),
        " 1.0".repeat(9)
    );
    let e = pscad::parse("s.inf", &chans, &[("s_01.out", 1, nan.as_bytes())], &opts).unwrap_err();
    assert_eq!(
        (e.file.as_str(), &e.location),
        ("s_01.out", &Some(Location::Line(3))),
        "{e}"
    );
    assert!(e.message.contains("number 2 on the line is NaN"), "{e}");
    let only_c2 = ReadOptions {
        keep: Some(vec!["G:c2".into()]),
        ..ReadOptions::default()
    };
    let t = pscad::parse(
        "s.inf",
        &chans,
        &[("s_01.out", 1, nan.as_bytes())],
        &only_c2,
    )
    .unwrap();
    assert_eq!(t.channel("G:c2").unwrap().values, vec![1.0, 1.0]);

    let one = format!("title\n{}{}", row(0.0, "1.0"), row(0.1, "1.0"));
    let two = "title\n 0.0 1.0\n\n 0.2 1.0\n";
    let outs: [(&str, usize, &[u8]); 2] = [
        ("s_01.out", 1, one.as_bytes()),
        ("s_02.out", 2, two.as_bytes()),
    ];
    let e = pscad::parse("s.inf", &chans, &outs, &opts).unwrap_err();
    assert_eq!(
        (e.file.as_str(), &e.location),
        ("s_02.out", &Some(Location::Line(4))),
        "{e}"
    );
    assert!(e.message.contains("differs from s_01.out"), "{e}");
}

/// An `.out` cut inside its last line loses that row, with a warning naming the file.
#[test]
fn a_cut_out_file_loses_its_last_row_with_a_warning() {
    let dir = std::env::temp_dir().join(format!("gfmcheck-pscad-cut-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for f in ["SIM3.inf", "SIM3_01.out", "SIM3_02.out", "SIM3_03.out"] {
        std::fs::copy(fixture("cleitoncmf-minicurso-sim3").join(f), dir.join(f)).unwrap();
    }
    let whole = read(&dir.join("SIM3.inf"), &ReadOptions::default()).unwrap();
    for f in ["SIM3_01.out", "SIM3_02.out", "SIM3_03.out"] {
        let bytes = std::fs::read(dir.join(f)).unwrap();
        let end = bytes
            .iter()
            .rposition(|&b| !b.is_ascii_whitespace())
            .unwrap();
        std::fs::write(dir.join(f), &bytes[..end - 3]).unwrap();
    }
    let cut = read(&dir.join("SIM3.inf"), &ReadOptions::default()).unwrap();
    assert_eq!(cut.samples(), whole.samples() - 1);
    assert_eq!(cut.meta.warnings.len(), 3, "{:?}", cut.meta.warnings);
    assert!(
        cut.meta.warnings[0].contains("SIM3_01.out: line"),
        "{:?}",
        cut.meta.warnings
    );
    std::fs::remove_dir_all(&dir).unwrap();
}
