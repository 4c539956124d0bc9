//! The visible measure at one direction, `m(θ) = ∫ χ V dρ` (docs/design.md §5.1, §5.2).
//!
//! At a direction θ the lines meeting S1' and S2' form one ρ-interval, the *beam*. What
//! a cut puts on those lines is a set of ρ-intervals: exact occluder pieces with their
//! transmittance, and approximated clusters with τ̄ at θ. `m(θ)` is then one sort and one
//! pass in ρ, linear in what meets the beam (a bucket sort over the beam's ρ-range,
//! `sort_in_range`): what the error estimate samples.

use super::coverage::Coverage;
use super::pieces::{CutBox, Piece, RequestPieces};
use super::sort::{sort_in_range, sort_key};
use crate::geometry::{u, DVec2};

/// One end of a ρ-interval at the direction being evaluated.
#[derive(Clone, Copy)]
struct IntervalEnd {
    rho: f64,
    /// The fixed point it follows (an index into the points, or past them: a box corner).
    point: u32,
    /// +1 / -1 opaque count change, 0 for density.
    opaque: i32,
    density: f64,
}

/// Buffers reused from one direction to the next.
#[derive(Default)]
pub(crate) struct Scratch {
    ends: Vec<IntervalEnd>,
    /// The sort keys of `ends`: (ρ, point) in the high bits, the end's index in the
    /// low 32 (see `sort_key`).
    order: Vec<u128>,
    box_corners: Vec<DVec2>,
    /// `sort_in_range`'s buffers: the keys scattered by bucket, each key's bucket,
    /// and the buckets' starts.
    spread: Vec<u128>,
    bucket: Vec<u32>,
    starts: Vec<u32>,
}

impl RequestPieces {
    /// `m(θ)` for the given pieces (all if `None`) and boxes, and the `(A, B)` with
    /// `m = A cos θ + B sin θ` near θ (meaningful only without boxes); optionally the
    /// running integral `∫_lo^ρ χV` at every breakpoint `ρ` (a piecewise-linear function
    /// of ρ, for attributing differences to the ρ-span of a cluster).
    pub(crate) fn eval_profile(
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
        sc.ends.clear();
        sc.box_corners.clear();
        self.push_intervals(theta, uu, (lo, hi), pieces, boxes, sc);
        sc.order.clear();
        sc.order.extend(
            sc.ends
                .iter()
                .enumerate()
                .map(|(i, e)| sort_key(e.rho, e.point, i)),
        );
        let ends = &sc.ends;
        sort_in_range(
            &mut sc.order,
            |i| ends[i].rho,
            (lo.0, hi.0),
            &mut sc.spread,
            &mut sc.bucket,
            &mut sc.starts,
        );
        let pt = |i: u32| -> DVec2 {
            let i = i as usize;
            if i < self.points.len() {
                self.points[i]
            } else {
                sc.box_corners[i - self.points.len()]
            }
        };
        // The ends are clipped to the beam: the walk starts inside it.
        let mut cover = Coverage::CLEAR_BEAM;
        let (mut prev, mut prev_pt) = (lo.0, lo.1);
        let mut m = 0.0;
        let mut ab = DVec2::ZERO;
        for &k in sc.order.iter() {
            let e = &sc.ends[(k & 0xffff_ffff) as usize];
            let w = cover.transmittance();
            if w > 0.0 && e.rho > prev {
                m += w * (e.rho - prev);
                ab += (pt(e.point) - pt(prev_pt)) * w;
            }
            cover.block += e.opaque;
            cover.density += e.density;
            prev = e.rho;
            prev_pt = e.point;
            if let Some(p) = profile.as_deref_mut() {
                p.push((prev, m));
            }
        }
        let w = cover.transmittance();
        if w > 0.0 && hi.0 > prev {
            m += w * (hi.0 - prev);
            ab += (pt(hi.1) - pt(prev_pt)) * w;
        }
        if let Some(p) = profile {
            p.push((hi.0, m));
        }
        (m, ab)
    }

    /// The ρ-intervals of the pieces and boxes at θ, clipped to the beam `(lo, hi)`, as
    /// unsorted ends in `sc.ends`.
    fn push_intervals(
        &self,
        theta: f64,
        uu: DVec2,
        (lo, hi): ((f64, u32), (f64, u32)),
        pieces: Option<&[u32]>,
        boxes: &[CutBox],
        sc: &mut Scratch,
    ) {
        let push = |sc: &mut Scratch, a: (f64, u32), b: (f64, u32), density: f64| {
            let start = if a.0 > lo.0 { a } else { lo };
            let end = if b.0 < hi.0 { b } else { hi };
            if end.0 > start.0 {
                let opaque = density == f64::INFINITY;
                sc.ends.push(IntervalEnd {
                    rho: start.0,
                    point: start.1,
                    opaque: opaque as i32,
                    density: if opaque { 0.0 } else { density },
                });
                sc.ends.push(IntervalEnd {
                    rho: end.0,
                    point: end.1,
                    opaque: -(opaque as i32),
                    density: if opaque { 0.0 } else { -density },
                });
            }
        };
        let one = |sc: &mut Scratch, p: &Piece| {
            let rs = (self.points[p.start as usize].dot(uu), p.start);
            let rt = (self.points[p.end as usize].dot(uu), p.end);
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
            let base = (self.points.len() + sc.box_corners.len()) as u32;
            sc.box_corners.push(lc);
            sc.box_corners.push(hc);
            let density = if tau > 0.0 { -tau.ln() } else { f64::INFINITY };
            push(sc, (rl, base), (rh, base + 1), density);
        }
    }

    /// The ρ-span that an approximated box multiplies at θ (clipped to the beam), if
    /// it lies between S1' and S2' there.
    pub(crate) fn box_span(&self, bx: &CutBox, theta: f64) -> Option<(f64, f64)> {
        let uu = u(theta);
        let (lo, hi) = self.beam(uu)?;
        self.box_span_in(bx, uu, (lo.0, hi.0))
    }

    /// The beam's ρ-range at θ and the normal `u(θ)`: computed once for many boxes by
    /// [`RequestPieces::box_span_in`].
    pub(crate) fn beam_range(&self, theta: f64) -> Option<(DVec2, (f64, f64))> {
        let uu = u(theta);
        let (lo, hi) = self.beam(uu)?;
        Some((uu, (lo.0, hi.0)))
    }

    /// [`RequestPieces::box_span`] inside a beam range from
    /// [`RequestPieces::beam_range`].
    pub(crate) fn box_span_in(
        &self,
        bx: &CutBox,
        uu: DVec2,
        (lo, hi): (f64, f64),
    ) -> Option<(f64, f64)> {
        let (lc, hc) = bx.extreme_corners(uu);
        let start = lc.dot(uu).max(lo);
        let end = hc.dot(uu).min(hi);
        (end > start && self.box_between(bx, uu, 0.5 * (start + end))).then_some((start, end))
    }
}
