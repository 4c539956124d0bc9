//! The exact view factors of one time step: one kinetic sweep along each source line.
//!
//! A *carrier* is a straight run of surfaces facing one way (a row's front, its back, a
//! straight stretch of ground), cut into pieces. Every line leaving the carrier's front
//! crosses it at one point `A(s)` (`s` along the carrier) in one direction `φ ∈ (0, π)`
//! measured from the carrier's direction, and the measure of lines is
//! `dρ dθ = sin φ ds dφ` (docs/design.md §1). From `A(s)`, the fixed points of the scene
//! (segment ends, where a segment crosses the carrier's line, and the directions of
//! half-lines, which are points at infinity) are seen in an angular order; between two
//! consecutive ones (a *gap*) every ray crosses the same segments in the same order, and
//! gets to the first segment facing the carrier with the product of the transmittances
//! of those before it. As `s` grows the order changes only where `A(s)` crosses the line
//! through two adjacent points: a swap, after which only the gap between them has other
//! segments (the neighbours keep theirs). So one sorted list, followed from swap to swap,
//! gives every gap's contents.
//!
//! A gap between the points `lo` (smaller angle) and `hi` over `[s0, s1]` carries the
//! measure `∫ (cos φ_lo − cos φ_hi) ds`, and `cos φ_q = −∂|A(s) − q|/∂s`, so its integral
//! is a difference of distances (Hottel's strings, exact): `D_hi − D_lo` with
//! `D_q = |A(s1) − q| − |A(s0) − q|`, taken as `(s1 − s0)(s1 + s0 − 2 x_q) / (r1 + r0)`
//! so that nothing cancels; for a point at infinity in the direction `e`,
//! `D = −(e·â)(s1 − s0)`. The two directions along the carrier's own line are the first
//! and last points, so what no segment stops is the sky, counted directly rather than by
//! closure. An infinite ground is a pair of half-lines, exact: nothing is cut at any
//! distance.
//!
//! A gap's contents are ordered along a ray only when its life ends (a swap at its
//! place, or the end of a source piece), along the ray through the middle of its widest
//! period: segments do not cross, so every ray of the gap orders them alike.

use crate::geometry::DVec2;
use std::cmp::Ordering;

/// No surface (an absorbing occluder's faces, the underside of the ground).
pub(crate) const NONE: u32 = u32::MAX;

/// The points of a step's scene: positions, or unit directions where `inf` is set (the
/// far ends of half-lines).
#[derive(Clone, Debug, Default)]
pub(crate) struct Points {
    pub p: Vec<DVec2>,
    pub inf: Vec<bool>,
}

impl Points {
    pub fn push(&mut self, p: DVec2, inf: bool) -> u32 {
        self.p.push(p);
        self.inf.push(inf);
        (self.p.len() - 1) as u32
    }
}

/// A segment of a step's scene between two points (at most one of them at infinity).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Piece {
    pub a: u32,
    pub b: u32,
    /// Fraction of the light that crosses it (0: opaque).
    pub t: f64,
    /// Surface of the face on the side of `normal`, or [`NONE`].
    pub front: u32,
    /// Surface of the other face, or [`NONE`].
    pub back: u32,
    /// The straight line it lies on: pieces of a carrier's own line are never in its way.
    pub line: u32,
    /// Unit normal of the front face.
    pub normal: DVec2,
}

/// A source: a straight run `origin + s·dir`, `s ∈ [0, length]`, facing `perp(dir)`,
/// cut into pieces `(end, surface)` that follow each other from `s = 0`.
#[derive(Clone, Debug)]
pub(crate) struct Carrier {
    pub origin: DVec2,
    pub dir: DVec2,
    pub length: f64,
    pub line: u32,
    pub pieces: Vec<(f64, u32)>,
    /// Opaque segments near the carrier (its neighbour rows) and their lines: a segment that one of
    /// them hides from every point of the carrier (both its ends in the blocker's umbra,
    /// which is convex) is left out of the sweep: it could only stop rays the blocker
    /// already stops (a blocker never hides its own line's pieces).
    pub blockers: Vec<([DVec2; 2], u32)>,
}

/// Whether segment `o` meets the segment from `a` to `q` (to infinity in the direction
/// `q` when `inf`) strictly between its ends: touching it with an end of `o` counts,
/// since the lines that `o` then leaves open are a null set (identical rows have their
/// ends on one line, so the rows behind a neighbour are hidden only that way).
fn crosses(o: &[DVec2; 2], a: DVec2, q: DVec2, inf: bool) -> bool {
    let d = if inf { q } else { q - a };
    let e = o[1] - o[0];
    let den = crate::geometry::cross(d, e);
    if den == 0.0 {
        return false;
    }
    let r = o[0] - a;
    let t = crate::geometry::cross(r, e) / den;
    let u = crate::geometry::cross(r, d) / den;
    t > 0.0 && (inf || t < 1.0) && (0.0..=1.0).contains(&u)
}

/// Whether `o` hides point `q` (a direction when `inf`) from every point of the
/// segment `a0 a1`.
fn umbra(o: &[DVec2; 2], a0: DVec2, a1: DVec2, q: DVec2, inf: bool) -> bool {
    crosses(o, a0, q, inf) && crosses(o, a1, q, inf)
}

/// What the sweeps found, in measure of lines (a view factor is the measure over twice
/// the source's length): `(from, to, measure)` for every pair seen, and per surface what
/// reached the sky and what was absorbed by occluders without surfaces.
#[derive(Clone, Debug, Default)]
pub(crate) struct Found {
    pub pairs: Vec<(u32, u32, f64)>,
    pub sky: Vec<f64>,
    pub black: Vec<f64>,
}

impl Found {
    pub fn reset(&mut self, surfaces: usize) {
        self.pairs.clear();
        self.sky.clear();
        self.sky.resize(surfaces, 0.0);
        self.black.clear();
        self.black.resize(surfaces, 0.0);
    }
}

/// Counts of one sweep, for the cost model and the benchmarks.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct SweepStats {
    pub points: u64,
    pub swaps: u64,
    pub flushes: u64,
    pub culled: u64,
}

/// The pending swaps, one per place `k` (the swap of the points at `k` and `k + 1`),
/// in a binary heap indexed by place: a new swap at a place replaces the old one, so
/// the heap never holds more than the places and never a stale entry.
#[derive(Default)]
struct Swaps {
    key: Vec<f64>,
    heap: Vec<u32>,
    at: Vec<u32>,
}

impl Swaps {
    fn reset(&mut self, places: usize) {
        self.key.clear();
        self.key.resize(places, f64::INFINITY);
        self.heap.clear();
        self.heap.extend(0..places as u32);
        self.at.clear();
        self.at.extend(0..places as u32);
    }

    fn less(&self, a: u32, b: u32) -> bool {
        let (ka, kb) = (self.key[a as usize], self.key[b as usize]);
        ka < kb || (ka == kb && a < b)
    }

    /// The earliest pending swap: its place and `s`.
    fn first(&self) -> Option<(usize, f64)> {
        let k = *self.heap.first()?;
        let s = self.key[k as usize];
        (s < f64::INFINITY).then_some((k as usize, s))
    }

    fn set(&mut self, k: usize, s: f64) {
        let old = self.key[k];
        self.key[k] = s;
        let mut i = self.at[k] as usize;
        if s <= old {
            while i > 0 {
                let parent = (i - 1) / 2;
                if self.less(self.heap[i], self.heap[parent]) {
                    self.swap(i, parent);
                    i = parent;
                } else {
                    break;
                }
            }
        }
        if s >= old {
            loop {
                let (l, r) = (2 * i + 1, 2 * i + 2);
                let mut m = i;
                if l < self.heap.len() && self.less(self.heap[l], self.heap[m]) {
                    m = l;
                }
                if r < self.heap.len() && self.less(self.heap[r], self.heap[m]) {
                    m = r;
                }
                if m == i {
                    break;
                }
                self.swap(i, m);
                i = m;
            }
        }
    }

    fn swap(&mut self, i: usize, j: usize) {
        self.heap.swap(i, j);
        self.at[self.heap[i] as usize] = i as u32;
        self.at[self.heap[j] as usize] = j as u32;
    }
}

/// The longest period of a gap's life: `[s0, s1]` between the points `lo` and `hi`;
/// the gap's contents are ordered along the ray through its middle.
#[derive(Clone, Copy, Debug, Default)]
struct Rep {
    s0: f64,
    s1: f64,
    lo: u32,
    hi: u32,
}

/// What a gap's rays meet first, when known: nothing (the sky), or an opaque segment
/// and the face of it they meet.
const FRONT_UNKNOWN: u32 = u32::MAX;
const FRONT_SKY: u32 = u32::MAX - 1;

/// Local index of the direction along the carrier (angle 0).
const E0: u32 = 0;
/// Local index of the direction against the carrier (angle π).
const EPI: u32 = 1;

/// One thread's working memory for the sweeps: kept from carrier to carrier and from
/// step to step, so a sweep allocates nothing once the buffers have grown.
#[derive(Default)]
pub(crate) struct Sweep {
    local: Vec<u32>,
    touched_points: Vec<u32>,
    // Local points: x along the carrier, y in front of it, w = 0 at infinity.
    x: Vec<f64>,
    y: Vec<f64>,
    w: Vec<f64>,
    // Local segments: ends, the scene piece, the front normal in the carrier's frame.
    sa: Vec<u32>,
    sb: Vec<u32>,
    sg: Vec<u32>,
    sn: Vec<DVec2>,
    st: Vec<f64>,
    sfront: Vec<u32>,
    sback: Vec<u32>,
    adj_start: Vec<u32>,
    adj: Vec<u32>,
    order: Vec<u32>,
    pos: Vec<u32>,
    keyed: Vec<(f64, u32)>,
    stacks: Vec<Vec<u32>>,
    // Per gap: the measure of its life before its current bounds, the running integrals
    // of its bounds when they became its bounds, since when, its longest period, and
    // what its rays meet first (local segment and face) when known.
    gap_acc: Vec<f64>,
    gap_lo0: Vec<f64>,
    gap_hi0: Vec<f64>,
    gap_since: Vec<f64>,
    gap_rep: Vec<Rep>,
    gap_front: Vec<u32>,
    gap_face: Vec<u32>,
    // |A(s_start) − q| of every point, for the running integrals.
    d0: Vec<f64>,
    s_start: f64,
    swaps: Swaps,
    restarts: Vec<f64>,
    by_depth: Vec<(f64, u32)>,
    acc: Vec<f64>,
    acc_touched: Vec<u32>,
    sky: f64,
    black: f64,
    s: f64,
    pub stats: SweepStats,
}

impl Sweep {
    /// Sweep `carrier` through the scene `(points, pieces)`, adding what each of its
    /// pieces sees to `found` (measures, not yet divided by the lengths).
    pub fn run(
        &mut self,
        points: &Points,
        pieces: &[Piece],
        carrier: &Carrier,
        surfaces: usize,
        found: &mut Found,
    ) {
        if self.acc.len() < surfaces {
            self.acc.resize(surfaces, 0.0);
        }
        self.gather(points, pieces, carrier);
        self.stats.points += self.x.len() as u64;
        let la = carrier.length;
        self.restarts.clear();
        for i in 2..self.x.len() {
            if self.y[i] == 0.0 && self.w[i] != 0.0 && self.x[i] > 0.0 && self.x[i] < la {
                self.restarts.push(self.x[i]);
            }
        }
        self.restarts.sort_by(f64::total_cmp);
        self.restarts.dedup();
        self.start(0.0);
        let mut piece = 0usize;
        let mut restart = 0usize;
        loop {
            let end = carrier.pieces[piece].0.min(la);
            let next_restart = self.restarts.get(restart).copied().unwrap_or(f64::INFINITY);
            let b = end.min(next_restart);
            self.advance_to(b);
            self.s = b;
            self.flush_all(b);
            let surface = carrier.pieces[piece].1;
            let at_end = b >= end;
            if at_end {
                self.emit(surface, found);
                piece += 1;
                if piece == carrier.pieces.len() {
                    break;
                }
            }
            if next_restart <= b {
                restart += 1;
                self.start(b);
            }
        }
        for &g in &self.touched_points {
            self.local[g as usize] = NONE;
        }
        self.touched_points.clear();
    }

    /// The carrier's frame, the points in front of it and the segments between them
    /// (cut where they cross the carrier's line).
    fn gather(&mut self, points: &Points, pieces: &[Piece], c: &Carrier) {
        if self.local.len() < points.p.len() {
            self.local.resize(points.p.len(), NONE);
        }
        let n = DVec2::new(-c.dir.y, c.dir.x);
        self.clear_frame();
        // E0 and Eπ.
        self.push_point(1.0, 0.0, 0.0);
        self.push_point(-1.0, 0.0, 0.0);
        let frame = |i: u32| -> (f64, f64, f64) {
            let p = points.p[i as usize];
            if points.inf[i as usize] {
                (p.dot(c.dir), p.dot(n), 0.0)
            } else {
                let d = p - c.origin;
                (d.dot(c.dir), d.dot(n), 1.0)
            }
        };
        let a0 = c.origin;
        let a1 = c.origin + c.length * c.dir;
        for (gi, pc) in pieces.iter().enumerate() {
            if pc.line == c.line {
                continue;
            }
            let (xa, ya, wa) = frame(pc.a);
            let (xb, yb, wb) = frame(pc.b);
            if ya <= 0.0 && yb <= 0.0 {
                continue;
            }
            let (pa, ia) = (points.p[pc.a as usize], points.inf[pc.a as usize]);
            let (pb, ib) = (points.p[pc.b as usize], points.inf[pc.b as usize]);
            if c.blockers.iter().any(|(o, line)| {
                *line != pc.line && umbra(o, a0, a1, pa, ia) && umbra(o, a0, a1, pb, ib)
            }) {
                self.stats.culled += 1;
                continue;
            }
            let la = if ya >= 0.0 {
                self.local_point(pc.a, xa, ya, wa)
            } else {
                NONE
            };
            let lb = if yb >= 0.0 {
                self.local_point(pc.b, xb, yb, wb)
            } else {
                NONE
            };
            let (la, lb) = if la != NONE && lb != NONE {
                (la, lb)
            } else {
                // One end behind the carrier's line: keep the part in front, from where
                // the segment crosses the line.
                let xc = if wa != 0.0 && wb != 0.0 {
                    let t = ya / (ya - yb);
                    xa + t * (xb - xa)
                } else if wa != 0.0 {
                    xa + (-ya / yb) * xb
                } else {
                    xb + (-yb / ya) * xa
                };
                let cpt = self.push_point(xc, 0.0, 1.0);
                if la == NONE {
                    (cpt, lb)
                } else {
                    (la, cpt)
                }
            };
            self.sa.push(la);
            self.sb.push(lb);
            self.sg.push(gi as u32);
            self.sn
                .push(DVec2::new(pc.normal.dot(c.dir), pc.normal.dot(n)));
            self.st.push(pc.t);
            self.sfront.push(pc.front);
            self.sback.push(pc.back);
        }
        self.incidence();
    }

    /// Forget the previous carrier's points and segments (keeping their storage).
    fn clear_frame(&mut self) {
        self.x.clear();
        self.y.clear();
        self.w.clear();
        self.sa.clear();
        self.sb.clear();
        self.sg.clear();
        self.sn.clear();
        self.st.clear();
        self.sfront.clear();
        self.sback.clear();
    }

    /// The segments incident to every point, as one array sliced by `adj_start`.
    fn incidence(&mut self) {
        let m = self.x.len();
        self.adj_start.clear();
        self.adj_start.resize(m + 1, 0);
        for i in 0..self.sa.len() {
            self.adj_start[self.sa[i] as usize + 1] += 1;
            self.adj_start[self.sb[i] as usize + 1] += 1;
        }
        for i in 0..m {
            self.adj_start[i + 1] += self.adj_start[i];
        }
        self.adj.clear();
        self.adj.resize(self.adj_start[m] as usize, 0);
        let mut fill: Vec<u32> = self.adj_start[..m].to_vec();
        for i in 0..self.sa.len() {
            for e in [self.sa[i], self.sb[i]] {
                let f = &mut fill[e as usize];
                self.adj[*f as usize] = i as u32;
                *f += 1;
            }
        }
    }

    fn push_point(&mut self, x: f64, y: f64, w: f64) -> u32 {
        self.x.push(x);
        self.y.push(y);
        self.w.push(w);
        (self.x.len() - 1) as u32
    }

    fn local_point(&mut self, g: u32, x: f64, y: f64, w: f64) -> u32 {
        let l = self.local[g as usize];
        if l != NONE {
            return l;
        }
        let l = self.push_point(x, y, w);
        self.local[g as usize] = l;
        self.touched_points.push(g);
        l
    }

    /// `p` before `q` in angle seen from `A(s)` just after `s`.
    fn before(&self, p: u32, q: u32, s: f64) -> bool {
        if p == E0 || q == EPI {
            return true;
        }
        if q == E0 || p == EPI {
            return false;
        }
        let (p, q) = (p as usize, q as usize);
        let dxp = self.x[p] - s * self.w[p];
        let dxq = self.x[q] - s * self.w[q];
        let c = dxp * self.y[q] - dxq * self.y[p];
        let tol = 8.0 * f64::EPSILON * (dxp.abs() * self.y[q].abs() + dxq.abs() * self.y[p].abs());
        if c > tol {
            return true;
        }
        if c < -tol {
            return false;
        }
        // c(s) = c0 − s·k: which way it goes decides the order just after s.
        let k = self.w[p] * self.y[q] - self.w[q] * self.y[p];
        if k < 0.0 {
            return true;
        }
        if k > 0.0 {
            return false;
        }
        // On one line with the carrier for every s: the nearer first, then by index.
        match dxp.abs().total_cmp(&dxq.abs()) {
            Ordering::Less => true,
            Ordering::Greater => false,
            Ordering::Equal => p < q,
        }
    }

    /// Sort the points as seen from `A(s)`, fill the gaps' contents, and schedule the
    /// swaps.
    fn start(&mut self, s: f64) {
        self.s = s;
        self.s_start = s;
        let m = self.x.len();
        self.keyed.clear();
        self.d0.clear();
        for i in 0..m {
            let dx = self.x[i] - s * self.w[i];
            self.d0.push(if self.w[i] != 0.0 {
                (dx * dx + self.y[i] * self.y[i]).sqrt()
            } else {
                0.0
            });
            let key = if i as u32 == E0 {
                -1.0
            } else if i as u32 == EPI {
                10.0
            } else if self.y[i] == 0.0 && self.w[i] != 0.0 && dx == 0.0 {
                std::f64::consts::PI
            } else {
                self.y[i].atan2(dx)
            };
            self.keyed.push((key, i as u32));
        }
        self.keyed
            .sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        self.order.clear();
        self.order.extend(self.keyed.iter().map(|k| k.1));
        // The keys are rounded angles: put any adjacent pair they got wrong right.
        for i in 1..m {
            let mut j = i;
            while j > 0 && !self.before(self.order[j - 1], self.order[j], s) {
                self.order.swap(j - 1, j);
                j -= 1;
            }
        }
        self.pos.clear();
        self.pos.resize(m, 0);
        for (i, &p) in self.order.iter().enumerate() {
            self.pos[p as usize] = i as u32;
        }
        let gaps = m - 1;
        if self.stacks.len() < gaps {
            self.stacks.resize_with(gaps, Vec::new);
        }
        let mut current: Vec<u32> = Vec::new();
        for g in 0..gaps {
            let q = self.order[g] as usize;
            self.cross_point(&mut current, q);
            let st = &mut self.stacks[g];
            st.clear();
            st.extend_from_slice(&current);
        }
        for v in [&mut self.gap_acc, &mut self.gap_lo0, &mut self.gap_hi0] {
            v.clear();
            v.resize(gaps, 0.0);
        }
        self.gap_since.clear();
        self.gap_since.resize(gaps, s);
        self.gap_rep.clear();
        self.gap_rep.resize(gaps, Rep::default());
        self.gap_front.clear();
        self.gap_face.clear();
        for g in 0..gaps {
            let f = if self.stacks[g].is_empty() {
                FRONT_SKY
            } else {
                FRONT_UNKNOWN
            };
            self.gap_front.push(f);
            self.gap_face.push(NONE);
        }
        self.swaps.reset(gaps);
        for k in 1..gaps.saturating_sub(1) {
            self.schedule(k);
        }
    }

    /// The contents of the gap after point `q`, from those of the gap before it.
    fn cross_point(&self, stack: &mut Vec<u32>, q: usize) {
        let pq = self.pos[q];
        for &e in &self.adj[self.adj_start[q] as usize..self.adj_start[q + 1] as usize] {
            let other = if self.sa[e as usize] as usize == q {
                self.sb[e as usize]
            } else {
                self.sa[e as usize]
            };
            if self.pos[other as usize] > pq {
                stack.push(e);
            } else if let Some(i) = stack.iter().position(|&x| x == e) {
                stack.swap_remove(i);
            }
        }
    }

    /// Queue the swap of the points at places `k` and `k + 1`, if they swap ahead.
    fn schedule(&mut self, k: usize) {
        let p = self.order[k];
        let q = self.order[k + 1];
        if p == E0 || q == EPI {
            self.swaps.set(k, f64::INFINITY);
            return;
        }
        let (pu, qu) = (p as usize, q as usize);
        let kk = self.w[pu] * self.y[qu] - self.w[qu] * self.y[pu];
        let s = if kk > 0.0 {
            let c0 = self.x[pu] * self.y[qu] - self.x[qu] * self.y[pu];
            (c0 / kk).max(self.s)
        } else {
            f64::INFINITY
        };
        self.swaps.set(k, s);
    }

    fn advance_to(&mut self, b: f64) {
        while let Some((k, s)) = self.swaps.first() {
            if s > b {
                break;
            }
            let s = s.max(self.s);
            self.s = s;
            self.swap_at(k, s);
        }
    }

    /// `∫ cos φ_q ds` from the start of the sweep to `s`: `|A(s0) − q| − |A(s) − q|`,
    /// without cancellation.
    fn integral(&self, q: usize, s: f64) -> f64 {
        let s0 = self.s_start;
        if self.w[q] == 0.0 {
            return self.x[q] * (s - s0);
        }
        let a0 = s0 - self.x[q];
        let a1 = s - self.x[q];
        let den = self.d0[q] + (a1 * a1 + self.y[q] * self.y[q]).sqrt();
        if den == 0.0 {
            0.0
        } else {
            -(s - s0) * (a0 + a1) / den
        }
    }

    /// Keep the period `[since, s]` of gap `g` as its representative if it is longer.
    fn keep_period(&mut self, g: usize, s: f64) {
        let since = self.gap_since[g];
        let rep = &mut self.gap_rep[g];
        if s - since > rep.s1 - rep.s0 {
            *rep = Rep {
                s0: since,
                s1: s,
                lo: self.order[g],
                hi: self.order[g + 1],
            };
        }
        self.gap_since[g] = s;
    }

    fn swap_at(&mut self, k: usize, s: f64) {
        self.stats.swaps += 1;
        let p = self.order[k] as usize;
        let q = self.order[k + 1] as usize;
        let ip = self.integral(p, s);
        let iq = self.integral(q, s);
        // The neighbours change one bound each.
        self.keep_period(k - 1, s);
        self.gap_acc[k - 1] -= ip - self.gap_hi0[k - 1];
        self.gap_hi0[k - 1] = iq;
        self.keep_period(k + 1, s);
        self.gap_acc[k + 1] += iq - self.gap_lo0[k + 1];
        self.gap_lo0[k + 1] = ip;
        // The gap between them ends its life, unless both points are hidden behind the
        // opaque segment its rays meet first: then nothing it gives changes.
        let mu = self.gap_acc[k] + (ip - self.gap_lo0[k]) - (iq - self.gap_hi0[k]);
        self.keep_period(k, s);
        let hidden = self.hidden_swap(k, p, q, s);
        if hidden {
            self.gap_acc[k] = mu;
        } else {
            self.give(k, mu);
            self.gap_acc[k] = 0.0;
            self.gap_rep[k] = Rep::default();
        }
        self.gap_lo0[k] = iq;
        self.gap_hi0[k] = ip;
        self.order.swap(k, k + 1);
        self.pos[q] = k as u32;
        self.pos[p] = k as u32 + 1;
        let mut st = std::mem::take(&mut self.stacks[k]);
        st.clear();
        st.extend_from_slice(&self.stacks[k - 1]);
        self.cross_point(&mut st, q);
        self.stacks[k] = st;
        if !hidden {
            self.gap_front[k] = if self.stacks[k].is_empty() {
                FRONT_SKY
            } else {
                FRONT_UNKNOWN
            };
            self.gap_face[k] = NONE;
        }
        let gaps = self.x.len() - 1;
        for g in k - 1..=k + 1 {
            if g >= 1 && g + 1 < gaps {
                self.schedule(g);
            }
        }
    }

    /// Whether the swap of `p` and `q` at `s`, at place `k`, happens behind the opaque
    /// segment that gap `k`'s rays meet first.
    fn hidden_swap(&mut self, k: usize, p: usize, q: usize, s: f64) -> bool {
        if self.gap_front[k] == FRONT_UNKNOWN {
            self.find_front(k);
        }
        let f = self.gap_front[k];
        if f == FRONT_SKY || f == FRONT_UNKNOWN {
            return false;
        }
        let fu = f as usize;
        let (fa, fb) = (self.sa[fu] as usize, self.sb[fu] as usize);
        if fa == p || fa == q || fb == p || fb == q {
            return false;
        }
        // Along the ray through p and q, f comes before the nearer of them.
        let a = DVec2::new(s, 0.0);
        let near = if self.w[p] == 0.0 {
            q
        } else if self.w[q] == 0.0 {
            p
        } else {
            let dp = DVec2::new(self.x[p] - s, self.y[p]).length_squared();
            let dq = DVec2::new(self.x[q] - s, self.y[q]).length_squared();
            if dp <= dq {
                p
            } else {
                q
            }
        };
        if self.w[near] == 0.0 {
            // Both at infinity: they never swap.
            return false;
        }
        let d = DVec2::new(self.x[near] - s, self.y[near]);
        let lambda = self.depth(fu, a, d);
        lambda > 0.0 && lambda < 1.0 - 1e-12
    }

    /// Order gap `g`'s contents along the ray of its longest period and note what its
    /// rays meet first, if that is opaque.
    fn find_front(&mut self, g: usize) {
        let Some((p, d)) = self.rep_ray(g) else {
            return;
        };
        let mut best: Option<(f64, u32)> = None;
        for &e in &self.stacks[g] {
            let l = self.depth(e as usize, p, d);
            if best.is_none_or(|b| l < b.0) {
                best = Some((l, e));
            }
        }
        if let Some((_, e)) = best {
            let eu = e as usize;
            if self.st[eu] == 0.0 {
                self.gap_front[g] = e;
                self.gap_face[g] = if d.dot(self.sn[eu]) < 0.0 {
                    self.sfront[eu]
                } else {
                    self.sback[eu]
                };
            }
        }
    }

    /// The ray through the middle of gap `g`'s longest period: its origin `A(s)` and a
    /// direction between the two bounds.
    fn rep_ray(&self, g: usize) -> Option<(DVec2, DVec2)> {
        let rep = self.gap_rep[g];
        let cur = (self.gap_since[g], self.s);
        let (s0, s1, lo, hi) = if cur.1 - cur.0 > rep.s1 - rep.s0 {
            (cur.0, cur.1, self.order[g], self.order[g + 1])
        } else {
            (rep.s0, rep.s1, rep.lo, rep.hi)
        };
        if !(s1 > s0) {
            return None;
        }
        let sr = 0.5 * (s0 + s1);
        let d = self.toward(lo as usize, sr) + self.toward(hi as usize, sr);
        Some((DVec2::new(sr, 0.0), d))
    }

    fn flush_all(&mut self, s: f64) {
        for g in 0..self.x.len() - 1 {
            let lo = self.order[g] as usize;
            let hi = self.order[g + 1] as usize;
            let (il, ih) = (self.integral(lo, s), self.integral(hi, s));
            let mu = self.gap_acc[g] + (il - self.gap_lo0[g]) - (ih - self.gap_hi0[g]);
            self.keep_period(g, s);
            self.give(g, mu);
            self.gap_acc[g] = 0.0;
            self.gap_lo0[g] = il;
            self.gap_hi0[g] = ih;
            self.gap_rep[g] = Rep::default();
        }
    }

    /// Give the measure `mu` of gap `g`'s life to what its rays meet, in order.
    fn give(&mut self, g: usize, mu: f64) {
        if mu == 0.0 {
            return;
        }
        self.stats.flushes += 1;
        match self.gap_front[g] {
            FRONT_SKY => {
                self.sky += mu;
                return;
            }
            FRONT_UNKNOWN => {}
            _ => {
                self.add(self.gap_face[g], mu);
                return;
            }
        }
        let Some((p, d)) = self.rep_ray(g) else {
            self.sky += mu;
            return;
        };
        let n = self.stacks[g].len();
        let mut by_depth = std::mem::take(&mut self.by_depth);
        by_depth.clear();
        for &e in &self.stacks[g] {
            let depth = if n == 1 {
                0.0
            } else {
                self.depth(e as usize, p, d)
            };
            by_depth.push((depth, e));
        }
        if n > 1 {
            by_depth.sort_unstable_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
        }
        let mut v = 1.0;
        for &(_, e) in &by_depth {
            let e = e as usize;
            let face = if d.dot(self.sn[e]) < 0.0 {
                self.sfront[e]
            } else {
                self.sback[e]
            };
            let t = self.st[e];
            if face != NONE {
                self.add(face, v * mu);
            } else {
                self.black += v * mu * (1.0 - t);
            }
            v *= t;
            if v == 0.0 {
                break;
            }
        }
        self.sky += v * mu;
        self.by_depth = by_depth;
    }

    fn add(&mut self, face: u32, m: f64) {
        if face == NONE {
            self.black += m;
            return;
        }
        let f = face as usize;
        if self.acc[f] == 0.0 {
            self.acc_touched.push(face);
        }
        self.acc[f] += m;
    }

    /// Unit direction from `A(s)` to point `q`.
    fn toward(&self, q: usize, s: f64) -> DVec2 {
        let d = DVec2::new(self.x[q] - s * self.w[q], self.y[q]);
        d / d.length()
    }

    /// Where the ray `p + λ d` meets the line of local segment `e`: λ.
    fn depth(&self, e: usize, p: DVec2, d: DVec2) -> f64 {
        let (a, b) = (self.sa[e] as usize, self.sb[e] as usize);
        let (base, v) = if self.w[a] != 0.0 && self.w[b] != 0.0 {
            let pa = DVec2::new(self.x[a], self.y[a]);
            (pa, DVec2::new(self.x[b], self.y[b]) - pa)
        } else if self.w[a] != 0.0 {
            (
                DVec2::new(self.x[a], self.y[a]),
                DVec2::new(self.x[b], self.y[b]),
            )
        } else {
            (
                DVec2::new(self.x[b], self.y[b]),
                DVec2::new(self.x[a], self.y[a]),
            )
        };
        let den = d.x * v.y - d.y * v.x;
        let r = base - p;
        (r.x * v.y - r.y * v.x) / den
    }

    /// Hand what the current source piece saw to `found`.
    fn emit(&mut self, surface: u32, found: &mut Found) {
        for &t in &self.acc_touched {
            let m = std::mem::replace(&mut self.acc[t as usize], 0.0);
            found.pairs.push((surface, t, m));
        }
        self.acc_touched.clear();
        found.sky[surface as usize] += std::mem::replace(&mut self.sky, 0.0);
        found.black[surface as usize] += std::mem::replace(&mut self.black, 0.0);
    }
}
