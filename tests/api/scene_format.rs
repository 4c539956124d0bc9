//! Every rule of `formats/scene.md`, through `penumbra::scene::parse`. Each test names
//! the rule (`S-…`) it checks.

use penumbra::scene::{
    parse, parse_with_limits, to_text, Limits, LineError, Scene, SceneError, SceneSegment,
    MAX_ABS_COORDINATE, MAX_FILE_BYTES, MAX_LINE_BYTES, MAX_SEGMENTS,
};
use penumbra::Segment;
use proptest::prelude::*;

const F: &str = "s.txt";

fn ok(text: &str) -> Scene {
    match parse(text.as_bytes(), F) {
        Ok(s) => s,
        Err(e) => panic!("{text:?} should parse, got: {e}"),
    }
}

fn err(bytes: impl AsRef<[u8]>) -> SceneError {
    match parse(bytes.as_ref(), F) {
        Ok(s) => panic!(
            "{:?} should be refused, parsed {} segments",
            bytes.as_ref(),
            s.segments.len()
        ),
        Err(e) => e,
    }
}

/// Error's `(line, column)` and its full message.
fn err_at(bytes: impl AsRef<[u8]>) -> (usize, usize, String) {
    let e = err(bytes);
    let (file, line, column) = e.location();
    assert_eq!(file, F);
    (line, column, e.to_string())
}

fn seg(x0: f64, y0: f64, x1: f64, y1: f64, t: f64) -> SceneSegment {
    SceneSegment {
        seg: Segment::from_coords(x0, y0, x1, y1),
        t,
    }
}

/// The single segment of a one-line scene.
fn one(text: &str) -> SceneSegment {
    let s = ok(text);
    assert_eq!(s.segments.len(), 1, "{text:?}");
    s.segments[0]
}

/// The value of `field` when written as x0 of an otherwise valid segment.
fn value(field: &str) -> f64 {
    one(&format!("{field} 7 8 9")).seg.a.x
}

// ---- S-COUNT, S-T default -------------------------------------------------------------

#[test]
fn s_count_four_fields_is_an_opaque_segment() {
    assert_eq!(one("1 2 3 4\n"), seg(1.0, 2.0, 3.0, 4.0, 0.0));
}

#[test]
fn s_count_five_fields_carry_the_transmittance() {
    assert_eq!(one("1 2 3 4 0.25\n"), seg(1.0, 2.0, 3.0, 4.0, 0.25));
}

#[test]
fn s_count_segments_keep_file_order() {
    let s = ok("0 0 1 0\n5 5 6 6 1\n-1 -1 -2 -2 0.5\n");
    assert_eq!(
        s.segments,
        vec![
            seg(0.0, 0.0, 1.0, 0.0, 0.0),
            seg(5.0, 5.0, 6.0, 6.0, 1.0),
            seg(-1.0, -1.0, -2.0, -2.0, 0.5)
        ]
    );
}

#[test]
fn s_count_too_few_fields_point_after_the_last_field() {
    for (text, col, found) in [("7", 2, "1"), ("1 2", 4, "2"), ("  1 2 3   # c", 8, "3")] {
        let (line, column, msg) = err_at(format!("0 0 1 0\n{text}\n"));
        assert_eq!((line, column), (2, col), "{text:?}: {msg}");
        assert!(
            msg.ends_with(&format!(
                "expected 4 or 5 fields (x0 y0 x1 y1 [t]), found {found}"
            )),
            "{msg}"
        );
    }
}

#[test]
fn s_count_too_many_fields_point_at_the_sixth() {
    for text in ["1 2 3 4 0 5", "1 2 3 4 0 5 6 7 8 9 10"] {
        let (line, column, msg) = err_at(text);
        assert_eq!((line, column), (1, 11), "{msg}");
        assert!(msg.ends_with("found 6 or more"), "{msg}");
    }
}

#[test]
fn s_count_is_checked_before_the_fields() {
    let (_, column, msg) = err_at("abc 1 2");
    assert_eq!(column, 8);
    assert!(msg.contains("found 3"), "{msg}");
}

// ---- S-COMMENT, S-BLANK, S-FIELDS -------------------------------------------------------

#[test]
fn s_comment_runs_to_the_end_of_the_line() {
    let s = ok("# heading, with 1 2 3 4 numbers\n0 0 1 0 # wall 9 9 9\n  # indented\n");
    assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.0)]);
}

#[test]
fn s_comment_starts_anywhere_even_glued_to_a_number() {
    assert_eq!(one("0 0 1 0#x"), seg(0.0, 0.0, 1.0, 0.0, 0.0));
    assert_eq!(one("0 0 1 0 0.5#"), seg(0.0, 0.0, 1.0, 0.0, 0.5));
    // The comment takes away fields too: what is left is what counts.
    let (_, _, msg) = err_at("0 0 #1 0");
    assert!(msg.contains("found 2"), "{msg}");
}

#[test]
fn s_comment_may_hold_any_character_but_cr_and_lf() {
    let s = ok("0 0 1 0 # \u{0}\u{7}\t\u{b}\u{c} é 𝄞 \u{feff} ##\n");
    assert_eq!(s.segments.len(), 1);
}

#[test]
fn s_blank_lines_are_ignored() {
    let s = ok("\n   \n\t\t\n \t \n0 0 1 0\n\n \r\n\n");
    assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.0)]);
}

#[test]
fn s_fields_split_at_runs_of_spaces_and_tabs() {
    assert_eq!(
        one(" \t 1\t\t2   3 \t4\t  0.5 \t "),
        seg(1.0, 2.0, 3.0, 4.0, 0.5)
    );
}

#[test]
fn s_fields_no_other_separator() {
    // Each of these glues two numbers into one field that is not a number.
    for sep in [
        ",", "\u{b}", "\u{c}", "\u{a0}", "\u{3000}", "\u{feff}", "\u{0}", ";",
    ] {
        let (line, column, msg) = err_at(format!("1{sep}2 3 4 5"));
        assert_eq!((line, column), (1, 1), "{sep:?}: {msg}");
        assert!(
            msg.contains("field 1 (x0)") && msg.contains("is not a number"),
            "{sep:?}: {msg}"
        );
    }
}

// ---- S-EOL, S-CR ------------------------------------------------------------------------

#[test]
fn s_eol_lf_crlf_mixed_and_no_final_ending() {
    let want = vec![seg(0.0, 0.0, 1.0, 0.0, 0.0), seg(0.0, 1.0, 1.0, 1.0, 0.5)];
    for text in [
        "0 0 1 0\n0 1 1 1 0.5\n",
        "0 0 1 0\r\n0 1 1 1 0.5\r\n",
        "0 0 1 0\r\n0 1 1 1 0.5\n",
        "0 0 1 0\n0 1 1 1 0.5",
        "0 0 1 0\r\n0 1 1 1 0.5",
    ] {
        assert_eq!(ok(text).segments, want, "{text:?}");
    }
}

#[test]
fn s_eol_line_numbers_count_lf_and_crlf_alike() {
    let (line, column, _) = err_at("0 0 1 0\r\n\n# c\r\n\r\n1 1 1 x\r\n");
    assert_eq!((line, column), (5, 7));
}

#[test]
fn s_cr_not_followed_by_lf_is_refused_everywhere() {
    for (text, line, col) in [
        ("0 0 1 0\r0 1 1 1\r", 1, 8), // old Mac line endings
        ("0 0\r1 0\n", 1, 4),         // inside data
        ("0 0 1 0\n# é\rx\n", 2, 4),  // inside a comment, after a 2-byte char
        ("0 0 1 0\n0 1 1 1\r", 2, 8), // last byte of the file
        ("0 0 1 0\r\r\n", 1, 8),      // CR CR LF: the first CR is alone
    ] {
        let (l, c, msg) = err_at(text);
        assert_eq!((l, c), (line, col), "{text:?}: {msg}");
        assert!(
            msg.contains("carriage return not followed by a line feed"),
            "{msg}"
        );
    }
}

// ---- S-UTF8, S-BOM ----------------------------------------------------------------------

#[test]
fn s_utf8_is_refused_with_line_column_and_byte_offset() {
    // Line 3 is "# ab" + 0xFF: column 5, offset 8 + 1 + 4 = 13.
    let bytes = b"0 0 1 0\n\n# ab\xff\n".to_vec();
    let (line, column, msg) = err_at(&bytes);
    assert_eq!((line, column), (3, 5), "{msg}");
    assert!(
        msg.ends_with("invalid UTF-8 at byte offset 13 (byte 0xff)"),
        "{msg}"
    );
}

#[test]
fn s_utf8_column_counts_characters_not_bytes() {
    // "# é𝄞" is 1 + 1 + 2 + 4 bytes but 4 characters: the bad byte is at column 5.
    let mut bytes = "# é𝄞".as_bytes().to_vec();
    bytes.push(0xC0);
    bytes.extend_from_slice(b"\n0 0 1 0\n");
    let (line, column, msg) = err_at(&bytes);
    assert_eq!((line, column), (1, 5), "{msg}");
    assert!(msg.contains("byte offset 8 (byte 0xc0)"), "{msg}");
}

#[test]
fn s_utf8_refuses_every_kind_of_bad_sequence() {
    let cases: [(&[u8], usize); 6] = [
        (b"\xc0\x80", 0xc0),         // overlong NUL
        (b"\xed\xa0\x80", 0xed),     // surrogate U+D800
        (b"\xf4\x90\x80\x80", 0xf4), // above U+10FFFF
        (b"\x80", 0x80),             // lone continuation byte
        (b"\xe2\x82", 0xe2),         // truncated at the end of the file
        (b"\xfe", 0xfe),             // never valid
    ];
    for (bad, first) in cases {
        let mut bytes = b"0 0 1 0\n1 1 2 2 # ".to_vec();
        bytes.extend_from_slice(bad);
        let (line, column, msg) = err_at(&bytes);
        assert_eq!((line, column), (2, 11), "{bad:x?}: {msg}");
        assert!(
            msg.ends_with(&format!("byte offset 18 (byte 0x{first:02x})")),
            "{msg}"
        );
    }
}

#[test]
fn s_utf8_is_checked_over_the_whole_file_first() {
    // A bad number on line 1 and a bad byte on line 2: the bad byte wins.
    let (line, _, msg) = err_at(b"x 0 1 0\n\xff\n");
    assert_eq!(line, 2);
    assert!(msg.contains("invalid UTF-8"), "{msg}");
}

#[test]
fn s_bom_at_the_start_is_ignored_and_not_counted() {
    let s = ok("\u{feff}0 0 1 0\n");
    assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.0)]);
    let (line, column, _) = err_at("\u{feff}0 0 1 x\n");
    assert_eq!((line, column), (1, 7));
}

#[test]
fn s_bom_counts_in_byte_offsets() {
    let (line, column, msg) = err_at(b"\xef\xbb\xbf\xff");
    assert_eq!((line, column), (1, 1));
    assert!(msg.contains("byte offset 3 "), "{msg}");
}

#[test]
fn s_bom_elsewhere_is_an_ordinary_character() {
    let (line, column, msg) = err_at("0 0 1 0\n\u{feff}0 0 1 0\n");
    assert_eq!((line, column), (2, 1));
    assert!(
        msg.contains("field 1 (x0)") && msg.contains("not a number"),
        "{msg}"
    );
    // Two BOMs: the second one is data.
    assert!(parse("\u{feff}\u{feff}0 0 1 0".as_bytes(), F).is_err());
}

// ---- S-NUM, S-ROUND, S-OVERFLOW, S-UNDERFLOW ----------------------------------------------

#[test]
fn s_num_accepts_the_grammar() {
    for (text, want) in [
        ("1", 1.0),
        ("-1", -1.0),
        ("+1", 1.0),
        ("007", 7.0),
        ("1.", 1.0),
        (".5", 0.5),
        ("-.5", -0.5),
        ("+.5e1", 5.0),
        ("1.5e3", 1500.0),
        ("1E5", 1e5),
        ("1e+5", 1e5),
        ("2e-3", 2e-3),
        ("2.e-3", 2e-3),
        ("1e0005", 1e5),
        ("0.000", 0.0),
    ] {
        assert_eq!(value(text), want, "{text}");
    }
    let z = value("-0");
    assert!(
        z == 0.0 && z.is_sign_negative(),
        "-0 keeps its sign as a coordinate"
    );
}

#[test]
fn s_num_refuses_everything_else() {
    for text in [
        "inf",
        "-inf",
        "+inf",
        "INF",
        "infinity",
        "Infinity",
        "-infinity",
        "nan",
        "NaN",
        "-nan",
        "NAN",
        "0x1f",
        "0X1F",
        "0b1",
        "0o7",
        "1_000",
        "1,5",
        ".",
        "+",
        "-",
        "e5",
        "E5",
        "1e",
        "1e+",
        "1e-",
        "--1",
        "+-1",
        "-+1",
        "1.2.3",
        "1e2.5",
        "1e2e3",
        "1f",
        "1d",
        "1.0f64",
        "１",
        "٣",
        "1..",
        "..5",
        ".e5",
        "abc",
        "1-",
        "1+1",
        "(1)",
        "'1'",
    ] {
        let (line, column, msg) = err_at(format!("{text} 0 1 0"));
        assert_eq!((line, column), (1, 1), "{text}");
        assert!(
            msg.starts_with(&format!("{F}:1:1: field 1 (x0): '{text}' is not a number")),
            "{msg}"
        );
    }
}

#[test]
fn s_num_hints_at_the_likely_mistake() {
    assert!(err_at("0 0 inf 0").2.contains("only finite numbers"));
    assert!(err_at("0 0 1 NaN").2.contains("only finite numbers"));
    assert!(err_at("0x10 0 1 0").2.contains("hexadecimal"));
    assert!(err_at("0 0 1,5 0").2.contains("decimal mark"));
}

#[test]
fn s_round_is_correct_rounding() {
    // Exact halfway cases and long inputs, against literals that the compiler rounds.
    assert_eq!(value("0.1"), 0.1);
    assert_eq!(value("0.30000000000000004"), 0.30000000000000004);
    assert_eq!(value("9007199254740993"), 9007199254740992.0); // half to even
    assert_eq!(value("9007199254740995"), 9007199254740996.0);
    let long = format!("0.{}1", "0".repeat(300));
    assert_eq!(value(&long), 1e-301);
    assert_eq!(value("1.2345678901234567e100"), 1.2345678901234567e100);
}

#[test]
fn s_overflow_is_refused() {
    for (text, field) in [("1e999", 1), ("-1e999", 2), ("2e308", 3), ("1.8e308", 4)] {
        let mut fields = ["0", "0", "1", "1"];
        fields[field - 1] = text;
        let line = fields.join(" ");
        let (_, column, msg) = err_at(&line);
        let want_col = 1 + line.find(text).unwrap();
        assert_eq!(column, want_col, "{msg}");
        assert!(
            msg.ends_with(&format!("): {text} overflows a 64-bit float")),
            "{msg}"
        );
        assert!(msg.contains(&format!("field {field} (")), "{msg}");
    }
    let digits = format!("1{}", "0".repeat(400));
    assert!(err_at(format!("{digits} 0 1 0")).2.contains("overflows"));
    // In the transmittance too (not reported as a range error).
    let msg = err_at("0 0 1 0 1e999").2;
    assert!(msg.contains("field 5 (t): 1e999 overflows"), "{msg}");
}

#[test]
fn s_underflow_rounds_to_zero_or_a_subnormal() {
    let z = value("1e-999");
    assert!(z == 0.0 && z.is_sign_positive());
    let z = value("-1e-999");
    assert!(z == 0.0 && z.is_sign_negative());
    assert_eq!(value("5e-324").to_bits(), 1);
    assert_eq!(value("2.2250738585072014e-308"), f64::MIN_POSITIVE);
    assert_eq!(one("0 0 1 0 1e-999").t, 0.0);
}

// ---- S-COORD, S-T, S-ZERO ---------------------------------------------------------------

#[test]
fn s_coord_magnitude_is_capped() {
    assert_eq!(MAX_ABS_COORDINATE, 1e150);
    assert!(one("-1e150 0 1e150 0").seg.length().is_finite());
    assert_eq!(value("1e-300"), 1e-300);
    for text in ["1.01e150", "-2e150", "1e151", "1e300"] {
        let (_, column, msg) = err_at(format!("0 0 1 {text}"));
        assert_eq!(column, 7, "{msg}");
        assert!(
            msg.contains(&format!(
                "field 4 (y1): {text} is beyond the coordinate limit"
            )),
            "{msg}"
        );
    }
}

#[test]
fn s_t_accepts_the_closed_unit_interval() {
    for (text, want) in [
        ("0", 0.0),
        ("1", 1.0),
        ("0.5", 0.5),
        ("1.0e0", 1.0),
        (".999", 0.999),
        ("5e-324", 5e-324),
    ] {
        assert_eq!(one(&format!("0 0 1 0 {text}")).t, want, "{text}");
    }
    let t = one("0 0 1 0 -0").t;
    assert!(t == 0.0 && t.is_sign_positive(), "-0 is read as 0");
    assert_eq!(one("0 0 1 0").t, 0.0);
}

#[test]
fn s_t_outside_the_unit_interval_is_refused() {
    for text in ["1.5", "-0.1", "1.0000000000000002", "2", "-1e-300", "1e300"] {
        let (line, column, msg) = err_at(format!("0 0 1 0\n0 1 1 1 {text}  # note"));
        assert_eq!((line, column), (2, 9), "{msg}");
        assert!(
            msg.ends_with(&format!(
                "field 5 (t): transmittance {text} is outside [0, 1]"
            )),
            "{msg}"
        );
    }
}

#[test]
fn s_zero_length_segments_are_refused_at_field_1() {
    for text in [
        "1 2 1 2",
        "0 0 -0 0",
        "1 2 1.0 2e0",
        "0 0 1e-999 0",
        "  \t5 5 5 5 0.5",
    ] {
        let (line, column, msg) = err_at(format!("0 0 1 0\n{text}\n"));
        let want = 1 + text.chars().take_while(|c| *c == ' ' || *c == '\t').count();
        assert_eq!((line, column), (2, want), "{text}: {msg}");
        assert!(
            msg.contains("zero-length segment: both ends are at ("),
            "{msg}"
        );
    }
    assert!(err_at("3 -4 3 -4")
        .2
        .ends_with("both ends are at (3.0, -4.0)"));
    // Tiny but distinct ends are a segment.
    assert_eq!(one("0 0 5e-324 0").seg.b.x, 5e-324);
}

// ---- S-EMPTY, S-MAXSEG, S-LINELEN, S-SIZE -------------------------------------------------

#[test]
fn s_empty_scene_is_refused_at_1_1() {
    for text in [
        "",
        "\n",
        "# only a comment\n",
        "   \n\t\n",
        "\u{feff}",
        "\u{feff}# c\r\n\r\n",
    ] {
        let (line, column, msg) = err_at(text);
        assert_eq!((line, column), (1, 1), "{text:?}");
        assert!(
            msg.ends_with("no segment: a scene needs at least one line `x0 y0 x1 y1 [t]`"),
            "{msg}"
        );
    }
}

#[test]
fn limits_default_are_the_specified_caps() {
    assert_eq!(MAX_FILE_BYTES, 1u64 << 32);
    assert_eq!(MAX_LINE_BYTES, 4096);
    assert_eq!(MAX_SEGMENTS, 1usize << 26);
    let d = Limits::DEFAULT;
    assert_eq!(
        (d.max_file_bytes, d.max_line_bytes, d.max_segments),
        (MAX_FILE_BYTES, MAX_LINE_BYTES, MAX_SEGMENTS)
    );
    assert_eq!(Limits::default(), d);
}

#[test]
fn s_maxseg_refuses_the_first_segment_beyond_the_cap() {
    let limits = Limits {
        max_segments: 3,
        ..Limits::DEFAULT
    };
    let three = "0 0 1 0\n# c\n0 1 1 1\n\n0 2 1 2\n";
    assert_eq!(
        parse_with_limits(three.as_bytes(), F, &limits)
            .unwrap()
            .segments
            .len(),
        3
    );
    let four = format!("{three}# c\n   0 3 1 3\n");
    let e = parse_with_limits(four.as_bytes(), F, &limits).unwrap_err();
    assert_eq!(e.location(), (F, 7, 1));
    assert!(e.to_string().ends_with("more than 3 segments"), "{e}");
}

#[test]
fn s_linelen_is_4096_bytes_without_the_line_ending() {
    let pad = |n: usize| format!("0 0 1 0 #{}", "x".repeat(n - 9));
    for ending in ["\n", "\r\n", ""] {
        let exact = format!("{}{ending}", pad(4096));
        assert_eq!(ok(&exact).segments.len(), 1, "{ending:?}");
        let over = format!("0 0 1 0\n{}{ending}", pad(4097));
        let (line, column, msg) = err_at(&over);
        assert_eq!((line, column), (2, 1));
        assert!(
            msg.ends_with("line is 4097 bytes long, more than the limit of 4096 bytes"),
            "{msg}"
        );
    }
    // Bytes, not characters; and blank lines are lines too.
    let wide = format!("0 0 1 0 #{}", "é".repeat(2044)); // 9 + 4088 = 4097 bytes
    assert!(err_at(&wide).2.contains("4097 bytes long"));
    assert!(err_at(format!("0 0 1 0\n{}\n", " ".repeat(5000)))
        .2
        .contains("5000 bytes long"));
}

#[test]
fn s_size_refuses_a_file_over_the_cap() {
    let limits = Limits {
        max_file_bytes: 8,
        ..Limits::DEFAULT
    };
    assert!(parse_with_limits(b"0 0 1 0\n", F, &limits).is_ok());
    let e = parse_with_limits(b"0 0 1 0\n\n", F, &limits).unwrap_err();
    assert_eq!(e.location(), (F, 1, 1));
    assert_eq!(
        e.to_string(),
        format!("{F}:1:1: file is 9 bytes, more than the limit of 8 bytes")
    );
    // The size is checked before anything else, even the UTF-8.
    assert!(
        parse_with_limits(b"\xff\xff\xff\xff\xff\xff\xff\xff\xff", F, &limits)
            .unwrap_err()
            .to_string()
            .contains("file is 9 bytes")
    );
}

#[test]
fn load_refuses_a_file_over_the_cap_without_reading_it() {
    let dir = std::env::temp_dir().join(format!("penumbra-scene-format-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("huge.scene");
    // A sparse file: its size is over the cap, but it takes no disk space.
    let f = std::fs::File::create(&path).unwrap();
    f.set_len(MAX_FILE_BYTES + 1).unwrap();
    drop(f);
    let e = penumbra::Scene::load(&path).unwrap_err().to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(
        e,
        format!(
            "{}:1:1: file is {} bytes, more than the limit of {} bytes",
            path.display(),
            MAX_FILE_BYTES + 1,
            MAX_FILE_BYTES
        )
    );
}

#[test]
fn load_reads_the_file_and_names_it_in_errors() {
    let dir = std::env::temp_dir().join(format!("penumbra-scene-load-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let good = dir.join("good.scene");
    std::fs::write(&good, "0 0 1 0 0.5\n").unwrap();
    let bad = dir.join("bad.scene");
    std::fs::write(&bad, "0 0 1 0\n0 0 1\n").unwrap();
    let missing = dir.join("missing.scene");
    let s = penumbra::Scene::load(&good).unwrap();
    let eb = penumbra::Scene::load(&bad).unwrap_err().to_string();
    let em = penumbra::Scene::load(&missing).unwrap_err().to_string();
    let _ = std::fs::remove_dir_all(&dir);
    assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.5)]);
    assert!(
        eb.starts_with(&format!("{}:2:6: expected 4 or 5 fields", bad.display())),
        "{eb}"
    );
    assert!(em.starts_with(&format!("{}: ", missing.display())), "{em}");
}

// ---- S-ORDER ------------------------------------------------------------------------------

#[test]
fn s_order_first_line_first_and_fields_left_to_right() {
    // Line 2 is bad in two ways, line 3 in another: field 2 of line 2 is reported.
    let (line, column, msg) = err_at("0 0 1 0\n0 abc 1 1e999\n1 2 3\n");
    assert_eq!((line, column), (2, 3));
    assert!(msg.contains("field 2 (y0)"), "{msg}");
    // Fields before zero length: a zero-length segment with a bad t reports the t.
    assert!(err_at("1 1 1 1 2").2.contains("transmittance 2"));
    // A lone CR before the line length: CR-only line endings make one huge line.
    let mac = "0 0 1 0\r".repeat(1000);
    assert_eq!(err_at(&mac).1, 8);
    assert!(err_at(format!("0 0 1 0 #{}\r", "x".repeat(5000)))
        .2
        .contains("carriage return"));
    // Lone CR before field count.
    assert!(err_at("0 0\r").2.contains("carriage return"));
}

// ---- S-ERR, S-MSG -----------------------------------------------------------------------

#[test]
fn s_err_is_one_line_file_line_column_message() {
    let cases: Vec<Vec<u8>> = vec![
        b"0 0 1\n".to_vec(),
        b"0 0 1 x\n".to_vec(),
        b"0 0 1 1e999".to_vec(),
        b"0 0 1 1 7".to_vec(),
        b"1 1 1 1".to_vec(),
        b"0 0 1 1\r".to_vec(),
        b"\xff".to_vec(),
        b"".to_vec(),
        format!("0 0 1 0 {}", "\u{0}\n").into_bytes(),
        format!("0 0 1 2e150\n{}", "x".repeat(5000)).into_bytes(),
    ];
    for bytes in cases {
        let e = err(&bytes);
        let (file, line, column) = e.location();
        let msg = e.to_string();
        assert!(!msg.contains('\n') && !msg.contains('\r'), "{msg:?}");
        let prefix = format!("{file}:{line}:{column}: ");
        assert!(
            msg.starts_with(&prefix) && msg.len() > prefix.len(),
            "{msg}"
        );
        assert!(line >= 1 && column >= 1);
    }
}

#[test]
fn s_err_file_name_is_the_callers() {
    let e = parse(b"0 0 1", "dir/my scene.txt").unwrap_err();
    assert!(e.to_string().starts_with("dir/my scene.txt:1:6: "), "{e}");
}

#[test]
fn s_err_column_counts_characters_and_tabs_as_one() {
    // 6 fields of 2-byte characters: the sixth starts at character 11, byte 16.
    let (_, column, _) = err_at("é é é é é é");
    assert_eq!(column, 11);
    let (_, column, _) = err_at("\t0\t0\t1\tx");
    assert_eq!(column, 8);
}

#[test]
fn s_msg_names_the_field_and_quotes_it() {
    let (_, _, msg) = err_at("0.5 1.5 abc 2");
    assert_eq!(msg, format!("{F}:1:9: field 3 (x1): 'abc' is not a number (expected a decimal number like -1.5, .5 or 2e-3)"));
    for (k, name) in ["x0", "y0", "x1", "y1", "t"].iter().enumerate() {
        let mut fields = ["0", "0", "1", "1", "0"];
        fields[k] = "q";
        let msg = err_at(fields.join(" ")).2;
        assert!(
            msg.contains(&format!("field {} ({name}): 'q' is not a number", k + 1)),
            "{msg}"
        );
    }
}

#[test]
fn s_msg_quotes_are_short_and_escaped() {
    let long = "z".repeat(1000);
    let msg = err_at(format!("{long} 0 1 0")).2;
    assert!(msg.contains(&format!("'{}…'", "z".repeat(40))), "{msg}");
    assert!(msg.chars().count() < 200, "{msg}");
    let msg = err_at("1\u{0}\u{1b}[31m 0 1 0").2;
    assert!(msg.contains(r"'1\u{0}\u{1b}[31m'"), "{msg}");
    assert!(!msg.chars().any(|c| c.is_control()), "{msg:?}");
}

// ---- S-HASH, S-WRITE --------------------------------------------------------------------

#[test]
fn s_hash_is_blake3_of_the_exact_bytes() {
    let variants = [
        "0 0 1 0\n",
        "0 0 1 0\r\n",
        "\u{feff}0 0 1 0\n",
        "0 0 1 0 # c\n",
        "0 0 1 0",
        "0.0 0 1 0\n",
    ];
    let mut hashes = Vec::new();
    for text in variants {
        let s = ok(text);
        assert_eq!(
            s.hash,
            *blake3::hash(text.as_bytes()).as_bytes(),
            "{text:?}"
        );
        assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.0)]);
        hashes.push(s.hash);
    }
    hashes.sort();
    hashes.dedup();
    assert_eq!(
        hashes.len(),
        variants.len(),
        "same segments, different bytes, different scenes"
    );
}

#[test]
fn s_write_canonical_text_and_in_memory_hash() {
    let segs = vec![
        seg(0.0, 0.0, 1.0, 0.0, 0.0),
        seg(-0.5, 1e-7, 3e20, 2.0, 0.25),
    ];
    let text = to_text(&segs);
    assert_eq!(text, "0.0 0.0 1.0 0.0\n-0.5 1e-7 3e20 2.0 0.25\n");
    let s = Scene::from_segments(segs.clone());
    assert_eq!(s.hash, *blake3::hash(text.as_bytes()).as_bytes());
    assert_eq!(ok(&text).hash, s.hash);
    assert_eq!(ok(&text).segments, segs);
}

// ---- S-NOPANIC and round trip (proptest) --------------------------------------------------

/// A finite coordinate within the cap, from every part of the f64 range.
fn coord() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>().prop_filter("within the coordinate cap", |x| x.is_finite()
            && x.abs() <= MAX_ABS_COORDINATE),
        (-1000i32..1000).prop_map(f64::from),
        (-1.0e6f64..1.0e6),
        Just(-0.0),
        Just(5e-324),
        Just(MAX_ABS_COORDINATE),
        Just(-MAX_ABS_COORDINATE),
    ]
}

fn transmittance() -> impl Strategy<Value = f64> {
    prop_oneof![
        Just(0.0),
        Just(1.0),
        0.0f64..=1.0,
        any::<f64>().prop_filter("in [0, 1]", |t| (0.0..=1.0).contains(t))
    ]
}

fn scene_segment() -> impl Strategy<Value = SceneSegment> {
    (coord(), coord(), coord(), coord(), transmittance())
        .prop_filter("non-zero length", |(x0, y0, x1, y1, _)| {
            !(x0 == x1 && y0 == y1)
        })
        .prop_map(|(x0, y0, x1, y1, t)| seg(x0, y0, x1, y1, t))
}

/// Text made of the characters the parser treats specially, so that random strings
/// reach deep into the grammar instead of failing on the first byte.
fn scene_like_text() -> impl Strategy<Value = String> {
    let piece = prop_oneof![
        Just("0"),
        Just("1"),
        Just("9"),
        Just("."),
        Just("e"),
        Just("E"),
        Just("-"),
        Just("+"),
        Just(" "),
        Just("\t"),
        Just("#"),
        Just("\r"),
        Just("\n"),
        Just("\r\n"),
        Just("inf"),
        Just("nan"),
        Just("é"),
        Just("\u{feff}"),
        Just("1e999"),
        Just("1e-999"),
        Just("2e150"),
        Just("0.5"),
        Just("x"),
    ];
    prop::collection::vec(piece, 0..80).prop_map(|v| v.concat())
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    /// S-ROUND: every number of the grammar gets the correctly rounded value, the one
    /// `f64::from_str` (correctly rounding, grammar a superset) gives.
    #[test]
    fn s_round_matches_correct_rounding(
        sign in prop_oneof![Just(""), Just("-"), Just("+")],
        int in "[0-9]{0,25}",
        frac in prop::option::of("[0-9]{0,25}"),
        exp in prop::option::of(("[eE]", prop_oneof![Just(""), Just("-"), Just("+")], 0i32..400)),
    ) {
        prop_assume!(!int.is_empty() || frac.as_deref().is_some_and(|f| !f.is_empty()));
        let mut text = format!("{sign}{int}");
        if let Some(f) = &frac {
            text.push('.');
            text.push_str(f);
        }
        if let Some((e, s, n)) = &exp {
            text.push_str(&format!("{e}{s}{n}"));
        }
        let want: f64 = text.parse().unwrap();
        let line = format!("0 0 1 1 {text}");
        match parse(line.as_bytes(), F) {
            Ok(s) => {
                prop_assert!((0.0..=1.0).contains(&want), "{}", text);
                let t = if want == 0.0 { 0.0 } else { want };
                prop_assert_eq!(s.segments[0].t.to_bits(), t.to_bits(), "{}", text);
            }
            Err(e) => {
                prop_assert!(!(0.0..=1.0).contains(&want), "{} refused: {}", text, e);
                let m = e.to_string();
                prop_assert!(m.contains(if want.is_infinite() { "overflows" } else { "outside [0, 1]" }), "{}", m);
            }
        }
        let line = format!("{text} 0.5 2 2");
        match parse(line.as_bytes(), F) {
            Ok(s) => prop_assert_eq!(s.segments[0].seg.a.x.to_bits(), want.to_bits(), "{}", text),
            Err(e) => prop_assert!(want.abs() > MAX_ABS_COORDINATE, "{} refused: {}", text, e),
        }
    }

    #[test]
    fn s_nopanic_on_arbitrary_bytes(bytes in prop::collection::vec(any::<u8>(), 0..600)) {
        match parse(&bytes, F) {
            Ok(s) => prop_assert!(!s.segments.is_empty()),
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.starts_with("s.txt:") && !msg.contains('\n'), "{}", msg);
            }
        }
    }

    #[test]
    fn s_nopanic_on_scene_like_text(text in scene_like_text()) {
        match parse(text.as_bytes(), F) {
            Ok(s) => {
                prop_assert!(!s.segments.is_empty());
                for g in &s.segments {
                    prop_assert!(g.seg.a != g.seg.b);
                    prop_assert!((0.0..=1.0).contains(&g.t));
                    for c in [g.seg.a.x, g.seg.a.y, g.seg.b.x, g.seg.b.y] {
                        prop_assert!(c.is_finite() && c.abs() <= MAX_ABS_COORDINATE);
                    }
                }
            }
            Err(e) => {
                let (_, line, column) = e.location();
                prop_assert!(line >= 1 && column >= 1);
                prop_assert!(line <= 1 + text.matches('\n').count());
            }
        }
    }

    #[test]
    fn s_write_round_trips_bit_for_bit(segs in prop::collection::vec(scene_segment(), 1..40)) {
        let text = to_text(&segs);
        let back = parse(text.as_bytes(), F).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(back.segments.len(), segs.len());
        for (a, b) in back.segments.iter().zip(&segs) {
            let bits = |g: &SceneSegment| [g.seg.a.x, g.seg.a.y, g.seg.b.x, g.seg.b.y].map(f64::to_bits);
            prop_assert_eq!(bits(a), bits(b));
            prop_assert_eq!(a.t, b.t);
        }
        prop_assert_eq!(back.hash, Scene::from_segments(segs).hash);
    }
}

// ---- Version 2: surfaces and the enclosure directive (S-VERSION … S-ENCLOSURE) -----------

const V2: &str = "#penumbra-scene 2\n";

fn v2(body: &str) -> String {
    format!("{V2}{body}")
}

fn surface(
    segment: usize,
    name: &str,
    emission: f64,
    reflectance: f64,
    combine: Option<usize>,
) -> penumbra::scene::Surface {
    penumbra::scene::Surface {
        segment,
        name: name.into(),
        emission,
        reflectance,
        combine,
    }
}

#[test]
fn s_version_v1_files_keep_their_meaning() {
    // No marker, or an explicit `1`: the same segments, no surfaces.
    for text in [
        "0 0 1 0\n",
        "#penumbra-scene 1\n0 0 1 0\n",
        "#penumbra-scene\t1 \n0 0 1 0\n",
    ] {
        let s = ok(text);
        assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.0)], "{text:?}");
        assert!(s.surfaces.is_empty() && !s.enclosure, "{text:?}");
    }
    // A version 2 file without surfaces means what the same v1 lines mean.
    let s = ok(&v2("0 0 1 0 0.5\n"));
    assert_eq!(s.segments, vec![seg(0.0, 0.0, 1.0, 0.0, 0.5)]);
    assert!(s.surfaces.is_empty());
    // Only line 1 is a version line, and only the exact prefix followed by a blank:
    // elsewhere, or glued to other text, it is a comment as in version 1.
    assert!(ok("0 0 1 0\n#penumbra-scene 7\n").surfaces.is_empty());
    assert!(ok("#penumbra-scenery 7\n0 0 1 0\n").surfaces.is_empty());
    assert!(ok(" #penumbra-scene 7\n0 0 1 0\n").surfaces.is_empty());
    // After a BOM, line 1 is still line 1.
    assert_eq!(
        ok(&format!("\u{feff}{V2}0 0 1 0 name=a\n")).surfaces.len(),
        1
    );
}

#[test]
fn s_version_unknown_versions_are_refused() {
    for (text, column, quoted) in [
        ("#penumbra-scene 3\n0 0 1 0\n", 17, "'3'"),
        ("#penumbra-scene\n0 0 1 0\n", 16, "''"),
        ("#penumbra-scene 2.0\n0 0 1 0\n", 17, "'2.0'"),
        ("#penumbra-scene  2 x\n0 0 1 0\n", 18, "'2 x'"),
    ] {
        let (line, col, msg) = err_at(text);
        assert_eq!((line, col), (1, column), "{text:?}: {msg}");
        assert!(msg.contains(quoted) && msg.contains("(1 or 2)"), "{msg}");
        assert!(matches!(err(text), SceneError::Version { .. }));
    }
}

#[test]
fn s_version_keys_need_the_version_2_line() {
    // What a version 1 reader would misread must fail loudly, at the first key field.
    let (line, col, msg) = err_at("0 0 1 0\n0 0 1 1 name=floor\n");
    assert_eq!((line, col), (2, 9));
    assert!(
        msg.contains("field 5 'name=floor'") && msg.contains("#penumbra-scene 2"),
        "{msg}"
    );
    let (line, col, msg) = err_at("#penumbra-scene 1\n0 0 1 1 0.5 name=floor\n");
    assert_eq!((line, col), (2, 13));
    assert!(
        msg.contains("field 6") && msg.contains("line 1 says version 1"),
        "{msg}"
    );
    let (line, col, msg) = err_at("enclosure=1\n0 0 1 0\n");
    assert_eq!((line, col), (1, 1));
    assert!(
        matches!(
            err("enclosure=1\n0 0 1 0\n"),
            SceneError::NeedsVersion2 { .. }
        ),
        "{msg}"
    );
}

#[test]
fn s_keys_a_segment_with_keys_is_a_surface() {
    let s = ok(&v2("# an enclosure's floor and a lamp, and an occluder\n\
         0 0 4 0 name=floor reflectance=0.5\n\
         3 2 1 2 0 emission=10 name=lamp   # t = 0 given: still opaque\n\
         1 1 2 1 0.25\n\
         4 0 4 2 emissivity=0.75\n"));
    assert_eq!(s.segments.len(), 4);
    assert_eq!(
        s.surfaces,
        vec![
            surface(0, "floor", 0.0, 0.5, None),
            surface(1, "lamp", 10.0, 0.0, None),
            // The third surface has no name: `surface` and its number among surfaces.
            surface(3, "surface3", 0.0, 0.25, None),
        ]
    );
    assert_eq!(s.segments[2].t, 0.25);
    assert!(!s.enclosure);
}

#[test]
fn s_keys_fields_after_the_numbers_only() {
    let (line, col, msg) = err_at(v2("0 0 1 0 name=a 0.5\n"));
    assert_eq!((line, col), (2, 16));
    assert!(
        msg.contains("field 6 '0.5'") && msg.contains("numbers come first"),
        "{msg}"
    );
    let (_, col, msg) = err_at(v2("0 0 1 0 =a\n"));
    assert_eq!(col, 9);
    assert!(msg.contains("no key before '='"), "{msg}");
    let (_, col, msg) = err_at(v2("0 0 1 0 name=a emission=\n"));
    assert_eq!(col, 16);
    assert!(
        msg.contains("field 6 'emission='") && msg.contains("no value"),
        "{msg}"
    );
    // Too few or too many numbers before the keys: S-COUNT, with the keys mentioned.
    let (_, col, msg) = err_at(v2("0 0 1 name=a\n"));
    assert_eq!(col, 6);
    assert!(
        msg.contains("before the key=value fields, found 3"),
        "{msg}"
    );
    let (_, col, msg) = err_at(v2("0 0 1 0 1 1 name=a\n"));
    assert_eq!(col, 11);
    assert!(msg.contains("found 6 or more"), "{msg}");
    // A comment ends the keys as it ends numbers, even glued to a value.
    assert_eq!(ok(&v2("0 0 1 0 name=a#b c=d\n")).surfaces[0].name, "a");
}

#[test]
fn s_keys_unknown_key() {
    let e = err(v2("0 0 1 0 name=a colour=red\n"));
    assert!(
        matches!(e, SceneError::UnknownKey { field: 6, .. }),
        "{e:?}"
    );
    assert_eq!(e.location().2, 16);
    let m = e.to_string();
    assert!(
        m.contains("unknown key 'colour'") && m.contains("reflectance"),
        "{m}"
    );
    // Keys are case-sensitive.
    assert!(matches!(
        err(v2("0 0 1 0 Name=a\n")),
        SceneError::UnknownKey { .. }
    ));
}

#[test]
fn s_keys_duplicate_key() {
    let e = err(v2("0 0 1 0 name=a reflectance=0.1 name=b\n"));
    assert!(
        matches!(
            e,
            SceneError::DuplicateKey {
                key: "name",
                first_column: 9,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.location().1..=e.location().2, 2..=32);
    let e = err(v2("enclosure=1 enclosure=1\n0 0 1 0 name=a\n"));
    assert!(
        matches!(
            e,
            SceneError::DuplicateKey {
                key: "enclosure",
                ..
            }
        ),
        "{e:?}"
    );
}

#[test]
fn s_surface_numbers_bad_negative_nan_and_out_of_range() {
    let cases: [(&str, usize, &str); 14] = [
        (
            "emission=nan",
            9,
            "field 5 (emission): 'nan' is not a number (only finite",
        ),
        ("emission=1,5", 9, "decimal mark"),
        ("emission=-1", 9, "(emission): -1 is outside [0, ∞)"),
        ("emission=1e999", 9, "(emission): 1e999 overflows"),
        ("reflectance=1", 9, "(reflectance): 1 is outside [0, 1)"),
        ("reflectance=1.5", 9, "outside [0, 1)"),
        ("reflectance=-0.1", 9, "outside [0, 1)"),
        ("reflectance=inf", 9, "is not a number"),
        ("emissivity=0", 9, "(emissivity): 0 is outside (0, 1]"),
        ("emissivity=1.01", 9, "outside (0, 1]"),
        ("emissivity=-0.5", 9, "outside (0, 1]"),
        ("emissivity=NaN", 9, "is not a number"),
        ("name=a emission=0x10", 16, "hexadecimal"),
        (
            "name=a reflectance=.5.",
            16,
            "(reflectance): '.5.' is not a number",
        ),
    ];
    for (keys, column, what) in cases {
        let text = v2(&format!("0 0 1 0 {keys}\n"));
        let (line, col, msg) = err_at(&text);
        assert_eq!((line, col), (2, column), "{keys}: {msg}");
        assert!(msg.contains(what), "{keys}: expected {what:?} in {msg}");
    }
    // The ends of the ranges that are in them, and -0 read as 0.
    let s = ok(&v2("0 0 1 0 emission=0 reflectance=0\n\
         0 1 1 1 emission=-0 reflectance=-0\n\
         0 2 1 2 emissivity=1 emission=1e300\n\
         0 3 1 3 reflectance=0.9999999999999999\n"));
    for f in &s.surfaces[..2] {
        assert_eq!((f.emission.to_bits(), f.reflectance.to_bits()), (0, 0));
    }
    assert_eq!(
        (s.surfaces[2].reflectance, s.surfaces[2].emission),
        (0.0, 1e300)
    );
    assert_eq!(s.surfaces[3].reflectance, 0.9999999999999999);
}

#[test]
fn s_surface_emissivity_is_one_minus_reflectance() {
    let s = ok(&v2("0 0 1 0 emissivity=0.9\n0 1 1 1 emissivity=0.25\n"));
    assert_eq!(s.surfaces[0].reflectance, 1.0 - 0.9);
    assert_eq!(s.surfaces[1].reflectance, 0.75);
    for (keys, column) in [
        ("emissivity=0.9 reflectance=0.1", 24),
        ("reflectance=0.1 emissivity=0.9", 25),
    ] {
        let e = err(v2(&format!("0 0 1 0 {keys}\n")));
        assert!(
            matches!(e, SceneError::ConflictingKeys { field: 6, .. }),
            "{e:?}"
        );
        assert_eq!(e.location().2, column, "{e}");
    }
}

#[test]
fn s_surface_opaque_only() {
    let (line, col, msg) = err_at(v2("0 0 1 0 0.5 name=glass\n"));
    assert_eq!((line, col), (2, 9));
    assert!(msg.contains("transmittance 0.5 on a surface"), "{msg}");
    assert!(matches!(
        err(v2("0 0 1 0 1 name=glass\n")),
        SceneError::TransmittingSurface { .. }
    ));
}

#[test]
fn s_name_duplicate_and_bad_names() {
    let e = err(v2(
        "0 0 1 0 name=wall\n0 1 1 1\n0 2 1 2 reflectance=0.5 name=wall\n",
    ));
    assert!(
        matches!(e, SceneError::DuplicateName { first_line: 2, .. }),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 4, 25));
    // A given name that is a later surface's default name collides with it: the later
    // one is reported, where its keys start.
    let e = err(v2("0 0 1 0 name=surface2\n0 1 1 1 emission=1\n"));
    assert!(
        matches!(e, SceneError::DuplicateName { first_line: 2, .. }),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 3, 9));
    assert!(e.to_string().contains("'surface2'"), "{e}");
    // Names are compared byte for byte: case and Unicode matter.
    assert_eq!(
        ok(&v2(
            "0 0 1 0 name=Wall\n0 1 1 1 name=wall\n0 2 1 2 name=wäll\n"
        ))
        .surfaces
        .len(),
        3
    );
    let long = "n".repeat(257);
    for (value, why) in [
        (long.as_str(), "longer than 256 bytes"),
        ("a=b", "'=' is not allowed"),
        ("a\u{7}b", "control characters"),
    ] {
        let e = err(v2(&format!("0 0 1 0 name={value}\n")));
        assert!(matches!(e, SceneError::BadName { field: 5, .. }), "{e:?}");
        assert_eq!(e.location(), (F, 2, 9));
        let m = e.to_string();
        assert!(m.contains(why) && !m.contains('\u{7}'), "{m}");
    }
    assert_eq!(
        ok(&v2(&format!("0 0 1 0 name={}\n", "n".repeat(256)))).surfaces[0]
            .name
            .len(),
        256
    );
}

#[test]
fn s_combine_earlier_surfaces_no_chains() {
    let s = ok(&v2("0 0 1 0 name=floor\n\
         1 0 2 0 name=floor-b combine=floor\n\
         2 0 2 1 reflectance=0.1\n\
         2 1 0 1 name=ceiling combine=surface3 reflectance=0.2\n\
         0 1 0 0 combine=floor\n"));
    let combines: Vec<Option<usize>> = s.surfaces.iter().map(|f| f.combine).collect();
    assert_eq!(combines, vec![None, Some(0), None, Some(2), Some(0)]);
    assert_eq!(s.surfaces[2].name, "surface3");
    // Unknown, later, itself, chain: each at its `combine=` field.
    let e = err(v2("0 0 1 0 name=a\n1 0 2 0 name=b combine=c\n"));
    assert!(matches!(e, SceneError::CombineUnknown { .. }), "{e:?}");
    assert_eq!(e.location(), (F, 3, 16));
    let e = err(v2("0 0 1 0 name=a combine=b\n1 0 2 0 name=b\n"));
    assert!(
        matches!(e, SceneError::CombineNotEarlier { line: 3, .. }),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 2, 16));
    let e = err(v2("0 0 1 0 name=a\n1 0 2 0 name=b combine=b\n"));
    assert!(
        matches!(e, SceneError::CombineNotEarlier { line: 3, .. }),
        "{e:?}"
    );
    let e = err(v2(
        "0 0 1 0 name=a\n1 0 2 0 name=b combine=a\n2 0 3 0 combine=b name=c\n",
    ));
    assert!(matches!(e, SceneError::CombineChain { .. }), "{e:?}");
    assert_eq!(e.location(), (F, 4, 9));
    assert!(e.to_string().contains("write combine=a"), "{e}");
    // A bad name in combine= is refused like one in name=.
    assert!(matches!(
        err(v2("0 0 1 0 combine=a\u{1}\n")),
        SceneError::BadName { key: "combine", .. }
    ));
}

#[test]
fn s_enclosure_directive() {
    let s = ok(&v2(
        "enclosure=1\n0 0 1 0 name=a\n1 0 0 1 name=b\n0 1 0 0 name=c\n",
    ));
    assert!(s.enclosure);
    assert_eq!(s.segments.len(), 3);
    // Anywhere in the file, after a comment too; `0` says "not an enclosure".
    assert!(ok(&v2("0 0 1 0 name=a\nenclosure=1 # closed\n")).enclosure);
    assert!(!ok(&v2("enclosure=0\n0 0 1 0 name=a\n")).enclosure);
    assert!(!ok(&v2("enclosure=0\n0 0 1 0\n")).enclosure);
    let e = err(v2("enclosure=1\n0 0 1 0 name=a\n  enclosure=1\n"));
    assert!(
        matches!(e, SceneError::DuplicateEnclosure { first_line: 2, .. }),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 4, 3));
    let e = err(v2("enclosure=1\n0 0 1 0\n"));
    assert!(
        matches!(e, SceneError::EnclosureWithoutSurfaces { .. }),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 2, 1));
    let e = err(v2("enclosure=yes\n0 0 1 0 name=a\n"));
    assert!(
        matches!(
            e,
            SceneError::KeyOutOfRange {
                key: "enclosure",
                ..
            }
        ),
        "{e:?}"
    );
    // Misplaced keys: a surface key alone, the directive on a segment line.
    let e = err(v2("name=a\n0 0 1 0\n"));
    assert!(
        matches!(e, SceneError::MisplacedKey { key: "name", .. }),
        "{e:?}"
    );
    assert!(e.to_string().contains("after x0 y0 x1 y1"), "{e}");
    let e = err(v2("0 0 1 0 name=a enclosure=1\n"));
    assert!(
        matches!(
            e,
            SceneError::MisplacedKey {
                key: "enclosure",
                field: 6,
                ..
            }
        ),
        "{e:?}"
    );
    assert_eq!(e.location(), (F, 2, 16));
    // A directive is not a segment: a file of only directives is empty (S-EMPTY).
    assert!(matches!(err(v2("enclosure=0\n")), SceneError::Empty { .. }));
}

#[test]
fn s_write_round_trips_surfaces() {
    let segs = vec![
        seg(0.0, 0.0, 1.0, 0.0, 0.0),
        seg(1.0, 0.0, 1.0, 1.0, 0.0),
        seg(0.2, 0.2, 0.4, 0.4, 0.5),
        seg(1.0, 1.0, 0.0, 1.0, 0.0),
    ];
    let surfaces = vec![
        surface(0, "floor", 0.0, 1.0 - 0.9, None),
        surface(1, "lamp", 2.5, 0.0, None),
        surface(3, "ceiling", 1e-300, 0.75, Some(0)),
    ];
    let s = Scene::from_parts(segs.clone(), surfaces.clone(), true).unwrap();
    let text = s.to_text();
    assert_eq!(
        text,
        "#penumbra-scene 2\nenclosure=1\n\
         0.0 0.0 1.0 0.0 name=floor reflectance=0.09999999999999998\n\
         1.0 0.0 1.0 1.0 name=lamp emission=2.5\n\
         0.2 0.2 0.4 0.4 0.5\n\
         1.0 1.0 0.0 1.0 name=ceiling emission=1e-300 reflectance=0.75 combine=floor\n"
    );
    assert_eq!(s.hash, *blake3::hash(text.as_bytes()).as_bytes());
    let back = ok(&text);
    assert_eq!(
        (back.segments, back.surfaces, back.enclosure),
        (segs.clone(), surfaces, true)
    );
    // Without surfaces the writer keeps version 1 text (and so the old in-memory hash).
    let plain = Scene::from_parts(segs.clone(), Vec::new(), false).unwrap();
    assert_eq!(plain.to_text(), to_text(&segs));
    assert_eq!(plain.hash, Scene::from_segments(segs.clone()).hash);
    // What the text cannot carry is refused, not silently changed.
    let out_of_order = vec![
        surface(1, "b", 0.0, 0.0, None),
        surface(0, "a", 0.0, 0.0, None),
    ];
    assert!(Scene::from_parts(segs.clone(), out_of_order, false).is_err());
    let bad_name = vec![surface(0, "two words", 0.0, 0.0, None)];
    assert!(Scene::from_parts(segs.clone(), bad_name, false).is_err());
    let bad_r = vec![surface(0, "a", 0.0, 1.0, None)];
    let e = Scene::from_parts(segs, bad_r, false).unwrap_err();
    assert!(e.to_string().starts_with("<in-memory scene>:2:"), "{e}");
}

fn surface_name() -> impl Strategy<Value = String> {
    prop_oneof!["[a-z][a-z0-9_.-]{0,12}", "[^ \t#=\\p{Cc}]{1,8}",]
}

/// Segments with some surfaces (opaque ones), unique names, combines into earlier
/// uncombined surfaces.
fn scene_with_surfaces(
) -> impl Strategy<Value = (Vec<SceneSegment>, Vec<penumbra::scene::Surface>, bool)> {
    prop::collection::vec(
        (
            scene_segment(),
            prop::option::of((
                surface_name(),
                prop_oneof![Just(0.0), 0.0f64..1e3],
                prop_oneof![Just(0.0), 0.0f64..1.0],
                any::<prop::sample::Index>(),
                any::<bool>(),
            )),
        ),
        1..24,
    )
    .prop_flat_map(|items| (Just(items), any::<bool>()))
    .prop_map(|(items, enclosure)| {
        let mut segs = Vec::new();
        let mut surfaces: Vec<penumbra::scene::Surface> = Vec::new();
        for (i, (mut g, keys)) in items.into_iter().enumerate() {
            if let Some((name, e, r, pick, combine)) = keys {
                g.t = 0.0;
                let name = if surfaces.iter().any(|f| f.name == name) {
                    format!("{name}-{i}")
                } else {
                    name
                };
                let roots: Vec<usize> = (0..surfaces.len())
                    .filter(|&k| surfaces[k].combine.is_none())
                    .collect();
                let combine = if combine && !roots.is_empty() {
                    Some(roots[pick.index(roots.len())])
                } else {
                    None
                };
                surfaces.push(penumbra::scene::Surface {
                    segment: i,
                    name,
                    emission: e,
                    reflectance: r,
                    combine,
                });
            }
            segs.push(g);
        }
        let enclosure = enclosure && !surfaces.is_empty();
        (segs, surfaces, enclosure)
    })
}

/// Scene-like text with version 2's special characters and keys.
fn scene_v2_like_text() -> impl Strategy<Value = String> {
    let piece = prop_oneof![
        Just("0"),
        Just("1"),
        Just("."),
        Just("-"),
        Just("e"),
        Just(" "),
        Just("\t"),
        Just("#"),
        Just("\n"),
        Just("\r"),
        Just("="),
        Just("name"),
        Just("name=a"),
        Just("name=b"),
        Just("emission="),
        Just("reflectance="),
        Just("emissivity="),
        Just("combine="),
        Just("combine=a"),
        Just("enclosure=1"),
        Just("0.5"),
        Just("nan"),
        Just("surface1"),
        Just("é"),
    ];
    prop::collection::vec(piece, 0..60).prop_map(|v| format!("{V2}{}", v.concat()))
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 1000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x5E2F_2026), ..ProptestConfig::default() })]

    #[test]
    fn s_write_round_trips_random_surfaces((segs, surfaces, enclosure) in scene_with_surfaces()) {
        let s = Scene::from_parts(segs.clone(), surfaces.clone(), enclosure)
            .map_err(|e| TestCaseError::fail(e.to_string()))?;
        let back = parse(s.to_text().as_bytes(), F).map_err(|e| TestCaseError::fail(e.to_string()))?;
        prop_assert_eq!(&back.segments, &segs);
        prop_assert_eq!(&back.surfaces, &surfaces);
        prop_assert_eq!(back.enclosure, enclosure);
        prop_assert_eq!(back.hash, s.hash);
    }

    #[test]
    fn s_nopanic_on_v2_like_text(text in scene_v2_like_text()) {
        match parse(text.as_bytes(), F) {
            Ok(s) => {
                let mut names: Vec<&str> = s.surfaces.iter().map(|f| f.name.as_str()).collect();
                names.sort_unstable();
                names.dedup();
                prop_assert_eq!(names.len(), s.surfaces.len());
                for (k, f) in s.surfaces.iter().enumerate() {
                    prop_assert!(f.segment < s.segments.len() && s.segments[f.segment].t == 0.0);
                    prop_assert!(f.emission >= 0.0 && (0.0..1.0).contains(&f.reflectance));
                    if let Some(c) = f.combine {
                        prop_assert!(c < k && s.surfaces[c].combine.is_none());
                    }
                }
                prop_assert!(!s.enclosure || !s.surfaces.is_empty());
            }
            Err(e) => {
                let msg = e.to_string();
                prop_assert!(msg.starts_with("s.txt:") && !msg.contains('\n'), "{}", msg);
            }
        }
    }
}

#[test]
fn s_cr_comes_first_after_key_fields_too() {
    for text in [
        "0 0 1 0 name=a\r b\n",
        "#penumbra-scene 2\n0 0 x 0 name=a\r x\n",
    ] {
        let e = err(text);
        assert!(
            matches!(e, SceneError::Line(LineError::LoneCarriageReturn { .. })),
            "{text:?}: {e:?}"
        );
    }
}

#[test]
fn the_spec_examples_parse() {
    let spec =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/formats/scene.md")).unwrap();
    let start = spec
        .find("```text\n#penumbra-scene 2")
        .expect("the version 2 example")
        + 8;
    let end = start + spec[start..].find("```").unwrap();
    let s = ok(&spec[start..end]);
    assert_eq!(
        (s.segments.len(), s.surfaces.len(), s.enclosure),
        (7, 6, true)
    );
    assert_eq!(s.surfaces[4].combine, Some(2));
    assert_eq!(s.surfaces[3].emission, 100.0);
}

#[test]
fn bundled_room_scene_has_its_surfaces_facing_into_the_room() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/room.scene");
    let s = penumbra::Scene::load(std::path::Path::new(path)).unwrap();
    assert_eq!(
        s.surfaces,
        penumbra::scene::generate::Bundled::room().surfaces
    );
    assert_eq!(
        s.segments,
        penumbra::scene::generate::Bundled::room().segments
    );
    assert!(!s.enclosure, "the window lets light out");
    let lamp = &s.surfaces[0];
    assert_eq!((lamp.name.as_str(), lamp.segment), ("lamp", 0));
    assert!(lamp.emission > 0.0);
    assert!(s.surfaces[1..]
        .iter()
        .all(|f| f.emission == 0.0 && f.reflectance > 0.0));
    // Fronts (left of a → b) face the middle of the room, the lamp's faces the floor.
    let inside = penumbra::DVec2::new(3.0, 1.2);
    for f in &s.surfaces {
        let g = s.segments[f.segment].seg;
        let d = g.b - g.a;
        let left = penumbra::DVec2::new(-d.y, d.x);
        assert!((inside - g.a).dot(left) > 0.0, "{} faces away", f.name);
    }
    // The floor pieces tile the floor: lengths add up to the room's width.
    let floor: f64 = s
        .surfaces
        .iter()
        .filter(|f| f.name == "floor" || f.combine == Some(1))
        .map(|f| s.segments[f.segment].seg.length())
        .sum();
    assert_eq!(floor, 6.0);
}

// ---- an emissivity whose reflectance rounds to 1 ---------------------------

#[test]
fn s_surface_emissivity_whose_reflectance_rounds_to_1_is_refused_at_its_field() {
    // 1 - e rounds to 1 for e <= 2^-54: the reader used to accept it (reflectance 1), the
    // solver then failed without a location, and to_text wrote `reflectance=1.0`, which the
    // reader refuses. Now the field itself is refused, as written.
    for value in ["1e-17", "1e-300", "5.551115123125783e-17", "5e-324"] {
        let text = v2(&format!("0 0 1 0\n1 0 1 1 name=w emissivity={value}\n"));
        let (line, col, msg) = err_at(&text);
        assert_eq!((line, col), (3, 16), "{msg}");
        assert!(
            msg.contains(&format!(
                "field 6 (emissivity): {value} is outside (2^-54, 1]"
            )),
            "{msg}"
        );
        assert!(msg.contains("rounds to 1"), "{msg}");
        assert!(!msg.contains("reflectance 1 must"), "{msg}");
    }
    // Just above 2^-54 the reflectance is the float below 1, and it survives its text.
    let s = ok(&v2("0 0 1 0 emissivity=5.551115123125784e-17\n"));
    assert_eq!(s.surfaces[0].reflectance, 1.0 - f64::EPSILON / 2.0);
    let back = parse(s.to_text().as_bytes(), F).unwrap();
    assert_eq!(back.surfaces, s.surfaces);
}

/// Version 2 segment lines with surface keys drawn from values at the edges of their
/// ranges (tiny emissivities, subnormals, -0, 1 - ulp), so that whatever the reader
/// accepts can be written back.
fn v2_lines_at_the_edges() -> impl Strategy<Value = String> {
    let number = prop_oneof![
        Just("0"),
        Just("-0"),
        Just("1"),
        Just("0.5"),
        Just("1e-17"),
        Just("5.551115123125783e-17"),
        Just("5.551115123125784e-17"),
        Just("1.1102230246251565e-16"),
        Just("5e-324"),
        Just("0.9999999999999999"),
        Just("1e300"),
        Just("2"),
    ];
    let key = prop_oneof![
        Just("name=a".to_string()),
        Just("name=b".to_string()),
        Just("name=surface1".to_string()),
        Just("combine=a".to_string()),
        Just("combine=surface1".to_string()),
        number.clone().prop_map(|v| format!("emission={v}")),
        number.clone().prop_map(|v| format!("reflectance={v}")),
        number.clone().prop_map(|v| format!("emissivity={v}")),
    ];
    let coord = prop_oneof![
        Just("0"),
        Just("1"),
        Just("-0"),
        Just("5e-324"),
        Just("1e150")
    ];
    let line = (
        prop::collection::vec(coord, 4),
        prop::option::of(number),
        prop::collection::vec(key, 0..4),
    )
        .prop_map(|(c, t, keys)| {
            let mut l = c.join(" ");
            if let Some(t) = t {
                l.push(' ');
                l.push_str(t);
            }
            for k in keys {
                l.push(' ');
                l.push_str(&k);
            }
            l
        });
    (
        prop::collection::vec(line, 1..6),
        prop::option::of(prop_oneof![Just("enclosure=0"), Just("enclosure=1")]),
    )
        .prop_map(|(lines, directive)| {
            let mut t = String::from(V2);
            if let Some(d) = directive {
                t.push_str(d);
                t.push('\n');
            }
            for l in lines {
                t.push_str(&l);
                t.push('\n');
            }
            t
        })
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 3000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x1616_2026), ..ProptestConfig::default() })]

    /// S-WRITE: whatever the reader accepts, its canonical text reads back to the same
    /// segments, surfaces and enclosure flag, bit for bit.
    #[test]
    fn s_write_to_text_round_trips_whatever_the_reader_accepts(text in v2_lines_at_the_edges()) {
        if let Ok(s) = parse(text.as_bytes(), F) {
            let written = s.to_text();
            let back = parse(written.as_bytes(), F)
                .map_err(|e| TestCaseError::fail(format!("{e}\nread:\n{text}\nwritten:\n{written}")))?;
            prop_assert_eq!(&back.segments, &s.segments);
            prop_assert_eq!(&back.surfaces, &s.surfaces);
            prop_assert_eq!(back.enclosure, s.enclosure);
        }
    }
}

/// S-FLUX: `emission=1e300` on a 1e150-long surface was accepted, and
/// `solve` then said `emission inf`, which the file does not contain, with no line or
/// column. The reader refuses it at the `emission=` field, with the value as written.
#[test]
fn emission_times_length_overflow_named_emission_inf() {
    let (line, col, msg) = err_at(v2("0 0 1e150 0 name=floor emission=1e300\n"));
    assert_eq!((line, col), (2, 24), "{msg}");
    assert_eq!(
        msg,
        "s.txt:2:24: field 6 (emission): flux 1e300 × length 1e150 overflows a 64-bit \
         float: scale the emission or the lengths down"
    );
    assert!(!msg.contains("inf"), "{msg}");
    // The emission as written, not as parsed (1e+300 and 1E300 are the same number).
    let (_, _, msg) = err_at(v2("0 0 0 1e150 emission=1E+300\n"));
    assert!(msg.contains("flux 1E+300 × length 1e150"), "{msg}");
    // The largest flux that fits is accepted: 1e158 × 1e150 = 1e308.
    let s = ok(&v2("0 0 1e150 0 emission=1e158\n"));
    assert!((s.surfaces[0].emission * 1e150).is_finite());
    // Its order (S-ORDER): after S-OPAQUE on the same line, before S-NAME's uniqueness.
    let (line, _, msg) = err_at(v2("0 0 1e150 0 0.5 emission=1e300\n"));
    assert!(msg.contains("field 5 (t)"), "{line}: {msg}");
    let (line, col, msg) = err_at(v2("0 0 1 0 name=a\n0 0 1e150 0 name=a emission=1e300\n"));
    assert_eq!((line, col), (3, 20), "{msg}");
    assert!(msg.contains("flux 1e300"), "{msg}");
}

/// S-FLUX for combined surfaces: each member's flux fits, their sum does not. Refused at
/// the member whose flux makes the sum overflow, naming the surface combined into; the
/// sum is per combined surface (an uncombined surface in between does not count).
#[test]
fn emission_times_length_overflow_of_a_combined_surface_is_located() {
    let text = v2("0 0 1e150 0 name=floor emission=1e158\n\
         0 1 1e150 1 emission=1e158\n\
         0 2 1e150 2 emission=1e158 combine=floor\n");
    let (line, col, msg) = err_at(&text);
    assert_eq!((line, col), (4, 13), "{msg}");
    assert_eq!(
        msg,
        "s.txt:4:13: field 5 (emission): flux 1e158 × length 1e150, summed with the other \
         surfaces of 'floor', overflows a 64-bit float: scale the emission or the lengths down"
    );
    // Half as much on the member: the sum (1.5e308) fits.
    let s = ok(&v2("0 0 1e150 0 name=floor emission=1e158\n\
         0 2 1e150 2 emission=5e157 combine=floor\n"));
    assert_eq!(s.surfaces[1].combine, Some(0));
    // After S-COMBINE: an unknown name is reported first.
    let (_, _, msg) = err_at(v2("0 0 1e150 0 name=floor emission=1e158\n\
         0 2 1e150 2 emission=1e158 combine=flor\n"));
    assert!(msg.contains("flor"), "{msg}");
    assert!(!msg.contains("flux"), "{msg}");
}
