//! A whole time series in one call: arrays in (one value per step), one table out (one
//! row per step, one column per face, cell and quantity asked for). Steps are
//! independent, so they run in parallel, each thread with its own working memory kept
//! from step to step; the table is filled in step order, so the answer has the same
//! bits for any number of threads.

use super::model::{Mounting, PvArray, Side, Sky};
use super::scene::{GeometryError, SurfaceKind};
use super::step::{Irradiance, StepInput, Worker};
use rayon::prelude::*;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

/// The weather and the rotations of a time series, one value per step.
#[derive(Clone, Copy, Debug)]
pub struct Weather<'a> {
    /// Solar zenith angle, degrees; NaN or ≥ 90: night.
    pub zenith: &'a [f64],
    /// Solar azimuth, degrees clockwise from north; NaN: night.
    pub azimuth: &'a [f64],
    /// Direct normal irradiance, W/m².
    pub dni: &'a [f64],
    /// Diffuse horizontal irradiance, W/m².
    pub dhi: &'a [f64],
    /// Extraterrestrial normal irradiance, W/m² (the Perez sky needs it; see
    /// [`extra_radiation`](super::sky::extra_radiation)).
    pub dni_extra: Option<&'a [f64]>,
    /// Trackers' rotation, degrees, pvlib's `tracker_theta` (positive turns the front
    /// towards `axis_azimuth + 90°`); the backtracking is the caller's.
    pub tracker_theta: Option<&'a [f64]>,
    /// The ground's albedo per step (replaces a uniform albedo).
    pub albedo: Option<&'a [f64]>,
}

/// A quantity of the table, W/m² on a row's face.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Quantity {
    /// Everything that reaches the face.
    Incident,
    /// What the face absorbs: incident × (1 − reflectance − transmittance).
    Absorbed,
    /// What it reflects: incident × reflectance.
    Reflected,
    /// The beam.
    Direct,
    /// The circumsolar sky.
    Circumsolar,
    /// The horizon band.
    Horizon,
    /// The isotropic sky.
    Isotropic,
    /// Reflected by the ground.
    Ground,
    /// Reflected by the rows.
    Rows,
}

impl Quantity {
    /// Every quantity, in the table's order.
    pub const ALL: [Quantity; 9] = [
        Quantity::Incident,
        Quantity::Absorbed,
        Quantity::Reflected,
        Quantity::Direct,
        Quantity::Circumsolar,
        Quantity::Horizon,
        Quantity::Isotropic,
        Quantity::Ground,
        Quantity::Rows,
    ];

    /// Its name in column names.
    pub fn name(self) -> &'static str {
        match self {
            Quantity::Incident => "incident",
            Quantity::Absorbed => "absorbed",
            Quantity::Reflected => "reflected",
            Quantity::Direct => "direct",
            Quantity::Circumsolar => "circumsolar",
            Quantity::Horizon => "horizon",
            Quantity::Isotropic => "isotropic",
            Quantity::Ground => "ground",
            Quantity::Rows => "rows",
        }
    }

    fn of(self, h: &Irradiance, rho: f64, tau: f64) -> f64 {
        match self {
            Quantity::Incident => h.incident,
            Quantity::Absorbed => h.incident * (1.0 - rho - tau),
            Quantity::Reflected => h.incident * rho,
            Quantity::Direct => h.direct,
            Quantity::Circumsolar => h.circumsolar,
            Quantity::Horizon => h.horizon,
            Quantity::Isotropic => h.isotropic,
            Quantity::Ground => h.ground,
            Quantity::Rows => h.rows,
        }
    }
}

/// A column of the table.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Column {
    /// The row (0-based).
    pub row: u32,
    /// The face.
    pub side: Side,
    /// One cell of the face, or the whole face.
    pub cell: Option<u32>,
    /// The quantity.
    pub quantity: Quantity,
}

impl Column {
    /// `row1_back_incident`, `row1_back_cell2_ground`, ...
    pub fn name(&self) -> String {
        match self.cell {
            None => format!(
                "row{}_{}_{}",
                self.row,
                self.side.name(),
                self.quantity.name()
            ),
            Some(c) => format!(
                "row{}_{}_cell{}_{}",
                self.row,
                self.side.name(),
                c,
                self.quantity.name()
            ),
        }
    }
}

/// What to put in the table (by default: every row, whole faces, totals only).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Report {
    /// The rows to report (all when `None`).
    pub rows: Option<Vec<usize>>,
    /// Also every cell of each face.
    pub cells: bool,
    /// The parts of the incident light (direct, circumsolar, horizon, isotropic, from the
    /// ground, from the rows) besides incident, absorbed and reflected.
    pub parts: bool,
}

/// A refused input or geometry, at a step.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum RunError {
    /// The arrays of the weather do not all have one value per step.
    #[error("{field} has {got} values for {steps} steps")]
    Length {
        /// The array.
        field: &'static str,
        /// Its length.
        got: usize,
        /// The number of steps (the zenith's length).
        steps: usize,
    },
    /// A value cannot be used at a step where the sun is up.
    #[error("step {step}: {field} = {value} {why}")]
    Value {
        /// The step (0-based).
        step: usize,
        /// The input.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What is wrong with it.
        why: &'static str,
    },
    /// What the array needs is missing.
    #[error("{0}")]
    Missing(&'static str),
    /// A row asked for does not exist.
    #[error("row {row} asked for, but the array has {rows} rows (0 to {})", rows - 1)]
    NoSuchRow {
        /// The row asked for.
        row: usize,
        /// How many there are.
        rows: usize,
    },
    /// The geometry of a step cannot be modelled.
    #[error("step {step}: {source}")]
    Geometry {
        /// The step.
        step: usize,
        /// Why.
        source: GeometryError,
    },
}

impl RunError {
    /// The step the error is at, if any.
    pub fn step(&self) -> Option<usize> {
        match self {
            RunError::Value { step, .. } | RunError::Geometry { step, .. } => Some(*step),
            _ => None,
        }
    }
}

/// Counts and time of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RunStats {
    /// Steps with the sun up (computed).
    pub daylight: usize,
    /// Surfaces per step, summed over the computed steps.
    pub surfaces: u64,
    /// Swaps of the view-factor sweeps.
    pub swaps: u64,
    /// Points met by the sweeps.
    pub points: u64,
    /// Wall time of the run, s.
    pub seconds: f64,
}

/// The table of a run: `values[step * columns.len() + c]`; NaN at night.
#[derive(Clone, Debug, PartialEq)]
pub struct Results {
    /// The columns.
    pub columns: Vec<Column>,
    /// Number of steps.
    pub steps: usize,
    /// The values, step-major.
    pub values: Vec<f64>,
    /// Whether each step was a night (not computed).
    pub night: Vec<bool>,
    /// Counts and time.
    pub stats: RunStats,
}

impl Results {
    /// The values of column `c`, one per step.
    pub fn column(&self, c: usize) -> impl Iterator<Item = f64> + '_ {
        let n = self.columns.len();
        (0..self.steps).map(move |t| self.values[t * n + c])
    }

    /// The index of the column named `name`.
    pub fn find(&self, name: &str) -> Option<usize> {
        self.columns.iter().position(|c| c.name() == name)
    }
}

/// The columns `report` asks for.
pub(crate) fn columns(array: &PvArray, report: &Report) -> Result<Vec<Column>, RunError> {
    let rows: Vec<usize> = match &report.rows {
        Some(r) => r.clone(),
        None => (0..array.rows.len()).collect(),
    };
    let quantities: &[Quantity] = if report.parts {
        &Quantity::ALL
    } else {
        &Quantity::ALL[..3]
    };
    let mut out = Vec::new();
    for &r in &rows {
        let row = array.rows.get(r).ok_or(RunError::NoSuchRow {
            row: r,
            rows: array.rows.len(),
        })?;
        for side in [Side::Front, Side::Back] {
            let cells = match side {
                Side::Front => row.cells_front,
                Side::Back => row.cells_back,
            };
            let mut which = vec![None];
            if report.cells {
                which.extend((0..cells).map(Some));
            }
            for cell in which {
                for &q in quantities {
                    out.push(Column {
                        row: r as u32,
                        side,
                        cell,
                        quantity: q,
                    });
                }
            }
        }
    }
    Ok(out)
}

/// Steps per parallel task.
const CHUNK: usize = 32;

/// Run the whole series: see [`Results`]. `progress(done, total)` is called now and
/// then from worker threads.
///
/// # Errors
/// [`RunError`] for inputs of the wrong length, a missing input the array needs, an
/// unusable value at a step where the sun is up (the first such step), or a geometry
/// that cannot be modelled (the first such step).
pub(crate) fn simulate(
    array: &PvArray,
    weather: &Weather,
    report: &Report,
    progress: &(dyn Fn(u64, u64) + Sync),
) -> Result<Results, RunError> {
    let start = Instant::now();
    let n = weather.zenith.len();
    let check_len = |field: &'static str, got: usize| {
        if got == n {
            Ok(())
        } else {
            Err(RunError::Length {
                field,
                got,
                steps: n,
            })
        }
    };
    check_len("solar_azimuth", weather.azimuth.len())?;
    check_len("dni", weather.dni.len())?;
    check_len("dhi", weather.dhi.len())?;
    if let Some(x) = weather.dni_extra {
        check_len("dni_extra", x.len())?;
    }
    if let Some(x) = weather.tracker_theta {
        check_len("tracker_theta", x.len())?;
    }
    if let Some(x) = weather.albedo {
        check_len("albedo", x.len())?;
    }
    let tracker = array.mounting == Mounting::Tracker;
    if tracker && weather.tracker_theta.is_none() {
        return Err(RunError::Missing(
            "the rows are trackers: give their rotation at every step (tracker_theta)",
        ));
    }
    let perez = matches!(array.sky, Sky::Perez { .. });
    if perez && weather.dni_extra.is_none() {
        return Err(RunError::Missing(
            "the Perez sky needs the extraterrestrial irradiance at every step (dni_extra, or timestamps)",
        ));
    }
    let columns = columns(array, report)?;
    let inputs = step_inputs(weather, tracker, perez)?;
    let ncol = columns.len().max(1);
    let mut values = vec![f64::NAN; n * columns.len()];
    let night: Vec<bool> = inputs.iter().map(|i| i.is_none()).collect();
    let done = AtomicU64::new(0);
    let total = n as u64;
    progress(0, total);
    let outcome: Vec<(Option<RunError>, RunStats)> = if columns.is_empty() {
        Vec::new()
    } else {
        values
            .par_chunks_mut(CHUNK * ncol)
            .enumerate()
            .map_init(Worker::default, |w, (ci, out)| {
                let mut stats = RunStats::default();
                let first = ci * CHUNK;
                let before = w.stats();
                for (k, row) in out.chunks_mut(ncol).enumerate() {
                    let t = first + k;
                    let Some(inp) = &inputs[t] else { continue };
                    if let Err(source) = w.solve(array, inp) {
                        return (Some(RunError::Geometry { step: t, source }), stats);
                    }
                    stats.daylight += 1;
                    stats.surfaces += w.scene.surfaces.len() as u64;
                    fill(w, array, &columns, row);
                }
                let after = w.stats();
                stats.swaps = after.swaps - before.swaps;
                stats.points = after.points - before.points;
                let d = done.fetch_add(out.len() as u64 / ncol as u64, Ordering::Relaxed);
                progress(d + out.len() as u64 / ncol as u64, total);
                (None, stats)
            })
            .collect()
    };
    let mut stats = RunStats::default();
    for (err, s) in outcome {
        if let Some(e) = err {
            return Err(e);
        }
        stats.daylight += s.daylight;
        stats.surfaces += s.surfaces;
        stats.swaps += s.swaps;
        stats.points += s.points;
    }
    stats.seconds = start.elapsed().as_secs_f64();
    Ok(Results {
        columns,
        steps: n,
        values,
        night,
        stats,
    })
}

/// Each step's input, `None` at night; the first unusable daylight value is an error.
fn step_inputs(
    w: &Weather,
    tracker: bool,
    perez: bool,
) -> Result<Vec<Option<StepInput>>, RunError> {
    let mut out = Vec::with_capacity(w.zenith.len());
    for t in 0..w.zenith.len() {
        let (z, az) = (w.zenith[t], w.azimuth[t]);
        if z.is_nan() || az.is_nan() || z >= 90.0 {
            out.push(None);
            continue;
        }
        let bad = |field, value, why| RunError::Value {
            step: t,
            field,
            value,
            why,
        };
        if !(z >= 0.0) || z.is_infinite() {
            return Err(bad(
                "solar_zenith",
                z,
                "is not an angle in [0, 90) (the sun is up)",
            ));
        }
        if az.is_infinite() {
            return Err(bad("solar_azimuth", az, "is not finite"));
        }
        let dni = w.dni[t];
        let dhi = w.dhi[t];
        let irr_ok = |x: f64| x >= 0.0 && x.is_finite();
        if !irr_ok(dni) {
            return Err(bad(
                "dni",
                dni,
                "is not a finite irradiance ≥ 0 while the sun is up",
            ));
        }
        if !irr_ok(dhi) {
            return Err(bad(
                "dhi",
                dhi,
                "is not a finite irradiance ≥ 0 while the sun is up",
            ));
        }
        let rotation = if tracker {
            let th = w.tracker_theta.map_or(f64::NAN, |x| x[t]);
            if !(th.abs() < 90.0) {
                return Err(bad(
                    "tracker_theta",
                    th,
                    "is not a rotation in (−90°, 90°) while the sun is up",
                ));
            }
            Some(-th.to_radians())
        } else {
            None
        };
        let dni_extra = match w.dni_extra {
            Some(x) => {
                let e = x[t];
                if perez && !(e > 0.0 && e.is_finite()) {
                    return Err(bad("dni_extra", e, "is not a finite irradiance > 0"));
                }
                e
            }
            None => f64::NAN,
        };
        let albedo = match w.albedo {
            Some(x) => {
                let a = x[t];
                if !(0.0..1.0).contains(&a) {
                    return Err(bad("albedo", a, "is not in [0, 1)"));
                }
                Some(a)
            }
            None => None,
        };
        out.push(Some(StepInput {
            zenith: z,
            azimuth: az,
            dni,
            dhi,
            dni_extra,
            rotation,
            albedo,
        }));
    }
    Ok(out)
}

/// One step's row of the table.
fn fill(w: &Worker, array: &PvArray, columns: &[Column], out: &mut [f64]) {
    let surfaces = &w.scene.surfaces[..w.scene.first_ground];
    let tau = array.modules.transmittance;
    let mut c = 0;
    while c < columns.len() {
        // The columns of one face (and cell) follow each other.
        let col = columns[c];
        let mut end = c + 1;
        while end < columns.len()
            && columns[end].row == col.row
            && columns[end].side == col.side
            && columns[end].cell == col.cell
        {
            end += 1;
        }
        let mut len = 0.0;
        for v in out[c..end].iter_mut() {
            *v = 0.0;
        }
        for (s, h) in surfaces.iter().zip(&w.irr) {
            let SurfaceKind::Row { row, side, cell } = s.kind else {
                continue;
            };
            if row != col.row || side != col.side || col.cell.is_some_and(|x| x != cell) {
                continue;
            }
            len += s.length;
            for (k, v) in out[c..end].iter_mut().enumerate() {
                *v += s.length * columns[c + k].quantity.of(h, s.reflectance, tau);
            }
        }
        for v in out[c..end].iter_mut() {
            *v /= len;
        }
        c = end;
    }
}
