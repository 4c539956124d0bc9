//! A cache opened in place and its accessors: every index an accessor follows is
//! checked first (formats/cache.md §5, the per-record rules), so that a query that
//! touches few nodes reads few nodes and a hostile file gives an error, never a panic.
//! Every read from the file goes through `.get()`, checked arithmetic and `bytemuck`'s
//! checked casts. Opening is in `open.rs`, verifying in `verify.rs`.

use std::fmt;

use bytemuck::Pod;

use super::error::CacheError;
use super::format::*;
use crate::bake::table::TableLayout;
use crate::bake::BakeParams;

/// Where one section lies, after `open` checked it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct SectionInfo {
    /// The section's kind number (`formats/cache.md`).
    pub kind: u32,
    /// Its name, for `penumbra info`.
    pub name: &'static str,
    /// Byte offset from the start of the file.
    pub offset: u64,
    /// Length in bytes.
    pub length: u64,
}

/// A cache file opened in place. `D` is the storage: a memory map ([`Cache::open`]),
/// an [`AlignedBytes`](super::AlignedBytes) or a reference to either ([`Cache::from_bytes`]).
///
/// Answer requests with [`Cache::query`] (or [`crate::query`] for batches).
///
/// # Memory maps
///
/// [`Cache::open`] maps the file rather than reading it, so that opening costs the same
/// whatever the file's size and the tables are read in place. The map assumes that no
/// other program changes the file in place while the `Cache` lives (its docs say what
/// happens then, and how to take a copy instead with [`Cache::from_bytes`]).
pub struct Cache<D: AsRef<[u8]>> {
    pub(super) data: D,
    pub(super) prefix: Prefix,
    pub(super) header: Header,
    pub(super) nodes_at: u64,
    pub(super) segments_at: u64,
    pub(super) tables_at: u64,
    pub(super) kinds: u64,
    pub(super) n_theta: u64,
}

impl<D: AsRef<[u8]>> fmt::Debug for Cache<D> {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("Cache")
            .field("len", &self.len())
            .field("version", &self.version())
            .field("header", &self.header)
            .finish()
    }
}

fn valid_box(min: [f64; 2], max: [f64; 2], seg_count: u32) -> bool {
    let finite = min.iter().chain(max.iter()).all(|v| v.is_finite());
    let ordered = min[0] <= max[0] && min[1] <= max[1];
    let empty = min == [f64::INFINITY; 2] && max == [f64::NEG_INFINITY; 2];
    (finite && ordered) || (seg_count == 0 && empty)
}

impl<D: AsRef<[u8]>> Cache<D> {
    /// The whole file.
    pub fn bytes(&self) -> &[u8] {
        self.data.as_ref()
    }

    /// The storage back (the map or the buffer).
    pub fn into_inner(self) -> D {
        self.data
    }

    /// File length in bytes.
    pub fn len(&self) -> u64 {
        self.bytes().len() as u64
    }

    /// Always false for an opened cache (kept for the `len` convention).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// `(major, minor)` of the file.
    pub fn version(&self) -> (u16, u16) {
        (self.prefix.major, self.prefix.minor)
    }

    /// The fixed-size prefix: magic, version, header length, content hash.
    #[cfg(test)]
    pub(crate) fn prefix(&self) -> &Prefix {
        &self.prefix
    }

    /// The decoded header: parameters, scene hash, counts and sections.
    #[cfg(test)]
    pub(crate) fn header(&self) -> &Header {
        &self.header
    }

    /// The parameters the cache was baked with.
    pub fn params(&self) -> BakeParams {
        self.header.params.into()
    }

    /// blake3 of the baked scene's bytes (see [`Cache::check_scene`]).
    pub fn scene_hash(&self) -> &[u8; 32] {
        &self.header.scene_hash
    }

    /// The content hash stored in the prefix (checked by [`verify`](Cache::verify)).
    pub fn content_hash(&self) -> &[u8; 32] {
        &self.prefix.content_hash
    }

    /// Clusters in the hierarchy, leaves included.
    pub fn node_count(&self) -> u64 {
        self.header.node_count
    }

    /// Scene segments stored (every one, in leaf order).
    pub fn segment_count(&self) -> u64 {
        self.header.segment_count
    }

    /// Table rows: one per internal node.
    pub fn table_rows(&self) -> u64 {
        self.header.table_rows
    }

    /// Table kinds per row (`table::R1_FIRST + r1_scales`).
    pub fn table_kinds(&self) -> u64 {
        self.kinds
    }

    /// θ samples per table over [0, π).
    pub fn n_theta(&self) -> u64 {
        self.n_theta
    }

    /// The sections as checked by `open`, in file order.
    pub fn sections(&self) -> Vec<SectionInfo> {
        self.header
            .sections
            .iter()
            .map(|s| SectionInfo {
                kind: s.kind,
                name: REQUIRED_SECTIONS
                    .iter()
                    .find(|(k, _)| *k == s.kind)
                    .map(|(_, n)| *n)
                    .unwrap_or("unknown"),
                offset: s.offset,
                length: s.length,
            })
            .collect()
    }

    /// `Err(Stale)` if `scene_hash` (the blake3 of the scene file's bytes) is not the
    /// one the cache was baked from.
    pub fn check_scene(&self, scene_hash: &[u8; 32]) -> Result<(), CacheError> {
        if scene_hash == self.scene_hash() {
            Ok(())
        } else {
            Err(CacheError::Stale {
                cached: *self.scene_hash(),
                scene: *scene_hash,
            })
        }
    }

    fn slice(&self, offset: u64, len: u64, what: &'static str) -> Result<&[u8], CacheError> {
        let end = offset.checked_add(len);
        end.and_then(|end| {
            self.bytes()
                .get(usize::try_from(offset).ok()?..usize::try_from(end).ok()?)
        })
        .ok_or(CacheError::Truncated {
            what,
            needed: end.unwrap_or(u64::MAX),
            len: self.len(),
        })
    }

    fn cast<'a, T: Pod>(&self, bytes: &'a [u8]) -> Result<&'a T, CacheError> {
        bytemuck::try_from_bytes(bytes).map_err(|_| CacheError::BufferMisaligned {
            misalignment: bytes.as_ptr() as usize % std::mem::align_of::<T>(),
            align: std::mem::align_of::<T>(),
        })
    }

    fn cast_slice<'a, T: Pod>(&self, bytes: &'a [u8]) -> Result<&'a [T], CacheError> {
        bytemuck::try_cast_slice(bytes).map_err(|_| CacheError::BufferMisaligned {
            misalignment: bytes.as_ptr() as usize % std::mem::align_of::<T>(),
            align: std::mem::align_of::<T>(),
        })
    }

    /// Byte offset of node `i`'s record (for messages; `i` need not be valid).
    pub(crate) fn node_offset(&self, i: u64) -> u64 {
        self.nodes_at
            .saturating_add(i.saturating_mul(NODE_RECORD_LEN))
    }

    /// Byte offset of segment `i`'s record (for messages; `i` need not be valid).
    pub(crate) fn segment_offset(&self, i: u64) -> u64 {
        self.segments_at
            .saturating_add(i.saturating_mul(SEGMENT_RECORD_LEN))
    }

    /// Node `i`, with every index it holds checked: children after it and inside the
    /// node table (a leaf: none, `first_child` 0), segments inside the segment table,
    /// a table row for an internal node and [`NO_ROW`] for a leaf, a finite box.
    pub(crate) fn node(&self, i: usize) -> Result<&NodeRecord, CacheError> {
        let index = i as u64;
        let node_count = self.header.node_count;
        if index >= node_count {
            return Err(CacheError::IndexOutOfRange {
                what: "node",
                index,
                limit: node_count,
            });
        }
        let offset = self.node_offset(index);
        let rec: &NodeRecord =
            self.cast(self.slice(offset, NODE_RECORD_LEN, "a node record")?)?;
        let child_range = || CacheError::ChildRange {
            node: index,
            offset,
            first_child: rec.first_child,
            child_count: rec.child_count,
            node_count,
        };
        let rows = self.header.table_rows;
        if rec.is_leaf() {
            if rec.first_child != 0 {
                return Err(child_range());
            }
            if rec.table_row != NO_ROW {
                return Err(CacheError::TableRow {
                    node: index,
                    offset,
                    table_row: rec.table_row,
                    rule: format!("a leaf has table_row u32::MAX ({NO_ROW})"),
                });
            }
        } else {
            if (rec.first_child as u64) <= index || rec.children().end > node_count {
                return Err(child_range());
            }
            if rec.table_row as u64 >= rows {
                return Err(CacheError::TableRow {
                    node: index,
                    offset,
                    table_row: rec.table_row,
                    rule: format!("an internal node's row must be below table_rows {rows}"),
                });
            }
        }
        if rec.seg_range().end > self.header.segment_count {
            return Err(CacheError::SegmentRange {
                node: index,
                offset,
                seg_start: rec.seg_start,
                seg_count: rec.seg_count,
                segment_count: self.header.segment_count,
            });
        }
        if !valid_box(rec.min, rec.max, rec.seg_count) {
            return Err(CacheError::BadBox {
                node: index,
                offset,
                min: rec.min,
                max: rec.max,
            });
        }
        Ok(rec)
    }

    /// The segments of a node (checked again: `node` may not come from [`Cache::node`]).
    pub(crate) fn segments(&self, node: &NodeRecord) -> Result<&[SegmentRecord], CacheError> {
        let range = node.seg_range();
        if range.end > self.header.segment_count {
            return Err(CacheError::IndexOutOfRange {
                what: "segment range end",
                index: range.end,
                limit: self.header.segment_count,
            });
        }
        let bytes = self.slice(
            self.segment_offset(range.start),
            node.seg_count as u64 * SEGMENT_RECORD_LEN,
            "segment records",
        )?;
        self.cast_slice(bytes)
    }

    /// Segment `i` in hierarchy order.
    pub(crate) fn segment(&self, i: usize) -> Result<&SegmentRecord, CacheError> {
        let index = i as u64;
        if index >= self.header.segment_count {
            return Err(CacheError::IndexOutOfRange {
                what: "segment",
                index,
                limit: self.header.segment_count,
            });
        }
        self.cast(self.slice(
            self.segment_offset(index),
            SEGMENT_RECORD_LEN,
            "a segment record",
        )?)
    }

    /// The `n_theta` values of table `kind` (see `bake::table`) of row `row`.
    pub(crate) fn table(&self, row: u32, kind: usize) -> Result<&[f32], CacheError> {
        let rows = self.header.table_rows;
        if row as u64 >= rows {
            return Err(CacheError::IndexOutOfRange {
                what: "table row",
                index: row as u64,
                limit: rows,
            });
        }
        let kind = kind as u64;
        if kind >= self.kinds {
            return Err(CacheError::IndexOutOfRange {
                what: "table kind",
                index: kind,
                limit: self.kinds,
            });
        }
        // Bounded by the tables section, whose size open checked against these counts.
        let layout = TableLayout {
            kinds: self.kinds as usize,
            n_theta: self.n_theta as usize,
        };
        let first = layout.start(row as usize, kind as usize) as u64;
        let offset = self.tables_at + first * TABLE_VALUE_LEN;
        let bytes = self.slice(offset, self.n_theta * TABLE_VALUE_LEN, "a table")?;
        self.cast_slice(bytes)
    }

    /// Table `kind` of an internal node (an error for a leaf, which has no tables).
    pub(crate) fn node_table(&self, node: &NodeRecord, kind: usize) -> Result<&[f32], CacheError> {
        if node.table_row == NO_ROW {
            return Err(CacheError::IndexOutOfRange {
                what: "table row (a leaf has none)",
                index: NO_ROW as u64,
                limit: self.header.table_rows,
            });
        }
        self.table(node.table_row, kind)
    }

    /// All table values, row-major as in `Baked::tables`.
    pub(crate) fn all_tables(&self) -> Result<&[f32], CacheError> {
        let len = self.header.sections.get(2).map(|s| s.length).unwrap_or(0);
        self.cast_slice(self.slice(self.tables_at, len, "the tables section")?)
    }
}
