//! What answering costs, predicted before paying for it (docs/design.md §5.1): the
//! exact kinetic sweep pays per swap of two ends inside the beam, a measurement of a
//! cut pays per sampled direction one sort of the ends it holds. A target query
//! compares the two and takes the cheaper; the units are nanoseconds of the machine
//! the constants were measured on, and only their ratio decides anything, so the
//! decision is a pure function of the request (deterministic).

use crate::geometry::{u, DVec2};
use crate::rng::Rng;
use crate::visibility::kinetic::{inversions, SAMPLED_ENDS, STRETCHES_PER_PANEL};
use crate::visibility::{stretches_of, RequestPieces};

/// Nanoseconds per swap of the kinetic sweep (`studies/cost_calibration`, one
/// thread, 2-core machine at load 4.7, after the sweep lost its trigonometry: band
/// 1000 147, band 4000 105, band 16000 123, lattice 20 × 200 110).
pub(super) const NS_PER_SWAP: f64 = 120.0;
/// Nanoseconds per end and per doubling of one per-direction sort-and-sweep (the cost
/// of one sampled direction is `NS_PER_END_LOG · e · log₂ e` for `e` ends): measured
/// 2.0 on band 4000, 16000 and the lattice in the same run (4.0 before the sort keys).
/// Since the ends are sorted by buckets (`visibility/direction.rs`) the sort is linear,
/// but clipping the intervals and the pass still make a direction cost 0.77–1.0 times
/// what this predicts on band 4000, 16000 and the lattice (band 1000: 2.1, whose
/// small beams pay fixed costs; `cost_calibration`, one run), so the form and the
/// constant stay: only their ratio to the swap's decides.
pub(super) const NS_PER_END_LOG: f64 = 2.0;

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

/// Pairs of ends drawn per stretch to estimate the share of its swaps whose line is
/// free between S1' and S2' (long beams only), and most inverted pairs tested.
const FREE_PAIRS: usize = 512;
const FREE_TESTS: usize = 32;

/// Per window of `windows` (the sweep's stretches, or finer), in order and once each,
/// the points of `ends` near the beam (their ρ at the window's two edges), given to
/// `f` with the window's index (no points where the beam is empty at both edges).
fn for_each_stretch(
    hull: &[DVec2; 4],
    windows: &[(f64, f64)],
    ends: &[DVec2],
    mut f: impl FnMut(usize, &[(f64, f64)], &[DVec2]),
) {
    let mut near: Vec<DVec2> = Vec::new();
    let mut rho: Vec<(f64, f64)> = Vec::new();
    for (k, (a, b)) in windows.iter().copied().enumerate() {
        near.clear();
        rho.clear();
        let (ua, ub) = (u(a), u(b));
        let ranges = match (beam_range(hull, ua), beam_range(hull, ub)) {
            (Some(x), Some(y)) => Some((x, y)),
            (Some(x), None) => Some((x, x)),
            (None, Some(y)) => Some((y, y)),
            (None, None) => None,
        };
        if let Some((ra, rb)) = ranges {
            for &q in ends {
                let (x, y) = (q.dot(ua), q.dot(ub));
                if (x >= ra.0 && x <= ra.1) || (y >= rb.0 && y <= rb.1) {
                    near.push(q);
                    rho.push((x, y));
                }
            }
        }
        // Called for every window, so that per-window results line up with `windows`.
        f(k, &rho, &near);
    }
}

/// The predicted swaps of a kinetic sweep over the points `ends`: per stretch of each
/// beam panel, the pairs of ends near the beam whose ρ-order at the stretch's two
/// edges differs (two points swap at most once in [0, π), so this counts the swaps of
/// the stretch; the sweep's own filter keeps fewer ends, so this leans high).
pub(super) fn predicted_swaps(hull: &[DVec2; 4], panels: &[(f64, f64)], ends: &[DVec2]) -> f64 {
    let mut total = 0.0;
    let mut buf = Vec::new();
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for_each_stretch(hull, &stretches_of(panels, 1), ends, |_, rho, _| {
        total += stretch_inversions(rho, &mut pairs, &mut buf);
    });
    total
}

/// The swaps of one stretch (a stride sample above [`SAMPLED_ENDS`], scaled).
fn stretch_inversions(rho: &[(f64, f64)], pairs: &mut Vec<(f64, f64)>, buf: &mut Vec<f64>) -> f64 {
    let stride = rho.len().div_ceil(SAMPLED_ENDS).max(1);
    pairs.clear();
    pairs.extend(rho.iter().step_by(stride).copied());
    pairs.sort_by(|x, y| x.0.total_cmp(&y.0));
    let mut v: Vec<f64> = pairs.iter().map(|p| p.1).collect();
    inversions(&mut v, buf) as f64 * (stride * stride) as f64
}

/// Does the line through `p` and `q` meet both S1' and S2' and cross no opaque piece
/// (other than one ending at `p` or `q`)? Pieces lie in front of both segments' lines,
/// so a crossing anywhere on the line is one between its two hits.
fn line_is_free(hull: &[DVec2; 4], opaque: &[(DVec2, DVec2)], p: DVec2, q: DVec2) -> bool {
    let d = q - p;
    let side = |x: DVec2| crate::geometry::cross(d, x - p);
    let meets = |a: DVec2, b: DVec2| side(a) * side(b) <= 0.0;
    if !meets(hull[0], hull[1]) || !meets(hull[2], hull[3]) {
        return false;
    }
    !opaque
        .iter()
        .any(|&(a, b)| a != p && a != q && b != p && b != q && side(a) * side(b) < 0.0)
}

/// Per stretch of the beam's panels (as [`RequestPieces::stretches`] cuts them): the
/// predicted swaps of the exact sweep over every piece, the ends near the beam, and (on
/// long beams, where the exact path buries hidden ends) the share of the swaps whose
/// line is free, sampled from [`FREE_PAIRS`] random pairs of ends (deterministic).
fn exact_by_stretch(scene: &RequestPieces, windows: &[(f64, f64)]) -> Vec<StretchSwaps> {
    let hull = scene.hull_points();
    let ends = scene.end_points(None, &[]);
    let long = scene.is_long_beam();
    let opaque = if long {
        scene.opaque_pieces()
    } else {
        Vec::new()
    };
    let mut out = Vec::new();
    let mut buf = Vec::new();
    let mut pairs: Vec<(f64, f64)> = Vec::new();
    for_each_stretch(&hull, windows, &ends, |k, rho, near| {
        let s = stretch_inversions(rho, &mut pairs, &mut buf);
        out.push(StretchSwaps {
            swaps: s,
            free: long.then_some(s),
            ends: near.len(),
        });
        if !long || s == 0.0 || near.len() < 2 {
            return;
        }
        let mut rng = Rng::new(0x9e37_79b9 ^ k as u64);
        let (mut inverted, mut open) = (0usize, 0usize);
        for _ in 0..FREE_PAIRS {
            let i = rng.below(near.len() as u64) as usize;
            let j = rng.below(near.len() as u64) as usize;
            let (x, y) = (rho[i], rho[j]);
            if i == j || (x.0 - y.0) * (x.1 - y.1) >= 0.0 {
                continue;
            }
            inverted += 1;
            if line_is_free(&hull, &opaque, near[i], near[j]) {
                open += 1;
            }
            if inverted == FREE_TESTS {
                break;
            }
        }
        // No inverted pair drawn: count the stretch as wholly free (leans high).
        if let (true, Some(row)) = (inverted > 0, out.last_mut()) {
            row.free = Some(s * open as f64 / inverted as f64);
        }
    });
    out
}

/// One stretch's share of the exact sweep's predicted work.
#[derive(Clone, Copy, Debug)]
struct StretchSwaps {
    swaps: f64,
    free: Option<f64>,
    ends: usize,
}

/// The predicted swaps of the exact sweep over every piece, and on long beams the
/// predicted swaps whose line is free.
fn predicted_exact_swaps(scene: &RequestPieces, panels: &[(f64, f64)]) -> (f64, Option<f64>) {
    let rows = exact_by_stretch(scene, &stretches_of(panels, 1));
    let swaps = rows.iter().map(|r| r.swaps).sum();
    let free = scene
        .is_long_beam()
        .then(|| rows.iter().map(|r| r.free.unwrap_or(r.swaps)).sum());
    (swaps, free)
}

/// Sorts' worth of setting up one stretch of the plain sweep (culling, sorting, the
/// first sums): measured about 1.3 ms a stretch on the 8000 strip (16 000 ends), 3
/// times a sampled direction's sort.
const STRETCH_SETUP_SORTS: usize = 3;

/// The predicted cost (ns) of the plain kinetic sweep of every piece over each of
/// `windows` (the sweep's stretches cut into `parts`) alone, one entry per window in
/// order: its swaps and its share of
/// its stretch's setup. (The plain sweep, not the burial: the windows measured exactly
/// this way are the ones with few swaps, where burying costs more than it saves; 1.3
/// ms against 3.7 ms a stretch on the strip.)
pub(super) fn window_exact_ns(
    scene: &RequestPieces,
    windows: &[(f64, f64)],
    parts: usize,
) -> Vec<f64> {
    exact_by_stretch(scene, windows)
        .iter()
        .map(|r| {
            NS_PER_SWAP * r.swaps
                + sampling_ns(STRETCH_SETUP_SORTS, r.ends + 4) / parts.max(1) as f64
        })
        .collect()
}

/// Nanoseconds per swap of the burial sweep whose line is free, all its bookkeeping
/// included (burials, emergences of hidden ends: about 3 a live swap). Measured on
/// the strip, one thread, loaded 2-core machine: 2000 occluders 2300, 4000 2300, 8000
/// 5000 (the sample of free pairs leans low there); 7100 on the 8000 strip at load 4.7
/// in the run that set [`NS_PER_SWAP`], whose own ratio to the quiet machine is about
/// 1.3: the cost model needs the order.
pub(super) const NS_PER_FREE_SWAP: f64 = 5000.0;

/// The predicted cost of the exact path (ns): its swaps (only the free ones on long
/// beams, where it buries the rest), and one sort per stretch.
fn exact_ns(swaps: (f64, Option<f64>), panels: usize, ends: usize) -> f64 {
    let sweep = match swaps.1 {
        Some(free) => (NS_PER_FREE_SWAP * free).min(NS_PER_SWAP * swaps.0),
        None => NS_PER_SWAP * swaps.0,
    };
    sweep + sampling_ns(STRETCHES_PER_PANEL * panels.max(1), ends)
}

/// The predicted cost of the plain kinetic sweep of a cut over `ends` points (ns).
pub(super) fn cut_sweep_ns(hull: &[DVec2; 4], panels: &[(f64, f64)], ends: &[DVec2]) -> f64 {
    NS_PER_SWAP * predicted_swaps(hull, panels, ends)
        + sampling_ns(STRETCHES_PER_PANEL * panels.len().max(1), ends.len())
}

/// What answering one request is predicted to cost, before any of it is paid: the
/// numbers a target query decides by (see [`Cache::predict_cost`](crate::Cache::predict_cost)).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct CostPrediction {
    /// Predicted swaps of the exact kinetic sweep over every piece in the hull.
    pub swaps: f64,
    /// On long thin beams (where the exact path buries hidden ends), the predicted
    /// swaps whose line is free between S1' and S2'; `None` elsewhere.
    pub free_swaps: Option<f64>,
    /// Ends of the pieces in the hull (what one sampled direction sorts).
    pub ends: usize,
    /// Predicted cost of the exact answer, in the model's nanoseconds.
    pub exact_ns: f64,
    /// Predicted cost of sampling the exact integrand at one direction.
    pub direction_ns: f64,
}

/// Ends the quick prediction keeps (a stride sample of every end of the hull).
const QUICK_ENDS: usize = 128;

/// Windows a beam panel is cut into by the quick prediction (the sweep: 16 stretches).
const QUICK_WINDOWS: usize = 4;

/// A quick prediction of the exact path's cost (ns), for deciding early that measuring
/// cannot pay: the swaps counted as [`predict`] counts them, but on a stride sample of
/// at most [`QUICK_ENDS`] of the hull's ends taken once (scaled by the stride squared)
/// instead of up to [`SAMPLED_ENDS`] near ends drawn afresh for each stretch, and over
/// [`QUICK_WINDOWS`] windows a panel instead of the sweep's 16 stretches (a pair swaps
/// at most once, so a wider window counts the same swaps, plus those of ends near the
/// beam at one edge only: it leans high, towards measuring). It costs a pass over 128
/// points a window instead of a pass over every end and a sort of 256 a stretch. `None` on long thin beams, whose exact path buries hidden ends and
/// needs the full prediction's sample of free swaps.
pub(super) fn quick_exact_ns(scene: &RequestPieces, blockers: usize) -> Option<f64> {
    if scene.is_long_beam() {
        return None;
    }
    let panels = scene.beam_panels();
    let all = scene.end_points(None, &[]);
    // Odd, so that the sample holds both ends of pieces.
    let stride = all.len().div_ceil(QUICK_ENDS).max(1) | 1;
    let sample: Vec<DVec2> = all.iter().step_by(stride).copied().collect();
    let hull = scene.hull_points();
    let (mut swaps, mut buf, mut pairs) = (0.0, Vec::new(), Vec::new());
    let windows: Vec<(f64, f64)> = panels
        .iter()
        .flat_map(|&(a, b)| {
            let edge = move |k: usize| match k {
                0 => a,
                QUICK_WINDOWS => b,
                k => a + (b - a) * k as f64 / QUICK_WINDOWS as f64,
            };
            (0..QUICK_WINDOWS).map(move |k| (edge(k), edge(k + 1)))
        })
        .collect();
    for_each_stretch(&hull, &windows, &sample, |_, rho, _| {
        swaps += stretch_inversions(rho, &mut pairs, &mut buf);
    });
    let scaled = swaps * (stride * stride) as f64;
    Some(exact_ns((scaled, None), panels.len(), 2 * blockers + 4))
}

/// The prediction for the pieces of one request.
pub(super) fn predict(scene: &RequestPieces, blockers: usize) -> CostPrediction {
    let panels = scene.beam_panels();
    let ends = 2 * blockers + 4;
    let swaps = predicted_exact_swaps(scene, &panels);
    CostPrediction {
        swaps: swaps.0,
        free_swaps: swaps.1,
        ends,
        exact_ns: exact_ns(swaps, panels.len(), ends),
        direction_ns: sampling_ns(1, ends),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_line_is_free_unless_an_opaque_piece_crosses_it_or_it_misses_a_segment() {
        // S1' = (0,0)-(4,0), S2' = (4,1)-(0,1): the hull of a short strip.
        let hull = [
            DVec2::new(0.0, 0.0),
            DVec2::new(4.0, 0.0),
            DVec2::new(4.0, 1.0),
            DVec2::new(0.0, 1.0),
        ];
        let (p, q) = (DVec2::new(1.0, 0.4), DVec2::new(1.2, 0.6));
        assert!(line_is_free(&hull, &[], p, q));
        // A piece across the line between the two ends blocks it; one ending at p
        // (its own piece) does not, nor one beside the line.
        let across = (DVec2::new(1.1, 0.2), DVec2::new(1.1, 0.9));
        let own = (p, DVec2::new(1.0, 0.9));
        let beside = (DVec2::new(3.0, 0.1), DVec2::new(3.5, 0.1));
        assert!(!line_is_free(&hull, &[across], p, q));
        assert!(line_is_free(&hull, &[own, beside], p, q));
        // A steep line through two ends that leaves the strip past S1's end.
        let (a, b) = (DVec2::new(3.9, 0.5), DVec2::new(4.9, 0.6));
        assert!(!line_is_free(&hull, &[], a, b));
    }

    /// The split measurement pairs each window with its cost by position: one cost per
    /// window, in order, the empty-beam ones included (a window skipped there had
    /// shifted every later cost onto the wrong window), and the swaps of the windows
    /// of one stretch add up to about the stretch's.
    #[test]
    fn window_costs_line_up_with_the_windows() {
        let (_, scene) = crate::visibility::request_for_tests(
            crate::geometry::Segment::from_coords(0.0, 0.0, 1.0, 0.0),
            crate::geometry::Segment::from_coords(1.2, 2.0, -0.2, 2.0),
            &crate::scene::generate::band_cloud(400, 3),
        );
        let quarters = scene.stretches(4);
        let costs = window_exact_ns(&scene, &quarters, 4);
        assert_eq!(costs.len(), quarters.len());
        assert!(costs.iter().all(|c| c.is_finite() && *c > 0.0));
        // A window with no beam at either edge (directions the beam panels leave out,
        // if any) still gets its entry.
        let panels = scene.beam_panels();
        let mut with_gap = vec![(0.0, 1e-9)];
        with_gap.extend(quarters.iter().copied().filter(|w| w.0 >= 1e-9));
        assert_eq!(window_exact_ns(&scene, &with_gap, 4).len(), with_gap.len());
        let whole = exact_by_stretch(&scene, &stretches_of(&panels, 1));
        let parts = exact_by_stretch(&scene, &quarters);
        let (a, b): (f64, f64) = (
            whole.iter().map(|r| r.swaps).sum(),
            parts.iter().map(|r| r.swaps).sum(),
        );
        assert!(a > 1000.0 && (a - b).abs() <= 0.25 * a, "{a} vs {b}");
    }

    /// The quick prediction that lets a target query answer exactly without the full
    /// one leans high but stays near it (the margin of the decision is a quarter), and
    /// it declines long thin beams, whose exact path the full prediction prices by its
    /// free swaps.
    #[test]
    fn quick_prediction_is_near_the_full_one_and_declines_long_beams() {
        let seg = crate::geometry::Segment::from_coords;
        for seed in [3, 4, 5] {
            let (_, scene) = crate::visibility::request_for_tests(
                seg(0.0, 0.0, 1.0, 0.0),
                seg(1.2, 2.0, -0.2, 2.0),
                &crate::scene::generate::band_cloud(800, seed),
            );
            let n = scene.piece_count();
            let full = predict(&scene, n).exact_ns;
            let quick = quick_exact_ns(&scene, n).expect("a short beam");
            assert!(
                full > 0.0 && (0.8..=1.6).contains(&(quick / full)),
                "{quick} vs {full}"
            );
        }
        let (_, strip) = crate::visibility::request_for_tests(
            seg(0.0, 0.0, 1000.0, 0.0),
            seg(1000.0, 1.0, 0.0, 1.0),
            &[],
        );
        assert!(strip.is_long_beam());
        assert_eq!(quick_exact_ns(&strip, 0), None);
    }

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
