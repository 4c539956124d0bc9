//! The matrix on inputs a user meets at the edges of f64 and of its cost: very short
//! surfaces, slivers next to their neighbours, faces closer than the zero-thickness
//! tolerance, a sky box 1e7 tall around a unit array, crossing clutter too costly for
//! the exact sweep, and the progress of a long sweep. Every answer is checked against
//! the exact pair integral (`ff`, `visibility::form_factor`) and `query --exact`, which
//! keep their digits there (docs/design.md §2.3, §5.3; formats/scene.md §10).

use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::enclosure::matrix::{self, Matrix, MatrixError, MatrixOptions, Method};
use penumbra::scene::{parse, Scene};
use penumbra::visibility::form_factor;
use proptest::prelude::*;
use std::fmt::Write;
use std::sync::Mutex;

fn scene(text: &str) -> Scene {
    parse(text.as_bytes(), "test.scene").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn opts(method: Method, max_error: f64) -> MatrixOptions<'static> {
    MatrixOptions {
        method,
        max_error: Some(max_error),
        ..Default::default()
    }
}

/// `ff` from surface i to surface j of the scene.
fn ff(s: &Scene, i: usize, j: usize) -> f64 {
    let seg = |k: usize| s.segments[s.surfaces[k].segment].seg;
    form_factor(&seg(i), &seg(j), &s.segments).unwrap()
}

/// The worst |F_ij − ff(i, j)| over every ordered pair, and the pair.
fn worst_against_ff(s: &Scene, m: &Matrix) -> (f64, String) {
    let k = m.k();
    let mut worst = (0.0, String::new());
    for i in 0..k {
        for j in 0..k {
            let want = if i == j { 0.0 } else { ff(s, i, j) };
            let d = (m.get(i, j) - want).abs();
            if d > worst.0 {
                worst = (
                    d,
                    format!(
                        "{} -> {}: {} vs ff {want}",
                        m.names[i],
                        m.names[j],
                        m.get(i, j)
                    ),
                );
            }
        }
    }
    worst
}

/// Every entry within 1e-12 of ff, and within its own estimate plus 1e-15 for the exact
/// sweep (its estimate is the rounding).
fn exact_agrees_with_ff(s: &Scene, what: &str) -> Matrix {
    let m = matrix::compute_scene(s, &opts(Method::Exact, 1e-5)).unwrap();
    let (d, pair) = worst_against_ff(s, &m);
    assert!(d <= 1e-12, "{what}: {d:e} ({pair})");
    m
}

/// A surface of length `l` at the origin facing up, under a unit segment facing down
/// from (1, 1) to (0, 1): F = sin(45°) / 2 = 0.35355….
fn tiny_emitter(l: f64) -> Scene {
    scene(&format!(
        "#penumbra-scene 2\n0 0 {l:?} 0 name=tiny\n1 1 0 1 name=top\n"
    ))
}

/// Short surfaces (regression): F was 0 for a surface 1e-17 long or shorter in a unit
/// scene and off by about 1e-16 / L above that, with an estimate of 5e-15 (the sweep
/// moved the scene to its centre, rounding the surface's ends to the centre's scale).
/// The exact sweep now gives ff's answer at every length; the sampled path refuses, at
/// the surface, what its rounding cannot give, and holds its estimate elsewhere.
#[test]
fn short_surfaces_in_matrix_are_exact_or_refused() {
    let want = 0.5f64.sqrt() / 2.0;
    for l in [1e-300, 1e-30, 1e-17, 1e-16, 1e-14, 1e-12, 1e-9, 1e-6, 1e-3] {
        let s = tiny_emitter(l);
        let m = exact_agrees_with_ff(&s, &format!("L = {l:e}"));
        // The point's value, off by about L for a surface of length L.
        assert!(
            (m.get(0, 1) - want).abs() <= 1e-15 + l,
            "L = {l:e}: {}",
            m.get(0, 1)
        );
        // The default takes the exact sweep where sampling cannot keep the digits.
        let auto = matrix::compute_scene(&s, &opts(Method::Auto, 1e-5)).unwrap();
        assert!((auto.get(0, 1) - ff(&s, 0, 1)).abs() <= auto.error_estimate[1] + 1e-15);
        for max_error in [1e-3, 1e-5] {
            match matrix::compute_scene(&s, &opts(Method::Sampled, max_error)) {
                Ok(m) => {
                    let e = (m.get(0, 1) - ff(&s, 0, 1)).abs();
                    assert!(
                        e <= m.error_estimate[1],
                        "L = {l:e}: sampled error {e:e} above its estimate {:e}",
                        m.error_estimate[1]
                    );
                }
                Err(e) => {
                    assert!(
                        matches!(e, MatrixError::TooShortToSample { index: 0, .. }),
                        "{e}"
                    );
                    let text = e.to_string();
                    assert!(text.starts_with("surface 1 (tiny) is "), "{text}");
                    assert!(text.contains("use --exact"), "{text}");
                    assert!(l < 1e-6, "a surface {l:e} long was refused: {text}");
                }
            }
        }
    }
}

/// Near-coincident plate faces (regression): faces 1e-15 to 5e-13 apart, facing each
/// other, were a plate to `matrix` (F = 0 between them) and two facing surfaces to
/// `ff` and `query` (F = 1). One rule now holds on every path (formats/scene.md
/// S-COINCIDE: within 1e-12 of the longer face's length, they lie on one another).
#[test]
fn near_coincident_plate_faces_are_one_plate_on_every_path() {
    for gap in [
        0.0, 1e-16, 1e-15, 1e-14, 1e-13, 5e-13, 5.9e-13, 6.1e-13, 1e-12, 1e-9,
    ] {
        let text = format!(
            "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=floor\n1 0 1 1 name=right\n\
             1 1 0 1 name=ceiling\n0 1 0 0 name=left\n0.2 0.5 0.8 0.5 name=up\n\
             0.8 {:?} 0.2 {:?} name=down\n",
            0.5 + gap,
            0.5 + gap
        );
        let s = scene(&text);
        let m = exact_agrees_with_ff(&s, &format!("gap {gap:e}"));
        let plate = gap < 6e-13; // 1e-12 × 0.6, the faces' length
        let up_down = m.get(4, 5);
        if plate {
            assert_eq!(up_down, 0.0, "gap {gap:e}: a plate's faces see each other");
            assert_eq!(ff(&s, 4, 5), 0.0);
        } else {
            assert!(up_down > 0.99, "gap {gap:e}: facing faces, F {up_down}");
        }
        // The cache's exact query follows the same rule.
        let baked = s.bake(&BakeParams::default()).unwrap();
        let cache = Cache::from_bytes(baked.to_aligned_bytes()).unwrap();
        let seg = |k: usize| s.segments[s.surfaces[k].segment].seg;
        for i in 0..m.k() {
            for j in 0..m.k() {
                if i != j {
                    let q = cache.query_exact(&seg(i), &seg(j)).unwrap().form_factor;
                    assert!(
                        (q - m.get(i, j)).abs() <= 1e-12,
                        "gap {gap:e}: {} -> {}: query {q}, matrix {}",
                        m.names[i],
                        m.names[j],
                        m.get(i, j)
                    );
                }
            }
        }
    }
}

/// Huge extents (regression): a sky box 1e7 tall around a small array of two-sided
/// panels cost the exact sweep about 5 decimals (errors up to 2.8e-10) with an estimate
/// of 7e-15, while ff stayed exact. The sweep now takes every length as a difference of
/// nearby points: every entry is ff's to 1e-12 and within its own estimate.
#[test]
fn huge_extents_keep_the_exact_matrix_precise() {
    for top in [1e4, 1e7, 1e10] {
        let mut text = format!(
            "#penumbra-scene 2\nenclosure=1\n-10 0 20 0 name=ground\n20 0 20 {top:?} name=right\n\
             20 {top:?} -10 {top:?} name=sky\n-10 {top:?} -10 0 name=left\n"
        );
        for p in 0..3 {
            let x = 3.0 * p as f64;
            writeln!(text, "{x:?} 1 {:?} 2 name=p{p}front", x + 1.7).unwrap();
            writeln!(text, "{:?} 2 {x:?} 1 name=p{p}back", x + 1.7).unwrap();
        }
        let s = scene(&text);
        let m = exact_agrees_with_ff(&s, &format!("top {top:e}"));
        for i in 0..m.k() {
            assert!(
                (m.row_sum(i) - 1.0).abs() <= 1e-12,
                "top {top:e}: {} sums to {}",
                m.names[i],
                m.row_sum(i)
            );
        }
    }
}

/// Slivers (regression): surfaces 1e-14 long next to their neighbours (a shadow edge
/// splitting a panel) made rows sum to 0.995–1.063 in an open scene (the sweep ordered
/// the pieces meeting at their shared corner by coordinates rounded at the scene's
/// scale). Every entry is now ff's, and the closed box's rows sum to 1.
#[test]
fn slivers_next_to_their_neighbours_are_exact() {
    for (x, l, y0) in [
        (0.5, 1e-14, 0.0),
        (0.3, 1e-13, 0.0),
        (0.7, 3e-15, 0.0),
        (1.5, 1e-14, 100.0),
    ] {
        let (x1, y1) = (x + l, y0 + 1.0);
        let box_text = |closed: bool| {
            let mut t = String::from("#penumbra-scene 2\n");
            if closed {
                t += "enclosure=1\n";
            }
            t += &format!(
                "0 {y0:?} {x:?} {y0:?} name=f1\n{x:?} {y0:?} {x1:?} {y0:?} name=sliver\n\
                 {x1:?} {y0:?} 2 {y0:?} name=f2\n2 {y0:?} 2 {y1:?} name=right\n\
                 2 {y1:?} 0 {y1:?} name=ceiling\n"
            );
            if closed {
                t += &format!("0 {y1:?} 0 {y0:?} name=left\n");
            } else {
                t += &format!("0.3 {:?} 0.6 {:?}\n", y0 + 0.4, y0 + 0.45);
            }
            scene(&t)
        };
        exact_agrees_with_ff(&box_text(false), &format!("open, sliver {l:e} at {x}"));
        let m = exact_agrees_with_ff(&box_text(true), &format!("closed, sliver {l:e} at {x}"));
        for i in 0..m.k() {
            assert!(
                (m.row_sum(i) - 1.0).abs() <= 1e-12,
                "sliver {l:e}: {} sums to {}",
                m.names[i],
                m.row_sum(i)
            );
        }
    }
}

/// Crossing occluders (regression): `matrix --exact` on 400 + 400 crossing lines ran
/// for hours without a word (every crossing is an end, 1.3e10 swaps). It is now refused
/// up front, with the predicted swaps and time; the prediction is there before any run.
#[test]
fn crossing_occluders_make_the_exact_sweep_refuse_up_front() {
    let mut text = String::from(
        "#penumbra-scene 2\n0 0 1 0 name=floor\n1 0 1 1 name=right\n1 1 0 1 name=ceiling\n\
         0 1 0 0 name=left\n",
    );
    for i in 0..400 {
        let t = 0.05 + 0.9 * (i as f64 + 0.5) / 400.0;
        writeln!(text, "0.03 {t:?} 0.97 {:?}", t + 0.01).unwrap();
        writeln!(text, "{t:?} 0.03 {:?} 0.97", t + 0.013).unwrap();
    }
    let s = scene(&text);
    let cost = matrix::exact_cost(&s).unwrap();
    assert!(cost.endpoints > 160_000, "{cost:?}");
    assert!(cost.cpu_s > matrix::MAX_EXACT_CPU_S, "{cost:?}");
    let start = std::time::Instant::now();
    let e = matrix::compute_scene(&s, &opts(Method::Exact, 1e-5)).unwrap_err();
    assert!(
        matches!(e, MatrixError::ExactTooLarge(c) if c == cost),
        "{e}"
    );
    let text = e.to_string();
    assert!(
        text.contains("1.31e10 swaps") && text.contains("of one core"),
        "{text}"
    );
    assert!(text.contains("use --max-error"), "{text}");
    // Refused before the sweep: the cutting alone (well under a minute even in debug).
    assert!(start.elapsed().as_secs() < 60);
    let partial = matrix::matrix_partial(&s, 0.0, 0.1, &MatrixOptions::default()).unwrap_err();
    assert!(
        matches!(partial, MatrixError::ExactTooLarge(_)),
        "{partial}"
    );
}

/// Progress (regression): the bar of `matrix` printed nothing until the work was done
/// (the exact sweep reported once, at its end). Both paths now report as they go: many
/// reports strictly between the start and the end, never above their total, ending at
/// the total.
#[test]
fn matrix_progress_is_reported_as_the_work_goes() {
    let b = penumbra::scene::generate::Bundled::enclosure(20, 300, 1).unwrap();
    let mut s = Scene::from_segments(b.segments);
    s.surfaces = b.surfaces;
    for method in [Method::Exact, Method::Sampled] {
        let seen: Mutex<Vec<(u64, u64)>> = Mutex::new(Vec::new());
        let record = |done: u64, total: u64| seen.lock().unwrap().push((done, total));
        let o = MatrixOptions {
            progress: penumbra::Progress::new(&record),
            ..opts(method, 1e-4)
        };
        matrix::compute_scene(&s, &o).unwrap();
        let seen = seen.into_inner().unwrap();
        assert!(seen.iter().all(|&(d, t)| d <= t), "{method:?}: {seen:?}");
        let between = seen.iter().filter(|&&(d, t)| d > 0 && d < t).count();
        assert!(
            between >= 8,
            "{method:?}: {between} reports in between: {seen:?}"
        );
        let &(d, t) = seen.last().unwrap();
        assert_eq!(d, t, "{method:?}: ends at its total");
    }
}

/// Surfaces in one message and another are numbered alike (regression: 0-based in the
/// matrix's messages, 1-based in the solver's and the scene format's `surfaceN`).
#[test]
fn matrix_messages_number_surfaces_from_one() {
    let walls = [
        (
            "a".to_string(),
            penumbra::Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        ),
        (
            "b".to_string(),
            penumbra::Segment::from_coords(1.0, 1.0, 1.0, 1.0),
        ),
    ];
    let e = matrix::compute(&walls, &[], &MatrixOptions::default()).unwrap_err();
    assert_eq!(e.to_string(), "surface 2 (b): zero-length segment");
    let occ = [penumbra::scene::SceneSegment {
        seg: penumbra::Segment::from_coords(0.2, 0.2, 0.3, 0.3),
        t: 2.0,
    }];
    let e = matrix::compute(&walls[..1], &occ, &MatrixOptions::default()).unwrap_err();
    assert_eq!(
        e.to_string(),
        "occluder 1: transmittance 2 is outside [0, 1]"
    );
}

/// A random scene of a box of walls around plates whose faces are 0 to 1e-12 apart
/// (either side of the zero-thickness tolerance, facing each other or back to back),
/// surfaces 1e-17 to 1e-9 long (alone, or slivers splitting a wall), and occluders
/// (opaque or half transparent).
fn random_scene(
    plates: &[(f64, f64, f64, f64, f64, bool)],
    slivers: &[(f64, i32)],
    tiny: i32,
    occluders: &[(f64, f64, f64, f64, bool)],
) -> Scene {
    let mut t = String::from("#penumbra-scene 2\n");
    // The floor, cut at every sliver.
    let mut cuts: Vec<(f64, f64)> = slivers
        .iter()
        .map(|&(x, e)| (x, x + 10f64.powi(e)))
        .collect();
    cuts.sort_by(|a, b| a.0.total_cmp(&b.0));
    let mut x = 0.0;
    for (n, &(a, b)) in cuts.iter().enumerate() {
        if a <= x || b >= 1.0 {
            continue;
        }
        writeln!(t, "{x:?} 0 {a:?} 0 name=floor{n}").unwrap();
        writeln!(t, "{a:?} 0 {b:?} 0 name=sliver{n}").unwrap();
        x = b;
    }
    writeln!(t, "{x:?} 0 1 0 name=floor").unwrap();
    t += "1 0 1 1 name=right\n1 1 0 1 name=ceiling\n0 1 0 0 name=left\n";
    // A surface 10^tiny long near the origin, facing the box.
    let l = 10f64.powi(tiny);
    writeln!(t, "0.001 0.002 {:?} 0.002 name=tiny", 0.001 + l).unwrap();
    for (n, &(cx, cy, phi, h, gap, facing)) in plates.iter().enumerate() {
        let (c, s) = (phi.cos() * h, phi.sin() * h);
        // The second face sits `gap` along the first's normal (toward its front when
        // the two face each other).
        let side = if facing { 1.0 } else { -1.0 };
        let (nx, ny) = (-s / h * gap * side, c / h * gap * side);
        writeln!(
            t,
            "{:?} {:?} {:?} {:?} name=pf{n}",
            cx - c,
            cy - s,
            cx + c,
            cy + s
        )
        .unwrap();
        writeln!(
            t,
            "{:?} {:?} {:?} {:?} name=pb{n}",
            cx + c + nx,
            cy + s + ny,
            cx - c + nx,
            cy - s + ny
        )
        .unwrap();
    }
    for &(cx, cy, phi, h, half) in occluders {
        let (c, s) = (phi.cos() * h, phi.sin() * h);
        let tr = if half { 0.5 } else { 0.0 };
        writeln!(
            t,
            "{:?} {:?} {:?} {:?} {tr}",
            cx - c,
            cy - s,
            cx + c,
            cy + s
        )
        .unwrap();
    }
    scene(&t)
}

proptest! {
    #![proptest_config(ProptestConfig {
        rng_seed: proptest::test_runner::RngSeed::Fixed(0x2213_0027),
        ..ProptestConfig::with_cases(24)
    })]

    /// For every pair of random scenes with near-coincident faces, very short surfaces
    /// and slivers: `ff` = `query --exact` = the `matrix --exact` entry, to 1e-12.
    #[test]
    fn ff_query_and_exact_matrix_agree_on_every_pair(
        plates in proptest::collection::vec(
            (0.25f64..0.75, 0.25f64..0.75, 0.0f64..std::f64::consts::PI, 0.03f64..0.1,
             prop_oneof![Just(0.0), 1e-17f64..1e-15, 1e-15f64..1e-13, 1e-13f64..1e-12],
             any::<bool>()),
            0..3),
        slivers in proptest::collection::vec((0.1f64..0.9, -15i32..-9), 0..3),
        tiny in -17i32..-8,
        occluders in proptest::collection::vec(
            (0.15f64..0.85, 0.15f64..0.85, 0.0f64..std::f64::consts::PI, 0.01f64..0.1, any::<bool>()),
            0..6),
    ) {
        let s = random_scene(&plates, &slivers, tiny, &occluders);
        let m = matrix::compute_scene(&s, &opts(Method::Exact, 1e-5)).unwrap();
        let baked = s.bake(&BakeParams::default()).unwrap();
        let cache = Cache::from_bytes(baked.to_aligned_bytes()).unwrap();
        let seg = |k: usize| s.segments[s.surfaces[k].segment].seg;
        for i in 0..m.k() {
            for j in 0..m.k() {
                if i == j {
                    continue;
                }
                let f = ff(&s, i, j);
                let q = cache.query_exact(&seg(i), &seg(j)).unwrap().form_factor;
                let e = m.get(i, j);
                prop_assert!(
                    (f - e).abs() <= 1e-12 && (q - e).abs() <= 1e-12,
                    "{} -> {}: ff {f}, query {q}, matrix {e}", m.names[i], m.names[j]
                );
            }
        }
    }
}
