//! Segments lying on a surface (formats/scene.md §10, S-COINCIDE): the other face of a
//! two-sided plate, a surface's twin, an occluder lying on it, a surface facing the
//! same way over it.
//!
//! A line meets segments that lie on one another at one point, so which comes first is
//! a definition, not geometry, and rounding decides it if nothing else does: a plate
//! whose faces were cut separately (ends an ulp apart) then sees itself, its face
//! facing the other across nothing, with a view factor near 1 both ways, and the
//! solve creates energy. The rule of the scene format decides instead: two segments lie
//! on one another when every end of each is within `tol` of the other's line and they
//! share a stretch longer than `tol`, with `tol` = [`REL_SLACK`] × the scene's extent,
//! as the matrix does. Then
//!
//! - two surfaces lying on one another never exchange light (S-PLATE, S-OVERLAP);
//! - nothing lying on a surface blocks a line that leaves or reaches it there
//!   (S-COINCIDE, S-ONSURFACE): the rays, shafts and exact sweeps of a pair skip the
//!   segments lying on either end;
//! - a line that reaches a plate from either side ends on the face turned toward it.

use crate::bake::Hierarchy;
use crate::geometry::tolerance::REL_SLACK;
use crate::geometry::{cross, Aabb, DVec2, Segment};

/// Per surface, the hierarchy segments lying on it.
pub(crate) struct Coincident {
    /// CSR offsets into `on`, per surface (length surfaces + 1).
    start: Vec<u32>,
    on: Vec<u32>,
    /// Per hierarchy segment: whether it lies on some surface (the common case, false,
    /// costs the rays one load).
    pub lies_on_surface: Vec<bool>,
    /// The rule's tolerance, in scene units.
    pub tol: f64,
}

/// The tolerance of the rule: [`REL_SLACK`] × the largest extent of the segments that
/// can block (surfaces and occluders with `t < 1`), the matrix's scale.
pub(crate) fn tolerance(h: &Hierarchy) -> f64 {
    let (lo, hi) = h
        .segments
        .iter()
        .filter(|s| s.t < 1.0)
        .fold((DVec2::INFINITY, DVec2::NEG_INFINITY), |(lo, hi), s| {
            (lo.min(s.seg.a).min(s.seg.b), hi.max(s.seg.a).max(s.seg.b))
        });
    let extent = (hi - lo).max_element();
    REL_SLACK * if extent.is_finite() { extent } else { 0.0 }
}

/// Do `s` and `t` lie on one another: every end within `tol` of the other's line and a
/// common stretch longer than `tol`?
pub(crate) fn lie_on_one_another(s: &Segment, t: &Segment, tol: f64) -> bool {
    let near = |l: &Segment, p: DVec2| cross(l.b - l.a, p - l.a).abs() <= tol * l.length();
    if !(near(s, t.a) && near(s, t.b) && near(t, s.a) && near(t, s.b)) {
        return false;
    }
    let d = (s.b - s.a) / s.length();
    let (p, q) = ((t.a - s.a).dot(d), (t.b - s.a).dot(d));
    let lo = p.min(q).max(0.0);
    let hi = p.max(q).min(s.length());
    hi - lo > tol
}

impl Coincident {
    /// For every surface (its hierarchy segment `hseg_of[i]`), the hierarchy segments
    /// lying on it, found through the hierarchy's boxes.
    pub fn find(h: &Hierarchy, hseg_of: &[u32]) -> Coincident {
        let tol = tolerance(h);
        let mut start = Vec::with_capacity(hseg_of.len() + 1);
        let mut on = Vec::new();
        let mut lies_on_surface = vec![false; h.segments.len()];
        let mut stack = Vec::new();
        start.push(0);
        for &j in hseg_of {
            let s = h.segments[j as usize].seg;
            let grown = Aabb::from_segment(&s);
            let grown = Aabb {
                min: grown.min - DVec2::splat(tol),
                max: grown.max + DVec2::splat(tol),
            };
            stack.clear();
            stack.push(0usize);
            let first = on.len();
            while let Some(n) = stack.pop() {
                let node = &h.nodes[n];
                if !node.bbox.intersects_box(&grown) {
                    continue;
                }
                if !node.is_leaf() {
                    stack.extend(node.children());
                    continue;
                }
                for k in node.seg_range() {
                    if k != j as usize && lie_on_one_another(&s, &h.segments[k].seg, tol) {
                        on.push(k as u32);
                        lies_on_surface[k] = true;
                    }
                }
            }
            // Hierarchy order, whatever the walk's.
            on[first..].sort_unstable();
            start.push(on.len() as u32);
        }
        Coincident {
            start,
            on,
            lies_on_surface,
            tol,
        }
    }

    /// The hierarchy segments lying on surface `i`.
    pub fn on(&self, i: usize) -> &[u32] {
        &self.on[self.start[i] as usize..self.start[i + 1] as usize]
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        (self.start.len() + self.on.len()) * 4 + self.lies_on_surface.len()
    }
}
