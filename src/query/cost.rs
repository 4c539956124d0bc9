//! What answering costs, predicted before paying for it (docs/design.md §5.1): the
//! exact kinetic sweep pays per swap of two ends inside the beam, a measurement of a
//! cut pays per sampled direction one sort of the ends it holds. A target query
//! compares the two and takes the cheaper; the units are nanoseconds of the machine
//! the constants were measured on, and only their ratio decides anything, so the
//! decision is a pure function of the request (deterministic).

use crate::geometry::{u, DVec2};
use crate::visibility::{Blocker, Prepared};

/// Nanoseconds per swap of the kinetic sweep (one run, one thread, busy 2-core
/// machine: band 1000 190, band 4000 490, strip 1000 440, louvres 1000 460).
pub(super) const NS_PER_SWAP: f64 = 400.0;
/// Nanoseconds per end and per doubling of one per-direction sort-and-sweep (the cost
/// of one sampled direction is `NS_PER_END_LOG · e · log₂ e` for `e` ends).
pub(super) const NS_PER_END_LOG: f64 = 4.0;
/// Stretches per beam panel of the prediction: the sweep's own subdivision.
const STRETCHES: usize = 16;
/// Most ends per stretch whose inversions are counted (a deterministic stride sample
/// above it, scaled by the square of the stride).
const SAMPLED_ENDS: usize = 1024;

/// The cost of sampling `directions` directions over `ends` ends (ns).
pub(super) fn sampling_ns(directions: usize, ends: usize) -> f64 {
    let e = ends.max(2) as f64;
    directions as f64 * NS_PER_END_LOG * e * e.log2()
}

/// The beam's ρ-range at direction `uu`: lines meeting both S1' and S2'.
fn beam_range(hull: &[DVec2; 4], uu: DVec2) -> Option<(f64, f64)> {
    let r = |p: DVec2| p.dot(uu);
    let (a0, a1) = (r(hull[0]), r(hull[1]));
    let (b0, b1) = (r(hull[2]), r(hull[3]));
    let lo = a0.min(a1).max(b0.min(b1));
    let hi = a0.max(a1).min(b0.max(b1));
    (hi > lo).then_some((lo, hi))
}

/// Inversions of `v` (merge sort, O(n log n)).
fn inversions(v: &mut [f64], buf: &mut Vec<f64>) -> u64 {
    let n = v.len();
    if n < 2 {
        return 0;
    }
    let mid = n / 2;
    let mut c = inversions(&mut v[..mid], buf) + inversions(&mut v[mid..], buf);
    buf.clear();
    let (mut i, mut j) = (0, mid);
    while i < mid && j < n {
        if v[j] < v[i] {
            c += (mid - i) as u64;
            buf.push(v[j]);
            j += 1;
        } else {
            buf.push(v[i]);
            i += 1;
        }
    }
    buf.extend_from_slice(&v[i..mid]);
    buf.extend_from_slice(&v[j..n]);
    v.copy_from_slice(buf);
    c
}

/// The predicted swaps of the exact kinetic sweep over `blockers`: per stretch of
/// each beam panel, the pairs of ends near the beam whose ρ-order at the stretch's
/// two edges differs (two points swap at most once in [0, π), so this counts the
/// swaps of the stretch; the sweep's own filter keeps fewer ends, so this leans high).
pub(super) fn predicted_swaps(prep: &Prepared, panels: &[(f64, f64)], blockers: &[Blocker]) -> f64 {
    let hull = prep.hull();
    let ends: Vec<DVec2> = blockers.iter().flat_map(|b| [b.p, b.q]).collect();
    let mut total = 0.0;
    let mut buf = Vec::new();
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for &(pa, pb) in panels {
        for k in 0..STRETCHES {
            let a = pa + (pb - pa) * k as f64 / STRETCHES as f64;
            let b = pa + (pb - pa) * (k + 1) as f64 / STRETCHES as f64;
            let (ua, ub) = (u(a), u(b));
            let (ra, rb) = match (beam_range(&hull, ua), beam_range(&hull, ub)) {
                (Some(x), Some(y)) => (x, y),
                (Some(x), None) => (x, x),
                (None, Some(y)) => (y, y),
                (None, None) => continue,
            };
            let near: Vec<DVec2> = ends
                .iter()
                .copied()
                .filter(|q| {
                    let (x, y) = (q.dot(ua), q.dot(ub));
                    (x >= ra.0 && x <= ra.1) || (y >= rb.0 && y <= rb.1)
                })
                .collect();
            let stride = near.len().div_ceil(SAMPLED_ENDS).max(1);
            pairs.clear();
            pairs.extend(near.iter().step_by(stride).map(|q| (q.dot(ua), q.dot(ub))));
            pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut v: Vec<f64> = pairs.iter().map(|p| p.1).collect();
            total += inversions(&mut v, &mut buf) as f64 * (stride * stride) as f64;
        }
    }
    total
}

/// The predicted cost of the exact sweep (ns): its swaps, and one sort per stretch.
pub(super) fn exact_ns(swaps: f64, panels: usize, ends: usize) -> f64 {
    NS_PER_SWAP * swaps + sampling_ns(STRETCHES * panels.max(1), ends)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inversions_count_every_out_of_order_pair() {
        let mut buf = Vec::new();
        let mut rng = crate::rng::Rng::new(3);
        let v: Vec<f64> = (0..200).map(|_| rng.f64()).collect();
        let brute = (0..v.len())
            .flat_map(|i| (i + 1..v.len()).map(move |j| (i, j)))
            .filter(|&(i, j)| v[i] > v[j])
            .count() as u64;
        assert_eq!(inversions(&mut v.clone(), &mut buf), brute);
    }
}
