//! Clustered hierarchical radiosity on the bake's one hierarchy (docs/design.md §11):
//! `B = E + ρ F B` on every surface of a scene without the K × K matrix.
//!
//! - `tree`: the bake's hierarchy over all segments, kept where it holds surfaces;
//!   elements are the surfaces, clusters hold their projected lengths per direction.
//! - `blocked`: pairs proved blocked by one opaque wall line, dropped before any ray.
//! - `links`: links between nodes with one symmetric coupling each, refined by an
//!   oracle on the energy they transport and may get wrong.
//! - `rays`: a link's visibility from a few rays through the hierarchy, reading the
//!   clusters' τ̄(θ) where they are small against the link's beam, crossing segments
//!   exactly elsewhere; the kinetic sweep where an element pair's visibility errs.
//! - `gather`: push–pull gathering to convergence.
//! - `energy`: where the light ends up, for the energy balance.
//!
//! The refinement runs one pass from the root's self-link with a guessed radiosity,
//! solves, and re-examines every link with the solution, with the error share lowered
//! until the estimated error meets `max_error` (at most `MAX_PASSES` passes).

mod blocked;
mod coincide;
mod convex;
mod energy;
#[cfg(test)]
mod flat_tests;
mod gather;
mod links;
mod pair_exact;
mod rays;
mod shaft;
#[cfg(test)]
mod tests;
mod tree;

use crate::bake::{self, BakeError, BakeParams};
use crate::enclosure::radiosity::{self, Solution, SolveError, Unions};
use crate::scene::Scene;
use links::{Link, Oracle, VIS_CLEAR, VIS_EXACT, VIS_RAYS, VIS_TABLE};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

/// Default `max_error`: 1% of the brightest non-emitter.
pub const DEFAULT_MAX_ERROR: f64 = 0.01;
/// Default memory cap: 4 GiB.
pub const DEFAULT_MEMORY_CAP: u64 = 4 << 30;
/// A link's share of the error budget, as a fraction of `max_error × reference ×
/// (1 − max ρ)`: links add up at a receiver, most far below their share.
const SHARE: f64 = 0.3;
/// The first pass's share where the rows are scaled to 1 ([`Model::row_scales`]):
/// there the part of a row's coupling errors that does not cancel (their sum) is
/// taken out, and the later passes, aimed at [`TARGET`], place the links where the
/// estimate is still high. Where the rows are not scaled a larger first share let the
/// energy account of a 1 × 2 furnace room miss by more than its links' estimate
/// allows (at 0.5 and 0.7, §11), so 0.3 is kept there.
const SHARE_CLOSED: f64 = 0.7;
/// A later pass aims each element's estimate at this share of `max_error` (its error
/// follows its share about linearly, not exactly: at 0.6 or 0.7 a 1 × 2 furnace at
/// `max_error` 10⁻³ ended 1.05 × 10⁻³ off under an estimate of 0.92–0.95 × 10⁻³, §11).
const TARGET: f64 = 0.5;
/// Most refinement passes.
pub(crate) const MAX_PASSES: usize = 4;

/// How to solve.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchicalOptions {
    /// The estimated error of the radiosity to reach, relative to the brightest
    /// surface that does not emit.
    pub max_error: f64,
    /// Refuse (with [`HierarchicalError::MemoryCap`]) rather than hold more than this
    /// many bytes of tables, tree and links.
    pub memory_cap: u64,
    /// The gathering stops when no radiosity changes by more than this times the
    /// largest.
    pub tol: f64,
}

impl Default for HierarchicalOptions {
    fn default() -> Self {
        HierarchicalOptions {
            max_error: DEFAULT_MAX_ERROR,
            memory_cap: DEFAULT_MEMORY_CAP,
            tol: 1e-10,
        }
    }
}

/// Where the emitted flux went: two accounts, the surfaces' from the links and the
/// rest from rays independent of them (docs/design.md §11), which must agree within
/// `allowance` or the solve refuses ([`HierarchicalError::Unbalanced`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balance {
    /// `Σ A E`.
    pub emitted: f64,
    /// `Σ A (1 − ρ) H`, from the links.
    pub absorbed_surfaces: f64,
    /// Absorbed by occluders, from the rays.
    pub absorbed_occluders: f64,
    /// Reached the back of a surface (which takes it: a surface is one-sided and
    /// opaque), from the rays.
    pub backs: f64,
    /// Left the scene, from the rays.
    pub escaped: f64,
    /// Received a second time, by surfaces lying on one another facing the same way
    /// (each sees its front half-space, formats/scene.md S-OVERLAP), from the rays.
    pub counted_twice: f64,
    /// How far [`Balance::imbalance`] may be from 0 for an answer within its error
    /// estimate (relative to `emitted`): the links' estimated error of the flux they
    /// deliver, three standard errors of the rays, the iteration's residual, and `tol`.
    pub allowance: f64,
}

impl Balance {
    /// `(emitted − absorbed by surfaces − by occluders − backs − escaped + counted
    /// twice) / emitted`.
    pub fn imbalance(&self) -> f64 {
        (self.emitted
            - self.absorbed_surfaces
            - self.absorbed_occluders
            - self.backs
            - self.escaped
            + self.counted_twice)
            / self.emitted
    }
}

/// The hierarchical solution and what it cost.
#[derive(Clone, Debug, PartialEq)]
pub struct HierarchicalSolution {
    /// Per (combined) surface, in file order, as `solve` reports it. `residual` is the
    /// last sweep's largest change, `error_bound` the estimated error (absolute).
    pub solution: Solution,
    /// Elements (surfaces) and clusters of the tree.
    pub elements: usize,
    /// Clusters of the tree.
    pub clusters: usize,
    /// Links kept.
    pub links: usize,
    /// Links whose visibility read τ̄ tables, crossed rays exactly, came from the
    /// exact form factor, or was found clear by the shaft (exactly 1).
    pub links_by_visibility: [usize; 4],
    /// Bytes held by tables, tree and links.
    pub memory_bytes: u64,
    /// Seconds: the bake of the tables, and all of the solve.
    pub bake_s: f64,
    /// Seconds of the whole solve.
    pub time_s: f64,
    /// Estimated largest error of a radiosity, relative to `reference`.
    pub error_estimate: f64,
    /// The brightest radiosity of a surface that does not emit.
    pub reference: f64,
    /// Refinement passes run.
    pub passes: usize,
    /// Gathering sweeps of the last pass.
    pub iterations: usize,
    /// Where the light went.
    pub balance: Balance,
}

/// Why the hierarchical solve refused.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum HierarchicalError {
    /// What `solve` refuses too (reflectance, emission, no emitter, overflow): see
    /// [`SolveError`].
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// The scene has no surfaces: give some segments `reflectance=` or `emission=`
    /// (formats/scene.md §8).
    #[error(
        "the scene has no surfaces: nothing to solve (give segments reflectance= or emission=)"
    )]
    NoSurfaces,
    /// `max_error` must be a number in (0, 1), e.g. 0.01.
    #[error("max error {0} must be a number in (0, 1), e.g. 0.01")]
    BadMaxError(f64),
    /// The solve would hold more memory than the cap: raise the cap, coarsen the
    /// surfaces (a larger `--piece`) or loosen the error.
    #[error("the solve needs more than {need} bytes ({what}), over the memory cap of {cap} bytes; raise --memory-cap, loosen --max-error or use fewer surfaces")]
    MemoryCap {
        /// Bytes needed (at least).
        need: u64,
        /// The cap.
        cap: u64,
        /// What was being built.
        what: &'static str,
    },
    /// The two accounts of the energy balance ([`Balance`]) differ by more than the
    /// error estimate allows: the links create or lose light somewhere. A smaller
    /// `max_error` may close it; if not, the scene meets a case the solve gets wrong.
    #[error("energy balance does not close: {imbalance:e} of the emitted flux unaccounted for, beyond the {allowance:e} that the links' error estimate and the rays' sampling allow; try a smaller --max-error")]
    Unbalanced {
        /// [`Balance::imbalance`].
        imbalance: f64,
        /// [`Balance::allowance`].
        allowance: f64,
    },
    /// The bake of the visibility tables refused (see [`BakeError`]).
    #[error("visibility tables: {0}")]
    Bake(#[from] BakeError),
}

/// The bake parameters of the solve's tables: only τ̄ and the exact R2 are read, so
/// one R1 scale and 64 directions.
fn bake_params() -> BakeParams {
    BakeParams {
        n_theta: 64,
        r1_scales: 1,
        ..BakeParams::default()
    }
}

/// Checks the options and the scene as `solve` does (one check for both:
/// [`radiosity::check_scene`]).
fn check(scene: &Scene, opts: &HierarchicalOptions) -> Result<(), HierarchicalError> {
    if !(opts.max_error > 0.0 && opts.max_error < 1.0) {
        return Err(HierarchicalError::BadMaxError(opts.max_error));
    }
    radiosity::check_tol(opts.tol)?;
    if scene.surfaces.is_empty() {
        return Err(HierarchicalError::NoSurfaces);
    }
    radiosity::check_scene(scene)?;
    if scene.surfaces.iter().all(|s| s.emission == 0.0) {
        return Err(SolveError::NoEmitter.into());
    }
    Ok(())
}

/// Solve the scene's radiosity hierarchically (module docs). `progress(done, total)`
/// reports the share of the whole solve done, `total` always [`PROGRESS_TOTAL`] and
/// `done` never decreasing: the first refinement pass fills the first 70%, each
/// further pass part of what is left (`pass_span`), the energy account the last 5%;
/// inside a pass, work units count by the surfaces they hold. A solve that needs
/// fewer passes jumps ahead, never back.
pub fn solve_scene(
    scene: &Scene,
    opts: &HierarchicalOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<HierarchicalSolution, HierarchicalError> {
    let start = Instant::now();
    check(scene, opts)?;
    let progress = &Reporter {
        progress,
        last: std::sync::Mutex::new(0),
    };
    progress.report(0.0);
    let unions = Unions::of(scene);
    // Per element: its union's emission and reflectance (the union is one unknown).
    let e: Vec<f64> = unions.group.iter().map(|&u| unions.e[u]).collect();
    let rho: Vec<f64> = unions.group.iter().map(|&u| unions.rho[u]).collect();
    let cap = opts.memory_cap;
    let mut baked = bake_tables(scene, cap)?;
    tree::order_leaves(&mut baked.hierarchy);
    let bake_s = start.elapsed().as_secs_f64();
    let t = tree::build(scene, &baked, &rho);
    let rays = rays::Rays::new(&baked, &t);
    let walls = blocked::Walls::of(&rays);
    let convex = convex::Convex::of(&t);
    let fixed = (baked.tables.len() * 4 + t.bytes() + walls.bytes() + convex.bytes()) as u64
        + 16 * t.pp.len() as u64;
    if fixed > cap {
        return Err(HierarchicalError::MemoryCap {
            need: fixed,
            cap,
            what: "tables and tree",
        });
    }
    let fates = fates_of(&rays);
    let model = Model {
        unions: &unions,
        lengths: t.seg.iter().map(|s| s.length()).collect(),
        e,
        rho,
        closed: closed_rows(scene, &fates),
    };
    let budget = Budget { fixed, cap };
    let sight = Sight {
        rays: &rays,
        walls: &walls,
        convex: &convex,
    };
    let r = refine_and_solve(&sight, &model, opts, budget, progress)?;
    check_finite(scene, &r.b, &r.h)?;
    progress.report(ACCOUNT_AT);
    let bal = account(&rays, &model, &r, &fates.fates, opts.tol);
    check_balance(&bal)?;
    progress.report(1.0);
    let solution = model.solution(scene, &r, &bal);
    Ok(HierarchicalSolution {
        solution,
        elements: t.elements(),
        clusters: t.pp.len() / tree::K,
        links: r.links.len(),
        links_by_visibility: by_visibility(&r.links),
        memory_bytes: fixed + (r.links.len() * std::mem::size_of::<Link>()) as u64,
        bake_s,
        time_s: start.elapsed().as_secs_f64(),
        error_estimate: r.estimate,
        reference: r.reference,
        passes: r.passes,
        iterations: r.iterations,
        balance: bal,
    })
}

/// Bakes the solve's visibility tables, refusing before the work when even their
/// bound (at most one row per segment) is over the memory cap.
fn bake_tables(scene: &Scene, cap: u64) -> Result<bake::Baked, HierarchicalError> {
    let params = bake_params();
    let rows_bound = scene.segments.len() as u64 / 2 + 1;
    let table_need = rows_bound * params.table_bytes_per_cluster();
    if table_need > cap {
        return Err(HierarchicalError::MemoryCap {
            need: table_need,
            cap,
            what: "visibility tables",
        });
    }
    Ok(bake::bake(scene, &params)?)
}

/// The memory the solve may hold: `fixed` bytes of tables and tree are held, the rest
/// of `cap` is for links.
#[derive(Clone, Copy)]
struct Budget {
    fixed: u64,
    cap: u64,
}

impl Budget {
    /// Links that fit under the cap.
    fn link_cap(&self) -> usize {
        ((self.cap - self.fixed) / std::mem::size_of::<Link>() as u64) as usize
    }

    /// The refusal when the links needed `need` of them.
    fn links_over(&self, need: u64) -> HierarchicalError {
        HierarchicalError::MemoryCap {
            need: self.fixed + need * std::mem::size_of::<Link>() as u64,
            cap: self.cap,
            what: "links",
        }
    }
}

/// What answers a link's visibility: the rays through the hierarchy (which hold the
/// tree), the walls that prove pairs blocked, and the convex enclosures.
struct Sight<'a> {
    rays: &'a rays::Rays<'a>,
    walls: &'a blocked::Walls,
    convex: &'a convex::Convex,
}

/// The equations' coefficients per element: its union's emission and reflectance, and
/// its length; the unions make one unknown of their members.
struct Model<'a> {
    unions: &'a Unions,
    lengths: Vec<f64>,
    e: Vec<f64>,
    rho: Vec<f64>,
    /// Per element, where it is known, the share of its leaving light that reaches
    /// the fronts of surfaces ([`closed_rows`]): what its row of view factors sums to.
    closed: Option<Vec<f64>>,
}

impl Model<'_> {
    /// B = E + ρ H per union: its members' irradiances (each scaled by its row's
    /// `scale`, [`Model::row_scales`]) length-weighted into one.
    fn update(&self, h: &[f64], scale: Option<&[f64]>) -> Vec<f64> {
        let scaled;
        let h = match scale {
            Some(c) => {
                scaled = h.iter().zip(c).map(|(x, c)| x * c).collect::<Vec<f64>>();
                &scaled
            }
            None => h,
        };
        let hu = union_means(self.unions, &self.lengths, h);
        (0..self.lengths.len())
            .map(|i| self.e[i] + self.rho[i] * hu[self.unions.group[i]])
            .collect()
    }

    /// First guess: emission plus an ambient term (the flux emitted, spread over all
    /// surfaces and reflected at the mean reflectance).
    fn first_guess(&self) -> Vec<f64> {
        let (lengths, e, rho) = (&self.lengths, &self.e, &self.rho);
        let total_len: f64 = lengths.iter().sum();
        let emitted: f64 = lengths.iter().zip(e).map(|(a, x)| a * x).sum();
        let rho_mean = lengths.iter().zip(rho).map(|(a, r)| a * r).sum::<f64>() / total_len;
        let ambient = emitted / total_len / (1.0 - rho_mean);
        (0..lengths.len())
            .map(|i| e[i] + rho[i] * ambient)
            .collect()
    }

    /// The brightest radiosity of an element that does not emit (of any, if none is
    /// lit): what errors are relative to.
    fn reference_of(&self, b: &[f64]) -> f64 {
        let r = (0..b.len())
            .filter(|&i| self.e[i] == 0.0)
            .map(|i| b[i])
            .fold(0.0, f64::max);
        if r > 0.0 {
            r
        } else {
            b.iter().cloned().fold(0.0, f64::max)
        }
    }

    /// Per union, the value of its first member (all members hold the same).
    fn per_union<T: Clone + Default>(&self, v: &[T]) -> Vec<T> {
        let mut out = vec![T::default(); self.unions.count()];
        for i in (0..v.len()).rev() {
            out[self.unions.group[i]] = v[i].clone();
        }
        out
    }

    /// Per element where its row's true sum is known ([`closed_rows`]): the factor
    /// that makes the links' row sum `rows` (their irradiance under a uniform
    /// radiosity of 1) equal to it. The far-field kernel of a cluster link errs by
    /// up to its share and those errors do not cancel: without the factor, a closed
    /// enclosure emitting uniformly ends up to its error estimate off `E / (1 − ρ)`.
    /// With it, a uniform radiosity is carried exactly and the links' error acts on
    /// the radiosity's departures from uniform only (the normalisation of the rows of
    /// a form-factor matrix known to close, as `matrix --enforce closure` does).
    fn row_scales(&self, rows: &[f64]) -> Option<Vec<f64>> {
        let closed = self.closed.as_ref()?;
        Some(
            rows.iter()
                .zip(closed)
                .map(|(&r, &c)| if r > 0.0 && c > 0.0 { c / r } else { 1.0 })
                .collect(),
        )
    }

    /// The answer per (combined) surface.
    fn solution(&self, scene: &Scene, r: &Refined, bal: &Balance) -> Solution {
        let unions = self.unions;
        let h_u = union_means(unions, &self.lengths, &r.h);
        let b_u = self.per_union(&r.b);
        let residual = (0..unions.count())
            .map(|u| (b_u[u] - unions.e[u] - unions.rho[u] * h_u[u]).abs())
            .fold(0.0, f64::max);
        let names: Vec<String> = scene.surfaces.iter().map(|s| s.name.clone()).collect();
        Solution {
            names: self.per_union(&names),
            lengths: unions.len.clone(),
            emission: unions.e.clone(),
            reflectance: unions.rho.clone(),
            radiosity: b_u,
            irradiance: h_u,
            residual,
            error_bound: r.estimate * r.reference,
            imbalance: bal.imbalance(),
            lost: bal.absorbed_occluders + bal.backs + bal.escaped,
            counted_twice: bal.counted_twice,
            iterations: r.iterations,
        }
    }
}

/// The last pass's links and answer, and its estimated error.
struct Refined {
    links: Vec<Link>,
    b: Vec<f64>,
    h: Vec<f64>,
    iterations: usize,
    estimate: f64,
    reference: f64,
    passes: usize,
}

/// What a pass's error estimate is made of: the contraction rate `q` of the links'
/// model, from its row sums (the links' errors are amplified by the interreflections,
/// 1 / (1 − q), and the iteration's own error after a last change of `change` is
/// q change / (1 − q)), and each union's irradiance error from its links.
struct PassError {
    q: f64,
    change: f64,
    err_u: Vec<f64>,
    reference: f64,
}

impl PassError {
    /// From the links, the answer `b`, the last change, and the links' row sums with
    /// the rows' scales where the rows are normalised ([`Model::row_scales`]).
    fn of(
        t: &tree::Tree,
        m: &Model,
        links: &[Link],
        b: &[f64],
        change: f64,
        (rows, scale): (&[f64], Option<&[f64]>),
    ) -> PassError {
        let reference = m.reference_of(b);
        let bt = gather::directional(t, b);
        let mut err = Vec::new();
        gather::irradiance(t, links, b, &bt, Some(&mut err));
        let rows = match scale {
            Some(c) => {
                err.iter_mut().zip(c).for_each(|(x, c)| *x *= c);
                rows.iter().zip(c).map(|(x, c)| x * c).collect()
            }
            None => rows.to_vec(),
        };
        let err_u = union_means(m.unions, &m.lengths, &err);
        let rows = union_means(m.unions, &m.lengths, &rows);
        let q = (0..m.unions.count())
            .map(|u| m.unions.rho[u] * rows[u])
            .fold(0.0, f64::max);
        PassError {
            q,
            change,
            err_u,
            reference,
        }
    }

    /// The estimate of the largest error, relative to the reference.
    fn worst(&self, unions: &Unions) -> f64 {
        let worst = (0..unions.count())
            .map(|u| unions.rho[u] * self.err_u[u])
            .fold(0.0, f64::max);
        self.amplified(worst)
    }

    /// The estimate of union `u`'s error, relative to the reference.
    fn own(&self, unions: &Unions, u: usize) -> f64 {
        self.amplified(unions.rho[u] * self.err_u[u])
    }

    fn amplified(&self, local: f64) -> f64 {
        if self.q < 1.0 {
            (local + self.q * self.change) / (1.0 - self.q) / self.reference
        } else {
            f64::INFINITY
        }
    }
}

/// Refines the links and solves, pass after pass, until the estimate meets
/// `max_error` (or `MAX_PASSES`, or an estimate that is not finite).
///
/// Per element: its links' error share. The first pass gives every element the same;
/// each later pass lowers the share of the elements whose own estimate is above the
/// target, in proportion, and leaves the others (where the estimate is already met,
/// refining would add links and no accuracy the answer reports).
fn refine_and_solve(
    sight: &Sight,
    m: &Model,
    opts: &HierarchicalOptions,
    budget: Budget,
    progress: &Reporter,
) -> Result<Refined, HierarchicalError> {
    let t = sight.rays.tree;
    let link_cap = budget.link_cap();
    let rho_max = m.rho.iter().cloned().fold(0.0, f64::max);
    let mut b = m.first_guess();
    let share = if m.closed.is_some() {
        SHARE_CLOSED
    } else {
        SHARE
    };
    let mut tau_el = vec![share * opts.max_error * m.reference_of(&b) * (1.0 - rho_max); b.len()];
    let mut links: Vec<Link> = Vec::new();
    let mut passes = 0;
    loop {
        passes += 1;
        let bt = gather::directional(t, &b);
        let tau = node_shares(t, &tau_el);
        let oracle = Oracle {
            tree: t,
            rays: sight.rays,
            walls: sight.walls,
            convex: sight.convex,
            bt: &bt,
            b: &b,
            tau: &tau,
        };
        links = if passes == 1 {
            refine_from_root(&oracle, link_cap, progress, pass_span(passes))
        } else {
            refine_again(&oracle, &links, link_cap, progress, pass_span(passes))
        }
        .map_err(|need| budget.links_over(need))?;
        let rows = gather::row_sums(t, &links);
        let scale = m.row_scales(&rows);
        let update = |h: &[f64]| m.update(h, scale.as_deref());
        let (nb, mut h, iterations, change) =
            gather::solve(t, &links, &update, &b, opts.tol, 10_000);
        b = nb;
        if let Some(c) = &scale {
            h.iter_mut().zip(c).for_each(|(x, c)| *x *= c);
        }
        let err = PassError::of(t, m, &links, &b, change, (&rows, scale.as_deref()));
        let estimate = err.worst(m.unions);
        if estimate <= opts.max_error || passes >= MAX_PASSES || !estimate.is_finite() {
            return Ok(Refined {
                links,
                b,
                h,
                iterations,
                estimate,
                reference: err.reference,
                passes,
            });
        }
        // Aim below the target: an element's error follows its share about
        // linearly, not exactly.
        let target = TARGET * opts.max_error;
        for (share, &u) in tau_el.iter_mut().zip(&m.unions.group) {
            let own = err.own(m.unions, u);
            if own > target {
                *share *= (target / own).clamp(0.05, 1.0);
            }
        }
    }
}

/// Refuses a radiosity or irradiance that overflowed, naming the surface.
fn check_finite(scene: &Scene, b: &[f64], h: &[f64]) -> Result<(), HierarchicalError> {
    match (0..b.len()).find(|&i| !b[i].is_finite() || !h[i].is_finite()) {
        None => Ok(()),
        Some(i) => {
            let s = &scene.surfaces[i];
            Err(SolveError::Overflow {
                index: i,
                name: s.name.clone(),
                what: if b[i].is_finite() {
                    "irradiance"
                } else {
                    "radiosity"
                },
                emission: s.emission,
                reflectance: s.reflectance,
            }
            .into())
        }
    }
}

/// Where the light leaving each element ends up ([`energy`]): exactly where
/// affordable, from rays elsewhere.
struct Fates {
    fates: Vec<energy::Fate>,
    /// Occluders that absorb (transmittance below 1).
    absorbing: usize,
}

fn fates_of(rays: &rays::Rays) -> Fates {
    let (t, baked) = (rays.tree, rays.baked);
    let bbox = baked.hierarchy.nodes[0].bbox;
    let absorbing = baked
        .hierarchy
        .segments
        .iter()
        .zip(&t.surface_of)
        .filter(|(s, surf)| surf.is_none() && s.t < 1.0)
        .count();
    let fates = if energy::exact_is_affordable(t, absorbing) {
        energy::exact_fates(t, rays, &bbox)
    } else {
        energy::fates(t, rays, 2.0 * bbox.size().length() + 1.0)
    };
    Fates { fates, absorbing }
}

/// Below this, a share of an element's light lost or counted twice is rounding.
const CLOSED_ROUNDING: f64 = 1e-12;

/// Per element, what its row of view factors sums to, where the scene claims it: in a
/// scene marked as a closed enclosure (`enclosure=1`) whose occluders all let light
/// through (`t = 1`), every row sums to 1 (formats/scene.md S-CLOSED). The claim is
/// checked against the energy account: if any element's light was found lost (on an
/// occluder, a back, the outside) or counted twice, the rows are left as the links
/// make them (and the balance shows it). `None` elsewhere: there the true row sums are
/// known only from the account, whose rays would put their sampling noise into every
/// row, and on an open scene scaling each row to its exact sum moved the answer away
/// from the dense one (two facing walls: 2.8% off under an estimate of 0.95%), since
/// the links' errors are not spread evenly over a row.
fn closed_rows(scene: &Scene, f: &Fates) -> Option<Vec<f64>> {
    // The exact account's form factors to the outside round to about 1e-17; a ray
    // that meets anything but a front counts at least 1/32 of its element.
    let agrees = f
        .fates
        .iter()
        .all(|x| x.occluders + x.backs + x.escaped + x.twice <= CLOSED_ROUNDING);
    (scene.enclosure && f.absorbing == 0 && agrees).then(|| vec![1.0; f.fates.len()])
}

/// The energy account of the answer: where the light leaving each element ends up,
/// against what the links deliver.
fn account(rays: &rays::Rays, m: &Model, r: &Refined, fates: &[energy::Fate], tol: f64) -> Balance {
    let t = rays.tree;
    let h_u = union_means(m.unions, &m.lengths, &r.h);
    let b_u = m.per_union(&r.b);
    let links_err = {
        let bt = gather::directional(t, &r.b);
        gather::flux_error(t, &r.links, &r.b, &bt)
    };
    balance(
        m.unions, &m.lengths, &r.b, &b_u, &h_u, links_err, fates, tol,
    )
}

/// How many links read their visibility from each source, in the order of
/// [`HierarchicalSolution::links_by_visibility`].
fn by_visibility(links: &[Link]) -> [usize; 4] {
    let mut by_vis = [0usize; 4];
    for l in links {
        match l.vis {
            VIS_TABLE => by_vis[0] += 1,
            VIS_RAYS => by_vis[1] += 1,
            VIS_EXACT => by_vis[2] += 1,
            VIS_CLEAR => by_vis[3] += 1,
            _ => {}
        }
    }
    by_vis
}

/// Refuses a balance whose two accounts differ by more than its allowance (NaN
/// included).
fn check_balance(bal: &Balance) -> Result<(), HierarchicalError> {
    if bal.imbalance().abs() <= bal.allowance {
        Ok(())
    } else {
        Err(HierarchicalError::Unbalanced {
            imbalance: bal.imbalance(),
            allowance: bal.allowance,
        })
    }
}

/// Per node, the least error share of the elements below it (ids are post-order:
/// children first).
fn node_shares(t: &tree::Tree, tau_el: &[f64]) -> Vec<f64> {
    let mut tau = vec![f64::INFINITY; t.nodes.len()];
    for (id, nd) in t.nodes.iter().enumerate() {
        tau[id] = match nd.surface {
            Some(s) => tau_el[s as usize],
            None => t
                .children(id as u32)
                .iter()
                .map(|&c| tau[c as usize])
                .fold(f64::INFINITY, f64::min),
        };
    }
    tau
}

/// Per union, the length-weighted mean of a per-element quantity.
fn union_means(unions: &Unions, lengths: &[f64], v: &[f64]) -> Vec<f64> {
    let mut acc = vec![0.0; unions.count()];
    for i in 0..v.len() {
        acc[unions.group[i]] += lengths[i] * v[i];
    }
    for (a, l) in acc.iter_mut().zip(&unions.len) {
        *a /= l;
    }
    // A union of one: its own value, without the rounding of A v / A.
    let mut members = vec![0u32; unions.count()];
    for &u in &unions.group {
        members[u] += 1;
    }
    for i in 0..v.len() {
        if members[unions.group[i]] == 1 {
            acc[unions.group[i]] = v[i];
        }
    }
    acc
}

/// The energy balance: where the emitted flux went, the surfaces' share from the links
/// (per union, `A (1 − ρ) H`), the rest from the rays ([`energy::fates`], weighted by
/// each element's leaving flux `A B`), and what the two accounts may differ by: the
/// links' error estimate of the flux they deliver ([`gather::flux_error`]), three
/// standard errors of the rays' sampling, and the iteration's residual.
#[allow(clippy::too_many_arguments)]
fn balance(
    unions: &Unions,
    lengths: &[f64],
    b: &[f64],
    b_u: &[f64],
    h_u: &[f64],
    links_err: f64,
    fates: &[energy::Fate],
    tol: f64,
) -> Balance {
    let mut bal = Balance::default();
    let (mut var, mut residual) = (0.0, 0.0);
    for u in 0..unions.count() {
        let a = unions.len[u];
        bal.emitted += a * unions.e[u];
        bal.absorbed_surfaces += a * (1.0 - unions.rho[u]) * h_u[u];
        residual += a * (unions.e[u] + unions.rho[u] * h_u[u] - b_u[u]);
    }
    for (i, f) in fates.iter().enumerate() {
        let leaving = lengths[i] * b[i];
        bal.absorbed_occluders += leaving * f.occluders;
        bal.backs += leaving * f.backs;
        bal.escaped += leaving * f.escaped;
        bal.counted_twice += leaving * f.twice;
        // Relative to the emitted flux before squaring: an emission near f64::MAX
        // would otherwise overflow the variance to ∞ and the allowance to NaN.
        let share = leaving / bal.emitted;
        var += share * share * f.variance;
    }
    bal.allowance =
        links_err / bal.emitted + 3.0 * var.sqrt() + residual.abs() / bal.emitted + tol.max(1e-12);
    bal
}

/// The `total` of every progress call of [`solve_scene`].
pub const PROGRESS_TOTAL: u64 = 1 << 20;

/// The share of the progress bar of refinement pass `pass` (from 1): its start and
/// width, as fractions of the whole.
fn pass_span(pass: usize) -> (f64, f64) {
    const SPANS: [(f64, f64); MAX_PASSES] = [(0.0, 0.70), (0.70, 0.15), (0.85, 0.06), (0.91, 0.04)];
    SPANS[(pass - 1).min(MAX_PASSES - 1)]
}

/// Where the energy account starts on the progress bar.
const ACCOUNT_AT: f64 = 0.95;

/// The solve's progress callback, called with a share that never decreases, whatever
/// order the worker threads finish in.
struct Reporter<'a> {
    progress: &'a (dyn Fn(u64, u64) + Sync),
    last: std::sync::Mutex<u64>,
}

impl Reporter<'_> {
    /// Reports `fraction` of the whole solve as done, if that is more than before.
    fn report(&self, fraction: f64) {
        let done = (fraction.clamp(0.0, 1.0) * PROGRESS_TOTAL as f64) as u64;
        // Held across the call, so that two threads' calls cannot cross.
        let mut last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        if done > *last || (done == 0 && *last == 0) {
            *last = done;
            (self.progress)(done, PROGRESS_TOTAL);
        }
    }

    /// Tells the callback again what was last reported, so that it is heard before
    /// every unit of work (it may unwind to abandon the solve, and each queued unit
    /// then stops before it starts).
    fn poll(&self) {
        let last = self.last.lock().unwrap_or_else(|e| e.into_inner());
        (self.progress)(*last, PROGRESS_TOTAL);
    }
}

/// The pairs to refine in parallel: the root's self-link opened down until there are
/// enough of them, in a fixed order.
fn work_items(t: &tree::Tree) -> Vec<(u32, u32)> {
    let mut items = vec![(t.root, t.root)];
    loop {
        let mut next = Vec::with_capacity(items.len() * 4);
        let mut opened = false;
        for &(p, q) in &items {
            if p == q && t.nodes[p as usize].surface.is_none() && items.len() < 2048 {
                let kids = t.children(p);
                for (i, &a) in kids.iter().enumerate() {
                    next.push((a, a));
                    for &b in &kids[i + 1..] {
                        next.push((a, b));
                    }
                }
                opened = true;
            } else {
                next.push((p, q));
            }
        }
        items = next;
        if !opened || items.len() >= 2048 {
            return items;
        }
    }
}

fn refine_from_root(
    oracle: &Oracle,
    link_cap: usize,
    progress: &Reporter,
    span: (f64, f64),
) -> Result<Vec<Link>, u64> {
    let items = work_items(oracle.tree);
    let t = oracle.tree;
    let size = |n: u32| t.nodes[n as usize].hsegs.len() as u64;
    let weights: Vec<u64> = items.iter().map(|&(p, q)| size(p) + size(q)).collect();
    run(&weights, link_cap, progress, span, |i, out, cap| {
        let (p, q) = items[i];
        oracle.refine(p, q, out, cap)
    })
}

fn refine_again(
    oracle: &Oracle,
    old: &[Link],
    link_cap: usize,
    progress: &Reporter,
    span: (f64, f64),
) -> Result<Vec<Link>, u64> {
    const CHUNK: usize = 4096;
    let chunks = old.len().div_ceil(CHUNK);
    run(&vec![1; chunks], link_cap, progress, span, |i, out, cap| {
        for l in &old[i * CHUNK..((i + 1) * CHUNK).min(old.len())] {
            if oracle.link_error(l) > 1.0 {
                if !oracle.refine(l.p, l.q, out, cap) {
                    return false;
                }
            } else {
                if out.len() >= cap {
                    return false;
                }
                out.push(*l);
            }
        }
        true
    })
}

/// Runs `work(i, out, cap)` for every unit in parallel and concatenates the outputs in
/// unit order (so the links do not depend on the thread count), refusing when their
/// total passes `link_cap`. Progress moves through `span` (start, width) by the units'
/// `weights` as they finish.
fn run(
    weights: &[u64],
    link_cap: usize,
    progress: &Reporter,
    span: (f64, f64),
    work: impl Fn(usize, &mut Vec<Link>, usize) -> bool + Sync,
) -> Result<Vec<Link>, u64> {
    let units = weights.len();
    let all_weight = weights.iter().sum::<u64>().max(1) as f64;
    let total = AtomicU64::new(0);
    let done = AtomicU64::new(0);
    let over = AtomicBool::new(false);
    let parts: Vec<Vec<Link>> = (0..units)
        .into_par_iter()
        .map(|i| {
            let mut out = Vec::new();
            if over.load(Ordering::Relaxed) {
                return out;
            }
            // Called before the work too: a caller may unwind from its callback to
            // abandon the solve (the Python binding's Ctrl-C), and no queued unit runs.
            progress.poll();
            let room = link_cap.saturating_sub(total.load(Ordering::Relaxed) as usize);
            if !work(i, &mut out, room) {
                over.store(true, Ordering::Relaxed);
            }
            let all = total.fetch_add(out.len() as u64, Ordering::Relaxed) + out.len() as u64;
            if all as usize > link_cap {
                over.store(true, Ordering::Relaxed);
            }
            let w = done.fetch_add(weights[i], Ordering::Relaxed) + weights[i];
            progress.report(span.0 + span.1 * w as f64 / all_weight);
            out
        })
        .collect();
    if over.load(Ordering::Relaxed) {
        return Err(total.load(Ordering::Relaxed).max(link_cap as u64 + 1));
    }
    let n: usize = parts.iter().map(Vec::len).sum();
    let mut links = Vec::with_capacity(n);
    for p in parts {
        links.extend(p);
    }
    Ok(links)
}
