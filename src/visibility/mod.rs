//! Exact visibility between two segments (docs/design.md §2.3, §5.2): the exact form
//! factor with occlusion, and the machinery the query integrates cuts with.
//!
//! `F(S1 → S2) = 1 / (2 |S1|) ∫∫ χ V dρ dθ`. At a fixed θ every point where a line meets
//! a segment moves linearly with ρ, so each occluder blocks at most two ρ-intervals whose
//! ends are the ρ of *fixed points*: an endpoint of a segment, or the intersection of an
//! occluder's supporting line with the line of S1 or S2. The visible measure
//! `m(θ) = ∫ χ V dρ` is one pass in ρ over those sorted ends, and because every end is
//! `ρ = q·u(θ)` for a fixed point `q`,
//!
//! ```text
//! m(θ) = Σ_k V_k (ρ_{k+1} - ρ_k) = A cos θ + B sin θ,   (A, B) = Σ_k V_k (q_{k+1} - q_k)
//! ```
//!
//! holds exactly for every θ with the same order of ends. The θ-integral is then computed
//! in closed form between two swaps of adjacent ends, which the kinetic sweep follows.
//! The result is exact up to rounding, with no quadrature error to tune.
//!
//! Where is what:
//! - `integrate`: **the entry point**, `RequestPieces::integrate(cut, sweep,
//!   windows)`: `∫ m dθ` of a cut exactly, stretch by stretch, by the plain or the
//!   hiding sweep;
//! - `request`: the request's geometry (S1', S2' in a local frame, the hull that culls
//!   occluders, the beam, the power-of-two frame of a very short S1);
//! - `pieces`: occluders cut into pieces whose ends are fixed points, and the
//!   approximated boxes of a cut;
//! - `coverage`: the prefix state every sweep carries in ρ and its transmittance;
//! - `kinetic`: the kinetic toolkit (a stretch's local frame where swaps are keyed by
//!   `tan`, the calendar of pending swaps) and the plain kinetic sweep of a stretch;
//! - `burial`: the sweep of a stretch that hides ends inside opaque pieces (long
//!   beams), its state, events and queue;
//! - `direction`: `m(θ)` at one direction, which the error estimate samples;
//! - `panel` (tests only): the older panel sweep, an independent cross-check.

mod burial;
mod coverage;
mod direction;
mod integrate;
pub(crate) mod kinetic;
#[cfg(test)]
mod panel;
mod pieces;
mod request;
mod sort;
#[cfg(test)]
mod tests;

pub(crate) use direction::Scratch;
pub(crate) use integrate::{stretches_of, CutRef, Sweep};
pub(crate) use pieces::{Blocker, CutBox, RequestPieces};
pub use request::{check_occluders, check_request, ExactError, OccluderFault};
pub(crate) use request::{normal_angle_of_line, Prepared, MIN_SWEPT_S1};

use crate::geometry::{DVec2, Segment};
use crate::scene::SceneSegment;
use request::{same_segment, Rescaling};

/// The request S1 → S2 and the blocking pieces of `occ`, for tests across the crate.
#[cfg(test)]
pub(crate) fn request_for_tests(
    s1: Segment,
    s2: Segment,
    occ: &[SceneSegment],
) -> (Prepared, RequestPieces) {
    let prep = Prepared::new(&s1, &s2).expect("a request with a beam");
    let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
    let pieces = RequestPieces::new(&prep, &bl);
    (prep, pieces)
}

/// Statistics of one exact evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ExactStats {
    /// Stretches of θ started with a fresh sort (where the beam exists, cut at π/2).
    pub stretches: usize,
    /// Swaps of adjacent interval ends followed by the kinetic sweep.
    pub swaps: usize,
    /// Of those, the swaps whose line is free: inside the beam and crossing no opaque
    /// occluder but the two ends' own. Only these can change the integrand's form.
    pub free_swaps: usize,
    /// Times the plain sweep summed its running sinusoid afresh because the pieces moved
    /// through it outgrew the beam (a few per stretch; each costs a pass over the ends).
    pub resums: usize,
    /// Occluders left after culling to the hull of S1' and S2'.
    pub occluders: usize,
    /// Events of the visible sweep besides swaps: ends hidden inside an opaque piece,
    /// hidden ends coming out or moving to another piece, edge-on turns of hidden
    /// pieces. `swaps + hidden_events` is the work done.
    pub hidden_events: usize,
    /// Stretches (of `stretches`) the visible sweep swept with ends hidden; the others
    /// had too little hidden at their start and were swept plainly.
    pub hiding_stretches: usize,
}

/// The exact form factor from S1 to S2 with the given scene segments as occluders.
/// Scene segments equal to S1 or S2 (either way round) are ignored.
///
/// # Errors
/// What [`check_request`] refuses: a NaN or infinite coordinate, a zero-length S1 or S2
/// ([`ExactError::NotFinite`], [`ExactError::ZeroLength`]), or an S1 too short for any
/// f64 frame to hold it with S2 ([`ExactError::OutOfRange`]); and what
/// [`check_occluders`] refuses: an occluder with a NaN or infinite coordinate or a
/// transmittance outside [0, 1] ([`ExactError::Occluder`]). Never a NaN or a 0.0
/// standing for "no answer", never an occluder left out.
pub fn form_factor(s1: &Segment, s2: &Segment, scene: &[SceneSegment]) -> Result<f64, ExactError> {
    Ok(form_factor_with_stats(s1, s2, scene)?.0)
}

/// [`form_factor`], with the counts of the kinetic sweep.
///
/// Every length in the form factor scales with the request, so a request whose S1 is
/// too short for f64 (products of its coordinates fall into subnormals below about
/// 2^-800) is first moved to S1's midpoint and scaled by a power of two, which is
/// exact.
///
/// # Errors
/// As [`form_factor`]: [`check_request`]'s refusals, among them |S1| below about 2^-1297
/// of the request's extent (for example |S1| = 5e-324 with S2 farther than 1e67), where
/// no f64 frame holds both, and [`check_occluders`]'.
pub fn form_factor_with_stats(
    s1: &Segment,
    s2: &Segment,
    scene: &[SceneSegment],
) -> Result<(f64, ExactStats), ExactError> {
    check_request(s1, s2)?;
    check_occluders(scene)?;
    Ok(match Rescaling::of(s1, s2) {
        Rescaling::AsGiven => kinetic_form_factor(s1, s2, scene),
        Rescaling::OutOfRange => (f64::NAN, ExactStats::default()),
        Rescaling::Scaled(r) => {
            let occluders: Vec<SceneSegment> = scene
                .iter()
                .filter(|o| !same_segment(&o.seg, s1) && !same_segment(&o.seg, s2))
                .filter_map(|o| r.occluder(o))
                .collect();
            kinetic_form_factor(&r.segment(s1), &r.segment(s2), &occluders)
        }
    })
}

fn kinetic_form_factor(s1: &Segment, s2: &Segment, scene: &[SceneSegment]) -> (f64, ExactStats) {
    let Some(prep) = Prepared::new(s1, s2) else {
        return (0.0, ExactStats::default());
    };
    let blockers: Vec<Blocker> = scene
        .iter()
        .filter_map(|s| Blocker::new(&prep, s))
        .collect();
    // The kinetic sweep over fixed piece ends (measured 4-5x faster than the panel
    // sweep, which re-sorts at every critical direction and stays as an independent
    // cross-check in the tests), with the ends hidden inside opaque pieces taken out on
    // long thin beams (`burial`).
    let pieces = RequestPieces::new(&prep, &blockers);
    let (total, vs) = pieces.integrate(CutRef::EXACT, Sweep::Auto, None);
    let stats = ExactStats {
        stretches: vs.stretches,
        swaps: vs.swaps,
        free_swaps: vs.free_swaps,
        resums: vs.resums,
        occluders: blockers.len(),
        hidden_events: vs.hidden_events(),
        hiding_stretches: vs.hiding_stretches,
    };
    ((total / (2.0 * prep.len1)).clamp(0.0, 1.0), stats)
}

/// The unoccluded form factor by Hottel's crossed strings on S1' and S2'.
///
/// The strings are summed in pairs that share an end of the shorter segment, each
/// difference `|x - p| - |y - p|` written as `(x - y)·(x + y - 2p) / (|x - p| + |y - p|)`:
/// the plain sum of four lengths of the distance cancels down to a result of the short
/// segment's length and loses `ε distance / length` of it.
///
/// Scaled like [`form_factor_with_stats`] when S1 is very short (`NaN` out of range).
pub fn crossed_strings(s1: &Segment, s2: &Segment) -> f64 {
    match Rescaling::of(s1, s2) {
        Rescaling::AsGiven => {}
        Rescaling::OutOfRange => return f64::NAN,
        Rescaling::Scaled(r) => return crossed_strings(&r.segment(s1), &r.segment(s2)),
    }
    let Some(p) = Prepared::new(s1, s2) else {
        return 0.0;
    };
    // S1' = (a1, b1), S2' = (a2, b2) face each other, so a1→b2 and b1→a2 are the
    // uncrossed strings and a1→a2, b1→b2 the crossed ones.
    let (a1, b1, a2, b2) = (p.s1.a, p.s1.b, p.s2.a, p.s2.b);
    let len = crate::geometry::length;
    // |x - p| - |y - p| without cancellation.
    let diff = |x: DVec2, y: DVec2, q: DVec2| {
        let den = len(x - q) + len(y - q);
        if den > 0.0 {
            (x - y).dot(x + y - q * 2.0) / den
        } else {
            0.0
        }
    };
    let sum = if p.s1.length() <= p.s2.length() {
        // (|a1 - a2| - |b1 - a2|) + (|b1 - b2| - |a1 - b2|)
        diff(a1, b1, a2) + diff(b1, a1, b2)
    } else {
        // (|a1 - a2| - |a1 - b2|) + (|b1 - b2| - |b1 - a2|)
        diff(a2, b2, a1) + diff(b2, a2, b1)
    };
    (sum / (2.0 * p.len1)).clamp(0.0, 1.0)
}
