//! The bytes of a cache file, version 1 (`formats/cache.md` is normative; this module
//! is its code). Everything here is little-endian and fixed-size except the header,
//! which is bincode with fixed-width integers and therefore has a length that depends
//! only on the number of section entries.

use bytemuck::{Pod, Zeroable};
use serde::{Deserialize, Serialize};

use crate::bake::params::BakeParams;
use crate::geometry::{Aabb, DVec2, Segment};
use crate::scene::{SceneSegment, SegmentFault};

/// `\x89 P B C \r \n \x1a \n`: non-ASCII first byte and the CR/LF/EOF bytes catch text
/// mode transfers, as in PNG.
pub const MAGIC: [u8; 8] = [0x89, b'P', b'B', b'C', b'\r', b'\n', 0x1a, b'\n'];
/// The major version this code writes and reads; another major is refused.
pub const FORMAT_MAJOR: u16 = 1;
/// The minor version this code writes; a newer minor of the same major is read (it may
/// only add what this reader can skip).
pub const FORMAT_MINOR: u16 = 0;

/// Offset of the major version (u16).
pub const MAJOR_OFFSET: usize = 8;
/// Offset of the minor version (u16).
pub const MINOR_OFFSET: usize = 10;
/// Offset of the header's length in bytes (u32).
pub const HEADER_LEN_OFFSET: usize = 12;
/// Offset of the file's length in bytes (u64).
pub const FILE_LEN_OFFSET: usize = 16;
/// Bytes of the blake3 content hash.
pub const HASH_RANGE: std::ops::Range<usize> = 24..56;
/// Length of the fixed prefix; the header follows it.
pub const PREFIX_LEN: usize = 56;

/// Readers refuse a header longer than this before decoding it: a v1.0 header is about
/// 170 bytes, so this leaves room for many minor versions and bounds what a hostile
/// length can make a reader allocate or parse.
pub const MAX_HEADER_LEN: u32 = 64 * 1024;
/// Readers refuse more section entries than this (v1.0 has 3).
pub const MAX_SECTIONS: usize = 64;
/// Every section starts at a multiple of this, relative to the start of the file; a
/// buffer handed to the reader must be aligned to it too, so that sections are
/// cache-line aligned in memory.
pub const SECTION_ALIGN: u64 = 64;

/// Section kind of the node records.
pub const SECTION_NODES: u32 = 1;
/// Section kind of the segment records.
pub const SECTION_SEGMENTS: u32 = 2;
/// Section kind of the θ-tables (f32).
pub const SECTION_TABLES: u32 = 3;
/// The sections of v1.0, in their required order.
pub const REQUIRED_SECTIONS: [(u32, &str); 3] = [
    (SECTION_NODES, "nodes"),
    (SECTION_SEGMENTS, "segments"),
    (SECTION_TABLES, "tables"),
];

/// `table_row` of a leaf: the bake's own value ([`crate::bake::table::NO_ROW`]), which
/// the format stores as it is.
pub use crate::bake::table::NO_ROW;

/// One node of the hierarchy, breadth-first (`src/hierarchy.rs`), with its table row.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct NodeRecord {
    /// Lower-left corner of the node's tight box.
    pub min: [f64; 2],
    /// Upper-right corner of the node's tight box.
    pub max: [f64; 2],
    /// Index of the first child; 0 for a leaf.
    pub first_child: u32,
    /// 0 for a leaf.
    pub child_count: u32,
    /// First of the node's segment records.
    pub seg_start: u32,
    /// Number of the node's segment records.
    pub seg_count: u32,
    /// Root = 0.
    pub depth: u32,
    /// Row in the tables section; [`NO_ROW`] for a leaf.
    pub table_row: u32,
}

/// One scene segment, in hierarchy order, with its index in the scene.
#[repr(C)]
#[derive(Clone, Copy, Debug, PartialEq, Pod, Zeroable)]
pub struct SegmentRecord {
    /// Start of the segment.
    pub a: [f64; 2],
    /// End of the segment.
    pub b: [f64; 2],
    /// Transmittance in [0, 1].
    pub t: f64,
    /// 0-based position of the segment in the scene.
    pub scene_index: u32,
    /// Always 0.
    pub pad: u32,
}

/// A stored segment is a scene's segment: the scene format's rules hold for it
/// ([`SceneSegment::check`]: finite coordinates within the format's cap, a transmittance
/// in [0, 1], distinct ends). `open` does not look at every record, so every reader of
/// a record goes through this check rather than misread a damaged one (a NaN
/// transmittance would otherwise vanish from an integral).
impl TryFrom<&SegmentRecord> for SceneSegment {
    type Error = SegmentFault;

    fn try_from(r: &SegmentRecord) -> Result<Self, SegmentFault> {
        let s = SceneSegment {
            seg: Segment::new(DVec2::from_array(r.a), DVec2::from_array(r.b)),
            t: r.t,
        };
        s.check().map(|()| s)
    }
}

/// Bytes of a [`NodeRecord`].
pub const NODE_RECORD_LEN: u64 = 56;
/// Bytes of a [`SegmentRecord`].
pub const SEGMENT_RECORD_LEN: u64 = 48;
/// Bytes of a table value (f32).
pub const TABLE_VALUE_LEN: u64 = 4;
const _: () = assert!(std::mem::size_of::<NodeRecord>() == NODE_RECORD_LEN as usize);
const _: () = assert!(std::mem::size_of::<SegmentRecord>() == SEGMENT_RECORD_LEN as usize);
// The records are read in place from a buffer aligned to SECTION_ALIGN.
const _: () = assert!(std::mem::align_of::<NodeRecord>() <= SECTION_ALIGN as usize);
const _: () = assert!(std::mem::align_of::<SegmentRecord>() <= SECTION_ALIGN as usize);

impl NodeRecord {
    /// No children.
    pub fn is_leaf(&self) -> bool {
        self.child_count == 0
    }
    /// Widened before adding, so that this never overflows, even on an unchecked record.
    pub fn children(&self) -> std::ops::Range<u64> {
        self.first_child as u64..self.first_child as u64 + self.child_count as u64
    }
    /// Indices of the node's segment records (widened, like `children`).
    pub fn seg_range(&self) -> std::ops::Range<u64> {
        self.seg_start as u64..self.seg_start as u64 + self.seg_count as u64
    }
    /// The node's box.
    pub fn bbox(&self) -> Aabb {
        Aabb {
            min: DVec2::from_array(self.min),
            max: DVec2::from_array(self.max),
        }
    }

    /// The little-endian bytes of the record, whatever the host.
    pub fn to_le_bytes(self) -> [u8; NODE_RECORD_LEN as usize] {
        let mut out = [0u8; NODE_RECORD_LEN as usize];
        let mut w = Put::new(&mut out);
        w.f64s(&self.min);
        w.f64s(&self.max);
        for v in [
            self.first_child,
            self.child_count,
            self.seg_start,
            self.seg_count,
            self.depth,
            self.table_row,
        ] {
            w.u32(v);
        }
        out
    }
}

impl SegmentRecord {
    /// The little-endian bytes of the record, whatever the host.
    pub fn to_le_bytes(self) -> [u8; SEGMENT_RECORD_LEN as usize] {
        let mut out = [0u8; SEGMENT_RECORD_LEN as usize];
        let mut w = Put::new(&mut out);
        w.f64s(&self.a);
        w.f64s(&self.b);
        w.f64s(&[self.t]);
        w.u32(self.scene_index);
        w.u32(self.pad);
        out
    }
}

/// Sequential little-endian writes into a fixed buffer whose size the caller sized
/// exactly (the record length asserts above guarantee it).
struct Put<'a> {
    buf: &'a mut [u8],
    at: usize,
}

impl<'a> Put<'a> {
    fn new(buf: &'a mut [u8]) -> Self {
        Put { buf, at: 0 }
    }
    fn bytes(&mut self, b: &[u8]) {
        self.buf[self.at..self.at + b.len()].copy_from_slice(b);
        self.at += b.len();
    }
    fn f64s(&mut self, v: &[f64]) {
        for x in v {
            self.bytes(&x.to_le_bytes());
        }
    }
    fn u32(&mut self, v: u32) {
        self.bytes(&v.to_le_bytes());
    }
}

/// The bake parameters as stored (all fields of [`BakeParams`]). A separate type so
/// that the file format changes only when this one does: adding a field to
/// `BakeParams` breaks the conversions below, which is the reminder to bump the format.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ParamsRecord {
    /// [`BakeParams::leaf_size`].
    pub leaf_size: u32,
    /// [`BakeParams::max_depth`].
    pub max_depth: u32,
    /// [`BakeParams::n_theta`].
    pub n_theta: u32,
    /// [`BakeParams::n_r`].
    pub n_r: u32,
    /// [`BakeParams::k`].
    pub k: u32,
    /// [`BakeParams::density_cap`].
    pub density_cap: f64,
    /// [`BakeParams::r1_scales`].
    pub r1_scales: u32,
}

impl From<BakeParams> for ParamsRecord {
    fn from(p: BakeParams) -> Self {
        let BakeParams {
            leaf_size,
            max_depth,
            n_theta,
            n_r,
            k,
            density_cap,
            r1_scales,
        } = p;
        ParamsRecord {
            leaf_size,
            max_depth,
            n_theta,
            n_r,
            k,
            density_cap,
            r1_scales,
        }
    }
}

impl From<ParamsRecord> for BakeParams {
    fn from(p: ParamsRecord) -> Self {
        let ParamsRecord {
            leaf_size,
            max_depth,
            n_theta,
            n_r,
            k,
            density_cap,
            r1_scales,
        } = p;
        BakeParams {
            leaf_size,
            max_depth,
            n_theta,
            n_r,
            k,
            density_cap,
            r1_scales,
        }
    }
}

/// One entry of the section table.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub struct SectionEntry {
    /// `SECTION_NODES`, `SECTION_SEGMENTS` or `SECTION_TABLES`.
    pub kind: u32,
    /// From the start of the file.
    pub offset: u64,
    /// In bytes.
    pub length: u64,
}

/// The header, bincode-encoded right after the prefix.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Header {
    /// The bake parameters.
    pub params: ParamsRecord,
    /// blake3 of the scene file's bytes.
    pub scene_hash: [u8; 32],
    /// Node records.
    pub node_count: u64,
    /// Segment records.
    pub segment_count: u64,
    /// Rows of the tables section: one per internal node.
    pub table_rows: u64,
    /// Where each section lies, in file order.
    pub sections: Vec<SectionEntry>,
}

fn config() -> impl bincode::config::Config {
    bincode::config::standard()
        .with_little_endian()
        .with_fixed_int_encoding()
        .with_limit::<{ MAX_HEADER_LEN as usize }>()
}

/// The header's bytes (bincode, little-endian, fixed-width integers).
pub fn encode_header(h: &Header) -> Vec<u8> {
    // Cannot fail: every field is a plain number or array, and the only way to exceed
    // the limit is more than ~3000 section entries, which the writer never makes.
    bincode::serde::encode_to_vec(h, config()).unwrap_or_default()
}

/// Decode a header; returns it and the number of bytes used.
pub fn decode_header(bytes: &[u8]) -> Result<(Header, usize), bincode::error::DecodeError> {
    bincode::serde::decode_from_slice(bytes, config())
}

/// The decoded fixed prefix.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Prefix {
    /// Format major version.
    pub major: u16,
    /// Format minor version.
    pub minor: u16,
    /// Bytes of the header that follows the prefix.
    pub header_len: u32,
    /// Length of the whole file.
    pub file_len: u64,
    /// blake3 of the file's content (`formats/cache.md` says which bytes).
    pub content_hash: [u8; 32],
}

impl Prefix {
    /// The prefix's bytes, magic first.
    pub fn to_bytes(self) -> [u8; PREFIX_LEN] {
        let mut out = [0u8; PREFIX_LEN];
        let mut w = Put::new(&mut out);
        w.bytes(&MAGIC);
        w.bytes(&self.major.to_le_bytes());
        w.bytes(&self.minor.to_le_bytes());
        w.bytes(&self.header_len.to_le_bytes());
        w.bytes(&self.file_len.to_le_bytes());
        w.bytes(&self.content_hash);
        out
    }
}

/// The first multiple of [`SECTION_ALIGN`] at or after `x`, `None` on overflow.
pub fn align_up(x: u64) -> Option<u64> {
    x.checked_add(SECTION_ALIGN - 1)
        .map(|v| v / SECTION_ALIGN * SECTION_ALIGN)
}

/// The blake3 content hash: every byte of the file except the hash field itself
/// (bytes 0..24, then 56..end). `None` if the file is shorter than the prefix.
pub fn content_hash(file: &[u8]) -> Option<[u8; 32]> {
    let head = file.get(..HASH_RANGE.start)?;
    let tail = file.get(HASH_RANGE.end..)?;
    let mut h = blake3::Hasher::new();
    h.update(head);
    h.update(tail);
    Some(*h.finalize().as_bytes())
}

/// Recompute the content hash of a complete file in memory and store it in the prefix.
/// For tools (and tests) that edit a cache; returns `false` if the file is shorter than
/// the prefix.
pub fn rehash(file: &mut [u8]) -> bool {
    match content_hash(file) {
        Some(h) => match file.get_mut(HASH_RANGE) {
            Some(dst) => {
                dst.copy_from_slice(&h);
                true
            }
            None => false,
        },
        None => false,
    }
}
