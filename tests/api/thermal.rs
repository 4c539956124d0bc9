//! The net radiation method (`enclosure::thermal`, docs/design.md §12) against closed
//! forms and an independent solve: infinite parallel plates as the limit of long ones,
//! concentric cylinders as polygons (exact for the polygons' own view factors), the
//! textbook network of a three-surface enclosure with a re-radiating wall, a long duct
//! closed and open; the energy balance, invariance under the surfaces' order, near-equal
//! temperatures, near-black and near-adiabatic surfaces, the ends of the temperature
//! range, the View2D files end to end, and the error estimate against the exact answer.

use penumbra::enclosure::matrix::{self, Matrix, MatrixOptions, Method};
use penumbra::enclosure::thermal::{
    self, Condition, ThermalError, ThermalOptions, ThermalSolution, STEFAN_BOLTZMANN,
};
use penumbra::scene::{self, Scene};
use penumbra::DVec2;
use proptest::prelude::*;
use proptest::test_runner::{Config, RngSeed};
use std::f64::consts::PI;
use std::fmt::Write as _;

/// σ as the issue and the format state it, independently of the library's constant.
const SIGMA: f64 = 5.670374419e-8;

#[test]
fn stefan_boltzmann_is_the_codata_value() {
    assert_eq!(STEFAN_BOLTZMANN, SIGMA);
}

fn parse(text: &str) -> Scene {
    scene::parse(text.as_bytes(), "test.scene").unwrap_or_else(|e| panic!("{e}\n{text}"))
}

fn exact() -> ThermalOptions<'static> {
    ThermalOptions {
        matrix: MatrixOptions {
            method: Method::Exact,
            ..Default::default()
        },
        ..Default::default()
    }
}

fn heat(scene: &Scene) -> ThermalSolution {
    thermal::heat(scene, &exact()).unwrap_or_else(|e| panic!("{e}"))
}

/// One scene line from `a` to `b` with its key=value fields.
fn line(out: &mut String, a: DVec2, b: DVec2, keys: &str) {
    let _ = writeln!(out, "{:?} {:?} {:?} {:?} {keys}", a.x, a.y, b.x, b.y);
}

/// The vertices of a regular n-gon of circumradius r, counter-clockwise from angle 0.
fn polygon(n: usize, r: f64) -> Vec<DVec2> {
    (0..n)
        .map(|k| {
            let a = 2.0 * PI * k as f64 / n as f64;
            DVec2::new(r * a.cos(), r * a.sin())
        })
        .collect()
}

fn rel(a: f64, b: f64) -> f64 {
    (a - b).abs() / b.abs().max(f64::MIN_POSITIVE)
}

/// Σ A q − to_surroundings within 1e-10 of the exchanged power, and the reported
/// imbalance below 1e-10.
fn assert_balanced(sol: &ThermalSolution) {
    let sum: f64 = sol.lengths.iter().zip(&sol.flux).map(|(a, q)| a * q).sum();
    let scale: f64 = sol
        .lengths
        .iter()
        .zip(&sol.flux)
        .map(|(a, q)| (a * q).abs())
        .sum::<f64>()
        + sol.to_surroundings.abs();
    // Where every flux is 0 in exact arithmetic (one surface held hot, the rest
    // adiabatic in a closed box), they are rounding of the radiosities, whose power
    // is then the scale the balance is measured against.
    let leaving: f64 = sol
        .lengths
        .iter()
        .zip(&sol.radiosity)
        .map(|(a, j)| (a * j).abs())
        .sum();
    assert!(
        (sum - sol.to_surroundings).abs() <= 1e-10 * scale + 1e-15 * leaving,
        "Σ A q = {sum}, to surroundings {}",
        sol.to_surroundings
    );
    // The reported imbalance is relative to the fluxes: when they are only rounding
    // (Σ |A q| below 1e-12 of the power leaving), it is held to what the library
    // allows instead.
    let only_rounding = scale <= 1e-12 * leaving;
    assert!(
        sol.imbalance.abs() <= 1e-10
            || (only_rounding && sol.imbalance.abs() <= sol.imbalance_allowed),
        "imbalance {} (allowed {})",
        sol.imbalance,
        sol.imbalance_allowed
    );
    assert!(rel(sol.net, sum) <= 1e-12 || (sol.net - sum).abs() <= 1e-12 * scale + 1e-15 * leaving);
}

/// The net radiation equations solved independently, in absolute radiosities (the
/// textbook form, not the library's deviations): `J − (1−ε) Σ F J = ε σT⁴ + (1−ε) ℓ σT_s⁴`
/// for a given temperature, `J − Σ F J = q + ℓ σT_s⁴` for a given flux (ℓ the row's
/// deficit; `sur = None`: no surroundings). Returns (J, G, q, T).
fn reference(
    f: &[f64],
    eps: &[f64],
    cond: &[Condition],
    sur: Option<f64>,
) -> (Vec<f64>, Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = eps.len();
    let e_sur = sur.map_or(0.0, |t| SIGMA * t.powi(4));
    let leak: Vec<f64> = (0..k)
        .map(|i| {
            if sur.is_some() {
                1.0 - (0..k).map(|j| f[i * k + j]).sum::<f64>()
            } else {
                0.0
            }
        })
        .collect();
    let mut a = vec![0.0; k * (k + 1)];
    for i in 0..k {
        let d = match cond[i] {
            Condition::Temperature(_) => 1.0 - eps[i],
            Condition::Flux(_) => 1.0,
        };
        for j in 0..k {
            a[i * (k + 1) + j] = f64::from(u8::from(i == j)) - d * f[i * k + j];
        }
        a[i * (k + 1) + k] = match cond[i] {
            Condition::Temperature(t) => eps[i] * SIGMA * t.powi(4) + d * leak[i] * e_sur,
            Condition::Flux(q) => q + leak[i] * e_sur,
        };
    }
    // Gaussian elimination with partial pivoting on the augmented matrix.
    let w = k + 1;
    for c in 0..k {
        let p = (c..k)
            .max_by(|&x, &y| a[x * w + c].abs().total_cmp(&a[y * w + c].abs()))
            .unwrap();
        for j in 0..w {
            a.swap(p * w + j, c * w + j);
        }
        for i in c + 1..k {
            let l = a[i * w + c] / a[c * w + c];
            for j in c..w {
                a[i * w + j] -= l * a[c * w + j];
            }
        }
    }
    let mut jv = vec![0.0; k];
    for i in (0..k).rev() {
        let mut s = a[i * w + k];
        for j in i + 1..k {
            s -= a[i * w + j] * jv[j];
        }
        jv[i] = s / a[i * w + i];
    }
    let g: Vec<f64> = (0..k)
        .map(|i| (0..k).map(|j| f[i * k + j] * jv[j]).sum::<f64>() + leak[i] * e_sur)
        .collect();
    let q: Vec<f64> = (0..k).map(|i| jv[i] - g[i]).collect();
    let t: Vec<f64> = (0..k)
        .map(|i| match cond[i] {
            Condition::Temperature(t) => t,
            Condition::Flux(q) => ((g[i] + q / eps[i]) / SIGMA).powf(0.25),
        })
        .collect();
    (jv, g, q, t)
}

fn matrix_of(scene: &Scene) -> Matrix {
    matrix::compute_scene(
        scene,
        &MatrixOptions {
            method: Method::Exact,
            ..Default::default()
        },
    )
    .unwrap()
}

/// Two facing plates `w` long and 1 apart, with the surroundings at 0 K.
fn plates(w: f64, e1: f64, t1: f64, e2: f64, t2: f64) -> Scene {
    parse(&format!(
        "#penumbra-scene 2\n0 0 {w:?} 0 name=a emissivity={e1:?} T={t1:?}\n\
         {w:?} 1 0 1 name=b emissivity={e2:?} T={t2:?}\n"
    ))
}

/// Two finite plates with view factor F to each other and 1 − F to black surroundings
/// at 0 K, solved by hand: `J1 = ε1 E1 + ρ1 F J2`, `J2 = ε2 E2 + ρ2 F J1`.
fn two_plates(f: f64, e1: f64, t1: f64, e2: f64, t2: f64) -> f64 {
    let (b1, b2) = (SIGMA * t1.powi(4), SIGMA * t2.powi(4));
    let (r1, r2) = (1.0 - e1, 1.0 - e2);
    let j1 = (e1 * b1 + r1 * f * e2 * b2) / (1.0 - r1 * r2 * f * f);
    let j2 = e2 * b2 + r2 * f * j1;
    e1 * (b1 - f * j2)
}

#[test]
fn long_parallel_plates_approach_the_infinite_plates_formula() {
    let (e1, t1, e2, t2) = (0.8, 1000.0f64, 0.5, 300.0f64);
    let infinite = SIGMA * (t1.powi(4) - t2.powi(4)) / (1.0 / e1 + 1.0 / e2 - 1.0);
    // The first-order coefficient of the limit: 1 − F = 1/w − 1/(2w²) + ..., so the
    // relative deviation tends to c/w with c = −(dq/dF)/q at F = 1, here from a central
    // difference of the finite plates' closed form.
    let h = 1e-6;
    let c = -(two_plates(1.0 + h, e1, t1, e2, t2) - two_plates(1.0 - h, e1, t1, e2, t2))
        / (2.0 * h)
        / infinite;
    let mut last = f64::INFINITY;
    for w in [10.0, 100.0, 1000.0, 10000.0] {
        let sol = heat(&plates(w, e1, t1, e2, t2));
        assert_balanced(&sol);
        // Exact for the finite plates: crossed strings give F = √(1 + 1/w²) − 1/w.
        let f = (1.0 + 1.0 / (w * w)).sqrt() - 1.0 / w;
        let finite = two_plates(f, e1, t1, e2, t2);
        assert!(
            rel(sol.flux[0], finite) < 1e-12,
            "w {w}: {} vs {finite}",
            sol.flux[0]
        );
        // The limit: what leaks out at the ends (1 − F ≈ 1/w of what leaves) makes the
        // flux differ from the infinite plates' by c/w, up to a second-order term.
        let dev = rel(sol.flux[0], infinite);
        assert!(
            (dev * w - c).abs() < 2.0 * c / w.sqrt(),
            "w {w}: deviation {dev}, c {c}"
        );
        assert!(dev < last);
        last = dev;
    }
}

/// Inner regular n-gon of circumradius r1 facing out, outer one of r2 facing in, each
/// one surface (`combine=`) or n surfaces.
fn cylinders(n: usize, r1: f64, r2: f64, inner: &str, outer: &str, combined: bool) -> Scene {
    let mut s = String::from("#penumbra-scene 2\nenclosure=1\n");
    let (p1, p2) = (polygon(n, r1), polygon(n, r2));
    for k in 0..n {
        // Clockwise: the left normal points out.
        let (a, b) = (p1[(k + 1) % n], p1[k]);
        let keys = if !combined {
            format!("name=in{k} {inner}")
        } else if k == 0 {
            format!("name=inner {inner}")
        } else {
            format!(
                "name=in{k} {} combine=inner",
                inner.split(' ').next().unwrap()
            )
        };
        line(&mut s, a, b, &keys);
    }
    for k in 0..n {
        let (a, b) = (p2[k], p2[(k + 1) % n]);
        let keys = if !combined {
            format!("name=out{k} {outer}")
        } else if k == 0 {
            format!("name=outer {outer}")
        } else {
            format!(
                "name=out{k} {} combine=outer",
                outer.split(' ').next().unwrap()
            )
        };
        line(&mut s, a, b, &keys);
    }
    parse(&s)
}

/// The concentric cylinders' closed form, with `a = A1/A2`.
fn cylinders_flux(e1: f64, t1: f64, e2: f64, t2: f64, a: f64) -> f64 {
    SIGMA * (t1.powi(4) - t2.powi(4)) / (1.0 / e1 + a * (1.0 / e2 - 1.0))
}

#[test]
fn concentric_polygons_match_the_concentric_cylinders_formula_exactly() {
    // A convex inner surface sees only the outer one (F12 = 1), and two similar
    // polygons have the perimeter ratio r1/r2: the two-surface formula holds for the
    // polygons exactly, whatever n.
    for (n, e1, t1, e2, t2) in [
        (3, 0.9, 800.0, 0.3, 300.0),
        (16, 0.5, 1200.0, 0.8, 400.0),
        (64, 0.2, 350.0, 0.95, 1000.0),
    ] {
        let (r1, r2) = (1.0, 2.5);
        let scene = cylinders(
            n,
            r1,
            r2,
            &format!("emissivity={e1:?} T={t1:?}"),
            &format!("emissivity={e2:?} T={t2:?}"),
            true,
        );
        let sol = heat(&scene);
        assert_eq!(sol.surroundings, None, "a closed enclosure");
        assert_balanced(&sol);
        let want = cylinders_flux(e1, t1, e2, t2, r1 / r2);
        assert!(
            rel(sol.flux[0], want) < 1e-12,
            "n {n}: {} vs {want}",
            sol.flux[0]
        );
        let a = sol.lengths[0] / sol.lengths[1];
        assert!(rel(a, r1 / r2) < 1e-14);
        assert!(rel(sol.flux[1] * sol.lengths[1], -want * sol.lengths[0]) < 1e-12);
        // Given the inner flux instead of its temperature, the temperature comes back.
        let q_scene = cylinders(
            n,
            r1,
            r2,
            &format!("emissivity={e1:?} q={want:?}"),
            &format!("emissivity={e2:?} T={t2:?}"),
            true,
        );
        let back = heat(&q_scene);
        assert!(
            rel(back.temperature[0], t1) < 1e-12,
            "{}",
            back.temperature[0]
        );
        assert!(back.temperature_error[0] < 1e-9 * t1);
    }
}

#[test]
fn concentric_polygons_side_by_side_give_every_side_the_cylinders_flux() {
    let (n, e1, t1, e2, t2) = (24, 0.7, 900.0, 0.4, 450.0);
    let scene = cylinders(
        n,
        1.0,
        1.6,
        &format!("emissivity={e1:?} T={t1:?}"),
        &format!("emissivity={e2:?} T={t2:?}"),
        false,
    );
    let sol = heat(&scene);
    assert_balanced(&sol);
    // By symmetry every side of the inner polygon has the same radiosity, as one
    // combined surface would.
    let want = cylinders_flux(e1, t1, e2, t2, 1.0 / 1.6);
    for i in 0..n {
        assert!(rel(sol.flux[i], want) < 1e-11, "side {i}: {}", sol.flux[i]);
    }
}

/// A 3-4-5 triangle: bottom `one` (length 3), left `two` (4), hypotenuse `wall`.
fn triangle(one: &str, two: &str, wall: &str) -> Scene {
    parse(&format!(
        "#penumbra-scene 2\nenclosure=1\n0 0 3 0 name=one {one}\n3 0 0 4 name=wall {wall}\n\
         0 4 0 0 name=two {two}\n"
    ))
}

#[test]
fn three_surface_enclosure_with_a_reradiating_wall_matches_the_textbook_network() {
    let (e1, t1, e2, t2) = (0.6, 1000.0f64, 0.4, 500.0f64);
    let (a1, a2, ar) = (3.0, 4.0, 5.0);
    // Crossed strings in a triangle: F_ij = (L_i + L_j − L_k) / (2 L_i).
    let f12 = (a1 + a2 - ar) / (2.0 * a1);
    let f1r = (a1 + ar - a2) / (2.0 * a1);
    let f2r = (a2 + ar - a1) / (2.0 * a2);
    let (b1, b2) = (SIGMA * t1.powi(4), SIGMA * t2.powi(4));
    // The network: surface resistances, the direct space resistance 1/(A1 F12) in
    // parallel with the two through the wall's node, which floats.
    let (r1, r2) = ((1.0 - e1) / (e1 * a1), (1.0 - e2) / (e2 * a2));
    let (r12, r1r, r2r) = (1.0 / (a1 * f12), 1.0 / (a1 * f1r), 1.0 / (a2 * f2r));
    let space = 1.0 / (1.0 / r12 + 1.0 / (r1r + r2r));
    let power = (b1 - b2) / (r1 + space + r2);
    let j1 = b1 - power * r1;
    let j2 = b2 + power * r2;
    let jr = (j1 / r1r + j2 / r2r) / (1.0 / r1r + 1.0 / r2r);
    let tr = (jr / SIGMA).powf(0.25);
    // The wall's emissivity changes nothing: it re-radiates all it receives.
    for er in [0.3, 0.9] {
        let sol = heat(&triangle(
            &format!("emissivity={e1:?} T={t1:?}"),
            &format!("emissivity={e2:?} T={t2:?}"),
            &format!("emissivity={er:?} q=0"),
        ));
        assert_balanced(&sol);
        let by = |n: &str| sol.names.iter().position(|x| x == n).unwrap();
        assert!(rel(sol.flux[by("one")] * a1, power) < 1e-12);
        assert!(rel(sol.flux[by("two")] * a2, -power) < 1e-12);
        assert!(
            rel(sol.temperature[by("wall")], tr) < 1e-12,
            "{} vs {tr}",
            sol.temperature[by("wall")]
        );
        assert!(rel(sol.radiosity[by("wall")], jr) < 1e-12);
        assert_eq!(sol.flux[by("wall")], 0.0);
        assert!(
            rel(sol.irradiation[by("wall")], jr) < 1e-12,
            "G = J on a re-radiating wall"
        );
    }
}

/// The duct's cross-section: a w × h rectangle, bottom, right, top, left.
fn duct(w: f64, h: f64, keys: [&str; 4], closed: bool, order_reversed: bool) -> Scene {
    let c = [
        DVec2::new(0.0, 0.0),
        DVec2::new(w, 0.0),
        DVec2::new(w, h),
        DVec2::new(0.0, h),
    ];
    let names = ["bottom", "right", "top", "left"];
    let mut lines = Vec::new();
    for k in 0..4 {
        if keys[k].is_empty() {
            continue;
        }
        let mut s = String::new();
        line(
            &mut s,
            c[k],
            c[(k + 1) % 4],
            &format!("name={} {}", names[k], keys[k]),
        );
        lines.push(s);
    }
    if order_reversed {
        lines.reverse();
    }
    let head = if closed {
        "#penumbra-scene 2\nenclosure=1\n"
    } else {
        "#penumbra-scene 2\nsurroundings=300\n"
    };
    parse(&(head.to_string() + &lines.concat()))
}

const DUCT: [&str; 4] = [
    "emissivity=0.8 T=1200",
    "emissivity=0.7 q=5000",
    "emissivity=0.6 T=400",
    "emissivity=0.5 q=0",
];

#[test]
fn long_duct_matches_an_independent_solve_of_the_same_equations() {
    let (w, h) = (2.0f64, 1.0f64);
    let scene = duct(w, h, DUCT, true, false);
    let sol = heat(&scene);
    assert_balanced(&sol);
    // Crossed strings for a rectangle, independently of the library's matrix.
    let d = (w * w + h * h).sqrt();
    let len = [w, h, w, h];
    let mut f = vec![0.0; 16];
    for i in 0..4 {
        let (li, lo) = (len[i], len[(i + 1) % 4]);
        f[i * 4 + (i + 1) % 4] = (li + lo - d) / (2.0 * li);
        f[i * 4 + (i + 3) % 4] = (li + lo - d) / (2.0 * li);
        f[i * 4 + (i + 2) % 4] = (2.0 * d - 2.0 * lo) / (2.0 * li);
    }
    let eps = [0.8, 0.7, 0.6, 0.5];
    let cond = [
        Condition::Temperature(1200.0),
        Condition::Flux(5000.0),
        Condition::Temperature(400.0),
        Condition::Flux(0.0),
    ];
    let (j, g, q, t) = reference(&f, &eps, &cond, None);
    for i in 0..4 {
        assert!(rel(sol.radiosity[i], j[i]) < 1e-12, "J {i}");
        assert!(rel(sol.irradiation[i], g[i]) < 1e-12, "G {i}");
        assert!(rel(sol.temperature[i], t[i]) < 1e-12, "T {i}");
        assert!(
            (sol.flux[i] - q[i]).abs() < 1e-10 * j[0],
            "q {i}: {} vs {}",
            sol.flux[i],
            q[i]
        );
    }
    // The U-channel: the top open to surroundings at 300 K.
    let open = duct(w, h, [DUCT[0], DUCT[1], "", DUCT[3]], false, false);
    let sol = heat(&open);
    assert_eq!(sol.surroundings, Some(300.0));
    assert_balanced(&sol);
    let keep = [0, 1, 3];
    let f3: Vec<f64> = keep
        .iter()
        .flat_map(|&i| keep.iter().map(move |&j| (i, j)))
        .map(|(i, j)| f[i * 4 + j])
        .collect();
    let (e3, c3) = ([eps[0], eps[1], eps[3]], [cond[0], cond[1], cond[3]]);
    let (j, _, q, t) = reference(&f3, &e3, &c3, Some(300.0));
    for i in 0..3 {
        assert!(rel(sol.radiosity[i], j[i]) < 1e-12, "open J {i}");
        assert!(rel(sol.temperature[i], t[i]) < 1e-12, "open T {i}");
        assert!((sol.flux[i] - q[i]).abs() < 1e-10 * j[0], "open q {i}");
    }
    assert!(
        sol.to_surroundings > 0.0,
        "the open duct loses heat to 300 K"
    );
}

#[test]
fn results_do_not_depend_on_the_order_the_surfaces_are_listed_in() {
    for closed in [true, false] {
        let keys = if closed {
            DUCT
        } else {
            [DUCT[0], DUCT[1], "", DUCT[3]]
        };
        let a = heat(&duct(2.0, 1.0, keys, closed, false));
        let b = heat(&duct(2.0, 1.0, keys, closed, true));
        let scale = a.radiosity.iter().cloned().fold(0.0, f64::max);
        for (i, name) in a.names.iter().enumerate() {
            let k = b.names.iter().position(|x| x == name).unwrap();
            assert!(rel(a.temperature[i], b.temperature[k]) < 1e-13, "{name}");
            for (x, y) in [
                (a.flux[i], b.flux[k]),
                (a.radiosity[i], b.radiosity[k]),
                (a.irradiation[i], b.irradiation[k]),
            ] {
                assert!((x - y).abs() < 1e-13 * scale, "{name}: {x} vs {y}");
            }
        }
    }
}

#[test]
fn near_equal_temperatures_keep_their_flux_to_twelve_digits() {
    // 300 K and 300.000001 K: σ(T1⁴ − T2⁴) is 6e-6 of σT⁴, so a solve for absolute
    // radiosities would keep only about ten of its sixteen digits; the deviations keep
    // nearly all of them.
    let t2 = 300.0f64;
    let t1 = t2 + 1e-6;
    let d = t1 - t2; // exact (Sterbenz)
    let diff = d * (t1 + t2) * (t1 * t1 + t2 * t2);
    for (e1, e2) in [(0.9, 0.1), (1.0, 1.0), (0.05, 0.5)] {
        let scene = cylinders(
            8,
            1.0,
            3.0,
            &format!("emissivity={e1:?} T={t1:?}"),
            &format!("emissivity={e2:?} T={t2:?}"),
            true,
        );
        let sol = heat(&scene);
        let want = SIGMA * diff / (1.0 / e1 + (1.0 / 3.0) * (1.0 / e2 - 1.0));
        assert!(
            rel(sol.flux[0], want) < 1e-12,
            "ε {e1},{e2}: {} vs {want}",
            sol.flux[0]
        );
        // Not a case that any method passes: the textbook solve for absolute
        // radiosities, on the same matrix, is off by about 1e-8 here.
        let (_, _, q, _) = reference(&matrix_of(&scene).f, &sol.emissivity, &sol.conditions, None);
        assert!(
            rel(q[0], want) > 1e-10,
            "ε {e1},{e2}: absolute form {}",
            rel(q[0], want)
        );
        assert!(sol.flux_error[0] < 1e-9 * want.abs());
        assert_balanced(&sol);
    }
}

#[test]
fn black_and_near_black_surfaces_stay_accurate() {
    for e in [1.0, 1.0 - 1e-12, 0.999999] {
        let scene = cylinders(
            12,
            1.0,
            2.0,
            &format!("emissivity={e:?} T=1000"),
            &format!("emissivity={e:?} T=500"),
            true,
        );
        let sol = heat(&scene);
        let want = cylinders_flux(e, 1000.0, e, 500.0, 0.5);
        assert!(rel(sol.flux[0], want) < 1e-12, "ε {e}");
        if e == 1.0 {
            // A black surface's radiosity is its emissive power, exactly as computed.
            assert!(rel(sol.radiosity[0], SIGMA * 1e12) < 1e-14);
        }
    }
}

#[test]
fn a_near_adiabatic_surface_returns_its_tiny_flux_when_given_its_temperature() {
    // The right wall of the duct loses 1e-9 W/m² net: its temperature, fed back as a
    // condition, must give that flux back to within its error estimate.
    let keys = [DUCT[0], "emissivity=0.7 q=1e-9", DUCT[2], DUCT[3]];
    let sol = heat(&duct(2.0, 1.0, keys, true, false));
    let t = sol.temperature[1];
    let again = heat(&duct(
        2.0,
        1.0,
        [
            DUCT[0],
            &format!("emissivity=0.7 T={t:?}"),
            DUCT[2],
            DUCT[3],
        ],
        true,
        false,
    ));
    // T carries 1e-16 of relative rounding: σT⁴ then moves by ~4e-16 × 1.5e5 W/m².
    let slack = again.flux_error[1] + 8.0 * f64::EPSILON * SIGMA * t.powi(4);
    assert!(
        (again.flux[1] - 1e-9).abs() <= slack,
        "{} (slack {slack})",
        again.flux[1]
    );
}

#[test]
fn temperatures_at_the_ends_of_the_range_neither_overflow_nor_lose_digits() {
    // The floor applies to the hottest temperature the inputs give: at the small end
    // the outer surface's 1e-70 K, the inner one colder.
    for (t1, t2) in [(1e70f64, 5e69f64), (5e-71, 1e-70), (1e70, 0.0)] {
        let scene = cylinders(
            6,
            1.0,
            2.0,
            &format!("emissivity=0.6 T={t1:?}"),
            &format!("emissivity=0.3 T={t2:?}"),
            true,
        );
        let sol = heat(&scene);
        // σT⁴ is finite and normal at both ends (5.7e272 and 5.7e-288 W/m²).
        let want =
            SIGMA * t1.powi(4) * (1.0 - (t2 / t1).powi(4)) / (1.0 / 0.6 + 0.5 * (1.0 / 0.3 - 1.0));
        assert!(want.is_normal());
        assert!(
            rel(sol.flux[0], want) < 1e-12,
            "T {t1}: {} vs {want}",
            sol.flux[0]
        );
        assert!(sol.radiosity.iter().all(|x| x.is_finite()));
        assert_balanced(&sol);
        // The flux given back gives the temperature back.
        let back = heat(&cylinders(
            6,
            1.0,
            2.0,
            &format!("emissivity=0.6 q={:?}", sol.flux[0]),
            &format!("emissivity=0.3 T={t2:?}"),
            true,
        ));
        assert!(
            rel(back.temperature[0], t1) < 1e-12,
            "{} vs {t1}",
            back.temperature[0]
        );
    }
    // Below the range's floor every flux would be subnormal: refused, not rounded away.
    let cold = cylinders(6, 1.0, 2.0, "T=1e-71", "T=5e-72", true);
    assert_eq!(
        thermal::heat(&cold, &exact()),
        Err(ThermalError::TooCold(1e-71))
    );
}

#[test]
fn view2d_files_run_end_to_end() {
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/vs2");
    let mut files: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| p.extension().is_some_and(|e| e == "vs2"))
        .collect();
    files.sort();
    assert!(files.len() >= 16);
    for path in files {
        let scene = Scene::load(&path).unwrap();
        let first = scene.surfaces[0].name.clone();
        let m = matrix_of(&scene);
        for rest in [Condition::Temperature(300.0), Condition::Flux(0.0)] {
            let opts = ThermalOptions {
                conditions: vec![(first.clone(), Condition::Temperature(1000.0))],
                rest: Some(rest),
                ..exact()
            };
            let sol = match thermal::solve_scene(&scene, &m, &opts) {
                Ok(s) => s,
                // A q=0 surface that sees nothing but others like it is refused.
                Err(ThermalError::Unanchored { .. }) if rest == Condition::Flux(0.0) => continue,
                Err(e) => panic!("{}: {e}", path.display()),
            };
            assert_balanced(&sol);
            if sol.surroundings.is_none() {
                let scale: f64 = sol
                    .lengths
                    .iter()
                    .zip(&sol.flux)
                    .map(|(a, q)| (a * q).abs())
                    .sum();
                assert!(
                    sol.net.abs() <= 1e-10 * scale,
                    "{}: closed, net {}",
                    path.display(),
                    sol.net
                );
            }
            // The same equations, solved independently on the same matrix.
            let (j, _, _, t) = reference(&m.f, &sol.emissivity, &sol.conditions, sol.surroundings);
            for i in 0..sol.names.len() {
                assert!(
                    rel(sol.radiosity[i], j[i]) < 1e-9,
                    "{}: J {i}",
                    path.display()
                );
                assert!(
                    rel(sol.temperature[i], t[i]) < 1e-9,
                    "{}: T {i}",
                    path.display()
                );
            }
        }
    }
}

#[test]
fn the_error_estimate_of_sampled_view_factors_covers_their_actual_error() {
    // A box with a cloud of opaque occluders: sampled view factors to 1e-3, against the
    // exact ones.
    let mut s = String::from("#penumbra-scene 2\nsurroundings=250\n");
    s.push_str("0 0 4 0 name=floor emissivity=0.9 T=900\n");
    s.push_str("4 0 4 3 name=right emissivity=0.6 q=0\n");
    s.push_str("4 3 0 3 name=ceiling emissivity=0.4 T=350\n");
    s.push_str("0 3 0 0 name=left emissivity=0.8 q=-2000\n");
    let mut rng = penumbra::scene::generate::Rng::new(7);
    for _ in 0..40 {
        let (x, y, a) = (rng.range(0.5, 3.5), rng.range(0.5, 2.5), rng.range(0.0, PI));
        let (dx, dy) = (0.1 * a.cos(), 0.1 * a.sin());
        let _ = writeln!(s, "{:?} {:?} {:?} {:?}", x - dx, y - dy, x + dx, y + dy);
    }
    let scene = parse(&s);
    let truth = heat(&scene);
    assert_balanced(&truth);
    for max_error in [1e-2, 1e-4] {
        let opts = ThermalOptions {
            matrix: MatrixOptions {
                method: Method::Sampled,
                max_error: Some(max_error),
                ..Default::default()
            },
            ..Default::default()
        };
        let est = thermal::heat(&scene, &opts).unwrap();
        assert!(!est.view_factors_exact);
        for i in 0..4 {
            let dt = (est.temperature[i] - truth.temperature[i]).abs();
            let dq = (est.flux[i] - truth.flux[i]).abs();
            assert!(
                dt <= est.temperature_error[i],
                "{max_error}: T {i}: {dt} > {}",
                est.temperature_error[i]
            );
            assert!(
                dq <= est.flux_error[i],
                "{max_error}: q {i}: {dq} > {}",
                est.flux_error[i]
            );
        }
        // Not vacuous: the largest estimate is within a hundred times the largest actual
        // error (10 to 20 times, measured; a surface whose errors cancel can be 200
        // times below its own).
        let worst = |v: Vec<f64>| v.into_iter().fold(0.0, f64::max);
        let actual = worst(
            (0..4)
                .map(|i| (est.temperature[i] - truth.temperature[i]).abs())
                .collect(),
        );
        let estimate = worst(est.temperature_error.clone());
        assert!(
            estimate < 100.0 * actual,
            "{max_error}: {estimate} vs {actual}"
        );
    }
    // From the exact sweep the estimate is the rounding alone.
    assert!(truth.temperature_error.iter().all(|e| *e < 1e-9));
}

/// A box 3 × 2 with a two-sided plate inside, for the property test.
fn box_with_plate(conds: &[String; 6]) -> Scene {
    parse(&format!(
        "#penumbra-scene 2\nenclosure=1\n\
         0 0 3 0 name=floor {}\n3 0 3 2 name=right {}\n3 2 0 2 name=ceiling {}\n\
         0 2 0 0 name=left {}\n1 1 2 1.2 name=up {}\n2 1.2 1 1 name=down {}\n",
        conds[0], conds[1], conds[2], conds[3], conds[4], conds[5]
    ))
}

proptest! {
    #![proptest_config(Config {
        cases: 48,
        rng_seed: RngSeed::Fixed(0x7e47),
        ..Config::default()
    })]

    /// Random emissivities and conditions (at least one temperature) in a closed box
    /// with a plate: the balance closes, and giving each surface of given flux the
    /// temperature the solve found gives its flux back.
    #[test]
    fn solving_again_with_the_found_temperatures_gives_the_fluxes_back(
        eps in proptest::collection::vec(0.05f64..=1.0, 6),
        temps in proptest::collection::vec(200.0f64..1500.0, 6),
        flux in proptest::collection::vec(-3000.0f64..3000.0, 6),
        kinds in proptest::collection::vec(any::<bool>(), 6),
    ) {
        let mut kinds = kinds;
        kinds[0] = true;
        let conds: [String; 6] = std::array::from_fn(|i| {
            if kinds[i] {
                format!("emissivity={:?} T={:?}", eps[i], temps[i])
            } else {
                format!("emissivity={:?} q={:?}", eps[i], flux[i])
            }
        });
        let scene = box_with_plate(&conds);
        let sol = match thermal::heat(&scene, &exact()) {
            Ok(s) => s,
            // Random fluxes can ask a surface to absorb more than reaches it.
            Err(ThermalError::Unreachable { .. }) => return Ok(()),
            Err(e) => panic!("{e}"),
        };
        assert_balanced(&sol);
        let again: [String; 6] = std::array::from_fn(|i| {
            format!("emissivity={:?} T={:?}", eps[i], sol.temperature[i])
        });
        let back = thermal::heat(&box_with_plate(&again), &exact()).unwrap();
        let scale = sol.radiosity.iter().cloned().fold(0.0, f64::max);
        for i in 0..6 {
            if !kinds[i] {
                prop_assert!((back.flux[i] - flux[i]).abs() <= 1e-9 * scale,
                    "surface {i}: {} vs {}", back.flux[i], flux[i]);
            }
        }
    }
}

#[test]
fn the_answer_has_the_same_bits_on_any_number_of_threads() {
    // 128 surfaces: the factorisation's trailing updates run in parallel.
    let scene = cylinders(
        64,
        1.0,
        1.7,
        "emissivity=0.3 T=700",
        "emissivity=0.6 q=-50",
        false,
    );
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| heat(&scene))
    };
    let (one, two, three) = (on(1), on(2), on(3));
    assert_eq!(one, two);
    assert_eq!(one, three);
}

#[test]
fn the_notes_say_which_model_of_the_surroundings_applies() {
    // Marked closed, closed, and given surroundings: not used, and said so.
    let closed = parse(
        "#penumbra-scene 2\nenclosure=1\nsurroundings=300\n0 0 1 0 name=a T=400\n\
         1 0 1 1 name=b q=0\n1 1 0 1 name=c T=300\n0 1 0 0 name=d q=0\n",
    );
    let sol = heat(&closed);
    assert_eq!(sol.surroundings, None);
    assert!(
        sol.notes.iter().any(|n| n.contains("not used")),
        "{:?}",
        sol.notes
    );
    // Marked closed with a gap: treated as open, at the surroundings' temperature.
    let gap = parse(
        "#penumbra-scene 2\nenclosure=1\nsurroundings=300\n0 0 1 0 name=a T=400\n\
         1 0 1 0.8 name=b q=0\n1 1 0 1 name=c T=300\n0 1 0 0 name=d q=0\n",
    );
    let sol = heat(&gap);
    assert_eq!(sol.surroundings, Some(300.0));
    assert!(
        sol.notes.iter().any(|n| n.contains("do not close")),
        "{:?}",
        sol.notes
    );
    assert!(sol.to_surroundings.abs() > 0.0);
    assert_balanced(&sol);
    // A lighting scene run thermally: its emission= is not used, and said so; a union
    // of surfaces of different emissivities takes the length-weighted mean reflectance.
    let lit = parse(
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=a emission=5 emissivity=0.5\n\
         1 0 2 0 name=a2 emissivity=0.9 combine=a\n2 0 2 1 name=b\n2 1 0 1 name=c\n0 1 0 0 name=d\n",
    );
    let opts = ThermalOptions {
        conditions: vec![("a".into(), Condition::Temperature(600.0))],
        rest: Some(Condition::Temperature(300.0)),
        ..exact()
    };
    let sol = thermal::heat(&lit, &opts).unwrap();
    assert!(
        sol.notes.iter().any(|n| n.contains("emission=")),
        "{:?}",
        sol.notes
    );
    assert!(
        (sol.emissivity[0] - 0.7).abs() < 1e-15,
        "{}",
        sol.emissivity[0]
    );
    assert_eq!(sol.lengths[0], 2.0);
    assert_balanced(&sol);
}
