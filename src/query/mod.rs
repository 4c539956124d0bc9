//! Form factors from a baked cache, to an error target or at the paper's ε
//! (docs/design.md §5, §5.1).
//!
//! A request first walks the hierarchy under the hull of S1' and S2' (clusters whose
//! box misses it are culled) and finds a *cut*: a leaf contributes its exact segments;
//! a cluster whose box meets S1' or S2', or reaches behind the line of either, is never
//! approximated; any other may be replaced by its mean transmittance τ̄. Which ones are
//! is decided by the paper's criterion Γ < ε (an ε query), or by measuring: a target
//! query starts from the coarsest cut, estimates its error by sampling the exact
//! integrand against the cut's ([`crate::query::estimate`]), and opens the clusters that
//! carry most of it until the estimate meets the target. The cut is then integrated
//! exactly by the panel-free kinetic sweep ([`crate::visibility::perdir::Scene::integrate_kinetic`]):
//! at ε = 0 nothing is approximated and the answer is the exact form factor of
//! docs/design.md §2.

pub mod estimate;

use crate::bake::table;
use crate::cache::{Cache, CacheError, NodeRecord};
use crate::geometry::{DVec2, Segment};
use crate::scene::SceneSegment;
use crate::visibility::exact::{self, normal_angle_of_line, Blocker, Frame, Prepared};
use crate::visibility::perdir::{self, CutBox};
use estimate::{ExactSamples, Sampling};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// Which refinement criterion decides that a cluster may be approximated.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub enum Criterion {
    /// The paper's Γ = 2 δθ √δρ / rmin · T(α, β, θ12) · (R1 + R2).
    #[default]
    Paper,
    /// The line-space bound δθ √δρ (R1 + R2) / |S1| (docs/design.md §5).
    Bound,
}

impl Criterion {
    /// `"paper"` or `"bound"`, as in the CLI and the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Criterion::Paper => "paper",
            Criterion::Bound => "bound",
        }
    }
}

/// What a query is asked for: the paper's threshold ε, or an error target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct QueryOptions {
    /// The paper's threshold on Γ (0: exact). Ignored when `target` is set.
    pub eps: f64,
    /// The criterion that `eps` thresholds.
    pub criterion: Criterion,
    /// Refine until the estimated error is below this target (docs/design.md §5.1).
    pub target: Option<Target>,
}

impl Default for QueryOptions {
    fn default() -> Self {
        QueryOptions {
            eps: 0.0,
            criterion: Criterion::Paper,
            target: None,
        }
    }
}

/// An error target: absolute (`|F − F_exact| ≤ E`) or relative (`≤ R·F`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Target {
    /// `|F − F_exact| ≤ E`.
    Abs(f64),
    /// `|F − F_exact| ≤ R·F`.
    Rel(f64),
}

impl Target {
    /// `"max_error"` or `"max_rel_error"`, as in the CLI and the JSON.
    pub fn name(&self) -> &'static str {
        match self {
            Target::Abs(_) => "max_error",
            Target::Rel(_) => "max_rel_error",
        }
    }
    /// The target's number (E or R).
    pub fn value(&self) -> f64 {
        match self {
            Target::Abs(x) | Target::Rel(x) => *x,
        }
    }
    /// The absolute error allowed for an answer of about `f`.
    fn allowed(&self, f: f64) -> f64 {
        match self {
            Target::Abs(e) => *e,
            Target::Rel(r) => r * f.abs(),
        }
    }
}

/// Why a query stopped refining.
pub mod stop {
    /// Nothing was approximated: the answer is exact.
    pub const EXACT: &str = "exact";
    /// The paper's criterion decided the cut (an ε query).
    pub const EPS: &str = "eps";
    /// The estimated error reached the target.
    pub const TARGET: &str = "target";
    /// A target query used its most refinement rounds, or the estimate met the target
    /// for the sampled F but not for the final one: the estimate is above the target.
    pub const ROUNDS: &str = "rounds";
}

/// One answer.
///
/// `error_estimate` estimates `|form_factor − F_exact|` from a stratified sample of the
/// exact integrand (docs/design.md §5.1): `|Ĉ| + 3·SE` of the sampled correction Ĉ (the
/// cut itself is integrated exactly, so there is no θ-integration error to add).
/// `error_bound` is the worst-case line-space bound
/// summed over the approximated clusters (`δθ √δρ (R1 + R2) / |S1|`, docs/design.md §5;
/// infinite when the tables have no angular scale wide enough). Both are 0 when nothing
/// was approximated.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Answer {
    /// F(S1 → S2) of the cut (exact when nothing was approximated).
    pub form_factor: f64,
    /// Estimate of `|form_factor − F_exact|` (see above).
    pub error_estimate: f64,
    /// Worst-case bound of the same error (see above).
    pub error_bound: f64,
    /// Ĉ: the sampled estimate of `F_exact − form_factor` (0 if nothing approximated).
    /// `form_factor + correction` is usually closer to the truth; its own error is
    /// of the order of the standard error, which is not reported separately.
    pub correction: f64,
    /// Clusters whose criterion was evaluated or that were refined because their box
    /// meets S1' or S2' (culled clusters are not counted).
    pub clusters_visited: usize,
    /// Clusters replaced by their mean transmittance.
    pub clusters_approximated: usize,
    /// Leaves whose exact segments entered the integral.
    pub leaves_opened: usize,
    /// Exact segments that entered the integral.
    pub segments: usize,
    /// ε of the request (0 for a target query).
    pub eps: f64,
    /// The target, if one was asked (`max_error` or `max_rel_error`, and its value).
    pub target: Option<(&'static str, f64)>,
    /// Why refining stopped: `exact`, `eps`, `target` or `rounds` (see [`stop`]).
    pub stopped_by: &'static str,
    /// Directions sampled for the estimate.
    pub samples: usize,
    /// Computed by the exact path (`--exact`), ignoring the tables.
    pub exact: bool,
    /// `paper`, `bound`, `target` or `exact`.
    pub criterion: &'static str,
    /// Wall-clock time of the query, in seconds.
    pub time_s: f64,
}

/// Why a query could not be answered.
#[derive(Debug, thiserror::Error)]
pub enum QueryError {
    /// The cache is damaged where the query followed it; run `penumbra verify CACHE`
    /// and bake the scene again.
    #[error(transparent)]
    Cache(#[from] CacheError),
    /// The request is outside what f64 can compute (S1 far too short for its distance
    /// to S2); the message says how to fix it.
    #[error(transparent)]
    Exact(#[from] exact::ExactError),
    /// ε must be a finite number ≥ 0 (0 means exact).
    #[error("eps {0} is not a finite number >= 0")]
    BadEps(f64),
    /// An error target must be a finite number > 0 (`--max-error 1e-4`,
    /// `--max-rel-error 1e-3`); for an exact answer use `--exact`.
    #[error("{name} {value} is not a finite number > 0")]
    BadTarget {
        /// `max_error` or `max_rel_error`.
        name: &'static str,
        /// The value refused.
        value: f64,
    },
    /// S1 and S2 must have finite coordinates of magnitude at most 1e150 (the scene
    /// format's cap, so that lengths and products stay finite) and distinct ends.
    #[error("{0} is not a valid segment (ends must be distinct, coordinates finite and at most 1e150 in magnitude)")]
    BadSegment(&'static str),
    /// A stored segment has non-finite or out-of-range coordinates, or a transmittance
    /// outside [0, 1]: the cache is damaged. Run `penumbra verify CACHE` and bake again.
    #[error("cache segment {index} is damaged (coordinates or transmittance out of range); bake the scene again")]
    DamagedSegment {
        /// The segment's index in the cache.
        index: u64,
    },
    /// A node is reached twice from the root: the stored tree is not a tree. Run
    /// `penumbra verify CACHE` and bake again.
    #[error("cache node {index} is reached twice from the root: the hierarchy is damaged; bake the scene again")]
    DamagedTree {
        /// The node's index in the cache.
        index: usize,
    },
}

fn check_segment(s: &Segment, name: &'static str) -> Result<(), QueryError> {
    let cap = crate::scene::MAX_ABS_COORDINATE;
    let ok = [s.a.x, s.a.y, s.b.x, s.b.y]
        .iter()
        .all(|v| v.is_finite() && v.abs() <= cap)
        && s.a != s.b;
    if ok {
        Ok(())
    } else {
        Err(QueryError::BadSegment(name))
    }
}

/// What Γ needs of a request, computed once.
struct RequestGeometry {
    prep: Prepared,
    theta12: f64,
    /// Half-width of the θ-range of the lines meeting both, around θ12.
    delta_theta: f64,
    /// [θ12 − δθ, θ12 + δθ], unwrapped (may leave [0, π)).
    range: (f64, f64),
    rmin: f64,
    t_factor: f64,
}

/// Signed angular difference of two line directions, in (−π/2, π/2].
fn angle_diff(a: f64, b: f64) -> f64 {
    let mut d = (a - b) % PI;
    if d > 0.5 * PI {
        d -= PI;
    }
    if d <= -0.5 * PI {
        d += PI;
    }
    d
}

impl RequestGeometry {
    fn new(prep: Prepared) -> RequestGeometry {
        let m1 = prep.s1.midpoint();
        let m2 = prep.s2.midpoint();
        let theta12 = normal_angle_of_line(m1, m2).unwrap_or(0.0);
        // The θ-set of the lines meeting both is bounded by critical directions of the
        // four ends; its farthest point from θ12 gives δθ.
        let bounds = exact::critical_directions(&prep, &[]);
        let mut delta = 0.0f64;
        for w in bounds.windows(2) {
            if w[1] > w[0] && Frame::new(&prep, 0.5 * (w[0] + w[1])).is_some() {
                delta = delta
                    .max(angle_diff(w[0], theta12).abs())
                    .max(angle_diff(w[1], theta12).abs());
            }
        }
        let rmin = prep.s1.distance(&prep.s2);
        let (alpha, beta) = (prep.world_s1.angle(), prep.world_s2.angle());
        // The paper's T = ½cos(α − β) − ½cos(α + β − 2θ) = sin(θ − α) sin(θ − β) takes θ
        // as the direction of the line (the angles it makes with S1 and S2), while our θ
        // is the angle of its normal: with the normal angle, T would vanish for the
        // paper's own set-up of two facing parallel segments.
        let dir12 = theta12 + 0.5 * PI;
        let t_factor =
            (0.5 * (alpha - beta).cos() - 0.5 * (alpha + beta - 2.0 * dir12).cos()).abs();
        RequestGeometry {
            prep,
            theta12,
            delta_theta: delta,
            range: (theta12 - delta, theta12 + delta),
            rmin,
            t_factor,
        }
    }

    /// The largest table value over the samples whose θ-cell meets the request's
    /// θ-range (period π).
    fn max_over_range(&self, values: &[f32]) -> f64 {
        let n = values.len();
        let h = PI / n as f64;
        let (a, b) = self.range;
        let first = ((a / h).floor() as i64) - 1;
        let last = (((b / h).ceil() as i64) + 1).min(first + n as i64);
        let mut best = 0.0f64;
        for k in first..=last {
            let v = values[k.rem_euclid(n as i64) as usize] as f64;
            if v > best {
                best = v;
            }
        }
        best
    }

    /// max of w(θ) = W|cos θ| + H|sin θ| over the request's θ-range.
    fn max_width(&self, size: DVec2) -> f64 {
        let w = |t: f64| size.x * t.cos().abs() + size.y * t.sin().abs();
        let (a, b) = self.range;
        let mut best = w(a).max(w(b)).max(w(self.theta12));
        // Interior maxima of W|cos| + H|sin| sit at ±atan(H/W) (mod π).
        let c = size.y.atan2(size.x);
        for base in [c, PI - c] {
            for k in -2..=2 {
                let t = base + k as f64 * PI;
                if t > a && t < b {
                    best = best.max(w(t));
                }
            }
        }
        best
    }
}

/// Linear interpolation of a θ-table (samples at iπ/n, period π).
fn table_at(values: &[f32], theta: f64) -> f64 {
    let n = values.len();
    let x = theta.rem_euclid(PI) / PI * n as f64;
    let i = (x.floor() as usize) % n;
    let f = x - x.floor();
    let j = (i + 1) % n;
    (1.0 - f) * values[i] as f64 + f * values[j] as f64
}

fn box_local(node: &NodeRecord, origin: DVec2) -> (DVec2, DVec2) {
    (
        DVec2::from_array(node.min) - origin,
        DVec2::from_array(node.max) - origin,
    )
}

fn box_meets_segment(min: DVec2, max: DVec2, s: &Segment) -> bool {
    crate::geometry::Aabb { min, max }.intersects_segment(s)
}

/// A stored segment, checked: `open` does not look at every record, so a damaged one
/// must be refused here rather than silently misread (a NaN transmittance would
/// otherwise vanish from the integral).
fn record_segment(r: &crate::cache::SegmentRecord, index: u64) -> Result<SceneSegment, QueryError> {
    let cap = crate::scene::MAX_ABS_COORDINATE;
    let coords_ok =
        r.a.iter()
            .chain(r.b.iter())
            .all(|v| v.is_finite() && v.abs() <= cap);
    if !coords_ok || !(0.0..=1.0).contains(&r.t) || r.a == r.b {
        return Err(QueryError::DamagedSegment { index });
    }
    Ok(SceneSegment {
        seg: Segment::new(DVec2::from_array(r.a), DVec2::from_array(r.b)),
        t: r.t,
    })
}

/// What the query found under the hull of S1' and S2': every cluster whose box
/// touches it, and the exact occluders of its leaves.
struct Walk {
    nodes: Vec<WNode>,
    blockers: Vec<Blocker>,
}

struct WNode {
    table_row: u32,
    min: DVec2,
    max: DVec2,
    /// Leaf: its blockers. Internal: the walk indices of its children in the hull.
    leaf: Option<std::ops::Range<usize>>,
    children: Vec<usize>,
    /// The box meets S1' or S2': never approximated.
    meets_ends: bool,
}

impl Walk {
    fn new<D: AsRef<[u8]>>(cache: &Cache<D>, prep: &Prepared) -> Result<Walk, QueryError> {
        let mut nodes: Vec<WNode> = Vec::new();
        let mut blockers = Vec::new();
        // (cache node, parent's walk index)
        let mut stack: Vec<(usize, Option<usize>)> = vec![(0, None)];
        // `open` checks each record only as it is followed; a damaged child range could
        // reach a node twice (or exponentially often), so remember where we have been.
        let mut seen = vec![0u64; (cache.node_count() as usize).div_ceil(64)];
        while let Some((i, parent)) = stack.pop() {
            let node = cache.node(i)?;
            let (w, bit) = (i / 64, 1u64 << (i % 64));
            match seen.get_mut(w) {
                Some(word) if *word & bit == 0 => *word |= bit,
                _ => return Err(QueryError::DamagedTree { index: i }),
            }
            let (bmin, bmax) = box_local(node, prep.origin);
            if !prep.hull_touches_box(bmin, bmax) {
                continue;
            }
            let me = nodes.len();
            if let Some(p) = parent {
                nodes[p].children.push(me);
            }
            if node.is_leaf() {
                let first = blockers.len();
                for (k, r) in cache.segments(node)?.iter().enumerate() {
                    let rec = record_segment(r, node.seg_start as u64 + k as u64)?;
                    if let Some(b) = Blocker::new(prep, &rec) {
                        blockers.push(b);
                    }
                }
                nodes.push(WNode {
                    table_row: node.table_row,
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
            let grow = DVec2::splat(1e-12 * extent);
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
            nodes.push(WNode {
                table_row: node.table_row,
                min: bmin,
                max: bmax,
                leaf: None,
                children: Vec::new(),
                meets_ends,
            });
            // Children in reverse so that they are visited in stored order.
            for c in node.children().rev() {
                stack.push((c as usize, Some(me)));
            }
        }
        Ok(Walk { nodes, blockers })
    }
}

/// A cut through the walk: leaves kept exact and clusters approximated.
#[derive(Default)]
struct Cut {
    leaves: Vec<usize>,
    boxes: Vec<usize>,
    visited: usize,
}

impl Cut {
    /// Classify walk node `i` (and, if it must be opened, its subtree): a leaf stays
    /// exact, a cluster meeting S1'/S2' is opened, any other is approximated when
    /// `approx` says so.
    fn add(
        &mut self,
        walk: &Walk,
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

    fn blocker_count(&self, walk: &Walk) -> usize {
        self.leaves
            .iter()
            .map(|&i| walk.nodes[i].leaf.clone().map_or(0, |r| r.len()))
            .sum()
    }
}

/// The worst-case line-space bound of approximating walk node `i` (docs/design.md §5).
fn node_bound<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    geo: &RequestGeometry,
    scale: Option<usize>,
    n: &WNode,
) -> Result<f64, QueryError> {
    let Some(m) = scale else {
        return Ok(f64::INFINITY);
    };
    let root_dr = geo.max_width(n.max - n.min).sqrt();
    let r1m = geo.max_over_range(cache.table(n.table_row, table::R1_FIRST + m)?);
    let r2m = geo.max_over_range(cache.table(n.table_row, table::R2_EXACT)?);
    Ok(geo.delta_theta * root_dr * (r1m + r2m) / geo.prep.len1)
}

/// The form factor from S1 to S2, from the cache alone: at threshold `opts.eps` (the
/// paper's criterion), or refined until the estimated error meets `opts.target`.
pub fn query<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    s1: &Segment,
    s2: &Segment,
    opts: &QueryOptions,
) -> Result<Answer, QueryError> {
    let start = Instant::now();
    check_segment(s1, "S1")?;
    check_segment(s2, "S2")?;
    if !(opts.eps.is_finite() && opts.eps >= 0.0) {
        return Err(QueryError::BadEps(opts.eps));
    }
    if let Some(t) = opts.target {
        if !(t.value().is_finite() && t.value() > 0.0) {
            return Err(QueryError::BadTarget {
                name: t.name(),
                value: t.value(),
            });
        }
    }
    if s1.length() < exact::MIN_SWEPT_S1 {
        // So short an S1 needs the exact sweep's rescaled frame (the tables' boxes live
        // in world coordinates): answer it exactly.
        let mut a = query_exact(cache, s1, s2)?;
        a.eps = if opts.target.is_some() { 0.0 } else { opts.eps };
        a.target = opts.target.map(|t| (t.name(), t.value()));
        a.exact = false;
        a.criterion = if opts.target.is_some() {
            "target"
        } else {
            opts.criterion.name()
        };
        a.time_s = start.elapsed().as_secs_f64();
        return Ok(a);
    }
    let mut ans = Answer {
        form_factor: 0.0,
        error_estimate: 0.0,
        error_bound: 0.0,
        correction: 0.0,
        clusters_visited: 0,
        clusters_approximated: 0,
        leaves_opened: 0,
        segments: 0,
        eps: if opts.target.is_some() { 0.0 } else { opts.eps },
        target: opts.target.map(|t| (t.name(), t.value())),
        stopped_by: stop::EXACT,
        samples: 0,
        exact: false,
        criterion: if opts.target.is_some() {
            "target"
        } else {
            opts.criterion.name()
        },
        time_s: 0.0,
    };
    let Some(prep) = Prepared::new(s1, s2) else {
        ans.time_s = start.elapsed().as_secs_f64();
        return Ok(ans);
    };
    let geo = RequestGeometry::new(prep);
    let params = cache.params();
    let n_theta = params.n_theta as f64;
    let scales = params.r1_scales as usize;
    let scale = (0..scales).find(|&m| (1u64 << m) as f64 * PI / n_theta >= geo.delta_theta);
    let walk = Walk::new(cache, &geo.prep)?;
    if walk.nodes.is_empty() {
        // Nothing of the scene is in the way: the unoccluded (crossed strings) value.
        let (total, _) = perdir::Scene::new(&geo.prep, &[]).integrate_kinetic(None, &[]);
        ans.form_factor = (total / (2.0 * geo.prep.len1)).clamp(0.0, 1.0);
        ans.time_s = start.elapsed().as_secs_f64();
        return Ok(ans);
    }
    let seed = estimate::request_seed(&[
        s1.a.x, s1.a.y, s1.b.x, s1.b.y, s2.a.x, s2.a.y, s2.b.x, s2.b.y,
    ]);
    let sampling = Sampling::default();
    match opts.target {
        None => query_eps(cache, &geo, scale, &walk, opts, &sampling, seed, &mut ans)?,
        Some(t) => query_target(cache, &geo, scale, &walk, t, &sampling, seed, &mut ans)?,
    }
    ans.time_s = start.elapsed().as_secs_f64();
    Ok(ans)
}

fn cut_boxes<'a, D: AsRef<[u8]>>(
    cache: &'a Cache<D>,
    walk: &Walk,
    cut: &Cut,
    nearest: bool,
) -> Result<Vec<CutBox<'a>>, QueryError> {
    let mut out = Vec::with_capacity(cut.boxes.len());
    for &i in &cut.boxes {
        let n = &walk.nodes[i];
        out.push(CutBox {
            min: n.min,
            max: n.max,
            tau_bar: cache.table(n.table_row, table::TAU_BAR)?,
            nearest,
        });
    }
    Ok(out)
}

fn cut_pieces(scene: &perdir::Scene, walk: &Walk, cut: &Cut) -> Vec<u32> {
    let mut out = Vec::new();
    for &i in &cut.leaves {
        if let Some(r) = walk.nodes[i].leaf.clone() {
            out.extend(scene.pieces_of(r));
        }
    }
    out
}

/// The paper's query: the cut by Γ < ε, integrated exactly (kinetic sweep), with the
/// sampled error estimate when something was approximated.
#[allow(clippy::too_many_arguments)]
fn query_eps<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk,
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
        let r1 = table_at(cache.table(n.table_row, table::R1_FIRST + m)?, geo.theta12);
        let r2f = table_at(cache.table(n.table_row, table::R2_FILTERED)?, geo.theta12);
        let gamma = match opts.criterion {
            Criterion::Paper if geo.rmin > 0.0 => {
                2.0 * geo.delta_theta * root_dr / geo.rmin * geo.t_factor * (r1 + r2f)
            }
            Criterion::Paper => f64::INFINITY,
            Criterion::Bound => geo.delta_theta * root_dr * (r1 + r2f) / geo.prep.len1,
        };
        Ok(gamma < opts.eps)
    };
    cut.add(walk, 0, &mut gamma_ok)?;
    ans.clusters_visited = cut.visited;
    ans.leaves_opened = cut.leaves.len();
    ans.clusters_approximated = cut.boxes.len();
    for &i in &cut.boxes {
        ans.error_bound += node_bound(cache, geo, scale, &walk.nodes[i])?;
    }
    ans.segments = cut.blocker_count(walk);
    let scene = perdir::Scene::new(&geo.prep, &walk.blockers);
    let pieces = cut_pieces(&scene, walk, &cut);
    let cboxes = cut_boxes(cache, walk, &cut, true)?;
    let (total, _) = scene.integrate_kinetic(Some(&pieces), &cboxes);
    ans.form_factor = (total / (2.0 * geo.prep.len1)).clamp(0.0, 1.0);
    if cut.boxes.is_empty() {
        ans.stopped_by = stop::EXACT;
        return Ok(());
    }
    ans.stopped_by = stop::EPS;
    let ex = ExactSamples::new(&scene, sampling, seed, false);
    let est = estimate::estimate(
        &scene,
        &ex,
        &pieces,
        &cboxes,
        geo.prep.len1,
        sampling.z,
        false,
    );
    ans.samples = ex.points.len();
    ans.correction = est.correction;
    ans.error_estimate = est.error;
    Ok(())
}

/// A target query on a hull with at most this many exact occluders answers exactly:
/// measuring a cut costs 512 sweeps of the hull, and with the panel-free exact sweep
/// the two cost the same near 400 (band clouds, one run: 400 occluders in the hull,
/// exact 21 ms, a 1e-2 target 20 ms; 808: 77 ms against 21 ms).
const EXACT_BELOW: usize = 400;

/// Most refinement rounds of a target query (each opens at least one cluster).
const MAX_ROUNDS: usize = 64;

/// A target query: start from the coarsest cut, measure its error, open the clusters
/// that carry most of it, until the estimate is below the target.
#[allow(clippy::too_many_arguments)]
fn query_target<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    geo: &RequestGeometry,
    scale: Option<usize>,
    walk: &Walk,
    target: Target,
    sampling: &Sampling,
    seed: u64,
    ans: &mut Answer,
) -> Result<(), QueryError> {
    let len1 = geo.prep.len1;
    let norm = 1.0 / (2.0 * len1);
    let scene = perdir::Scene::new(&geo.prep, &walk.blockers);
    // Measuring a cut costs 512 sweeps of everything in the hull; below EXACT_BELOW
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
            boxes = cut_boxes(cache, walk, &cut, true)?;
            pieces = cut_pieces(&scene, walk, &cut);
            est = estimate::estimate(&scene, &ex, &pieces, &boxes, len1, sampling.z, true);
            if cut.boxes.is_empty() || est.error <= target.allowed(f_rough) || rounds == MAX_ROUNDS
            {
                break;
            }
            rounds += 1;
            // Open the clusters that carry 80% of the attributed error (at least one):
            // measured on band 4000 against 50% and 95%, fewest sampling rounds for the
            // least over-refinement (1e-3: 322 ms against 519 ms and 292 ms; 1e-2: 52 ms
            // against 104 ms at 95%).
            let mut order: Vec<usize> = (0..cut.boxes.len()).collect();
            order.sort_by(|&a, &b| est.per_box[b].total_cmp(&est.per_box[a]).then(a.cmp(&b)));
            let total: f64 = est.per_box.iter().sum();
            let mut acc = 0.0;
            let mut open = Vec::new();
            for &k in &order {
                if !open.is_empty() && acc >= 0.8 * total {
                    break;
                }
                acc += est.per_box[k];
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
        ans.stopped_by = stop::EXACT;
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
        ans.error_bound += node_bound(cache, geo, scale, &walk.nodes[i])?;
    }
    ans.stopped_by = if ans.error_estimate <= target.allowed(ans.form_factor) {
        stop::TARGET
    } else {
        stop::ROUNDS
    };
    Ok(())
}

/// The exact form factor (docs/design.md §2) with every segment stored in the cache as an
/// occluder, ignoring the tables.
pub fn query_exact<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    s1: &Segment,
    s2: &Segment,
) -> Result<Answer, QueryError> {
    let start = Instant::now();
    check_segment(s1, "S1")?;
    check_segment(s2, "S2")?;
    exact::check_request(s1, s2)?;
    let n = cache.segment_count() as usize;
    let mut segs = Vec::with_capacity(n);
    for i in 0..n {
        segs.push(record_segment(cache.segment(i)?, i as u64)?);
    }
    let (f, stats) = exact::form_factor_with_stats(s1, s2, &segs);
    Ok(Answer {
        form_factor: f,
        error_estimate: 0.0,
        error_bound: 0.0,
        correction: 0.0,
        target: None,
        stopped_by: stop::EXACT,
        samples: 0,
        clusters_visited: 0,
        clusters_approximated: 0,
        leaves_opened: 0,
        segments: stats.occluders,
        eps: 0.0,
        exact: true,
        criterion: "exact",
        time_s: start.elapsed().as_secs_f64(),
    })
}

/// One line of a batch: S1, S2, and ε or an error target.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Request {
    /// The emitter.
    pub s1: Segment,
    /// The receiver.
    pub s2: Segment,
    /// ε (0 when a target is given).
    pub eps: f64,
    /// The error target, if the line gave one.
    pub target: Option<Target>,
    /// Line of the batch file it came from (0 when built in memory).
    pub line: usize,
}

/// Answer requests in parallel; answers come in the order of the requests, and each is
/// the same whatever the number of threads (every request is computed on its own).
pub fn query_batch<D: AsRef<[u8]> + Sync>(
    cache: &Cache<D>,
    requests: &[Request],
    criterion: Criterion,
    exact: bool,
) -> Vec<Result<Answer, QueryError>> {
    requests
        .par_iter()
        .map(|r| {
            if exact {
                query_exact(cache, &r.s1, &r.s2)
            } else {
                query(
                    cache,
                    &r.s1,
                    &r.s2,
                    &QueryOptions {
                        eps: r.eps,
                        criterion,
                        target: r.target,
                    },
                )
            }
        })
        .collect()
}

/// A malformed line of a batch file.
#[derive(Debug, thiserror::Error, PartialEq)]
#[error("{file}:{line}:{column}: {what}")]
pub struct BatchError {
    /// The batch file's name as given.
    pub file: String,
    /// Line, from 1.
    pub line: usize,
    /// Column (characters), from 1.
    pub column: usize,
    /// What is wrong.
    pub what: String,
}

/// Most requests one batch file may hold (a guard against a runaway input).
pub const MAX_BATCH: usize = 1 << 24;

const BATCH_FIELDS: [&str; 9] = [
    "s1.x0", "s1.y0", "s1.x1", "s1.y1", "s2.x0", "s2.y0", "s2.x1", "s2.y1", "eps",
];

/// Parse a batch file (formats/batch.md): one request a line,
/// `x0 y0 x1 y1 x0 y0 x1 y1 F9` (S1, S2, then ε or `max-error=E` or
/// `max-rel-error=R`), numbers as in the scene format, `#` comments and blank lines
/// ignored. The whole
/// file is checked before anything is answered: the first bad line refuses the batch.
pub fn parse_batch(bytes: &[u8], file: &str) -> Result<Vec<Request>, BatchError> {
    let err = |line: usize, column: usize, what: String| BatchError {
        file: file.to_string(),
        line,
        column,
        what,
    };
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let off = e.valid_up_to();
        let line = bytes[..off].iter().filter(|&&b| b == b'\n').count() + 1;
        err(line, 1, format!("invalid UTF-8 at byte offset {off}"))
    })?;
    let mut out = Vec::new();
    for (i, raw) in text.split('\n').enumerate() {
        let lineno = i + 1;
        let line = raw.strip_suffix('\r').unwrap_or(raw);
        // One rule with the scene format (formats/scene.md, S-CR): a CR is only part
        // of a CRLF line ending.
        if let Some(k) = line.find('\r') {
            return Err(err(
                lineno,
                line[..k].chars().count() + 1,
                "carriage return not followed by a line feed (use LF or CRLF line endings)".into(),
            ));
        }
        let body = match line.find('#') {
            Some(k) => &line[..k],
            None => line,
        };
        let mut fields: Vec<(usize, &str)> = Vec::new();
        let mut start = None;
        for (k, ch) in body
            .char_indices()
            .chain(std::iter::once((body.len(), ' ')))
        {
            let ws = ch == ' ' || ch == '\t';
            match (start, ws) {
                (None, false) => start = Some(k),
                (Some(s), true) => {
                    fields.push((s, &body[s..k]));
                    start = None;
                }
                _ => {}
            }
        }
        if fields.is_empty() {
            continue;
        }
        let col = |byte: usize| line[..byte].chars().count() + 1;
        if fields.len() != 9 {
            return Err(err(
                lineno,
                1,
                format!(
                    "expected 9 fields (S1 x0 y0 x1 y1, S2 x0 y0 x1 y1, eps or max-error=E or max-rel-error=R), found {}",
                    fields.len()
                ),
            ));
        }
        let mut v = [0.0f64; 8];
        for (j, (at, f)) in fields[..8].iter().enumerate() {
            match crate::scene::parse_number(f) {
                Some(x) if x.is_finite() && x.abs() <= crate::scene::MAX_ABS_COORDINATE => v[j] = x,
                Some(x) if x.is_finite() => {
                    return Err(err(
                        lineno,
                        col(*at),
                        format!(
                        "field {} ({}): {f:?} exceeds 1e150 in magnitude (the scene format's cap)",
                        j + 1,
                        BATCH_FIELDS[j]
                    ),
                    ))
                }
                _ => {
                    return Err(err(
                        lineno,
                        col(*at),
                        format!(
                            "field {} ({}): {f:?} is not a finite number",
                            j + 1,
                            BATCH_FIELDS[j]
                        ),
                    ))
                }
            }
        }
        let s1 = Segment::from_coords(v[0], v[1], v[2], v[3]);
        let s2 = Segment::from_coords(v[4], v[5], v[6], v[7]);
        if s1.a == s1.b {
            return Err(err(lineno, col(fields[0].0), "S1 has zero length".into()));
        }
        if s2.a == s2.b {
            return Err(err(lineno, col(fields[4].0), "S2 has zero length".into()));
        }
        // Field 9: ε, or `max-error=E`, or `max-rel-error=R`.
        let (at9, f9) = fields[8];
        let (key, num) = match f9.split_once('=') {
            Some((k, x)) => (Some(k), x),
            None => (None, f9),
        };
        let what = match key {
            None => "eps",
            Some("max-error") => "max-error",
            Some("max-rel-error") => "max-rel-error",
            Some(k) => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!(
                        "field 9: unknown key {k:?} (expected eps, max-error=E or max-rel-error=R)"
                    ),
                ))
            }
        };
        let x = match crate::scene::parse_number(num) {
            Some(x) if x.is_finite() => x,
            _ => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 ({what}): {num:?} is not a finite number"),
                ))
            }
        };
        let (eps, target) = match key {
            None if x < 0.0 => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 (eps): {x} is negative"),
                ))
            }
            None => (x, None),
            Some(_) if !(x > 0.0) => {
                return Err(err(
                    lineno,
                    col(at9),
                    format!("field 9 ({what}): {x} is not > 0"),
                ))
            }
            Some("max-error") => (0.0, Some(Target::Abs(x))),
            Some(_) => (0.0, Some(Target::Rel(x))),
        };
        if out.len() == MAX_BATCH {
            return Err(err(
                lineno,
                1,
                format!("more than {MAX_BATCH} requests in one batch"),
            ));
        }
        out.push(Request {
            s1,
            s2,
            eps,
            target,
            line: lineno,
        });
    }
    Ok(out)
}
