//! The cost of one bifacial-PV time step against the number of rows (docs/design.md
//! §13.7): the B-PV1 tracker array (width 2 m, hub height 1.5 m, gcr 0.3, albedo 0.2,
//! reflectances 0.03 and 0.05, the ground without end, every reflection solved) at 3,
//! 11, 31, 51 and 101 rows, isotropic and Perez skies, over a year of hourly steps.
//!
//! Two figures per row count and sky: the CPU time of one daylight step on one thread
//! (every `STRIDE`-th hour of the year, fastest of `REPEAT` runs: the per-step cost a
//! user pays; CPU time, since on a shared machine the wall time of a thread also counts
//! the other programs' turns), and the whole year on every core (once: its wall time,
//! what a user waits, and its CPU time).
//! Prints a Markdown table and draws `pv_cost.svg` (log-log, milliseconds per step
//! against rows) into the folder given.
//!
//! ```text
//! cargo run --release --example pv_cost -- SERIES.csv [OUT_DIR] [ROWS,...]
//! ```
//! SERIES.csv is a tracker year in the format of `penumbra pv` (formats/pv.md), e.g.
//! pvfactors' Tucson year as scripts/bench/pv.sh prepares it; OUT_DIR defaults to docs/.

use penumbra::pv::{self, Report, Series};
use plotters::prelude::*;
use std::time::Instant;

/// Every STRIDE-th hour is timed on one thread (coprime with 24: every hour of the day).
const STRIDE: usize = 7;
/// Single-thread timings per configuration; the fastest is kept.
const REPEAT: usize = 2;
const FONT: &str = "sans-serif";

fn array(rows: usize, perez: bool) -> pv::PvArray {
    let sky = if perez {
        r#"{"model": "perez", "horizon_band": 15.0}"#
    } else {
        r#"{"model": "isotropic"}"#
    };
    let json = format!(
        r#"{{"penumbra_pv": 1,
        "rows": {{"count": {rows}, "width": 2.0, "height": 1.5, "gcr": 0.3, "axis_azimuth": 0}},
        "mounting": {{"type": "tracker"}},
        "ground": {{"albedo": 0.2, "extent": {{"type": "infinite"}}}},
        "modules": {{"reflectance_front": 0.03, "reflectance_back": 0.05}},
        "sky": {sky}}}"#
    );
    pv::PvArray::parse(json.as_bytes(), "pv_cost array").expect("the study's array is valid")
}

/// Every `stride`-th step of `s`.
fn every(s: &Series, stride: usize) -> Series {
    fn pick<T: Clone>(v: &[T], stride: usize) -> Vec<T> {
        v.iter().step_by(stride).cloned().collect()
    }
    let opt = |v: &Option<Vec<f64>>| v.as_ref().map(|v| pick(v, stride));
    Series {
        timestamps: pick(&s.timestamps, stride),
        zenith: pick(&s.zenith, stride),
        azimuth: pick(&s.azimuth, stride),
        dni: pick(&s.dni, stride),
        dhi: pick(&s.dhi, stride),
        ghi: opt(&s.ghi),
        dni_extra: opt(&s.dni_extra),
        tracker_theta: opt(&s.tracker_theta),
        albedo: opt(&s.albedo),
        lines: pick(&s.lines, stride),
        ignored: s.ignored.clone(),
    }
}

struct Cost {
    rows: usize,
    perez: bool,
    /// CPU seconds per daylight step, one thread.
    step_s: f64,
    surfaces: f64,
    swaps: f64,
    /// Wall seconds of the whole year, every core.
    year_s: f64,
    /// CPU seconds of the whole year.
    year_cpu_s: f64,
    daylight: usize,
}

/// CPU seconds (user and system) of this process so far.
#[cfg(unix)]
fn cpu_seconds() -> f64 {
    // SAFETY: getrusage only writes the struct it is given.
    let mut ru: libc::rusage = unsafe { std::mem::zeroed() };
    unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut ru) };
    let t = |v: libc::timeval| v.tv_sec as f64 + v.tv_usec as f64 * 1e-6;
    t(ru.ru_utime) + t(ru.ru_stime)
}

/// Elsewhere, wall seconds since the first call (the table's "CPU" is then wall time).
#[cfg(not(unix))]
fn cpu_seconds() -> f64 {
    static START: std::sync::OnceLock<Instant> = std::sync::OnceLock::new();
    START.get_or_init(Instant::now).elapsed().as_secs_f64()
}

fn report(rows: usize) -> Report {
    Report {
        rows: Some(vec![rows / 2]),
        cells: false,
        parts: false,
    }
}

fn measure(rows: usize, perez: bool, year: &Series, subset: &Series) -> Cost {
    let a = array(rows, perez);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("a thread pool");
    let mut best = f64::INFINITY;
    let mut stats = None;
    for _ in 0..REPEAT {
        // The calling thread waits while the pool's one thread works: the process's CPU
        // time is that thread's.
        let c0 = cpu_seconds();
        let r = one
            .install(|| a.simulate(&subset.weather(), &report(rows), &|_, _| {}))
            .expect("the year runs");
        best = best.min((cpu_seconds() - c0) / r.stats.daylight as f64);
        stats = Some(r.stats);
    }
    let st = stats.expect("REPEAT > 0");
    let (t0, c0) = (Instant::now(), cpu_seconds());
    let r = a
        .simulate(&year.weather(), &report(rows), &|_, _| {})
        .expect("the year runs");
    let year_s = t0.elapsed().as_secs_f64();
    let year_cpu_s = cpu_seconds() - c0;
    Cost {
        rows,
        perez,
        step_s: best,
        surfaces: st.surfaces as f64 / st.daylight as f64,
        swaps: st.swaps as f64 / st.daylight as f64,
        year_s,
        year_cpu_s,
        daylight: r.stats.daylight,
    }
}

fn draw(costs: &[Cost], out: &std::path::Path) -> Result<(), Box<dyn std::error::Error>> {
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (760, 480)).into_drawing_area();
        root.fill(&WHITE)?;
        let ms: Vec<f64> = costs.iter().map(|c| c.step_s * 1e3).collect();
        let lo = ms.iter().cloned().fold(f64::INFINITY, f64::min) / 1.6;
        let hi = ms.iter().cloned().fold(0.0, f64::max) * 1.6;
        let mut c = ChartBuilder::on(&root)
            .caption(
                "penumbra pv: CPU time of one daylight step (one thread) against rows",
                (FONT, 18),
            )
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(64)
            .build_cartesian_2d((2.5f64..130.0).log_scale(), (lo..hi).log_scale())?;
        c.configure_mesh()
            .x_desc("rows (log scale)")
            .y_desc("CPU ms per daylight step (log scale)")
            .label_style((FONT, 13))
            .draw()?;
        for (perez, colour, name) in [
            (false, RGBColor(31, 119, 180), "isotropic sky"),
            (true, RGBColor(214, 39, 40), "Perez sky"),
        ] {
            let pts: Vec<(f64, f64)> = costs
                .iter()
                .filter(|c| c.perez == perez)
                .map(|c| (c.rows as f64, c.step_s * 1e3))
                .collect();
            c.draw_series(LineSeries::new(pts.clone(), colour.stroke_width(2)))?
                .label(name)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            c.draw_series(pts.into_iter().map(|p| Circle::new(p, 4, colour.filled())))?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperLeft)
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK)
            .label_font((FONT, 13))
            .draw()?;
        root.present()?;
    }
    penumbra::fs::write_atomic(out, svg.as_bytes())?;
    Ok(())
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(path) = args.first() else {
        return Err("usage: pv_cost SERIES.csv [OUT_DIR] [ROWS,...]".into());
    };
    let dir = std::path::PathBuf::from(args.get(1).map_or("docs", |s| s.as_str()));
    let counts: Vec<usize> = match args.get(2) {
        Some(s) => s
            .split(',')
            .map(|x| x.trim().parse())
            .collect::<Result<_, _>>()?,
        None => vec![3, 11, 31, 51, 101],
    };
    let bytes = std::fs::read(path)?;
    let mut costs = Vec::new();
    for perez in [false, true] {
        // The series as the study's arrays read it (trackers along x = 0).
        let year = Series::parse(&bytes, path, &array(3, perez))?;
        let subset = every(&year, STRIDE);
        for &n in &counts {
            let c = measure(n, perez, &year, &subset);
            eprintln!(
                "{n} rows, {}: {:.3} CPU ms/step, year {:.2} s wall, {:.2} s CPU",
                if perez { "Perez" } else { "isotropic" },
                c.step_s * 1e3,
                c.year_s,
                c.year_cpu_s
            );
            costs.push(c);
        }
    }
    println!(
        "| rows | sky | CPU ms per daylight step (1 thread) | surfaces per step | swaps per step | year: wall s ({} threads) | year: CPU s ({} daylight steps) |",
        rayon::current_num_threads(),
        costs.first().map_or(0, |c| c.daylight)
    );
    println!("|---:|---|---:|---:|---:|---:|---:|");
    for c in &costs {
        println!(
            "| {} | {} | {:.3} | {:.0} | {:.0} | {:.2} | {:.2} |",
            c.rows,
            if c.perez { "Perez" } else { "isotropic" },
            c.step_s * 1e3,
            c.surfaces,
            c.swaps,
            c.year_s,
            c.year_cpu_s
        );
    }
    draw(&costs, &dir.join("pv_cost.svg"))?;
    Ok(())
}
