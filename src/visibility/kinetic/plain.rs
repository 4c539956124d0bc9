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

use super::lazy_calendar::LazyCalendar;
use super::local_frame::{key_integral, next_swap_key, KeyDir, LocalFrame};
use super::{SweepStats, RECOMPUTE_EVERY};
use crate::geometry::DVec2;
use crate::visibility::coverage::{Coverage, EndOwner};
use crate::visibility::sort::{sort_in_range, sort_key};

/// One end in the kinetic sorted list.
#[derive(Clone, Copy, Debug)]
pub(in crate::visibility) struct KineticEnd {
    /// Its fixed point; during [`KineticList::integrate_stretch`], in the stretch's
    /// local frame.
    point: DVec2,
    /// Index of its owner in [`KineticList::owners`].
    owner: u32,
}

impl KineticEnd {
    pub(in crate::visibility) fn new(point: DVec2, owner: usize) -> KineticEnd {
        KineticEnd {
            point,
            owner: owner as u32,
        }
    }
}

/// Most ends of a stretch whose inversions are counted to predict its swaps (a
/// deterministic stride sample above it, scaled by the square of the stride): the
/// calendar's size here ([`KineticList::expected_swaps`]), the query's price of the
/// exact sweep in `query/cost.rs`.
pub(crate) const SAMPLED_ENDS: usize = 256;

/// Inversions of `v` (merge sort, O(n log n)).
pub(crate) fn inversions(v: &mut [f64], buf: &mut Vec<f64>) -> u64 {
    let n = v.len();
    if n < 2 {
        return 0;
    }
    let mid = n / 2;
    let mut c = inversions(&mut v[..mid], buf) + inversions(&mut v[mid..], buf);
    buf.clear();
    let (mut i, mut j) = (0, mid);
    while i < mid && j < n {
        if v[j] < v[i] {
            c += (mid - i) as u64;
            buf.push(v[j]);
            j += 1;
        } else {
            buf.push(v[i]);
            i += 1;
        }
    }
    buf.extend_from_slice(&v[i..mid]);
    buf.extend_from_slice(&v[j..n]);
    v.copy_from_slice(buf);
    c
}

/// The buffers of the bucket sort of a stretch's ends, reused.
#[derive(Default)]
struct SortBuffers {
    keys: Vec<u128>,
    spread: Vec<u128>,
    bucket: Vec<u32>,
    starts: Vec<u32>,
}

/// An end of the sorted list, with what it adds to the coverage just after it.
#[derive(Clone, Copy, Debug)]
struct End {
    /// Its fixed point in the stretch's local frame.
    p: DVec2,
    owner: u32,
    /// [`Coverage::delta`] of its owner, as it opens or closes it in the current order.
    block: i32,
    density: f64,
}

/// The kinetic sorted list of ends, with the coverage after each and the pending swaps.
#[derive(Default)]
pub(in crate::visibility) struct KineticList {
    /// What each owner is on the current stretch (an approximated box's density is
    /// that of its τ̄ cell).
    pub(in crate::visibility) owners: Vec<EndOwner>,
    /// The ends of the current stretch, two per owner, in any order before the sweep.
    pub(in crate::visibility) ends: Vec<KineticEnd>,
    /// The ends in ρ-order.
    list: Vec<End>,
    /// The sort's buffers.
    sort: SortBuffers,
    sorted: Vec<KineticEnd>,
    /// The coverage of the gap below end k at index k: `[0]` below every end (outside
    /// both ranges), `[k + 1]` just after end k, `[n]` above every end (outside again),
    /// so that a swap at any position reads its neighbours without a test.
    block: Vec<i32>,
    /// With semi-transparent owners: the density and transmittance of each gap, indexed
    /// as `block`.
    density: Vec<f64>,
    vis: Vec<f64>,
    /// The pending swap of each position k (ends k and k+1).
    heap: LazyCalendar,
    /// The running `(A, B)` is summed afresh once the pieces its local updates added and
    /// removed exceed this (L1, scene units): see [`KineticList::integrate_stretch`].
    drift_cap: f64,
}

impl KineticList {
    /// An empty list whose running `(A, B)` is summed afresh past `drift_cap`.
    pub(in crate::visibility) fn new(drift_cap: f64) -> KineticList {
        KineticList {
            drift_cap,
            ..KineticList::default()
        }
    }

    /// The transmittance of gap `i` (indexed as `block`): without semi-transparent
    /// owners (`DENSE` false) 1 where nothing blocks, else 0, as
    /// [`Coverage::transmittance`] says for a density of 0.
    #[inline(always)]
    fn vis<const DENSE: bool>(&self, i: usize) -> f64 {
        if DENSE {
            self.vis[i]
        } else {
            f64::from(i32::from(self.block[i] == 0))
        }
    }

    /// The coverage of every gap afresh from the ends' deltas, and `(A, B)` from it.
    fn recompute<const DENSE: bool>(&mut self) -> DVec2 {
        // Without densities the counts are integers, exact whatever the updates.
        if DENSE {
            let mut st = Coverage::OUTSIDE;
            for k in 0..self.list.len() {
                let e = &self.list[k];
                st = st.add(Coverage {
                    block: e.block,
                    density: e.density,
                });
                self.block[k + 1] = st.block;
                self.density[k + 1] = st.density;
                self.vis[k + 1] = st.transmittance();
            }
        }
        self.resum::<DENSE>()
    }

    /// `(A, B) = Σ_k V_k (q_{k+1} − q_k)` summed afresh from the current coverage.
    fn resum<const DENSE: bool>(&self) -> DVec2 {
        let mut ab = DVec2::ZERO;
        for k in 0..self.list.len().saturating_sub(1) {
            // d · 0 for a dark gap: a signed zero, which leaves the sum's bits as
            // skipping it would (the sum starts at +0 and never turns −0).
            ab += (self.list[k + 1].p - self.list[k].p) * self.vis::<DENSE>(k + 1);
        }
        ab
    }

    /// Schedule the swap of ends k and k+1, if it comes before `end` (keys, local).
    /// A pair that will not swap before `end` has no event: its old one (of the pair
    /// that was there before) goes.
    #[inline(always)]
    fn schedule(&mut self, k: usize, now: f64, end: f64) {
        let d = self.list[k + 1].p - self.list[k].p;
        match next_swap_key(d, now, end) {
            // Equal keys come out last queued first: the order of the operations is
            // fixed, so the sweep is deterministic (and the plain sweep is indifferent
            // to the order of simultaneous swaps, design §2.3).
            Some(theta) => self.heap.push(k as u32, (theta + 0.0).to_bits()),
            None => self.heap.remove(k as u32),
        }
    }

    /// Move the ends into the local frame of the stretch starting at `a`, sort them
    /// into their order just after `a`, give each the delta of opening or closing its
    /// owner there, and the coverage of every gap. Whether any owner is
    /// semi-transparent.
    fn sort_at(&mut self, a: f64) -> bool {
        // By ρ at a, ties by how fast ρ grows there: the local coordinates. (Sorting at
        // a point inside the stretch instead would apply, on [a, that point], swaps
        // that happen only later: measured 2.5e-11 relative at |S1| = 1e-10, where the
        // first swaps come 5e-11 rad after a.)
        let frame = LocalFrame::at(a);
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for e in self.ends.iter_mut() {
            e.point = frame.local(e.point);
            lo = lo.min(e.point.x);
            hi = hi.max(e.point.x);
        }
        // Integer keys by (ρ, owner) in linear time, then the few runs of equal ρ
        // (ends shared by pieces, ends on a critical direction) by (rate, owner): the
        // order of comparing (ρ, rate, owner), which is total, so the same as any sort
        // of it (the comparison sort was an eighth of band 4000's sweep).
        let ends = &self.ends;
        let keys = &mut self.sort.keys;
        keys.clear();
        keys.extend(
            ends.iter()
                .enumerate()
                .map(|(i, e)| sort_key(e.point.x, e.owner, i)),
        );
        let sb = &mut self.sort;
        sort_in_range(
            &mut sb.keys,
            |i| ends[i].point.x,
            (lo, hi),
            &mut sb.spread,
            &mut sb.bucket,
            &mut sb.starts,
        );
        self.sorted.clear();
        self.sorted.extend(
            self.sort
                .keys
                .iter()
                .map(|&k| self.ends[(k & 0xffff_ffff) as usize]),
        );
        let mut i = 0;
        while i < self.sorted.len() {
            let x = self.sorted[i].point.x.to_bits();
            let mut j = i + 1;
            while j < self.sorted.len() && self.sorted[j].point.x.to_bits() == x {
                j += 1;
            }
            if j - i > 1 {
                self.sorted[i..j].sort_unstable_by(|p, q| {
                    p.point.y.total_cmp(&q.point.y).then(p.owner.cmp(&q.owner))
                });
            }
            i = j;
        }
        std::mem::swap(&mut self.ends, &mut self.sorted);
        let mut seen = vec![false; self.owners.len()];
        self.list.clear();
        for e in self.ends.iter() {
            let opens = !seen[e.owner as usize];
            seen[e.owner as usize] = true;
            let d = Coverage::delta(self.owners[e.owner as usize], opens);
            self.list.push(End {
                p: e.point,
                owner: e.owner,
                block: d.block,
                density: d.density,
            });
        }
        let dense = self
            .owners
            .iter()
            .any(|o| matches!(o, EndOwner::Density(x) if *x != 0.0));
        let n = self.list.len();
        self.block.clear();
        self.block.resize(n + 1, Coverage::OUTSIDE.block);
        let mut b = Coverage::OUTSIDE.block;
        for (k, e) in self.list.iter().enumerate() {
            b += e.block;
            self.block[k + 1] = b;
        }
        if dense {
            self.density.clear();
            self.density.resize(n + 1, 0.0);
            self.vis.clear();
            self.vis.resize(n + 1, 0.0);
        }
        dense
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
        if self.sort_at(a) {
            self.sweep::<true>(a, b, stats)
        } else {
            self.sweep::<false>(a, b, stats)
        }
    }

    /// Swap ends k and k+1 and update `ab` for the three gaps that change; returns
    /// the L1 size of the update, which bounds (over ε) the rounding it left in `ab`.
    ///
    /// With `d = q_{k+1} − q_k` (before the swap) and `V` the visibilities of the
    /// gaps k−1, k (before, after: `V_k`, `V'_k`) and k+1, the gap k−1 grows by `d`,
    /// k+1 by `d` too (its lower end moves back by d), and k turns from `d` into `−d`:
    /// `(A, B)` changes by `d (V_{k−1} + V_{k+1} − V_k − V'_k)`, one update where
    /// taking the three pieces out and putting them back in was six.
    #[inline(always)]
    fn swap<const DENSE: bool>(&mut self, k: usize, ab: &mut DVec2) -> f64 {
        let (e, f) = (self.list[k], self.list[k + 1]);
        let d = f.p - e.p;
        // The four visibilities V_{k−1}, V_{k+1}, V_k, V'_k; without densities as the
        // integers they are (a branch each on which gaps are lit, where the compiler
        // turned 0.0 / 1.0 selects back into jumps).
        let (c, all) = if DENSE {
            let (below, above, old) = (self.vis[k], self.vis[k + 2], self.vis[k + 1]);
            self.exchange::<true>(k, e, f);
            let new = self.vis[k + 1];
            (below + above - old - new, below + above + old + new)
        } else {
            let lit = |b: i32| i32::from(b == 0);
            let (below, above, old) = (
                lit(self.block[k]),
                lit(self.block[k + 2]),
                lit(self.block[k + 1]),
            );
            self.exchange::<false>(k, e, f);
            let new = lit(self.block[k + 1]);
            (
                f64::from(below + above - old - new),
                f64::from(below + above + old + new),
            )
        };
        // Added even when c is 0: d · 0 is a signed zero, and `ab` is never −0 (it
        // starts at +0 and a sum that cancels rounds to +0), so the bits are those of
        // skipping it.
        *ab += d * c;
        (d.x.abs() + d.y.abs()) * all
    }

    /// The ends at k and k+1 trade places (with the coverage of the gap between).
    #[inline(always)]
    fn exchange<const DENSE: bool>(&mut self, k: usize, e: End, f: End) {
        if e.owner == f.owner {
            // An owner's own two ends: the first still opens it, so the deltas stay
            // where they are and the gap between keeps its coverage.
            self.list[k].p = f.p;
            self.list[k + 1].p = e.p;
        } else {
            self.list[k] = f;
            self.list[k + 1] = e;
            self.block[k + 1] = self.block[k] + f.block;
            if DENSE {
                let st = Coverage {
                    block: self.block[k + 1],
                    density: self.density[k] + f.density,
                };
                self.density[k + 1] = st.density;
                self.vis[k + 1] = st.transmittance();
            }
        }
    }

    /// About how many swaps the stretch up to key `end` holds: the inversions between
    /// the order at its start and at its end (two ends swap at most once on a stretch)
    /// among a stride sample of the ends, scaled by the stride squared. It only sizes
    /// the calendar, so a sample is enough.
    fn expected_swaps(&self, end: f64) -> usize {
        let n = self.list.len();
        let stride = n.div_ceil(SAMPLED_ENDS).max(1);
        let e = KeyDir::new(end).e;
        let mut rho: Vec<f64> = self
            .list
            .iter()
            .step_by(stride)
            .map(|x| x.p.dot(e))
            .collect();
        let mut buf = Vec::with_capacity(rho.len());
        let inv = inversions(&mut rho, &mut buf);
        (inv as usize).saturating_mul(stride * stride)
    }

    fn sweep<const DENSE: bool>(&mut self, a: f64, b: f64, stats: &mut SweepStats) -> f64 {
        let n = self.list.len();
        let mut ab = self.recompute::<DENSE>();
        // Keys from here on: tan(θ − a).
        let b = (b - a).tan();
        // Buckets one expected gap between swaps wide, a year of one a position
        // (`calendar.rs`: a swap is queued about as many gaps ahead as there are
        // positions; two a position, or half a gap wide, measured no faster on band
        // 4000 and slower on band 16000, whose buckets then outgrow the cache).
        let gap = b / self.expected_swaps(b).max(1) as f64;
        self.heap.reset_year(gap, n, n);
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
        let mut free = 0usize;
        let mut swaps = 0usize;
        while let Some((key, k)) = self.heap.pop() {
            let (key, k) = (f64::from_bits(key), k as usize);
            // Free (its line crossing nothing opaque but the two ends' own pieces):
            // counted, for the statistics of what an output-sensitive sweep would do.
            let (e, f) = (&self.list[k], &self.list[k + 1]);
            free += usize::from(self.block[k + 1] - e.block.max(0) + f.block.min(0) == 0);
            // (A, B) holds from `at` until it changes: the integral is taken then,
            // over every swap since that left it alone (two thirds of them on band
            // clouds, under opaque cover or outside the beam). The closed form is
            // additive, so this is the same integral with fewer roundings.
            let held = ab;
            drift += self.swap::<DENSE>(k, &mut ab);
            swaps += 1;
            since += 1;
            if since >= recompute_every {
                ab = self.recompute::<DENSE>();
                since = 0;
                drift = 0.0;
            } else if drift > self.drift_cap {
                // The pieces moved in and out of the sum are far larger than the beam
                // (an occluder end crossing the beam of a very short S1: pieces of the
                // distance, a beam of |S1|), so their rounding would outweigh (A, B)
                // once they leave: a semi-transparent occluder in front of |S1| = 1e-30
                // gave F = 1 from a residue of 1e-17. Summed afresh, `(A, B)` carries
                // only the rounding of the pieces now in it.
                ab = self.resum::<DENSE>();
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
                self.schedule(k - 1, key, b);
            }
            if k + 2 < n {
                self.schedule(k + 1, key, b);
            }
        }
        stats.swaps += swaps;
        stats.free_swaps += free;
        total + key_integral(ab, &at, &KeyDir::new(b))
    }
}
