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

mod enforce;
mod error;
mod groups;
mod integrate;
mod model;
mod pieces;
mod sweeper;
#[cfg(test)]
mod tests;

pub use error::MatrixError;
pub use model::{
    Enforce, Matrix, MatrixOptions, DEFAULT_MAX_ERROR, MAX_DIRECTIONS, MAX_EXACT_PANELS,
    START_DIRECTIONS,
};

pub(crate) use enforce::enforce;
pub(crate) use groups::{combine, surface_groups};

use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{DVec2, Segment};
use crate::scene::{Scene, SceneSegment};
use pieces::{split_at_crossings, OCCLUDER};
use std::time::Instant;
use sweeper::Sweeper;

/// What a caller hears while a matrix is computed: `progress(done, total)`, now and then,
/// from worker threads. Each pass of the fast path counts again from 0 to its total.
pub type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

/// Bytes the fast path holds for `k` surfaces on `threads` threads, at least: the
/// matrix and its error estimate, the sums of the chunks of directions, and three
/// K × K accumulators per thread. A caller can refuse a scene before allocating
/// (`penumbra solve` does, against its memory cap).
pub fn memory_need(k: usize, threads: usize) -> u64 {
    let kk = (k as u64).saturating_mul(k as u64);
    kk.saturating_mul(8).saturating_mul(4 + 3 * threads as u64)
}

/// The matrix of `surfaces` (one-sided, opaque: each also occludes the others) with
/// `occluders` in the way. Occluders with `t >= 1` are ignored. `Enforce::Closure` is
/// the caller's claim that the surfaces close an empty enclosure (checked only as far
/// as "no occluder with t < 1"; [`compute_scene`] also checks `Scene::enclosure`).
pub fn compute(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    opts: &MatrixOptions,
) -> Result<Matrix, MatrixError> {
    compute_with_progress(surfaces, occluders, opts, &|_, _| {})
}

/// [`compute`], calling `progress(done, total)` as chunks of directions are done (see
/// [`Progress`]): the command line draws its bar from it.
pub fn compute_with_progress(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    opts: &MatrixOptions,
    progress: Progress,
) -> Result<Matrix, MatrixError> {
    compute_grouped(surfaces, occluders, opts, None, progress)
}

/// [`compute_with_progress`]; with `groups`, the fast path refines until the entries of
/// the unions (as `combine` reports them) meet the target.
fn compute_grouped(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    opts: &MatrixOptions,
    groups: Option<&[usize]>,
    progress: Progress,
) -> Result<Matrix, MatrixError> {
    let start = Instant::now();
    let max_error = checked_max_error(opts)?;
    check_inputs(surfaces, occluders, opts)?;
    let k = surfaces.len();
    let (raw, scale) = local_segments(surfaces, occluders);
    let pieces = split_at_crossings(&raw, scale);
    let lengths: Vec<f64> = surfaces.iter().map(|(_, s)| s.length()).collect();
    let sweeper = Sweeper {
        pieces: &pieces,
        k,
        tol: REL_SLACK * scale,
    };
    let (sums, errs, directions) = if opts.exact {
        integrate::exact(&sweeper, progress)?
    } else {
        integrate::adaptive(&sweeper, &lengths, max_error, groups, progress)?
    };
    let (f, error_estimate) = per_surface(k, &lengths, &sums, &errs);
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

/// Refuse what the sweep cannot take: no surface, a bad segment, a transmittance
/// outside [0, 1], closure with an occluder that absorbs.
fn check_inputs(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    opts: &MatrixOptions,
) -> Result<(), MatrixError> {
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
    Ok(())
}

/// Surfaces and the occluders that absorb, as `(segment, owner, t)` in local
/// coordinates around the scene's centre (they keep the sweep's numbers small), and
/// the scene's size.
fn local_segments(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
) -> (Vec<(Segment, u32, f64)>, f64) {
    let mut raw: Vec<(Segment, u32, f64)> = surfaces
        .iter()
        .enumerate()
        .map(|(i, (_, s))| (*s, i as u32, 0.0))
        .collect();
    raw.extend(
        occluders
            .iter()
            .filter(|o| o.t < 1.0)
            .map(|o| (o.seg, OCCLUDER, o.t)),
    );
    let (lo, hi) = raw.iter().fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), (s, _, _)| (lo.min(s.a).min(s.b), hi.max(s.a).max(s.b)),
    );
    let centre = (lo + hi) * 0.5;
    let scale = (hi - lo).max_element().max(f64::MIN_POSITIVE);
    for r in raw.iter_mut() {
        r.0 = Segment::new(r.0.a - centre, r.0.b - centre);
    }
    (raw, scale)
}

/// `F_ij` and its estimate from the integrals per pair key `i * K + j` (i < j): the
/// integral is symmetric, each direction divides by its own emitter's length.
fn per_surface(k: usize, lengths: &[f64], sums: &[f64], errs: &[f64]) -> (Vec<f64>, Vec<f64>) {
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
    (f, error_estimate)
}

/// The matrix of a scene's surfaces (`Scene::surfaces`); every other segment is an
/// occluder. Surfaces combined into an earlier one (`Surface::combine`) are reported
/// once, under the name of the first: F from a union is the length-weighted mean of
/// its members' rows, F to a union the sum of the columns.
pub fn compute_scene(scene: &Scene, opts: &MatrixOptions) -> Result<Matrix, MatrixError> {
    compute_scene_with_progress(scene, opts, &|_, _| {})
}

/// [`compute_scene`], calling `progress(done, total)` as chunks of directions are done
/// (see [`Progress`]).
pub fn compute_scene_with_progress(
    scene: &Scene,
    opts: &MatrixOptions,
    progress: Progress,
) -> Result<Matrix, MatrixError> {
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
    let groups = surface_groups(scene);
    let raw = compute_grouped(&list, &occluders, &inner, Some(&groups), progress)?;
    let mut m = combine(&raw, &groups);
    if let Some(e) = opts.enforce {
        enforce(&mut m, e)?;
    }
    m.time_s = raw.time_s;
    Ok(m)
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
