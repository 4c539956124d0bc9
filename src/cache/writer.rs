//! Writing a cache: deterministic bytes (`formats/cache.md` §Determinism) and an atomic
//! replace of the file on disk (§Writing), either from a [`Baked`] value in memory or
//! streamed from a running bake ([`write_plan`]).

use std::fs;
use std::io::Write;
use std::path::Path;

use super::aligned::AlignedBytes;
use super::error::CacheError;
use super::format::*;
use super::reader::Cache;
use crate::bake::hierarchy::Hierarchy;
use crate::bake::{BakeParams, BakePlan, Baked};
use crate::fs::AtomicFile;
use crate::progress::Progress;

/// The stored record of hierarchy node `n` (both writers use it, so their bytes agree);
/// a node without a table row gets [`NO_ROW`].
fn node_record(n: &crate::bake::hierarchy::Node, table_row: Option<u32>) -> NodeRecord {
    NodeRecord {
        min: n.bbox.min.to_array(),
        max: n.bbox.max.to_array(),
        first_child: n.first_child,
        child_count: n.child_count,
        seg_start: n.seg_start,
        seg_count: n.seg_count,
        depth: n.depth,
        table_row: table_row.unwrap_or(NO_ROW),
    }
}

/// The stored record of a leaf segment. A missing scene index becomes an out-of-range
/// one, which `verify` reports.
fn segment_record(s: &crate::scene::SceneSegment, scene_index: Option<u32>) -> SegmentRecord {
    SegmentRecord {
        a: s.seg.a.to_array(),
        b: s.seg.b.to_array(),
        t: s.t,
        scene_index: scene_index.unwrap_or(u32::MAX),
        pad: 0,
    }
}

fn row_len(baked: &Baked) -> u64 {
    (baked.params.table_kinds() as u64).saturating_mul(baked.params.n_theta as u64)
}

/// The header and section layout of `baked`: every offset follows from the counts.
fn layout(baked: &Baked) -> (Header, Vec<u8>, u64) {
    let h = &baked.hierarchy;
    let rl = row_len(baked);
    let table_rows = (baked.tables.len() as u64).checked_div(rl).unwrap_or(0);
    layout_of(
        baked.params,
        baked.scene_hash,
        h.nodes.len() as u64,
        h.segments.len() as u64,
        table_rows,
        rl,
    )
}

/// The header and section layout of a cache with these counts (`row_len`: table values
/// per row, `kinds × n_theta`).
fn layout_of(
    params: BakeParams,
    scene_hash: [u8; 32],
    node_count: u64,
    segment_count: u64,
    table_rows: u64,
    row_len: u64,
) -> (Header, Vec<u8>, u64) {
    let lengths = [
        (SECTION_NODES, node_count.saturating_mul(NODE_RECORD_LEN)),
        (
            SECTION_SEGMENTS,
            segment_count.saturating_mul(SEGMENT_RECORD_LEN),
        ),
        (
            SECTION_TABLES,
            table_rows
                .saturating_mul(row_len)
                .saturating_mul(TABLE_VALUE_LEN),
        ),
    ];
    let mut header = Header {
        params: params.into(),
        scene_hash,
        node_count,
        segment_count,
        table_rows,
        sections: lengths
            .iter()
            .map(|&(kind, length)| SectionEntry {
                kind,
                offset: 0,
                length,
            })
            .collect(),
    };
    // Fixed-width integers: the header's length does not depend on the offsets, so one
    // encoding with placeholder offsets gives the length that places the sections.
    let header_len = encode_header(&header).len() as u64;
    let mut at = PREFIX_LEN as u64 + header_len;
    for s in &mut header.sections {
        at = align_up(at).unwrap_or(u64::MAX);
        s.offset = at;
        at = at.saturating_add(s.length);
    }
    let bytes = encode_header(&header);
    debug_assert_eq!(bytes.len() as u64, header_len);
    (header, bytes, at)
}

/// The cache file of `baked`, in an aligned buffer that [`Cache::from_bytes`] accepts as is.
///
/// Deterministic: the bytes depend only on `baked` (no time, host, path or thread
/// count). A `Baked` that breaks the format's invariants is encoded as faithfully as
/// the format allows and then fails [`Cache::verify`], which says why; [`Baked::write`]
/// refuses it.
pub(crate) fn to_aligned_bytes(baked: &Baked) -> AlignedBytes {
    let (header, header_bytes, file_len) = layout(baked);
    let mut out = AlignedBytes::zeroed(file_len as usize);
    let buf = out.as_mut_slice();
    let prefix = Prefix {
        major: FORMAT_MAJOR,
        minor: FORMAT_MINOR,
        header_len: header_bytes.len() as u32,
        file_len,
        content_hash: [0; 32],
    };
    buf[..PREFIX_LEN].copy_from_slice(&prefix.to_bytes());
    buf[PREFIX_LEN..PREFIX_LEN + header_bytes.len()].copy_from_slice(&header_bytes);

    let h = &baked.hierarchy;
    let nodes_at = header.sections[0].offset as usize;
    for (i, n) in h.nodes.iter().enumerate() {
        let rec = node_record(n, baked.table_row.get(i).copied());
        let at = nodes_at + i * NODE_RECORD_LEN as usize;
        buf[at..at + NODE_RECORD_LEN as usize].copy_from_slice(&rec.to_le_bytes());
    }
    let segs_at = header.sections[1].offset as usize;
    for (i, s) in h.segments.iter().enumerate() {
        let rec = segment_record(s, h.order.get(i).copied());
        let at = segs_at + i * SEGMENT_RECORD_LEN as usize;
        buf[at..at + SEGMENT_RECORD_LEN as usize].copy_from_slice(&rec.to_le_bytes());
    }
    let tables_at = header.sections[2].offset as usize;
    let n_values = (header.sections[2].length / TABLE_VALUE_LEN) as usize;
    for (i, v) in baked.tables.iter().take(n_values).enumerate() {
        let at = tables_at + i * TABLE_VALUE_LEN as usize;
        buf[at..at + 4].copy_from_slice(&v.to_le_bytes());
    }
    rehash(buf);
    out
}

/// [`Baked::to_aligned_bytes`] as a plain vector (one more copy).
pub(crate) fn to_bytes(baked: &Baked) -> Vec<u8> {
    to_aligned_bytes(baked).as_ref().to_vec()
}

fn check_shape(baked: &Baked) -> Result<(), CacheError> {
    let h = &baked.hierarchy;
    let shape = |field, len: usize, expected: u64, rule| {
        if len as u64 == expected {
            Ok(())
        } else {
            Err(CacheError::BakedShape {
                field,
                len: len as u64,
                expected,
                rule,
            })
        }
    };
    shape(
        "table_row",
        baked.table_row.len(),
        h.nodes.len() as u64,
        "one per node",
    )?;
    shape(
        "hierarchy.order",
        h.order.len(),
        h.segments.len() as u64,
        "one per segment",
    )?;
    let internal = h.nodes.iter().filter(|n| !n.is_leaf()).count() as u64;
    let expected = internal.saturating_mul(row_len(baked));
    shape(
        "tables",
        baked.tables.len(),
        expected,
        "internal nodes × table_kinds × n_theta",
    )
}

fn check_bytes(bytes: &AlignedBytes) -> Result<(), CacheError> {
    let wrap = |e| CacheError::InvalidBaked(Box::new(e));
    let cache = Cache::from_bytes(bytes).map_err(wrap)?;
    cache.verify_structure().map_err(wrap)
}

/// [`Baked::write`]: refuses a `Baked` whose vectors disagree in length or whose cache
/// fails the structural checks of `verify`, so a file written here always passes it.
pub(crate) fn write(path: &Path, baked: &Baked) -> Result<(), CacheError> {
    check_shape(baked).map_err(|e| CacheError::InvalidBaked(Box::new(e)))?;
    let bytes = to_aligned_bytes(baked);
    check_bytes(&bytes)?;
    Ok(crate::fs::write_atomic(path, bytes.as_ref())?)
}

/// Run `plan` and stream its cache to `path`, atomically (same rules as [`Baked::write`]),
/// without ever holding the file or the tables in memory: the prefix (with a zero
/// hash), the header, the nodes and the segments are written first, then the table
/// rows as the bake finishes them, each block hashed as it goes out; the hash is
/// patched into the prefix last. The per-θ results of the bake's first pass are kept in
/// the same temporary file past the cache's end (see the bake's table store) and
/// cut off before the rename, so the folder needs free space for about twice the cache
/// while the bake runs ([`BakePlan::store_bytes`] past the cache's size). The bytes are
/// those of [`Baked::to_bytes`] of the in-memory bake of the same plan.
///
/// Refuses, like [`Baked::write`], a bake that would not pass `verify`: the nodes and segments
/// are checked before the temporary file is created, every table value on its way out
/// (C-TABLES); a non-finite one aborts the write with the previous file untouched.
pub(crate) fn write_plan(
    path: &Path,
    plan: &BakePlan,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<(), CacheError> {
    let rl = plan.row_len() as u64;
    let table_rows = plan.table_rows() as u64;
    let (header, header_bytes, file_len) = layout_of(
        plan.params,
        plan.scene_hash,
        plan.hierarchy.nodes.len() as u64,
        plan.hierarchy.segments.len() as u64,
        table_rows,
        rl,
    );
    check_plan(plan)?;
    let temp = AtomicFile::create(path)?;
    let tmp = temp.temp_path().to_path_buf();
    let io = |e: std::io::Error| CacheError::io(&tmp, e);
    let file = temp.file();
    let mut out = Hashing::new(std::io::BufWriter::with_capacity(1 << 20, file));
    emit_head(
        &mut out,
        &header,
        &header_bytes,
        file_len,
        &plan.hierarchy,
        &plan.table_row,
    )
    .map_err(io)?;
    let tables = TablesAt {
        offset: header.sections[2].offset,
        kinds: plan.params.table_kinds() as u64,
        n_theta: plan.params.n_theta as u64,
    };
    #[cfg(unix)]
    let store = plan.file_store(file, file_len);
    #[cfg(not(unix))]
    let store = IoStore(crate::bake::MemoryStore::new(
        plan.params.n_theta as usize,
        1usize << plan.params.k,
    ));
    // The sink's error type is the store's (I/O); a table check failure is kept here
    // and stops the bake through a placeholder I/O error.
    let mut refused: Option<CacheError> = None;
    let mut index = 0u64;
    let run = plan.run(&store, progress, &mut |block| {
        if let Err(e) = tables.check(block, index) {
            refused = Some(e);
            return Err(std::io::Error::other("a table value is not finite"));
        }
        index += block.len() as u64;
        out.put_f32s(block)
    });
    if let Some(e) = refused {
        return Err(CacheError::InvalidBaked(Box::new(e)));
    }
    run.map_err(io)?;
    if out.at != file_len || index != table_rows * rl {
        return Err(io(std::io::Error::other(format!(
            "wrote {} bytes and {index} table values, the layout says {file_len} and {}",
            out.at,
            table_rows * rl
        ))));
    }
    let hash = out.finish().map_err(io)?;
    file.set_len(file_len).map_err(io)?;
    write_hash(file, &hash).map_err(io)?;
    Ok(temp.commit()?)
}

/// The structural checks of [`Cache::verify`] on everything of `plan`'s cache but its
/// tables, before anything is written: a plan built from a hierarchy given as is
/// ([`BakePlan::from_hierarchy`]) may hold boxes, segments or a scene order that the
/// format forbids. They run on a skeleton file of the same nodes and segments with one
/// θ sample and one R1 scale of zero tables: the header has the same length (fixed-width
/// fields), so every node and segment sits at the offset it has in the real file and
/// the errors name the real bytes. (The tables are checked as they stream out.) The
/// skeleton is the size of the nodes and segments sections, a fraction of the bake's
/// own memory, and is freed before the bake starts.
fn check_plan(plan: &BakePlan) -> Result<(), CacheError> {
    let params = BakeParams {
        n_theta: 1,
        r1_scales: 1,
        ..plan.params
    };
    let (header, header_bytes, file_len) = layout_of(
        params,
        plan.scene_hash,
        plan.hierarchy.nodes.len() as u64,
        plan.hierarchy.segments.len() as u64,
        plan.table_rows() as u64,
        params.table_kinds() as u64,
    );
    let mut bytes = AlignedBytes::zeroed(file_len as usize);
    {
        let mut buf: &mut [u8] = bytes.as_mut_slice();
        let mut out = Hashing::new(&mut buf);
        // Cannot fail: the buffer has the layout's length and the head is shorter.
        emit_head(
            &mut out,
            &header,
            &header_bytes,
            file_len,
            &plan.hierarchy,
            &plan.table_row,
        )
        .map_err(|e| CacheError::io("<memory>", e))?;
    }
    check_bytes(&bytes)
}

/// A [`crate::bake::MemoryStore`] with the file store's error type, where positional
/// file I/O is not available.
#[cfg(not(unix))]
struct IoStore(crate::bake::MemoryStore);

#[cfg(not(unix))]
impl crate::bake::ThetaStore for IoStore {
    type Error = std::io::Error;
    fn put(&self, theta: usize, out: crate::bake::tables::ThetaOut) -> std::io::Result<()> {
        self.0.put(theta, out).map_err(|e| match e {})
    }
    fn get(
        &self,
        rows: std::ops::Range<usize>,
    ) -> std::io::Result<Vec<crate::bake::tables::ThetaOut>> {
        self.0.get(rows).map_err(|e| match e {})
    }
}

#[cfg(unix)]
fn write_hash(file: &fs::File, hash: &[u8; 32]) -> std::io::Result<()> {
    use std::os::unix::fs::FileExt;
    file.write_all_at(hash, HASH_RANGE.start as u64)
}

#[cfg(not(unix))]
fn write_hash(mut file: &fs::File, hash: &[u8; 32]) -> std::io::Result<()> {
    use std::io::{Seek, SeekFrom};
    file.seek(SeekFrom::Start(HASH_RANGE.start as u64))?;
    file.write_all(hash)
}

/// Where the tables section is, to name a bad value's place.
struct TablesAt {
    offset: u64,
    kinds: u64,
    n_theta: u64,
}

impl TablesAt {
    /// C-TABLES on the values `first ..` of the section.
    fn check(&self, block: &[f32], first: u64) -> Result<(), CacheError> {
        match block.iter().position(|v| !v.is_finite()) {
            None => Ok(()),
            Some(p) => {
                let pos = first + p as u64;
                let per_row = (self.kinds * self.n_theta).max(1);
                Err(CacheError::NonFiniteTable {
                    row: pos / per_row,
                    kind: pos % per_row / self.n_theta.max(1),
                    sample: pos % self.n_theta.max(1),
                    offset: self.offset + pos * TABLE_VALUE_LEN,
                    value: block[p],
                })
            }
        }
    }
}

/// Bytes written in file order, hashed as they go except the hash field itself
/// (C-HASH), so that the hash is known when the last byte is out.
struct Hashing<W: Write> {
    w: W,
    hasher: blake3::Hasher,
    at: u64,
}

impl<W: Write> Hashing<W> {
    fn new(w: W) -> Self {
        Hashing {
            w,
            hasher: blake3::Hasher::new(),
            at: 0,
        }
    }

    fn put(&mut self, bytes: &[u8]) -> std::io::Result<()> {
        let (start, end) = (self.at, self.at + bytes.len() as u64);
        let (h0, h1) = (HASH_RANGE.start as u64, HASH_RANGE.end as u64);
        // The part of `bytes` before the hash field, then the part after it.
        let before = (h0.clamp(start, end) - start) as usize;
        let after = (h1.clamp(start, end) - start) as usize;
        self.hasher.update(&bytes[..before]);
        self.hasher.update(&bytes[after..]);
        self.w.write_all(bytes)?;
        self.at = end;
        Ok(())
    }

    fn pad_to(&mut self, offset: u64) -> std::io::Result<()> {
        const ZEROS: [u8; SECTION_ALIGN as usize] = [0; SECTION_ALIGN as usize];
        while self.at < offset {
            let n = (offset - self.at).min(ZEROS.len() as u64) as usize;
            self.put(&ZEROS[..n])?;
        }
        Ok(())
    }

    fn put_f32s(&mut self, values: &[f32]) -> std::io::Result<()> {
        let mut buf = [0u8; 4096];
        for chunk in values.chunks(buf.len() / 4) {
            for (dst, v) in buf.chunks_exact_mut(4).zip(chunk) {
                dst.copy_from_slice(&v.to_le_bytes());
            }
            self.put(&buf[..chunk.len() * 4])?;
        }
        Ok(())
    }

    fn finish(mut self) -> std::io::Result<[u8; 32]> {
        self.w.flush()?;
        Ok(*self.hasher.finalize().as_bytes())
    }
}

/// The prefix (zero hash), the header, the nodes and segments sections and the padding
/// up to the tables section.
fn emit_head<W: Write>(
    out: &mut Hashing<W>,
    header: &Header,
    header_bytes: &[u8],
    file_len: u64,
    h: &Hierarchy,
    table_row: &[u32],
) -> std::io::Result<()> {
    let prefix = Prefix {
        major: FORMAT_MAJOR,
        minor: FORMAT_MINOR,
        header_len: header_bytes.len() as u32,
        file_len,
        content_hash: [0; 32],
    };
    out.put(&prefix.to_bytes())?;
    out.put(header_bytes)?;
    out.pad_to(header.sections[0].offset)?;
    let mut buf = Vec::with_capacity(1 << 16);
    for (i, n) in h.nodes.iter().enumerate() {
        let rec = node_record(n, table_row.get(i).copied());
        buf.extend_from_slice(&rec.to_le_bytes());
        if buf.len() >= 1 << 16 {
            out.put(&buf)?;
            buf.clear();
        }
    }
    out.put(&buf)?;
    buf.clear();
    out.pad_to(header.sections[1].offset)?;
    for (i, s) in h.segments.iter().enumerate() {
        let rec = segment_record(s, h.order.get(i).copied());
        buf.extend_from_slice(&rec.to_le_bytes());
        if buf.len() >= 1 << 16 {
            out.put(&buf)?;
            buf.clear();
        }
    }
    out.put(&buf)?;
    out.pad_to(header.sections[2].offset)
}

impl Baked {
    /// Write its cache file to `path`, atomically: readers see the old file or the new
    /// one, never a part. Creates the parent folder if missing. Refuses a `Baked` that
    /// breaks the format's invariants (a file written here always passes
    /// [`Cache::verify`]), and a `path` that is not a regular file (a device, a FIFO, a
    /// directory: [`crate::fs::Error::NotRegularFile`]).
    ///
    /// Deterministic: the bytes depend only on the bake (no time, host, path or thread
    /// count).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<(), CacheError> {
        write(path.as_ref(), self)
    }

    /// Its cache file, in an aligned buffer that [`Cache::from_bytes`] accepts as is (the
    /// bytes [`Baked::write`] writes).
    pub fn to_aligned_bytes(&self) -> AlignedBytes {
        to_aligned_bytes(self)
    }

    /// [`Baked::to_aligned_bytes`] as a plain vector (one more copy).
    pub fn to_bytes(&self) -> Vec<u8> {
        to_bytes(self)
    }
}

impl BakePlan {
    /// Run the plan and stream its cache to `path`, atomically (as [`Baked::write`]),
    /// without ever holding the file or the tables in memory: the nodes and segments
    /// are written first, then the table rows as the bake finishes them, each block
    /// hashed as it goes out, the hash patched in last. The per-θ results of the bake's
    /// first pass are kept in the same temporary file past the cache's end and cut off
    /// before the rename, so the folder needs free space for about twice the cache while
    /// the bake runs ([`BakePlan::store_bytes`] past the cache's size). The bytes are
    /// those of the in-memory bake of the same plan.
    ///
    /// `progress` hears one unit per θ sample of the first pass, then one per table row
    /// of the second. A bake that would not pass `verify` is refused: the nodes and
    /// segments before the temporary file is created, every table value on its way out
    /// (a non-finite one aborts the write, the previous file untouched).
    pub fn write(&self, path: impl AsRef<Path>, progress: Progress) -> Result<(), CacheError> {
        write_plan(path.as_ref(), self, &|done, total| {
            progress.report(done, total)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// C-TABLES on the way out: the first value that is not finite is named by its row,
    /// kind, sample and byte.
    #[test]
    fn a_non_finite_table_value_is_named_by_its_place() {
        let at = TablesAt {
            offset: 1024,
            kinds: 4,
            n_theta: 8,
        };
        let mut block = vec![0.5f32; 2 * 4 * 8];
        assert!(at.check(&block, 0).is_ok());
        // Row 1 (the second), kind 2, sample 3, in a block starting at value 32 of the
        // section: position 32 + 0 * 32 + 2 * 8 + 3.
        block[2 * 8 + 3] = f32::NAN;
        block[40] = f32::INFINITY;
        match at.check(&block[..32], 32).unwrap_err() {
            CacheError::NonFiniteTable {
                row,
                kind,
                sample,
                offset,
                value,
            } => {
                assert_eq!((row, kind, sample), (1, 2, 3));
                assert_eq!(offset, 1024 + (32 + 19) * TABLE_VALUE_LEN);
                assert!(value.is_nan());
            }
            other => panic!("expected NonFiniteTable, got {other}"),
        }
    }
}
