//! Unit tests of the scaled arithmetic the thermal solve relies on.

use super::system::{diff4, temperature_of};

#[test]
fn diff4_of_close_temperatures_keeps_its_digits() {
    // (T + d)⁴ − T⁴ = 4T³d + 6T²d² + 4Td³ + d⁴, its terms each to a few ulps; d is
    // the exact difference of the two binary64 temperatures (Sterbenz).
    let t = 300.0f64;
    let d = (t + 1e-6) - t;
    let exact = 4.0 * t * t * t * d + 6.0 * t * t * d * d + 4.0 * t * d * d * d + d.powi(4);
    let got = diff4(t + d, t, 1.0);
    assert!(
        (got - exact).abs() <= 4.0 * f64::EPSILON * exact,
        "{got} vs {exact}"
    );
    // The naive difference loses about 27 bits of it.
    let naive = (t + d).powi(4) - t.powi(4);
    assert!((naive - exact).abs() > 1e-9 * exact);
}

#[test]
fn diff4_does_not_overflow_at_the_ends_of_the_range() {
    let s = 1e70;
    assert_eq!(diff4(1e70, 0.0, s), 1.0);
    assert!((diff4(1e70, 5e69, s) - (1.0 - 0.0625)).abs() < 1e-15);
    let s = 1e-70;
    assert_eq!(diff4(1e-70, 0.0, s), 1.0);
}

#[test]
fn temperature_of_inverts_the_fourth_power_near_the_reference() {
    let (t_r, t_s) = (300.0f64, 1000.0);
    let e_r = (t_r / t_s).powi(4);
    let t = 300.000001;
    let de = diff4(t, t_r, t_s);
    let got = temperature_of(de, t_r, e_r, t_s).unwrap();
    assert!((got - t).abs() < 1e-12, "{got}");
    assert_eq!(temperature_of(-2.0 * e_r, t_r, e_r, t_s), None);
    assert_eq!(temperature_of(0.0625, 0.0, 0.0, 2.0), Some(1.0));
}
