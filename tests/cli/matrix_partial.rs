//! `penumbra matrix --theta-range LO,HI --partial OUT` and `--from-partials`
//! (formats/partial.md): ranges computed by separate runs add up to `--exact`'s matrix;
//! bad ranges, damaged files and output paths that cannot be written are refused with
//! one `error:` line naming the path and what is wrong.

use crate::support::cli::{penumbra, temp_dir};
use std::path::Path;

fn rows(csv: &Path) -> Vec<Vec<f64>> {
    std::fs::read_to_string(csv)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').skip(3).map(|x| x.parse().unwrap()).collect())
        .collect()
}

fn stderr(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Three ranges run as three commands, added by a fourth, give `--exact`'s CSV to
/// 1e-12 on the bundled room (unions, semi-transparent occluders); a missing range is
/// refused, naming the gap.
#[test]
fn partials_from_separate_runs_add_up_to_the_exact_matrix() {
    let dir = temp_dir("matrix_partial", "add");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/room.scene");
    let part = |name: &str| dir.join(name).to_string_lossy().into_owned();
    for (range, name) in [
        ("0,1", "a.part"),
        ("1,2.5", "b.part"),
        ("2.5,3.141592653589793", "c.part"),
    ] {
        let o = penumbra(&[
            "matrix",
            scene,
            "--exact",
            "--theta-range",
            range,
            "--partial",
            &part(name),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        let out = String::from_utf8_lossy(&o.stdout);
        assert!(
            out.starts_with("partial matrix of 8 surfaces over t in ["),
            "{out}"
        );
    }
    let (sum, one) = (part("sum.csv"), part("one.csv"));
    let o = penumbra(&[
        "matrix",
        scene,
        "--from-partials",
        &part("c.part"),
        &part("a.part"),
        &part("b.part"),
        "-o",
        &sum,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = penumbra(&["matrix", scene, "--exact", "-o", &one]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (a, b) = (rows(Path::new(&sum)), rows(Path::new(&one)));
    assert_eq!(
        a.len(),
        5,
        "the room's five reported surfaces (unions combined)"
    );
    for (ra, rb) in a.iter().zip(&b) {
        for (x, y) in ra.iter().zip(rb) {
            assert!((x - y).abs() <= 1e-12, "{x} {y}");
        }
    }
    let o = penumbra(&[
        "matrix",
        scene,
        "--from-partials",
        &part("a.part"),
        &part("c.part"),
    ]);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(
        e.starts_with("error: ") && e.contains("covered up to 1, the next starts at 2.5"),
        "{e}"
    );
    assert_eq!(e.lines().count(), 1, "{e}");
}

/// P-RANGE on the command line, formats/partial.md's rules on a damaged file, a
/// partial of another scene, and output paths that name a folder or lie under a file:
/// each one `error:` line that names the path and what is wrong, non-zero exit.
#[test]
fn bad_ranges_damaged_partials_and_unwritable_paths_are_refused() {
    let dir = temp_dir("matrix_partial", "bad");
    let scene = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/room.scene");
    let p = |name: &str| dir.join(name).to_string_lossy().into_owned();
    let refused = |args: &[&str], words: &[&str]| {
        let o = penumbra(args);
        assert!(!o.status.success(), "{args:?} succeeded");
        let e = stderr(&o);
        assert!(e.starts_with("error: "), "{e}");
        for w in words {
            assert!(e.contains(w), "{args:?}: {e} lacks {w}");
        }
    };
    let out = p("x.part");
    refused(
        &["matrix", scene, "--theta-range", "1,4", "--partial", &out],
        &["theta range [1, 4)"],
    );
    refused(
        &["matrix", scene, "--theta-range", "2,1", "--partial", &out],
        &["give 0 <= lo < hi <= pi"],
    );
    refused(
        &["matrix", scene, "--theta-range", "1", "--partial", &out],
        &["LO,HI"],
    );
    refused(&["matrix", scene, "--theta-range", "0,1"], &["--partial"]);
    refused(
        &[
            "matrix",
            scene,
            "--theta-range",
            "0,1",
            "--partial",
            &out,
            "--sampled",
        ],
        &["--sampled"],
    );
    assert!(
        !Path::new(&out).exists(),
        "nothing written by a refused run"
    );

    let good = p("good.part");
    let o = penumbra(&[
        "matrix",
        scene,
        "--theta-range",
        "0,3.141592653589793",
        "--partial",
        &good,
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let bytes = std::fs::read(&good).unwrap();
    let damaged = p("damaged.part");
    let mut b = bytes.clone();
    b[100] ^= 4;
    std::fs::write(&damaged, &b).unwrap();
    refused(
        &["matrix", scene, "--from-partials", &damaged],
        &[&damaged, "byte", "checksum"],
    );
    std::fs::write(&damaged, &bytes[..50]).unwrap();
    refused(
        &["matrix", scene, "--from-partials", &damaged],
        &[&damaged, "byte 50"],
    );
    std::fs::write(&damaged, b"not a partial at all, just text that is long enough to be read as one...........................").unwrap();
    refused(
        &["matrix", scene, "--from-partials", &damaged],
        &[&damaged, "byte 0", "PNBRPART"],
    );
    refused(
        &["matrix", scene, "--from-partials", &p("missing.part")],
        &["missing.part"],
    );
    // The room with its lamp moved by an ulp: another scene.
    let text = std::fs::read_to_string(scene).unwrap();
    let moved = p("moved.scene");
    let text = text.replacen("2.6 2.55 2.0 2.55", "2.6000000000000005 2.55 2.0 2.55", 1);
    std::fs::write(&moved, text).unwrap();
    refused(
        &["matrix", &moved, "--from-partials", &good],
        &["another scene"],
    );

    // Output paths: a folder's name, a path under a file.
    let folder = format!("{}/", p("nosuch"));
    refused(
        &["matrix", scene, "--mtx", &folder],
        &[&folder, "names a folder", "such as"],
    );
    let file = p("afile");
    std::fs::write(&file, b"x").unwrap();
    let under = format!("{file}/F.npy");
    refused(
        &["matrix", scene, "--npy", &under],
        &[&under, "is a file, not a folder"],
    );
    refused(
        &[
            "matrix",
            scene,
            "--theta-range",
            "0,1",
            "--partial",
            &format!("{file}/x.part"),
        ],
        &["is a file, not a folder"],
    );
}

/// A unit box around `n` + `n` crossing lines (every crossing an end of the sweep).
fn crossing_grid(dir: &Path, n: usize) -> String {
    use std::fmt::Write;
    let mut t = String::from(
        "#penumbra-scene 2\n0 0 1 0 name=floor\n1 0 1 1 name=right\n1 1 0 1 name=ceiling\n\
         0 1 0 0 name=left\n",
    );
    for i in 0..n {
        let s = 0.05 + 0.9 * (i as f64 + 0.5) / n as f64;
        writeln!(t, "0.03 {s:?} 0.97 {:?}", s + 0.01).unwrap();
        writeln!(t, "{s:?} 0.03 {:?} 0.97", s + 0.013).unwrap();
    }
    let path = dir.join(format!("grid{n}.scene"));
    std::fs::write(&path, t).unwrap();
    path.to_string_lossy().into_owned()
}

/// Crossing occluders (regression): `matrix --exact` on crossing clutter ran for hours
/// without a word. A sweep predicted past an hour of one core is refused before it
/// starts, with one `error:` line giving the prediction and the way out; one predicted
/// past 30 s is announced with a `warning:` line before it runs (here over a sliver of
/// directions, so that the test stays short).
#[test]
fn crossing_occluders_are_predicted_warned_and_refused_up_front() {
    let dir = temp_dir("matrix_partial", "crossing");
    let big = crossing_grid(&dir, 400);
    let o = penumbra(&["matrix", &big, "--exact"]);
    assert!(!o.status.success());
    let err = stderr(&o);
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(err.starts_with("error: "), "{err}");
    assert!(err.contains("grid400.scene"), "{err}");
    assert!(
        err.contains("swaps") && err.contains("of one core"),
        "{err}"
    );
    assert!(err.contains("use --max-error"), "{err}");

    let mid = crossing_grid(&dir, 120);
    let out = dir.join("mid.part");
    let o = penumbra(&[
        "matrix",
        &mid,
        "--exact",
        "--theta-range",
        "0,0.0005",
        "--partial",
        &out.to_string_lossy(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let err = stderr(&o);
    let warning = err
        .lines()
        .find(|l| l.starts_with("warning: "))
        .unwrap_or_else(|| panic!("no warning: {err}"));
    assert!(warning.contains("grid120.scene"), "{warning}");
    assert!(
        warning.contains("swaps")
            && warning.contains("predicted")
            && warning.contains("of one core"),
        "{warning}"
    );
    assert!(out.exists());
}
