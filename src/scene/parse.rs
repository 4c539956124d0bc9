//! The scene reader (formats/scene.md): the lines of a file, each a segment, a
//! directive, a comment or blank, checked in the spec's order (S-ORDER).

use super::error::{quote, SceneError};
use super::keys::{directive, surface_keys, Directive, EmissionField, SurfaceKeys};
use super::lines::{self, Lines, Location, TextLine, MAX_FILE_BYTES, MAX_LINE_BYTES};
use super::model::{
    Scene, SceneSegment, SegmentFault, Surface, IN_MEMORY, MAX_ABS_COORDINATE, MAX_SEGMENTS,
};
use super::number::{ends_field, hint_for, scan_number};
use super::thermal::{Condition, Thermal};
use super::write::scene_text;
use crate::geometry::Segment;
use std::collections::HashMap;

/// What line 1 starts with when it marks the format version (S-VERSION).
pub(crate) const VERSION_PREFIX: &str = "#penumbra-scene";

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

const FIELD_NAMES: [&str; 5] = ["x0", "y0", "x1", "y1", "t"];

/// Parse scene bytes; `file` names the source in error messages.
pub fn parse(bytes: &[u8], file: &str) -> Result<Scene, SceneError> {
    parse_with_limits(bytes, file, &Limits::DEFAULT)
}

impl Scene {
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
}

/// A surface line as read, before names and `combine=` are resolved.
struct PendingSurface {
    line: usize,
    combine: Option<(String, usize)>,
    emission_field: Option<EmissionField>,
    /// Column of the first key field (or of `name=`), for S-THERMAL's message.
    name_column: usize,
    /// Where the `T=` or `q=` field is.
    condition_at: Option<Location>,
}

/// What the lines read so far hold.
#[derive(Default)]
struct Reader {
    segments: Vec<SceneSegment>,
    surfaces: Vec<Surface>,
    pending: Vec<PendingSurface>,
    /// Name -> (index in `surfaces`, line), for S-NAME and `combine=`.
    names: HashMap<String, (usize, usize)>,
    /// The `enclosure=` value and its line.
    enclosure: Option<(bool, usize)>,
    /// `T=` / `q=` per surface and the `surroundings=` value (S-THERMAL).
    thermal: Thermal,
    /// The line of the `surroundings=` directive.
    surroundings_line: Option<usize>,
}

impl Reader {
    fn enclosure(&mut self, at: Location, value: bool) -> Result<(), SceneError> {
        if let Some((_, first_line)) = self.enclosure {
            return Err(SceneError::DuplicateEnclosure { at, first_line });
        }
        self.enclosure = Some((value, at.line));
        Ok(())
    }

    /// A directive line: `enclosure=`, `surroundings=` (S-SURROUNDINGS), or both.
    fn directive(&mut self, file: &str, line: usize, d: Directive) -> Result<(), SceneError> {
        if let Some((value, column)) = d.enclosure {
            self.enclosure(Location::new(file, line, column), value)?;
        }
        if let Some((t, column)) = d.surroundings {
            if let Some(first_line) = self.surroundings_line {
                return Err(SceneError::DuplicateSurroundings {
                    at: Location::new(file, line, column),
                    first_line,
                });
            }
            self.surroundings_line = Some(line);
            self.thermal.surroundings = Some(t);
        }
        Ok(())
    }

    fn segment(
        &mut self,
        line: &TextLine,
        segment: SceneSegment,
        keys: Option<SurfaceKeys>,
        limits: &Limits,
    ) -> Result<(), SceneError> {
        if self.segments.len() >= limits.max_segments {
            return Err(SceneError::TooManySegments {
                at: line.at(0),
                limit: limits.max_segments,
            });
        }
        if let Some(k) = keys {
            let index = self.surfaces.len();
            let name = k.name.unwrap_or_else(|| Surface::default_name(index + 1));
            if let Some(&(_, first_line)) = self.names.get(&name) {
                return Err(SceneError::DuplicateName {
                    at: Location::new(line.file, line.number, k.name_column),
                    name,
                    first_line,
                });
            }
            self.names.insert(name.clone(), (index, line.number));
            self.surfaces.push(Surface {
                segment: self.segments.len(),
                name,
                emission: k.emission,
                reflectance: k.reflectance,
                combine: None,
            });
            self.thermal
                .conditions
                .push(k.condition.as_ref().map(|c| c.0));
            self.pending.push(PendingSurface {
                line: line.number,
                combine: k.combine,
                emission_field: k.emission_field,
                name_column: k.name_column,
                condition_at: k.condition.map(|c| c.1),
            });
        }
        self.segments.push(segment);
        Ok(())
    }

    /// `combine=` is resolved once every name is known, so that a reference to a later
    /// surface is told apart from a misspelt one.
    fn resolve_combines(&mut self, file: &str) -> Result<(), SceneError> {
        for (index, p) in self.pending.iter().enumerate() {
            let Some((target, column)) = &p.combine else {
                continue;
            };
            let here = || Location::new(file, p.line, *column);
            let Some(&(k, line)) = self.names.get(target) else {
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
            if let Some(into) = self.surfaces.get(k).and_then(|s| s.combine) {
                return Err(SceneError::CombineChain {
                    at: here(),
                    name: target.clone(),
                    into: self
                        .surfaces
                        .get(into)
                        .map(|s| s.name.clone())
                        .unwrap_or_default(),
                });
            }
            if let Some(s) = self.surfaces.get_mut(index) {
                s.combine = Some(k);
            }
        }
        Ok(())
    }

    /// S-FLUX for combined surfaces: the summed flux of a surface and those combined
    /// into it, added in file order, is refused at the member that makes it overflow.
    fn check_group_flux(&self) -> Result<(), SceneError> {
        let mut flux = vec![0.0f64; self.surfaces.len()];
        for (i, (s, p)) in self.surfaces.iter().zip(&self.pending).enumerate() {
            let root = s.combine.unwrap_or(i);
            let length = self.segments.get(s.segment).map_or(0.0, |x| x.seg.length());
            let Some(sum) = flux.get_mut(root) else {
                continue;
            };
            *sum += s.emission * length;
            if let (false, Some(f)) = (sum.is_finite(), &p.emission_field) {
                let name = self.surfaces.get(root).map_or("", |r| r.name.as_str());
                return Err(flux_overflow(
                    f,
                    length,
                    format!(", summed with the other surfaces of '{}',", quote(name)),
                ));
            }
        }
        Ok(())
    }

    /// S-THERMAL, once `combine=` is resolved: in a file that gives any surface a
    /// condition, every surface has one, its own or its union's, and a member of a
    /// union gives none but its union's.
    fn check_thermal(&mut self, file: &str) -> Result<(), SceneError> {
        if !self.thermal.has_conditions() {
            self.thermal.conditions.clear();
            return Ok(());
        }
        for (i, (s, p)) in self.surfaces.iter().zip(&self.pending).enumerate() {
            let own: Option<Condition> = self.thermal.condition(i);
            let Some(root) = s.combine else {
                if own.is_none() {
                    return Err(SceneError::MissingCondition {
                        at: Location::new(file, p.line, p.name_column),
                        name: s.name.clone(),
                    });
                }
                continue;
            };
            let (Some(mine), Some(at)) = (own, &p.condition_at) else {
                continue;
            };
            // The surface combined into comes first in the file, so it has a condition:
            // without one it was refused above.
            let into = self.surfaces.get(root).map_or("", |r| r.name.as_str());
            let why = match self.thermal.condition(root) {
                Some(theirs) if theirs != mine => format!(
                    "and gives {}={:?}, but '{into}' has {}={:?}: a union has one condition",
                    mine.key(),
                    mine.value(),
                    theirs.key(),
                    theirs.value()
                ),
                _ => continue,
            };
            return Err(SceneError::CombinedCondition {
                at: at.clone(),
                name: s.name.clone(),
                into: into.to_string(),
                why,
            });
        }
        Ok(())
    }

    fn finish(mut self, bytes: &[u8], file: &str) -> Result<Scene, SceneError> {
        if self.segments.is_empty() {
            return Err(SceneError::Empty {
                at: Location::new(file, 1, 1),
            });
        }
        self.resolve_combines(file)?;
        self.check_group_flux()?;
        let enclosure = match self.enclosure {
            Some((true, line)) if self.surfaces.is_empty() => {
                return Err(SceneError::EnclosureWithoutSurfaces {
                    at: Location::new(file, line, 1),
                });
            }
            Some((value, _)) => value,
            None => false,
        };
        self.check_thermal(file)?;
        Ok(Scene {
            segments: self.segments,
            surfaces: self.surfaces,
            enclosure,
            thermal: self.thermal,
            hash: *blake3::hash(bytes).as_bytes(),
        })
    }
}

/// [`parse`] with caps other than the spec's (for tests of the caps).
pub fn parse_with_limits(bytes: &[u8], file: &str, limits: &Limits) -> Result<Scene, SceneError> {
    lines::check_size(bytes.len() as u64, limits.max_file_bytes, file)?;
    let start = lines::text_start(bytes);
    // S-UTF8 comes before any rule of a line, wherever the bad byte is.
    lines::check_utf8(bytes, start, file)?;
    let mut reader = Reader::default();
    let mut version = 1u32;
    let mut explicit_version = false;
    for line in Lines::new(bytes, start, file) {
        let line = line?;
        // A file with CR-only line endings is one huge line: say why.
        line.check_length(limits.max_line_bytes)
            .map_err(|too_long| line.check_carriage_return().err().unwrap_or(too_long))?;
        if line.number == 1 {
            if let Some(v) = version_of(&line)? {
                version = v;
                explicit_version = true;
            }
        }
        line.check_carriage_return()?;
        let ctx = LineContext {
            line,
            version,
            explicit_version,
        };
        match parse_line(&ctx)? {
            Line::Blank => {}
            Line::Directive(d) => reader.directive(file, line.number, d)?,
            Line::Segment(segment, keys) => reader.segment(&line, segment, keys, limits)?,
        }
    }
    reader.finish(bytes, file)
}

/// S-VERSION: the version that line 1 declares, if it is a version line.
fn version_of(line: &TextLine) -> Result<Option<u32>, SceneError> {
    let text = line.text;
    let Some(after) = text.strip_prefix(VERSION_PREFIX) else {
        return Ok(None);
    };
    // `#penumbra-scenery` is a comment like any other; only the prefix followed by a
    // blank (or nothing) is a version line.
    if !(after.is_empty() || after.starts_with([' ', '\t'])) {
        return Ok(None);
    }
    let token_start = text.len() - after.trim_start_matches([' ', '\t']).len();
    let token = text
        .get(token_start..)
        .unwrap_or_default()
        .trim_end_matches([' ', '\t']);
    match token {
        "1" => Ok(Some(1)),
        "2" => Ok(Some(2)),
        _ => Err(SceneError::Version {
            at: line.at(token_start),
            text: quote(token),
        }),
    }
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
// One value at a time, line by line: boxing the surface keys would buy nothing.
#[allow(clippy::large_enum_variant)]
pub(super) enum Line {
    Blank,
    /// A segment, with its surface keys if it is a surface.
    Segment(SceneSegment, Option<SurfaceKeys>),
    /// A directive line (`enclosure=`, `surroundings=`).
    Directive(Directive),
}

/// A line with what the lines before it said about the file.
pub(super) struct LineContext<'a> {
    pub(super) line: TextLine<'a>,
    /// The format version (1 unless line 1 says otherwise).
    version: u32,
    /// Line 1 is a version line.
    explicit_version: bool,
}

impl LineContext<'_> {
    pub(super) fn at(&self, byte: usize) -> Location {
        self.line.at(byte)
    }
}

/// The fields of a line as one scan splits them: the first six (a sixth is enough to
/// know that the count is wrong), how many there are before any `key=value` field, and
/// the byte where the `key=value` fields start.
struct SplitLine {
    fields: [Field; 6],
    count: usize,
    keys_start: Option<usize>,
}

/// One pass splits the fields, reads their numbers and stops at a comment (lone CRs
/// were refused for the whole line before). The scan of numbers stops at the first
/// field holding `=`: the rest of the line is key=value fields.
fn split_line(line: &str) -> SplitLine {
    let mut split = SplitLine {
        fields: [Field::default(); 6],
        count: 0,
        keys_start: None,
    };
    let bytes = line.as_bytes();
    let mut i = 0usize;
    loop {
        match bytes.get(i) {
            None => break,
            Some(b' ' | b'\t') => i += 1,
            Some(b'#') => break,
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
                            split.keys_start = Some(start);
                            break;
                        }
                        None
                    }
                };
                if let Some(f) = split.fields.get_mut(split.count) {
                    *f = Field {
                        start,
                        end: i,
                        value,
                    };
                }
                split.count += 1;
            }
        }
    }
    split
}

/// S-VERSION: a `key=value` field (at byte `k`, after `count` fields) in a version 1
/// file.
fn needs_version_2(ctx: &LineContext, k: usize, count: usize) -> SceneError {
    let line = ctx.line.text;
    let bytes = line.as_bytes();
    let end = k + bytes
        .get(k..)
        .unwrap_or_default()
        .iter()
        .position(|&b| ends_field(Some(&b)))
        .unwrap_or(bytes.len() - k);
    SceneError::NeedsVersion2 {
        at: ctx.at(k),
        field: count + 1,
        text: quote(line.get(k..end).unwrap_or_default()),
        found: if ctx.explicit_version {
            " (line 1 says version 1)"
        } else {
            ""
        },
    }
}

/// S-COUNT: a segment line with a number count other than 4 or 5.
fn wrong_count(ctx: &LineContext, split: &SplitLine) -> SceneError {
    let count = split.count;
    let (column_byte, found) = if count < 4 {
        (
            split.fields.get(count.wrapping_sub(1)).map_or(0, |f| f.end),
            count.to_string(),
        )
    } else {
        (
            split.fields.get(5).map_or(0, |f| f.start),
            "6 or more".to_string(),
        )
    };
    let loc = ctx.at(column_byte);
    let what = if split.keys_start.is_some() {
        format!(
            "expected 4 or 5 numbers (x0 y0 x1 y1 [t]) before the key=value fields, found {found}"
        )
    } else {
        format!("expected 4 or 5 fields (x0 y0 x1 y1 [t]), found {found}")
    };
    SceneError::Syntax {
        file: loc.file,
        line: loc.line,
        column: loc.column,
        what,
    }
}

/// Field `k` (0-based) of a segment line as a value: a number of the grammar, finite,
/// within its range (S-NUM, S-OVERFLOW, S-COORD, S-T).
fn field_value(ctx: &LineContext, k: usize, f: &Field) -> Result<f64, SceneError> {
    let raw = ctx.line.text.get(f.start..f.end).unwrap_or_default();
    let at = ctx.at(f.start);
    let name = FIELD_NAMES.get(k).copied().unwrap_or("?");
    let field = k + 1;
    let Some(x) = f.value else {
        return Err(SceneError::NotANumber {
            at,
            field,
            name,
            text: quote(raw),
            hint: hint_for(raw),
        });
    };
    if x.is_infinite() {
        return Err(SceneError::Overflow {
            at,
            field,
            name,
            text: quote(raw),
        });
    }
    if k < 4 {
        if x.abs() > MAX_ABS_COORDINATE {
            return Err(SceneError::CoordinateTooLarge {
                at,
                field,
                name,
                text: quote(raw),
            });
        }
    } else if !(0.0..=1.0).contains(&x) {
        return Err(SceneError::Transmittance {
            at,
            text: quote(raw),
        });
    }
    Ok(x)
}

/// The segment of a line whose 4 or 5 number fields were checked one by one: of the
/// segment's own rule only the length can still fail (S-ZERO).
fn segment_of(ctx: &LineContext, split: &SplitLine) -> Result<SceneSegment, SceneError> {
    let mut v = [0.0f64; 5];
    for (k, (f, slot)) in split
        .fields
        .iter()
        .zip(v.iter_mut())
        .take(split.count)
        .enumerate()
    {
        *slot = field_value(ctx, k, f)?;
    }
    let [x0, y0, x1, y1, t] = v;
    let seg = Segment::from_coords(x0, y0, x1, y1);
    // -0 and +0 mean the same opacity; one value keeps comparisons and output simple.
    let t = if t == 0.0 { 0.0 } else { t };
    let segment = SceneSegment { seg, t };
    if let Err(fault) = segment.check() {
        let at = ctx.at(split.fields[0].start);
        return Err(match fault {
            SegmentFault::ZeroLength => SceneError::ZeroLength {
                at,
                x: format!("{x0:?}"),
                y: format!("{y0:?}"),
            },
            other => SceneError::Syntax {
                file: at.file,
                line: at.line,
                column: at.column,
                what: other.to_string(),
            },
        });
    }
    Ok(segment)
}

/// One line without its ending. Field errors wait until the whole line is split,
/// because a wrong field count is reported first (S-ORDER).
pub(super) fn parse_line(ctx: &LineContext) -> Result<Line, SceneError> {
    let split = split_line(ctx.line.text);
    if let Some(k) = split.keys_start {
        if ctx.version < 2 {
            return Err(needs_version_2(ctx, k, split.count));
        }
        if split.count == 0 {
            return Ok(Line::Directive(directive(&ctx.line, k)?));
        }
    }
    match split.count {
        0 => return Ok(Line::Blank),
        4 | 5 => {}
        _ => return Err(wrong_count(ctx, &split)),
    }
    let segment = segment_of(ctx, &split)?;
    let keys = match split.keys_start {
        None => None,
        Some(k) => {
            let keys = surface_keys(&ctx.line, k, split.count)?;
            if segment.t != 0.0 {
                let f = split.fields[4];
                return Err(SceneError::TransmittingSurface {
                    at: ctx.at(f.start),
                    text: quote(ctx.line.text.get(f.start..f.end).unwrap_or_default()),
                });
            }
            // S-FLUX: the surface's own flux, emission × length, is finite.
            let length = segment.seg.length();
            if let (false, Some(f)) = ((keys.emission * length).is_finite(), &keys.emission_field) {
                return Err(flux_overflow(f, length, String::new()));
            }
            Some(keys)
        }
    };
    Ok(Line::Segment(segment, keys))
}

/// S-FLUX's error at the `emission=` field `f` of a surface of length `length`.
fn flux_overflow(f: &EmissionField, length: f64, group: String) -> SceneError {
    SceneError::FluxOverflow {
        at: f.at.clone(),
        field: f.field,
        text: f.text.clone(),
        length,
        group,
    }
}
