//! The exact form factor against independent truths (docs/design.md §2).

use crate::support;

use penumbra::geometry::{DVec2, Segment};
use penumbra::scene::SceneSegment;
use penumbra::visibility::{check_request, crossed_strings, form_factor, form_factor_with_stats};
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
    let f = form_factor(&s1, &s2, &[]).unwrap();
    assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-12, "{f}");
}

#[test]
fn closed_form_perpendicular_sharing_a_corner() {
    // S1 along x from the corner, S2 along y towards the corner: fronts face inward.
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(0.0, 1.0, 0.0, 0.0);
    let f = form_factor(&s1, &s2, &[]).unwrap();
    assert!((f - (1.0 - 2f64.sqrt() / 2.0)).abs() < 1e-12, "{f}");
}

#[test]
fn a_full_opaque_blocker_gives_exactly_zero() {
    let (s1, s2) = facing();
    let f = form_factor(&s1, &s2, &[opaque(seg(-10.0, 0.5, 10.0, 0.5))]).unwrap();
    assert_eq!(f, 0.0);
}

#[test]
fn a_full_semi_transparent_blocker_scales_by_its_transmittance() {
    let (s1, s2) = facing();
    let f0 = form_factor(&s1, &s2, &[]).unwrap();
    let one = [SceneSegment {
        seg: seg(-10.0, 0.5, 10.0, 0.5),
        t: 0.3,
    }];
    assert!((form_factor(&s1, &s2, &one).unwrap() - 0.3 * f0).abs() < 1e-12);
    let two = [
        one[0],
        SceneSegment {
            seg: seg(10.0, 0.7, -10.0, 0.7),
            t: 0.5,
        },
    ];
    assert!((form_factor(&s1, &s2, &two).unwrap() - 0.15 * f0).abs() < 1e-12);
    // t = 1 is no occluder at all.
    let clear = [SceneSegment {
        seg: seg(-10.0, 0.5, 10.0, 0.5),
        t: 1.0,
    }];
    assert!((form_factor(&s1, &s2, &clear).unwrap() - f0).abs() < 1e-15);
}

#[test]
fn query_segments_in_the_scene_are_not_occluders() {
    let (s1, s2) = facing();
    let f0 = form_factor(&s1, &s2, &[]).unwrap();
    let scene = [opaque(s1), opaque(s2.reversed())];
    assert!((form_factor(&s1, &s2, &scene).unwrap() - f0).abs() < 1e-15);
}

#[test]
fn s2_behind_s1_gives_zero() {
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    assert_eq!(
        form_factor(&s1, &seg(1.0, -1.0, 0.0, -1.0), &[]).unwrap(),
        0.0
    );
    // S2 facing away from S1.
    assert_eq!(
        form_factor(&s1, &seg(0.0, 1.0, 1.0, 1.0), &[]).unwrap(),
        0.0
    );
    // Collinear segments see nothing of each other.
    assert_eq!(
        form_factor(&s1, &seg(3.0, 0.0, 2.0, 0.0), &[]).unwrap(),
        0.0
    );
}

#[test]
fn partly_behind_is_clipped_like_crossed_strings_of_the_clipped_parts() {
    // S2 crosses the line of S1: only its part above y = 0 counts.
    let s1 = seg(0.0, 0.0, 1.0, 0.0);
    let s2 = seg(2.0, 1.0, 2.0, -1.0);
    let f = form_factor(&s1, &s2, &[]).unwrap();
    let f_clipped = form_factor(&s1, &seg(2.0, 1.0, 2.0, 0.0), &[]).unwrap();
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
                .map(|j| form_factor(&edges[i], &edges[j], &scene).unwrap())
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
        let (f, st) = form_factor_with_stats(&s1, &s2, &scene).unwrap();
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
        let f = form_factor(&s1, &s2, &scene).unwrap();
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
        let f = form_factor(&s1, &s2, scene).unwrap();
        let r = reference_form_factor(&s1, &s2, scene, 1e-12);
        assert!((f - r).abs() < 1e-9, "case {i}: exact {f} reference {r}");
    }
    // Collinear occluders in a row block like one segment.
    let split = [
        opaque(seg(0.1, 0.5, 0.3, 0.5)),
        opaque(seg(0.3, 0.5, 0.6, 0.5)),
    ];
    let whole = [opaque(seg(0.1, 0.5, 0.6, 0.5))];
    assert!(
        (form_factor(&s1, &s2, &split).unwrap() - form_factor(&s1, &s2, &whole).unwrap()).abs()
            < 1e-13
    );
    // An occluder along S1 changes nothing.
    let f0 = form_factor(&s1, &s2, &[]).unwrap();
    assert!((form_factor(&s1, &s2, &cases[2]).unwrap() - f0).abs() < 1e-14);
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
    let f = form_factor(&s1, &s2, &scene).unwrap();
    let r = reference_form_factor(&s1, &s2, &scene, 1e-12);
    assert!((f - r).abs() < 1e-9, "{f} vs {r}");
}

#[test]
fn huge_and_tiny_coordinates() {
    let (s1, s2) = (seg(0.0, 0.0, 1.0, 0.0), seg(1.3, 2.0, -0.2, 2.2));
    let scene = random_occluders(100, 7, true);
    let f = form_factor(&s1, &s2, &scene).unwrap();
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
        let g = form_factor(&map(&s1, k, off), &map(&s2, k, off), &sc).unwrap();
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
        let f = form_factor(&s1, &s2, &[]).unwrap();
        let c = crossed_strings(&s1, &s2);
        prop_assert!((f - c).abs() < 1e-12, "{} vs {}", f, c);
    }

    #[test]
    fn reciprocity_bounds_and_monotonicity(s1 in arb_seg(), s2 in arb_seg(), scene in arb_scene(), extra in arb_seg()) {
        let f12 = form_factor(&s1, &s2, &scene).unwrap();
        let f21 = form_factor(&s2, &s1, &scene).unwrap();
        prop_assert!((0.0..=1.0).contains(&f12) && (0.0..=1.0).contains(&f21));
        prop_assert!((s1.length() * f12 - s2.length() * f21).abs() < 1e-11 * (1.0 + s1.length() + s2.length()),
            "reciprocity {} vs {}", s1.length() * f12, s2.length() * f21);
        let mut more = scene.clone();
        more.push(SceneSegment { seg: extra, t: 0.0 });
        let g = form_factor(&s1, &s2, &more).unwrap();
        prop_assert!(g <= f12 + 1e-12, "adding an occluder raised F: {} -> {}", f12, g);
    }

}

proptest! {
    // The reference integral splits S1' at every endpoint pair: slower, so fewer cases.
    #![proptest_config(ProptestConfig { cases: 48, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    #[test]
    fn small_random_scenes_match_the_independent_integral(s1 in arb_seg(), s2 in arb_seg(), scene in arb_scene()) {
        let f = form_factor(&s1, &s2, &scene).unwrap();
        let r = reference_form_factor(&s1, &s2, &scene, 1e-12);
        prop_assert!((f - r).abs() < 1e-9, "{} vs {}", f, r);
    }
}

/// The point-to-segment limit of a differential emitter at `x` with unit tangent `t`:
/// `(sin φ2 − sin φ1) / 2`, φ measured from the normal, sin φ = (p − x)·t / |p − x|.
fn point_limit(x: DVec2, t: DVec2, s2: &Segment) -> f64 {
    let sin = |p: DVec2| {
        let d = p - x;
        d.dot(t) / d.x.hypot(d.y)
    };
    0.5 * (sin(s2.b) - sin(s2.a)).abs()
}

/// Crossed strings with each difference of lengths `|x−p| − |y−p|` written as
/// `(x−y)·(x+y−2p) / (|x−p| + |y−p|)`, paired at S2's ends: no cancellation when S1
/// is short. Written here from the formula, not from the library.
fn stable_crossed_strings(a1: DVec2, b1: DVec2, a2: DVec2, b2: DVec2) -> f64 {
    let len = |d: DVec2| d.x.hypot(d.y);
    let diff =
        |x: DVec2, y: DVec2, p: DVec2| (x - y).dot(x + y - p * 2.0) / (len(x - p) + len(y - p));
    (diff(a1, b1, a2) + diff(b1, a1, b2)) / (2.0 * len(b1 - a1))
}

/// Regression: |S1| = 1e-200 ... 5e-324 gave 1.0 (its length squared underflowed to 0)
/// and |S1| = 1e-10 ... 2e-11 lost five digits (0.353550615 for 0.353553391) to the
/// cancellation of sin b − sin a. At every scale the format admits the result must be
/// the limit point-to-segment form factor up to the O(|S1|) a finite emitter differs by.
#[test]
fn short_emitters_match_the_point_to_segment_limit_at_every_scale() {
    let lengths = [
        1e-3, 1e-5, 1e-8, 1e-10, 2e-11, 1e-13, 1e-20, 1e-50, 1e-100, 1e-150, 1e-200, 1e-250,
        1e-300, 1e-308, 1e-310, 1e-320, 5e-324,
    ];
    // Axis-aligned (the reproducer) and tilted, with S2 off to one side.
    let cases = [
        (DVec2::X, seg(1.0, 1.0, 0.0, 1.0)),
        (
            DVec2::new(0.4f64.cos(), 0.4f64.sin()),
            seg(2.0, 1.5, -0.5, 2.0),
        ),
    ];
    for (t, s2) in cases {
        for l in lengths {
            let d = t * l;
            if d.x == 0.0 && d.y == 0.0 {
                continue; // a tilted 5e-324 rounds to a point
            }
            let s1 = Segment::new(DVec2::ZERO, d);
            // A subnormal `t l` keeps few bits: the limit is that of the segment as
            // stored, whose tangent is read after an exact scaling to unit size (in two
            // steps: 2^1074 overflows).
            let e = -d.abs().max_element().log2().floor() as i32;
            let t = (d * 2f64.powi(e / 2) * 2f64.powi(e - e / 2)).normalize();
            let limit = point_limit(DVec2::ZERO, t, &s2);
            let f = form_factor(&s1, &s2, &[]).unwrap();
            // The point form factor is 1-Lipschitz along S1 at distance >= 1.
            let tol = 2.0 * s1.length() + 1e-14;
            assert!(
                (f - limit).abs() <= tol,
                "|S1| = {l:e}, tangent {t}: F = {f:.17}, limit {limit:.17}"
            );
            if l >= 1e-300 {
                let cs = stable_crossed_strings(s1.a, s1.b, s2.a, s2.b);
                assert!(
                    (f - cs).abs() <= 1e-13 * cs,
                    "|S1| = {l:e}: F = {f:.17}, strings {cs:.17}"
                );
            }
            let lib = crossed_strings(&s1, &s2);
            assert!(
                (lib - f).abs() <= 1e-13 * f,
                "|S1| = {l:e}: crossed_strings {lib:.17}, F {f:.17}"
            );
        }
    }
}

/// The reproducer of the short-emitter bug, occluded: `penumbra ff scenes/validation.scene
/// --s1 0,1e-300,0,0 --s2 3,-0.5,3,0.5` gave 1.0. Against the independent point form
/// factor at S1's midpoint for short S1, and the independent integral over S1 for longer.
#[test]
fn short_emitters_in_the_validation_scene_match_the_independent_point_form_factor() {
    let scene = penumbra::scene::generate::Bundled::validation().segments;
    let s2 = seg(3.0, -0.5, 3.0, 0.5);
    // The scene's own S1 lies on the line of these emitters, S2 is the receiver: neither
    // is an occluder (the library drops them the same way).
    let occ: Vec<SceneSegment> = scene
        .iter()
        .copied()
        .filter(|o| !(o.seg.a.x == 0.0 && o.seg.b.x == 0.0) && o.seg != s2)
        .collect();
    for l in [
        1e-6, 1e-8, 1e-10, 1e-12, 1e-15, 1e-30, 1e-100, 1e-200, 1e-300, 1e-310, 5e-324,
    ] {
        let s1 = seg(0.0, l, 0.0, 0.0);
        let f = form_factor(&s1, &s2, &scene).unwrap();
        let p = point_form_factor(DVec2::new(0.0, 0.5 * l), DVec2::new(0.0, -1.0), &s2, &occ);
        assert!(p > 0.06 && p < 0.07, "{p}");
        // 4 |S1|: the point form factor's slope is below 4 here unless a shadow edge
        // crosses S1, which the independent integral below covers for longer S1.
        assert!(
            (f - p).abs() <= 4.0 * l + 1e-12 * p,
            "|S1| = {l:e}: F = {f:.17}, point {p:.17}"
        );
    }
    // The independent integral is slow on 1100 occluders: one length, where shadow
    // edges do cross S1 (F differs from the midpoint's value by 1e-3 relative).
    let l = 1e-3;
    let s1 = seg(0.0, l, 0.0, 0.0);
    let f = form_factor(&s1, &s2, &scene).unwrap();
    let r = reference_form_factor(&s1, &s2, &scene, 1e-12);
    assert!(
        (f - r).abs() <= 1e-9 * r,
        "|S1| = {l:e}: F = {f:.17}, reference {r:.17}"
    );
}

/// A ratio of lengths no f64 frame can hold is refused (and the value is NaN, never a
/// number that looks right).
#[test]
fn a_request_beyond_f64_is_refused_not_answered_wrong() {
    let s1 = seg(0.0, 0.0, 5e-324, 0.0);
    let far = seg(1e90, 1e90, 0.0, 1e90);
    assert!(check_request(&s1, &far).is_err());
    assert!(form_factor(&s1, &far, &[]).is_err());
    assert!(crossed_strings(&s1, &far).is_nan());
    let msg = check_request(&s1, &far).unwrap_err().to_string();
    assert!(msg.contains("lengthen S1"), "{msg}");
    // Within range at the same |S1|: S2 at 1e60 is right.
    let near = seg(1e60, 1e60, 0.0, 1e60);
    assert!(check_request(&s1, &near).is_ok());
    let f = form_factor(&s1, &near, &[]).unwrap();
    assert!(
        (f - point_limit(DVec2::ZERO, DVec2::X, &near)).abs() < 1e-14,
        "{f}"
    );
}

/// A short emitter's request is scaled up before the sweep and its occluders clipped to
/// the neighbourhood of S1 and S2 (their far ends would overflow): a long occluder must
/// still block exactly what it blocks seen from S1.
#[test]
fn a_short_emitter_behind_long_occluders_matches_the_point_form_factor() {
    let s2 = seg(1.0, 1.0, -1.0, 1.0);
    let t = DVec2::X;
    let wall = |x0: f64, x1: f64| opaque(seg(x0, 0.5, x1, 0.5));
    let scenes = [
        vec![wall(-1e100, 1e100)],
        vec![wall(0.25, 1e100)],
        vec![wall(-1e100, -0.1), wall(0.2, 0.3)],
        vec![SceneSegment {
            seg: seg(-1e120, -1e119, 1e120, 1e119 + 1.0),
            t: 0.4,
        }],
    ];
    for l in [1e-300, 1e-320] {
        let s1 = seg(0.0, 0.0, l, 0.0);
        for scene in &scenes {
            let f = form_factor(&s1, &s2, scene).unwrap();
            let p = point_form_factor(DVec2::ZERO, t, &s2, scene);
            assert!(
                (f - p).abs() <= 1e-12 * p.max(1e-3),
                "|S1| = {l:e}, {scene:?}: F = {f:.17}, point {p:.17}"
            );
        }
    }
}

/// `printf '0.2 1 0.215 1.01 0.3\n' > o.scene; penumbra ff o.scene
/// --s1 0,0,1e-300,0 --s2 1,2,0,2` gave F = 1.0 (1e-17 was 2% off; from 1e-30 on, 1.0):
/// the kinetic sweep's local updates moved pieces of the distance in and out of a sum of
/// |S1|, and a semi-transparent piece's rounding did not cancel. Against the independent
/// point-to-segment value at S1's midpoint, at every scale down to 5e-324, through the
/// library entry and with an opaque occluder and a clear scene as controls.
#[test]
fn short_emitter_behind_a_semi_transparent_occluder_gave_one() {
    let s2 = seg(1.0, 2.0, 0.0, 2.0);
    for t in [0.3, 0.0, 0.999] {
        let occ = [SceneSegment {
            seg: seg(0.2, 1.0, 0.215, 1.01),
            t,
        }];
        let mut l = 1e-6;
        let mut lengths = vec![];
        while l > 1e-320 {
            lengths.push(l);
            l *= 1e-7;
        }
        lengths.extend([1e-17, 1e-30, 1e-300, 1e-310, 5e-324]);
        for l in lengths {
            let s1 = seg(0.0, 0.0, l, 0.0);
            let f = form_factor(&s1, &s2, &occ).unwrap();
            let p = point_form_factor(DVec2::new(0.5 * l, 0.0), DVec2::new(1.0, 0.0), &s2, &occ);
            // The point form factor's slope along S1 is below 2 here (distance >= 1).
            assert!(
                (f - p).abs() <= 2.0 * l + 1e-12 * p,
                "t = {t}, |S1| = {l:e}: F = {f:.17}, point {p:.17}"
            );
        }
    }
}

/// The library's form factor returned 0.0 for a NaN or zero-length S1
/// (and for the other degenerate requests below) instead of an error.
#[test]
fn form_factor_gave_zero_for_a_nan_or_zero_length_s1() {
    let (s1, s2) = facing();
    let inf = f64::INFINITY;
    let cases = [
        (
            seg(f64::NAN, 0.0, 1.0, 0.0),
            s2,
            "S1",
            "not a finite number",
        ),
        (seg(0.0, 0.0, inf, 0.0), s2, "S1", "not a finite number"),
        (seg(0.5, 0.0, 0.5, 0.0), s2, "S1", "zero length"),
        (
            s1,
            seg(1.0, 1.0, 1.0, f64::NAN),
            "S2",
            "not a finite number",
        ),
        (s1, seg(-inf, 1.0, 0.0, 1.0), "S2", "not a finite number"),
        (s1, seg(0.5, 1.0, 0.5, 1.0), "S2", "zero length"),
    ];
    for (a, b, which, what) in cases {
        let e = form_factor(&a, &b, &[]).unwrap_err();
        let msg = e.to_string();
        assert!(msg.starts_with(which) && msg.contains(what), "{msg}");
        assert_eq!(form_factor_with_stats(&a, &b, &[]).unwrap_err(), e);
        assert_eq!(check_request(&a, &b).unwrap_err(), e);
    }
}

/// `form_factor` skipped an occluder with a NaN coordinate (it answered for the scene
/// without it) and read a transmittance outside [0, 1] as opaque or transparent: each
/// is refused, naming the occluder and its field.
#[test]
fn form_factor_skipped_a_nan_occluder_instead_of_refusing_it() {
    let (s1, s2) = facing();
    let good = opaque(seg(0.2, 0.5, 0.8, 0.5));
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let bad = |x0, y0, x1, y1, t| SceneSegment {
        seg: seg(x0, y0, x1, y1),
        t,
    };
    let cases = [
        (
            bad(nan, 0.5, 0.8, 0.5, 0.0),
            "seg.a.x",
            "not a finite number",
        ),
        (
            bad(0.2, nan, 0.8, 0.5, 0.0),
            "seg.a.y",
            "not a finite number",
        ),
        (
            bad(0.2, 0.5, -inf, 0.5, 0.5),
            "seg.b.x",
            "not a finite number",
        ),
        (
            bad(0.2, 0.5, 0.8, inf, 1.0),
            "seg.b.y",
            "not a finite number",
        ),
        (bad(0.2, 0.5, 0.8, 0.5, nan), "t", "outside [0, 1]"),
        (bad(0.2, 0.5, 0.8, 0.5, -0.1), "t", "outside [0, 1]"),
        (bad(0.2, 0.5, 0.8, 0.5, 1.5), "t", "outside [0, 1]"),
        (bad(0.2, 0.5, 0.8, 0.5, -inf), "t", "outside [0, 1]"),
        // A coordinate and the transmittance both wrong: the coordinate is named.
        (
            bad(0.2, 0.5, nan, 0.5, 2.0),
            "seg.b.x",
            "not a finite number",
        ),
    ];
    for (o, field, what) in cases {
        let scene = [good, o];
        let e = form_factor(&s1, &s2, &scene).unwrap_err();
        let msg = e.to_string();
        assert!(
            msg.starts_with("occluder 1 ") && msg.contains(field) && msg.contains(what),
            "{msg}"
        );
        match e {
            penumbra::visibility::ExactError::Occluder {
                index, field: f, ..
            } => {
                assert_eq!((index, f), (1, field));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(form_factor_with_stats(&s1, &s2, &scene).unwrap_err(), e);
        assert_eq!(
            penumbra::visibility::check_occluders(&scene).unwrap_err(),
            e
        );
        // The umbrella error says the same.
        assert_eq!(penumbra::Error::from(e).to_string(), msg);
    }
    // The request itself is checked first.
    let scene = [bad(nan, 0.5, 0.8, 0.5, 0.0)];
    let e = form_factor(&seg(nan, 0.0, 1.0, 0.0), &s2, &scene).unwrap_err();
    assert!(e.to_string().starts_with("S1"), "{e}");
    // The ends of the range and a point (it blocks nothing) are accepted.
    let edge = [
        bad(0.2, 0.5, 0.8, 0.5, 1.0),
        bad(0.4, 0.5, 0.4, 0.5, 0.0),
        bad(-1e200, 0.5, -1e199, 0.5, 0.0),
    ];
    let f0 = form_factor(&s1, &s2, &[]).unwrap();
    assert_eq!(form_factor(&s1, &s2, &edge).unwrap(), f0);
    let half = [bad(0.2, 0.5, 0.8, 0.5, 0.0)];
    assert!(form_factor(&s1, &s2, &half).unwrap() < f0);
}
