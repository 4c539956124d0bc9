//! Shaft culling (Haines and Wallace) for a link between two elements: the segments
//! that meet the interior of the convex hull of the two fronts-facing parts are the
//! only ones that can block a line between them. None: the pair sees itself entirely,
//! exactly. Some: they are the occluders the exact form factor needs, and no others.

use super::rays::Rays;
use crate::geometry::{Aabb, DVec2, Segment};
use crate::scene::SceneSegment;

/// The convex hull of `pts`, counter-clockwise (Andrew's monotone chain).
pub(crate) fn hull(mut pts: Vec<DVec2>) -> Vec<DVec2> {
    pts.sort_by(|a, b| a.x.total_cmp(&b.x).then(a.y.total_cmp(&b.y)));
    pts.dedup();
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: DVec2, a: DVec2, b: DVec2| (a - o).perp_dot(b - o);
    let mut h: Vec<DVec2> = Vec::with_capacity(2 * pts.len());
    for pass in 0..2 {
        let start = h.len();
        let it: Box<dyn Iterator<Item = &DVec2>> = if pass == 0 {
            Box::new(pts.iter())
        } else {
            Box::new(pts.iter().rev())
        };
        for &p in it {
            while h.len() >= start + 2 && cross(h[h.len() - 2], h[h.len() - 1], p) <= 0.0 {
                h.pop();
            }
            h.push(p);
        }
        h.pop();
    }
    h
}

/// A convex polygon as inward half-planes `n · x >= c`, shrunk by `eps` (0: the polygon
/// itself, as the exact pair's hull wants: a blocker on its boundary blocks nothing inside).
pub(super) struct Shaft {
    planes: Vec<(DVec2, f64)>,
    bbox: Aabb,
}

impl Shaft {
    pub(super) fn new(poly: &[DVec2], eps: f64) -> Option<Shaft> {
        if poly.len() < 3 {
            return None;
        }
        let mut planes = Vec::with_capacity(poly.len());
        let mut bbox = Aabb::EMPTY;
        for i in 0..poly.len() {
            let (a, b) = (poly[i], poly[(i + 1) % poly.len()]);
            let e = b - a;
            let len = e.length();
            if len == 0.0 {
                continue;
            }
            let n = DVec2::new(-e.y, e.x) / len; // inward for a counter-clockwise polygon
            planes.push((n, n.dot(a) + eps));
            bbox = bbox.grow_point(a);
        }
        Some(Shaft { planes, bbox })
    }

    /// Does the box possibly meet the shaft? (Separating axes of the shaft's edges.)
    fn meets_box(&self, b: &Aabb) -> bool {
        if !self.bbox.intersects_box(b) {
            return false;
        }
        let corners = b.corners();
        self.planes
            .iter()
            .all(|(n, c)| corners.iter().any(|p| n.dot(*p) > *c))
    }

    /// Does the segment meet the (shrunk) shaft's interior?
    fn meets_segment(&self, s: &Segment) -> bool {
        self.inside(s).is_some()
    }

    /// The part of `s` inside the (shrunk) shaft, if it has a length.
    pub(super) fn clip(&self, s: &Segment) -> Option<Segment> {
        let (t0, t1) = self.inside(s)?;
        let d = s.b - s.a;
        Some(Segment::new(s.a + d * t0, s.a + d * t1))
    }

    /// Cyrus–Beck clipping: the parameters `t0 < t1` of the part of `s` inside.
    fn inside(&self, s: &Segment) -> Option<(f64, f64)> {
        let d = s.b - s.a;
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (n, c) in &self.planes {
            let f0 = n.dot(s.a) - c;
            let fd = n.dot(d);
            if fd == 0.0 {
                if f0 <= 0.0 {
                    return None;
                }
                continue;
            }
            let t = -f0 / fd;
            if fd > 0.0 {
                t0 = t0.max(t);
            } else {
                t1 = t1.min(t);
            }
            if t0 >= t1 {
                return None;
            }
        }
        Some((t0, t1))
    }
}

/// Walk the hierarchy segments that can block the lines between the fronts of `s1`
/// and `s2` (occluders with transmittance below 1, surfaces as opaque) and meet their
/// shaft, giving each (its index and itself) to `f` until `f` returns false; `None`
/// when the two do not face each other at all.
fn for_each_in_shaft(
    rays: &Rays,
    s1: &Segment,
    s2: &Segment,
    f: impl FnMut(usize, SceneSegment) -> bool,
) -> Option<()> {
    let (a, b) = (s1.clip_front(s2)?, s2.clip_front(s1)?);
    let poly = hull(vec![a.a, a.b, b.a, b.b]);
    let scale = (s1.length() + s2.length()).max(a.a.distance(b.a));
    let shaft = Shaft::new(&poly, 1e-9 * scale)?;
    walk(rays, &shaft, f);
    Some(())
}

/// Give `f` each hierarchy segment that can block (an occluder with transmittance below
/// 1, a surface as opaque) and meets `shaft`, with its index, until `f` returns false;
/// false if it did.
fn walk(rays: &Rays, shaft: &Shaft, mut f: impl FnMut(usize, SceneSegment) -> bool) -> bool {
    let h = &rays.baked.hierarchy;
    let mut stack = vec![0u32];
    while let Some(n) = stack.pop() {
        let node = &h.nodes[n as usize];
        if !shaft.meets_box(&node.bbox) {
            continue;
        }
        if !node.is_leaf() {
            stack.extend(node.children().map(|c| c as u32));
            continue;
        }
        for j in node.seg_range() {
            let s = h.segments[j];
            let surface = rays.tree.surface_of[j].is_some();
            if (s.t < 1.0 || surface) && shaft.meets_segment(&s.seg) {
                let t = if surface { 0.0 } else { s.t };
                if !f(j, SceneSegment { seg: s.seg, t }) {
                    return false;
                }
            }
        }
    }
    true
}

/// Proved: no segment that can block (an occluder with transmittance below 1, a
/// surface) meets the interior of the convex polygon `poly` (counter-clockwise),
/// shrunk by 10⁻⁹ of its size, except those `member` accepts (the pair's own
/// surfaces, which the caller has shown cannot block).
pub(crate) fn polygon_clear(rays: &Rays, poly: &[DVec2], member: impl Fn(usize) -> bool) -> bool {
    let bbox = poly.iter().fold(Aabb::EMPTY, |b, &p| b.grow_point(p));
    let scale = bbox.size().max_element();
    let Some(shaft) = Shaft::new(poly, 1e-9 * scale) else {
        return false;
    };
    walk(rays, &shaft, |j, _| member(j))
}

/// The segments that can block the lines between `s1` and `s2` (except the hierarchy
/// segments `skip`, the pair itself, and what lies on them), surfaces as opaque; `None` when the two do not
/// face each other at all.
pub(crate) fn blockers(
    rays: &Rays,
    s1: &Segment,
    s2: &Segment,
    skip: [u32; 2],
) -> Option<Vec<SceneSegment>> {
    let mut out = Vec::new();
    for_each_in_shaft(rays, s1, s2, |j, s| {
        if !rays.tree.passes(j, skip) {
            out.push(s);
        }
        true
    })?;
    Some(out)
}

/// Proved: every line between the fronts of the flat spans `s1` and `s2` (that face
/// each other at least in part) is unblocked. Any occluder (transmittance below 1) or
/// surface meeting the interior of their shaft fails the proof. The spans' own
/// members lie on the shaft's boundary, outside its shrunk interior, and a flat node
/// cannot block its own lines (they leave its line toward its front).
pub(crate) fn clear(rays: &Rays, s1: &Segment, s2: &Segment) -> bool {
    let mut met = false;
    let faced = for_each_in_shaft(rays, s1, s2, |_, _| {
        met = true;
        false
    });
    faced.is_some() && !met
}
