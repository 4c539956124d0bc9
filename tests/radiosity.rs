//! Radiosity against closed forms: the furnace, two facing plates, ρ = 0, and the
//! energy balance of a closed enclosure.

use penumbra::exact;
use penumbra::matrix::{self, box_walls, Enforce, MatrixOptions};
use penumbra::radiosity::{self, SolveError, SolveOptions};
use penumbra::scene::{Scene, SceneSegment, Surface};
use penumbra::{DVec2, Segment};

fn exact_opts() -> MatrixOptions {
    MatrixOptions {
        exact: true,
        ..Default::default()
    }
}

/// A scene whose surfaces are `walls` with the given emission and reflectance each,
/// plus `occluders`.
fn scene_of(
    walls: &[(String, Segment)],
    er: &dyn Fn(usize) -> (f64, f64),
    occluders: &[SceneSegment],
    enclosure: bool,
) -> Scene {
    let mut segs: Vec<SceneSegment> = walls
        .iter()
        .map(|(_, s)| SceneSegment::opaque(*s))
        .collect();
    segs.extend_from_slice(occluders);
    let mut scene = Scene::from_segments(segs);
    scene.enclosure = enclosure;
    for (i, (name, _)) in walls.iter().enumerate() {
        let (emission, reflectance) = er(i);
        scene.surfaces.push(Surface {
            segment: i,
            name: name.clone(),
            emission,
            reflectance,
            combine: None,
        });
    }
    scene
}

#[test]
fn furnace_closed_enclosure_uniform_e_and_rho() {
    let walls = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 24);
    let (e, rho) = (2.5, 0.7);
    let scene = scene_of(&walls, &|_| (e, rho), &[], true);
    for mopts in [
        exact_opts(),
        MatrixOptions {
            max_error: Some(1e-4),
            enforce: Some(Enforce::Closure),
            ..Default::default()
        },
    ] {
        let m = matrix::compute_scene(&scene, &mopts).unwrap();
        let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap();
        let want = e / (1.0 - rho);
        for (i, b) in sol.radiosity.iter().enumerate() {
            assert!((b - want).abs() <= 1e-6 * want, "B[{i}] = {b}, want {want}");
            assert!((sol.irradiance[i] - want).abs() <= 1e-6 * want);
        }
        assert!(sol.residual <= 1e-10 * want);
    }
}

#[test]
fn energy_balance_of_a_closed_enclosure() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(3.0, 1.0), 16);
    let scene = scene_of(
        &walls,
        &|i| {
            (
                if i % 5 == 0 { 1.0 + i as f64 } else { 0.0 },
                0.1 + 0.05 * (i % 7) as f64,
            )
        },
        &[],
        true,
    );
    let m = matrix::compute_scene(&scene, &exact_opts()).unwrap();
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
        (emitted - absorbed).abs() <= 1e-9 * emitted,
        "{emitted} vs {absorbed}"
    );
    // With an occluder inside, the surfaces absorb strictly less than is emitted.
    let occ = [SceneSegment::opaque(Segment::from_coords(
        1.0, 0.3, 2.0, 0.7,
    ))];
    let scene2 = scene_of(
        &walls,
        &|i| (if i == 0 { 1.0 } else { 0.0 }, 0.5),
        &occ,
        true,
    );
    let m2 = matrix::compute_scene(&scene2, &exact_opts()).unwrap();
    let s2 = radiosity::solve_scene(&scene2, &m2, &SolveOptions::default()).unwrap();
    assert!(s2.absorbed() < s2.emitted() * (1.0 - 1e-3));
}

#[test]
fn two_facing_plates_closed_form() {
    let walls = vec![
        ("a".to_string(), Segment::from_coords(0.0, 0.0, 1.0, 0.0)),
        ("b".to_string(), Segment::from_coords(1.0, 0.8, 0.0, 0.8)),
    ];
    let f = exact::crossed_strings(&walls[0].1, &walls[1].1);
    let (e1, r1, r2) = (3.0, 0.4, 0.9);
    let scene = scene_of(
        &walls,
        &|i| if i == 0 { (e1, r1) } else { (0.0, r2) },
        &[],
        false,
    );
    let m = matrix::compute_scene(
        &scene,
        &MatrixOptions {
            max_error: Some(1e-10),
            ..Default::default()
        },
    )
    .unwrap();
    let sol = radiosity::solve_scene(
        &scene,
        &m,
        &SolveOptions {
            tol: 1e-14,
            ..Default::default()
        },
    )
    .unwrap();
    let b1 = e1 / (1.0 - r1 * r2 * f * f);
    let b2 = r2 * f * b1;
    assert!(
        (sol.radiosity[0] - b1).abs() < 1e-9,
        "{} vs {b1}",
        sol.radiosity[0]
    );
    assert!(
        (sol.radiosity[1] - b2).abs() < 1e-9,
        "{} vs {b2}",
        sol.radiosity[1]
    );
    assert!((sol.irradiance[1] - f * b1).abs() < 1e-9);
}

#[test]
fn emitter_only_scene_has_b_equal_e() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 8);
    let scene = scene_of(&walls, &|i| (i as f64 * 0.5, 0.0), &[], true);
    let m = matrix::compute_scene(&scene, &exact_opts()).unwrap();
    let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap();
    for i in 0..8 {
        assert_eq!(sol.radiosity[i], i as f64 * 0.5);
        let h: f64 = (0..8).map(|j| m.get(i, j) * j as f64 * 0.5).sum();
        assert!((sol.irradiance[i] - h).abs() < 1e-15);
    }
}

#[test]
fn refuses_reflectance_one_no_emitter_and_bad_tolerance() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let ok = SolveOptions::default();
    let e = radiosity::solve(&m, &[1.0; 4], &[0.5, 1.0, 0.5, 0.5], &ok).unwrap_err();
    assert_eq!(
        e.to_string(),
        "surface 1 (wall1): reflectance 1 must be in [0, 1)"
    );
    assert!(matches!(
        radiosity::solve(&m, &[1.0; 4], &[0.5, -0.1, 0.5, f64::NAN], &ok).unwrap_err(),
        SolveError::Reflectance { index: 1, .. }
    ));
    assert_eq!(
        radiosity::solve(&m, &[0.0; 4], &[0.9; 4], &ok).unwrap_err(),
        SolveError::NoEmitter
    );
    assert!(matches!(
        radiosity::solve(&m, &[1.0, -1.0, 0.0, 0.0], &[0.5; 4], &ok).unwrap_err(),
        SolveError::Emission { index: 1, .. }
    ));
    assert!(matches!(
        radiosity::solve(&m, &[1.0; 3], &[0.5; 4], &ok).unwrap_err(),
        SolveError::Shape { .. }
    ));
    for tol in [0.0, -1.0, f64::NAN] {
        assert!(matches!(
            radiosity::solve(&m, &[1.0; 4], &[0.5; 4], &SolveOptions { tol, ..ok }).unwrap_err(),
            SolveError::BadTolerance(_)
        ));
    }
    let e = radiosity::solve(
        &m,
        &[1.0; 4],
        &[0.999; 4],
        &SolveOptions {
            max_iterations: 3,
            ..ok
        },
    )
    .unwrap_err();
    assert!(
        matches!(e, SolveError::NotConverged { iterations: 3, .. }),
        "{e}"
    );
    let scene = scene_of(
        &walls,
        &|i| (1.0, if i == 2 { 1.0 } else { 0.2 }),
        &[],
        true,
    );
    assert!(matches!(
        radiosity::solve_scene(&scene, &m, &ok).unwrap_err(),
        SolveError::Reflectance { index: 2, .. }
    ));
}

#[test]
fn svg_is_deterministic_and_colours_by_radiosity() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(2.0, 1.0), 6);
    let occ = [SceneSegment {
        seg: Segment::from_coords(0.5, 0.5, 1.5, 0.6),
        t: 0.5,
    }];
    let scene = scene_of(
        &walls,
        &|i| (if i == 0 { 1.0 } else { 0.0 }, 0.5),
        &occ,
        true,
    );
    let m = matrix::compute_scene(&scene, &exact_opts()).unwrap();
    let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap();
    let a = radiosity::svg(&scene, &sol);
    assert_eq!(a, radiosity::svg(&scene, &sol));
    assert!(a.starts_with("<svg") && a.ends_with("</svg>\n"));
    // The brightest surface (the emitter) carries the top of the ramp.
    let (r, g, b) = radiosity::colour(1.0);
    assert!(a.contains(&format!("stroke=\"rgb({r},{g},{b})\" stroke-width=\"5\"")));
    // The occluder, drawn thin in grey.
    assert!(a.contains("stroke=\"rgb(155,155,155)\" stroke-width=\"1\""));
    assert_eq!(a.matches("stroke-width=\"5\"").count(), 6);
}
