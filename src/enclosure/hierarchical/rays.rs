//! Visibility along one line segment, through the bake's hierarchy.
//!
//! A link's visibility is the kernel-weighted mean transmittance of a few segments
//! between sample points of its two ends. Along each, a cluster of the hierarchy that
//! is small against the link's beam at that place (its diameter at most the beam's
//! width there), that holds neither end and that holds occluders only is not opened
//! (a cluster with surfaces is structure, walls and furniture, whose box also covers
//! open space beside them: its mean over the box's lines would darken the rays that
//! pass through that space; the paper's clusters are clouds of small occluders): it counts for its stored
//! τ̄(θ) at the line's direction (docs/design.md §3.4), the mean transmittance of the
//! lines that cross it, which is what a beam wider than the cluster sees. Its R2(θ)
//! (the exact one, the spread of τ across those lines) over `sqrt(w(θ))` is that
//! replacement's RMS error, summed into the ray's error estimate. Other clusters are
//! opened down to their segments, crossed exactly.

use super::tree::Tree;
use crate::bake::table::{TableLayout, TableView, NO_ROW, R2_EXACT, TAU_BAR};
use crate::bake::Baked;
use crate::geometry::{Aabb, DVec2, Segment};
use crate::scene::SceneSegment;

/// What the rays read: the hierarchy, its tables and the surfaces among its segments.
pub(crate) struct Rays<'a> {
    pub baked: &'a Baked,
    pub tree: &'a Tree,
    layout: TableLayout,
    n_theta: usize,
    /// Prefix counts of surfaces in hierarchy order: a node holds surfaces when its
    /// range has some.
    surfaces_before: Vec<u32>,
}

/// Parameter of the crossing of `a + t (b − a)` with segment `s`, if they cross with
/// `t` in (0, 1).
fn crossing(a: DVec2, d: DVec2, s: &Segment) -> Option<f64> {
    let e = s.b - s.a;
    let den = d.perp_dot(e);
    if den == 0.0 {
        return None;
    }
    let w = s.a - a;
    let t = w.perp_dot(e) / den;
    let u = w.perp_dot(d) / den;
    (t > 0.0 && t < 1.0 && (0.0..=1.0).contains(&u)).then_some(t)
}

/// Transmittance of the segment `a → b` through exactly the segments of `list`
/// (surfaces in it as opaque).
pub(crate) fn through_list(a: DVec2, b: DVec2, list: &[SceneSegment]) -> f64 {
    let d = b - a;
    let mut tr = 1.0;
    for s in list {
        if crossing(a, d, &s.seg).is_some() {
            tr *= s.t;
            if tr == 0.0 {
                return 0.0;
            }
        }
    }
    tr
}

/// The segment `a + t d`, `t` in [0, 1], against boxes: the slab test with the
/// direction's inverse computed once (a ray meets thousands of boxes).
struct Slab {
    a: DVec2,
    inv: DVec2,
    flat: [bool; 2],
}

impl Slab {
    fn new(a: DVec2, d: DVec2) -> Slab {
        Slab {
            a,
            inv: DVec2::new(1.0 / d.x, 1.0 / d.y),
            flat: [d.x == 0.0, d.y == 0.0],
        }
    }

    /// Does the segment touch the closed box? (As `Aabb::clip_segment(..).is_some()`.)
    #[inline]
    fn meets(&self, b: &Aabb) -> bool {
        let (mut t0, mut t1) = (0.0f64, 1.0f64);
        for (k, (lo, hi, a, inv)) in [
            (b.min.x, b.max.x, self.a.x, self.inv.x),
            (b.min.y, b.max.y, self.a.y, self.inv.y),
        ]
        .into_iter()
        .enumerate()
        {
            if self.flat[k] {
                if a < lo || a > hi {
                    return false;
                }
            } else {
                let (p, q) = ((lo - a) * inv, (hi - a) * inv);
                t0 = t0.max(p.min(q));
                t1 = t1.min(p.max(q));
            }
        }
        t0 <= t1
    }
}

/// A depth-first stack of hierarchy nodes without allocating for the depths a
/// hierarchy has (at most 24 levels of at most 4 children), spilling to the heap
/// beyond.
struct NodeStack {
    fixed: [u32; 128],
    len: usize,
    spill: Vec<u32>,
}

impl NodeStack {
    fn new() -> NodeStack {
        NodeStack {
            fixed: [0; 128],
            len: 0,
            spill: Vec::new(),
        }
    }

    #[inline]
    fn push(&mut self, n: u32) {
        if self.len < self.fixed.len() {
            self.fixed[self.len] = n;
            self.len += 1;
        } else {
            self.spill.push(n);
        }
    }

    #[inline]
    fn pop(&mut self) -> Option<u32> {
        if let Some(n) = self.spill.pop() {
            return Some(n);
        }
        if self.len == 0 {
            return None;
        }
        self.len -= 1;
        Some(self.fixed[self.len])
    }
}

/// The beam of a link: its width at the two ends.
#[derive(Clone, Copy)]
pub(crate) struct Beam {
    pub width_a: f64,
    pub width_b: f64,
    /// Boxes the approximated clusters must not touch (the link's two ends).
    pub box_a: Aabb,
    pub box_b: Aabb,
}

impl<'a> Rays<'a> {
    pub fn new(baked: &'a Baked, tree: &'a Tree) -> Self {
        let mut surfaces_before = Vec::with_capacity(tree.surface_of.len() + 1);
        surfaces_before.push(0u32);
        for s in &tree.surface_of {
            let last = *surfaces_before.last().unwrap_or(&0);
            surfaces_before.push(last + u32::from(s.is_some()));
        }
        Rays {
            baked,
            tree,
            layout: TableLayout::of(&baked.params),
            n_theta: baked.params.n_theta as usize,
            surfaces_before,
        }
    }

    /// Where the lines of direction `d` fall in the tables' θ (period π): the lower
    /// bin, the fraction towards the next, and the unit normal of the lines.
    fn line_of(&self, d: DVec2) -> (usize, f64, DVec2) {
        let n = DVec2::new(-d.y, d.x);
        let theta = n.y.atan2(n.x).rem_euclid(std::f64::consts::PI);
        let x = theta / std::f64::consts::PI * self.n_theta as f64;
        let i = (x.floor() as usize).min(self.n_theta - 1);
        (i, x - i as f64, n / n.length())
    }

    /// A table value of row `row` at the line angle `line` ([`Rays::line_of`]),
    /// interpolated.
    fn table(&self, row: u32, kind: usize, line: (usize, f64, DVec2)) -> f64 {
        let (i, f, _) = line;
        let tables = TableView::new(&self.baked.tables, self.layout);
        // Rows of the bake's own tables, of its own kinds: always there.
        let t = tables.table(row, kind).unwrap_or_default();
        let v0 = t.get(i).copied().unwrap_or(0.0) as f64;
        let v1 = t.get((i + 1) % self.n_theta).copied().unwrap_or(0.0) as f64;
        v0 + (v1 - v0) * f
    }

    /// Transmittance of the segment `a → b` (not counting the hierarchy segments
    /// `skip`, its ends' own surfaces, nor what lies on them), with clusters replaced by τ̄ where
    /// `beam` allows (`None`: never). Returns (transmittance, error estimate, whether
    /// a table was used).
    pub fn transmittance(
        &self,
        a: DVec2,
        b: DVec2,
        skip: [u32; 2],
        beam: Option<&Beam>,
    ) -> (f64, f64, bool) {
        let h = &self.baked.hierarchy;
        let d = b - a;
        let len2 = d.length_squared();
        let slab = Slab::new(a, d);
        let (mut tr, mut err, mut used) = (1.0f64, 0.0f64, false);
        let mut line = None;
        let mut stack = NodeStack::new();
        stack.push(0);
        while let Some(n) = stack.pop() {
            let node = &h.nodes[n as usize];
            if !slab.meets(&node.bbox) {
                continue;
            }
            if !node.is_leaf() {
                let row = self.baked.table_row[n as usize];
                let r = node.seg_range();
                let holds_surfaces = self.surfaces_before[r.end] > self.surfaces_before[r.start];
                if let (Some(bm), true) = (beam, row != NO_ROW && !holds_surfaces) {
                    let bb = &node.bbox;
                    let c = bb.center();
                    let t = ((c - a).dot(d) / len2).clamp(0.0, 1.0);
                    let width = bm.width_a + (bm.width_b - bm.width_a) * t;
                    let diam = bb.size().length();
                    if diam <= width
                        && !bb.intersects_box(&bm.box_a)
                        && !bb.intersects_box(&bm.box_b)
                    {
                        let line = *line.get_or_insert_with(|| self.line_of(d));
                        let tau = self.table(row, TAU_BAR, line).clamp(0.0, 1.0);
                        // The box's width across the lines (`Aabb::width_at`).
                        let sz = bb.size();
                        let w = (sz.x * line.2.x.abs() + sz.y * line.2.y.abs()).max(1e-300);
                        let r2 = self.table(row, R2_EXACT, line).max(0.0);
                        err += tr * (r2 / w.sqrt()).min(1.0);
                        tr *= tau;
                        used = true;
                        if tr == 0.0 {
                            return (0.0, err, used);
                        }
                        continue;
                    }
                }
                for c in node.children() {
                    stack.push(c as u32);
                }
                continue;
            }
            for j in node.seg_range() {
                if self.tree.passes(j, skip) {
                    continue;
                }
                let s = &h.segments[j];
                if crossing(a, d, &s.seg).is_some() {
                    let t = if self.tree.surface_of[j].is_some() {
                        0.0
                    } else {
                        s.t
                    };
                    tr *= t;
                    if tr == 0.0 {
                        return (0.0, err, used);
                    }
                }
            }
        }
        (tr, err.min(1.0), used)
    }

    /// The crossings of `a → b` up to and including the first surface it meets (which
    /// stops any ray), except with the hierarchy segment `skip` and what lies on it,
    /// as (t, hierarchy segment), sorted by t (ties by segment order). Segments lying
    /// on one another are crossed at one t up to rounding: all of those at the first
    /// surface's t are kept, for the caller to apply S-COINCIDE.
    pub fn hits(&self, a: DVec2, b: DVec2, skip: u32) -> Vec<(f64, u32)> {
        let h = &self.baked.hierarchy;
        let d = b - a;
        let ray = Segment::new(a, b);
        // What lies on the first surface is within the rule's tolerance of it.
        let slack = 4.0 * self.tree.coincide.tol / d.length().max(f64::MIN_POSITIVE);
        let mut stop = f64::INFINITY;
        let mut out = Vec::new();
        let mut stack: Vec<u32> = vec![0];
        while let Some(n) = stack.pop() {
            let node = &h.nodes[n as usize];
            match node.bbox.clip_segment(&ray) {
                Some((t0, _)) if t0 <= stop + slack => {}
                _ => continue,
            }
            if !node.is_leaf() {
                stack.extend(node.children().map(|c| c as u32));
                continue;
            }
            for j in node.seg_range() {
                if self.tree.passes(j, [skip, skip]) {
                    continue;
                }
                if let Some(t) = crossing(a, d, &h.segments[j].seg) {
                    out.push((t, j as u32));
                    if self.tree.surface_of[j].is_some() {
                        stop = stop.min(t);
                    }
                }
            }
        }
        out.retain(|&(t, _)| t <= stop + slack);
        out.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        out
    }
}
