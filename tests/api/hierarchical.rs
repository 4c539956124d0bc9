//! The hierarchical solve and the dense solve as one model: plates whose faces differ
//! by rounding, unions of surfaces, the energy balance as a check, the tolerance in
//! the estimate, the scene's public fields checked by both, the dense summary that
//! adds up, the progress that never goes back, and the convex polygon whose links
//! grew as N².

use penumbra::enclosure::hierarchical::{
    self, HierarchicalError, HierarchicalOptions, HierarchicalSolution, PROGRESS_TOTAL,
};
use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions, Method};
use penumbra::enclosure::radiosity::{self, Solution, SolveError, SolveOptions};
use penumbra::scene::generate::{BuildingParams, Bundled};
use penumbra::scene::{Scene, SegmentFault, SurfaceFault};
use std::sync::Mutex;

fn parse(text: &str) -> Scene {
    penumbra::scene::parse(text.as_bytes(), "test.scene").unwrap()
}

fn bundled(name: &str) -> Scene {
    let path = format!("{}/scenes/{name}", env!("CARGO_MANIFEST_DIR"));
    Scene::load(std::path::Path::new(&path)).unwrap()
}

fn hier_opts(max_error: f64) -> HierarchicalOptions {
    HierarchicalOptions {
        max_error,
        ..Default::default()
    }
}

fn hier(scene: &Scene, max_error: f64) -> HierarchicalSolution {
    hierarchical::solve_scene(scene, &hier_opts(max_error), &|_, _| {}).unwrap()
}

/// The dense solve with exact view factors.
fn dense(scene: &Scene) -> Solution {
    let m = matrix::compute_scene(
        scene,
        &MatrixOptions {
            method: Method::Exact,
            ..Default::default()
        },
    )
    .unwrap();
    radiosity::solve_scene(scene, &m, &SolveOptions::default()).unwrap()
}

/// The largest radiosity difference relative to the dense solve's brightest
/// non-emitter: what the hierarchical estimate claims to bound.
fn error(h: &Solution, d: &Solution) -> f64 {
    assert_eq!(h.names, d.names);
    let reference = (0..d.radiosity.len())
        .filter(|&i| d.emission[i] == 0.0)
        .map(|i| d.radiosity[i])
        .fold(0.0, f64::max);
    (0..d.radiosity.len())
        .map(|i| (h.radiosity[i] - d.radiosity[i]).abs())
        .fold(0.0, f64::max)
        / reference
}

/// A unit box with a lamp in its ceiling, around `inside` (scene lines).
fn unit_box(inside: &str) -> Scene {
    parse(&format!(
        "#penumbra-scene 2\nenclosure=1\n\
         0 0 1 0 name=floor reflectance=0.5\n\
         1 0 1 1 name=right reflectance=0.5\n\
         1 1 0 1 name=ceiling emission=1 reflectance=0.5\n\
         0 1 0 0 name=left reflectance=0.5\n{inside}"
    ))
}

/// The two faces of a plate, cut separately: their ends differ in the last bits.
const ULP_PLATE: &str = "0.2 0.3 0.3666666666666667 0.39999999999999997 name=up reflectance=0.7\n\
                         0.36666666666666664 0.4 0.2 0.3 name=down reflectance=0.7\n";

#[test]
fn hierarchical_created_energy_on_a_plate_whose_faces_differ_by_rounding() {
    // The faces saw each other across nothing (F near 1 both ways): radiosities 2 to
    // 3 times too high and 1.64 times the emitted flux absorbed, estimate 0.
    let scene = unit_box(ULP_PLATE);
    let h = hier(&scene, 0.01);
    let d = dense(&scene);
    let e = error(&h.solution, &d);
    assert!(
        e <= h.error_estimate.max(1e-9),
        "error {e} over estimate {}",
        h.error_estimate
    );
    assert!(e <= 1e-6, "error {e}");
    let b = h.balance;
    assert!(b.absorbed_surfaces <= b.emitted * (1.0 + 1e-9), "{b:?}");
    assert!(b.imbalance().abs() <= 1e-6, "{b:?}");
    // The exact same plate (one face the other's twin) gives the same answer.
    let twin = unit_box(
        "0.2 0.3 0.3666666666666667 0.4 name=up reflectance=0.7\n\
         0.3666666666666667 0.4 0.2 0.3 name=down reflectance=0.7\n",
    );
    let t = hier(&twin, 0.01);
    for (x, y) in t.solution.radiosity.iter().zip(&h.solution.radiosity) {
        assert!((x - y).abs() <= 1e-9 * x.abs().max(1.0), "{x} vs {y}");
    }
}

#[test]
fn combine_meant_two_models_in_the_dense_and_hierarchical_solves() {
    // The dense solve made a union one unknown, the hierarchical one solved members
    // apart and averaged them: 12% apart on this box, 4.5% on the bundled room, with
    // estimates of 0 and 0.2%. Both now solve one unknown per union.
    let scene = parse(
        "#penumbra-scene 2\nenclosure=1\n\
         0 0 1 0 name=floor reflectance=0.5\n\
         1 0 1 1 name=right reflectance=0.9 combine=floor\n\
         1 1 0 1 name=ceiling emission=1 reflectance=0.5\n\
         0 1 0 0 name=left reflectance=0.2 combine=floor\n\
         0.2 0.5 0.8 0.5 name=mid reflectance=0.3\n",
    );
    let room = bundled("room.scene");
    for (what, scene) in [("box", &scene), ("room", &room)] {
        let h = hier(scene, 0.01);
        let d = dense(scene);
        let e = error(&h.solution, &d);
        assert!(
            e <= h.error_estimate,
            "{what}: error {e} over estimate {}",
            h.error_estimate
        );
        assert!(e <= 1e-3, "{what}: error {e}");
        // One radiosity per union, reported once, as the matrix reports it.
        assert_eq!(h.solution.names, d.names, "{what}");
        assert_eq!(h.solution.reflectance, d.reflectance, "{what}");
    }
}

#[test]
fn hierarchical_balance_was_never_checked_and_was_off_by_five_percent() {
    // The balance left out the backs of surfaces and sampled what occluders take from
    // 32 rays an element: 4 to 5% off on answers right to 1e-9, and never checked.
    for (what, scene) in [
        ("room", bundled("room.scene")),
        (
            "one-sided shelf",
            unit_box("0.2 0.5 0.8 0.5 name=shelf reflectance=0.3\n"),
        ),
        ("plate", unit_box(ULP_PLATE)),
    ] {
        let h = hier(&scene, 1e-7);
        let d = dense(&scene);
        let e = error(&h.solution, &d);
        assert!(e <= 1e-9, "{what}: error {e}");
        let b = h.balance;
        assert!(b.imbalance().abs() <= 1e-6, "{what}: {b:?}");
        assert!(b.imbalance().abs() <= b.allowance, "{what}: {b:?}");
        // The rest of the light is where the dense solve's row sums say it goes.
        let lost = b.absorbed_occluders + b.backs + b.escaped - b.counted_twice;
        let dense_lost = d.lost - d.counted_twice;
        assert!(
            (lost - dense_lost).abs() <= 1e-6 * b.emitted,
            "{what}: {lost} vs {dense_lost}"
        );
    }
    // The shelf's back takes light: it is counted, not left out.
    let shelf = hier(
        &unit_box("0.2 0.5 0.8 0.5 name=shelf reflectance=0.3\n"),
        0.01,
    );
    assert!(
        shelf.balance.backs > 0.05 * shelf.balance.emitted,
        "{:?}",
        shelf.balance
    );
}

#[test]
fn hierarchical_tol_was_not_in_its_estimate() {
    // At --tol 0.1 the iteration stops far from the answer (7% off) and the estimate
    // said 0: it now holds the iteration's own error.
    let scene = unit_box(ULP_PLATE);
    let d = dense(&scene);
    for tol in [0.1, 1e-3] {
        let h = hierarchical::solve_scene(
            &scene,
            &HierarchicalOptions {
                tol,
                ..hier_opts(0.5)
            },
            &|_, _| {},
        );
        // A loose iteration may leave the balance open beyond its allowance: then it
        // says so rather than answer.
        let h = match h {
            Ok(h) => h,
            Err(HierarchicalError::Unbalanced { .. }) => continue,
            Err(e) => panic!("tol {tol}: {e}"),
        };
        let e = error(&h.solution, &d);
        assert!(
            e <= h.error_estimate,
            "tol {tol}: error {e} over estimate {}",
            h.error_estimate
        );
    }
}

/// `f` on a valid scene, then on copies broken through its public fields, each time
/// refused by both solves with the error `want` describes.
fn refused_by_both(broken: &dyn Fn(&mut Scene), want: &dyn Fn(&SolveError) -> bool, what: &str) {
    let mut scene = unit_box(ULP_PLATE);
    broken(&mut scene);
    let m = matrix::compute_scene(&unit_box(ULP_PLATE), &MatrixOptions::default()).unwrap();
    let e = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap_err();
    assert!(want(&e), "dense, {what}: {e:?}");
    match hierarchical::solve_scene(&scene, &hier_opts(0.01), &|_, _| {}) {
        Err(HierarchicalError::Solve(e)) => assert!(want(&e), "hierarchical, {what}: {e:?}"),
        other => panic!("hierarchical, {what}: {other:?}"),
    }
}

#[test]
fn library_trusted_the_scene_public_fields() {
    // Out-of-range segment index panicked, `combine` at itself or nowhere was ignored,
    // NaN coordinates and a segment twice a surface went through.
    refused_by_both(
        &|s| s.surfaces[1].segment = 99,
        &|e| {
            matches!(
                e,
                SolveError::Surface {
                    index: 1,
                    fault: SurfaceFault::NoSegment { segment: 99, .. },
                    ..
                }
            )
        },
        "segment out of range",
    );
    refused_by_both(
        &|s| s.surfaces[2].combine = Some(2),
        &|e| {
            matches!(
                e,
                SolveError::Surface {
                    fault: SurfaceFault::Combine { into: 2, .. },
                    ..
                }
            )
        },
        "combine into itself",
    );
    refused_by_both(
        &|s| s.surfaces[2].combine = Some(40),
        &|e| {
            matches!(
                e,
                SolveError::Surface {
                    fault: SurfaceFault::Combine { into: 40, .. },
                    ..
                }
            )
        },
        "combine into nothing",
    );
    refused_by_both(
        &|s| {
            s.surfaces[1].combine = Some(0);
            s.surfaces[2].combine = Some(1);
        },
        &|e| {
            matches!(
                e,
                SolveError::Surface {
                    fault: SurfaceFault::CombineChain { into: 1, root: 0 },
                    ..
                }
            )
        },
        "combine chain",
    );
    refused_by_both(
        &|s| s.segments[3].seg.a.x = f64::NAN,
        &|e| {
            matches!(
                e,
                SolveError::Segment {
                    index: 3,
                    fault: SegmentFault::NotFinite
                }
            )
        },
        "NaN coordinate",
    );
    refused_by_both(
        &|s| s.segments[0].t = 0.5,
        &|e| {
            matches!(
                e,
                SolveError::Surface {
                    fault: SurfaceFault::NotOpaque(_),
                    ..
                }
            )
        },
        "surface not opaque",
    );
    refused_by_both(
        &|s| s.surfaces[1].segment = 0,
        &|e| {
            matches!(
                e,
                SolveError::SharedSegment {
                    index: 1,
                    first: 0,
                    ..
                }
            )
        },
        "segment twice a surface",
    );
    refused_by_both(
        &|s| s.surfaces[0].reflectance = f64::NAN,
        &|e| matches!(e, SolveError::Reflectance { index: 0, .. }),
        "NaN reflectance",
    );
    refused_by_both(
        &|s| s.surfaces[0].emission = -1.0,
        &|e| matches!(e, SolveError::Emission { index: 0, .. }),
        "negative emission",
    );
}

#[test]
fn library_trusted_the_matrix_public_fields_and_the_tolerance() {
    // A short `f` panicked; negative lengths, F > 1 and a tolerance of 0 or NaN were
    // accepted.
    let scene = unit_box("");
    let good = matrix::compute_scene(&scene, &MatrixOptions::default()).unwrap();
    let (e, r) = (vec![0.0, 0.0, 1.0, 0.0], vec![0.5; 4]);
    let solve = |m: &Matrix, tol: f64| {
        radiosity::solve(
            m,
            &e,
            &r,
            &SolveOptions {
                tol,
                ..Default::default()
            },
        )
    };
    assert!(solve(&good, 1e-10).is_ok());
    let mut short = good.clone();
    short.f.truncate(15);
    assert!(matches!(
        solve(&short, 1e-10),
        Err(SolveError::Shape {
            got: 15,
            want: 16,
            ..
        })
    ));
    let mut negative = good.clone();
    negative.lengths[2] = -1.0;
    assert!(matches!(
        solve(&negative, 1e-10),
        Err(SolveError::BadLength { index: 2, .. })
    ));
    let mut over = good.clone();
    over.f[1] = 1.5;
    assert!(matches!(
        solve(&over, 1e-10),
        Err(SolveError::BadViewFactor { row: 0, col: 1, .. })
    ));
    let mut under = good.clone();
    under.f[4] = -0.25;
    assert!(matches!(
        solve(&under, 1e-10),
        Err(SolveError::BadViewFactor { row: 1, col: 0, .. })
    ));
    for tol in [0.0, -1.0, f64::NAN, f64::INFINITY] {
        assert!(
            matches!(solve(&good, tol), Err(SolveError::BadTolerance(_))),
            "{tol}"
        );
        let h = hierarchical::solve_scene(
            &scene,
            &HierarchicalOptions {
                tol,
                ..Default::default()
            },
            &|_, _| {},
        );
        assert!(
            matches!(
                h,
                Err(HierarchicalError::Solve(SolveError::BadTolerance(_)))
            ),
            "{tol}: {h:?}"
        );
    }
    // Below rounding: said before any work, by both.
    assert!(matches!(
        solve(&good, 1e-300),
        Err(SolveError::ToleranceBelowRounding(_))
    ));
    let opts = SolveOptions {
        tol: 1e-300,
        ..Default::default()
    };
    assert!(matches!(
        opts.check(),
        Err(SolveError::ToleranceBelowRounding(_))
    ));
    let h = hierarchical::solve_scene(
        &scene,
        &HierarchicalOptions {
            tol: 1e-300,
            ..Default::default()
        },
        &|_, _| {},
    );
    assert!(matches!(
        h,
        Err(HierarchicalError::Solve(
            SolveError::ToleranceBelowRounding(_)
        ))
    ));
}

#[test]
fn dense_solve_summary_did_not_add_up() {
    // The summary said emitted 60 and absorbed 52.76 on the room, and nothing of what
    // occluders take and what escapes, nor of a stretch two surfaces both receive.
    let overlap = unit_box(
        "0.2 0.5 0.8 0.5 name=shelf reflectance=0.3\n\
         0.4 0.5 0.6 0.5 name=label reflectance=0.3\n",
    );
    for (what, scene, twice) in [
        ("room", bundled("room.scene"), false),
        ("overlap", overlap, true),
    ] {
        let d = dense(&scene);
        let sum = d.absorbed() + d.lost - d.counted_twice;
        assert!(
            (sum - d.emitted()).abs() <= 1e-9 * d.emitted(),
            "{what}: {} + {} - {} = {sum} vs {}",
            d.absorbed(),
            d.lost,
            d.counted_twice,
            d.emitted()
        );
        assert!(d.lost > 0.0, "{what}");
        assert_eq!(d.counted_twice > 0.0, twice, "{what}: {}", d.counted_twice);
    }
}

#[test]
fn hierarchical_progress_went_backwards_between_passes() {
    // Each refinement pass counted its own units from 0, so the bar went back.
    let Bundled {
        segments, surfaces, ..
    } = Bundled::building(&BuildingParams {
        rows: 1,
        cols: 1,
        piece: 0.3,
        leaves: 30,
        ..Default::default()
    })
    .unwrap();
    let scene = Scene::from_parts(segments, surfaces, false).unwrap();
    let calls = Mutex::new(Vec::new());
    let h = hierarchical::solve_scene(&scene, &hier_opts(0.01), &|d, t| {
        calls.lock().unwrap().push((d, t))
    })
    .unwrap();
    assert!(h.passes >= 2, "a second pass is what went back");
    let calls = calls.into_inner().unwrap();
    assert!(calls.len() >= 3, "{calls:?}");
    assert!(calls.iter().all(|&(_, t)| t == PROGRESS_TOTAL), "{calls:?}");
    assert!(calls.windows(2).all(|w| w[0].0 <= w[1].0), "{calls:?}");
    assert_eq!(calls.last(), Some(&(PROGRESS_TOTAL, PROGRESS_TOTAL)));
}

/// A convex polygon of `n` equal sides (counter-clockwise, fronts inward) of
/// reflectance 0.5, the first `lamps` of them emitting 1.
fn polygon(n: usize, lamps: usize) -> Scene {
    let mut text = String::from("#penumbra-scene 2\nenclosure=1\n");
    let p = |i: usize| {
        let a = std::f64::consts::TAU * i as f64 / n as f64;
        (a.cos(), a.sin())
    };
    for i in 0..n {
        let ((x0, y0), (x1, y1)) = (p(i), p(i + 1));
        let lamp = if i < lamps { " emission=1" } else { "" };
        text += &format!("{x0:?} {y0:?} {x1:?} {y1:?} name=s{i} reflectance=0.5{lamp}\n");
    }
    parse(&text)
}

#[test]
fn hierarchical_links_grew_as_n_squared_on_a_convex_polygon() {
    // Every pair of sides of a convex enclosure sees the other whole, and the links
    // were refined as if anything could block them: 1523 links per element on a
    // 4000-gon. Proved clear and bounded by the hulls' corners, they grow as N log N.
    let scene = polygon(4000, 40);
    let h = hier(&scene, 0.01);
    let per = h.links as f64 / h.elements as f64;
    assert!(per <= 60.0, "{per} links per element");
    assert!(h.error_estimate <= 0.01, "estimate {}", h.error_estimate);
    // Nothing blocks in a convex room: every link is proved clear, none sampled.
    assert_eq!(
        h.links_by_visibility[3], h.links,
        "{:?}",
        h.links_by_visibility
    );
    // And the answer is right: a smaller polygon against the dense solve.
    let small = polygon(300, 3);
    let (h, d) = (hier(&small, 0.01), dense(&small));
    let e = error(&h.solution, &d);
    assert!(
        e <= h.error_estimate,
        "error {e} above estimate {}",
        h.error_estimate
    );
}

/// A unit box of walls in pieces (some combined), a lamp, a two-sided plate in the
/// lower half and a few occluders (opaque or half-transparent) in the upper half,
/// all from `seed`.
fn random_box(seed: u64) -> Scene {
    let mut rng = penumbra::scene::generate::Rng::new(seed);
    let mut text = String::from("#penumbra-scene 2\n");
    let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
    for w in 0..4 {
        let ((x0, y0), (x1, y1)) = (corners[w], corners[(w + 1) % 4]);
        let pieces = 2 + rng.below(3) as usize;
        let rho = rng.range(0.1, 0.9);
        for k in 0..pieces {
            let (f0, f1) = (k as f64 / pieces as f64, (k + 1) as f64 / pieces as f64);
            let (ax, ay) = (x0 + (x1 - x0) * f0, y0 + (y1 - y0) * f0);
            let (bx, by) = (x0 + (x1 - x0) * f1, y0 + (y1 - y0) * f1);
            let mut keys = format!("name=w{w}p{k} reflectance={rho}");
            if w == 2 && k == 0 {
                keys = format!("name=lamp emission={}", rng.range(0.5, 2.0));
            } else if k > 0 && w != 2 && rng.below(2) == 0 {
                keys += &format!(" combine=w{w}p0");
            }
            text += &format!("{ax:?} {ay:?} {bx:?} {by:?} {keys}\n");
        }
    }
    // The plate: one segment, both faces surfaces.
    let (cx, cy, a) = (
        rng.range(0.3, 0.7),
        rng.range(0.15, 0.45),
        rng.range(0.0, std::f64::consts::PI),
    );
    let h = rng.range(0.05, 0.2);
    let (dx, dy) = (h * a.cos(), h * a.sin());
    let (ax, ay, bx, by) = (cx - dx, cy - dy, cx + dx, cy + dy);
    let (ru, rd) = (rng.range(0.1, 0.9), rng.range(0.1, 0.9));
    text += &format!("{ax:?} {ay:?} {bx:?} {by:?} name=up reflectance={ru}\n");
    text += &format!("{bx:?} {by:?} {ax:?} {ay:?} name=down reflectance={rd}\n");
    for _ in 0..rng.below(6) {
        let (cx, cy, a) = (
            rng.range(0.15, 0.85),
            rng.range(0.55, 0.85),
            rng.range(0.0, std::f64::consts::PI),
        );
        let h = rng.range(0.01, 0.08);
        let t = if rng.below(2) == 0 { 0.0 } else { 0.5 };
        let (dx, dy) = (h * a.cos(), h * a.sin());
        text += &format!(
            "{:?} {:?} {:?} {:?} {t}\n",
            cx - dx,
            cy - dy,
            cx + dx,
            cy + dy
        );
    }
    parse(&text)
}

#[test]
fn hierarchical_and_dense_agree_within_the_estimate_on_generated_and_bundled_scenes() {
    // Plates, unions and occluders, 200 seeded scenes: the hierarchical answer is
    // within its own estimate of the dense exact one on at least 95% of them, and
    // never far outside it.
    let (mut covered, mut worst) = (0, 0.0f64);
    let scenes = 200;
    for seed in 0..scenes {
        let scene = random_box(seed);
        let (h, d) = (hier(&scene, 0.01), dense(&scene));
        let e = error(&h.solution, &d);
        if e <= h.error_estimate {
            covered += 1;
        }
        worst = worst.max(e / h.error_estimate);
        assert!(
            h.error_estimate <= 0.01,
            "seed {seed}: estimate {}",
            h.error_estimate
        );
    }
    assert!(
        covered * 100 >= 95 * scenes,
        "covered {covered} of {scenes}"
    );
    assert!(worst <= 2.0, "worst error / estimate {worst}");
    // Every bundled scene with surfaces.
    let h = hier(&bundled("room.scene"), 0.01);
    let d = dense(&bundled("room.scene"));
    let e = error(&h.solution, &d);
    assert!(
        e <= h.error_estimate,
        "room: error {e}, estimate {}",
        h.error_estimate
    );
}

/// A closed room (`enclosure=1` where `claimed`, nothing that absorbs) of `n` × `n` pieces a side
/// around a box facing out, every piece emitting 1 and reflecting 0.5: B = 2 exactly.
fn furnace_room(n: usize, claimed: bool) -> Scene {
    let mut text = String::from("#penumbra-scene 2\n");
    if claimed {
        text += "enclosure=1\n";
    }
    let mut square = |lo: f64, hi: f64, outward: bool, tag: &str| {
        let c = [(lo, lo), (hi, lo), (hi, hi), (lo, hi)];
        for w in 0..4 {
            let (a, b) = (c[w], c[(w + 1) % 4]);
            for k in 0..n {
                let (f0, f1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
                let p0 = (a.0 + (b.0 - a.0) * f0, a.1 + (b.1 - a.1) * f0);
                let p1 = (a.0 + (b.0 - a.0) * f1, a.1 + (b.1 - a.1) * f1);
                // The room's walls run counter-clockwise (front inward), the box's
                // clockwise (front outward).
                let (p, q) = if outward { (p1, p0) } else { (p0, p1) };
                text += &format!(
                    "{:?} {:?} {:?} {:?} name={tag}{w}p{k} emission=1 reflectance=0.5\n",
                    p.0, p.1, q.0, q.1
                );
            }
        }
    };
    square(0.0, 4.0, false, "wall");
    square(1.5, 2.5, true, "box");
    parse(&text)
}

#[test]
fn hierarchical_furnace_was_off_by_the_cluster_kernels_error() {
    // A closed room around a box, uniform emission and reflectance: the far-field
    // kernel's row sums missed 1 by up to the links' share, and B = E / (1 − ρ) = 2
    // came out 6.4e-3 off on a furnace building. The rows of a scene claimed closed,
    // the claim checked by the energy account, are scaled to sum to 1.
    for scene in [furnace_room(40, true), polygon(2000, 2000)] {
        let h = hier(&scene, 0.01);
        assert!(h.clusters > 0 && h.links < h.elements * h.elements / 4);
        let worst = h
            .solution
            .radiosity
            .iter()
            .map(|b| (b - 2.0).abs() / 2.0)
            .fold(0.0, f64::max);
        assert!(worst <= 1e-9, "max |B - 2| / 2 = {worst}");
        assert!(h.balance.imbalance().abs() <= 1e-9, "{:?}", h.balance);
    }
    // The same room without the claim is solved as the links make it, within its
    // estimate of the exact B = 2 (every surface emits: the estimate is relative to
    // the brightest).
    let h = hier(&furnace_room(10, false), 0.01);
    let e = h
        .solution
        .radiosity
        .iter()
        .map(|b| (b - 2.0).abs() / 2.0)
        .fold(0.0, f64::max);
    assert!(
        e <= h.error_estimate,
        "error {e}, estimate {}",
        h.error_estimate
    );
}

#[test]
fn hierarchical_closure_claim_is_checked_against_the_energy_account() {
    // Two plates claimed closed, open to the void: the account's rays see the light
    // escape, the rows are not scaled to 1, and the answer stays the dense one's.
    let scene = parse(
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 emission=1 reflectance=0.5\n\
         1 1 0 1 reflectance=0.5\n",
    );
    let h = hier(&scene, 0.01);
    assert!(
        h.balance.escaped > 0.5 * h.balance.emitted,
        "{:?}",
        h.balance
    );
    let d = dense(&scene);
    let e = error(&h.solution, &d);
    assert!(
        e <= h.error_estimate.max(1e-12),
        "error {e}, estimate {}",
        h.error_estimate
    );
}
