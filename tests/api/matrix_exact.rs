//! The exact matrix (one kinetic sweep of line space) against independent truths: the
//! exact pair integral of `penumbra ff` (`visibility::form_factor`) entry by entry,
//! crossed strings, closure, and the zero-thickness rules of formats/scene.md.

use crate::support::enclosure;

use enclosure::{box_walls, random_segments};
use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions, Method};
use penumbra::enclosure::radiosity::{self, SolveOptions};
use penumbra::scene::generate::Rng;
use penumbra::scene::{Scene, SceneSegment, Surface};
use penumbra::visibility;
use penumbra::{DVec2, Segment};
use std::f64::consts::PI;

fn exact() -> MatrixOptions<'static> {
    MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    }
}

/// The worst |F_ij − ff(i, j)| over every ordered pair, with the surfaces opaque
/// occluders of each other as in the matrix.
fn worst_against_ff(m: &Matrix, surfaces: &[(String, Segment)], occ: &[SceneSegment]) -> f64 {
    let mut all: Vec<SceneSegment> = surfaces
        .iter()
        .map(|(_, s)| SceneSegment::opaque(*s))
        .collect();
    all.extend_from_slice(occ);
    let k = surfaces.len();
    let mut worst = 0.0f64;
    for i in 0..k {
        for j in 0..k {
            let want = if i == j {
                0.0
            } else {
                visibility::form_factor(&surfaces[i].1, &surfaces[j].1, &all).unwrap()
            };
            worst = worst.max((m.get(i, j) - want).abs());
        }
    }
    worst
}

fn worst_row_defect(m: &Matrix) -> f64 {
    (0..m.k())
        .map(|i| (m.row_sum(i) - 1.0).abs())
        .fold(0.0, f64::max)
}

/// A random star-shaped polygon around `c` (counter-clockwise, fronts inward), `n`
/// walls: closed, non-convex, every wall sharing its ends with its neighbours.
fn star_polygon(rng: &mut Rng, c: DVec2, n: usize) -> Vec<(String, Segment)> {
    let pts: Vec<DVec2> = (0..n)
        .map(|i| {
            let a = 2.0 * PI * (i as f64 + rng.range(0.1, 0.9)) / n as f64;
            c + DVec2::new(a.cos(), a.sin()) * rng.range(0.6, 1.4)
        })
        .collect();
    (0..n)
        .map(|i| (format!("w{i}"), Segment::new(pts[i], pts[(i + 1) % n])))
        .collect()
}

#[test]
fn random_enclosures_agree_with_ff_pair_by_pair() {
    for seed in 0..6u64 {
        let mut rng = Rng::new(seed);
        let c = DVec2::new(rng.range(-3.0, 3.0), rng.range(-3.0, 3.0));
        let walls = star_polygon(&mut rng, c, 7 + seed as usize);
        // Empty: the rows of a closed enclosure sum to 1.
        let m = matrix::compute(&walls, &[], &exact()).unwrap();
        assert!(m.exact);
        let w = worst_against_ff(&m, &walls, &[]);
        assert!(w <= 1e-12, "seed {seed}: empty, worst {w:e}");
        let r = worst_row_defect(&m);
        assert!(r <= 1e-12, "seed {seed}: row defect {r:e}");
        // Clutter inside, opaque and semi-transparent.
        let lo = c - DVec2::splat(0.35);
        let hi = c + DVec2::splat(0.35);
        let mut occ = random_segments(12, lo, hi, 0.0, seed + 100);
        occ.extend(random_segments(10, lo, hi, 0.4, seed + 200));
        let m = matrix::compute(&walls, &occ, &exact()).unwrap();
        let w = worst_against_ff(&m, &walls, &occ);
        assert!(w <= 1e-12, "seed {seed}: clutter, worst {w:e}");
    }
}

#[test]
fn semi_transparent_occluders_agree_with_ff() {
    let walls = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 12);
    for (seed, t) in [(1u64, 0.25), (2, 0.5), (3, 0.9)] {
        let mut occ = random_segments(40, DVec2::new(-1.0, 0.6), DVec2::new(2.0, 1.4), t, seed);
        occ.extend(random_segments(
            10,
            DVec2::new(-1.0, 0.6),
            DVec2::new(2.0, 1.4),
            0.0,
            seed + 7,
        ));
        let m = matrix::compute(&walls, &occ, &exact()).unwrap();
        let w = worst_against_ff(&m, &walls, &occ);
        assert!(w <= 1e-12, "t {t}: worst {w:e}");
    }
}

#[test]
fn the_bundled_room_agrees_with_ff() {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/room.scene"));
    let scene = penumbra::Scene::load(path).unwrap();
    let mut is_surface = vec![false; scene.segments.len()];
    let mut surfaces = Vec::new();
    for s in &scene.surfaces {
        is_surface[s.segment] = true;
        surfaces.push((s.name.clone(), scene.segments[s.segment].seg));
    }
    let occ: Vec<SceneSegment> = scene
        .segments
        .iter()
        .zip(&is_surface)
        .filter(|(_, &s)| !s)
        .map(|(o, _)| *o)
        .collect();
    assert!(occ.iter().any(|o| o.t > 0.0 && o.t < 1.0));
    let m = matrix::compute(&surfaces, &occ, &exact()).unwrap();
    let w = worst_against_ff(&m, &surfaces, &occ);
    assert!(w <= 1e-12, "room: worst {w:e}");
    // The scene's own (combined) matrix is the raw one combined.
    let c = matrix::compute_scene(&scene, &exact()).unwrap();
    assert!(c.exact && c.k() < m.k());
}

#[test]
fn one_and_two_threads_give_the_same_bits() {
    let walls = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 24);
    let mut occ = random_segments(150, DVec2::new(-1.0, 0.6), DVec2::new(2.0, 1.4), 0.0, 3);
    occ.extend(random_segments(
        50,
        DVec2::new(-1.0, 0.6),
        DVec2::new(2.0, 1.4),
        0.5,
        4,
    ));
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| matrix::compute(&walls, &occ, &exact()).unwrap())
    };
    let (a, b, c) = (run(1), run(2), run(3));
    assert_eq!(a.f, b.f);
    assert_eq!(a.f, c.f);
    assert_eq!(a.error_estimate, b.error_estimate);
    assert_eq!(a.directions, c.directions);
}

/// A box with a two-sided plate inside: `plate` as two surfaces on one segment facing
/// opposite ways, in the given record order.
fn box_with_plate(a: DVec2, b: DVec2, reversed_first: bool) -> Vec<(String, Segment)> {
    let mut s = box_walls(DVec2::new(-2.0, -2.0), DVec2::new(2.0, 2.0), 8);
    let (front, back) = (Segment::new(a, b), Segment::new(b, a));
    if reversed_first {
        s.push(("back".into(), back));
        s.push(("front".into(), front));
    } else {
        s.push(("front".into(), front));
        s.push(("back".into(), back));
    }
    s
}

#[test]
fn two_sided_plates_in_any_orientation_and_record_order() {
    for ang in [0.0, 0.5 * PI, 0.25 * PI, 1.0, PI, 2.5] {
        let d = DVec2::new(f64::cos(ang), f64::sin(ang)) * 0.6;
        let (a, b) = (DVec2::new(0.1, -0.2) - d, DVec2::new(0.1, -0.2) + d);
        for reversed_first in [false, true] {
            let s = box_with_plate(a, b, reversed_first);
            let k = s.len();
            let m = matrix::compute(&s, &[], &exact()).unwrap();
            let (fi, bi) = if reversed_first {
                (k - 1, k - 2)
            } else {
                (k - 2, k - 1)
            };
            assert_eq!(m.get(fi, bi), 0.0, "faces see each other at {ang}");
            assert_eq!(m.get(bi, fi), 0.0);
            // Each face sees its half-space as a lone one-sided surface there would:
            // inside a convex box nothing else is in the way, so crossed strings.
            for (j, (_, wall)) in s.iter().enumerate().take(k - 2) {
                for (face, seg) in [(fi, Segment::new(a, b)), (bi, Segment::new(b, a))] {
                    let want = visibility::crossed_strings(&seg, wall);
                    let got = m.get(face, j);
                    assert!(
                        (got - want).abs() <= 1e-12,
                        "angle {ang}, order {reversed_first}: F({face}->{j}) = {got}, {want}"
                    );
                    let back = visibility::crossed_strings(wall, &seg);
                    assert!((m.get(j, face) - back).abs() <= 1e-12);
                }
            }
            // Closed: every row sums to 1 (the plate's faces too).
            let r = worst_row_defect(&m);
            assert!(r <= 1e-12, "angle {ang}: row defect {r:e}");
        }
    }
}

#[test]
fn an_occluder_lying_on_a_surface_does_not_hide_it() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(3.0, 2.0), 10);
    let bare = matrix::compute(&walls, &[], &exact()).unwrap();
    // On the whole of wall 0, on part of wall 1 (reversed), and across walls 0 and 1.
    let w0 = walls[0].1;
    let w1 = walls[1].1;
    for occ in [
        vec![SceneSegment::opaque(w0)],
        vec![SceneSegment::opaque(Segment::new(w0.b, w0.a))],
        vec![SceneSegment::opaque(Segment::new(
            w1.a + (w1.b - w1.a) * 0.25,
            w1.a + (w1.b - w1.a) * 0.5,
        ))],
        vec![SceneSegment {
            seg: Segment::new(w0.a + (w0.b - w0.a) * 0.5, w1.b),
            t: 0.5,
        }],
    ] {
        let m = matrix::compute(&walls, &occ, &exact()).unwrap();
        for (x, y) in m.f.iter().zip(&bare.f) {
            assert!((x - y).abs() <= 1e-12, "{x} vs {y} with {occ:?}");
        }
    }
}

#[test]
fn degenerate_geometry_collinear_parallel_and_equal_rho() {
    // Three collinear ends (an occluder on the line of a wall, ends in line with a
    // corner), parallel occluders, ends at equal ρ along the axes, T-junctions.
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(4.0, 4.0), 16);
    let occ: Vec<SceneSegment> = [
        (1.0, 1.0, 2.0, 1.0),
        (1.0, 2.0, 2.0, 2.0),
        (1.0, 3.0, 2.0, 3.0),
        (3.0, 1.0, 3.0, 2.0),
        (3.0, 2.0, 3.0, 3.0),
        (0.5, 0.5, 1.5, 1.5),
        (2.5, 2.5, 3.5, 3.5),
        (2.0, 0.0, 2.0, 0.5),
        (1.0, 3.5, 3.0, 3.5),
    ]
    .iter()
    .map(|&(a, b, c, d)| SceneSegment::opaque(Segment::from_coords(a, b, c, d)))
    .collect();
    let m = matrix::compute(&walls, &occ, &exact()).unwrap();
    let w = worst_against_ff(&m, &walls, &occ);
    assert!(w <= 1e-12, "worst {w:e}");
}

#[test]
fn huge_and_tiny_coordinates() {
    let base = box_walls(DVec2::new(-1.0, 0.0), DVec2::new(2.0, 1.5), 9);
    let occ = random_segments(20, DVec2::new(-0.5, 0.3), DVec2::new(1.5, 1.2), 0.0, 9);
    let want = matrix::compute(&base, &occ, &exact()).unwrap();
    for (scale, shift) in [
        (1e-9, 0.0),
        (1e9, 0.0),
        (1.0, 1e6),
        (1e-6, 1e3),
        (1e140, 0.0),
    ] {
        let tr = |p: DVec2| p * scale + DVec2::splat(shift);
        let w: Vec<(String, Segment)> = base
            .iter()
            .map(|(n, s)| (n.clone(), Segment::new(tr(s.a), tr(s.b))))
            .collect();
        let o: Vec<SceneSegment> = occ
            .iter()
            .map(|x| SceneSegment::opaque(Segment::new(tr(x.seg.a), tr(x.seg.b))))
            .collect();
        let m = matrix::compute(&w, &o, &exact()).unwrap();
        // A shift costs digits of the coordinates themselves: shift / scale of them.
        let tol = 1e-12 + 1e-15 * shift / scale;
        for (x, y) in m.f.iter().zip(&want.f) {
            assert!(
                (x - y).abs() <= tol,
                "scale {scale}, shift {shift}: {x} vs {y}"
            );
        }
    }
}

#[test]
fn auto_takes_the_exact_sweep_where_cheaper_and_solve_balances_to_rounding() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(3.0, 1.0), 16);
    let mut scene = Scene::from_segments(
        walls
            .iter()
            .map(|(_, s)| SceneSegment::opaque(*s))
            .collect(),
    );
    scene.enclosure = true;
    for (i, (name, _)) in walls.iter().enumerate() {
        scene.surfaces.push(Surface {
            segment: i,
            name: name.clone(),
            emission: if i % 5 == 0 { 1.0 + i as f64 } else { 0.0 },
            reflectance: 0.1 + 0.05 * (i % 7) as f64,
            combine: None,
        });
    }
    let m = matrix::compute_scene(&scene, &MatrixOptions::default()).unwrap();
    assert!(m.exact, "a small scene takes the exact sweep by default");
    assert!(worst_row_defect(&m) <= 1e-12);
    let sol = radiosity::solve_scene(
        &scene,
        &m,
        &SolveOptions {
            tol: 1e-13,
            ..Default::default()
        },
    )
    .unwrap();
    let (emitted, absorbed) = (sol.emitted(), sol.absorbed());
    assert!(
        (emitted - absorbed).abs() <= 1e-12 * emitted,
        "emitted {emitted}, absorbed {absorbed}"
    );
    // The rule itself: small scenes exact, a huge one sampled, tighter errors favour exact.
    assert!(matrix::exact_is_cheaper_for(100, 10, 1e-5));
    assert!(!matrix::exact_is_cheaper_for(1_000_000, 100, 1e-3));
    for e in [150, 2000, 5000, 20_000] {
        assert!(
            !matrix::exact_is_cheaper_for(e, 40, 1e-3) || matrix::exact_is_cheaper_for(e, 40, 1e-6)
        );
    }
    // As measured (docs/design.md §5.3): 40 walls around 1000 occluders (2040 ends)
    // sample faster at 1e-3 and go exact at 1e-5; 4000 walls around 1000 occluders
    // (6000 ends) go exact even at 1e-3 (8 s against 59 s sampled).
    assert!(!matrix::exact_is_cheaper_for(2040, 40, 1e-3));
    assert!(matrix::exact_is_cheaper_for(2040, 40, 1e-5));
    assert!(matrix::exact_is_cheaper_for(6000, 4000, 1e-3));
}

#[test]
fn cli_method_flags_and_json_report_the_path_taken() {
    let dir = std::env::temp_dir().join(format!("penumbra-matrix-exact-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("square.scene");
    std::fs::write(
        &scene,
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=a\n1 0 1 1 name=b\n1 1 0 1 name=c\n0 1 0 0 name=d\n\
         0.4 0.4 0.6 0.6 0.5\n",
    )
    .unwrap();
    let run = |extra: &[&str]| {
        std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"))
            .arg("matrix")
            .arg(&scene)
            .arg("--json")
            .args(extra)
            .output()
            .unwrap()
    };
    for (extra, exact, method) in [
        (&[][..], true, "auto"),
        (&["--exact"][..], true, "exact"),
        (&["--sampled", "--max-error", "1e-3"][..], false, "sampled"),
    ] {
        let out = run(extra);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["exact"], exact, "{extra:?}");
        assert_eq!(v["method"], method, "{extra:?}");
    }
    let out = run(&["--exact", "--sampled"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("cannot be used with"));
    let _ = std::fs::remove_dir_all(&dir);
}

/// The sweep skips slabs in which an opaque occluder lies between every two
/// consecutive surfaces along the line without ordering them: with surfaces inside
/// the box among opaque and semi-transparent occluders, lines cross several surfaces
/// with some gaps closed and some open, and every entry still matches `ff`.
#[test]
fn early_out_of_blocked_slabs_with_interior_surfaces_agrees_with_ff() {
    let mut walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(3.0, 2.0), 10);
    let mut rng = Rng::new(77);
    for i in 0..8 {
        let c = DVec2::new(rng.range(0.3, 2.7), rng.range(0.3, 1.7));
        let ang = rng.range(0.0, PI);
        let d = DVec2::new(ang.cos(), ang.sin()) * 0.2;
        walls.push((format!("in{i}"), Segment::new(c - d, c + d)));
    }
    for (seed, t) in [(5u64, 0.0), (6, 0.5)] {
        let mut occ = random_segments(30, DVec2::new(0.2, 0.2), DVec2::new(2.8, 1.8), 0.0, seed);
        occ.extend(random_segments(
            6,
            DVec2::new(0.2, 0.2),
            DVec2::new(2.8, 1.8),
            t,
            seed + 9,
        ));
        let m = matrix::compute(&walls, &occ, &exact()).unwrap();
        let w = worst_against_ff(&m, &walls, &occ);
        assert!(w <= 1e-12, "seed {seed}: worst {w:e}");
    }
}
