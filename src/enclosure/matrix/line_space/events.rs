//! The kinetic ρ-order of the end points over one stretch of θ: sorted once at its
//! start, then every change is a swap of two adjacent ends, found in closed form and
//! applied to the one slab between them.
//!
//! On a stretch [a, b) the ends `lo` below `hi` (`d = hi − lo`) differ in ρ by
//! `d·u(a + t) = d·u(a) cos t + d·v(a) sin t`, which falls through 0 at
//! `tan t = d·u(a) / (−d·v(a))` when `d·v(a) < 0`, and never on the stretch otherwise
//! (it is shorter than π/2). The swaps are queued by that κ = tan t.

use super::points::Geometry;
use super::slabs::{carry, flush, FlushScratch, Slab};
use crate::geometry::DVec2;
use crate::visibility::kinetic::{CalendarQueue, KeyDir, LocalFrame};

/// The sweep of one stretch `[start, end)` of θ.
pub(super) struct Stretch<'g> {
    g: &'g Geometry,
    /// Point at each position of the ρ-order, and position of each point.
    order: Vec<u32>,
    pos: Vec<u32>,
    /// The point at each position, kept in the order's order (a swap's neighbours are
    /// adjacent in memory), in the scene's coordinates: two ends' difference is taken
    /// there and then turned into the stretch's frame, so that it keeps the digits of
    /// their distance, not of their coordinates (a sky box 1e7 tall around a unit array,
    /// a surface 1e-17 long).
    at: Vec<DVec2>,
    /// Slab k lies between positions k and k + 1.
    slabs: Vec<Slab>,
    /// The pending swap of each position k (ends k and k + 1), at most one.
    queue: CalendarQueue,
    /// The frame of the stretch's start; κ at its end.
    frame: LocalFrame,
    kappa_end: f64,
    scratch: FlushScratch,
    /// Swaps followed.
    pub(super) swaps: u64,
}

impl<'g> Stretch<'g> {
    /// The order at `start` and every slab's pieces there.
    pub(super) fn new(g: &'g Geometry, start: f64, end: f64) -> Self {
        let n = g.points.len();
        let frame = LocalFrame::at(start);
        let local: Vec<DVec2> = g.points.iter().map(|&x| frame.local(x)).collect();
        let mut order: Vec<u32> = (0..n as u32).collect();
        // Ends at equal ρ go in the order they take just after `start`.
        order.sort_by(|&a, &b| {
            let (ka, kb) = (local[a as usize], local[b as usize]);
            ka.x.total_cmp(&kb.x)
                .then(ka.y.total_cmp(&kb.y))
                .then(a.cmp(&b))
        });
        drop(local);
        // The projections round at the coordinates' scale: ends closer than that (the two
        // ends of a very short surface) are put in order by their difference.
        let before = |a: u32, b: u32| {
            let d = frame.local(g.points[b as usize] - g.points[a as usize]);
            d.x > 0.0 || (d.x == 0.0 && (d.y > 0.0 || (d.y == 0.0 && a < b)))
        };
        for i in 1..n {
            let mut j = i;
            while j > 0 && before(order[j], order[j - 1]) {
                order.swap(j, j - 1);
                j -= 1;
            }
        }
        let at: Vec<DVec2> = order.iter().map(|&p| g.points[p as usize]).collect();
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
            slab.content.set(&active);
            slab.start(KeyDir::new(0.0));
        }
        let kappa_end = (end - start).tan();
        // Every pair of ends swaps once in π.
        let expected = (n as f64 * n as f64 * (end - start) / std::f64::consts::PI) as usize + n;
        let mut s = Stretch {
            g,
            order,
            pos,
            at,
            slabs,
            queue: CalendarQueue::new(kappa_end, expected, n),
            frame,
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
        let d = self.frame.local(self.at[k + 1] - self.at[k]);
        if d.y < 0.0 {
            let kappa = d.x / -d.y;
            if kappa < self.kappa_end {
                // `+ 0.0` makes a −0 into +0: the queue orders κ ≥ 0 by its bits.
                let kappa = kappa.max(now) + 0.0;
                self.queue.push(k as u32, kappa.to_bits());
                return;
            }
        }
        // The pair there now does not swap on the stretch: the old pair's swap goes.
        self.queue.remove(k as u32);
    }

    /// Follow every swap to the end of the stretch, then give every slab its last
    /// life: the integrals of the stretch land in `sums`.
    /// `tick(n)` hears every few thousand swaps how many were followed since.
    pub(super) fn run(mut self, sums: &mut [f64], tick: &dyn Fn(u64)) -> u64 {
        let mut reported = 0;
        while let Some((bits, k)) = self.queue.pop() {
            self.swap(k as usize, f64::from_bits(bits), sums);
            if self.swaps - reported == super::REPORT_EVERY {
                tick(super::REPORT_EVERY);
                reported = self.swaps;
            }
        }
        tick(self.swaps - reported);
        let end = KeyDir::new(self.kappa_end);
        for k in 0..self.slabs.len() {
            let (lo, hi) = (self.order[k], self.order[k + 1]);
            let slab = &mut self.slabs[k];
            if slab.dead == 0 {
                slab.close_period(end, self.frame.local(self.at[k + 1] - self.at[k]), lo, hi);
                flush(self.g, &self.frame, slab, &mut self.scratch, sums);
            }
        }
        self.swaps
    }

    /// The ends at k and k + 1 swap at `kappa`.
    fn swap(&mut self, k: usize, kappa: f64, sums: &mut [f64]) {
        let g = self.g;
        let theta = KeyDir::new(kappa);
        let (p, q) = (self.order[k], self.order[k + 1]);
        let (ap, aq) = (self.at[k], self.at[k + 1]);
        // The neighbours keep their pieces; only the end that bounds them changes. A
        // life known to give nothing needs neither its width nor its flush.
        let frame = self.frame;
        if k > 0 && self.slabs[k - 1].dead == 0 {
            let lo = self.order[k - 1];
            let d = frame.local(ap - self.at[k - 1]);
            self.slabs[k - 1].close_period(theta, d, lo, p);
        }
        if k + 2 < self.order.len() && self.slabs[k + 1].dead == 0 {
            let hi = self.order[k + 2];
            let d = frame.local(self.at[k + 2] - aq);
            self.slabs[k + 1].close_period(theta, d, q, hi);
        }
        let slab = &mut self.slabs[k];
        let verdict = if slab.dead == 0 {
            slab.close_period(theta, frame.local(aq - ap), p, q);
            flush(g, &self.frame, slab, &mut self.scratch, sums)
        } else {
            slab.dead
        };
        slab.start(theta);
        slab.dead = carry(g, verdict, p, q);
        self.order.swap(k, k + 1);
        self.at.swap(k, k + 1);
        self.pos[q as usize] = k as u32;
        self.pos[p as usize] = k as u32 + 1;
        // The slab between them now holds what passes over both, the pieces from p
        // (now above) reaching below q, and those from q reaching above p (the piece
        // pq itself among them).
        let pos = &self.pos;
        let content = &mut self.slabs[k].content;
        content.retain(|c| {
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
        // The pair just swapped does not swap again on the stretch (its d·v(a) is now
        // positive): only its neighbours get new swaps.
        if k > 0 {
            self.schedule(k - 1, kappa);
        }
        self.schedule(k + 1, kappa);
    }
}
