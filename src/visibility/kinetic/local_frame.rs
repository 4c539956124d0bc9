//! A stretch's own frame, in which the kinetic sweeps need no trigonometry per event
//! (docs/design.md §2.3).
//!
//! On a stretch [a, b) of θ (shorter than π/2), write θ = a + t and a fixed point `q` as
//! `q' = (q·u(a), q·v(a))`; then `ρ = q·u(θ) = q'·(cos t, sin t)`. Two ends `d' = q'_2 −
//! q'_1` apart swap where `d'·(cos t, sin t)` falls through zero, at `tan t = d'.x / −d'.y`
//! (only if `d'.y < 0`: otherwise they drift apart on the whole stretch). `tan` is
//! increasing on [0, π/2), so the events are ordered by that key, one division, where an
//! `atan2` per swap was 13–17% of the sweep. The integral of a sinusoid between two keys
//! comes from the keys too (one square root per event, where `sin`/`cos` of the angles
//! were another 12%).

use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{u, v, DVec2};

/// The frame of a stretch starting at θ = `a`.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct LocalFrame {
    ua: DVec2,
    va: DVec2,
}

impl LocalFrame {
    pub(crate) fn at(a: f64) -> LocalFrame {
        LocalFrame { ua: u(a), va: v(a) }
    }

    /// `q' = (q·u(a), q·v(a))`: ρ at `a` and its rate of change there.
    #[inline]
    pub(crate) fn local(&self, q: DVec2) -> DVec2 {
        DVec2::new(q.dot(self.ua), q.dot(self.va))
    }

    /// The vector whose local coordinates are `q'` (the inverse of [`Self::local`]).
    #[inline]
    pub(crate) fn global(&self, q: DVec2) -> DVec2 {
        self.ua * q.x + self.va * q.y
    }
}

/// The key `tan t` of the first direction in [now, end) (keys) at which an end at
/// `p' + d'` passes below one at `p'` (local coordinates), or `None`.
///
/// Rounding can leave a pair just out of order (its swap a hair before `now`): its
/// swap is then "now". One further in the past is not a swap on this stretch (the
/// angle form's rule, with the same slack on the key, whose slope is 1 + tan² ≤ 1.1).
#[inline]
pub(in crate::visibility) fn next_swap_key(d: DVec2, now: f64, end: f64) -> Option<f64> {
    // One test of the three, not three branches. With `d.y ≥ 0` (apart, or together,
    // for the whole stretch) the quotient is meaningless and the test fails on `d.y`.
    let t = d.x / -d.y;
    let swaps = (d.y < 0.0) & (t >= now - REL_SLACK) & (t < end);
    swaps.then_some(if t > now { t } else { now })
}

/// A direction of the sweep given by its key `τ = tan t`: `e = (cos t, sin t)`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct KeyDir {
    pub(crate) tau: f64,
    /// cos t = 1 / √(1 + τ²)
    k: f64,
    pub(crate) e: DVec2,
}

impl Default for KeyDir {
    fn default() -> KeyDir {
        KeyDir::new(0.0)
    }
}

impl KeyDir {
    #[inline]
    pub(crate) fn new(tau: f64) -> KeyDir {
        let k = 1.0 / (1.0 + tau * tau).sqrt();
        KeyDir {
            tau,
            k,
            e: DVec2::new(k, k * tau),
        }
    }

    /// The unit vector of ρ's rate of change, `(−sin t, cos t)`.
    #[inline]
    pub(in crate::visibility) fn perp(&self) -> DVec2 {
        DVec2::new(-self.e.y, self.e.x)
    }
}

/// `∫ (A cos t + B sin t) dt` between the directions `d0` and `d1`, `ab = (A, B)` in
/// the local frame.
///
/// The product form `2 sin h (ab·u(c))` (h the half-width, c the middle) without its
/// angles: `sin 2h = sin(t1 − t0) = (τ1 − τ0) cos t0 cos t1`, `cos h = |e0 + e1| / 2`
/// and `u(c) = (e0 + e1) / |e0 + e1|`, so the integral is
/// `2 (τ1 − τ0) cos t0 cos t1 ab·(e0 + e1) / |e0 + e1|²`. Nothing cancels but the
/// difference of the keys, whose rounding is `ε τ` with τ ≤ tan(π/2 / 16) on a stretch
/// (the angle form lost `ε θ` with θ up to π).
#[inline]
pub(crate) fn key_integral(ab: DVec2, d0: &KeyDir, d1: &KeyDir) -> f64 {
    let s = d0.e + d1.e;
    2.0 * (d1.tau - d0.tau) * d0.k * d1.k * ab.dot(s) / s.length_squared()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn key_integral_matches_the_closed_form_in_angles() {
        let mut rng = crate::rng::Rng::new(11);
        for _ in 0..1000 {
            let (t0, w) = (rng.f64() * 0.4, rng.f64() * 0.3);
            let t1 = t0 + w * rng.f64().powi(8);
            let ab = DVec2::new(rng.f64() - 0.5, rng.f64() - 0.5) * 3.0;
            // ∫ A cos + B sin = A (sin t1 − sin t0) − B (cos t1 − cos t0), in the product
            // form 2 sin h (A cos c + B sin c).
            let (c, h) = (0.5 * (t0 + t1), 0.5 * (t1 - t0));
            let want = 2.0 * h.sin() * (ab.x * c.cos() + ab.y * c.sin());
            let got = key_integral(ab, &KeyDir::new(t0.tan()), &KeyDir::new(t1.tan()));
            // The reference's own rounding: its angles are off by ε t each, a relative
            // error of ε t / (t1 − t0) on a short interval.
            let tol = ab.length() * (1e-14 * (t1 - t0) + 1e-15 * t1) + 1e-300;
            assert!((got - want).abs() <= tol, "{got} {want} {t0} {t1}");
        }
    }

    #[test]
    fn swap_keys_are_the_tangents_of_the_swap_angles() {
        let mut rng = crate::rng::Rng::new(12);
        for _ in 0..1000 {
            let a = rng.f64() * 3.0;
            let frame = LocalFrame::at(a);
            let (p, q) = (
                DVec2::new(rng.f64() - 0.5, rng.f64() - 0.5),
                DVec2::new(rng.f64() - 0.5, rng.f64() - 0.5),
            );
            let d = frame.local(q) - frame.local(p);
            // q passes below p where (q − p)·u(θ) falls through zero.
            let phi = (q - p).y.atan2((q - p).x);
            let mut t = phi + 0.5 * std::f64::consts::PI - a;
            while t < -1e-9 {
                t += 2.0 * std::f64::consts::PI;
            }
            let end = 0.3f64;
            match next_swap_key(d, 0.0, end.tan()) {
                Some(k) => assert!((k.atan() - t).abs() < 1e-12, "{k} {t}"),
                None => assert!(t >= end - 1e-12, "missed a swap at {t}"),
            }
        }
    }

    #[test]
    fn a_pair_just_out_of_order_swaps_now_and_one_far_out_never() {
        let d = DVec2::new(-1e-14, -1.0);
        assert_eq!(next_swap_key(d, 0.0, 0.2), Some(0.0));
        assert_eq!(next_swap_key(DVec2::new(-1e-3, -1.0), 0.0, 0.2), None);
        assert_eq!(next_swap_key(DVec2::new(1.0, 1.0), 0.0, 0.2), None);
        assert_eq!(next_swap_key(DVec2::ZERO, 0.0, 0.2), None);
    }
}
