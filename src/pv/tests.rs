//! Internal checks of the step pipeline (the anchors' published values live in
//! `tests/api/pv_anchors.rs`).

use super::*;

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

fn input(zenith: f64, azimuth: f64, tilt: f64, surface_azimuth: f64) -> StepInput {
    StepInput {
        zenith,
        azimuth,
        dni: 1000.0,
        dhi: 100.0,
        dni_extra: 1367.0,
        rotation: Some(model::rotation_from_tilt(tilt, surface_azimuth, 0.0)),
        albedo: None,
    }
}

#[test]
fn closure_of_every_row_face() {
    let a = pvfactors_array(3, 1.5, 2.0, 0.7, false);
    for (z, az, t, saz) in [
        (45.0, 90.0, 40.0, 90.0),
        (60.0, 270.0, 40.0, 270.0),
        (0.0, 90.0, 0.0, 90.0),
    ] {
        let s = solve_step(&a, &input(z, az, t, saz)).unwrap();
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

#[test]
fn pvfactors_isotropic_engine_front() {
    // pvfactors/tests/test_engine.py::test_pvengine_float_inputs_iso (solarfactors 1.6.1).
    let mut a = pvfactors_array(3, 2.5, 2.0, 0.4, true);
    a.modules.reflectance_front = 0.01;
    a.modules.reflectance_back = 0.03;
    let s = solve_step(&a, &input(20.0, 90.0, 20.0, 90.0)).unwrap();
    let front: Vec<f64> = (0..3)
        .map(|k| s.face_mean(k, Side::Front, None, |h| h.incident))
        .collect();
    let want = [1099.22245374, 1099.6948573, 1102.76149246];
    for k in 0..3 {
        assert!(
            (front[k] - want[k]).abs() < 1.5e-7,
            "row {k}: {} vs {}",
            front[k],
            want[k]
        );
    }
}

#[test]
fn pvfactors_ts_view_factors() {
    // pvfactors/tests/test_viewfactors/test_calculator.py::test_ts_view_factors
    // (solarfactors 1.6.1): back of the middle row of 3; height 1.5, width 2, gcr 0.7.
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
        let inp = input(zen[t], az[t], tilt[t], saz[t]);
        let s = solve_step(&a, &inp).unwrap();
        let sun = s.sun.unwrap();
        // Independent shadow intervals: row ends projected along the sun onto y = 0,
        // each shadow cut where the next begins (pvfactors' convention).
        let mut sh: Vec<(f64, f64)> = s
            .rows
            .iter()
            .map(|r| {
                let x = |p: crate::geometry::DVec2| p.x - p.y * sun.x / sun.y;
                let (u, v) = (x(r[0]), x(r[1]));
                (u.min(v), u.max(v))
            })
            .collect();
        for k in 0..2 {
            if sh[k].1 > sh[k + 1].0 {
                sh[k].1 = sh[k + 1].0;
            }
        }
        let mut per_shadow = [0.0; 3];
        let (mut gnd, mut rows, mut rows_sh) = (0.0, 0.0, 0.0);
        let mut back_len = 0.0;
        let mut sky = 0.0;
        for (i, srf) in s.surfaces.iter().enumerate() {
            if srf.kind
                != (SurfaceKind::Row {
                    row: 1,
                    side: Side::Back,
                    cell: 0,
                })
            {
                continue;
            }
            let l = srf.length;
            back_len += l;
            sky += l * s.view_factors.sky[i];
            for (j, f) in s.view_factors.row(i) {
                let o = &s.surfaces[j];
                match o.kind {
                    SurfaceKind::Ground => {
                        gnd += l * f;
                        let m = o.centroid().x;
                        for k in 0..3 {
                            if !o.infinite && m > sh[k].0 && m < sh[k].1 {
                                per_shadow[k] += l * f;
                            }
                        }
                    }
                    SurfaceKind::Row { .. } => {
                        rows += l * f;
                        if o.beam == 0.0
                            && (o.kind
                                != SurfaceKind::Row {
                                    row: 0,
                                    side: Side::Back,
                                    cell: 0,
                                })
                        {
                            // The shaded part of the neighbour's face that faces the sun.
                            if o.normal.dot(sun) > 0.0 {
                                rows_sh += l * f;
                            }
                        }
                    }
                }
            }
        }
        let close = |got: f64, want: f64, what: &str| {
            assert!(
                (got / back_len - want).abs() < 1.5e-6,
                "step {t} {what}: {} vs {want}",
                got / back_len
            );
        };
        for k in 0..3 {
            close(per_shadow[k], want_shadows[k][t], "shadow");
        }
        close(gnd, want_gnd[t], "ground");
        close(
            gnd - per_shadow.iter().sum::<f64>(),
            want_gnd_illum[t],
            "lit ground",
        );
        close(rows, want_rows[t], "rows");
        close(rows_sh, want_rows_shaded[t], "shaded rows");
        close(sky, want_sky[t], "sky");
    }
}

#[test]
fn pvfactors_perez_engine() {
    // pvfactors/tests/test_engine.py::test_pvengine_float_inputs_perez (solarfactors
    // 1.6.1): HybridPerezOrdered's defaults (horizon band 6.5°), 2019-06-11 (day 162).
    let mut a = pvfactors_array(3, 2.5, 2.0, 0.4, true);
    a.modules.reflectance_front = 0.01;
    a.modules.reflectance_back = 0.03;
    a.sky = Sky::Perez {
        horizon_band: 6.5,
        shade_front_horizon: false,
    };
    let mut inp = input(20.0, 90.0, 20.0, 90.0);
    inp.dni_extra = sky::extra_radiation(162.0);
    let s = solve_step(&a, &inp).unwrap();
    let want = [1110.1164773159298, 1110.595903991, 1112.37717553];
    for (k, w) in want.iter().enumerate() {
        let f = s.face_mean(k, Side::Front, None, |h| h.incident);
        assert!((f - w).abs() < 1.5e-7, "row {k}: {f} vs {w}");
    }
    let b = s.face_mean(1, Side::Back, None, |h| h.incident);
    assert!((b - 116.49050349491208).abs() < 1.5e-7, "back: {b}");
}
