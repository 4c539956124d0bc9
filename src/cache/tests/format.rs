//! Moved from tests/api/cache_format.rs (they need the synthetic caches of
//! `cache::synthetic`, which are test-only): round trips and determinism at many
//! shapes, the section layout and accessors field by field, the atomic write and the
//! cost of open, and the rules that need the format's records (prefix layout, hash
//! domain, a newer minor). The other positive rules of `formats/cache.md` (golden file,
//! stale scene, alignment, commands) are tested through the public API in
//! tests/api/cache_format.rs.

use crate::bake::Baked;
use crate::cache::format::{
    decode_header, encode_header, rehash, ParamsRecord, Prefix, SectionEntry,
};
use crate::cache::synthetic::{synthetic, SyntheticSpec};
use crate::cache::{AlignedBytes, Cache, CacheError};
use crate::scene::SceneSegment;
use std::path::{Path, PathBuf};

/// The golden bake of tests/api/cache_format.rs, read back from the committed golden file
/// (`golden_file_small_v1` there checks that the file is exactly the bytes of that
/// bake, built field by field).
fn small() -> Baked {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("formats/golden/small-v1.pbc");
    let bytes = AlignedBytes::read_file(&path).expect("formats/golden/small-v1.pbc is missing");
    Cache::from_bytes(bytes)
        .expect("the golden file opens")
        .to_baked()
        .expect("the golden file decodes")
}

/// `Baked` has no `PartialEq` (it is not this module's type): compare field by field,
/// floats by their bits so that -0.0 and NaN payloads count.
fn assert_same(a: &Baked, b: &Baked) {
    assert_eq!(a.params, b.params);
    assert_eq!(a.scene_hash, b.scene_hash);
    assert_eq!(a.hierarchy.nodes, b.hierarchy.nodes);
    assert_eq!(a.hierarchy.order, b.hierarchy.order);
    assert_eq!(a.hierarchy.segments.len(), b.hierarchy.segments.len());
    for (x, y) in a.hierarchy.segments.iter().zip(&b.hierarchy.segments) {
        let bits =
            |s: &SceneSegment| [s.seg.a.x, s.seg.a.y, s.seg.b.x, s.seg.b.y, s.t].map(f64::to_bits);
        assert_eq!(bits(x), bits(y));
    }
    assert_eq!(a.table_row, b.table_row);
    let bits = |t: &[f32]| t.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.tables), bits(&b.tables));
}

fn round_trip(baked: &Baked) {
    let bytes = baked.to_aligned_bytes();
    let c = Cache::from_bytes(&bytes).expect("open");
    c.verify().expect("verify");
    assert_same(&c.to_baked().expect("to_baked"), baked);
    assert_eq!(
        c.to_baked().unwrap().to_bytes(),
        bytes.as_ref(),
        "re-encoding changed the bytes"
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "penumbra-cache-unit-format-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn round_trip_synthetic_sizes() {
    for levels in 1..=5 {
        for (segs, r1) in [(1, 0), (3, 2)] {
            let spec = SyntheticSpec {
                levels,
                segs_per_leaf: segs,
                n_theta: 7,
                r1_scales: r1,
                seed: levels as u64,
            };
            round_trip(&synthetic(&spec));
        }
    }
}

#[test]
fn determinism_same_baked_same_bytes() {
    let a = small().to_bytes();
    let b = small().to_bytes();
    assert_eq!(a, b);
    let spec = SyntheticSpec {
        levels: 4,
        segs_per_leaf: 2,
        n_theta: 5,
        r1_scales: 1,
        seed: 9,
    };
    assert_eq!(synthetic(&spec).to_bytes(), synthetic(&spec).to_bytes());
    // Through the file, too: the written bytes are to_bytes exactly.
    let d = temp_dir("determinism");
    let p = d.join("x.pbc");
    small().write(&p).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), a);
    small().write(&p).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), a);
    std::fs::remove_dir_all(&d).unwrap();
}

/// C-SECTION-ORDER, C-SECTION-ALIGN, C-COVER, C-PADDING, C-LENGTHS: sections: fixed order, 64-byte aligned, minimal zero padding, exact cover,
/// lengths equal to counts × record size; records little-endian as documented.
#[test]
fn section_layout() {
    let baked = synthetic(&SyntheticSpec {
        levels: 3,
        segs_per_leaf: 2,
        n_theta: 3,
        r1_scales: 1,
        seed: 4,
    });
    let bytes = baked.to_aligned_bytes();
    let c = Cache::from_bytes(&bytes).unwrap();
    let s = c.sections();
    assert_eq!(s.iter().map(|s| s.kind).collect::<Vec<_>>(), vec![1, 2, 3]);
    let mut end = (56 + c.prefix().header_len) as u64;
    for sec in &s {
        assert_eq!(sec.offset % 64, 0);
        assert_eq!(
            sec.offset,
            end.div_ceil(64) * 64,
            "no gap beyond alignment padding"
        );
        assert!(bytes[end as usize..sec.offset as usize]
            .iter()
            .all(|&b| b == 0));
        end = sec.offset + sec.length;
    }
    assert_eq!(end, bytes.len() as u64);
    assert_eq!(s[0].length, 21 * 56);
    assert_eq!(s[1].length, 16 * 2 * 48);
    assert_eq!(s[2].length, 5 * 4 * 3 * 4);
    // Node 1's record, field by field, little-endian.
    let at = s[0].offset as usize + 56;
    let n = &baked.hierarchy.nodes[1];
    let f64_at = |o: usize| f64::from_le_bytes(bytes[o..o + 8].try_into().unwrap());
    let u32_at = |o: usize| u32::from_le_bytes(bytes[o..o + 4].try_into().unwrap());
    assert_eq!(
        [f64_at(at), f64_at(at + 8), f64_at(at + 16), f64_at(at + 24)],
        [n.bbox.min.x, n.bbox.min.y, n.bbox.max.x, n.bbox.max.y]
    );
    assert_eq!(
        [
            u32_at(at + 32),
            u32_at(at + 36),
            u32_at(at + 40),
            u32_at(at + 44),
            u32_at(at + 48),
            u32_at(at + 52)
        ],
        [
            n.first_child,
            n.child_count,
            n.seg_start,
            n.seg_count,
            n.depth,
            baked.table_row[1]
        ]
    );
    // Segment 3's record.
    let at = s[1].offset as usize + 3 * 48;
    let g = &baked.hierarchy.segments[3];
    assert_eq!(
        [
            f64_at(at),
            f64_at(at + 8),
            f64_at(at + 16),
            f64_at(at + 24),
            f64_at(at + 32)
        ],
        [g.seg.a.x, g.seg.a.y, g.seg.b.x, g.seg.b.y, g.t]
    );
    assert_eq!(
        [u32_at(at + 40), u32_at(at + 44)],
        [baked.hierarchy.order[3], 0]
    );
    // Table value (row 2, kind 3, sample 1) at ((r * kinds + k) * n_theta + i) * 4.
    let at = s[2].offset as usize + ((2 * 4 + 3) * 3 + 1) * 4;
    assert_eq!(
        f32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()),
        baked.tables[(2 * 4 + 3) * 3 + 1]
    );
}

#[test]
fn accessors_agree_with_baked() {
    let baked = synthetic(&SyntheticSpec {
        levels: 4,
        segs_per_leaf: 3,
        n_theta: 6,
        r1_scales: 2,
        seed: 5,
    });
    let bytes = baked.to_aligned_bytes();
    let c = Cache::from_bytes(&bytes).unwrap();
    assert_eq!(c.params(), baked.params);
    assert_eq!(c.scene_hash(), &baked.scene_hash);
    assert_eq!(c.node_count(), baked.hierarchy.nodes.len() as u64);
    assert_eq!(c.segment_count(), baked.hierarchy.segments.len() as u64);
    assert_eq!(c.table_kinds(), baked.params.table_kinds() as u64);
    let kinds = baked.params.table_kinds();
    let nt = baked.params.n_theta as usize;
    for (i, n) in baked.hierarchy.nodes.iter().enumerate() {
        let r = c.node(i).unwrap();
        assert_eq!(r.bbox(), n.bbox);
        assert_eq!(
            r.children(),
            n.children().start as u64..n.children().end as u64
        );
        let segs = c.segments(r).unwrap();
        for (s, want) in segs.iter().zip(&baked.hierarchy.segments[n.seg_range()]) {
            assert_eq!([s.a, s.b], [want.seg.a.to_array(), want.seg.b.to_array()]);
        }
        if !n.is_leaf() {
            let row = baked.table_row[i] as usize;
            for k in 0..kinds {
                let start = (row * kinds + k) * nt;
                assert_eq!(
                    c.node_table(r, k).unwrap(),
                    &baked.tables[start..start + nt]
                );
            }
        }
    }
}

/// C-WRITE-ATOMIC: the atomic write: parent created, no temp file left, old content replaced
/// whole, inconsistent bakes refused before anything is written.
#[test]
fn atomic_write() {
    let d = temp_dir("atomic");
    let p = d.join("deeper/folder/scene.pbc");
    small().write(&p).unwrap();
    let spec = SyntheticSpec {
        levels: 3,
        segs_per_leaf: 1,
        n_theta: 2,
        r1_scales: 0,
        seed: 1,
    };
    synthetic(&spec).write(&p).unwrap();
    assert_eq!(std::fs::read(&p).unwrap(), synthetic(&spec).to_bytes());
    let names: Vec<_> = std::fs::read_dir(p.parent().unwrap())
        .unwrap()
        .map(|e| e.unwrap().file_name())
        .collect();
    assert_eq!(
        names,
        vec![std::ffi::OsString::from("scene.pbc")],
        "a temp file was left behind"
    );

    let mut bad = small();
    bad.table_row.pop();
    let e = bad.write(&p).unwrap_err();
    assert!(
        matches!(
            e.root(),
            CacheError::BakedShape {
                field: "table_row",
                ..
            }
        ),
        "{e}"
    );
    let mut bad = small();
    bad.hierarchy.nodes[2].first_child = 1;
    let e = bad.write(&p).unwrap_err();
    assert!(matches!(e, CacheError::InvalidBaked(_)), "{e}");
    assert!(
        matches!(e.root(), CacheError::ChildRange { node: 2, .. }),
        "{e}"
    );
    // Refused bakes leave the previous file untouched.
    assert_eq!(std::fs::read(&p).unwrap(), synthetic(&spec).to_bytes());

    // A folder where the file should be: refused by name (it is not a regular file,
    // tests/api/bake_stream.rs has the other kinds), no temp file.
    let e = small().write(d.join("deeper")).unwrap_err();
    assert!(
        matches!(e, CacheError::File(crate::fs::Error::NotRegularFile { .. })),
        "{e}"
    );
    assert!(e.to_string().contains("deeper"), "{e}");
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 1);
    std::fs::remove_dir_all(&d).unwrap();
}

/// C-OPEN-COST: open's work does not depend on the file size: it reads the prefix, the header,
/// the padding and the root record only. Checked by counting: a cache whose body is
/// entirely garbage (but whose hash is not checked) opens as long as those are intact.
#[test]
fn open_reads_only_header_padding_and_root() {
    let baked = synthetic(&SyntheticSpec {
        levels: 5,
        segs_per_leaf: 2,
        n_theta: 8,
        r1_scales: 1,
        seed: 3,
    });
    let mut bytes = baked.to_aligned_bytes();
    let c = Cache::from_bytes(&bytes).unwrap();
    // Every record byte after the root record becomes 0xff (NaN boxes, indices far out
    // of range); the padding between sections stays zero.
    let mut ranges: Vec<(usize, usize)> = c
        .sections()
        .iter()
        .map(|s| (s.offset as usize, (s.offset + s.length) as usize))
        .collect();
    ranges[0].0 += 56;
    drop(c);
    let b = bytes.as_mut_slice();
    for (from, to) in ranges {
        for x in &mut b[from..to] {
            *x = 0xff;
        }
    }
    let c = Cache::from_bytes(&bytes).expect("open does not look past the root record");
    assert!(c.verify().is_err());
    assert!(c.node(1).is_err());
}

/// C-MAGIC, C-VERSION, C-FILE-LEN, C-HASH, C-HEADER-DECODE: the prefix: magic, version, header length, file length, hash, little-endian.
#[test]
fn prefix_layout() {
    let b = small().to_bytes();
    assert_eq!(&b[0..8], b"\x89PBC\r\n\x1a\n");
    assert_eq!(u16::from_le_bytes([b[8], b[9]]), 1);
    assert_eq!(u16::from_le_bytes([b[10], b[11]]), 0);
    let header_len = u32::from_le_bytes(b[12..16].try_into().unwrap()) as usize;
    assert_eq!(
        u64::from_le_bytes(b[16..24].try_into().unwrap()),
        b.len() as u64
    );
    let mut h = blake3::Hasher::new();
    h.update(&b[..24]);
    h.update(&b[56..]);
    assert_eq!(
        &b[24..56],
        h.finalize().as_bytes(),
        "the hash covers every byte but its own field"
    );
    // bincode, fixed-width little-endian integers, decoded from exactly header_len bytes.
    let (header, used) = decode_header(&b[56..56 + header_len]).unwrap();
    assert_eq!(used, header_len);
    assert_eq!(header.params, ParamsRecord::from(small().params));
    assert_eq!(header.node_count, 5);
    assert_eq!(header.segment_count, 4);
    assert_eq!(header.table_rows, 2);
    // Fixed-width: node_count is the 8 bytes after params (5 × u32, f64, u32 = 32 bytes)
    // and the scene hash (32 bytes).
    assert_eq!(&b[56 + 64..56 + 72], &5u64.to_le_bytes());
}

/// C-MINOR, C-SECTION-UNKNOWN, C-HEADER-EXACT: a newer minor of the same major is readable: a trailing header field and an
/// extra section of an unknown kind are skipped.
#[test]
fn newer_minor_is_readable() {
    let base = small().to_bytes();
    let header_len = u32::from_le_bytes(base[12..16].try_into().unwrap()) as usize;
    let (mut header, _) = decode_header(&base[56..56 + header_len]).unwrap();
    let extra = vec![7u8; 10];
    header.sections.push(SectionEntry {
        kind: 99,
        offset: 0,
        length: extra.len() as u64,
    });
    // A 1.1 header: the 1.0 fields, then 5 bytes of a field 1.0 does not know.
    let new_len = encode_header(&header).len() + 5;
    let mut at = (56 + new_len) as u64;
    for s in &mut header.sections {
        at = at.div_ceil(64) * 64;
        s.offset = at;
        at += s.length;
    }
    let mut hb = encode_header(&header);
    hb.extend_from_slice(&[1, 2, 3, 4, 5]);
    let mut file = vec![0u8; at as usize];
    let prefix = Prefix {
        major: 1,
        minor: 1,
        header_len: hb.len() as u32,
        file_len: at,
        content_hash: [0; 32],
    };
    file[..56].copy_from_slice(&prefix.to_bytes());
    file[56..56 + hb.len()].copy_from_slice(&hb);
    let (old, _) = decode_header(&base[56..56 + header_len]).unwrap();
    for (i, s) in header.sections.iter().enumerate() {
        let body: &[u8] = match old.sections.get(i) {
            Some(o) => &base[o.offset as usize..(o.offset + o.length) as usize],
            None => &extra,
        };
        file[s.offset as usize..(s.offset + s.length) as usize].copy_from_slice(body);
    }
    rehash(&mut file);
    let c = Cache::from_bytes(AlignedBytes::from_slice(&file)).expect("a 1.1 file opens");
    c.verify().expect("and verifies");
    assert_eq!(c.version(), (1, 1));
    assert_same(&c.to_baked().unwrap(), &small());

    // The same file claiming 1.0 is refused: 1.0 has no such field nor section.
    let mut as10 = file.clone();
    as10[10] = 0;
    rehash(&mut as10);
    let e = Cache::from_bytes(AlignedBytes::from_slice(&as10)).unwrap_err();
    assert!(matches!(e, CacheError::HeaderTrailing { .. }), "{e}");
}
