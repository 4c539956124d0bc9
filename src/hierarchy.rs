//! The cluster hierarchy (DESIGN.md §3).
//!
//! Nodes are stored breadth-first: the root is node 0, the children of a node are
//! contiguous (`first_child .. first_child + child_count`) and always come after it.
//! Segments are reordered so that every node's segments are one contiguous range
//! `seg_start .. seg_start + seg_count` of `Hierarchy::segments` (an internal node's
//! range is the union of its children's). This is the layout the cache stores.

use crate::geometry::Aabb;
use crate::scene::SceneSegment;

#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HierarchyParams {
    /// A node with at most this many segments is a leaf.
    pub leaf_size: usize,
    /// Nodes at this depth (root = 0) are leaves whatever their size.
    pub max_depth: usize,
}

impl Default for HierarchyParams {
    fn default() -> Self {
        HierarchyParams { leaf_size: 8, max_depth: 16 }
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
