//! `penumbra pv`: argument parsing and printing only; the model is `penumbra::pv`.

use super::paths::{commit_all, open_outputs, out_bytes};
use super::progress::Bar;
use penumbra::pv::{self, Report};
use std::path::{Path, PathBuf};

#[derive(clap::Args)]
#[command(
    about = "Bifacial PV over a time series: irradiance on the rows' fronts and backs",
    long_about = "Irradiance on both faces of the rows of a PV array (fixed tilt or single-axis \
trackers) at every step of a time series, from exact beam shadows and exact view factors in the \
rows' cross-section: rows as two-sided plates over flat, sloped or polyline ground (infinite, or \
cut at given x as pvfactors does), an isotropic or Perez sky, and every reflection between rows and \
ground (or one, from the ground). The array is a JSON file (formats/pv.md); the series a CSV with a \
header naming its columns: solar_zenith, solar_azimuth (degrees, azimuth clockwise from north), \
dni, dhi (W/m²), and for trackers tracker_theta (pvlib's sign: positive turns the front towards \
axis_azimuth + 90°) or surface_tilt and surface_azimuth; optionally timestamp (YYYY-MM-DD..., \
needed by the Perez sky unless dni_extra is given), ghi, albedo, dni_extra. A step with the sun at \
or below the horizon (zenith ≥ 90 or NaN) is a night: its values are NaN. Prints per step and per \
row face the incident, absorbed and reflected irradiance (W/m²; --parts adds direct, circumsolar, \
horizon, isotropic, ground- and row-reflected, --cells each cell of each face) as CSV.",
    after_help = "Examples:\n  penumbra pv scenes/pv/tracker.json scenes/pv/clear-day.csv -o out.csv\n  \
penumbra pv array.json year.csv --rows 15 --parts --npy out.npy --summary out.json\n  \
penumbra pv array.json year.csv --rows 1 --svg step.svg --svg-step 12 -o out.csv"
)]
pub struct Args {
    /// The array (JSON, formats/pv.md).
    pub array: PathBuf,
    /// The time series (CSV with a header).
    pub series: PathBuf,
    /// Write the CSV to this file (atomically) instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Also write the table as NumPy .npy (<f8, shape (steps, columns): the CSV's columns
    /// after timestamp and night).
    #[arg(long, value_name = "OUT.npy")]
    pub npy: Option<PathBuf>,
    /// Also write a JSON summary (columns' sums, means and maxima, counts, time).
    #[arg(long, value_name = "OUT.json")]
    pub summary: Option<PathBuf>,
    /// The rows to report, 0-based, comma-separated (default: all).
    #[arg(long, value_name = "LIST", value_delimiter = ',')]
    pub rows: Option<Vec<usize>>,
    /// Also report every cell of each face.
    #[arg(long)]
    pub cells: bool,
    /// Also report the parts of the incident irradiance.
    #[arg(long)]
    pub parts: bool,
    /// Draw one step as SVG: rows, shadows and the irradiance on the back of the
    /// observed row (the first of --rows, else the middle row).
    #[arg(long, value_name = "OUT.svg")]
    pub svg: Option<PathBuf>,
    /// The step to draw (0-based; default: the daylight step in the middle of the series).
    #[arg(long, value_name = "N", requires = "svg")]
    pub svg_step: Option<usize>,
    /// Metres of bar per W/m² in the picture.
    #[arg(long, value_name = "M", default_value_t = 0.01, requires = "svg")]
    pub svg_bar_scale: f64,
}

/// Largest input accepted before reading: the formats' caps.
fn read(path: &Path, cap: u64) -> super::Result<Vec<u8>> {
    let io = |e| super::Error::Lib(Box::new(penumbra::Error::io(path, e)));
    let meta = std::fs::metadata(path).map_err(io)?;
    if meta.is_dir() {
        return Err(io(std::io::Error::new(
            std::io::ErrorKind::InvalidInput,
            "is a directory, not an input file",
        )));
    }
    if meta.len() > cap {
        return Err(super::Error::Request(format!(
            "{}:1:1: file is {} bytes, more than the limit of {cap} bytes",
            path.display(),
            meta.len()
        )));
    }
    std::fs::read(path).map_err(io)
}

pub fn run(args: Args) -> super::Result<()> {
    let outputs: Vec<&Path> = args
        .output
        .iter()
        .chain(&args.npy)
        .chain(&args.summary)
        .chain(&args.svg)
        .map(|p| p.as_path())
        .collect();
    let mut pending = open_outputs(&outputs, &[&args.array, &args.series])?.into_iter();
    let req = |m: String| super::Error::Request(m);
    if !(args.svg_bar_scale > 0.0 && args.svg_bar_scale.is_finite()) {
        return Err(req(format!(
            "--svg-bar-scale {}: give a positive number of metres per W/m²",
            args.svg_bar_scale
        )));
    }
    let array_name = args.array.display().to_string();
    let array = pv::PvArray::parse(
        &read(&args.array, pv::PvArray::MAX_FILE_BYTES)?,
        &array_name,
    )
    .map_err(|e| req(e.to_string()))?;
    let series_name = args.series.display().to_string();
    let series = pv::Series::parse(
        &read(&args.series, pv::Series::MAX_FILE_BYTES)?,
        &series_name,
        &array,
    )
    .map_err(|e| req(e.to_string()))?;
    if !series.ignored.is_empty() {
        eprintln!(
            "note: {series_name}: ignoring columns {} (known: {})",
            series.ignored.join(", "),
            pv::Series::COLUMNS.join(", ")
        );
    }
    let report = Report {
        rows: args.rows.clone(),
        cells: args.cells,
        parts: args.parts,
    };
    let locate = |e: pv::RunError| -> super::Error {
        match e.step() {
            Some(t) => {
                let line = series.lines.get(t).copied().unwrap_or(1);
                let ts = series.timestamps.get(t).filter(|x| !x.is_empty());
                let when = ts.map_or(String::new(), |x| format!(" ({x})"));
                req(format!("{series_name}:{line}:1: {e}{when}"))
            }
            None => req(format!("{array_name}: {e}")),
        }
    };
    let bar = Bar::new("pv {bar:40} {pos}/{len} steps {elapsed}");
    let results = array.simulate(&series.weather(), &report, &|d, t| bar.set(d, t));
    bar.finish();
    let results = results.map_err(locate)?;
    let csv = results.csv(&series.timestamps);
    let npy = args.npy.as_ref().map(|_| results.npy());
    let summary = args.summary.as_ref().map(|_| {
        results.summary_json(&[
            ("array", array_name.clone()),
            ("series", series_name.clone()),
        ])
    });
    let picture = match &args.svg {
        None => None,
        Some(_) => Some(picture(&args, &array, &series, &results).map_err(locate)?),
    };
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    for bytes in [&npy, &summary, &picture].into_iter().flatten() {
        writes.extend(pending.next().map(|p| (p, bytes.as_slice())));
    }
    commit_all(writes)?;
    if args.output.is_none() {
        out_bytes(&csv)?;
    }
    let st = &results.stats;
    eprintln!(
        "{} steps ({} daylight) in {:.3} s; {:.1} surfaces per step, {} sweep swaps",
        results.steps,
        st.daylight,
        st.seconds,
        if st.daylight > 0 {
            st.surfaces as f64 / st.daylight as f64
        } else {
            0.0
        },
        st.swaps
    );
    Ok(())
}

fn picture(
    args: &Args,
    array: &pv::PvArray,
    series: &pv::Series,
    results: &pv::Results,
) -> Result<Vec<u8>, pv::RunError> {
    let daylight: Vec<usize> = (0..results.steps).filter(|&t| !results.night[t]).collect();
    let step = match args.svg_step {
        Some(t) => t,
        None => daylight.get(daylight.len() / 2).copied().unwrap_or(0),
    };
    let bad = |why: &'static str| pv::RunError::Value {
        step,
        field: "--svg-step",
        value: step as f64,
        why,
    };
    if step >= results.steps {
        return Err(bad("is past the last step"));
    }
    if results.night[step] {
        return Err(bad("is a night: there is nothing to draw"));
    }
    let w = series.weather();
    let input = pv::StepInput {
        zenith: w.zenith[step],
        azimuth: w.azimuth[step],
        dni: w.dni[step],
        dhi: w.dhi[step],
        dni_extra: w.dni_extra.map_or(f64::NAN, |x| x[step]),
        rotation: w.tracker_theta.map(|x| -x[step].to_radians()),
        albedo: w.albedo.map(|x| x[step]),
    };
    let sol = array
        .step(&input)
        .map_err(|source| pv::RunError::Geometry { step, source })?;
    let observed = args
        .rows
        .as_ref()
        .and_then(|r| r.first().copied())
        .unwrap_or(array.rows.len() / 2);
    let opts = pv::PictureOptions {
        width: 1200,
        observed_row: observed,
        bar_scale: args.svg_bar_scale,
    };
    sol.svg(&opts)
        .map(String::into_bytes)
        .map_err(|_| bad("could not be drawn"))
}
