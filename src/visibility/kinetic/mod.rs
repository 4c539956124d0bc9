//! The kinetic toolkit (docs/design.md §2.3, §5.3): a stretch's local frame in which
//! swaps are keyed by `tan` of the angle ([`LocalFrame`], [`KeyDir`],
//! [`key_integral`]), the calendars of pending swaps ([`CalendarQueue`], and the lazy
//! one of the pair sweep, `lazy_calendar`), and the plain kinetic sweep of one stretch
//! built on them (`plain`). The line-space matrix sweep
//! (`enclosure::matrix::line_space`) takes the frame and [`CalendarQueue`].

mod calendar;
mod lazy_calendar;
mod local_frame;
mod plain;
#[cfg(test)]
mod queue_check;

pub(crate) use calendar::CalendarQueue;
pub(super) use local_frame::next_swap_key;
pub(crate) use local_frame::{key_integral, KeyDir, LocalFrame};
pub(crate) use plain::{inversions, SAMPLED_ENDS};
pub(super) use plain::{KineticEnd, KineticList};

use crate::geometry::DVec2;

/// Stretches each beam panel of one request is cut into (the pair sweep; the matrix
/// sweep cuts all of [0, π] into its own, fixed number of stretches): each starts from
/// a fresh sort and holds only the pieces that can meet the beam in it (a swap of two
/// ends outside the beam changes nothing but costs as much). The cost model
/// (`query::cost`) prices the sweep by the same stretches.
pub(crate) const STRETCHES_PER_PANEL: usize = 16;

/// Swaps applied as local updates of the running `(A, B)` before it is summed afresh
/// (at least; the sweeps use the larger of this and the ends of the stretch): each
/// update adds and subtracts a few terms, so rounding drifts with their number, and a
/// fresh sum is `O(n)`.
pub(super) const RECOMPUTE_EVERY: u32 = 512;

/// Counters of one exact sweep (plain stretches and stretches with hidden ends).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct SweepStats {
    /// Stretches of θ started with a fresh sort (beam panels cut in
    /// [`STRETCHES_PER_PANEL`], at π/2, at τ̄ cells, at window edges).
    pub(crate) stretches: usize,
    /// Swaps of adjacent ends followed (of live ends, where ends are hidden).
    pub(crate) swaps: usize,
    /// Of those, the swaps whose line is free: inside the beam and crossing no opaque
    /// piece but the two ends' own. Only these can change `(A, B)` (the others happen
    /// under an opaque piece that covers both ends' neighbourhoods, or outside the beam).
    pub(crate) free_swaps: usize,
    /// Times the plain sweep summed `(A, B)` afresh because the pieces moved through it
    /// passed the drift cap (a few per stretch; a cap of 0 would make it one per swap).
    pub(crate) resums: usize,
    /// Ends in the stretches (summed over stretches), for scale.
    pub(crate) ends: usize,
    /// Ends hidden inside an opaque piece (at a stretch's start or after a swap).
    pub(crate) buried: usize,
    /// Hidden ends that came out next to a live end of their burier.
    pub(crate) emerged: usize,
    /// Hidden ends moved to another burier.
    pub(crate) reburied: usize,
    /// Edge-on turns of pieces with both ends hidden.
    pub(crate) flips: usize,
    /// Stretches swept with ends hidden (the others were swept plainly).
    pub(crate) hiding_stretches: usize,
    /// Stretches whose hiding broke an invariant and were integrated again plainly.
    pub(crate) fallbacks: usize,
}

impl SweepStats {
    /// Events besides swaps: hidden ends buried, coming out or moving, edge-on turns.
    pub(crate) fn hidden_events(&self) -> usize {
        self.buried + self.emerged + self.reburied + self.flips
    }

    /// Add another stretch's counters.
    pub(crate) fn add(&mut self, o: &SweepStats) {
        self.stretches += o.stretches;
        self.swaps += o.swaps;
        self.free_swaps += o.free_swaps;
        self.resums += o.resums;
        self.ends += o.ends;
        self.buried += o.buried;
        self.emerged += o.emerged;
        self.reburied += o.reburied;
        self.flips += o.flips;
        self.hiding_stretches += o.hiding_stretches;
        self.fallbacks += o.fallbacks;
    }
}

/// The range of `q·u(θ)` over [a, b] (b − a < π), from its values and slopes at the ends.
pub(super) fn range_over(q: DVec2, ua: DVec2, ub: DVec2, va: DVec2, vb: DVec2) -> (f64, f64) {
    let (ra, rb) = (q.dot(ua), q.dot(ub));
    let (da, db) = (q.dot(va), q.dot(vb));
    let (lo, hi) = (ra.min(rb), ra.max(rb));
    if da > 0.0 && db < 0.0 {
        (lo, q.length())
    } else if da < 0.0 && db > 0.0 {
        (-q.length(), hi)
    } else {
        (lo, hi)
    }
}
