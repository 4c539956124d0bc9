//! Tests of the visibility internals: the kinetic sweep against the panel sweep and
//! against dense quadrature of the per-direction measure. The public form factor is
//! tested in tests/exact.rs.

use super::panel::integrate_exact;
use super::*;
use crate::geometry::DVec2;
use std::f64::consts::PI;

fn setup(s1: Segment, s2: Segment, occ: &[SceneSegment]) -> (Prepared, RequestPieces) {
    let prep = Prepared::new(&s1, &s2).unwrap();
    let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
    let pieces = RequestPieces::new(&prep, &bl);
    (prep, pieces)
}

/// The panel sweep's form factor, normalised and clamped like [`form_factor`].
fn panel_form_factor(s1: &Segment, s2: &Segment, occ: &[SceneSegment]) -> f64 {
    let prep = Prepared::new(s1, s2).unwrap();
    let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
    let (panel, _) = integrate_exact(&prep, &bl);
    (panel / (2.0 * prep.len1)).clamp(0.0, 1.0)
}

/// Composite 4-point Gauss–Legendre of `m(θ)` on `n` equal panels of [0, π]: a plain
/// reference, trusted where the panels' edges fall on the integrand's jumps.
fn integrate_plain(
    pieces: &RequestPieces,
    selected: Option<&[u32]>,
    boxes: &[CutBox],
    n: usize,
) -> f64 {
    const GAUSS_LEGENDRE_4: [(f64, f64); 4] = [
        (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
        (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
        (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    ];
    let mut sc = Scratch::default();
    let h = PI / n as f64;
    let mut total = 0.0;
    for k in 0..n {
        let c = (k as f64 + 0.5) * h;
        for (x, w) in GAUSS_LEGENDRE_4 {
            let theta = c + 0.5 * h * x;
            total += 0.5 * h * w * pieces.eval_profile(theta, selected, boxes, &mut sc, None).0;
        }
    }
    total
}

#[test]
fn facing_unit_segments() {
    let s1 = Segment::from_coords(1.0, 0.0, 0.0, 0.0); // front is -y... flip below
    let s1 = s1.reversed(); // (0,0)->(1,0): front +y
    let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0); // front -y
    let f = form_factor(&s1, &s2, &[]).unwrap();
    assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-13, "{f}");
    assert!((crossed_strings(&s1, &s2) - f).abs() < 1e-13);
}

#[test]
fn cross_is_antisymmetric_helper() {
    assert_eq!(crate::geometry::cross(DVec2::X, DVec2::Y), 1.0);
}

#[test]
fn empty_scene_is_crossed_strings() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
    let (prep, pieces) = setup(s1, s2, &[]);
    let (value, _) = pieces.integrate_kinetic(None, &[]);
    let f = value / (2.0 * prep.len1);
    assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-13, "{f}");
}

#[test]
fn one_occluder_the_kinetic_sweep_matches_the_panel_sweep() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
    let occ = [SceneSegment::opaque(Segment::from_coords(
        0.3, 0.4, 0.6, 0.55,
    ))];
    let (prep, pieces) = setup(s1, s2, &occ);
    let (value, _) = pieces.integrate_kinetic(None, &[]);
    let want = panel_form_factor(&s1, &s2, &occ);
    let f = value / (2.0 * prep.len1);
    assert!((f - want).abs() < 1e-12, "{f} vs {want}");
}

#[test]
fn boxes_kinetic_matches_dense_quadrature_even_with_unsorted_pieces() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let prep = Prepared::new(&s1, &s2).unwrap();
    let tau: Vec<f32> = (0..128)
        .map(|i| 0.3 + 0.4 * ((i as f32) * 0.1).sin().abs())
        .collect();
    let occ = crate::scene::generate::random_cloud(60, 3)
        .into_iter()
        .map(|s| SceneSegment {
            seg: Segment::new(
                s.seg.a * 0.5 + DVec2::new(0.0, 0.7),
                s.seg.b * 0.5 + DVec2::new(0.0, 0.7),
            ),
            t: 0.0,
        })
        .collect::<Vec<_>>();
    let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
    let pieces = RequestPieces::new(&prep, &bl);
    // Quadrature panels whose edges fall on the nearest-sample cells' edges, (i + ½)π/128.
    let n = 2 * 128 * 156;
    for nb in [1usize, 2, 3] {
        let boxes: Vec<CutBox> = (0..nb)
            .map(|k| {
                let o = DVec2::new(0.1 + 0.3 * k as f64, 1.0) - prep.origin;
                CutBox {
                    min: o,
                    max: o + DVec2::new(0.2, 0.15),
                    tau_bar: &tau,
                    nearest: true,
                }
            })
            .collect();
        // Pieces given out of order (a cut lists them leaf by leaf).
        let mut shuffled: Vec<u32> = (0..pieces.piece_count() as u32).rev().collect();
        shuffled.rotate_left(7);
        for selected in [Some(&[][..]), None, Some(&shuffled[..])] {
            let (k, _) = pieces.integrate_kinetic(selected, &boxes);
            let p = integrate_plain(&pieces, selected, &boxes, n);
            assert!(
                (k - p).abs() < 1e-7,
                "nb {nb} pieces {:?}: kinetic {k} plain {p}",
                selected.map(|p| p.len()),
            );
        }
    }
}

#[test]
fn kinetic_without_panels_matches_the_panel_sweep() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    for (n, seed, transparent) in [
        (0usize, 1u64, false),
        (60, 2, false),
        (200, 3, false),
        (150, 4, true),
    ] {
        let mut occ = crate::scene::generate::band_cloud(n.max(1), seed);
        if n == 0 {
            occ.clear();
        }
        if transparent {
            for (k, o) in occ.iter_mut().enumerate() {
                if k % 2 == 0 {
                    o.t = 0.4;
                }
            }
        }
        let (prep, pieces) = setup(s1, s2, &occ);
        let (v, _) = pieces.integrate_kinetic(None, &[]);
        let f = v / (2.0 * prep.len1);
        let want = form_factor(&s1, &s2, &occ).unwrap();
        assert!((f - want).abs() < 1e-12, "n {n}: {f} vs {want}");
        let panel = panel_form_factor(&s1, &s2, &occ);
        assert!((f - panel).abs() < 1e-12, "n {n}: {f} vs panel {panel}");
    }
}

/// Two exact integrators that share nothing but `Prepared`/`Blocker` and the closed
/// forms: the panel sweep (cut at every critical direction, blocked pieces decided from
/// the hit points) and the kinetic sweep over fixed piece ends that `form_factor` uses.
/// They must agree to rounding on opaque and semi-transparent scenes, with shared
/// endpoints and occluders crossing the lines of S1 and S2.
#[test]
fn panel_sweep_and_panel_free_sweep_agree() {
    use crate::scene::generate::Rng;
    let mut rng = Rng::new(77);
    for case in 0..40 {
        let s1 = Segment::from_coords(
            rng.range(-0.3, 0.3),
            rng.range(-0.2, 0.1),
            rng.range(0.7, 1.3),
            rng.range(-0.2, 0.1),
        );
        let s2 = Segment::from_coords(
            rng.range(0.7, 1.3),
            rng.range(0.9, 1.2),
            rng.range(-0.3, 0.3),
            rng.range(0.9, 1.2),
        );
        let mut occ = Vec::new();
        for k in 0..(10 + case * 3) {
            let c = DVec2::new(rng.range(-0.5, 1.5), rng.range(-0.3, 1.3));
            let d = DVec2::new(rng.range(-0.1, 0.1), rng.range(-0.1, 0.1));
            let t = if case % 3 == 0 && k % 2 == 0 {
                rng.range(0.1, 0.9)
            } else {
                0.0
            };
            occ.push(SceneSegment {
                seg: Segment::new(c - d, c + d),
                t,
            });
            if k % 5 == 0 {
                // A second segment sharing an endpoint.
                occ.push(SceneSegment::opaque(Segment::new(
                    c + d,
                    c + d + DVec2::new(0.05, -0.03),
                )));
            }
        }
        let f_panel = panel_form_factor(&s1, &s2, &occ);
        let f = form_factor(&s1, &s2, &occ).unwrap();
        assert!((f - f_panel).abs() < 1e-12, "case {case}: {f} vs {f_panel}");
    }
}

/// The beam helpers of the request (used by the query's Γ) agree with the panel sweep's
/// critical directions and frames they replace there.
#[test]
fn beam_directions_and_frames_match_the_panel_sweep() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.1);
    let s2 = Segment::from_coords(1.3, 2.0, -0.4, 1.7);
    let prep = Prepared::new(&s1, &s2).unwrap();
    let bounds = super::panel::critical_directions(&prep, &[]);
    assert_eq!(prep.beam_directions(), bounds);
    for k in 0..1000 {
        let theta = k as f64 * PI / 1000.0;
        assert_eq!(
            prep.has_beam(theta),
            super::panel::frame_exists(&prep, theta),
            "θ {theta}"
        );
    }
}
