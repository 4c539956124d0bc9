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
mod energy;
#[cfg(test)]
mod flat_tests;
mod gather;
mod links;
mod rays;
mod shaft;
#[cfg(test)]
mod tests;
mod tree;

use crate::bake::{self, BakeError, BakeParams};
use crate::enclosure::matrix::surface_groups;
use crate::enclosure::radiosity::{Solution, SolveError};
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

/// Where the emitted flux went.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Balance {
    /// `Σ A E`.
    pub emitted: f64,
    /// `Σ A (1 − ρ) H`, from the links.
    pub absorbed_surfaces: f64,
    /// Absorbed by occluders, from the rays.
    pub absorbed_occluders: f64,
    /// Left the scene, from the rays.
    pub escaped: f64,
}

impl Balance {
    /// `(emitted − absorbed by surfaces − by occluders − escaped) / emitted`.
    pub fn imbalance(&self) -> f64 {
        (self.emitted - self.absorbed_surfaces - self.absorbed_occluders - self.escaped)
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

/// Checks the surfaces as `solve` does; returns (E, ρ) per surface.
fn check(
    scene: &Scene,
    opts: &HierarchicalOptions,
) -> Result<(Vec<f64>, Vec<f64>), HierarchicalError> {
    if !(opts.max_error > 0.0 && opts.max_error < 1.0) {
        return Err(HierarchicalError::BadMaxError(opts.max_error));
    }
    if scene.surfaces.is_empty() {
        return Err(HierarchicalError::NoSurfaces);
    }
    for (i, s) in scene.surfaces.iter().enumerate() {
        if !(s.reflectance >= 0.0 && s.reflectance < 1.0) {
            return Err(SolveError::Reflectance {
                index: i,
                name: s.name.clone(),
                value: s.reflectance,
            }
            .into());
        }
        if !(s.emission >= 0.0 && s.emission.is_finite()) {
            return Err(SolveError::Emission {
                index: i,
                name: s.name.clone(),
                value: s.emission,
            }
            .into());
        }
        let l = scene.segments[s.segment].seg.length();
        if !(l * s.emission).is_finite() {
            return Err(SolveError::FluxOverflow {
                index: i,
                name: s.name.clone(),
                emission: s.emission,
                length: l,
            }
            .into());
        }
    }
    if scene.surfaces.iter().all(|s| s.emission == 0.0) {
        return Err(SolveError::NoEmitter.into());
    }
    Ok((
        scene.surfaces.iter().map(|s| s.emission).collect(),
        scene.surfaces.iter().map(|s| s.reflectance).collect(),
    ))
}

/// Solve the scene's radiosity hierarchically (module docs). `progress(done, total)`
/// counts refinement work units, pass after pass.
pub fn solve_scene(
    scene: &Scene,
    opts: &HierarchicalOptions,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<HierarchicalSolution, HierarchicalError> {
    let start = Instant::now();
    let (e, rho) = check(scene, opts)?;
    let cap = opts.memory_cap;
    let params = bake_params();
    // The tables before baking them: at most one row per segment.
    let rows_bound = scene.segments.len() as u64 / 2 + 1;
    let table_need = rows_bound * params.table_bytes_per_cluster();
    if table_need > cap {
        return Err(HierarchicalError::MemoryCap {
            need: table_need,
            cap,
            what: "visibility tables",
        });
    }
    let baked = bake::bake(scene, &params)?;
    let bake_s = start.elapsed().as_secs_f64();
    let t = tree::build(scene, &baked);
    let rays = rays::Rays::new(&baked, &t);
    let walls = blocked::Walls::of(&rays);
    let fixed =
        (baked.tables.len() * 4 + t.bytes() + walls.bytes()) as u64 + 16 * t.pp.len() as u64;
    if fixed > cap {
        return Err(HierarchicalError::MemoryCap {
            need: fixed,
            cap,
            what: "tables and tree",
        });
    }
    let link_cap = ((cap - fixed) / std::mem::size_of::<Link>() as u64) as usize;
    let n = t.elements();
    let lengths: Vec<f64> = t.seg.iter().map(|s| s.length()).collect();
    let q_rate = rho.iter().cloned().fold(0.0, f64::max);
    // First guess: emission plus an ambient term (the flux emitted, spread over all
    // surfaces and reflected at the mean reflectance).
    let total_len: f64 = lengths.iter().sum();
    let emitted: f64 = lengths.iter().zip(&e).map(|(a, x)| a * x).sum();
    let rho_mean = lengths.iter().zip(&rho).map(|(a, r)| a * r).sum::<f64>() / total_len;
    let ambient = emitted / total_len / (1.0 - rho_mean);
    let mut b: Vec<f64> = (0..n).map(|i| e[i] + rho[i] * ambient).collect();
    let reference_of = |b: &[f64]| {
        let r = (0..n)
            .filter(|&i| e[i] == 0.0)
            .map(|i| b[i])
            .fold(0.0, f64::max);
        if r > 0.0 {
            r
        } else {
            b.iter().cloned().fold(0.0, f64::max)
        }
    };
    let mut tau = SHARE * opts.max_error * reference_of(&b) * (1.0 - q_rate);
    let mut links: Vec<Link> = Vec::new();
    let mut passes = 0;
    let (mut h, mut iterations, mut change, mut estimate, mut reference);
    loop {
        passes += 1;
        let bt = gather::directional(&t, &b);
        let oracle = Oracle {
            tree: &t,
            rays: &rays,
            walls: &walls,
            bt: &bt,
            b: &b,
            tau,
        };
        links = if passes == 1 {
            refine_from_root(&oracle, link_cap, progress)
        } else {
            refine_again(&oracle, &links, link_cap, progress)
        }
        .map_err(|need| HierarchicalError::MemoryCap {
            need: fixed + need * std::mem::size_of::<Link>() as u64,
            cap,
            what: "links",
        })?;
        let (nb, nh, it, ch) = gather::solve(&t, &links, &e, &rho, &b, opts.tol, 10_000);
        b = nb;
        h = nh;
        iterations = it;
        change = ch;
        reference = reference_of(&b);
        let bt = gather::directional(&t, &b);
        let mut err = Vec::new();
        gather::irradiance(&t, &links, &b, &bt, Some(&mut err));
        let worst = (0..n).map(|i| rho[i] * err[i]).fold(0.0, f64::max);
        estimate = worst / (1.0 - q_rate) / reference;
        if estimate <= opts.max_error || passes >= MAX_PASSES || !estimate.is_finite() {
            break;
        }
        tau *= (0.5 * opts.max_error / estimate).clamp(0.05, 1.0);
    }
    for i in 0..n {
        if !b[i].is_finite() || !h[i].is_finite() {
            let s = &scene.surfaces[i];
            return Err(SolveError::Overflow {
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
            .into());
        }
    }
    let reach = {
        let bb = baked.hierarchy.nodes[0].bbox;
        2.0 * bb.size().length() + 1.0
    };
    let fates = energy::fates(&t, &rays, reach);
    let mut bal = Balance {
        emitted,
        ..Default::default()
    };
    for i in 0..n {
        bal.absorbed_surfaces += lengths[i] * (1.0 - rho[i]) * h[i];
        bal.absorbed_occluders += lengths[i] * b[i] * fates[i].0;
        bal.escaped += lengths[i] * b[i] * fates[i].1;
    }
    let mut by_vis = [0usize; 4];
    for l in &links {
        match l.vis {
            VIS_TABLE => by_vis[0] += 1,
            VIS_RAYS => by_vis[1] += 1,
            VIS_EXACT => by_vis[2] += 1,
            VIS_CLEAR => by_vis[3] += 1,
            _ => {}
        }
    }
    let residual = (0..n)
        .map(|i| (b[i] - e[i] - rho[i] * h[i]).abs())
        .fold(0.0, f64::max);
    let solution = per_group(
        scene,
        &lengths,
        &e,
        &rho,
        &b,
        &h,
        residual,
        estimate * reference,
        &bal,
        iterations,
    );
    let _ = change;
    Ok(HierarchicalSolution {
        solution,
        elements: n,
        clusters: t.pp.len() / tree::K,
        links: links.len(),
        links_by_visibility: by_vis,
        memory_bytes: fixed + (links.len() * std::mem::size_of::<Link>()) as u64,
        bake_s,
        time_s: start.elapsed().as_secs_f64(),
        error_estimate: estimate,
        reference,
        passes,
        iterations,
        balance: bal,
    })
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
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<Link>, u64> {
    let items = work_items(oracle.tree);
    run(items.len(), link_cap, progress, |i, out, cap| {
        let (p, q) = items[i];
        oracle.refine(p, q, out, cap)
    })
}

fn refine_again(
    oracle: &Oracle,
    old: &[Link],
    link_cap: usize,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Vec<Link>, u64> {
    const CHUNK: usize = 4096;
    let chunks = old.len().div_ceil(CHUNK);
    run(chunks, link_cap, progress, |i, out, cap| {
        for l in &old[i * CHUNK..((i + 1) * CHUNK).min(old.len())] {
            if oracle.link_error(l) > oracle.tau {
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
/// total passes `link_cap`.
fn run(
    units: usize,
    link_cap: usize,
    progress: &(dyn Fn(u64, u64) + Sync),
    work: impl Fn(usize, &mut Vec<Link>, usize) -> bool + Sync,
) -> Result<Vec<Link>, u64> {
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
            progress(done.load(Ordering::Relaxed), units as u64);
            let room = link_cap.saturating_sub(total.load(Ordering::Relaxed) as usize);
            if !work(i, &mut out, room) {
                over.store(true, Ordering::Relaxed);
            }
            let all = total.fetch_add(out.len() as u64, Ordering::Relaxed) + out.len() as u64;
            if all as usize > link_cap {
                over.store(true, Ordering::Relaxed);
            }
            progress(done.fetch_add(1, Ordering::Relaxed) + 1, units as u64);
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

/// The per-surface results as a [`Solution`] over the scene's combined surfaces
/// (length-weighted means over the members of a group).
#[allow(clippy::too_many_arguments)]
fn per_group(
    scene: &Scene,
    lengths: &[f64],
    e: &[f64],
    rho: &[f64],
    b: &[f64],
    h: &[f64],
    residual: f64,
    error_bound: f64,
    bal: &Balance,
    iterations: usize,
) -> Solution {
    let groups = surface_groups(scene);
    let g = groups.iter().map(|&x| x + 1).max().unwrap_or(0);
    let mut names = vec![String::new(); g];
    let mut acc = vec![[0.0f64; 5]; g];
    for i in (0..groups.len()).rev() {
        names[groups[i]] = scene.surfaces[i].name.clone();
    }
    for i in 0..groups.len() {
        let a = &mut acc[groups[i]];
        let l = lengths[i];
        a[0] += l;
        a[1] += l * e[i];
        a[2] += l * rho[i];
        a[3] += l * b[i];
        a[4] += l * h[i];
    }
    let single = g == groups.len();
    let pick = |k: usize, v: &[f64]| -> Vec<f64> {
        if single {
            v.to_vec()
        } else {
            acc.iter().map(|a| a[k] / a[0]).collect()
        }
    };
    Solution {
        names,
        lengths: acc.iter().map(|a| a[0]).collect(),
        emission: pick(1, e),
        reflectance: pick(2, rho),
        radiosity: pick(3, b),
        irradiance: pick(4, h),
        residual,
        error_bound,
        imbalance: bal.imbalance(),
        iterations,
    }
}
