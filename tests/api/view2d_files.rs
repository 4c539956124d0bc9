//! View2D's own 2D test files (`test/2d/` of the View3D sources, copied into
//! `scenes/vs2/`) and the bundled ones: every file imports, and the imported scene's
//! matrix equals the exact pair integral (`visibility::form_factor`) pair by pair —
//! exactly to 1e-12, sampled within its estimate. Several of these files give View2D's
//! two-sided obstructions as two surfaces on one segment (test2, test4), the
//! zero-thickness case of formats/scene.md S-COINCIDE.

use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions};
use penumbra::scene::vs2::convert;
use penumbra::scene::{Scene, SceneSegment};
use penumbra::visibility::form_factor;
use penumbra::Segment;
use std::path::Path;

/// View2D's test files (test.vs2 is a byte-for-byte copy of facet.vs2 there too), then
/// the files written for penumbra's tests.
const FILES: [&str; 16] = [
    "facet.vs2",
    "test.vs2",
    "test1.vs2",
    "test2.vs2",
    "test3.vs2",
    "test4.vs2",
    "test5.vs2",
    "test6.vs2",
    "test7.vs2",
    "test8.vs2",
    "test9.vs2",
    "test10.vs2",
    "test11.vs2",
    "box.vs2",
    "plate.vs2",
    "room.vs2",
];

fn imported(name: &str) -> Scene {
    let path = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("scenes/vs2")
        .join(name);
    let bytes = std::fs::read(&path).unwrap();
    convert(&bytes, name)
        .unwrap_or_else(|e| panic!("{name}: {e}"))
        .1
}

/// The surfaces (uncombined, in scene order) and the other segments.
fn parts(s: &Scene) -> (Vec<(String, Segment)>, Vec<SceneSegment>) {
    let surfaces: Vec<(String, Segment)> = s
        .surfaces
        .iter()
        .map(|f| (f.name.clone(), s.segments[f.segment].seg))
        .collect();
    let occluders = s
        .segments
        .iter()
        .enumerate()
        .filter(|(i, _)| !s.surfaces.iter().any(|f| f.segment == *i))
        .map(|(_, g)| *g)
        .collect();
    (surfaces, occluders)
}

fn check(name: &str, s: &Scene, m: &Matrix, slack: f64) -> f64 {
    let k = m.k();
    let mut worst = 0.0f64;
    for i in 0..k {
        for j in 0..k {
            let (si, sj) = (
                s.segments[s.surfaces[i].segment].seg,
                s.segments[s.surfaces[j].segment].seg,
            );
            let want = if i == j {
                0.0
            } else {
                form_factor(&si, &sj, &s.segments).unwrap()
            };
            let d = (m.get(i, j) - want).abs();
            assert!(
                d <= m.error_estimate[i * k + j] + slack,
                "{name}: F[{}][{}] = {}, ff {want}, |diff| {d:e}",
                m.names[i],
                m.names[j],
                m.get(i, j)
            );
            worst = worst.max(d);
        }
    }
    worst
}

#[test]
fn every_view2d_test_file_imports_and_matches_ff_pair_by_pair() {
    for name in FILES {
        let s = imported(name);
        let (surfaces, occluders) = parts(&s);
        let exact = MatrixOptions {
            method: matrix::Method::Exact,
            ..Default::default()
        };
        let m = matrix::compute(&surfaces, &occluders, &exact).unwrap();
        check(name, &s, &m, 1e-12);
        let sampled = MatrixOptions {
            max_error: Some(1e-7),
            method: matrix::Method::Sampled,
            ..Default::default()
        };
        let m = matrix::compute(&surfaces, &occluders, &sampled).unwrap();
        check(name, &s, &m, 1e-12);
    }
}

/// A closed View2D enclosure (`encl = 1`) imports as `enclosure=1`, and where nothing
/// but surfaces absorbs (no `O` record) its exact rows sum to 1: test4's two-sided
/// obstructions close too. (box.vs2 and room.vs2 hold `O` occluders: lines that end on
/// them reach no surface.)
#[test]
fn view2d_enclosures_close_to_rounding() {
    let mut closed = Vec::new();
    for name in FILES {
        let s = imported(name);
        if !s.enclosure || s.segments.len() > s.surfaces.len() {
            continue;
        }
        let m = matrix::compute_scene(
            &s,
            &MatrixOptions {
                method: matrix::Method::Exact,
                ..Default::default()
            },
        )
        .unwrap();
        for i in 0..m.k() {
            assert!(
                (m.row_sum(i) - 1.0).abs() < 1e-12,
                "{name}: row {} sums to {}",
                m.names[i],
                m.row_sum(i)
            );
        }
        closed.push(name);
    }
    let want = [
        "facet.vs2",
        "test.vs2",
        "test1.vs2",
        "test3.vs2",
        "test4.vs2",
        "test5.vs2",
        "test6.vs2",
        "test7.vs2",
        "plate.vs2",
    ];
    assert_eq!(closed, want);
}

/// formats/scene.md S-IMPORT: View2D's two-sided obstruction (two S records on one pair
/// of vertices, in opposite orders) imports as two surfaces on one segment, a plate;
/// an O record on a surface's segment is dropped with a note, and keeping it would not
/// change the matrix (S-ONSURFACE).
#[test]
fn two_sided_records_import_as_plates_and_the_dropped_obs_record_changes_nothing() {
    let s = imported("test4.vs2");
    let seg = |n: &str| s.segments[s.surfaces.iter().find(|f| f.name == n).unwrap().segment].seg;
    for (a, b) in [("Obst-E", "Obst-W"), ("Obst-S", "Obst-N")] {
        assert_eq!(seg(a), Segment::new(seg(b).b, seg(b).a), "{a} {b}");
    }
    let text =
        std::fs::read(Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes/vs2/plate.vs2")).unwrap();
    let (scene_text, plate) = convert(&text, "plate.vs2").unwrap();
    assert!(scene_text.contains("O 7 dropped"), "{scene_text}");
    let exact = MatrixOptions {
        method: matrix::Method::Exact,
        ..Default::default()
    };
    let without = matrix::compute_scene(&plate, &exact).unwrap();
    let mut kept = plate.clone();
    let o = plate.segments[plate.surfaces[4].segment];
    kept.segments.push(SceneSegment::opaque(o.seg));
    let with = matrix::compute_scene(&kept, &exact).unwrap();
    for (x, y) in without.f.iter().zip(&with.f) {
        assert!((x - y).abs() < 1e-13, "{x} vs {y}");
    }
}
