//! Opening a cache (formats/cache.md C-OPEN-COST): [`Cache::from_bytes`] checks, in the
//! spec's order and in time independent of the file's size, every rule of §2–§4 and
//! C-ROOT, one function per rule (or per group of rules checked together), named after
//! it. The per-record rules are the accessors' ([`Cache::node`]); the rules on the whole
//! are [`Cache::verify`]'s.

use std::path::Path;

use super::aligned::BUFFER_ALIGN;
use super::error::CacheError;
use super::format::*;
use super::reader::Cache;

impl Cache<memmap2::Mmap> {
    /// Map the cache file at `path` and check it as [`Cache::from_bytes`] does. Errors
    /// name the file.
    ///
    /// A memory map assumes that the file is not changed in place while it is mapped:
    /// then the bytes a query reads could change under it, and a read past a new, shorter
    /// end raises SIGBUS (the process dies without an error, unless it handles the
    /// signal as the `penumbra` binary does). [`Baked::write`](crate::Baked::write) never does
    /// this: it renames a new file over the old one, and maps of the old one keep
    /// reading the old inode. Replace a cache in use the same way (`mv`, not `cp` over
    /// it), or read it with [`AlignedBytes::read_file`](super::AlignedBytes::read_file) and [`Cache::from_bytes`] to take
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
}

impl<D: AsRef<[u8]>> Cache<D> {
    /// Check the structure that every query relies on, in time independent of the
    /// file's size: prefix, version, header (capped, then decoded), file length, every
    /// section's bounds, alignment, order and padding, section lengths against the
    /// counts, and the root node. Per-record indices are checked by the accessors.
    ///
    /// `data` must start at a [`BUFFER_ALIGN`]-byte boundary: a memory map, an
    /// [`AlignedBytes`](super::AlignedBytes), or a slice of either. To open a file, use [`Cache::open`].
    pub fn from_bytes(data: D) -> Result<Self, CacheError> {
        let bytes = data.as_ref();
        // C-MAGIC, C-PREFIX.
        let prefix = Prefix::parse(bytes)?;
        check_version(&prefix)?;
        check_little_endian_host()?;
        check_buffer(bytes)?;
        check_header_cap(&prefix)?;
        let header_end = check_file_len(&prefix, bytes.len() as u64)?;
        let header = decode_header_exact(&prefix, bytes, header_end)?;
        check_params(&header.params)?;
        let expected_len = check_counts(&header)?;
        check_section_count(header.sections.len())?;
        check_sections(&prefix, &header, &expected_len, bytes, header_end)?;

        let offset_of = |i: usize| header.sections.get(i).map(|s| s.offset).unwrap_or(0);
        let cache = Cache {
            nodes_at: offset_of(0),
            segments_at: offset_of(1),
            tables_at: offset_of(2),
            kinds: table_kinds(&header.params),
            n_theta: header.params.n_theta as u64,
            prefix,
            header,
            data,
        };
        cache.check_root()?;
        Ok(cache)
    }

    /// C-ROOT, with node 0's record rules (checked by [`Cache::node`]).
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
}

/// A newer minor of our major may add what this reader skips (C-MINOR).
fn newer_minor(minor: u16) -> bool {
    minor > FORMAT_MINOR
}

/// Table kinds per row: τ̄, the two R2 and one R1 per scale (C-TABLES).
fn table_kinds(params: &ParamsRecord) -> u64 {
    crate::bake::table::R1_FIRST as u64 + params.r1_scales as u64
}

/// C-VERSION: only our major.
fn check_version(prefix: &Prefix) -> Result<(), CacheError> {
    if prefix.major != FORMAT_MAJOR {
        return Err(CacheError::UnsupportedVersion {
            found_major: prefix.major,
            found_minor: prefix.minor,
            supported_major: FORMAT_MAJOR,
            supported_minor: FORMAT_MINOR,
        });
    }
    Ok(())
}

/// C-LE-HOST: records are used in place, so the host must read little-endian.
fn check_little_endian_host() -> Result<(), CacheError> {
    if cfg!(target_endian = "big") {
        return Err(CacheError::UnsupportedHost);
    }
    Ok(())
}

/// C-BUFFER: the buffer starts at a 64-byte boundary.
fn check_buffer(bytes: &[u8]) -> Result<(), CacheError> {
    let misalignment = bytes.as_ptr() as usize % BUFFER_ALIGN;
    if misalignment != 0 {
        return Err(CacheError::BufferMisaligned {
            misalignment,
            align: BUFFER_ALIGN,
        });
    }
    Ok(())
}

/// C-HEADER-CAP, before anything of the header is read.
fn check_header_cap(prefix: &Prefix) -> Result<(), CacheError> {
    if prefix.header_len > MAX_HEADER_LEN {
        return Err(CacheError::HeaderTooLarge {
            len: prefix.header_len as u64,
            max: MAX_HEADER_LEN as u64,
        });
    }
    Ok(())
}

/// C-FILE-LEN: the header within the file, and the file exactly `file_len` long.
/// Returns the end of the header.
fn check_file_len(prefix: &Prefix, len: u64) -> Result<u64, CacheError> {
    let header_end = PREFIX_LEN as u64 + prefix.header_len as u64;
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
    Ok(header_end)
}

/// C-HEADER-DECODE and C-HEADER-EXACT (bytes after the last field only in a newer
/// minor, C-MINOR).
fn decode_header_exact(
    prefix: &Prefix,
    bytes: &[u8],
    header_end: u64,
) -> Result<Header, CacheError> {
    let header_start = PREFIX_LEN as u64;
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
    Ok(header)
}

/// C-PARAMS.
fn check_params(p: &ParamsRecord) -> Result<(), CacheError> {
    let max_n_theta = crate::bake::BakeParams::MAX_N_THETA;
    if p.n_theta == 0 || p.n_theta > max_n_theta {
        // A huge n_theta would make every query cut its θ-range into that many
        // cells: capped like the bake caps it.
        return Err(CacheError::BadParam {
            field: "n_theta",
            value: p.n_theta.to_string(),
            rule: format!("between 1 and {max_n_theta} θ samples"),
        });
    }
    if p.r1_scales > 32 || (p.r1_scales > 0 && (1u64 << (p.r1_scales - 1)) > p.n_theta as u64) {
        return Err(CacheError::BadParam {
            field: "r1_scales",
            value: p.r1_scales.to_string(),
            rule: "2^(r1_scales - 1) must not exceed n_theta".into(),
        });
    }
    if !(p.density_cap.is_finite() && p.density_cap > 0.0) {
        return Err(CacheError::BadParam {
            field: "density_cap",
            value: p.density_cap.to_string(),
            rule: "a finite positive density".into(),
        });
    }
    Ok(())
}

/// C-COUNTS: a root, `u32` indices, sizes without overflow. Returns the lengths the
/// three sections must have (C-LENGTHS).
fn check_counts(header: &Header) -> Result<[u64; 3], CacheError> {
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
    index_limit("table_rows", header.table_rows, NO_ROW as u64 - 1)?;
    let overflow = |field, value| CacheError::CountOverflow {
        field,
        value,
        rule: "its byte size overflows 64 bits",
    };
    let table_len = table_kinds(&header.params)
        .checked_mul(header.params.n_theta as u64)
        .and_then(|v| v.checked_mul(header.table_rows))
        .and_then(|v| v.checked_mul(TABLE_VALUE_LEN))
        .ok_or_else(|| overflow("table_rows", header.table_rows))?;
    Ok([
        header
            .node_count
            .checked_mul(NODE_RECORD_LEN)
            .ok_or_else(|| overflow("node_count", header.node_count))?,
        header
            .segment_count
            .checked_mul(SEGMENT_RECORD_LEN)
            .ok_or_else(|| overflow("segment_count", header.segment_count))?,
        table_len,
    ])
}

/// C-SECTION-COUNT.
fn check_section_count(count: usize) -> Result<(), CacheError> {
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
    Ok(())
}

/// Every section in file order, then C-COVER's last rule: the last one ends the file.
fn check_sections(
    prefix: &Prefix,
    header: &Header,
    expected_len: &[u64; 3],
    bytes: &[u8],
    header_end: u64,
) -> Result<(), CacheError> {
    let len = bytes.len() as u64;
    let mut prev_end = header_end;
    for (i, s) in header.sections.iter().enumerate() {
        check_section_kind(prefix, i, s, expected_len)?;
        let name = || section_name(i, s.kind);
        check_section_align(s, name)?;
        let end = check_section_bounds(s, len, name)?;
        check_section_overlap(s, prev_end, name)?;
        check_cover(s, prev_end, name)?;
        check_padding(bytes, prev_end, s.offset)?;
        prev_end = end;
    }
    if prev_end != len {
        return Err(CacheError::TrailingBytes {
            what: "the end of the last section",
            end: prev_end,
            file_len: len,
        });
    }
    Ok(())
}

/// C-SECTION-ORDER and C-LENGTHS for the first three entries; C-SECTION-UNKNOWN for
/// the others.
fn check_section_kind(
    prefix: &Prefix,
    i: usize,
    s: &SectionEntry,
    expected_len: &[u64; 3],
) -> Result<(), CacheError> {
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
    Ok(())
}

/// C-SECTION-ALIGN.
fn check_section_align(s: &SectionEntry, name: impl Fn() -> String) -> Result<(), CacheError> {
    if s.offset % SECTION_ALIGN != 0 {
        return Err(CacheError::Misaligned {
            section: name(),
            offset: s.offset,
            align: SECTION_ALIGN,
        });
    }
    Ok(())
}

/// C-SECTION-BOUNDS. Returns the section's end.
fn check_section_bounds(
    s: &SectionEntry,
    len: u64,
    name: impl Fn() -> String,
) -> Result<u64, CacheError> {
    match s.offset.checked_add(s.length) {
        Some(end) if end <= len => Ok(end),
        _ => Err(CacheError::SectionOutOfBounds {
            section: name(),
            offset: s.offset,
            length: s.length,
            file_len: len,
        }),
    }
}

/// C-SECTION-OVERLAP: at or after the end of what precedes it.
fn check_section_overlap(
    s: &SectionEntry,
    prev_end: u64,
    name: impl Fn() -> String,
) -> Result<(), CacheError> {
    if s.offset < prev_end {
        return Err(CacheError::Overlap {
            section: name(),
            offset: s.offset,
            prev_end,
        });
    }
    Ok(())
}

/// C-COVER: at the first multiple of 64 at or after the end of what precedes it.
fn check_cover(
    s: &SectionEntry,
    prev_end: u64,
    name: impl Fn() -> String,
) -> Result<(), CacheError> {
    // prev_end <= len, so this cannot overflow in practice; treat overflow as a gap.
    let expected = align_up(prev_end).unwrap_or(u64::MAX);
    if s.offset > expected {
        return Err(CacheError::Gap {
            section: name(),
            offset: s.offset,
            expected,
        });
    }
    Ok(())
}

/// C-PADDING between sections: the bytes `from..to` of the file must be zero.
fn check_padding(bytes: &[u8], from: u64, to: u64) -> Result<(), CacheError> {
    let pad = bytes.get(from as usize..to as usize).unwrap_or_default();
    match pad.iter().position(|b| *b != 0) {
        Some(pos) => Err(CacheError::NonZeroPadding {
            offset: from + pos as u64,
            value: pad.get(pos).copied().unwrap_or(0),
        }),
        None => Ok(()),
    }
}

fn section_name(index: usize, kind: u32) -> String {
    match REQUIRED_SECTIONS.iter().find(|(k, _)| *k == kind) {
        Some((_, name)) => format!("{name} (sections[{index}])"),
        None => format!("of kind {kind} (sections[{index}])"),
    }
}

// Reading the prefix is the first check of `open`; the layout itself is in `format.rs`.
impl Prefix {
    /// Magic, length and version checks only; the caller checks the rest.
    pub fn parse(data: &[u8]) -> Result<Prefix, CacheError> {
        let len = data.len() as u64;
        let head = data.get(..MAGIC.len().min(data.len())).unwrap_or(&[]);
        if head != &MAGIC[..head.len()] {
            return Err(CacheError::BadMagic {
                found: head.to_vec(),
            });
        }
        let p = match data.get(..PREFIX_LEN) {
            Some(p) => p,
            None => {
                return Err(CacheError::Truncated {
                    what: "the 56-byte prefix",
                    needed: PREFIX_LEN as u64,
                    len,
                })
            }
        };
        let u16_at = |o: usize| {
            p.get(o..o + 2)
                .and_then(|s| s.try_into().ok())
                .map(u16::from_le_bytes)
                .unwrap_or(0)
        };
        let u32_at = |o: usize| {
            p.get(o..o + 4)
                .and_then(|s| s.try_into().ok())
                .map(u32::from_le_bytes)
                .unwrap_or(0)
        };
        let u64_at = |o: usize| {
            p.get(o..o + 8)
                .and_then(|s| s.try_into().ok())
                .map(u64::from_le_bytes)
                .unwrap_or(0)
        };
        let mut content_hash = [0u8; 32];
        content_hash.copy_from_slice(p.get(HASH_RANGE).unwrap_or(&[0; 32]));
        Ok(Prefix {
            major: u16_at(MAJOR_OFFSET),
            minor: u16_at(MINOR_OFFSET),
            header_len: u32_at(HEADER_LEN_OFFSET),
            file_len: u64_at(FILE_LEN_OFFSET),
            content_hash,
        })
    }
}
