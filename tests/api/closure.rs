//! The `enclosure=1` claim checked (formats/scene.md, S-CLOSED): `matrix` and `solve`
//! warn when a row contradicts it, and `--enforce closure` refuses such a row instead
//! of rescaling it (the issue: an open scene's 0.414 silently became 1.0).

use penumbra::enclosure::matrix::{self, Enforce, Matrix, MatrixError, MatrixOptions};
use penumbra::scene::parse;
use std::path::PathBuf;
use std::process::{Command, Output};

fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_penumbra"))
}

fn write(test: &str, text: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("penumbra-closure-{}-{test}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join("s.scene");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(args: &[&str], scene: &PathBuf) -> Output {
    bin().args(args).arg(scene).output().unwrap()
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Two facing plates one unit apart, claimed closed: each row is √2 − 1.
const OPEN: &str = "#penumbra-scene 2\nenclosure=1\n\
    0 0 1 0 name=floor emission=1 reflectance=0.5\n1 1 0 1 name=ceiling reflectance=0.5\n";

const BOX: &str = "#penumbra-scene 2\nenclosure=1\n\
    0 0 1 0 name=floor emission=1 reflectance=0.5\n1 0 1 1 name=right reflectance=0.5\n\
    1 1 0 1 name=ceiling reflectance=0.5\n0 1 0 0 name=left reflectance=0.5\n";

#[test]
fn matrix_and_solve_warn_when_an_enclosure_row_is_far_from_one() {
    let p = write("warn", OPEN);
    for cmd in [&["matrix"][..], &["matrix", "--exact"], &["solve"]] {
        let o = run(cmd, &p);
        assert!(o.status.success(), "{cmd:?}: {}", stderr(&o));
        let e = stderr(&o);
        let warnings: Vec<&str> = e.lines().filter(|l| l.starts_with("warning: ")).collect();
        assert_eq!(warnings.len(), 2, "{cmd:?}: {e}");
        assert!(
            warnings[0].contains("floor") && warnings[0].contains("0.41421356"),
            "{e}"
        );
        assert!(warnings[1].contains("ceiling"), "{e}");
    }
}

#[test]
fn closed_enclosures_and_unmarked_scenes_do_not_warn() {
    let closed = write("closed", BOX);
    let unmarked = write("unmarked", &OPEN.replace("enclosure=1\n", ""));
    // Rows of an enclosure with an absorbing occluder inside sum below 1: no warning.
    let cluttered = write("cluttered", &format!("{BOX}0.3 0.5 0.7 0.5\n"));
    for p in [&closed, &unmarked, &cluttered] {
        for cmd in [&["matrix"][..], &["matrix", "--exact"], &["solve"]] {
            let o = run(cmd, p);
            assert!(o.status.success(), "{}", stderr(&o));
            assert!(
                !stderr(&o).contains("warning"),
                "{p:?} {cmd:?}: {}",
                stderr(&o)
            );
        }
    }
}

#[test]
fn enforce_closure_refuses_a_row_far_from_one() {
    let p = write("enforce", OPEN);
    let o = run(&["matrix", "--enforce", "closure"], &p);
    assert!(!o.status.success());
    let e = stderr(&o);
    assert!(e.starts_with("error: ") && e.contains("0.41421356"), "{e}");
    assert_eq!(
        e.lines().filter(|l| l.starts_with("error:")).count(),
        1,
        "{e}"
    );
    // On a closed box closure still applies, and rows are then 1 to rounding.
    let o = run(
        &["matrix", "--enforce", "closure", "--max-error", "1e-3"],
        &write("ok", BOX),
    );
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn library_closure_refuses_rows_its_estimate_does_not_explain() {
    let s = parse(OPEN.as_bytes(), "open.scene").unwrap();
    let err = matrix::compute_scene(
        &s,
        &MatrixOptions {
            enforce: Some(Enforce::Closure),
            ..Default::default()
        },
    )
    .unwrap_err();
    match err {
        MatrixError::ClosureRowFar { name, sum, allowed } => {
            assert_eq!(name, "floor");
            assert!((sum - (2f64.sqrt() - 1.0)).abs() < 1e-5, "{sum}");
            assert!(allowed < 1e-4, "{allowed}");
        }
        e => panic!("{e}"),
    }
    let b = parse(BOX.as_bytes(), "box.scene").unwrap();
    let m = matrix::compute_scene(
        &b,
        &MatrixOptions {
            max_error: Some(1e-3),
            method: matrix::Method::Sampled,
            enforce: Some(Enforce::Closure),
            ..Default::default()
        },
    )
    .unwrap();
    for i in 0..4 {
        assert!((m.row_sum(i) - 1.0).abs() < 1e-12);
    }
    assert!(matrix::enclosure_defects(&b, &m).is_empty());
}

#[test]
fn a_row_above_one_is_a_defect_even_with_absorbing_occluders() {
    let m = Matrix {
        names: vec!["a".into(), "b".into()],
        lengths: vec![1.0, 1.0],
        f: vec![0.0, 1.5, 0.5, 0.0],
        error_estimate: vec![0.0, 0.1, 0.1, 0.0],
        exact: false,
        directions: 0,
        time_s: 0.0,
    };
    let d = m.closure_defects(false);
    assert_eq!(d.len(), 1);
    assert_eq!((d[0].row, d[0].sum), (0, 1.5));
    assert!((d[0].allowed - (0.1 + matrix::ROW_SUM_SLACK)).abs() < 1e-15);
    // Below 1 counts only when nothing but surfaces absorbs.
    assert_eq!(m.closure_defects(true).len(), 2);
    // Within the estimate: no defect.
    let mut close = m.clone();
    close.f = vec![0.0, 1.05, 0.95, 0.0];
    assert!(close.closure_defects(true).is_empty());
}
