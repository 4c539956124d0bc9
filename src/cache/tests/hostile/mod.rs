//! Moved from tests/cache_hostile.rs (they need the synthetic caches of
//! `cache::synthetic`, which are test-only): hostile cache files, every rule of
//! `formats/cache.md` broken on purpose, each giving its error (never a panic), plus
//! exhaustive truncations and byte flips and a bounded proptest fuzz over mutated bytes.
//! Rule names (`C-…`) are those of the spec. The helpers are here; the tests are in
//! one file per part of the file they damage.

mod damage;
mod header;
mod records;
mod sections;

use crate::cache::format::{self, *};
use crate::cache::synthetic::{synthetic, SyntheticSpec};
use crate::cache::{AlignedBytes, Cache, CacheError};

fn spec(levels: u32) -> SyntheticSpec {
    SyntheticSpec {
        levels,
        segs_per_leaf: 2,
        n_theta: 2,
        r1_scales: 1,
        seed: 11,
    }
}

/// A small valid cache: 5 nodes (root and 4 leaves), 8 segments, 1 table row.
fn small() -> AlignedBytes {
    synthetic(&spec(2)).to_aligned_bytes()
}

/// 21 nodes over three levels, so that internal nodes other than the root exist.
fn medium() -> AlignedBytes {
    synthetic(&spec(3)).to_aligned_bytes()
}

fn header_of(b: &[u8]) -> (Prefix, Header) {
    let p = Prefix::parse(b).unwrap();
    let (h, _) = format::decode_header(&b[56..56 + p.header_len as usize]).unwrap();
    (p, h)
}

/// `b` with its bytes edited by `f`, then rehashed (so that only the edit is wrong).
fn edit(b: &AlignedBytes, f: impl FnOnce(&mut Vec<u8>)) -> AlignedBytes {
    let mut v = b.to_vec();
    f(&mut v);
    format::rehash(&mut v);
    AlignedBytes::from_slice(&v)
}

/// `b` with its header edited by `f` (the header keeps its length: every field is
/// fixed-width), rehashed.
fn edit_header(b: &AlignedBytes, f: impl FnOnce(&mut Header)) -> AlignedBytes {
    let (p, mut h) = header_of(b);
    f(&mut h);
    let hb = format::encode_header(&h);
    assert_eq!(
        hb.len(),
        p.header_len as usize,
        "edit_header is for same-length edits"
    );
    edit(b, |v| v[56..56 + hb.len()].copy_from_slice(&hb))
}

fn edit_prefix(b: &AlignedBytes, f: impl FnOnce(&mut Prefix)) -> AlignedBytes {
    let mut p = Prefix::parse(b).unwrap();
    f(&mut p);
    edit(b, |v| v[..56].copy_from_slice(&p.to_bytes()))
}

/// A file assembled from a header whose section entries the caller set, with the given
/// bodies placed at those offsets and `total` bytes in all.
fn assemble(minor: u16, h: &Header, bodies: &[Vec<u8>], total: u64) -> AlignedBytes {
    let hb = format::encode_header(h);
    let mut v = vec![0u8; total as usize];
    let p = Prefix {
        major: 1,
        minor,
        header_len: hb.len() as u32,
        file_len: total,
        content_hash: [0; 32],
    };
    v[..56].copy_from_slice(&p.to_bytes());
    v[56..56 + hb.len()].copy_from_slice(&hb);
    for (s, body) in h.sections.iter().zip(bodies) {
        let end = (s.offset as usize + body.len()).min(v.len());
        let n = end.saturating_sub(s.offset as usize);
        if n > 0 {
            v[s.offset as usize..end].copy_from_slice(&body[..n]);
        }
    }
    format::rehash(&mut v);
    AlignedBytes::from_slice(&v)
}

fn bodies(b: &[u8]) -> Vec<Vec<u8>> {
    let (_, h) = header_of(b);
    h.sections
        .iter()
        .map(|s| b[s.offset as usize..(s.offset + s.length) as usize].to_vec())
        .collect()
}

fn node_offset(b: &[u8], i: usize) -> usize {
    header_of(b).1.sections[0].offset as usize + i * 56
}

fn segment_offset(b: &[u8], i: usize) -> usize {
    header_of(b).1.sections[1].offset as usize + i * 48
}

fn edit_node(b: &AlignedBytes, i: usize, f: impl FnOnce(&mut NodeRecord)) -> AlignedBytes {
    let at = node_offset(b, i);
    edit(b, |v| {
        let mut r: NodeRecord = bytemuck::pod_read_unaligned(&v[at..at + 56]);
        f(&mut r);
        v[at..at + 56].copy_from_slice(&r.to_le_bytes());
    })
}

fn edit_segment(b: &AlignedBytes, i: usize, f: impl FnOnce(&mut SegmentRecord)) -> AlignedBytes {
    let at = segment_offset(b, i);
    edit(b, |v| {
        let mut r: SegmentRecord = bytemuck::pod_read_unaligned(&v[at..at + 48]);
        f(&mut r);
        v[at..at + 48].copy_from_slice(&r.to_le_bytes());
    })
}

fn open_err(b: &AlignedBytes) -> CacheError {
    match Cache::from_bytes(b) {
        Ok(_) => panic!("open accepted a hostile file"),
        Err(e) => {
            let msg = e.to_string();
            assert!(
                !msg.contains('\n') && !msg.is_empty(),
                "messages are one line: {msg:?}"
            );
            e
        }
    }
}

/// Opens (the edit is per-record), but `verify` and the structural walk refuse it.
fn verify_err(b: &AlignedBytes) -> CacheError {
    let c = Cache::from_bytes(b).expect("a per-record defect must not stop open");
    let e = c.verify().expect_err("verify accepted a hostile file");
    assert!(!e.to_string().contains('\n'));
    e
}

/// Everything a reader can be asked, on any bytes: must never panic. Returns whether
/// the file verifies.
fn exercise(b: &AlignedBytes) -> bool {
    let Ok(c) = Cache::from_bytes(b) else {
        return false;
    };
    let _ = (c.params(), c.scene_hash(), c.sections(), c.header());
    let n = c.node_count().min(100_000) as usize;
    for i in 0..n + 1 {
        if let Ok(node) = c.node(i) {
            let _ = c.segments(node);
            for k in 0..c.table_kinds() as usize + 1 {
                let _ = c.node_table(node, k);
            }
            for ch in node.children() {
                let _ = c.node(ch as usize);
            }
        }
    }
    for i in 0..c.segment_count().min(100_000) as usize + 1 {
        let _ = c.segment(i);
    }
    for r in 0..c.table_rows().min(1000) as u32 + 1 {
        let _ = c.table(r, 0);
    }
    let _ = c.table(u32::MAX, usize::MAX);
    let forged = NodeRecord {
        seg_start: u32::MAX,
        seg_count: u32::MAX,
        ..bytemuck::Zeroable::zeroed()
    };
    let _ = c.segments(&forged);
    let _ = c.check_scene(&[0; 32]);
    let baked = c.to_baked();
    let ok = c.verify().is_ok();
    if ok {
        // A file that verifies is canonical: it re-encodes to the same bytes.
        let baked = baked.expect("verify passed but to_baked failed");
        if c.version() == (FORMAT_MAJOR, FORMAT_MINOR) {
            assert_eq!(
                baked.to_bytes(),
                b.as_ref(),
                "a verified file is not canonical"
            );
        }
    }
    ok
}
