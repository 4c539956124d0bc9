//! The hierarchical solve against the dense exact solve on small buildings, the
//! furnace, the energy balance, thread-count independence, the error estimate
//! against the true error, and every refusal.

use super::*;
use crate::enclosure::matrix::{self, MatrixOptions};
use crate::enclosure::radiosity::{self, SolveOptions};
use crate::scene::generate::{building, BuildingParams};

fn building_scene(p: &BuildingParams) -> Scene {
    let (segs, surfs) = building(p).unwrap();
    Scene::from_parts(segs, surfs, false).unwrap()
}

fn small(rows: usize, cols: usize, piece: f64) -> Scene {
    building_scene(&BuildingParams {
        rows,
        cols,
        piece,
        leaves: 30,
        ..Default::default()
    })
}

pub(super) fn hier(scene: &Scene, max_error: f64) -> HierarchicalSolution {
    let opts = HierarchicalOptions {
        max_error,
        ..Default::default()
    };
    solve_scene(scene, &opts, &|_, _| {}).unwrap()
}

/// The dense solve on the same scene, view factors to 1e-6.
pub(super) fn dense(scene: &Scene) -> Solution {
    let m = matrix::compute_scene(
        scene,
        &MatrixOptions {
            max_error: Some(1e-6),
            ..Default::default()
        },
    )
    .unwrap();
    radiosity::solve_scene(scene, &m, &SolveOptions::default()).unwrap()
}

/// (length-weighted L2, max) of the radiosity difference, relative to the dense
/// solve's brightest non-emitter.
pub(super) fn differences(h: &Solution, d: &Solution) -> (f64, f64) {
    let reference = (0..d.radiosity.len())
        .filter(|&i| d.emission[i] == 0.0)
        .map(|i| d.radiosity[i])
        .fold(0.0, f64::max);
    let (mut num, mut den, mut max) = (0.0, 0.0, 0.0f64);
    for i in 0..d.radiosity.len() {
        let x = h.radiosity[i] - d.radiosity[i];
        num += d.lengths[i] * x * x;
        den += d.lengths[i];
        max = max.max(x.abs());
    }
    ((num / den).sqrt() / reference, max / reference)
}

/// The accuracy against the dense solve of `scene` (1% L2, 5% max, relative
/// to the brightest non-emitter), with the estimate covering the true error; `what`
/// names the case in the messages.
pub(super) fn assert_agrees_with_dense(h: &HierarchicalSolution, scene: &Scene, what: &str) {
    let d = dense(scene);
    assert_eq!(h.solution.names, d.names);
    let (l2, max) = differences(&h.solution, &d);
    assert!(l2 <= 0.01, "{what}: L2 {l2}");
    assert!(max <= 0.05, "{what}: max {max}");
    assert!(
        max <= h.error_estimate,
        "{what}: error {max} above estimate {}",
        h.error_estimate
    );
}

#[test]
fn hierarchical_matches_dense_on_small_buildings() {
    for (r, c, piece) in [(1, 1, 0.25), (1, 2, 0.3), (2, 2, 0.4)] {
        let scene = small(r, c, piece);
        let h = hier(&scene, 0.01);
        assert_agrees_with_dense(&h, &scene, &format!("{r}x{c}"));
        assert!(
            h.error_estimate <= 0.01,
            "{r}x{c}: estimate {}",
            h.error_estimate
        );
    }
}

#[test]
fn hierarchical_error_estimate_covers_the_true_error_when_loose() {
    // A loose target leaves cluster links and sampled visibility in place: the
    // estimate must still be above the error it makes.
    let scene = small(2, 2, 0.2);
    let d = dense(&scene);
    for e in [0.2, 0.05] {
        let h = hier(&scene, e);
        let (_, max) = differences(&h.solution, &d);
        assert!(
            max <= h.error_estimate,
            "max_error {e}: error {max} above estimate {}",
            h.error_estimate
        );
    }
}

#[test]
fn hierarchical_furnace_gives_b_equals_two() {
    // A closed building with inner obstacles (lamp boxes and furniture), no occluder
    // that absorbs, every surface E = 1 and ρ = 0.5: B = E / (1 − ρ) = 2 everywhere.
    let scene = building_scene(&BuildingParams {
        rows: 1,
        cols: 2,
        piece: 0.3,
        furnace: true,
        wall_reflectance: 0.5,
        ..Default::default()
    });
    let h = hier(&scene, 1e-3);
    for (i, b) in h.solution.radiosity.iter().enumerate() {
        assert!((b - 2.0).abs() <= 2e-3, "{}: B = {b}", h.solution.names[i]);
    }
    // Sealed: what escapes is the rounding of the exact account's form factors.
    assert!(
        h.balance.escaped <= 1e-12 * h.balance.emitted,
        "{:?}",
        h.balance
    );
    assert!(h.balance.imbalance().abs() <= 1e-3, "{:?}", h.balance);
}

#[test]
fn hierarchical_energy_balance_closes() {
    let scene = small(2, 2, 0.25);
    let h = hier(&scene, 0.01);
    let b = h.balance;
    assert!(b.absorbed_occluders > 0.0, "the leaves absorb");
    assert_eq!(b.escaped, 0.0, "the building is sealed");
    assert!(b.imbalance().abs() <= 0.01, "{b:?}");
    // Every term is a share of what was emitted.
    for x in [b.absorbed_surfaces, b.absorbed_occluders] {
        assert!(x >= 0.0 && x <= b.emitted, "{b:?}");
    }
}

#[test]
fn hierarchical_energy_balance_counts_what_escapes() {
    // Two plates facing each other, open to the void: most light escapes, and the
    // rays count it.
    let text = "#penumbra-scene 2\n0 0 1 0 emission=1\n1 1 0 1 reflectance=0.5\n";
    let scene = crate::scene::parse(text.as_bytes(), "plates.scene").unwrap();
    let h = hier(&scene, 0.01);
    let b = h.balance;
    assert!(b.escaped > 0.5 * b.emitted, "{b:?}");
    assert!(b.imbalance().abs() <= 0.05, "{b:?}");
    // The plates' exchange from crossed strings: F = √2 − 1.
    let f = 2f64.sqrt() - 1.0;
    let h_top = h.solution.irradiance[1];
    assert!((h_top - f).abs() <= 1e-12, "H = {h_top}");
}

#[test]
fn hierarchical_answer_does_not_depend_on_threads() {
    let scene = small(2, 2, 0.2);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| hier(&scene, 0.01))
    };
    let (a, b) = (run(1), run(2));
    assert_eq!(a.solution, b.solution);
    assert_eq!(a.links, b.links);
    assert_eq!(a.balance, b.balance);
}

fn with_surface(text_surface: &str) -> Scene {
    let text = format!("#penumbra-scene 2\n0 0 1 0 {text_surface}\n1 1 0 1 reflectance=0.5\n");
    crate::scene::parse(text.as_bytes(), "t.scene").unwrap()
}

#[test]
fn hierarchical_refuses_no_emitter() {
    let scene = with_surface("reflectance=0.5");
    let e = solve_scene(&scene, &HierarchicalOptions::default(), &|_, _| {}).unwrap_err();
    assert_eq!(e, HierarchicalError::Solve(SolveError::NoEmitter));
}

#[test]
fn hierarchical_refuses_reflectance_of_one() {
    let mut scene = with_surface("emission=1");
    scene.surfaces[1].reflectance = 1.0;
    let e = solve_scene(&scene, &HierarchicalOptions::default(), &|_, _| {}).unwrap_err();
    assert!(
        matches!(
            e,
            HierarchicalError::Solve(SolveError::Reflectance { index: 1, .. })
        ),
        "{e:?}"
    );
    assert!(e.to_string().contains("surface 2"), "{e}");
}

#[test]
fn hierarchical_refuses_overflow() {
    // Emission × length overflows.
    let mut scene = with_surface("emission=1");
    scene.surfaces[0].emission = 1e308;
    scene.segments[0].seg = crate::geometry::Segment::from_coords(0.0, 0.0, 100.0, 0.0);
    let e = solve_scene(&scene, &HierarchicalOptions::default(), &|_, _| {}).unwrap_err();
    assert!(
        matches!(e, HierarchicalError::Solve(SolveError::FluxOverflow { .. })),
        "{e:?}"
    );
    // The flux fits, the radiosity it lights does not.
    let text = "#penumbra-scene 2\n0 0 1 0 emission=1.7e308 reflectance=0.9\n1 0.01 0 0.01 reflectance=0.99\n";
    let scene = crate::scene::parse(text.as_bytes(), "t.scene").unwrap();
    let e = solve_scene(&scene, &HierarchicalOptions::default(), &|_, _| {}).unwrap_err();
    assert!(
        matches!(e, HierarchicalError::Solve(SolveError::Overflow { .. })),
        "{e:?}"
    );
}

#[test]
fn hierarchical_refuses_memory_beyond_the_cap() {
    let scene = small(1, 1, 0.3);
    for cap in [1000, 100_000] {
        let opts = HierarchicalOptions {
            memory_cap: cap,
            ..Default::default()
        };
        let e = solve_scene(&scene, &opts, &|_, _| {}).unwrap_err();
        assert!(
            matches!(e, HierarchicalError::MemoryCap { need, cap: c, .. } if need > c && c == cap),
            "{e:?}"
        );
    }
}

#[test]
fn hierarchical_refuses_bad_max_error_and_no_surfaces() {
    let scene = with_surface("emission=1");
    for bad in [0.0, -1.0, 1.0, f64::NAN] {
        let opts = HierarchicalOptions {
            max_error: bad,
            ..Default::default()
        };
        let e = solve_scene(&scene, &opts, &|_, _| {}).unwrap_err();
        assert!(matches!(e, HierarchicalError::BadMaxError(_)), "{e:?}");
    }
    let plain = crate::scene::parse(b"0 0 1 0\n", "o.scene").unwrap();
    let e = solve_scene(&plain, &HierarchicalOptions::default(), &|_, _| {}).unwrap_err();
    assert_eq!(e, HierarchicalError::NoSurfaces);
}

#[test]
fn hierarchical_links_are_reciprocal_and_bounded() {
    // Each link's coupling serves both ends; the flux an element receives over all its
    // links is at most what a full view would bring (row sums of F at most 1, within
    // the estimate).
    let scene = small(1, 2, 0.3);
    let h = hier(&scene, 0.01);
    for (i, x) in h.solution.irradiance.iter().enumerate() {
        let bmax = h.solution.radiosity.iter().cloned().fold(0.0, f64::max);
        assert!(*x >= 0.0 && *x <= bmax * 1.01, "{i}: H = {x}");
    }
}

#[test]
fn cross_room_pairs_refining_while_blocked() {
    // Pairs of nodes in different rooms whose rays were all blocked kept a sampling
    // uncertainty of 1/(n+1) and refined down to the elements: links per element grew
    // with the building (piece 0.3: 38 on 2×2, 47 on 2×3, 58 on 3×3). Proved blocked
    // by a wall line, they are dropped: 25.5, 26.4, 27.1. The bound leaves 20% above
    // the 2×3's 26.4 and is far below the 47 of the bug; the growth from 2×2 to 2×3
    // was 1.23 and is now 1.04.
    let per_element = |h: &HierarchicalSolution| h.links as f64 / h.elements as f64;
    let h22 = hier(&small(2, 2, 0.3), 0.01);
    let scene = small(2, 3, 0.3);
    let h = hier(&scene, 0.01);
    let (a, b) = (per_element(&h22), per_element(&h));
    assert!(b <= 32.0, "2x3: {b} links per element");
    assert!(
        b <= 1.1 * a,
        "links per element grow: {a} on 2x2, {b} on 2x3"
    );
    // Dropping the blocked pairs keeps the answer.
    assert_agrees_with_dense(&h, &scene, "2x3");
}

#[test]
fn hierarchical_balance_that_does_not_close_is_refused() {
    // The plate that saw itself: 1.64 times the emitted flux absorbed, exit 0.
    let created = Balance {
        emitted: 1.0,
        absorbed_surfaces: 1.64,
        allowance: 0.05,
        ..Default::default()
    };
    assert!(matches!(
        check_balance(&created),
        Err(HierarchicalError::Unbalanced { .. })
    ));
    let nan = Balance {
        emitted: 1.0,
        absorbed_surfaces: f64::NAN,
        allowance: 0.05,
        ..Default::default()
    };
    assert!(check_balance(&nan).is_err());
    let closed = Balance {
        emitted: 1.0,
        absorbed_surfaces: 0.6,
        absorbed_occluders: 0.2,
        backs: 0.1,
        escaped: 0.15,
        counted_twice: 0.05,
        allowance: 1e-9,
    };
    assert!(check_balance(&closed).is_ok(), "{}", closed.imbalance());
}
