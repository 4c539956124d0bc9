//! The paper's query (docs/design.md §5): the cut decided by Γ < ε, integrated exactly
//! by the kinetic sweep, with the error estimate of §5.1 when something was
//! approximated.

use super::answer::{Answer, StopReason};
use super::estimate::{self, Estimate, ExactSamples, Sampling};
use super::request::{table_at, RequestGeometry};
use super::walk::{cut_boxes, cut_pieces, node_bound, Cut, Walk};
use super::{cost, Criterion, QueryError, QueryOptions};
use crate::visibility::{CutBox, CutRef, RequestPieces, Sweep};

/// An ε answer's estimate from the first draws alone is kept when its noise (z·SE) is
/// at most this multiple of |Ĉ| (band 16000: ε .03 11–13 ms instead of 18, ε .01
/// 14–15 instead of 21). 1.5 also took band 4000's ε .03 (3.7 ms instead of 5.5,
/// estimate 3.0e-3 instead of 2.2e-3 for a true error of 1.3e-3) but put the lattice's
/// median estimate/true at 3.2 (`tests/api/target.rs`).
const FIRST_DRAWS_NOISE: f64 = 1.0;

/// A sampled estimate whose noise (z·SE) is at least this multiple of its sampled
/// error |Ĉ| cannot tell the cut's error from zero: Ĉ is within the sample's own
/// noise. On the picket fences (`penumbra scene fences`) such estimates were 1600
/// times the true error (median; Ĉ 5e-3 for a true error of 1e-5): the integrand
/// swings from one row's gaps lining up with the next's to not, many times a stratum,
/// and the swings cancel in the integral but not in a sample of 64 directions.
const UNRESOLVED_NOISE: f64 = 1.0;

/// Such an unresolved estimate is replaced by the exact measurement where the exact
/// sweep is predicted to cost at most this many times the sample (the fences: 4.5;
/// band clouds of 4000 occluders and the lattice: far more, so they keep sampling).
const UNRESOLVED_EXACT_SHARE: f64 = 10.0;

/// The paper's query: the cut by Γ < ε, integrated exactly (kinetic sweep), with the
/// error estimate when something was approximated: sampled, or measured against the
/// exact answer where that is predicted cheaper.
#[allow(clippy::too_many_arguments)]
pub(super) fn query_eps<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk<'_, D>,
    opts: &QueryOptions,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) -> Result<(), QueryError> {
    let cut = eps_cut(geo, scale, walk, opts)?;
    ans.clusters_visited = cut.visited;
    ans.leaves_opened = cut.leaves.len();
    ans.clusters_approximated = cut.boxes.len();
    for &i in &cut.boxes {
        ans.error_bound += node_bound(geo, scale, &walk.nodes[i])?;
    }
    ans.error_bound = super::answer::capped_bound(ans.error_bound);
    ans.segments = cut.blocker_count(walk);
    let scene = RequestPieces::new(&geo.prep, &walk.blockers);
    let pieces = cut_pieces(&scene, walk, &cut);
    let cboxes = cut_boxes(walk, &cut, true)?;
    // A cut with nothing approximated holds every piece of the hull: integrate it as
    // the exact path does (hidden ends taken out on long thin beams), so an ε answer
    // that ends exact costs what `query_exact` costs.
    let total = if cboxes.is_empty() {
        scene.integrate(CutRef::EXACT, Sweep::Auto, None).0
    } else {
        scene
            .integrate(CutRef::new(&pieces, &cboxes), Sweep::Plain, None)
            .0
    };
    ans.form_factor = (total / (2.0 * geo.prep.len1)).clamp(0.0, 1.0);
    if cut.boxes.is_empty() {
        ans.stopped_by = StopReason::Exact;
        return Ok(());
    }
    ans.stopped_by = StopReason::Eps;
    let t0 = std::time::Instant::now();
    let judged = estimate::JudgedCut {
        pieces: &pieces,
        boxes: &cboxes,
        coarse: &cboxes,
        f_cut: total,
    };
    eps_estimate(&scene, geo.prep.len1, walk, &judged, sampling, seed, ans);
    ans.estimate_s = t0.elapsed().as_secs_f64();
    Ok(())
}

/// The cut of the paper's criterion: a cluster is approximated where its Γ (or the
/// line-space bound, by `opts.criterion`) is below ε.
fn eps_cut<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk<'_, D>,
    opts: &QueryOptions,
) -> Result<Cut, QueryError> {
    let mut cut = Cut::default();
    let mut gamma_ok = |i: usize| -> Result<bool, QueryError> {
        let (Some(m), true) = (scale, opts.eps > 0.0) else {
            return Ok(false);
        };
        let n = &walk.nodes[i];
        let root_dr = geo.max_width(n.max - n.min).sqrt();
        let r1 = table_at(n.cluster.r1(m)?, geo.theta12);
        let r2_filtered = table_at(n.cluster.r2_filtered()?, geo.theta12);
        let gamma = match opts.criterion {
            Criterion::Paper if geo.rmin > 0.0 => {
                2.0 * geo.delta_theta * root_dr / geo.rmin * geo.t_factor * (r1 + r2_filtered)
            }
            Criterion::Paper => f64::INFINITY,
            Criterion::Bound => geo.delta_theta * root_dr * (r1 + r2_filtered) / geo.prep.len1,
        };
        Ok(gamma < opts.eps)
    };
    cut.add(walk, 0, &mut gamma_ok)?;
    Ok(cut)
}

/// The error of an ε answer's approximate cut `judged`: measured exactly where the
/// exact sweep is predicted to cost no more than sampling (the estimate is then the
/// true error plus the exact path's own tolerance), sampled otherwise, and measured
/// again where the sample is mostly noise and that is cheap.
fn eps_estimate<D: AsRef<[u8]>>(
    scene: &RequestPieces,
    len1: f64,
    walk: &Walk<'_, D>,
    judged: &estimate::JudgedCut,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) {
    let predicted = cost::predict(scene, walk.blockers.len());
    let exact_cost = predicted.exact_ns;
    let sampled_cost = predicted.direction_ns * (sampling.strata * sampling.per_stratum) as f64;
    if exact_cost <= sampled_cost {
        let exact =
            (scene.integrate(CutRef::EXACT, Sweep::Auto, None).0 / (2.0 * len1)).clamp(0.0, 1.0);
        ans.correction = exact - ans.form_factor;
        ans.error_estimate = ans.correction.abs() + estimate::EXACT_TOLERANCE;
        return;
    }
    let (est, samples) = sampled_estimate(scene, len1, judged, sampling, seed);
    if est.noise >= UNRESOLVED_NOISE * est.correction.abs()
        && exact_cost <= UNRESOLVED_EXACT_SHARE * sampled_cost
    {
        // The sample cannot resolve the cut's error (a periodic structure's
        // integrand swings between its draws, and the swings cancel in the integral):
        // where the exact sweep costs a few samples, the error is measured exactly.
        let exact =
            (scene.integrate(CutRef::EXACT, Sweep::Auto, None).0 / (2.0 * len1)).clamp(0.0, 1.0);
        ans.samples = samples;
        ans.correction = exact - ans.form_factor;
        ans.error_estimate = ans.correction.abs() + estimate::EXACT_TOLERANCE;
        return;
    }
    ans.samples = samples;
    ans.correction = est.correction;
    ans.error_estimate = est.checked(judged.f_cut / (2.0 * len1));
    // As a target query does: an estimate that is mostly noise is measured again
    // where that is cheap.
    let budget = estimate::REMEASURE_SHARE * exact_cost;
    if let Some((tight, n)) = estimate::remeasure(scene, &est, judged, budget, len1, sampling, seed)
    {
        ans.samples += n;
        ans.correction = tight.correction;
        ans.error_estimate = tight.error;
    }
}

/// The sampled estimate of the cut's error and the directions it took. Half the
/// directions first (the first draw of each stratum). Their noise is about twice the
/// full sample's (half the draws, strata collapsed in pairs), so where it is within
/// [`FIRST_DRAWS_NOISE`] |Ĉ| the estimate is at most about 1.4 times what the full
/// sample would say, at half its cost: kept. Otherwise the rest is drawn and the
/// answer is the full sample's, as before.
fn sampled_estimate(
    scene: &RequestPieces,
    len1: f64,
    judged: &estimate::JudgedCut,
    sampling: &Sampling,
    seed: u64,
) -> (Estimate, usize) {
    let boxes: &[CutBox] = judged.boxes;
    let mut ex = ExactSamples::first_draws(scene, sampling, seed, boxes);
    let first = estimate::estimate_first_draws(scene, &ex, judged.pieces, boxes, len1, sampling.z);
    match first {
        Some((est, _)) if est.noise <= FIRST_DRAWS_NOISE * est.correction.abs() => {
            (est, sampling.strata)
        }
        first => {
            ex.complete(scene);
            let first_cut = first.map(|f| f.1).unwrap_or_default();
            let est = estimate::estimate_knowing(
                scene,
                &ex,
                judged.pieces,
                boxes,
                len1,
                sampling.z,
                false,
                &first_cut,
            );
            (est, ex.points.len())
        }
    }
}
