//! Integration one direction at a time (docs/design.md §5.2), with a certificate that
//! no visibility window is missed.
//!
//! At a direction θ the lines meeting S1' and S2' form one ρ-interval, the *beam*. What
//! a cut puts on those lines is a set of ρ-intervals: exact occluder pieces with their
//! transmittance, and approximated clusters with τ̄ at θ. `m(θ) = ∫ χ V dρ` is then one
//! sort and one sweep ([`Scene::eval`]), `O(k log k)` in what meets the beam.
//!
//! **Pieces.** An occluder is cut where its supporting line crosses the lines of S1 and
//! S2. On a line that meets S1' and S2', the points strictly between the two hits are
//! exactly the points of that line in front of both supporting lines (S2' lies in front
//! of S1's line and S1' in front of S2's), so a piece blocks wherever it is hit if its
//! midpoint is in front of both lines, and never otherwise. Every ρ-interval end is then
//! the ρ of a *fixed point* (a piece end or an end of S1', S2'), `ρ = q·u(θ)`.
//!
//! **Certificate.** Between two directions where no two relevant ends swap, the sorted
//! order of ends is fixed and `m(θ) = A cos θ + B sin θ` exactly. Two fixed points swap
//! at most once in a θ-interval shorter than π, so "same order at both ends of [a, b]"
//! proves "no swap inside". Ends that stay inside a region covered by an opaque piece
//! for every θ of [a, b], or outside the beam, cannot change `m` and are not relevant;
//! the others are compared. A few swaps are located in closed form (the normal of the
//! line through the two points) and the interval is split there; many swaps bisect it.
//! This finds every kink, however narrow the window it opens, because a window is an
//! order change of relevant ends. Approximated clusters carry τ̄ interpolated linearly
//! between table samples: their intervals are cut at the samples and integrated by
//! 4-point Gauss–Legendre between certified kinks.

use crate::visibility::exact::{next_swap, normal_angle_of_line, Blocker, Prepared, Swap};
use crate::geometry::{u, v, DVec2};
use std::f64::consts::PI;

/// An approximated cluster: its box (local coordinates) and its τ̄ table.
#[derive(Clone, Copy, Debug)]
pub struct CutBox<'a> {
    /// Lower-left corner, local coordinates.
    pub min: DVec2,
    /// Upper-right corner, local coordinates.
    pub max: DVec2,
    /// τ̄ at θ_i = iπ/n, i in 0..n (period π).
    pub tau_bar: &'a [f32],
    /// Use the nearest sample instead of interpolating (the kinetic integrator's
    /// convention, so that samples of a cut it integrated describe the same cut).
    pub nearest: bool,
}

impl CutBox<'_> {
    /// The corners with the least and the greatest ρ on the lines of normal `uu`
    /// (θ in [0, π], so `uu.y >= 0`; which ones changes at π/2).
    pub fn extreme_corners(&self, uu: DVec2) -> (DVec2, DVec2) {
        if uu.x >= 0.0 {
            (self.min, self.max)
        } else {
            (
                DVec2::new(self.max.x, self.min.y),
                DVec2::new(self.min.x, self.max.y),
            )
        }
    }

    /// τ̄ at θ, linear between samples so that the integrand stays continuous.
    pub fn tau_at(&self, theta: f64) -> f64 {
        let n = self.tau_bar.len();
        if self.nearest {
            let i = ((theta.rem_euclid(PI) / (PI / n as f64)).round() as usize) % n;
            return (self.tau_bar[i] as f64).clamp(0.0, 1.0);
        }
        let x = theta.rem_euclid(PI) / PI * n as f64;
        let f = x.floor();
        let i = (f as usize) % n;
        let j = (i + 1) % n;
        let w = x - f;
        ((1.0 - w) * self.tau_bar[i] as f64 + w * self.tau_bar[j] as f64).clamp(0.0, 1.0)
    }
}

#[derive(Clone, Copy, Debug)]
struct Piece {
    s: u32,
    t: u32,
    /// `-ln t`; infinite for opaque.
    density: f64,
}

/// The fixed geometry of one request: S1', S2' and the blocking pieces of its exact
/// occluders, in the request's local frame.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Points 0..4 are S1'.a, S1'.b, S2'.a, S2'.b; the rest are piece ends.
    points: Vec<DVec2>,
    pieces: Vec<Piece>,
    /// Pieces of blocker i are `first_piece[i]..first_piece[i + 1]`.
    first_piece: Vec<u32>,
    /// Tolerance of the adaptive rule on intervals with boxes, for all of [0, π]
    /// (in units of `∫ m dθ`).
    pub tol: f64,
}

/// Counters of one integration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PerDirStats {
    /// Calls of the per-direction sweep.
    pub evaluations: usize,
    /// Intervals examined by the certificate.
    pub intervals: usize,
    /// Intervals that could not be certified at the finest width (integrated by
    /// Gauss–Legendre, with an error estimate).
    pub uncertified: usize,
}

/// One integral: its value (`∫ m dθ`), an estimate of its own error (0 when every
/// interval was certified), and counters.
#[derive(Clone, Copy, Debug, Default)]
pub struct Integral {
    /// `∫ m dθ`.
    pub value: f64,
    /// Estimate of its error (0 when every interval was certified exactly).
    pub error: f64,
    /// Counters.
    pub stats: PerDirStats,
}

const GL4: [(f64, f64); 4] = [
    (-0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
    (-0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.339_981_043_584_856_3, 0.652_145_154_862_546_1),
    (0.861_136_311_594_052_6, 0.347_854_845_137_453_8),
];

/// Most swaps located in closed form in one interval before it is bisected instead.
const MAX_SPLITS: usize = 12;
/// Narrowest interval the certificate bisects to.
const MIN_WIDTH: f64 = 1e-11;

#[derive(Clone, Copy)]
struct Ev {
    rho: f64,
    point: u32,
    /// +1 / -1 opaque count change, 0 for density.
    opaque: i32,
    density: f64,
}

/// Reused buffers.
#[derive(Default)]
pub struct Scratch {
    ev: Vec<Ev>,
    range: Vec<(f64, f64)>,
    inner: Vec<(f64, f64, u32)>,
    gaps: Vec<(f64, f64)>,
    keyed: Vec<(f64, u32)>,
    seq: Vec<(f64, u32)>,
    splits: Vec<f64>,
    mark: Vec<u32>,
    stamp: u32,
}

impl Scene {
    /// The blocking pieces of `blockers` for the request `prep`.
    pub fn new(prep: &Prepared, blockers: &[Blocker]) -> Scene {
        let mut points = vec![prep.s1.a, prep.s1.b, prep.s2.a, prep.s2.b];
        let mut pieces = Vec::with_capacity(blockers.len());
        let mut first_piece = Vec::with_capacity(blockers.len() + 1);
        for b in blockers {
            first_piece.push(pieces.len() as u32);
            let d = b.q - b.p;
            let dd = d.length_squared();
            if !(dd > 0.0) {
                continue;
            }
            let mut cuts: [(f64, DVec2); 4] = [(0.0, b.p), (1.0, b.q), (2.0, b.q), (2.0, b.q)];
            let mut n = 1;
            for x in [b.x1, b.x2].into_iter().flatten() {
                let t = (x - b.p).dot(d) / dd;
                if t > 0.0 && t < 1.0 {
                    n += 1;
                    cuts[n] = cuts[n - 1];
                    cuts[n - 1] = (t, x);
                }
            }
            let cuts = &mut cuts[..=n];
            cuts.sort_by(|x, y| x.0.total_cmp(&y.0));
            let mut prev: Option<u32> = None;
            for w in 0..n {
                let (s, e) = (cuts[w].1, cuts[w + 1].1);
                if s == e {
                    continue;
                }
                let mid = 0.5 * (s + e);
                let blocks = prep.s1.side(mid) > 0.0 && prep.s2.side(mid) > 0.0;
                if !blocks {
                    prev = None;
                    continue;
                }
                let si = match prev {
                    Some(i) => i,
                    None => {
                        points.push(s);
                        (points.len() - 1) as u32
                    }
                };
                points.push(e);
                let ei = (points.len() - 1) as u32;
                pieces.push(Piece {
                    s: si,
                    t: ei,
                    density: b.density,
                });
                prev = Some(ei);
            }
        }
        first_piece.push(pieces.len() as u32);
        Scene {
            points,
            pieces,
            first_piece,
            tol: 1e-10,
        }
    }

    /// The pieces of blockers `range` (in the order given to [`Scene::new`]).
    pub fn pieces_of(&self, range: std::ops::Range<usize>) -> std::ops::Range<u32> {
        self.first_piece[range.start]..self.first_piece[range.end]
    }

    /// The directions where the beam is not empty, as disjoint panels of [0, π].
    pub fn beam_panels(&self) -> Vec<(f64, f64)> {
        let mut b = self.beam_breaks();
        b.push(0.5 * PI);
        b.retain(|t| (0.0..=PI).contains(t));
        b.sort_by(|x, y| x.total_cmp(y));
        b.dedup();
        let mut out: Vec<(f64, f64)> = Vec::new();
        for w in b.windows(2) {
            if w[1] > w[0] && self.beam(u(0.5 * (w[0] + w[1]))).is_some() {
                match out.last_mut() {
                    Some(last) if last.1 == w[0] => last.1 = w[1],
                    _ => out.push((w[0], w[1])),
                }
            }
        }
        out
    }

    /// Number of blocking pieces.
    pub fn piece_count(&self) -> usize {
        self.pieces.len()
    }

    /// The beam at θ: its ends (ρ, point index), or `None` when empty.
    fn beam(&self, uu: DVec2) -> Option<((f64, u32), (f64, u32))> {
        let r = |i: u32| (self.points[i as usize].dot(uu), i);
        let (a1, b1, a2, b2) = (r(0), r(1), r(2), r(3));
        let (l1, h1) = if a1.0 <= b1.0 { (a1, b1) } else { (b1, a1) };
        let (l2, h2) = if a2.0 <= b2.0 { (a2, b2) } else { (b2, a2) };
        let lo = if l1.0 >= l2.0 { l1 } else { l2 };
        let hi = if h1.0 <= h2.0 { h1 } else { h2 };
        (hi.0 > lo.0).then_some((lo, hi))
    }

    /// `m(θ)` for the given pieces and boxes, and the `(A, B)` with
    /// `m = A cos θ + B sin θ` near θ (meaningful only without boxes).
    pub fn eval(
        &self,
        theta: f64,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
        sc: &mut Scratch,
    ) -> (f64, DVec2) {
        self.eval_profile(theta, pieces, boxes, sc, None)
    }

    /// [`Scene::eval`], and optionally the running integral `∫_lo^ρ χV` at every
    /// breakpoint `ρ` (a piecewise-linear function of ρ, for attributing differences
    /// to the ρ-span of a cluster).
    pub fn eval_profile(
        &self,
        theta: f64,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
        sc: &mut Scratch,
        mut profile: Option<&mut Vec<(f64, f64)>>,
    ) -> (f64, DVec2) {
        let uu = u(theta);
        if let Some(p) = profile.as_deref_mut() {
            p.clear();
        }
        let Some((lo, hi)) = self.beam(uu) else {
            return (0.0, DVec2::ZERO);
        };
        if let Some(p) = profile.as_deref_mut() {
            p.push((lo.0, 0.0));
        }
        sc.ev.clear();
        let push = |sc: &mut Scratch, a: (f64, u32), b: (f64, u32), density: f64| {
            let start = if a.0 > lo.0 { a } else { lo };
            let end = if b.0 < hi.0 { b } else { hi };
            if end.0 > start.0 {
                let opaque = density == f64::INFINITY;
                sc.ev.push(Ev {
                    rho: start.0,
                    point: start.1,
                    opaque: opaque as i32,
                    density: if opaque { 0.0 } else { density },
                });
                sc.ev.push(Ev {
                    rho: end.0,
                    point: end.1,
                    opaque: -(opaque as i32),
                    density: if opaque { 0.0 } else { -density },
                });
            }
        };
        let one = |sc: &mut Scratch, p: &Piece| {
            let rs = (self.points[p.s as usize].dot(uu), p.s);
            let rt = (self.points[p.t as usize].dot(uu), p.t);
            if rs.0 < rt.0 {
                push(sc, rs, rt, p.density);
            } else if rt.0 < rs.0 {
                push(sc, rt, rs, p.density);
            }
        };
        match pieces {
            Some(idx) => {
                for &i in idx {
                    one(sc, &self.pieces[i as usize]);
                }
            }
            None => {
                for p in &self.pieces {
                    one(sc, p);
                }
            }
        }
        let mut box_pts: Vec<DVec2> = Vec::new();
        for bx in boxes {
            let tau = bx.tau_at(theta);
            if tau >= 1.0 {
                continue;
            }
            let (lc, hc) = bx.extreme_corners(uu);
            let (rl, rh) = (lc.dot(uu), hc.dot(uu));
            let start = rl.max(lo.0);
            let end = rh.min(hi.0);
            if !(end > start) || !self.box_between(bx, uu, 0.5 * (start + end)) {
                continue;
            }
            // Box corners are not scene points: give them indices past the points so
            // that (A, B) stays defined (it is only used without boxes).
            let base = (self.points.len() + box_pts.len()) as u32;
            box_pts.push(lc);
            box_pts.push(hc);
            let density = if tau > 0.0 { -tau.ln() } else { f64::INFINITY };
            push(sc, (rl, base), (rh, base + 1), density);
        }
        sc.ev
            .sort_unstable_by(|x, y| x.rho.total_cmp(&y.rho).then(x.point.cmp(&y.point)));
        let pt = |i: u32| -> DVec2 {
            let i = i as usize;
            if i < self.points.len() {
                self.points[i]
            } else {
                box_pts[i - self.points.len()]
            }
        };
        let (mut opaque, mut density) = (0i32, 0.0f64);
        let (mut prev, mut prev_pt) = (lo.0, lo.1);
        let mut m = 0.0;
        let mut ab = DVec2::ZERO;
        let vis = |opaque: i32, density: f64| {
            if opaque > 0 {
                0.0
            } else if density > 1e-12 {
                (-density).exp()
            } else {
                1.0
            }
        };
        for e in sc.ev.iter() {
            let w = vis(opaque, density);
            if w > 0.0 && e.rho > prev {
                m += w * (e.rho - prev);
                ab += (pt(e.point) - pt(prev_pt)) * w;
            }
            opaque += e.opaque;
            density += e.density;
            prev = e.rho;
            prev_pt = e.point;
            if let Some(p) = profile.as_deref_mut() {
                p.push((prev, m));
            }
        }
        let w = vis(opaque, density);
        if w > 0.0 && hi.0 > prev {
            m += w * (hi.0 - prev);
            ab += (pt(hi.1) - pt(prev_pt)) * w;
        }
        if let Some(p) = profile {
            p.push((hi.0, m));
        }
        (m, ab)
    }

    /// The ρ-span that an approximated box multiplies at θ (clipped to the beam), if
    /// it lies between S1' and S2' there.
    pub fn box_span(&self, bx: &CutBox, theta: f64) -> Option<(f64, f64)> {
        let uu = u(theta);
        let (lo, hi) = self.beam(uu)?;
        let (lc, hc) = bx.extreme_corners(uu);
        let start = lc.dot(uu).max(lo.0);
        let end = hc.dot(uu).min(hi.0);
        (end > start && self.box_between(bx, uu, 0.5 * (start + end))).then_some((start, end))
    }

    /// Does the box lie between S1' and S2' on the line (ρ, θ)? (It does not meet
    /// S1' or S2', so on each line it is wholly between or wholly outside.)
    fn box_between(&self, bx: &CutBox, uu: DVec2, rho: f64) -> bool {
        let vv = DVec2::new(-uu.y, uu.x);
        let p0 = uu * rho;
        let (mut s0, mut s1) = (f64::NEG_INFINITY, f64::INFINITY);
        for (o, d, lo, hi) in [
            (p0.x, vv.x, bx.min.x, bx.max.x),
            (p0.y, vv.y, bx.min.y, bx.max.y),
        ] {
            if d == 0.0 {
                if o < lo || o > hi {
                    return false;
                }
                continue;
            }
            let (a, b) = ((lo - o) / d, (hi - o) / d);
            s0 = s0.max(a.min(b));
            s1 = s1.min(a.max(b));
        }
        if !(s1 >= s0) {
            return false;
        }
        let c = p0 + vv * (0.5 * (s0 + s1));
        let (a1, b1, a2, b2) = (
            self.points[0],
            self.points[1],
            self.points[2],
            self.points[3],
        );
        let side = |a: DVec2, b: DVec2, p: DVec2| crate::geometry::cross(b - a, p - a);
        side(a1, b1, c) > 0.0 && side(a2, b2, c) > 0.0
    }

    /// Directions in [0, π] where the beam's ends can change: lines through two ends
    /// of S1', S2'. Together with 0 and π, the natural first partition.
    fn beam_breaks(&self) -> Vec<f64> {
        let mut out = vec![0.0, PI];
        for i in 0..4 {
            for j in i + 1..4 {
                if let Some(t) = normal_angle_of_line(self.points[i], self.points[j]) {
                    out.push(t);
                }
            }
        }
        out
    }

    /// `∫ m(θ) dθ` over [0, π] for the given pieces (all if `None`) and boxes.
    pub fn integrate(&self, pieces: Option<&[u32]>, boxes: &[CutBox]) -> Integral {
        let mut breaks = self.beam_breaks();
        breaks.push(0.5 * PI);
        if !boxes.is_empty() {
            let mut ns: Vec<usize> = boxes.iter().map(|b| b.tau_bar.len()).collect();
            ns.sort_unstable();
            ns.dedup();
            for n in ns {
                for i in 0..=n {
                    breaks.push(i as f64 * PI / n as f64);
                }
            }
        }
        breaks.retain(|t| (0.0..=PI).contains(t));
        breaks.sort_by(|a, b| a.total_cmp(b));
        breaks.dedup();
        // Ascending: `certify` walks the pieces and its cover list in step.
        let mut all: Vec<u32> = match pieces {
            Some(p) => p.to_vec(),
            None => (0..self.pieces.len() as u32).collect(),
        };
        all.sort_unstable();
        all.dedup();
        let box_idx: Vec<u32> = (0..boxes.len() as u32).collect();
        let mut sc = Scratch::default();
        sc.range.resize(self.points.len(), (0.0, 0.0));
        sc.mark.resize(self.points.len(), 0);
        let mut out = Integral::default();
        // A first cut into panels no wider than π/32 keeps the relevant sets small.
        let max_w = PI / 32.0;
        for w in breaks.windows(2) {
            let (a, b) = (w[0], w[1]);
            if !(b > a) {
                continue;
            }
            let k = ((b - a) / max_w).ceil().max(1.0) as usize;
            for j in 0..k {
                let x0 = a + (b - a) * j as f64 / k as f64;
                let x1 = if j + 1 == k {
                    b
                } else {
                    a + (b - a) * (j + 1) as f64 / k as f64
                };
                let mid = 0.5 * (x0 + x1);
                if self.beam(u(mid)).is_none()
                    && self.beam(u(x0)).is_none()
                    && self.beam(u(x1)).is_none()
                    && !self.beam_order_changes(x0, x1)
                {
                    continue; // no line of these directions meets both
                }
                self.certify(x0, x1, &all, &box_idx, boxes, &mut sc, &mut out);
            }
        }
        out
    }

    fn gl4(
        &self,
        x0: f64,
        x1: f64,
        pieces: &[u32],
        boxes: &[CutBox],
        sc: &mut Scratch,
        out: &mut Integral,
    ) -> f64 {
        let (c, h) = (0.5 * (x0 + x1), 0.5 * (x1 - x0));
        let mut g = 0.0;
        for (x, w) in GL4 {
            g += w * self.eval(c + h * x, Some(pieces), boxes, sc).0;
        }
        out.stats.evaluations += 4;
        h * g
    }

    /// Adaptive Gauss–Legendre on an interval whose exact-piece order is certified
    /// (only box spans move): halve until the two halves agree with the whole to `tol`.
    #[allow(clippy::too_many_arguments)]
    fn adaptive(
        &self,
        x0: f64,
        x1: f64,
        whole: f64,
        tol: f64,
        depth: u32,
        pieces: &[u32],
        boxes: &[CutBox],
        sc: &mut Scratch,
        out: &mut Integral,
    ) {
        let m = 0.5 * (x0 + x1);
        let l = self.gl4(x0, m, pieces, boxes, sc, out);
        let r = self.gl4(m, x1, pieces, boxes, sc, out);
        let d = (l + r - whole).abs();
        if d <= tol || depth >= 12 || x1 - x0 < MIN_WIDTH {
            out.value += l + r;
            out.error += d;
            return;
        }
        self.adaptive(x0, m, l, 0.5 * tol, depth + 1, pieces, boxes, sc, out);
        self.adaptive(m, x1, r, 0.5 * tol, depth + 1, pieces, boxes, sc, out);
    }

    /// Composite 4-point Gauss–Legendre on `n` equal panels of [0, π] (no certificate:
    /// a cross-check of [`Scene::integrate`] in tests).
    pub fn integrate_plain(&self, pieces: Option<&[u32]>, boxes: &[CutBox], n: usize) -> f64 {
        let mut sc = Scratch::default();
        let h = PI / n as f64;
        let mut total = 0.0;
        for k in 0..n {
            let c = (k as f64 + 0.5) * h;
            for (x, w) in GL4 {
                total += 0.5 * h * w * self.eval(c + 0.5 * h * x, pieces, boxes, &mut sc).0;
            }
        }
        total
    }

    /// Do any two ends of S1', S2' swap inside (a, b)?
    fn beam_order_changes(&self, a: f64, b: f64) -> bool {
        let (ua, ub) = (u(a), u(b));
        for i in 0..4 {
            for j in i + 1..4 {
                let d = self.points[j] - self.points[i];
                if (d.dot(ua) > 0.0) != (d.dot(ub) > 0.0) {
                    return true;
                }
            }
        }
        false
    }

    fn point_range(&self, i: u32, ua: DVec2, ub: DVec2, va: DVec2, vb: DVec2) -> (f64, f64) {
        range_over(self.points[i as usize], ua, ub, va, vb)
    }

    #[allow(clippy::too_many_arguments)]
    fn certify(
        &self,
        a: f64,
        b: f64,
        pieces: &[u32],
        box_idx: &[u32],
        boxes: &[CutBox],
        sc: &mut Scratch,
        out: &mut Integral,
    ) {
        out.stats.intervals += 1;
        let (ua, ub, va, vb) = (u(a), u(b), v(a), v(b));
        // Ranges of every point in play over [a, b].
        for i in 0..4u32 {
            sc.range[i as usize] = self.point_range(i, ua, ub, va, vb);
        }
        for &k in pieces {
            let p = self.pieces[k as usize];
            sc.range[p.s as usize] = self.point_range(p.s, ua, ub, va, vb);
            sc.range[p.t as usize] = self.point_range(p.t, ua, ub, va, vb);
        }
        let r = |i: usize| sc.range[i];
        // The beam's widest extent, and the region that opaque pieces cover at every θ.
        let outer_lo = r(0).0.min(r(1).0).max(r(2).0.min(r(3).0));
        let outer_hi = r(0).1.max(r(1).1).min(r(2).1.max(r(3).1));
        sc.inner.clear();
        for &k in pieces {
            let p = self.pieces[k as usize];
            if p.density != f64::INFINITY {
                continue;
            }
            let d = self.points[p.t as usize] - self.points[p.s as usize];
            let (sa, sb) = (d.dot(ua), d.dot(ub));
            let (low, high) = if sa > 0.0 && sb > 0.0 {
                (p.s, p.t)
            } else if sa < 0.0 && sb < 0.0 {
                (p.t, p.s)
            } else {
                continue; // turns edge-on inside: covers nothing for sure
            };
            let (lo, hi) = (sc.range[low as usize].1, sc.range[high as usize].0);
            if hi > lo {
                sc.inner.push((lo, hi, k));
            }
        }
        sc.inner
            .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.2.cmp(&y.2)));
        // Gaps of the cover inside the outer beam (where m can change), and the pieces
        // whose union makes the cover (greedy: each extends the reach).
        sc.gaps.clear();
        let mut kept: Vec<u32> = Vec::new();
        let mut reach = outer_lo;
        let mut best: Option<(f64, u32)> = None;
        let mut i = 0;
        while reach < outer_hi {
            while i < sc.inner.len() && sc.inner[i].0 <= reach {
                if sc.inner[i].1 > reach && best.is_none_or(|(h, _)| sc.inner[i].1 > h) {
                    best = Some((sc.inner[i].1, sc.inner[i].2));
                }
                i += 1;
            }
            match best.take() {
                Some((h, k)) => {
                    kept.push(k);
                    reach = h;
                }
                None => {
                    let next = if i < sc.inner.len() {
                        sc.inner[i].0.min(outer_hi)
                    } else {
                        outer_hi
                    };
                    sc.gaps.push((reach, next));
                    reach = next;
                }
            }
        }
        let touches = |gaps: &[(f64, f64)], lo: f64, hi: f64| -> bool {
            // First gap that ends at or after lo.
            let j = gaps.partition_point(|g| g.1 < lo);
            j < gaps.len() && gaps[j].0 <= hi
        };
        // Relevant ends (their order matters) and the pieces kept for the sub-intervals.
        sc.stamp = sc.stamp.wrapping_add(1);
        if sc.stamp == 0 {
            sc.mark.iter_mut().for_each(|m| *m = 0);
            sc.stamp = 1;
        }
        let stamp = sc.stamp;
        let mut relevant: Vec<u32> = vec![0, 1, 2, 3];
        for i in 0..4 {
            sc.mark[i] = stamp;
        }
        kept.sort_unstable();
        let mut kept_all: Vec<u32> = Vec::with_capacity(pieces.len());
        let mut ki = 0;
        for &k in pieces {
            let p = self.pieces[k as usize];
            let (rs, rt) = (sc.range[p.s as usize], sc.range[p.t as usize]);
            let ts = touches(&sc.gaps, rs.0, rs.1);
            let tt = touches(&sc.gaps, rt.0, rt.1);
            while ki < kept.len() && kept[ki] < k {
                ki += 1;
            }
            let is_cover = ki < kept.len() && kept[ki] == k;
            let spans = touches(&sc.gaps, rs.0.min(rt.0), rs.1.max(rt.1));
            if ts || tt || is_cover || spans {
                kept_all.push(k);
            }
            for (hit, pi) in [(ts, p.s), (tt, p.t)] {
                if hit && sc.mark[pi as usize] != stamp {
                    sc.mark[pi as usize] = stamp;
                    relevant.push(pi);
                }
            }
            // An edge-on turn inside the interval swaps the piece's own ends.
            if (ts || tt) && sc.mark[p.s as usize] == stamp && sc.mark[p.t as usize] != stamp {
                sc.mark[p.t as usize] = stamp;
                relevant.push(p.t);
            }
            if (ts || tt) && sc.mark[p.t as usize] == stamp && sc.mark[p.s as usize] != stamp {
                sc.mark[p.s as usize] = stamp;
                relevant.push(p.s);
            }
        }
        // Boxes: their corners count as ends, and a box that reaches a gap stays.
        let mut kept_boxes: Vec<u32> = Vec::new();
        // Box corners are left out of the order: a box's span crossing a piece end is
        // a kink of a continuous integrand (τ̄ > 0 opens no window), which the
        // adaptive rule below resolves to its tolerance.
        let corner_pts: Vec<DVec2> = Vec::new();
        for &bi in box_idx {
            let bx = &boxes[bi as usize];
            let corners = [
                bx.min,
                DVec2::new(bx.max.x, bx.min.y),
                bx.max,
                DVec2::new(bx.min.x, bx.max.y),
            ];
            let mut lo = f64::INFINITY;
            let mut hi = f64::NEG_INFINITY;
            let mut any = false;
            for c in corners {
                let (l, h) = range_over(c, ua, ub, va, vb);
                lo = lo.min(l);
                hi = hi.max(h);
                if touches(&sc.gaps, l, h) {
                    any = true;
                }
            }
            if any || touches(&sc.gaps, lo, hi) {
                kept_boxes.push(bi);
            }
        }
        if sc.gaps.is_empty() {
            return; // covered or outside the beam at every θ: m = 0
        }
        // Order of the relevant ends at a and at b: the swaps between are the
        // inversions, found by insertion sort (cheap while they are few).
        let pos = |i: usize, uu: DVec2| -> f64 {
            if i < self.points.len() {
                self.points[i].dot(uu)
            } else {
                corner_pts[i - self.points.len()].dot(uu)
            }
        };
        let pt = |i: usize| -> DVec2 {
            if i < self.points.len() {
                self.points[i]
            } else {
                corner_pts[i - self.points.len()]
            }
        };
        let np = self.points.len() as u32;
        sc.keyed.clear();
        for &i in &relevant {
            sc.keyed.push((pos(i as usize, ua), i));
        }
        for c in 0..corner_pts.len() as u32 {
            sc.keyed.push((pos((np + c) as usize, ua), np + c));
        }
        sc.keyed
            .sort_unstable_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        sc.seq.clear();
        for &(_, i) in &sc.keyed {
            sc.seq.push((pos(i as usize, ub), i));
        }
        sc.splits.clear();
        let mut too_many = false;
        'outer: for j in 1..sc.seq.len() {
            let mut k = j;
            while k > 0 {
                let (x, y) = (sc.seq[k - 1], sc.seq[k]);
                let before = x.0 > y.0 || (x.0 == y.0 && x.1 > y.1);
                if !before {
                    break;
                }
                // The pair (x, y) changed order: it swaps once, where the line
                // through the two points is the lines' normal.
                if sc.splits.len() == MAX_SPLITS {
                    too_many = true;
                    break 'outer;
                }
                if let Some(mut t) = normal_angle_of_line(pt(x.1 as usize), pt(y.1 as usize)) {
                    if t < a {
                        t += PI;
                    }
                    sc.splits.push(t.clamp(a, b));
                }
                sc.seq.swap(k - 1, k);
                k -= 1;
            }
        }
        if too_many && b - a > MIN_WIDTH {
            let m = 0.5 * (a + b);
            self.certify(a, m, &kept_all, &kept_boxes, boxes, sc, out);
            self.certify(m, b, &kept_all, &kept_boxes, boxes, sc, out);
            return;
        }
        let mut cuts = std::mem::take(&mut sc.splits);
        cuts.push(a);
        cuts.push(b);
        cuts.sort_by(|x, y| x.total_cmp(y));
        let sub_boxes: Vec<CutBox> = kept_boxes.iter().map(|&i| boxes[i as usize]).collect();
        for w in cuts.windows(2) {
            let (x0, x1) = (w[0], w[1]);
            if !(x1 > x0) {
                continue;
            }
            if sub_boxes.is_empty() && !too_many {
                let (_, ab) = self.eval(0.5 * (x0 + x1), Some(&kept_all), &[], sc);
                out.stats.evaluations += 1;
                out.value += ab.x * (x1.sin() - x0.sin()) - ab.y * (x1.cos() - x0.cos());
            } else if !too_many {
                let tol = self.tol * (x1 - x0) / PI;
                let g = self.gl4(x0, x1, &kept_all, &sub_boxes, sc, out);
                self.adaptive(x0, x1, g, tol, 0, &kept_all, &sub_boxes, sc, out);
            } else {
                let g = self.gl4(x0, x1, &kept_all, &sub_boxes, sc, out);
                out.value += g;
                // Not certified at the finest width: the integrand is bounded by the
                // beam's width, so the interval can be off by at most that.
                out.stats.uncertified += 1;
                out.error += (x1 - x0) * (outer_hi - outer_lo).max(0.0);
            }
        }
        cuts.clear();
        sc.splits = cuts;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::geometry::Segment;
    use crate::scene::SceneSegment;

    fn setup(s1: Segment, s2: Segment, occ: &[SceneSegment]) -> (Prepared, Scene) {
        let prep = Prepared::new(&s1, &s2).unwrap();
        let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
        let sc = Scene::new(&prep, &bl);
        (prep, sc)
    }

    #[test]
    fn empty_scene_is_crossed_strings() {
        let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
        let (prep, sc) = setup(s1, s2, &[]);
        let i = sc.integrate(None, &[]);
        let f = i.value / (2.0 * prep.len1);
        assert!((f - (2f64.sqrt() - 1.0)).abs() < 1e-13, "{f}");
        assert_eq!(i.error, 0.0);
    }

    #[test]
    fn one_occluder_matches_the_kinetic_sweep() {
        let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let s2 = Segment::from_coords(1.0, 1.0, 0.0, 1.0);
        let occ = [SceneSegment::opaque(Segment::from_coords(
            0.3, 0.4, 0.6, 0.55,
        ))];
        let (prep, sc) = setup(s1, s2, &occ);
        let i = sc.integrate(None, &[]);
        let want = crate::visibility::exact::form_factor(&s1, &s2, &occ);
        let f = i.value / (2.0 * prep.len1);
        assert!((f - want).abs() < 1e-12, "{f} vs {want}");
    }
}

#[cfg(test)]
mod box_tests {
    use super::*;
    use crate::geometry::Segment;
    use crate::scene::SceneSegment;

    #[test]
    fn boxes_certified_match_dense_quadrature_even_with_unsorted_pieces() {
        let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
        let prep = Prepared::new(&s1, &s2).unwrap();
        let tau: Vec<f32> = (0..128)
            .map(|i| 0.3 + 0.4 * ((i as f32) * 0.1).sin().abs())
            .collect();
        let occ = crate::scene::generate::random_cloud(60, 3)
            .into_iter()
            .map(|s| SceneSegment {
                seg: Segment::new(
                    s.seg.a * 0.5 + DVec2::new(0.0, 0.7),
                    s.seg.b * 0.5 + DVec2::new(0.0, 0.7),
                ),
                t: 0.0,
            })
            .collect::<Vec<_>>();
        let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
        let sc = Scene::new(&prep, &bl);
        for nb in [1usize, 2, 3] {
            let boxes: Vec<CutBox> = (0..nb)
                .map(|k| {
                    let o = DVec2::new(0.1 + 0.3 * k as f64, 1.0) - prep.origin;
                    CutBox {
                        min: o,
                        max: o + DVec2::new(0.2, 0.15),
                        tau_bar: &tau,
                        nearest: false,
                    }
                })
                .collect();
            // Pieces given out of order (a cut lists them leaf by leaf): the cover
            // pieces must still be recognised.
            let mut shuffled: Vec<u32> = (0..sc.piece_count() as u32).rev().collect();
            shuffled.rotate_left(7);
            for pieces in [Some(&[][..]), None, Some(&shuffled[..])] {
                let c = sc.integrate(pieces, &boxes);
                let p = sc.integrate_plain(pieces, &boxes, 40000);
                assert!(
                    (c.value - p).abs() < 1e-7,
                    "nb {nb} pieces {:?}: certified {} plain {}",
                    pieces.map(|p| p.len()),
                    c.value,
                    p
                );
            }
        }
    }
}

/// What an interval end belongs to, for the kinetic sweep.
#[derive(Clone, Copy, Debug)]
enum Obj {
    /// The ρ-range of S1' (resp. S2'): inside both is the beam.
    S1,
    S2,
    /// An exact piece of density d (∞: opaque).
    Piece(f64),
    /// An approximated box (its density is per τ̄ cell).
    Box(u32),
}

#[derive(Clone, Copy, Debug)]
struct KEv {
    point: DVec2,
    obj: u32,
    /// The first of its object's two ends in the current order: it opens the object.
    opens: bool,
}

#[derive(Clone, Copy, Debug, Default)]
struct KState {
    in1: i32,
    in2: i32,
    opaque: i32,
    density: f64,
}

/// Counters of one kinetic integration.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct KineticStats {
    /// Stretches of θ started with a fresh sort (beam panels, τ̄ cells).
    pub panels: usize,
    /// Swaps of adjacent ends followed.
    pub swaps: usize,
}

struct Kin<'s> {
    objs: Vec<Obj>,
    box_density: &'s [f64],
    ev: Vec<KEv>,
    state: Vec<KState>,
    stamp: Vec<u32>,
    heap: std::collections::BinaryHeap<Swap>,
}

impl Kin<'_> {
    fn apply(&self, mut s: KState, e: &KEv) -> KState {
        let d = if e.opens { 1 } else { -1 };
        match self.objs[e.obj as usize] {
            Obj::S1 => s.in1 += d,
            Obj::S2 => s.in2 += d,
            Obj::Piece(x) if x == f64::INFINITY => s.opaque += d,
            Obj::Piece(x) => s.density += d as f64 * x,
            Obj::Box(b) => {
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

    fn vis(s: &KState) -> f64 {
        if s.in1 <= 0 || s.in2 <= 0 || s.opaque > 0 {
            0.0
        } else if s.density > 1e-12 {
            (-s.density).exp()
        } else {
            1.0
        }
    }

    fn piece(&self, k: usize) -> DVec2 {
        let w = Self::vis(&self.state[k]);
        if w == 0.0 {
            DVec2::ZERO
        } else {
            (self.ev[k + 1].point - self.ev[k].point) * w
        }
    }

    fn recompute(&mut self) -> DVec2 {
        let mut st = KState::default();
        for k in 0..self.ev.len() {
            st = self.apply(st, &self.ev[k]);
            self.state[k] = st;
        }
        let mut ab = DVec2::ZERO;
        for k in 0..self.ev.len().saturating_sub(1) {
            ab += self.piece(k);
        }
        ab
    }

    /// Schedule the swap of ends k and k+1, if it comes before `end`.
    fn schedule(&mut self, k: usize, now: f64, end: f64) {
        let d = self.ev[k + 1].point - self.ev[k].point;
        if let Some(theta) = next_swap(d, now, end) {
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            self.heap.push(Swap {
                theta,
                k,
                stamp: self.stamp[k],
            });
        }
    }

    /// `∫_a^b m dθ` for the current events, following every swap.
    fn run(&mut self, a: f64, b: f64, stats: &mut KineticStats) -> f64 {
        stats.panels += 1;
        // The order just after a: by ρ at a, ties by how fast ρ grows there. (Sorting
        // at a point inside the stretch instead would apply, on [a, that point], swaps
        // that happen only later: measured 2.5e-11 relative at |S1| = 1e-10, where the
        // first swaps come 5e-11 rad after a.)
        let (ua, va) = (u(a), v(a));
        let mut keyed: Vec<((f64, f64), KEv)> = self
            .ev
            .iter()
            .map(|e| ((e.point.dot(ua), e.point.dot(va)), *e))
            .collect();
        keyed.sort_unstable_by(|x, y| {
            x.0 .0
                .total_cmp(&y.0 .0)
                .then(x.0 .1.total_cmp(&y.0 .1))
                .then(x.1.point.x.total_cmp(&y.1.point.x))
                .then(x.1.point.y.total_cmp(&y.1.point.y))
                .then(x.1.obj.cmp(&y.1.obj))
        });
        self.ev.clear();
        self.ev.extend(keyed.into_iter().map(|k| k.1));
        // The first end of each object opens it.
        let mut seen = vec![false; self.objs.len()];
        for e in self.ev.iter_mut() {
            e.opens = !seen[e.obj as usize];
            seen[e.obj as usize] = true;
        }
        let n = self.ev.len();
        self.state.clear();
        self.state.resize(n, KState::default());
        self.stamp.clear();
        self.stamp.resize(n, 0);
        self.heap.clear();
        let mut ab = self.recompute();
        for k in 0..n - 1 {
            self.schedule(k, a, b);
        }
        let mut total = 0.0;
        let mut now = a;
        let mut since = 0u32;
        while let Some(sw) = self.heap.pop() {
            if sw.stamp != self.stamp[sw.k] {
                continue;
            }
            let k = sw.k;
            total += closed(ab, now, sw.theta);
            now = sw.theta;
            let lo = k.saturating_sub(1);
            let hi = (k + 1).min(n - 2);
            for j in lo..=hi {
                ab -= self.piece(j);
            }
            self.ev.swap(k, k + 1);
            if self.ev[k].obj == self.ev[k + 1].obj {
                // An object's own two ends: the first still opens it.
                self.ev[k].opens = true;
                self.ev[k + 1].opens = false;
            } else {
                let before = if k == 0 {
                    KState::default()
                } else {
                    self.state[k - 1]
                };
                self.state[k] = self.apply(before, &self.ev[k]);
            }
            for j in lo..=hi {
                ab += self.piece(j);
            }
            stats.swaps += 1;
            since += 1;
            if since == 512 {
                ab = self.recompute();
                since = 0;
            }
            self.stamp[k] = self.stamp[k].wrapping_add(1);
            if k > 0 {
                self.schedule(k - 1, now, b);
            }
            if k + 2 < n {
                self.schedule(k + 1, now, b);
            }
        }
        total + closed(ab, now, b)
    }
}

/// Stretches each beam panel is cut into for the kinetic sweep.
const STRETCHES: usize = 16;

/// The range of `q·u(θ)` over [a, b] (b − a < π), from its values and slopes at the ends.
fn range_over(q: DVec2, ua: DVec2, ub: DVec2, va: DVec2, vb: DVec2) -> (f64, f64) {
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

/// `∫_a^b (A cos θ + B sin θ) dθ` in the product form `2 sin(h) (A cos c + B sin c)`,
/// which keeps its digits on short intervals.
fn closed(ab: DVec2, a: f64, b: f64) -> f64 {
    let (c, h) = (0.5 * (a + b), 0.5 * (b - a));
    2.0 * h.sin() * (ab.x * c.cos() + ab.y * c.sin())
}

impl Scene {
    /// `∫ m(θ) dθ` over [0, π] exactly, by a kinetic sweep over the fixed ends of the
    /// pieces (all if `None`) and of the boxes (τ̄ of the nearest table sample, as
    /// [`CutBox::nearest`] says; boxes must lie in front of both S1's and S2's lines).
    ///
    /// Every end is a fixed point and an object's coverage is "between its two ends"
    /// whatever their order, so no panel is needed where the exact sweep of
    /// `crate::visibility::exact` cuts at every critical direction: the order is sorted once per
    /// stretch where the beam exists (and per τ̄ cell when there are boxes, whose
    /// extreme corners change at π/2), and every swap after that is one local update.
    pub fn integrate_kinetic(
        &self,
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
    ) -> (f64, KineticStats) {
        let mut objs = vec![Obj::S1, Obj::S2];
        let all: Vec<u32> = match pieces {
            Some(p) => p.to_vec(),
            None => (0..self.pieces.len() as u32).collect(),
        };
        let mut base: Vec<KEv> = Vec::with_capacity(4 + 2 * all.len());
        let ev = |point: DVec2, obj: usize| KEv {
            point,
            obj: obj as u32,
            opens: false,
        };
        for (i, o) in [(0usize, 0usize), (1, 0), (2, 1), (3, 1)] {
            base.push(ev(self.points[i], o));
        }
        for &k in &all {
            let p = self.pieces[k as usize];
            let o = objs.len();
            objs.push(Obj::Piece(p.density));
            base.push(ev(self.points[p.s as usize], o));
            base.push(ev(self.points[p.t as usize], o));
        }
        let first_box = objs.len();
        for b in 0..boxes.len() {
            objs.push(Obj::Box(b as u32));
        }
        let mut box_density = vec![0.0; boxes.len()];
        // Stretches: where the beam exists, cut at π/2 and, with boxes, at the τ̄ cells.
        let mut cuts: Vec<f64> = vec![0.5 * PI];
        let mut ns: Vec<usize> = boxes.iter().map(|b| b.tau_bar.len()).collect();
        ns.sort_unstable();
        ns.dedup();
        for n in ns {
            for i in 0..n {
                cuts.push((i as f64 + 0.5) * PI / n as f64);
            }
        }
        let mut stats = KineticStats::default();
        let mut total = 0.0;
        let mut kin = Kin {
            objs,
            box_density: &[],
            ev: Vec::new(),
            state: Vec::new(),
            stamp: Vec::new(),
            heap: Default::default(),
        };
        for (pa, pb) in self.beam_panels() {
            let mut edges = vec![pa, pb];
            edges.extend(cuts.iter().copied().filter(|&c| c > pa && c < pb));
            // Short stretches, each with only the pieces that can meet the beam in it:
            // a swap of two ends outside the beam changes nothing but costs as much
            // (measured: band 4000, 1.24M swaps in one stretch, 16 stretches fewer).
            for k in 1..STRETCHES {
                edges.push(pa + (pb - pa) * k as f64 / STRETCHES as f64);
            }
            edges.sort_by(|x, y| x.total_cmp(y));
            for w in edges.windows(2) {
                let (a, b) = (w[0], w[1]);
                if !(b > a) {
                    continue;
                }
                let mid = 0.5 * (a + b);
                let umid = u(mid);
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
                let mut evs: Vec<KEv> = base[..4].to_vec();
                for pair in base[4..].chunks_exact(2) {
                    let (x, y) = (r(pair[0].point), r(pair[1].point));
                    if x.0.min(y.0) <= outer_hi && x.1.max(y.1) >= outer_lo {
                        evs.extend_from_slice(pair);
                    }
                }
                for (bi, bx) in boxes.iter().enumerate() {
                    let t = bx.tau_at(mid);
                    box_density[bi] = if t >= 1.0 {
                        0.0
                    } else if t > 0.0 {
                        -t.ln()
                    } else {
                        f64::INFINITY
                    };
                    let (lc, hc) = bx.extreme_corners(umid);
                    evs.push(ev(lc, first_box + bi));
                    evs.push(ev(hc, first_box + bi));
                }
                kin.ev = evs;
                let densities = box_density.clone();
                let mut k2 = Kin {
                    objs: std::mem::take(&mut kin.objs),
                    box_density: &densities,
                    ev: std::mem::take(&mut kin.ev),
                    state: std::mem::take(&mut kin.state),
                    stamp: std::mem::take(&mut kin.stamp),
                    heap: std::mem::take(&mut kin.heap),
                };
                total += k2.run(a, b, &mut stats);
                kin.objs = k2.objs;
                kin.state = k2.state;
                kin.stamp = k2.stamp;
                kin.heap = k2.heap;
            }
        }
        (total, stats)
    }
}

#[cfg(test)]
mod kinetic_tests {
    use super::*;
    use crate::geometry::Segment;
    use crate::scene::SceneSegment;

    #[test]
    fn kinetic_without_panels_matches_the_panel_sweep() {
        let s1 = Segment::from_coords(0.0, 0.0, 1.0, 0.0);
        let s2 = Segment::from_coords(1.2, 2.0, -0.2, 2.0);
        for (n, seed, transparent) in [
            (0usize, 1u64, false),
            (60, 2, false),
            (200, 3, false),
            (150, 4, true),
        ] {
            let mut occ = crate::scene::generate::band_cloud(n.max(1), seed);
            if n == 0 {
                occ.clear();
            }
            if transparent {
                for (k, o) in occ.iter_mut().enumerate() {
                    if k % 2 == 0 {
                        o.t = 0.4;
                    }
                }
            }
            let prep = Prepared::new(&s1, &s2).unwrap();
            let bl: Vec<Blocker> = occ.iter().filter_map(|s| Blocker::new(&prep, s)).collect();
            let sc = Scene::new(&prep, &bl);
            let (v, _) = sc.integrate_kinetic(None, &[]);
            let want = crate::visibility::exact::form_factor(&s1, &s2, &occ);
            let f = v / (2.0 * prep.len1);
            assert!((f - want).abs() < 1e-12, "n {n}: {f} vs {want}");
            let _ = SceneSegment::opaque(s1);
        }
    }
}
