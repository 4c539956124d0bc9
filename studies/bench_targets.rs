//! The benchmark of target queries (docs/design.md §5.1) on every generated family:
//! clouds, bands, strips, lattices, fences, louvres, gratings, rings and pinholes.
//! For each, `PENUMBRA_REQUESTS` (5) requests jittered around the family's S1 and S2
//! (the plates taken out of the scene, as the calibration tests do), each answered
//! exactly (`query_exact`) and at relative targets 1e-2 and 1e-3; per family: the
//! exact time and the target time (sums over its requests and targets, one thread, in
//! process), their ratio and the worst per-request ratio, the share of targets met
//! (true error within the target), and the median error estimate / true error over
//! the answers that approximated something (and over the ε answers at .01, .03 and .1,
//! which approximate where targets end exact).
//!
//! `cargo run --release --example bench_targets [--enclosure]`
//! (`scripts/bench/targets.sh` runs it; `PENUMBRA_FAMILIES=band,lattice` keeps some
//! families, `STRIP_N` sets the strip's occluders, default 4000). The machine is shared: each time is the
//! fastest of `PENUMBRA_RUNS` runs (3); read ratios measured in one run, and the
//! absolute figures as a record. With `--enclosure`, the all-pairs job of a 40-wall
//! enclosure around 1000 occluders follows (2 threads).
use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::query::{self, QueryOptions, Request, Target};
use penumbra::scene::generate;
use penumbra::scene::Scene;
use penumbra::{DVec2, Segment};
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

/// A request near `s`: each end moved by up to `a` in x and y.
fn jitter(rng: &mut generate::Rng, s: Segment, a: f64) -> Segment {
    let mut d = || DVec2::new(rng.range(-a, a), rng.range(-a, a));
    Segment::new(s.a + d(), s.b + d())
}

/// The families of the table, with the jitter of their requests.
fn families() -> Vec<(Case, f64)> {
    let mut cloud = generate::Bundled::cloud(1000, 1).expect("cloud");
    // The cloud has no query of its own: plates below and above the unit square.
    cloud.s1 = Some(Segment::new(DVec2::new(0.0, -0.05), DVec2::new(1.0, -0.05)));
    cloud.s2 = Some(Segment::new(DVec2::new(1.0, 1.05), DVec2::new(0.0, 1.05)));
    cloud.segments.splice(
        0..0,
        [cloud.s1.unwrap(), cloud.s2.unwrap()].map(penumbra::scene::SceneSegment::opaque),
    );
    let strip_n: usize = std::env::var("STRIP_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(4000);
    [
        ("cloud 1000", cloud, 0.05),
        (
            "band 4000",
            generate::Bundled::band(4000, 1).expect("band"),
            0.1,
        ),
        (
            "strip",
            generate::Bundled::strip(strip_n, 1).expect("strip"),
            0.05,
        ),
        (
            "lattice 20x200",
            generate::Bundled::lattice(20, 200).expect("lattice"),
            0.1,
        ),
        (
            "fences 3x300",
            generate::Bundled::fences(3, 300).expect("fences"),
            0.1,
        ),
        (
            "louvres 1000",
            generate::Bundled::louvres(1000).expect("louvres"),
            0.1,
        ),
        (
            "grating 600",
            generate::Bundled::grating(600).expect("grating"),
            0.1,
        ),
        (
            "rings 4x60",
            generate::Bundled::rings(4, 60).expect("rings"),
            0.1,
        ),
        (
            "pinholes 200",
            generate::Bundled::pinholes(200).expect("pinholes"),
            0.1,
        ),
    ]
    .into_iter()
    .map(|(name, b, jit)| {
        (
            Case {
                name: if name == "strip" {
                    format!("strip {strip_n}")
                } else {
                    name.into()
                },
                b,
            },
            jit,
        )
    })
    .collect()
}

fn median(mut v: Vec<f64>) -> Option<f64> {
    v.sort_by(|a, b| a.total_cmp(b));
    v.get(v.len() / 2).copied()
}

fn show(m: Option<f64>, n: usize) -> String {
    m.map_or("n/a".into(), |m| format!("{m:.2} ({n})"))
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let env = |k: &str, d: usize| {
        std::env::var(k)
            .ok()
            .and_then(|v| v.parse().ok())
            .unwrap_or(d)
    };
    let runs = env("PENUMBRA_RUNS", 3);
    // PENUMBRA_EPS=0 leaves out the ε answers, so that a profile of the run (callgrind's
    // inclusive counts of `query` and `query_exact`) holds the target and exact answers only.
    let eps_answers = env("PENUMBRA_EPS", 1) != 0;
    let requests = env("PENUMBRA_REQUESTS", 5);
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    println!("{requests} jittered requests a family, relative targets 1e-2 and 1e-3; times: sums, fastest of {runs}, one thread, in process.");
    println!("| family | exact | target | target/exact (worst) | met | median est/true, targets (n) | median est/true, ε (n) |");
    println!("|---|---|---|---|---|---|---|");
    // PENUMBRA_FAMILIES=band,lattice keeps the families whose name holds one of them.
    let only: Vec<String> = std::env::var("PENUMBRA_FAMILIES")
        .map(|v| v.split(',').map(str::to_owned).collect())
        .unwrap_or_default();
    for (c, jit) in families() {
        if !only.is_empty() && !only.iter().any(|o| c.name.contains(o.as_str())) {
            continue;
        }
        let b = &c.b;
        // The plates out: the jittered requests replace them (left in, they would
        // shade their jittered copies).
        let scene = Scene::from_segments(b.segments[2..].to_vec());
        let cache = Cache::from_bytes(
            scene
                .bake(&BakeParams::default())
                .expect("bake")
                .to_aligned_bytes(),
        )
        .expect("open");
        let mut rng = generate::Rng::new(11);
        let (mut t_exact, mut t_target, mut worst) = (0.0, 0.0, 0.0f64);
        let (mut asked, mut met) = (0usize, 0usize);
        let (mut ratios, mut eps_ratios) = (Vec::new(), Vec::new());
        for _ in 0..requests {
            let (s1, s2) = (
                jitter(&mut rng, b.s1.expect("s1"), jit),
                jitter(&mut rng, b.s2.expect("s2"), jit),
            );
            let ex = best_of(runs, || {
                one.install(|| cache.query_exact(&s1, &s2)).expect("exact")
            });
            let f = ex.form_factor;
            for r in [1e-2, 1e-3] {
                let o = QueryOptions {
                    target: Some(Target::Rel(r)),
                    ..QueryOptions::default()
                };
                let a = best_of(runs, || {
                    one.install(|| cache.query(&s1, &s2, &o)).expect("query")
                });
                t_exact += ex.time_s;
                t_target += a.time_s;
                worst = worst.max(a.time_s / ex.time_s);
                let err = (a.form_factor - f).abs();
                asked += 1;
                met += usize::from(err <= r * f + 1e-15);
                if a.clusters_approximated > 0 && err > 0.0 {
                    ratios.push(a.error_estimate / err);
                }
            }
            for eps in [0.01, 0.03, 0.1].into_iter().filter(|_| eps_answers) {
                let o = QueryOptions {
                    eps,
                    ..QueryOptions::default()
                };
                let a = one.install(|| cache.query(&s1, &s2, &o)).expect("query");
                let err = (a.form_factor - f).abs();
                if a.clusters_approximated > 0 && err > 0.0 {
                    eps_ratios.push(a.error_estimate / err);
                }
            }
        }
        let (nt, ne) = (ratios.len(), eps_ratios.len());
        println!(
            "| {} | {:.1} ms | {:.1} ms | {:.2}x ({worst:.2}x) | {:.0}% | {} | {} |",
            c.name,
            1e3 * t_exact,
            1e3 * t_target,
            t_target / t_exact,
            100.0 * met as f64 / asked as f64,
            show(median(ratios), nt),
            show(median(eps_ratios), ne),
        );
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
