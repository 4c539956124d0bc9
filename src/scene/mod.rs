//! The scene file (normative spec: `formats/scene.md`).
//!
//! The parser checks the number grammar itself instead of trusting `f64::from_str`,
//! which also accepts `inf`, `NaN` and `infinity`; only text that passed the grammar is
//! handed to `f64::from_str`, for its correct rounding.
//!
//! Version 2 of the format adds surfaces (`key=value` fields after a segment's numbers)
//! and the `enclosure=1` directive; it is marked by the line `#penumbra-scene 2` on
//! line 1, a comment to a version 1 reader, which then fails loudly on the first
//! `key=value` field instead of misreading it.

pub mod generate;
pub mod vs2;

use crate::geometry::Segment;
use std::collections::HashMap;
use std::fmt;
use std::io::Read;

/// One segment of a scene with its transmittance `t` in [0, 1] (0 = opaque).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSegment {
    /// The segment, in scene units.
    pub seg: Segment,
    /// Transmittance in [0, 1]: 0 is opaque, 1 lets all light through.
    pub t: f64,
}

impl SceneSegment {
    /// An opaque scene segment (`t = 0`).
    pub fn opaque(seg: Segment) -> Self {
        SceneSegment { seg, t: 0.0 }
    }
}

/// A named surface of an enclosure: a scene segment whose front side emits and
/// receives. Every surface also occludes the others (it stays in `Scene::segments`).
#[derive(Clone, Debug, PartialEq)]
pub struct Surface {
    /// Index of the surface's segment in `Scene::segments`.
    pub segment: usize,
    /// The surface's name (unique in a scene; surfaces without `name=` get one).
    pub name: String,
    /// Emitted flux per unit length, `E >= 0`.
    pub emission: f64,
    /// Diffuse reflectance, `0 <= R < 1`.
    pub reflectance: f64,
    /// Index (into `Scene::surfaces`) of an earlier surface into which this one is
    /// combined: the two are reported as one surface.
    pub combine: Option<usize>,
}

impl Surface {
    /// The name a surface without `name=` gets: `surface` and its 1-based number among
    /// the scene's surfaces (S-NAME).
    pub fn default_name(number: usize) -> String {
        format!("surface{number}")
    }
}

/// A parsed scene: its segments, the surfaces among them, and the hash of its file.
#[derive(Clone, Debug)]
pub struct Scene {
    /// Every segment in file order, occluders and surfaces alike.
    pub segments: Vec<SceneSegment>,
    /// The segments that are surfaces, in file order (empty for a plain occluder scene).
    pub surfaces: Vec<Surface>,
    /// The surfaces form a closed enclosure (row sums of F are 1 in exact arithmetic).
    pub enclosure: bool,
    /// blake3 of the scene file's bytes, exactly as read.
    pub hash: [u8; 32],
}

impl Scene {
    /// A scene built in memory (no file): its hash is that of its canonical text.
    pub fn from_segments(segments: Vec<SceneSegment>) -> Self {
        let text = to_text(&segments);
        Scene {
            segments,
            surfaces: Vec::new(),
            enclosure: false,
            hash: *blake3::hash(text.as_bytes()).as_bytes(),
        }
    }

    /// A scene with surfaces built in memory. Its canonical text ([`Scene::to_text`]) is
    /// parsed back, so the result is exactly what a reader of that text gets (hash
    /// included); surfaces that break a rule of the spec, or are not listed in segment
    /// order, are refused with the error a reader would give, located in
    /// `<in-memory scene>`.
    pub fn from_parts(
        segments: Vec<SceneSegment>,
        surfaces: Vec<Surface>,
        enclosure: bool,
    ) -> Result<Self, SceneError> {
        let text = scene_text(&segments, &surfaces, enclosure);
        let scene = parse(text.as_bytes(), IN_MEMORY)?;
        if scene.segments != segments || scene.surfaces != surfaces || scene.enclosure != enclosure
        {
            return Err(SceneError::Syntax {
                file: IN_MEMORY.into(),
                line: 1,
                column: 1,
                what: "the surfaces do not survive their canonical text: list them in segment \
                       order, each segment at most once, combined into earlier surfaces"
                    .into(),
            });
        }
        Ok(scene)
    }

    /// The canonical text of the scene (S-WRITE): version 1 text when it has no surface
    /// and is not an enclosure, version 2 otherwise. Parsing it gives the same segments,
    /// surfaces and enclosure flag, bit for bit.
    pub fn to_text(&self) -> String {
        scene_text(&self.segments, &self.surfaces, self.enclosure)
    }
}

/// The file name that errors of [`Scene::from_parts`] carry.
pub const IN_MEMORY: &str = "<in-memory scene>";

/// The canonical text of a list of segments (round-trips exactly: `{:?}` of an f64
/// prints the shortest decimal that parses back to the same value). Version 1 text: no
/// surfaces; see [`scene_text`] for scenes with surfaces.
pub fn to_text(segments: &[SceneSegment]) -> String {
    scene_text(segments, &[], false)
}

/// The canonical text of segments with surfaces (S-WRITE). Without surfaces or
/// enclosure it is exactly [`to_text`]'s version 1 text, so that the hash of an
/// in-memory occluder scene does not depend on which writer made it.
pub fn scene_text(segments: &[SceneSegment], surfaces: &[Surface], enclosure: bool) -> String {
    let mut s = String::new();
    let v2 = !surfaces.is_empty() || enclosure;
    if v2 {
        s.push_str(VERSION_LINE);
        s.push('\n');
        if enclosure {
            s.push_str("enclosure=1\n");
        }
    }
    let mut by_segment: HashMap<usize, &Surface> = HashMap::new();
    for surface in surfaces {
        by_segment.entry(surface.segment).or_insert(surface);
    }
    for (i, g) in segments.iter().enumerate() {
        let (a, b) = (g.seg.a, g.seg.b);
        s.push_str(&format!("{:?} {:?} {:?} {:?}", a.x, a.y, b.x, b.y));
        if g.t != 0.0 {
            s.push_str(&format!(" {:?}", g.t));
        }
        if let Some(f) = by_segment.get(&i) {
            s.push_str(" name=");
            s.push_str(&f.name);
            if f.emission != 0.0 {
                s.push_str(&format!(" emission={:?}", f.emission));
            }
            if f.reflectance != 0.0 {
                s.push_str(&format!(" reflectance={:?}", f.reflectance));
            }
            if let Some(target) = f.combine.and_then(|k| surfaces.get(k)) {
                s.push_str(" combine=");
                s.push_str(&target.name);
            }
        }
        s.push('\n');
    }
    s
}

/// Largest file accepted, in bytes (2^32).
pub const MAX_FILE_BYTES: u64 = 1 << 32;
/// Longest line accepted, in bytes, not counting its LF or CRLF.
pub const MAX_LINE_BYTES: usize = 4096;
/// Most segments in one scene (2^26; the hierarchy indexes segments with u32).
pub const MAX_SEGMENTS: usize = 1 << 26;
/// Largest coordinate magnitude accepted: differences, squared lengths and cross
/// products of coordinates then stay finite in f64 (2e150 squared is 4e300).
pub const MAX_ABS_COORDINATE: f64 = 1e150;
/// Longest surface name, in bytes (S-NAME).
pub const MAX_NAME_BYTES: usize = 256;
/// The newest format version this reader knows.
pub const FORMAT_VERSION: u32 = 2;
/// What line 1 starts with when it marks the format version (S-VERSION).
pub const VERSION_PREFIX: &str = "#penumbra-scene";
/// The version line the canonical writer puts first in a version 2 file.
pub const VERSION_LINE: &str = "#penumbra-scene 2";
/// The keys of a segment line (S-KEYS), in canonical order.
pub const SURFACE_KEYS: [&str; 5] = ["name", "emission", "reflectance", "emissivity", "combine"];
/// The keys of a directive line (S-ENCLOSURE): a line of its own, no numbers.
pub const DIRECTIVE_KEYS: [&str; 1] = ["enclosure"];
/// The caps that [`parse`] enforces. [`Limits::DEFAULT`] is what the spec prescribes;
/// other values exist so that the caps can be tested without gigabyte files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    /// Largest file accepted, in bytes ([`MAX_FILE_BYTES`] by default).
    pub max_file_bytes: u64,
    /// Longest line accepted, in bytes without its line ending ([`MAX_LINE_BYTES`] by default).
    pub max_line_bytes: usize,
    /// Most segments in one scene ([`MAX_SEGMENTS`] by default).
    pub max_segments: usize,
}

impl Limits {
    /// The caps of the spec: [`MAX_FILE_BYTES`], [`MAX_LINE_BYTES`], [`MAX_SEGMENTS`].
    pub const DEFAULT: Limits = Limits {
        max_file_bytes: MAX_FILE_BYTES,
        max_line_bytes: MAX_LINE_BYTES,
        max_segments: MAX_SEGMENTS,
    };
}

impl Default for Limits {
    fn default() -> Self {
        Limits::DEFAULT
    }
}

/// Where an error is: the file as named by the caller, the 1-based line, and the
/// 1-based column counted in characters (a byte order mark does not count).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Location {
    /// The file as named by the caller.
    pub file: String,
    /// 1-based line.
    pub line: usize,
    /// 1-based column, in characters (a byte order mark does not count).
    pub column: usize,
}

impl fmt::Display for Location {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}:{}:{}", self.file, self.line, self.column)
    }
}

/// A scene file that breaks a rule of `formats/scene.md`. Display is always one line,
/// `FILE:LINE:COLUMN: message`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum SceneError {
    /// The line does not have the shape of a segment line (wrong number of fields).
    /// Write `x0 y0 x1 y1` or `x0 y0 x1 y1 t`, separated by spaces or tabs.
    #[error("{file}:{line}:{column}: {what}")]
    Syntax {
        /// The file as named by the caller.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column, in characters.
        column: usize,
        /// What is wrong, and what was expected.
        what: String,
    },

    /// The file is larger than the cap. Split the scene, or simplify it.
    #[error("{at}: file is {size} bytes, more than the limit of {limit} bytes")]
    FileTooLarge {
        /// Where the error is.
        at: Location,
        /// The file's size, in bytes.
        size: u64,
        /// The cap, in bytes ([`Limits::max_file_bytes`]).
        limit: u64,
    },

    /// The file is not UTF-8. Re-save it as UTF-8 (an ASCII file is UTF-8).
    #[error("{at}: invalid UTF-8 at byte offset {offset} (byte 0x{byte:02x})")]
    InvalidUtf8 {
        /// Where the error is.
        at: Location,
        /// Offset of the bad byte from the start of the file (a byte order mark counts), in bytes.
        offset: usize,
        /// The first byte that is not valid UTF-8.
        byte: u8,
    },

    /// A carriage return that is not part of a CRLF (old Mac line endings?). Convert
    /// the file to LF or CRLF line endings.
    #[error("{at}: carriage return not followed by a line feed (use LF or CRLF line endings)")]
    LoneCarriageReturn {
        /// Where the carriage return is.
        at: Location,
    },

    /// A line is longer than the cap. Shorten it (long comments can be split).
    #[error("{at}: line is {length} bytes long, more than the limit of {limit} bytes")]
    LineTooLong {
        /// Where the error is.
        at: Location,
        /// The line's length in bytes, without its line ending.
        length: usize,
        /// The cap, in bytes ([`Limits::max_line_bytes`]).
        limit: usize,
    },

    /// A field is not a decimal number of the spec's grammar (no `inf`, `nan`, hex,
    /// `_`, or decimal comma). Write it like `-1.5`, `.5`, `2e-3`.
    #[error("{at}: field {field} ({name}): '{text}' is not a number{hint}")]
    NotANumber {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
        /// A guess at what was meant, with its leading space (appended to the message).
        hint: &'static str,
    },

    /// A number is too large for a 64-bit float. Rescale the scene.
    #[error("{at}: field {field} ({name}): {text} overflows a 64-bit float")]
    Overflow {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
    },

    /// A coordinate's magnitude exceeds [`MAX_ABS_COORDINATE`]. Rescale the scene.
    #[error("{at}: field {field} ({name}): {text} is beyond the coordinate limit of ±1e150")]
    CoordinateTooLarge {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field's name: `x0`, `y0`, `x1`, `y1`, `t`, or the key it is the value of.
        name: &'static str,
        /// The offending text as written (control characters escaped, cut to 40 characters).
        text: String,
    },

    /// A transmittance outside [0, 1]. Use 0 for opaque, 1 for fully transparent.
    #[error("{at}: field 5 (t): transmittance {text} is outside [0, 1]")]
    Transmittance {
        /// Where the error is.
        at: Location,
        /// The transmittance as written.
        text: String,
    },

    /// Both ends of a segment are the same point once parsed. Remove the line or fix
    /// its coordinates.
    #[error("{at}: zero-length segment: both ends are at ({x}, {y})")]
    ZeroLength {
        /// Where the error is.
        at: Location,
        /// x of the common end point, as parsed (shortest round-trip decimal).
        x: String,
        /// y of the common end point, as parsed (shortest round-trip decimal).
        y: String,
    },

    /// More segments than the cap. Split or simplify the scene.
    #[error("{at}: more than {limit} segments")]
    TooManySegments {
        /// Where the error is.
        at: Location,
        /// The cap on segments ([`Limits::max_segments`]).
        limit: usize,
    },

    /// No segment line at all (empty file, or only blanks and comments). Add at least
    /// one line `x0 y0 x1 y1 [t]`.
    #[error("{at}: no segment: a scene needs at least one line `x0 y0 x1 y1 [t]`")]
    Empty {
        /// Where the error is.
        at: Location,
    },

    /// Line 1 starts with `#penumbra-scene` but does not name a version this reader
    /// knows. Write `#penumbra-scene 2` (or `1`), or upgrade penumbra for newer files.
    #[error(
        "{at}: version line: '{text}' is not a scene format version this reader knows (1 or 2)"
    )]
    Version {
        /// Where the error is.
        at: Location,
        /// The version token after `#penumbra-scene`, as written.
        text: String,
    },

    /// A `key=value` field in a file without the version 2 line. Put the line
    /// `#penumbra-scene 2` first in the file.
    #[error("{at}: field {field} '{text}': key=value fields need format version 2: put the line `#penumbra-scene 2` first in the file{found}")]
    NeedsVersion2 {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The `key=value` field, as written.
        text: String,
        /// ` (line 1 says version 1)` when line 1 declares version 1, else empty.
        found: &'static str,
    },

    /// A field after the numbers that is not `key=value` (numbers after keys, an empty
    /// key or an empty value). Write numbers first, then `key=value` fields.
    #[error("{at}: field {field} '{text}': {what}")]
    KeyField {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The field, as written.
        text: String,
        /// What is wrong with the field's shape.
        what: &'static str,
    },

    /// A key the format does not define (spelling?). Use one of those the message lists.
    #[error("{at}: field {field}: unknown key '{key}' (known keys: {known})")]
    UnknownKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The unknown key, as written.
        key: String,
        /// The keys the format defines, for the message.
        known: &'static str,
    },

    /// A key given twice on one line. Keep one of the two.
    #[error(
        "{at}: field {field}: key '{key}' given twice on the line (first at column {first_column})"
    )]
    DuplicateKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The key given twice.
        key: &'static str,
        /// 1-based column (in characters) of its first occurrence.
        first_column: usize,
    },

    /// A segment key on a directive line, or the directive key on a segment line.
    /// Surface keys follow a segment's numbers; `enclosure=1` stands on a line of its own.
    #[error("{at}: field {field}: key '{key}' {what}")]
    MisplacedKey {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The misplaced key.
        key: &'static str,
        /// Where the key belongs instead.
        what: &'static str,
    },

    /// A key's number outside its range (the message gives the range). Fix the value.
    #[error("{at}: field {field} ({key}): {text} is outside {range}")]
    KeyOutOfRange {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// The key, as the format spells it.
        key: &'static str,
        /// The value, as written.
        text: String,
        /// The key's range, for the message.
        range: &'static str,
    },

    /// Both `reflectance=` and `emissivity=` on one surface (one is `1 -` the other).
    /// Keep one of the two.
    #[error("{at}: field {field}: '{key}' and '{other}' on one surface (emissivity is 1 - reflectance): give one")]
    ConflictingKeys {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// This field's key.
        key: &'static str,
        /// The key given earlier on the line that conflicts with it.
        other: &'static str,
    },

    /// A surface name that is too long or holds a character names may not hold.
    #[error("{at}: field {field} ({key}): '{text}' is not a valid surface name ({why})")]
    BadName {
        /// Where the error is.
        at: Location,
        /// 1-based number of the field on the line.
        field: usize,
        /// `name` or `combine`.
        key: &'static str,
        /// The name, as written (escaped and cut like all quoted text).
        text: String,
        /// Which rule of S-NAME the name breaks.
        why: &'static str,
    },

    /// Two surfaces with the same name (given, or the default `surfaceN`). Rename one.
    #[error("{at}: surface name '{name}' is already the name of the surface on line {first_line}")]
    DuplicateName {
        /// Where the error is.
        at: Location,
        /// The name used twice.
        name: String,
        /// Line of the surface that already has the name.
        first_line: usize,
    },

    /// `combine=` names no surface of the scene. Name an earlier surface.
    #[error("{at}: combine={name}: no surface of that name")]
    CombineUnknown {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
    },

    /// `combine=` names the surface itself or a later one. Combine into an earlier
    /// surface (swap the lines if needed).
    #[error("{at}: combine={name}: the surface on line {line} is not earlier than this one (combine into an earlier surface)")]
    CombineNotEarlier {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
        /// Line of the surface that the name belongs to.
        line: usize,
    },

    /// `combine=` names a surface that is itself combined (a chain). Combine into the
    /// end of the chain directly.
    #[error("{at}: combine={name}: '{name}' is itself combined into '{into}' (no chains: write combine={into})")]
    CombineChain {
        /// Where the error is.
        at: Location,
        /// The name after `combine=`.
        name: String,
        /// The surface that the named one is combined into.
        into: String,
    },

    /// Surface keys on a segment that lets light through: surfaces are opaque. Drop the
    /// transmittance or the keys.
    #[error(
        "{at}: field 5 (t): transmittance {text} on a surface (surfaces are opaque: t must be 0)"
    )]
    TransmittingSurface {
        /// Where the error is.
        at: Location,
        /// The transmittance as written.
        text: String,
    },

    /// Two `enclosure=` directives. Keep one.
    #[error("{at}: enclosure= given twice (first on line {first_line})")]
    DuplicateEnclosure {
        /// Where the error is.
        at: Location,
        /// Line of the first `enclosure=` directive.
        first_line: usize,
    },

    /// `enclosure=1` in a scene without surfaces. Mark the enclosure's segments as
    /// surfaces (`name=...`), or drop the directive.
    #[error("{at}: enclosure=1 but the scene has no surface (give the enclosure's segments key=value fields such as name=)")]
    EnclosureWithoutSurfaces {
        /// Where the `enclosure=1` directive is.
        at: Location,
    },
}

impl SceneError {
    /// `(file, line, column)` of the error, whatever its kind.
    pub fn location(&self) -> (&str, usize, usize) {
        use SceneError::*;
        match self {
            Syntax {
                file, line, column, ..
            } => (file, *line, *column),
            FileTooLarge { at, .. }
            | InvalidUtf8 { at, .. }
            | LoneCarriageReturn { at }
            | LineTooLong { at, .. }
            | NotANumber { at, .. }
            | Overflow { at, .. }
            | CoordinateTooLarge { at, .. }
            | Transmittance { at, .. }
            | ZeroLength { at, .. }
            | TooManySegments { at, .. }
            | Empty { at }
            | Version { at, .. }
            | NeedsVersion2 { at, .. }
            | KeyField { at, .. }
            | UnknownKey { at, .. }
            | DuplicateKey { at, .. }
            | MisplacedKey { at, .. }
            | KeyOutOfRange { at, .. }
            | ConflictingKeys { at, .. }
            | BadName { at, .. }
            | DuplicateName { at, .. }
            | CombineUnknown { at, .. }
            | CombineNotEarlier { at, .. }
            | CombineChain { at, .. }
            | TransmittingSurface { at, .. }
            | DuplicateEnclosure { at, .. }
            | EnclosureWithoutSurfaces { at } => (&at.file, at.line, at.column),
        }
    }
}

const FIELD_NAMES: [&str; 5] = ["x0", "y0", "x1", "y1", "t"];
const BOM: &[u8] = b"\xEF\xBB\xBF";
/// Field text quoted in a message is cut to this many characters, so that the message
/// stays short whatever the line holds.
const QUOTE_CHARS: usize = 40;

/// Parse scene bytes; `file` names the source in error messages.
pub fn parse(bytes: &[u8], file: &str) -> Result<Scene, SceneError> {
    parse_with_limits(bytes, file, &Limits::DEFAULT)
}

/// Line and column of byte `bad` of `body` (the bytes after the BOM, valid UTF-8 up to
/// `bad`): where S-UTF8 reports the first bad byte. Shared with the View2D reader.
pub(crate) fn utf8_error_position(body: &[u8], bad: usize) -> (usize, usize) {
    let valid = body.get(..bad).unwrap_or_default();
    // The prefix is valid UTF-8 by construction; lossy keeps this panic-free.
    let prefix = String::from_utf8_lossy(valid);
    let line_start = prefix.rfind('\n').map_or(0, |i| i + 1);
    let line = 1 + prefix.bytes().filter(|&b| b == b'\n').count();
    let column = 1 + prefix.get(line_start..).map_or(0, |s| s.chars().count());
    (line, column)
}

/// A surface line as read, before names and `combine=` are resolved.
struct PendingSurface {
    line: usize,
    combine: Option<(String, usize)>,
}

/// [`parse`] with caps other than the spec's (for tests of the caps).
pub fn parse_with_limits(bytes: &[u8], file: &str, limits: &Limits) -> Result<Scene, SceneError> {
    let at = |line: usize, column: usize| Location {
        file: file.to_string(),
        line,
        column,
    };
    let size = bytes.len() as u64;
    if size > limits.max_file_bytes {
        return Err(SceneError::FileTooLarge {
            at: at(1, 1),
            size,
            limit: limits.max_file_bytes,
        });
    }
    let body_start = if bytes.starts_with(BOM) { BOM.len() } else { 0 };
    let body = bytes.get(body_start..).unwrap_or_default();
    let text = match std::str::from_utf8(body) {
        Ok(t) => t,
        Err(e) => {
            let bad = e.valid_up_to();
            let (line, column) = utf8_error_position(body, bad);
            let byte = body.get(bad).copied().unwrap_or(0);
            return Err(SceneError::InvalidUtf8 {
                at: at(line, column),
                offset: body_start + bad,
                byte,
            });
        }
    };

    let mut segments = Vec::new();
    let mut surfaces: Vec<Surface> = Vec::new();
    let mut pending: Vec<PendingSurface> = Vec::new();
    // Name -> (index in `surfaces`, line), for S-NAME and `combine=`.
    let mut names: HashMap<String, (usize, usize)> = HashMap::new();
    let mut version = 1u32;
    let mut explicit_version = false;
    let mut enclosure: Option<(bool, usize)> = None;
    let mut line_no = 0usize;
    let mut rest = text;
    while !rest.is_empty() {
        line_no += 1;
        // Only a CR right before an LF is part of the line ending; any other CR,
        // including one at the very end of the file, is refused below.
        let (line, next) = match rest.find('\n') {
            Some(i) => {
                let raw = rest.get(..i).unwrap_or_default();
                (
                    raw.strip_suffix('\r').unwrap_or(raw),
                    rest.get(i + 1..).unwrap_or_default(),
                )
            }
            None => (rest, ""),
        };
        rest = next;
        if line.len() > limits.max_line_bytes {
            // A file with CR-only line endings is one huge line: say why.
            if let Some(i) = line.find('\r') {
                return Err(SceneError::LoneCarriageReturn {
                    at: at(line_no, column_of(line, i)),
                });
            }
            return Err(SceneError::LineTooLong {
                at: at(line_no, 1),
                length: line.len(),
                limit: limits.max_line_bytes,
            });
        }
        if line_no == 1 {
            if let Some(v) = version_of(line, file)? {
                version = v;
                explicit_version = true;
            }
        }
        let ctx = LineContext {
            line,
            line_no,
            file,
            version,
            explicit_version,
        };
        match parse_line(&ctx)? {
            Line::Blank => {}
            Line::Enclosure { value, column } => {
                if let Some((_, first_line)) = enclosure {
                    return Err(SceneError::DuplicateEnclosure {
                        at: at(line_no, column),
                        first_line,
                    });
                }
                enclosure = Some((value, line_no));
            }
            Line::Segment(s, keys) => {
                if segments.len() >= limits.max_segments {
                    return Err(SceneError::TooManySegments {
                        at: at(line_no, 1),
                        limit: limits.max_segments,
                    });
                }
                if let Some(k) = keys {
                    let index = surfaces.len();
                    let name = k.name.unwrap_or_else(|| Surface::default_name(index + 1));
                    if let Some(&(_, first_line)) = names.get(&name) {
                        return Err(SceneError::DuplicateName {
                            at: at(line_no, k.name_column),
                            name,
                            first_line,
                        });
                    }
                    names.insert(name.clone(), (index, line_no));
                    surfaces.push(Surface {
                        segment: segments.len(),
                        name,
                        emission: k.emission,
                        reflectance: k.reflectance,
                        combine: None,
                    });
                    pending.push(PendingSurface {
                        line: line_no,
                        combine: k.combine,
                    });
                }
                segments.push(s);
            }
        }
    }
    if segments.is_empty() {
        return Err(SceneError::Empty { at: at(1, 1) });
    }
    // `combine=` is resolved once every name is known, so that a reference to a later
    // surface is told apart from a misspelt one.
    for (index, p) in pending.iter().enumerate() {
        let Some((target, column)) = &p.combine else {
            continue;
        };
        let here = || at(p.line, *column);
        let Some(&(k, line)) = names.get(target) else {
            return Err(SceneError::CombineUnknown {
                at: here(),
                name: target.clone(),
            });
        };
        if k >= index {
            return Err(SceneError::CombineNotEarlier {
                at: here(),
                name: target.clone(),
                line,
            });
        }
        if let Some(into) = surfaces.get(k).and_then(|s| s.combine) {
            return Err(SceneError::CombineChain {
                at: here(),
                name: target.clone(),
                into: surfaces
                    .get(into)
                    .map(|s| s.name.clone())
                    .unwrap_or_default(),
            });
        }
        if let Some(s) = surfaces.get_mut(index) {
            s.combine = Some(k);
        }
    }
    let enclosure = match enclosure {
        Some((true, line)) if surfaces.is_empty() => {
            return Err(SceneError::EnclosureWithoutSurfaces { at: at(line, 1) });
        }
        Some((value, _)) => value,
        None => false,
    };
    Ok(Scene {
        segments,
        surfaces,
        enclosure,
        hash: *blake3::hash(bytes).as_bytes(),
    })
}

/// S-VERSION: the version that line 1 declares, if it is a version line.
fn version_of(line: &str, file: &str) -> Result<Option<u32>, SceneError> {
    let Some(after) = line.strip_prefix(VERSION_PREFIX) else {
        return Ok(None);
    };
    // `#penumbra-scenery` is a comment like any other; only the prefix followed by a
    // blank (or nothing) is a version line.
    if !(after.is_empty() || after.starts_with([' ', '\t'])) {
        return Ok(None);
    }
    let token_start = line.len() - after.trim_start_matches([' ', '\t']).len();
    let token = line
        .get(token_start..)
        .unwrap_or_default()
        .trim_end_matches([' ', '\t']);
    match token {
        "1" => Ok(Some(1)),
        "2" => Ok(Some(2)),
        _ => Err(SceneError::Version {
            at: Location {
                file: file.to_string(),
                line: 1,
                column: column_of(line, token_start),
            },
            text: quote(token),
        }),
    }
}

/// 1-based character column of byte `i` of `line` (`i` is a char boundary).
fn column_of(line: &str, i: usize) -> usize {
    1 + line.get(..i).map_or(0, |s| s.chars().count())
}

/// A field ends at a space, a tab, a comment, a CR or the end of the line.
#[inline]
fn ends_field(b: Option<&u8>) -> bool {
    matches!(b, None | Some(b' ' | b'\t' | b'#' | b'\r'))
}

/// One field as the line scan left it.
#[derive(Clone, Copy, Default)]
struct Field {
    start: usize,
    end: usize,
    /// `None` if the field is not a number of the grammar.
    value: Option<f64>,
}

/// What one line holds.
enum Line {
    Blank,
    /// A segment, with its surface keys if it is a surface.
    Segment(SceneSegment, Option<SurfaceKeys>),
    /// An `enclosure=` directive and the column of its field.
    Enclosure {
        value: bool,
        column: usize,
    },
}

/// A surface's keys as read from its line (names unresolved).
struct SurfaceKeys {
    name: Option<String>,
    name_column: usize,
    emission: f64,
    reflectance: f64,
    combine: Option<(String, usize)>,
}

struct LineContext<'a> {
    line: &'a str,
    line_no: usize,
    file: &'a str,
    version: u32,
    explicit_version: bool,
}

impl LineContext<'_> {
    fn at(&self, byte: usize) -> Location {
        Location {
            file: self.file.to_string(),
            line: self.line_no,
            column: column_of(self.line, byte),
        }
    }
}

/// One line without its ending.
fn parse_line(ctx: &LineContext) -> Result<Line, SceneError> {
    let line = ctx.line;
    let at = |byte: usize| ctx.at(byte);
    // One pass splits the fields, reads their numbers, stops at a comment and catches
    // lone CRs (the CR of a CRLF is already gone). Field errors wait until the whole line
    // is split, because a wrong field count is reported first. The first six fields are
    // kept: a sixth is enough to know that the count is wrong. The scan of numbers stops
    // at the first field holding `=`: the rest of the line is key=value fields.
    let mut fields = [Field::default(); 6];
    let mut count = 0usize;
    let mut keys_start = None;
    let bytes = line.as_bytes();
    let mut i = 0usize;
    loop {
        match bytes.get(i) {
            None => break,
            Some(b' ' | b'\t') => i += 1,
            Some(b'#') => {
                let comment = bytes.get(i..).unwrap_or_default();
                if let Some(j) = comment.iter().position(|&b| b == b'\r') {
                    return Err(SceneError::LoneCarriageReturn { at: at(i + j) });
                }
                break;
            }
            Some(b'\r') => return Err(SceneError::LoneCarriageReturn { at: at(i) }),
            Some(_) => {
                let start = i;
                let value = match scan_number(line, start) {
                    Some((end, x)) => {
                        i = end;
                        Some(x)
                    }
                    None => {
                        while !ends_field(bytes.get(i)) {
                            i += 1;
                        }
                        if bytes.get(start..i).is_some_and(|f| f.contains(&b'=')) {
                            keys_start = Some(start);
                            break;
                        }
                        None
                    }
                };
                if let Some(f) = fields.get_mut(count) {
                    *f = Field {
                        start,
                        end: i,
                        value,
                    };
                }
                count += 1;
            }
        }
    }
    if let Some(k) = keys_start {
        // The scan of the numbers stopped here; S-CR still comes first (S-ORDER).
        if let Some(j) = bytes
            .get(k..)
            .and_then(|r| r.iter().position(|&b| b == b'\r'))
        {
            return Err(SceneError::LoneCarriageReturn { at: at(k + j) });
        }
        if ctx.version < 2 {
            let end = k + bytes
                .get(k..)
                .unwrap_or_default()
                .iter()
                .position(|&b| ends_field(Some(&b)))
                .unwrap_or(bytes.len() - k);
            return Err(SceneError::NeedsVersion2 {
                at: at(k),
                field: count + 1,
                text: quote(line.get(k..end).unwrap_or_default()),
                found: if ctx.explicit_version {
                    " (line 1 says version 1)"
                } else {
                    ""
                },
            });
        }
        if count == 0 {
            return directive(ctx, k);
        }
    }
    match count {
        0 => return Ok(Line::Blank),
        4 | 5 => {}
        _ => {
            let (column_byte, found) = if count < 4 {
                (
                    fields.get(count - 1).map_or(0, |f| f.end),
                    count.to_string(),
                )
            } else {
                (
                    fields.get(5).map_or(0, |f| f.start),
                    "6 or more".to_string(),
                )
            };
            let loc = at(column_byte);
            let what = if keys_start.is_some() {
                format!("expected 4 or 5 numbers (x0 y0 x1 y1 [t]) before the key=value fields, found {found}")
            } else {
                format!("expected 4 or 5 fields (x0 y0 x1 y1 [t]), found {found}")
            };
            return Err(SceneError::Syntax {
                file: loc.file,
                line: loc.line,
                column: loc.column,
                what,
            });
        }
    }
    let mut v = [0.0f64; 5];
    for (k, (f, slot)) in fields.iter().zip(v.iter_mut()).take(count).enumerate() {
        let text = || quote(line.get(f.start..f.end).unwrap_or_default());
        let name = FIELD_NAMES.get(k).copied().unwrap_or("?");
        let field = k + 1;
        let x = match f.value {
            Some(x) => x,
            None => {
                let raw = line.get(f.start..f.end).unwrap_or_default();
                return Err(SceneError::NotANumber {
                    at: at(f.start),
                    field,
                    name,
                    text: text(),
                    hint: hint_for(raw),
                });
            }
        };
        if x.is_infinite() {
            return Err(SceneError::Overflow {
                at: at(f.start),
                field,
                name,
                text: text(),
            });
        }
        if k < 4 {
            if x.abs() > MAX_ABS_COORDINATE {
                return Err(SceneError::CoordinateTooLarge {
                    at: at(f.start),
                    field,
                    name,
                    text: text(),
                });
            }
        } else if !(0.0..=1.0).contains(&x) {
            return Err(SceneError::Transmittance {
                at: at(f.start),
                text: text(),
            });
        }
        *slot = x;
    }
    let [x0, y0, x1, y1, t] = v;
    let seg = Segment::from_coords(x0, y0, x1, y1);
    if seg.a == seg.b {
        return Err(SceneError::ZeroLength {
            at: at(fields[0].start),
            x: format!("{x0:?}"),
            y: format!("{y0:?}"),
        });
    }
    // -0 and +0 mean the same opacity; one value keeps comparisons and output simple.
    let t = if t == 0.0 { 0.0 } else { t };
    let keys = match keys_start {
        None => None,
        Some(k) => {
            let keys = surface_keys(ctx, k, count)?;
            if t != 0.0 {
                let f = fields[4];
                return Err(SceneError::TransmittingSurface {
                    at: at(f.start),
                    text: quote(line.get(f.start..f.end).unwrap_or_default()),
                });
            }
            Some(keys)
        }
    };
    Ok(Line::Segment(SceneSegment { seg, t }, keys))
}

/// One `key=value` field: byte range of the field and of its value, its number on the
/// line.
struct KeyValue<'a> {
    start: usize,
    field: usize,
    key: &'a str,
    value: &'a str,
}

/// Split the key=value fields that start at byte `from` (S-KEYS); `before` fields
/// precede them on the line. Checks the shape of each field, not the keys.
fn key_fields<'a>(
    ctx: &LineContext<'a>,
    from: usize,
    before: usize,
) -> Result<Vec<KeyValue<'a>>, SceneError> {
    let line = ctx.line;
    let bytes = line.as_bytes();
    let mut out = Vec::new();
    let mut i = from;
    let mut field = before;
    loop {
        match bytes.get(i) {
            None => break,
            Some(b' ' | b'\t') => i += 1,
            Some(b'#') => {
                let comment = bytes.get(i..).unwrap_or_default();
                if let Some(j) = comment.iter().position(|&b| b == b'\r') {
                    return Err(SceneError::LoneCarriageReturn { at: ctx.at(i + j) });
                }
                break;
            }
            Some(b'\r') => return Err(SceneError::LoneCarriageReturn { at: ctx.at(i) }),
            Some(_) => {
                let start = i;
                while !ends_field(bytes.get(i)) {
                    i += 1;
                }
                field += 1;
                let text = line.get(start..i).unwrap_or_default();
                let bad = |what| SceneError::KeyField {
                    at: ctx.at(start),
                    field,
                    text: quote(text),
                    what,
                };
                let Some((key, value)) = text.split_once('=') else {
                    return Err(bad(
                        "not key=value: numbers come first on the line, key=value fields after",
                    ));
                };
                if key.is_empty() {
                    return Err(bad("no key before '='"));
                }
                if value.is_empty() {
                    return Err(bad("no value after '='"));
                }
                out.push(KeyValue {
                    start,
                    field,
                    key,
                    value,
                });
            }
        }
    }
    Ok(out)
}

/// The static spelling of a known key (for messages), or an unknown-key error.
fn known_key(ctx: &LineContext, kv: &KeyValue) -> Result<&'static str, SceneError> {
    SURFACE_KEYS
        .iter()
        .chain(DIRECTIVE_KEYS.iter())
        .find(|k| **k == kv.key)
        .copied()
        .ok_or_else(|| SceneError::UnknownKey {
            at: ctx.at(kv.start),
            field: kv.field,
            key: quote(kv.key),
            known:
                "name, emission, reflectance, emissivity, combine; enclosure on a line of its own",
        })
}

/// A key's value as a number of the S-NUM grammar, finite.
fn key_number(ctx: &LineContext, kv: &KeyValue, key: &'static str) -> Result<f64, SceneError> {
    let at = ctx.at(kv.start);
    match parse_number(kv.value) {
        None => Err(SceneError::NotANumber {
            at,
            field: kv.field,
            name: key,
            text: quote(kv.value),
            hint: hint_for(kv.value),
        }),
        Some(x) if x.is_infinite() => Err(SceneError::Overflow {
            at,
            field: kv.field,
            name: key,
            text: quote(kv.value),
        }),
        // -0 is 0 (S-NUM values are compared and written canonically).
        Some(x) => Ok(if x == 0.0 { 0.0 } else { x }),
    }
}

/// S-NAME: a surface name (for `name=` and `combine=`).
fn key_name(ctx: &LineContext, kv: &KeyValue, key: &'static str) -> Result<String, SceneError> {
    let why = if kv.value.len() > MAX_NAME_BYTES {
        Some("longer than 256 bytes")
    } else if kv.value.contains('=') {
        Some("'=' is not allowed in a name")
    } else if kv.value.chars().any(char::is_control) {
        Some("control characters are not allowed in a name")
    } else {
        None
    };
    match why {
        Some(why) => Err(SceneError::BadName {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            why,
        }),
        None => Ok(kv.value.to_string()),
    }
}

/// Refuse a key seen before on the line.
fn check_duplicate(
    ctx: &LineContext,
    seen: &mut Vec<(&'static str, usize)>,
    kv: &KeyValue,
    key: &'static str,
) -> Result<(), SceneError> {
    if let Some(&(_, first)) = seen.iter().find(|(k, _)| *k == key) {
        return Err(SceneError::DuplicateKey {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            first_column: column_of(ctx.line, first),
        });
    }
    seen.push((key, kv.start));
    Ok(())
}

/// The key=value fields of a segment line (S-KEYS, S-SURFACE).
fn surface_keys(ctx: &LineContext, from: usize, before: usize) -> Result<SurfaceKeys, SceneError> {
    let fields = key_fields(ctx, from, before)?;
    let mut keys = SurfaceKeys {
        name: None,
        name_column: column_of(ctx.line, from),
        emission: 0.0,
        reflectance: 0.0,
        combine: None,
    };
    let mut seen: Vec<(&'static str, usize)> = Vec::new();
    for kv in &fields {
        let key = known_key(ctx, kv)?;
        check_duplicate(ctx, &mut seen, kv, key)?;
        let out_of_range = |range| SceneError::KeyOutOfRange {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            text: quote(kv.value),
            range,
        };
        let conflict = |other| SceneError::ConflictingKeys {
            at: ctx.at(kv.start),
            field: kv.field,
            key,
            other,
        };
        match key {
            "name" => {
                keys.name = Some(key_name(ctx, kv, key)?);
                keys.name_column = column_of(ctx.line, kv.start);
            }
            "emission" => {
                let e = key_number(ctx, kv, key)?;
                if e < 0.0 {
                    return Err(out_of_range("[0, ∞) (emission is a flux per unit length)"));
                }
                keys.emission = e;
            }
            "reflectance" => {
                if seen.iter().any(|(k, _)| *k == "emissivity") {
                    return Err(conflict("emissivity"));
                }
                let r = key_number(ctx, kv, key)?;
                if !(0.0..1.0).contains(&r) {
                    return Err(out_of_range("[0, 1) (a surface must absorb some light)"));
                }
                keys.reflectance = r;
            }
            "emissivity" => {
                if seen.iter().any(|(k, _)| *k == "reflectance") {
                    return Err(conflict("reflectance"));
                }
                let e = key_number(ctx, kv, key)?;
                if !(e > 0.0 && e <= 1.0) {
                    return Err(out_of_range("(0, 1]"));
                }
                // Kirchhoff for an opaque grey surface; 1 - e is exact for e >= 0.5.
                keys.reflectance = 1.0 - e;
            }
            "combine" => {
                keys.combine = Some((key_name(ctx, kv, key)?, column_of(ctx.line, kv.start)));
            }
            _ => {
                return Err(SceneError::MisplacedKey {
                    at: ctx.at(kv.start),
                    field: kv.field,
                    key,
                    what: "is a file-level directive: put it on a line of its own",
                })
            }
        }
    }
    Ok(keys)
}

/// A line of key=value fields only (S-ENCLOSURE).
fn directive(ctx: &LineContext, from: usize) -> Result<Line, SceneError> {
    let fields = key_fields(ctx, from, 0)?;
    let mut value = None;
    let mut seen: Vec<(&'static str, usize)> = Vec::new();
    for kv in &fields {
        let key = known_key(ctx, kv)?;
        check_duplicate(ctx, &mut seen, kv, key)?;
        if key != "enclosure" {
            return Err(SceneError::MisplacedKey {
                at: ctx.at(kv.start),
                field: kv.field,
                key,
                what: "belongs on a segment line, after x0 y0 x1 y1",
            });
        }
        let v = match kv.value {
            "0" => false,
            "1" => true,
            _ => {
                return Err(SceneError::KeyOutOfRange {
                    at: ctx.at(kv.start),
                    field: kv.field,
                    key,
                    text: quote(kv.value),
                    range: "{0, 1}",
                })
            }
        };
        value = Some((v, column_of(ctx.line, kv.start)));
    }
    let (value, column) = value.unwrap_or((false, 1));
    Ok(Line::Enclosure { value, column })
}

/// Powers of ten that are exact in binary64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The spec's number grammar, checked byte by byte, then correctly rounded. `None` if
/// `text` is not a number; an overflow gives an infinity.
///
/// ```text
/// number   = [sign] mantissa [exponent]
/// mantissa = 1*DIGIT ["." *DIGIT] / "." 1*DIGIT
/// exponent = ("e" / "E") [sign] 1*DIGIT
/// ```
pub fn parse_number(text: &str) -> Option<f64> {
    match scan_number(text, 0) {
        Some((end, x)) if end == text.len() => Some(x),
        _ => None,
    }
}

/// The number that starts at byte `start` of `line` and ends where a field ends
/// ([`ends_field`]): its end and value, or `None` if the field is not a number.
///
/// Rounding: when the significant digits fit in 2^53 and the decimal exponent in
/// ±22, both operands are exact doubles and one IEEE multiply or divide is correctly
/// rounded (Clinger's fast path); every other case goes to `f64::from_str`, whose
/// grammar is a superset of this one, so only checked text reaches it.
fn scan_number(line: &str, start: usize) -> Option<(usize, f64)> {
    let b = line.as_bytes();
    let mut i = start;
    let negative = b.get(i) == Some(&b'-');
    if matches!(b.get(i), Some(b'+' | b'-')) {
        i += 1;
    }
    // Significant digits, up to 19 (which always fit in a u64); more sends the number
    // to the slow path.
    let mut mantissa: u64 = 0;
    let mut significant = 0u32;
    let mut truncated = false;
    let mut exp10: i64 = 0;
    let mut digits = 0usize;
    let mut fraction = false;
    loop {
        match b.get(i) {
            Some(&c @ b'0'..=b'9') => {
                if significant < 19 {
                    mantissa = mantissa * 10 + u64::from(c - b'0');
                    if mantissa != 0 {
                        significant += 1;
                    }
                    if fraction {
                        exp10 -= 1;
                    }
                } else {
                    truncated = true;
                    if !fraction {
                        exp10 += 1;
                    }
                }
                digits += 1;
            }
            Some(b'.') if !fraction => fraction = true,
            _ => break,
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        let exp_negative = b.get(i) == Some(&b'-');
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let mut e: i64 = 0;
        let mut exp_digits = 0usize;
        while let Some(&c @ b'0'..=b'9') = b.get(i) {
            // Saturate: beyond a million the value is 0 or infinite anyway.
            e = (e * 10 + i64::from(c - b'0')).min(1_000_000);
            exp_digits += 1;
            i += 1;
        }
        if exp_digits == 0 {
            return None;
        }
        exp10 += if exp_negative { -e } else { e };
    }
    if !ends_field(b.get(i)) {
        return None;
    }
    let signed = |x: f64| if negative { -x } else { x };
    if mantissa == 0 {
        // No non-zero digit was seen (truncation needs 19 of them).
        return Some((i, signed(0.0)));
    }
    if !truncated && mantissa <= 1 << 53 {
        if let Some(&p) = POW10.get(exp10.unsigned_abs() as usize) {
            let m = mantissa as f64;
            return Some((i, signed(if exp10 >= 0 { m * p } else { m / p })));
        }
    }
    line.get(start..i)?.parse::<f64>().ok().map(|x| (i, x))
}

/// A guess at what the user meant, for the most common non-numbers.
fn hint_for(text: &str) -> &'static str {
    let lower = text.trim_start_matches(['+', '-']).to_ascii_lowercase();
    if matches!(lower.as_str(), "inf" | "infinity" | "nan") {
        " (only finite numbers are allowed)"
    } else if lower.starts_with("0x") {
        " (hexadecimal is not allowed)"
    } else if text.contains(',') {
        " (fields are separated by spaces or tabs; the decimal mark is '.')"
    } else {
        " (expected a decimal number like -1.5, .5 or 2e-3)"
    }
}

/// Field text for a message: control characters escaped, cut to [`QUOTE_CHARS`].
fn quote(text: &str) -> String {
    let mut out = String::new();
    for (n, c) in text.chars().enumerate() {
        if n == QUOTE_CHARS {
            out.push('…');
            break;
        }
        if c.is_control() {
            out.extend(c.escape_unicode());
        } else {
            out.push(c);
        }
    }
    out
}

/// Read and parse a scene file.
pub fn load(path: &std::path::Path) -> crate::Result<Scene> {
    let name = path.display().to_string();
    let file = std::fs::File::open(path).map_err(|e| crate::Error::io(path, e))?;
    // Refuse an oversized file before reading it, and read at most one byte past the
    // cap, in case the file grows meanwhile.
    let size = file
        .metadata()
        .map_err(|e| crate::Error::io(path, e))?
        .len();
    let limit = Limits::DEFAULT.max_file_bytes;
    if size > limit {
        let at = Location {
            file: name,
            line: 1,
            column: 1,
        };
        return Err(SceneError::FileTooLarge { at, size, limit }.into());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(size).unwrap_or(0));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| crate::Error::io(path, e))?;
    Ok(parse(&bytes, &name)?)
}
