//! Zero-thickness geometry (formats/scene.md, S-COINCIDE): two-sided plates (two
//! surfaces on one segment facing opposite ways) in every orientation and record order,
//! a surface's reversed twin, occluders lying on surfaces wholly or in part, collinear
//! overlapping segments. The truths: `visibility::form_factor` pair by pair (it drops
//! occluders on the line of S1 or S2), crossed strings where nothing is in between, the
//! same surface alone in the scene, and closure of closed enclosures.

use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions};
use penumbra::enclosure::radiosity::{solve_scene, SolveOptions};
use penumbra::query::{Criterion, QueryOptions, Target};
use penumbra::scene::{parse, Scene};
use penumbra::visibility::{crossed_strings, form_factor};
use penumbra::Segment;
use proptest::prelude::*;

fn exact() -> MatrixOptions<'static> {
    MatrixOptions {
        method: matrix::Method::Exact,
        ..Default::default()
    }
}

fn sampled(e: f64) -> MatrixOptions<'static> {
    MatrixOptions {
        max_error: Some(e),
        method: matrix::Method::Sampled,
        ..Default::default()
    }
}

fn scene(text: &str) -> Scene {
    parse(text.as_bytes(), "test.scene").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

const BOX: &str = "#penumbra-scene 2\nenclosure=1\n\
    0 0 1 0 name=floor emissivity=0.9\n\
    1 0 1 1 name=right emissivity=0.9\n\
    1 1 0 1 name=ceiling emissivity=0.9\n\
    0 1 0 0 name=left emissivity=0.9\n";

/// The unit box with a two-sided plate of half length `h` at angle `phi` through
/// (0.5, 0.5): face `front` runs a → b, face `back` b → a; `back_first` lists the back
/// face's record first.
fn plate_box(phi: f64, h: f64, back_first: bool) -> (String, Segment) {
    let (c, s) = (phi.cos() * h, phi.sin() * h);
    let seg = Segment::from_coords(0.5 - c, 0.5 - s, 0.5 + c, 0.5 + s);
    let line = |s: &Segment, name: &str| {
        format!(
            "{:?} {:?} {:?} {:?} name={name} emissivity=0.9\n",
            s.a.x, s.a.y, s.b.x, s.b.y
        )
    };
    let rev = Segment::new(seg.b, seg.a);
    let (f, b) = (line(&seg, "front"), line(&rev, "back"));
    let mut text = BOX.to_string();
    if back_first {
        text += &b;
        text += &f;
    } else {
        text += &f;
        text += &b;
    }
    (text, seg)
}

fn surface_seg(s: &Scene, name: &str) -> Segment {
    let f = s.surfaces.iter().find(|f| f.name == name).unwrap();
    s.segments[f.segment].seg
}

fn index(m: &Matrix, name: &str) -> usize {
    m.names.iter().position(|n| n == name).unwrap()
}

/// Every entry of `m` (of a scene without `combine=`) against the exact pair value,
/// within its own estimate plus `slack`. For the sampled matrix that is more than its
/// estimate is fitted for on cluttered enclosures (95% of the entries, docs/design.md
/// §5.2); on these scenes of few kinks per pair the estimate is mostly the bound on a
/// window hidden between two samples, and no entry of 15000 random plate boxes erred by
/// more than its estimate (`studies/plates_study.rs`).
fn agrees_with_ff_pair_by_pair(s: &Scene, m: &Matrix, slack: f64) {
    let k = m.k();
    let largest = m.max_error_estimate();
    for i in 0..k {
        for j in 0..k {
            let (si, sj) = (
                s.segments[s.surfaces[i].segment].seg,
                s.segments[s.surfaces[j].segment].seg,
            );
            let want = if i == j {
                0.0
            } else {
                form_factor(&si, &sj, &s.segments).unwrap()
            };
            let got = m.get(i, j);
            let allowed = m.error_estimate[i * k + j] + slack;
            assert!(
                m.error_estimate[i * k + j] <= largest,
                "the largest estimate is not the largest"
            );
            assert!(
                (got - want).abs() <= allowed,
                "F[{}][{}] = {got}, ff {want}, |diff| {:e} > {allowed:e}",
                m.names[i],
                m.names[j],
                (got - want).abs()
            );
        }
    }
}

fn rows_sum_to_one(m: &Matrix, slack: f64) {
    for i in 0..m.k() {
        let k = m.k();
        let est: f64 = m.error_estimate[i * k..(i + 1) * k].iter().sum();
        assert!(
            (m.row_sum(i) - 1.0).abs() <= est + slack,
            "row {} sums to {} (estimate {est:e})",
            m.names[i],
            m.row_sum(i)
        );
    }
}

const ANGLES: [f64; 6] = [0.0, 0.5 * std::f64::consts::PI, 0.3, 1.0, 2.5, 0.785];

/// S-PLATE: F = 0 between the faces, both ways, exact and sampled.
#[test]
fn plate_faces_never_see_each_other_in_any_orientation_or_record_order() {
    for phi in ANGLES {
        for back_first in [false, true] {
            let (text, _) = plate_box(phi, 0.25, back_first);
            let s = scene(&text);
            for opts in [exact(), sampled(1e-6)] {
                let m = matrix::compute_scene(&s, &opts).unwrap();
                let (f, b) = (index(&m, "front"), index(&m, "back"));
                assert_eq!(m.get(f, b), 0.0, "phi {phi} back_first {back_first}");
                assert_eq!(m.get(b, f), 0.0, "phi {phi} back_first {back_first}");
            }
        }
    }
}

/// S-PLATE, S-CLOSED: /// The measurement: a closed box with a plate inside summed to 0.66–0.92.
#[test]
fn closed_box_with_a_plate_rows_sum_to_one_exact_and_sampled() {
    for phi in ANGLES {
        for back_first in [false, true] {
            let s = scene(&plate_box(phi, 0.25, back_first).0);
            rows_sum_to_one(&matrix::compute_scene(&s, &exact()).unwrap(), 1e-12);
            rows_sum_to_one(&matrix::compute_scene(&s, &sampled(1e-6)).unwrap(), 1e-12);
        }
    }
}

/// S-PLATE: the matrix and `ff` agree pair by pair.
#[test]
fn plate_matrix_agrees_with_ff_pair_by_pair() {
    for phi in ANGLES {
        for back_first in [false, true] {
            let s = scene(&plate_box(phi, 0.25, back_first).0);
            agrees_with_ff_pair_by_pair(&s, &matrix::compute_scene(&s, &exact()).unwrap(), 1e-12);
            agrees_with_ff_pair_by_pair(
                &s,
                &matrix::compute_scene(&s, &sampled(1e-6)).unwrap(),
                1e-12,
            );
        }
    }
}

/// S-PLATE: /// Each face sees its own half-space as a lone one-sided surface there would: the
/// walls' view factors to a face equal those to the same surface without its twin.
#[test]
fn each_plate_face_is_seen_as_a_lone_surface_would_be() {
    for phi in ANGLES {
        for back_first in [false, true] {
            let (text, seg) = plate_box(phi, 0.25, back_first);
            let both = matrix::compute_scene(&scene(&text), &exact()).unwrap();
            for (name, s) in [("front", seg), ("back", Segment::new(seg.b, seg.a))] {
                let lone = format!(
                    "{BOX}{:?} {:?} {:?} {:?} name={name} emissivity=0.9\n",
                    s.a.x, s.a.y, s.b.x, s.b.y
                );
                let alone = matrix::compute_scene(&scene(&lone), &exact()).unwrap();
                let (i, j) = (index(&both, name), index(&alone, name));
                for w in ["floor", "right", "ceiling", "left"] {
                    let (wb, wa) = (index(&both, w), index(&alone, w));
                    let (x, y) = (both.get(wb, i), alone.get(wa, j));
                    assert!((x - y).abs() < 1e-13, "{w} -> {name} at {phi}: {x} vs {y}");
                    let (x, y) = (both.get(i, wb), alone.get(j, wa));
                    assert!((x - y).abs() < 1e-13, "{name} -> {w} at {phi}: {x} vs {y}");
                }
            }
        }
    }
}

/// Closed forms: a horizontal plate's down face sees the floor unobstructed, and the
/// floor's view of the ceiling is what is left of crossed strings... checked on the
/// face: F(floor → back) = crossed strings, F(floor → front) = 0 (its back is turned).
#[test]
fn horizontal_plate_front_does_not_see_its_own_back() {
    // The issue: a horizontal plate's front saw its own back with F = 0.5.
    let (text, seg) = plate_box(0.0, 0.25, false);
    let s = scene(&text);
    let m = matrix::compute_scene(&s, &exact()).unwrap();
    let (fl, f, b) = (index(&m, "floor"), index(&m, "front"), index(&m, "back"));
    assert_eq!(m.get(f, b), 0.0);
    assert_eq!(m.get(fl, f), 0.0);
    let cs = crossed_strings(&surface_seg(&s, "floor"), &Segment::new(seg.b, seg.a));
    assert!(
        (m.get(fl, b) - cs).abs() < 1e-13,
        "{} vs {cs}",
        m.get(fl, b)
    );
    assert!((m.row_sum(f) - 1.0).abs() < 1e-12);
}

/// S-PLATE (record order): /// The issue: listing the plate's records the other way round gave F = 1.0 between the
/// faces and no wall saw the plate.
#[test]
fn plate_records_in_reverse_order_are_seen_by_the_walls() {
    let (a, _) = plate_box(0.5 * std::f64::consts::PI, 0.25, false);
    let (b, _) = plate_box(0.5 * std::f64::consts::PI, 0.25, true);
    let (ma, mb) = (
        matrix::compute_scene(&scene(&a), &exact()).unwrap(),
        matrix::compute_scene(&scene(&b), &exact()).unwrap(),
    );
    for x in ["floor", "right", "ceiling", "left", "front", "back"] {
        for y in ["floor", "right", "ceiling", "left", "front", "back"] {
            let (p, q) = (
                ma.get(index(&ma, x), index(&ma, y)),
                mb.get(index(&mb, x), index(&mb, y)),
            );
            assert!((p - q).abs() < 1e-13, "{x} -> {y}: {p} vs {q}");
        }
    }
    // The plate is vertical: its front (a → b upward) faces west, the left wall.
    let left = index(&mb, "left");
    assert!(mb.get(left, index(&mb, "front")) > 0.3);
    assert_eq!(mb.get(index(&mb, "right"), index(&mb, "front")), 0.0);
}

/// S-ONSURFACE, S-TWIN, S-COINCIDE: /// The issue: an occluder lying on the floor hid it in half the directions (row 0.5).
#[test]
fn occluder_lying_on_a_surface_does_not_hide_it() {
    let ceiling = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
    let floor = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    for occ in [
        "0 0 1 0",     // the whole floor, same way
        "1 0 0 0",     // the floor's reversed twin, as an occluder
        "0.2 0 0.6 0", // a part of it
        "0.6 0 0.2 0 0.5",
    ] {
        let s = scene(&format!("{BOX}{occ}\n"));
        for opts in [exact(), sampled(1e-6)] {
            let m = matrix::compute_scene(&s, &opts).unwrap();
            let fl = index(&m, "floor");
            rows_sum_to_one(&m, 1e-12);
            let cs = crossed_strings(&floor, &ceiling);
            let got = m.get(fl, index(&m, "ceiling"));
            assert!(
                (got - cs).abs() <= m.error_estimate[fl * 4 + 2] + 1e-13,
                "{occ}: {got} vs {cs}"
            );
            agrees_with_ff_pair_by_pair(&s, &m, 1e-12);
        }
    }
}

/// S-TWIN: /// A surface's reversed twin as a surface: a plate lying on the floor, whose upper face
/// is the floor and whose lower face looks out of the box, at nothing.
#[test]
fn surface_with_its_reversed_twin_keeps_its_row() {
    let s = scene(&format!("{BOX}1 0 0 0 name=under emissivity=0.9\n"));
    let m = matrix::compute_scene(&s, &exact()).unwrap();
    let (fl, un) = (index(&m, "floor"), index(&m, "under"));
    assert!((m.row_sum(fl) - 1.0).abs() < 1e-12, "{}", m.row_sum(fl));
    assert_eq!(m.row_sum(un), 0.0);
    assert_eq!(m.get(fl, un), 0.0);
    agrees_with_ff_pair_by_pair(&s, &m, 1e-12);
}

/// S-OVERLAP, S-ONSURFACE: /// Collinear overlapping segments: surfaces on one line facing the same way each see
/// as if the other were not there; an occluder overlapping a surface in part hides
/// nothing from the surface's side where it lies on it, and blocks beyond its end.
#[test]
fn collinear_overlapping_segments_follow_the_pair_rule() {
    let text = "#penumbra-scene 2\n\
        0 0 1 0 name=a\n\
        0.5 0 1.5 0 name=b\n\
        -1 -1 3 -1 name=low\n\
        1.5 1 -0.5 1 name=top\n\
        0.8 0 2.5 0\n";
    let s = scene(text);
    for opts in [exact(), sampled(1e-6)] {
        let m = matrix::compute_scene(&s, &opts).unwrap();
        agrees_with_ff_pair_by_pair(&s, &m, 1e-12);
        let (a, b, top, low) = (
            index(&m, "a"),
            index(&m, "b"),
            index(&m, "top"),
            index(&m, "low"),
        );
        let e = |i: usize, j: usize| m.error_estimate[i * 4 + j] + 1e-13;
        for (x, name) in [(a, "a"), (b, "b")] {
            let cs = crossed_strings(&surface_seg(&s, "top"), &surface_seg(&s, name));
            assert!((m.get(top, x) - cs).abs() <= e(top, x), "{name}");
        }
        assert_eq!(m.get(a, b), 0.0);
        // `low` faces up at the line's underside: a, b and the occluder cover x in
        // [0, 2.5]; the top sees low only around them.
        assert!(
            m.get(top, low) < crossed_strings(&surface_seg(&s, "top"), &surface_seg(&s, "low"))
        );
    }
}

/// S-PLATE (in part): /// Two faces of a plate that overlap only in part: each sees its own half-space, the
/// other's back hides what lies behind it.
#[test]
fn offset_plate_faces_agree_with_ff() {
    let s = scene(&format!(
        "{BOX}0.2 0.5 0.8 0.5 name=up\n0.95 0.5 0.4 0.5 name=down\n0.3 0.3 0.3 0.7 0.4\n"
    ));
    for opts in [exact(), sampled(1e-6)] {
        let m = matrix::compute_scene(&s, &opts).unwrap();
        agrees_with_ff_pair_by_pair(&s, &m, 1e-12);
        assert_eq!(m.get(index(&m, "up"), index(&m, "down")), 0.0);
    }
}

/// S-COINCIDE for `query`: /// The query through a cache (exact and approximated) agrees with ff on a plate and on
/// an occluder lying on the floor.
#[test]
fn query_agrees_with_ff_on_plates_and_occluders_on_surfaces() {
    let (text, seg) = plate_box(0.3, 0.25, true);
    let mut with_occ = text.clone();
    with_occ += "0.1 0 0.7 0\n0.2 0.2 0.3 0.25 0.5\n";
    let s = scene(&with_occ);
    let b = s.bake(&BakeParams::default()).unwrap();
    let cache = Cache::from_bytes(b.to_aligned_bytes()).unwrap();
    let back = Segment::new(seg.b, seg.a);
    let floor = surface_seg(&s, "floor");
    let ceiling = surface_seg(&s, "ceiling");
    let left = surface_seg(&s, "left");
    let right = surface_seg(&s, "right");
    for (s1, s2) in [
        (seg, back),
        (back, seg),
        (floor, seg),
        (floor, back),
        (left, seg),
        (right, back),
        (seg, ceiling),
        (floor, ceiling),
    ] {
        let want = form_factor(&s1, &s2, &s.segments).unwrap();
        let e = cache.query_exact(&s1, &s2).unwrap();
        assert!(
            (e.form_factor - want).abs() < 1e-12,
            "{} vs {want}",
            e.form_factor
        );
        for opts in [
            QueryOptions {
                eps: 0.05,
                criterion: Criterion::Paper,
                target: None,
            },
            QueryOptions {
                target: Some(Target::Abs(1e-4)),
                ..Default::default()
            },
        ] {
            let a = cache.query(&s1, &s2, &opts).unwrap();
            assert!(
                (a.form_factor - want).abs() <= a.error_bound + 1e-12,
                "{} vs {want} (bound {})",
                a.form_factor,
                a.error_bound
            );
        }
    }
    assert_eq!(form_factor(&seg, &back, &s.segments).unwrap(), 0.0);
    assert_eq!(form_factor(&back, &seg, &s.segments).unwrap(), 0.0);
}

/// S-PLATE for `solve`: /// `solve` on a closed box with a plate: every emitted watt is absorbed by a surface.
#[test]
fn solve_on_a_closed_box_with_a_plate_balances_energy() {
    for back_first in [false, true] {
        let (text, _) = plate_box(1.0, 0.3, back_first);
        let text = text.replace(
            "name=floor emissivity=0.9",
            "name=floor emission=10 emissivity=0.9",
        );
        let s = scene(&text);
        let m = matrix::compute_scene(&s, &exact()).unwrap();
        let sol = solve_scene(&s, &m, &SolveOptions::default()).unwrap();
        let (e, a) = (sol.emitted(), sol.absorbed());
        assert!((e - a).abs() < 1e-9 * e, "emitted {e}, absorbed {a}");
    }
}

/// The sampled matrix of a box holding `plates` (centre, angle, half length; front face
/// first) and an occluder on the floor from x = 0 to `occ`, at `--max-error 1e-5`,
/// checked entry by entry against ff.
fn sampled_plates_agree_with_ff(plates: &[(f64, f64, f64, f64)], occ: (f64, f64)) {
    let mut text = BOX.to_string();
    for (n, &(x, y, phi, h)) in plates.iter().enumerate() {
        let (c, s) = (phi.cos() * h, phi.sin() * h);
        text += &format!(
            "{:?} {:?} {:?} {:?} name=f{n}\n",
            x - c,
            y - s,
            x + c,
            y + s
        );
        text += &format!(
            "{:?} {:?} {:?} {:?} name=b{n}\n",
            x + c,
            y + s,
            x - c,
            y - s
        );
    }
    text += &format!("{:?} 0.0 {:?} 0.0\n", occ.0, occ.1);
    let s = scene(&text);
    let m = matrix::compute_scene(&s, &sampled(1e-5)).unwrap();
    assert!(m.max_error_estimate() <= 1e-5);
    rows_sum_to_one(&m, 1e-11);
    agrees_with_ff_pair_by_pair(&s, &m, 1e-11);
}

/// Found by `random_plates_close_and_agree_with_ff` (shrunk case, 2026-12-16): two
/// plates and an occluder on the floor, where the sampled matrix at `--max-error 1e-5`
/// erred by 2.0e-5 on F[b0][ceiling] while its largest estimate was 8.8e-6: a window
/// through which the pair sees each other opened and closed between two samples, so
/// both samples, at both resolutions, held the same sinusoid and the statistics saw
/// nothing. The estimate now holds the bound on such a window (`matrix/integrate.rs`,
/// `add_hidden_window`).
#[test]
fn sampled_matrix_sees_a_window_hidden_between_two_samples() {
    sampled_plates_agree_with_ff(
        &[
            (
                0.47718946870940454,
                0.41295568389743686,
                2.7890256611615323,
                0.030413252051729917,
            ),
            (
                0.2765753586855103,
                0.57918164888928,
                1.17835654072455,
                0.06727196456290475,
            ),
        ],
        (0.0, 0.05),
    );
}

/// The same, found by the same proptest in CI (it was not seeded then; stop of
/// 2026-12-16): three plates, F[b2][f0] erred by 7.9e-6 against a largest estimate of
/// 4.0e-6 (within the target, not within the estimate).
#[test]
fn sampled_matrix_sees_a_hidden_window_past_a_third_plate() {
    sampled_plates_agree_with_ff(
        &[
            (
                0.7679094771396268,
                0.7154718769790224,
                2.592486484303191,
                0.06510122335073874,
            ),
            (
                0.6985636070643,
                0.7307101845426651,
                2.815842871429011,
                0.09537471266020674,
            ),
            (
                0.4239058103871889,
                0.2545320811809588,
                3.0746629899590565,
                0.023268762450318663,
            ),
        ],
        (0.0, 0.05),
    );
}

proptest! {
    #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::with_cases(64) })]

    /// S-PLATE, S-ONSURFACE, S-CLOSED:     /// Random plates (position, angle, length, record order) and a random occluder
    /// lying on a random wall: exact rows sum to 1 and every entry is ff's.
    #[test]
    fn random_plates_close_and_agree_with_ff(
        plates in proptest::collection::vec(
            (0.15f64..0.85, 0.15f64..0.85, 0.0f64..std::f64::consts::PI, 0.02f64..0.14, any::<bool>()),
            1..4),
        on_wall in 0usize..4,
        lo in 0.0f64..0.5,
        len in 0.05f64..0.5,
    ) {
        let mut text = BOX.to_string();
        for (n, &(x, y, phi, h, back_first)) in plates.iter().enumerate() {
            let (c, s) = (phi.cos() * h, phi.sin() * h);
            let f = format!("{:?} {:?} {:?} {:?} name=f{n}\n", x - c, y - s, x + c, y + s);
            let b = format!("{:?} {:?} {:?} {:?} name=b{n}\n", x + c, y + s, x - c, y - s);
            if back_first { text += &b; text += &f; } else { text += &f; text += &b; }
        }
        let corners = [(0.0, 0.0), (1.0, 0.0), (1.0, 1.0), (0.0, 1.0)];
        let (p, q) = (corners[on_wall], corners[(on_wall + 1) % 4]);
        let at = |t: f64| (p.0 + (q.0 - p.0) * t, p.1 + (q.1 - p.1) * t);
        let (a, b) = (at(lo), at(lo + len));
        text += &format!("{:?} {:?} {:?} {:?}\n", a.0, a.1, b.0, b.1);
        let s = scene(&text);
        // Plates that cross one another are fine; plates that touch the occluder's
        // wall are not generated (centres at least 0.15 from it, half length < 0.15).
        let m = matrix::compute_scene(&s, &exact()).unwrap();
        rows_sum_to_one(&m, 1e-11);
        agrees_with_ff_pair_by_pair(&s, &m, 1e-11);
        let m = matrix::compute_scene(&s, &sampled(1e-5)).unwrap();
        rows_sum_to_one(&m, 1e-11);
        agrees_with_ff_pair_by_pair(&s, &m, 1e-11);
    }
}

/// S-ONSURFACE (regression): /// The candidate grid lost segments along the scene's largest x or y (its last cell's
/// far side rounds below them), so an occluder lying on the right wall or the ceiling
/// was not seen to lie on it and hid it (right wall's row 0).
#[test]
fn occluder_on_the_scene_s_top_or_right_edge_lies_on_its_wall() {
    for occ in [
        "1 0 1 1",
        "1 0.2 1 0.5",
        "0 1 1 1",
        "0.7 1 0.2 1 0.5",
        "1 0 1 0.05",
    ] {
        let s = scene(&format!("{BOX}{occ}\n"));
        for opts in [exact(), sampled(1e-6)] {
            let m = matrix::compute_scene(&s, &opts).unwrap();
            rows_sum_to_one(&m, 1e-12);
            agrees_with_ff_pair_by_pair(&s, &m, 1e-12);
        }
    }
}

/// S-ONSURFACE: occluders lying on one another multiply their transmittances; two
/// half-transparent screens across the whole beam between two facing plates pass a
/// quarter of crossed strings.
#[test]
fn occluders_lying_on_one_another_multiply_their_transmittances() {
    let s = scene(
        "#penumbra-scene 2\n0 0 1 0 name=floor\n1 1 0 1 name=ceiling\n\
         -10 0.5 11 0.5 0.5\n11 0.5 -10 0.5 0.5\n",
    );
    let want = 0.25 * (2f64.sqrt() - 1.0);
    let ff = form_factor(
        &surface_seg(&s, "floor"),
        &surface_seg(&s, "ceiling"),
        &s.segments,
    )
    .unwrap();
    assert!((ff - want).abs() < 1e-13, "ff {ff} vs {want}");
    for opts in [exact(), sampled(1e-7)] {
        let m = matrix::compute_scene(&s, &opts).unwrap();
        assert!(
            (m.get(0, 1) - want).abs() <= m.error_estimate[1] + 1e-13,
            "{} vs {want}",
            m.get(0, 1)
        );
    }
}
