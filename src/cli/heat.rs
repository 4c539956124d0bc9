//! `penumbra heat`: argument parsing and printing only; the net radiation method is
//! `penumbra::enclosure::thermal`, the view factors `penumbra::enclosure::matrix`.

use super::paths::{commit_all, open_outputs, out_bytes, outln};
use penumbra::enclosure::matrix::{self, MatrixOptions};
use penumbra::enclosure::output::{Colouring, Csv, Format, Json, Npy, Svg, ThermalReport};
use penumbra::enclosure::thermal::{self, Condition, ThermalOptions, ThermalSolution};
use std::path::{Path, PathBuf};

#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum ColourArg {
    /// By temperature, coldest to hottest.
    Temperature,
    /// By net flux q, most negative to most positive.
    Flux,
}

#[derive(clap::Args)]
#[command(
    about = "Temperatures and radiative heat fluxes on the scene's surfaces (net radiation method)",
    long_about = "Temperatures and net radiative heat fluxes on the surfaces of the scene by the net \
radiation method: grey, diffuse, opaque surfaces, each with an emissivity ε = 1 − ρ (emissivity= or \
reflectance= in the scene; 1, black, without either) and one condition, a temperature T (kelvin) or a \
net flux q (W/m²), from the scene's T= and q= keys, -T/-q below, or --rest. q = J − G is the net flux \
leaving the front: positive, the surface loses heat by radiation; q = 0 is a re-radiating (adiabatic) \
wall. Per surface J = ε σ T⁴ + (1 − ε) G and G = Σ_j F_ij J_j + (1 − Σ_j F_ij) σ T_sur⁴, with \
σ = 5.670374419e-8 W m⁻² K⁻⁴ and F from `penumbra matrix`.\n\n\
Units: kelvin, and W/m² per unit area of surface. A 2D scene is a cross-section: a segment of length \
L stands for a strip L long and one unit deep, so q·L is a power per unit depth (W/m when the scene's \
lengths are metres); temperatures and fluxes do not depend on the length unit.\n\n\
Surroundings: what leaves a surface and reaches no surface (through an opening, or stopped by an \
occluder) goes to a black body at the surroundings' temperature, 0 K unless the scene's \
surroundings= directive or --surroundings says otherwise, and comes back from it as σ T_sur⁴; an \
occluder of transmittance t absorbs and emits as a black body of emissivity 1 − t at that \
temperature. A scene marked enclosure=1 whose occluders all have t = 1 and whose rows close has no \
surroundings. The summary says which applies.\n\n\
Prints per surface its temperature, flux, radiosity J, irradiation G and the estimated errors of T \
and q (the view factors' error estimates propagated to first order, worst signs) as CSV (surface, \
length, emissivity, given, temperature, flux, radiosity, irradiation, temperature_error, \
flux_error), and a summary with the energy balance Σ q·A against what goes to the surroundings. \
Temperatures from 1e-70 to 1e70 K keep full precision; |q| is at most 1e273 W/m². The direct solve \
costs O(K³) for K surfaces. Not available hierarchically (the hierarchical gather takes \
reflectances below 1, which a surface of given flux is not).",
    after_help = "Examples:\n  penumbra heat furnace.scene -o furnace.csv --svg furnace.svg\n  \
penumbra heat scenes/vs2/test1.vs2 -T surface-1=1000 -T surface-3=300 --rest q=0\n  \
penumbra heat duct.scene --surroundings 293.15 --json"
)]
pub struct Args {
    /// Scene file with surfaces (formats/scene.md), or a View2D .vs2 file.
    pub scene: PathBuf,
    /// Give surface NAME the temperature K (kelvin), replacing the scene's condition.
    /// Repeat for several surfaces.
    #[arg(short = 'T', long = "temperature", value_name = "NAME=K", value_parser = name_value)]
    pub temperature: Vec<(String, f64)>,
    /// Give surface NAME the net flux Q (W/m², leaving; 0: re-radiating), replacing the
    /// scene's condition. Repeat for several surfaces.
    #[arg(short = 'q', long = "flux", value_name = "NAME=Q", value_parser = name_value, allow_hyphen_values = true)]
    pub flux: Vec<(String, f64)>,
    /// The condition of every surface left without one: T=K or q=Q.
    #[arg(long, value_name = "T=K|q=Q", value_parser = rest_condition)]
    pub rest: Option<Condition>,
    /// The surroundings' temperature in kelvin (replaces the scene's surroundings=;
    /// default 0 K). Not used by a closed enclosure.
    #[arg(long, value_name = "K", allow_hyphen_values = true)]
    pub surroundings: Option<f64>,
    /// Largest error estimate of the view factors (see `penumbra matrix`; default 1e-5;
    /// refused with --exact). Its propagation to T and q is reported.
    #[arg(
        long,
        value_name = "E",
        allow_hyphen_values = true,
        conflicts_with = "exact"
    )]
    pub max_error: Option<f64>,
    /// Exact view factors whatever their cost (see `penumbra matrix --exact`).
    #[arg(long, conflicts_with = "sampled")]
    pub exact: bool,
    /// Sampled view factors whatever their cost (see `penumbra matrix --sampled`).
    #[arg(long)]
    pub sampled: bool,
    /// Refuse rather than hold more than BYTES of K x K matrices (default 16 GiB).
    #[arg(long, value_name = "BYTES")]
    pub memory_cap: Option<u64>,
    /// Print one JSON object (names, temperature, flux, radiosity, irradiation, errors,
    /// balance, notes, units) instead of CSV.
    #[arg(long)]
    pub json: bool,
    /// Write the CSV to this file (atomically) instead of standard output.
    #[arg(short = 'o', long = "output", value_name = "OUT.csv")]
    pub output: Option<PathBuf>,
    /// Also write the per-surface values as a NumPy structured array (fields length,
    /// emissivity, temperature_given, temperature, flux, radiosity, irradiation,
    /// temperature_error, flux_error, radiosity_error).
    #[arg(long, value_name = "OUT.npy")]
    pub npy: Option<PathBuf>,
    /// Write an SVG picture: surfaces coloured by temperature (or --colour flux),
    /// occluders in grey.
    #[arg(long, value_name = "OUT.svg")]
    pub svg: Option<PathBuf>,
    /// What the SVG picture colours the surfaces by.
    #[arg(long, value_enum, default_value_t = ColourArg::Temperature)]
    pub colour: ColourArg,
}

/// `NAME=NUMBER`, the number finite.
fn name_value(s: &str) -> Result<(String, f64), String> {
    let Some((name, value)) = s.split_once('=') else {
        return Err(format!("expected NAME=VALUE, got {s:?}"));
    };
    if name.is_empty() {
        return Err(format!("no surface name before '=' in {s:?}"));
    }
    Ok((name.to_string(), finite(value)?))
}

/// `T=K` or `q=Q`.
fn rest_condition(s: &str) -> Result<Condition, String> {
    match s.split_once('=') {
        Some(("T", v)) => Ok(Condition::Temperature(finite(v)?)),
        Some(("q", v)) => Ok(Condition::Flux(finite(v)?)),
        _ => Err(format!("expected T=K or q=Q, got {s:?}")),
    }
}

fn finite(v: &str) -> Result<f64, String> {
    match v.trim().parse::<f64>() {
        Ok(x) if x.is_finite() => Ok(x),
        _ => Err(format!("{v:?} is not a finite number")),
    }
}

pub fn run(args: Args) -> super::Result<()> {
    let outputs: Vec<&Path> = args
        .output
        .iter()
        .chain(&args.npy)
        .chain(&args.svg)
        .map(|p| p.as_path())
        .collect();
    // Every output checked and opened before the (possibly long) computation.
    let mut pending = open_outputs(&outputs, &[&args.scene])?.into_iter();
    let scene = penumbra::scene::Scene::load(&args.scene)?;
    let located =
        |e: &dyn std::fmt::Display| super::Error::Request(format!("{}: {e}", args.scene.display()));
    let conditions = args
        .temperature
        .iter()
        .map(|(n, t)| (n.clone(), Condition::Temperature(*t)))
        .chain(
            args.flux
                .iter()
                .map(|(n, q)| (n.clone(), Condition::Flux(*q))),
        )
        .collect();
    let opts = ThermalOptions {
        matrix: super::matrix::view_factor_options(args.max_error, args.exact, args.sampled),
        conditions,
        rest: args.rest,
        surroundings: args.surroundings,
    };
    let k = scene.surfaces.len();
    penumbra::enclosure::check_memory_cap(
        "thermal solve",
        k,
        thermal::memory_need(k, rayon::current_num_threads()),
        args.memory_cap,
        " (raise --memory-cap, or combine= surfaces into fewer)",
    )
    .map_err(|e| located(&e))?;
    // The options are checked before the (possibly long) matrix: a misspelt name fails
    // at once.
    let m = super::matrix::with_bar(|progress| {
        thermal::check_options(&scene, &opts)?;
        Ok(matrix::compute_scene(
            &scene,
            &MatrixOptions {
                progress,
                ..opts.matrix.clone()
            },
        )?)
    })
    .map_err(|e: thermal::ThermalError| located(&e))?;
    super::matrix::warn_if_not_closed(&args.scene, &scene, &m);
    let sol = thermal::solve_scene(&scene, &m, &opts).map_err(|e| located(&e))?;
    for note in &sol.notes {
        eprintln!("note: {}: {note}", args.scene.display());
    }
    let report = ThermalReport {
        scene: &scene,
        solution: &sol,
        colouring: match args.colour {
            ColourArg::Temperature => Colouring::Temperature,
            ColourArg::Flux => Colouring::Flux,
        },
    };
    let csv = Csv.render(&sol);
    let npy = args.npy.as_ref().map(|_| Npy.render(&sol));
    let svg = args.svg.as_ref().map(|_| Svg.render(&report));
    let mut writes = Vec::new();
    if args.output.is_some() {
        writes.extend(pending.next().map(|p| (p, csv.as_slice())));
    }
    if let Some(npy) = &npy {
        writes.extend(pending.next().map(|p| (p, npy.as_slice())));
    }
    if let Some(svg) = &svg {
        writes.extend(pending.next().map(|p| (p, svg.as_slice())));
    }
    commit_all(writes)?;
    let summary = summary(
        &sol,
        args.surroundings.is_some() || scene.thermal.surroundings.is_some(),
    );
    if args.json {
        out_bytes(&Json.render(&sol))?;
    } else if args.output.is_some() {
        outln!("{summary}");
    } else {
        out_bytes(&csv)?;
        eprintln!("{summary}");
    }
    Ok(())
}

/// One line: the model of the surroundings, the energy balance, the view factors and
/// the largest estimated errors.
fn summary(sol: &ThermalSolution, surroundings_given: bool) -> String {
    let (model, balance) =
        match sol.surroundings {
            None => (
                "closed enclosure: no surroundings".to_string(),
                format!(
                "Σ q·A = {:e} (0 but for rounding; the rows' rounding leaves {:e} unaccounted for)",
                sol.net, sol.to_surroundings
            ),
            ),
            Some(t) => {
                (
                    format!(
                "surroundings at {t} K{}: openings and absorbing occluders exchange with a \
                 black body at that temperature",
                if surroundings_given { "" } else { " (the default)" }
            ),
                    format!(
                        "Σ q·A = {:e}, to the surroundings {:e}",
                        sol.net, sol.to_surroundings
                    ),
                )
            }
        };
    let worst = |v: &[f64]| v.iter().cloned().fold(0.0, f64::max);
    format!(
        "{} surfaces; {model}; {balance} (W per metre of depth when lengths are metres); \
         energy imbalance {:e} (the view factors' reciprocity and the solve's residual allow \
         {:e}); view factors {} (largest error estimate {:e}); largest estimated error of T \
         {:e} K, of q {:e} W/m²",
        sol.names.len(),
        sol.imbalance,
        sol.imbalance_allowed,
        if sol.view_factors_exact {
            "exact"
        } else {
            "sampled"
        },
        sol.view_factor_max_error,
        worst(&sol.temperature_error),
        worst(&sol.flux_error)
    )
}
