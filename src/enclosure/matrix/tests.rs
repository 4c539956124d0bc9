//! Tests of the matrix's internals: the closed-form θ-integrals. The matrix itself is
//! tested against independent references through the public API in tests/api/matrix.rs.

use super::integrate::{interval_integral, sinusoid_integral};
use crate::geometry::DVec2;
use std::f64::consts::PI;

#[test]
fn single_kink_is_integrated_exactly() {
    // m(θ) = max(0, cos θ) on [−0.3, 0.2] has its kink... use two sinusoids that
    // meet at θ = 0.1: sa = u(0.1 + π/2)·…; check against direct integration.
    let sa = DVec2::new(1.0, 0.5);
    let sb = DVec2::new(0.2, -1.0);
    let d = sa - sb;
    let root = d.y.atan2(d.x) + 0.5 * PI - PI; // some root
    let (t0, t1) = (root - 0.05, root + 0.07);
    let want = sinusoid_integral(sa, t0, root) + sinusoid_integral(sb, root, t1);
    assert!((interval_integral(sa, sb, t0, t1) - want).abs() < 1e-15);
    assert!(
        (sinusoid_integral(sa, 0.2, 1.1)
            - (sa.x * (1.1f64.sin() - 0.2f64.sin()) - sa.y * (1.1f64.cos() - 0.2f64.cos())))
        .abs()
            < 1e-15
    );
}
