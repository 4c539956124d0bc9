//! "Certainly blocked": a conservative, exact test that no line joins two nodes.
//!
//! Between rooms, most node pairs see nothing of each other, but rays only ever
//! *sample* that: all-blocked rays keep an uncertainty of `1/(n+1)`, and such pairs
//! refined down to the elements. Here a pair is proved blocked instead: one opaque
//! *wall line* (a chain of opaque segments that touch end to end on one line, as the
//! pieces of a wall face do) crosses the whole shaft between the two nodes.
//!
//! With the chain's line `n·x = c` (its pieces within `dev` of it) and a margin
//! `m > dev`, the pair is blocked when every point of one node (the corners of a
//! cluster's box, the end points of an element) lies beyond `+m`, every point of the
//! other beyond `−m`, and the convex hull of the two point sets meets the strip
//! `|n·x − c| ≤ m` only between the chain's ends. Every segment from one node to the
//! other then cuts the strip from side to side strictly between the chain's ends, so
//! it separates the chain's two ends within the strip, and the chain, connected and
//! inside the strip, must meet it. The extremes of hull ∩ strip along the line lie on
//! the hull's edges, which join a point of one node to a point of the other: they are
//! among the crossings of the segments joining them with the two strip lines.
//!
//! Candidates: a blocking chain's chord crosses the segment between the two nodes'
//! centroids (that segment lies in the hull), so only the chains whose chords it
//! crosses are tried, found through a box tree over the chords.

use super::rays::Rays;
use crate::geometry::{Aabb, DVec2, Segment};
use std::collections::HashMap;

/// No child: a leaf of the chains' tree.
const NONE: u32 = u32::MAX;

/// One wall line: its chord from end `a` along unit `u` for `len`, the line's normal
/// `n` (`n·a = c`) and how far any of its pieces' end points lies off the chord.
#[derive(Clone, Copy, Debug)]
struct Chain {
    a: DVec2,
    u: DVec2,
    n: DVec2,
    c: f64,
    len: f64,
    dev: f64,
}

/// The scene's opaque segments joined into wall lines, with a bounding-box tree over
/// the chains' chords (far fewer than the segments: one per wall face).
pub(crate) struct Walls {
    chains: Vec<Chain>,
    /// The chains in tree order; a leaf holds a range of it.
    order: Vec<u32>,
    nodes: Vec<BNode>,
}

/// A node of the chains' tree: two children (`left`, `left + 1`) or a leaf.
#[derive(Clone, Copy, Debug)]
struct BNode {
    bbox: Aabb,
    left: u32,
    start: u32,
    end: u32,
}

/// Chains per leaf of the tree.
const LEAF: usize = 4;

/// Builds the subtree over `order[lo..hi]` (split at the median of the chords'
/// midpoints along the box's longer side) into `nodes[at]`.
fn build(chains: &[Chain], order: &mut [u32], lo: usize, nodes: &mut Vec<BNode>, at: usize) {
    let bbox = order.iter().fold(Aabb::EMPTY, |b, &c| {
        let ch = &chains[c as usize];
        b.grow_point(ch.a).grow_point(ch.a + ch.u * ch.len)
    });
    let (start, end) = (lo as u32, (lo + order.len()) as u32);
    if order.len() <= LEAF {
        nodes[at] = BNode {
            bbox,
            left: NONE,
            start,
            end,
        };
        return;
    }
    let sz = bbox.size();
    let key = |c: &u32| {
        let ch = &chains[*c as usize];
        let m = ch.a + ch.u * (0.5 * ch.len);
        if sz.x >= sz.y {
            m.x
        } else {
            m.y
        }
    };
    order.sort_by(|a, b| key(a).total_cmp(&key(b)).then(a.cmp(b)));
    let mid = order.len() / 2;
    let left = nodes.len();
    nodes.push(nodes[at]);
    nodes.push(nodes[at]);
    nodes[at] = BNode {
        bbox,
        left: left as u32,
        start,
        end,
    };
    let (l, r) = order.split_at_mut(mid);
    build(chains, l, lo, nodes, left);
    build(chains, r, lo + mid, nodes, left + 1);
}

fn find(parent: &mut [u32], mut i: u32) -> u32 {
    while parent[i as usize] != i {
        let p = parent[parent[i as usize] as usize];
        parent[i as usize] = p;
        i = p;
    }
    i
}

/// Two directions on one line, to the rounding of their coordinates.
fn collinear(a: &Segment, b: &Segment) -> bool {
    let (da, db) = (a.b - a.a, b.b - b.a);
    let cross = da.perp_dot(db).abs();
    // They share an end point, so parallel is collinear; the chain's `dev` measures
    // how far the rounding lets its pieces wander off its chord.
    cross <= 1e-12 * da.length() * db.length()
}

impl Walls {
    /// Chains of the opaque segments (`t = 0` occluders and surfaces, which block
    /// both ways) among `segs`: two join when they share an end point exactly and lie
    /// on one line.
    pub fn new(segs: &[(Segment, bool)]) -> Walls {
        let n = segs.len();
        let mut parent: Vec<u32> = (0..n as u32).collect();
        let key = |p: DVec2| ((p.x + 0.0).to_bits(), (p.y + 0.0).to_bits());
        let mut at: HashMap<(u64, u64), Vec<u32>> = HashMap::new();
        let usable = |j: usize| segs[j].1 && segs[j].0.length() > 0.0;
        for (j, (s, _)) in segs.iter().enumerate() {
            if usable(j) {
                at.entry(key(s.a)).or_default().push(j as u32);
                at.entry(key(s.b)).or_default().push(j as u32);
            }
        }
        for js in at.values() {
            for (x, &i) in js.iter().enumerate() {
                for &k in &js[x + 1..] {
                    if collinear(&segs[i as usize].0, &segs[k as usize].0) {
                        let (ri, rk) = (find(&mut parent, i), find(&mut parent, k));
                        // The smaller root wins: the partition's ids do not depend
                        // on the map's order.
                        let (lo, hi) = (ri.min(rk), ri.max(rk));
                        parent[hi as usize] = lo;
                    }
                }
            }
        }
        let mut id_of_root: HashMap<u32, u32> = HashMap::new();
        let mut members: Vec<Vec<u32>> = Vec::new();
        for j in 0..n {
            if !usable(j) {
                continue;
            }
            let r = find(&mut parent, j as u32);
            let id = *id_of_root.entry(r).or_insert_with(|| {
                members.push(Vec::new());
                members.len() as u32 - 1
            });
            members[id as usize].push(j as u32);
        }
        let chains: Vec<Chain> = members
            .iter()
            .map(|m| {
                let s0 = segs[m[0] as usize].0;
                let u0 = (s0.b - s0.a).normalize();
                let pts = || {
                    m.iter()
                        .flat_map(|&j| [segs[j as usize].0.a, segs[j as usize].0.b])
                };
                let proj = |p: DVec2| u0.dot(p - s0.a);
                let lo = pts().fold(s0.a, |x, p| if proj(p) < proj(x) { p } else { x });
                let hi = pts().fold(s0.a, |x, p| if proj(p) > proj(x) { p } else { x });
                let len = hi.distance(lo);
                let u = (hi - lo) / len;
                let nrm = DVec2::new(-u.y, u.x);
                let c = nrm.dot(lo);
                let dev = pts().map(|p| (nrm.dot(p) - c).abs()).fold(0.0, f64::max);
                Chain {
                    a: lo,
                    u,
                    n: nrm,
                    c,
                    len,
                    dev,
                }
            })
            .collect();
        let mut order: Vec<u32> = (0..chains.len() as u32).collect();
        let mut nodes = Vec::new();
        if !chains.is_empty() {
            let empty = BNode {
                bbox: Aabb::EMPTY,
                left: NONE,
                start: 0,
                end: 0,
            };
            nodes.push(empty);
            build(&chains, &mut order, 0, &mut nodes, 0);
        }
        Walls {
            chains,
            order,
            nodes,
        }
    }

    /// The walls of the hierarchy the rays read.
    pub fn of(rays: &Rays) -> Walls {
        let h = &rays.baked.hierarchy;
        let segs: Vec<(Segment, bool)> = h
            .segments
            .iter()
            .enumerate()
            .map(|(j, s)| (s.seg, s.t == 0.0 || rays.tree.surface_of[j].is_some()))
            .collect();
        Walls::new(&segs)
    }

    /// Bytes held (for the memory report).
    pub fn bytes(&self) -> usize {
        self.chains.len() * std::mem::size_of::<Chain>()
            + self.order.len() * 4
            + self.nodes.len() * std::mem::size_of::<BNode>()
    }

    /// Number of wall lines.
    #[cfg(test)]
    pub fn len(&self) -> usize {
        self.chains.len()
    }

    /// Is every line from a point of `p`'s convex hull to one of `q`'s crossed by an
    /// opaque chain? `cp`, `cq`: a point inside each hull (where candidates are
    /// looked for: a blocking chain's chord crosses the segment between them).
    /// `false` means "not proved", never "visible".
    pub fn blocked(&self, p: &[DVec2], q: &[DVec2], cp: DVec2, cq: DVec2) -> bool {
        if self.nodes.is_empty() {
            return false;
        }
        let ray = Segment::new(cp, cq);
        let d = cq - cp;
        let mut stack: Vec<u32> = Vec::with_capacity(64);
        stack.push(0);
        while let Some(nid) = stack.pop() {
            let node = &self.nodes[nid as usize];
            if node.bbox.clip_segment(&ray).is_none() {
                continue;
            }
            if node.left != NONE {
                stack.push(node.left + 1);
                stack.push(node.left);
                continue;
            }
            for &c in &self.order[node.start as usize..node.end as usize] {
                let ch = &self.chains[c as usize];
                if meets(cp, d, ch.a, ch.a + ch.u * ch.len) && separates(ch, p, q) {
                    return true;
                }
            }
        }
        false
    }

    /// [`Walls::blocked`] with every chain tried (for the tests: the candidates'
    /// search must not be what makes the answer right).
    #[cfg(test)]
    pub fn blocked_by_any(&self, p: &[DVec2], q: &[DVec2]) -> bool {
        self.chains.iter().any(|c| separates(c, p, q))
    }
}

/// Does `a + t d`, t in [0, 1], meet the segment `s0 s1` (ends included)?
fn meets(a: DVec2, d: DVec2, s0: DVec2, s1: DVec2) -> bool {
    let e = s1 - s0;
    let den = d.perp_dot(e);
    if den == 0.0 {
        return false;
    }
    let w = s0 - a;
    let t = w.perp_dot(e) / den;
    let v = w.perp_dot(d) / den;
    (0.0..=1.0).contains(&t) && (0.0..=1.0).contains(&v)
}

/// The module's test for one chain (module docs).
fn separates(ch: &Chain, p: &[DVec2], q: &[DVec2]) -> bool {
    if p.is_empty() || q.is_empty() {
        return false;
    }
    // Rounding in `n·x − c` and in the crossings is of the coordinates' size times
    // 1e-16; the margin is far above it.
    let size = p
        .iter()
        .chain(q)
        .chain([&ch.a])
        .map(|x| x.x.abs().max(x.y.abs()))
        .fold(ch.len, f64::max);
    let eps = 1e-9 * size;
    let m = ch.dev + eps;
    let side = |x: &DVec2| ch.n.dot(*x) - ch.c;
    let sign = side(&p[0]).signum();
    if !p.iter().all(|x| side(x) * sign > m) || !q.iter().all(|x| side(x) * sign < -m) {
        return false;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for a in p {
        for b in q {
            for off in [m, -m] {
                let (fa, fb) = (side(a) - off, side(b) - off);
                let x = *a + (*b - *a) * (fa / (fa - fb));
                let s = ch.u.dot(x - ch.a);
                lo = lo.min(s);
                hi = hi.max(s);
            }
        }
    }
    lo > eps && hi < ch.len - eps
}

#[cfg(test)]
#[path = "blocked_tests.rs"]
mod tests;
