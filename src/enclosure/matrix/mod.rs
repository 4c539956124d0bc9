//! Every view factor of an enclosure at once: the K × K matrix `F_ij` from one sweep
//! per direction instead of one exact integral per pair.
//!
//! At a direction θ the lines `L(ρ, θ)` cut the segments they meet in one order along
//! `v(θ)`, and between segments that do not cross that order does not change along ρ.
//! One sweep in ρ (segments inserted at one end, removed at the other, kept sorted by
//! their position along the line) yields on every ρ-interval the consecutive segments
//! along the line; two surfaces whose fronts face each other across nothing but
//! semi-transparent occluders see each other on that interval with the product of the
//! transmittances between. Every interval end is an endpoint `q` of some segment
//! (crossing segments are split at their crossings first), with `ρ = q·u(θ)`, so the
//! sweep returns, for each pair, not just the measure `m_ij(θ)` but the sinusoid
//! `(A, B)` with `m_ij(θ') = A cos θ' + B sin θ'` for every θ' that keeps the same order
//! of ends (the argument of `exact.rs`).
//!
//! The θ-integral uses those sinusoids. `m_ij` is continuous and piecewise sinusoidal
//! with kinks at critical directions; on a θ-interval between two samples that holds a
//! single kink, the two sinusoids of its ends meet at that kink, which is the root of
//! their difference, so the integral is exact there too. Only intervals with two or
//! more kinks of one pair are approximated (mean of the two extensions). The same sweep
//! gives the integral on every other sample (N/2 directions); the difference of the two
//! is the per-entry error estimate, and N doubles until every estimate is below the
//! requested `max_error`.
//!
//! `exact: true` cuts θ at every direction through two endpoints instead: between two
//! such directions the order of every end is fixed, so one sweep at the panel's middle
//! gives the sinusoid of every pair on the whole panel, integrated in closed form. That
//! is exact up to rounding but costs `E²/2` sweeps for `E` endpoints, so it is for
//! small enclosures and for checking the fast path.
//!
//! Work is split into a fixed number of chunks of directions that depend only on N;
//! their sums are added in chunk order, so the result does not depend on the number of
//! threads, and memory stays O(K² · threads + n) whatever N is.

use crate::geometry::{cross, perp, u, v, DVec2, Segment};
use crate::rng::Rng;
use crate::scene::{Scene, SceneSegment};
use rayon::prelude::*;
use std::f64::consts::PI;
use std::time::Instant;

/// How to compute the matrix.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct MatrixOptions {
    /// Largest accepted error estimate of any entry (fast path); `None`: [`DEFAULT_MAX_ERROR`].
    pub max_error: Option<f64>,
    /// Cut θ at every critical direction and integrate in closed form (exact up to
    /// rounding; `max_error` is then ignored).
    pub exact: bool,
    /// Post-process the matrix to satisfy reciprocity or closure exactly.
    pub enforce: Option<Enforce>,
    /// Show a progress bar on stderr (only when stderr is a terminal and the run is long,
    /// and only with the `progress` feature, which the default `cli` feature includes).
    pub progress: bool,
}

/// Identities imposed on the computed matrix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Enforce {
    /// `A_i F_ij = A_j F_ji`: replace both by their mean.
    Reciprocity,
    /// Rows sum to 1 (closed enclosure with nothing absorbing inside) while keeping
    /// reciprocity: symmetric scaling `x_i G_ij x_j` of `G_ij = A_i F_ij`.
    Closure,
}

/// Default `max_error` of the fast path.
pub const DEFAULT_MAX_ERROR: f64 = 1e-5;
/// Directions of the first pass of the fast path.
pub const START_DIRECTIONS: usize = 256;
/// The fast path gives up (with [`MatrixError::NotConverged`]) beyond this many.
pub const MAX_DIRECTIONS: usize = 1 << 18;
/// Largest number of panels (critical directions) the exact option accepts.
pub const MAX_EXACT_PANELS: usize = 1 << 23;
/// Number of chunks of directions: fixed so that the sums do not depend on threads.
const CHUNKS: usize = 64;

/// The K × K view-factor matrix of a set of surfaces.
#[derive(Clone, Debug, PartialEq)]
pub struct Matrix {
    /// Surface names, one per row (of combined surfaces: the first member's).
    pub names: Vec<String>,
    /// Surface lengths `A_i`, in scene units (of combined surfaces: the sum).
    pub lengths: Vec<f64>,
    /// Row-major, `f[i * K + j] = F_ij`, the fraction of what leaves the front of
    /// surface i that reaches the front of surface j.
    pub f: Vec<f64>,
    /// Same shape: an estimate of `|F_ij - exact|` (fine minus coarse quadrature; in
    /// exact mode a bound on the rounding of the sums).
    pub error_estimate: Vec<f64>,
    /// θ-samples of the last pass (exact mode: panels).
    pub directions: usize,
    /// Wall-clock time of the computation in seconds.
    pub time_s: f64,
}

impl Matrix {
    /// Number of surfaces K.
    pub fn k(&self) -> usize {
        self.names.len()
    }
    /// `F_ij`: the fraction of what leaves surface i that reaches surface j.
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.f[i * self.k() + j]
    }
    /// `Σ_j F_ij`: 1 for a closed enclosure with nothing absorbing inside, in exact arithmetic.
    pub fn row_sum(&self, i: usize) -> f64 {
        let k = self.k();
        self.f[i * k..(i + 1) * k].iter().sum()
    }
    /// `max |A_i F_ij - A_j F_ji|` over all pairs.
    pub fn reciprocity_defect(&self) -> f64 {
        let k = self.k();
        let mut worst = 0.0f64;
        for i in 0..k {
            for j in i + 1..k {
                let d = (self.lengths[i] * self.get(i, j) - self.lengths[j] * self.get(j, i)).abs();
                worst = worst.max(d);
            }
        }
        worst
    }
    /// The largest entry of `error_estimate`.
    pub fn max_error_estimate(&self) -> f64 {
        self.error_estimate.iter().cloned().fold(0.0, f64::max)
    }
}

/// Why a matrix cannot be computed; each message says how to fix the input.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum MatrixError {
    /// The scene has no surface. Mark segments as surfaces in the scene file (`name=`,
    /// `reflectance=`, ...; see formats/scene.md).
    #[error("the scene has no surface: mark at least one segment as a surface")]
    NoSurfaces,

    /// A surface or occluder has a non-finite coordinate or zero length. Fix the segment.
    #[error("{what} {index} ({name}): {problem}")]
    BadSegment {
        /// `surface` or `occluder`.
        what: &'static str,
        /// 0-based index in the list of surfaces, or of occluders.
        index: usize,
        /// The surface's name (empty for an occluder).
        name: String,
        /// What is wrong with the segment.
        problem: &'static str,
    },

    /// A transmittance outside [0, 1] (or NaN). Use 0 for opaque, 1 for transparent.
    #[error("occluder {index}: transmittance {t} is outside [0, 1]")]
    BadTransmittance {
        /// 0-based index in the list of occluders.
        index: usize,
        /// The transmittance given.
        t: f64,
    },

    /// `max_error` must be a positive finite number, e.g. 1e-5.
    #[error("max_error {0} must be a positive finite number (e.g. 1e-5)")]
    BadMaxError(f64),

    /// The fast path did not reach `max_error` within [`MAX_DIRECTIONS`]. Ask for a
    /// larger error, or use the exact option on a small scene.
    #[error(
        "max_error {requested:e} not reached with {directions} directions (worst estimate \
         {reached:e}); ask for a larger --max-error"
    )]
    NotConverged {
        /// The `max_error` asked for.
        requested: f64,
        /// The worst error estimate of any entry at the last pass.
        reached: f64,
        /// θ-samples of the last pass (at most [`MAX_DIRECTIONS`]).
        directions: usize,
    },

    /// The exact option would cut θ into too many panels. Use the fast path with a small
    /// `max_error` instead.
    #[error(
        "exact mode needs {panels} panels ({endpoints} endpoints), more than the limit of \
         {limit}; use --max-error instead"
    )]
    ExactTooLarge {
        /// Panels the exact option would need (about `E²/2` for `E` endpoints).
        panels: usize,
        /// Distinct segment endpoints after splitting crossing segments.
        endpoints: usize,
        /// The cap on panels ([`MAX_EXACT_PANELS`]).
        limit: usize,
    },

    /// Closure was requested on a scene that is not a closed enclosure, or that has
    /// absorbing occluders inside (rows then do not sum to 1). Use reciprocity instead.
    #[error("closure needs a closed enclosure with nothing inside: {0}; use reciprocity instead")]
    ClosureNotApplicable(&'static str),

    /// Closure cannot scale a row that is 0: the surface sees nothing.
    #[error("closure: surface {0} sees no other surface (its row is 0); check its front side")]
    ClosureZeroRow(String),
}

/// One piece of a segment after splitting at crossings.
#[derive(Clone, Copy, Debug)]
struct Piece {
    a: DVec2,
    b: DVec2,
    /// Surface index, or `NONE` for an occluder.
    owner: u32,
    /// Transmittance: 0 for surfaces and opaque occluders.
    t: f64,
}

const NONE: u32 = u32::MAX;

/// The matrix of `surfaces` (one-sided, opaque: each also occludes the others) with
/// `occluders` in the way. Occluders with `t >= 1` are ignored. `Enforce::Closure` is
/// the caller's claim that the surfaces close an empty enclosure (checked only as far
/// as "no occluder with t < 1"; [`compute_scene`] also checks `Scene::enclosure`).
pub fn compute(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    opts: &MatrixOptions,
) -> Result<Matrix, MatrixError> {
    let start = Instant::now();
    let max_error = checked_max_error(opts)?;
    if surfaces.is_empty() {
        return Err(MatrixError::NoSurfaces);
    }
    for (i, (name, s)) in surfaces.iter().enumerate() {
        check_segment(s, "surface", i, name)?;
    }
    for (i, o) in occluders.iter().enumerate() {
        check_segment(&o.seg, "occluder", i, "")?;
        if !(0.0..=1.0).contains(&o.t) {
            return Err(MatrixError::BadTransmittance { index: i, t: o.t });
        }
    }
    if opts.enforce == Some(Enforce::Closure) && occluders.iter().any(|o| o.t < 1.0) {
        return Err(MatrixError::ClosureNotApplicable(
            "the scene has occluders that absorb",
        ));
    }
    let k = surfaces.len();
    let mut raw: Vec<(Segment, u32, f64)> = surfaces
        .iter()
        .enumerate()
        .map(|(i, (_, s))| (*s, i as u32, 0.0))
        .collect();
    raw.extend(
        occluders
            .iter()
            .filter(|o| o.t < 1.0)
            .map(|o| (o.seg, NONE, o.t)),
    );
    // Local coordinates around the scene's centre keep the sweep's numbers small.
    let (lo, hi) = raw.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), (s, _, _)| (lo.min(s.a).min(s.b), hi.max(s.a).max(s.b)),
    );
    let centre = (lo + hi) * 0.5;
    let scale = (hi - lo).max_element().max(f64::MIN_POSITIVE);
    for r in raw.iter_mut() {
        r.0 = Segment::new(r.0.a - centre, r.0.b - centre);
    }
    let pieces = split_at_crossings(&raw, scale);
    let lengths: Vec<f64> = surfaces.iter().map(|(_, s)| s.length()).collect();
    let sweeper = Sweeper {
        pieces: &pieces,
        k,
        tol: 1e-12 * scale,
    };
    let (sums, errs, directions) = if opts.exact {
        let (s, e, n) = integrate_exact(&sweeper, opts.progress)?;
        (s, e, n)
    } else {
        integrate_adaptive(&sweeper, &lengths, max_error, opts.progress)?
    };
    let mut f = vec![0.0; k * k];
    let mut error_estimate = vec![0.0; k * k];
    for i in 0..k {
        for j in i + 1..k {
            let key = i * k + j;
            f[i * k + j] = sums[key] / (2.0 * lengths[i]);
            f[j * k + i] = sums[key] / (2.0 * lengths[j]);
            error_estimate[i * k + j] = errs[key] / (2.0 * lengths[i]);
            error_estimate[j * k + i] = errs[key] / (2.0 * lengths[j]);
        }
    }
    let mut m = Matrix {
        names: surfaces.iter().map(|(n, _)| n.clone()).collect(),
        lengths,
        f,
        error_estimate,
        directions,
        time_s: 0.0,
    };
    if let Some(e) = opts.enforce {
        enforce(&mut m, e)?;
    }
    m.time_s = start.elapsed().as_secs_f64();
    Ok(m)
}

/// The matrix of a scene's surfaces (`Scene::surfaces`); every other segment is an
/// occluder. Surfaces combined into an earlier one (`Surface::combine`) are reported
/// once, under the name of the first: F from a union is the length-weighted mean of
/// its members' rows, F to a union the sum of the columns.
pub fn compute_scene(scene: &Scene, opts: &MatrixOptions) -> Result<Matrix, MatrixError> {
    // Parameters first: they are wrong whatever the scene holds.
    checked_max_error(opts)?;
    if scene.surfaces.is_empty() {
        return Err(MatrixError::NoSurfaces);
    }
    if opts.enforce == Some(Enforce::Closure) && !scene.enclosure {
        return Err(MatrixError::ClosureNotApplicable(
            "the scene is not marked as a closed enclosure",
        ));
    }
    let mut is_surface = vec![false; scene.segments.len()];
    let mut list = Vec::with_capacity(scene.surfaces.len());
    for (i, s) in scene.surfaces.iter().enumerate() {
        let Some(seg) = scene.segments.get(s.segment) else {
            return Err(MatrixError::BadSegment {
                what: "surface",
                index: i,
                name: s.name.clone(),
                problem: "refers to a segment that is not in the scene",
            });
        };
        is_surface[s.segment] = true;
        list.push((s.name.clone(), seg.seg));
    }
    let occluders: Vec<SceneSegment> = scene
        .segments
        .iter()
        .zip(&is_surface)
        .filter(|(_, &s)| !s)
        .map(|(o, _)| *o)
        .collect();
    if opts.enforce == Some(Enforce::Closure) && occluders.iter().any(|o| o.t < 1.0) {
        return Err(MatrixError::ClosureNotApplicable(
            "the scene has occluders that absorb",
        ));
    }
    // Reciprocity and closure are imposed on the reported (combined) matrix.
    let inner = MatrixOptions {
        enforce: None,
        ..opts.clone()
    };
    let raw = compute(&list, &occluders, &inner)?;
    let groups = surface_groups(scene);
    let mut m = combine(&raw, &groups);
    if let Some(e) = opts.enforce {
        enforce(&mut m, e)?;
    }
    m.time_s = raw.time_s;
    Ok(m)
}

/// For each surface, the index of its group; groups numbered in order of first member.
pub fn surface_groups(scene: &Scene) -> Vec<usize> {
    let n = scene.surfaces.len();
    let mut root: Vec<usize> = (0..n).collect();
    for i in 0..n {
        // `combine` points to an earlier surface, so its root is already final.
        if let Some(c) = scene.surfaces[i].combine {
            if c < i {
                root[i] = root[c];
            }
        }
    }
    let mut group_of_root = vec![usize::MAX; n];
    let mut next = 0;
    root.iter()
        .map(|&r| {
            if group_of_root[r] == usize::MAX {
                group_of_root[r] = next;
                next += 1;
            }
            group_of_root[r]
        })
        .collect()
}

/// The matrix of unions of surfaces: `groups[i]` is the group of surface i (numbered
/// from 0 in order of first member, which names the group).
pub fn combine(m: &Matrix, groups: &[usize]) -> Matrix {
    let k = m.k();
    let g = groups.iter().map(|&x| x + 1).max().unwrap_or(0);
    if g == k && groups.iter().enumerate().all(|(i, &x)| x == i) {
        return m.clone();
    }
    let mut names = vec![String::new(); g];
    let mut lengths = vec![0.0; g];
    for i in (0..k).rev() {
        names[groups[i]] = m.names[i].clone();
    }
    for i in 0..k {
        lengths[groups[i]] += m.lengths[i];
    }
    let mut f = vec![0.0; g * g];
    let mut e = vec![0.0; g * g];
    for i in 0..k {
        for j in 0..k {
            let (a, b) = (groups[i], groups[j]);
            f[a * g + b] += m.lengths[i] * m.f[i * k + j];
            e[a * g + b] += m.lengths[i] * m.error_estimate[i * k + j];
        }
    }
    for a in 0..g {
        for b in 0..g {
            f[a * g + b] /= lengths[a];
            e[a * g + b] /= lengths[a];
        }
    }
    Matrix {
        names,
        lengths,
        f,
        error_estimate: e,
        directions: m.directions,
        time_s: m.time_s,
    }
}

fn checked_max_error(opts: &MatrixOptions) -> Result<f64, MatrixError> {
    let max_error = opts.max_error.unwrap_or(DEFAULT_MAX_ERROR);
    if !(max_error > 0.0 && max_error.is_finite()) {
        return Err(MatrixError::BadMaxError(max_error));
    }
    Ok(max_error)
}

fn check_segment(
    s: &Segment,
    what: &'static str,
    index: usize,
    name: &str,
) -> Result<(), MatrixError> {
    let bad = |problem| MatrixError::BadSegment {
        what,
        index,
        name: name.to_string(),
        problem,
    };
    if !(s.a.is_finite() && s.b.is_finite()) {
        return Err(bad("a coordinate is not a finite number"));
    }
    if s.a.abs().max_element().max(s.b.abs().max_element()) > crate::scene::MAX_ABS_COORDINATE {
        return Err(bad("a coordinate is beyond the limit of ±1e150"));
    }
    if s.a == s.b {
        return Err(bad("zero length"));
    }
    Ok(())
}

/// Impose reciprocity or closure on `m` in place.
pub fn enforce(m: &mut Matrix, how: Enforce) -> Result<(), MatrixError> {
    let k = m.k();
    // G_ij = A_i F_ij is symmetric in exact arithmetic; work on its symmetric part.
    let mut g = vec![0.0; k * k];
    for i in 0..k {
        for j in 0..k {
            let s = 0.5 * (m.lengths[i] * m.f[i * k + j] + m.lengths[j] * m.f[j * k + i]);
            g[i * k + j] = s;
        }
    }
    if how == Enforce::Closure {
        // Symmetric Sinkhorn scaling: G'_ij = x_i G_ij x_j stays symmetric (so
        // reciprocity survives), and x is iterated so that rows of G' sum to A_i. Plain
        // row scaling would break reciprocity; IPF on rows then columns alternately
        // converges to the same symmetric fixed point, more slowly.
        for i in 0..k {
            if g[i * k..(i + 1) * k].iter().sum::<f64>() <= 0.0 {
                return Err(MatrixError::ClosureZeroRow(m.names[i].clone()));
            }
        }
        let mut x = vec![1.0; k];
        for _ in 0..10_000 {
            let mut worst = 0.0f64;
            for i in 0..k {
                let r: f64 = (0..k).map(|j| g[i * k + j] * x[j]).sum::<f64>() * x[i];
                worst = worst.max((r / m.lengths[i] - 1.0).abs());
                x[i] *= (m.lengths[i] / r).sqrt();
            }
            if worst <= 1e-14 {
                break;
            }
        }
        for i in 0..k {
            for j in 0..k {
                g[i * k + j] *= x[i] * x[j];
            }
        }
        for i in 0..k {
            for j in i..k {
                let s = 0.5 * (g[i * k + j] + g[j * k + i]);
                g[i * k + j] = s;
                g[j * k + i] = s;
            }
        }
    }
    for i in 0..k {
        for j in 0..k {
            m.f[i * k + j] = g[i * k + j] / m.lengths[i];
        }
    }
    Ok(())
}

/// Split every pair of properly crossing segments at their crossing (the same point
/// for both, so the pieces meet exactly). Touching at an end is not a crossing: the
/// order along the lines does not change there. Candidates come from a uniform grid.
fn split_at_crossings(raw: &[(Segment, u32, f64)], scale: f64) -> Vec<Piece> {
    let n = raw.len();
    let (lo, hi) = raw.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), (s, _, _)| (lo.min(s.a).min(s.b), hi.max(s.a).max(s.b)),
    );
    let g = ((n as f64).sqrt().ceil() as usize).clamp(1, 2048);
    let size = ((hi - lo) / g as f64).max(DVec2::splat(scale * 1e-9));
    let cell = |p: DVec2| {
        let c = ((p - lo) / size).floor();
        (
            (c.x.max(0.0) as usize).min(g - 1),
            (c.y.max(0.0) as usize).min(g - 1),
        )
    };
    let mut bins: Vec<Vec<u32>> = vec![Vec::new(); g * g];
    for (i, (s, _, _)) in raw.iter().enumerate() {
        let (x0, y0) = cell(s.a.min(s.b));
        let (x1, y1) = cell(s.a.max(s.b));
        for y in y0..=y1 {
            for x in x0..=x1 {
                let bmin = lo + size * DVec2::new(x as f64, y as f64);
                let cb = crate::geometry::Aabb {
                    min: bmin,
                    max: bmin + size,
                };
                if cb.intersects_segment(s) {
                    bins[y * g + x].push(i as u32);
                }
            }
        }
    }
    let mut pairs: Vec<(u32, u32)> = Vec::new();
    for b in &bins {
        for x in 0..b.len() {
            for y in x + 1..b.len() {
                pairs.push((b[x], b[y]));
            }
        }
    }
    pairs.sort_unstable();
    pairs.dedup();
    let mut cuts: Vec<Vec<(f64, DVec2)>> = vec![Vec::new(); n];
    for (i, j) in pairs {
        let (s, t) = (&raw[i as usize].0, &raw[j as usize].0);
        if let Some((ti, tj, p)) = proper_crossing(s, t) {
            cuts[i as usize].push((ti, p));
            cuts[j as usize].push((tj, p));
        }
    }
    let mut out = Vec::with_capacity(n + 2 * cuts.iter().map(Vec::len).sum::<usize>());
    for (i, (s, owner, t)) in raw.iter().enumerate() {
        let c = &mut cuts[i];
        c.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut prev = s.a;
        for &(_, p) in c.iter() {
            if p != prev && p != s.b {
                out.push(Piece {
                    a: prev,
                    b: p,
                    owner: *owner,
                    t: *t,
                });
                prev = p;
            }
        }
        out.push(Piece {
            a: prev,
            b: s.b,
            owner: *owner,
            t: *t,
        });
    }
    out
}

/// Parameters along both segments and the point of a proper crossing (interiors meet
/// at a single point), `None` otherwise.
fn proper_crossing(s: &Segment, t: &Segment) -> Option<(f64, f64, DVec2)> {
    let (d1, d2) = (s.b - s.a, t.b - t.a);
    let o1 = cross(d1, t.a - s.a);
    let o2 = cross(d1, t.b - s.a);
    let o3 = cross(d2, s.a - t.a);
    let o4 = cross(d2, s.b - t.a);
    if !((o1 > 0.0 && o2 < 0.0) || (o1 < 0.0 && o2 > 0.0)) {
        return None;
    }
    if !((o3 > 0.0 && o4 < 0.0) || (o3 < 0.0 && o4 > 0.0)) {
        return None;
    }
    let ti = o3 / (o3 - o4);
    let tj = o1 / (o1 - o2);
    let p = s.a + d1 * ti;
    Some((ti, tj, p))
}

/// Per-piece data at one direction, filled when the piece enters the sweep.
#[derive(Clone, Copy, Debug, Default)]
struct Act {
    /// The piece, its surface (or `NONE`) and transmittance, copied here so that the
    /// sweep reads only the small active list, not the scattered pieces.
    id: u32,
    owner: u32,
    t: f64,
    rho_lo: f64,
    /// Position along the line at ρ: `c + slope · (ρ − rho_lo)`.
    s_lo: f64,
    slope: f64,
    /// The front faces +v (towards larger positions along the line).
    up: bool,
}

impl Act {
    #[inline]
    fn s_at(&self, rho: f64) -> f64 {
        self.s_lo + self.slope * (rho - self.rho_lo)
    }
}

/// One endpoint of a piece in the ρ-order.
#[derive(Clone, Copy, Debug)]
struct Ev {
    /// The endpoint itself: the update pass then reads memory in order.
    p: DVec2,
    /// The piece's other endpoint (read when the piece enters, without a cache miss).
    q: DVec2,
    rho: f64,
    /// `2 · piece + (0 for a, 1 for b)`.
    code: u32,
    /// The piece starts here (its lower-ρ end); ends sort first at equal ρ.
    start: bool,
}

impl Ev {
    /// The order of [`Ev::before`] as one integer: ρ's bits made monotone, then start,
    /// then code.
    #[inline]
    fn key(&self) -> u128 {
        let b = self.rho.to_bits();
        let m = if b >> 63 == 1 { !b } else { b | (1 << 63) };
        ((m as u128) << 33) | ((self.start as u128) << 32) | self.code as u128
    }

    #[inline]
    fn before(&self, o: &Ev) -> bool {
        match self.rho.total_cmp(&o.rho) {
            std::cmp::Ordering::Less => true,
            std::cmp::Ordering::Greater => false,
            std::cmp::Ordering::Equal => (self.start, self.code) < (o.start, o.code),
        }
    }
}

/// The pieces of a scene and the sweep over them.
struct Sweeper<'a> {
    pieces: &'a [Piece],
    k: usize,
    /// Positions along a line closer than this count as equal (shared endpoints,
    /// T-junctions); the order is then the one just after, by slope.
    tol: f64,
}

/// Reused buffers of one worker. `events` keeps the ρ-order of the previous direction:
/// consecutive directions of a chunk differ by few swaps, so an insertion sort from it
/// costs little more than a pass.
struct Scratch {
    events: Vec<Ev>,
    /// ρ of every endpoint by code, to tell starts from ends.
    rho: Vec<f64>,
    /// Swaps of the last insertion sort.
    last_shifts: usize,
    /// Sort keys of the full sort.
    keys: Vec<u128>,
    active: Vec<Act>,
    dense: Vec<DVec2>,
    /// `mark[key] == stamp`: the pair is already in `touched` for this sweep.
    mark: Vec<u32>,
    stamp: u32,
    touched: Vec<u32>,
}

/// `(pair key i*K + j with i < j, (A, B))`, sorted by key.
type Sinusoids = Vec<(u32, DVec2)>;

impl Sweeper<'_> {
    fn scratch(&self) -> Scratch {
        Scratch {
            events: Vec::with_capacity(2 * self.pieces.len()),
            rho: vec![0.0; 2 * self.pieces.len()],
            last_shifts: 0,
            keys: Vec::new(),
            active: Vec::new(),
            dense: vec![DVec2::ZERO; self.k * self.k],
            mark: vec![u32::MAX; self.k * self.k],
            stamp: 0,
            touched: Vec::new(),
        }
    }

    /// The ρ-order of every endpoint at θ, from the order left by the last call.
    fn order_events(&self, uu: DVec2, sc: &mut Scratch) {
        let fresh = sc.events.len() != 2 * self.pieces.len();
        if fresh {
            sc.events.clear();
            for (i, p) in self.pieces.iter().enumerate() {
                for (c, pt, q) in [(2 * i as u32, p.a, p.b), (2 * i as u32 + 1, p.b, p.a)] {
                    sc.events.push(Ev {
                        p: pt,
                        q,
                        rho: 0.0,
                        code: c,
                        start: false,
                    });
                }
            }
        }
        for e in sc.events.iter_mut() {
            e.rho = e.p.dot(uu);
            sc.rho[e.code as usize] = e.rho;
        }
        // A piece parallel to the lines (equal ρ at both ends) has two ends and no
        // start: it meets a null set of lines and never enters.
        for e in sc.events.iter_mut() {
            e.start = e.rho < sc.rho[(e.code ^ 1) as usize];
        }
        let ev = &mut sc.events;
        // Insertion sort pays per swap since the last direction; past a few swaps per
        // element a full sort is cheaper, so the last count picks the method.
        let budget = 4 * ev.len();
        if fresh || sc.last_shifts > budget {
            // Sorting bare 16-byte keys and rebuilding the events moves far less
            // memory than sorting the 48-byte events themselves.
            sc.keys.clear();
            sc.keys.extend(ev.iter().map(Ev::key));
            sc.keys.sort_unstable();
            for (slot, &key) in ev.iter_mut().zip(&sc.keys) {
                let code = key as u32;
                let p = &self.pieces[(code >> 1) as usize];
                let (a, b) = if code & 1 == 0 {
                    (p.a, p.b)
                } else {
                    (p.b, p.a)
                };
                *slot = Ev {
                    p: a,
                    q: b,
                    rho: sc.rho[code as usize],
                    code,
                    start: (key >> 32) & 1 == 1,
                };
            }
            sc.last_shifts = 0;
            return;
        }
        let mut shifts = 0;
        for i in 1..ev.len() {
            let x = ev[i];
            let mut j = i;
            while j > 0 && x.before(&ev[j - 1]) {
                ev[j] = ev[j - 1];
                j -= 1;
            }
            shifts += i - j;
            ev[j] = x;
        }
        sc.last_shifts = shifts;
    }

    /// The sinusoid `(A, B)` of `m_ij` at θ for every pair that sees each other there.
    fn sweep(&self, theta: f64, sc: &mut Scratch, out: &mut Sinusoids) {
        let (uu, vv) = (u(theta), v(theta));
        self.order_events(uu, sc);
        sc.active.clear();
        sc.touched.clear();
        sc.stamp = sc.stamp.wrapping_add(1);
        let mut prev: Option<DVec2> = None;
        let mut e = 0;
        let n = sc.events.len();
        while e < n {
            let rho = sc.events[e].rho;
            let point = sc.events[e].p;
            if let Some(pp) = prev {
                if sc.active.len() >= 2 {
                    self.emit(sc, point - pp);
                }
            }
            while e < n && sc.events[e].rho == rho {
                let Ev {
                    code,
                    start,
                    p: lo,
                    q: hi,
                    ..
                } = sc.events[e];
                let id = code >> 1;
                if !start {
                    if let Some(pos) = sc.active.iter().position(|x| x.id == id) {
                        sc.active.remove(pos);
                    }
                } else {
                    let d = if code & 1 == 0 { hi - lo } else { lo - hi };
                    let (s_lo, s_hi) = (lo.dot(vv), hi.dot(vv));
                    let piece = &self.pieces[id as usize];
                    let q = Act {
                        id,
                        owner: piece.owner,
                        t: piece.t,
                        rho_lo: rho,
                        s_lo,
                        slope: (s_hi - s_lo) / (hi.dot(uu) - rho),
                        up: perp(d).dot(vv) > 0.0,
                    };
                    let tol = self.tol;
                    let pos = sc.active.partition_point(|a| {
                        let sx = a.s_at(rho);
                        if (sx - s_lo).abs() > tol {
                            sx < s_lo
                        } else {
                            a.slope < q.slope || (a.slope == q.slope && a.id < id)
                        }
                    });
                    sc.active.insert(pos, q);
                }
                e += 1;
            }
            prev = Some(point);
        }
        out.clear();
        sc.touched.sort_unstable();
        out.extend(sc.touched.iter().map(|&kk| (kk, sc.dense[kk as usize])));
    }

    /// Add `V · dp` for every pair that sees each other across the current ρ-interval.
    fn emit(&self, sc: &mut Scratch, dp: DVec2) {
        let k = self.k as u32;
        let act = &sc.active;
        for (idx, px) in act.iter().enumerate() {
            if px.owner == NONE || !px.up {
                continue;
            }
            let mut vis = 1.0;
            for py in &act[idx + 1..] {
                if py.owner != NONE {
                    if !py.up && py.owner != px.owner {
                        let (i, j) = if px.owner < py.owner {
                            (px.owner, py.owner)
                        } else {
                            (py.owner, px.owner)
                        };
                        let key = i * k + j;
                        if sc.mark[key as usize] != sc.stamp {
                            sc.mark[key as usize] = sc.stamp;
                            sc.dense[key as usize] = DVec2::ZERO;
                            sc.touched.push(key);
                        }
                        sc.dense[key as usize] += dp * vis;
                    }
                    break;
                }
                if py.t <= 0.0 {
                    break;
                }
                vis *= py.t;
            }
        }
    }
}

/// `∫_a^b (A cos θ + B sin θ) dθ`, written with half-angle products so that short
/// intervals do not lose digits to cancellation.
fn sinusoid_integral(s: DVec2, a: f64, b: f64) -> f64 {
    let h = 0.5 * (b - a);
    let m = 0.5 * (a + b);
    let sh = h.sin();
    2.0 * sh * (s.x * m.cos() + s.y * m.sin())
}

/// `∫ m` over [t0, t1] from the sinusoids at its ends: exact when the interval holds
/// at most one kink (the two sinusoids then cross at the kink).
fn interval_integral(sa: DVec2, sb: DVec2, t0: f64, t1: f64) -> f64 {
    if sa == sb {
        return sinusoid_integral(sa, t0, t1);
    }
    let d = sa - sb;
    let (d0, d1) = (d.dot(u(t0)), d.dot(u(t1)));
    if (d0 <= 0.0 && d1 >= 0.0) || (d0 >= 0.0 && d1 <= 0.0) {
        // d·u(θ) = |d| cos(θ − φ): roots at φ ± π/2, one of them in [t0, t1].
        let phi = d.y.atan2(d.x);
        let mut r = phi + 0.5 * PI;
        while r > t1 {
            r -= PI;
        }
        while r < t0 {
            r += PI;
        }
        let r = r.clamp(t0, t1);
        return sinusoid_integral(sa, t0, r) + sinusoid_integral(sb, r, t1);
    }
    0.5 * (sinusoid_integral(sa, t0, t1) + sinusoid_integral(sb, t0, t1))
}

/// [`interval_integral`] and the mean of the two sinusoids' integrals (what the
/// interval gives if the kinks are spread through it rather than single).
fn interval_integrals(sa: DVec2, sb: DVec2, t0: f64, t1: f64) -> (f64, f64) {
    let r = interval_integral(sa, sb, t0, t1);
    if sa == sb {
        return (r, r);
    }
    (
        r,
        0.5 * (sinusoid_integral(sa, t0, t1) + sinusoid_integral(sb, t0, t1)),
    )
}

/// Visit the pairs present in either sorted list, with a zero sinusoid for the absent.
fn merge(a: &Sinusoids, b: &Sinusoids, mut f: impl FnMut(u32, DVec2, DVec2)) {
    let (mut i, mut j) = (0, 0);
    while i < a.len() || j < b.len() {
        if j == b.len() || (i < a.len() && a[i].0 < b[j].0) {
            f(a[i].0, a[i].1, DVec2::ZERO);
            i += 1;
        } else if i == a.len() || b[j].0 < a[i].0 {
            f(b[j].0, DVec2::ZERO, b[j].1);
            j += 1;
        } else {
            f(a[i].0, a[i].1, b[j].1);
            i += 1;
            j += 1;
        }
    }
}

/// First sample direction: off every axis and simple fraction of π, where scenes put
/// their critical directions, so that no sample sits exactly on a kink.
const THETA0: f64 = 0.000_318_309_886_183_790_7;

#[cfg(feature = "progress")]
use indicatif::ProgressBar;

/// Without the `progress` feature (a library built with `default-features = false`)
/// nothing is drawn: `progress_bar` never makes one of these.
#[cfg(not(feature = "progress"))]
struct ProgressBar;

#[cfg(not(feature = "progress"))]
impl ProgressBar {
    fn inc(&self, _: u64) {}
    fn finish_and_clear(&self) {}
}

#[cfg(feature = "progress")]
fn progress_bar(enabled: bool, total: u64, work: f64) -> Option<ProgressBar> {
    use std::io::IsTerminal;
    if !enabled || work < 2e7 || !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = ProgressBar::new(total);
    pb.set_draw_target(indicatif::ProgressDrawTarget::stderr());
    Some(pb)
}

#[cfg(not(feature = "progress"))]
fn progress_bar(_enabled: bool, _total: u64, _work: f64) -> Option<ProgressBar> {
    None
}

/// Sum `chunk(c)` over c in 0..chunks in chunk order, `threads` chunks at a time;
/// each chunk returns several arrays of `len` sums, added array by array.
fn sum_chunks(
    chunks: usize,
    len: usize,
    pb: &Option<ProgressBar>,
    chunk: impl Fn(usize) -> Vec<Vec<f64>> + Sync,
) -> Vec<Vec<f64>> {
    let mut total: Vec<Vec<f64>> = Vec::new();
    let wave = rayon::current_num_threads().max(1);
    let mut c0 = 0;
    while c0 < chunks {
        let c1 = (c0 + wave).min(chunks);
        let parts: Vec<Vec<Vec<f64>>> = (c0..c1).into_par_iter().map(&chunk).collect();
        for part in parts {
            if total.is_empty() {
                total = vec![vec![0.0; len]; part.len()];
            }
            for (t, p) in total.iter_mut().zip(&part) {
                for (x, y) in t.iter_mut().zip(p) {
                    *x += y;
                }
            }
            if let Some(pb) = pb {
                pb.inc(1);
            }
        }
        c0 = c1;
    }
    total
}

/// Fast path at N directions: (fine sums, coarse sums) of `∫ m_ij` per pair key.
fn integrate_n(sw: &Sweeper, n: usize, pb: &Option<ProgressBar>) -> (Vec<f64>, Vec<f64>, Vec<f64>) {
    let k = sw.k;
    let h = PI / n as f64;
    let chunks = CHUNKS.min(n / 2);
    // Chunk bounds on even samples so that every coarse interval is inside one chunk.
    let bound = |c: usize| 2 * ((c * (n / 2)) / chunks);
    let theta = |i: usize| THETA0 + i as f64 * h;
    let mut sums = sum_chunks(chunks, k * k, pb, |c| {
        let (k0, k1) = (bound(c), bound(c + 1));
        let mut sc = sw.scratch();
        let mut fine = vec![0.0; k * k];
        let mut coarse = vec![0.0; k * k];
        let mut spread = vec![0.0; k * k];
        let mut hist: [Sinusoids; 3] = [Vec::new(), Vec::new(), Vec::new()];
        let sample = |i: usize, sc: &mut Scratch, out: &mut Sinusoids| {
            if i == n {
                // θ0 + π holds the lines of θ0 reversed: m is the same, so the
                // sinusoid in (cos, sin) of θ changes sign.
                sw.sweep(theta(0), sc, out);
                for x in out.iter_mut() {
                    x.1 = -x.1;
                }
            } else {
                sw.sweep(theta(i), sc, out);
            }
        };
        for i in k0..=k1 {
            hist.rotate_left(1);
            let mut cur = std::mem::take(&mut hist[2]);
            sample(i, &mut sc, &mut cur);
            hist[2] = cur;
            if i > k0 {
                let (t0, t1) = (theta(i - 1), theta(i));
                merge(&hist[1], &hist[2], |key, a, b| {
                    let (r, mean) = interval_integrals(a, b, t0, t1);
                    fine[key as usize] += r;
                    spread[key as usize] += (r - mean).abs();
                });
            }
            if i >= k0 + 2 && (i - k0) % 2 == 0 {
                let (t0, t1) = (theta(i - 2), theta(i));
                merge(&hist[0], &hist[2], |key, a, b| {
                    coarse[key as usize] += interval_integral(a, b, t0, t1);
                });
            }
        }
        vec![fine, coarse, spread]
    });
    let spread = sums.pop().unwrap_or_default();
    let coarse = sums.pop().unwrap_or_default();
    let fine = sums.pop().unwrap_or_default();
    (fine, coarse, spread)
}

fn integrate_adaptive(
    sw: &Sweeper,
    lengths: &[f64],
    max_error: f64,
    progress: bool,
) -> Result<(Vec<f64>, Vec<f64>, usize), MatrixError> {
    let k = sw.k;
    let mut n = START_DIRECTIONS;
    loop {
        let pb = progress_bar(progress, CHUNKS as u64, (n * sw.pieces.len()) as f64);
        let (fine, coarse, spread) = integrate_n(sw, n, &pb);
        if let Some(pb) = pb {
            pb.finish_and_clear();
        }
        // Two views of the error, each blind where the other sees: the fine–coarse
        // difference misses a cluster of kinks inside one fine interval when the
        // coarse interval around it has the same end sinusoids (both then reconstruct
        // the same single kink); the spread (single-kink reconstruction against the
        // mean of the two extensions, summed over intervals) sees every interval with
        // a kink but understates errors spread over many intervals.
        let mut err: Vec<f64> = fine
            .iter()
            .zip(&coarse)
            .zip(&spread)
            .map(|((a, b), s)| (a - b).abs().max(*s))
            .collect();
        let mut worst = 0.0f64;
        for i in 0..k {
            for j in i + 1..k {
                let e = err[i * k + j] / (2.0 * lengths[i].min(lengths[j]));
                worst = worst.max(e);
            }
        }
        if worst <= max_error {
            // A pair can see through a gap over a θ-window narrower than the sample
            // spacing and miss it at both resolutions, so its own difference can be 0
            // while its error is not. Such misses are no larger than the features
            // that the finest resolution does resolve, so every entry is given at
            // least the largest difference over the matrix (in F units).
            for i in 0..k {
                for j in i + 1..k {
                    let floor = worst * 2.0 * lengths[i].min(lengths[j]);
                    err[i * k + j] = err[i * k + j].max(floor);
                }
            }
            return Ok((fine, err, n));
        }
        if n * 2 > MAX_DIRECTIONS {
            return Err(MatrixError::NotConverged {
                requested: max_error,
                reached: worst,
                directions: n,
            });
        }
        // Jump to the N the error predicts instead of doubling through every pass:
        // the estimate falls like h^2 to h^3 (kinks), so assume the slower h^2.
        let mut next = n * 2;
        let want = n as f64 * (worst / max_error).sqrt();
        while (next as f64) < want && next * 2 <= MAX_DIRECTIONS {
            next *= 2;
        }
        n = next;
    }
}

/// Exact: one sweep per panel between consecutive critical directions.
fn integrate_exact(
    sw: &Sweeper,
    progress: bool,
) -> Result<(Vec<f64>, Vec<f64>, usize), MatrixError> {
    let mut pts: Vec<DVec2> = sw.pieces.iter().flat_map(|p| [p.a, p.b]).collect();
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    let e = pts.len();
    let panels = e * e.saturating_sub(1) / 2 + 1;
    if panels > MAX_EXACT_PANELS {
        return Err(MatrixError::ExactTooLarge {
            panels,
            endpoints: e,
            limit: MAX_EXACT_PANELS,
        });
    }
    let mut dirs = Vec::with_capacity(panels + 1);
    dirs.push(0.0);
    dirs.push(PI);
    for i in 0..e {
        for j in i + 1..e {
            if let Some(t) = crate::visibility::exact::normal_angle_of_line(pts[i], pts[j]) {
                dirs.push(t);
            }
        }
    }
    dirs.sort_by(|a, b| a.total_cmp(b));
    dirs.dedup();
    let np = dirs.len() - 1;
    let k = sw.k;
    let chunks = CHUNKS.min(np.max(1));
    let bound = |c: usize| c * np / chunks;
    let pb = progress_bar(progress, chunks as u64, (np * sw.pieces.len()) as f64);
    let parts = sum_chunks(chunks, k * k, &pb, |c| {
        let mut sc = sw.scratch();
        let mut s = vec![0.0; k * k];
        let mut mag = vec![0.0; k * k];
        let mut list = Vec::new();
        for p in bound(c)..bound(c + 1) {
            let (a, b) = (dirs[p], dirs[p + 1]);
            if b <= a {
                continue; // dirs is sorted and deduplicated: only equal neighbours
            }
            sw.sweep(0.5 * (a + b), &mut sc, &mut list);
            for &(key, ab) in &list {
                let x = sinusoid_integral(ab, a, b);
                s[key as usize] += x;
                mag[key as usize] += x.abs();
            }
        }
        vec![s, mag]
    });
    let (sums, mags) = (parts[0].clone(), parts[1].clone());
    if let Some(pb) = pb {
        pb.finish_and_clear();
    }
    // Rounding: each term carries a few ulps; their sum at most √(terms) of them in
    // practice, bounded here by the plain sum of magnitudes times 8 ε.
    let err = mags.iter().map(|m| 8.0 * f64::EPSILON * m).collect();
    Ok((sums, err, np))
}

/// The matrix as a NumPy `.npy` file (format version 1.0): `<f8`, C order, shape
/// (K, K), row i holding F_ij from surface i. The header is padded with spaces to a
/// multiple of 64 bytes, as NumPy itself writes it.
pub fn to_npy(k: usize, values: &[f64]) -> Vec<u8> {
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({k}, {k}), }}");
    // magic (6) + version (2) + header length (2) + header + '\n'
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * values.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in values {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// A CSV field, quoted when it holds a comma, quote or line break.
pub fn csv_field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// The matrix as CSV: header `surface,length,row_sum,<name_1>,...,<name_K>`, then one
/// row per surface i with F_i1 .. F_iK. Numbers in Rust's shortest round-trip form.
pub fn to_csv(m: &Matrix) -> String {
    let mut o = String::from("surface,length,row_sum");
    for n in &m.names {
        o.push(',');
        o.push_str(&csv_field(n));
    }
    o.push('\n');
    let k = m.k();
    for i in 0..k {
        o.push_str(&format!(
            "{},{},{}",
            csv_field(&m.names[i]),
            m.lengths[i],
            m.row_sum(i)
        ));
        for j in 0..k {
            o.push_str(&format!(",{}", m.f[i * k + j]));
        }
        o.push('\n');
    }
    o
}

/// Walls of the box `[min, max]`, each side cut into equal pieces (`pieces` in all,
/// shared by the sides in proportion to their lengths, at least one each), fronts
/// facing inward, named `wall0`, `wall1`, ... counter-clockwise from `min`. A closed
/// enclosure: consecutive pieces share their ends exactly.
pub fn box_walls(min: DVec2, max: DVec2, pieces: usize) -> Vec<(String, Segment)> {
    let corners = [min, DVec2::new(max.x, min.y), max, DVec2::new(min.x, max.y)];
    let sides: Vec<(DVec2, DVec2)> = (0..4).map(|i| (corners[i], corners[(i + 1) % 4])).collect();
    let perim: f64 = sides.iter().map(|(a, b)| (*b - *a).length()).sum();
    let mut counts: Vec<usize> = sides
        .iter()
        .map(|(a, b)| (((*b - *a).length() / perim * pieces as f64).round() as usize).max(1))
        .collect();
    // Make the total exact: adjust the longest side.
    let total: usize = counts.iter().sum();
    let longest = (0..4)
        .max_by(|&x, &y| {
            let lx = (sides[x].1 - sides[x].0).length();
            let ly = (sides[y].1 - sides[y].0).length();
            lx.total_cmp(&ly)
        })
        .unwrap_or(0);
    if total != pieces.max(4) {
        let want = pieces.max(4) as i64 - (total as i64 - counts[longest] as i64);
        counts[longest] = want.max(1) as usize;
    }
    let mut out = Vec::new();
    for (s, &(a, b)) in sides.iter().enumerate() {
        let c = counts[s];
        for p in 0..c {
            // Counter-clockwise walk: the left normal points inward.
            let pa = if p == 0 {
                a
            } else {
                a + (b - a) * (p as f64 / c as f64)
            };
            let pb = if p + 1 == c {
                b
            } else {
                a + (b - a) * ((p + 1) as f64 / c as f64)
            };
            out.push((format!("wall{}", out.len()), Segment::new(pa, pb)));
        }
    }
    out
}

/// Test clutter: `n` segments with uniform random centres in the box `[min, max]`,
/// uniform random angles and lengths uniform in `[0.5, 1.5] × 4.8 / n`, all with
/// transmittance `t` (the benchmark scenes themselves are `generate::band_cloud`).
pub fn random_segments(n: usize, min: DVec2, max: DVec2, t: f64, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.range(min.x, max.x), rng.range(min.y, max.y));
            let ang = rng.range(0.0, PI);
            let len = rng.range(0.5, 1.5) * 4.8 / n as f64;
            let d = DVec2::new(ang.cos(), ang.sin()) * (0.5 * len);
            SceneSegment {
                seg: Segment::new(c - d, c + d),
                t,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn single_kink_is_integrated_exactly() {
        // m(θ) = max(0, cos θ) on [−0.3, 0.2] has its kink... use two sinusoids that
        // meet at θ = 0.1: sa = u(0.1 + π/2)·…; check against direct integration.
        let sa = DVec2::new(1.0, 0.5);
        let sb = DVec2::new(0.2, -1.0);
        let d = sa - sb;
        let root = d.y.atan2(d.x) + 0.5 * PI - PI; // some root
        let (t0, t1) = (root - 0.05, root + 0.07);
        let want = sinusoid_integral(sa, t0, root) + sinusoid_integral(sb, root, t1);
        assert!((interval_integral(sa, sb, t0, t1) - want).abs() < 1e-15);
        assert!(
            (sinusoid_integral(sa, 0.2, 1.1)
                - (sa.x * (1.1f64.sin() - 0.2f64.sin()) - sa.y * (1.1f64.cos() - 0.2f64.cos())))
            .abs()
                < 1e-15
        );
    }

    #[test]
    fn box_walls_close_and_face_inward() {
        let w = box_walls(DVec2::new(-1.2, 0.0), DVec2::new(2.2, 2.0), 40);
        assert_eq!(w.len(), 40);
        for i in 0..w.len() {
            assert_eq!(w[i].1.b, w[(i + 1) % w.len()].1.a);
            assert!(w[i].1.side(DVec2::new(0.5, 1.0)) > 0.0);
        }
    }
}
