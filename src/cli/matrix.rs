//! `penumbra matrix`: argument parsing and printing only; the computation is
//! `penumbra::enclosure::matrix`.

use super::paths::{commit_all, open_outputs, out_bytes, outln};
use super::progress::Bar;
use penumbra::enclosure::matrix::{self, Enforce, MatrixOptions, Method};
use penumbra::enclosure::output::{Csv, Format, Json, MatrixReport, Npy};
use std::path::Path;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum EnforceArg {
    /// Replace A_i F_ij and A_j F_ji by their mean.
    Reciprocity,
    /// Rows sum to 1 with reciprocity kept (closed enclosures with nothing inside).
    Closure,
}

#[derive(clap::Args)]
#[command(
    about = "Every view factor F_ij between the scene's surfaces, from one sweep per direction",
    long_about = "Every view factor F_ij between the surfaces of the scene (the segments marked as \
surfaces in the scene file; every other segment is an occluder, with its transmittance). Surfaces \
are one-sided and opaque: the front (left of a -> b) emits and receives. Prints the K x K matrix as \
CSV (surface, length, row_sum, then F_ij for every j) and a summary with the worst reciprocity \
defect |A_i F_ij - A_j F_ji| and the largest error estimate. --exact follows every swap of two \
segment ends in one kinetic sweep of line space and integrates in closed form (exact up to \
rounding; about E²/2 swaps for E ends); --sampled doubles the number of directions until every \
entry's estimate is below --max-error. By default the exact sweep runs wherever it is predicted to \
cost less than sampling to --max-error.",
    after_help = "Example:\n  penumbra matrix room.scene --max-error 1e-6 -o F.csv --npy F.npy"
)]
pub struct Args {
    /// Scene file with surfaces (formats/scene.md).
    pub scene: PathBuf,
    /// Largest error estimate accepted for any entry (sampled path; refused with --exact).
    #[arg(long, value_name = "E", default_value_t = matrix::DEFAULT_MAX_ERROR, allow_hyphen_values = true, conflicts_with = "exact")]
    pub max_error: f64,
    /// The exact sweep of line space whatever its cost (about E²/2 swaps for E ends).
    #[arg(long, conflicts_with = "sampled")]
    pub exact: bool,
    /// The sampled path whatever its cost.
    #[arg(long)]
    pub sampled: bool,
    /// Impose reciprocity or closure on the result.
    #[arg(long, value_enum)]
    pub enforce: Option<EnforceArg>,
    /// Print one JSON object (names, lengths, F, error_estimate, ...) instead of CSV.
    #[arg(long)]
    pub json: bool,
    /// Write the CSV to this file (atomically) instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Also write F as a NumPy .npy file (<f8, shape (K, K)).
    #[arg(long, value_name = "OUT.npy")]
    pub npy: Option<PathBuf>,
}

pub fn run(args: Args) -> super::Result<()> {
    let outputs: Vec<&Path> = args
        .output
        .iter()
        .chain(&args.npy)
        .map(|p| p.as_path())
        .collect();
    // Every output checked and opened before the (possibly long) computation.
    let mut pending = open_outputs(&outputs, &[&args.scene])?.into_iter();
    let scene = penumbra::scene::load_any(&args.scene)?;
    let opts = MatrixOptions {
        max_error: Some(args.max_error),
        method: method(args.exact, args.sampled),
        enforce: args.enforce.map(|e| match e {
            EnforceArg::Reciprocity => Enforce::Reciprocity,
            EnforceArg::Closure => Enforce::Closure,
        }),
    };
    let m = with_bar(|progress| matrix::compute_scene_with_progress(&scene, &opts, progress))
        .map_err(|e| super::Error::Request(format!("{}: {e}", args.scene.display())))?;
    let csv = Csv.render(&m);
    let npy = args.npy.as_ref().map(|_| Npy.render(&m));
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    if let Some(npy) = &npy {
        writes.extend(pending.next().map(|p| (p, npy.as_slice())));
    }
    commit_all(writes)?;
    let k = m.k();
    let summary = format!(
        "{k} surfaces, {} segments; {} {}; worst reciprocity defect {:e}; largest error \
         estimate {:e}; row sums in [{}, {}]; {:.1} ms",
        scene.segments.len(),
        m.directions,
        if m.exact {
            "swaps (exact)"
        } else {
            "directions"
        },
        m.reciprocity_defect(),
        m.max_error_estimate(),
        (0..k).map(|i| m.row_sum(i)).fold(f64::INFINITY, f64::min),
        (0..k)
            .map(|i| m.row_sum(i))
            .fold(f64::NEG_INFINITY, f64::max),
        m.time_s * 1e3
    );
    if args.json {
        let report = MatrixReport {
            matrix: &m,
            options: &opts,
        };
        out_bytes(&Json.render(&report))?;
    } else if args.output.is_some() {
        outln!("{summary}");
    } else {
        out_bytes(&csv)?;
        eprintln!("{summary}");
    }
    Ok(())
}

/// The method of `--exact` / `--sampled` (neither: the cheaper).
pub fn method(exact: bool, sampled: bool) -> Method {
    match (exact, sampled) {
        (true, _) => Method::Exact,
        (_, true) => Method::Sampled,
        _ => Method::Auto,
    }
}

/// Run a matrix computation with the progress bar drawn from its callback (`solve`
/// computes its matrix with the same bar).
pub fn with_bar<T>(compute: impl FnOnce(matrix::Progress) -> T) -> T {
    let bar = Bar::new("view factors {bar:40} {percent:>3}% {elapsed} (eta {eta})");
    let result = compute(&|done, total| bar.set(done, total));
    bar.finish();
    result
}
