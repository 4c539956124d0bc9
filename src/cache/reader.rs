//! Reading a cache in place: `from_bytes` (and `open`, which maps a file and calls it)
//! checks the structure in time independent of the
//! file's size; the accessors check every index they follow; `verify` checks the hash
//! and walks everything. Nothing here panics on any input: every read from the file
//! goes through `.get()`, checked arithmetic and `bytemuck`'s checked casts.

use std::fmt;
use std::path::Path;

use bytemuck::{Pod, Zeroable};

use super::error::CacheError;
use super::format::*;
use crate::bake::hierarchy::{Hierarchy, Node};
use crate::bake::{BakeParams, Baked};
use crate::geometry::Segment;
use crate::scene::SceneSegment;

/// The alignment [`Cache::from_bytes`] requires of the buffer it is given.
pub const BUFFER_ALIGN: usize = SECTION_ALIGN as usize;

#[repr(C, align(64))]
#[derive(Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
struct Block([u8; 64]);
const _: () = assert!(std::mem::align_of::<Block>() == BUFFER_ALIGN);
const _: () = assert!(std::mem::size_of::<Block>() == BUFFER_ALIGN);

/// Owned bytes at a 64-byte-aligned address, so that a cache held in memory (not
/// mapped) can be read in place. A `Vec<u8>` has no such guarantee.
#[derive(Clone, PartialEq, Eq)]
pub struct AlignedBytes {
    blocks: Vec<Block>,
    len: usize,
}

impl AlignedBytes {
    /// `len` zero bytes.
    pub fn zeroed(len: usize) -> Self {
        AlignedBytes {
            blocks: vec![Block::zeroed(); len.div_ceil(BUFFER_ALIGN)],
            len,
        }
    }

    /// A 64-byte-aligned copy of `bytes`.
    pub fn from_slice(bytes: &[u8]) -> Self {
        let mut out = AlignedBytes::zeroed(bytes.len());
        out.as_mut_slice().copy_from_slice(bytes);
        out
    }

    /// Read a whole file into aligned memory (an alternative to mapping it).
    pub fn read_file(path: impl AsRef<Path>) -> Result<Self, CacheError> {
        let path = path.as_ref();
        let bytes = std::fs::read(path).map_err(|e| CacheError::io(path, e))?;
        Ok(AlignedBytes::from_slice(&bytes))
    }

    /// Length in bytes (the padding of the last block not counted).
    pub fn len(&self) -> usize {
        self.len
    }

    /// No bytes.
    pub fn is_empty(&self) -> bool {
        self.len == 0
    }

    /// The bytes, writable (the alignment stays: the buffer cannot grow or move).
    pub fn as_mut_slice(&mut self) -> &mut [u8] {
        let len = self.len;
        let all: &mut [u8] = bytemuck::cast_slice_mut(&mut self.blocks);
        // `len <= blocks * 64` by construction.
        all.get_mut(..len).unwrap_or_default()
    }
}

impl AsRef<[u8]> for AlignedBytes {
    fn as_ref(&self) -> &[u8] {
        let all: &[u8] = bytemuck::cast_slice(&self.blocks);
        all.get(..self.len).unwrap_or_default()
    }
}

impl std::ops::Deref for AlignedBytes {
    type Target = [u8];
    fn deref(&self) -> &[u8] {
        self.as_ref()
    }
}

impl From<&[u8]> for AlignedBytes {
    fn from(b: &[u8]) -> Self {
        AlignedBytes::from_slice(b)
    }
}

impl fmt::Debug for AlignedBytes {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "AlignedBytes({} bytes)", self.len)
    }
}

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
/// an [`AlignedBytes`] or a reference to either ([`Cache::from_bytes`]).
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
    data: D,
    prefix: Prefix,
    header: Header,
    nodes_at: u64,
    segments_at: u64,
    tables_at: u64,
    kinds: u64,
    n_theta: u64,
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

fn section_name(index: usize, kind: u32) -> String {
    match REQUIRED_SECTIONS.iter().find(|(k, _)| *k == kind) {
        Some((_, name)) => format!("{name} (sections[{index}])"),
        None => format!("of kind {kind} (sections[{index}])"),
    }
}

/// A newer minor of our major may add what this reader skips (C-MINOR).
fn newer_minor(minor: u16) -> bool {
    minor > FORMAT_MINOR
}

fn valid_box(min: [f64; 2], max: [f64; 2], seg_count: u32) -> bool {
    let finite = min.iter().chain(max.iter()).all(|v| v.is_finite());
    let ordered = min[0] <= max[0] && min[1] <= max[1];
    let empty = min == [f64::INFINITY; 2] && max == [f64::NEG_INFINITY; 2];
    (finite && ordered) || (seg_count == 0 && empty)
}

impl Cache<memmap2::Mmap> {
    /// Map the cache file at `path` and check it as [`Cache::from_bytes`] does. Errors
    /// name the file.
    ///
    /// A memory map assumes that the file is not changed in place while it is mapped:
    /// then the bytes a query reads could change under it, and a read past a new, shorter
    /// end raises SIGBUS (the process dies without an error, unless it handles the
    /// signal as the `penumbra` binary does). [`write`](crate::cache::write) never does
    /// this: it renames a new file over the old one, and maps of the old one keep
    /// reading the old inode. Replace a cache in use the same way (`mv`, not `cp` over
    /// it), or read it with [`AlignedBytes::read_file`] and [`Cache::from_bytes`] to take
    /// a copy instead of a map. The map is kept because a query reads a few pages of a
    /// file that can be gigabytes.
    pub fn open(path: impl AsRef<Path>) -> Result<Self, CacheError> {
        let path = path.as_ref();
        let file = std::fs::File::open(path).map_err(|e| CacheError::io(path, e))?;
        let meta = file.metadata().map_err(|e| CacheError::io(path, e))?;
        if meta.is_dir() {
            // Opening a folder succeeds on Unix and mapping it fails with "No such
            // device", which does not say what is wrong.
            let e = std::io::Error::new(
                std::io::ErrorKind::IsADirectory,
                "is a directory, not a cache file (give the path of a file from `penumbra bake`)",
            );
            return Err(CacheError::io(path, e));
        }
        let len = meta.len();
        if len == 0 {
            // Mapping an empty file fails on some systems; the prefix parser gives the
            // same error as for empty bytes in memory.
            return Err(Prefix::parse(&[])
                .err()
                .unwrap_or(CacheError::EmptyHierarchy)
                .in_file(path));
        }
        // SAFETY: a map is undefined behaviour only if the file changes while mapped.
        // penumbra never modifies a cache in place (`write` renames a new file over the
        // old one, which leaves existing maps on the old inode); another program
        // truncating the file under us is outside what a reader can defend against.
        let map = unsafe { memmap2::Mmap::map(&file) }.map_err(|e| CacheError::io(path, e))?;
        Cache::from_bytes(map).map_err(|e| e.in_file(path))
    }

    /// The former name of [`Cache::open`], kept so that code written against it still
    /// builds.
    #[deprecated(note = "renamed to `Cache::open`; `Cache::from_bytes` takes bytes")]
    pub fn open_file(path: impl AsRef<Path>) -> Result<Self, CacheError> {
        Cache::open(path)
    }
}

impl<D: AsRef<[u8]>> Cache<D> {
    /// Check the structure that every query relies on, in time independent of the
    /// file's size: prefix, version, header (capped, then decoded), file length, every
    /// section's bounds, alignment, order and padding, section lengths against the
    /// counts, and the root node. Per-record indices are checked by the accessors.
    ///
    /// `data` must start at a [`BUFFER_ALIGN`]-byte boundary: a memory map, an
    /// [`AlignedBytes`], or a slice of either. To open a file, use [`Cache::open`].
    pub fn from_bytes(data: D) -> Result<Self, CacheError> {
        let bytes = data.as_ref();
        let len = bytes.len() as u64;
        let prefix = Prefix::parse(bytes)?;
        if prefix.major != FORMAT_MAJOR {
            return Err(CacheError::UnsupportedVersion {
                found_major: prefix.major,
                found_minor: prefix.minor,
                supported_major: FORMAT_MAJOR,
                supported_minor: FORMAT_MINOR,
            });
        }
        if cfg!(target_endian = "big") {
            return Err(CacheError::UnsupportedHost);
        }
        let misalignment = bytes.as_ptr() as usize % BUFFER_ALIGN;
        if misalignment != 0 {
            return Err(CacheError::BufferMisaligned {
                misalignment,
                align: BUFFER_ALIGN,
            });
        }
        if prefix.header_len > MAX_HEADER_LEN {
            return Err(CacheError::HeaderTooLarge {
                len: prefix.header_len as u64,
                max: MAX_HEADER_LEN as u64,
            });
        }
        let header_start = PREFIX_LEN as u64;
        let header_end = header_start + prefix.header_len as u64;
        if len < header_end {
            return Err(CacheError::Truncated {
                what: "the header",
                needed: header_end,
                len,
            });
        }
        if len < prefix.file_len {
            return Err(CacheError::Truncated {
                what: "the file length declared at bytes 16..24",
                needed: prefix.file_len,
                len,
            });
        }
        if len > prefix.file_len {
            return Err(CacheError::TrailingBytes {
                what: "the file length declared at bytes 16..24",
                end: prefix.file_len,
                file_len: len,
            });
        }
        let header_bytes = bytes
            .get(header_start as usize..header_end as usize)
            .unwrap_or_default();
        let (header, used) =
            decode_header(header_bytes).map_err(|source| CacheError::HeaderDecode {
                start: header_start,
                end: header_end,
                source,
            })?;
        if used < header_bytes.len() && !newer_minor(prefix.minor) {
            return Err(CacheError::HeaderTrailing {
                start: header_start,
                used: header_start + used as u64,
                end: header_end,
                major: prefix.major,
                minor: prefix.minor,
            });
        }

        let p = &header.params;
        if p.n_theta == 0 || p.n_theta > crate::bake::MAX_N_THETA {
            // A huge n_theta would make every query cut its θ-range into that many
            // cells: capped like the bake caps it.
            return Err(CacheError::BadParam {
                field: "n_theta",
                value: p.n_theta.to_string(),
                rule: "between 1 and 65536 θ samples",
            });
        }
        if p.r1_scales > 32 || (p.r1_scales > 0 && (1u64 << (p.r1_scales - 1)) > p.n_theta as u64) {
            return Err(CacheError::BadParam {
                field: "r1_scales",
                value: p.r1_scales.to_string(),
                rule: "2^(r1_scales - 1) must not exceed n_theta",
            });
        }
        if !(p.density_cap.is_finite() && p.density_cap > 0.0) {
            return Err(CacheError::BadParam {
                field: "density_cap",
                value: p.density_cap.to_string(),
                rule: "a finite positive density",
            });
        }
        if header.node_count == 0 {
            return Err(CacheError::EmptyHierarchy);
        }
        let index_limit = |field, value: u64, max: u64| {
            if value > max {
                Err(CacheError::CountOverflow {
                    field,
                    value,
                    rule: "node and segment indices are u32 and u32::MAX marks a leaf's table_row",
                })
            } else {
                Ok(())
            }
        };
        index_limit("node_count", header.node_count, u32::MAX as u64)?;
        index_limit("segment_count", header.segment_count, u32::MAX as u64)?;
        index_limit("table_rows", header.table_rows, u32::MAX as u64 - 1)?;
        let kinds = crate::bake::table::R1_FIRST as u64 + p.r1_scales as u64;
        let n_theta = p.n_theta as u64;
        let overflow = |field, value| CacheError::CountOverflow {
            field,
            value,
            rule: "its byte size overflows 64 bits",
        };
        let table_len = kinds
            .checked_mul(n_theta)
            .and_then(|v| v.checked_mul(header.table_rows))
            .and_then(|v| v.checked_mul(TABLE_VALUE_LEN))
            .ok_or_else(|| overflow("table_rows", header.table_rows))?;
        let expected_len = [
            header
                .node_count
                .checked_mul(NODE_RECORD_LEN)
                .ok_or_else(|| overflow("node_count", header.node_count))?,
            header
                .segment_count
                .checked_mul(SEGMENT_RECORD_LEN)
                .ok_or_else(|| overflow("segment_count", header.segment_count))?,
            table_len,
        ];

        let count = header.sections.len();
        if count > MAX_SECTIONS {
            return Err(CacheError::TooManySections {
                count: count as u64,
                max: MAX_SECTIONS as u64,
            });
        }
        if let Some(&(kind, missing)) = REQUIRED_SECTIONS.get(count) {
            return Err(CacheError::MissingSection {
                count: count as u64,
                missing,
                kind,
            });
        }
        let mut prev_end = header_end;
        for (i, s) in header.sections.iter().enumerate() {
            let section = || section_name(i, s.kind);
            match REQUIRED_SECTIONS.get(i) {
                Some(&(kind, name)) => {
                    if s.kind != kind {
                        return Err(CacheError::SectionOrder {
                            index: i as u64,
                            found: s.kind,
                            expected: kind,
                            name,
                        });
                    }
                    let expected = expected_len.get(i).copied().unwrap_or(0);
                    if s.length != expected {
                        return Err(CacheError::LengthMismatch {
                            section: name,
                            offset: s.offset,
                            length: s.length,
                            expected,
                        });
                    }
                }
                None => {
                    if REQUIRED_SECTIONS.iter().any(|(k, _)| *k == s.kind) {
                        return Err(CacheError::SectionOrder {
                            index: i as u64,
                            found: s.kind,
                            expected: 0,
                            name: "none: kinds 1..=3 appear once, first",
                        });
                    }
                    if !newer_minor(prefix.minor) {
                        return Err(CacheError::UnknownSection {
                            index: i as u64,
                            kind: s.kind,
                            major: prefix.major,
                            minor: prefix.minor,
                        });
                    }
                }
            }
            if s.offset % SECTION_ALIGN != 0 {
                return Err(CacheError::Misaligned {
                    section: section(),
                    offset: s.offset,
                    align: SECTION_ALIGN,
                });
            }
            let end = match s.offset.checked_add(s.length) {
                Some(end) if end <= len => end,
                _ => {
                    return Err(CacheError::SectionOutOfBounds {
                        section: section(),
                        offset: s.offset,
                        length: s.length,
                        file_len: len,
                    })
                }
            };
            if s.offset < prev_end {
                return Err(CacheError::Overlap {
                    section: section(),
                    offset: s.offset,
                    prev_end,
                });
            }
            // prev_end <= len, so this cannot overflow in practice; treat overflow as a gap.
            let expected = align_up(prev_end).unwrap_or(u64::MAX);
            if s.offset > expected {
                return Err(CacheError::Gap {
                    section: section(),
                    offset: s.offset,
                    expected,
                });
            }
            check_zero(bytes, prev_end, s.offset)?;
            prev_end = end;
        }
        if prev_end != len {
            return Err(CacheError::TrailingBytes {
                what: "the end of the last section",
                end: prev_end,
                file_len: len,
            });
        }

        let offset_of = |i: usize| header.sections.get(i).map(|s| s.offset).unwrap_or(0);
        let cache = Cache {
            nodes_at: offset_of(0),
            segments_at: offset_of(1),
            tables_at: offset_of(2),
            kinds,
            n_theta,
            prefix,
            header,
            data,
        };
        cache.check_root()?;
        Ok(cache)
    }

    fn check_root(&self) -> Result<(), CacheError> {
        let root = self.node(0)?;
        let offset = self.nodes_at;
        let want = [
            ("depth", root.depth as u64, 0),
            ("seg_start", root.seg_start as u64, 0),
            (
                "seg_count",
                root.seg_count as u64,
                self.header.segment_count,
            ),
        ];
        for (field, value, expected) in want {
            if value != expected {
                return Err(CacheError::BadRoot {
                    offset,
                    field,
                    value,
                    expected,
                });
            }
        }
        Ok(())
    }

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
    pub fn prefix(&self) -> &Prefix {
        &self.prefix
    }

    /// The decoded header: parameters, scene hash, counts and sections.
    pub fn header(&self) -> &Header {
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
    pub fn node_offset(&self, i: u64) -> u64 {
        self.nodes_at
            .saturating_add(i.saturating_mul(NODE_RECORD_LEN))
    }

    /// Byte offset of segment `i`'s record (for messages; `i` need not be valid).
    pub fn segment_offset(&self, i: u64) -> u64 {
        self.segments_at
            .saturating_add(i.saturating_mul(SEGMENT_RECORD_LEN))
    }

    /// Node `i`, with every index it holds checked: children after it and inside the
    /// node table (a leaf: none, `first_child` 0), segments inside the segment table,
    /// a table row for an internal node and [`NO_ROW`] for a leaf, a finite box.
    pub fn node(&self, i: usize) -> Result<&NodeRecord, CacheError> {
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
                    rule: "a leaf has table_row u32::MAX (4294967295)".into(),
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
    pub fn segments(&self, node: &NodeRecord) -> Result<&[SegmentRecord], CacheError> {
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
    pub fn segment(&self, i: usize) -> Result<&SegmentRecord, CacheError> {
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
    pub fn table(&self, row: u32, kind: usize) -> Result<&[f32], CacheError> {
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
        let first = (row as u64 * self.kinds + kind) * self.n_theta;
        let offset = self.tables_at + first * TABLE_VALUE_LEN;
        let bytes = self.slice(offset, self.n_theta * TABLE_VALUE_LEN, "a table")?;
        self.cast_slice(bytes)
    }

    /// Table `kind` of an internal node (an error for a leaf, which has no tables).
    pub fn node_table(&self, node: &NodeRecord, kind: usize) -> Result<&[f32], CacheError> {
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
    pub fn all_tables(&self) -> Result<&[f32], CacheError> {
        let len = self.header.sections.get(2).map(|s| s.length).unwrap_or(0);
        self.cast_slice(self.slice(self.tables_at, len, "the tables section")?)
    }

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

    /// The full structural walk, without the hash: every node through [`Cache::node`],
    /// the tree shape (each node reached exactly once from the root, depths, children
    /// tiling their parent's segments inside its box), every segment (finite, non
    /// degenerate, `t` in [0, 1], inside its leaf's box, zero padding, scene indices a
    /// permutation), every table row used by exactly one internal node, every table
    /// value finite.
    pub fn verify_structure(&self) -> Result<(), CacheError> {
        let n = self.header.node_count as usize;
        let segment_count = self.header.segment_count;
        let mut reached = vec![false; n];
        let mut row_used = vec![false; self.header.table_rows as usize];
        let mut scene_seen = vec![false; segment_count as usize];
        if let Some(r) = reached.first_mut() {
            *r = true;
        }
        let mut internal = 0u64;
        for i in 0..n {
            let node = self.node(i)?;
            let offset = self.node_offset(i as u64);
            let shape = |node: u64, rule: String| CacheError::TreeShape {
                node,
                offset: self.node_offset(node),
                rule,
            };
            // Parents come before their children, so by now every parent of `i` has
            // been walked and marked it.
            if !reached.get(i).copied().unwrap_or(false) {
                return Err(shape(
                    i as u64,
                    "is the child of no node (unreachable from the root)".into(),
                ));
            }
            if node.is_leaf() {
                self.check_leaf_segments(node, &mut scene_seen)?;
                continue;
            }
            internal += 1;
            match row_used.get_mut(node.table_row as usize) {
                Some(used) if !*used => *used = true,
                _ => {
                    return Err(CacheError::TableRowUse {
                        row: node.table_row as u64,
                        rule: "is used by two nodes",
                    })
                }
            }
            let mut next_seg = node.seg_start as u64;
            for c in node.children() {
                match reached.get_mut(c as usize) {
                    Some(r) if !*r => *r = true,
                    _ => {
                        return Err(shape(
                            c,
                            format!("is a child of node {i} and of an earlier node"),
                        ))
                    }
                }
                let child = self.node(c as usize)?;
                if child.depth as u64 != node.depth as u64 + 1 {
                    return Err(shape(
                        c,
                        format!(
                            "has depth {} but its parent {i} has depth {}",
                            child.depth, node.depth
                        ),
                    ));
                }
                if child.seg_start as u64 != next_seg {
                    return Err(shape(
                        c,
                        format!("segments start at {}, but the children of node {i} must tile its segments: expected {next_seg}", child.seg_start),
                    ));
                }
                next_seg += child.seg_count as u64;
                let inside = child.min[0] >= node.min[0]
                    && child.min[1] >= node.min[1]
                    && child.max[0] <= node.max[0]
                    && child.max[1] <= node.max[1];
                if child.seg_count > 0 && !inside {
                    return Err(shape(
                        c,
                        format!("box is not inside the box of its parent {i}"),
                    ));
                }
            }
            if next_seg != node.seg_range().end {
                return Err(CacheError::TreeShape {
                    node: i as u64,
                    offset,
                    rule: format!(
                        "children's segments end at {next_seg}, but the node's end at {}",
                        node.seg_range().end
                    ),
                });
            }
        }
        if let Some(row) = row_used.iter().position(|u| !u) {
            return Err(CacheError::TableRowUse {
                row: row as u64,
                rule: "is used by no node",
            });
        }
        debug_assert_eq!(internal, self.header.table_rows);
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
            if !s.a.iter().chain(s.b.iter()).all(|v| v.is_finite()) {
                return Err(bad(format!("endpoints {:?} {:?} are not finite", s.a, s.b)));
            }
            if s.a == s.b {
                return Err(bad(format!("has zero length (both ends at {:?})", s.a)));
            }
            if !(0.0..=1.0).contains(&s.t) {
                return Err(bad(format!("transmittance {} is outside [0, 1]", s.t)));
            }
            let inside = |p: [f64; 2]| {
                p[0] >= leaf.min[0]
                    && p[0] <= leaf.max[0]
                    && p[1] >= leaf.min[1]
                    && p[1] <= leaf.max[1]
            };
            if !(inside(s.a) && inside(s.b)) {
                return Err(bad("has an endpoint outside its leaf's box".into()));
            }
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

/// The padding `from..to` of the file must be zero.
fn check_zero(bytes: &[u8], from: u64, to: u64) -> Result<(), CacheError> {
    let pad = bytes.get(from as usize..to as usize).unwrap_or_default();
    match pad.iter().position(|b| *b != 0) {
        Some(pos) => Err(CacheError::NonZeroPadding {
            offset: from + pos as u64,
            value: pad.get(pos).copied().unwrap_or(0),
        }),
        None => Ok(()),
    }
}
