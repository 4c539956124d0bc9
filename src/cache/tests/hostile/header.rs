//! Hostile prefixes (magic, version, header and file lengths, buffer alignment) and headers (garbage, trailing bytes, parameters, counts).

use super::*;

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

/// Regression: a header cut short was reported in the decoder's Rust debug text
/// (`does not decode: UnexpectedEnd { additional: 4 }`); the message says it in words,
/// and what to do.
#[test]
fn a_header_decode_error_is_words_not_rust_debug_text() {
    let b = small();
    let mut v = b.to_vec();
    // A header of 4 bytes: the decoder needs more.
    v[12..16].copy_from_slice(&4u32.to_le_bytes());
    format::rehash(&mut v);
    let e = open_err(&AlignedBytes::from_slice(&v));
    let msg = e.to_string();
    assert!(
        matches!(
            e,
            CacheError::HeaderDecode {
                start: 56,
                end: 60,
                ..
            }
        ),
        "{msg}"
    );
    assert_eq!(
        msg,
        "header (bytes 56..60) does not decode: it ends before its fields do (4 more bytes \
         needed); the file is damaged: bake the scene again"
    );
    assert!(
        !msg.contains('{') && !msg.contains("UnexpectedEnd"),
        "{msg}"
    );
}
