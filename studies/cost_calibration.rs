//! How well the cost model of target queries (docs/design.md §5.1, `src/query/cost.rs`)
//! predicts this machine: per scene, the predicted and measured cost of the exact
//! answer and of one sampled direction, and the implied constants.
//!
//! `cargo run --release --example cost_calibration [N ...]` (band sizes, default 1000
//! 4000 16000; then the strip of `STRIP_N` occluders, default 8000, the louvres and the
//! lattice). One thread; each time is the fastest of `PENUMBRA_RUNS` runs (3).
//!
//! Only ratios decide anything: a target query compares the exact cost with the cost
//! of measuring, both in the model's nanoseconds. The column to read is `exact/dir`,
//! measured over predicted for the exact answer divided by the same for a direction:
//! near 1 the query's choices are the ones the machine would make; above 1 the exact
//! answer is dearer than the model thinks (the query measures less than it could),
//! below 1 cheaper (it measures more than it should).
use penumbra::bake::BakeParams;
use penumbra::cache::Cache;
use penumbra::query::QueryOptions;
use penumbra::scene::generate;
use penumbra::scene::Scene;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let runs: usize = std::env::var("PENUMBRA_RUNS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(3);
    let mut sizes: Vec<usize> = args.iter().filter_map(|s| s.parse().ok()).collect();
    if sizes.is_empty() {
        sizes = vec![1000, 4000, 16000];
    }
    let strip_n: usize = std::env::var("STRIP_N")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(8000);
    let mut cases: Vec<(String, generate::Bundled)> = sizes
        .iter()
        .map(|&n| {
            (
                format!("band {n}"),
                generate::Bundled::band(n, 1).expect("band"),
            )
        })
        .collect();
    cases.push((
        format!("strip {strip_n}"),
        generate::Bundled::strip(strip_n, 1).expect("strip"),
    ));
    cases.push((
        "louvres 1000".into(),
        generate::Bundled::louvres(1000).expect("louvres"),
    ));
    cases.push((
        "lattice 20x200".into(),
        generate::Bundled::lattice(20, 200).expect("lattice"),
    ));
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    println!("| scene | swaps (free) | exact predicted | measured | ns/swap | direction predicted | measured (ε .03) | exact/dir |");
    println!("|---|---|---|---|---|---|---|---|");
    for (name, b) in &cases {
        let (s1, s2) = (b.s1.expect("s1"), b.s2.expect("s2"));
        let scene = Scene::from_segments(b.segments.clone());
        let cache = Cache::from_bytes(
            scene
                .bake(&BakeParams::default())
                .expect("bake")
                .to_aligned_bytes(),
        )
        .expect("open");
        let Some(p) = cache.predict_cost(&s1, &s2).expect("prediction") else {
            println!("| {name} | nothing in the hull | | | | | | |");
            continue;
        };
        let exact = (0..runs)
            .map(|_| {
                one.install(|| cache.query_exact(&s1, &s2))
                    .expect("exact")
                    .time_s
            })
            .fold(f64::INFINITY, f64::min);
        let eps = QueryOptions {
            eps: 0.03,
            ..QueryOptions::default()
        };
        let dir = (0..runs)
            .filter_map(|_| {
                let a = one.install(|| cache.query(&s1, &s2, &eps)).expect("eps");
                (a.samples > 0).then(|| a.estimate_s / a.samples as f64)
            })
            .fold(f64::INFINITY, f64::min);
        let swaps_used = p.free_swaps.unwrap_or(p.swaps);
        let free = p
            .free_swaps
            .map_or(String::new(), |f| format!(" ({f:.3e} free)"));
        let (ex_ratio, dir_cell, ratio_cell) = if dir.is_finite() {
            let r = (exact * 1e9 / p.exact_ns) / (dir * 1e9 / p.direction_ns);
            (
                exact * 1e9 / p.exact_ns,
                format!("{:.1} µs", dir * 1e6),
                format!("{r:.2}"),
            )
        } else {
            (exact * 1e9 / p.exact_ns, "not sampled".into(), "".into())
        };
        println!(
            "| {name} | {:.3e}{free} | {:.1} ms | {:.1} ms ({ex_ratio:.2}×) | {:.0} | {:.1} µs | {dir_cell} | {ratio_cell} |",
            p.swaps,
            p.exact_ns * 1e-6,
            exact * 1e3,
            exact * 1e9 / swaps_used.max(1.0),
            p.direction_ns * 1e-3,
        );
    }
}
