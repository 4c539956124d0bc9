//! The time-series file (`formats/pv.md`, rules `T-…`): CSV with a header, one line per
//! step, read into the arrays of a [`Weather`]. Every value the run cannot use while the
//! sun is up is refused here, at its line and column; at night (solar zenith ≥ 90° or
//! NaN) the angles and irradiances may be NaN or empty.

use super::model::azimuth_misalignment;
use super::run::Weather;
use super::sky::extra_radiation;
use crate::scene::{quote, Lines, Location, TextLine};

/// Largest time-series file accepted, bytes (2^32).
pub(crate) const MAX_SERIES_BYTES: u64 = 1 << 32;
/// Longest line, bytes.
pub const MAX_SERIES_LINE: usize = 4096;

/// A refused time-series file: where, and why. Display is `FILE:LINE:COLUMN: message`.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("{at}: {message}")]
pub struct SeriesError {
    /// Where.
    pub at: Location,
    /// Why, and what to write instead.
    pub message: String,
}

/// The columns a series file may have.
pub const COLUMNS: [&str; 11] = [
    "timestamp",
    "solar_zenith",
    "solar_azimuth",
    "dni",
    "dhi",
    "ghi",
    "surface_tilt",
    "surface_azimuth",
    "tracker_theta",
    "albedo",
    "dni_extra",
];

/// A time series read from a file.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Series {
    /// The timestamps as written (empty strings without a timestamp column).
    pub timestamps: Vec<String>,
    /// Solar zenith, degrees.
    pub zenith: Vec<f64>,
    /// Solar azimuth, degrees.
    pub azimuth: Vec<f64>,
    /// DNI, W/m².
    pub dni: Vec<f64>,
    /// DHI, W/m².
    pub dhi: Vec<f64>,
    /// GHI, W/m², when given (kept for the record: the model does not need it).
    pub ghi: Option<Vec<f64>>,
    /// Extraterrestrial normal irradiance: the column, or from the timestamps' dates.
    pub dni_extra: Option<Vec<f64>>,
    /// Tracker rotation (pvlib's `tracker_theta`, degrees), from that column or from
    /// `surface_tilt` and `surface_azimuth`.
    pub tracker_theta: Option<Vec<f64>>,
    /// Albedo per step.
    pub albedo: Option<Vec<f64>>,
    /// The file's line of each step.
    pub lines: Vec<usize>,
    /// Columns of the header this reader does not use (ignored).
    pub ignored: Vec<String>,
}

impl Series {
    /// The arrays, as the run takes them.
    pub fn weather(&self) -> Weather<'_> {
        Weather {
            zenith: &self.zenith,
            azimuth: &self.azimuth,
            dni: &self.dni,
            dhi: &self.dhi,
            dni_extra: self.dni_extra.as_deref(),
            tracker_theta: self.tracker_theta.as_deref(),
            albedo: self.albedo.as_deref(),
        }
    }
}

/// What the array needs from the series.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Needs {
    /// The rows track: a rotation per daylight step.
    pub tracker: bool,
    /// The Perez sky: the extraterrestrial irradiance (from `dni_extra` or the dates).
    pub dni_extra: bool,
    /// Azimuth of the rows' axis, degrees (to read surface_tilt/surface_azimuth).
    pub axis_azimuth: f64,
}

/// The day of the year (1 on 1 January) of a timestamp `YYYY-MM-DD...`, or why not.
pub fn day_of_year(ts: &str) -> Result<u32, &'static str> {
    let b = ts.as_bytes();
    let digits = |r: std::ops::Range<usize>| -> Option<u32> {
        let s = b.get(r)?;
        if s.iter().all(u8::is_ascii_digit) {
            std::str::from_utf8(s).ok()?.parse().ok()
        } else {
            None
        }
    };
    let (Some(y), Some(m), Some(d)) = (digits(0..4), digits(5..7), digits(8..10)) else {
        return Err("is not a timestamp starting YYYY-MM-DD");
    };
    if b.get(4) != Some(&b'-') || b.get(7) != Some(&b'-') {
        return Err("is not a timestamp starting YYYY-MM-DD");
    }
    if let Some(&c) = b.get(10) {
        if c != b' ' && c != b'T' {
            return Err("is not a timestamp: the date must be followed by ' ' or 'T' and a time");
        }
    }
    let leap = (y % 4 == 0 && y % 100 != 0) || y % 400 == 0;
    let month_days = [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    if !(1..=12).contains(&m) {
        return Err("has a month outside 1 to 12");
    }
    if d < 1 || d > month_days[(m - 1) as usize] {
        return Err("has a day that its month does not have");
    }
    Ok(month_days[..(m - 1) as usize].iter().sum::<u32>() + d)
}

/// Read a series file's bytes; `file` names it in errors.
///
/// # Errors
/// The first rule of `formats/pv.md` the file breaks, at its line and column.
pub(crate) fn parse_series(bytes: &[u8], file: &str, needs: &Needs) -> Result<Series, SeriesError> {
    let at = |line, column| Location {
        file: file.to_string(),
        line,
        column,
    };
    if bytes.len() as u64 > MAX_SERIES_BYTES {
        return Err(SeriesError {
            at: at(1, 1),
            message: format!(
                "file is {} bytes, more than the limit of {MAX_SERIES_BYTES} bytes",
                bytes.len()
            ),
        });
    }
    let start = if bytes.starts_with(b"\xEF\xBB\xBF") {
        3
    } else {
        0
    };
    // The header: the first line that is not empty.
    let mut header: Option<usize> = None;
    let mut s = Series::default();
    let mut idx: ColumnIndex = [None; 11];
    let mut ncols = 0;
    for line in Lines::new(bytes, start, file) {
        let line = checked_line(line)?;
        let fields = split(line.text);
        if line.text.trim().is_empty() {
            continue;
        }
        if header.is_none() {
            (idx, ncols) = read_header(&line, &fields, needs, &mut s)?;
            header = Some(line.number);
            continue;
        }
        if fields.len() != ncols {
            let col = if fields.len() > ncols {
                line.column(fields[ncols].1)
            } else {
                line.column(line.text.len())
            };
            return Err(SeriesError {
                at: at(line.number, col),
                message: format!(
                    "expected {ncols} fields as in the header, found {}",
                    fields.len()
                ),
            });
        }
        let values = ValueLine {
            line: &line,
            fields: &fields,
            idx: &idx,
        };
        read_step(&values, needs, &mut s)?;
    }
    match header {
        None => Err(SeriesError {
            at: at(1, 1),
            message: "no header: a series file starts with a line of column names (solar_zenith,solar_azimuth,dni,dhi,...)".into(),
        }),
        Some(l) if s.zenith.is_empty() => Err(SeriesError {
            at: at(l, 1),
            message: "no step: the header is not followed by any line of values".into(),
        }),
        Some(_) => Ok(s),
    }
}

/// Which field of a line holds each of [`COLUMNS`] (`None`: the header does not have it).
type ColumnIndex = [Option<usize>; 11];

/// A line as the line reader gives it, with the series' own checks (line endings and
/// length) and messages.
fn checked_line<'a>(
    line: Result<TextLine<'a>, crate::scene::LineError>,
) -> Result<TextLine<'a>, SeriesError> {
    let line = line.map_err(|e| SeriesError {
        at: e.location().clone(),
        message: e
            .to_string()
            .split_once(": ")
            .map_or(e.to_string(), |x| x.1.to_string()),
    })?;
    line.check_carriage_return().map_err(|e| SeriesError {
        at: e.location().clone(),
        message: "carriage return not followed by a line feed (use LF or CRLF line endings)".into(),
    })?;
    if line.text.len() > MAX_SERIES_LINE {
        return Err(SeriesError {
            at: line.at(0),
            message: format!(
                "line is {} bytes long, more than the limit of {MAX_SERIES_LINE} bytes",
                line.text.len()
            ),
        });
    }
    Ok(line)
}

/// The header: where each known column is, and how many fields every line has. Also
/// starts the optional arrays of `s` that this file and the array call for.
fn read_header(
    line: &TextLine,
    fields: &[(&str, usize)],
    needs: &Needs,
    s: &mut Series,
) -> Result<(ColumnIndex, usize), SeriesError> {
    let mut idx: ColumnIndex = [None; 11];
    let refuse = |message: String| SeriesError {
        at: line.at(0),
        message,
    };
    for (k, (f, b)) in fields.iter().enumerate() {
        let name = f.trim();
        // pandas writes its index without a name: the first empty name is the time.
        let known = if name.is_empty() && k == 0 {
            Some(0)
        } else {
            COLUMNS.iter().position(|c| *c == name)
        };
        match known {
            Some(c) => {
                if idx[c].is_some() {
                    return Err(SeriesError {
                        at: line.at(*b),
                        message: format!(
                            "column {} ({}) appears twice in the header",
                            k + 1,
                            COLUMNS[c]
                        ),
                    });
                }
                idx[c] = Some(k);
            }
            None => s.ignored.push(name.to_string()),
        }
    }
    for (c, req) in [
        (1, "solar_zenith"),
        (2, "solar_azimuth"),
        (3, "dni"),
        (4, "dhi"),
    ] {
        if idx[c].is_none() {
            return Err(refuse(format!("the header has no column {req} (it needs solar_zenith, solar_azimuth, dni and dhi)")));
        }
    }
    if idx[6].is_some() != idx[7].is_some() {
        return Err(refuse(
            "give surface_tilt and surface_azimuth together".into(),
        ));
    }
    if needs.tracker && idx[8].is_none() && idx[6].is_none() {
        return Err(refuse("the rows are trackers: the header needs tracker_theta, or surface_tilt and surface_azimuth".into()));
    }
    if needs.tracker && idx[8].is_some() && idx[6].is_some() {
        return Err(refuse(
            "give the rotation once: tracker_theta, or surface_tilt and surface_azimuth, not both"
                .into(),
        ));
    }
    if needs.dni_extra && idx[10].is_none() && idx[0].is_none() {
        return Err(refuse("the Perez sky needs the date of each step: a timestamp column (YYYY-MM-DD ...) or dni_extra".into()));
    }
    if idx[5].is_some() {
        s.ghi = Some(Vec::new());
    }
    if needs.dni_extra {
        s.dni_extra = Some(Vec::new());
    }
    if needs.tracker {
        s.tracker_theta = Some(Vec::new());
    }
    if idx[9].is_some() {
        s.albedo = Some(Vec::new());
    }
    Ok((idx, fields.len()))
}

/// A line of values, with the header's column index.
struct ValueLine<'l, 'a> {
    line: &'l TextLine<'a>,
    fields: &'l [(&'a str, usize)],
    idx: &'l ColumnIndex,
}

impl ValueLine<'_, '_> {
    /// The value of column `c` of [`COLUMNS`]: NaN when empty or NaN.
    fn value(&self, c: usize) -> Result<f64, SeriesError> {
        let k = self.idx[c].unwrap_or(0);
        let (f, b) = self.fields[k];
        let t = f.trim();
        if t.is_empty() || t == "NaN" || t == "nan" || t == "NAN" {
            return Ok(f64::NAN);
        }
        match crate::scene::parse_number(t) {
            Some(x) if x.is_finite() => Ok(x),
            Some(_) => Err(SeriesError {
                at: self.line.at(b),
                message: format!("column {} ({}): {} overflows a 64-bit float", k + 1, COLUMNS[c], quote(t)),
            }),
            None => Err(SeriesError {
                at: self.line.at(b),
                message: format!(
                    "column {} ({}): '{}' is not a number (expected a decimal number like -1.5, or NaN or nothing for a missing value)",
                    k + 1,
                    COLUMNS[c],
                    quote(t)
                ),
            }),
        }
    }

    /// The refusal of the value `v` of column `c`, at its field.
    fn fail(&self, c: usize, v: f64, why: &str) -> SeriesError {
        let k = self.idx[c].unwrap_or(0);
        SeriesError {
            at: self.line.at(self.fields[k].1),
            message: format!("column {} ({}): {v} {why}", k + 1, COLUMNS[c]),
        }
    }
}

/// One step: its values checked and pushed onto `s`.
fn read_step(v: &ValueLine, needs: &Needs, s: &mut Series) -> Result<(), SeriesError> {
    let z = v.value(1)?;
    let az = v.value(2)?;
    let dni = v.value(3)?;
    let dhi = v.value(4)?;
    let day = !(z.is_nan() || az.is_nan() || z >= 90.0);
    if !z.is_nan() && !(0.0..=180.0).contains(&z) {
        return Err(v.fail(1, z, "is not a zenith angle in [0, 180] degrees"));
    }
    if !az.is_nan() && !(-360.0..=720.0).contains(&az) {
        return Err(v.fail(2, az, "is not an azimuth in degrees (−360 to 720)"));
    }
    if day {
        for (c, x) in [(3, dni), (4, dhi)] {
            if x.is_nan() {
                return Err(v.fail(c, x, "is missing while the sun is up (solar_zenith < 90)"));
            }
            if x < 0.0 {
                return Err(v.fail(c, x, "is a negative irradiance"));
            }
        }
    }
    let ts = match v.idx[0] {
        Some(k) => v.fields[k].0.trim().to_string(),
        None => String::new(),
    };
    if let Some(g) = s.ghi.as_mut() {
        g.push(v.value(5)?);
    }
    if let Some(x) = s.dni_extra.as_mut() {
        x.push(dni_extra_of(v, day, &ts)?);
    }
    if let Some(x) = s.tracker_theta.as_mut() {
        x.push(theta_of(v, day, needs)?);
    }
    if let Some(al) = s.albedo.as_mut() {
        let a = v.value(9)?;
        if day && !(0.0..1.0).contains(&a) {
            return Err(v.fail(9, a, "is not an albedo in [0, 1) while the sun is up"));
        }
        al.push(a);
    }
    s.timestamps.push(ts);
    s.zenith.push(z);
    s.azimuth.push(az);
    s.dni.push(dni);
    s.dhi.push(dhi);
    s.lines.push(v.line.number);
    Ok(())
}

/// The extraterrestrial irradiance of a step: its column, or from its timestamp's date.
fn dni_extra_of(v: &ValueLine, day: bool, ts: &str) -> Result<f64, SeriesError> {
    if v.idx[10].is_some() {
        let e = v.value(10)?;
        if day && !(e > 0.0) {
            return Err(v.fail(10, e, "is not an irradiance above 0"));
        }
        return Ok(e);
    }
    match day_of_year(ts) {
        Ok(d) => Ok(extra_radiation(d as f64)),
        Err(why) => {
            let k = v.idx[0].unwrap_or(0);
            Err(SeriesError {
                at: v.line.at(v.fields[k].1),
                message: format!("column {} (timestamp): '{}' {why}", k + 1, quote(ts)),
            })
        }
    }
}

/// The trackers' rotation of a step (pvlib's `tracker_theta`): its column, or from
/// `surface_tilt` and `surface_azimuth`.
fn theta_of(v: &ValueLine, day: bool, needs: &Needs) -> Result<f64, SeriesError> {
    if v.idx[8].is_some() {
        let th = v.value(8)?;
        if day && !(th.abs() < 90.0) {
            return Err(v.fail(
                8,
                th,
                "is not a rotation in (−90, 90) degrees while the sun is up",
            ));
        }
        return Ok(th);
    }
    let tilt = v.value(6)?;
    let saz = v.value(7)?;
    if day {
        if !(0.0..90.0).contains(&tilt) {
            return Err(v.fail(
                6,
                tilt,
                "is not a tracker's tilt in [0, 90) degrees while the sun is up",
            ));
        }
        if saz.is_nan() {
            return Err(v.fail(7, saz, "is missing while the sun is up"));
        }
        if tilt > 0.0 && azimuth_misalignment(saz, needs.axis_azimuth) > 1e-6 {
            return Err(v.fail(
                7,
                saz,
                "does not face across the rows (it must be axis_azimuth ± 90 degrees)",
            ));
        }
    }
    // pvlib's tracker_theta is positive when the front faces axis + 90°.
    let towards = (saz - needs.axis_azimuth - 90.0).to_radians().cos();
    Ok(if towards >= 0.0 { tilt } else { -tilt })
}

/// The comma-separated fields of a line, with the byte where each starts.
fn split(text: &str) -> Vec<(&str, usize)> {
    let mut out = Vec::new();
    let mut start = 0;
    for (i, c) in text.char_indices() {
        if c == ',' {
            out.push((&text[start..i], start));
            start = i + 1;
        }
    }
    out.push((&text[start..], start));
    out
}
