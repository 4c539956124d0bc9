//! The paper's experiment (docs/design.md §6): one request answered at every ε of a grid,
//! with the form factor, the error estimate, the clusters visited and the time of each,
//! written as a CSV and drawn as the paper's Fig. 6 (time and clusters visited against
//! ε) and Fig. 7 (form factor against ε, with the exact value).
//!
//! The queries run one after the other on the calling thread: the figures are about the
//! time of one query, and running them side by side on a shared machine would blur it.
//! Each ε is timed up to `repeat` times and the fastest is kept, since a slower repeat
//! only measures interference; repeats stop early once one ε has taken
//! `REPEAT_BUDGET_S` in all, where that interference is small against the time
//! measured and more repeats would only make the experiment long.
//! Everything but the times is deterministic: the same cache and
//! parameters give the same rows, and the same rows give the same CSV and SVG bytes.
//!
//! The SVGs carry their text as SVG `<text>` (the viewer's own sans-serif font draws
//! it: nothing here needs a font file), and each also says what it shows in its
//! `<title>` and `<desc>`.

use crate::cache::Cache;
use crate::geometry::Segment;
use crate::query::{Answer, Criterion, QueryError, QueryOptions};
use plotters::prelude::*;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Seconds of queries after which an ε gets no further timing repeats.
const REPEAT_BUDGET_S: f64 = 0.25;

/// What the ε experiment runs: one request and the ε grid `ε_i = eps_max · i / (samples − 1)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ExperimentParams {
    /// S1, the segment the form factor F(S1 → S2) is from.
    pub s1: Segment,
    /// S2, the segment it is to.
    pub s2: Segment,
    /// The largest ε of the grid (> 0, finite).
    pub eps_max: f64,
    /// Number of ε samples, in `2..=`[`ExperimentParams::MAX_SAMPLES`].
    pub samples: usize,
    /// The refinement criterion the queries use.
    pub criterion: Criterion,
    /// Timing repeats per ε (at most; see `REPEAT_BUDGET_S`); the fastest is kept.
    pub repeat: usize,
}

impl Default for ExperimentParams {
    /// The paper's experiment on the bundled validation scene: ε in [0, 0.04], 800
    /// samples, the paper's criterion.
    fn default() -> Self {
        ExperimentParams {
            s1: crate::scene::generate::VALIDATION_S1,
            s2: crate::scene::generate::VALIDATION_S2,
            eps_max: 0.04,
            samples: 800,
            criterion: Criterion::Paper,
            repeat: 3,
        }
    }
}

impl ExperimentParams {
    /// Largest accepted number of ε samples (each one is at least one query).
    pub const MAX_SAMPLES: usize = 1_000_000;
    /// Largest accepted number of timing repeats per ε.
    pub const MAX_REPEAT: usize = 1000;

    /// Check the grid and the repeat count (the segments are checked by the query).
    pub fn validate(&self) -> Result<(), ExperimentError> {
        if !(self.eps_max.is_finite() && self.eps_max > 0.0) {
            return Err(ExperimentError::EpsMax(self.eps_max));
        }
        if !(2..=ExperimentParams::MAX_SAMPLES).contains(&self.samples) {
            return Err(ExperimentError::Samples(self.samples));
        }
        if !(1..=ExperimentParams::MAX_REPEAT).contains(&self.repeat) {
            return Err(ExperimentError::Repeat(self.repeat));
        }
        Ok(())
    }

    /// ε of sample `i` (0 at `i = 0`, exactly `eps_max` at the last sample).
    pub fn eps(&self, i: usize) -> f64 {
        let last = self.samples.saturating_sub(1).max(1);
        if i >= last {
            self.eps_max
        } else {
            self.eps_max * i as f64 / last as f64
        }
    }
}

/// Why the ε experiment cannot run or its output cannot be written.
#[derive(Debug, thiserror::Error)]
pub enum ExperimentError {
    /// The largest ε must be a finite number above 0 (the paper sweeps up to 0.04).
    #[error("eps_max (--eps-max) is {0}: give a finite number > 0, e.g. 0.04")]
    EpsMax(f64),
    /// The experiment needs at least the two ends of the ε range.
    #[error("samples (--samples) is {0}: give between 2 and {max} samples", max = ExperimentParams::MAX_SAMPLES)]
    Samples(usize),
    /// Each ε is timed at least once.
    #[error("repeat (--repeat) is {0}: give between 1 and {max} timing repeats", max = ExperimentParams::MAX_REPEAT)]
    Repeat(usize),
    /// A query failed: the request is invalid (fix S1 or S2) or the cache is damaged
    /// where the query followed it (run `penumbra verify CACHE`, bake again).
    #[error("query at eps {eps}: {source}")]
    Query {
        /// The ε of the failed query.
        eps: f64,
        /// Why the query failed.
        #[source]
        source: QueryError,
    },
    /// Writing an output file failed: check that its folder exists and is writable.
    #[error(transparent)]
    Io(#[from] crate::fs::Error),
    /// The plotting backend failed. It only writes to memory, so this is a bug: report
    /// it with the CSV, which is written first.
    #[error("drawing {what} failed: {msg}")]
    Plot {
        /// Which figure: `fig6` or `fig7`.
        what: &'static str,
        /// The backend's error, as debug text.
        msg: String,
    },
}

/// One ε of the experiment.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct Row {
    /// The ε of this row.
    pub eps: f64,
    /// The form factor answered at this ε.
    pub form_factor: f64,
    /// The sampled estimate of the error (docs/design.md §5.1).
    pub error_estimate: f64,
    /// The worst-case line-space bound summed over the approximated clusters.
    pub error_bound: f64,
    /// `|form_factor − exact|`, the true error against [`Cache::query_exact`].
    pub abs_error: f64,
    /// Clusters evaluated or refined (culled ones not counted).
    pub clusters_visited: usize,
    /// Clusters replaced by their mean transmittance.
    pub clusters_approximated: usize,
    /// Leaves whose exact segments entered the integral.
    pub leaves_opened: usize,
    /// Exact segments that entered the integral.
    pub segments: usize,
    /// The fastest of the runs, in seconds.
    pub time_s: f64,
    /// How many times the query was run for this ε (≤ `repeat`).
    pub runs: usize,
}

/// The results of the ε experiment.
#[derive(Clone, Debug, PartialEq)]
pub struct Experiment {
    /// The parameters swept.
    pub params: ExperimentParams,
    /// One row per ε, in increasing ε; `rows[0]` is ε = 0, which approximates nothing.
    pub rows: Vec<Row>,
    /// The exact form factor from every segment of the cache, ignoring the hierarchy
    /// (docs/design.md §2): the reference of `abs_error` and of Fig. 7, and a cross-check
    /// of the ε = 0 row, which must agree with it to about 1e-9.
    pub exact: Answer,
}

impl Experiment {
    /// `|F(ε = 0) − F_exact|`: how far the hierarchical path at ε = 0 is from the
    /// reference (should be ~1e-9 or less).
    pub fn exact_gap(&self) -> f64 {
        self.rows
            .first()
            .map_or(f64::NAN, |r| (r.form_factor - self.exact.form_factor).abs())
    }

    /// The largest ε of the grid up to which every sample has a true error below
    /// `rel · |exact|`: the cheapest threshold that still meets that accuracy on this
    /// request (`None` if even ε = 0 misses it).
    pub fn eps_within(&self, rel: f64) -> Option<f64> {
        let bound = rel * self.exact.form_factor.abs();
        self.rows
            .iter()
            .take_while(|r| r.abs_error < bound)
            .last()
            .map(|r| r.eps)
    }
}

fn answer(
    cache: &Cache<impl AsRef<[u8]>>,
    p: &ExperimentParams,
    eps: f64,
) -> Result<Answer, ExperimentError> {
    let opts = QueryOptions {
        eps,
        criterion: p.criterion,
        target: None,
    };
    cache
        .query(&p.s1, &p.s2, &opts)
        .map_err(|source| ExperimentError::Query { eps, source })
}

/// Run the ε experiment: the exact reference once, then every ε of the grid in order, each
/// timed up to `repeat` times. `progress(done, total)` is called after each ε.
fn run<D: AsRef<[u8]>>(
    cache: &Cache<D>,
    params: &ExperimentParams,
    progress: &dyn Fn(u64, u64),
) -> Result<Experiment, ExperimentError> {
    params.validate()?;
    let exact = cache
        .query_exact(&params.s1, &params.s2)
        .map_err(|source| ExperimentError::Query { eps: 0.0, source })?;
    let total = params.samples as u64;
    let mut rows = Vec::with_capacity(params.samples);
    for i in 0..params.samples {
        let eps = params.eps(i);
        let first = answer(cache, params, eps)?;
        let (mut time_s, mut spent, mut runs) = (first.time_s, first.time_s, 1);
        while runs < params.repeat && spent < REPEAT_BUDGET_S {
            let t = answer(cache, params, eps)?.time_s;
            time_s = time_s.min(t);
            spent += t;
            runs += 1;
        }
        rows.push(Row {
            eps,
            form_factor: first.form_factor,
            error_estimate: first.error_estimate,
            error_bound: first.error_bound,
            abs_error: (first.form_factor - exact.form_factor).abs(),
            clusters_visited: first.clusters_visited,
            clusters_approximated: first.clusters_approximated,
            leaves_opened: first.leaves_opened,
            segments: first.segments,
            time_s,
            runs,
        });
        progress(i as u64 + 1, total);
    }
    Ok(Experiment {
        params: *params,
        rows,
        exact,
    })
}

/// The CSV text: [`Experiment::CSV_HEADER`], then one row per ε. Floats are printed with the
/// shortest decimal that reads back to the same value.
fn csv(experiment: &Experiment) -> String {
    let mut s = String::with_capacity(64 * (experiment.rows.len() + 1));
    s.push_str(Experiment::CSV_HEADER);
    s.push('\n');
    for r in &experiment.rows {
        // Writing to a String cannot fail.
        let _ = writeln!(
            s,
            "{:?},{:?},{:?},{:?},{:?},{},{},{},{},{:?},{}",
            r.eps,
            r.form_factor,
            r.error_estimate,
            r.error_bound,
            r.abs_error,
            r.clusters_visited,
            r.clusters_approximated,
            r.leaves_opened,
            r.segments,
            r.time_s,
            r.runs
        );
    }
    s
}

const WIDTH: u32 = 900;
const PANEL_HEIGHT: u32 = 360;
const FONT: &str = "sans-serif";
const TIME_COLOUR: RGBColor = RGBColor(214, 39, 40);
const VISITED_COLOUR: RGBColor = RGBColor(31, 119, 180);
const APPROX_COLOUR: RGBColor = RGBColor(44, 160, 44);
const FF_COLOUR: RGBColor = RGBColor(31, 119, 180);
const EXACT_COLOUR: RGBColor = RGBColor(0, 0, 0);
const TRUE_ERR_COLOUR: RGBColor = RGBColor(214, 39, 40);
const ESTIMATE_COLOUR: RGBColor = RGBColor(148, 103, 189);
const BOUND_COLOUR: RGBColor = RGBColor(140, 140, 140);

fn plot_err<E: std::fmt::Debug>(what: &'static str) -> impl Fn(E) -> ExperimentError {
    move |e| ExperimentError::Plot {
        what,
        msg: format!("{e:?}"),
    }
}

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
}

/// Put `<title>` and `<desc>` right after the opening `<svg ...>` tag, where viewers
/// and screen readers look for them.
fn with_title(svg: String, title: &str, desc: &str) -> String {
    let Some(end) = svg
        .find("<svg")
        .and_then(|i| svg[i..].find('>').map(|j| i + j + 1))
    else {
        return svg;
    };
    let mut out = String::with_capacity(svg.len() + title.len() + desc.len() + 32);
    out.push_str(&svg[..end]);
    let _ = write!(
        out,
        "\n<title>{}</title>\n<desc>{}</desc>",
        xml_escape(title),
        xml_escape(desc)
    );
    out.push_str(&svg[end..]);
    out
}

/// A y-range that shows `lo..hi` with a margin, and stays a range when they are equal.
fn y_range(lo: f64, hi: f64) -> std::ops::Range<f64> {
    let (lo, hi) = if lo.is_finite() && hi.is_finite() {
        (lo, hi)
    } else {
        (0.0, 1.0)
    };
    let span = hi - lo;
    let pad = if span > 0.0 {
        0.06 * span
    } else {
        0.05 * hi.abs().max(1e-12)
    };
    (lo - pad)..(hi + pad)
}

/// A log-scale range covering the positive finite values of `values` (a decade
/// around 1 if there are none), widened by a fifth of a decade on each side.
fn log_range(values: impl Iterator<Item = f64>) -> std::ops::Range<f64> {
    let (lo, hi) = values
        .filter(|v| v.is_finite() && *v > 0.0)
        .fold((f64::INFINITY, 0.0f64), |(lo, hi), v| {
            (lo.min(v), hi.max(v))
        });
    if !(lo.is_finite() && hi > 0.0) {
        return 0.1..10.0;
    }
    let (lo, hi) = if lo == hi {
        (lo / 2.0, hi * 2.0)
    } else {
        (lo, hi)
    };
    (lo / 1.6)..(hi * 1.6)
}

/// A tick label of a log axis in plain decimals, without the binary noise of the
/// powers of ten (0.1 prints as 0.1, not 0.09999999999999999).
fn decimal_label(v: f64) -> String {
    let digits = (3.0 - v.abs().log10().floor()).clamp(0.0, 12.0) as usize;
    let s = format!("{v:.digits$}");
    if s.contains('.') {
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    } else {
        s
    }
}

fn request_text(p: &ExperimentParams) -> String {
    format!(
        "S1 = ({:?}, {:?})-({:?}, {:?}), S2 = ({:?}, {:?})-({:?}, {:?}), criterion {}, {} samples of eps in [0, {:?}], time = fastest of up to {} runs",
        p.s1.a.x, p.s1.a.y, p.s1.b.x, p.s1.b.y, p.s2.a.x, p.s2.a.y, p.s2.b.x, p.s2.b.y,
        p.criterion.name(), p.samples, p.eps_max, p.repeat
    )
}

fn legend_line(colour: RGBColor) -> impl Fn((i32, i32)) -> PathElement<(i32, i32)> {
    move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
}

/// Fig. 6: query time (ms, log scale, top panel) and clusters visited and approximated
/// (bottom panel) against ε. The time spans orders of magnitude between ε = 0 and a
/// coarse cut, which a linear axis would flatten to zero.
fn fig6_svg(experiment: &Experiment) -> Result<String, ExperimentError> {
    const WHAT: &str = "fig6";
    let rows = &experiment.rows;
    let x = 0.0..experiment.params.eps_max;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH, 2 * PANEL_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(WHAT))?;
        let (top, bottom) = root.split_vertically(PANEL_HEIGHT);

        let t = log_range(rows.iter().map(|r| r.time_s * 1e3));
        let mut c = ChartBuilder::on(&top)
            .caption("Query time against eps (Fig. 6)", (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x.clone(), t.log_scale())
            .map_err(plot_err(WHAT))?;
        c.configure_mesh()
            .x_desc("eps")
            .y_desc("time (ms, log scale)")
            .y_label_formatter(&|v| decimal_label(*v))
            .label_style((FONT, 13))
            .draw()
            .map_err(plot_err(WHAT))?;
        c.draw_series(LineSeries::new(
            rows.iter()
                .filter(|r| r.time_s > 0.0)
                .map(|r| (r.eps, r.time_s * 1e3)),
            TIME_COLOUR.stroke_width(2),
        ))
        .map_err(plot_err(WHAT))?
        .label("time of one query (ms)")
        .legend(legend_line(TIME_COLOUR));
        legend(&mut c, SeriesLabelPosition::UpperRight, WHAT)?;

        let n_max = rows
            .iter()
            .map(|r| r.clusters_visited.max(r.clusters_approximated))
            .max()
            .unwrap_or(0);
        let mut c = ChartBuilder::on(&bottom)
            .caption("Clusters visited against eps (Fig. 6)", (FONT, 20))
            .margin(12)
            .x_label_area_size(40)
            .y_label_area_size(70)
            .build_cartesian_2d(x, 0.0..y_range(0.0, n_max as f64).end)
            .map_err(plot_err(WHAT))?;
        c.configure_mesh()
            .x_desc("eps")
            .y_desc("clusters")
            .y_label_formatter(&|v| format!("{v:.0}"))
            .label_style((FONT, 13))
            .draw()
            .map_err(plot_err(WHAT))?;
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.eps, r.clusters_visited as f64)),
            VISITED_COLOUR.stroke_width(2),
        ))
        .map_err(plot_err(WHAT))?
        .label("clusters visited")
        .legend(legend_line(VISITED_COLOUR));
        c.draw_series(LineSeries::new(
            rows.iter().map(|r| (r.eps, r.clusters_approximated as f64)),
            APPROX_COLOUR.stroke_width(2),
        ))
        .map_err(plot_err(WHAT))?
        .label("clusters approximated (by their mean transmittance)")
        .legend(legend_line(APPROX_COLOUR));
        legend(&mut c, SeriesLabelPosition::UpperRight, WHAT)?;
        root.present().map_err(plot_err(WHAT))?;
    }
    let desc = format!(
        "Top: time of one query in milliseconds (red, log scale) against the threshold eps. \
         Bottom: clusters visited (blue) and clusters approximated by their mean transmittance \
         (green) against eps. {}.",
        request_text(&experiment.params)
    );
    Ok(with_title(
        out,
        "penumbra: query time and clusters visited against eps (the paper's Fig. 6)",
        &desc,
    ))
}

/// Fig. 7: the form factor against ε with a horizontal line at the exact value (top),
/// and the true error |F − exact| with the reported error estimate (bottom, log scale;
/// zeros cannot be drawn on it and are left out).
fn fig7_svg(experiment: &Experiment) -> Result<String, ExperimentError> {
    let exact = experiment.exact.form_factor;
    let mut out = String::new();
    {
        let root = SVGBackend::with_string(&mut out, (WIDTH, 2 * PANEL_HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(plot_err(FIG7))?;
        let (top, bottom) = root.split_vertically(PANEL_HEIGHT);
        fig7_form_factor(&top, experiment)?;
        fig7_errors(&bottom, experiment)?;
        root.present().map_err(plot_err(FIG7))?;
    }
    let desc = format!(
        "Top: the form factor from S1 to S2 (blue) against the threshold eps, and the exact form \
         factor {exact:?} (black horizontal line). Bottom, log scale: the true error |F - exact| \
         (red), the sampled error estimate reported with each answer (purple) and the \
         worst-case bound (grey); zero values are not drawn. {}.",
        request_text(&experiment.params)
    );
    Ok(with_title(
        out,
        "penumbra: form factor against eps (the paper's Fig. 7)",
        &desc,
    ))
}

/// What a failure to draw Fig. 7 names.
const FIG7: &str = "fig7";

/// One panel of a figure, drawn into the figure's SVG text.
type Panel<'a> = DrawingArea<SVGBackend<'a>, plotters::coord::Shift>;

/// The legend box of every panel, at `at`.
fn legend<'a, DB: DrawingBackend + 'a, CT: plotters::coord::CoordTranslate>(
    c: &mut ChartContext<'a, DB, CT>,
    at: SeriesLabelPosition,
    what: &'static str,
) -> Result<(), ExperimentError> {
    c.configure_series_labels()
        .position(at)
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .label_font((FONT, 13))
        .draw()
        .map_err(plot_err(what))
}

/// Fig. 7's top panel: the form factor at each ε and the exact one.
fn fig7_form_factor(area: &Panel<'_>, experiment: &Experiment) -> Result<(), ExperimentError> {
    let rows = &experiment.rows;
    let exact = experiment.exact.form_factor;
    let lo = rows.iter().map(|r| r.form_factor).fold(exact, f64::min);
    let hi = rows.iter().map(|r| r.form_factor).fold(exact, f64::max);
    let x = 0.0..experiment.params.eps_max;
    let mut c = ChartBuilder::on(area)
        .caption("Form factor against eps (Fig. 7)", (FONT, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(x.clone(), y_range(lo, hi))
        .map_err(plot_err(FIG7))?;
    c.configure_mesh()
        .x_desc("eps")
        .y_desc("form factor")
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_err(FIG7))?;
    c.draw_series(LineSeries::new(
        [(x.start, exact), (x.end, exact)],
        EXACT_COLOUR.stroke_width(1),
    ))
    .map_err(plot_err(FIG7))?
    .label(format!("exact {exact:.10}"))
    .legend(legend_line(EXACT_COLOUR));
    c.draw_series(LineSeries::new(
        rows.iter().map(|r| (r.eps, r.form_factor)),
        FF_COLOUR.stroke_width(2),
    ))
    .map_err(plot_err(FIG7))?
    .label("form factor at eps")
    .legend(legend_line(FF_COLOUR));
    legend(&mut c, SeriesLabelPosition::LowerRight, FIG7)
}

/// A curve of a panel: the value of a row it draws, its colour, width and label.
type Curve = (fn(&Row) -> f64, RGBColor, u32, &'static str);

/// Fig. 7's bottom panel, log scale: the error estimate, the worst-case bound and the
/// true error at each ε, drawn alike; a value that is not positive cannot be drawn on
/// the log scale and is left out.
fn fig7_errors(area: &Panel<'_>, experiment: &Experiment) -> Result<(), ExperimentError> {
    let rows = &experiment.rows;
    let e = log_range(
        rows.iter()
            .flat_map(|r| [r.abs_error, r.error_estimate, r.error_bound]),
    );
    let mut c = ChartBuilder::on(area)
        .caption("Error against eps", (FONT, 20))
        .margin(12)
        .x_label_area_size(40)
        .y_label_area_size(90)
        .build_cartesian_2d(0.0..experiment.params.eps_max, e.log_scale())
        .map_err(plot_err(FIG7))?;
    c.configure_mesh()
        .x_desc("eps")
        .y_desc("error (log scale)")
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .label_style((FONT, 13))
        .draw()
        .map_err(plot_err(FIG7))?;
    let curves: [Curve; 3] = [
        (
            |r| r.error_estimate,
            ESTIMATE_COLOUR,
            2,
            "error estimate (sampled)",
        ),
        (
            |r| r.error_bound,
            BOUND_COLOUR,
            1,
            "worst-case bound (sum of line-space bounds)",
        ),
        (
            |r| r.abs_error,
            TRUE_ERR_COLOUR,
            2,
            "true error |F - exact|",
        ),
    ];
    for (value, colour, width, label) in curves {
        c.draw_series(LineSeries::new(
            rows.iter()
                .filter(|r| value(r).is_finite() && value(r) > 0.0)
                .map(|r| (r.eps, value(r))),
            colour.stroke_width(width),
        ))
        .map_err(plot_err(FIG7))?
        .label(label)
        .legend(legend_line(colour));
    }
    legend(&mut c, SeriesLabelPosition::LowerRight, FIG7)
}

/// The paths that [`Experiment::write_all`] wrote.
#[derive(Clone, Debug, PartialEq)]
pub struct Written {
    /// The CSV ([`Written::CSV_NAME`]).
    pub csv: PathBuf,
    /// Fig. 6 ([`Written::FIG6_NAME`]).
    pub fig6: PathBuf,
    /// Fig. 7 ([`Written::FIG7_NAME`]).
    pub fig7: PathBuf,
}

/// Atomic (temp file + rename): a full disk leaves the previous file whole.
fn write_file(path: &Path, text: &str) -> Result<(), ExperimentError> {
    Ok(crate::fs::write_atomic(path, text.as_bytes())?)
}

/// Write [`Written::CSV_NAME`], [`Written::FIG6_NAME`] and [`Written::FIG7_NAME`] into `dir` (created if missing),
/// the CSV first so that the numbers survive a plotting failure.
fn write_all(experiment: &Experiment, dir: &Path) -> Result<Written, ExperimentError> {
    std::fs::create_dir_all(dir).map_err(|e| crate::fs::Error::io(dir, e))?;
    let w = Written {
        csv: dir.join(Written::CSV_NAME),
        fig6: dir.join(Written::FIG6_NAME),
        fig7: dir.join(Written::FIG7_NAME),
    };
    write_file(&w.csv, &csv(experiment))?;
    write_file(&w.fig6, &fig6_svg(experiment)?)?;
    write_file(&w.fig7, &fig7_svg(experiment)?)?;
    Ok(w)
}

impl Written {
    /// File name of the CSV that [`Experiment::write_all`] writes in the output folder.
    pub const CSV_NAME: &str = "sweep.csv";
    /// File name of Fig. 6 (time and clusters visited against ε).
    pub const FIG6_NAME: &str = "fig6_time_clusters.svg";
    /// File name of Fig. 7 (form factor against ε, with the exact value).
    pub const FIG7_NAME: &str = "fig7_form_factor.svg";
}

// The experiment's verbs: run it, then print or draw what it measured.
impl Experiment {
    /// The CSV columns, in order. `abs_error` is `|form_factor − exact|` against
    /// [`Cache::query_exact`].
    pub const CSV_HEADER: &str = "eps,form_factor,error_estimate,error_bound,abs_error,clusters_visited,clusters_approximated,leaves_opened,segments,time_s,runs";

    /// Run the ε experiment: the exact reference once, then every ε of the grid in
    /// order, each timed up to `repeat` times. `progress(done, total)` is called after
    /// each ε.
    pub fn run<D: AsRef<[u8]>>(
        cache: &Cache<D>,
        params: &ExperimentParams,
        progress: &dyn Fn(u64, u64),
    ) -> Result<Experiment, ExperimentError> {
        run(cache, params, progress)
    }

    /// The CSV text: [`Experiment::CSV_HEADER`], then one row per ε. Floats are printed
    /// with the shortest decimal that reads back to the same value.
    pub fn csv(&self) -> String {
        csv(self)
    }

    /// The paper's Fig. 6 as SVG: time and clusters visited against ε.
    pub fn fig6_svg(&self) -> Result<String, ExperimentError> {
        fig6_svg(self)
    }

    /// The paper's Fig. 7 as SVG: the form factor against ε, with the exact value, the
    /// true error, the estimate and the bound.
    pub fn fig7_svg(&self) -> Result<String, ExperimentError> {
        fig7_svg(self)
    }

    /// Write [`Written::CSV_NAME`], [`Written::FIG6_NAME`] and [`Written::FIG7_NAME`]
    /// into `dir` (created if missing), each atomically, the CSV first so that the
    /// numbers survive a plotting failure.
    pub fn write_all(&self, dir: &Path) -> Result<Written, ExperimentError> {
        write_all(self, dir)
    }
}
