//! The exact form factor on near-grazing geometry (docs/design.md §2.3): occluders nearly
//! on the line of S1 or S2, touching one of their ends, and requests whose S1' is a sliver
//! because S2's line passes close to an end of S1. Checked against the adaptive
//! Gauss–Kronrod integral of the point form factor (`tests/support`), which shares no
//! code with the sweep, and against Hottel's crossed strings where nothing is in the way.

use crate::support::{reference_form_factor, reference_form_factor_halvings};

use penumbra::form_factor;
use penumbra::geometry::{cross, perp, DVec2, Segment};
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
/// reference integral takes minutes there: those are held to crossed strings by pieces.
fn tilt_from(tilts: Vec<f64>) -> impl Strategy<Value = f64> {
    (prop::sample::select(tilts), prop::bool::ANY).prop_map(|(a, neg)| if neg { -a } else { a })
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
    grazing_with(vec![0.0, 1e-5, 1e-4, 1e-3, 1e-2])
}

fn grazing_with(tilts: Vec<f64>) -> impl Strategy<Value = Grazing> {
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
        prop::collection::vec(
            (0usize..4, tilt_from(tilts), -0.6f64..0.6, 0.0f64..1.0),
            0..4,
        ),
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
    /// obstructed, crossed strings piece by piece to 1e-12 (measured: 6e-15 at most).
    /// The adaptive integral (`tests/support`) stays within 1e-10: it is up to 1.5e-11
    /// off on occluders tilted 1e-5 off S1's line through an end of S1, where its
    /// point form factor sees S2' from the first 1e-9 of S1' that nothing sees, and
    /// more halvings do not bring it closer (see the regression test below).
    #[test]
    fn near_grazing_occluders_match_the_independent_integral(g in grazing()) {
        let hottel = crossed_strings(&g.s1, &g.s2);
        let free = form_factor(&g.s1, &g.s2, &[]).unwrap();
        prop_assert!(close(free, hottel), "unobstructed {free:e} vs crossed strings {hottel:e}");
        let pieces_free = piecewise_crossed_strings(&g.s1, &g.s2, &[]);
        prop_assert!(close(pieces_free, hottel), "{pieces_free:e} vs crossed strings {hottel:e}");
        let got = form_factor(&g.s1, &g.s2, &g.scene).unwrap();
        let pieces = piecewise_crossed_strings(&g.s1, &g.s2, &g.scene);
        prop_assert!(close(got, pieces), "{got:e} vs crossed strings by pieces {pieces:e}: {g:?}");
        let want = reference_form_factor_halvings(&g.s1, &g.s2, &g.scene, 1e-14, 12);
        prop_assert!((want - pieces).abs() <= 1e-10, "the reference {want:e} vs {pieces:e}: {g:?}");
    }
}

/// `|x − q| − |y − q|` without cancellation.
fn dist_diff(x: DVec2, y: DVec2, q: DVec2) -> f64 {
    let den = (x - q).length() + (y - q).length();
    if den > 0.0 {
        (x - y).dot(x + y - q * 2.0) / den
    } else {
        0.0
    }
}

/// Neumaier's compensated sum.
#[derive(Default)]
struct Sum {
    s: f64,
    c: f64,
}

impl Sum {
    fn add(&mut self, x: f64) {
        let t = self.s + x;
        self.c += if self.s.abs() >= x.abs() {
            (self.s - t) + x
        } else {
            (x - t) + self.s
        };
        self.s = t;
    }
    fn value(&self) -> f64 {
        self.s + self.c
    }
}

/// A third truth for opaque occluders, with no quadrature: crossed strings piece by
/// piece. Seen from a point x of S1', every edge of a visible part of S2' is a fixed
/// point q (an end of S2', an occluder's end, or where an occluder's line crosses
/// S2's), and the point form factor is ½ Σ ±sin φ_q(x) with sin φ_q(x) = (q − x)·t1 /
/// |q − x|, whose integral along S1 is |q − x0| − |q − x1| (Hottel's strings). Which
/// fixed points bound the visible parts changes only where x crosses a line through
/// two of them, so S1' is cut at every such crossing and each piece is summed in
/// closed form: the reference integral's quadrature, whose panels cannot resolve a
/// fixed point 1e-9 off S1's line (sin φ_q turns from −1 to 1 within 1e-9 of x), is
/// not involved.
fn piecewise_crossed_strings(s1: &Segment, s2: &Segment, scene: &[SceneSegment]) -> f64 {
    use crate::support::clip;
    let (Some(c1), Some(c2)) = (clip(s1, s2), clip(s2, s1)) else {
        return 0.0;
    };
    let same = |x: &Segment, y: &Segment| (x.a == y.a && x.b == y.b) || (x.a == y.b && x.b == y.a);
    // The reference integral's rule for an occluder on S1's or S2's line.
    let on_line = |o: &Segment, l: &Segment| {
        let d = (l.b - l.a).normalize();
        cross(d, o.a - l.a).abs() < 1e-12 && cross(d, o.b - l.a).abs() < 1e-12
    };
    let occ: Vec<Segment> = scene
        .iter()
        .filter(|o| {
            !same(&o.seg, s1) && !same(&o.seg, s2) && !on_line(&o.seg, s1) && !on_line(&o.seg, s2)
        })
        .map(|o| {
            assert_eq!(o.t, 0.0, "piecewise crossed strings: opaque occluders only");
            o.seg
        })
        .collect();
    let (a2, b2) = (c2.a, c2.b);
    let e2 = b2 - a2;
    // Where each occluder's line crosses S2's.
    let on_s2: Vec<Option<DVec2>> = occ
        .iter()
        .map(|o| {
            let d = o.b - o.a;
            let den = cross(e2, d);
            (den != 0.0).then(|| a2 + e2 * (cross(o.a - a2, d) / den))
        })
        .collect();
    let mut fixed = vec![a2, b2];
    for (o, c) in occ.iter().zip(&on_s2) {
        fixed.extend([o.a, o.b]);
        fixed.extend(c.iter().copied());
    }
    let d1 = c1.b - c1.a;
    let mut cuts = vec![0.0, 1.0];
    for i in 0..fixed.len() {
        for j in i + 1..fixed.len() {
            let e = fixed[j] - fixed[i];
            let den = cross(d1, e);
            if den != 0.0 {
                let u = cross(fixed[i] - c1.a, e) / den;
                if u > 0.0 && u < 1.0 {
                    cuts.push(u);
                }
            }
        }
    }
    cuts.sort_by(|a, b| a.total_cmp(b));
    cuts.dedup();
    let t1 = (s1.b - s1.a).normalize();
    let sin_phi = |q: DVec2, x: DVec2| (q - x).dot(t1) / (q - x).length();
    let mid1 = c1.a + d1 * 0.5;
    let sigma = (sin_phi(b2, mid1) - sin_phi(a2, mid1)).signum();
    let mut total = Sum::default();
    for w in cuts.windows(2) {
        let (x0, x1) = (c1.a + d1 * w[0], c1.a + d1 * w[1]);
        let x = c1.a + d1 * (0.5 * (w[0] + w[1]));
        // S2's parameter of the point where the line from x through q meets S2.
        let proj = |q: DVec2| {
            let d = q - x;
            cross(x - a2, d) / cross(e2, d)
        };
        let mut shadows: Vec<((f64, DVec2), (f64, DVec2))> = Vec::new();
        for (o, c) in occ.iter().zip(&on_s2) {
            // Clip to the triangle (x, a2, b2), noting which edge cut each end: the
            // ray to a2, S2's line (the end is then `c`), the ray to b2.
            let tri = [x, a2, b2];
            let area = cross(a2 - x, b2 - x);
            let (mut t0, mut t1p) = ((0.0f64, None), (1.0f64, None));
            let mut out = false;
            for k in 0..3 {
                let (p0, p1) = (tri[k], tri[(k + 1) % 3]);
                let f = |p: DVec2| cross(p1 - p0, p - p0) * area.signum();
                let (fa, fb) = (f(o.a), f(o.b));
                if fa < 0.0 && fb < 0.0 {
                    out = true;
                    break;
                }
                if fa < 0.0 {
                    let t = fa / (fa - fb);
                    if t > t0.0 {
                        t0 = (t, Some(k));
                    }
                } else if fb < 0.0 {
                    let t = fa / (fa - fb);
                    if t < t1p.0 {
                        t1p = (t, Some(k));
                    }
                }
            }
            if out || t0.0 >= t1p.0 {
                continue;
            }
            let end = |(_, k): (f64, Option<usize>), own: DVec2| match k {
                None => Some((proj(own), own)),
                Some(0) => Some((0.0, a2)),
                Some(1) => c.map(|c| (proj(c), c)),
                _ => Some((1.0, b2)),
            };
            let (Some(pa), Some(pb)) = (end(t0, o.a), end(t1p, o.b)) else {
                continue;
            };
            let (lo, hi) = if pa.0 <= pb.0 { (pa, pb) } else { (pb, pa) };
            if hi.0 > lo.0 {
                shadows.push((lo, hi));
            }
        }
        shadows.sort_by(|p, q| p.0 .0.total_cmp(&q.0 .0));
        let mut add_gap = |lo: DVec2, hi: DVec2| {
            total.add(0.5 * sigma * dist_diff(x0, x1, hi));
            total.add(-0.5 * sigma * dist_diff(x0, x1, lo));
        };
        let mut cur = (0.0, a2);
        for (lo, hi) in shadows {
            if lo.0 > cur.0 {
                add_gap(cur.1, lo.1);
            }
            if hi.0 > cur.0 {
                cur = hi;
            }
        }
        if cur.0 < 1.0 {
            add_gap(cur.1, b2);
        }
    }
    total.value() / s1.length()
}

proptest! {
    #![proptest_config(Config {
        cases: 100,
        rng_seed: RngSeed::Fixed(0x6EA2_1D01),
        ..Config::default()
    })]

    /// Occluders 1e-9 to 1e-6 off S1's or S2's line through one of their ends: the
    /// form factor is then ill-conditioned in the occluders' coordinates (where such
    /// an occluder crosses the other line is fixed to about ε / tilt along it), and
    /// moving one coordinate by one ulp moves it by up to 2e-8 (measured), for the
    /// library as for crossed strings by pieces. So the two agree to 1e-12, or else
    /// the ranges their answers take when one occluder coordinate moves by one ulp
    /// overlap (measured: every difference above 1e-12, up to 3.5e-9, is within them).
    #[test]
    fn occluders_a_billionth_off_a_line_are_exact_to_an_ulp_of_their_ends(
        g in grazing_with(vec![0.0, 1e-9, 1e-8, 1e-7, 1e-6, 1e-3])
    ) {
        let got = form_factor(&g.s1, &g.s2, &g.scene).unwrap();
        let pieces = piecewise_crossed_strings(&g.s1, &g.s2, &g.scene);
        if !close(got, pieces) {
            let (mut lib, mut ours) = ((got, got), (pieces, pieces));
            for k in 0..g.scene.len() {
                for m in 0..8 {
                    let mut moved = g.scene.clone();
                    let o = &mut moved[k].seg;
                    let p = if m < 4 { &mut o.a } else { &mut o.b };
                    let c = if m % 4 < 2 { &mut p.x } else { &mut p.y };
                    *c = if m % 2 == 0 { c.next_up() } else { c.next_down() };
                    let f = form_factor(&g.s1, &g.s2, &moved).unwrap();
                    let q = piecewise_crossed_strings(&g.s1, &g.s2, &moved);
                    lib = (lib.0.min(f), lib.1.max(f));
                    ours = (ours.0.min(q), ours.1.max(q));
                }
            }
            prop_assert!(
                lib.0 <= ours.1 + 1e-12 && ours.0 <= lib.1 + 1e-12,
                "{got:e} (one ulp: {lib:?}) vs crossed strings by pieces {pieces:e} (one ulp: {ours:?}): {g:?}"
            );
        }
    }
}

/// The case of the widest difference between the library and the adaptive integral
/// (1.47e-11): an occluder 1e-5 off S1's line through its lower end, another through
/// the same end across S1, a third 2e-5 in front of S2 along it, and S1's plate. Both
/// the sweep and crossed strings by pieces find S2' hidden from all of S1'; the
/// integral's point form factor sees 15% of S2' from S1's end and some of it for the
/// first 5e-9 of S1' (the occluders through that end meet its triangle clip at a
/// vertex, where rounding decides), and its panels halved 12 or 15 times give the
/// same 1.5e-11: the difference is the reference's point visibility, not the sweep's
/// and not its quadrature.
#[test]
fn the_reference_integral_saw_past_occluders_through_the_end_of_s1() {
    let s1 = Segment::new(
        v(0.43421037158042464, -0.13227086770815735),
        v(1.001297170643794, 0.1539089288488072),
    );
    let s2 = Segment::new(
        v(0.2064465465699481, 0.003956869547235731),
        v(-0.15737801175428556, -0.06468918142427788),
    );
    let scene = vec![
        opaque(v(0.3, -0.2), v(1.1927608432248689, 0.250530883297051)),
        opaque(
            v(0.000248370933061709, -0.034932070315507616),
            v(-0.4159694893976576, -0.11350674102835663),
        ),
        opaque(
            v(0.28451111119931827, -0.20781833077319994),
            v(1.0532181865361272, 0.18011858510734133),
        ),
        opaque(
            v(0.43421037158042464, -0.13227086770815735),
            v(0.5660140304383092, -0.12384172619151196),
        ),
    ];
    let got = form_factor(&s1, &s2, &scene).unwrap();
    let pieces = piecewise_crossed_strings(&s1, &s2, &scene);
    assert!(
        got.abs() <= 1e-15 && pieces.abs() <= 1e-15,
        "{got:e}, {pieces:e}"
    );
    // Without any one of them, the two agree too.
    for k in 0..scene.len() {
        let rest: Vec<_> = (0..scene.len())
            .filter(|&i| i != k)
            .map(|i| scene[i])
            .collect();
        let f = form_factor(&s1, &s2, &rest).unwrap();
        let p = piecewise_crossed_strings(&s1, &s2, &rest);
        assert!(close(f, p), "without occluder {k}: {f:e} vs {p:e}");
    }
    let coarse = reference_form_factor_halvings(&s1, &s2, &scene, 1e-14, 12);
    let fine = reference_form_factor_halvings(&s1, &s2, &scene, 1e-14, 15);
    assert!(coarse > 1e-11 && fine > 1e-11, "{coarse:e}, {fine:e}");
    assert!((coarse - fine).abs() < 0.1 * coarse, "{coarse:e}, {fine:e}");
}
