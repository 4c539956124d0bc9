//! The visible measure at one direction, `m(θ) = ∫ χ V dρ` (docs/design.md §5.1, §5.2).
//!
//! At a direction θ the lines meeting S1' and S2' form one ρ-interval, the *beam*. What
//! a cut puts on those lines is a set of ρ-intervals: exact occluder pieces with their
//! transmittance, and approximated clusters with τ̄ at θ. `m(θ)` is then one sort and one
//! pass in ρ, `O(k log k)` in what meets the beam: what the error estimate samples.

use super::pieces::{CutBox, Piece, RequestPieces};
use crate::geometry::tolerance::MIN_DENSITY;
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
    box_corners: Vec<DVec2>,
}

/// The transmittance of a stretch of line under `opaque` opaque intervals and a summed
/// density.
fn visibility(opaque: i32, density: f64) -> f64 {
    if opaque > 0 {
        0.0
    } else if density > MIN_DENSITY {
        (-density).exp()
    } else {
        1.0
    }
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
        sc.ends
            .sort_unstable_by(|x, y| x.rho.total_cmp(&y.rho).then(x.point.cmp(&y.point)));
        let pt = |i: u32| -> DVec2 {
            let i = i as usize;
            if i < self.points.len() {
                self.points[i]
            } else {
                sc.box_corners[i - self.points.len()]
            }
        };
        let (mut opaque, mut density) = (0i32, 0.0f64);
        let (mut prev, mut prev_pt) = (lo.0, lo.1);
        let mut m = 0.0;
        let mut ab = DVec2::ZERO;
        for e in sc.ends.iter() {
            let w = visibility(opaque, density);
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
        let w = visibility(opaque, density);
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
        let (lc, hc) = bx.extreme_corners(uu);
        let start = lc.dot(uu).max(lo.0);
        let end = hc.dot(uu).min(hi.0);
        (end > start && self.box_between(bx, uu, 0.5 * (start + end))).then_some((start, end))
    }
}
