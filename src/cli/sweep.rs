//! `penumbra sweep`: argument parsing and printing only; the sweep, the CSV and the
//! figures are `penumbra::figures::experiment`.

use super::paths::{outln, refuse_same_file};
use super::progress::Bar;
use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::figures::experiment::{self, ExperimentParams};
use penumbra::Segment;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    about = "The paper's experiment: one request at every ε of a grid, as a CSV and two SVG plots",
    long_about = "Answer one request S1 -> S2 at ε_i = eps_max · i / (samples - 1), i = 0 .. samples - 1, \
one query after another, each timed up to --repeat times (the fastest is kept; an ε whose \
queries have taken 0.25 s in all gets no more repeats), and compute the exact \
form factor once from every segment of the cache. Writes into --out-dir: sweep.csv (one row per ε: \
eps, form_factor, error_estimate, abs_error = |F - exact|, clusters_visited, clusters_approximated, \
leaves_opened, segments, time_s, runs), fig6_time_clusters.svg (time and clusters visited against ε, the \
paper's Fig. 6) and fig7_form_factor.svg (form factor against ε with the exact value, the paper's \
Fig. 7). Prints a summary. Times vary from run to run; everything else is deterministic.",
    after_help = "Example:
  penumbra bake scenes/validation.scene -o cache/validation.pbc
  penumbra sweep cache/validation.pbc --s1 0.0,0.5,0.0,-0.5 --s2 3.0,-0.5,3.0,0.5 \\
      --scene scenes/validation.scene --out-dir out"
)]
pub struct Args {
    /// Cache file (written by `penumbra bake`).
    pub cache: PathBuf,
    /// The emitter S1 (X0,Y0,X1,Y1; its front is the left of a -> b).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = super::parse_segment, allow_hyphen_values = true)]
    pub s1: Segment,
    /// The receiver S2 (X0,Y0,X1,Y1).
    #[arg(long, value_name = "X0,Y0,X1,Y1", value_parser = super::parse_segment, allow_hyphen_values = true)]
    pub s2: Segment,
    /// Largest ε of the grid (the paper: 0.04).
    #[arg(long, value_name = "E", default_value_t = ExperimentParams::default().eps_max, allow_hyphen_values = true)]
    pub eps_max: f64,
    /// Number of ε samples, both ends included (the paper: 800). At least 2.
    #[arg(long, value_name = "N", default_value_t = ExperimentParams::default().samples)]
    pub samples: usize,
    /// Refinement criterion compared with ε.
    #[arg(long, value_enum, default_value = "paper")]
    pub criterion: super::CriterionArg,
    /// Folder for sweep.csv and the two SVGs (created if missing).
    #[arg(long, value_name = "DIR", default_value = "out")]
    pub out_dir: PathBuf,
    /// Timing repeats per ε (fewer once an ε has taken 0.25 s); the fastest is kept.
    #[arg(long, value_name = "N", default_value_t = ExperimentParams::default().repeat)]
    pub repeat: usize,
    /// The scene file the cache was baked from: refuse the cache if the scene changed
    /// since (its blake3 differs from the one in the cache header).
    #[arg(long, value_name = "SCENE")]
    pub scene: Option<PathBuf>,
    /// Only open the cache (and compare it with --scene and with the parameters of a
    /// plain `penumbra bake`), print `ok: ...` and exit 0, or exit 1 with an `error:`
    /// line: lets a script bake again only when needed.
    #[arg(long)]
    pub check_only: bool,
}

pub fn run(args: Args) -> super::Result<()> {
    let params = ExperimentParams {
        s1: args.s1,
        s2: args.s2,
        eps_max: args.eps_max,
        samples: args.samples,
        criterion: args.criterion.into(),
        repeat: args.repeat,
    };
    // Parameters first: a typo should not wait for the cache and the exact reference.
    params.validate()?;
    let outputs = [
        args.out_dir.join(experiment::Written::CSV_NAME),
        args.out_dir.join(experiment::Written::FIG6_NAME),
        args.out_dir.join(experiment::Written::FIG7_NAME),
    ];
    let mut inputs = vec![args.cache.as_path()];
    inputs.extend(args.scene.as_deref());
    for out in &outputs {
        refuse_same_file(out, &inputs)?;
    }
    let cache = Cache::open(&args.cache)?;
    if let Some(scene_path) = &args.scene {
        let scene = penumbra::Scene::load(scene_path)?;
        cache
            .check_scene(&scene.hash)
            .map_err(|e| e.in_file(&args.cache))?;
    }
    if args.check_only {
        return report_check_only(&args, &cache);
    }
    let bar = Bar::new("sweeping ε {bar:40} {pos}/{len} {elapsed} (eta {eta})");
    let result = experiment::Experiment::run(&cache, &params, &|done, total| bar.set(done, total));
    bar.finish();
    let s = result?;
    let written = s.write_all(&args.out_dir)?;

    print_summary(&s, &params, &written)
}

/// `--check-only`: the cache opened (and matched its scene); it must also be a bake with
/// the defaults, then one `ok:` line.
fn report_check_only<D: AsRef<[u8]>>(args: &Args, cache: &Cache<D>) -> super::Result<()> {
    // The script that asks bakes with the defaults: a cache baked otherwise is not
    // the one it would make, whatever its scene.
    check_default_params(&args.cache, &cache.params())?;
    match &args.scene {
        Some(scene) => outln!(
            "ok: {} is a bake of {}",
            args.cache.display(),
            scene.display()
        ),
        None => outln!(
            "ok: {} opens (no --scene to compare with)",
            args.cache.display()
        ),
    }
    Ok(())
}

/// The sweep's summary: the exact reference, the largest ε's error and speed-up, the ε
/// that keeps the true error under 1%, and the files written.
fn print_summary(
    s: &experiment::Experiment,
    params: &ExperimentParams,
    written: &experiment::Written,
) -> super::Result<()> {
    let (first, last) = match (s.rows.first(), s.rows.last()) {
        (Some(f), Some(l)) => (f, l),
        // `validate` guarantees at least two rows.
        _ => return Err(super::Error::Request("the sweep produced no rows".into())),
    };
    let exact = s.exact.form_factor;
    outln!(
        "exact F      {exact:.10} (query_exact, {:.3} s); eps = 0 gives {:.10} (|diff| {:.1e})",
        s.exact.time_s,
        first.form_factor,
        s.exact_gap()
    );
    let rel = if exact != 0.0 {
        (last.form_factor - exact).abs() / exact.abs()
    } else {
        f64::NAN
    };
    outln!(
        "eps = {:<7} F {:.10} (true error {:.2}%, estimate {:.3e}), {} clusters visited, {} approximated",
        last.eps,
        last.form_factor,
        100.0 * rel,
        last.error_estimate,
        last.clusters_visited,
        last.clusters_approximated
    );
    outln!(
        "time         {:.3} ms at eps = 0, {:.3} ms at eps = {} ({:.1}x faster); {} clusters visited at eps = 0",
        first.time_s * 1e3,
        last.time_s * 1e3,
        last.eps,
        first.time_s / last.time_s,
        first.clusters_visited
    );
    match s.eps_within(0.01) {
        Some(e) => {
            let at = s
                .rows
                .iter()
                .take_while(|r| r.eps <= e)
                .last()
                .unwrap_or(first);
            outln!(
                "1% error     true error stays under 1% up to eps = {e}: {:.3} ms there ({:.1}x faster than eps = 0)",
                at.time_s * 1e3,
                first.time_s / at.time_s
            );
        }
        None => outln!("1% error     no eps of the grid keeps the true error under 1%"),
    }
    outln!(
        "criterion    {}, {} samples, fastest of up to {} runs each",
        params.criterion.name(),
        params.samples,
        params.repeat
    );
    outln!("wrote        {}", written.csv.display());
    outln!("             {}", written.fig6.display());
    outln!("             {}", written.fig7.display());
    Ok(())
}

/// Refuse a cache whose bake parameters are not [`BakeParams::default`], naming every
/// field that differs.
fn check_default_params(path: &std::path::Path, p: &BakeParams) -> super::Result<()> {
    let d = BakeParams::default();
    let pairs = [
        (
            "leaf_size",
            p.leaf_size.to_string(),
            d.leaf_size.to_string(),
        ),
        (
            "max_depth",
            p.max_depth.to_string(),
            d.max_depth.to_string(),
        ),
        ("n_theta", p.n_theta.to_string(), d.n_theta.to_string()),
        ("n_r", p.n_r.to_string(), d.n_r.to_string()),
        ("k", p.k.to_string(), d.k.to_string()),
        (
            "density_cap",
            p.density_cap.to_string(),
            d.density_cap.to_string(),
        ),
        (
            "r1_scales",
            p.r1_scales.to_string(),
            d.r1_scales.to_string(),
        ),
    ];
    let diff: Vec<String> = pairs
        .iter()
        .filter(|(_, got, want)| got != want)
        .map(|(name, got, want)| format!("{name} {got} (default {want})"))
        .collect();
    if diff.is_empty() {
        return Ok(());
    }
    Err(super::Error::Request(format!(
        "{}: baked with non-default parameters ({}), not what `penumbra bake SCENE` makes; \
         bake it again",
        path.display(),
        diff.join(", ")
    )))
}
