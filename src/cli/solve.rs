//! `penumbra solve`: argument parsing and printing only; the radiosity solve is
//! `penumbra::enclosure::radiosity`, the view factors `penumbra::enclosure::matrix`.

use super::paths::{commit_all, open_outputs, out_bytes, outln};
use penumbra::enclosure::hierarchical::{self, HierarchicalOptions};
use penumbra::enclosure::matrix::{self, MatrixOptions};
use penumbra::enclosure::output::{Csv, Format, HierarchicalReport, Json, SolutionReport, Svg};
use penumbra::enclosure::radiosity::{self, SolveOptions};
use std::path::Path;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    about = "Diffuse grey radiosity B = E + ρ F B on the scene's surfaces",
    long_about = "Solve B = E + ρ F B on the surfaces of the scene (emission E per unit length and \
reflectance ρ from the scene file; F from `penumbra matrix`) directly (by Gauss–Seidel above 2000 \
surfaces), and print per surface its radiosity B and irradiance H = Σ_j F_ij B_j as CSV (surface, \
length, emission, reflectance, radiosity, irradiance) with the final residual max |B − E − ρ H|, its \
error bound and the energy balance. Refuses ρ >= 1, scenes where nothing emits, overflow, and any \
answer whose energy balance does not close within the tolerance.",
    after_help = "Example:\n  penumbra solve room.scene --svg room.svg -o room.csv"
)]
pub struct Args {
    /// Scene file with surfaces (formats/scene.md).
    pub scene: PathBuf,
    /// Accept when the energy balance closes within T of the emitted flux (and, when
    /// iterating, the error bound is below T times the largest radiosity).
    #[arg(long, value_name = "T", default_value_t = radiosity::DEFAULT_TOL, allow_hyphen_values = true)]
    pub tol: f64,
    /// Largest error estimate of the view factors (see `penumbra matrix`; default 1e-4;
    /// refused with --exact). With --hierarchical: the estimated error of the
    /// radiosity to reach, relative to the brightest surface that does not emit
    /// (default 0.01).
    #[arg(
        long,
        value_name = "E",
        allow_hyphen_values = true,
        conflicts_with = "exact"
    )]
    pub max_error: Option<f64>,
    /// Exact view factors whatever their cost (see `penumbra matrix --exact`); by
    /// default they are exact wherever that costs less than sampling to --max-error.
    #[arg(long, conflicts_with = "sampled")]
    pub exact: bool,
    /// Sampled view factors whatever their cost (see `penumbra matrix --sampled`).
    #[arg(long, conflicts_with = "hierarchical")]
    pub sampled: bool,
    /// Clustered hierarchical radiosity (for 10^4 surfaces and more): links between
    /// clusters and surfaces refined by the energy they carry, visibility from the
    /// multi-scale tables, no K x K matrix. Reports elements, links, memory, time, the
    /// error estimate and the energy balance.
    #[arg(long, conflicts_with = "exact")]
    pub hierarchical: bool,
    /// Refuse rather than hold more than BYTES: with --hierarchical, of tables, tree
    /// and links (default 4 GiB); without, of the K x K matrices (default 16 GiB).
    #[arg(long, value_name = "BYTES")]
    pub memory_cap: Option<u64>,
    /// Print one JSON object (names, radiosity, irradiance, residual, ...) instead of CSV.
    #[arg(long)]
    pub json: bool,
    /// Write an SVG picture: surfaces coloured by radiosity, occluders in grey.
    #[arg(long, value_name = "OUT.svg")]
    pub svg: Option<PathBuf>,
    /// Write the CSV to this file (atomically) instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
}

pub fn run(args: Args) -> super::Result<()> {
    let outputs: Vec<&Path> = args
        .output
        .iter()
        .chain(&args.svg)
        .map(|p| p.as_path())
        .collect();
    // Every output checked and opened before the (possibly long) computation.
    let mut pending = open_outputs(&outputs, &[&args.scene])?.into_iter();
    let scene = penumbra::Scene::load(&args.scene)?;
    let located =
        |e: &dyn std::fmt::Display| super::Error::Request(format!("{}: {e}", args.scene.display()));
    // Check the solve's own parameters before the (possibly long) matrix.
    let sopts = SolveOptions {
        tol: args.tol,
        ..Default::default()
    };
    sopts.check().map_err(|e| located(&e))?;
    if args.hierarchical {
        return run_hierarchical(&args, &scene, pending);
    }
    let k = scene.surfaces.len();
    penumbra::enclosure::check_memory_cap(
        "dense solve",
        k,
        matrix::memory_need(k, rayon::current_num_threads()),
        args.memory_cap,
        "; use --hierarchical (or raise --memory-cap)",
    )
    .map_err(|e| located(&e))?;
    let mopts = super::matrix::view_factor_options(args.max_error, args.exact, args.sampled);
    let m = super::matrix::with_bar(|progress| {
        matrix::compute_scene(
            &scene,
            &MatrixOptions {
                progress,
                ..mopts.clone()
            },
        )
    })
    .map_err(|e| located(&e))?;
    super::matrix::warn_if_not_closed(&args.scene, &scene, &m);
    let sol = radiosity::solve_scene(&scene, &m, &sopts).map_err(|e| located(&e))?;
    let report = SolutionReport {
        scene: &scene,
        matrix: &m,
        solution: &sol,
    };
    let csv = Csv.render(&sol);
    let svg = args.svg.as_ref().map(|_| Svg.render(&report));
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    if let Some(svg) = &svg {
        writes.extend(pending.next().map(|p| (p, svg.as_slice())));
    }
    commit_all(writes)?;
    let method = if sol.iterations == 0 {
        "direct solve".to_string()
    } else {
        format!("{} iterations", sol.iterations)
    };
    let twice = if sol.counted_twice > 0.0 {
        format!(
            ", counted twice (surfaces lying on one another facing the same way) {}",
            super::number(sol.counted_twice)
        )
    } else {
        String::new()
    };
    let summary = format!(
        "{} surfaces; residual {:e} ({method}; error bound {:e}); emitted {}, absorbed by surfaces {}, reached no surface (taken by occluders or backs of surfaces, or escaped) {}{twice}; energy unaccounted for {:e} of emitted",
        sol.names.len(),
        sol.residual,
        sol.error_bound,
        super::number(sol.emitted()),
        super::number(sol.absorbed()),
        super::number(sol.lost),
        sol.imbalance
    );
    if args.json {
        out_bytes(&Json.render(&report))?;
    } else if args.output.is_some() {
        outln!("{summary}");
    } else {
        out_bytes(&csv)?;
        eprintln!("{summary}");
    }
    Ok(())
}

/// `solve --hierarchical`: the same outputs, from `penumbra::enclosure::hierarchical`.
fn run_hierarchical(
    args: &Args,
    scene: &penumbra::Scene,
    mut pending: std::vec::IntoIter<penumbra::fs::PendingWrite>,
) -> super::Result<()> {
    let located =
        |e: &dyn std::fmt::Display| super::Error::Request(format!("{}: {e}", args.scene.display()));
    let opts = HierarchicalOptions {
        max_error: args.max_error.unwrap_or(hierarchical::DEFAULT_MAX_ERROR),
        memory_cap: args.memory_cap.unwrap_or(hierarchical::DEFAULT_MEMORY_CAP),
        tol: args.tol,
    };
    let bar = super::progress::Bar::new("radiosity {bar:40} {percent:>3}% {elapsed}");
    let result = hierarchical::solve_scene(scene, &opts, &|d, t| bar.set(d, t));
    bar.finish();
    let h = result.map_err(|e| located(&e))?;
    let sol = &h.solution;
    let report = HierarchicalReport { scene, result: &h };
    let csv = Csv.render(sol);
    let svg = args.svg.as_ref().map(|_| Svg.render(&report));
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    if let Some(svg) = &svg {
        writes.extend(pending.next().map(|p| (p, svg.as_slice())));
    }
    commit_all(writes)?;
    let b = &h.balance;
    let summary = format!(
        "{} surfaces; hierarchical: {} elements, {} clusters, {} links ({:.1} per element; visibility from tables {}, rays {}, exact {}, clear {}), {:.1} MB, {:.2} s ({} passes, {} sweeps); estimated error {:.2e} of the brightest non-emitter ({:e}); emitted {}, absorbed by surfaces {}, by occluders {}, by backs of surfaces {}, escaped {}{}; unaccounted for {:e} of emitted (allowed {:.1e})",
        sol.names.len(),
        h.elements,
        h.clusters,
        h.links,
        h.links as f64 / h.elements.max(1) as f64,
        h.links_by_visibility[0],
        h.links_by_visibility[1],
        h.links_by_visibility[2],
        h.links_by_visibility[3],
        h.memory_bytes as f64 / 1e6,
        h.time_s,
        h.passes,
        h.iterations,
        h.error_estimate,
        h.reference,
        super::number(b.emitted),
        super::number(b.absorbed_surfaces),
        super::number(b.absorbed_occluders),
        super::number(b.backs),
        super::number(b.escaped),
        if b.counted_twice > 0.0 {
            format!(", counted twice {}", super::number(b.counted_twice))
        } else {
            String::new()
        },
        b.imbalance(),
        b.allowance
    );
    if args.json {
        out_bytes(&Json.render(&report))?;
    } else if args.output.is_some() {
        outln!("{summary}");
    } else {
        out_bytes(&csv)?;
        eprintln!("{summary}");
    }
    Ok(())
}
