//! The exact form factor against independent truths (DESIGN.md §2).

mod support;

use penumbra::exact::{crossed_strings, form_factor, form_factor_with_stats};
use penumbra::geometry::{DVec2, Segment};
use penumbra::scene::SceneSegment;
use proptest::prelude::*;
use support::*;

fn seg(x0: f64, y0: f64, x1: f64, y1: f64) -> Segment {
    Segment::from_coords(x0, y0, x1, y1)
}
fn opaque(s: Segment) -> SceneSegment {
    SceneSegment { seg: s, t: 0.0 }
}
/// S1 on y = 0 facing up, S2 on y = 1 facing down: both unit, facing.
fn facing() -> (Segment, Segment) {
    (seg(0.0, 0.0, 1.0, 0.0), seg(1.0, 1.0, 0.0, 1.0))
}

#[test]
fn closed_form_parallel_facing_unit_segments() {
    let (s1, s2) = facing();
    let f = form_factor(&s1, &s2, &[]);
    assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-12, "{f}");
}

#[test]
fn closed_form_perpendicular_sharing_a_corner() {
    // S1 along x from the corner, S2 along y towards the corner: fronts face inward.
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(0.0, 1.0, 0.0, 0.0);
    let f = form_factor(&s1, &s2, &[]);
    assert!((f - (1.0 - 2f64.sqrt() / 2.0)).abs() < 1e-12, "{f}");
}

#[test]
fn a_full_opaque_blocker_gives_exactly_zero() {
    let (s1, s2) = facing();
    let f = form_factor(&s1, &s2, &[opaque(seg(-10.0, 0.5, 10.0, 0.5))]);
    assert_eq!(f, 0.0);
}

#[test]
fn a_full_semi_transparent_blocker_scales_by_its_transmittance() {
    let (s1, s2) = facing();
    let f0 = form_factor(&s1, &s2, &[]);
    let one = [SceneSegment {
        seg: seg(-10.0, 0.5, 10.0, 0.5),
        t: 0.3,
    }];
    assert!((form_factor(&s1, &s2, &one) - 0.3 * f0).abs() < 1e-12);
    let two = [
        one[0],
        SceneSegment {
            seg: seg(10.0, 0.7, -10.0, 0.7),
            t: 0.5,
        },
    ];
    assert!((form_factor(&s1, &s2, &two) - 0.15 * f0).abs() < 1e-12);
    // t = 1 is no occluder at all.
    let clear = [SceneSegment {
        seg: seg(-10.0, 0.5, 10.0, 0.5),
        t: 1.0,
    }];
    assert!((form_factor(&s1, &s2, &clear) - f0).abs() < 1e-15);
}

#[test]
fn query_segments_in_the_scene_are_not_occluders() {
    let (s1, s2) = facing();
    let f0 = form_factor(&s1, &s2, &[]);
    let scene = [opaque(s1), opaque(s2.reversed())];
    assert!((form_factor(&s1, &s2, &scene) - f0).abs() < 1e-15);
}

#[test]
fn s2_behind_s1_gives_zero() {
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    assert_eq!(form_factor(&s1, &seg(1.0, -1.0, 0.0, -1.0), &[]), 0.0);
    // S2 facing away from S1.
    assert_eq!(form_factor(&s1, &seg(0.0, 1.0, 1.0, 1.0), &[]), 0.0);
    // Collinear segments see nothing of each other.
    assert_eq!(form_factor(&s1, &seg(3.0, 0.0, 2.0, 0.0), &[]), 0.0);
}

#[test]
fn partly_behind_is_clipped_like_crossed_strings_of_the_clipped_parts() {
    // S2 crosses the line of S1: only its part above y = 0 counts.
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(2.0, 1.0, 2.0, -1.0);
    let f = form_factor(&s1, &s2, &[]);
    let f_clipped = form_factor(&s1, &seg(2.0, 1.0, 2.0, 0.0), &[]);
    assert!((f - f_clipped).abs() < 1e-13);
    assert!((f - reference_form_factor(&s1, &s2, &[], 1e-12)).abs() < 1e-10);
}

#[test]
fn convex_polygon_edges_sum_to_one() {
    for k in [3usize, 4, 5, 7, 12] {
        let pts: Vec<DVec2> = (0..k)
            .map(|i| {
                let a = 2.0 * std::f64::consts::PI * i as f64 / k as f64 + 0.1;
                DVec2::new(a.cos() * 2.0, a.sin() * 1.3)
            })
            .collect();
        let edges: Vec<Segment> = (0..k)
            .map(|i| Segment::new(pts[i], pts[(i + 1) % k]))
            .collect();
        let scene: Vec<SceneSegment> = edges.iter().map(|e| opaque(*e)).collect();
        for i in 0..k {
            // The other edges of a convex polygon never hide one another from an edge,
            // so the scene (all edges) must not change anything.
            let sum: f64 = (0..k)
                .filter(|&j| j != i)
                .map(|j| form_factor(&edges[i], &edges[j], &scene))
                .sum();
            assert!((sum - 1.0).abs() < 1e-12, "k={k} edge {i}: {sum}");
        }
    }
}

#[test]
fn agrees_with_the_independent_integral_on_hundreds_of_occluders() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.3, 2.0, -0.2, 2.2));
    for (seed, n, transparent) in [(1u64, 200usize, false), (2, 300, true), (3, 400, false)] {
        let scene = random_occluders(n, seed, transparent);
        let (f, st) = form_factor_with_stats(&s1, &s2, &scene);
        let r = reference_form_factor(&s1, &s2, &scene, 1e-11);
        println!(
            "seed {seed}: n={n} exact {f:.15} reference {r:.15} diff {:.2e} {st:?}",
            (f - r).abs()
        );
        assert!(f > 0.0 && f < crossed_strings(&s1, &s2));
        assert!(
            (f - r).abs() < 1e-9,
            "seed {seed}: exact {f} vs reference {r}"
        );
    }
}

#[test]
fn agrees_with_monte_carlo_within_five_standard_errors() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.3, 2.0, -0.2, 2.2));
    for (seed, n) in [(11u64, 300usize), (12, 500)] {
        let scene = random_occluders(n, seed, true);
        let f = form_factor(&s1, &s2, &scene);
        let (mc, se) = monte_carlo(&s1, &s2, &scene, 400_000, seed);
        println!("seed {seed}: exact {f:.6} MC {mc:.6} ± {se:.1e}");
        assert!(se > 0.0 && se < 2e-3);
        assert!((f - mc).abs() < 5.0 * se, "exact {f} vs MC {mc} ± {se}");
    }
}

#[test]
fn occluder_touching_s1_or_s2_or_through_endpoints() {
    let (s1, s2) = facing();
    let cases = [
        // touching S1 with one end, reaching toward S2
        vec![opaque(seg(0.5, 0.0, 0.6, 0.4))],
        // touching S2
        vec![opaque(seg(0.3, 0.6, 0.4, 1.0))],
        // lying along S1 and along S2 (collinear, overlapping): not in between
        vec![
            opaque(seg(0.2, 0.0, 0.8, 0.0)),
            opaque(seg(0.9, 1.0, 0.1, 1.0)),
        ],
        // through the endpoints' lines: ends aligned with the corners
        vec![
            opaque(seg(0.0, 0.5, 0.5, 0.5)),
            opaque(seg(0.5, 0.25, 1.0, 0.75)),
        ],
        // crossing S1: the part behind it does nothing
        vec![opaque(seg(0.5, -0.5, 0.5, 0.5))],
        // several collinear occluders in a row, and one overlapping another
        vec![
            opaque(seg(0.1, 0.5, 0.3, 0.5)),
            opaque(seg(0.3, 0.5, 0.5, 0.5)),
            opaque(seg(0.4, 0.5, 0.6, 0.5)),
        ],
    ];
    for (i, scene) in cases.iter().enumerate() {
        let f = form_factor(&s1, &s2, scene);
        let r = reference_form_factor(&s1, &s2, scene, 1e-12);
        assert!((f - r).abs() < 1e-9, "case {i}: exact {f} reference {r}");
    }
    // Collinear occluders in a row block like one segment.
    let split = [
        opaque(seg(0.1, 0.5, 0.3, 0.5)),
        opaque(seg(0.3, 0.5, 0.6, 0.5)),
    ];
    let whole = [opaque(seg(0.1, 0.5, 0.6, 0.5))];
    assert!((form_factor(&s1, &s2, &split) - form_factor(&s1, &s2, &whole)).abs() < 1e-13);
    // An occluder along S1 changes nothing.
    let f0 = form_factor(&s1, &s2, &[]);
    assert!((form_factor(&s1, &s2, &cases[2]) - f0).abs() < 1e-14);
}

#[test]
fn shared_endpoint_with_an_occluder() {
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(0.0, 1.0, 0.0, 0.0);
    let scene = [
        opaque(seg(0.2, 0.1, 0.1, 0.3)),
        SceneSegment {
            seg: seg(0.5, 0.5, 0.05, 0.6),
            t: 0.4,
        },
    ];
    let f = form_factor(&s1, &s2, &scene);
    let r = reference_form_factor(&s1, &s2, &scene, 1e-12);
    assert!((f - r).abs() < 1e-9, "{f} vs {r}");
}

#[test]
fn huge_and_tiny_coordinates() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.3, 2.0, -0.2, 2.2));
    let scene = random_occluders(100, 7, true);
    let f = form_factor(&s1, &s2, &scene);
    let map = |s: &Segment, k: f64, off: DVec2| Segment::new(s.a * k + off, s.b * k + off);
    for (k, off, tol) in [
        (1e-150, DVec2::ZERO, 1e-12),
        (1e150, DVec2::ZERO, 1e-12),
        (1.0, DVec2::new(1e7, -3e7), 1e-7),
        (1e-3, DVec2::new(5e3, 5e3), 1e-7),
    ] {
        let sc: Vec<SceneSegment> = scene
            .iter()
            .map(|o| SceneSegment {
                seg: map(&o.seg, k, off),
                t: o.t,
            })
            .collect();
        let g = form_factor(&map(&s1, k, off), &map(&s2, k, off), &sc);
        assert!((f - g).abs() < tol, "scale {k} offset {off}: {f} vs {g}");
    }
}

fn arb_seg() -> impl Strategy<Value = Segment> {
    (-3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0, -3.0f64..3.0)
        .prop_filter("non-degenerate", |(a, b, c, d)| {
            (a - c).abs() + (b - d).abs() > 1e-3
        })
        .prop_map(|(a, b, c, d)| seg(a, b, c, d))
}

fn arb_scene() -> impl Strategy<Value = Vec<SceneSegment>> {
    prop::collection::vec(
        (arb_seg(), prop_oneof![Just(0.0f64), 0.0f64..1.0])
            .prop_map(|(s, t)| SceneSegment { seg: s, t }),
        0..25,
    )
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 200, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    #[test]
    fn unoccluded_matches_crossed_strings(s1 in arb_seg(), s2 in arb_seg()) {
        let f = form_factor(&s1, &s2, &[]);
        let c = crossed_strings(&s1, &s2);
        prop_assert!((f - c).abs() < 1e-12, "{} vs {}", f, c);
    }

    #[test]
    fn reciprocity_bounds_and_monotonicity(s1 in arb_seg(), s2 in arb_seg(), scene in arb_scene(), extra in arb_seg()) {
        let f12 = form_factor(&s1, &s2, &scene);
        let f21 = form_factor(&s2, &s1, &scene);
        prop_assert!((0.0..=1.0).contains(&f12) && (0.0..=1.0).contains(&f21));
        prop_assert!((s1.length() * f12 - s2.length() * f21).abs() < 1e-11 * (1.0 + s1.length() + s2.length()),
            "reciprocity {} vs {}", s1.length() * f12, s2.length() * f21);
        let mut more = scene.clone();
        more.push(SceneSegment { seg: extra, t: 0.0 });
        let g = form_factor(&s1, &s2, &more);
        prop_assert!(g <= f12 + 1e-12, "adding an occluder raised F: {} -> {}", f12, g);
    }

}

proptest! {
    // The reference integral splits S1' at every endpoint pair: slower, so fewer cases.
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    #[test]
    fn small_random_scenes_match_the_independent_integral(s1 in arb_seg(), s2 in arb_seg(), scene in arb_scene()) {
        let f = form_factor(&s1, &s2, &scene);
        let r = reference_form_factor(&s1, &s2, &scene, 1e-12);
        prop_assert!((f - r).abs() < 1e-9, "{} vs {}", f, r);
    }
}
