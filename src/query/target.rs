//! The target policy (docs/design.md §5.1): start from the coarsest cut, measure its
//! error by sampling the exact integrand, open the clusters that carry most of it, until
//! the estimate meets the target; a hull whose exact sweep is predicted cheaper than
//! measuring is answered exactly, and so is a query whose measuring runs over budget.

use super::answer::{Answer, StopReason};
use super::estimate::{self, ExactSamples, Sampling};
use super::request::RequestGeometry;
use super::walk::{cut_boxes, cut_pieces, node_bound, Cut, Walk};
use super::{cost, QueryError, Target};
use crate::visibility::{CutRef, RequestPieces, Sweep};

/// Directions of the first measurement of a cut: the default sampling's strata times
/// its draws a stratum, also the fixed budget of an ε answer's estimate. A target
/// query adds strata only while the noise of the estimate, not the cut's error, keeps
/// it above the target.
pub const SAMPLE_DIRECTIONS: usize = estimate::STRATA * estimate::PER_STRATUM;

/// Most strata of a target query's sample (its finest: 4 × the first).
const MAX_STRATA: usize = 4 * estimate::STRATA;

/// Most refinement rounds of a target query (each opens at least one cluster); a query
/// that uses them all answers exactly instead.
const MAX_ROUNDS: usize = 64;

/// A target query may spend this share of the predicted exact cost measuring cuts;
/// past it, it answers exactly, so that it never costs much more than `--exact`
/// (at most 1 + this share of it, as far as the prediction holds).
const MEASURE_SHARE: f64 = 0.2;

/// A refinement round opens the clusters that carry this share of the attributed error
/// (at least one): measured on band 4000 against 50% and 95%, fewest sampling rounds for
/// the least over-refinement (1e-3: 322 ms against 519 ms and 292 ms; 1e-2: 52 ms
/// against 104 ms at 95%).
const REFINE_SHARE: f64 = 0.8;

/// A target query: predict the exact sweep's cost and a measurement's; if measuring
/// cannot pay, answer exactly at once. Otherwise start from the coarsest cut, measure
/// its error, and either open the clusters that carry most of it or (when the sample's
/// noise dominates) sample more strata, until the estimate is below the target; past
/// the measuring budget or the last round, answer exactly.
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
    let t0 = std::time::Instant::now();
    let panels = scene.beam_panels();
    let predicted = cost::predict(&scene, walk.blockers.len());
    let (ends, exact_cost) = (predicted.ends, predicted.exact_ns);
    let budget = MEASURE_SHARE * exact_cost;
    // The first measurement samples the exact integrand and the coarsest cut.
    let first = 2.0 * cost::sampling_ns(sampling.strata * sampling.per_stratum, ends);
    let approximate = first <= budget;
    let mut cut = Cut::default();
    cut.add(walk, 0, &mut |_| Ok(approximate))?;
    let mut est = estimate::Estimate::default();
    let mut boxes = Vec::new();
    let mut pieces = Vec::new();
    let mut give_up = false;
    let mut f_cut: Option<f64> = None;
    if !cut.boxes.is_empty() {
        let mut samp = *sampling;
        // The strata follow where the coarsest cut's boxes can err (opened clusters'
        // residual lies inside their parents' spans and directions).
        let coarse = cut_boxes(walk, &cut, true)?;
        let mut ex = ExactSamples::new(&scene, &samp, seed, true, &coarse);
        let mut spent = cost::sampling_ns(ex.points.len(), ends);
        let mut rounds = 0;
        // The cut's exact integral, once per cut (`generation` counts the cuts; more
        // strata on the same cut reuse it).
        let mut generation = 0usize;
        let mut checked: Option<(usize, f64)> = None;
        // The predicted cost of sweeping the cut, once per cut.
        let mut priced: Option<(usize, f64)> = None;
        let hull = scene.hull_points();
        loop {
            f_cut = None;
            boxes = cut_boxes(walk, &cut, true)?;
            pieces = cut_pieces(&scene, walk, &cut);
            // The cut is worth measuring only if its own sweep (which its answer and
            // its check need) fits in what the exact answer would cost; finer cuts
            // hold more ends and cost more, so once this one does not fit, none will.
            let sweep = match priced {
                Some((g, sweep)) if g == generation => sweep,
                _ => {
                    let sweep = cost::cut_sweep_ns(
                        &hull,
                        &panels,
                        &scene.end_points(Some(&pieces), &boxes),
                    );
                    priced = Some((generation, sweep));
                    sweep
                }
            };
            if !cut.boxes.is_empty() && spent + sweep > exact_cost {
                give_up = true;
                break;
            }
            let cut_ends = 2 * pieces.len() + 8 * boxes.len() + 4;
            spent += cost::sampling_ns(ex.points.len(), cut_ends);
            est = estimate::estimate(&scene, &ex, &pieces, &boxes, len1, samp.z, true);
            let allowed = target.allowed(ex.integral * norm);
            if cut.boxes.is_empty() {
                break;
            }
            if est.error <= allowed {
                // Checked against the cut's exact integral: a sample that misses where
                // the cut's integrand lives cannot be trusted to have seen its error.
                // That integral is a kinetic sweep of the cut: where it would cost
                // more than the exact answer, the exact answer is the one to give.
                let total = match checked {
                    Some((g, total)) if g == generation => total,
                    _ => {
                        // An approximate answer never predicted dearer than the
                        // exact one (a failed check is rare: it costs both).
                        if spent + sweep > exact_cost {
                            give_up = true;
                            break;
                        }
                        let (total, _) =
                            scene.integrate(CutRef::new(&pieces, &boxes), Sweep::Plain, None);
                        spent += sweep;
                        checked = Some((generation, total));
                        total
                    }
                };
                f_cut = Some(total * norm);
                est.error = est.checked(total * norm);
                if est.error <= allowed {
                    break;
                }
            }
            if rounds == MAX_ROUNDS || spent > budget {
                give_up = true;
                break;
            }
            rounds += 1;
            // The noise alone (z·SE) would miss the target while the sampled error is
            // within it: more strata, not a finer cut.
            let noise = est.error - est.correction.abs();
            if noise > 0.5 * allowed
                && est.correction.abs() < 0.5 * allowed
                && samp.strata < MAX_STRATA
            {
                // The doubled sample, and then this cut's sweep, must still come in
                // under the exact answer (band 16000 at 1e-3 doubled twice, 240 ms,
                // to find the sweep no longer fitted).
                let more = cost::sampling_ns(2 * ex.points.len(), ends)
                    + cost::sampling_ns(2 * ex.points.len(), cut_ends);
                if spent + more + sweep > exact_cost {
                    give_up = true;
                    break;
                }
                samp.strata *= 2;
                ex = ExactSamples::new(&scene, &samp, seed, true, &coarse);
                spent += cost::sampling_ns(ex.points.len(), ends);
                continue;
            }
            open_largest_shares(walk, &mut cut, &est.per_box)?;
            generation += 1;
        }
        ans.samples = ex.points.len();
        // The target is met, but perhaps by an estimate that is mostly the sample's
        // noise: measured again where that is cheap (within what is left under the
        // exact answer's cost).
        if let (false, Some((_, total))) = (give_up || cut.boxes.is_empty(), checked) {
            let redo = cost::sampling_ns(ex.points.len(), ends)
                + cost::sampling_ns(ex.points.len(), 2 * pieces.len() + 8 * boxes.len() + 4);
            let budget = (estimate::REMEASURE_SHARE * exact_cost).min(exact_cost - spent - redo);
            let cut_of = estimate::JudgedCut {
                pieces: &pieces,
                boxes: &boxes,
                coarse: &coarse,
                f_cut: total,
            };
            if let Some((tight, n)) =
                estimate::remeasure(&scene, &est, &cut_of, budget, len1, sampling, seed)
            {
                ans.samples += n;
                if tight.error <= target.allowed(ex.integral * norm) {
                    est = tight;
                } else {
                    // The better measurement says the target is not met.
                    give_up = true;
                }
            }
        }
    }
    ans.estimate_s = t0.elapsed().as_secs_f64();
    if give_up {
        // Measuring did not reach the target within its budget: the exact answer.
        cut = Cut::default();
        cut.add(walk, 0, &mut |_| Ok(false))?;
        ans.samples = 0;
    }
    ans.clusters_visited = cut.visited;
    ans.leaves_opened = cut.leaves.len();
    ans.clusters_approximated = cut.boxes.len();
    ans.segments = cut.blocker_count(walk);
    if cut.boxes.is_empty() {
        // Nothing approximated: the exact integral of what the hull holds, by the
        // exact path's own choice of sweep (hidden ends taken out on long thin beams),
        // so that answering exactly here costs what `query_exact` costs.
        let (total, _) = scene.integrate(CutRef::EXACT, Sweep::Auto, None);
        ans.form_factor = (total * norm).clamp(0.0, 1.0);
        ans.stopped_by = StopReason::Exact;
        return Ok(());
    }
    // The cut is integrated exactly by the kinetic sweep (measured faster than the
    // certified per-direction integration on cuts with many boxes, whose corners
    // multiply the kinks to certify); the estimate sampled the same cut (τ̄ of the
    // nearest table sample, as the sweep uses it).
    let f = match f_cut {
        Some(f) => f,
        None => {
            scene
                .integrate(CutRef::new(&pieces, &boxes), Sweep::Plain, None)
                .0
                * norm
        }
    };
    ans.form_factor = f.clamp(0.0, 1.0);
    ans.correction = est.correction;
    ans.error_estimate = est.error;
    for &i in &cut.boxes {
        ans.error_bound += node_bound(geo, scale, &walk.nodes[i])?;
    }
    ans.error_bound = super::answer::capped_bound(ans.error_bound);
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
