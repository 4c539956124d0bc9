//! The cluster hierarchy (DESIGN.md §3).
//!
//! Nodes are stored breadth-first: the root is node 0, the children of a node are
//! contiguous (`first_child .. first_child + child_count`) and always come after it.
//! Segments are reordered so that every node's segments are one contiguous range
//! `seg_start .. seg_start + seg_count` of `Hierarchy::segments` (an internal node's
//! range is the union of its children's). This is the layout the cache stores.
//! A leaf's `first_child` is 0 (it has no children to point to); inside a leaf the
//! segments are in scene order.
//!
//! # Split rule
//!
//! A node with more than `leaf_size` segments, above `max_depth`, is cut into up to four
//! children: at the median of its segments' midpoints along the longer axis of the
//! midpoints' box, then each half that still has more than `leaf_size` segments again at
//! the median of its own midpoints along its own longer axis. Children are ordered
//! lower-lower, lower-upper, upper-lower, upper-upper. Medians are taken in a total
//! order (coordinate by `f64::total_cmp`, then scene index), so ties are broken by scene
//! index and the result depends on nothing else.
//!
//! Why this rule:
//! - Median (count) splits keep the tree balanced whatever the geometry: depth grows
//!   like log₄(n / leaf_size), and a dense clump of tiny occluders next to a few large
//!   walls does not produce a long chain of nearly empty nodes as a spatial
//!   (box-centre) split would. Each level costs one linear-time selection
//!   (`select_nth_unstable_by`), so the build is O(n log n) with no repeated sorting.
//! - Two k-d cuts per level give up to four children, so the depth stays like a
//!   quadtree's (the paper's 7-level hierarchy) while each cut still adapts to the
//!   aspect ratio of its own part, which keeps boxes compact (small `w(θ)` in every
//!   direction is what makes the error bound of DESIGN.md §5 small).
//! - Splitting by midpoints and bounding by whole segments means each segment goes to
//!   exactly one leaf; sibling boxes may overlap, which the query allows.
//!
//! A node whose segments all have the same midpoint (for instance identical segments, or
//! the two diagonals of a square) cannot be separated by any cut: it becomes a leaf even
//! if it has more than `leaf_size` segments. The same holds for a half of a split, which
//! then becomes a single child.

use crate::geometry::{Aabb, DVec2};
use crate::scene::SceneSegment;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchyParams {
    /// A node with at most this many segments is a leaf.
    pub leaf_size: usize,
    /// Nodes at this depth (root = 0) are leaves whatever their size.
    pub max_depth: usize,
}

/// `leaf_size` 1: every leaf is one segment unless it cannot be split, so the finest
/// clusters are the segments themselves, and the validation scene
/// ([`crate::generate::validation_scene`], about 1100 occluders) gets the paper's
/// 7 levels. With median splits the depth is about log₄(n / leaf_size) + 1 whatever the
/// geometry, so 7 levels at leaf_size 4 or 8 would need over 4096 or 8192 occluders, and
/// the exact reference (cost about the square of the occluder count) would be 16 to 64
/// times slower on the paper's experiment. `max_depth` 16 only caps pathological input:
/// median splits reach it at about 4¹⁵ segments.
impl Default for HierarchyParams {
    fn default() -> Self {
        HierarchyParams {
            leaf_size: 1,
            max_depth: 16,
        }
    }
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    pub bbox: Aabb,
    pub first_child: u32,
    /// 0 for a leaf.
    pub child_count: u32,
    pub seg_start: u32,
    pub seg_count: u32,
    /// Root = 0.
    pub depth: u32,
}

impl Node {
    pub fn is_leaf(&self) -> bool {
        self.child_count == 0
    }
    pub fn children(&self) -> std::ops::Range<usize> {
        self.first_child as usize..(self.first_child + self.child_count) as usize
    }
    pub fn seg_range(&self) -> std::ops::Range<usize> {
        self.seg_start as usize..(self.seg_start + self.seg_count) as usize
    }
}

#[derive(Clone, Debug)]
pub struct Hierarchy {
    pub nodes: Vec<Node>,
    /// The scene's segments, reordered (see the module docs).
    pub segments: Vec<SceneSegment>,
    /// `order[i]` is the index in the scene of `segments[i]`.
    pub order: Vec<u32>,
}

/// Which coordinate a split compares.
#[derive(Clone, Copy)]
enum Axis {
    X,
    Y,
}

/// Midpoint of a segment, computed without overflow for coordinates near `f64::MAX`
/// (`(a + b) / 2` would overflow to infinity at 1e308).
fn midpoint(s: &SceneSegment) -> DVec2 {
    s.seg.a * 0.5 + s.seg.b * 0.5
}

fn segment_box(s: &SceneSegment) -> Aabb {
    Aabb::from_segment(&s.seg)
}

/// The longer axis of the box of the midpoints of `idx`, or `None` when all midpoints
/// are equal (nothing can separate them). Ties between the two axes go to x so that
/// the choice never depends on anything but the coordinates.
fn split_axis(idx: &[u32], mid: &[DVec2]) -> Option<Axis> {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for &i in idx {
        let m = mid[i as usize];
        lo = lo.min(m);
        hi = hi.max(m);
    }
    // `w > 0.0` is false for NaN, so a NaN coordinate (never produced by the
    // scene parser, but build must not panic on it) counts as "cannot split".
    let (wx, wy) = (hi.x - lo.x, hi.y - lo.y);
    let can_x = wx > 0.0;
    let can_y = wy > 0.0;
    match (can_x, can_y) {
        (false, false) => None,
        (true, false) => Some(Axis::X),
        (false, true) => Some(Axis::Y),
        // Both extents may be +inf (coordinates of opposite sign near f64::MAX): x wins.
        (true, true) => Some(if wy > wx { Axis::Y } else { Axis::X }),
    }
}

/// Put the lower half (by midpoint coordinate along `axis`, then scene index) of `idx`
/// first and return the size of that half. The order is total (`total_cmp`, then the
/// index, which is unique) so the two halves as sets never depend on the selection
/// algorithm; only their internal order does, and leaves are sorted at the end.
fn median_split(idx: &mut [u32], mid: &[DVec2], axis: Axis) -> usize {
    let k = idx.len() / 2;
    let key = |i: &u32| {
        let m = mid[*i as usize];
        match axis {
            Axis::X => m.x,
            Axis::Y => m.y,
        }
    };
    idx.select_nth_unstable_by(k, |p, q| key(p).total_cmp(&key(q)).then(p.cmp(q)));
    k
}

/// A pending node of the breadth-first build: its range in the working order.
struct Pending {
    start: usize,
    end: usize,
    depth: usize,
}

impl Hierarchy {
    /// Build the hierarchy of `segments` (see the module docs for the split rule).
    ///
    /// Deterministic: the result depends only on the segments and `params`, never on
    /// the thread count, the allocator or the order in which the standard library's
    /// selection visits elements. O(n log n).
    ///
    /// Never panics on degenerate geometry. An empty slice gives a single empty root
    /// whose box is [`Aabb::EMPTY`]. Panics only if there are more than `u32::MAX`
    /// segments (the layout stores `u32` indices; that is about 170 GB of segments).
    pub fn build(segments: &[SceneSegment], params: &HierarchyParams) -> Hierarchy {
        let n = segments.len();
        assert!(
            u32::try_from(n).is_ok(),
            "Hierarchy::build: {n} segments exceed the u32 indices of the layout"
        );
        let mid: Vec<DVec2> = segments.iter().map(midpoint).collect();
        let mut idx: Vec<u32> = (0..n as u32).collect();
        let mut nodes: Vec<Node> = Vec::new();
        // `queue[k]` describes `nodes[k]`: nodes are created in breadth-first order, so
        // processing them in creation order visits them breadth-first.
        let mut queue: Vec<Pending> = vec![Pending {
            start: 0,
            end: n,
            depth: 0,
        }];
        nodes.push(Node {
            bbox: Aabb::EMPTY,
            first_child: 0,
            child_count: 0,
            seg_start: 0,
            seg_count: n as u32,
            depth: 0,
        });
        let mut k = 0;
        while k < queue.len() {
            let Pending { start, end, depth } = queue[k];
            let range = &mut idx[start..end];
            let bbox = range.iter().fold(Aabb::EMPTY, |b, &i| {
                b.union(&segment_box(&segments[i as usize]))
            });
            nodes[k].bbox = bbox;
            let splittable = range.len() > params.leaf_size && depth < params.max_depth;
            let axis = if splittable {
                split_axis(range, &mid)
            } else {
                None
            };
            match axis {
                None => {
                    // A leaf: canonical order inside it, so the bytes do not depend on
                    // how the selections above happened to arrange it.
                    range.sort_unstable();
                }
                Some(axis) => {
                    let half = median_split(range, &mid, axis);
                    let mut bounds = vec![start];
                    for (lo, hi) in [(start, start + half), (start + half, end)] {
                        let part = &mut idx[lo..hi];
                        // The second level of the split: only halves that are still too
                        // big and can be separated are cut again.
                        if part.len() > params.leaf_size {
                            if let Some(ax) = split_axis(part, &mid) {
                                let q = median_split(part, &mid, ax);
                                bounds.push(lo + q);
                            }
                        }
                        bounds.push(hi);
                    }
                    let first = nodes.len();
                    for w in bounds.windows(2) {
                        queue.push(Pending {
                            start: w[0],
                            end: w[1],
                            depth: depth + 1,
                        });
                        nodes.push(Node {
                            bbox: Aabb::EMPTY,
                            first_child: 0,
                            child_count: 0,
                            seg_start: w[0] as u32,
                            seg_count: (w[1] - w[0]) as u32,
                            depth: (depth + 1) as u32,
                        });
                    }
                    nodes[k].first_child = first as u32;
                    nodes[k].child_count = (bounds.len() - 1) as u32;
                }
            }
            k += 1;
        }
        let segments_out = idx.iter().map(|&i| segments[i as usize]).collect();
        Hierarchy {
            nodes,
            segments: segments_out,
            order: idx,
        }
    }

    /// Number of distinct depths (a lone root: 1).
    pub fn levels(&self) -> usize {
        let mut seen: Vec<bool> = Vec::new();
        for nd in &self.nodes {
            let d = nd.depth as usize;
            if d >= seen.len() {
                seen.resize(d + 1, false);
            }
            seen[d] = true;
        }
        seen.iter().filter(|&&s| s).count()
    }

    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().filter(|nd| nd.is_leaf()).count()
    }

    pub fn internal_count(&self) -> usize {
        self.nodes.len() - self.leaf_count()
    }

    /// Number of nodes in the subtree rooted at `node`, itself included (0 if `node`
    /// is out of range).
    pub fn subtree_size(&self, node: usize) -> usize {
        if node >= self.nodes.len() {
            return 0;
        }
        // Children come after their parent and are contiguous, so a subtree is a union
        // of index ranges, one per depth; walking them level by level avoids a stack.
        let mut count = 0;
        let (mut lo, mut hi) = (node, node + 1);
        while lo < hi {
            count += hi - lo;
            let (mut nlo, mut nhi) = (usize::MAX, 0);
            for nd in self.nodes.get(lo..hi).unwrap_or(&[]) {
                if !nd.is_leaf() {
                    let c = nd.children();
                    nlo = nlo.min(c.start);
                    nhi = nhi.max(c.end);
                }
            }
            if nlo >= nhi {
                break;
            }
            (lo, hi) = (nlo, nhi);
        }
        count
    }

    /// Number of nodes whose segments all satisfy `keep` (given the segment's index in
    /// the scene). For the validation scene with `keep` = "belongs to the central
    /// cluster" this counts the central cluster's sub-clusters: the median split never
    /// isolates the central cluster as one node (S1 and S2 are grouped with its outer
    /// parts), so "its subtree" is the set of nodes made of its segments only.
    pub fn count_nodes_within(&self, keep: impl Fn(u32) -> bool) -> usize {
        // Leaf-to-root: a node is pure iff all its children are (internal ranges are the
        // union of the children's); leaves are checked segment by segment.
        let mut pure = vec![false; self.nodes.len()];
        for k in (0..self.nodes.len()).rev() {
            let nd = &self.nodes[k];
            pure[k] = if nd.is_leaf() {
                nd.seg_count > 0
                    && self
                        .order
                        .get(nd.seg_range())
                        .is_some_and(|r| r.iter().all(|&i| keep(i)))
            } else {
                nd.children().all(|c| pure.get(c).copied().unwrap_or(false))
            };
        }
        pure.iter().filter(|&&p| p).count()
    }

    /// Panic with a message naming the node unless the hierarchy has the documented
    /// layout: see the checks below. Parameter-independent; [`Self::assert_built_with`]
    /// adds the leaf-size rules.
    pub fn assert_well_formed(&self) {
        let n = self.segments.len();
        assert_eq!(
            self.order.len(),
            n,
            "order has {} entries for {n} segments",
            self.order.len()
        );
        let mut seen = vec![false; n];
        for (i, &o) in self.order.iter().enumerate() {
            let o = o as usize;
            assert!(o < n, "order[{i}] = {o} is out of range (n = {n})");
            assert!(
                !seen[o],
                "order is not a permutation: scene index {o} appears twice"
            );
            seen[o] = true;
        }
        assert!(!self.nodes.is_empty(), "no root node");
        let root = &self.nodes[0];
        assert_eq!(root.depth, 0, "root depth is {}", root.depth);
        assert!(
            root.seg_start == 0 && root.seg_count as usize == n,
            "root covers segments {:?}, not 0..{n}",
            root.seg_range()
        );
        let mut parents = vec![0u32; self.nodes.len()];
        let mut covered = vec![0u32; n];
        for (k, nd) in self.nodes.iter().enumerate() {
            let end = nd.seg_start as usize + nd.seg_count as usize;
            assert!(
                end <= n,
                "node {k}: segment range {:?} exceeds {n} segments",
                nd.seg_range()
            );
            if k > 0 {
                assert!(nd.seg_count > 0, "node {k} (not the root) has no segments");
                assert!(
                    self.nodes[k - 1].depth <= nd.depth,
                    "node {k}: depth {} after depth {} is not breadth-first",
                    nd.depth,
                    self.nodes[k - 1].depth
                );
            }
            for s in &self.segments[nd.seg_range()] {
                let b = Aabb::from_segment(&s.seg);
                assert!(
                    nd.bbox.contains_box(&b),
                    "node {k}: box {:?} does not bound segment {:?}",
                    nd.bbox,
                    s.seg
                );
            }
            if nd.is_leaf() {
                for c in &mut covered[nd.seg_range()] {
                    *c += 1;
                }
                continue;
            }
            let first = nd.first_child as usize;
            let last = first + nd.child_count as usize;
            assert!(
                first > k && last <= self.nodes.len(),
                "node {k}: children {first}..{last} are not after it and within {} nodes",
                self.nodes.len()
            );
            let mut cursor = nd.seg_start;
            for (c, ch) in self.nodes.iter().enumerate().take(last).skip(first) {
                parents[c] += 1;
                assert_eq!(
                    ch.depth,
                    nd.depth + 1,
                    "node {c}: depth {} under a parent of depth {}",
                    ch.depth,
                    nd.depth
                );
                assert_eq!(
                    ch.seg_start, cursor,
                    "node {c}: segment range {:?} does not continue its siblings' (expected start {cursor})",
                    ch.seg_range()
                );
                cursor = ch.seg_start + ch.seg_count;
                assert!(
                    ch.bbox.is_empty() || nd.bbox.contains_box(&ch.bbox),
                    "node {k}: box {:?} does not bound child {c}'s box {:?}",
                    nd.bbox,
                    ch.bbox
                );
            }
            assert_eq!(
                cursor as usize, end,
                "node {k}: children cover segments up to {cursor}, the node up to {end}"
            );
        }
        for (k, &p) in parents.iter().enumerate().skip(1) {
            assert_eq!(p, 1, "node {k} has {p} parents (expected exactly 1)");
        }
        for (i, &c) in covered.iter().enumerate() {
            assert_eq!(
                c, 1,
                "segment {i} (scene index {}) is in {c} leaves",
                self.order[i]
            );
        }
    }

    /// [`Self::assert_well_formed`], plus the rules of [`Self::build`] with `params`: no
    /// node deeper than `max_depth`; an internal node has more than `leaf_size`
    /// segments and 2 to 4 children; a leaf has at most `leaf_size` segments unless it
    /// is at `max_depth` or all its segments' midpoints are equal.
    pub fn assert_built_with(&self, params: &HierarchyParams) {
        self.assert_well_formed();
        for (k, nd) in self.nodes.iter().enumerate() {
            let d = nd.depth as usize;
            assert!(
                d <= params.max_depth,
                "node {k}: depth {d} exceeds max_depth {}",
                params.max_depth
            );
            let len = nd.seg_count as usize;
            if !nd.is_leaf() {
                assert!(
                    len > params.leaf_size,
                    "node {k}: internal with {len} <= leaf_size segments"
                );
                assert!(
                    (2..=4).contains(&nd.child_count),
                    "node {k}: {} children (expected 2 to 4)",
                    nd.child_count
                );
            } else if len > params.leaf_size && d < params.max_depth {
                let segs = &self.segments[nd.seg_range()];
                let m0 = midpoint(&segs[0]);
                assert!(
                    segs.iter().all(|s| midpoint(s) == m0),
                    "node {k}: leaf with {len} > leaf_size {} segments at depth {d} < max_depth {}, \
                     and its midpoints are not all equal",
                    params.leaf_size,
                    params.max_depth
                );
            }
        }
    }
}
