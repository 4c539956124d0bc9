//! Every call from the binding into `penumbra::pv` (bifacial PV), and the PV types it
//! holds. Nothing here touches Python: arrays come in as owned vectors, the table goes
//! out as one.

use crate::errors::{Error, Kind};
use std::path::Path;

use penumbra::pv::{self, Mounting, Report, RunError, Series, Sky, StepInput, Weather};
pub use penumbra::pv::{PvArray, Side, StepSolution, SurfaceKind};

/// The name errors give an array or a series that is not a file.
pub const IN_MEMORY: &str = "<in-memory array>";

/// A PV array and the text it was read from (kept to pickle it, and to give it back as
/// a dict).
pub struct Array {
    pub array: PvArray,
    pub text: String,
    /// The file it came from, or [`IN_MEMORY`].
    pub source: String,
}

fn pv_error(message: String, at: &penumbra::scene::Location) -> Error {
    let mut e = Error::new(Kind::Pv, message);
    e.path = Some(at.file.clone());
    e.line = Some(at.line);
    e.column = Some(at.column);
    e
}

/// Read a file of at most `cap` bytes (the formats' caps, checked before reading).
fn read_capped(path: &Path, cap: u64) -> Result<Vec<u8>, Error> {
    let io = |e| Error::from(penumbra::Error::io(path, e));
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::IsADirectory,
            "is a directory, not an input file",
        )));
    }
    if meta.len() > cap {
        let mut e = Error::new(
            Kind::Pv,
            format!(
                "{}:1:1: file is {} bytes, more than the limit of {cap} bytes",
                path.display(),
                meta.len()
            ),
        );
        e.path = Some(path.display().to_string());
        e.line = Some(1);
        e.column = Some(1);
        return Err(e);
    }
    std::fs::read(path).map_err(io)
}

/// An array from the JSON text of formats/pv.md; `source` names it in errors.
pub fn parse_array(text: &[u8], source: &str) -> Result<Array, Error> {
    let array = PvArray::parse(text, source).map_err(|e| pv_error(e.to_string(), &e.at))?;
    Ok(Array {
        array,
        text: String::from_utf8_lossy(text).into_owned(),
        source: source.to_string(),
    })
}

/// An array file (formats/pv.md, at most `MAX_ARRAY_FILE_BYTES`).
pub fn load_array(path: &Path) -> Result<Array, Error> {
    let bytes = read_capped(path, PvArray::MAX_FILE_BYTES)?;
    parse_array(&bytes, &path.display().to_string())
}

/// The inputs of a run, one value per step, owned (from numpy arrays or a series file).
#[derive(Default)]
pub struct Inputs {
    pub zenith: Vec<f64>,
    pub azimuth: Vec<f64>,
    pub dni: Vec<f64>,
    pub dhi: Vec<f64>,
    pub dni_extra: Option<Vec<f64>>,
    pub tracker_theta: Option<Vec<f64>>,
    pub surface_tilt: Option<Vec<f64>>,
    pub surface_azimuth: Option<Vec<f64>>,
    pub albedo: Option<Vec<f64>>,
    /// Day of the year of each step (1 on 1 January), for the Perez sky's
    /// extraterrestrial irradiance when `dni_extra` is not given.
    pub day_of_year: Option<Vec<f64>>,
    /// The steps' timestamps as written (to name a step in errors; with no
    /// `day_of_year`, read for it as the series file's are).
    pub timestamps: Vec<String>,
    /// The series file's line of each step, when the inputs came from one.
    pub lines: Vec<usize>,
    /// The series file, or `None` for arrays.
    pub file: Option<String>,
    /// Columns of the file this reader does not use.
    pub ignored: Vec<String>,
}

/// A series file (formats/pv.md §3), read for `array`.
pub fn read_series(path: &Path, array: &PvArray) -> Result<Inputs, Error> {
    let bytes = read_capped(path, Series::MAX_FILE_BYTES)?;
    let name = path.display().to_string();
    let s = Series::parse(&bytes, &name, array).map_err(|e| pv_error(e.to_string(), &e.at))?;
    Ok(Inputs {
        zenith: s.zenith,
        azimuth: s.azimuth,
        dni: s.dni,
        dhi: s.dhi,
        dni_extra: s.dni_extra,
        tracker_theta: s.tracker_theta,
        albedo: s.albedo,
        timestamps: s.timestamps,
        lines: s.lines,
        file: Some(name),
        ignored: s.ignored,
        ..Default::default()
    })
}

/// The columns a series may have (formats/pv.md T-HEADER).
pub fn series_columns() -> &'static [&'static str] {
    Series::COLUMNS
}

impl Inputs {
    /// An error at step `t`: at its line of the series file (as `penumbra pv` says it),
    /// or at the step of the arrays, with its timestamp when there is one.
    fn at_step(&self, t: usize, message: &str) -> Error {
        let when = self
            .timestamps
            .get(t)
            .filter(|x| !x.is_empty())
            .map_or(String::new(), |x| format!(" ({x})"));
        let mut e = match &self.file {
            Some(file) => {
                let line = self.lines.get(t).copied().unwrap_or(1);
                let mut e = Error::new(Kind::Pv, format!("{file}:{line}:1: {message}{when}"));
                e.path = Some(file.clone());
                e.line = Some(line);
                e.column = Some(1);
                e
            }
            None => Error::new(Kind::Pv, format!("{message}{when}")),
        };
        e.step = Some(t);
        e
    }

    fn daylight(&self, t: usize) -> bool {
        let (z, az) = (self.zenith[t], self.azimuth[t]);
        !(z.is_nan() || az.is_nan() || z >= 90.0)
    }

    fn length(&self, field: &str, got: usize) -> Result<(), Error> {
        let n = self.zenith.len();
        if got == n {
            Ok(())
        } else {
            Err(Error::value(format!(
                "{field} has {got} values for {n} steps (solar_zenith's length)"
            )))
        }
    }

    /// pvlib's `tracker_theta` from a tracker's tilt and the azimuth its front faces,
    /// with the series file's rules (formats/pv.md T-DAY): positive when the front
    /// faces `axis_azimuth + 90°`.
    fn theta_from_tilt(&self, array: &PvArray) -> Result<Option<Vec<f64>>, Error> {
        let axis_azimuth = array.axis_azimuth;
        let (tilt, saz) = match (&self.surface_tilt, &self.surface_azimuth) {
            (None, None) => return Ok(None),
            (Some(t), Some(a)) => (t, a),
            _ => {
                return Err(Error::value(
                    "give surface_tilt and surface_azimuth together (or tracker_theta)",
                ))
            }
        };
        self.length("surface_tilt", tilt.len())?;
        self.length("surface_azimuth", saz.len())?;
        let mut out = Vec::with_capacity(tilt.len());
        for t in 0..tilt.len() {
            let (b, a) = (tilt[t], saz[t]);
            if self.daylight(t) {
                if !(0.0..90.0).contains(&b) {
                    return Err(self.at_step(t, &format!("step {t}: surface_tilt = {b} is not a tracker's tilt in [0, 90) degrees while the sun is up")));
                }
                if a.is_nan() {
                    return Err(self.at_step(
                        t,
                        &format!("step {t}: surface_azimuth is missing while the sun is up"),
                    ));
                }
                if b > 0.0 && array.azimuth_misalignment(a) > 1e-6 {
                    return Err(self.at_step(t, &format!("step {t}: surface_azimuth = {a} does not face across the rows (it must be axis_azimuth ± 90 degrees)")));
                }
            }
            let towards = (a - axis_azimuth - 90.0).to_radians().cos();
            out.push(if towards >= 0.0 { b } else { -b });
        }
        Ok(Some(out))
    }

    /// The extraterrestrial irradiance per step, from `dni_extra` or the dates, when the
    /// Perez sky needs it.
    fn extra(&self, perez: bool) -> Result<Option<Vec<f64>>, Error> {
        if let Some(x) = &self.dni_extra {
            return Ok(Some(x.clone()));
        }
        if !perez {
            return Ok(None);
        }
        if let Some(d) = &self.day_of_year {
            self.length("day_of_year", d.len())?;
            return Ok(Some(d.iter().map(|&d| pv::extra_radiation(d)).collect()));
        }
        if self.timestamps.is_empty() {
            return Ok(None);
        }
        self.length("timestamp", self.timestamps.len())?;
        let mut out = Vec::with_capacity(self.timestamps.len());
        for (t, ts) in self.timestamps.iter().enumerate() {
            match pv::day_of_year(ts) {
                Ok(d) => out.push(pv::extra_radiation(d as f64)),
                Err(why) => {
                    return Err(self.at_step(t, &format!("step {t}: timestamp '{ts}' {why}")))
                }
            }
        }
        Ok(Some(out))
    }

    /// What the run takes: the weather with every rotation and `dni_extra` resolved.
    fn resolve(&self, array: &PvArray) -> Result<Resolved, Error> {
        let tracker = array.mounting == Mounting::Tracker;
        let perez = matches!(array.sky, Sky::Perez { .. });
        let from_tilt = if tracker {
            self.theta_from_tilt(array)?
        } else {
            None
        };
        if from_tilt.is_some() && self.tracker_theta.is_some() {
            return Err(Error::value(
                "give the trackers' rotation one way: tracker_theta, or surface_tilt and surface_azimuth, not both",
            ));
        }
        Ok(Resolved {
            theta: from_tilt.or_else(|| self.tracker_theta.clone()),
            extra: self.extra(perez)?,
        })
    }
}

struct Resolved {
    theta: Option<Vec<f64>>,
    extra: Option<Vec<f64>>,
}

/// What a run gives back: the table (`values[step * names.len() + c]`, NaN at night).
pub struct Table {
    pub names: Vec<String>,
    pub steps: usize,
    pub values: Vec<f64>,
    pub night: Vec<bool>,
    pub daylight: usize,
    pub surfaces: u64,
    pub swaps: u64,
    pub seconds: f64,
}

/// What the table holds: `rows` (all when `None`), each cell too, the parts too.
pub struct ReportSpec {
    pub rows: Option<Vec<usize>>,
    pub cells: bool,
    pub parts: bool,
}

fn run_error(e: RunError, array: &Array, inputs: &Inputs) -> Error {
    match e.step() {
        Some(t) => inputs.at_step(t, &e.to_string()),
        None => match e {
            RunError::Length { .. } => Error::value(e.to_string()),
            _ => Error::new(Kind::Pv, format!("{}: {e}", array.source)),
        },
    }
}

/// Steps per call of the library's run: the binding checks for Ctrl-C between calls.
/// The library's run computes every chunk it has started before it can unwind (a
/// parallel iterator finishes its other half before it passes a panic on), so a stop
/// waits for at most one slice of this many steps.
const SLICE: usize = 256;

/// `e` of the slice starting at step `first`, as the step of the whole series.
fn offset(e: RunError, first: usize) -> RunError {
    match e {
        RunError::Value {
            step,
            field,
            value,
            why,
        } => RunError::Value {
            step: step + first,
            field,
            value,
            why,
        },
        RunError::Geometry { step, source } => RunError::Geometry {
            step: step + first,
            source,
        },
        other => other,
    }
}

/// Steps `a..b` of `w`.
fn sub<'a>(w: &Weather<'a>, a: usize, b: usize) -> Weather<'a> {
    Weather {
        zenith: &w.zenith[a..b],
        azimuth: &w.azimuth[a..b],
        dni: &w.dni[a..b],
        dhi: &w.dhi[a..b],
        dni_extra: w.dni_extra.map(|v| &v[a..b]),
        tracker_theta: w.tracker_theta.map(|v| &v[a..b]),
        albedo: w.albedo.map(|v| &v[a..b]),
    }
}

/// Whether every array of `w` has one value per step.
fn same_lengths(w: &Weather) -> bool {
    let n = w.zenith.len();
    [w.azimuth, w.dni, w.dhi].iter().all(|v| v.len() == n)
        && [w.dni_extra, w.tracker_theta, w.albedo]
            .iter()
            .all(|v| v.is_none_or(|v| v.len() == n))
}

/// The whole series (`penumbra pv`): one row of the table per step. Steps are
/// independent, so running it in slices gives the same bits as one run; `stop` is
/// called between slices (it unwinds to stop the work).
pub fn simulate(
    array: &Array,
    inputs: &Inputs,
    spec: &ReportSpec,
    stop: &dyn Fn(),
) -> Result<Table, Error> {
    let r = inputs.resolve(&array.array)?;
    let report = Report {
        rows: spec.rows.clone(),
        cells: spec.cells,
        parts: spec.parts,
    };
    let whole = Weather {
        zenith: &inputs.zenith,
        azimuth: &inputs.azimuth,
        dni: &inputs.dni,
        dhi: &inputs.dhi,
        dni_extra: r.extra.as_deref(),
        tracker_theta: r.theta.as_deref(),
        albedo: inputs.albedo.as_deref(),
    };
    let n = whole.zenith.len();
    // Arrays of different lengths go whole to the library, which says which.
    let step = if same_lengths(&whole) {
        SLICE
    } else {
        n.max(1)
    };
    let mut table = Table {
        names: Vec::new(),
        steps: 0,
        values: Vec::with_capacity(n),
        night: Vec::with_capacity(n),
        daylight: 0,
        surfaces: 0,
        swaps: 0,
        seconds: 0.0,
    };
    if n > step {
        // Every value first, as one run checks them before any geometry: a bad value
        // late in the series is refused before a geometry that fails earlier, as the
        // command line refuses it. A run with no column computes nothing.
        let none = Report {
            rows: Some(Vec::new()),
            ..Report::default()
        };
        array
            .array
            .simulate(&whole, &none, &|_, _| {})
            .map_err(|e| run_error(e, array, inputs))?;
    }
    let mut first = 0;
    loop {
        let last = (first + step).min(n);
        let w = if step == SLICE {
            sub(&whole, first, last)
        } else {
            whole
        };
        let res = array
            .array
            .simulate(&w, &report, &|_, _| {})
            .map_err(|e| run_error(offset(e, first), array, inputs))?;
        if first == 0 {
            table.names = res.columns.iter().map(|c| c.name()).collect();
            table.values.reserve(n * res.columns.len());
        }
        table.steps += res.steps;
        table.values.extend_from_slice(&res.values);
        table.night.extend_from_slice(&res.night);
        table.daylight += res.stats.daylight;
        table.surfaces += res.stats.surfaces;
        table.swaps += res.stats.swaps;
        table.seconds += res.stats.seconds;
        first = last;
        if first >= n {
            return Ok(table);
        }
        stop();
    }
}

/// One step (`inputs` of length 1), solved with every surface, its view factors and
/// its irradiance. The inputs are checked by the run's own rules first.
pub fn step(array: &Array, inputs: &Inputs) -> Result<StepSolution, Error> {
    if inputs.zenith.len() != 1 || !inputs.daylight(0) {
        return Err(Error::value(
            "the sun is down (solar_zenith >= 90 or NaN, or solar_azimuth NaN): a night step is not computed; give a daylight step",
        ));
    }
    // The run with no column checks every value as a run would, and computes nothing.
    let none = ReportSpec {
        rows: Some(Vec::new()),
        cells: false,
        parts: false,
    };
    simulate(array, inputs, &none, &|| {})?;
    let r = inputs.resolve(&array.array)?;
    let input = StepInput {
        zenith: inputs.zenith[0],
        azimuth: inputs.azimuth[0],
        dni: inputs.dni[0],
        dhi: inputs.dhi[0],
        dni_extra: r.extra.as_ref().map_or(f64::NAN, |x| x[0]),
        rotation: r.theta.as_ref().map(|x| -x[0].to_radians()),
        albedo: inputs.albedo.as_ref().map(|x| x[0]),
    };
    array
        .array
        .step(&input)
        .map_err(|source| run_error(RunError::Geometry { step: 0, source }, array, inputs))
}

/// A step's surface: `(row, side, cell)` of a row's face, `None` for the ground.
pub fn surface_place(kind: SurfaceKind) -> Option<(u32, Side, u32)> {
    match kind {
        SurfaceKind::Row { row, side, cell } => Some((row, side, cell)),
        SurfaceKind::Ground => None,
    }
}
