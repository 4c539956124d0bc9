//! The exact matrix (`Method::Exact`, one kinetic sweep of line space) on the goal
//! scenes of `penumbra scene enclosure`: a box [−1.2, 2.2] × [0, 2] cut into K walls
//! around n occluders of the band cloud (`generate::enclosure_walls`,
//! `generate::band_cloud`).
//!
//! K = 40, n = 1000 (opaque, and semi-transparent at t = 0.5) is sampled by criterion;
//! the larger goal scenes take seconds, so they are timed once each and printed (skip
//! them with `PENUMBRA_BENCH_SKIP_LARGE=1`). Run with `RAYON_NUM_THREADS=2` for the
//! goal table.

use criterion::{criterion_group, criterion_main, Criterion};
use penumbra::enclosure::matrix::{compute, MatrixOptions, Method};
use penumbra::scene::generate::{band_cloud, enclosure_walls};
use penumbra::scene::SceneSegment;
use std::hint::black_box;
use std::time::Instant;

type Walls = Vec<(String, penumbra::Segment)>;

fn scene(k: usize, n: usize, t: f64) -> (Walls, Vec<SceneSegment>) {
    let walls = enclosure_walls(k)
        .into_iter()
        .enumerate()
        .map(|(i, s)| (format!("wall{i}"), s))
        .collect();
    let occ = band_cloud(n, 1)
        .into_iter()
        .map(|o| SceneSegment { t, ..o })
        .collect();
    (walls, occ)
}

fn exact() -> MatrixOptions<'static> {
    MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("matrix_exact");
    g.sample_size(10);
    for t in [0.0, 0.5] {
        let (walls, occ) = scene(40, 1000, t);
        g.bench_function(format!("k40_n1000_t{t}"), |b| {
            b.iter(|| compute(black_box(&walls), black_box(&occ), &exact()).unwrap())
        });
    }
    g.finish();
    if std::env::var_os("PENUMBRA_BENCH_SKIP_LARGE").is_none() {
        for (k, n) in [(200usize, 2000usize), (4000, 1000)] {
            let (walls, occ) = scene(k, n, 0.0);
            let t = Instant::now();
            let m = compute(&walls, &occ, &exact()).unwrap();
            println!(
                "matrix_exact/k{k}_n{n} (one run): {:.2} s, {} swaps, {} threads",
                t.elapsed().as_secs_f64(),
                m.directions,
                rayon::current_num_threads()
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
