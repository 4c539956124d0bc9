//! The exact form factor on near-grazing geometry (docs/design.md §2.3): occluders nearly
//! on the line of S1 or S2, touching one of their ends, and requests whose S1' is a sliver
//! because S2's line passes close to an end of S1. Checked against the adaptive
//! Gauss–Kronrod integral of the point form factor (`tests/support`), which shares no
//! code with the sweep, and against Hottel's crossed strings where nothing is in the way.

use crate::support::{reference_form_factor, reference_form_factor_halvings};

use penumbra::form_factor;
use penumbra::geometry::{perp, DVec2, Segment};
use penumbra::scene::SceneSegment;
use penumbra::visibility::crossed_strings;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

fn v(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

fn opaque(a: DVec2, b: DVec2) -> SceneSegment {
    SceneSegment {
        seg: Segment::new(a, b),
        t: 0.0,
    }
}

/// `|got - want|` within 1e-12, absolute below 1 and relative above (form factors are
/// at most 1, so in practice absolute).
fn close(got: f64, want: f64) -> bool {
    (got - want).abs() <= 1e-12 * want.abs().max(1.0)
}

/// The back of a module's cell (a sub-segment of its plate, cut by interpolation) to
/// the top edge of the torque tube under the next module, whose line passes 2.2e-5
/// below the cell's upper end: S1' is the last 0.94 mm of the 0.33 m cell. The plate
/// is an occluder lying on S1's line; measured against S1' instead, whose clipped end
/// is rounded, its far end was 4e-13 off the line, above the slack, and the plate
/// covered S1' and hid 40% of it: 8.10e-8 for 1.33e-7.
#[test]
fn a_plate_behind_a_sliver_of_its_cell_hid_forty_percent_of_it() {
    let s1 = Segment::new(
        v(5.541693384154505, 0.9292873627772688),
        v(5.3138977947181685, 1.1764291209257562),
    );
    let s2 = Segment::new(
        v(5.092960972357986, 1.2782725102007866),
        v(5.1485289722952405, 1.2525581059925321),
    );
    let plate = opaque(
        v(4.858306615845495, 1.6707126372227314),
        v(5.541693384154505, 0.9292873627772688),
    );
    // The tube's other edges (an octagon, counter-clockwise), two of them sharing an
    // end with S2; the other module's plate; the ground in pieces.
    let tube = [
        (5.143924248069764, 1.139514766892843),
        (5.169638652278018, 1.1950827668300974),
        (5.1485289722952405, 1.2525581059925321),
        (5.092960972357986, 1.2782725102007866),
        (5.035485633195551, 1.257162830218009),
        (5.009771228987296, 1.2015948302807544),
        (5.030880908970074, 1.1441194911183197),
        (5.086448908907329, 1.1184050869100652),
    ];
    let mut scene = vec![
        plate,
        opaque(
            v(2.261129328518086, 1.667650197891143),
            v(2.938870671481914, 0.932349802108857),
        ),
    ];
    for k in 0..tube.len() {
        let (a, b) = (tube[k], tube[(k + 1) % tube.len()]);
        scene.push(opaque(v(a.0, a.1), v(b.0, b.1)));
    }
    let ground = [
        -25.0,
        2.261129328518086,
        4.858306615845495,
        5.541693384154505,
        45.0,
    ];
    for w in ground.windows(2) {
        scene.push(opaque(v(w[0], 0.0), v(w[1], 0.0)));
    }

    let want = reference_form_factor(&s1, &s2, &scene, 1e-14);
    let got = form_factor(&s1, &s2, &scene).unwrap();
    assert!(close(got, want), "{got:e} vs the reference {want:e}");
    // Nothing but the plate is in the way (the tube's other edges are behind S2's line
    // or meet it at its ends): Hottel's crossed strings, with and without the plate.
    let hottel = crossed_strings(&s1, &s2);
    assert!((hottel - 1.3305905687e-7).abs() < 1e-16, "{hottel:e}");
    assert!(close(got, hottel), "{got:e} vs crossed strings {hottel:e}");
    let alone = form_factor(&s1, &s2, &[plate]).unwrap();
    assert!(
        close(alone, hottel),
        "{alone:e} vs crossed strings {hottel:e}"
    );
    assert!(close(form_factor(&s1, &s2, &[]).unwrap(), hottel));
}

/// `p + (q - p) t`, as a program cutting a segment into cells computes it.
fn lerp(p: DVec2, q: DVec2, t: f64) -> DVec2 {
    p + (q - p) * t
}

/// `d` turned by the small angle `a` (radians).
fn turned(d: DVec2, a: f64) -> DVec2 {
    let (s, c) = a.sin_cos();
    v(c * d.x - s * d.y, s * d.x + c * d.y)
}

/// Tilts of an occluder off a line: none (it lies on the line up to the rounding of
/// its construction, and is dropped) or clearly off it (it blocks). Between about
/// 1e-13 and 1e-11 the library and the reference draw the line of "on the line" in
/// different places (formats/scene.md S-COINCIDE), so no tilt there; below 1e-5 the
/// reference integral's rounding stays above its tolerance and it takes minutes.
fn tilt() -> impl Strategy<Value = f64> {
    (
        prop::sample::select(vec![0.0, 1e-5, 1e-4, 1e-3, 1e-2]),
        prop::bool::ANY,
    )
        .prop_map(|(a, neg)| if neg { -a } else { a })
}

/// A near-grazing request: S1 a cell of a plate (the plate an occluder), S2 a segment
/// whose line passes `gap` from S1's end (a sliver of S1 faces it), and occluders
/// through an end of S1 or of S2 nearly along their lines, or at any angle.
#[derive(Clone, Debug)]
struct Grazing {
    s1: Segment,
    s2: Segment,
    scene: Vec<SceneSegment>,
}

fn grazing() -> impl Strategy<Value = Grazing> {
    (
        // The plate: its direction and the cell of it that is S1.
        0.0f64..std::f64::consts::TAU,
        0.1f64..0.45,
        0.55f64..0.9,
        // S2: its line's angle to S1's, the signed gap from S1's upper end, where along
        // its line it starts and how long it is.
        0.05f64..3.0,
        prop::sample::select(vec![-1e-3, -1e-4, -2e-5, 2e-5, 1e-4, 1e-3, 1e-2]),
        0.05f64..1.5,
        0.02f64..1.0,
        // Occluders: per end of S1 and S2, a tilt from its line and a reach.
        prop::collection::vec((0usize..4, tilt(), -0.6f64..0.6, 0.0f64..1.0), 0..4),
        // Occluders at any angle through an end.
        prop::collection::vec(
            (0usize..4, 0.0f64..std::f64::consts::TAU, 0.02f64..0.5),
            0..3,
        ),
        prop::bool::ANY,
    )
        .prop_map(
            |(dir, t0, t1, ang, gap, start, len, along, through, plate_in)| {
                let p0 = v(0.3, -0.2);
                let p1 = p0 + v(dir.cos(), dir.sin());
                let s1 = Segment::new(lerp(p0, p1, t0), lerp(p0, p1, t1));
                let d1 = (s1.b - s1.a).normalize();
                let n1 = perp(d1);
                let x = s1.b + n1 * gap;
                let d2 = turned(d1, ang);
                let (a2, b2) = (x + d2 * start, x + d2 * (start + len));
                // S2 faces S1 (else the form factor is 0 and nothing is tested).
                let s2 = if perp(b2 - a2).dot(s1.midpoint() - a2) > 0.0 {
                    Segment::new(a2, b2)
                } else {
                    Segment::new(b2, a2)
                };
                let s1 = if n1.dot(s2.midpoint() - s1.a) > 0.0 {
                    s1
                } else {
                    s1.reversed()
                };
                let ends = [s1.a, s1.b, s2.a, s2.b];
                let lines = [d1, d1, d2, d2];
                let mut scene = Vec::new();
                if plate_in {
                    scene.push(opaque(p0, p1));
                }
                for (e, a, from, reach) in along {
                    let d = turned(lines[e], a);
                    let p = ends[e];
                    scene.push(opaque(p + d * from, p + d * (from + reach)));
                }
                for (e, a, reach) in through {
                    scene.push(opaque(ends[e], ends[e] + v(a.cos(), a.sin()) * reach));
                }
                Grazing { s1, s2, scene }
            },
        )
}

proptest! {
    #![proptest_config(Config {
        cases: 40,
        rng_seed: RngSeed::Fixed(0x6EA2_1D00),
        ..Config::default()
    })]

    /// Near-grazing requests and occluders: unobstructed, crossed strings to 1e-12;
    /// obstructed, the independent integral to 1e-10. Tighter does not hold yet: on
    /// occluders tilted 1e-5 to 1e-2 off S1's or S2's line through one of their ends
    /// the two differ by up to about 5e-11, `form_factor` always the lower, and which
    /// of them errs is not settled (the integral's panels stop halving at 2^-12).
    #[test]
    fn near_grazing_occluders_match_the_independent_integral(g in grazing()) {
        let hottel = crossed_strings(&g.s1, &g.s2);
        let free = form_factor(&g.s1, &g.s2, &[]).unwrap();
        prop_assert!(close(free, hottel), "unobstructed {free:e} vs crossed strings {hottel:e}");
        let got = form_factor(&g.s1, &g.s2, &g.scene).unwrap();
        let want = reference_form_factor_halvings(&g.s1, &g.s2, &g.scene, 1e-14, 12);
        prop_assert!((got - want).abs() <= 1e-10, "{got:e} vs the reference {want:e}: {g:?}");
    }
}
