//! The all-pairs view-factor matrix against independent truths: the exact pair
//! integral (`visibility::form_factor`), crossed strings, reciprocity and closure.

use crate::support::enclosure;

use enclosure::{box_walls, random_segments};
use penumbra::enclosure::matrix::{self, Enforce, Matrix, MatrixError, MatrixOptions, Method};
use penumbra::enclosure::output::{Csv, Format, Npy};
use penumbra::scene::{Scene, SceneSegment, Surface};
use penumbra::visibility;
use penumbra::{DVec2, Segment};

fn opts(max_error: f64) -> MatrixOptions<'static> {
    MatrixOptions {
        max_error: Some(max_error),
        method: Method::Sampled,
        ..Default::default()
    }
}

fn exact_opts() -> MatrixOptions<'static> {
    MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    }
}

/// Every scene segment the exact reference sees: surfaces (opaque) and occluders.
fn all_segments(surfaces: &[(String, Segment)], occ: &[SceneSegment]) -> Vec<SceneSegment> {
    let mut all: Vec<SceneSegment> = surfaces
        .iter()
        .map(|(_, s)| SceneSegment::opaque(*s))
        .collect();
    all.extend_from_slice(occ);
    all
}

/// Compare every entry with the exact pair value; returns the worst |error|. An exact
/// matrix (estimate 0 or rounding) must hold every entry within its estimate + slack.
/// A sampled one promises what its estimate is fitted to (docs/design.md §5.3): every
/// error within the largest estimate, which is what `--max-error` bounds, and at least
/// 95% of the entries that err within their own estimate (on a scene where few err,
/// all but one pair: its two entries share one integral).
fn check_against_exact(
    m: &Matrix,
    surfaces: &[(String, Segment)],
    occ: &[SceneSegment],
    slack: f64,
) -> f64 {
    let all = all_segments(surfaces, occ);
    let k = surfaces.len();
    let largest = m.max_error_estimate();
    let mut worst = 0.0f64;
    let (mut erring, mut missed) = (0usize, 0usize);
    for i in 0..k {
        for j in 0..k {
            let want = if i == j {
                0.0
            } else {
                visibility::form_factor(&surfaces[i].1, &surfaces[j].1, &all).unwrap()
            };
            let got = m.get(i, j);
            let err = (got - want).abs();
            let own = m.error_estimate[i * k + j];
            let bound = if m.exact { own } else { largest };
            assert!(
                err <= bound + slack,
                "F[{i}][{j}] = {got}, exact {want}, error {err:e} > estimate {bound:e} + {slack:e}"
            );
            if err > slack {
                erring += 1;
                missed += usize::from(err > own + slack);
            }
            worst = worst.max(err);
        }
    }
    assert!(
        missed <= (erring / 20).max(2),
        "{missed} of {erring} erring entries above their own estimate"
    );
    worst
}

fn unit_box(pieces: usize) -> Vec<(String, Segment)> {
    box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), pieces)
}

#[test]
fn box_walls_close_and_face_inward() {
    let w = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 40);
    assert_eq!(w.len(), 40);
    for i in 0..w.len() {
        assert_eq!(w[i].1.b, w[(i + 1) % w.len()].1.a);
        assert!(w[i].1.side(DVec2::new(0.5, 1.0)) > 0.0);
    }
}

#[test]
fn two_facing_plates_match_crossed_strings() {
    let s = vec![
        (
            "bottom".to_string(),
            Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        ),
        ("top".to_string(), Segment::from_coords(1.0, 1.0, 0.0, 1.0)),
    ];
    for o in [opts(1e-9), exact_opts()] {
        let m = matrix::compute(&s, &[], &o).unwrap();
        let want = visibility::crossed_strings(&s[0].1, &s[1].1);
        assert!(
            (m.get(0, 1) - want).abs() < 1e-12,
            "{} vs {want}",
            m.get(0, 1)
        );
        assert!((m.get(1, 0) - want).abs() < 1e-12);
        assert_eq!(m.get(0, 0), 0.0);
    }
}

#[test]
fn closed_empty_enclosure_rows_sum_to_one_exact_mode() {
    // A box and an irregular convex-concave polygon (an L shape).
    let l_shape = [
        (0.0, 0.0),
        (2.0, 0.0),
        (2.0, 0.7),
        (0.9, 0.7),
        (0.9, 1.6),
        (0.0, 1.6),
    ];
    let mut l = Vec::new();
    for i in 0..l_shape.len() {
        let (a, b) = (l_shape[i], l_shape[(i + 1) % l_shape.len()]);
        // Two pieces per side.
        let (pa, pb) = (DVec2::new(a.0, a.1), DVec2::new(b.0, b.1));
        let mid = (pa + pb) * 0.5;
        l.push((format!("l{}", 2 * i), Segment::new(pa, mid)));
        l.push((format!("l{}", 2 * i + 1), Segment::new(mid, pb)));
    }
    for walls in [unit_box(12), l] {
        let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
        for i in 0..m.k() {
            let r = m.row_sum(i);
            assert!((r - 1.0).abs() <= 1e-9, "row {i} sums to {r}");
        }
        check_against_exact(&m, &walls, &[], 1e-12);
        let maxa = m.lengths.iter().cloned().fold(0.0, f64::max);
        assert!(m.reciprocity_defect() <= 1e-9 * maxa);
    }
}

#[test]
fn enclosure_with_clutter_agrees_with_exact_within_estimate() {
    for (seed, t) in [(1u64, 0.0), (2, 0.4), (3, 0.0)] {
        let walls = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 16);
        let mut occ = random_segments(60, DVec2::new(-1.0, 0.6), DVec2::new(2.0, 1.4), t, seed);
        // Some longer ones that cross each other and the clutter.
        occ.push(SceneSegment {
            seg: Segment::from_coords(-0.5, 0.5, 1.5, 1.5),
            t: 0.5,
        });
        occ.push(SceneSegment::opaque(Segment::from_coords(
            -0.5, 1.5, 1.5, 0.4,
        )));
        let m = matrix::compute(&walls, &occ, &opts(1e-6)).unwrap();
        let worst = check_against_exact(&m, &walls, &occ, 1e-12);
        assert!(worst <= 1e-6, "worst error {worst:e}");
        assert!(m.max_error_estimate() <= 1e-6);
    }
}

#[test]
fn crossing_segments_are_split() {
    // Surfaces that cross an occluder and each other.
    let s = vec![
        ("a".to_string(), Segment::from_coords(0.0, 0.0, 2.0, 0.0)),
        ("b".to_string(), Segment::from_coords(2.0, 2.0, 0.0, 2.0)),
        ("c".to_string(), Segment::from_coords(1.5, -0.5, 1.5, 2.5)),
        ("d".to_string(), Segment::from_coords(0.3, 2.5, 0.3, -0.5)),
    ];
    let occ = vec![
        SceneSegment {
            seg: Segment::from_coords(0.0, 1.0, 2.0, 1.2),
            t: 0.3,
        },
        SceneSegment::opaque(Segment::from_coords(0.6, 0.5, 1.0, 1.6)),
    ];
    let m = matrix::compute(&s, &occ, &opts(1e-8)).unwrap();
    check_against_exact(&m, &s, &occ, 1e-12);
    let e = matrix::compute(&s, &occ, &exact_opts()).unwrap();
    check_against_exact(&e, &s, &occ, 1e-11);
}

#[test]
fn reciprocity_and_closure_enforcement() {
    let walls = unit_box(10);
    let m = matrix::compute(
        &walls,
        &[],
        &MatrixOptions {
            max_error: Some(1e-3),
            enforce: Some(Enforce::Closure),
            ..Default::default()
        },
    )
    .unwrap();
    let maxa = m.lengths.iter().cloned().fold(0.0, f64::max);
    for i in 0..m.k() {
        assert!((m.row_sum(i) - 1.0).abs() < 1e-12, "{}", m.row_sum(i));
    }
    assert!(m.reciprocity_defect() <= 1e-9 * maxa);
    let occ = random_segments(30, DVec2::new(0.2, 0.2), DVec2::new(0.8, 0.8), 0.0, 9);
    let r = matrix::compute(
        &walls,
        &occ,
        &MatrixOptions {
            max_error: Some(1e-4),
            enforce: Some(Enforce::Reciprocity),
            ..Default::default()
        },
    )
    .unwrap();
    assert!(r.reciprocity_defect() <= 1e-9 * maxa);
    let err = matrix::compute(
        &walls,
        &occ,
        &MatrixOptions {
            enforce: Some(Enforce::Closure),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(matches!(err, MatrixError::ClosureNotApplicable(_)), "{err}");
}

#[test]
fn thread_count_does_not_change_the_answer() {
    let walls = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 20);
    let occ = random_segments(200, DVec2::new(-1.0, 0.6), DVec2::new(2.0, 1.4), 0.3, 5);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| matrix::compute(&walls, &occ, &opts(1e-5)).unwrap())
    };
    let (a, b, c) = (run(1), run(2), run(3));
    assert_eq!(a.f, b.f);
    assert_eq!(a.f, c.f);
    assert_eq!(a.error_estimate, c.error_estimate);
}

#[test]
fn combined_surfaces_are_length_weighted_rows_and_summed_columns() {
    let walls = unit_box(8);
    let segments: Vec<SceneSegment> = walls
        .iter()
        .map(|(_, s)| SceneSegment::opaque(*s))
        .collect();
    let mut scene = Scene::from_segments(segments);
    scene.enclosure = true;
    // The two pieces of each side form one surface.
    for (i, (name, _)) in walls.iter().enumerate() {
        scene.surfaces.push(Surface {
            segment: i,
            name: name.clone(),
            emission: 0.0,
            reflectance: 0.5,
            combine: if i % 2 == 1 { Some(i - 1) } else { None },
        });
    }
    let raw = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let m = matrix::compute_scene(&scene, &exact_opts()).unwrap();
    let closure = MatrixOptions {
        enforce: Some(Enforce::Closure),
        ..exact_opts()
    };
    let closed = matrix::compute_scene(&scene, &closure).unwrap();
    for g in 0..4 {
        assert!((closed.row_sum(g) - 1.0).abs() < 1e-12);
    }
    // Closure is refused on an open scene and on one with an absorbing occluder.
    let mut open = scene.clone();
    open.enclosure = false;
    assert!(matches!(
        matrix::compute_scene(&open, &closure).unwrap_err(),
        MatrixError::ClosureNotApplicable(_)
    ));
    let mut cluttered = scene.clone();
    cluttered
        .segments
        .push(SceneSegment::opaque(Segment::from_coords(
            0.4, 0.4, 0.6, 0.6,
        )));
    assert!(matches!(
        matrix::compute_scene(&cluttered, &closure).unwrap_err(),
        MatrixError::ClosureNotApplicable(_)
    ));
    assert_eq!(m.k(), 4);
    assert_eq!(m.names, vec!["wall0", "wall2", "wall4", "wall6"]);
    // Opposite sides of the unit square: crossed strings √2 − 1.
    assert!((m.get(0, 2) - (2f64.sqrt() - 1.0)).abs() < 1e-12);
    for g in 0..4 {
        assert!((m.row_sum(g) - 1.0).abs() < 1e-9);
        for h in 0..4 {
            let mut want = 0.0;
            for i in [2 * g, 2 * g + 1] {
                for j in [2 * h, 2 * h + 1] {
                    want += raw.lengths[i] * raw.get(i, j);
                }
            }
            want /= m.lengths[g];
            assert!((m.get(g, h) - want).abs() < 1e-14);
        }
    }
}

#[test]
fn bad_inputs_are_refused() {
    let walls = unit_box(4);
    assert_eq!(
        matrix::compute(&[], &[], &opts(1e-3)).unwrap_err(),
        MatrixError::NoSurfaces
    );
    for bad in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(matches!(
            matrix::compute(&walls, &[], &opts(bad)).unwrap_err(),
            MatrixError::BadMaxError(_)
        ));
    }
    let mut w = walls.clone();
    w[1].1 = Segment::from_coords(1.0, 0.0, 1.0, 0.0);
    let e = matrix::compute(&w, &[], &opts(1e-3)).unwrap_err();
    assert!(
        e.to_string()
            .contains("surface 2 (wall1): zero-length segment"),
        "{e}"
    );
    w[1].1 = Segment::from_coords(1.0, 0.0, f64::NAN, 0.0);
    assert!(matches!(
        matrix::compute(&w, &[], &opts(1e-3)).unwrap_err(),
        MatrixError::InvalidSegment { .. }
    ));
    // The scene format's cap, in the scene format's words (not a copy of its number).
    w[1].1 = Segment::from_coords(1.0, 0.0, 2e150, 0.0);
    let e = matrix::compute(&w, &[], &opts(1e-3)).unwrap_err();
    assert_eq!(
        e.to_string(),
        format!(
            "surface 2 (wall1): {}",
            penumbra::scene::SegmentFault::CoordinateTooLarge
        )
    );
    let occ = vec![SceneSegment {
        seg: Segment::from_coords(0.2, 0.2, 0.3, 0.3),
        t: 1.5,
    }];
    assert!(matches!(
        matrix::compute(&walls, &occ, &opts(1e-3)).unwrap_err(),
        MatrixError::BadTransmittance { index: 0, .. }
    ));
    let big = random_segments(100_000, DVec2::new(0.1, 0.1), DVec2::new(0.9, 0.9), 0.0, 1);
    assert!(matches!(
        matrix::compute(&walls, &big, &exact_opts()).unwrap_err(),
        MatrixError::ExactTooLarge(_)
    ));
    let scene = Scene::from_segments(vec![SceneSegment::opaque(walls[0].1)]);
    assert_eq!(
        matrix::compute_scene(&scene, &opts(1e-3)).unwrap_err(),
        MatrixError::NoSurfaces
    );
}

#[test]
fn npy_header_follows_the_spec() {
    let m = matrix::compute(&unit_box(4), &[], &exact_opts()).unwrap();
    let b = Npy.render(&m);
    assert_eq!(&b[..6], b"\x93NUMPY");
    assert_eq!((b[6], b[7]), (1, 0));
    let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
    assert_eq!((10 + hlen) % 64, 0, "data must start 64-byte aligned");
    let header = std::str::from_utf8(&b[10..10 + hlen]).unwrap();
    assert!(header.ends_with('\n'));
    assert_eq!(
        header.trim_end(),
        "{'descr': '<f8', 'fortran_order': False, 'shape': (4, 4), }"
    );
    let data = &b[10 + hlen..];
    assert_eq!(data.len(), 8 * 16);
    for (i, c) in data.chunks(8).enumerate() {
        assert_eq!(f64::from_le_bytes(c.try_into().unwrap()), m.f[i]);
    }
}

#[test]
fn csv_quotes_names_and_lists_rows() {
    let s = vec![
        ("a,1".to_string(), Segment::from_coords(0.0, 0.0, 1.0, 0.0)),
        ("b".to_string(), Segment::from_coords(1.0, 1.0, 0.0, 1.0)),
    ];
    let m = matrix::compute(&s, &[], &exact_opts()).unwrap();
    let csv = String::from_utf8(Csv.render(&m)).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "surface,length,row_sum,\"a,1\",b");
    assert_eq!(lines.len(), 3);
    let f01: f64 = lines[1].rsplit(',').next().unwrap().parse().unwrap();
    assert_eq!(f01, m.get(0, 1));
}

mod cli {
    use std::path::PathBuf;
    use std::process::Command;

    fn bin() -> Command {
        Command::new(env!("CARGO_BIN_EXE_penumbra"))
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("penumbra-matrix-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    fn fails_with(args: &[&str], want: &str) {
        let out = bin().args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{err}");
    }

    /// The unit square, each side in two pieces, as a version 2 enclosure file, with an
    /// optional occluder line.
    pub fn square_file(dir: &std::path::Path, extra: &str) -> PathBuf {
        let mut t = String::from("#penumbra-scene 2\nenclosure=1\n");
        let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
            t.push_str(&format!(
                "{} {} {} {} name=s{i}a emission=1 reflectance=0.5\n",
                a.0, a.1, m.0, m.1
            ));
            t.push_str(&format!(
                "{} {} {} {} name=s{i}b reflectance=0.5 combine=s{i}a\n",
                m.0, m.1, b.0, b.1
            ));
        }
        t.push_str(extra);
        let p = dir.join("square.scene");
        std::fs::write(&p, t).unwrap();
        p
    }

    #[test]
    fn matrix_on_a_scene_file_csv_json_npy() {
        let d = tmp("files");
        let scene = square_file(&d, "");
        let csv = d.join("F.csv");
        let npy = d.join("F.npy");
        let run = |extra: &[&str]| {
            let out = bin()
                .arg("matrix")
                .arg(&scene)
                .args(["--exact", "-o"])
                .arg(&csv)
                .arg("--npy")
                .arg(&npy)
                .args(extra)
                .output()
                .unwrap();
            assert!(
                out.status.success(),
                "{}",
                String::from_utf8_lossy(&out.stderr)
            );
            out
        };
        let out = run(&[]);
        let summary = String::from_utf8_lossy(&out.stdout);
        assert!(summary.contains("4 surfaces") && summary.contains("worst reciprocity defect"));
        let text = std::fs::read_to_string(&csv).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines[0], "surface,length,row_sum,s0a,s1a,s2a,s3a");
        assert_eq!(lines.len(), 5);
        for l in &lines[1..] {
            let f: Vec<f64> = l.split(',').skip(1).map(|x| x.parse().unwrap()).collect();
            assert_eq!(f[0], 1.0, "combined sides have length 1");
            assert!((f[1] - 1.0).abs() < 1e-9, "row sum {}", f[1]);
            let opposite = (2f64.sqrt() - 1.0, f[2..].to_vec());
            assert!(
                opposite.1.iter().any(|x| (x - opposite.0).abs() < 1e-12),
                "{l}"
            );
        }
        // Deterministic bytes, and the .npy holds the same numbers.
        let first = std::fs::read(&csv).unwrap();
        run(&[]);
        assert_eq!(first, std::fs::read(&csv).unwrap());
        let b = std::fs::read(&npy).unwrap();
        let hlen = u16::from_le_bytes([b[8], b[9]]) as usize;
        assert_eq!(b.len(), 10 + hlen + 8 * 16);
        let f01 = f64::from_le_bytes(b[10 + hlen + 8..10 + hlen + 16].try_into().unwrap());
        let csv01: f64 = lines[1].split(',').nth(4).unwrap().parse().unwrap();
        assert_eq!(f01, csv01);
        // JSON: one object with the matrix and its estimates, rows from surface i.
        let out = run(&["--json", "--enforce", "closure"]);
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["names"].as_array().unwrap().len(), 4);
        assert_eq!(v["F"].as_array().unwrap().len(), 4);
        assert_eq!(v["error_estimate"][2].as_array().unwrap().len(), 4);
        assert!((v["F"][0][2].as_f64().unwrap() - (2f64.sqrt() - 1.0)).abs() < 1e-12);
    }

    #[test]
    fn matrix_closure_refused_with_an_occluder_inside() {
        let d = tmp("closure");
        let scene = square_file(&d, "0.3 0.3 0.7 0.6\n");
        let s = scene.to_str().unwrap();
        fails_with(
            &["matrix", s, "--enforce", "closure"],
            "square.scene: closure needs a closed enclosure with nothing inside",
        );
        let out = bin()
            .args(["matrix", s, "--max-error", "1e-4"])
            .output()
            .unwrap();
        assert!(out.status.success());
        let csv = String::from_utf8_lossy(&out.stdout);
        for l in csv.lines().skip(1) {
            let row_sum: f64 = l.split(',').nth(2).unwrap().parse().unwrap();
            assert!(row_sum < 1.0 - 1e-3, "the occluder absorbs: {l}");
        }
    }

    #[test]
    fn matrix_and_solve_error_paths() {
        let d = tmp("errors");
        let plain = d.join("plain.scene");
        std::fs::write(&plain, "0 0 1 0\n").unwrap();
        let p = plain.to_str().unwrap();
        let missing = d.join("missing.scene");
        let m = missing.to_str().unwrap();
        fails_with(&["matrix", m], "missing.scene");
        fails_with(&["solve", m], "missing.scene");
        fails_with(&["matrix", p], "plain.scene: the scene has no surface");
        fails_with(&["solve", p], "plain.scene: the scene has no surface");
        fails_with(
            &["matrix", p, "--max-error", "0"],
            "max_error 0 must be a positive",
        );
        fails_with(&["matrix", p, "--max-error", "x"], "--max-error");
        fails_with(&["matrix", p, "--enforce", "both"], "--enforce");
        fails_with(
            &["solve", p, "--tol", "-1"],
            "tolerance -1 must be a positive",
        );
        let bad = d.join("bad.scene");
        std::fs::write(&bad, "0 0 1\n").unwrap();
        fails_with(&["matrix", bad.to_str().unwrap()], "bad.scene:1:");
    }
}

/// The goal scene: 40 wall pieces around 1000 opaque occluders. Prints the time and
/// the p95 / max error against the exact pair values (no timed assertion; the accuracy
/// is asserted). Slow (the 1560 exact references take seconds), hence ignored:
/// `cargo test --release --test matrix -- --ignored --nocapture goal_k40`.
#[test]
#[ignore]
fn goal_k40() {
    use rayon::prelude::*;
    let walls: Vec<(String, Segment)> = penumbra::scene::generate::enclosure_walls(40)
        .into_iter()
        .enumerate()
        .map(|(i, s)| (format!("wall{i}"), s))
        .collect();
    let occ = penumbra::scene::generate::band_cloud(1000, 1);
    let all = all_segments(&walls, &occ);
    let k = walls.len();
    let want: Vec<f64> = (0..k * k)
        .into_par_iter()
        .map(|x| {
            let (i, j) = (x / k, x % k);
            if i == j {
                0.0
            } else {
                visibility::form_factor(&walls[i].1, &walls[j].1, &all).unwrap()
            }
        })
        .collect();
    for me in [1e-3, 3e-4, 1e-4] {
        let m = matrix::compute(&walls, &occ, &opts(me)).unwrap();
        let mut errs: Vec<f64> = (0..k * k)
            .filter(|x| x / k != x % k)
            .map(|x| (m.f[x] - want[x]).abs())
            .collect();
        for ((f, w), e) in m.f.iter().zip(&want).zip(&m.error_estimate) {
            assert!((f - w).abs() <= e + 1e-12);
        }
        errs.sort_by(|a, b| a.total_cmp(b));
        let p95 = errs[errs.len() * 95 / 100];
        println!(
            "max_error {me:e}: {} directions, {:.1} ms, p95 error {p95:.3e}, max error {:.3e}, \
             largest estimate {:.3e}",
            m.directions,
            m.time_s * 1e3,
            errs[errs.len() - 1],
            m.max_error_estimate()
        );
        if me <= 3e-4 {
            assert!(p95 <= 1e-5, "p95 {p95:e}");
        }
    }
}

#[test]
fn t_junctions_and_touching_ends_keep_the_order() {
    // A divider standing on the floor (its end on the floor's interior), a fin hanging
    // from the ceiling, and a semi-transparent shelf touching the right wall.
    let walls = unit_box(8);
    let occ = vec![
        SceneSegment::opaque(Segment::from_coords(0.3, 0.0, 0.3, 0.45)),
        SceneSegment::opaque(Segment::from_coords(0.7, 1.0, 0.6, 0.6)),
        SceneSegment {
            seg: Segment::from_coords(1.0, 0.5, 0.55, 0.5),
            t: 0.4,
        },
    ];
    for o in [opts(1e-7), exact_opts()] {
        let m = matrix::compute(&walls, &occ, &o).unwrap();
        check_against_exact(&m, &walls, &occ, 1e-11);
    }
}

#[test]
fn semi_transparent_clutter_many_seeds_within_estimate() {
    for seed in 10..16u64 {
        let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(2.0, 1.5), 12);
        let mut occ = random_segments(25, DVec2::new(0.2, 0.3), DVec2::new(1.8, 1.2), 0.0, seed);
        for (i, o) in occ.iter_mut().enumerate() {
            o.t = [0.0, 0.3, 0.7, 0.95][i % 4];
            // Lengthen them so that they overlap and cross.
            let c = o.seg.midpoint();
            let d = (o.seg.b - o.seg.a) * 40.0;
            o.seg = Segment::new(c - d, c + d);
        }
        let m = matrix::compute(&walls, &occ, &opts(1e-5)).unwrap();
        let worst = check_against_exact(&m, &walls, &occ, 1e-12);
        assert!(worst <= 1e-5, "seed {seed}: {worst:e}");
    }
}

#[test]
fn scale_and_translation_invariance_at_extreme_coordinates() {
    let walls = unit_box(8);
    let occ = vec![SceneSegment {
        seg: Segment::from_coords(0.2, 0.3, 0.8, 0.6),
        t: 0.5,
    }];
    let base = matrix::compute(&walls, &occ, &exact_opts()).unwrap();
    for (scale, shift) in [(1e100, 3e100), (1e-100, -2e-100), (1e140, 1e140)] {
        let map = |s: &Segment| {
            Segment::new(
                s.a * scale + DVec2::splat(shift),
                s.b * scale + DVec2::splat(shift),
            )
        };
        let w: Vec<(String, Segment)> = walls.iter().map(|(n, s)| (n.clone(), map(s))).collect();
        let o: Vec<SceneSegment> = occ
            .iter()
            .map(|x| SceneSegment {
                seg: map(&x.seg),
                t: x.t,
            })
            .collect();
        for (opts, tol) in [(exact_opts(), 1e-9), (opts(1e-6), 2e-6)] {
            let m = matrix::compute(&w, &o, &opts).unwrap();
            for (a, b) in m.f.iter().zip(&base.f) {
                assert!((a - b).abs() < tol, "{a} vs {b} at scale {scale:e}");
            }
        }
    }
}

/// On combined surfaces the reported estimate exceeded --max-error
/// (the bundled room at 1e-3: lamp → floor 1.6e-3): a union's estimate is the sum of
/// its members', and the refinement checked only the members. Now the reported
/// (combined) estimates meet the target, and the entries stay within them of the exact
/// matrix.
#[test]
fn combined_surfaces_report_estimates_above_max_error() {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/room.scene");
    let scene = penumbra::Scene::load(&path).unwrap();
    assert!(scene.surfaces.iter().any(|s| s.combine.is_some()));
    let fast = matrix::compute_scene(&scene, &opts(1e-3)).unwrap();
    let exact = matrix::compute_scene(&scene, &exact_opts()).unwrap();
    let k = fast.k();
    for i in 0..k * k {
        assert!(
            fast.error_estimate[i] <= 1e-3,
            "entry {i}: {}",
            fast.error_estimate[i]
        );
        assert!(
            (fast.f[i] - exact.f[i]).abs() <= fast.error_estimate[i].max(1e-12),
            "entry {i}: {} vs exact {} (estimate {})",
            fast.f[i],
            exact.f[i],
            fast.error_estimate[i]
        );
    }
}
