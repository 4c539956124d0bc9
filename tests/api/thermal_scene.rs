//! The thermal rules of `formats/scene.md` §11 (S-THERMAL, S-SURROUNDINGS), and their
//! place in S-KEYS, S-ORDER and S-WRITE, through `penumbra::scene::parse`: every value
//! refused with one located error, and the canonical text read back bit for bit.

use penumbra::scene::{parse, Condition, Scene, SceneError, Thermal, MAX_FLUX, MAX_TEMPERATURE};

const F: &str = "s.txt";
const V2: &str = "#penumbra-scene 2\n";

fn ok(text: &str) -> Scene {
    parse(text.as_bytes(), F).unwrap_or_else(|e| panic!("{text:?}: {e}"))
}

/// `(line, column, message)` of the error of `text`, which must be refused.
fn err_at(text: &str) -> (usize, usize, String, SceneError) {
    let e = match parse(text.as_bytes(), F) {
        Ok(_) => panic!("{text:?} should be refused"),
        Err(e) => e,
    };
    let (file, line, column) = e.location();
    assert_eq!(file, F);
    let msg = e.to_string();
    assert!(!msg.contains('\n'), "one line: {msg}");
    assert!(msg.starts_with(&format!("{F}:{line}:{column}: ")), "{msg}");
    (line, column, msg, e)
}

#[test]
fn s_thermal_keys_give_a_temperature_or_a_flux() {
    let s = ok(&format!(
        "{V2}0 0 1 0 name=a emissivity=0.5 T=300\n1 1 0 1 name=b q=-2.5e3\n2 0 3 0 name=c q=-0\n"
    ));
    assert_eq!(
        s.thermal.conditions,
        vec![
            Some(Condition::Temperature(300.0)),
            Some(Condition::Flux(-2500.0)),
            Some(Condition::Flux(0.0)),
        ]
    );
    // -0 is 0, as for every value.
    assert!(s.thermal.condition(2).unwrap().value().is_sign_positive());
    assert_eq!(s.surfaces[0].reflectance, 0.5);
    assert_eq!(s.thermal.surroundings, None);
    // A file without thermal keys has none.
    let plain = ok(&format!("{V2}0 0 1 0 name=a\n"));
    assert_eq!(plain.thermal, Thermal::default());
    assert!(!plain.thermal.has_conditions());
}

#[test]
fn s_thermal_the_ends_of_the_ranges_are_accepted() {
    for (k, v) in [
        ("T", "0"),
        ("T", "1e70"),
        ("q", "1e273"),
        ("q", "-1e273"),
        ("T", "1e-300"),
    ] {
        let s = ok(&format!("{V2}0 0 1 0 name=a {k}={v}\n"));
        assert_eq!(s.thermal.condition(0).unwrap().key(), k);
    }
    assert_eq!(MAX_TEMPERATURE, 1e70);
    assert_eq!(MAX_FLUX, 1e273);
}

#[test]
fn s_thermal_bad_values_are_refused_at_their_field() {
    // Column of the T=/q= field: after "0 0 1 0 name=a " (16 characters).
    for (field, why) in [
        ("T=-1", "outside [0, 1e70]"),
        ("T=-1e-300", "outside [0, 1e70]"),
        ("T=1.0000000001e70", "outside [0, 1e70]"),
        ("q=2e273", "outside [-1e273, 1e273]"),
        ("q=-2e273", "outside [-1e273, 1e273]"),
        ("T=nan", "not a number"),
        ("q=NaN", "not a number"),
        ("T=inf", "not a number"),
        ("q=-infinity", "not a number"),
        ("T=300K", "not a number"),
        ("T=1e999", "overflows"),
        ("q=0x10", "not a number"),
        ("T=", "no value after '='"),
    ] {
        let (line, column, msg, _) = err_at(&format!("{V2}0 0 1 0 name=a {field}\n"));
        assert_eq!((line, column), (2, 16), "{field}: {msg}");
        assert!(msg.contains(why), "{field}: {msg}");
        if !field.ends_with('=') {
            assert!(msg.contains(&field[..1]), "names the key: {msg}");
        }
    }
}

#[test]
fn s_thermal_one_condition_per_surface_and_not_beside_emission() {
    for (keys, second, other) in [
        ("T=300 q=0", 22, "T"),
        ("q=0 T=300", 20, "q"),
        ("emission=1 T=300", 27, "emission"),
        ("T=300 emission=1", 22, "T"),
        ("q=5 emission=1", 20, "q"),
    ] {
        let (line, column, msg, e) = err_at(&format!("{V2}0 0 1 0 name=a {keys}\n"));
        assert_eq!((line, column), (2, second), "{keys}: {msg}");
        assert!(
            matches!(e, SceneError::ThermalConflict { other: o, .. } if o == other),
            "{keys}: {e:?}"
        );
    }
    // A key given twice is the duplicate-key error, as for every key.
    let (_, column, msg, e) = err_at(&format!("{V2}0 0 1 0 name=a T=1 T=2\n"));
    assert_eq!(column, 20);
    assert!(matches!(e, SceneError::DuplicateKey { .. }), "{msg}");
}

#[test]
fn s_thermal_every_surface_of_a_thermal_file_has_a_condition() {
    // The second surface has none: refused at its first key field (here its name=).
    let (line, column, msg, e) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=300\n1 0 1 1 reflectance=0.5 name=b\n1 1 0 1 name=c q=0\n"
    ));
    assert_eq!((line, column), (3, 25), "{msg}");
    assert!(matches!(e, SceneError::MissingCondition { ref name, .. } if name == "b"));
    assert!(msg.contains("neither T= nor q="), "{msg}");
    // Without name=, at the first key field.
    let (line, column, _, _) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=300\n1 0 1 1 reflectance=0.5\n"
    ));
    assert_eq!((line, column), (3, 9));
}

#[test]
fn s_thermal_a_combined_surface_takes_its_unions_condition() {
    let s = ok(&format!(
        "{V2}0 0 1 0 name=a T=300\n1 0 2 0 name=b combine=a\n2 0 3 0 name=c T=300 combine=a\n\
         3 0 4 0 name=d q=0\n"
    ));
    assert_eq!(s.thermal.condition(1), None, "b takes a's through combine=");
    assert_eq!(s.thermal.condition(2), Some(Condition::Temperature(300.0)));
    // Another condition than the union's, at the member's field.
    let (line, column, msg, e) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=300\n1 0 2 0 name=b T=301 combine=a\n"
    ));
    assert_eq!((line, column), (3, 16), "{msg}");
    assert!(matches!(e, SceneError::CombinedCondition { .. }), "{e:?}");
    assert!(msg.contains("T=301") && msg.contains("T=300"), "{msg}");
    let (_, column, msg, _) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=300\n1 0 2 0 name=b combine=a q=0\n"
    ));
    assert_eq!(column, 26, "{msg}");
    // A member with a condition when its union has none: the union, earlier in the
    // file, is refused first.
    let (line, column, msg, e) = err_at(&format!(
        "{V2}0 0 1 0 name=a emission=1\n1 0 2 0 name=b T=300 combine=a\n"
    ));
    assert_eq!((line, column), (2, 9), "{msg}");
    assert!(matches!(e, SceneError::MissingCondition { ref name, .. } if name == "a"));
}

#[test]
fn s_surroundings_directive() {
    let s = ok(&format!("{V2}surroundings=293.15\n0 0 1 0 name=a T=300\n"));
    assert_eq!(s.thermal.surroundings, Some(293.15));
    let s = ok(&format!(
        "{V2}enclosure=1 surroundings=0\n0 0 1 0 name=a T=300\n"
    ));
    assert!(s.enclosure);
    assert_eq!(s.thermal.surroundings, Some(0.0));
    // Without surfaces, a directive of its own is fine (and means nothing yet).
    let s = ok(&format!("{V2}surroundings=1e70\n0 0 1 0\n"));
    assert_eq!(s.thermal.surroundings, Some(1e70));
    for (text, at, why) in [
        (
            format!("{V2}surroundings=-1\n0 0 1 0\n"),
            (2, 1),
            "outside [0, 1e70]",
        ),
        (
            format!("{V2}surroundings=2e70\n0 0 1 0\n"),
            (2, 1),
            "outside [0, 1e70]",
        ),
        (
            format!("{V2}surroundings=nan\n0 0 1 0\n"),
            (2, 1),
            "not a number",
        ),
        (
            format!("{V2}enclosure=1 surroundings=abc\n0 0 1 0 name=a\n"),
            (2, 13),
            "not a number",
        ),
        (
            format!("{V2}surroundings=300\n0 0 1 0\nsurroundings=300\n"),
            (4, 1),
            "surroundings= given twice (first on line 2)",
        ),
        (
            format!("{V2}surroundings=300 surroundings=300\n0 0 1 0\n"),
            (2, 18),
            "given twice on the line",
        ),
        (
            format!("{V2}0 0 1 0 name=a surroundings=300\n"),
            (2, 16),
            "file-level directive",
        ),
        (
            format!("{V2}T=300\n0 0 1 0 name=a\n"),
            (2, 1),
            "belongs on a segment line",
        ),
        (
            "0 0 1 0\nsurroundings=300\n".to_string(),
            (2, 1),
            "#penumbra-scene 2",
        ),
    ] {
        let (line, column, msg, _) = err_at(&text);
        assert_eq!((line, column), at, "{text:?}: {msg}");
        assert!(msg.contains(why), "{text:?}: {msg}");
    }
}

#[test]
fn s_order_thermal_errors_come_after_the_lines_and_the_combines() {
    // A bad combine= on line 3 is reported before line 2's missing condition.
    let (line, _, msg, e) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=1\n1 0 2 0 name=b\n2 0 3 0 name=c q=1 combine=zz\n"
    ));
    assert_eq!(line, 4, "{msg}");
    assert!(matches!(e, SceneError::CombineUnknown { .. }));
    // A line error on line 4 comes before the end-of-file thermal check of line 2.
    let (line, _, _, _) = err_at(&format!(
        "{V2}0 0 1 0 name=a T=1\n1 0 2 0 name=b\n0 0 1 x\n"
    ));
    assert_eq!(line, 4);
}

#[test]
fn s_write_thermal_text_reads_back_bit_for_bit() {
    let text = format!(
        "{V2}enclosure=1\nsurroundings=250.5\n0 0 1 0 name=a reflectance=0.25 T=1234.5678\n\
         1 0 1 1 name=b q=-0.1\n1 1 0 1 name=c T=1234.5678 combine=a\n0 1 0 0 name=d combine=b\n"
    );
    let s = ok(&text);
    let canonical = s.to_text();
    assert!(canonical.contains("surroundings=250.5\n"), "{canonical}");
    assert!(
        canonical.contains(" reflectance=0.25 T=1234.5678"),
        "{canonical}"
    );
    assert!(canonical.contains(" q=-0.1\n"), "{canonical}");
    let back = ok(&canonical);
    assert_eq!(back.thermal, s.thermal);
    assert_eq!(back.surfaces, s.surfaces);
    assert_eq!(back.enclosure, s.enclosure);
    assert_eq!(back.to_text(), canonical);
    // A scene whose only version 2 feature is surroundings= is still written as version 2.
    let only = ok(&format!("{V2}surroundings=1\n0 0 1 0\n"));
    assert!(only.to_text().starts_with(V2));
    assert_eq!(ok(&only.to_text()).thermal.surroundings, Some(1.0));
}

#[test]
fn the_thermal_spec_example_parses() {
    let spec =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/formats/scene.md")).unwrap();
    let at = spec.find("## 11. Thermal conditions").expect("§11");
    let start = at + spec[at..].find("```text\n").unwrap() + 8;
    let end = start + spec[start..].find("```").unwrap();
    let s = ok(&spec[start..end]);
    assert_eq!(s.surfaces.len(), 4);
    assert_eq!(s.thermal.surroundings, Some(300.0));
    assert_eq!(s.thermal.condition(0), Some(Condition::Temperature(1400.0)));
    assert_eq!(s.thermal.condition(3), Some(Condition::Flux(0.0)));
}

#[test]
fn s_surface_emissivities_outside_0_1_are_refused_on_thermal_surfaces_too() {
    for (e, why) in [
        ("0", "outside (0, 1]"),
        ("-0.1", "outside (0, 1]"),
        ("1.5", "outside (0, 1]"),
        ("1e-17", "outside (2^-54, 1]"),
        ("nan", "not a number"),
    ] {
        let (line, column, msg, _) = err_at(&format!("{V2}0 0 1 0 name=a emissivity={e} T=300\n"));
        assert_eq!((line, column), (2, 16), "{e}: {msg}");
        assert!(
            msg.contains(why) && msg.contains("emissivity"),
            "{e}: {msg}"
        );
    }
    // The ends that are accepted: black, and the smallest emissivity the reader keeps.
    let s = ok(&format!(
        "{V2}0 0 1 0 name=a emissivity=1 T=300\n1 1 0 1 name=b emissivity=1e-16 q=0\n"
    ));
    assert_eq!(s.surfaces[0].reflectance, 0.0);
    assert!(s.surfaces[1].reflectance < 1.0);
}
