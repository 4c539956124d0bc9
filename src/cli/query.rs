//! `penumbra query`: form factors from a baked cache.

use penumbra::query::{self, Answer, Criterion, QueryOptions};
use penumbra::Segment;
use std::io::Write;
use std::path::PathBuf;

#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum CriterionArg {
    /// The paper's Γ = 2 δθ √δρ / rmin · T(α, β, θ12) · (R1 + R2).
    Paper,
    /// The line-space bound δθ √δρ (R1 + R2) / |S1|.
    Bound,
}

#[derive(clap::Args)]
#[command(
    about = "Form factor between two segments from a baked cache, at error threshold ε",
    long_about = "Form factor F(S1 → S2) from a cache made by `penumbra bake` (the scene file is \
not needed). Clusters whose refinement criterion is below ε are replaced by their mean \
transmittance; ε = 0 (the default) approximates nothing and gives the exact value. Every \
answer reports an error estimate (the line-space bound summed over the approximated \
clusters), the clusters visited and the time.\n\n\
Batch mode (--batch FILE): one request a line, `x0 y0 x1 y1 x0 y0 x1 y1 eps` (S1, S2, ε; \
`#` comments and blank lines allowed). The whole file is checked first: a bad line \
refuses the whole batch with `error: FILE:LINE:COLUMN: ...` and nothing is answered. \
Requests are answered in parallel; answers are printed in input order, one a line."
)]
pub struct Args {
    /// Cache file (formats/cache.md), from `penumbra bake`.
    pub cache: PathBuf,
    /// The emitter S1 as X0,Y0,X1,Y1.
    #[arg(long, value_parser = super::parse_segment, allow_hyphen_values = true, required_unless_present = "batch", conflicts_with = "batch")]
    pub s1: Option<Segment>,
    /// The receiver S2 as X0,Y0,X1,Y1.
    #[arg(long, value_parser = super::parse_segment, allow_hyphen_values = true, required_unless_present = "batch", conflicts_with = "batch")]
    pub s2: Option<Segment>,
    /// Error threshold ε >= 0 (0: exact).
    #[arg(
        long,
        default_value_t = 0.0,
        conflicts_with = "batch",
        allow_hyphen_values = true
    )]
    pub eps: f64,
    /// Ignore the tables: exact form factor with every segment in the cache.
    #[arg(long)]
    pub exact: bool,
    /// Refinement criterion.
    #[arg(long, value_enum, default_value = "paper")]
    pub criterion: CriterionArg,
    /// File of requests, one a line (see above).
    #[arg(long, value_name = "FILE")]
    pub batch: Option<PathBuf>,
    /// One JSON object per answer.
    #[arg(long)]
    pub json: bool,
}

fn print(out: &mut impl Write, a: &Answer, json: bool) -> std::io::Result<()> {
    if json {
        writeln!(out, "{}", serde_json::to_string(a).unwrap_or_default())
    } else {
        writeln!(
            out,
            "form_factor {:.15} error_estimate {:.3e} clusters_visited {} approximated {} eps {} time_ms {:.3}",
            a.form_factor,
            a.error_estimate,
            a.clusters_visited,
            a.clusters_approximated,
            a.eps,
            a.time_s * 1e3
        )
    }
}

pub fn run(args: Args) -> penumbra::Result<()> {
    if !(args.eps.is_finite() && args.eps >= 0.0) {
        return Err(penumbra::Error::Request(format!(
            "--eps {} is not a finite number >= 0",
            args.eps
        )));
    }
    let cache = penumbra::cache::Cache::open_file(&args.cache)?;
    let criterion = match args.criterion {
        CriterionArg::Paper => Criterion::Paper,
        CriterionArg::Bound => Criterion::Bound,
    };
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    let io_err = |e: std::io::Error| penumbra::Error::io("<stdout>", e);
    if let Some(path) = &args.batch {
        let bytes = std::fs::read(path).map_err(|e| penumbra::Error::io(path, e))?;
        let requests = query::parse_batch(&bytes, &path.display().to_string())
            .map_err(|e| penumbra::Error::Request(e.to_string()))?;
        let answers = query::query_batch(&cache, &requests, criterion, args.exact);
        for (i, a) in answers.into_iter().enumerate() {
            match a {
                Ok(a) => print(&mut out, &a, args.json).map_err(io_err)?,
                Err(e) => {
                    return Err(penumbra::Error::Request(format!(
                        "{}: request {}: {e}",
                        path.display(),
                        i + 1
                    )));
                }
            }
        }
    } else {
        let (Some(s1), Some(s2)) = (args.s1, args.s2) else {
            return Err(penumbra::Error::Request(
                "give --s1 and --s2, or --batch FILE".into(),
            ));
        };
        let a = if args.exact {
            query::query_exact(&cache, &s1, &s2)?
        } else {
            query::query(
                &cache,
                &s1,
                &s2,
                &QueryOptions {
                    eps: args.eps,
                    criterion,
                },
            )?
        };
        print(&mut out, &a, args.json).map_err(io_err)?;
    }
    out.flush().map_err(io_err)
}
