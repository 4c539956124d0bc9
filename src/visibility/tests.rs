//! Tests of the visibility internals: the kinetic sweep against the panel sweep and
//! against dense quadrature of the per-direction measure. The public form factor is
//! tested in tests/api/exact.rs.

use super::panel::integrate_exact;
use super::*;
use crate::geometry::DVec2;
use std::f64::consts::PI;

fn setup(s1: Segment, s2: Segment, occ: &[SceneSegment]) -> (Prepared, RequestPieces) {
    request_for_tests(s1, s2, occ)
}

/// The plain kinetic sweep of the pieces `selected` (all if `None`) and `boxes`.
fn plain(
    pieces: &RequestPieces,
    selected: Option<&[u32]>,
    boxes: &[CutBox],
) -> (f64, kinetic::SweepStats) {
    let cut = CutRef {
        pieces: selected,
        boxes,
    };
    pieces.integrate(cut, Sweep::Plain, None)
}

/// [`plain`] over the θ-windows `windows` only.
fn plain_over(
    pieces: &RequestPieces,
    selected: Option<&[u32]>,
    boxes: &[CutBox],
    windows: &[(f64, f64)],
) -> f64 {
    let cut = CutRef {
        pieces: selected,
        boxes,
    };
    pieces.integrate(cut, Sweep::Plain, Some(windows)).0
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
    let (value, _) = plain(&pieces, None, &[]);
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
    let (value, _) = plain(&pieces, None, &[]);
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
            let (k, _) = plain(&pieces, selected, &boxes);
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
        let (v, _) = plain(&pieces, None, &[]);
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

// ---- the visible sweep (burial/) -------------------------------------

/// The three integrals of `occ`: the visible sweep (burial forced on every stretch, so
/// that it is what is tested), the plain kinetic sweep and the panel sweep; with the
/// visible sweep's counters.
fn three_sweeps(
    s1: Segment,
    s2: Segment,
    occ: &[SceneSegment],
) -> (f64, f64, f64, kinetic::SweepStats) {
    let (prep, pieces) = setup(s1, s2, occ);
    let (vis, st) = pieces.integrate(CutRef::EXACT, Sweep::Burial, None);
    let (kin, _) = plain(&pieces, None, &[]);
    let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
    let (pan, _) = integrate_exact(&prep, &bl);
    (vis, kin, pan, st)
}

/// Visible = kinetic = panel to `tol` relative (of the largest), with no fallback.
fn assert_three_agree(what: &str, s1: Segment, s2: Segment, occ: &[SceneSegment], tol: f64) {
    let st = assert_three_agree_maybe_plain(what, s1, s2, occ, tol);
    assert_eq!(
        st.fallbacks, 0,
        "{what}: the burial broke an invariant, {st:?}"
    );
}

/// Visible = kinetic = panel to `tol` relative, stretches that fell back to the plain
/// sweep allowed (degenerate scenes: see `Burial::broken`); the counters.
fn assert_three_agree_maybe_plain(
    what: &str,
    s1: Segment,
    s2: Segment,
    occ: &[SceneSegment],
    tol: f64,
) -> kinetic::SweepStats {
    let (vis, kin, pan, st) = three_sweeps(s1, s2, occ);
    let scale = vis.abs().max(kin.abs()).max(pan.abs()).max(1e-300);
    assert!(
        (vis - kin).abs() <= tol * scale && (vis - pan).abs() <= tol * scale,
        "{what}: visible {vis:e}, kinetic {kin:e}, panel {pan:e}, {st:?}"
    );
    println!("{what}: {st:?}");
    st
}

/// `n` segments of length `len`, centres uniform in `[x0, x1] × [y0, y1]`, directions
/// uniform, transmittance `t`.
fn cloud(n: usize, seed: u64, lo: DVec2, hi: DVec2, len: f64, t: f64) -> Vec<SceneSegment> {
    let mut rng = crate::rng::Rng::new(seed);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.range(lo.x, hi.x), rng.range(lo.y, hi.y));
            let a = rng.range(0.0, PI);
            let d = DVec2::new(a.cos(), a.sin()) * (0.5 * len);
            SceneSegment {
                seg: Segment::new(c - d, c + d),
                t,
            }
        })
        .collect()
}

/// The long strip (`penumbra scene strip`), `len` long and 1 wide, with `n` occluders of 0.01.
fn strip(len: f64, n: usize, seed: u64) -> (Segment, Segment, Vec<SceneSegment>) {
    let s1 = Segment::from_coords(0.0, 0.0, len, 0.0);
    let s2 = Segment::from_coords(len, 1.0, 0.0, 1.0);
    let occ = cloud(
        n,
        seed,
        DVec2::new(0.0, 0.1),
        DVec2::new(len, 0.9),
        0.01,
        0.0,
    );
    (s1, s2, occ)
}

#[test]
fn visible_sweep_equals_kinetic_and_panel_on_band_clouds() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    for (n, seed) in [
        (1usize, 1u64),
        (5, 2),
        (20, 3),
        (60, 4),
        (200, 5),
        (1000, 1),
    ] {
        let occ = crate::scene::generate::band_cloud(n, seed);
        assert_three_agree(&format!("band {n}"), s1, s2, &occ, 1e-12);
    }
}

#[test]
fn visible_sweep_equals_kinetic_and_panel_on_a_long_strip_and_buries_most_ends() {
    let (s1, s2, occ) = strip(100.0, 800, 13);
    let (vis, kin, pan, st) = three_sweeps(s1, s2, &occ);
    let scale = vis.abs().max(1e-300);
    assert!(
        (vis - kin).abs() <= 1e-12 * scale,
        "{vis:e} vs kinetic {kin:e}"
    );
    assert!(
        (vis - pan).abs() <= 1e-12 * scale,
        "{vis:e} vs panel {pan:e}"
    );
    assert_eq!(st.fallbacks, 0, "{st:?}");
    let (_, pieces) = setup(s1, s2, &occ);
    let (_, ks) = plain(&pieces, None, &[]);
    // The point of the sweep: far fewer events than the plain sweep's swaps.
    assert!(st.swaps + st.hidden_events() < ks.swaps, "{st:?} vs {ks:?}");
}

#[test]
fn visible_sweep_equals_kinetic_and_panel_on_semi_transparent_and_mixed_clouds() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let (lo, hi) = (DVec2::new(-0.5, 0.3), DVec2::new(1.5, 1.7));
    for seed in 1..6u64 {
        let mut occ = cloud(150, seed, lo, hi, 0.06, 0.5);
        occ.extend(cloud(150, seed + 100, lo, hi, 0.06, 0.0));
        assert_three_agree(&format!("mixed seed {seed}"), s1, s2, &occ, 1e-12);
        let half = cloud(200, seed + 200, lo, hi, 0.06, 0.5);
        assert_three_agree(&format!("t = 0.5 seed {seed}"), s1, s2, &half, 1e-12);
    }
}

#[test]
fn visible_sweep_on_degenerate_scenes() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
    let o = |x0, y0, x1, y1| SceneSegment::opaque(Segment::from_coords(x0, y0, x1, y1));
    let cases: Vec<(&str, Vec<SceneSegment>)> = vec![
        (
            "collinear in a row",
            vec![
                o(0.1, 0.5, 0.3, 0.5),
                o(0.3, 0.5, 0.5, 0.5),
                o(0.4, 0.5, 0.6, 0.5),
            ],
        ),
        (
            "parallel stack",
            (1..9)
                .map(|k| o(0.2, 0.1 * k as f64, 0.8, 0.1 * k as f64))
                .collect(),
        ),
        (
            "shared endpoints",
            vec![
                o(0.2, 0.2, 0.5, 0.5),
                o(0.5, 0.5, 0.8, 0.2),
                o(0.5, 0.5, 0.5, 0.8),
            ],
        ),
        (
            "lines through endpoints",
            vec![
                o(0.0, 0.5, 0.5, 0.5),
                o(0.5, 0.25, 1.0, 0.75),
                o(0.25, 0.25, 0.75, 0.75),
            ],
        ),
        (
            "touching S1 and S2",
            vec![
                o(0.5, 0.0, 0.6, 0.4),
                o(0.3, 0.6, 0.4, 1.0),
                o(0.5, -0.5, 0.5, 0.5),
            ],
        ),
        (
            "along S1 and S2",
            vec![
                o(0.2, 0.0, 0.8, 0.0),
                o(0.9, 1.0, 0.1, 1.0),
                o(0.3, 0.4, 0.7, 0.6),
            ],
        ),
        (
            "nested and crossing",
            vec![
                o(0.1, 0.5, 0.9, 0.5),
                o(0.3, 0.5, 0.6, 0.5),
                o(0.5, 0.2, 0.5, 0.8),
                o(0.2, 0.3, 0.8, 0.7),
            ],
        ),
    ];
    for (what, occ) in &cases {
        assert_three_agree_maybe_plain(what, s1, s2, occ, 1e-12);
    }
    // A grid of collinear and parallel pieces whose ends line up in many directions.
    let mut grid = Vec::new();
    for i in 0..10 {
        for j in 1..10 {
            let (x, y) = (0.1 * i as f64, 0.1 * j as f64);
            grid.push(o(x, y, x + 0.05, y));
        }
    }
    assert_three_agree_maybe_plain("grid", s1, s2, &grid, 1e-12);
    // Huge and tiny coordinates: the same scene scaled by powers of two.
    let occ = cloud(
        300,
        9,
        DVec2::new(-0.2, 0.2),
        DVec2::new(1.2, 0.8),
        0.08,
        0.0,
    );
    for k in [2f64.powi(-500), 2f64.powi(500)] {
        let sc: Vec<SceneSegment> = occ
            .iter()
            .map(|s| SceneSegment {
                seg: Segment::new(s.seg.a * k, s.seg.b * k),
                t: s.t,
            })
            .collect();
        let m = |s: &Segment| Segment::new(s.a * k, s.b * k);
        assert_three_agree_maybe_plain(&format!("scale {k:e}"), m(&s1), m(&s2), &sc, 1e-12);
    }
}

#[test]
fn visible_form_factor_is_the_same_bits_on_one_and_two_threads() {
    let (s1, s2, occ) = strip(100.0, 800, 5);
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        pool.install(|| form_factor_with_stats(&s1, &s2, &occ).unwrap().0)
    };
    assert_eq!(run(1).to_bits(), run(2).to_bits());
}

mod visible_props {
    use super::*;
    use proptest::prelude::*;

    fn arb_occ() -> impl Strategy<Value = SceneSegment> {
        (
            0.0..1.0f64,
            0.05..0.95f64,
            0.0..PI,
            0.02..0.4f64,
            prop::bool::ANY,
        )
            .prop_map(|(x, y, a, l, half)| {
                let c = DVec2::new(x, y);
                let d = DVec2::new(a.cos(), a.sin()) * (0.5 * l);
                SceneSegment {
                    seg: Segment::new(c - d, c + d),
                    t: if half { 0.5 } else { 0.0 },
                }
            })
    }

    proptest! {
        #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x0005_EE13), ..ProptestConfig::with_cases(64) })]
        #[test]
        fn visible_sweep_equals_kinetic_and_panel_on_random_clouds(
            occ in prop::collection::vec(arb_occ(), 1..120),
            dx in -0.5..0.5f64,
        ) {
            let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
            let s2 = Segment::from_coords(1.0 + dx, 1.0, dx, 1.0);
            assert_three_agree("random", s1, s2, &occ, 1e-12);
        }
    }
}

#[test]
fn form_factor_of_a_long_strip_takes_the_visible_sweep_and_equals_the_panel_sweep() {
    let (s1, s2, occ) = strip(100.0, 800, 21);
    let (f, st) = form_factor_with_stats(&s1, &s2, &occ).unwrap();
    assert_eq!(st.hiding_stretches, st.stretches, "{st:?}");
    let pan = panel_form_factor(&s1, &s2, &occ);
    assert!((f - pan).abs() <= 1e-12 * pan, "{f:e} vs panel {pan:e}");
    // A band cloud (aspect < 1) keeps the plain sweep.
    let band = crate::scene::generate::band_cloud(300, 2);
    let (b1, b2) = (
        Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        Segment::from_coords(1.2, 2.0, -0.2, 2.0),
    );
    let (_, bs) = form_factor_with_stats(&b1, &b2, &band).unwrap();
    assert_eq!((bs.hiding_stretches, bs.hidden_events), (0, 0), "{bs:?}");
}

/// Regression: when the short-emitter fix and the visible sweep met, the
/// visible sweep's plain stretches got a drift cap of 0 and summed `(A, B)` afresh
/// after every swap (exact, but O(n) a swap: band 4000 took 805 ms against 160 ms).
/// Both sweeps must re-sum a few times a stretch, not once a swap.
#[test]
fn plain_stretches_resum_rarely_not_after_every_swap() {
    let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
    let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
    let occ = crate::scene::generate::band_cloud(1000, 1);
    let (_, pieces) = setup(s1, s2, &occ);
    let (_, kin) = plain(&pieces, None, &[]);
    let (_, auto) = pieces.integrate(CutRef::EXACT, Sweep::Auto, None);
    assert_eq!(auto.hiding_stretches, 0, "{auto:?}");
    assert!(
        kin.swaps > 10_000 && auto.swaps > 10_000,
        "{kin:?} {auto:?}"
    );
    assert!(kin.resums * 100 < kin.swaps, "{kin:?}");
    assert!(auto.resums * 100 < auto.swaps, "{auto:?}");
}

/// The windowed sweeps of the split error measurement (docs/design.md §5.1): over any set of whole
/// stretches and its complement, the two windowed integrals add up to the full one, for
/// the exact integrand and for a cut with boxes, on a band and on a long strip (whose
/// panels stop short of the grazing directions).
#[test]
fn windowed_kinetic_integrals_over_complementary_stretches_add_up_to_the_full_one() {
    let tau: Vec<f32> = (0..128)
        .map(|i| 0.3 + 0.4 * ((i as f32) * 0.1).sin().abs())
        .collect();
    let band = (
        Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        Segment::from_coords(1.2, 2.0, -0.2, 2.0),
        crate::scene::generate::band_cloud(300, 7),
    );
    for (name, (s1, s2, occ)) in [("band", band), ("strip", strip(100.0, 400, 3))] {
        let (prep, pieces) = setup(s1, s2, &occ);
        let st = pieces.stretches(4);
        assert_eq!(st.len(), 4 * 16 * pieces.beam_panels().len(), "{name}");
        for w in st.windows(2) {
            assert!(w[0].0 < w[0].1 && w[0].1 <= w[1].0, "{name}: {w:?}");
        }
        let o = DVec2::new(0.2, 0.4) - prep.origin;
        let boxes = [CutBox {
            min: o,
            max: o + DVec2::new(0.3, 0.2),
            tau_bar: &tau,
            nearest: true,
        }];
        let half: Vec<u32> = (0..pieces.piece_count() as u32).step_by(2).collect();
        let mut rng = crate::rng::Rng::new(11);
        for _ in 0..4 {
            let (mut a, mut b) = (Vec::new(), Vec::new());
            for &s in &st {
                if rng.f64() < 0.5 {
                    a.push(s)
                } else {
                    b.push(s)
                }
            }
            for (sel, bx) in [(None, &boxes[..0]), (Some(&half[..]), &boxes[..])] {
                let (full, _) = plain(&pieces, sel, bx);
                let parts = plain_over(&pieces, sel, bx, &a) + plain_over(&pieces, sel, bx, &b);
                assert!(
                    (full - parts).abs() <= 1e-12 * full.abs().max(1.0),
                    "{name}: {full} vs {parts}"
                );
            }
        }
        // No window, nothing integrated; every stretch, the whole integral.
        assert_eq!(plain_over(&pieces, None, &[], &[]), 0.0);
        let (full, _) = plain(&pieces, None, &[]);
        let all = plain_over(&pieces, None, &[], &st);
        assert!((full - all).abs() <= 1e-12 * full.abs().max(1.0), "{name}");
    }
}
