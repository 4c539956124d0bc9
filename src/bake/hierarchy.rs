//! The cluster hierarchy (docs/design.md §3).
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
//! A spatial k-d split, two cuts per level. A node with more than `leaf_size` segments,
//! above `max_depth`, whose segments' midpoints are not all equal, is cut into up to
//! four children:
//!
//! 1. Its *cutting box* is its tight box (the box of its segments; grown to hold their
//!    midpoints, which only differs when subnormal rounding puts a midpoint outside).
//!    The box is cut at the centre of its longer side (ties: x). Each segment goes to
//!    the side of its midpoint; a midpoint exactly on the cut goes to the upper side.
//! 2. Each half that still has more than `leaf_size` segments and unequal midpoints is
//!    cut the same way at the centre of the longer side of its own box: the half of the
//!    cutting box on its side of the first cut (not its tight box, so cuts stay at the
//!    dyadic positions of the node's box).
//!
//! If all midpoints fall on one side of a cut, that cut is not used: the half-box that
//! holds them becomes the box to cut, at the centre of its own longer side, and so on
//! until a cut separates the midpoints. This always ends: every step halves one side of
//! a box that still contains every midpoint, so after at most about 2 × 2100 halvings
//! (the f64 exponent range, per axis) a cut lands between two midpoints, or the box is
//! degenerate (its centre rounds onto one of its ends); then, and after
//! [`MAX_HALVINGS`] steps in any case, the cut is put at the largest midpoint along the
//! axis where the midpoints spread most, which separates them too (that largest value
//! goes up, everything smaller down). A run of cuts that separate nothing creates no
//! node, so depth grows only with splits that make progress.
//!
//! Children are ordered lower-lower, lower-upper, upper-lower, upper-upper; a half that
//! is not cut again is one child. No child is empty: a cut is only used when both sides
//! get a midpoint. So every internal node has 2 to 4 children and a node whose
//! midpoints are all equal (identical segments, the two diagonals of a square) is a leaf
//! even if it holds more than `leaf_size` segments. Inside a node the segments are
//! partitioned by a deterministic in-place pass and each leaf is sorted by scene index
//! at the end, so the result depends only on the coordinates (ties by scene index).
//! Each node costs time linear in its segments (boxes, partitions, the halving loop is
//! O(1) a step on the midpoints' box), so the build is O(n · depth), depth capped by
//! `max_depth`.
//!
//! Why this rule:
//! - A spatial (box-centre) split adapts to the density, as the paper's hierarchy does:
//!   a dense clump of tiny occluders goes deep, empty or sparse space stays shallow. A
//!   median (count) split keeps the tree balanced whatever the geometry, so a given
//!   depth forces a given node count (7 levels: at least 1365 nodes), and the 1100
//!   occluders of the validation scene needed `leaf_size` 1 to reach the paper's
//!   7 levels, with 1509 central sub-clusters (the paper has 383) and θ-tables for every
//!   internal node.
//! - Two k-d cuts per level give up to four children, so the depth stays like a
//!   quadtree's while each cut follows the aspect ratio of its own box, which keeps
//!   boxes compact (small `w(θ)` in every direction is what makes the error bound of
//!   docs/design.md §5 small).
//! - Splitting by midpoints and bounding by whole segments means each segment goes to
//!   exactly one leaf; sibling boxes may overlap, which the query allows. Every node's
//!   stored box is the tight box of its segments, whatever box was cut.
//! - The cost of the spatial rule is that depth follows the geometry, not the count:
//!   where density nests (clumps inside clumps) levels add up, and input built against
//!   the rule goes deep. `max_depth` is the hard cap on that.

use crate::geometry::{Aabb, DVec2};
use crate::scene::SceneSegment;

/// When a node stops being split (see the module docs for the split rule).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchyParams {
    /// A node with at most this many segments is a leaf.
    pub leaf_size: usize,
    /// Nodes at this depth (root = 0) are leaves whatever their size.
    pub max_depth: usize,
}

/// `leaf_size` 8 and `max_depth` 24.
///
/// `leaf_size` 8 gives the validation scene (`crate::scene::generate::validation_scene`,
/// 1100 occluders) the paper's shape: 7 levels, 321 nodes (106 internal, 215 leaves),
/// 318 of them sub-clusters of the central cluster (the paper has 383). Measured with
/// `leaf_size` 1 to 16 and no depth cap: 1 and 2 give 9 levels (1649 and 1034 nodes),
/// 3 to 7 give 8 levels, 8 to 16 give 7 levels with 321 down to 168 nodes. 8 is the
/// smallest that gives 7 levels, so it keeps the most structure (a leaf's segments are
/// what the query integrates exactly when it goes down to it).
///
/// With spatial splits the depth follows the geometry, not the count. Every node is cut
/// in its own tight box and cuts that separate nothing cost no level, so a clump costs
/// no level for being small, only the levels that cut it off from its neighbours and
/// about log₄(m / leaf_size) more for its own m segments; depth adds up where density
/// nests (clumps inside clumps). Input built against the rule (points in geometric
/// progression, which lose one or two segments per level) would go n / 2 deep:
/// `max_depth` 24 caps that, bounding the build at O(24 n), far above what the bundled
/// scenes (at most 7 levels) or random clouds (10^6 segments: 11 levels) reach.
impl Default for HierarchyParams {
    fn default() -> Self {
        HierarchyParams {
            leaf_size: 8,
            max_depth: 24,
        }
    }
}

/// One cluster of the hierarchy: its box, its children and its segments.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Node {
    /// The tight box of the node's segments.
    pub bbox: Aabb,
    /// Index of the first child in `Hierarchy::nodes` (0 for a leaf).
    pub first_child: u32,
    /// 0 for a leaf.
    pub child_count: u32,
    /// Index of the node's first segment in `Hierarchy::segments`.
    pub seg_start: u32,
    /// Number of segments of the node (an internal node: all of its subtree's).
    pub seg_count: u32,
    /// Root = 0.
    pub depth: u32,
}

impl Node {
    /// `true` for a leaf (a node without children).
    pub fn is_leaf(&self) -> bool {
        self.child_count == 0
    }
    /// Indices of the children in `Hierarchy::nodes`.
    pub fn children(&self) -> std::ops::Range<usize> {
        self.first_child as usize..(self.first_child + self.child_count) as usize
    }
    /// Indices of the node's segments in `Hierarchy::segments`.
    pub fn seg_range(&self) -> std::ops::Range<usize> {
        self.seg_start as usize..(self.seg_start + self.seg_count) as usize
    }
}

/// The cluster hierarchy of a scene's segments, nodes breadth-first (module docs).
#[derive(Clone, Debug)]
pub struct Hierarchy {
    /// Every node, breadth-first: the root is node 0, children after their parent.
    pub nodes: Vec<Node>,
    /// The scene's segments, reordered (see the module docs).
    pub segments: Vec<SceneSegment>,
    /// `order[i]` is the index in the scene of `segments[i]`.
    pub order: Vec<u32>,
}

/// Which coordinate a split compares.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Axis {
    X,
    Y,
}

impl Axis {
    fn of(self, p: DVec2) -> f64 {
        match self {
            Axis::X => p.x,
            Axis::Y => p.y,
        }
    }
}

/// Upper bound on the halvings of one search for a cut (see the module docs): about
/// twice what the f64 exponent range allows per axis, so the fallback cut only ever
/// takes over on boxes that are degenerate anyway.
pub(crate) const MAX_HALVINGS: usize = 4400;

/// Midpoint of a segment, computed without overflow for coordinates near `f64::MAX`
/// (`(a + b) / 2` would overflow to infinity at 1e308).
fn midpoint(s: &SceneSegment) -> DVec2 {
    s.seg.a * 0.5 + s.seg.b * 0.5
}

fn segment_box(s: &SceneSegment) -> Aabb {
    Aabb::from_segment(&s.seg)
}

/// Half the extent of `[lo, hi]`, without the overflow of `hi - lo` at ±1.7e308.
/// NaN (from infinite or NaN ends) compares false everywhere, so it never wins.
fn half_extent(lo: f64, hi: f64) -> f64 {
    hi * 0.5 - lo * 0.5
}

/// A cut of a box at `at` along `axis`: midpoints `>= at` go up, the others down.
/// `lower` and `upper` are the two halves of the box that was cut.
#[derive(Clone, Copy, Debug)]
struct Cut {
    axis: Axis,
    at: f64,
    lower: Aabb,
    upper: Aabb,
}

impl Cut {
    fn across(b: Aabb, axis: Axis, at: f64) -> Cut {
        let (mut lower, mut upper) = (b, b);
        match axis {
            Axis::X => {
                lower.max.x = at;
                upper.min.x = at;
            }
            Axis::Y => {
                lower.max.y = at;
                upper.min.y = at;
            }
        }
        Cut {
            axis,
            at,
            lower,
            upper,
        }
    }

    fn goes_up(&self, m: DVec2) -> bool {
        self.axis.of(m) >= self.at
    }
}

/// What the build moves around: the segment's midpoint, box and scene index, side by
/// side so that the passes over a node read memory in order.
#[derive(Clone, Copy)]
struct Item {
    mid: DVec2,
    bbox: Aabb,
    index: u32,
}

/// The box of the midpoints of `items`. NaN coordinates are skipped (`f64::min`/`max`
/// ignore NaN), so a midpoint that counts for the box compares normally with a cut.
fn midpoint_box(items: &[Item]) -> Aabb {
    items.iter().fold(Aabb::EMPTY, |b, it| b.grow_point(it.mid))
}

/// The axis along which the midpoints `mb` spread most, or `None` when they do not
/// spread at all (all equal, or only NaN / infinite extents): then nothing separates
/// them. Ties go to x.
fn spread_axis(mb: &Aabb) -> Option<Axis> {
    // `max > min`, not `half_extent > 0`: halving rounds a subnormal spread to 0.
    let (can_x, can_y) = (mb.max.x > mb.min.x, mb.max.y > mb.min.y);
    let ex = half_extent(mb.min.x, mb.max.x);
    let ey = half_extent(mb.min.y, mb.max.y);
    match (can_x, can_y) {
        (false, false) => None,
        (true, false) => Some(Axis::X),
        (false, true) => Some(Axis::Y),
        (true, true) => Some(if ey > ex { Axis::Y } else { Axis::X }),
    }
}

/// The spatial cut of the module docs: halve `b` at the centre of its longer side until
/// the cut separates the midpoints whose box is `mb` (`b` must contain `mb`). `None`
/// only when the midpoints cannot be separated at all.
fn find_cut(mut b: Aabb, mb: &Aabb) -> Option<Cut> {
    let spread = spread_axis(mb)?;
    for _ in 0..MAX_HALVINGS {
        let hx = half_extent(b.min.x, b.max.x);
        let hy = half_extent(b.min.y, b.max.y);
        let axis = if hy > hx { Axis::Y } else { Axis::X };
        let (lo, hi) = (axis.of(b.min), axis.of(b.max));
        let c = lo * 0.5 + hi * 0.5;
        // Degenerate along its longer side (the centre rounds onto an end, or the box
        // is infinite): halving cannot make progress.
        if !(lo < c && c < hi) {
            break;
        }
        let (mlo, mhi) = (axis.of(mb.min), axis.of(mb.max));
        let cut = Cut::across(b, axis, c);
        match (mlo < c, mhi >= c) {
            (true, true) => return Some(cut),
            // Everything below: keep cutting the lower half, and vice versa.
            (true, false) => b = cut.lower,
            _ => b = cut.upper,
        }
    }
    // The largest midpoint goes up, every smaller one down: both sides non-empty.
    Some(Cut::across(b.union(mb), spread, spread.of(mb.max)))
}

/// Put the items that stay below `cut` first (a deterministic in-place pass: the result
/// depends only on the order of `items`) and return how many there are.
fn partition(items: &mut [Item], cut: &Cut) -> usize {
    let mut lower = 0;
    for j in 0..items.len() {
        if !cut.goes_up(items[j].mid) {
            items.swap(lower, j);
            lower += 1;
        }
    }
    lower
}

/// Partition `items[start..end]` by `cut` and cut each half again where it is still
/// too big and separable (the two cuts of one level): the bounds of the 2 to 4
/// children, from `start` to `end`.
fn split_bounds(
    items: &mut [Item],
    start: usize,
    end: usize,
    cut: &Cut,
    params: &HierarchyParams,
) -> Vec<usize> {
    let half = start + partition(&mut items[start..end], cut);
    let mut bounds = vec![start];
    for (lo, hi, b) in [(start, half, cut.lower), (half, end, cut.upper)] {
        let part = &mut items[lo..hi];
        // The second cut of the level: only halves that are still too big and can be
        // separated are cut again.
        if part.len() > params.leaf_size {
            let mb = midpoint_box(part);
            if let Some(c2) = find_cut(b.union(&mb), &mb) {
                bounds.push(lo + partition(part, &c2));
            }
        }
        bounds.push(hi);
    }
    // Both cuts put a midpoint on each side, so no child is empty; the dedup is a guard
    // that keeps the layout valid whatever happens.
    bounds.dedup();
    bounds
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
    /// the thread count or the allocator. O(n · depth), depth at most `max_depth`.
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
        let mut items: Vec<Item> = segments
            .iter()
            .zip(0u32..)
            .map(|(s, index)| Item {
                mid: midpoint(s),
                bbox: segment_box(s),
                index,
            })
            .collect();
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
            let range = &mut items[start..end];
            let bbox = range.iter().fold(Aabb::EMPTY, |b, it| b.union(&it.bbox));
            nodes[k].bbox = bbox;
            let cut = if range.len() > params.leaf_size && depth < params.max_depth {
                let mb = midpoint_box(range);
                find_cut(bbox.union(&mb), &mb)
            } else {
                None
            };
            match cut {
                None => {
                    // A leaf: canonical order inside it, so the bytes do not depend on
                    // how the partitions above happened to arrange it.
                    range.sort_unstable_by_key(|it| it.index);
                }
                Some(cut) => {
                    let bounds = split_bounds(&mut items, start, end, &cut, params);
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
        let order: Vec<u32> = items.iter().map(|it| it.index).collect();
        let segments_out = order.iter().map(|&i| segments[i as usize]).collect();
        Hierarchy {
            nodes,
            segments: segments_out,
            order,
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

    /// Number of nodes without children.
    pub fn leaf_count(&self) -> usize {
        self.nodes.iter().filter(|nd| nd.is_leaf()).count()
    }

    /// Number of nodes with children.
    pub fn internal_count(&self) -> usize {
        self.nodes.len() - self.leaf_count()
    }

    /// Number of nodes in the subtree rooted at `node`, itself included (0 if `node`
    /// is out of range).
    #[cfg(test)]
    pub(crate) fn subtree_size(&self, node: usize) -> usize {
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
    /// cluster" this counts the central cluster's sub-clusters. The split need not
    /// isolate the central cluster as one node (with the defaults the root's first cut
    /// goes through its middle, and S1 and S2 end in leaves of their own), so "its
    /// subtree" is the set of nodes made of its segments only.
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
    /// layout: see the checks below. Parameter-independent (the tests add the rules of
    /// the split for given parameters).
    pub fn assert_well_formed(&self) {
        let n = self.segments.len();
        self.assert_order_is_a_permutation();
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
            let cursor = self.assert_children_continue(k, &mut parents);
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

    /// `order` has one entry per segment and is a permutation of the scene indices.
    fn assert_order_is_a_permutation(&self) {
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
    }

    /// The children of internal node `k` (already checked to lie after it): one level
    /// down, segment ranges that continue each other, boxes inside the node's. Counts
    /// each child's parent in `parents`; returns the end of the children's segments.
    fn assert_children_continue(&self, k: usize, parents: &mut [u32]) -> u32 {
        let nd = &self.nodes[k];
        let first = nd.first_child as usize;
        let last = first + nd.child_count as usize;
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
        cursor
    }

    /// [`Self::assert_well_formed`], plus the rules of [`Self::build`] with `params`: no
    /// node deeper than `max_depth`; an internal node has more than `leaf_size`
    /// segments and 2 to 4 children; a leaf has at most `leaf_size` segments unless it
    /// is at `max_depth` or all its segments' midpoints are equal.
    #[cfg(test)]
    pub(crate) fn assert_built_with(&self, params: &HierarchyParams) {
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
