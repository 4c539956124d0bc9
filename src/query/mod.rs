//! Form factors from a baked cache, to an error target or at the paper's ε
//! (docs/design.md §5, §5.1).
//!
//! A request first walks the hierarchy under the hull of S1' and S2' (clusters whose
//! box misses it are culled) and finds a *cut*: a leaf contributes its exact segments;
//! a cluster whose box meets S1' or S2', or reaches behind the line of either, is never
//! approximated; any other may be replaced by its mean transmittance τ̄. Which ones are
//! is decided by the paper's criterion Γ < ε (an ε query), or by measuring: a target
//! query starts from the coarsest cut, estimates its error by sampling the exact
//! integrand against the cut's (`estimate.rs`), and opens the clusters that
//! carry most of it until the estimate meets the target. The cut is then integrated
//! exactly by the panel-free kinetic sweep (`crate::visibility::RequestPieces::integrate`):
//! at ε = 0 nothing is approximated and the answer is the exact form factor of
//! docs/design.md §2.

mod answer;
mod batch;
mod cost;
mod eps;
pub(crate) mod estimate;
mod request;
mod target;
mod walk;

pub use answer::{Answer, CutCriterion, StopReason};
pub use batch::{
    parse_batch, to_batch_text, BatchError, BatchMethod, BatchOptions, Request, MAX_BATCH,
};
pub use cost::CostPrediction;
pub use target::SAMPLE_DIRECTIONS;

use crate::cache::{Cache, CacheError};
use crate::geometry::Segment;
use crate::visibility::{self, CutRef, Prepared, RequestPieces, Sweep};
use estimate::Sampling;
use request::RequestGeometry;
use std::f64::consts::PI;
use std::time::Instant;
use walk::Walk;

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

impl std::fmt::Display for Criterion {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Criterion {
    type Err = String;

    /// `"paper"` or `"bound"` ([`Criterion::name`]).
    fn from_str(s: &str) -> Result<Self, String> {
        [Criterion::Paper, Criterion::Bound]
            .into_iter()
            .find(|c| c.name() == s)
            .ok_or_else(|| format!("{s:?} is not a criterion (paper or bound)"))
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
    Exact(#[from] visibility::ExactError),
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
    /// S1 and S2 must have finite coordinates of magnitude at most
    /// [`MAX_ABS_COORDINATE`](crate::scene::MAX_ABS_COORDINATE) (the scene format's cap,
    /// so that lengths and products stay finite) and distinct ends.
    #[error("{0} is not a valid segment (ends must be distinct, coordinates finite and at most {cap:e} in magnitude)", cap = crate::scene::MAX_ABS_COORDINATE)]
    BadSegment(&'static str),
    /// A node is reached twice from the root: the stored tree is not a tree. Run
    /// `penumbra verify CACHE` and bake again.
    #[error("cache node {index} is reached twice from the root: the hierarchy is damaged; bake the scene again")]
    DamagedTree {
        /// The node's index in the cache.
        index: usize,
    },
}

/// The scene format's rule for a segment ([`crate::scene::check_segment`]).
fn check_segment(s: &Segment, name: &'static str) -> Result<(), QueryError> {
    crate::scene::check_segment(s).map_err(|_| QueryError::BadSegment(name))
}

// The front door of a query: verbs on the cache it reads.
impl<D: AsRef<[u8]>> Cache<D> {
    /// The form factor F(S1 → S2) from this cache alone: at the paper's threshold
    /// `opts.eps` on its criterion (0: nothing approximated, the exact value), or
    /// refined until the estimated error meets `opts.target` (docs/design.md §5.1).
    pub fn query(
        &self,
        s1: &Segment,
        s2: &Segment,
        opts: &QueryOptions,
    ) -> Result<Answer, QueryError> {
        query(self, s1, s2, opts)
    }

    /// The exact form factor F(S1 → S2) (docs/design.md §2) with every segment stored in
    /// the cache as an occluder, ignoring the tables.
    pub fn query_exact(&self, s1: &Segment, s2: &Segment) -> Result<Answer, QueryError> {
        query_exact(self, s1, s2)
    }

    /// Answer `requests` in parallel (each at its own ε or target, by `opts`' criterion
    /// and method); the answers come in the order of the requests, and each is the same
    /// whatever the number of threads (every request is computed on its own).
    pub fn query_batch(
        &self,
        requests: &[Request],
        opts: &BatchOptions,
    ) -> Vec<Result<Answer, QueryError>>
    where
        D: Sync,
    {
        batch::query_batch(self, requests, opts)
    }

    /// What answering S1 → S2 is predicted to cost (docs/design.md §5.1): the swaps of
    /// the exact sweep and the cost of sampling one direction, in the model's
    /// nanoseconds, as a target query prices them. For calibrating the model against
    /// measured times; `None` when the request has no beam or nothing of the scene is
    /// in its hull.
    pub fn predict_cost(
        &self,
        s1: &Segment,
        s2: &Segment,
    ) -> Result<Option<CostPrediction>, QueryError> {
        predict_cost(self, s1, s2)
    }
}

/// [`Cache::query`].
pub(crate) fn query<D: AsRef<[u8]>>(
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
    if s1.length() < visibility::MIN_SWEPT_S1 {
        // So short an S1 needs the exact sweep's rescaled frame (the tables' boxes live
        // in world coordinates): answer it exactly.
        let exact = query_exact(cache, s1, s2)?;
        return Ok(Answer {
            form_factor: exact.form_factor,
            segments: exact.segments,
            time_s: start.elapsed().as_secs_f64(),
            ..Answer::for_options(opts)
        });
    }
    let mut ans = Answer::for_options(opts);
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
        let (total, _) =
            RequestPieces::new(&geo.prep, &[]).integrate(CutRef::EXACT, Sweep::Plain, None);
        ans.form_factor = (total / (2.0 * geo.prep.len1)).clamp(0.0, 1.0);
        ans.time_s = start.elapsed().as_secs_f64();
        return Ok(ans);
    }
    let seed = estimate::request_seed(&[
        s1.a.x, s1.a.y, s1.b.x, s1.b.y, s2.a.x, s2.a.y, s2.b.x, s2.b.y,
    ]);
    let sampling = Sampling::default();
    match opts.target {
        None => eps::query_eps(&geo, scale, &walk, opts, &sampling, seed, &mut ans)?,
        Some(t) => target::query_target(&geo, scale, &walk, t, &sampling, seed, &mut ans)?,
    }
    ans.time_s = start.elapsed().as_secs_f64();
    Ok(ans)
}

/// [`Cache::predict_cost`].
fn predict_cost<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    s1: &Segment,
    s2: &Segment,
) -> Result<Option<CostPrediction>, QueryError> {
    check_segment(s1, "S1")?;
    check_segment(s2, "S2")?;
    let Some(prep) = Prepared::new(s1, s2) else {
        return Ok(None);
    };
    let geo = RequestGeometry::new(prep);
    let walk = Walk::new(cache, &geo.prep)?;
    if walk.nodes.is_empty() {
        return Ok(None);
    }
    let scene = RequestPieces::new(&geo.prep, &walk.blockers);
    Ok(Some(cost::predict(&scene, walk.blockers.len())))
}

/// [`Cache::query_exact`].
pub(crate) fn query_exact<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    s1: &Segment,
    s2: &Segment,
) -> Result<Answer, QueryError> {
    let start = Instant::now();
    check_segment(s1, "S1")?;
    check_segment(s2, "S2")?;
    visibility::check_request(s1, s2)?;
    let segs = cache
        .scene_segments()
        .collect::<Result<Vec<crate::scene::SceneSegment>, CacheError>>()?;
    let (f, stats) = visibility::form_factor_with_stats(s1, s2, &segs)?;
    Ok(Answer {
        form_factor: f,
        segments: stats.occluders,
        time_s: start.elapsed().as_secs_f64(),
        ..Answer::for_exact()
    })
}
