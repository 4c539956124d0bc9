//! `penumbra query`: form factors from a baked cache.

use super::progress::Bar;
use penumbra::query::{self, Answer, QueryError, QueryOptions, Target};
use penumbra::Segment;
use std::io::Write;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    about = "Form factor between two segments from a baked cache, to an error target or at threshold ε",
    long_about = format!("Form factor F(S1 → S2) from a cache made by `penumbra bake` (the scene file is \
not needed).\n\n\
Ask for an error: --max-error E (absolute) or --max-rel-error R (relative to F). The query \
starts from the coarsest cut through the cluster hierarchy, measures its error by sampling \
the exact integrand at {directions} stratified directions, opens the clusters that carry most of it, \
and stops when the estimate is below the target (`stopped_by target`), or when nothing is \
left to open (`stopped_by exact`). Where measuring would cost more than the exact answer, \
it answers exactly. An estimate that is mostly the sample's own noise is measured again: \
exactly over the directions whose sweep is cheap (on long thin beams, all but the \
grazing ones) and by a fresh sample over the rest.\n\n\
Or give the paper's threshold: --eps E replaces clusters whose criterion Γ is below ε by \
their mean transmittance (ε = 0, the default, approximates nothing and is exact). --exact \
ignores the tables and integrates every segment of the cache.\n\n\
Every answer reports error_estimate (the sampled estimate of |F − F_exact|, which tracks \
the true error), error_bound (the worst-case line-space bound of the approximated \
clusters), the clusters visited and approximated, and the time.\n\n\
Batch mode (--batch FILE, formats/batch.md): one request a line, \
`x0 y0 x1 y1 x0 y0 x1 y1 F9` (S1, S2, then F9 = ε, or `max-error=E`, or `max-rel-error=R`; \
`#` comments and blank lines allowed). The whole file is checked first: a bad line \
refuses the whole batch with `error: FILE:LINE:COLUMN: ...` and nothing is answered. \
Requests are answered in parallel; answers are printed in input order, one a line. \
On a terminal a progress bar is drawn on stderr once the batch has run for a second.\n\n\
By default a batch is all or nothing: nothing is printed until every request is answered, \
and an interrupted batch (SIGINT, SIGTERM) prints nothing. --json-lines streams instead: \
answers are printed as JSON objects, one a line in input order, each with the `line` of its \
request, and flushed every {chunk} requests, so that an interrupted batch keeps every line \
printed before the signal (a request that fails stops the batch after the answers before it).",
        directions = query::SAMPLE_DIRECTIONS,
        chunk = STREAM_CHUNK
    )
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
    /// The paper's threshold ε >= 0 on its criterion Γ (0: exact; -0 is 0, and the
    /// answer says 0).
    #[arg(long, conflicts_with = "batch", allow_hyphen_values = true)]
    pub eps: Option<f64>,
    /// Absolute error target E > 0: refine until the estimated |F − F_exact| <= E.
    #[arg(long, value_name = "E", conflicts_with_all = ["batch", "eps", "max_rel_error"], allow_hyphen_values = true)]
    pub max_error: Option<f64>,
    /// Relative error target R > 0: refine until the estimated error <= R·F.
    #[arg(long, value_name = "R", conflicts_with_all = ["batch", "eps"], allow_hyphen_values = true)]
    pub max_rel_error: Option<f64>,
    /// Ignore the tables: exact form factor with every segment in the cache.
    #[arg(long, conflicts_with_all = ["eps", "max_error", "max_rel_error"])]
    pub exact: bool,
    /// Refinement criterion of --eps (refused with --max-error, --max-rel-error, --exact).
    #[arg(long, value_enum, default_value = "paper", conflicts_with_all = ["max_error", "max_rel_error", "exact"])]
    pub criterion: super::CriterionArg,
    /// File of requests, one a line (see above).
    #[arg(long, value_name = "FILE")]
    pub batch: Option<PathBuf>,
    /// One JSON object per answer.
    #[arg(long)]
    pub json: bool,
    /// With --batch: stream answers as JSON lines (with the request's `line`), flushed
    /// as they come, so that an interrupted batch keeps what was answered. Already
    /// JSON: refused with --json.
    #[arg(long, conflicts_with = "json")]
    pub json_lines: bool,
}

/// The cache as `penumbra query` opens it: mapped.
type MappedCache = penumbra::cache::Cache<memmap2::Mmap>;

/// Requests answered between two flushes of --json-lines.
const STREAM_CHUNK: usize = 256;

fn print(out: &mut impl Write, a: &Answer, json: bool) -> std::io::Result<()> {
    if json {
        writeln!(out, "{}", serde_json::to_string(a).unwrap_or_default())
    } else {
        let target = match a.target {
            Some(t) => format!(" {} {:?}", t.name(), t.value()),
            None => format!(" eps {:?}", a.eps),
        };
        writeln!(
            out,
            "form_factor {:.15} error_estimate {:.3e} error_bound {:.3e} clusters_visited {} approximated {}{} stopped_by {} time_ms {:.3}",
            a.form_factor,
            a.error_estimate,
            a.error_bound,
            a.clusters_visited,
            a.clusters_approximated,
            target,
            a.stopped_by,
            a.time_s * 1e3
        )
    }
}

/// One answer of --json-lines: the answer's JSON object with the request's `line` added.
fn print_json_line(out: &mut impl Write, line: usize, a: &Answer) -> std::io::Result<()> {
    let mut obj = serde_json::Map::new();
    obj.insert("line".into(), line.into());
    if let Ok(serde_json::Value::Object(fields)) = serde_json::to_value(a) {
        obj.extend(fields);
    }
    writeln!(out, "{}", serde_json::Value::Object(obj))
}

fn check_positive(name: &str, v: Option<f64>) -> super::Result<()> {
    match v {
        Some(x) if !(x.is_finite() && x > 0.0) => Err(super::Error::Request(format!(
            "--{name} {x:?} is not a finite number > 0"
        ))),
        _ => Ok(()),
    }
}

fn check_args(args: &Args) -> super::Result<()> {
    if let Some(e) = args.eps {
        if !(e.is_finite() && e >= 0.0) {
            return Err(super::Error::Request(format!(
                "--eps {e:?} is not a finite number >= 0"
            )));
        }
    }
    if args.json_lines && args.batch.is_none() {
        return Err(super::Error::Request(
            "--json-lines streams a batch: give --batch FILE (or use --json)".into(),
        ));
    }
    check_positive("max-error", args.max_error)?;
    check_positive("max-rel-error", args.max_rel_error)
}

/// A failed request as the CLI reports it, `at` its place in a batch file. A damaged
/// cache is the cache's fault, not the request's: name the cache.
fn blame(cache_name: &str, e: QueryError, at: Option<(&str, usize)>) -> super::Error {
    let place = at.map_or(String::new(), |(f, l)| format!(" (request at {f}:{l})"));
    match e {
        QueryError::Cache(_) | QueryError::DamagedTree { .. } => {
            super::Error::Request(format!("{cache_name}: {e}{place}"))
        }
        _ => super::Error::Request(format!(
            "{}{e}",
            at.map_or(String::new(), |(f, l)| format!("{f}:{l}: "))
        )),
    }
}

pub fn run(args: Args) -> super::Result<()> {
    check_args(&args)?;
    let cache = penumbra::cache::Cache::open(&args.cache)?;
    let stdout = std::io::stdout();
    let mut out = std::io::BufWriter::new(stdout.lock());
    match &args.batch {
        Some(path) => run_batch(&args, &cache, path, &mut out)?,
        None => run_single(&args, &cache, &mut out)?,
    }
    out.flush().map_err(super::paths::stdout_error)
}

fn batch_options<'a>(args: &Args, progress: penumbra::Progress<'a>) -> query::BatchOptions<'a> {
    query::BatchOptions {
        criterion: args.criterion.into(),
        method: if args.exact {
            query::BatchMethod::Exact
        } else {
            query::BatchMethod::Tables
        },
        progress,
    }
}

fn run_batch(
    args: &Args,
    cache: &MappedCache,
    path: &std::path::Path,
    out: &mut impl Write,
) -> super::Result<()> {
    let io_err = super::paths::stdout_error;
    let cache_name = args.cache.display().to_string();
    let bytes = std::fs::read(path).map_err(|e| penumbra::Error::io(path, e))?;
    let name = path.display().to_string();
    let requests =
        query::parse_batch(&bytes, &name).map_err(|e| super::Error::Request(e.to_string()))?;
    let bar = Bar::new("queries {bar:40} {pos}/{len} {elapsed} (eta {eta})");
    if args.json_lines {
        let result = stream_batch(args, cache, &requests, &name, &bar, out);
        bar.finish();
        return result;
    }
    let answers = cache.query_batch(
        &requests,
        &batch_options(args, penumbra::Progress::new(&|d, t| bar.set(d, t))),
    );
    bar.finish();
    // Answer everything before printing anything: a failure prints nothing.
    let mut done = Vec::with_capacity(answers.len());
    for (r, a) in requests.iter().zip(answers) {
        done.push(a.map_err(|e| blame(&cache_name, e, Some((&name, r.line))))?);
    }
    for a in &done {
        print(out, a, args.json).map_err(io_err)?;
    }
    Ok(())
}

/// --json-lines: each chunk printed and flushed once answered, in input order.
fn stream_batch(
    args: &Args,
    cache: &MappedCache,
    requests: &[query::Request],
    name: &str,
    bar: &Bar,
    out: &mut impl Write,
) -> super::Result<()> {
    let io_err = super::paths::stdout_error;
    let cache_name = args.cache.display().to_string();
    let total = requests.len() as u64;
    for (c, chunk) in requests.chunks(STREAM_CHUNK).enumerate() {
        let before = (c * STREAM_CHUNK) as u64;
        let answers = cache.query_batch(
            chunk,
            &batch_options(
                args,
                penumbra::Progress::new(&|d, _| bar.set(before + d, total)),
            ),
        );
        let mut failed = None;
        for (r, a) in chunk.iter().zip(answers) {
            match a {
                Ok(a) => print_json_line(out, r.line, &a).map_err(io_err)?,
                Err(e) => {
                    failed = Some(blame(&cache_name, e, Some((name, r.line))));
                    break;
                }
            }
        }
        out.flush().map_err(io_err)?;
        if let Some(e) = failed {
            return Err(e);
        }
    }
    Ok(())
}

fn run_single(args: &Args, cache: &MappedCache, out: &mut impl Write) -> super::Result<()> {
    let cache_name = args.cache.display().to_string();
    let (Some(s1), Some(s2)) = (args.s1, args.s2) else {
        return Err(super::Error::Request(
            "give --s1 and --s2, or --batch FILE".into(),
        ));
    };
    let target = match (args.max_error, args.max_rel_error) {
        (Some(e), _) => Some(Target::Abs(e)),
        (None, Some(r)) => Some(Target::Rel(r)),
        (None, None) => None,
    };
    let a = if args.exact {
        cache.query_exact(&s1, &s2)
    } else {
        cache.query(
            &s1,
            &s2,
            &QueryOptions {
                eps: args.eps.unwrap_or(0.0),
                criterion: args.criterion.into(),
                target,
            },
        )
    }
    .map_err(|e| blame(&cache_name, e, None))?;
    print(out, &a, args.json).map_err(super::paths::stdout_error)
}
