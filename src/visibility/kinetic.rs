//! The kinetic sweep: `∫ m(θ) dθ` over [0, π] exactly (docs/design.md §2.3).
//!
//! Every interval end is a fixed point `q` at `ρ = q·u(θ)`, and an object's coverage is
//! "between its two ends" whatever their order, so the ends are sorted once per stretch
//! of θ where the beam exists and every later change of order is a swap of two adjacent
//! ends, found in closed form and applied as a local update of a sorted list. Between two
//! swaps `m(θ) = A cos θ + B sin θ` with `(A, B) = Σ_k V_k (q_{k+1} - q_k)`, integrated
//! in closed form: exact up to rounding, with no quadrature error to tune. Each stretch
//! works in its own frame (`local_frame`), where events are keyed by `tan` of the angle
//! from the stretch's start and need no trigonometry.

use super::calendar::CalendarQueue;
use super::local_frame::{key_integral, next_swap_key, KeyDir, LocalFrame, STRETCHES};
use super::pieces::{CutBox, RequestPieces};
use crate::geometry::tolerance::MIN_DENSITY;
use crate::geometry::{u, v, DVec2};
use std::f64::consts::PI;

/// Swaps applied as local updates of the running `(A, B)` before it is summed afresh:
/// each update adds and subtracts a few terms, so rounding drifts with their number;
/// a fresh sum is `O(n)`, so every 512 swaps it costs little next to the swaps.
pub(super) const RECOMPUTE_EVERY: u32 = 512;

/// Local updates of `(A, B)` may move pieces of this many beam widths before it is summed
/// afresh (see [`RequestPieces::integrate_kinetic`]): a relative error of about 1e-13.
const DRIFT_BEAMS: f64 = 1024.0;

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

/// What an interval end belongs to.
#[derive(Clone, Copy, Debug)]
enum EndOwner {
    /// The ρ-range of S1' (resp. S2'): inside both is the beam.
    S1,
    S2,
    /// An exact piece of density d (∞: opaque).
    Piece(f64),
    /// An approximated box (its density is per τ̄ cell).
    Box(u32),
}

/// One end in the kinetic sorted list.
#[derive(Clone, Copy, Debug)]
struct KineticEnd {
    /// Its fixed point; during [`KineticList::integrate_stretch`], in the stretch's
    /// local frame.
    point: DVec2,
    /// Index of its owner.
    owner: u32,
    /// The first of its owner's two ends in the current order: it opens the owner.
    opens: bool,
}

impl KineticEnd {
    fn new(point: DVec2, owner: usize) -> KineticEnd {
        KineticEnd {
            point,
            owner: owner as u32,
            opens: false,
        }
    }
}

/// What covers the stretch of line just after an end.
#[derive(Clone, Copy, Debug, Default)]
struct Coverage {
    in1: i32,
    in2: i32,
    opaque: i32,
    density: f64,
}

impl Coverage {
    /// The transmittance there: 0 outside the beam or under an opaque interval.
    fn visibility(&self) -> f64 {
        if self.in1 <= 0 || self.in2 <= 0 || self.opaque > 0 {
            0.0
        } else if self.density > MIN_DENSITY {
            (-self.density).exp()
        } else {
            1.0
        }
    }
}

/// Counters of one kinetic sweep.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub(crate) struct KineticStats {
    /// Stretches of θ started with a fresh sort (beam panels, τ̄ cells).
    pub(crate) panels: usize,
    /// Swaps of adjacent ends followed.
    pub(crate) swaps: usize,
    /// Of those, the swaps whose line is free: inside the beam and crossing no opaque
    /// piece but the two ends' own. Only these can change `(A, B)` (the others happen
    /// under an opaque piece that covers both ends' neighbourhoods, or outside the beam).
    pub(crate) free_swaps: usize,
    /// Times `(A, B)` was summed afresh because the pieces moved through it passed the
    /// drift cap (a few per stretch; a cap of 0 would make it one per swap, O(n) each).
    pub(crate) resums: usize,
}

/// The kinetic sorted list of ends, with the coverage after each and the pending swaps.
#[derive(Default)]
struct KineticList {
    owners: Vec<EndOwner>,
    /// Density of each box on the current stretch (its τ̄ cell).
    box_density: Vec<f64>,
    ends: Vec<KineticEnd>,
    coverage: Vec<Coverage>,
    /// `coverage[k].visibility()`, kept with it.
    vis: Vec<f64>,
    /// The pending swap of each position k (ends k and k+1).
    heap: CalendarQueue,
    /// The running `(A, B)` is summed afresh once the pieces its local updates added and
    /// removed exceed this (L1, scene units): see [`KineticList::swap`].
    drift_cap: f64,
}

impl KineticList {
    fn apply(&self, mut s: Coverage, e: &KineticEnd) -> Coverage {
        let d = if e.opens { 1 } else { -1 };
        match self.owners[e.owner as usize] {
            EndOwner::S1 => s.in1 += d,
            EndOwner::S2 => s.in2 += d,
            EndOwner::Piece(x) if x == f64::INFINITY => s.opaque += d,
            EndOwner::Piece(x) => s.density += d as f64 * x,
            EndOwner::Box(b) => {
                let x = self.box_density[b as usize];
                if x == f64::INFINITY {
                    s.opaque += d
                } else {
                    s.density += d as f64 * x
                }
            }
        }
        s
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
        let mut st = Coverage::default();
        for k in 0..self.ends.len() {
            st = self.apply(st, &self.ends[k]);
            self.coverage[k] = st;
            self.vis[k] = st.visibility();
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
        let mut c = self.coverage[k];
        let mut on = [false; 2]; // an end of S1', of S2'
        for (x, covers) in [(e, e.opens), (f, !f.opens)] {
            let covers = i32::from(covers);
            match self.owners[x.owner as usize] {
                EndOwner::S1 => {
                    on[0] = true;
                    c.in1 -= covers;
                }
                EndOwner::S2 => {
                    on[1] = true;
                    c.in2 -= covers;
                }
                EndOwner::Piece(d) if d == f64::INFINITY => c.opaque -= covers,
                EndOwner::Box(b) if self.box_density[b as usize] == f64::INFINITY => {
                    c.opaque -= covers
                }
                _ => {}
            }
        }
        c.opaque == 0 && (c.in1 > 0 || on[0]) && (c.in2 > 0 || on[1])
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
                Coverage::default()
            } else {
                self.coverage[k - 1]
            };
            self.coverage[k] = self.apply(before, &self.ends[k]);
            self.vis[k] = self.coverage[k].visibility();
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
    fn integrate_stretch(&mut self, a: f64, b: f64, stats: &mut KineticStats) -> f64 {
        stats.panels += 1;
        self.sort_at(a);
        let n = self.ends.len();
        self.coverage.clear();
        self.coverage.resize(n, Coverage::default());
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

/// Where stretches are cut besides the beam panels: π/2 (where a box's extreme corners
/// change) and, with boxes, the edges of the τ̄ cells of the nearest-sample convention.
fn box_cuts(boxes: &[CutBox]) -> Vec<f64> {
    let mut cuts: Vec<f64> = vec![0.5 * PI];
    let mut ns: Vec<usize> = boxes.iter().map(|b| b.tau_bar.len()).collect();
    ns.sort_unstable();
    ns.dedup();
    for n in ns {
        for i in 0..n {
            cuts.push((i as f64 + 0.5) * PI / n as f64);
        }
    }
    cuts
}

impl RequestPieces {
    /// `∫ m(θ) dθ` over [0, π] exactly, by the kinetic sweep over the fixed ends of the
    /// pieces (all if `None`) and of the boxes (τ̄ of the nearest table sample, as
    /// [`CutBox::nearest`] says; boxes must lie in front of both S1's and S2's lines).
    ///
    /// The order is sorted once per stretch where the beam exists (and per τ̄ cell when
    /// there are boxes, whose extreme corners change at π/2), and every swap after that
    /// is one local update.
    pub(crate) fn integrate_kinetic(
        &self,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
    ) -> (f64, KineticStats) {
        self.integrate_kinetic_in(pieces, boxes, None)
    }

    /// [`RequestPieces::integrate_kinetic`] over the θ-windows `windows` only (sorted,
    /// disjoint): their edges cut the sweep's stretches, and a stretch is swept when
    /// its middle lies in a window.
    pub(crate) fn integrate_kinetic_over(
        &self,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
        windows: &[(f64, f64)],
    ) -> f64 {
        self.integrate_kinetic_in(pieces, boxes, Some(windows)).0
    }

    fn integrate_kinetic_in(
        &self,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
        windows: Option<&[(f64, f64)]>,
    ) -> (f64, KineticStats) {
        let mut list = KineticList {
            owners: vec![EndOwner::S1, EndOwner::S2],
            box_density: vec![0.0; boxes.len()],
            drift_cap: self.drift_cap(),
            ..KineticList::default()
        };
        let all: Vec<u32> = match pieces {
            Some(p) => p.to_vec(),
            None => (0..self.pieces.len() as u32).collect(),
        };
        let mut base: Vec<KineticEnd> = Vec::with_capacity(4 + 2 * all.len());
        for (i, o) in [(0usize, 0usize), (1, 0), (2, 1), (3, 1)] {
            base.push(KineticEnd::new(self.points[i], o));
        }
        for &k in &all {
            let p = self.pieces[k as usize];
            let o = list.owners.len();
            list.owners.push(EndOwner::Piece(p.density));
            base.push(KineticEnd::new(self.points[p.start as usize], o));
            base.push(KineticEnd::new(self.points[p.end as usize], o));
        }
        let first_box = list.owners.len();
        for b in 0..boxes.len() {
            list.owners.push(EndOwner::Box(b as u32));
        }
        let cuts = box_cuts(boxes);
        let mut stats = KineticStats::default();
        let mut total = 0.0;
        for (pa, pb) in self.beam_panels() {
            let mut edges = vec![pa, pb];
            edges.extend(cuts.iter().copied().filter(|&c| c > pa && c < pb));
            // Short stretches, each with only the pieces that can meet the beam in it:
            // a swap of two ends outside the beam changes nothing but costs as much
            // (measured: band 4000, 1.24M swaps in one stretch, 16 stretches fewer).
            for k in 1..STRETCHES {
                edges.push(pa + (pb - pa) * k as f64 / STRETCHES as f64);
            }
            for &(wa, wb) in windows.unwrap_or(&[]) {
                edges.extend([wa, wb].into_iter().filter(|&c| c > pa && c < pb));
            }
            edges.sort_by(|x, y| x.total_cmp(y));
            edges.dedup();
            for w in edges.windows(2) {
                let (a, b) = (w[0], w[1]);
                if !(b > a) || windows.is_some_and(|ws| !in_windows(ws, 0.5 * (a + b))) {
                    continue;
                }
                list.ends = ends_in_stretch(&base, a, b);
                let mid = 0.5 * (a + b);
                let umid = u(mid);
                for (bi, bx) in boxes.iter().enumerate() {
                    let t = bx.tau_at(mid);
                    list.box_density[bi] = if t >= 1.0 {
                        0.0
                    } else if t > 0.0 {
                        -t.ln()
                    } else {
                        f64::INFINITY
                    };
                    let (lc, hc) = bx.extreme_corners(umid);
                    list.ends.push(KineticEnd::new(lc, first_box + bi));
                    list.ends.push(KineticEnd::new(hc, first_box + bi));
                }
                total += list.integrate_stretch(a, b, &mut stats);
            }
        }
        (total, stats)
    }
}

impl RequestPieces {
    /// How far (L1, scene units) the pieces moved in and out of `(A, B)` may add up
    /// before it is summed afresh. The beam is at most as wide as the shorter of S1'
    /// and S2': DRIFT_BEAMS times that keeps the rounding below DRIFT_BEAMS ε of the
    /// beam. Every kinetic list of a request must use it (a zero cap re-sums after
    /// every swap: exact, but O(n) a swap).
    fn drift_cap(&self) -> f64 {
        let beam = (self.points[1] - self.points[0])
            .length()
            .min((self.points[3] - self.points[2]).length());
        DRIFT_BEAMS * beam
    }

    /// `∫_a^b m dθ` over S1', S2' and the pieces `ids` by the plain kinetic sweep, on
    /// one stretch of a beam panel: the visible sweep's choice where little is hidden.
    pub(super) fn kinetic_stretch(
        &self,
        ids: &[u32],
        a: f64,
        b: f64,
        stats: &mut KineticStats,
    ) -> f64 {
        let mut list = KineticList {
            owners: vec![EndOwner::S1, EndOwner::S2],
            drift_cap: self.drift_cap(),
            ..KineticList::default()
        };
        list.ends.reserve(4 + 2 * ids.len());
        for (i, o) in [(0usize, 0usize), (1, 0), (2, 1), (3, 1)] {
            list.ends.push(KineticEnd::new(self.points[i], o));
        }
        for &k in ids {
            let p = self.pieces[k as usize];
            let o = list.owners.len();
            list.owners.push(EndOwner::Piece(p.density));
            list.ends
                .push(KineticEnd::new(self.points[p.start as usize], o));
            list.ends
                .push(KineticEnd::new(self.points[p.end as usize], o));
        }
        list.integrate_stretch(a, b, stats)
    }
}

/// Does θ lie in one of the sorted, disjoint `windows`?
pub(super) fn in_windows(windows: &[(f64, f64)], theta: f64) -> bool {
    let j = windows.partition_point(|w| w.1 <= theta);
    windows.get(j).is_some_and(|w| w.0 <= theta)
}

/// The ends of S1' and S2' (the first four of `base`) and of the pieces (pairs after
/// them) whose ρ-range over [a, b] can meet the beam's widest extent there.
fn ends_in_stretch(base: &[KineticEnd], a: f64, b: f64) -> Vec<KineticEnd> {
    let (ua, ub, va, vb) = (u(a), u(b), v(a), v(b));
    let r = |q: DVec2| range_over(q, ua, ub, va, vb);
    let (r0, r1, r2, r3) = (
        r(base[0].point),
        r(base[1].point),
        r(base[2].point),
        r(base[3].point),
    );
    let outer_lo = r0.0.min(r1.0).max(r2.0.min(r3.0));
    let outer_hi = r0.1.max(r1.1).min(r2.1.max(r3.1));
    let mut ends: Vec<KineticEnd> = base[..4].to_vec();
    for pair in base[4..].chunks_exact(2) {
        let (x, y) = (r(pair[0].point), r(pair[1].point));
        if x.0.min(y.0) <= outer_hi && x.1.max(y.1) >= outer_lo {
            ends.extend_from_slice(pair);
        }
    }
    ends
}
