//! `penumbra matrix`: argument parsing and printing only; the computation is
//! `penumbra::enclosure::matrix`.

use super::paths::{commit_all, open_outputs, out_bytes, outln};
use super::progress::Bar;
use penumbra::enclosure::matrix::{self, Enforce, MatrixOptions, Method};
use penumbra::enclosure::output::{Csv, Format, Json, MatrixReport, Mtx, Npy};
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
    after_help = "Examples:\n  penumbra matrix room.scene --max-error 1e-6 -o F.csv --npy F.npy\n  \
penumbra matrix big.scene --max-error 1e-4 -o F.csv --mtx F.mtx\n\n\
The matrix is computed and held dense: scenes of more than 16384 surfaces are refused \
up front, with the memory a dense K x K matrix would need (combine= surfaces into \
fewer, or split the scene)."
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
    /// Also write F as a sparse Matrix Market file (coordinate real general, only the
    /// entries that are not 0; scipy.io.mmread, Julia, MATLAB read it).
    #[arg(long, value_name = "OUT.mtx")]
    pub mtx: Option<PathBuf>,
    /// Sweep only the directions θ0 + t, t in [LO, HI) (radians, 0 <= LO < HI <= pi), and
    /// write their raw sums to --partial: ranges that partition [0, pi), computed apart
    /// (other processes, other machines), give the exact matrix with --from-partials.
    #[arg(long, value_name = "LO,HI", value_parser = parse_range, requires = "partial", conflicts_with_all = ["sampled", "from_partials"])]
    pub theta_range: Option<(f64, f64)>,
    /// The file the partial matrix of --theta-range is written to (formats/partial.md).
    #[arg(long, value_name = "OUT.part", requires = "theta_range", conflicts_with_all = ["output", "npy", "mtx", "enforce"])]
    pub partial: Option<PathBuf>,
    /// Add the partial matrices of --theta-range ranges that partition [0, pi) into the
    /// exact matrix of SCENE (the scene they were computed on), printed and written as
    /// without them.
    #[arg(long, value_name = "FILE.part", num_args = 1.., conflicts_with_all = ["exact", "sampled"])]
    pub from_partials: Vec<PathBuf>,
}

/// `LO,HI`: two numbers.
fn parse_range(s: &str) -> Result<(f64, f64), String> {
    let (lo, hi) = s.split_once(',').ok_or_else(|| {
        format!("'{s}': give the range as LO,HI (radians), e.g. 0,1.5707963267948966")
    })?;
    let num = |x: &str| {
        x.trim()
            .parse::<f64>()
            .map_err(|_| format!("'{x}' in '{s}' is not a number"))
    };
    Ok((num(lo)?, num(hi)?))
}

pub fn run(args: Args) -> super::Result<()> {
    if let (Some(range), Some(out)) = (args.theta_range, &args.partial) {
        return run_partial(&args, range, out);
    }
    let outputs: Vec<&Path> = args
        .output
        .iter()
        .chain(&args.npy)
        .chain(&args.mtx)
        .map(|p| p.as_path())
        .collect();
    // Every output checked and opened before the (possibly long) computation.
    let kinds: Vec<(&Path, &str)> = (args.output.iter().map(|p| (p.as_path(), "csv")))
        .chain(args.npy.iter().map(|p| (p.as_path(), "npy")))
        .chain(args.mtx.iter().map(|p| (p.as_path(), "mtx")))
        .collect();
    check_output_paths(&kinds)?;
    let mut pending = open_outputs(&outputs, &[&args.scene])?.into_iter();
    let scene = penumbra::Scene::load(&args.scene)?;
    let opts = MatrixOptions {
        max_error: Some(args.max_error),
        method: method(args.exact, args.sampled),
        enforce: args.enforce.map(|e| match e {
            EnforceArg::Reciprocity => Enforce::Reciprocity,
            EnforceArg::Closure => Enforce::Closure,
        }),
        ..Default::default()
    };
    if opts.method == Method::Exact {
        warn_if_long(&args.scene, &scene);
    }
    let m = compute(&args, &scene, &opts)?;
    warn_if_not_closed(&args.scene, &scene, &m);
    let csv = Csv.render(&m);
    let npy = args.npy.as_ref().map(|_| Npy.render(&m));
    let mtx = args.mtx.as_ref().map(|_| Mtx.render(&m));
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    if let Some(npy) = &npy {
        writes.extend(pending.next().map(|p| (p, npy.as_slice())));
    }
    if let Some(mtx) = &mtx {
        writes.extend(pending.next().map(|p| (p, mtx.as_slice())));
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

/// The matrix of the scene: computed here, or finished from `--from-partials`.
fn compute(
    args: &Args,
    scene: &penumbra::Scene,
    opts: &MatrixOptions,
) -> super::Result<matrix::Matrix> {
    if args.from_partials.is_empty() {
        with_bar(|progress| {
            matrix::compute_scene(
                scene,
                &MatrixOptions {
                    progress,
                    ..opts.clone()
                },
            )
        })
        .map_err(|e| super::Error::Request(format!("{}: {e}", args.scene.display())))
    } else {
        let partials = args
            .from_partials
            .iter()
            .map(|p| read_partial(p))
            .collect::<super::Result<Vec<_>>>()?;
        matrix::finish(scene, &partials, opts).map_err(|e| {
            super::Error::Request(format!(
                "{} with {} partials: {e}",
                args.scene.display(),
                partials.len()
            ))
        })
    }
}

/// `--theta-range` with `--partial`: one range's raw sums, written atomically.
fn run_partial(args: &Args, (lo, hi): (f64, f64), out: &Path) -> super::Result<()> {
    check_output_paths(&[(out, "part")])?;
    let mut pending = open_outputs(&[out], &[&args.scene])?.into_iter();
    let scene = penumbra::Scene::load(&args.scene)?;
    warn_if_long(&args.scene, &scene);
    let p = with_bar(|progress| {
        matrix::matrix_partial(
            &scene,
            lo,
            hi,
            &MatrixOptions {
                progress,
                ..Default::default()
            },
        )
    })
    .map_err(|e| super::Error::Request(format!("{}: {e}", args.scene.display())))?;
    let bytes = p.to_bytes();
    commit_all(
        pending
            .next()
            .map(|w| (w, bytes.as_slice()))
            .into_iter()
            .collect(),
    )?;
    outln!(
        "partial matrix of {} surfaces over t in [{lo}, {hi}): {} swaps (exact), {:.1} ms; \
         written to {}",
        p.k(),
        p.swaps(),
        p.time_s() * 1e3,
        out.display()
    );
    Ok(())
}

/// A partial matrix file, read whole after checking its size against the largest valid
/// one (formats/partial.md, P-SIZE).
fn read_partial(path: &Path) -> super::Result<matrix::PartialMatrix> {
    let fail = |what: String| super::Error::Request(format!("{}: {what}", path.display()));
    let meta = std::fs::metadata(path).map_err(|e| fail(e.to_string()))?;
    if !meta.is_file() {
        return Err(fail("not a regular file".into()));
    }
    let k = matrix::MAX_SURFACES as u64;
    let largest = 88 + 8 * (k * (k - 1) / 2) + 32;
    if meta.len() > largest {
        return Err(fail(format!(
            "{} bytes, more than any partial matrix ({largest} bytes at {k} surfaces)",
            meta.len()
        )));
    }
    let bytes = std::fs::read(path).map_err(|e| fail(e.to_string()))?;
    matrix::PartialMatrix::from_bytes(&bytes).map_err(|e| fail(e.to_string()))
}

/// Refuse, with what is wrong and where, an output path that lies under a file
/// (`afile/F.mtx`): the system's own word for it is "Not a directory", about a path it
/// does not name. (A path that names a folder, ending in `/`, is the atomic writer's
/// rule: `penumbra::fs`, `FolderPath`.)
fn check_output_paths(outputs: &[(&Path, &str)]) -> super::Result<()> {
    for &(out, _) in outputs {
        for dir in out.ancestors().skip(1) {
            if dir.as_os_str().is_empty() {
                break;
            }
            if let Ok(meta) = std::fs::metadata(dir) {
                if !meta.is_dir() {
                    return Err(super::Error::Request(format!(
                        "{}: {} is a file, not a folder, so nothing can be written under \
                         it: give a path in a folder",
                        out.display(),
                        dir.display()
                    )));
                }
                break;
            }
        }
    }
    Ok(())
}

/// Predicted seconds of one core past which an exact sweep is announced before it runs.
const WARN_EXACT_CPU_S: f64 = 30.0;

/// A `warning:` line before an exact sweep predicted to run long (its cost from the
/// scene's geometry, `matrix::exact_cost`); a sweep beyond the library's limit is
/// refused by the computation itself.
fn warn_if_long(path: &Path, scene: &penumbra::Scene) {
    if let Ok(cost) = matrix::exact_cost(scene) {
        if cost.cpu_s > WARN_EXACT_CPU_S && cost.cpu_s <= matrix::MAX_EXACT_CPU_S {
            eprintln!(
                "warning: {}: the exact sweep follows {cost}, shared by {} threads",
                path.display(),
                rayon::current_num_threads()
            );
        }
    }
}

/// The view factor options of a command that computes the matrix on its way (`heat`,
/// `solve`): `--max-error` (default the matrix's), `--exact` / `--sampled`.
pub fn view_factor_options(
    max_error: Option<f64>,
    exact: bool,
    sampled: bool,
) -> MatrixOptions<'static> {
    MatrixOptions {
        max_error: Some(max_error.unwrap_or(matrix::DEFAULT_MAX_ERROR)),
        method: method(exact, sampled),
        ..Default::default()
    }
}

/// The method of `--exact` / `--sampled` (neither: the cheaper).
pub fn method(exact: bool, sampled: bool) -> Method {
    match (exact, sampled) {
        (true, _) => Method::Exact,
        (_, true) => Method::Sampled,
        _ => Method::Auto,
    }
}

/// Rows at most printed by [`warn_if_not_closed`]; the rest are counted.
const MAX_WARNED_ROWS: usize = 5;

/// One `warning:` line on stderr per row (a few at most) of a scene marked
/// `enclosure=1` whose sum contradicts the claim (`matrix::enclosure_defects`); the
/// exit status stays 0 (`solve` warns the same way).
pub fn warn_if_not_closed(
    path: &Path,
    scene: &penumbra::Scene,
    m: &penumbra::enclosure::matrix::Matrix,
) {
    let defects = matrix::enclosure_defects(scene, m);
    for d in defects.iter().take(MAX_WARNED_ROWS) {
        eprintln!(
            "warning: {}: marked enclosure=1, but surface {}'s row sums to {} (1 ± {:e} \
             allowed by its error estimate): a gap, or a surface facing out?",
            path.display(),
            d.name,
            d.sum,
            d.allowed
        );
    }
    if defects.len() > MAX_WARNED_ROWS {
        eprintln!(
            "warning: {}: {} more rows are not closed",
            path.display(),
            defects.len() - MAX_WARNED_ROWS
        );
    }
}

/// Run a matrix computation with the progress bar drawn from its callback (`solve`
/// computes its matrix with the same bar).
pub fn with_bar<T>(compute: impl FnOnce(penumbra::Progress) -> T) -> T {
    let bar = Bar::new("view factors {bar:40} {percent:>3}% {elapsed} (eta {eta})");
    let result = compute(penumbra::Progress::new(&|done, total| bar.set(done, total)));
    bar.finish();
    result
}
