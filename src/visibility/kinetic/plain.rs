//! The plain kinetic sweep of one stretch of θ: `∫_a^b m(θ) dθ` exactly
//! (docs/design.md §2.3).
//!
//! Every interval end is a fixed point `q` at `ρ = q·u(θ)`, and an object's coverage is
//! "between its two ends" whatever their order, so the ends are sorted once at the
//! stretch's start and every later change of order is a swap of two adjacent ends,
//! found in closed form and applied as a local update of a sorted list. Between two
//! swaps `m(θ) = A cos θ + B sin θ` with `(A, B) = Σ_k V_k (q_{k+1} - q_k)`, integrated
//! in closed form: exact up to rounding, with no quadrature error to tune. The stretch
//! works in its own frame (`local_frame`), where events are keyed by `tan` of the angle
//! from the stretch's start and need no trigonometry.

use super::calendar::CalendarQueue;
use super::local_frame::{key_integral, next_swap_key, KeyDir, LocalFrame};
use super::{SweepStats, RECOMPUTE_EVERY};
use crate::geometry::DVec2;
use crate::visibility::coverage::{Coverage, EndOwner};

/// One end in the kinetic sorted list.
#[derive(Clone, Copy, Debug)]
pub(in crate::visibility) struct KineticEnd {
    /// Its fixed point; during [`KineticList::integrate_stretch`], in the stretch's
    /// local frame.
    point: DVec2,
    /// Index of its owner in [`KineticList::owners`].
    owner: u32,
    /// The first of its owner's two ends in the current order: it opens the owner.
    opens: bool,
}

impl KineticEnd {
    pub(in crate::visibility) fn new(point: DVec2, owner: usize) -> KineticEnd {
        KineticEnd {
            point,
            owner: owner as u32,
            opens: false,
        }
    }
}

/// The kinetic sorted list of ends, with the coverage after each and the pending swaps.
#[derive(Default)]
pub(in crate::visibility) struct KineticList {
    /// What each owner is on the current stretch (an approximated box's density is
    /// that of its τ̄ cell).
    pub(in crate::visibility) owners: Vec<EndOwner>,
    /// The ends of the current stretch, two per owner, in any order before the sweep.
    pub(in crate::visibility) ends: Vec<KineticEnd>,
    coverage: Vec<Coverage>,
    /// `coverage[k].transmittance()`, kept with it.
    vis: Vec<f64>,
    /// The pending swap of each position k (ends k and k+1).
    heap: CalendarQueue,
    /// The running `(A, B)` is summed afresh once the pieces its local updates added and
    /// removed exceed this (L1, scene units): see [`KineticList::swap`].
    drift_cap: f64,
}

impl KineticList {
    /// An empty list whose running `(A, B)` is summed afresh past `drift_cap` (see
    /// [`KineticList::swap`]).
    pub(in crate::visibility) fn new(drift_cap: f64) -> KineticList {
        KineticList {
            drift_cap,
            ..KineticList::default()
        }
    }

    #[inline]
    fn apply(&self, s: Coverage, e: &KineticEnd) -> Coverage {
        s.add(Coverage::delta(self.owners[e.owner as usize], e.opens))
    }

    /// `(q_{k+1} - q_k) V_k`: the share of the stretch from end k to end k+1 in (A, B).
    fn piece(&self, k: usize) -> DVec2 {
        let w = self.vis[k];
        if w == 0.0 {
            DVec2::ZERO
        } else {
            (self.ends[k + 1].point - self.ends[k].point) * w
        }
    }

    fn recompute(&mut self) -> DVec2 {
        let mut st = Coverage::OUTSIDE;
        for k in 0..self.ends.len() {
            st = self.apply(st, &self.ends[k]);
            self.coverage[k] = st;
            self.vis[k] = st.transmittance();
        }
        self.resum()
    }

    /// `(A, B)` summed afresh from the current coverage.
    fn resum(&self) -> DVec2 {
        let mut ab = DVec2::ZERO;
        for k in 0..self.ends.len().saturating_sub(1) {
            ab += self.piece(k);
        }
        ab
    }

    /// Schedule the swap of ends k and k+1, if it comes before `end` (keys, local).
    /// A pair that will not swap before `end` has no event: its old one (of the pair
    /// that was there before) goes.
    fn schedule(&mut self, k: usize, now: f64, end: f64) {
        let d = self.ends[k + 1].point - self.ends[k].point;
        match next_swap_key(d, now, end) {
            // Equal keys come out last queued first: the order of the operations is
            // fixed, so the sweep is deterministic (and the plain sweep is indifferent
            // to the order of simultaneous swaps, design §2.3).
            Some(theta) => self.heap.push(k as u32, (theta + 0.0).to_bits()),
            None => self.heap.remove(k as u32),
        }
    }

    /// Move the ends into the local frame of the stretch starting at `a`, sort them
    /// into their order just after `a` and mark which end opens its owner.
    fn sort_at(&mut self, a: f64) {
        // By ρ at a, ties by how fast ρ grows there: the local coordinates. (Sorting at
        // a point inside the stretch instead would apply, on [a, that point], swaps
        // that happen only later: measured 2.5e-11 relative at |S1| = 1e-10, where the
        // first swaps come 5e-11 rad after a.)
        let frame = LocalFrame::at(a);
        for e in self.ends.iter_mut() {
            e.point = frame.local(e.point);
        }
        self.ends.sort_unstable_by(|x, y| {
            x.point
                .x
                .total_cmp(&y.point.x)
                .then(x.point.y.total_cmp(&y.point.y))
                .then(x.owner.cmp(&y.owner))
        });
        let mut seen = vec![false; self.owners.len()];
        for e in self.ends.iter_mut() {
            e.opens = !seen[e.owner as usize];
            seen[e.owner as usize] = true;
        }
    }

    /// Is the line through ends k and k+1 (about to swap) free: inside the beam, and
    /// crossing no opaque piece but theirs?
    fn is_free(&self, k: usize) -> bool {
        let (e, f) = (self.ends[k], self.ends[k + 1]);
        let delta = |x: KineticEnd| Coverage::delta(self.owners[x.owner as usize], x.opens);
        self.coverage[k].is_free_between(delta(e), delta(f))
    }

    /// Swap ends k and k+1 and update `ab` for the three stretches that change; returns
    /// the L1 size of the update, which bounds (over ε) the rounding it left in `ab`.
    ///
    /// With `d = q_{k+1} − q_k` (before the swap) and `V` the visibilities of the
    /// stretches k−1, k (before, after: `V_k`, `V'_k`) and k+1, the stretch k−1 grows by
    /// `d`, k+1 by `d` too (its lower end moves back by d), and k turns from `d` into
    /// `−d`: `(A, B)` changes by `d (V_{k−1} + V_{k+1} − V_k − V'_k)`, one update where
    /// taking the three pieces out and putting them back in was six.
    fn swap(&mut self, k: usize, ab: &mut DVec2) -> f64 {
        let n = self.ends.len();
        let d = self.ends[k + 1].point - self.ends[k].point;
        let below = if k > 0 { self.vis[k - 1] } else { 0.0 };
        let above = if k + 2 < n { self.vis[k + 1] } else { 0.0 };
        let old = self.vis[k];
        self.ends.swap(k, k + 1);
        if self.ends[k].owner == self.ends[k + 1].owner {
            // An owner's own two ends: the first still opens it.
            self.ends[k].opens = true;
            self.ends[k + 1].opens = false;
        } else {
            let before = if k == 0 {
                Coverage::OUTSIDE
            } else {
                self.coverage[k - 1]
            };
            self.coverage[k] = self.apply(before, &self.ends[k]);
            self.vis[k] = self.coverage[k].transmittance();
        }
        let new = self.vis[k];
        let c = below + above - old - new;
        if c != 0.0 {
            *ab += d * c;
        }
        (d.x.abs() + d.y.abs()) * (below + above + old + new)
    }

    /// `∫_a^b m dθ` for the current ends (global coordinates; `b − a` < π/2), following
    /// every swap.
    pub(in crate::visibility) fn integrate_stretch(
        &mut self,
        a: f64,
        b: f64,
        stats: &mut SweepStats,
    ) -> f64 {
        stats.stretches += 1;
        self.sort_at(a);
        let n = self.ends.len();
        self.coverage.clear();
        self.coverage.resize(n, Coverage::OUTSIDE);
        self.vis.clear();
        self.vis.resize(n, 0.0);
        let mut ab = self.recompute();
        // Keys from here on: tan(θ − a).
        let b = (b - a).tan();
        // One bucket per end: a stretch of band 4000 follows about 3 swaps per end, and
        // at one bucket per 8 ends a bucket held 24 on average and more where they
        // crowd, each pushed into a sorted vector and sorted again (one bucket per end:
        // 62-68 -> 60-62 ms, five alternating pairs; same order, so the same bits).
        self.heap = CalendarQueue::new(b, 8 * n, n);
        for k in 0..n - 1 {
            self.schedule(k, 0.0, b);
        }
        let mut total = 0.0;
        let mut at = KeyDir::new(0.0);
        let mut since = 0u32;
        let mut drift = 0.0;
        // Summed afresh after as many swaps as there are ends (at least
        // RECOMPUTE_EVERY), as the visible sweep does: O(1) a swap, where every 512 was
        // 11% of band 4000's (8000 ends a stretch). The drift cap still bounds the
        // rounding of large pieces.
        let recompute_every = RECOMPUTE_EVERY.max(n as u32);
        while let Some((key, k)) = self.heap.pop() {
            let (key, k) = (f64::from_bits(key), k as usize);
            let now = key;
            if self.is_free(k) {
                stats.free_swaps += 1;
            }
            // (A, B) holds from `at` until it changes: the integral is taken then,
            // over every swap since that left it alone (two thirds of them on band
            // clouds, under opaque cover or outside the beam). The closed form is
            // additive, so this is the same integral with fewer roundings.
            let held = ab;
            drift += self.swap(k, &mut ab);
            stats.swaps += 1;
            since += 1;
            if since >= recompute_every {
                ab = self.recompute();
                since = 0;
                drift = 0.0;
            } else if drift > self.drift_cap {
                // The pieces moved in and out of the sum are far larger than the beam
                // (an occluder end crossing the beam of a very short S1: pieces of the
                // distance, a beam of |S1|), so their rounding would outweigh (A, B)
                // once they leave: a semi-transparent occluder in front of |S1| = 1e-30
                // gave F = 1 from a residue of 1e-17. Summed afresh, `(A, B)` carries
                // only the rounding of the pieces now in it.
                ab = self.resum();
                drift = 0.0;
                stats.resums += 1;
            }
            if ab != held {
                let next = KeyDir::new(key);
                total += key_integral(held, &at, &next);
                at = next;
            }
            // The swapped pair is now in order (its event is gone with the pop); its
            // neighbours have new partners.
            if k > 0 {
                self.schedule(k - 1, now, b);
            }
            if k + 2 < n {
                self.schedule(k + 1, now, b);
            }
        }
        total + key_integral(ab, &at, &KeyDir::new(b))
    }
}
