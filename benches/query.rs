//! Query time (docs/design.md §5). About 4 minutes on
//! 2 cores:
//!
//!     cargo bench --bench query
//!
//! Scenes: the bundled validation scene (the paper's Fig. 5 shape, 1100 occluders) and a
//! cloud of 4000 small opaque segments in the unit square (`random_cloud(4000, 1)`)
//! with S1 = (0,-0.5)->(1,-0.5) facing up and S2 = (1,1.5)->(0,1.5) facing down.
//!
//! 1. One query at ε = 0 (exact, and the reference of the errors below), at ε = 0.01
//!    and at `ε_1%`, for both criteria. `ε_1%` is found first by scanning
//!    ε = 0.04 · 2^(-k/4) downwards: the largest ε of that grid from which the true
//!    error |F − exact| stays under 1% of the exact value for three grid steps in a row
//!    (so that one lucky cancellation does not count).
//! 2. Batch throughput: `query_batch` over random requests (ends uniform in the scene's
//!    box) at ε = 0.01, on a 2-thread and a 1-thread rayon pool: 256 requests on the
//!    validation scene, 64 on the cloud.
//! 3. Time against scene size: clouds of 10^3, 10^4, 10^5 segments, ε = 0.01, the
//!    same S1 and S2.
//!
//! Queries that take longer than a second (the exact path on these scenes, the cloud's
//! `ε_1%`, the batches) are timed with a plain loop, fastest of up to 3 runs within
//! about a second, and printed first, as lines starting with `plain`; criterion then
//! measures the fast ones. The printed ratios t(ε = 0) / t(ε_1%) come from the plain
//! timings of one run of this bench.

use criterion::{BenchmarkId, Criterion as Bench};
use penumbra::bake::BakeParams;
use penumbra::cache::{AlignedBytes, Cache};
use penumbra::query::{Answer, Criterion, QueryOptions, Request};
use penumbra::scene::generate::Rng;
use penumbra::scene::generate::{random_cloud, Bundled};
use penumbra::scene::{Scene, SceneSegment};
use penumbra::{DVec2, Segment};
use std::hint::black_box;
use std::time::{Duration, Instant};

const CLOUD_S1: Segment = Segment::new(DVec2::new(0.0, -0.5), DVec2::new(1.0, -0.5));
const CLOUD_S2: Segment = Segment::new(DVec2::new(1.0, 1.5), DVec2::new(0.0, 1.5));
const CRITERIA: [Criterion; 2] = [Criterion::Paper, Criterion::Bound];
/// Queries slower than this are left out of the criterion groups (the plain timing
/// already has them; ten criterion samples would take minutes).
const CRITERION_MAX_S: f64 = 1.0;

struct Setup {
    name: String,
    cache: Cache<AlignedBytes>,
    s1: Segment,
    s2: Segment,
    batch: usize,
}

fn setup(name: &str, segments: Vec<SceneSegment>, s1: Segment, s2: Segment, batch: usize) -> Setup {
    let baked = Scene::from_segments(segments)
        .bake(&BakeParams::default())
        .expect("bake");
    Setup {
        name: name.to_string(),
        cache: Cache::from_bytes(baked.to_aligned_bytes()).expect("open"),
        s1,
        s2,
        batch,
    }
}

fn ff(s: &Setup, eps: f64, criterion: Criterion) -> Answer {
    s.cache
        .query(
            &s.s1,
            &s.s2,
            &QueryOptions {
                eps,
                criterion,
                target: None,
            },
        )
        .expect("query")
}

/// Fastest of up to 3 runs, stopping once a second has been spent, and the last
/// result.
fn plain_time<T>(mut f: impl FnMut() -> T) -> (f64, T) {
    let mut best = f64::INFINITY;
    let mut spent = 0.0;
    let mut last = None;
    for _ in 0..3 {
        let t = Instant::now();
        let r = black_box(f());
        let dt = t.elapsed().as_secs_f64();
        best = best.min(dt);
        spent += dt;
        last = Some(r);
        if spent > 1.0 {
            break;
        }
    }
    (best, last.expect("ran at least once"))
}

fn rel_error(a: &Answer, exact: f64) -> f64 {
    (a.form_factor - exact).abs() / exact
}

/// The `ε_1%` of the module docs, with the answer there.
fn eps_at_one_percent(s: &Setup, criterion: Criterion, exact: f64) -> (f64, Answer) {
    const RUN: usize = 3;
    let mut streak: Vec<(f64, Answer)> = Vec::new();
    for k in 0..=48 {
        let eps = 0.04 * 2f64.powf(-(k as f64) / 4.0);
        let a = ff(s, eps, criterion);
        if rel_error(&a, exact) < 0.01 {
            streak.push((eps, a));
            if streak.len() == RUN {
                return streak[0];
            }
        } else {
            streak.clear();
        }
    }
    // Not met on the grid: ε = 0 is exact.
    (0.0, ff(s, 0.0, criterion))
}

/// What the criterion groups then measure again.
struct Point {
    criterion: Criterion,
    eps1: f64,
    t1: f64,
    t001: f64,
}

fn plain_single(s: &Setup) -> Vec<Point> {
    let (t0, a0) = plain_time(|| ff(s, 0.0, Criterion::Paper));
    let exact = a0.form_factor;
    println!(
        "plain {}: eps = 0: F = {:.10}, {:.1} ms, {} clusters visited, {} segments",
        s.name,
        exact,
        1e3 * t0,
        a0.clusters_visited,
        a0.segments
    );
    let mut out = Vec::new();
    for criterion in CRITERIA {
        let (eps1, a1) = eps_at_one_percent(s, criterion, exact);
        let (t1, _) = plain_time(|| ff(s, eps1, criterion));
        let (t001, a001) = plain_time(|| ff(s, 0.01, criterion));
        println!(
            "plain {} {}: eps_1% = {:.4e}: rel. error {:.3}%, estimate {:.3e}, {} visited, {} approximated, {} segments, {:.3} ms, t(0)/t(eps_1%) = {:.1}",
            s.name,
            criterion.name(),
            eps1,
            100.0 * rel_error(&a1, exact),
            a1.error_estimate,
            a1.clusters_visited,
            a1.clusters_approximated,
            a1.segments,
            1e3 * t1,
            t0 / t1
        );
        println!(
            "plain {} {}: eps = 0.01: rel. error {:.3}%, estimate {:.3e}, {} visited, {} approximated, {} segments, {:.3} ms, t(0)/t(0.01) = {:.1}",
            s.name,
            criterion.name(),
            100.0 * rel_error(&a001, exact),
            a001.error_estimate,
            a001.clusters_visited,
            a001.clusters_approximated,
            a001.segments,
            1e3 * t001,
            t0 / t001
        );
        out.push(Point {
            criterion,
            eps1,
            t1,
            t001,
        });
    }
    out
}

fn random_requests(s: &Setup, n: usize, eps: f64) -> Vec<Request> {
    let (min, max) = s.cache.cluster(0).expect("root").bounds();
    let bbox = penumbra::geometry::Aabb { min, max };
    let mut rng = Rng::new(17);
    let mut point = || {
        DVec2::new(
            rng.range(bbox.min.x, bbox.max.x),
            rng.range(bbox.min.y, bbox.max.y),
        )
    };
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let (a, b, c, d) = (point(), point(), point(), point());
        if a != b && c != d {
            out.push(Request {
                s1: Segment::new(a, b),
                s2: Segment::new(c, d),
                eps,
                target: None,
                line: 0,
            });
        }
    }
    out
}

fn plain_batch(s: &Setup) {
    let requests = random_requests(s, s.batch, 0.01);
    let mut per_thread = Vec::new();
    for threads in [2usize, 1] {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .expect("pool");
        let (t, answers) = plain_time(|| {
            pool.install(|| {
                s.cache.query_batch(
                    &requests,
                    &penumbra::query::BatchOptions {
                        criterion: Criterion::Paper,
                        method: penumbra::query::BatchMethod::Tables,
                        ..Default::default()
                    },
                )
            })
        });
        let nonzero = answers
            .iter()
            .filter(|a| a.as_ref().is_ok_and(|a| a.form_factor > 0.0))
            .count();
        per_thread.push(t);
        println!(
            "plain {} batch: {} random requests at eps = 0.01 on {threads} thread(s): {:.3} s, {:.1} queries/s ({nonzero} with F > 0)",
            s.name,
            requests.len(),
            t,
            requests.len() as f64 / t
        );
    }
    println!(
        "plain {} batch: speed-up 2 threads / 1 thread = {:.2}",
        s.name,
        per_thread[1] / per_thread[0]
    );
}

fn single_queries(c: &mut Bench, s: &Setup, points: &[Point]) {
    let mut g = c.benchmark_group(format!("query/{}", s.name));
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for p in points {
        for (label, eps, t) in [("eps=0.01", 0.01, p.t001), ("eps_1%", p.eps1, p.t1)] {
            if eps == 0.0 || t > CRITERION_MAX_S {
                continue;
            }
            g.bench_function(BenchmarkId::new(p.criterion.name(), label), |b| {
                b.iter(|| ff(s, black_box(eps), p.criterion))
            });
        }
    }
    g.finish();
}

fn sizes(c: &mut Bench) {
    let mut g = c.benchmark_group("query_vs_size");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(300))
        .measurement_time(Duration::from_secs(2));
    for n in [1_000usize, 10_000, 100_000] {
        let s = setup(
            &format!("cloud{n}"),
            random_cloud(n, 1),
            CLOUD_S1,
            CLOUD_S2,
            0,
        );
        for criterion in CRITERIA {
            let a = ff(&s, 0.01, criterion);
            println!(
                "cloud{n} {} eps = 0.01: F = {:.8}, {} visited, {} approximated, {} leaves, {} segments, estimate {:.3e}",
                criterion.name(),
                a.form_factor,
                a.clusters_visited,
                a.clusters_approximated,
                a.leaves_opened,
                a.segments,
                a.error_estimate
            );
            g.bench_function(BenchmarkId::new(criterion.name(), n), |b| {
                b.iter(|| ff(&s, black_box(0.01), criterion))
            });
        }
    }
    g.finish();
}

fn main() {
    let mut c = Bench::default().configure_from_args();
    let scenes = [
        setup(
            "validation",
            Bundled::validation().segments,
            Bundled::validation().s1.unwrap(),
            Bundled::validation().s2.unwrap(),
            256,
        ),
        setup("cloud4000", random_cloud(4000, 1), CLOUD_S1, CLOUD_S2, 64),
    ];
    let t = Instant::now();
    let exact = (scenes[0].cache)
        .query_exact(&scenes[0].s1, &scenes[0].s2)
        .expect("exact");
    println!(
        "plain validation: query_exact F = {:.10}, {:.3} s",
        exact.form_factor,
        t.elapsed().as_secs_f64()
    );
    let points: Vec<Vec<Point>> = scenes.iter().map(plain_single).collect();
    for s in &scenes {
        plain_batch(s);
    }
    for (s, p) in scenes.iter().zip(&points) {
        single_queries(&mut c, s, p);
    }
    sizes(&mut c);
    c.final_summary();
}
