//! Hostile section tables: lengths, shape, alignment, range, overlap, cover, padding.

use super::*;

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

/// Places the sections of `h` one after the other, each on a 64-byte boundary after the
/// prefix and the header; returns the file's length.
fn place_sections(h: &mut Header) -> u64 {
    let mut at = 56 + format::encode_header(h).len() as u64;
    for s in &mut h.sections {
        at = at.div_ceil(64) * 64;
        s.offset = at;
        at += s.length;
    }
    at
}

/// C-SECTION-ORDER, C-SECTION-UNKNOWN: fixed order, unknown kinds refused in a 1.0 file,
/// a repeated kind always.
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
    // A fourth section: unknown kind (refused in 1.0), or a repeated kind (always).
    for (kind, minor) in [(9u32, 0u16), (2, 0), (2, 1)] {
        let mut h3 = h.clone();
        h3.sections.push(SectionEntry {
            kind,
            offset: 0,
            length: 8,
        });
        let at = place_sections(&mut h3);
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
}

/// C-SECTION-COUNT: each required section present, and no more entries than the cap.
#[test]
fn section_count() {
    let b = small();
    let (_, h) = header_of(&b);
    let bodies = bodies(&b);
    // Only two sections (the header gets shorter: re-place everything).
    let mut h2 = h.clone();
    h2.sections.pop();
    let at = place_sections(&mut h2);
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
