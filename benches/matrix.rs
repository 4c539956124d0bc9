//! The all-pairs view-factor matrix's sampled path (`penumbra::enclosure::matrix`; the
//! exact sweep is `benches/matrix_exact.rs`): the goal scenes
//! (`generate::enclosure_walls`, `generate::band_cloud`, as `penumbra scene enclosure`), a box
//! [−1.2, 2.2] × [0, 2] cut into K wall pieces around n random opaque occluders in the
//! band y ∈ [0.6, 1.4], x ∈ [−1, 2] (lengths uniform in [0.5, 1.5] × 4.8 / n).
//!
//! K = 40 is run at `max_error` 3e-4, where the p95 error against the exact pair values
//! is below 1e-5 (the estimate bounds the worst entry; see the `goal_k40` test in
//! tests/api/matrix.rs). The K = 400 scenes take seconds per run,
//! so they are timed once each, outside criterion's sampling, at `max_error` 1e-3.

use criterion::{criterion_group, criterion_main, Criterion};
use penumbra::enclosure::matrix::{compute, MatrixOptions, Method};
use penumbra::scene::generate::{band_cloud, enclosure_walls};
use std::hint::black_box;
use std::time::Instant;

fn scene(
    k: usize,
    n: usize,
) -> (
    Vec<(String, penumbra::Segment)>,
    Vec<penumbra::scene::SceneSegment>,
) {
    let walls = enclosure_walls(k)
        .into_iter()
        .enumerate()
        .map(|(i, s)| (format!("wall{i}"), s))
        .collect();
    (walls, band_cloud(n, 1))
}

fn opts(max_error: f64) -> MatrixOptions<'static> {
    MatrixOptions {
        max_error: Some(max_error),
        method: Method::Sampled,
        ..Default::default()
    }
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("matrix");
    g.sample_size(10);
    let (walls, occ) = scene(40, 1000);
    g.bench_function("k40_n1000_max_error_3e-4", |b| {
        b.iter(|| compute(black_box(&walls), black_box(&occ), &opts(3e-4)).unwrap())
    });
    g.finish();
    if std::env::var_os("PENUMBRA_BENCH_SKIP_400").is_none() {
        for n in [1000usize, 10_000] {
            let (walls, occ) = scene(400, n);
            let t = Instant::now();
            let m = compute(&walls, &occ, &opts(1e-3)).unwrap();
            println!(
                "matrix/k400_n{n}_max_error_1e-3 (one run): {:.2} s, {} directions, largest \
                 estimate {:.3e}, {} threads",
                t.elapsed().as_secs_f64(),
                m.directions,
                m.max_error_estimate(),
                rayon::current_num_threads()
            );
        }
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
