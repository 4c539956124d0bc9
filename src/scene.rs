//! The scene file (normative spec: `formats/scene.md`).
//!
//! The parser checks the number grammar itself instead of trusting `f64::from_str`,
//! which also accepts `inf`, `NaN` and `infinity`; only text that passed the grammar is
//! handed to `f64::from_str`, for its correct rounding.

use crate::geometry::Segment;
use std::fmt;
use std::io::Read;

/// One segment of a scene with its transmittance `t` in [0, 1] (0 = opaque).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SceneSegment {
    pub seg: Segment,
    pub t: f64,
}

impl SceneSegment {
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

#[derive(Clone, Debug)]
pub struct Scene {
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
}

/// The canonical text of a list of segments (round-trips exactly: `{:?}` of an f64
/// prints the shortest decimal that parses back to the same value).
pub fn to_text(segments: &[SceneSegment]) -> String {
    let mut s = String::new();
    for g in segments {
        let (a, b) = (g.seg.a, g.seg.b);
        if g.t == 0.0 {
            s.push_str(&format!("{:?} {:?} {:?} {:?}\n", a.x, a.y, b.x, b.y));
        } else {
            s.push_str(&format!(
                "{:?} {:?} {:?} {:?} {:?}\n",
                a.x, a.y, b.x, b.y, g.t
            ));
        }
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

/// The caps that [`parse`] enforces. [`Limits::DEFAULT`] is what the spec prescribes;
/// other values exist so that the caps can be tested without gigabyte files.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Limits {
    pub max_file_bytes: u64,
    pub max_line_bytes: usize,
    pub max_segments: usize,
}

impl Limits {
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
    pub file: String,
    pub line: usize,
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
        file: String,
        line: usize,
        column: usize,
        what: String,
    },

    /// The file is larger than the cap. Split the scene, or simplify it.
    #[error("{at}: file is {size} bytes, more than the limit of {limit} bytes")]
    FileTooLarge { at: Location, size: u64, limit: u64 },

    /// The file is not UTF-8. Re-save it as UTF-8 (an ASCII file is UTF-8).
    #[error("{at}: invalid UTF-8 at byte offset {offset} (byte 0x{byte:02x})")]
    InvalidUtf8 {
        at: Location,
        offset: usize,
        byte: u8,
    },

    /// A carriage return that is not part of a CRLF (old Mac line endings?). Convert
    /// the file to LF or CRLF line endings.
    #[error("{at}: carriage return not followed by a line feed (use LF or CRLF line endings)")]
    LoneCarriageReturn { at: Location },

    /// A line is longer than the cap. Shorten it (long comments can be split).
    #[error("{at}: line is {length} bytes long, more than the limit of {limit} bytes")]
    LineTooLong {
        at: Location,
        length: usize,
        limit: usize,
    },

    /// A field is not a decimal number of the spec's grammar (no `inf`, `nan`, hex,
    /// `_`, or decimal comma). Write it like `-1.5`, `.5`, `2e-3`.
    #[error("{at}: field {field} ({name}): '{text}' is not a number{hint}")]
    NotANumber {
        at: Location,
        field: usize,
        name: &'static str,
        text: String,
        hint: &'static str,
    },

    /// A number is too large for a 64-bit float. Rescale the scene.
    #[error("{at}: field {field} ({name}): {text} overflows a 64-bit float")]
    Overflow {
        at: Location,
        field: usize,
        name: &'static str,
        text: String,
    },

    /// A coordinate's magnitude exceeds [`MAX_ABS_COORDINATE`]. Rescale the scene.
    #[error("{at}: field {field} ({name}): {text} is beyond the coordinate limit of ±1e150")]
    CoordinateTooLarge {
        at: Location,
        field: usize,
        name: &'static str,
        text: String,
    },

    /// A transmittance outside [0, 1]. Use 0 for opaque, 1 for fully transparent.
    #[error("{at}: field 5 (t): transmittance {text} is outside [0, 1]")]
    Transmittance { at: Location, text: String },

    /// Both ends of a segment are the same point once parsed. Remove the line or fix
    /// its coordinates.
    #[error("{at}: zero-length segment: both ends are at ({x}, {y})")]
    ZeroLength { at: Location, x: String, y: String },

    /// More segments than the cap. Split or simplify the scene.
    #[error("{at}: more than {limit} segments")]
    TooManySegments { at: Location, limit: usize },

    /// No segment line at all (empty file, or only blanks and comments). Add at least
    /// one line `x0 y0 x1 y1 [t]`.
    #[error("{at}: no segment: a scene needs at least one line `x0 y0 x1 y1 [t]`")]
    Empty { at: Location },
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
            | Empty { at } => (&at.file, at.line, at.column),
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
            let valid = body.get(..bad).unwrap_or_default();
            // The prefix is valid UTF-8 by construction; lossy keeps this panic-free.
            let prefix = String::from_utf8_lossy(valid);
            let line_start = prefix.rfind('\n').map_or(0, |i| i + 1);
            let line = 1 + prefix.bytes().filter(|&b| b == b'\n').count();
            let column = 1 + prefix.get(line_start..).map_or(0, |s| s.chars().count());
            let byte = body.get(bad).copied().unwrap_or(0);
            return Err(SceneError::InvalidUtf8 {
                at: at(line, column),
                offset: body_start + bad,
                byte,
            });
        }
    };

    let mut segments = Vec::new();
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
        if let Some(s) = parse_line(line, line_no, file)? {
            if segments.len() >= limits.max_segments {
                return Err(SceneError::TooManySegments {
                    at: at(line_no, 1),
                    limit: limits.max_segments,
                });
            }
            segments.push(s);
        }
    }
    if segments.is_empty() {
        return Err(SceneError::Empty { at: at(1, 1) });
    }
    Ok(Scene {
        segments,
        surfaces: Vec::new(),
        enclosure: false,
        hash: *blake3::hash(bytes).as_bytes(),
    })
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

/// One line without its ending: `None` if blank, else its segment.
fn parse_line(line: &str, line_no: usize, file: &str) -> Result<Option<SceneSegment>, SceneError> {
    let at = |byte: usize| Location {
        file: file.to_string(),
        line: line_no,
        column: column_of(line, byte),
    };
    // One pass splits the fields, reads their numbers, stops at a comment and catches
    // lone CRs (the CR of a CRLF is already gone). Field errors wait until the whole line
    // is split, because a wrong field count is reported first. The first six fields are
    // kept: a sixth is enough to know that the count is wrong.
    let mut fields = [Field::default(); 6];
    let mut count = 0usize;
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
    match count {
        0 => return Ok(None),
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
            return Err(SceneError::Syntax {
                file: loc.file,
                line: loc.line,
                column: loc.column,
                what: format!("expected 4 or 5 fields (x0 y0 x1 y1 [t]), found {found}"),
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
    Ok(Some(SceneSegment { seg, t }))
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
