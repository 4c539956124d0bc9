//! The field readers of View2D records, which are internal to the reader.

use super::record::{clamp_emissivity, fortran_real};

#[test]
fn fortran_reals() {
    for (text, want) in [
        (".25", 0.25),
        ("1.e-4", 1e-4),
        ("2.00", 2.0),
        ("1.0D-3", 1e-3),
        ("1.0d3", 1e3),
        ("-5.", -5.0),
        ("+.5E+1", 5.0),
    ] {
        assert_eq!(fortran_real(text), Some(want), "{text}");
    }
    for text in [
        "", ".", "d3", "1.0Dd3", "1e5d", "nan", "inf", "1,5", "0x10", "1.0Q3",
    ] {
        assert_eq!(fortran_real(text), None, "{text}");
    }
}

#[test]
fn view2d_emissivity_clamp() {
    assert_eq!(clamp_emissivity(1.0), 0.999);
    assert_eq!(clamp_emissivity(0.9990), 0.999);
    assert_eq!(clamp_emissivity(0.9995), 0.999);
    assert_eq!(clamp_emissivity(0.0), 0.001);
    assert_eq!(clamp_emissivity(-3.0), 0.001);
    assert_eq!(clamp_emissivity(0.5), 0.5);
}
