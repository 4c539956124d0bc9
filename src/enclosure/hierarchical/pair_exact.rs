//! The exact visibility between two facing elements through a few blockers, by
//! integrating over line space directly (docs/design.md §11).
//!
//! Take the parts `a`, `b` of the two elements that face each other; their convex hull
//! `H` has `a` and `b` among its edges. A line meets `H`'s boundary in two points, so a
//! line that meets both `a` and `b` crosses `H` exactly from `a` to `b`, and it is
//! blocked by whatever it meets inside `H`: the blockers clipped to `H` block it
//! wherever along it they are. With `L(ρ, θ)` as in §1, a line meets a segment when
//! `ρ` lies in the segment's projection on `u(θ)`, so the coupling's visible part is
//!
//! `∫_0^π Σ_cells |cell| Π_{blockers over the cell} t dθ`
//!
//! over the cells of `ρ` covered by both `a` and `b`, and the unoccluded coupling is the
//! same without the product. The order of all end points' projections `p·u(θ)` changes
//! only where two of them swap, at one θ per pair; between two such θ the cells are
//! fixed and each width `(p − q)·u(θ)` integrates in closed form. This costs
//! `O(n³)` for `n` end points (every interval re-sorted, nearly sorted already), far
//! less than the general kinetic sweep (§2.3) for the handful of blockers an element
//! pair's shaft holds, and it needs no order of the segments along a line, which is
//! what makes the general sweep's events dear.

use super::shaft::{hull, Shaft};
use crate::geometry::{DVec2, Segment};
use crate::scene::SceneSegment;

/// Most blockers this integration takes (a bit mask holds the ones over a cell).
pub(crate) const MAX_BLOCKERS: usize = 60;

/// The fraction of the lines between `a` and `b` (facing each other: each wholly on
/// the other's front side, as `Segment::clip_front` leaves them) that the `blockers`
/// let through, weighted by their transmittances. `None` if the two do not make a
/// hull with an interior or there are more than [`MAX_BLOCKERS`].
pub(crate) fn visible_fraction(a: &Segment, b: &Segment, blockers: &[SceneSegment]) -> Option<f64> {
    if blockers.len() > MAX_BLOCKERS {
        return None;
    }
    // A local frame keeps the projections small.
    let o = (a.a + a.b + b.a + b.b) * 0.25;
    let (a, b) = (shift(a, o), shift(b, o));
    let hull = Shaft::new(&hull(vec![a.a, a.b, b.a, b.b]), 0.0)?;
    // Points: a's two ends, b's two ends, then each clipped blocker's two ends; the
    // owner of point i is i / 2 (0: a, 1: b, 2..: blockers).
    let mut pts: Vec<DVec2> = vec![a.a, a.b, b.a, b.b];
    let mut trans: Vec<f64> = Vec::new();
    for s in blockers {
        if s.t >= 1.0 {
            continue;
        }
        if let Some(c) = hull.clip(&shift(&s.seg, o)) {
            pts.push(c.a);
            pts.push(c.b);
            trans.push(s.t);
        }
    }
    let all_opaque = trans.iter().all(|&t| t == 0.0);
    let n = pts.len();
    // Every θ in [0, π) where two points swap: u(θ) ⊥ (p − q).
    let mut cuts: Vec<f64> = Vec::with_capacity(n * (n - 1) / 2 + 2);
    cuts.push(0.0);
    cuts.push(std::f64::consts::PI);
    for i in 0..n {
        for j in i + 1..n {
            let d = pts[i] - pts[j];
            if d == DVec2::ZERO {
                continue;
            }
            let th =
                (d.y.atan2(d.x) + std::f64::consts::FRAC_PI_2).rem_euclid(std::f64::consts::PI);
            cuts.push(th);
        }
    }
    cuts.sort_by(f64::total_cmp);
    let mut order: Vec<usize> = (0..n).collect();
    let mut rho = vec![0.0; n];
    let (mut full, mut vis) = (0.0, 0.0);
    for w in cuts.windows(2) {
        let (t0, t1) = (w[0], w[1]);
        if !(t1 > t0) {
            continue;
        }
        let tm = 0.5 * (t0 + t1);
        let u = DVec2::new(tm.cos(), tm.sin());
        for (r, p) in rho.iter_mut().zip(&pts) {
            *r = p.dot(u);
        }
        insertion_sort(&mut order, &rho);
        // Σ over the cells of their weight times (right end − left end): the
        // integrand is W · u(θ).
        let (mut w_full, mut w_vis) = (DVec2::ZERO, DVec2::ZERO);
        let (mut in_a, mut in_b) = (false, false);
        let mut over: u64 = 0;
        for k in 0..n - 1 {
            let owner = order[k] / 2;
            match owner {
                0 => in_a = !in_a,
                1 => in_b = !in_b,
                x => over ^= 1 << (x - 2),
            }
            if in_a && in_b {
                let width = pts[order[k + 1]] - pts[order[k]];
                w_full += width;
                let pass = if over == 0 {
                    1.0
                } else if all_opaque {
                    0.0
                } else {
                    product(over, &trans)
                };
                w_vis += width * pass;
            }
        }
        // ∫ W · u(θ) dθ over [t0, t1].
        let (ds, dc) = (t1.sin() - t0.sin(), t0.cos() - t1.cos());
        full += w_full.x * ds + w_full.y * dc;
        vis += w_vis.x * ds + w_vis.y * dc;
    }
    if !(full > 0.0) {
        return None;
    }
    Some((vis / full).clamp(0.0, 1.0))
}

fn shift(s: &Segment, o: DVec2) -> Segment {
    Segment::new(s.a - o, s.b - o)
}

/// The product of the transmittances of the blockers whose bits are set.
fn product(mut mask: u64, trans: &[f64]) -> f64 {
    let mut p = 1.0;
    while mask != 0 {
        let i = mask.trailing_zeros() as usize;
        p *= trans[i];
        mask &= mask - 1;
    }
    p
}

/// Sorts `order` by `key` (stable, and cheap when nearly sorted, as from one
/// interval to the next).
fn insertion_sort(order: &mut [usize], key: &[f64]) {
    for i in 1..order.len() {
        let x = order[i];
        let mut j = i;
        while j > 0 && key[order[j - 1]] > key[x] {
            order[j] = order[j - 1];
            j -= 1;
        }
        order[j] = x;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::visibility::form_factor;

    /// A deterministic generator for the test's scenes.
    fn lcg(state: &mut u64) -> f64 {
        *state = state
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (*state >> 11) as f64 / (1u64 << 53) as f64
    }

    #[test]
    fn pair_visibility_by_intervals_equals_the_kinetic_sweep() {
        // Random facing pairs with up to 12 random blockers, some semi-transparent,
        // some crossing the hull's boundary, against the exact form factor (§2.3).
        let mut st = 7u64;
        let mut checked = 0;
        for case in 0..400 {
            let mut r = || lcg(&mut st);
            let s1 = Segment::from_coords(r() * 0.5, 0.0, 0.5 + r() * 0.5, r() * 0.2);
            let s2 = Segment::from_coords(
                0.4 + r(),
                1.0 + r() * 0.5,
                -0.3 + r() * 0.5,
                1.0 + r() * 0.3,
            );
            let k = case % 13;
            let blockers: Vec<SceneSegment> = (0..k)
                .map(|_| {
                    let c = DVec2::new(r() * 1.2 - 0.1, 0.1 + r() * 1.0);
                    let ang = r() * std::f64::consts::PI;
                    let len = 0.02 + r() * 0.3;
                    let d = DVec2::new(ang.cos(), ang.sin()) * (0.5 * len);
                    let t = if r() < 0.3 { r() } else { 0.0 };
                    SceneSegment {
                        seg: Segment::new(c - d, c + d),
                        t,
                    }
                })
                .collect();
            let (Some(a), Some(b)) = (s1.clip_front(&s2), s2.clip_front(&s1)) else {
                continue;
            };
            let f0 = crate::visibility::crossed_strings(&s1, &s2);
            let fe = form_factor(&s1, &s2, &blockers).unwrap();
            let v = visible_fraction(&a, &b, &blockers).unwrap();
            assert!(
                (v * f0 - fe).abs() <= 1e-12,
                "case {case}: {} vs {fe} ({k} blockers)",
                v * f0
            );
            checked += 1;
        }
        assert!(checked > 300, "{checked}");
    }

    #[test]
    fn pair_visibility_by_intervals_of_a_blocker_touching_the_ends() {
        // A wall standing on the floor's end, inside the hull: it hides part of the
        // ceiling; one lying along the hull's edge hides nothing.
        let floor = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let ceiling = Segment::from_coords(2.5, 2.0, 1.5, 2.0);
        let wall = SceneSegment::opaque(Segment::from_coords(1.0, 0.0, 1.0, 1.0));
        let edge = SceneSegment::opaque(Segment::from_coords(1.0, 0.0, 2.5, 2.0));
        let (a, b) = (
            floor.clip_front(&ceiling).unwrap(),
            ceiling.clip_front(&floor).unwrap(),
        );
        let f0 = crate::visibility::crossed_strings(&floor, &ceiling);
        for occ in [vec![wall], vec![edge], vec![wall, edge]] {
            let fe = form_factor(&floor, &ceiling, &occ).unwrap();
            let v = visible_fraction(&a, &b, &occ).unwrap();
            assert!((v * f0 - fe).abs() <= 1e-13, "{} vs {fe}", v * f0);
        }
    }
}
