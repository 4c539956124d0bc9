//! `penumbra::pv` against truths computed independently of its sweep: every view factor
//! of random arrays (unequal rows, polyline terrain, torque tubes, semi-transparent
//! modules, the edge rows of finite arrays) against the crate's exact form factor
//! (`visibility::form_factor`, a kinetic sweep of line space that shares no code with
//! the PV sweep) to 1e-12; the beam on every piece against rays cast here to the sun;
//! the single-bounce ground-reflected light against a recomputation from those form
//! factors; the energy balance of the multi-bounce solve; and the infinite ground
//! against a ground cut at ±10^4 m, whose difference is Hottel's crossed strings to the
//! far ground.

use penumbra::geometry::{cross, perp};
use penumbra::pv::{
    self, Albedo, Extent, Mounting, Profile, PvArray, Reflections, Row, Side, StepInput,
    StepSolution, SurfaceKind, TorqueTube,
};
use penumbra::scene::SceneSegment;
use penumbra::visibility::form_factor;
use penumbra::{DVec2, Segment};
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};

/// A surface's segment, oriented so that its left normal is the surface's normal.
fn oriented(s: &pv::Surface) -> Segment {
    let seg = Segment::new(s.a, s.b);
    if perp(s.b - s.a).dot(s.normal) > 0.0 {
        seg
    } else {
        seg.reversed()
    }
}

/// Everything of a step's scene as occluders: the rows' plates (transmittance `tau`),
/// the ground's pieces and the tubes' edges (opaque).
fn occluders(s: &StepSolution, tau: f64) -> Vec<SceneSegment> {
    let mut out: Vec<SceneSegment> = s
        .rows
        .iter()
        .map(|r| SceneSegment {
            seg: Segment::new(r[0], r[1]),
            t: tau,
        })
        .collect();
    for g in s.surfaces.iter().filter(|g| g.kind == SurfaceKind::Ground) {
        out.push(SceneSegment {
            seg: Segment::new(g.a, g.b),
            t: 0.0,
        });
    }
    for t in &s.tubes {
        for j in 0..t.len() {
            out.push(SceneSegment {
                seg: Segment::new(t[j], t[(j + 1) % t.len()]),
                t: 0.0,
            });
        }
    }
    out
}

/// The fraction of the beam reaching `p` along `sun`, by casting the ray here: the
/// product of the transmittances of what it crosses (the row `own` excepted).
fn cast_to_sun(s: &StepSolution, p: DVec2, sun: DVec2, own: Option<usize>, tau: f64) -> f64 {
    let hit = |a: DVec2, b: DVec2| {
        let e = b - a;
        let den = cross(sun, e);
        if den == 0.0 {
            return false;
        }
        let r = a - p;
        let t = cross(r, e) / den;
        let u = cross(r, sun) / den;
        t > 1e-9 && (0.0..=1.0).contains(&u)
    };
    let mut f = 1.0;
    for (k, r) in s.rows.iter().enumerate() {
        if Some(k) != own && hit(r[0], r[1]) {
            f *= tau;
        }
    }
    for t in &s.tubes {
        for j in 0..t.len() {
            if hit(t[j], t[(j + 1) % t.len()]) {
                return 0.0;
            }
        }
    }
    for g in s
        .surfaces
        .iter()
        .filter(|g| g.kind == SurfaceKind::Ground && !g.infinite)
    {
        if hit(g.a, g.b) {
            return 0.0;
        }
    }
    f
}

#[derive(Clone, Debug)]
struct Case {
    rows: Vec<(f64, f64, f64)>,
    rotation_deg: f64,
    zenith: f64,
    azimuth: f64,
    terrain: Option<Vec<(f64, f64)>>,
    tube: bool,
    tau: f64,
}

fn array_of(c: &Case) -> PvArray {
    let mut a = PvArray::uniform(1, 1.0, 1.5, 2.0, Mounting::Tracker);
    a.rows = c
        .rows
        .iter()
        .map(|&(x, height, width)| Row {
            x,
            height,
            width,
            cells_front: 2,
            cells_back: 3,
        })
        .collect();
    a.ground.extent = Extent::Truncated {
        from: -25.0,
        to: 45.0,
    };
    if let Some(t) = &c.terrain {
        a.ground.profile = Profile::Polyline(t.iter().map(|&(x, y)| DVec2::new(x, y)).collect());
    }
    if c.tube {
        a.tube = Some(TorqueTube {
            radius: 0.08,
            offset: 0.15,
            sides: 8,
        });
    }
    a.modules.transmittance = c.tau;
    a
}

fn input_of(c: &Case) -> StepInput {
    StepInput {
        zenith: c.zenith,
        azimuth: c.azimuth,
        dni: 900.0,
        dhi: 120.0,
        dni_extra: 1367.0,
        rotation: Some(c.rotation_deg.to_radians()),
        albedo: None,
    }
}

fn cases() -> impl Strategy<Value = Case> {
    (
        2usize..5,
        prop::collection::vec((2.6f64..5.0, 1.3f64..2.4, 1.0f64..2.0), 5),
        -55.0f64..55.0,
        0.0f64..75.0,
        0.0f64..360.0,
        prop::option::of(prop::collection::vec(-0.4f64..0.4, 4)),
        any::<bool>(),
        prop::sample::select(vec![0.0, 0.1]),
    )
        .prop_map(|(n, rows, rot, zenith, azimuth, terrain, tube, tau)| {
            let mut x = 0.0;
            let rows = rows[..n]
                .iter()
                .map(|&(dx, h, w)| {
                    x += dx;
                    (x, h, w)
                })
                .collect();
            let terrain = terrain.map(|ys| {
                [-8.0, 3.0, 9.0, 20.0]
                    .iter()
                    .zip(ys)
                    .map(|(&x, y)| (x, y))
                    .collect()
            });
            Case {
                rows,
                rotation_deg: rot,
                zenith,
                azimuth,
                terrain,
                tube,
                tau,
            }
        })
}

fn check_view_factors(c: &Case) -> Result<(), TestCaseError> {
    let a = array_of(c);
    let Ok(s) = a.step(&input_of(c)) else {
        // Rows or tubes that overlap or reach the ground: refused, nothing to compare.
        return Ok(());
    };
    let occ = occluders(&s, c.tau);
    for (i, si) in s.surfaces.iter().enumerate() {
        if si.kind == SurfaceKind::Ground {
            continue;
        }
        let s1 = oriented(si);
        let row_of = |k: SurfaceKind| match k {
            SurfaceKind::Row { row, .. } => Some(row),
            SurfaceKind::Ground => None,
        };
        for (j, sj) in s.surfaces.iter().enumerate() {
            // The faces of one plate never see each other (they lie on one line, where
            // the form factor of two segments is not defined).
            if row_of(sj.kind).is_some() && row_of(sj.kind) == row_of(si.kind) {
                prop_assert_eq!(s.view_factors.get(i, j), 0.0);
                continue;
            }
            let got = s.view_factors.get(i, j);
            let want = form_factor(&s1, &oriented(sj), &occ).unwrap();
            prop_assert!(
                (got - want).abs() < 1e-12,
                "F({i} -> {j}) = {got}, form_factor {want}: {si:?} -> {sj:?}"
            );
        }
        let mut tubes = 0.0;
        for t in &s.tubes {
            for k in 0..t.len() {
                // The tubes' corners go counter-clockwise: outward is the reversed edge.
                let e = Segment::new(t[(k + 1) % t.len()], t[k]);
                tubes += form_factor(&s1, &e, &occ).unwrap();
            }
        }
        prop_assert!(
            (s.view_factors.tubes[i] - tubes).abs() < 1e-12,
            "tubes of {i}: {} vs {tubes} ({c:?})",
            s.view_factors.tubes[i]
        );
        if c.tau == 0.0 {
            let sum: f64 = s.view_factors.row(i).map(|x| x.1).sum::<f64>()
                + s.view_factors.sky[i]
                + s.view_factors.tubes[i];
            prop_assert!((sum - 1.0).abs() < 1e-12, "closure of {i}: {sum}");
        }
    }
    // The ground's view factors to the rows' faces, where they are swept too.
    for (i, si) in s.surfaces.iter().enumerate() {
        if si.kind != SurfaceKind::Ground {
            continue;
        }
        for (j, sj) in s.surfaces.iter().enumerate() {
            if sj.kind == SurfaceKind::Ground {
                continue;
            }
            let got = s.view_factors.get(i, j);
            let want = form_factor(&oriented(si), &oriented(sj), &occ).unwrap();
            // Where the ground is not swept its view factors come by reciprocity,
            // `m / 2L` from the rows' measures `m` (exact to about 1e-16 of a row's
            // width): exact to 1e-12 in `L·F`, so a sliver of ground a few µm long has
            // its `F` to 1e-12 times the row's width over its own length.
            let tol = 1e-12 * (sj.length / si.length).max(1.0);
            prop_assert!(
                (got - want).abs() < tol,
                "F(ground {i} -> {j}) = {got} vs {want}: {si:?} -> {sj:?}"
            );
        }
    }
    Ok(())
}

fn check_beam(c: &Case) -> Result<(), TestCaseError> {
    let a = array_of(c);
    let Ok(s) = a.step(&input_of(c)) else {
        return Ok(());
    };
    let sun = s.sun.unwrap();
    for srf in &s.surfaces {
        if srf.normal.dot(sun) <= 0.0 || srf.infinite {
            continue;
        }
        let own = match srf.kind {
            SurfaceKind::Row { row, .. } => Some(row as usize),
            SurfaceKind::Ground => None,
        };
        for f in [0.2, 0.5, 0.8] {
            let p = srf.a + f * (srf.b - srf.a);
            let want = cast_to_sun(&s, p, sun, own, c.tau);
            prop_assert!(
                (srf.beam - want).abs() < 1e-12,
                "beam on {srf:?} at {f}: {} vs {want}",
                srf.beam
            );
        }
    }
    Ok(())
}

proptest! {
    #![proptest_config(Config { cases: 40, rng_seed: RngSeed::Fixed(0x9e3779b97f4a7c15), ..Config::default() })]

    #[test]
    fn view_factors_of_random_arrays_are_the_exact_form_factors(c in cases()) {
        check_view_factors(&c)?;
    }

    #[test]
    fn the_beam_on_every_piece_is_what_a_ray_to_the_sun_meets(c in cases()) {
        check_beam(&c)?;
    }

    #[test]
    fn multi_bounce_conserves_energy(mut c in cases()) {
        c.tau = 0.0;
        let a = array_of(&c);
        if let Ok(s) = a.step(&input_of(&c)) {
            let (input, absorbed, escaped) = s.energy();
            prop_assert!(((absorbed + escaped) - input).abs() <= 1e-9 * input,
                "in {input}, absorbed {absorbed}, escaped {escaped}");
        }
    }
}

#[test]
fn single_bounce_under_non_uniform_albedo_is_the_form_factors_sum() {
    // Albedo 0.1 up to x = 4, 0.5 from there: the back of each row receives
    // Σ_j F_ij ρ_j E_j from the ground, E_j = DNI cos z (where the beam reaches) + DHI
    // times the ground piece's view factor to the sky (1 minus its form factors to the
    // rows' faces), all recomputed here.
    let c = Case {
        rows: vec![(0.0, 1.8, 2.0), (5.0, 1.5, 2.0), (9.0, 2.1, 1.6)],
        rotation_deg: 35.0,
        zenith: 40.0,
        azimuth: 230.0,
        terrain: None,
        tube: false,
        tau: 0.0,
    };
    let mut a = array_of(&c);
    a.ground.albedo = Albedo::Pieces(vec![(4.0, 0.1), (f64::INFINITY, 0.5)]);
    a.reflections = Reflections::Single;
    let inp = input_of(&c);
    let s = a.step(&inp).unwrap();
    let occ = occluders(&s, 0.0);
    let sun = s.sun.unwrap();
    // The sun's direction projected on the cross-section (not normalised: DNI·cos θ
    // on a surface of normal n is DNI·(s2·n)), with the rows along y.
    let (z, d) = (inp.zenith.to_radians(), (inp.azimuth - 90.0).to_radians());
    let s2 = DVec2::new(z.sin() * d.cos(), z.cos());
    let e: Vec<f64> = s
        .surfaces
        .iter()
        .map(|g| {
            if g.kind != SurfaceKind::Ground {
                return 0.0;
            }
            let m = 0.5 * (g.a + g.b);
            let beam = cast_to_sun(&s, m, sun, None, 0.0);
            let to_rows: f64 = s
                .surfaces
                .iter()
                .filter(|r| r.kind != SurfaceKind::Ground)
                .map(|r| form_factor(&oriented(g), &oriented(r), &occ).unwrap())
                .sum();
            inp.dni * s2.dot(g.normal) * beam + inp.dhi * (1.0 - to_rows)
        })
        .collect();
    for (i, si) in s.surfaces.iter().enumerate() {
        let SurfaceKind::Row {
            side: Side::Back, ..
        } = si.kind
        else {
            continue;
        };
        let mut want = 0.0;
        for (j, g) in s.surfaces.iter().enumerate() {
            if g.kind != SurfaceKind::Ground {
                continue;
            }
            let rho = if 0.5 * (g.a.x + g.b.x) < 4.0 {
                0.1
            } else {
                0.5
            };
            want += form_factor(&oriented(si), &oriented(g), &occ).unwrap() * rho * e[j];
        }
        let got = s.irradiance[i].ground;
        assert!(
            (got - want).abs() < 1e-9 * want.max(1.0),
            "surface {i}: {got} vs {want}"
        );
        assert_eq!(s.irradiance[i].rows, 0.0);
    }
}

#[test]
fn infinite_ground_against_a_ground_of_ten_kilometres() {
    // One row over flat ground: the infinite ground gives its back exactly the view
    // factor of the ground cut at ±10^4 m plus Hottel's crossed strings to the two
    // half-lines beyond (nothing is in their way), taken here with the distances to a
    // point at infinity as limits: |p − X∞| − |q − X∞| = (q − p)·ê.
    let mut a = PvArray::uniform(1, 5.0, 1.5, 2.0, Mounting::Tracker);
    let inp = StepInput {
        zenith: 30.0,
        azimuth: 100.0,
        dni: 800.0,
        dhi: 100.0,
        dni_extra: 1367.0,
        rotation: Some(-25f64.to_radians()),
        albedo: None,
    };
    let inf = a.step(&inp).unwrap();
    a.ground.extent = Extent::Truncated {
        from: -1e4,
        to: 1e4,
    };
    let cut = a.step(&inp).unwrap();
    let ground = |s: &StepSolution, side: Side| -> f64 {
        let mut sum = 0.0;
        let mut len = 0.0;
        for (i, x) in s.surfaces.iter().enumerate() {
            if let SurfaceKind::Row { side: sd, .. } = x.kind {
                if sd == side {
                    len += x.length;
                    sum += x.length
                        * s.view_factors
                            .row(i)
                            .filter(|&(j, _)| s.surfaces[j].kind == SurfaceKind::Ground)
                            .map(|v| v.1)
                            .sum::<f64>();
                }
            }
        }
        sum / len
    };
    let r = inf.rows[0];
    let back = Segment::new(r[1], r[0]); // the back faces the other way
    let n = perp(back.b - back.a).normalize();
    let far = |x: f64, dir: f64| {
        // Crossed strings from the back to the half-line from (x, 0) towards ±∞, when
        // the half-line is in front of the back (else the back does not see it).
        let p = DVec2::new(x, 0.0);
        let e = DVec2::new(dir, 0.0);
        if (p - back.a).dot(n) <= 0.0 || e.dot(n) <= 0.0 {
            return 0.0;
        }
        let d = |u: DVec2, v: DVec2| (u - v).length();
        ((d(back.a, p) - d(back.b, p)) + (back.a - back.b).dot(e)).abs() / (2.0 * back.length())
    };
    let want = far(1e4, 1.0) + far(-1e4, -1.0);
    let diff = ground(&inf, Side::Back) - ground(&cut, Side::Back);
    assert!(
        diff > 0.0 && (diff - want).abs() < 1e-12,
        "{diff} vs {want}"
    );
    let sky = |s: &StepSolution| {
        let mut sum = 0.0;
        let mut len = 0.0;
        for (i, x) in s.surfaces.iter().enumerate() {
            if let SurfaceKind::Row {
                side: Side::Back, ..
            } = x.kind
            {
                len += x.length;
                sum += x.length * s.view_factors.sky[i];
            }
        }
        sum / len
    };
    assert!(((sky(&cut) - sky(&inf)) - want).abs() < 1e-12);
}
