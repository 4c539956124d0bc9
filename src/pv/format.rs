//! The array file (`formats/pv.md`): JSON, read with serde_json into the raw shape of
//! the file, then checked rule by rule into a [`PvArray`]. serde_json locates syntax,
//! type, unknown and missing fields itself; for the rules it cannot see (ranges, one of
//! two keys, geometry) a small scan of the text records where each value starts, by its
//! path (`rows.overrides[1].height`), so that every refusal names its line and column.

use super::model::{
    azimuth_misalignment, Albedo, Extent, Ground, Modules, Mounting, Profile, PvArray, Reflections,
    Row, Sky, TorqueTube,
};
use crate::geometry::DVec2;
use crate::scene::Location;
use serde::Deserialize;
use std::collections::HashMap;

/// Largest array file accepted, bytes.
pub(crate) const MAX_ARRAY_FILE_BYTES: u64 = 1 << 20;
/// Most rows an array may have.
pub const MAX_ROWS: u64 = 10_000;
/// Largest length or coordinate, m.
pub const MAX_LENGTH: f64 = 1e6;
/// Most cells on a face.
pub const MAX_CELLS: u64 = 1000;
/// Most far cells on each side.
pub const MAX_FAR_CELLS: u64 = 60;
/// Most sides of a torque tube.
pub const MAX_TUBE_SIDES: u64 = 64;
/// The format version this reader reads.
pub(crate) const FORMAT_VERSION: u64 = 1;

/// A refused array file: where, and why. Display is `FILE:LINE:COLUMN: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{at}: {message}")]
pub struct ArrayFileError {
    /// Where.
    pub at: Location,
    /// Why, and what to write instead.
    pub message: String,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    penumbra_pv: u64,
    rows: RawRows,
    mounting: RawMounting,
    #[serde(default)]
    ground: Option<RawGround>,
    #[serde(default)]
    modules: Option<RawModules>,
    #[serde(default)]
    torque_tube: Option<RawTube>,
    #[serde(default)]
    sky: Option<RawSky>,
    #[serde(default)]
    reflections: Option<RawReflections>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawRows {
    count: u64,
    width: f64,
    height: f64,
    #[serde(default)]
    pitch: Option<f64>,
    #[serde(default)]
    gcr: Option<f64>,
    #[serde(default)]
    first_x: Option<f64>,
    #[serde(default)]
    axis_azimuth: Option<f64>,
    #[serde(default)]
    cells_front: Option<u64>,
    #[serde(default)]
    cells_back: Option<u64>,
    #[serde(default)]
    overrides: Vec<RawOverride>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOverride {
    row: u64,
    #[serde(default)]
    x: Option<f64>,
    #[serde(default)]
    height: Option<f64>,
    #[serde(default)]
    width: Option<f64>,
    #[serde(default)]
    cells_front: Option<u64>,
    #[serde(default)]
    cells_back: Option<u64>,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawMounting {
    Fixed { tilt: f64, surface_azimuth: f64 },
    Tracker {},
}

#[derive(Deserialize, Default)]
#[serde(deny_unknown_fields)]
struct RawGround {
    #[serde(default)]
    profile: Option<RawProfile>,
    #[serde(default)]
    extent: Option<RawExtent>,
    #[serde(default)]
    albedo: Option<RawAlbedo>,
    #[serde(default)]
    far_cells: Option<u64>,
    #[serde(default)]
    far_first: Option<f64>,
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawProfile {
    Flat {},
    Slope { degrees: f64 },
    Polyline { points: Vec<[f64; 2]> },
}

#[derive(Deserialize)]
#[serde(tag = "type", rename_all = "snake_case", deny_unknown_fields)]
enum RawExtent {
    Infinite {},
    Truncated { from: f64, to: f64 },
}

#[derive(Deserialize)]
#[serde(untagged)]
enum RawAlbedo {
    Uniform(f64),
    Pieces(Vec<RawAlbedoPiece>),
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAlbedoPiece {
    #[serde(default)]
    to: Option<f64>,
    albedo: f64,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawModules {
    #[serde(default)]
    reflectance_front: Option<f64>,
    #[serde(default)]
    reflectance_back: Option<f64>,
    #[serde(default)]
    transmittance: Option<f64>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawTube {
    radius: f64,
    offset: f64,
    #[serde(default)]
    sides: Option<u64>,
}

#[derive(Deserialize)]
#[serde(tag = "model", rename_all = "snake_case", deny_unknown_fields)]
enum RawSky {
    Isotropic {},
    Perez {
        #[serde(default)]
        horizon_band: Option<f64>,
        #[serde(default)]
        shade_front_horizon: Option<bool>,
    },
}

#[derive(Deserialize)]
#[serde(rename_all = "snake_case")]
enum RawReflections {
    Multi,
    Single,
}

/// Where each value of a JSON text starts, by path.
struct Positions {
    at: HashMap<String, (usize, usize)>,
}

impl Positions {
    /// Scan `text` (already valid JSON: serde_json read it) for the start of every
    /// value. Columns count characters, from 1.
    fn scan(text: &str) -> Positions {
        let mut p = Scanner {
            s: text.as_bytes(),
            i: 0,
            line: 1,
            line_start: 0,
            text,
            at: HashMap::new(),
        };
        p.skip_ws();
        p.value(String::new());
        Positions { at: p.at }
    }
}

struct Scanner<'a> {
    s: &'a [u8],
    i: usize,
    line: usize,
    line_start: usize,
    text: &'a str,
    at: HashMap<String, (usize, usize)>,
}

impl Scanner<'_> {
    fn here(&self) -> (usize, usize) {
        let col = self.text[self.line_start..self.i].chars().count() + 1;
        (self.line, col)
    }

    fn bump(&mut self) {
        if self.s[self.i] == b'\n' {
            self.line += 1;
            self.line_start = self.i + 1;
        }
        self.i += 1;
    }

    fn skip_ws(&mut self) {
        while self.i < self.s.len() && matches!(self.s[self.i], b' ' | b'\t' | b'\n' | b'\r') {
            self.bump();
        }
    }

    fn string(&mut self) -> String {
        let start = self.i + 1;
        self.bump();
        while self.i < self.s.len() && self.s[self.i] != b'"' {
            if self.s[self.i] == b'\\' {
                self.bump();
            }
            if self.i < self.s.len() {
                self.bump();
            }
        }
        let end = self.i.min(self.s.len());
        if self.i < self.s.len() {
            self.bump();
        }
        serde_json::from_str::<String>(&format!("\"{}\"", &self.text[start..end]))
            .unwrap_or_default()
    }

    fn value(&mut self, path: String) {
        if self.i >= self.s.len() {
            return;
        }
        let here = self.here();
        self.at.entry(path.clone()).or_insert(here);
        match self.s[self.i] {
            b'{' => {
                self.bump();
                loop {
                    self.skip_ws();
                    if self.i >= self.s.len() || self.s[self.i] == b'}' {
                        break;
                    }
                    if self.s[self.i] == b',' {
                        self.bump();
                        continue;
                    }
                    let key = self.string();
                    self.skip_ws();
                    if self.i < self.s.len() && self.s[self.i] == b':' {
                        self.bump();
                    }
                    self.skip_ws();
                    let child = if path.is_empty() {
                        key
                    } else {
                        format!("{path}.{key}")
                    };
                    self.value(child);
                }
                if self.i < self.s.len() {
                    self.bump();
                }
            }
            b'[' => {
                self.bump();
                let mut k = 0;
                loop {
                    self.skip_ws();
                    if self.i >= self.s.len() || self.s[self.i] == b']' {
                        break;
                    }
                    if self.s[self.i] == b',' {
                        self.bump();
                        continue;
                    }
                    self.value(format!("{path}[{k}]"));
                    k += 1;
                }
                if self.i < self.s.len() {
                    self.bump();
                }
            }
            b'"' => {
                self.string();
            }
            _ => {
                while self.i < self.s.len()
                    && !matches!(
                        self.s[self.i],
                        b',' | b'}' | b']' | b' ' | b'\t' | b'\n' | b'\r'
                    )
                {
                    self.bump();
                }
            }
        }
    }
}

/// The checks of one file, each refusal located at the value it is about.
struct Check<'a> {
    file: &'a str,
    pos: Positions,
}

impl Check<'_> {
    fn at(&self, path: &str) -> Location {
        // The value itself, else the nearest enclosing one that is written.
        let mut p = path.to_string();
        loop {
            if let Some(&(l, c)) = self.pos.at.get(&p) {
                return Location {
                    file: self.file.to_string(),
                    line: l,
                    column: c,
                };
            }
            match p.rfind(['.', '[']) {
                Some(i) => p.truncate(i),
                None => {
                    return Location {
                        file: self.file.to_string(),
                        line: 1,
                        column: 1,
                    }
                }
            }
        }
    }

    fn err(&self, path: &str, message: String) -> ArrayFileError {
        ArrayFileError {
            at: self.at(path),
            message: format!("{path}: {message}"),
        }
    }

    fn length(&self, path: &str, x: f64) -> Result<f64, ArrayFileError> {
        if x > 0.0 && x <= MAX_LENGTH {
            Ok(x)
        } else {
            Err(self.err(path, format!("{x} is not a length in (0, 1e6] m")))
        }
    }

    fn coord(&self, path: &str, x: f64) -> Result<f64, ArrayFileError> {
        if x.abs() <= MAX_LENGTH {
            Ok(x)
        } else {
            Err(self.err(path, format!("{x} is not a coordinate in [-1e6, 1e6] m")))
        }
    }

    fn unit(&self, path: &str, x: f64, what: &str) -> Result<f64, ArrayFileError> {
        if (0.0..1.0).contains(&x) {
            Ok(x)
        } else {
            Err(self.err(path, format!("{x} is not {what} in [0, 1)")))
        }
    }

    fn angle(&self, path: &str, x: f64, lo: f64, hi: f64) -> Result<f64, ArrayFileError> {
        if x >= lo && x <= hi {
            Ok(x)
        } else {
            Err(self.err(path, format!("{x} is not an angle in [{lo}, {hi}] degrees")))
        }
    }

    fn count(&self, path: &str, x: u64, lo: u64, hi: u64) -> Result<u32, ArrayFileError> {
        if x >= lo && x <= hi {
            Ok(x as u32)
        } else {
            Err(self.err(path, format!("{x} is not a whole number in [{lo}, {hi}]")))
        }
    }
}

/// Read an array file's text; `file` names it in errors.
///
/// # Errors
/// The first rule of `formats/pv.md` the text breaks.
pub(crate) fn parse_array(text: &[u8], file: &str) -> Result<PvArray, ArrayFileError> {
    let loc = |line, column| Location {
        file: file.to_string(),
        line,
        column,
    };
    if text.len() as u64 > MAX_ARRAY_FILE_BYTES {
        return Err(ArrayFileError {
            at: loc(1, 1),
            message: format!(
                "file is {} bytes, more than the limit of {MAX_ARRAY_FILE_BYTES} bytes",
                text.len()
            ),
        });
    }
    let body = text.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(text);
    let text = match std::str::from_utf8(body) {
        Ok(t) => t,
        Err(e) => {
            let good = &body[..e.valid_up_to()];
            let line = good.iter().filter(|&&b| b == b'\n').count() + 1;
            let start = good.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            let col = String::from_utf8_lossy(&good[start..]).chars().count() + 1;
            return Err(ArrayFileError {
                at: loc(line, col),
                message: format!("invalid UTF-8 at byte offset {}", e.valid_up_to()),
            });
        }
    };
    let raw: RawFile = serde_json::from_str(text).map_err(|e| ArrayFileError {
        at: loc(e.line().max(1), e.column().max(1)),
        message: serde_message(&e),
    })?;
    let ck = Check {
        file,
        pos: Positions::scan(text),
    };
    build(&ck, raw)
}

/// serde_json's message without its own "at line L column C" (the location is ours).
fn serde_message(e: &serde_json::Error) -> String {
    let m = e.to_string();
    match m.rfind(" at line ") {
        Some(i) => m[..i].to_string(),
        None => m,
    }
}

fn build(ck: &Check, raw: RawFile) -> Result<PvArray, ArrayFileError> {
    if raw.penumbra_pv != FORMAT_VERSION {
        return Err(ck.err(
            "penumbra_pv",
            format!(
                "format version {} is not one this reader reads (it reads {FORMAT_VERSION})",
                raw.penumbra_pv
            ),
        ));
    }
    let (rows, axis_azimuth) = rows_of(ck, &raw.rows)?;
    let mounting = mounting_of(ck, raw.mounting, axis_azimuth)?;
    let g = raw.ground.unwrap_or_default();
    let profile = profile_of(ck, g.profile)?;
    let extent = extent_of(ck, g.extent)?;
    let albedo = albedo_of(ck, g.albedo)?;
    let far_cells = ck.count(
        "ground.far_cells",
        g.far_cells.unwrap_or(0),
        0,
        MAX_FAR_CELLS,
    )?;
    let far_first = ck.length("ground.far_first", g.far_first.unwrap_or(1.0))?;
    let modules = modules_of(ck, raw.modules)?;
    let tube = tube_of(ck, raw.torque_tube)?;
    let sky = match raw.sky {
        None | Some(RawSky::Isotropic {}) => Sky::Isotropic,
        Some(RawSky::Perez {
            horizon_band,
            shade_front_horizon,
        }) => Sky::Perez {
            horizon_band: ck.angle("sky.horizon_band", horizon_band.unwrap_or(15.0), 0.0, 90.0)?,
            shade_front_horizon: shade_front_horizon.unwrap_or(false),
        },
    };
    let reflections = match raw.reflections {
        None | Some(RawReflections::Multi) => Reflections::Multi,
        Some(RawReflections::Single) => Reflections::Single,
    };
    let array = PvArray {
        rows,
        axis_azimuth,
        mounting,
        ground: Ground {
            profile,
            extent,
            albedo,
            far_cells,
            far_first,
        },
        modules,
        tube,
        sky,
        reflections,
    };
    // A fixed array's geometry does not change: check it once, here.
    if let Some(phi) = array.fixed_rotation() {
        let rot = vec![phi; array.rows.len()];
        if let Err(e) = super::scene::StepScene::build(&array, &rot, None, None) {
            return Err(ck.err("mounting", e.to_string()));
        }
    }
    Ok(array)
}

/// The rows, overrides applied, and the axis azimuth.
fn rows_of(ck: &Check, r: &RawRows) -> Result<(Vec<Row>, f64), ArrayFileError> {
    let count = ck.count("rows.count", r.count, 1, MAX_ROWS)? as usize;
    let width = ck.length("rows.width", r.width)?;
    let height = ck.length("rows.height", r.height)?;
    let pitch = match (r.pitch, r.gcr) {
        (Some(p), None) => ck.length("rows.pitch", p)?,
        (None, Some(g)) => {
            if !(g > 0.0 && g < 1.0) {
                return Err(ck.err(
                    "rows.gcr",
                    format!("{g} is not a ground coverage ratio in (0, 1)"),
                ));
            }
            width / g
        }
        (Some(_), Some(_)) => {
            return Err(ck.err(
                "rows.gcr",
                "give the spacing once: either pitch or gcr, not both".into(),
            ))
        }
        (None, None) => {
            return Err(ck.err(
                "rows",
                "the spacing is missing: give pitch (m) or gcr (width / pitch)".into(),
            ))
        }
    };
    let first_x = ck.coord("rows.first_x", r.first_x.unwrap_or(0.0))?;
    let axis_azimuth = ck.angle(
        "rows.axis_azimuth",
        r.axis_azimuth.unwrap_or(0.0),
        0.0,
        360.0,
    )?;
    let cells_front = ck.count("rows.cells_front", r.cells_front.unwrap_or(1), 1, MAX_CELLS)?;
    let cells_back = ck.count("rows.cells_back", r.cells_back.unwrap_or(1), 1, MAX_CELLS)?;
    let mut rows: Vec<Row> = (0..count)
        .map(|i| Row {
            x: first_x + i as f64 * pitch,
            height,
            width,
            cells_front,
            cells_back,
        })
        .collect();
    apply_overrides(ck, r, &mut rows)?;
    for k in 1..rows.len() {
        if !(rows[k].x > rows[k - 1].x) {
            return Err(ck.err(
                "rows.overrides",
                format!(
                    "rows must stand in order of x: row {} at x = {} is not after row {} at x = {}",
                    k,
                    rows[k].x,
                    k - 1,
                    rows[k - 1].x
                ),
            ));
        }
    }
    Ok((rows, axis_azimuth))
}

/// `rows.overrides`, each on its row.
fn apply_overrides(ck: &Check, r: &RawRows, rows: &mut [Row]) -> Result<(), ArrayFileError> {
    let count = rows.len();
    let mut seen = HashMap::new();
    for (i, o) in r.overrides.iter().enumerate() {
        let p = format!("rows.overrides[{i}]");
        if o.row >= count as u64 {
            return Err(ck.err(
                &format!("{p}.row"),
                format!("row {} does not exist (rows are 0 to {})", o.row, count - 1),
            ));
        }
        if let Some(first) = seen.insert(o.row, i) {
            return Err(ck.err(
                &format!("{p}.row"),
                format!(
                    "row {} is already overridden by rows.overrides[{first}]",
                    o.row
                ),
            ));
        }
        let row = &mut rows[o.row as usize];
        if let Some(x) = o.x {
            row.x = ck.coord(&format!("{p}.x"), x)?;
        }
        if let Some(h) = o.height {
            row.height = ck.length(&format!("{p}.height"), h)?;
        }
        if let Some(w) = o.width {
            row.width = ck.length(&format!("{p}.width"), w)?;
        }
        if let Some(c) = o.cells_front {
            row.cells_front = ck.count(&format!("{p}.cells_front"), c, 1, MAX_CELLS)?;
        }
        if let Some(c) = o.cells_back {
            row.cells_back = ck.count(&format!("{p}.cells_back"), c, 1, MAX_CELLS)?;
        }
    }
    Ok(())
}

fn mounting_of(
    ck: &Check,
    raw: RawMounting,
    axis_azimuth: f64,
) -> Result<Mounting, ArrayFileError> {
    Ok(match raw {
        RawMounting::Tracker {} => Mounting::Tracker,
        RawMounting::Fixed {
            tilt,
            surface_azimuth,
        } => {
            let tilt = ck.angle("mounting.tilt", tilt, 0.0, 90.0)?;
            let az = ck.angle("mounting.surface_azimuth", surface_azimuth, 0.0, 360.0)?;
            if tilt > 0.0 && azimuth_misalignment(az, axis_azimuth) > 1e-6 {
                return Err(ck.err(
                    "mounting.surface_azimuth",
                    format!(
                        "{az} does not face across the rows: with axis_azimuth {axis_azimuth} it must be {} or {}",
                        (axis_azimuth + 90.0) % 360.0,
                        (axis_azimuth + 270.0) % 360.0
                    ),
                ));
            }
            Mounting::Fixed {
                tilt,
                surface_azimuth: az,
            }
        }
    })
}

fn profile_of(ck: &Check, raw: Option<RawProfile>) -> Result<Profile, ArrayFileError> {
    Ok(match raw {
        None | Some(RawProfile::Flat {}) => Profile::Flat,
        Some(RawProfile::Slope { degrees }) => {
            Profile::Slope(ck.angle("ground.profile.degrees", degrees, -45.0, 45.0)?)
        }
        Some(RawProfile::Polyline { points }) => {
            if points.len() < 2 {
                return Err(ck.err(
                    "ground.profile.points",
                    format!("a polyline needs at least 2 points, found {}", points.len()),
                ));
            }
            let mut pts = Vec::with_capacity(points.len());
            for (i, p) in points.iter().enumerate() {
                let x = ck.coord(&format!("ground.profile.points[{i}][0]"), p[0])?;
                let y = ck.coord(&format!("ground.profile.points[{i}][1]"), p[1])?;
                if let Some(prev) = pts.last() {
                    let prev: &DVec2 = prev;
                    if !(x > prev.x) {
                        return Err(ck.err(
                            &format!("ground.profile.points[{i}][0]"),
                            format!("x must increase along the polyline: {x} after {}", prev.x),
                        ));
                    }
                    let slope = ((y - prev.y) / (x - prev.x)).atan().to_degrees();
                    if slope.abs() > 80.0 {
                        return Err(ck.err(
                            &format!("ground.profile.points[{i}]"),
                            format!(
                                "the piece from the previous point rises {slope:.3}° (at most 80°)"
                            ),
                        ));
                    }
                }
                pts.push(DVec2::new(x, y));
            }
            Profile::Polyline(pts)
        }
    })
}

fn extent_of(ck: &Check, raw: Option<RawExtent>) -> Result<Extent, ArrayFileError> {
    Ok(match raw {
        None | Some(RawExtent::Infinite {}) => Extent::Infinite,
        Some(RawExtent::Truncated { from, to }) => {
            let from = ck.coord("ground.extent.from", from)?;
            let to = ck.coord("ground.extent.to", to)?;
            if !(to > from) {
                return Err(ck.err(
                    "ground.extent.to",
                    format!(
                        "the ground must end after it starts: to = {to} is not above from = {from}"
                    ),
                ));
            }
            Extent::Truncated { from, to }
        }
    })
}

fn albedo_of(ck: &Check, raw: Option<RawAlbedo>) -> Result<Albedo, ArrayFileError> {
    Ok(match raw {
        None => Albedo::Uniform(0.2),
        Some(RawAlbedo::Uniform(a)) => Albedo::Uniform(ck.unit("ground.albedo", a, "an albedo")?),
        Some(RawAlbedo::Pieces(p)) => {
            if p.is_empty() {
                return Err(ck.err(
                    "ground.albedo",
                    "an albedo in pieces needs at least one piece".into(),
                ));
            }
            let mut out = Vec::with_capacity(p.len());
            for (i, q) in p.iter().enumerate() {
                let path = format!("ground.albedo[{i}]");
                let a = ck.unit(&format!("{path}.albedo"), q.albedo, "an albedo")?;
                let last = i + 1 == p.len();
                let to = match (q.to, last) {
                    (None, true) => f64::INFINITY,
                    (None, false) => {
                        return Err(ck.err(
                            &path,
                            "every piece but the last needs its end, to (m)".into(),
                        ))
                    }
                    (Some(_), true) => {
                        return Err(ck.err(
                            &format!("{path}.to"),
                            "the last piece goes on without end: leave out its to".into(),
                        ))
                    }
                    (Some(t), false) => ck.coord(&format!("{path}.to"), t)?,
                };
                if let Some(&(prev, _)) = out.last() {
                    if !(to > prev) {
                        return Err(ck.err(
                            &format!("{path}.to"),
                            format!("the pieces' ends must increase: {to} after {prev}"),
                        ));
                    }
                }
                out.push((to, a));
            }
            Albedo::Pieces(out)
        }
    })
}

fn modules_of(ck: &Check, raw: Option<RawModules>) -> Result<Modules, ArrayFileError> {
    let m = raw.unwrap_or(RawModules {
        reflectance_front: None,
        reflectance_back: None,
        transmittance: None,
    });
    let modules = Modules {
        reflectance_front: ck.unit(
            "modules.reflectance_front",
            m.reflectance_front.unwrap_or(0.03),
            "a reflectance",
        )?,
        reflectance_back: ck.unit(
            "modules.reflectance_back",
            m.reflectance_back.unwrap_or(0.05),
            "a reflectance",
        )?,
        transmittance: ck.unit(
            "modules.transmittance",
            m.transmittance.unwrap_or(0.0),
            "a transmittance",
        )?,
    };
    if modules.reflectance_front + modules.transmittance >= 1.0
        || modules.reflectance_back + modules.transmittance >= 1.0
    {
        return Err(ck.err(
            "modules.transmittance",
            "reflectance and transmittance of a face must leave something absorbed (their sum below 1)".into(),
        ));
    }
    Ok(modules)
}

fn tube_of(ck: &Check, raw: Option<RawTube>) -> Result<Option<TorqueTube>, ArrayFileError> {
    Ok(match raw {
        None => None,
        Some(t) => {
            let radius = ck.length("torque_tube.radius", t.radius)?;
            let offset = ck.length("torque_tube.offset", t.offset)?;
            if !(offset > radius) {
                return Err(ck.err(
                    "torque_tube.offset",
                    format!("the tube's centre must be more than its radius ({radius} m) below the modules, got {offset} m"),
                ));
            }
            let sides = ck.count(
                "torque_tube.sides",
                t.sides.unwrap_or(12),
                3,
                MAX_TUBE_SIDES,
            )?;
            Some(TorqueTube {
                radius,
                offset,
                sides,
            })
        }
    })
}
