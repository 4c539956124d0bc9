//! Radiosity against closed forms: the furnace, two facing plates, ρ = 0, and the
//! energy balance of a closed enclosure.

use crate::support::enclosure;

use enclosure::box_walls;
use penumbra::enclosure::matrix::{self, Enforce, MatrixOptions, Method};
use penumbra::enclosure::output::{Format, SolutionReport, Svg};
use penumbra::enclosure::radiosity::{self, SolveError, SolveOptions};
use penumbra::scene::{Scene, SceneSegment, Surface};
use penumbra::visibility;
use penumbra::{DVec2, Segment};

fn exact_opts() -> MatrixOptions<'static> {
    MatrixOptions {
        method: Method::Exact,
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
    let f = visibility::crossed_strings(&walls[0].1, &walls[1].1);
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

/// Regression: the matrix numbered surfaces from 0 ("surface 1 (wall1)") where the solve
/// numbered them from 1 ("surface 2 (wall1)"), so one surface had two numbers.
#[test]
fn surfaces_numbered_1_based_in_every_message() {
    let mut walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let solve = radiosity::solve(
        &m,
        &[1.0; 4],
        &[0.5, 1.0, 0.5, 0.5],
        &SolveOptions::default(),
    );
    assert!(solve
        .unwrap_err()
        .to_string()
        .starts_with("surface 2 (wall1): "));
    walls[1].1 = Segment::from_coords(1.0, 0.0, 1.0, 0.0);
    let e = matrix::compute(&walls, &[], &exact_opts()).unwrap_err();
    assert!(e.to_string().starts_with("surface 2 (wall1): "), "{e}");
    let occluder = SceneSegment {
        seg: Segment::from_coords(0.2, 0.2, 0.3, 0.3),
        t: 1.5,
    };
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let e = matrix::compute(&walls, &[occluder], &exact_opts()).unwrap_err();
    assert!(e.to_string().starts_with("occluder 1: "), "{e}");
}

#[test]
fn refuses_reflectance_one_no_emitter_and_bad_tolerance() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let ok = SolveOptions::default();
    let e = radiosity::solve(&m, &[1.0; 4], &[0.5, 1.0, 0.5, 0.5], &ok).unwrap_err();
    assert_eq!(
        e.to_string(),
        // Numbered from 1, as the file's default names `surfaceN` are.
        "surface 2 (wall1): reflectance 1 must be in [0, 1)"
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
            direct_max: 0,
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

/// The closed unit box, wall 0 emitting 1, every wall of reflectance ρ, solved by hand:
/// by symmetry walls 1 and 3 have the same B, and with F_adj = 1 − √2/2, F_opp = √2 − 1
/// (crossed strings) `B = E + ρ F B` is three equations, solved here by Cramer's rule.
fn unit_box_by_hand(rho: f64) -> [f64; 4] {
    let (fa, fo) = (1.0 - 0.5 * 2f64.sqrt(), 2f64.sqrt() - 1.0);
    // Unknowns (b0, b1, b2): rows of (I − ρF) on them, right-hand side (1, 0, 0).
    let a = [
        [1.0, -2.0 * rho * fa, -rho * fo],
        [-rho * fa, 1.0 - rho * fo, -rho * fa],
        [-rho * fo, -2.0 * rho * fa, 1.0],
    ];
    let det = |m: [[f64; 3]; 3]| {
        m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
            - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
            + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
    };
    let d = det(a);
    let col = |c: usize| {
        let mut m = a;
        for (r, row) in m.iter_mut().enumerate() {
            row[c] = if r == 0 { 1.0 } else { 0.0 };
        }
        det(m) / d
    };
    let (b0, b1, b2) = (col(0), col(1), col(2));
    [b0, b1, b2, b1]
}

/// A closed unit box with ρ = 0.999999 on every wall, `solve --exact
/// --tol 1e-4` exited 0 with B ≈ 4902 where the answer is ≈ 250 000 (2% of the emitted
/// flux absorbed), and the default tolerance gave up after 100 000 sweeps.
#[test]
fn solve_reported_success_far_from_the_answer_when_rho_near_one() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let rho = 0.999999;
    let want = unit_box_by_hand(rho);
    // The by-hand answer itself balances: all emitted flux (1) is absorbed.
    let absorbed: f64 = (0..4)
        .map(|i| {
            let h: f64 = (0..4).map(|j| m.f[i * 4 + j] * want[j]).sum();
            (1.0 - rho) * h
        })
        .sum();
    assert!((absorbed - 1.0).abs() < 1e-6, "{absorbed}");
    let e = [1.0, 0.0, 0.0, 0.0];
    for tol in [1e-4, 1e-10] {
        let opts = SolveOptions {
            tol,
            ..Default::default()
        };
        let sol = radiosity::solve(&m, &e, &[rho; 4], &opts).unwrap();
        for (i, (&b, &w)) in sol.radiosity.iter().zip(&want).enumerate() {
            // Condition number ~ 1 / (1 − ρ) = 1e6: 1e-8 relative is far inside f64's reach.
            assert!(
                (b - w).abs() <= 1e-8 * w,
                "tol {tol}: B[{i}] = {b}, want {w}"
            );
        }
        assert!((sol.absorbed() - 1.0).abs() <= 1e-8, "{}", sol.absorbed());
        assert!(sol.imbalance.abs() <= tol);
    }
    // Iterating, it stops on the error bound, never on the residual: refused, not wrong.
    let iterate = SolveOptions {
        tol: 1e-4,
        direct_max: 0,
        max_iterations: 10_000,
    };
    match radiosity::solve(&m, &e, &[rho; 4], &iterate) {
        Err(SolveError::NotConverged { bound, wanted, .. }) => assert!(bound > wanted),
        Err(other) => panic!("{other}"),
        Ok(sol) => {
            for i in 0..4 {
                assert!((sol.radiosity[i] - want[i]).abs() <= 1e-4 * want[0]);
            }
        }
    }
}

/// `emission=1e308` gave radiosity inf, irradiance NaN and "residual 0"
/// as a success; `emission=1e300` on a 1e150-long surface was reported as `emission inf`,
/// a value the file does not have.
#[test]
fn overflow_was_reported_as_success() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
    let e = radiosity::solve(
        &m,
        &[1e308, 0.0, 0.0, 0.0],
        &[0.9; 4],
        &SolveOptions::default(),
    )
    .unwrap_err();
    assert!(
        matches!(
            e,
            SolveError::Overflow {
                index: 0,
                what: "radiosity",
                ..
            }
        ),
        "{e}"
    );
    assert!(
        e.to_string().starts_with("surface 1 (wall0): ") && e.to_string().contains("1e308"),
        "{e}"
    );
    // Finite radiosities, overflowing total: still refused.
    let e = radiosity::solve(&m, &[1.7e308; 4], &[0.0; 4], &SolveOptions::default()).unwrap_err();
    assert!(matches!(e, SolveError::Overflow { .. }), "{e}");
    let big = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1e150, 1e150), 4);
    let mb = matrix::compute(&big, &[], &exact_opts()).unwrap();
    let scene = scene_of(
        &big,
        &|i| (if i == 1 { 1e300 } else { 0.0 }, 0.5),
        &[],
        true,
    );
    let e = radiosity::solve_scene(&scene, &mb, &SolveOptions::default()).unwrap_err();
    assert!(
        matches!(e, SolveError::FluxOverflow { index: 1, .. }),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.starts_with("surface 2 (wall1): ")
            && msg.contains("emission 1e300 × length 1e150")
            && !msg.contains("inf"),
        "{msg}"
    );
}

/// `solve_scene` returned `Ok([NaN, ..])` for a NaN in F.
#[test]
fn solve_scene_returned_nan_for_a_nan_in_f() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(1.0, 1.0), 4);
    let scene = scene_of(
        &walls,
        &|i| (if i == 0 { 1.0 } else { 0.0 }, 0.5),
        &[],
        true,
    );
    for bad in [f64::NAN, f64::INFINITY] {
        let mut m = matrix::compute(&walls, &[], &exact_opts()).unwrap();
        m.f[6] = bad;
        let e = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap_err();
        assert!(
            matches!(e, SolveError::BadViewFactor { row: 1, col: 2, .. }),
            "{e}"
        );
        assert!(
            e.to_string()
                .starts_with("view factor from surface 2 to surface 3 is "),
            "{e}"
        );
    }
}

/// `solve` printed reflectances like 0.8000000000000002, the
/// length-weighted mean of two pieces of reflectance 0.8.
#[test]
fn solve_printed_reflectances_like_0_8000000000000002() {
    let walls = box_walls(DVec2::new(0.0, 0.0), DVec2::new(0.2, 0.2), 8);
    let (l0, l1) = (walls[0].1.length(), walls[1].1.length());
    // The plain mean of the two floor pieces does round away from 0.8.
    assert_ne!((l0 * 0.8 + l1 * 0.8) / (l0 + l1), 0.8);
    let mut scene = scene_of(
        &walls,
        &|i| (if i < 2 { 3.0 } else { 0.0 }, if i < 2 { 0.8 } else { 0.3 }),
        &[],
        true,
    );
    scene.surfaces[1].combine = Some(0);
    let m = matrix::compute_scene(&scene, &exact_opts()).unwrap();
    let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap();
    assert_eq!(sol.names.len(), 7);
    assert_eq!(sol.reflectance[0], 0.8);
    assert_eq!(sol.emission[0], 3.0);
    let csv = String::from_utf8(penumbra::enclosure::output::Csv.render(&sol)).unwrap();
    let row = csv.lines().nth(1).unwrap();
    assert!(row.contains(",3,0.8,"), "{row}");
    // Unequal members still get their length-weighted mean.
    scene.surfaces[1].reflectance = 0.4;
    let sol = radiosity::solve_scene(&scene, &m, &SolveOptions::default()).unwrap();
    let mean = (l0 * 0.8 + l1 * 0.4) / (l0 + l1);
    assert_eq!(sol.reflectance[0], mean);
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
    let report = SolutionReport {
        scene: &scene,
        matrix: &m,
        solution: &sol,
    };
    let a = String::from_utf8(Svg.render(&report)).unwrap();
    assert_eq!(a.as_bytes(), Svg.render(&report));
    assert!(a.starts_with("<svg") && a.ends_with("</svg>\n"));
    // The brightest surface (the emitter) carries the top of the ramp (its last stop,
    // rgb(250,230,120); the ramp's ends are checked next to it, in output/svg.rs).
    let (r, g, b) = (250, 230, 120);
    assert!(a.contains(&format!("stroke=\"rgb({r},{g},{b})\" stroke-width=\"5\"")));
    // The occluder, drawn thin in grey.
    assert!(a.contains("stroke=\"rgb(155,155,155)\" stroke-width=\"1\""));
    assert_eq!(a.matches("stroke-width=\"5\"").count(), 6);
}

mod cli {
    use std::path::PathBuf;
    use std::process::Command;

    fn bin() -> Command {
        Command::new(env!("CARGO_BIN_EXE_penumbra"))
    }

    fn tmp(name: &str) -> PathBuf {
        let d = std::env::temp_dir().join(format!("penumbra-solve-{}-{name}", std::process::id()));
        std::fs::create_dir_all(&d).unwrap();
        d
    }

    /// The unit square as an enclosure of 8 surfaces, each with `keys`.
    fn square(dir: &std::path::Path, name: &str, keys: &dyn Fn(usize) -> String) -> PathBuf {
        let mut t = String::from("#penumbra-scene 2\nenclosure=1\n");
        let c = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        for i in 0..4 {
            let (a, b) = (c[i], c[(i + 1) % 4]);
            let m = ((a.0 + b.0) / 2.0, (a.1 + b.1) / 2.0);
            t.push_str(&format!(
                "{} {} {} {} {}\n",
                a.0,
                a.1,
                m.0,
                m.1,
                keys(2 * i)
            ));
            t.push_str(&format!(
                "{} {} {} {} {}\n",
                m.0,
                m.1,
                b.0,
                b.1,
                keys(2 * i + 1)
            ));
        }
        let p = dir.join(name);
        std::fs::write(&p, t).unwrap();
        p
    }

    fn fails_with(args: &[&str], want: &str) {
        let out = bin().args(args).output().unwrap();
        assert!(!out.status.success(), "{args:?} succeeded");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.lines().count(), 1, "{err}");
        assert!(err.starts_with("error: ") && err.contains(want), "{err}");
    }

    #[test]
    fn furnace_file_json_csv_svg() {
        let d = tmp("furnace");
        let scene = square(&d, "f.scene", &|i| {
            format!("name=w{i} emission=2 reflectance=0.6")
        });
        let (csv, svg) = (d.join("B.csv"), d.join("B.svg"));
        let out = bin()
            .arg("solve")
            .arg(&scene)
            .args(["--exact", "--json", "-o"])
            .arg(&csv)
            .arg("--svg")
            .arg(&svg)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let v: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(v["names"].as_array().unwrap().len(), 8);
        for i in 0..8 {
            let b = v["radiosity"][i].as_f64().unwrap();
            assert!((b - 5.0).abs() < 5e-6, "B = {b}, want 2 / (1 - 0.6)");
            assert!((v["irradiance"][i].as_f64().unwrap() - 5.0).abs() < 5e-6);
        }
        assert!(v["residual"].as_f64().unwrap() <= 5e-10);
        let text = std::fs::read_to_string(&csv).unwrap();
        assert!(text.starts_with(
            "surface,length,emission,reflectance,radiosity,irradiance\nw0,0.5,2,0.6,"
        ));
        assert_eq!(text.lines().count(), 9);
        let pic = std::fs::read_to_string(&svg).unwrap();
        assert!(pic.starts_with("<svg") && pic.matches("stroke-width=\"5\"").count() == 8);
    }

    #[test]
    fn solve_errors_name_the_file_and_surface() {
        let d = tmp("errors");
        let dark = square(&d, "dark.scene", &|i| format!("name=w{i} reflectance=0.5"));
        fails_with(
            &["solve", dark.to_str().unwrap()],
            "dark.scene: no surface emits",
        );
        // Reflectance 1 is refused by the reader, at its line and column.
        let one = square(&d, "one.scene", &|i| {
            if i == 3 {
                "name=w3 emission=1 reflectance=1".to_string()
            } else {
                format!("name=w{i} emission=1")
            }
        });
        fails_with(&["solve", one.to_str().unwrap()], "one.scene:6:");
        fails_with(
            &["solve", dark.to_str().unwrap(), "--tol", "0"],
            "tolerance 0 must be",
        );
        let out_dir = d.join("no-such-dir-file");
        std::fs::write(&out_dir, "x").unwrap();
        let lit = square(&d, "lit.scene", &|i| format!("name=w{i} emission=1"));
        let bad_out = out_dir.join("B.csv");
        fails_with(
            &[
                "solve",
                lit.to_str().unwrap(),
                "--exact",
                "-o",
                bad_out.to_str().unwrap(),
            ],
            "no-such-dir-file",
        );
    }
}
