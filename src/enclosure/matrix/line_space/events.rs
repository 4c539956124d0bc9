//! The kinetic ρ-order of the end points over one stretch of θ: sorted once at its
//! start, then every change is a swap of two adjacent ends, found in closed form and
//! applied to the one slab between them.
//!
//! On a stretch [a, b) the ends `lo` below `hi` (`d = hi − lo`) differ in ρ by
//! `d·u(a + t) = d·u(a) cos t + d·v(a) sin t`, which falls through 0 at
//! `tan t = d·u(a) / (−d·v(a))` when `d·v(a) < 0`, and never on the stretch otherwise
//! (it is shorter than π/2). The swaps are queued by that κ = tan t.

use super::points::Geometry;
use super::queue::CalendarQueue;
use super::slabs::{carry, flush, Direction, FlushScratch, Slab};
use crate::geometry::{u, v, DVec2};

/// The sweep of one stretch `[start, end)` of θ.
pub(super) struct Stretch<'g> {
    g: &'g Geometry,
    /// Point at each position of the ρ-order, and position of each point.
    order: Vec<u32>,
    pos: Vec<u32>,
    /// Slab k lies between positions k and k + 1.
    slabs: Vec<Slab>,
    stamp: Vec<u32>,
    queue: CalendarQueue,
    /// `u(a)`, `v(a)` at the stretch's start; κ at its end.
    ua: DVec2,
    va: DVec2,
    kappa_end: f64,
    scratch: FlushScratch,
    /// Swaps followed.
    pub(super) swaps: u64,
}

impl<'g> Stretch<'g> {
    /// The order at `start` and every slab's pieces there.
    pub(super) fn new(g: &'g Geometry, start: f64, end: f64) -> Self {
        let n = g.points.len();
        let (uu, vv) = (u(start), v(start));
        let mut order: Vec<u32> = (0..n as u32).collect();
        // Ends at equal ρ go in the order they take just after `start`.
        let key = |p: u32| {
            let x = g.points[p as usize];
            (x.dot(uu), x.dot(vv))
        };
        order.sort_by(|&a, &b| {
            let (ka, kb) = (key(a), key(b));
            ka.0.total_cmp(&kb.0)
                .then(ka.1.total_cmp(&kb.1))
                .then(a.cmp(&b))
        });
        let mut pos = vec![0u32; n];
        for (i, &p) in order.iter().enumerate() {
            pos[p as usize] = i as u32;
        }
        let mut slabs = vec![Slab::default(); n.saturating_sub(1)];
        let mut active: Vec<u32> = Vec::new();
        for (k, slab) in slabs.iter_mut().enumerate() {
            let p = order[k];
            active.retain(|&c| !g.ends[c as usize].contains(&p));
            for &c in g.incident(p) {
                if pos[g.other(c, p) as usize] as usize > k {
                    active.push(c);
                }
            }
            slab.content.clone_from(&active);
            slab.start(Direction::new(0.0, uu));
        }
        let kappa_end = (end - start).tan();
        // Every pair of ends swaps once in π, and a swap queues about two entries.
        let expected = (n as f64 * n as f64 * (end - start) / std::f64::consts::PI) as usize + n;
        let mut s = Stretch {
            g,
            order,
            pos,
            slabs,
            stamp: vec![0; n],
            queue: CalendarQueue::new(kappa_end, expected),
            ua: uu,
            va: vv,
            kappa_end,
            scratch: FlushScratch::default(),
            swaps: 0,
        };
        for k in 0..n.saturating_sub(1) {
            s.schedule(k, 0.0);
        }
        s
    }

    /// Queue the swap of the ends at k and k + 1, if it comes before the end (at κ
    /// `now` or later: rounding can leave a pair just out of order, which then swaps
    /// now).
    fn schedule(&mut self, k: usize, now: f64) {
        if k + 1 >= self.order.len() {
            return;
        }
        let (lo, hi) = (self.order[k], self.order[k + 1]);
        let d = self.g.points[hi as usize] - self.g.points[lo as usize];
        let dv = d.dot(self.va);
        if dv >= 0.0 {
            return;
        }
        let kappa = d.dot(self.ua) / -dv;
        if kappa < self.kappa_end {
            // `+ 0.0` makes a −0 into +0: the queue orders κ ≥ 0 by its bits.
            let kappa = kappa.max(now) + 0.0;
            self.queue.push((kappa.to_bits(), k as u32, self.stamp[k]));
        }
    }

    /// Follow every swap to the end of the stretch, then give every slab its last
    /// life: the integrals of the stretch land in `sums`.
    pub(super) fn run(mut self, sums: &mut [f64]) -> u64 {
        while let Some((bits, k, stamp)) = self.queue.pop() {
            if stamp != self.stamp[k as usize] {
                continue;
            }
            self.swap(k as usize, f64::from_bits(bits), sums);
        }
        let end = Direction::new(self.kappa_end, self.ua);
        for k in 0..self.slabs.len() {
            let (lo, hi) = (self.order[k], self.order[k + 1]);
            let slab = &mut self.slabs[k];
            if slab.dead == 0 {
                slab.close_period(self.g, end, lo, hi);
                flush(self.g, slab, &mut self.scratch, sums);
            }
        }
        self.swaps
    }

    /// The ends at k and k + 1 swap at `kappa`.
    fn swap(&mut self, k: usize, kappa: f64, sums: &mut [f64]) {
        let g = self.g;
        let theta = Direction::new(kappa, self.ua);
        let (p, q) = (self.order[k], self.order[k + 1]);
        // The neighbours keep their pieces; only the end that bounds them changes. A
        // life known to give nothing needs neither its width nor its flush.
        if k > 0 && self.slabs[k - 1].dead == 0 {
            let lo = self.order[k - 1];
            self.slabs[k - 1].close_period(g, theta, lo, p);
        }
        if k + 2 < self.order.len() && self.slabs[k + 1].dead == 0 {
            let hi = self.order[k + 2];
            self.slabs[k + 1].close_period(g, theta, q, hi);
        }
        let slab = &mut self.slabs[k];
        let verdict = if slab.dead == 0 {
            slab.close_period(g, theta, p, q);
            flush(g, slab, &mut self.scratch, sums)
        } else {
            slab.dead
        };
        slab.start(theta);
        slab.dead = carry(g, verdict, p, q);
        self.order[k] = q;
        self.order[k + 1] = p;
        self.pos[q as usize] = k as u32;
        self.pos[p as usize] = k as u32 + 1;
        // The slab between them now holds what passes over both, the pieces from p
        // (now above) reaching below q, and those from q reaching above p (the piece
        // pq itself among them).
        let pos = &self.pos;
        let content = &mut self.slabs[k].content;
        content.retain(|&c| {
            let e = g.ends[c as usize];
            !e.contains(&p) && !e.contains(&q)
        });
        for &c in g.incident(p) {
            if (pos[g.other(c, p) as usize] as usize) < k {
                content.push(c);
            }
        }
        for &c in g.incident(q) {
            if pos[g.other(c, q) as usize] as usize > k {
                content.push(c);
            }
        }
        self.swaps += 1;
        for j in [k.wrapping_sub(1), k, k + 1] {
            if j < self.stamp.len() {
                self.stamp[j] = self.stamp[j].wrapping_add(1);
            }
        }
        // The pair just swapped does not swap again on the stretch (its d·v(a) is now
        // positive): only its neighbours get new swaps.
        if k > 0 {
            self.schedule(k - 1, kappa);
        }
        self.schedule(k + 1, kappa);
    }
}
