//! The hierarchy walk under the hull of S1' and S2' (clusters whose box misses it are
//! culled), the cut through it (leaves kept exact, clusters approximated by τ̄), and the
//! paper's query: the cut decided by Γ < ε, integrated exactly by the kinetic sweep.

use super::answer::{Answer, StopReason};
use super::estimate::{self, ExactSamples, Sampling};
use super::request::{table_at, RequestGeometry};
use super::{cost, Criterion, QueryError, QueryOptions};
use crate::cache::{Cache, Cluster};
use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{DVec2, Segment};
use crate::visibility::{Blocker, CutBox, CutRef, Prepared, RequestPieces, Sweep};

fn box_meets_segment(min: DVec2, max: DVec2, s: &Segment) -> bool {
    crate::geometry::Aabb { min, max }.intersects_segment(s)
}

/// What the query found under the hull of S1' and S2': every cluster whose box
/// touches it, and the exact occluders of its leaves.
pub(super) struct Walk<'a, D: AsRef<[u8]>> {
    pub(super) nodes: Vec<WalkNode<'a, D>>,
    pub(super) blockers: Vec<Blocker>,
}

/// A cluster the walk reached, its box in the request's frame.
pub(super) struct WalkNode<'a, D: AsRef<[u8]>> {
    cluster: Cluster<'a, D>,
    min: DVec2,
    max: DVec2,
    /// Leaf: its blockers. Internal: the walk indices of its children in the hull.
    leaf: Option<std::ops::Range<usize>>,
    pub(super) children: Vec<usize>,
    /// The box meets S1' or S2': never approximated.
    meets_ends: bool,
}

impl<'a, D: AsRef<[u8]>> Walk<'a, D> {
    pub(super) fn new(cache: &'a Cache<D>, prep: &Prepared) -> Result<Self, QueryError> {
        let mut nodes: Vec<WalkNode<'a, D>> = Vec::new();
        let mut blockers = Vec::new();
        // (cache node, parent's walk index)
        let mut stack: Vec<(usize, Option<usize>)> = vec![(0, None)];
        // `open` checks each record only as it is followed; a damaged child range could
        // reach a node twice (or exponentially often), so remember where we have been.
        let mut seen = vec![0u64; (cache.node_count() as usize).div_ceil(64)];
        while let Some((i, parent)) = stack.pop() {
            let cluster = cache.cluster(i)?;
            let (w, bit) = (i / 64, 1u64 << (i % 64));
            match seen.get_mut(w) {
                Some(word) if *word & bit == 0 => *word |= bit,
                _ => return Err(QueryError::DamagedTree { index: i }),
            }
            let (bmin, bmax) = {
                let (min, max) = cluster.bounds();
                (min - prep.origin, max - prep.origin)
            };
            if !prep.hull_touches_box(bmin, bmax) {
                continue;
            }
            let me = nodes.len();
            if let Some(p) = parent {
                nodes[p].children.push(me);
            }
            if cluster.is_leaf() {
                let first = blockers.len();
                for rec in cluster.segments()? {
                    let rec = rec?;
                    if let Some(b) = Blocker::new(prep, &rec) {
                        blockers.push(b);
                    }
                }
                nodes.push(WalkNode {
                    cluster,
                    min: bmin,
                    max: bmax,
                    leaf: Some(first..blockers.len()),
                    children: Vec::new(),
                    meets_ends: true,
                });
                continue;
            }
            // Grown a little: the clipped ends are rounded, and refining is always safe.
            let extent = (bmax - bmin)
                .abs()
                .max_element()
                .max(bmin.abs().max_element())
                .max(bmax.abs().max_element());
            let grow = DVec2::splat(REL_SLACK * extent);
            let (gmin, gmax) = (bmin - grow, bmax + grow);
            // A box that reaches behind the line of S1 or S2 lies between the two hits
            // on some lines of a direction and not on others, so one τ̄ for the
            // direction would be wrong: such boxes are opened, like those meeting S1'
            // or S2' (measured: approximating them made the estimate miss on rooms).
            let corners = [
                gmin,
                DVec2::new(gmax.x, gmin.y),
                gmax,
                DVec2::new(gmin.x, gmax.y),
            ];
            let in_front = corners
                .iter()
                .all(|&c| prep.s1.side(c) > 0.0 && prep.s2.side(c) > 0.0);
            let meets_ends = !in_front
                || box_meets_segment(gmin, gmax, &prep.s1)
                || box_meets_segment(gmin, gmax, &prep.s2);
            nodes.push(WalkNode {
                cluster,
                min: bmin,
                max: bmax,
                leaf: None,
                children: Vec::new(),
                meets_ends,
            });
            // Children in reverse so that they are visited in stored order.
            for c in cluster.children().rev() {
                stack.push((c, Some(me)));
            }
        }
        Ok(Walk { nodes, blockers })
    }
}

/// A cut through the walk: leaves kept exact and clusters approximated.
#[derive(Default)]
pub(super) struct Cut {
    pub(super) leaves: Vec<usize>,
    pub(super) boxes: Vec<usize>,
    pub(super) visited: usize,
}

impl Cut {
    /// Classify walk node `i` (and, if it must be opened, its subtree): a leaf stays
    /// exact, a cluster meeting S1'/S2' is opened, any other is approximated when
    /// `approx` says so.
    pub(super) fn add<D: AsRef<[u8]>>(
        &mut self,
        walk: &Walk<'_, D>,
        i: usize,
        approx: &mut dyn FnMut(usize) -> Result<bool, QueryError>,
    ) -> Result<(), QueryError> {
        let mut stack = vec![i];
        while let Some(i) = stack.pop() {
            self.visited += 1;
            let n = &walk.nodes[i];
            if n.leaf.is_some() {
                self.leaves.push(i);
            } else if !n.meets_ends && approx(i)? {
                self.boxes.push(i);
            } else {
                stack.extend(n.children.iter().rev());
            }
        }
        Ok(())
    }

    pub(super) fn blocker_count<D: AsRef<[u8]>>(&self, walk: &Walk<'_, D>) -> usize {
        self.leaves
            .iter()
            .map(|&i| walk.nodes[i].leaf.clone().map_or(0, |r| r.len()))
            .sum()
    }
}

/// The worst-case line-space bound of approximating walk node `i` (docs/design.md §5).
pub(super) fn node_bound<D: AsRef<[u8]>>(
    geo: &RequestGeometry,
    scale: Option<usize>,
    n: &WalkNode<'_, D>,
) -> Result<f64, QueryError> {
    let Some(m) = scale else {
        return Ok(f64::INFINITY);
    };
    let root_dr = geo.max_width(n.max - n.min).sqrt();
    let r1_max = geo.max_over_range(n.cluster.r1(m)?);
    let r2_max = geo.max_over_range(n.cluster.r2_exact()?);
    Ok(geo.delta_theta * root_dr * (r1_max + r2_max) / geo.prep.len1)
}

pub(super) fn cut_boxes<'a, D: AsRef<[u8]>>(
    walk: &Walk<'a, D>,
    cut: &Cut,
    nearest: bool,
) -> Result<Vec<CutBox<'a>>, QueryError> {
    let mut out = Vec::with_capacity(cut.boxes.len());
    for &i in &cut.boxes {
        let n = &walk.nodes[i];
        out.push(CutBox {
            min: n.min,
            max: n.max,
            tau_bar: n.cluster.tau_bar()?,
            nearest,
        });
    }
    Ok(out)
}

pub(super) fn cut_pieces<D: AsRef<[u8]>>(
    scene: &RequestPieces,
    walk: &Walk<'_, D>,
    cut: &Cut,
) -> Vec<u32> {
    let mut out = Vec::new();
    for &i in &cut.leaves {
        if let Some(r) = walk.nodes[i].leaf.clone() {
            out.extend(scene.pieces_of(r));
        }
    }
    out
}

/// An ε answer's estimate from the first draws alone is kept when its noise (z·SE) is
/// at most this multiple of |Ĉ| (band 16000: ε .03 11–13 ms instead of 18, ε .01
/// 14–15 instead of 21). 1.5 also took band 4000's ε .03 (3.7 ms instead of 5.5,
/// estimate 3.0e-3 instead of 2.2e-3 for a true error of 1.3e-3) but put the lattice's
/// median estimate/true at 3.2 (`tests/api/target.rs`).
const FIRST_DRAWS_NOISE: f64 = 1.0;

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
    // Where the exact sweep is predicted to cost no more than sampling the error, the
    // error is measured exactly instead: the estimate is then the true error (plus the
    // exact path's own tolerance), at no more than a sampled estimate's cost.
    let predicted = cost::predict(&scene, walk.blockers.len());
    let exact_cost = predicted.exact_ns;
    let sampled_cost = predicted.direction_ns * (sampling.strata * sampling.per_stratum) as f64;
    if exact_cost <= sampled_cost {
        let exact = (scene.integrate(CutRef::EXACT, Sweep::Auto, None).0 / (2.0 * geo.prep.len1))
            .clamp(0.0, 1.0);
        ans.correction = exact - ans.form_factor;
        ans.error_estimate = ans.correction.abs() + estimate::EXACT_TOLERANCE;
        ans.estimate_s = t0.elapsed().as_secs_f64();
        return Ok(());
    }
    // Half the directions first (the first draw of each stratum). Their noise is about
    // twice the full sample's (half the draws, strata collapsed in pairs), so where it
    // is within FIRST_DRAWS_NOISE |Ĉ| the estimate is at most about 1.4 times what the
    // full sample would say, at half its cost: kept. Otherwise the rest is drawn and
    // the answer is the full sample's, as before.
    let mut ex = ExactSamples::first_draws(&scene, sampling, seed, &cboxes);
    let first =
        estimate::estimate_first_draws(&scene, &ex, &pieces, &cboxes, geo.prep.len1, sampling.z);
    let (est, samples) = match first {
        Some((est, _)) if est.noise <= FIRST_DRAWS_NOISE * est.correction.abs() => {
            (est, sampling.strata)
        }
        first => {
            ex.complete(&scene);
            let first_cut = first.map(|f| f.1).unwrap_or_default();
            let est = estimate::estimate_knowing(
                &scene,
                &ex,
                &pieces,
                &cboxes,
                geo.prep.len1,
                sampling.z,
                false,
                &first_cut,
            );
            (est, ex.points.len())
        }
    };
    ans.samples = samples;
    ans.correction = est.correction;
    ans.error_estimate = est.checked(total / (2.0 * geo.prep.len1));
    // As a target query does: an estimate that is mostly noise is measured again
    // where that is cheap.
    let cut_of = estimate::JudgedCut {
        pieces: &pieces,
        boxes: &cboxes,
        coarse: &cboxes,
        f_cut: total,
    };
    let budget = estimate::REMEASURE_SHARE * exact_cost;
    if let Some((tight, n)) =
        estimate::remeasure(&scene, &est, &cut_of, budget, geo.prep.len1, sampling, seed)
    {
        ans.samples += n;
        ans.correction = tight.correction;
        ans.error_estimate = tight.error;
    }
    ans.estimate_s = t0.elapsed().as_secs_f64();
    Ok(())
}
