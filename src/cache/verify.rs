//! Verification (formats/cache.md C-VERIFY): the content hash, then a walk of every node
//! and segment checking the rules on the whole (C-TREE, C-ROWS, C-SEGMENT, C-TABLES);
//! and reading a verified file back into a [`Baked`]. Time linear in the file size.

use super::error::CacheError;
use super::format::*;
use super::reader::Cache;
use crate::bake::hierarchy::{Hierarchy, Node};
use crate::bake::Baked;
use crate::geometry::Segment;
use crate::scene::SceneSegment;

impl<D: AsRef<[u8]>> Cache<D> {
    /// Everything: the content hash, then [`verify_structure`](Cache::verify_structure).
    /// Time and memory linear in the file size.
    pub fn verify(&self) -> Result<(), CacheError> {
        let found = content_hash(self.bytes()).ok_or(CacheError::Truncated {
            what: "the prefix",
            needed: PREFIX_LEN as u64,
            len: self.len(),
        })?;
        if found != self.prefix.content_hash {
            return Err(CacheError::HashMismatch {
                expected: self.prefix.content_hash,
                found,
            });
        }
        self.verify_structure()
    }

    /// The full structural walk, without the hash: every node through the checks of a
    /// [`Cluster`](super::Cluster),
    /// the tree shape (each node reached exactly once from the root, depths, children
    /// tiling their parent's segments inside its box), every segment (finite, non
    /// degenerate, `t` in [0, 1], inside its leaf's box, zero padding, scene indices a
    /// permutation), every table row used by exactly one internal node, every table
    /// value finite.
    pub fn verify_structure(&self) -> Result<(), CacheError> {
        let mut walk = Walk {
            reached: vec![false; self.header.node_count as usize],
            row_used: vec![false; self.header.table_rows as usize],
            scene_seen: vec![false; self.header.segment_count as usize],
        };
        if let Some(r) = walk.reached.first_mut() {
            *r = true;
        }
        let mut internal = 0u64;
        for i in 0..walk.reached.len() {
            let node = self.node(i)?;
            self.check_reached(i, &walk.reached)?;
            if node.is_leaf() {
                self.check_leaf_segments(node, &mut walk.scene_seen)?;
                continue;
            }
            internal += 1;
            claim_row(node, &mut walk.row_used)?;
            self.check_children(i, node, &mut walk.reached)?;
        }
        check_every_row_used(&walk.row_used)?;
        debug_assert_eq!(internal, self.header.table_rows);
        self.check_tables_finite()
    }

    /// C-TREE: the error for `node` breaking `rule`.
    fn tree_shape(&self, node: u64, rule: String) -> CacheError {
        CacheError::TreeShape {
            node,
            offset: self.node_offset(node),
            rule,
        }
    }

    /// C-TREE: node `i` was reached from the root. Parents come before their children,
    /// so by now every parent of `i` has been walked and marked it.
    fn check_reached(&self, i: usize, reached: &[bool]) -> Result<(), CacheError> {
        if reached.get(i).copied().unwrap_or(false) {
            Ok(())
        } else {
            Err(self.tree_shape(
                i as u64,
                "is the child of no node (unreachable from the root)".into(),
            ))
        }
    }

    /// C-TREE: the children of internal node `i` are reached from it alone, one level
    /// deeper, tile its segments in order and lie inside its box.
    fn check_children(
        &self,
        i: usize,
        node: &NodeRecord,
        reached: &mut [bool],
    ) -> Result<(), CacheError> {
        let mut next_seg = node.seg_start as u64;
        for c in node.children() {
            match reached.get_mut(c as usize) {
                Some(r) if !*r => *r = true,
                _ => {
                    return Err(self
                        .tree_shape(c, format!("is a child of node {i} and of an earlier node")))
                }
            }
            let child = self.node(c as usize)?;
            if child.depth as u64 != node.depth as u64 + 1 {
                return Err(self.tree_shape(
                    c,
                    format!(
                        "has depth {} but its parent {i} has depth {}",
                        child.depth, node.depth
                    ),
                ));
            }
            if child.seg_start as u64 != next_seg {
                return Err(self.tree_shape(
                    c,
                    format!("segments start at {}, but the children of node {i} must tile its segments: expected {next_seg}", child.seg_start),
                ));
            }
            next_seg += child.seg_count as u64;
            if child.seg_count > 0 && !box_inside(child, node) {
                return Err(
                    self.tree_shape(c, format!("box is not inside the box of its parent {i}"))
                );
            }
        }
        if next_seg != node.seg_range().end {
            return Err(self.tree_shape(
                i as u64,
                format!(
                    "children's segments end at {next_seg}, but the node's end at {}",
                    node.seg_range().end
                ),
            ));
        }
        Ok(())
    }

    /// C-TABLES: every table value is finite.
    fn check_tables_finite(&self) -> Result<(), CacheError> {
        let tables = self.all_tables()?;
        if let Some(pos) = tables.iter().position(|v| !v.is_finite()) {
            let pos = pos as u64;
            let per_row = self.kinds * self.n_theta;
            return Err(CacheError::NonFiniteTable {
                row: pos / per_row,
                kind: pos % per_row / self.n_theta,
                sample: pos % self.n_theta,
                offset: self.tables_at + pos * TABLE_VALUE_LEN,
                value: tables.get(pos as usize).copied().unwrap_or(f32::NAN),
            });
        }
        Ok(())
    }

    /// C-SEGMENT for the segments of `leaf`, marking their scene indices in
    /// `scene_seen` (a permutation: each seen once).
    fn check_leaf_segments(
        &self,
        leaf: &NodeRecord,
        scene_seen: &mut [bool],
    ) -> Result<(), CacheError> {
        let segs = self.segments(leaf)?;
        for (j, s) in segs.iter().enumerate() {
            let index = leaf.seg_start as u64 + j as u64;
            let offset = self.segment_offset(index);
            let bad = |rule: String| CacheError::BadSegment {
                index,
                offset,
                rule,
            };
            check_segment_record(leaf, s, index, offset)?;
            match scene_seen.get_mut(s.scene_index as usize) {
                Some(seen) if !*seen => *seen = true,
                Some(_) => return Err(bad(format!("scene_index {} is used twice", s.scene_index))),
                None => {
                    return Err(bad(format!(
                        "scene_index {} is out of range (segment_count {})",
                        s.scene_index,
                        scene_seen.len()
                    )))
                }
            }
        }
        Ok(())
    }

    /// Read everything back into a [`Baked`], through the checked accessors (not the
    /// hash: call [`verify`](Cache::verify) first for that).
    pub fn to_baked(&self) -> Result<Baked, CacheError> {
        let n = self.header.node_count as usize;
        let mut nodes = Vec::with_capacity(n);
        let mut table_row = Vec::with_capacity(n);
        for i in 0..n {
            let r = self.node(i)?;
            nodes.push(Node {
                bbox: r.bbox(),
                first_child: r.first_child,
                child_count: r.child_count,
                seg_start: r.seg_start,
                seg_count: r.seg_count,
                depth: r.depth,
            });
            table_row.push(r.table_row);
        }
        let m = self.header.segment_count as usize;
        let mut segments = Vec::with_capacity(m);
        let mut order = Vec::with_capacity(m);
        for i in 0..m {
            let s = self.segment(i)?;
            segments.push(SceneSegment {
                seg: Segment::from_coords(s.a[0], s.a[1], s.b[0], s.b[1]),
                t: s.t,
            });
            order.push(s.scene_index);
        }
        Ok(Baked {
            params: self.params(),
            scene_hash: self.header.scene_hash,
            hierarchy: Hierarchy {
                nodes,
                segments,
                order,
            },
            table_row,
            tables: self.all_tables()?.to_vec(),
        })
    }
}

/// What the structural walk has seen so far.
struct Walk {
    /// Nodes reached from the root (C-TREE).
    reached: Vec<bool>,
    /// Table rows claimed by an internal node (C-ROWS).
    row_used: Vec<bool>,
    /// Scene indices of the segments walked (C-SEGMENT).
    scene_seen: Vec<bool>,
}

/// C-ROWS: internal `node` claims its table row, which no other node has.
fn claim_row(node: &NodeRecord, row_used: &mut [bool]) -> Result<(), CacheError> {
    match row_used.get_mut(node.table_row as usize) {
        Some(used) if !*used => {
            *used = true;
            Ok(())
        }
        _ => Err(CacheError::TableRowUse {
            row: node.table_row as u64,
            rule: "is used by two nodes",
        }),
    }
}

/// C-ROWS: after the walk, every table row was claimed.
fn check_every_row_used(row_used: &[bool]) -> Result<(), CacheError> {
    match row_used.iter().position(|u| !u) {
        Some(row) => Err(CacheError::TableRowUse {
            row: row as u64,
            rule: "is used by no node",
        }),
        None => Ok(()),
    }
}

/// C-TREE: `child`'s box is inside `parent`'s.
fn box_inside(child: &NodeRecord, parent: &NodeRecord) -> bool {
    child.min[0] >= parent.min[0]
        && child.min[1] >= parent.min[1]
        && child.max[0] <= parent.max[0]
        && child.max[1] <= parent.max[1]
}

/// C-SEGMENT for record `s` (segment `index`, at byte `offset`) of `leaf`: zero
/// padding, a scene's segment (finite endpoints within the scene format's cap, non-zero
/// length, `t` in [0, 1]), inside the leaf's box.
fn check_segment_record(
    leaf: &NodeRecord,
    s: &SegmentRecord,
    index: u64,
    offset: u64,
) -> Result<(), CacheError> {
    if s.pad != 0 {
        // The pad field is the record's last 4 bytes; report the first non-zero one.
        let pos = s
            .pad
            .to_le_bytes()
            .iter()
            .position(|b| *b != 0)
            .unwrap_or(0);
        return Err(CacheError::NonZeroPadding {
            offset: offset + SEGMENT_RECORD_LEN - 4 + pos as u64,
            value: s.pad.to_le_bytes().get(pos).copied().unwrap_or(0),
        });
    }
    let rule = if let Err(fault) = SceneSegment::try_from(s) {
        format!("{fault} (a {:?}, b {:?}, t {})", s.a, s.b, s.t)
    } else if !(point_inside(s.a, leaf) && point_inside(s.b, leaf)) {
        "has an endpoint outside its leaf's box".into()
    } else {
        return Ok(());
    };
    Err(CacheError::BadSegment {
        index,
        offset,
        rule,
    })
}

/// `p` is inside `leaf`'s box (boundary included).
fn point_inside(p: [f64; 2], leaf: &NodeRecord) -> bool {
    p[0] >= leaf.min[0] && p[0] <= leaf.max[0] && p[1] >= leaf.min[1] && p[1] <= leaf.max[1]
}
