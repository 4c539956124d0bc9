//! The benchmark table of target queries (issue "accuracy on demand"): per-query time
//! (one thread, in process) and the true error reached, for relative targets 1e-2,
//! 1e-3, 1e-4 and the exact path, on band clouds of optical depth about 1, and the
//! all-pairs job of a 40-wall enclosure around 1000 occluders (2 threads).
//!
//! `cargo run --release --example bench_targets [N ...]` (default 250 1000 4000;
//! 16000 takes minutes for its exact reference). The machine is shared: read ratios
//! measured in one run, and the absolute figures as a record.
use penumbra::bake::{bake, BakeParams};
use penumbra::cache::{to_aligned_bytes, Cache};
use penumbra::query::{self, query, query_exact, QueryOptions, Request, Target};
use penumbra::scene::generate;
use penumbra::scene::Scene;
use penumbra::visibility::form_factor_with_stats;
use std::time::Instant;

fn main() {
    let sizes: Vec<usize> = {
        let v: Vec<usize> = std::env::args()
            .skip(1)
            .map(|s| s.parse().expect("N"))
            .collect();
        if v.is_empty() {
            vec![250, 1000, 4000]
        } else {
            v
        }
    };
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    println!("| occluders | exact (kinetic) | target 1e-2 | target 1e-3 | target 1e-4 |");
    println!("|---|---|---|---|---|");
    for &n in &sizes {
        let b = generate::band_bundled(n, 1).expect("band");
        let (s1, s2) = (b.s1.expect("s1"), b.s2.expect("s2"));
        let scene = Scene::from_segments(b.segments.clone());
        let cache = Cache::from_bytes(to_aligned_bytes(
            &bake(&scene, &BakeParams::default()).expect("bake"),
        ))
        .expect("open");
        let t = Instant::now();
        let (f, _) = form_factor_with_stats(&s1, &s2, &b.segments).unwrap();
        let t_exact = t.elapsed().as_secs_f64();
        let mut row = format!("| {n} | {:.1} ms (F = {f:.10}) |", 1e3 * t_exact);
        for r in [1e-2, 1e-3, 1e-4] {
            let o = QueryOptions {
                target: Some(Target::Rel(r)),
                ..QueryOptions::default()
            };
            let a = one.install(|| query(&cache, &s1, &s2, &o)).expect("query");
            row.push_str(&format!(
                " {:.1} ms, true {:.1e} (est {:.1e}, {}) |",
                1e3 * a.time_s,
                (a.form_factor - f).abs() / f,
                a.error_estimate / f,
                a.stopped_by
            ));
        }
        println!("{row}");
    }
    // The enclosure job: all ordered pairs of 40 walls around 1000 occluders.
    let e = generate::enclosure_bundled(40, 1000, 1).expect("enclosure");
    let walls = generate::enclosure_walls(40);
    let scene = Scene::from_segments(e.segments.clone());
    let cache = Cache::from_bytes(to_aligned_bytes(
        &bake(&scene, &BakeParams::default()).expect("bake"),
    ))
    .expect("open");
    let pairs: Vec<(usize, usize)> = (0..40)
        .flat_map(|i| (0..40).filter(move |&j| j != i).map(move |j| (i, j)))
        .collect();
    let t = Instant::now();
    let exact: Vec<f64> = pairs
        .iter()
        .map(|&(i, j)| {
            query_exact(&cache, &walls[i], &walls[j])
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
        let ans = query::query_batch(&cache, &reqs, query::Criterion::Paper, false);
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
