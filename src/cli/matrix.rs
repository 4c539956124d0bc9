//! `penumbra matrix`: argument parsing and printing only; the computation is
//! `penumbra::enclosure::matrix`.

use super::paths::{out_text, outln, refuse_same_file};
use penumbra::enclosure::matrix::{self, Enforce, MatrixOptions};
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
defect |A_i F_ij - A_j F_ji| and the largest error estimate. The fast path doubles the number of \
directions until every entry's estimate is below --max-error; --exact cuts θ at every critical \
direction instead (exact up to rounding, for small scenes).",
    after_help = "Example:\n  penumbra matrix room.scene --max-error 1e-6 -o F.csv --npy F.npy"
)]
pub struct Args {
    /// Scene file with surfaces (formats/scene.md).
    pub scene: PathBuf,
    /// Largest error estimate accepted for any entry (fast path).
    #[arg(long, value_name = "E", default_value_t = matrix::DEFAULT_MAX_ERROR, allow_hyphen_values = true)]
    pub max_error: f64,
    /// Integrate exactly between critical directions (slow: E²/2 sweeps for E endpoints).
    #[arg(long)]
    pub exact: bool,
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
    for out in args.output.iter().chain(&args.npy) {
        refuse_same_file(out, &[&args.scene])?;
    }
    let scene = penumbra::scene::load_any(&args.scene)?;
    let opts = MatrixOptions {
        max_error: Some(args.max_error),
        exact: args.exact,
        enforce: args.enforce.map(|e| match e {
            EnforceArg::Reciprocity => Enforce::Reciprocity,
            EnforceArg::Closure => Enforce::Closure,
        }),
        progress: true,
    };
    let m = matrix::compute_scene(&scene, &opts)
        .map_err(|e| super::Error::Request(format!("{}: {e}", args.scene.display())))?;
    let csv = matrix::to_csv(&m);
    if let Some(out) = &args.output {
        penumbra::cache::write_bytes_atomic(out, csv.as_bytes())?;
    }
    if let Some(out) = &args.npy {
        penumbra::cache::write_bytes_atomic(out, &matrix::to_npy(m.k(), &m.f))?;
    }
    let k = m.k();
    let summary = format!(
        "{k} surfaces, {} segments; {} {}; worst reciprocity defect {:e}; largest error \
         estimate {:e}; row sums in [{}, {}]; {:.1} ms",
        scene.segments.len(),
        m.directions,
        if args.exact {
            "panels (exact)"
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
        let rows =
            |v: &[f64]| -> Vec<Vec<f64>> { v.chunks(k.max(1)).map(<[f64]>::to_vec).collect() };
        let v = serde_json::json!({
            "names": m.names,
            "lengths": m.lengths,
            "F": rows(&m.f),
            "error_estimate": rows(&m.error_estimate),
            "row_sums": (0..k).map(|i| m.row_sum(i)).collect::<Vec<_>>(),
            "reciprocity_defect": m.reciprocity_defect(),
            "directions": m.directions,
            "exact": args.exact,
            "max_error": args.max_error,
            "time_s": m.time_s,
        });
        outln!("{v}");
    } else if args.output.is_some() {
        outln!("{summary}");
    } else {
        out_text(&csv)?;
        eprintln!("{summary}");
    }
    Ok(())
}
