//! View2D (`.vs2`) input files as penumbra scenes.
//!
//! View2D (NIST's 2D view-factor program) reads a text file of records, one a line,
//! whose type is the first character of the first word: `T` title, `C` run control,
//! `G` geometry, `V` vertex, `S` radiating surface, `O` obstruction, `X` coordinate
//! transformation, `E` or `*` end of data, `!` or `/` comment. This module reads such a
//! file ([`parse_vs2`]), converts it to the text of a version 2 scene ([`to_scene_text`],
//! formats/scene.md §8–9) and loads either kind of file ([`load_any`]).
//!
//! The mapping, and where it has to decide something View2D leaves implicit:
//! - every `S` record becomes a surface (`name=`, `emissivity=`; View2D's front, the left
//!   of v1 → v2, is penumbra's), every `O` record an opaque occluder;
//! - `cmb` becomes `combine=` (same rules: an earlier surface, no chains);
//! - a subsurface (`bas`) stays a surface of its own, and its base is split around its
//!   subsurfaces: the base keeps its name on its first remaining piece, and the other
//!   pieces are surfaces named `BASE~2`, `BASE~3`, … combined into the base (or into what
//!   the base is combined into). So the base's view factors exclude the subsurfaces'
//!   parts, as in View2D, and no two segments of the scene overlap;
//! - `encl` becomes the `enclosure=1` directive;
//! - `obs` (an `O` surface that stands for a surface as an obstruction) is checked and
//!   otherwise not needed: in penumbra every surface occludes. An `O` record on exactly
//!   the segment of an `S` record (either direction) is dropped, since a second segment
//!   there would hide the surface's front;
//! - emissivities are clamped to [0.001, 0.999] as View2D does; names that repeat get
//!   `@N` (their View2D surface number) appended, since penumbra's names are unique.
//!
//! The scene text says all of this in comments, so that the converted file explains
//! itself. It names neither the input's path nor the time: the same `.vs2` bytes always
//! give the same scene bytes, hence the same scene hash.

use crate::scene::{self, Location, Scene, SceneError};
use std::fmt::Write as _;
use std::io::Read;
use std::path::Path;

/// A View2D file that cannot be converted. Display is one line,
/// `FILE:LINE:COLUMN: message`.
#[derive(Debug, thiserror::Error, PartialEq)]
pub enum ImportError {
    /// The file is larger than the scene format's cap. Split the model.
    #[error("{at}: file is {size} bytes, more than the limit of {limit} bytes")]
    FileTooLarge {
        /// Where the error is.
        at: Location,
        /// The file's size, in bytes.
        size: u64,
        /// The cap, in bytes ([`scene::MAX_FILE_BYTES`]).
        limit: u64,
    },

    /// A line (before `End of data`) is not UTF-8. Re-save the file as UTF-8 (ASCII is).
    #[error("{at}: invalid UTF-8 at byte offset {offset} (byte 0x{byte:02x})")]
    InvalidUtf8 {
        /// Where the error is.
        at: Location,
        /// Offset of the bad byte from the start of the file, in bytes.
        offset: usize,
        /// The first byte that is not valid UTF-8.
        byte: u8,
    },

    /// A carriage return not followed by a line feed. Convert to LF or CRLF endings.
    #[error("{at}: carriage return not followed by a line feed (use LF or CRLF line endings)")]
    LoneCarriageReturn {
        /// Where the carriage return is.
        at: Location,
    },

    /// A line longer than the scene format's line cap. View2D records are short: check
    /// that this is a View2D file.
    #[error("{at}: line is {length} bytes long, more than the limit of {limit} bytes")]
    LineTooLong {
        /// Where the error is.
        at: Location,
        /// The line's length in bytes, without its line ending.
        length: usize,
        /// The cap, in bytes ([`scene::MAX_LINE_BYTES`]).
        limit: usize,
    },

    /// A record type View2D's 2D reader does not define. Use T, C, G, V, S, O, E, `!`
    /// or `/` (comments).
    #[error("{at}: unknown record type '{text}' (View2D 2D records: T C G V S O E, comments ! /)")]
    UnknownRecord {
        /// Where the error is.
        at: Location,
        /// The line's first word, as written.
        text: String,
    },

    /// An `X` record: coordinate transformations are not converted. Apply the
    /// transformation to the vertices and remove the record.
    #[error("{at}: X record (coordinate transformation) is not supported: transform the vertices and remove it")]
    Transformation {
        /// Where the `X` record is.
        at: Location,
    },

    /// A `G` record other than `G 2`. Only 2D files convert (penumbra is 2D); a 3D file
    /// is View3D's.
    #[error("{at}: G {text}: {why}")]
    Geometry {
        /// Where the error is.
        at: Location,
        /// The value after `G`, as written.
        text: String,
        /// Why it cannot be converted.
        why: &'static str,
    },

    /// A record with fewer fields than its type needs. The message lists them.
    #[error(
        "{at}: {record} record needs {expected}, found {found} field(s) after the record type"
    )]
    MissingField {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The fields the record type takes, for the message.
        expected: &'static str,
        /// How many fields follow the record type.
        found: usize,
    },

    /// A record with more fields than its type has. Remove them (or start a comment
    /// with `!`).
    #[error("{at}: {record} record: unexpected field '{text}' (expected {expected}; a comment starts with !)")]
    ExtraField {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The first extra field, as written.
        text: String,
        /// The fields the record type takes, for the message.
        expected: &'static str,
    },

    /// A field that must be a number is not one (Fortran-style reals like `.25`, `1.e-4`
    /// or `1.0D-3` are). Fix the field.
    #[error("{at}: {record} record, field {field}: '{text}' is not {kind}")]
    NotANumber {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The field's View2D name (`n`, `v1`, `x`, `emit`, ...).
        field: &'static str,
        /// The offending text as written (control characters escaped, cut short).
        text: String,
        /// What the field must be (`an integer`, `a number ...`).
        kind: &'static str,
    },

    /// A number outside what the scene format accepts (coordinates up to ±1e150,
    /// finite). Rescale the model.
    #[error("{at}: {record} record, field {field}: {text} is outside {range}")]
    OutOfRange {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The field's View2D name (`n`, `v1`, `x`, `emit`, ...).
        field: &'static str,
        /// The number, as written.
        text: String,
        /// The accepted range, for the message.
        range: &'static str,
    },

    /// Vertices and surfaces are numbered 1, 2, … in file order (`O` surfaces continue
    /// after the `S` ones). Renumber the records.
    #[error("{at}: {record} record number {n} out of sequence (expected {expected})")]
    Sequence {
        /// Where the error is.
        at: Location,
        /// The record type (`V`, `S`, `O`, ...).
        record: char,
        /// The number as written.
        n: i64,
        /// The number the record should have (1 more than the last).
        expected: usize,
    },

    /// A surface refers to a vertex that no earlier `V` record defines. Define the
    /// vertex first, or fix the number.
    #[error("{at}: {field} = {n}: no vertex {n} before this record ({count} defined so far)")]
    UnknownVertex {
        /// Where the error is.
        at: Location,
        /// `v1` or `v2`.
        field: &'static str,
        /// The vertex number, as written.
        n: i64,
        /// Vertices defined before this record.
        count: usize,
    },

    /// An `S` record after an `O` record: View2D wants every radiating surface first.
    /// Move the `O` records to the end.
    #[error(
        "{at}: S record after an O record (line {o_line}): all O records come after all S records"
    )]
    SurfaceAfterObstruction {
        /// Where the error is.
        at: Location,
        /// Line of the first `O` record.
        o_line: usize,
    },

    /// `obs`, `bas` or `cmb` names a surface it may not name. The message says why.
    #[error("{at}: {field} = {n}: {why}")]
    BadReference {
        /// Where the error is.
        at: Location,
        /// `obs`, `bas` or `cmb`.
        field: &'static str,
        /// The surface number, as written.
        n: i64,
        /// Which surface the field may name instead.
        why: String,
    },

    /// A subsurface that does not lie on its base, faces the other way, or overlaps
    /// another subsurface; or subsurfaces that cover their base entirely. Fix the
    /// vertices.
    #[error("{at}: subsurface {n} of base {base}: {why}")]
    Subsurface {
        /// Where the error is.
        at: Location,
        /// The subsurface's View2D number.
        n: usize,
        /// The base's View2D number.
        base: usize,
        /// What is wrong with the subsurface.
        why: &'static str,
    },

    /// A surface whose two vertices are at the same point. Remove it or fix a vertex.
    #[error("{at}: surface {n} has zero length (both vertices at ({x}, {y}))")]
    ZeroLength {
        /// Where the error is.
        at: Location,
        /// The surface's View2D number.
        n: usize,
        /// x of the common vertex (shortest round-trip decimal).
        x: String,
        /// y of the common vertex (shortest round-trip decimal).
        y: String,
    },

    /// A surface name penumbra's scene format cannot hold (formats/scene.md S-NAME), or
    /// one that stays taken after renaming a repeat. Rename the surface.
    #[error("{at}: name '{text}': {why}")]
    BadName {
        /// Where the error is.
        at: Location,
        /// The name, as written or as renamed.
        text: String,
        /// Which rule the name breaks.
        why: &'static str,
    },

    /// Two `C` records. Keep one.
    #[error("{at}: second C record (the first is on line {first_line})")]
    DuplicateControl {
        /// Where the second `C` record is.
        at: Location,
        /// Line of the first `C` record.
        first_line: usize,
    },

    /// No `C` (run control) record, which View2D requires. Add one, e.g. `C 1 0 1e-4 8 0 0`.
    #[error("{at}: no C (run control) record before the end of data (View2D needs one, e.g. `C 1 0 1e-4 8 0 0`)")]
    NoControl {
        /// The last line read.
        at: Location,
    },

    /// `encl` is 1 but there is no `S` surface to enclose anything. Add the surfaces or
    /// set `encl` to 0.
    #[error("{at}: encl = 1 but the file has no S (radiating) surface")]
    EnclosureWithoutSurfaces {
        /// Where the `encl` field is.
        at: Location,
    },

    /// No `S` or `O` record before the end of data: the scene would be empty.
    #[error("{at}: no S or O record before the end of data: nothing to convert")]
    Empty {
        /// Line 1, column 1: the file as a whole.
        at: Location,
    },

    /// The converted text was refused by the scene reader (a bug of the converter:
    /// please report it with the input file).
    #[error("converted scene refused by the reader (converter bug): {0}")]
    Scene(#[from] SceneError),

    /// The output path names the input file (directly or through a link): writing it
    /// would destroy the View2D file. Choose another output.
    #[error("{}: the output is the input file: refusing to overwrite the View2D file (choose another -o)", .0.display())]
    OutputIsInput(std::path::PathBuf),
}

/// One vertex reference or number with where it was written.
#[derive(Clone, Debug, PartialEq)]
struct At<T> {
    value: T,
    line: usize,
    column: usize,
}

/// An `S` or `O` record as read.
#[derive(Clone, Debug, PartialEq)]
pub struct Vs2Surface {
    /// View2D surface number (1-based; `O` surfaces follow the `S` ones).
    pub number: usize,
    /// The segment, from vertex v1 to vertex v2 (front: its left).
    pub v1: crate::DVec2,
    /// The segment's end, vertex v2.
    pub v2: crate::DVec2,
    /// `true` for an `O` (obstruction-only) record.
    pub obstruction: bool,
    /// View2D's `obs`: 0, or the number of the `O` surface that stands for this one
    /// (fields `obs`, `bas`, `cmb` are 0 for `O` records).
    pub obs: usize,
    /// View2D's `bas`: 0, or the number of the base surface this one is a subsurface of.
    pub base: usize,
    /// View2D's `cmb`: 0, or the number of the earlier surface this one is combined into.
    pub combine: usize,
    /// Emissivity as written (before View2D's clamp; 0 for `O` records).
    pub emissivity: f64,
    /// The name as written (empty for `O` records).
    pub name: String,
    /// 1-based line of the record in the file.
    pub line: usize,
    /// 1-based column (in characters) of the v1 field.
    pub column: usize,
}

/// A View2D 2D input file, as read and checked.
#[derive(Clone, Debug, PartialEq)]
pub struct Vs2 {
    /// The `T` record's text (empty without one).
    pub title: String,
    /// View2D's `encl`: the surfaces form a closed enclosure.
    pub enclosure: bool,
    /// The `V` records' vertices in file order: vertex n is `vertices[n - 1]`.
    pub vertices: Vec<crate::DVec2>,
    /// Every `S` record then every `O` record, in file order.
    pub surfaces: Vec<Vs2Surface>,
}

/// Emissivity bounds of View2D's reader: it replaces values above 0.99901 with 0.999 and
/// below 0.00099 with 0.001.
pub const EMISSIVITY_MIN: f64 = 0.001;
/// Upper bound of the emissivity clamp (see [`EMISSIVITY_MIN`]).
pub const EMISSIVITY_MAX: f64 = 0.999;

/// Fields of each record after its type, for messages.
const S_FIELDS: &str = "8 fields: n v1 v2 obs bas cmb emit name";
const O_FIELDS: &str = "3 fields: n v1 v2";
const V_FIELDS: &str = "3 fields: n x y";
const C_FIELDS: &str = "5 or 6 fields: encl list eps maxr [minr] emit";
const G_FIELDS: &str = "1 field: 2";

/// The words of a line (split at spaces and tabs) with their byte offsets; a word
/// starting with `!` starts a comment.
fn words(line: &str) -> Vec<(usize, &str)> {
    let mut out = Vec::new();
    let mut start = None;
    for (i, c) in line
        .char_indices()
        .chain(std::iter::once((line.len(), ' ')))
    {
        if c == ' ' || c == '\t' {
            if let Some(s) = start.take() {
                out.push((s, line.get(s..i).unwrap_or_default()));
            }
        } else if start.is_none() {
            if c == '!' && !out.is_empty() {
                break;
            }
            start = Some(i);
        }
    }
    out
}

/// A Fortran-style real: the scene grammar (formats/scene.md S-NUM), with `d`/`D` also
/// allowed as the exponent letter. `None` if not a number; may be infinite.
pub fn fortran_real(text: &str) -> Option<f64> {
    let e = text.replace(['d', 'D'], "e");
    // The replacement must not turn a non-number into one: only one letter, as exponent.
    if text.bytes().filter(|b| b.is_ascii_alphabetic()).count() > 1 {
        return None;
    }
    scene::parse_number(&e)
}

/// An integer field: optional sign and ASCII digits.
fn integer(text: &str) -> Option<i64> {
    let digits = text.strip_prefix(['+', '-']).unwrap_or(text);
    if digits.is_empty() || !digits.bytes().all(|b| b.is_ascii_digit()) {
        return None;
    }
    text.parse().ok()
}

/// Reads the records of one line.
struct Record<'a> {
    file: &'a str,
    line: &'a str,
    line_no: usize,
    kind: char,
    words: Vec<(usize, &'a str)>,
}

impl<'a> Record<'a> {
    fn at(&self, byte: usize) -> Location {
        Location {
            file: self.file.to_string(),
            line: self.line_no,
            column: 1 + self.line.get(..byte).map_or(0, |s| s.chars().count()),
        }
    }

    /// Exactly the number of fields `counts` allows (after the record type).
    fn check_count(&self, counts: &[usize], expected: &'static str) -> Result<(), ImportError> {
        let found = self.words.len().saturating_sub(1);
        let max = counts.iter().copied().max().unwrap_or(0);
        if found > max {
            let (start, text) = self.words.get(max + 1).copied().unwrap_or_default();
            return Err(ImportError::ExtraField {
                at: self.at(start),
                record: self.kind,
                text: quote(text),
                expected,
            });
        }
        if !counts.contains(&found) {
            let end = self.words.last().map_or(0, |(s, w)| s + w.len());
            return Err(ImportError::MissingField {
                at: self.at(end),
                record: self.kind,
                expected,
                found,
            });
        }
        Ok(())
    }

    fn word(&self, k: usize) -> (usize, &'a str) {
        self.words.get(k).copied().unwrap_or_default()
    }

    fn int(&self, k: usize, field: &'static str) -> Result<At<i64>, ImportError> {
        let (start, text) = self.word(k);
        match integer(text) {
            Some(value) => Ok(At {
                value,
                line: self.line_no,
                column: self.at(start).column,
            }),
            None => Err(ImportError::NotANumber {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                kind: "an integer",
            }),
        }
    }

    fn real(&self, k: usize, field: &'static str, max_abs: f64) -> Result<f64, ImportError> {
        let (start, text) = self.word(k);
        let Some(x) = fortran_real(text) else {
            return Err(ImportError::NotANumber {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                kind: "a number (like 1.5, .25, 1.e-4 or 1.0D-3)",
            });
        };
        if x.abs() > max_abs {
            return Err(ImportError::OutOfRange {
                at: self.at(start),
                record: self.kind,
                field,
                text: quote(text),
                range: if max_abs == scene::MAX_ABS_COORDINATE {
                    "±1e150 (the scene format's coordinate limit)"
                } else {
                    "the finite 64-bit floats"
                },
            });
        }
        Ok(if x == 0.0 { 0.0 } else { x })
    }
}

/// Message text of a field: control characters escaped, cut to 40 characters.
fn quote(text: &str) -> String {
    let mut out = String::new();
    for (n, c) in text.chars().enumerate() {
        if n == 40 {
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

/// An `S`/`O` record before its references are resolved.
struct Raw {
    surface: Vs2Surface,
    obs: Option<At<i64>>,
    base: Option<At<i64>>,
    combine: Option<At<i64>>,
    name_column: usize,
}

/// Read and check a View2D 2D input file; `file` names it in error messages.
pub fn parse_vs2(bytes: &[u8], file: &str) -> Result<Vs2, ImportError> {
    let loc = |line: usize, column: usize| Location {
        file: file.to_string(),
        line,
        column,
    };
    let size = bytes.len() as u64;
    if size > scene::MAX_FILE_BYTES {
        return Err(ImportError::FileTooLarge {
            at: loc(1, 1),
            size,
            limit: scene::MAX_FILE_BYTES,
        });
    }
    let body_start = if bytes.starts_with(b"\xEF\xBB\xBF") {
        3
    } else {
        0
    };
    let mut title = String::new();
    let mut control: Option<(At<i64>, usize)> = None;
    let mut vertices: Vec<crate::DVec2> = Vec::new();
    let mut raws: Vec<Raw> = Vec::new();
    let mut first_o_line: Option<usize> = None;
    let mut offset = body_start;
    let mut line_no = 0usize;
    let mut last_line = 1usize;
    // Line by line over bytes, so that whatever follows `End of data` is never looked
    // at (View2D ignores it), not even for UTF-8.
    while offset < bytes.len() {
        line_no += 1;
        last_line = line_no;
        let rest = bytes.get(offset..).unwrap_or_default();
        let (raw, next) = match rest.iter().position(|&b| b == b'\n') {
            Some(i) => (rest.get(..i).unwrap_or_default(), offset + i + 1),
            None => (rest, bytes.len()),
        };
        let raw = raw.strip_suffix(b"\r").unwrap_or(raw);
        let line = match std::str::from_utf8(raw) {
            Ok(l) => l,
            Err(e) => {
                let bad = e.valid_up_to();
                let (_, column) = scene::utf8_error_position(raw, bad);
                return Err(ImportError::InvalidUtf8 {
                    at: loc(line_no, column),
                    offset: offset + bad,
                    byte: raw.get(bad).copied().unwrap_or(0),
                });
            }
        };
        offset = next;
        if line.len() > scene::MAX_LINE_BYTES {
            return Err(ImportError::LineTooLong {
                at: loc(line_no, 1),
                length: line.len(),
                limit: scene::MAX_LINE_BYTES,
            });
        }
        if let Some(i) = line.find('\r') {
            return Err(ImportError::LoneCarriageReturn {
                at: loc(line_no, 1 + line.get(..i).map_or(0, |s| s.chars().count())),
            });
        }
        let words = words(line);
        let Some(&(start, first)) = words.first() else {
            continue;
        };
        let kind = first.chars().next().unwrap_or(' ').to_ascii_uppercase();
        let r = Record {
            file,
            line,
            line_no,
            kind,
            words,
        };
        match kind {
            '!' | '/' => {}
            'E' | '*' => break,
            'T' => {
                let text = line.get(start + first.len()..).unwrap_or_default();
                title = text.trim_matches([' ', '\t']).to_string();
            }
            'C' => {
                if let Some((_, first_line)) = control {
                    return Err(ImportError::DuplicateControl {
                        at: r.at(start),
                        first_line,
                    });
                }
                r.check_count(&[5, 6], C_FIELDS)?;
                let encl = r.int(1, "encl")?;
                r.int(2, "list")?;
                r.real(3, "eps", f64::MAX)?;
                r.int(4, "maxr")?;
                r.int(5, if r.words.len() == 7 { "minr" } else { "emit" })?;
                if r.words.len() == 7 {
                    r.int(6, "emit")?;
                }
                control = Some((encl, line_no));
            }
            'G' => {
                r.check_count(&[1], G_FIELDS)?;
                let g = r.int(1, "geometry")?;
                if g.value != 2 {
                    let (start, text) = r.word(1);
                    return Err(ImportError::Geometry {
                        at: r.at(start),
                        text: quote(text),
                        why: if g.value == 3 {
                            "3D geometry cannot be converted (penumbra is 2D; this is a View3D file)"
                        } else {
                            "the geometry must be 2 (a 2D file)"
                        },
                    });
                }
            }
            'X' => return Err(ImportError::Transformation { at: r.at(start) }),
            'V' => {
                r.check_count(&[3], V_FIELDS)?;
                let n = r.int(1, "n")?;
                if n.value != vertices.len() as i64 + 1 {
                    return Err(ImportError::Sequence {
                        at: r.at(r.word(1).0),
                        record: 'V',
                        n: n.value,
                        expected: vertices.len() + 1,
                    });
                }
                let x = r.real(2, "x", scene::MAX_ABS_COORDINATE)?;
                let y = r.real(3, "y", scene::MAX_ABS_COORDINATE)?;
                vertices.push(crate::DVec2::new(x, y));
            }
            'S' | 'O' => {
                let obstruction = kind == 'O';
                if obstruction {
                    r.check_count(&[3], O_FIELDS)?;
                    first_o_line.get_or_insert(line_no);
                } else {
                    if let Some(o_line) = first_o_line {
                        return Err(ImportError::SurfaceAfterObstruction {
                            at: r.at(start),
                            o_line,
                        });
                    }
                    r.check_count(&[8], S_FIELDS)?;
                }
                let n = r.int(1, "n")?;
                if n.value != raws.len() as i64 + 1 {
                    return Err(ImportError::Sequence {
                        at: r.at(r.word(1).0),
                        record: kind,
                        n: n.value,
                        expected: raws.len() + 1,
                    });
                }
                let vertex = |k: usize,
                              field: &'static str|
                 -> Result<(At<i64>, crate::DVec2), ImportError> {
                    let v = r.int(k, field)?;
                    match usize::try_from(v.value)
                        .ok()
                        .and_then(|i| i.checked_sub(1))
                        .and_then(|i| vertices.get(i))
                    {
                        Some(&p) => Ok((v, p)),
                        None => Err(ImportError::UnknownVertex {
                            at: r.at(r.word(k).0),
                            field,
                            n: v.value,
                            count: vertices.len(),
                        }),
                    }
                };
                let (v1, p1) = vertex(2, "v1")?;
                let (_, p2) = vertex(3, "v2")?;
                let number = raws.len() + 1;
                if p1 == p2 {
                    return Err(ImportError::ZeroLength {
                        at: r.at(r.word(3).0),
                        n: number,
                        x: format!("{:?}", p1.x),
                        y: format!("{:?}", p1.y),
                    });
                }
                let mut raw = Raw {
                    surface: Vs2Surface {
                        number,
                        v1: p1,
                        v2: p2,
                        obstruction,
                        obs: 0,
                        base: 0,
                        combine: 0,
                        emissivity: 0.0,
                        name: String::new(),
                        line: line_no,
                        column: v1.column,
                    },
                    obs: None,
                    base: None,
                    combine: None,
                    name_column: 1,
                };
                if !obstruction {
                    raw.obs = Some(r.int(4, "obs")?);
                    raw.base = Some(r.int(5, "bas")?);
                    raw.combine = Some(r.int(6, "cmb")?);
                    raw.surface.emissivity = r.real(7, "emit", f64::MAX)?;
                    let (name_start, name) = r.word(8);
                    raw.name_column = r.at(name_start).column;
                    raw.surface.name = name.to_string();
                }
                raws.push(raw);
            }
            _ => {
                return Err(ImportError::UnknownRecord {
                    at: r.at(start),
                    text: quote(first),
                })
            }
        }
    }
    let Some((encl, _)) = control else {
        return Err(ImportError::NoControl {
            at: loc(last_line, 1),
        });
    };
    if raws.is_empty() {
        return Err(ImportError::Empty { at: loc(1, 1) });
    }
    let n_rad = raws.iter().filter(|r| !r.surface.obstruction).count();
    let n_all = raws.len();
    let at_of = |a: &At<i64>| loc(a.line, a.column);
    // References, as View2D's reader checks them.
    for k in 0..raws.len() {
        let number = k + 1;
        let (obs, base, combine) = {
            let r = &raws[k];
            (r.obs.clone(), r.base.clone(), r.combine.clone())
        };
        if let Some(o) = obs {
            if o.value != 0 && !(o.value > n_rad as i64 && o.value <= n_all as i64) {
                return Err(ImportError::BadReference {
                    at: at_of(&o),
                    field: "obs",
                    n: o.value,
                    why: if n_all > n_rad {
                        format!(
                            "must be 0 or the number of an O surface ({} to {n_all})",
                            n_rad + 1
                        )
                    } else {
                        "must be 0 or the number of an O surface (the file has none)".into()
                    },
                });
            }
            raws[k].surface.obs = o.value as usize;
        }
        if let Some(b) = base.filter(|b| b.value != 0) {
            let bad = |why: String| ImportError::BadReference {
                at: at_of(&b),
                field: "bas",
                n: b.value,
                why,
            };
            if b.value < 0 || b.value as usize >= number {
                return Err(bad(format!(
                    "a subsurface must come after its base (an earlier S surface{})",
                    earlier(number)
                )));
            }
            let bi = b.value as usize;
            if raws[bi - 1].surface.base != 0 {
                return Err(bad(format!(
                    "surface {bi} is itself a subsurface (nested subsurfaces are not supported)"
                )));
            }
            // By induction over the file, checking the surface just before is enough.
            let before = number - 1;
            if before != bi && raws[before - 1].surface.base != bi {
                return Err(bad(format!(
                    "a subsurface must come right after its base or its base's other subsurfaces (surface {before} is between)"
                )));
            }
            raws[k].surface.base = bi;
        }
        if let Some(c) = combine.filter(|c| c.value != 0) {
            let bad = |why: String| ImportError::BadReference {
                at: at_of(&c),
                field: "cmb",
                n: c.value,
                why,
            };
            if c.value < 0 || c.value as usize >= number {
                return Err(bad(format!(
                    "must combine into an earlier S surface{}",
                    earlier(number)
                )));
            }
            let ci = c.value as usize;
            let into = raws[ci - 1].surface.combine;
            if into != 0 {
                return Err(bad(format!(
                    "surface {ci} is itself combined into surface {into} (no chains: combine into {into})"
                )));
            }
            raws[k].surface.combine = ci;
        }
    }
    for r in &raws {
        let s = &r.surface;
        if !s.obstruction {
            check_name(&s.name, loc(s.line, r.name_column))?;
        }
    }
    let enclosure = encl.value != 0;
    if enclosure && n_rad == 0 {
        return Err(ImportError::EnclosureWithoutSurfaces { at: at_of(&encl) });
    }
    let vs2 = Vs2 {
        title,
        enclosure,
        vertices,
        surfaces: raws.into_iter().map(|r| r.surface).collect(),
    };
    // Subsurface geometry is checked here so that every refusal comes from the reader.
    split_bases(&vs2, file)?;
    Ok(vs2)
}

/// The surfaces before surface `number`, for messages.
fn earlier(number: usize) -> String {
    match number {
        0 | 1 => ": there is none before surface 1".into(),
        2 => ", 1".into(),
        n => format!(", 1 to {}", n - 1),
    }
}

/// What a penumbra name may not hold (formats/scene.md S-NAME): checked on View2D's
/// names before conversion.
fn check_name(name: &str, at: Location) -> Result<(), ImportError> {
    let why = if name.len() > scene::MAX_NAME_BYTES - 12 {
        // Room for the `@N` or `~N` suffixes within the scene format's 256 bytes.
        Some("longer than 244 bytes")
    } else if name.contains(['=', '#']) {
        Some("'=' and '#' cannot be in a penumbra surface name")
    } else if name.chars().any(char::is_control) {
        Some("control characters cannot be in a surface name")
    } else {
        None
    };
    match why {
        Some(why) => Err(ImportError::BadName {
            at,
            text: quote(name),
            why,
        }),
        None => Ok(()),
    }
}

/// The pieces of every base surface that its subsurfaces leave: for each `S` surface,
/// its segments in order along it (one when it has no subsurface).
fn split_bases(
    vs2: &Vs2,
    file: &str,
) -> Result<Vec<Vec<(crate::DVec2, crate::DVec2)>>, ImportError> {
    let mut pieces = Vec::new();
    // Subsurfaces by base, in one pass: scanning all surfaces for each base would be
    // quadratic (6 minutes for 200 000 surfaces).
    let mut subs_of: Vec<Vec<&Vs2Surface>> = vec![Vec::new(); vs2.surfaces.len() + 1];
    for t in vs2.surfaces.iter().filter(|t| t.base != 0) {
        if let Some(v) = subs_of.get_mut(t.base) {
            v.push(t);
        }
    }
    for s in vs2.surfaces.iter().filter(|s| !s.obstruction) {
        let subs = subs_of.get(s.number).cloned().unwrap_or_default();
        let at = |t: &Vs2Surface| Location {
            file: file.to_string(),
            line: t.line,
            column: t.column,
        };
        let d = s.v2 - s.v1;
        let len2 = d.length_squared();
        // Tolerances relative to the base: View2D's files give coordinates to a few
        // decimals, so a subsurface is "on" its base up to rounding, not exactly.
        let tol = 1e-9;
        let mut spans: Vec<(f64, f64, &Vs2Surface)> = Vec::new();
        for t in &subs {
            let err = |why| ImportError::Subsurface {
                at: at(t),
                n: t.number,
                base: s.number,
                why,
            };
            let off = |p: crate::DVec2| crate::geometry::cross(d, p - s.v1).abs() / len2;
            if off(t.v1) > tol || off(t.v2) > tol {
                return Err(err("it does not lie on the line of its base"));
            }
            let (a, b) = ((t.v1 - s.v1).dot(d) / len2, (t.v2 - s.v1).dot(d) / len2);
            if b <= a {
                return Err(err(
                    "it runs the other way from its base (its front faces the base's back)",
                ));
            }
            if a < -tol || b > 1.0 + tol {
                return Err(err("it reaches beyond the ends of its base"));
            }
            spans.push((a, b, t));
        }
        spans.sort_by(|x, y| x.0.total_cmp(&y.0));
        let mut out = Vec::new();
        let (mut from, mut from_t) = (s.v1, 0.0f64);
        for (a, b, t) in &spans {
            if *a < from_t - tol {
                return Err(ImportError::Subsurface {
                    at: at(t),
                    n: t.number,
                    base: s.number,
                    why: "it overlaps another subsurface of the same base",
                });
            }
            if a - from_t > tol {
                out.push((from, t.v1));
            }
            from = t.v2;
            from_t = *b;
        }
        if 1.0 - from_t > tol {
            out.push((from, s.v2));
        }
        if out.is_empty() {
            if let Some((_, _, t)) = spans.last() {
                return Err(ImportError::Subsurface {
                    at: at(t),
                    n: t.number,
                    base: s.number,
                    why: "the subsurfaces cover their base entirely (nothing of the base is left)",
                });
            }
        }
        pieces.push(out);
    }
    Ok(pieces)
}

/// The view2D emissivity after View2D's clamp.
pub fn clamp_emissivity(e: f64) -> f64 {
    // View2D compares in single precision against 0.99901 and 0.00099.
    if e > 0.99901 {
        EMISSIVITY_MAX
    } else if e < 0.00099 {
        EMISSIVITY_MIN
    } else {
        e
    }
}

/// The version 2 scene text of a View2D file (see the module docs for the mapping).
pub fn to_scene_text(vs2: &Vs2, file: &str) -> Result<String, ImportError> {
    let pieces = split_bases(vs2, file)?;
    let radiating: Vec<&Vs2Surface> = vs2.surfaces.iter().filter(|s| !s.obstruction).collect();
    // Penumbra names, unique: a repeat gets `@N`.
    let mut taken = std::collections::HashSet::new();
    let mut names = Vec::with_capacity(radiating.len());
    let mut notes = Vec::new();
    for s in &radiating {
        let name = if taken.contains(&s.name) {
            let renamed = format!("{}@{}", s.name, s.number);
            notes.push(format!(
                "surface {}: name '{}' repeats an earlier one: renamed '{renamed}'",
                s.number, s.name
            ));
            renamed
        } else {
            s.name.clone()
        };
        if !taken.insert(name.clone()) {
            return Err(ImportError::BadName {
                at: Location {
                    file: file.to_string(),
                    line: s.line,
                    column: 1,
                },
                text: quote(&name),
                why: "a repeated name renamed with its surface number is still taken: rename a surface",
            });
        }
        names.push(name);
    }
    let mut piece_names: Vec<Vec<String>> = Vec::new();
    for (k, p) in pieces.iter().enumerate() {
        let mut v = Vec::new();
        for j in 1..p.len() {
            let name = format!("{}~{}", names[k], j + 1);
            if !taken.insert(name.clone()) {
                return Err(ImportError::BadName {
                    at: Location {
                        file: file.to_string(),
                        line: radiating[k].line,
                        column: 1,
                    },
                    text: quote(&name),
                    why: "the name for a piece of this split base is taken by another surface: rename it",
                });
            }
            v.push(name);
        }
        piece_names.push(v);
    }
    let mut s = String::new();
    s.push_str(scene::VERSION_LINE);
    s.push('\n');
    s.push_str("# Converted from a View2D (.vs2) file by `penumbra import`.\n");
    if !vs2.title.is_empty() {
        // Control characters escaped (a comment may not hold a CR), cut to stay far
        // below the scene format's line cap.
        let title: String = vs2
            .title
            .chars()
            .flat_map(|c| {
                let esc: Vec<char> = if c.is_control() {
                    c.escape_unicode().collect()
                } else {
                    vec![c]
                };
                esc
            })
            .take(200)
            .collect();
        let _ = writeln!(s, "# title: {title}");
    }
    let n_rad = radiating.len();
    let _ = writeln!(
        s,
        "# {} vertices; {n_rad} radiating surfaces (S), {} obstructions (O); encl = {}.",
        vs2.vertices.len(),
        vs2.surfaces.len() - n_rad,
        u8::from(vs2.enclosure)
    );
    s.push_str(
        "# S records are surfaces (name=, emissivity= clamped to [0.001, 0.999] as View2D does,\n",
    );
    s.push_str(
        "# combine= for cmb); O records are opaque occluders; each line ends with its record.\n",
    );
    if pieces.iter().any(|p| p.len() > 1) || radiating.iter().any(|r| r.base != 0) {
        s.push_str(
            "# A base with subsurfaces (bas) is split around them: its other pieces are named\n",
        );
        s.push_str("# BASE~2, BASE~3, ... and combined into it, so its view factors exclude the subsurfaces.\n");
    }
    if radiating.iter().any(|r| r.obs != 0) {
        s.push_str("# obs is not needed: every penumbra surface occludes the others.\n");
    }
    for r in &radiating {
        let c = clamp_emissivity(r.emissivity);
        if c != r.emissivity {
            notes.push(format!(
                "surface {}: emissivity {:?} clamped to {c:?}",
                r.number, r.emissivity
            ));
        }
    }
    // An O record on exactly the segment of an S record (View2D's way of giving a
    // surface's obstruction, `obs`) is dropped: the surface already occludes, and a
    // second segment on it would hide the surface's own front (both are at the same
    // place on every line through them).
    let key = |a: crate::DVec2, b: crate::DVec2| {
        let (p, q) = (
            (a.x.to_bits(), a.y.to_bits()),
            (b.x.to_bits(), b.y.to_bits()),
        );
        if p <= q {
            (p, q)
        } else {
            (q, p)
        }
    };
    let mut on_surface = std::collections::HashMap::new();
    for r in &radiating {
        on_surface.entry(key(r.v1, r.v2)).or_insert(r.number);
    }
    let mut dropped = std::collections::HashSet::new();
    for o in vs2.surfaces.iter().filter(|s| s.obstruction) {
        if let Some(n) = on_surface.get(&key(o.v1, o.v2)) {
            notes.push(format!(
                "O {} dropped: it is the segment of S {n}, which occludes already",
                o.number
            ));
            dropped.insert(o.number);
        }
    }
    for n in &notes {
        let _ = writeln!(s, "# note: {n}");
    }
    if vs2.enclosure {
        s.push_str("enclosure=1\n");
    }
    let num = |x: f64| format!("{x:?}");
    for (k, r) in radiating.iter().enumerate() {
        let e = clamp_emissivity(r.emissivity);
        // A surface combined into a base whose first piece keeps the base's name: the
        // name stays valid. Pieces combine into the base, or into its own target (no
        // chains).
        let combine = match r.combine {
            0 => None,
            c => match names.get(c - 1) {
                Some(n) if c < r.number => Some(n.clone()),
                // Only a hand-made `Vs2` gets here: `parse_vs2` checked the reference.
                _ => {
                    return Err(ImportError::BadReference {
                        at: Location {
                            file: file.to_string(),
                            line: r.line,
                            column: r.column,
                        },
                        field: "cmb",
                        n: c as i64,
                        why: "not an earlier S surface".into(),
                    })
                }
            },
        };
        for (j, (a, b)) in pieces[k].iter().enumerate() {
            let name = if j == 0 {
                &names[k]
            } else {
                &piece_names[k][j - 1]
            };
            let _ = write!(
                s,
                "{} {} {} {} name={name} emissivity={}",
                num(a.x),
                num(a.y),
                num(b.x),
                num(b.y),
                num(e)
            );
            let target = if j == 0 {
                combine.clone()
            } else {
                Some(combine.clone().unwrap_or_else(|| names[k].clone()))
            };
            if let Some(t) = target {
                let _ = write!(s, " combine={t}");
            }
            if pieces[k].len() > 1 {
                let _ = writeln!(
                    s,
                    "  # S {} (piece {} of {})",
                    r.number,
                    j + 1,
                    pieces[k].len()
                );
            } else {
                let _ = writeln!(s, "  # S {}", r.number);
            }
        }
    }
    for o in vs2
        .surfaces
        .iter()
        .filter(|s| s.obstruction && !dropped.contains(&s.number))
    {
        let _ = writeln!(
            s,
            "{} {} {} {}  # O {}",
            num(o.v1.x),
            num(o.v1.y),
            num(o.v2.x),
            num(o.v2.y),
            o.number
        );
    }
    Ok(s)
}

/// Convert View2D bytes to scene text, and check that the scene reader accepts it.
pub fn convert(bytes: &[u8], file: &str) -> Result<(String, Scene), ImportError> {
    let vs2 = parse_vs2(bytes, file)?;
    let text = to_scene_text(&vs2, file)?;
    let scene = scene::parse(text.as_bytes(), file)?;
    Ok((text, scene))
}

/// Read a whole input file (refusing directories and files beyond the scene cap).
fn read_input(path: &Path) -> crate::Result<Vec<u8>> {
    let file = std::fs::File::open(path).map_err(|e| crate::Error::io(path, e))?;
    let meta = file.metadata().map_err(|e| crate::Error::io(path, e))?;
    if meta.is_dir() {
        return Err(crate::Error::io(
            path,
            std::io::Error::new(
                std::io::ErrorKind::InvalidInput,
                "is a directory, not an input file",
            ),
        ));
    }
    let limit = scene::MAX_FILE_BYTES;
    if meta.len() > limit {
        return Err(ImportError::FileTooLarge {
            at: Location {
                file: path.display().to_string(),
                line: 1,
                column: 1,
            },
            size: meta.len(),
            limit,
        }
        .into());
    }
    let mut bytes = Vec::with_capacity(usize::try_from(meta.len()).unwrap_or(0));
    file.take(limit.saturating_add(1))
        .read_to_end(&mut bytes)
        .map_err(|e| crate::Error::io(path, e))?;
    Ok(bytes)
}

/// Read a View2D file and convert it: the scene text and the scene it parses to.
pub fn convert_file(path: &Path) -> crate::Result<(String, Scene)> {
    let bytes = read_input(path)?;
    Ok(convert(&bytes, &path.display().to_string())?)
}

/// `true` if `a` and `b` name the same existing file (through links too).
fn same_file(a: &Path, b: &Path) -> bool {
    match (std::fs::canonicalize(a), std::fs::canonicalize(b)) {
        (Ok(x), Ok(y)) if x == y => return true,
        _ => {}
    }
    #[cfg(unix)]
    {
        use std::os::unix::fs::MetadataExt;
        if let (Ok(x), Ok(y)) = (std::fs::metadata(a), std::fs::metadata(b)) {
            return x.dev() == y.dev() && x.ino() == y.ino();
        }
    }
    false
}

/// Convert the View2D file `input` and write the scene text to `output`, atomically
/// (a reader of `output` sees the old file or the new one, never a part). Refuses an
/// `output` that is the input file itself. Returns the scene.
pub fn import_to(input: &Path, output: &Path) -> crate::Result<Scene> {
    if same_file(input, output) {
        return Err(ImportError::OutputIsInput(output.to_path_buf()).into());
    }
    let (text, scene) = convert_file(input)?;
    crate::cache::write_bytes_atomic(output, text.as_bytes())?;
    Ok(scene)
}

/// `true` if the bytes look like a View2D file rather than a scene: the first word of
/// the first line that is neither blank nor a `#` comment starts with a letter, `!` or
/// `/`, and holds no `=` (a scene's directive line, `enclosure=1`, does).
pub fn looks_like_vs2(bytes: &[u8]) -> bool {
    let body = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    for line in body.split(|&b| b == b'\n') {
        let line = String::from_utf8_lossy(line);
        let Some(first) = line.split([' ', '\t', '\r']).find(|w| !w.is_empty()) else {
            continue;
        };
        if first.starts_with('#') {
            continue;
        }
        let c = first.chars().next().unwrap_or(' ');
        return (c.is_ascii_alphabetic() || c == '!' || c == '/') && !first.contains('=');
    }
    false
}

/// Load a scene from a `.scene` file or a View2D `.vs2` file: by extension (`vs2` or
/// `scene`, any case), else by content ([`looks_like_vs2`]). A View2D file's scene is
/// the one its converted text parses to (its hash is that text's), so loading the
/// `.vs2` or the output of `penumbra import` gives the same scene.
pub fn load_any(path: &Path) -> crate::Result<Scene> {
    let ext = path
        .extension()
        .map(|e| e.to_string_lossy().to_ascii_lowercase());
    match ext.as_deref() {
        Some("vs2") => Ok(convert_file(path)?.1),
        Some("scene") => scene::load(path),
        _ => {
            let bytes = read_input(path)?;
            let name = path.display().to_string();
            if looks_like_vs2(&bytes) {
                Ok(convert(&bytes, &name)?.1)
            } else {
                Ok(scene::parse(&bytes, &name)?)
            }
        }
    }
}
