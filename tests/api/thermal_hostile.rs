//! Every refusal of `enclosure::thermal` (docs/design.md §12): problems with no solution
//! or no unique one, options that name no surface, values out of range, broken
//! matrices, totals that overflow; each one error naming the surface or the value.

use penumbra::enclosure::matrix::{Matrix, MatrixOptions, Method};
use penumbra::enclosure::thermal::{
    self, Condition, Surroundings, ThermalError, ThermalInput, ThermalOptions,
};
use penumbra::scene::{self, Scene};

fn parse(text: &str) -> Scene {
    scene::parse(text.as_bytes(), "t.scene").unwrap_or_else(|e| panic!("{e}"))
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

fn refused(scene: &Scene, opts: &ThermalOptions) -> ThermalError {
    match thermal::heat(scene, opts) {
        Ok(s) => panic!("should be refused, got {s:?}"),
        Err(e) => {
            let msg = e.to_string();
            assert!(!msg.contains('\n') && !msg.is_empty(), "{msg}");
            e
        }
    }
}

/// A closed unit box, its walls with the given keys (bottom, right, top, left).
fn closed_box(keys: [&str; 4]) -> Scene {
    parse(&format!(
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=bottom {}\n1 0 1 1 name=right {}\n\
         1 1 0 1 name=top {}\n0 1 0 0 name=left {}\n",
        keys[0], keys[1], keys[2], keys[3]
    ))
}

#[test]
fn a_closed_enclosure_without_a_temperature_is_refused() {
    let e = refused(&closed_box(["q=10", "q=-10", "q=0", "q=0"]), &exact());
    assert_eq!(e, ThermalError::NoTemperature { closed: true });
    assert!(
        e.to_string().contains("give at least one surface T="),
        "{e}"
    );
    // Geometrically closed but not marked: nothing leaves, so nothing fixes the level.
    let open = parse(
        "#penumbra-scene 2\n0 0 1 0 name=bottom q=0\n1 0 1 1 name=right q=0\n\
         1 1 0 1 name=top q=0\n0 1 0 0 name=left q=0\n",
    );
    assert_eq!(
        refused(&open, &exact()),
        ThermalError::NoTemperature { closed: false }
    );
}

#[test]
fn an_open_scene_of_given_fluxes_takes_its_temperature_from_the_surroundings() {
    // Adiabatic walls of a U-channel open to 300 K surroundings: equilibrium at 300 K.
    let s = parse(
        "#penumbra-scene 2\nsurroundings=300\n0 0 2 0 name=bottom emissivity=0.3 q=0\n\
         2 0 2 1 name=right emissivity=0.8 q=0\n0 1 0 0 name=left q=0\n",
    );
    let sol = thermal::heat(&s, &exact()).unwrap();
    for t in &sol.temperature {
        assert!((t - 300.0).abs() < 1e-12, "{t}");
    }
}

#[test]
fn surfaces_of_given_flux_sealed_off_from_every_temperature_are_refused_by_name() {
    // A small box inside a big one: its inner faces see only each other.
    let s = parse(
        "#penumbra-scene 2\n0 0 10 0 name=floor T=500\n10 0 10 10 name=east T=300\n\
         10 10 0 10 name=roof q=0\n0 10 0 0 name=west q=0\n\
         4 4 6 4 name=i1 q=0\n6 4 6 6 name=i2 q=1\n6 6 4 6 name=i3 q=0\n4 6 4 4 name=i4 q=-1\n",
    );
    let e = refused(&s, &exact());
    assert_eq!(
        e,
        ThermalError::Unanchored {
            count: 4,
            names: "i1, i2, i3, i4".into()
        }
    );
    assert!(e.to_string().contains("give one of them T="), "{e}");
}

#[test]
fn a_flux_that_asks_a_surface_to_absorb_more_than_it_receives_is_refused() {
    let e = refused(
        &closed_box(["T=300", "emissivity=0.5 q=-1e6", "T=300", "T=300"]),
        &exact(),
    );
    let ThermalError::Unreachable {
        index,
        ref name,
        flux,
        emissive_power,
    } = e
    else {
        panic!("{e:?}");
    };
    assert_eq!((index, name.as_str(), flux), (1, "right", -1e6));
    // About G + q/ε with G near σ 300⁴ = 459 W/m² and q/ε = -2e6.
    assert!(emissive_power < -1e6, "{e}");
    assert!(e.to_string().contains("q >= -ε G"), "{e}");
}

#[test]
fn options_that_name_no_surface_a_combined_one_or_one_twice_are_refused_before_the_matrix() {
    let s = parse(
        "#penumbra-scene 2\nenclosure=1\n0 0 1 0 name=a\n1 0 1 1 name=b\n1 1 0 1 name=c combine=b\n\
         0 1 0 0 name=d\n",
    );
    let with = |conditions: Vec<(&str, Condition)>, rest| ThermalOptions {
        conditions: conditions
            .into_iter()
            .map(|(n, c)| (n.to_string(), c))
            .collect(),
        rest,
        ..exact()
    };
    let t = Condition::Temperature(300.0);
    assert_eq!(
        refused(&s, &with(vec![("zz", t)], Some(t))),
        ThermalError::UnknownSurface("zz".into())
    );
    assert_eq!(
        refused(&s, &with(vec![("c", t)], Some(t))),
        ThermalError::CombinedSurface {
            name: "c".into(),
            into: "b".into()
        }
    );
    assert_eq!(
        refused(
            &s,
            &with(vec![("a", t), ("a", Condition::Flux(0.0))], Some(t))
        ),
        ThermalError::DuplicateCondition("a".into())
    );
    // The file gives no condition and the options leave d without one.
    assert_eq!(
        refused(&s, &with(vec![("a", t), ("b", t)], None)),
        ThermalError::MissingCondition {
            index: 3,
            name: "d".into()
        }
    );
    // Out of range through the options, as in the file.
    for (c, key) in [
        (Condition::Temperature(-1.0), "T"),
        (Condition::Temperature(f64::NAN), "T"),
        (Condition::Temperature(2e70), "T"),
        (Condition::Flux(f64::INFINITY), "q"),
        (Condition::Flux(-2e273), "q"),
    ] {
        let e = refused(&s, &with(vec![("a", c)], Some(t)));
        assert!(
            matches!(e, ThermalError::Condition { index: 0, key: k, .. } if k == key),
            "{e:?}"
        );
        let e = refused(&s, &with(vec![], Some(c)));
        assert!(matches!(e, ThermalError::Condition { .. }), "rest: {e:?}");
    }
    for t_sur in [-1.0, f64::NAN, 1.5e70] {
        let opts = ThermalOptions {
            surroundings: Some(t_sur),
            rest: Some(t),
            ..exact()
        };
        assert!(matches!(refused(&s, &opts), ThermalError::Surroundings(_)));
    }
    let none = parse("0 0 1 0\n");
    assert_eq!(refused(&none, &exact()), ThermalError::NoSurfaces);
}

#[test]
fn totals_that_overflow_are_refused() {
    let s = parse("#penumbra-scene 2\n0 0 1e150 0 name=a T=1e70\n1e150 1e149 0 1e149 name=b T=0\n");
    assert_eq!(refused(&s, &exact()), ThermalError::TotalOverflow);
}

fn matrix(names: &[&str], lengths: &[f64], f: Vec<f64>) -> Matrix {
    let k = names.len();
    Matrix {
        names: names.iter().map(|s| s.to_string()).collect(),
        lengths: lengths.to_vec(),
        error_estimate: vec![0.0; k * k],
        f,
        exact: true,
        directions: 0,
        time_s: 0.0,
    }
}

#[test]
fn solve_refuses_inputs_that_do_not_fit_the_matrix_or_are_broken() {
    let m = matrix(&["a", "b"], &[1.0, 1.0], vec![0.0, 1.0, 1.0, 0.0]);
    let good = ThermalInput {
        reflectance: vec![0.0, 0.5],
        conditions: vec![Condition::Temperature(400.0), Condition::Temperature(300.0)],
        surroundings: Surroundings::Closed,
        notes: vec![],
    };
    let sol = thermal::solve(&m, &good).unwrap();
    let want = 5.670374419e-8 * (400f64.powi(4) - 300f64.powi(4)) / (1.0 + 1.0 / 0.5 - 1.0);
    assert!((sol.flux[0] - want).abs() < 1e-12 * want);
    let run = |m: &Matrix, input: &ThermalInput| thermal::solve(m, input).unwrap_err();
    let mut short = good.clone();
    short.reflectance.pop();
    assert_eq!(
        run(&m, &short),
        ThermalError::Shape {
            what: "reflectance",
            got: 1,
            want: 2
        }
    );
    let mut bad = good.clone();
    bad.reflectance[1] = 1.0;
    assert!(matches!(
        run(&m, &bad),
        ThermalError::Reflectance { index: 1, .. }
    ));
    bad.reflectance[1] = f64::NAN;
    assert!(matches!(
        run(&m, &bad),
        ThermalError::Reflectance { index: 1, .. }
    ));
    let mut nan = m.clone();
    nan.f[1] = f64::NAN;
    assert!(matches!(
        run(&nan, &good),
        ThermalError::BadViewFactor { row: 0, col: 1, .. }
    ));
    let mut est = m.clone();
    est.error_estimate[2] = -1.0;
    assert!(matches!(
        run(&est, &good),
        ThermalError::BadViewFactor { row: 1, col: 0, .. }
    ));
    let mut len = m.clone();
    len.lengths[0] = 0.0;
    assert!(matches!(
        run(&len, &good),
        ThermalError::BadLength { index: 0, .. }
    ));
    let mut sur = good.clone();
    sur.surroundings = Surroundings::At(-3.0);
    assert_eq!(run(&m, &sur), ThermalError::Surroundings(-3.0));
    let empty = matrix(&[], &[], vec![]);
    let none = ThermalInput {
        reflectance: vec![],
        conditions: vec![],
        surroundings: Surroundings::Closed,
        notes: vec![],
    };
    assert_eq!(run(&empty, &none), ThermalError::NoSurfaces);
    // Every temperature below the range's floor.
    let mut cold = good.clone();
    cold.conditions = vec![Condition::Temperature(1e-71), Condition::Temperature(0.0)];
    assert_eq!(run(&m, &cold), ThermalError::TooCold(1e-71));
    // Everything at 0 K: the answer is 0, exactly.
    cold.conditions = vec![Condition::Temperature(0.0), Condition::Flux(0.0)];
    let zero = thermal::solve(&m, &cold).unwrap();
    assert!(zero.temperature.iter().chain(&zero.flux).all(|x| *x == 0.0));
}

#[test]
fn a_matrix_whose_rows_exceed_one_can_make_the_system_singular() {
    // Two surfaces of given flux that each send everything to the other, and a third
    // half again: rows above 1, which no scene gives, and a singular system that the
    // structural check lets through.
    let m = matrix(
        &["a", "b", "c"],
        &[1.0, 1.0, 1.0],
        vec![0.0, 1.0, 0.5, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0],
    );
    let input = ThermalInput {
        reflectance: vec![0.0; 3],
        conditions: vec![
            Condition::Flux(1.0),
            Condition::Flux(0.0),
            Condition::Temperature(300.0),
        ],
        surroundings: Surroundings::Closed,
        notes: vec![],
    };
    assert!(matches!(
        thermal::solve(&m, &input),
        Err(ThermalError::Singular { .. })
    ));
}
