//! Writing a cache: deterministic bytes (`formats/cache.md` §Determinism) and an atomic
//! replace of the file on disk (§Writing).

use std::fs;
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};

use super::error::CacheError;
use super::format::*;
use super::reader::{AlignedBytes, Cache};
use crate::bake::Baked;

fn row_len(baked: &Baked) -> u64 {
    (baked.params.table_kinds() as u64).saturating_mul(baked.params.n_theta as u64)
}

/// The header and section layout of `baked`: every offset follows from the counts.
fn layout(baked: &Baked) -> (Header, Vec<u8>, u64) {
    let h = &baked.hierarchy;
    let rl = row_len(baked);
    let table_rows = (baked.tables.len() as u64).checked_div(rl).unwrap_or(0);
    let lengths = [
        (
            SECTION_NODES,
            (h.nodes.len() as u64).saturating_mul(NODE_RECORD_LEN),
        ),
        (
            SECTION_SEGMENTS,
            (h.segments.len() as u64).saturating_mul(SEGMENT_RECORD_LEN),
        ),
        (
            SECTION_TABLES,
            table_rows
                .saturating_mul(rl)
                .saturating_mul(TABLE_VALUE_LEN),
        ),
    ];
    let mut header = Header {
        params: baked.params.into(),
        scene_hash: baked.scene_hash,
        node_count: h.nodes.len() as u64,
        segment_count: h.segments.len() as u64,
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

/// The cache file of `baked`, in an aligned buffer that [`Cache::open`] accepts as is.
///
/// Deterministic: the bytes depend only on `baked` (no time, host, path or thread
/// count). A `Baked` that breaks the format's invariants is encoded as faithfully as
/// the format allows and then fails [`Cache::verify`]; [`check_baked`] says why, and
/// [`write`] refuses it.
pub fn to_aligned_bytes(baked: &Baked) -> AlignedBytes {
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
        let rec = NodeRecord {
            min: n.bbox.min.to_array(),
            max: n.bbox.max.to_array(),
            first_child: n.first_child,
            child_count: n.child_count,
            seg_start: n.seg_start,
            seg_count: n.seg_count,
            depth: n.depth,
            table_row: baked.table_row.get(i).copied().unwrap_or(NO_ROW),
        };
        let at = nodes_at + i * NODE_RECORD_LEN as usize;
        buf[at..at + NODE_RECORD_LEN as usize].copy_from_slice(&rec.to_le_bytes());
    }
    let segs_at = header.sections[1].offset as usize;
    for (i, s) in h.segments.iter().enumerate() {
        let rec = SegmentRecord {
            a: s.seg.a.to_array(),
            b: s.seg.b.to_array(),
            t: s.t,
            // A missing entry becomes an out-of-range index, which verify reports.
            scene_index: h.order.get(i).copied().unwrap_or(u32::MAX),
            pad: 0,
        };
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

/// [`to_aligned_bytes`] as a plain vector (one more copy).
pub fn to_bytes(baked: &Baked) -> Vec<u8> {
    to_aligned_bytes(baked).as_ref().to_vec()
}

/// Whether `baked` can be written: its vectors agree in length, and its cache passes
/// the structural checks of [`Cache::verify`].
pub fn check_baked(baked: &Baked) -> Result<(), CacheError> {
    check_shape(baked).map_err(|e| CacheError::InvalidBaked(Box::new(e)))?;
    let bytes = to_aligned_bytes(baked);
    check_bytes(&bytes)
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
    let cache = Cache::open(bytes).map_err(wrap)?;
    cache.verify_structure().map_err(wrap)
}

static TEMP_COUNTER: AtomicU64 = AtomicU64::new(0);

/// Write the cache of `baked` to `path`, atomically: readers see the old file or the
/// new one, never a part. Creates the parent folder if missing. Refuses a `Baked` that
/// [`check_baked`] rejects, so a file written here always passes `verify`.
pub fn write(path: &Path, baked: &Baked) -> Result<(), CacheError> {
    check_shape(baked).map_err(|e| CacheError::InvalidBaked(Box::new(e)))?;
    let bytes = to_aligned_bytes(baked);
    check_bytes(&bytes)?;
    write_bytes_atomic(path, bytes.as_ref())
}

/// Temp file in the target's folder (a rename is atomic only within one file system),
/// write, fsync, rename over the target, fsync the folder (so the rename itself
/// survives a crash).
pub fn write_bytes_atomic(path: &Path, bytes: &[u8]) -> Result<(), CacheError> {
    let dir: PathBuf = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
        _ => PathBuf::from("."),
    };
    let name = path.file_name().ok_or_else(|| {
        CacheError::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "the cache path has no file name",
            ),
        )
    })?;
    fs::create_dir_all(&dir).map_err(|e| CacheError::io(&dir, e))?;
    let tmp = dir.join(format!(
        ".{}.tmp-{}-{}",
        name.to_string_lossy(),
        std::process::id(),
        TEMP_COUNTER.fetch_add(1, Ordering::Relaxed)
    ));
    let result = (|| {
        let mut f = fs::OpenOptions::new()
            .write(true)
            .create_new(true)
            .open(&tmp)
            .map_err(|e| CacheError::io(&tmp, e))?;
        f.write_all(bytes).map_err(|e| CacheError::io(&tmp, e))?;
        f.sync_all().map_err(|e| CacheError::io(&tmp, e))?;
        drop(f);
        fs::rename(&tmp, path).map_err(|e| CacheError::io(path, e))
    })();
    if result.is_err() {
        let _ = fs::remove_file(&tmp);
    }
    result?;
    sync_dir(&dir)
}

#[cfg(unix)]
fn sync_dir(dir: &Path) -> Result<(), CacheError> {
    fs::File::open(dir)
        .and_then(|d| d.sync_all())
        .map_err(|e| CacheError::io(dir, e))
}

#[cfg(not(unix))]
fn sync_dir(_dir: &Path) -> Result<(), CacheError> {
    // Folders cannot be opened as files here; the rename is as durable as the OS makes it.
    Ok(())
}
