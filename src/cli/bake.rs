//! `penumbra bake`: scene file in, cache file out.

use super::paths::{check_output, outln};
use super::progress::Bar;
use penumbra::bake::{self, BakeError, BakeParams};
use std::path::{Path, PathBuf};
use std::time::Instant;

#[derive(clap::Args)]
#[command(
    about = "Bake a scene into a cache of multi-scale visibility tables",
    long_about = "Bake a scene file (formats/scene.md) into a cache (formats/cache.md): build the \
cluster hierarchy, propagate the exact directional density of every cluster bottom-up at each θ \
sample, filter it with a Haar wavelet transform, and store per-cluster θ-tables of τ̄ (mean \
transmittance), R2 (homogeneity across ρ) and R1 (homogeneity across θ, at several Δθ scales). \
Prints the hierarchy's levels and cluster counts, the table bytes per cluster, the file size and \
the time. The same scene and parameters always give the same bytes.",
    // `--density-cap -1` is a bad value, not an unknown option: parse it, then refuse
    // it with the allowed range.
    allow_negative_numbers = true
)]
pub struct Args {
    /// Scene file: one segment a line, `x0 y0 x1 y1 [t]`.
    pub scene: PathBuf,
    /// Cache file to write (replaced atomically) [default: cache/<scene file stem>.pbc].
    /// Must be a regular file or not exist (a device, FIFO, socket or folder is refused);
    /// a symbolic link to a regular file writes that file.
    #[arg(short = 'o', long = "output", value_name = "CACHE")]
    pub output: Option<PathBuf>,
    /// A cluster with at most N segments is a leaf (the query then uses its segments
    /// exactly). Smaller: more clusters, bigger file, finer approximations.
    #[arg(long, value_name = "N", default_value_t = BakeParams::default().leaf_size as i64)]
    pub leaf_size: i64,
    /// Clusters at depth D (root = 0) are leaves whatever their size.
    #[arg(long, value_name = "D", default_value_t = BakeParams::default().max_depth as i64)]
    pub max_depth: i64,
    /// θ samples over [0, π): θ_i = i π / N; every table stores N values per kind, so
    /// the file grows linearly with N. At least 4.
    #[arg(long, value_name = "N", default_value_t = BakeParams::default().n_theta as i64)]
    pub n_theta: i64,
    /// ρ resolution (a power of two) of the Haar transform of each cluster's density
    /// over its diagonal. The averaging Haar filter leaves the 2^k block means whatever
    /// N, so N only bounds --k (k <= log2 N) and is recorded in the cache.
    #[arg(long, value_name = "N", default_value_t = BakeParams::default().n_r as i64)]
    pub n_r: i64,
    /// Detail kept by the wavelet filter: the density keeps its variations down to the
    /// cluster's diagonal / 2^K (Haar levels 0..K-1) and drops finer ones, which would
    /// inflate R1 and R2 without changing an energy transfer. 0 keeps only the mean;
    /// log2(n_r) keeps everything.
    #[arg(long, value_name = "K", default_value_t = BakeParams::default().k as i64)]
    pub k: i64,
    /// Density that an opaque segment counts for in the filtered density (denser
    /// semi-transparent segments are capped too). 1 makes exp(-mean density) over a
    /// cell the mean transmittance of a random (Poisson) medium; larger values make
    /// the filtered transmittance darker than the real one and inflate R1 and R2.
    /// Affects R1 and R2 only: τ̄ is exact.
    #[arg(long, value_name = "C", default_value_t = BakeParams::default().density_cap)]
    pub density_cap: f64,
    /// R1 is stored for Δθ = 2^m π / n_theta, m = 0..M-1; a query whose angular
    /// half-width exceeds the largest is never approximated. 2^(M-1) <= n_theta.
    #[arg(long, value_name = "M", default_value_t = BakeParams::default().r1_scales as i64)]
    pub r1_scales: i64,
}

impl Args {
    fn params(&self) -> Result<BakeParams, BakeError> {
        validated(
            [
                self.leaf_size,
                self.max_depth,
                self.n_theta,
                self.n_r,
                self.k,
                self.r1_scales,
            ],
            self.density_cap,
        )
    }
}

/// `leaf_size`, `max_depth`, `n_theta`, `n_r`, `k`, `r1_scales` (in that order) and
/// `density_cap` as bake parameters, checked by [`BakeParams::validate`] (`render`
/// checks its hierarchy options here too, so both refuse the same values). The integer
/// options are read as i64 so that a negative or huge value reaches the same check, and
/// the same message with the allowed range, as any other bad value.
pub fn validated(ints: [i64; 6], density_cap: f64) -> Result<BakeParams, BakeError> {
    const FIELDS: [&str; 6] = ["leaf_size", "max_depth", "n_theta", "n_r", "k", "r1_scales"];
    // Every field has an upper bound below u32::MAX, so validate refuses the clamp.
    let c = |v: i64| u32::try_from(v).unwrap_or(u32::MAX);
    let params = BakeParams {
        leaf_size: c(ints[0]),
        max_depth: c(ints[1]),
        n_theta: c(ints[2]),
        n_r: c(ints[3]),
        k: c(ints[4]),
        density_cap,
        r1_scales: c(ints[5]),
    };
    match params.validate() {
        Ok(()) => Ok(params),
        Err(BakeError::Param { field, value, rule }) => {
            let value = FIELDS
                .iter()
                .position(|f| *f == field)
                .map_or(value, |i| ints[i].to_string());
            Err(BakeError::Param { field, value, rule })
        }
        Err(e) => Err(e),
    }
}

fn default_output(scene: &Path) -> super::Result<PathBuf> {
    let stem = scene.file_stem().filter(|s| !s.is_empty()).ok_or_else(|| {
        super::Error::Request(format!(
            "{}: no file name to derive the cache name from; pass -o CACHE",
            scene.display()
        ))
    })?;
    let mut name = stem.to_os_string();
    name.push(".pbc");
    Ok(Path::new("cache").join(name))
}

pub fn run(args: Args) -> super::Result<()> {
    // Parameters first: a typo should not wait for a big scene to load.
    let params = args.params()?;
    let out = match &args.output {
        Some(p) => p.clone(),
        None => default_output(&args.scene)?,
    };
    // A directory or an unwritable folder as -o fails now, not after the bake.
    check_output(&out, &[&args.scene])?;
    let start = Instant::now();
    let scene = penumbra::Scene::load(&args.scene)?;
    let plan = bake::BakePlan::new(&scene, &params)?;
    drop(scene);
    let bar = Bar::new("baking {bar:40} {percent:>3}% {elapsed} (eta {eta})");
    let written = plan.write(
        &out,
        penumbra::Progress::new(&|done, total| bar.set(done, total)),
    );
    bar.finish();
    written?;
    let total_time = start.elapsed();
    let size = std::fs::metadata(&out)
        .map_err(|e| penumbra::Error::io(&out, e))?
        .len();
    let h = &plan.hierarchy;
    outln!(
        "scene        {} ({} segments)",
        args.scene.display(),
        h.segments.len()
    );
    outln!(
        "hierarchy    {} levels, {} clusters: {} internal, {} leaves",
        h.levels(),
        h.nodes.len(),
        h.internal_count(),
        h.leaf_count()
    );
    outln!(
        "tables       {} kinds x {} θ samples = {} bytes per internal cluster, {} bytes in all",
        params.table_kinds(),
        params.n_theta,
        params.table_bytes_per_cluster(),
        plan.table_rows() as u64 * params.table_bytes_per_cluster()
    );
    outln!(
        "parameters   leaf_size {} max_depth {} n_theta {} n_r {} k {} density_cap {} r1_scales {}",
        params.leaf_size,
        params.max_depth,
        params.n_theta,
        params.n_r,
        params.k,
        params.density_cap,
        params.r1_scales
    );
    outln!("cache        {} ({size} bytes)", out.display());
    outln!("time         {:.3} s", total_time.as_secs_f64());
    Ok(())
}
