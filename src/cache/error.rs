//! Errors of the cache file format: one variant per rule of `formats/cache.md`.
//!
//! Every message is one line and names the byte offset or header field it is about, so
//! that a user can find the bad byte with `xxd` and a developer the broken rule in the
//! spec. Most variants mean "this file is damaged or was not written by penumbra": the
//! fix is then always the same, bake the scene again, and the docs say so.

use std::path::PathBuf;

/// Lowercase hex of a hash, for messages.
pub(crate) fn hex(bytes: &[u8]) -> String {
    use std::fmt::Write;
    let mut s = String::with_capacity(bytes.len() * 2);
    for b in bytes {
        let _ = write!(s, "{b:02x}");
    }
    s
}

/// The first 8 bytes of a hash in hex: enough to tell two hashes apart in a message.
fn hash_prefix(h: &[u8; 32]) -> String {
    hex(&h[..8])
}

/// Why a cache cannot be opened, read, verified or written. Each variant's docs say
/// what it means and what to do (usually: bake the scene again).
#[derive(Debug, thiserror::Error)]
pub enum CacheError {
    /// The file does not start with the 8 magic bytes of a penumbra cache: it is another
    /// kind of file, or it was damaged from its first byte. Check the path; if it is a
    /// cache, bake the scene again with `penumbra bake SCENE`.
    #[error(
        "not a penumbra cache: bytes 0..{} are {}, expected {} (check the path, or bake the scene again with `penumbra bake SCENE`)",
        found.len(), hex(found), hex(&super::format::MAGIC)
    )]
    BadMagic {
        /// The file's first bytes (up to 8).
        found: Vec<u8>,
    },

    /// The file was written in a format major version this reader cannot read (bytes
    /// 8..12 of the prefix). Use the penumbra that wrote it, or bake the scene again
    /// with this one.
    #[error(
        "cache format version {found_major}.{found_minor} (bytes 8..12) is not readable by this penumbra, which reads version {supported_major}.x up to {supported_major}.{supported_minor}: bake the scene again with this penumbra or use the one that wrote it"
    )]
    UnsupportedVersion {
        /// The file's major version.
        found_major: u16,
        /// The file's minor version.
        found_minor: u16,
        /// The major version this reader reads.
        supported_major: u16,
        /// The newest minor version this reader knows.
        supported_minor: u16,
    },

    /// The file ends before a part that its own prefix or header announces: it was cut
    /// short (interrupted copy, full disk). Bake the scene again.
    #[error("file truncated: {what} needs {needed} bytes but the file has only {len} (bake the scene again)")]
    Truncated {
        /// The part that does not fit (prefix, header, a section).
        what: &'static str,
        /// Bytes the file would need to hold that part.
        needed: u64,
        /// The file's length in bytes.
        len: u64,
    },

    /// The header length (prefix bytes 12..16) is above the cap that readers accept
    /// before decoding anything: the file is damaged or hostile. Bake the scene again.
    #[error("header length {len} (bytes 12..16) exceeds the cap of {max} bytes: the file is damaged; bake the scene again")]
    HeaderTooLarge {
        /// The header length the prefix declares.
        len: u64,
        /// The cap readers apply.
        max: u64,
    },

    /// The header (bincode, starting at byte 56) does not decode into the fields of
    /// this format version. The file is damaged; bake the scene again.
    #[error("header (bytes {start}..{end}) does not decode: {}; the file is damaged: bake the scene again", decode_failure(source))]
    HeaderDecode {
        /// First byte of the header.
        start: u64,
        /// End of the header (exclusive), as the prefix declares it.
        end: u64,
        /// What the decoder said.
        #[source]
        source: bincode::error::DecodeError,
    },

    /// The header decodes but leaves bytes unused, which only a newer minor version
    /// may do. The file is damaged; bake the scene again.
    #[error("header (bytes {start}..{end}) has {} unused bytes after byte {used}, which version {major}.{minor} does not allow", end - used)]
    HeaderTrailing {
        /// First byte of the header.
        start: u64,
        /// Bytes the decoder used.
        used: u64,
        /// End of the header (exclusive), as the prefix declares it.
        end: u64,
        /// The file's major version.
        major: u16,
        /// The file's minor version.
        minor: u16,
    },

    /// A bake parameter in the header has a value that no bake produces (for example
    /// `n_theta = 0`). The file is damaged or was written by a buggy tool; bake again.
    #[error("header field params.{field} = {value} is invalid: {rule}")]
    BadParam {
        /// The parameter, as in `BakeParams`.
        field: &'static str,
        /// The value found.
        value: String,
        /// The values a bake produces.
        rule: String,
    },

    /// A count in the header is too large to be addressed (its byte size overflows, or
    /// it exceeds the `u32` indices of the records). The file is damaged; bake again.
    #[error("header field {field} = {value} is too large: {rule}")]
    CountOverflow {
        /// The header field.
        field: &'static str,
        /// The value found.
        value: u64,
        /// The rule it breaks.
        rule: &'static str,
    },

    /// The header declares no node: a cache always has a root. Bake the scene again.
    #[error(
        "header field node_count is 0: a cache has at least a root node (bake the scene again)"
    )]
    EmptyHierarchy,

    /// The section table in the header has more entries than readers accept. The file
    /// is damaged; bake the scene again.
    #[error("header field sections has {count} entries, more than the cap of {max}")]
    TooManySections {
        /// Entries in the header's section table.
        count: u64,
        /// The cap readers apply.
        max: u64,
    },

    /// A section that this version requires is absent from the section table.
    #[error(
        "header field sections has {count} entries: the {missing} section (kind {kind}) is missing"
    )]
    MissingSection {
        /// Entries in the header's section table.
        count: u64,
        /// Name of the missing section.
        missing: &'static str,
        /// Its kind number.
        kind: u32,
    },

    /// The section table lists a section kind out of its fixed order (nodes, segments,
    /// tables). The file is damaged or was not written by penumbra; bake again.
    #[error("header field sections[{index}] has kind {found}, expected {expected} ({name}): sections come in the fixed order nodes=1, segments=2, tables=3")]
    SectionOrder {
        /// Position in the section table.
        index: u64,
        /// The kind found there.
        found: u32,
        /// The kind required there.
        expected: u32,
        /// Name of the section required there.
        name: &'static str,
    },

    /// The section table has an entry of a kind this reader does not know, and the file
    /// does not claim a newer minor version that could have added it. Bake again.
    #[error(
        "header field sections[{index}] has unknown kind {kind} in a version {major}.{minor} file"
    )]
    UnknownSection {
        /// Position in the section table.
        index: u64,
        /// The unknown kind.
        kind: u32,
        /// The file's major version.
        major: u16,
        /// The file's minor version.
        minor: u16,
    },

    /// A section does not start on a 64-byte boundary of the file. Bake again.
    #[error("section {section} starts at byte {offset}, which is not a multiple of {align}")]
    Misaligned {
        /// The section's name.
        section: String,
        /// Its first byte in the file.
        offset: u64,
        /// The alignment required, in bytes.
        align: u64,
    },

    /// A section runs past the end of the file. The file is truncated or its header is
    /// damaged; bake again.
    #[error("section {section} (bytes {offset}..{offset}+{length}) runs past the end of the file ({file_len} bytes)")]
    SectionOutOfBounds {
        /// The section's name.
        section: String,
        /// Its first byte in the file.
        offset: u64,
        /// Length in bytes.
        length: u64,
        /// The file's length in bytes.
        file_len: u64,
    },

    /// A section starts before the end of what precedes it (the header or the previous
    /// section). The file is damaged; bake again.
    #[error("section {section} starts at byte {offset}, inside what precedes it (which ends at byte {prev_end})")]
    Overlap {
        /// The section's name.
        section: String,
        /// Its first byte in the file.
        offset: u64,
        /// End (exclusive) of what precedes it.
        prev_end: u64,
    },

    /// A section starts later than the next 64-byte boundary after what precedes it:
    /// sections must cover the file exactly, with only alignment padding between them.
    #[error("section {section} starts at byte {offset}, but must start at byte {expected} (the first 64-byte boundary after what precedes it)")]
    Gap {
        /// The section's name.
        section: String,
        /// Its first byte in the file.
        offset: u64,
        /// The byte it must start at.
        expected: u64,
    },

    /// The file is longer than its last section, or than the length its prefix
    /// declares. The file is damaged (or was appended to); bake again.
    #[error("file has {file_len} bytes but its content ends at byte {end} ({what}): trailing bytes are not allowed")]
    TrailingBytes {
        /// What marks the end of the content (last section, or the prefix's file length).
        what: &'static str,
        /// End (exclusive) of the content.
        end: u64,
        /// The file's length in bytes.
        file_len: u64,
    },

    /// A padding byte (between the header and the first section, between sections, or
    /// the `pad` field of a segment record) is not zero. The file is damaged; bake again.
    #[error("padding byte at offset {offset} is {value:#04x}, must be 0")]
    NonZeroPadding {
        /// Byte offset of the padding byte.
        offset: u64,
        /// The value found.
        value: u8,
    },

    /// A section's length does not equal its count (from the header) times its record
    /// size. The file is damaged; bake again.
    #[error("section {section} (at byte {offset}) is {length} bytes, but the header's counts need exactly {expected}")]
    LengthMismatch {
        /// The section's name.
        section: &'static str,
        /// First byte of the section.
        offset: u64,
        /// Length in bytes.
        length: u64,
        /// Bytes the header's counts need.
        expected: u64,
    },

    /// The bytes handed to [`Cache::from_bytes`](super::Cache::from_bytes) are not at an
    /// address aligned to 64 bytes, so the records cannot be used in place. Load the bytes
    /// with [`AlignedBytes`](super::AlignedBytes) or open the file with `Cache::open`.
    #[error("cache bytes start at an address that is {misalignment} bytes past a {align}-byte boundary: load them into penumbra::cache::AlignedBytes or open the file with Cache::open")]
    BufferMisaligned {
        /// Bytes past the last aligned address.
        misalignment: usize,
        /// The alignment required, in bytes.
        align: usize,
    },

    /// This reader runs on a big-endian machine; the format is little-endian and is
    /// used in place, so it can only be read on little-endian hosts.
    #[error(
        "the cache format is little-endian and read in place: this big-endian host cannot read it"
    )]
    UnsupportedHost,

    /// A caller asked for an item beyond what the cache holds (a node, segment, table
    /// row or table kind). Fix the index in the calling code.
    #[error("{what} {index} out of range: the cache has {limit}")]
    IndexOutOfRange {
        /// What was asked for (node, segment, table row, table kind).
        what: &'static str,
        /// The index asked for.
        index: u64,
        /// How many the cache holds.
        limit: u64,
    },

    /// A node's children are not a range after the node and inside the node table (or
    /// a leaf's `first_child` is not 0). The file is damaged; bake again.
    #[error("node {node} (byte {offset}): children {first_child}..{first_child}+{child_count} must lie after the node and below node_count {node_count} (a leaf has first_child 0)")]
    ChildRange {
        /// Index of the node.
        node: u64,
        /// Byte offset of the node record.
        offset: u64,
        /// As stored.
        first_child: u32,
        /// As stored.
        child_count: u32,
        /// From the header.
        node_count: u64,
    },

    /// A node's segment range runs past the segment table. The file is damaged; bake
    /// again.
    #[error("node {node} (byte {offset}): segments {seg_start}..{seg_start}+{seg_count} run past segment_count {segment_count}")]
    SegmentRange {
        /// Index of the node.
        node: u64,
        /// Byte offset of the node record.
        offset: u64,
        /// As stored.
        seg_start: u32,
        /// As stored.
        seg_count: u32,
        /// From the header.
        segment_count: u64,
    },

    /// A node's `table_row` is not a valid row (internal node) or not `u32::MAX` (leaf).
    /// The file is damaged; bake again.
    #[error("node {node} (byte {offset}): table_row {table_row} is invalid: {rule}")]
    TableRow {
        /// Index of the node.
        node: u64,
        /// Byte offset of the node record.
        offset: u64,
        /// As stored.
        table_row: u32,
        /// What the row must be.
        rule: String,
    },

    /// The root node does not span the whole scene at depth 0. Bake again.
    #[error("root node (byte {offset}): field {field} is {value}, must be {expected}")]
    BadRoot {
        /// Byte offset of the root record.
        offset: u64,
        /// The root record's field.
        field: &'static str,
        /// The value found.
        value: u64,
        /// The value required.
        expected: u64,
    },

    /// A node's box is not finite with `min <= max` (a node without segments may also
    /// hold the empty box). The file is damaged; bake again.
    #[error("node {node} (byte {offset}): box min {min:?} max {max:?} is not a finite box with min <= max")]
    BadBox {
        /// Index of the node.
        node: u64,
        /// Byte offset of the node record.
        offset: u64,
        /// As stored.
        min: [f64; 2],
        /// As stored.
        max: [f64; 2],
    },

    /// The tree is not the breadth-first tree the format requires (a node reached
    /// twice or never, wrong depth, children that do not tile their parent's
    /// segments, a child outside its parent's box). The file is damaged; bake again.
    #[error("node {node} (byte {offset}): {rule}")]
    TreeShape {
        /// Index of the node.
        node: u64,
        /// Byte offset of the node record.
        offset: u64,
        /// What is wrong with the tree there.
        rule: String,
    },

    /// A segment record is unusable: non-finite or equal endpoints, transmittance
    /// outside [0, 1], endpoint outside its leaf's box, or a scene index that is out of
    /// range or repeated. The file is damaged; bake again.
    #[error("segment {index} (byte {offset}): {rule}")]
    BadSegment {
        /// Index of the segment record.
        index: u64,
        /// Byte offset of the segment record.
        offset: u64,
        /// What is wrong with it.
        rule: String,
    },

    /// A stored segment breaks a rule of the scene format (a reader found it; `verify`
    /// reports it as [`CacheError::BadSegment`]). The file is damaged: run `penumbra
    /// verify CACHE` and bake the scene again.
    #[error("cache segment {index} is damaged ({fault}); bake the scene again")]
    DamagedSegment {
        /// The segment's index in the cache.
        index: u64,
        /// The rule it breaks.
        fault: crate::scene::SegmentFault,
    },

    /// The internal nodes do not use every table row exactly once. Bake again.
    #[error("table row {row}: {rule}")]
    TableRowUse {
        /// The table row.
        row: u64,
        /// Unused, or used twice.
        rule: &'static str,
    },

    /// A θ-table value is NaN or infinite. The file is damaged; bake again.
    #[error(
        "table row {row} kind {kind} sample {sample} (byte {offset}) is {value}, must be finite"
    )]
    NonFiniteTable {
        /// The table row.
        row: u64,
        /// The table kind.
        kind: u64,
        /// The θ sample.
        sample: u64,
        /// Byte offset of the value.
        offset: u64,
        /// The value found.
        value: f32,
    },

    /// The blake3 hash of the content does not match the one in the prefix: the file
    /// was damaged after it was written. Bake the scene again.
    #[error("content hash mismatch: prefix bytes 24..56 say {}, the content hashes to {}: the file is damaged; bake the scene again", hex(expected), hex(found))]
    HashMismatch {
        /// The hash stored in the prefix.
        expected: [u8; 32],
        /// The hash of the content as read.
        found: [u8; 32],
    },

    /// The scene file is not the one the cache was baked from (its blake3 differs from
    /// the header's `scene_hash`): another scene, or this one edited since. The two
    /// cannot be told apart from hashes, so the message names both. Bake the scene
    /// again.
    #[error("this cache was baked from a different scene (or the scene changed since this cache was baked): header field scene_hash begins {}..., the scene file hashes to {}...; bake it again with `penumbra bake SCENE`", hash_prefix(cached), hash_prefix(scene))]
    Stale {
        /// The header's `scene_hash`.
        cached: [u8; 32],
        /// The hash of the scene file given.
        scene: [u8; 32],
    },

    /// The in-memory bake handed to the writer breaks an invariant of the format (the
    /// message says which). This is a bug in the code that built the `Baked` value.
    #[error("cannot write a cache of this bake: {0}")]
    InvalidBaked(Box<CacheError>),

    /// A vector of the in-memory bake has the wrong length for the others (for example
    /// `table_row` not one entry per node). A bug in the code that built the `Baked`.
    #[error("Baked.{field} has {len} entries, expected {expected} ({rule})")]
    BakedShape {
        /// The field of `Baked`.
        field: &'static str,
        /// Its entries.
        len: u64,
        /// The entries required.
        expected: u64,
        /// Why that many.
        rule: &'static str,
    },

    /// The output file could not be checked, created, written or renamed into place
    /// (the atomic writer's error: the message names the path and says why).
    #[error(transparent)]
    File(#[from] crate::fs::Error),

    /// An error found in a file, with the file's path.
    #[error("{}: {source}", path.display())]
    InFile {
        /// The file.
        path: PathBuf,
        /// The error found in it.
        #[source]
        source: Box<CacheError>,
    },

    /// Reading or writing the file failed. Check that the path exists and is readable,
    /// or that its folder is writable and the disk not full.
    #[error("{}: {source}", path.display())]
    Io {
        /// The file.
        path: PathBuf,
        /// What the operating system said.
        #[source]
        source: std::io::Error,
    },
}

/// What a failed decode of the header means, in words (the decoder's own text is its
/// Rust debug form, `UnexpectedEnd { additional: 4 }`).
fn decode_failure(e: &bincode::error::DecodeError) -> String {
    use bincode::error::DecodeError as D;
    match e {
        D::UnexpectedEnd { additional } => format!(
            "it ends before its fields do ({additional} more byte{} needed)",
            if *additional == 1 { "" } else { "s" }
        ),
        D::LimitExceeded => "a length in it asks for more than the header holds".into(),
        D::ArrayLengthMismatch { required, found } => {
            format!("an array holds {found} values where {required} are required")
        }
        D::OutsideUsizeRange(n) => format!("a length of {n} does not fit this machine"),
        _ => "its bytes are not the fields of this format version".into(),
    }
}

impl CacheError {
    /// A [`CacheError::Io`] naming `path`.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        CacheError::Io {
            path: path.into(),
            source,
        }
    }

    /// Attach the path of the file the error was found in (I/O errors already carry it).
    pub fn in_file(self, path: impl Into<PathBuf>) -> Self {
        match self {
            e @ (CacheError::Io { .. } | CacheError::File(_) | CacheError::InFile { .. }) => e,
            e => CacheError::InFile {
                path: path.into(),
                source: Box::new(e),
            },
        }
    }

    /// The rule that failed, without the `InFile` / `InvalidBaked` wrappers.
    pub fn root(&self) -> &CacheError {
        match self {
            CacheError::InFile { source, .. } | CacheError::InvalidBaked(source) => source.root(),
            e => e,
        }
    }
}
