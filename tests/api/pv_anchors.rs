//! `penumbra::pv` reproduces the published test values of the bifacial-PV tools it is
//! measured against: pvfactors (its maintained fork solarfactors 1.6.1, files under
//! `pvfactors/tests/`) and pvlib's ANTS-2D (`tests/bifacial/test_ants2d.py`). The
//! numbers are the peers' expected values, copied as facts; the geometry is rebuilt from
//! their test parameters. pvfactors cuts its ground at ±100 m in its full mode, while its
//! per-element view factors (`test_ts_view_factors`, the fast mode) see the ground
//! without end, so each test uses the matching convention.

use penumbra::pv::{
    self, Extent, Mounting, PvArray, Side, Sky, StepInput, StepSolution, SurfaceKind,
};

/// pvfactors' `OrderedPVArray`: `n` rows from x = 0, pitch width/gcr, on flat ground.
fn pvfactors_array(n: usize, height: f64, width: f64, gcr: f64, truncated: bool) -> PvArray {
    let mut a = PvArray::uniform(n, width / gcr, height, width, Mounting::Tracker);
    if truncated {
        a.ground.extent = Extent::Truncated {
            from: -100.0,
            to: 100.0,
        };
    }
    a
}

/// A step of pvfactors' tests: the sun, DNI 1000 and DHI 100, and the rows tilted `tilt`
/// facing `surface_azimuth` (pvlib's convention) across the axis of `a`.
fn input(a: &PvArray, zenith: f64, azimuth: f64, tilt: f64, surface_azimuth: f64) -> StepInput {
    StepInput {
        zenith,
        azimuth,
        dni: 1000.0,
        dhi: 100.0,
        dni_extra: f64::NAN,
        rotation: Some(a.rotation_from_tilt(tilt, surface_azimuth)),
        albedo: None,
    }
}

/// Length-weighted view factor from a row's face to the surfaces `pick` accepts.
fn face_vf(s: &StepSolution, row: u32, side: Side, pick: impl Fn(usize) -> bool) -> f64 {
    let mut sum = 0.0;
    let mut len = 0.0;
    for (i, srf) in s.surfaces.iter().enumerate() {
        if let SurfaceKind::Row {
            row: r, side: sd, ..
        } = srf.kind
        {
            if r == row && sd == side {
                len += srf.length;
                sum += srf.length
                    * s.view_factors
                        .row(i)
                        .filter(|&(j, _)| pick(j))
                        .map(|x| x.1)
                        .sum::<f64>();
            }
        }
    }
    sum / len
}

fn face_sky(s: &StepSolution, row: u32, side: Side) -> f64 {
    let mut sum = 0.0;
    let mut len = 0.0;
    for (i, srf) in s.surfaces.iter().enumerate() {
        if let SurfaceKind::Row {
            row: r, side: sd, ..
        } = srf.kind
        {
            if r == row && sd == side {
                len += srf.length;
                sum += srf.length * s.view_factors.sky[i];
            }
        }
    }
    sum / len
}

#[test]
fn pvfactors_test_ts_view_factors() {
    // pvfactors/tests/test_viewfactors/test_calculator.py::test_ts_view_factors: back of
    // the middle of 3 rows (height 1.5, width 2, gcr 0.7, axis azimuth 0), 5 steps, to 6
    // decimals.
    let a = pvfactors_array(3, 1.5, 2.0, 0.7, false);
    let zen = [45., 60., 45., 60., 0.];
    let az = [90., 90., 270., 270., 90.];
    let tilt = [40., 40., 40., 40., 0.];
    let saz = [90., 270., 90., 270., 90.];
    let want_shadows = [
        [0.053677, -0., 0.04077, 0.392779, 0.089299],
        [0.44436, -0., 0.004818, 0.323486, 0.5],
        [0.231492, 0.170844, -0., 0.030375, 0.089299],
    ];
    let want_gnd = [0.752735, 0.752735, 0.752735, 0.752735, 1.];
    let want_gnd_illum = [0.023205, 0.581891, 0.707147, 0.006094, 0.321402];
    let want_rows = [0.176386, 0.176386, 0.176386, 0.176386, 0.];
    let want_rows_shaded = [0., 0., 0., 0.068506, 0.];
    let want_sky = [0.070879, 0.070879, 0.070879, 0.070879, -0.];
    for t in 0..5 {
        let s = a.step(&input(&a, zen[t], az[t], tilt[t], saz[t])).unwrap();
        let sun = s.sun.unwrap();
        // The rows' shadows, projected here from their ends along the sun; each cut
        // where the next begins (pvfactors' convention when they overlap).
        let mut sh: Vec<(f64, f64)> = s
            .rows
            .iter()
            .map(|r| {
                let x = |p: penumbra::DVec2| p.x - p.y * sun.x / sun.y;
                let (u, v) = (x(r[0]), x(r[1]));
                (u.min(v), u.max(v))
            })
            .collect();
        for k in 0..2 {
            if sh[k].1 > sh[k + 1].0 {
                sh[k].1 = sh[k + 1].0;
            }
        }
        let ground = |j: usize| s.surfaces[j].kind == SurfaceKind::Ground;
        let in_shadow = |j: usize, k: usize| {
            let m = s.surfaces[j].centroid().x;
            ground(j) && !s.surfaces[j].infinite && m > sh[k].0 && m < sh[k].1
        };
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                (got - want).abs() < 5e-7,
                "step {t} {what}: {got} vs pvfactors' {want}"
            );
        };
        let mut shadows = 0.0;
        for (k, want) in want_shadows.iter().enumerate() {
            let v = face_vf(&s, 1, Side::Back, |j| in_shadow(j, k));
            close(v, want[t], &format!("shadow of row {k}"));
            shadows += v;
        }
        let gnd = face_vf(&s, 1, Side::Back, ground);
        close(gnd, want_gnd[t], "ground");
        close(gnd - shadows, want_gnd_illum[t], "lit ground");
        let rows = |j: usize| matches!(s.surfaces[j].kind, SurfaceKind::Row { .. });
        close(face_vf(&s, 1, Side::Back, rows), want_rows[t], "rows");
        let shaded_row =
            |j: usize| rows(j) && s.surfaces[j].beam == 0.0 && s.surfaces[j].normal.dot(sun) > 0.0;
        close(
            face_vf(&s, 1, Side::Back, shaded_row),
            want_rows_shaded[t],
            "shaded rows",
        );
        close(face_sky(&s, 1, Side::Back), want_sky[t], "sky");
    }
}

#[test]
fn closure_of_every_row_face_of_the_ts_view_factors_array() {
    // The array of `test_ts_view_factors`, the sun on either side and overhead: every
    // finite surface's view factors and its sky add up to one.
    let a = pvfactors_array(3, 1.5, 2.0, 0.7, false);
    for (z, az, t, saz) in [
        (45.0, 90.0, 40.0, 90.0),
        (60.0, 270.0, 40.0, 270.0),
        (0.0, 90.0, 0.0, 90.0),
    ] {
        let s = a.step(&input(&a, z, az, t, saz)).unwrap();
        for i in 0..s.surfaces.len() {
            if s.surfaces[i].infinite {
                continue;
            }
            let sum: f64 = s.view_factors.row(i).map(|x| x.1).sum::<f64>() + s.view_factors.sky[i];
            assert!(
                (sum - 1.0).abs() < 1e-12,
                "surface {i}: {sum} {:?}",
                s.surfaces[i]
            );
        }
    }
}

/// pvfactors' test array (`conftest.py::params`): 3 rows, height 2.5, width 2, tilt 20
/// facing east, gcr 0.4, sun at zenith 20 in the east, albedo 0.2; the irradiance
/// models' default reflectances 0.01 (front) and 0.03 (back).
fn pvfactors_params(truncated: bool) -> (PvArray, StepInput) {
    let mut a = pvfactors_array(3, 2.5, 2.0, 0.4, truncated);
    a.modules.reflectance_front = 0.01;
    a.modules.reflectance_back = 0.03;
    let inp = input(&a, 20.0, 90.0, 20.0, 90.0);
    (a, inp)
}

#[test]
fn pvfactors_test_pvengine_float_inputs_iso() {
    // pvfactors/tests/test_engine.py::test_pvengine_float_inputs_iso: full mode
    // (every reflection, ground cut at ±100 m), isotropic sky, DNI 1000, DHI 100.
    let (a, inp) = pvfactors_params(true);
    let s = a.step(&inp).unwrap();
    let want = [1099.22245374, 1099.6948573, 1102.76149246];
    for (k, w) in want.iter().enumerate() {
        let f = s.face_mean(k, Side::Front, None, |h| h.incident);
        assert!((f - w).abs() < 1.5e-7, "row {k}: {f} vs pvfactors' {w}");
    }
    let absorbed = s.face_mean(1, Side::Front, None, |h| h.incident) * 0.99;
    assert!((absorbed - 1099.6948573 * 0.99).abs() < 1.5e-7);
}

#[test]
fn pvfactors_test_run_fast_mode_isotropic() {
    // pvfactors/tests/test_engine.py::test_run_fast_mode_isotropic: the back of the
    // middle row by pvfactors' fast mode, which takes the ground's irradiance as GHI
    // where lit and DHI where shaded, the rows' fronts' from the isotropic transposition
    // (pvlib's get_total_irradiance), and reflects them once; the view factors are ours,
    // with the ground without end as the fast mode sees it.
    let (a, inp) = pvfactors_params(false);
    let s = a.step(&inp).unwrap();
    let (dni, dhi, albedo, rho_front) = (1000.0, 100.0, 0.2, 0.01);
    let cos_z = 20f64.to_radians().cos();
    let ghi = dni * cos_z + dhi;
    let tilt = 20f64.to_radians();
    let direct_front = dni; // the sun is normal to the fronts
    let front_illum =
        direct_front + dhi * (1.0 + tilt.cos()) / 2.0 + ghi * albedo * (1.0 - tilt.cos()) / 2.0;
    let front_shaded = front_illum - direct_front;
    let ground = |j: usize| s.surfaces[j].kind == SurfaceKind::Ground;
    let lit = |j: usize| s.surfaces[j].beam > 0.0;
    let rows = |j: usize| matches!(s.surfaces[j].kind, SurfaceKind::Row { .. });
    let vf = |f: &dyn Fn(usize) -> bool| face_vf(&s, 1, Side::Back, f);
    let qinc = vf(&|j| ground(j) && !lit(j)) * albedo * dhi
        + vf(&|j| ground(j) && lit(j)) * albedo * ghi
        + vf(&|j| rows(j) && !lit(j)) * rho_front * front_shaded
        + vf(&|j| rows(j) && lit(j)) * rho_front * front_illum
        + face_sky(&s, 1, Side::Back) * dhi;
    assert!(
        ((qinc - 122.73453) / 122.73453).abs() < 1e-7,
        "{qinc} vs pvfactors' 122.73453"
    );
}

#[test]
fn pvfactors_test_pvengine_float_inputs_perez() {
    // pvfactors/tests/test_engine.py::test_pvengine_float_inputs_perez: the hybrid Perez
    // model with its defaults (horizon band 6.5°, shaded on the backs only), 2019-06-11
    // (day 162), full mode.
    let (mut a, mut inp) = pvfactors_params(true);
    a.sky = Sky::Perez {
        horizon_band: 6.5,
        shade_front_horizon: false,
    };
    inp.dni_extra = pv::extra_radiation(pv::day_of_year("2019-06-11 11:00").unwrap() as f64);
    let s = a.step(&inp).unwrap();
    let want = [1110.1164773159298, 1110.595903991, 1112.37717553];
    for (k, w) in want.iter().enumerate() {
        let f = s.face_mean(k, Side::Front, None, |h| h.incident);
        assert!((f - w).abs() < 1.5e-7, "row {k}: {f} vs pvfactors' {w}");
    }
    let b = s.face_mean(1, Side::Back, None, |h| h.incident);
    assert!((b - 116.49050349491208).abs() < 1.5e-7, "back {b}");
}

#[test]
fn ants2d_regression_sky_view_factors() {
    // pvlib tests/bifacial/test_ants2d.py::test_get_irradiance_regression (isotropic):
    // tracker_rotation 30, axis_azimuth 90, gcr 0.6, height 1.5, pitch 3.5, DHI 200;
    // poa_front_sky_diffuse 172.27247024391784 and poa_back_sky_diffuse
    // 8.509173579096064 are DHI times the rows' mean view factors to the sky. Each face
    // of an interior row sees the sky past its one neighbour only, so the middle of 3
    // rows is the periodic array's interior row.
    let mut a = PvArray::uniform(3, 3.5, 1.5, 0.6 * 3.5, Mounting::Tracker);
    a.axis_azimuth = 90.0;
    let inp = StepInput {
        zenith: 60.0,
        azimuth: 175.0,
        dni: 1000.0,
        dhi: 200.0,
        dni_extra: f64::NAN,
        rotation: Some(-30f64.to_radians()),
        albedo: None,
    };
    let s = a.step(&inp).unwrap();
    let front = face_sky(&s, 1, Side::Front);
    let back = face_sky(&s, 1, Side::Back);
    assert!(
        (front * 200.0 - 172.27247024391784).abs() < 1e-10,
        "front {front}"
    );
    assert!(
        (back * 200.0 - 8.509173579096064).abs() < 1e-10,
        "back {back}"
    );
}
