//! The benchmark table of target queries (docs/design.md §5.1): per-query time
//! (one thread, in process) and the true error reached, for relative targets 1e-2,
//! 1e-3, 1e-4 and the exact path, on band clouds of optical depth about 1, and the
//! all-pairs job of a 40-wall enclosure around 1000 occluders (2 threads).
//!
//! `cargo run --release --example bench_targets [N ...] [--no-strip] [--enclosure]`
//! (band sizes, default 1000 4000; 16000 takes minutes for its exact reference; then
//! the long strip of `penumbra scene strip`, `STRIP_N` occluders, default 8000, and
//! `penumbra scene louvres --n 1000`, and `penumbra scene lattice --rows 20 --cols 200`).
//! Each answer's time is printed with the share
//! of it its error estimate took (`Answer::estimate_s`). The machine is shared: each time is the fastest of
//! `PENUMBRA_RUNS` runs (3); read ratios measured in one run, and the absolute figures
//! as a record.
use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::query::{self, QueryOptions, Request, Target};
use penumbra::scene::generate;
use penumbra::scene::Scene;
use std::time::Instant;

/// One scene of the table: its name, segments and query.
struct Case {
    name: String,
    b: generate::Bundled,
}

/// The fastest of `runs` answers (the machine is shared: the least disturbed run is the
/// best estimate of the cost; the answers themselves are identical).
fn best_of(runs: usize, mut f: impl FnMut() -> query::Answer) -> query::Answer {
    let mut best = f();
    for _ in 1..runs {
        let a = f();
        if a.time_s < best.time_s {
            best = a;
        }
    }
    best
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = std::env::var("PENUMBRA_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let sizes: Vec<usize> = {
        let v: Vec<usize> = args.iter().filter_map(|s| s.parse().ok()).collect();
        if v.is_empty() {
            vec![1000, 4000]
        } else {
            v
        }
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut cases: Vec<Case> = sizes
        .iter()
        .map(|&n| Case {
            name: format!("band {n}"),
            b: generate::Bundled::band(n, 1).expect("band"),
        })
        .collect();
    if !args.iter().any(|a| a == "--no-strip") {
        let n: usize = std::env::var("STRIP_N")
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(8000);
        cases.push(Case {
            name: format!("strip {n}"),
            b: generate::Bundled::strip(n, 1).expect("strip"),
        });
    }
    cases.push(Case {
        name: "louvres 1000".into(),
        b: generate::Bundled::louvres(1000).expect("louvres"),
    });
    cases.push(Case {
        name: "lattice 20x200".into(),
        b: generate::Bundled::lattice(20, 200).expect("lattice"),
    });
    println!("Per query: time (estimate's share of it), true relative error, stopped_by; one thread, in process.");
    println!("| scene | exact (query_exact) | ε .01 | ε .03 | rel 1e-2 | rel 1e-3 | rel 1e-4 | worst target/exact |");
    println!("|---|---|---|---|---|---|---|---|");
    for c in &cases {
        let b = &c.b;
        let (s1, s2) = (b.s1.expect("s1"), b.s2.expect("s2"));
        let scene = Scene::from_segments(b.segments.clone());
        let cache = Cache::from_bytes(
            scene
                .bake(&BakeParams::default())
                .expect("bake")
                .to_aligned_bytes(),
        )
        .expect("open");
        let ex = best_of(runs, || {
            one.install(|| cache.query_exact(&s1, &s2)).expect("exact")
        });
        let f = ex.form_factor;
        let mut row = format!("| {} | {:.1} ms (F = {f:.8}) |", c.name, 1e3 * ex.time_s);
        let mut worst: f64 = 0.0;
        let opts = [
            (0.01, None),
            (0.03, None),
            (0.0, Some(Target::Rel(1e-2))),
            (0.0, Some(Target::Rel(1e-3))),
            (0.0, Some(Target::Rel(1e-4))),
        ];
        for (eps, target) in opts {
            let o = QueryOptions {
                eps,
                target,
                ..QueryOptions::default()
            };
            let a = best_of(runs, || {
                one.install(|| cache.query(&s1, &s2, &o)).expect("query")
            });
            if target.is_some() {
                worst = worst.max(a.time_s / ex.time_s);
            }
            row.push_str(&format!(
                " {:.2} ms ({:.0}%), true {:.1e} (est {:.1e}, {}) |",
                1e3 * a.time_s,
                100.0 * a.estimate_s / a.time_s.max(1e-12),
                (a.form_factor - f).abs() / f,
                a.error_estimate / f,
                a.stopped_by
            ));
        }
        row.push_str(&format!(" {worst:.2}x |"));
        println!("{row}");
    }
    if !args.iter().any(|a| a == "--enclosure") {
        return;
    }
    // The enclosure job: all ordered pairs of 40 walls around 1000 occluders.
    let e = generate::Bundled::enclosure(40, 1000, 1).expect("enclosure");
    let walls = generate::enclosure_walls(40);
    let scene = Scene::from_segments(e.segments.clone());
    let cache = Cache::from_bytes(
        scene
            .bake(&BakeParams::default())
            .expect("bake")
            .to_aligned_bytes(),
    )
    .expect("open");
    let pairs: Vec<(usize, usize)> = (0..40)
        .flat_map(|i| (0..40).filter(move |&j| j != i).map(move |j| (i, j)))
        .collect();
    let t = Instant::now();
    let exact: Vec<f64> = pairs
        .iter()
        .map(|&(i, j)| {
            cache
                .query_exact(&walls[i], &walls[j])
                .expect("exact")
                .form_factor
        })
        .collect();
    let t_exact = t.elapsed().as_secs_f64();
    println!(
        "\nenclosure 40 walls, 1000 occluders, {} pairs: exact batch {:.2} s (1 thread)",
        pairs.len(),
        t_exact
    );
    for e_abs in [1e-3, 2e-4, 1e-4] {
        let reqs: Vec<Request> = pairs
            .iter()
            .map(|&(i, j)| Request {
                s1: walls[i],
                s2: walls[j],
                eps: 0.0,
                target: Some(Target::Abs(e_abs)),
                line: 0,
            })
            .collect();
        let t = Instant::now();
        let ans = cache.query_batch(
            &reqs,
            &penumbra::query::BatchOptions {
                criterion: query::Criterion::Paper,
                method: penumbra::query::BatchMethod::Tables,
                ..Default::default()
            },
        );
        let wall = t.elapsed().as_secs_f64();
        let mut errs: Vec<f64> = ans
            .iter()
            .zip(&exact)
            .map(|(a, f)| (a.as_ref().expect("answer").form_factor - f).abs())
            .collect();
        errs.sort_by(|a, b| a.total_cmp(b));
        let p95 = errs[(errs.len() as f64 * 0.95) as usize];
        println!(
            "max-error {e_abs:.0e}: all pairs {:.2} s wall ({} threads), p95 abs error {p95:.1e}, max {:.1e}",
            wall,
            rayon::current_num_threads(),
            errs.last().copied().unwrap_or(0.0)
        );
    }
}
