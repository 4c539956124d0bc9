//! The command line's side of `formats/scene.md` S-ERR: a malformed scene given to
//! `penumbra ff` fails with one line on stderr, `error: FILE:LINE:COLUMN: message`, and a
//! non-zero exit status; a missing file names its path.

use crate::support::cli;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

/// A fresh folder for one test (tests run in parallel threads of one process).
fn temp_dir(test: &str) -> PathBuf {
    cli::temp_dir("penumbra-cli-scene-errors", test)
}

fn ff(scene: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("ff")
        .arg(scene)
        .args(["--s1", "0,0,1,0", "--s2", "0,1,1,1"])
        .output()
        .expect("run penumbra")
}

/// Runs `ff` on `bytes` written to a file and checks the error contract; returns stderr.
fn refused(dir: &Path, name: &str, bytes: &[u8], line: usize, column: usize, what: &str) -> String {
    let path = dir.join(name);
    std::fs::write(&path, bytes).unwrap();
    let out = ff(&path);
    let stderr = String::from_utf8(out.stderr).expect("stderr is UTF-8");
    assert!(
        !out.status.success(),
        "{name}: exit status {:?}, stderr {stderr:?}",
        out.status
    );
    assert!(
        out.status.code().is_some(),
        "{name}: killed by a signal: {:?}",
        out.status
    );
    assert_eq!(
        stderr.matches('\n').count(),
        1,
        "{name}: not exactly one line: {stderr:?}"
    );
    assert!(stderr.ends_with('\n'), "{name}: {stderr:?}");
    let want = format!("error: {}:{line}:{column}: ", path.display());
    assert!(
        stderr.starts_with(&want),
        "{name}: expected {want:?}..., got {stderr:?}"
    );
    assert!(
        stderr.contains(what),
        "{name}: expected {what:?} in {stderr:?}"
    );
    stderr
}

#[test]
fn malformed_scenes_give_one_located_error_line() {
    let dir = temp_dir("malformed");
    let cases: [(&str, &[u8], usize, usize, &str); 12] = [
        (
            "nan.scene",
            b"0.5 0.2 0.5 0.8\n0 0 nan 1\n",
            2,
            5,
            "field 3 (x1): 'nan' is not a number",
        ),
        (
            "word.scene",
            b"# header\n0.5 0.2 abc 0.8\n",
            2,
            9,
            "field 3 (x1): 'abc' is not a number",
        ),
        (
            "three.scene",
            b"0.5 0.2 0.5\n",
            1,
            12,
            "expected 4 or 5 fields",
        ),
        (
            "six.scene",
            b"0.5 0.2 0.5 0.8 0 9\n",
            1,
            19,
            "expected 4 or 5 fields",
        ),
        (
            "t.scene",
            b"0.5 0.2 0.5 0.8 1.5\n",
            1,
            17,
            "transmittance 1.5 is outside [0, 1]",
        ),
        ("overflow.scene", b"0.5 0.2 0.5 1e999\n", 1, 13, "overflows"),
        (
            "zero.scene",
            b"0.5 0.2 0.5 0.8\n  0.5 0.5 0.5 0.5\n",
            2,
            3,
            "zero-length segment",
        ),
        (
            "utf8.scene",
            b"0.5 0.2 0.5 0.8 # caf\xe9\n",
            1,
            22,
            "invalid UTF-8 at byte offset 21 (byte 0xe9)",
        ),
        (
            "cr.scene",
            b"0.5 0.2 0.5 0.8\r0.4 0.2 0.4 0.8\r",
            1,
            16,
            "carriage return",
        ),
        ("empty.scene", b"", 1, 1, "no segment"),
        (
            "comments.scene",
            b"# nothing\r\n\r\n   # here\r\n",
            1,
            1,
            "no segment",
        ),
        (
            "binary.scene",
            b"\x00\x01\x02\x03\xff\xfe",
            1,
            5,
            "invalid UTF-8",
        ),
    ];
    for (name, bytes, line, column, what) in cases {
        refused(&dir, name, bytes, line, column, what);
    }
    let long = format!("0.5 0.2 0.5 0.8 #{}\n", "x".repeat(5000));
    refused(
        &dir,
        "long.scene",
        long.as_bytes(),
        1,
        1,
        "more than the limit of 4096 bytes",
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn error_quotes_stay_on_one_line_whatever_the_field_holds() {
    let dir = temp_dir("quotes");
    // A vertical tab and an escape sequence are part of the field (not separators).
    let stderr = refused(
        &dir,
        "ctl.scene",
        b"0.5\x0b0.2\x1b[2J 0.5 0.8 0.3\n",
        1,
        1,
        "field 1 (x0)",
    );
    assert!(
        !stderr.trim_end().chars().any(|c| c.is_control()),
        "{stderr:?}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn missing_scene_file_is_named() {
    let dir = temp_dir("missing");
    let path = dir.join("no-such.scene");
    let out = ff(&path);
    let stderr = String::from_utf8(out.stderr).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    assert!(
        !out.status.success() && out.status.code().is_some(),
        "{:?}",
        out.status
    );
    assert_eq!(stderr.matches('\n').count(), 1, "{stderr:?}");
    assert!(stderr.starts_with("error: "), "{stderr:?}");
    assert!(stderr.contains(&path.display().to_string()), "{stderr:?}");
}

#[test]
fn a_valid_scene_is_accepted() {
    let dir = temp_dir("valid");
    let path = dir.join("ok.scene");
    // BOM, CRLF, comments, a tab and a semi-transparent occluder: all valid.
    std::fs::write(
        &path,
        "\u{feff}# occluder\r\n0.25\t0.5 0.75 0.5 0.5 # half\r\n",
    )
    .unwrap();
    let out = ff(&path);
    let _ = std::fs::remove_dir_all(&dir);
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{:?}: {stderr}", out.status);
    assert!(!out.stdout.is_empty(), "no answer printed");
}

#[test]
fn malformed_surfaces_give_one_located_error_line() {
    let dir = temp_dir("surfaces");
    let cases: [(&str, &[u8], usize, usize, &str); 6] = [
        (
            "no-version.scene",
            b"0 0 1 0 name=floor\n",
            1,
            9,
            "need format version 2",
        ),
        (
            "version.scene",
            b"#penumbra-scene 9\n0 0 1 0\n",
            1,
            17,
            "'9' is not a scene format version",
        ),
        (
            "key.scene",
            b"#penumbra-scene 2\n0 0 1 0 name=a colour=red\n",
            2,
            16,
            "unknown key 'colour'",
        ),
        (
            "reflectance.scene",
            b"#penumbra-scene 2\n0 0 1 0 reflectance=1\n",
            2,
            9,
            "field 5 (reflectance): 1 is outside [0, 1)",
        ),
        (
            "dup.scene",
            b"#penumbra-scene 2\n0 0 1 0 name=a\n1 0 2 0 name=a\n",
            3,
            9,
            "surface name 'a' is already the name of the surface on line 2",
        ),
        (
            "chain.scene",
            b"#penumbra-scene 2\n0 0 1 0 name=a\n1 0 2 0 name=b combine=a\n2 0 3 0 combine=b\n",
            4,
            9,
            "no chains",
        ),
    ];
    for (name, bytes, line, column, what) in cases {
        refused(&dir, name, bytes, line, column, what);
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_scene_with_surfaces_is_accepted_by_ff() {
    let dir = temp_dir("surfaces-ok");
    let path = dir.join("box.scene");
    std::fs::write(
        &path,
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=floor\n1 0 1 1 name=right\n\
         1 1 0 1 name=ceiling emission=1\n0 1 0 0 name=left reflectance=0.5\n",
    )
    .unwrap();
    // The floor and the ceiling as S1 and S2, fronts facing.
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("ff")
        .arg(&path)
        .args(["--s1", "0,0,1,0", "--s2", "1,1,0,1"])
        .output()
        .expect("run penumbra");
    let _ = std::fs::remove_dir_all(&dir);
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{:?}: {}",
        out.status,
        String::from_utf8_lossy(&out.stderr)
    );
    // Floor to ceiling of the unit square: crossed strings give √2 − 1.
    let f: f64 = stdout.split_whitespace().nth(1).unwrap().parse().unwrap();
    assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-12, "{stdout}");
}

#[test]
fn endless_inputs_ff_and_import_of_dev_zero_fail_at_once_with_a_located_error() {
    // They used to read 4 GiB of zeros before refusing the file as too large.
    let zero = Path::new("/dev/zero");
    if !zero.exists() {
        return;
    }
    let dir = temp_dir("dev-zero");
    let out = dir.join("out.scene");
    let import = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .arg("import")
        .arg(zero)
        .arg("-o")
        .arg(&out)
        .output()
        .expect("run penumbra");
    for o in [ff(zero), import] {
        assert!(!o.status.success());
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(
            err.starts_with("error: /dev/zero:1:1: line is longer than the limit of 4096 bytes"),
            "{err}"
        );
        assert_eq!(err.lines().count(), 1, "{err}");
    }
    assert!(!out.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// `penumbra scene building ARGS` refused: one `error: ` line, no output file; the line.
fn building_refused(args: &[&str]) -> String {
    let out = Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(["scene", "building"])
        .args(args)
        .output()
        .expect("run penumbra");
    assert!(!out.status.success(), "{args:?}");
    assert!(out.stdout.is_empty(), "{args:?}");
    let err = String::from_utf8(out.stderr).expect("stderr is UTF-8");
    assert_eq!(err.lines().count(), 1, "{args:?}: {err}");
    err.trim_end().to_string()
}

/// Regression: `--plants 1000` was blamed on `--furniture` ("--furniture 1003 ...; give
/// --furniture 8 or less"), the sum of the two under the wrong flag.
#[test]
fn scene_building_plants_1000_blamed_on_furniture() {
    assert_eq!(
        building_refused(&["--plants", "1000"]),
        "error: --plants 1000: furniture and plants share the 8 outer cells of a room, and \
         --furniture 3 takes 3 of them; give --plants 5 or less"
    );
    assert_eq!(
        building_refused(&["--furniture", "9", "--plants", "0"]),
        "error: --furniture 9: furniture and plants share the 8 outer cells of a room; give \
         --furniture 8 or less"
    );
}

/// Regression: a building too large for a scene file said `--piece 3792600004` (a
/// segment count, not a length) and advised a *smaller* piece, which makes more
/// segments. Now the piece given is quoted, the advice is a longer piece, and too many
/// leaves are blamed on `--leaves`.
#[test]
fn scene_building_piece_n_where_n_is_a_segment_count() {
    let err = building_refused(&["--rooms", "300,300", "--piece", "0.001"]);
    assert!(
        err.starts_with("error: --piece 0.001: the building would have about "),
        "{err}"
    );
    let advice = err
        .rsplit_once("give --piece ")
        .and_then(|(_, rest)| rest.strip_suffix(" or more"))
        .unwrap_or_else(|| panic!("no advice of a longer piece: {err}"));
    let longer: f64 = advice.parse().unwrap();
    assert!(longer > 0.001 && longer < 1.0, "{err}");
    let err = building_refused(&["--rooms", "10,10", "--plants", "5", "--leaves", "100000000"]);
    assert!(
        err.starts_with("error: --leaves 100000000: the building would have about "),
        "{err}"
    );
    assert!(err.ends_with(" or less"), "{err}");
}
