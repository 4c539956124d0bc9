//! The target policy (docs/design.md §5.1): start from the coarsest cut, measure its
//! error by sampling the exact integrand, open the clusters that carry most of it, until
//! the estimate meets the target; a small hull is answered exactly.

use super::answer::{Answer, StopReason};
use super::estimate::{self, ExactSamples, Sampling};
use super::request::RequestGeometry;
use super::walk::{cut_boxes, cut_pieces, node_bound, Cut, Walk};
use super::{QueryError, Target};
use crate::visibility::RequestPieces;

/// Directions at which a target query samples the exact integrand to measure a cut
/// (the default [`Sampling`]): each costs one sweep of everything in the hull, so this
/// is the price of one measurement, and what [`EXACT_BELOW`] weighs against the exact
/// sweep.
pub const SAMPLE_DIRECTIONS: usize = estimate::STRATA * estimate::PER_STRATUM;

/// A target query on a hull with at most this many exact occluders answers exactly:
/// measuring a cut costs [`SAMPLE_DIRECTIONS`] sweeps of the hull, and with the panel-free exact sweep
/// the two cost the same near 400 (band clouds, one run: 400 occluders in the hull,
/// exact 21 ms, a 1e-2 target 20 ms; 808: 77 ms against 21 ms).
const EXACT_BELOW: usize = 400;

/// Most refinement rounds of a target query (each opens at least one cluster).
const MAX_ROUNDS: usize = 64;

/// A refinement round opens the clusters that carry this share of the attributed error
/// (at least one): measured on band 4000 against 50% and 95%, fewest sampling rounds for
/// the least over-refinement (1e-3: 322 ms against 519 ms and 292 ms; 1e-2: 52 ms
/// against 104 ms at 95%).
const REFINE_SHARE: f64 = 0.8;

/// A target query: start from the coarsest cut, measure its error, open the clusters
/// that carry most of it, until the estimate is below the target.
#[allow(clippy::too_many_arguments)]
pub(super) fn query_target<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk<'_, D>,
    target: Target,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) -> Result<(), QueryError> {
    let len1 = geo.prep.len1;
    let norm = 1.0 / (2.0 * len1);
    let scene = RequestPieces::new(&geo.prep, &walk.blockers);
    // Measuring a cut costs SAMPLE_DIRECTIONS sweeps of everything in the hull; below EXACT_BELOW
    // the exact sweep is as cheap, and better: the cut is then all leaves.
    let approximate = walk.blockers.len() > EXACT_BELOW;
    let mut cut = Cut::default();
    cut.add(walk, 0, &mut |_| Ok(approximate))?;
    let mut est = estimate::Estimate::default();
    let mut boxes = Vec::new();
    let mut pieces = Vec::new();
    if !cut.boxes.is_empty() {
        let ex = ExactSamples::new(&scene, sampling, seed, true);
        ans.samples = ex.points.len();
        let f_rough = ex.integral * norm;
        let mut rounds = 0;
        loop {
            boxes = cut_boxes(walk, &cut, true)?;
            pieces = cut_pieces(&scene, walk, &cut);
            est = estimate::estimate(&scene, &ex, &pieces, &boxes, len1, sampling.z, true);
            if cut.boxes.is_empty() || est.error <= target.allowed(f_rough) || rounds == MAX_ROUNDS
            {
                break;
            }
            rounds += 1;
            open_largest_shares(walk, &mut cut, &est.per_box)?;
        }
    }
    ans.clusters_visited = cut.visited;
    ans.leaves_opened = cut.leaves.len();
    ans.clusters_approximated = cut.boxes.len();
    ans.segments = cut.blocker_count(walk);
    if cut.boxes.is_empty() {
        // Nothing approximated: the exact integral of what the hull holds.
        let (total, _) = scene.integrate_kinetic(None, &[]);
        ans.form_factor = (total * norm).clamp(0.0, 1.0);
        ans.stopped_by = StopReason::Exact;
        return Ok(());
    }
    // The cut is integrated exactly by the kinetic sweep (measured faster than the
    // certified per-direction integration on cuts with many boxes, whose corners
    // multiply the kinks to certify); the estimate sampled the same cut (τ̄ of the
    // nearest table sample, as the sweep uses it).
    let (total, _) = scene.integrate_kinetic(Some(&pieces), &boxes);
    ans.form_factor = (total * norm).clamp(0.0, 1.0);
    ans.correction = est.correction;
    ans.error_estimate = est.error;
    for &i in &cut.boxes {
        ans.error_bound += node_bound(geo, scale, &walk.nodes[i])?;
    }
    ans.stopped_by = if ans.error_estimate <= target.allowed(ans.form_factor) {
        StopReason::Target
    } else {
        StopReason::Rounds
    };
    Ok(())
}

/// Open the clusters of the cut that carry [`REFINE_SHARE`] of the attributed error
/// `per_box` (at least one): they leave the cut, and their children enter it.
fn open_largest_shares<D: AsRef<[u8]>>(
    walk: &Walk<'_, D>,
    cut: &mut Cut,
    per_box: &[f64],
) -> Result<(), QueryError> {
    let mut order: Vec<usize> = (0..cut.boxes.len()).collect();
    order.sort_by(|&a, &b| per_box[b].total_cmp(&per_box[a]).then(a.cmp(&b)));
    let total: f64 = per_box.iter().sum();
    let mut acc = 0.0;
    let mut open = Vec::new();
    for &k in &order {
        if !open.is_empty() && acc >= REFINE_SHARE * total {
            break;
        }
        acc += per_box[k];
        open.push(k);
    }
    open.sort_unstable();
    let opened: Vec<usize> = open.iter().map(|&k| cut.boxes[k]).collect();
    for k in open.into_iter().rev() {
        cut.boxes.remove(k);
    }
    for i in opened {
        for &c in &walk.nodes[i].children {
            cut.add(walk, c, &mut |_| Ok(true))?;
        }
    }
    Ok(())
}
