//! Pairs of nodes that see each other entirely, proved without rays, where the nodes'
//! surfaces face into one convex region: the walls of an empty room, the arcs of a
//! convex enclosure (docs/design.md §11).
//!
//! A node is *inward* when every end point of its surfaces lies in the closed front
//! half-plane of each of its surfaces: the surfaces then lie on the boundary of the
//! convex region `K` those half-planes bound, facing into it. For a pair `p`, `q`
//! where each end is flat ([`super::tree::RNode::flat`]) or inward with the other's
//! end points inside its `K`, every segment from a surface of one to a surface of the
//! other runs inside both regions (or along a boundary line, a null set of lines), so
//! no surface of either blocks it; a flat end cannot block its own lines at all. Then
//! only other segments can, and they must meet the interior of the convex hull of the
//! two nodes' end points, which holds every such segment: if none does, the pair's
//! visibility is exactly 1.

use super::rays::Rays;
use super::shaft;
use super::tree::Tree;
use crate::geometry::{DVec2, Segment};

/// A node is tested for being inward only up to this many surfaces (the test is
/// quadratic in them): beyond, pairs are links of the far field or split anyway.
const MAX_SURFACES: usize = 64;

/// Per node: its end points' convex hull when the node is inward (module docs).
pub(crate) struct Convex {
    /// Per node: the range of `points` holding its hull (counter-clockwise); empty
    /// when the node is not inward, has too many surfaces, or is an element.
    range: Vec<(u32, u32)>,
    points: Vec<DVec2>,
}

/// How far off a half-plane a point may be and still count as on it: of the
/// rounding of coordinates, far below the shaft's shrinking (10⁻⁹ of its size).
fn slack(scale: f64) -> f64 {
    1e-12 * scale
}

impl Convex {
    /// The inward clusters of `t` with their hulls.
    pub fn of(t: &Tree) -> Convex {
        let mut range = vec![(0u32, 0u32); t.nodes.len()];
        let mut points = Vec::new();
        for (id, nd) in t.nodes.iter().enumerate() {
            if nd.surface.is_some() || nd.flat.is_some() {
                continue;
            }
            let surfs = surfaces(t, id as u32);
            if surfs.len() > MAX_SURFACES {
                continue;
            }
            let ends: Vec<DVec2> = surfs.iter().flat_map(|s| [s.a, s.b]).collect();
            let hull = shaft::hull(ends);
            let eps = slack(nd.radius + nd.centre.abs().max_element());
            if surfs
                .iter()
                .all(|s| hull.iter().all(|&v| s.side(v) >= -eps))
            {
                let start = points.len() as u32;
                points.extend_from_slice(&hull);
                range[id] = (start, points.len() as u32);
            }
        }
        Convex { range, points }
    }

    /// Bytes held.
    pub fn bytes(&self) -> usize {
        self.range.len() * 8 + self.points.len() * 16
    }

    fn hull(&self, n: u32) -> &[DVec2] {
        let (a, b) = self.range[n as usize];
        &self.points[a as usize..b as usize]
    }

    /// Proved: every line between the surfaces of `p` and of `q` (the parts that face
    /// each other) is unblocked (module docs). `false` means only "not proved".
    pub fn clear(&self, t: &Tree, rays: &Rays, p: u32, q: u32) -> bool {
        let (Some(hp), Some(hq)) = (self.end_points(t, p), self.end_points(t, q)) else {
            return false;
        };
        let (np, nq) = (&t.nodes[p as usize], &t.nodes[q as usize]);
        let eps = slack(
            np.radius + nq.radius + np.centre.abs().max_element() + nq.centre.abs().max_element(),
        );
        // An inward end must hold the other's end points in its region.
        for (n, other) in [(p, &hq), (q, &hp)] {
            if t.nodes[n as usize].flat.is_some() {
                continue;
            }
            for s in surfaces(t, n) {
                if other.iter().any(|&v| s.side(v) < -eps) {
                    return false;
                }
            }
        }
        let mut all = hp;
        all.extend_from_slice(&hq);
        let poly = shaft::hull(all);
        if poly.len() < 3 {
            return false;
        }
        let member = |j: usize| {
            t.surface_of[j].is_some() && {
                let j = j as u32;
                np.hsegs.contains(&j) || nq.hsegs.contains(&j)
            }
        };
        shaft::polygon_clear(rays, &poly, member)
    }

    /// The points whose hull holds node `n`'s surfaces, if `n` is flat or inward.
    fn end_points(&self, t: &Tree, n: u32) -> Option<Vec<DVec2>> {
        let nd = &t.nodes[n as usize];
        if let Some(f) = nd.flat {
            return Some(vec![f.a, f.b]);
        }
        let h = self.hull(n);
        (!h.is_empty()).then(|| h.to_vec())
    }
}

/// The surfaces of node `n`, in hierarchy order.
fn surfaces(t: &Tree, n: u32) -> Vec<Segment> {
    let r = &t.nodes[n as usize].hsegs;
    (r.start..r.end)
        .filter_map(|j| t.surface_of[j as usize].map(|s| t.seg[s as usize]))
        .collect()
}
