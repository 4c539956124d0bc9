//! Hostile cache files: every rule of `formats/cache.md` broken on purpose, each giving
//! its error (never a panic), plus exhaustive truncations and byte flips and a bounded
//! proptest fuzz over mutated bytes. Rule names (`C-…`) are those of the spec.

use penumbra::cache::format::{self, *};
use penumbra::cache::synthetic::{synthetic, SyntheticSpec};
use penumbra::cache::{self, AlignedBytes, Cache, CacheError};
use proptest::prelude::*;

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
    cache::to_aligned_bytes(&synthetic(&spec(2)))
}

/// 21 nodes over three levels, so that internal nodes other than the root exist.
fn medium() -> AlignedBytes {
    cache::to_aligned_bytes(&synthetic(&spec(3)))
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
                cache::to_bytes(&baked),
                b.as_ref(),
                "a verified file is not canonical"
            );
        }
    }
    ok
}

// ---- the prefix ----

/// C-MAGIC.
#[test]
fn wrong_magic() {
    let b = edit(&small(), |v| v[3] = b'X');
    let e = open_err(&b);
    assert!(matches!(e, CacheError::BadMagic { .. }), "{e}");
    assert!(e.to_string().contains("not a penumbra cache"));
    // A short file that is not a cache: the magic is checked on what there is.
    let e = open_err(&AlignedBytes::from_slice(b"0 0 1"));
    assert!(matches!(e, CacheError::BadMagic { .. }), "{e}");
}

/// C-PREFIX: empty and too short for the prefix.
#[test]
fn empty_and_short_files() {
    for len in [0, 1, 8, 30, 55] {
        let b = AlignedBytes::from_slice(&small()[..len]);
        let e = open_err(&b);
        assert!(
            matches!(e, CacheError::Truncated { needed: 56, .. }),
            "{len}: {e}"
        );
    }
}

/// C-VERSION: a future major version: refused, naming both versions.
#[test]
fn future_major_version() {
    let b = edit_prefix(&small(), |p| {
        p.major = 2;
        p.minor = 3;
    });
    let e = open_err(&b);
    assert!(
        matches!(
            e,
            CacheError::UnsupportedVersion {
                found_major: 2,
                found_minor: 3,
                supported_major: 1,
                ..
            }
        ),
        "{e}"
    );
    let msg = e.to_string();
    assert!(
        msg.contains("2.3") && msg.contains("1.0") && msg.contains("bytes 8..12"),
        "{msg}"
    );
    let e = open_err(&edit_prefix(&small(), |p| p.major = 0));
    assert!(
        matches!(e, CacheError::UnsupportedVersion { found_major: 0, .. }),
        "{e}"
    );
}

/// C-HEADER-CAP: a huge declared header length is refused before anything is decoded.
#[test]
fn huge_header_length() {
    for len in [MAX_HEADER_LEN + 1, u32::MAX] {
        let e = open_err(&edit_prefix(&small(), |p| p.header_len = len));
        assert!(
            matches!(e, CacheError::HeaderTooLarge { max: 65536, .. }),
            "{e}"
        );
    }
    // At the cap, but longer than the file: truncated.
    let e = open_err(&edit_prefix(&small(), |p| p.header_len = MAX_HEADER_LEN));
    assert!(
        matches!(
            e,
            CacheError::Truncated {
                what: "the header",
                ..
            }
        ),
        "{e}"
    );
}

/// C-FILE-LEN: the declared file length must be the file's length.
#[test]
fn declared_file_length() {
    let b = small();
    let e = open_err(&edit_prefix(&b, |p| p.file_len += 1));
    assert!(matches!(e, CacheError::Truncated { .. }), "{e}");
    let e = open_err(&edit_prefix(&b, |p| p.file_len -= 1));
    assert!(matches!(e, CacheError::TrailingBytes { .. }), "{e}");
    // Bytes appended to a valid file.
    let e = open_err(&edit(&b, |v| v.push(0)));
    assert!(matches!(e, CacheError::TrailingBytes { .. }), "{e}");
}

/// C-BUFFER: a misaligned buffer: a clear error, not a panic or a misread.
#[test]
fn misaligned_buffer() {
    let b = small();
    for shift in [1usize, 4, 8, 32] {
        let mut v = vec![0u8; shift];
        v.extend_from_slice(&b);
        let padded = AlignedBytes::from_slice(&v);
        let e = Cache::from_bytes(&padded[shift..]).unwrap_err();
        assert!(
            matches!(e, CacheError::BufferMisaligned { misalignment, align: 64 } if misalignment == shift),
            "{e}"
        );
        assert!(e.to_string().contains("AlignedBytes"));
    }
}

// ---- the header ----

/// C-HEADER-DECODE: a header that does not decode.
#[test]
fn header_garbage() {
    // Shorter than its fields: the bincode decoder runs out of bytes.
    let b = small();
    let (p, _) = header_of(&b);
    let mut v = b.to_vec();
    v[12..16].copy_from_slice(&40u32.to_le_bytes());
    format::rehash(&mut v);
    let e = open_err(&AlignedBytes::from_slice(&v));
    assert!(
        matches!(
            e,
            CacheError::HeaderDecode {
                start: 56,
                end: 96,
                ..
            }
        ),
        "{e}"
    );
    assert!(e.to_string().contains("bytes 56..96"));
    // A section count far beyond the header's bytes: refused by the decoder's limit,
    // without allocating it.
    let at = 56 + p.header_len as usize - 3 * 20 - 8;
    let e = open_err(&edit(&b, |v| {
        v[at..at + 8].copy_from_slice(&u64::MAX.to_le_bytes())
    }));
    assert!(matches!(e, CacheError::HeaderDecode { .. }), "{e}");
}

/// C-HEADER-EXACT: a header with unused bytes, in a file that does not claim a newer minor.
#[test]
fn header_trailing_bytes() {
    let b = small();
    let (_, h) = header_of(&b);
    let mut h2 = h.clone();
    let hb_len = format::encode_header(&h).len() as u64 + 1;
    // Re-place the sections after a one-byte-longer header.
    let mut at = 56 + hb_len;
    for s in &mut h2.sections {
        at = at.div_ceil(64) * 64;
        s.offset = at;
        at += s.length;
    }
    let bodies = bodies(&b);
    let mut v = assemble(0, &h2, &bodies, at).to_vec();
    // header_len + 1: the extra byte (zero) now belongs to the header.
    v[12..16].copy_from_slice(&(hb_len as u32).to_le_bytes());
    format::rehash(&mut v);
    let e = open_err(&AlignedBytes::from_slice(&v));
    assert!(matches!(e, CacheError::HeaderTrailing { .. }), "{e}");
    // The same bytes as version 1.1 are readable (C-MINOR).
    v[10] = 1;
    format::rehash(&mut v);
    let c = Cache::from_bytes(AlignedBytes::from_slice(&v)).unwrap();
    c.verify().unwrap();
}

/// C-PARAMS: invalid parameters.
#[test]
fn bad_params() {
    let e = open_err(&edit_header(&small(), |h| h.params.n_theta = 0));
    assert!(
        matches!(
            e,
            CacheError::BadParam {
                field: "n_theta",
                ..
            }
        ),
        "{e}"
    );
    for cap in [f64::NAN, f64::INFINITY, 0.0, -1.0] {
        let e = open_err(&edit_header(&small(), |h| h.params.density_cap = cap));
        assert!(
            matches!(
                e,
                CacheError::BadParam {
                    field: "density_cap",
                    ..
                }
            ),
            "{cap}: {e}"
        );
    }
}

/// C-COUNTS: at least one node, indices that fit in u32, sizes that do not overflow.
#[test]
fn bad_counts() {
    let e = open_err(&edit_header(&small(), |h| h.node_count = 0));
    assert!(matches!(e, CacheError::EmptyHierarchy), "{e}");
    let e = open_err(&edit_header(&small(), |h| {
        h.node_count = u32::MAX as u64 + 1
    }));
    assert!(
        matches!(
            e,
            CacheError::CountOverflow {
                field: "node_count",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&small(), |h| h.segment_count = u64::MAX));
    assert!(
        matches!(
            e,
            CacheError::CountOverflow {
                field: "segment_count",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&small(), |h| h.table_rows = u32::MAX as u64));
    assert!(
        matches!(
            e,
            CacheError::CountOverflow {
                field: "table_rows",
                ..
            }
        ),
        "{e}"
    );
    // rows × kinds × n_theta × 4 would overflow 64 bits, but n_theta and r1_scales are
    // capped first (a huge n_theta would also make every query slice its θ-range that
    // finely), so this header is refused by the caps before any product is formed.
    let e = open_err(&edit_header(&small(), |h| {
        h.table_rows = 1 << 30;
        h.params.n_theta = u32::MAX;
        h.params.r1_scales = u32::MAX;
    }));
    assert!(
        matches!(
            e,
            CacheError::BadParam {
                field: "n_theta",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&small(), |h| {
        h.params.r1_scales = 40;
    }));
    assert!(
        matches!(
            e,
            CacheError::BadParam {
                field: "r1_scales",
                ..
            }
        ),
        "{e}"
    );
}

// ---- the sections ----

/// C-LENGTHS: lengths that do not match the counts.
#[test]
fn lengths_not_matching_counts() {
    let b = small();
    let e = open_err(&edit_header(&b, |h| h.node_count += 1));
    assert!(
        matches!(
            e,
            CacheError::LengthMismatch {
                section: "nodes",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&b, |h| h.segment_count -= 1));
    assert!(
        matches!(
            e,
            CacheError::LengthMismatch {
                section: "segments",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&b, |h| h.params.r1_scales += 1));
    assert!(
        matches!(
            e,
            CacheError::LengthMismatch {
                section: "tables",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&b, |h| h.sections[1].length -= 48));
    assert!(
        matches!(
            e,
            CacheError::LengthMismatch {
                section: "segments",
                ..
            }
        ),
        "{e}"
    );
}

/// C-SECTION-COUNT, C-SECTION-ORDER, C-SECTION-UNKNOWN: fixed order, each required section present once, unknown kinds refused in a
/// 1.0 file.
#[test]
fn section_table_shape() {
    let b = small();
    let e = open_err(&edit_header(&b, |h| h.sections.swap(0, 1)));
    assert!(
        matches!(
            e,
            CacheError::SectionOrder {
                index: 0,
                found: 2,
                expected: 1,
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_header(&b, |h| h.sections[2].kind = 7));
    assert!(
        matches!(
            e,
            CacheError::SectionOrder {
                index: 2,
                found: 7,
                ..
            }
        ),
        "{e}"
    );

    let (_, h) = header_of(&b);
    let bodies = bodies(&b);
    // Only two sections (the header gets shorter: re-place everything).
    let mut h2 = h.clone();
    h2.sections.pop();
    let mut at = 56 + format::encode_header(&h2).len() as u64;
    for s in &mut h2.sections {
        at = at.div_ceil(64) * 64;
        s.offset = at;
        at += s.length;
    }
    let e = open_err(&assemble(0, &h2, &bodies, at));
    assert!(
        matches!(
            e,
            CacheError::MissingSection {
                missing: "tables",
                kind: 3,
                ..
            }
        ),
        "{e}"
    );

    // A fourth section: unknown kind (refused in 1.0), or a repeated kind (always).
    for (kind, minor) in [(9u32, 0u16), (2, 0), (2, 1)] {
        let mut h3 = h.clone();
        h3.sections.push(SectionEntry {
            kind,
            offset: 0,
            length: 8,
        });
        let mut at = 56 + format::encode_header(&h3).len() as u64;
        for s in &mut h3.sections {
            at = at.div_ceil(64) * 64;
            s.offset = at;
            at += s.length;
        }
        let mut bs = bodies.clone();
        bs.push(vec![1; 8]);
        let e = open_err(&assemble(minor, &h3, &bs, at));
        if kind == 9 {
            assert!(
                matches!(
                    e,
                    CacheError::UnknownSection {
                        index: 3,
                        kind: 9,
                        ..
                    }
                ),
                "{e}"
            );
        } else {
            assert!(
                matches!(e, CacheError::SectionOrder { index: 3, .. }),
                "{e}"
            );
        }
    }
    // Too many entries.
    let mut h4 = h.clone();
    h4.sections.extend((0..MAX_SECTIONS).map(|_| SectionEntry {
        kind: 9,
        offset: 0,
        length: 0,
    }));
    let hb = format::encode_header(&h4);
    let mut v = vec![0u8; 56 + hb.len()];
    let file_len = v.len() as u64;
    v[..56].copy_from_slice(
        &Prefix {
            major: 1,
            minor: 1,
            header_len: hb.len() as u32,
            file_len,
            content_hash: [0; 32],
        }
        .to_bytes(),
    );
    v[56..].copy_from_slice(&hb);
    let e = open_err(&AlignedBytes::from_slice(&v));
    assert!(matches!(e, CacheError::TooManySections { .. }), "{e}");
}

/// C-SECTION-ALIGN: alignment of every section.
#[test]
fn misaligned_section() {
    for i in 0..3 {
        let e = open_err(&edit_header(&small(), |h| h.sections[i].offset += 8));
        assert!(
            matches!(e, CacheError::Misaligned { offset, align: 64, .. } if offset % 64 == 8),
            "{i}: {e}"
        );
    }
}

/// C-SECTION-BOUNDS: a section past the end of the file, or whose end overflows.
#[test]
fn out_of_range_sections() {
    let b = small();
    let len = b.len() as u64;
    let e = open_err(&edit_header(&b, |h| {
        h.sections[2].offset = len.div_ceil(64) * 64
    }));
    assert!(matches!(e, CacheError::SectionOutOfBounds { .. }), "{e}");
    assert!(e.to_string().contains("tables (sections[2])"), "{e}");
    let e = open_err(&edit_header(&b, |h| h.sections[0].offset = u64::MAX - 63));
    assert!(matches!(e, CacheError::SectionOutOfBounds { .. }), "{e}");
    // A length consistent with absurd counts, beyond the file.
    let e = open_err(&edit_header(&b, |h| {
        h.segment_count = 1 << 30;
        h.sections[1].length = (1 << 30) * 48;
    }));
    assert!(matches!(e, CacheError::SectionOutOfBounds { .. }), "{e}");
}

/// C-SECTION-OVERLAP: overlapping sections (with each other and with the header).
#[test]
fn overlapping_sections() {
    let b = small();
    let (_, h) = header_of(&b);
    let e = open_err(&edit_header(&b, |hh| {
        hh.sections[1].offset = h.sections[0].offset
    }));
    assert!(matches!(e, CacheError::Overlap { .. }), "{e}");
    let e = open_err(&edit_header(&b, |hh| hh.sections[0].offset = 0));
    assert!(
        matches!(e, CacheError::Overlap { prev_end, .. } if prev_end == 56 + format::encode_header(&h).len() as u64),
        "{e}"
    );
}

/// C-COVER: sections cover the file exactly: no gap beyond the alignment padding, nothing
/// after the last section.
#[test]
fn gaps_and_trailing_bytes() {
    let b = small();
    let (_, h) = header_of(&b);
    let bodies = bodies(&b);
    let mut h2 = h.clone();
    h2.sections[2].offset += 64;
    let total = h2.sections[2].offset + h2.sections[2].length;
    let e = open_err(&assemble(0, &h2, &bodies, total));
    assert!(
        matches!(e, CacheError::Gap { expected, .. } if expected == h.sections[2].offset),
        "{e}"
    );
    // Trailing zero bytes, declared in the prefix.
    let last = h.sections[2];
    let total = last.offset + last.length + 64;
    let e = open_err(&assemble(0, &h, &bodies, total));
    assert!(
        matches!(
            e,
            CacheError::TrailingBytes {
                what: "the end of the last section",
                ..
            }
        ),
        "{e}"
    );
}

/// C-PADDING: padding bytes must be zero: between the header and the first section, between
/// sections, and the `pad` field of segment records.
#[test]
fn non_zero_padding() {
    let b = small();
    let (p, h) = header_of(&b);
    let after_header = 56 + p.header_len as usize;
    assert!(after_header < h.sections[0].offset as usize);
    let e = open_err(&edit(&b, |v| v[after_header] = 1));
    assert!(
        matches!(e, CacheError::NonZeroPadding { offset, value: 1 } if offset == after_header as u64),
        "{e}"
    );
    let end_nodes = (h.sections[0].offset + h.sections[0].length) as usize;
    assert!(end_nodes < h.sections[1].offset as usize);
    let at = h.sections[1].offset as usize - 1;
    let e = open_err(&edit(&b, |v| v[at] = 0x80));
    assert!(
        matches!(e, CacheError::NonZeroPadding { offset, .. } if offset == at as u64),
        "{e}"
    );
    assert!(e.to_string().contains(&format!("offset {at}")), "{e}");
    let e = verify_err(&edit_segment(&b, 5, |s| s.pad = 0x0100));
    let want = segment_offset(&b, 5) as u64 + 45;
    assert!(
        matches!(e, CacheError::NonZeroPadding { offset, value: 1 } if offset == want),
        "{e}"
    );
}

// ---- the root and the records ----

/// C-ROOT: the root spans every segment at depth 0.
#[test]
fn bad_root() {
    let b = medium();
    let e = open_err(&edit_node(&b, 0, |n| n.depth = 1));
    assert!(
        matches!(e, CacheError::BadRoot { field: "depth", .. }),
        "{e}"
    );
    let e = open_err(&edit_node(&b, 0, |n| n.seg_count -= 1));
    assert!(
        matches!(
            e,
            CacheError::BadRoot {
                field: "seg_count",
                ..
            }
        ),
        "{e}"
    );
    let e = open_err(&edit_node(&b, 0, |n| n.seg_start = 1));
    assert!(
        matches!(
            e,
            CacheError::SegmentRange { .. } | CacheError::BadRoot { .. }
        ),
        "{e}"
    );
    // The root's own indices are followed by open.
    let e = open_err(&edit_node(&b, 0, |n| n.first_child = 0));
    assert!(matches!(e, CacheError::ChildRange { node: 0, .. }), "{e}");
}

/// C-NODE-CHILDREN: children after the node and inside the node table; a leaf's first_child is 0.
#[test]
fn child_range_outside() {
    let b = medium();
    for (node, first, count) in [
        (1, 19, 4),
        (1, 1, 4),
        (2, 0, 4),
        (3, u32::MAX, 2),
        (4, 20, u32::MAX),
    ] {
        let bad = edit_node(&b, node, |n| {
            n.first_child = first;
            n.child_count = count;
        });
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(node).unwrap_err();
        assert!(
            matches!(e, CacheError::ChildRange { node: n, .. } if n == node as u64),
            "{e}"
        );
        let e = c.verify().unwrap_err();
        assert!(matches!(e, CacheError::ChildRange { .. }), "{e}");
        assert!(c.to_baked().is_err());
    }
    let e = verify_err(&edit_node(&b, 7, |n| n.first_child = 9));
    assert!(
        matches!(
            e,
            CacheError::ChildRange {
                node: 7,
                first_child: 9,
                child_count: 0,
                ..
            }
        ),
        "{e}"
    );
}

/// C-NODE-SEGMENTS: segment ranges inside the segment table.
#[test]
fn seg_range_outside() {
    let b = medium();
    for (start, count) in [(31, 2), (32, 1), (u32::MAX, u32::MAX), (0, 33)] {
        let bad = edit_node(&b, 6, |n| {
            n.seg_start = start;
            n.seg_count = count;
        });
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(6).unwrap_err();
        assert!(
            matches!(
                e,
                CacheError::SegmentRange {
                    node: 6,
                    segment_count: 32,
                    ..
                }
            ),
            "{e}"
        );
        assert!(matches!(
            c.verify().unwrap_err(),
            CacheError::SegmentRange { .. }
        ));
    }
}

/// C-NODE-ROW, C-ROWS: table rows: below table_rows for internal nodes, u32::MAX for leaves.
#[test]
fn table_row_outside() {
    let b = medium();
    for (node, row) in [(1, 5), (1, u32::MAX), (2, 1000), (5, 0), (20, 3)] {
        let bad = edit_node(&b, node, |n| n.table_row = row);
        let c = Cache::from_bytes(&bad).unwrap();
        let e = c.node(node).unwrap_err();
        assert!(
            matches!(e, CacheError::TableRow { node: n, table_row, .. } if n == node as u64 && table_row == row),
            "{e}"
        );
        assert!(matches!(
            c.verify().unwrap_err(),
            CacheError::TableRow { .. }
        ));
    }
    // Rows used twice (and so one unused).
    let e = verify_err(&edit_node(&b, 2, |n| n.table_row = 1));
    assert!(matches!(e, CacheError::TableRowUse { row: 1, .. }), "{e}");
}

/// C-NODE-BOX: boxes finite with min <= max.
#[test]
fn bad_boxes() {
    let b = medium();
    for (i, f) in [(0usize, f64::NAN), (3, f64::INFINITY), (7, -1e300)] {
        let bad = edit_node(&b, i, |n| n.max[1] = f);
        match Cache::from_bytes(&bad) {
            Ok(c) => {
                assert!(matches!(c.node(i).unwrap_err(), CacheError::BadBox { .. }));
                assert!(matches!(c.verify().unwrap_err(), CacheError::BadBox { .. }));
            }
            Err(e) => assert!(
                i == 0 && matches!(e, CacheError::BadBox { node: 0, .. }),
                "{e}"
            ),
        }
    }
}

/// C-TREE: the tree: every node reached exactly once from the root, depths, children that
/// tile their parent's segments inside its box.
#[test]
fn tree_shape() {
    let b = medium();
    // Node 2's children are node 1's: nodes 9..13 reached twice.
    let e = verify_err(&edit_node(&b, 2, |n| n.first_child = 5));
    assert!(matches!(e, CacheError::TreeShape { node: 5, .. }), "{e}");
    // Root with 3 children: node 4 and its subtree unreachable, segments not tiled.
    let e = verify_err(&edit_node(&b, 0, |n| n.child_count = 3));
    assert!(matches!(e, CacheError::TreeShape { .. }), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.depth = 3));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    assert!(e.to_string().contains("depth"), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.seg_start += 1));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    let e = verify_err(&edit_node(&b, 6, |n| n.max[0] += 100.0));
    assert!(matches!(e, CacheError::TreeShape { node: 6, .. }), "{e}");
    assert!(e.to_string().contains("box"), "{e}");
}

/// C-SEGMENT: segments: finite, non-degenerate, t in [0, 1], inside the leaf's box, scene
/// indices a permutation.
#[test]
fn bad_segments() {
    let b = medium();
    type Edit = fn(&mut SegmentRecord);
    let edits: [(&str, Edit); 7] = [
        ("not finite", |s| s.a[0] = f64::NAN),
        ("not finite", |s| s.b[1] = f64::NEG_INFINITY),
        ("zero length", |s| s.b = s.a),
        ("transmittance", |s| s.t = 1.5),
        ("transmittance", |s| s.t = f64::NAN),
        ("outside its leaf's box", |s| s.a[0] += 1000.0),
        ("out of range", |s| s.scene_index = 32),
    ];
    for (what, f) in edits {
        let e = verify_err(&edit_segment(&b, 9, f));
        assert!(
            matches!(e, CacheError::BadSegment { index: 9, .. }),
            "{what}: {e}"
        );
        assert!(e.to_string().contains(what), "{what}: {e}");
    }
    let dup = Cache::from_bytes(&b)
        .unwrap()
        .segment(3)
        .unwrap()
        .scene_index;
    let e = verify_err(&edit_segment(&b, 20, |s| s.scene_index = dup));
    assert!(
        matches!(e, CacheError::BadSegment { .. }) && e.to_string().contains("used twice"),
        "{e}"
    );
}

/// C-TABLES: table values finite.
#[test]
fn non_finite_tables() {
    let b = medium();
    let (_, h) = header_of(&b);
    // Row 3, kind 2, sample 1 with kinds = 4, n_theta = 2.
    let at = h.sections[2].offset as usize + ((3 * 4 + 2) * 2 + 1) * 4;
    for v in [f32::NAN, f32::INFINITY] {
        let e = verify_err(&edit(&b, |x| {
            x[at..at + 4].copy_from_slice(&v.to_le_bytes())
        }));
        assert!(
            matches!(e, CacheError::NonFiniteTable { row: 3, kind: 2, sample: 1, offset, .. } if offset == at as u64),
            "{e}"
        );
    }
}

/// C-HASH, C-VERIFY: the content hash: any change to the bytes is caught by verify.
#[test]
fn hash_mismatch() {
    let b = medium();
    let (_, h) = header_of(&b);
    let mut v = b.to_vec();
    let at = h.sections[2].offset as usize;
    v[at] ^= 1; // a table value, still finite
    let bad = AlignedBytes::from_slice(&v);
    let c = Cache::from_bytes(&bad).unwrap();
    let e = c.verify().unwrap_err();
    assert!(matches!(e, CacheError::HashMismatch { .. }), "{e}");
    assert!(e.to_string().contains("bytes 24..56"));
    // The stored hash itself damaged.
    let mut v = b.to_vec();
    v[40] ^= 0x10;
    let c = Cache::from_bytes(AlignedBytes::from_slice(&v)).unwrap();
    assert!(matches!(
        c.verify().unwrap_err(),
        CacheError::HashMismatch { .. }
    ));
}

/// Caller-supplied indices beyond the cache.
#[test]
fn accessor_indices_out_of_range() {
    let b = medium();
    let c = Cache::from_bytes(&b).unwrap();
    assert!(matches!(
        c.node(21).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "node",
            index: 21,
            limit: 21
        }
    ));
    assert!(matches!(
        c.node(usize::MAX).unwrap_err(),
        CacheError::IndexOutOfRange { .. }
    ));
    assert!(matches!(
        c.segment(32).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "segment",
            ..
        }
    ));
    assert!(matches!(
        c.table(5, 0).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "table row",
            ..
        }
    ));
    assert!(matches!(
        c.table(0, 4).unwrap_err(),
        CacheError::IndexOutOfRange {
            what: "table kind",
            ..
        }
    ));
    assert_eq!(c.table(4, 3).unwrap().len(), 2);
    let leaf = *c.node(20).unwrap();
    assert!(c.node_table(&leaf, 0).is_err());
    let forged = NodeRecord {
        seg_start: 30,
        seg_count: 5,
        ..leaf
    };
    assert!(matches!(
        c.segments(&forged).unwrap_err(),
        CacheError::IndexOutOfRange { .. }
    ));
}

// ---- exhaustive damage ----

/// Truncation at every byte offset: open refuses, whether the prefix still declares the
/// old length or was fixed up to the new one (and rehashed).
#[test]
fn truncation_at_every_offset() {
    for b in [small(), medium()] {
        let (p, _) = header_of(&b);
        let header_end = 56 + p.header_len as usize;
        let step = |len: usize| if len <= header_end + 64 { 1 } else { 7 };
        let mut len = 0;
        while len < b.len() {
            let t = AlignedBytes::from_slice(&b[..len]);
            assert!(Cache::from_bytes(&t).is_err(), "truncated at {len} opened");
            if len >= 56 {
                let mut v = b[..len].to_vec();
                v[16..24].copy_from_slice(&(len as u64).to_le_bytes());
                format::rehash(&mut v);
                let t = AlignedBytes::from_slice(&v);
                assert!(
                    Cache::from_bytes(&t).is_err(),
                    "truncated at {len} with a fixed-up length opened"
                );
            }
            len += step(len);
        }
    }
}

/// A flipped byte anywhere in a small cache: open may pass, verify never does, and
/// nothing panics.
#[test]
fn every_single_byte_flip_is_caught() {
    let b = small();
    assert!(exercise(&b));
    for at in 0..b.len() {
        for mask in [0x01u8, 0x80, 0xff] {
            let mut v = b.to_vec();
            v[at] ^= mask;
            assert!(
                !exercise(&AlignedBytes::from_slice(&v)),
                "flip {mask:#x} at byte {at} passed verify"
            );
        }
    }
}

/// The same flips, rehashed: what is left is the structural walk alone. Most flips
/// break a rule; those that pass must still give a canonical file (checked by
/// `exercise`) and never a panic.
#[test]
fn every_rehashed_byte_flip_is_safe() {
    let b = medium();
    let mut accepted = 0;
    for at in 0..b.len() {
        for mask in [0x01u8, 0x80] {
            if (24..56).contains(&at) {
                continue;
            }
            let mut v = b.to_vec();
            v[at] ^= mask;
            format::rehash(&mut v);
            accepted += exercise(&AlignedBytes::from_slice(&v)) as usize;
        }
    }
    // Flips of coordinates and table values stay valid data; the structure does not.
    assert!(accepted > 0 && accepted < b.len() * 2);
}

#[derive(Clone, Debug)]
enum Mutation {
    Flip {
        at: usize,
        mask: u8,
    },
    Set {
        at: usize,
        value: u8,
    },
    Truncate {
        len: usize,
    },
    /// Copy `len` bytes from `from` over `to` (a splice of the file into itself).
    Splice {
        from: usize,
        to: usize,
        len: usize,
    },
    Insert {
        at: usize,
        bytes: Vec<u8>,
    },
    Remove {
        at: usize,
        len: usize,
    },
    /// Overwrite a little-endian u64 with an interesting value (counts, offsets).
    Word {
        at: usize,
        value: u64,
    },
}

fn mutation() -> impl Strategy<Value = Mutation> {
    let interesting = prop_oneof![
        Just(0u64),
        Just(1),
        Just(56),
        Just(64),
        Just(u32::MAX as u64),
        Just(u32::MAX as u64 + 1),
        Just(u64::MAX),
        Just(1 << 40),
        any::<u64>()
    ];
    prop_oneof![
        (any::<usize>(), 1u8..=255).prop_map(|(at, mask)| Mutation::Flip { at, mask }),
        (any::<usize>(), any::<u8>()).prop_map(|(at, value)| Mutation::Set { at, value }),
        any::<usize>().prop_map(|len| Mutation::Truncate { len }),
        (any::<usize>(), any::<usize>(), 1usize..200)
            .prop_map(|(from, to, len)| Mutation::Splice { from, to, len }),
        (
            any::<usize>(),
            proptest::collection::vec(any::<u8>(), 1..70)
        )
            .prop_map(|(at, bytes)| Mutation::Insert { at, bytes }),
        (any::<usize>(), 1usize..100).prop_map(|(at, len)| Mutation::Remove { at, len }),
        (any::<usize>(), interesting).prop_map(|(at, value)| Mutation::Word { at, value }),
    ]
}

fn apply(v: &mut Vec<u8>, m: &Mutation) {
    let n = v.len().max(1);
    match m {
        Mutation::Flip { at, mask } => {
            if let Some(b) = v.get_mut(at % n) {
                *b ^= mask;
            }
        }
        Mutation::Set { at, value } => {
            if let Some(b) = v.get_mut(at % n) {
                *b = *value;
            }
        }
        Mutation::Truncate { len } => v.truncate(len % n),
        Mutation::Splice { from, to, len } => {
            let (from, to) = (from % n, to % n);
            let len = (*len).min(v.len() - from.max(to));
            let chunk = v[from..from + len].to_vec();
            v[to..to + len].copy_from_slice(&chunk);
        }
        Mutation::Insert { at, bytes } => {
            let at = at % (v.len() + 1);
            v.splice(at..at, bytes.iter().copied());
        }
        Mutation::Remove { at, len } => {
            let at = at % n;
            let end = (at + len).min(v.len());
            v.drain(at.min(end)..end);
        }
        Mutation::Word { at, value } => {
            // Aligned to 4 bytes: where the prefix, header and record fields are.
            let at = at % n / 4 * 4;
            let end = (at + 8).min(v.len());
            v[at..end].copy_from_slice(&value.to_le_bytes()[..end - at]);
        }
    }
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 400, max_shrink_iters: 2000, rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::default() })]

    /// Random damage, as it comes (the hash is stale): never a panic, never a pass.
    #[test]
    fn fuzz_mutated_bytes(ms in proptest::collection::vec(mutation(), 1..6), big in any::<bool>()) {
        let b = if big { medium() } else { small() };
        let mut v = b.to_vec();
        for m in &ms {
            apply(&mut v, m);
        }
        let ok = exercise(&AlignedBytes::from_slice(&v));
        prop_assert!(!ok || v == b.to_vec(), "damaged bytes passed verify");
    }

    /// Random damage with the hash recomputed and, half the time, the declared length
    /// fixed up: this reaches the structural checks. Never a panic; a file that passes
    /// is canonical (checked inside `exercise`).
    #[test]
    fn fuzz_mutated_bytes_rehashed(ms in proptest::collection::vec(mutation(), 1..6), big in any::<bool>(), fix_len in any::<bool>()) {
        let b = if big { medium() } else { small() };
        let mut v = b.to_vec();
        for m in &ms {
            apply(&mut v, m);
        }
        if fix_len && v.len() >= 24 {
            let len = v.len() as u64;
            v[16..24].copy_from_slice(&len.to_le_bytes());
        }
        format::rehash(&mut v);
        exercise(&AlignedBytes::from_slice(&v));
    }

    /// Arbitrary bytes behind a valid prefix: the header decoder and section checks.
    #[test]
    fn fuzz_random_after_prefix(tail in proptest::collection::vec(any::<u8>(), 0..600), header_len in 0u32..400) {
        let mut v = small()[..56].to_vec();
        v.extend_from_slice(&tail);
        v[12..16].copy_from_slice(&header_len.to_le_bytes());
        let len = v.len() as u64;
        v[16..24].copy_from_slice(&len.to_le_bytes());
        format::rehash(&mut v);
        prop_assert!(!exercise(&AlignedBytes::from_slice(&v)), "random bytes passed verify");
    }
}
