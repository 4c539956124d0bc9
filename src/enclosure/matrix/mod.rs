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
//! The exact path (`line_space`) follows instead every swap of two adjacent ends in
//! one kinetic sweep of all of line space, and integrates each slab between adjacent
//! ends in closed form: exact up to rounding at `O(E² d)` for `E` end points and `d`
//! pieces per line. [`Method::Auto`] takes it wherever that is predicted to cost less
//! than sampling to the requested error ([`exact_is_cheaper_for`]).
//!
//! Work is split into a fixed number of chunks of directions that depend only on N;
//! their sums are added in chunk order, so the result does not depend on the number of
//! threads, and memory stays O(K² · threads + n) whatever N is.

mod closure;
mod coincide;
mod enforce;
mod error;
mod groups;
mod integrate;
mod limits;
mod line_space;
mod model;
mod partial;
mod pieces;
mod sweeper;
#[cfg(test)]
mod tests;

pub use closure::{enclosure_defects, RowDefect, ROW_SUM_SLACK};
pub use error::MatrixError;
pub use limits::{MAX_SURFACES, WORKING_BYTES_PER_ENTRY};
pub use model::{Enforce, Matrix, MatrixOptions, Method, DEFAULT_MAX_ERROR};
pub(crate) use model::{MAX_DIRECTIONS, MAX_EXACT_SWAPS, START_DIRECTIONS};
pub use partial::{finish, matrix_partial, PartialMatrix, THETA_SPAN};

pub(crate) use enforce::enforce;
pub(crate) use groups::{combine, surface_groups};

use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{DVec2, Segment};
use crate::scene::{Scene, SceneSegment};
use pieces::{split_at_crossings, OCCLUDER};
use std::time::Instant;
use sweeper::Sweeper;

/// What the computation tells as it goes: `progress(done, total)`, now and then, from
/// worker threads ([`MatrixOptions::progress`]). Each pass of the fast path counts again
/// from 0 to its total.
pub(crate) type Progress<'a> = &'a (dyn Fn(u64, u64) + Sync);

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
    compute_grouped(surfaces, occluders, opts, None, &|done, total| {
        opts.progress.report(done, total)
    })
}

/// [`compute`]; with `groups` (surfaces combined into unions, see
/// [`combine`]), the fast path accumulates the unions' entries directly (its arrays are
/// G × G for G unions, never K × K) and reports the unions' matrix; the exact path
/// reports the surfaces' matrix, for the caller to combine.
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
    // The path is chosen on the surfaces' own pieces: the exact sweep reports every
    // surface (the caller combines), the sampled one accumulates the unions.
    let each = groups::Accumulated::new(surfaces, None);
    let (raw, scale) = scene_segments(surfaces, occluders, &each.owner);
    let pieces = split_at_crossings(&raw, scale);
    let geometry = line_space::Geometry::new(&pieces, each.lengths.len());
    let exact = match opts.method {
        Method::Exact => true,
        Method::Sampled => false,
        // The exact sweep reports every surface densely: past the cap, only the
        // sampled path (accumulating unions) can answer.
        // So does it where a surface is too short for the sampled path's rounding.
        Method::Auto => {
            limits::check_dense(surfaces.len()).is_ok()
                && (exact_is_cheaper_for(geometry.points.len(), surfaces.len(), max_error)
                    || shortest_for_sampling(surfaces, scale, max_error).is_some())
        }
    };
    let (acc, f, error_estimate, directions) = if exact {
        limits::check_dense(each.lengths.len())?;
        check_exact_size(&geometry, &raw)?;
        let (f, err, swaps) = line_space::exact(&geometry, &each.lengths, progress);
        (each, f, err, swaps as usize)
    } else {
        drop(geometry);
        let acc = groups::Accumulated::new(surfaces, groups);
        let k = acc.lengths.len();
        limits::check_dense(k)?;
        drop(pieces);
        if let Some(i) = shortest_for_sampling(surfaces, scale, max_error) {
            return Err(MatrixError::TooShortToSample {
                index: i,
                name: surfaces[i].0.clone(),
                length: surfaces[i].1.length(),
                rounding: integrate::rounding_in_f(0.5 * scale, surfaces[i].1.length()),
                max_error,
            });
        }
        let (mut raw, scale) = scene_segments(surfaces, occluders, &acc.owner);
        centre(&mut raw);
        let pieces = split_at_crossings(&raw, scale);
        let sweeper = Sweeper {
            pieces: &pieces,
            k,
            tol: REL_SLACK * scale,
            reach: 0.5 * scale,
        };
        let (sums, errs, n) = integrate::adaptive(&sweeper, &acc.lengths, max_error, progress)?;
        let (f, err) = per_surface(k, &acc.lengths, &sums, &errs, acc.unions);
        (acc, f, err, n)
    };
    let mut m = Matrix {
        names: acc.names,
        lengths: acc.lengths,
        f,
        error_estimate,
        exact,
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

/// Surfaces and the occluders that absorb, as `(segment, owner, t)`, in the scene's own
/// coordinates, and the scene's size.
///
/// The exact sweep takes every length it integrates as a difference of two nearby
/// points, so it needs no frame of its own; moving the scene to its centre would round
/// every coordinate to the centre's scale (a surface 1e-17 long at the origin of a unit
/// scene lost its length to that).
fn scene_segments(
    surfaces: &[(String, Segment)],
    occluders: &[SceneSegment],
    owner: &[u32],
) -> (Vec<(Segment, u32, f64)>, f64) {
    let mut raw: Vec<(Segment, u32, f64)> = surfaces
        .iter()
        .zip(owner)
        .map(|((_, s), &o)| (*s, o, 0.0))
        .collect();
    raw.extend(
        occluders
            .iter()
            .filter(|o| o.t < 1.0)
            .map(|o| (o.seg, OCCLUDER, o.t)),
    );
    let (lo, hi) = bounds(raw.iter().map(|r| r.0));
    let scale = (hi - lo).max_element().max(f64::MIN_POSITIVE);
    (raw, scale)
}

/// The box `(lo, hi)` of the segments' ends.
fn bounds(segments: impl Iterator<Item = Segment>) -> (DVec2, DVec2) {
    segments.fold(
        (DVec2::splat(f64::INFINITY), DVec2::splat(f64::NEG_INFINITY)),
        |(lo, hi), s| (lo.min(s.a).min(s.b), hi.max(s.a).max(s.b)),
    )
}

/// Move the sampled path's segments to the scene's centre: it projects every end on
/// the direction's normal, whose rounding then scales with the scene's size, not with
/// its distance from the origin.
fn centre(raw: &mut [(Segment, u32, f64)]) {
    let (lo, hi) = bounds(raw.iter().map(|r| r.0));
    let centre = (lo + hi) * 0.5;
    for r in raw.iter_mut() {
        r.0 = Segment::new(r.0.a - centre, r.0.b - centre);
    }
}

/// The shortest surface whose F the sampled path cannot give to `max_error`: its
/// rounding alone (`integrate::rounding_in_f`, coordinates up to half the scene's size
/// once centred) is more than a quarter of it. `None` when every surface can be sampled.
fn shortest_for_sampling(
    surfaces: &[(String, Segment)],
    scale: f64,
    max_error: f64,
) -> Option<usize> {
    let (i, a) = surfaces
        .iter()
        .enumerate()
        .map(|(i, (_, s))| (i, s.length()))
        .min_by(|x, y| x.1.total_cmp(&y.1))?;
    (integrate::rounding_in_f(0.5 * scale, a) > 0.25 * max_error).then_some(i)
}

/// What the exact sweep of a scene costs, predicted from its geometry before it runs
/// (every pair of ends swaps once in the half-turn).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExactCost {
    /// Distinct end points `E`, after cutting crossing segments at their crossings.
    pub endpoints: usize,
    /// Swaps the sweep follows, `E (E − 1) / 2`.
    pub swaps: u64,
    /// Pieces a line through the scene crosses on average, `2 Σ L / P` (Crofton's
    /// formula: the lines meeting a segment of length L have measure 2 L, those meeting
    /// the scene's box of perimeter P measure P), which a swap's work grows with.
    pub pieces_per_line: f64,
    /// Predicted seconds of one core (the sweep's 16 stretches share the threads).
    pub cpu_s: f64,
}

/// Nanoseconds of one swap, and per piece on a line, of one core (measured on 40 walls
/// around 1000 occluders, 2.9 pieces a line, 142 ns a swap, and on a grid of 50 + 50
/// crossing lines, 49 pieces a line, about twice that).
const SWAP_NS: f64 = 150.0;
const SWAP_NS_PER_PIECE: f64 = 6.0;

/// The most one core's predicted seconds the exact sweep accepts (an hour): beyond it
/// the sweep is refused up front, with its prediction, rather than run for hours.
pub const MAX_EXACT_CPU_S: f64 = 3600.0;

impl ExactCost {
    fn of(geometry: &line_space::Geometry, raw: &[(Segment, u32, f64)]) -> ExactCost {
        let e = geometry.points.len();
        let swaps = (e as u64) * (e as u64).saturating_sub(1) / 2;
        let (lo, hi) = bounds(raw.iter().map(|r| r.0));
        let perimeter = 2.0 * ((hi - lo).x + (hi - lo).y);
        let total: f64 = raw.iter().map(|r| r.0.length()).sum();
        let pieces_per_line = if perimeter > 0.0 {
            2.0 * total / perimeter
        } else {
            1.0
        };
        ExactCost {
            endpoints: e,
            swaps,
            pieces_per_line,
            cpu_s: swaps as f64 * (SWAP_NS + SWAP_NS_PER_PIECE * pieces_per_line) * 1e-9,
        }
    }
}

/// "about 1.31e10 swaps (161608 end points after cutting crossings, 378 pieces on a
/// line), predicted 8.8 h of one core".
impl std::fmt::Display for ExactCost {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(
            f,
            "about {:.2e} swaps ({} end points after cutting crossings, {:.0} pieces on a \
             line), predicted {} of one core",
            self.swaps,
            self.endpoints,
            self.pieces_per_line,
            limits::duration(self.cpu_s)
        )
    }
}

/// The predicted cost of `Method::Exact` on the scene's surfaces and occluders, without
/// running it (`penumbra matrix --exact` warns with it before a long sweep).
pub fn exact_cost(scene: &Scene) -> Result<ExactCost, MatrixError> {
    let (surfaces, occluders) = scene_inputs(scene)?;
    check_inputs(&surfaces, &occluders, &MatrixOptions::default())?;
    let owner: Vec<u32> = (0..surfaces.len() as u32).collect();
    let (raw, scale) = scene_segments(&surfaces, &occluders, &owner);
    let pieces = split_at_crossings(&raw, scale);
    let geometry = line_space::Geometry::new(&pieces, surfaces.len());
    Ok(ExactCost::of(&geometry, &raw))
}

/// Refuse an exact sweep that would follow more than [`MAX_EXACT_SWAPS`] swaps or cost
/// more than [`MAX_EXACT_CPU_S`] of one core.
fn check_exact_size(
    geometry: &line_space::Geometry,
    raw: &[(Segment, u32, f64)],
) -> Result<(), MatrixError> {
    let cost = ExactCost::of(geometry, raw);
    if cost.swaps > MAX_EXACT_SWAPS || cost.cpu_s > MAX_EXACT_CPU_S {
        return Err(MatrixError::ExactTooLarge(cost));
    }
    Ok(())
}

/// `F_ij` and its estimate from the integrals per pair key `i * K + j` (i < j): the
/// integral is symmetric, each direction divides by its own emitter's length. With
/// `unions`, key `i * K + i` holds the lines between two members of union i, each
/// counted once: `F_ii` is that integral over `A_i` (both directions of every pair).
fn per_surface(
    k: usize,
    lengths: &[f64],
    sums: &[f64],
    errs: &[f64],
    unions: bool,
) -> (Vec<f64>, Vec<f64>) {
    let mut f = vec![0.0; k * k];
    let mut error_estimate = vec![0.0; k * k];
    for i in 0..k {
        if unions {
            f[i * k + i] = sums[i * k + i] / lengths[i];
            error_estimate[i * k + i] = errs[i * k + i] / lengths[i];
        }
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
    let progress = &|done, total| opts.progress.report(done, total);
    // Parameters first: they are wrong whatever the scene holds.
    checked_max_error(opts)?;
    if scene.surfaces.is_empty() {
        return Err(MatrixError::NoSurfaces);
    }
    if let Some(e) = opts.enforce {
        check_closure_applies(scene, e)?;
    }
    let (list, occluders) = scene_inputs(scene)?;
    // Reciprocity and closure are imposed on the reported (combined) matrix.
    let inner = MatrixOptions {
        enforce: None,
        ..opts.clone()
    };
    let groups = surface_groups(scene);
    let raw = compute_grouped(&list, &occluders, &inner, Some(&groups), progress)?;
    // The sampled path accumulated the unions already; the exact one reports surfaces.
    let time_s = raw.time_s;
    let mut m = if raw.exact {
        combine(raw, &groups)
    } else {
        raw
    };
    if let Some(e) = opts.enforce {
        enforce(&mut m, e)?;
    }
    m.time_s = time_s;
    Ok(m)
}

/// Refuse closure on a scene not marked as a closed enclosure, or with occluders that
/// absorb.
fn check_closure_applies(scene: &Scene, e: Enforce) -> Result<(), MatrixError> {
    if e != Enforce::Closure {
        return Ok(());
    }
    if !scene.enclosure {
        return Err(MatrixError::ClosureNotApplicable(
            "the scene is not marked as a closed enclosure",
        ));
    }
    let (_, occluders) = scene_inputs(scene)?;
    if occluders.iter().any(|o| o.t < 1.0) {
        return Err(MatrixError::ClosureNotApplicable(
            "the scene has occluders that absorb",
        ));
    }
    Ok(())
}

/// A scene's surfaces, named, and its other segments, the occluders.
type SceneInputs = (Vec<(String, Segment)>, Vec<SceneSegment>);

/// The scene's surfaces, named, and its other segments, the occluders.
fn scene_inputs(scene: &Scene) -> Result<SceneInputs, MatrixError> {
    if scene.surfaces.is_empty() {
        return Err(MatrixError::NoSurfaces);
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
    Ok((list, occluders))
}

/// Time of one swap of the exact sweep over that of one end in one sampled direction
/// (both grow alike with the pieces per line), measured: 290 ns a swap and 68 ns per
/// end and final direction (with the passes before it), one thread, 40 walls around
/// 1000 occluders, where the two paths then cost the same at 1e-4 (docs/design.md §5.3).
const SWAP_COST_IN_SAMPLED_ENDS: f64 = 4.3;

/// The sampled path's work on its K × K arrays (each of 64 chunks holds three, summed
/// in each of its passes), per K², in units of one end of one sampled direction:
/// about 1 µs per K² over all passes against 68 ns per end.
const SAMPLED_ARRAYS_IN_ENDS: f64 = 15.0;

/// The cost rule of [`Method::Auto`] for `E` end points and K surfaces: the exact sweep
/// costs about `E²/2` swaps; the sampled path about `E` ends for each of
/// `sampled_directions` plus its K × K arrays. The exact sweep is taken when it costs
/// less.
pub fn exact_is_cheaper_for(endpoints: usize, surfaces: usize, max_error: f64) -> bool {
    let (e, k) = (endpoints as f64, surfaces as f64);
    let exact = SWAP_COST_IN_SAMPLED_ENDS * 0.5 * e * e;
    let sampled = sampled_directions(max_error, surfaces) * e + SAMPLED_ARRAYS_IN_ENDS * k * k;
    exact <= sampled
}

/// Directions of the sampled path's last pass at `max_error` for K surfaces, as
/// measured on boxes of walls around occluders: 512, 2048 and 8192 at 1e-3, 1e-4 and
/// 1e-5 with 40 walls (four times as many per decade, since the estimate follows the
/// error, which falls like h²), and, before the estimate was fitted, 4096 at 1e-3 with
/// 4000 walls (shorter walls need finer directions, about `K^0.45`).
pub(crate) fn sampled_directions(max_error: f64, surfaces: usize) -> f64 {
    let k = surfaces.max(1) as f64;
    (512.0 * (1e-3 / max_error).powf(0.6) * (k / 40.0).max(1.0).powf(0.45))
        .max(START_DIRECTIONS as f64)
}

fn checked_max_error(opts: &MatrixOptions) -> Result<f64, MatrixError> {
    let max_error = opts.max_error.unwrap_or(DEFAULT_MAX_ERROR);
    if !(max_error > 0.0 && max_error.is_finite()) {
        return Err(MatrixError::BadMaxError(max_error));
    }
    Ok(max_error)
}

/// The scene format's rule for a segment ([`crate::scene::check_segment`]).
fn check_segment(
    s: &Segment,
    what: &'static str,
    index: usize,
    name: &str,
) -> Result<(), MatrixError> {
    crate::scene::check_segment(s).map_err(|fault| MatrixError::InvalidSegment {
        what,
        index,
        name: name.to_string(),
        fault,
    })
}
