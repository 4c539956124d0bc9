//! Bake time against scene size (random opaque clouds of `penumbra::scene::generate`), with
//! the default parameters, in memory and streamed to a cache file (what `penumbra
//! bake` does). Few samples: a 10^5 bake takes seconds. (The Haar path against direct
//! block averages, `RowPath` in src/bake/tables.rs, is internal and compiled for the
//! unit tests only; the figure in the bake's documentation was measured here before.)
//!
//!     cargo bench --bench bake
//!
//! The 10^6 figure is measured by hand (time and peak memory, streamed by default,
//! `--in-memory` for the in-memory bake and write):
//!
//!     /usr/bin/time -v cargo run --release --example bake_big -- 1000000

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use penumbra::bake::{BakeParams, BakePlan};
use penumbra::scene::Scene;
use std::time::Duration;

fn bake_sizes(c: &mut Criterion) {
    let mut g = c.benchmark_group("bake");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    for n in [1_000usize, 10_000, 100_000] {
        let scene = Scene::from_segments(penumbra::scene::generate::random_cloud(n, 1));
        let params = BakeParams::default();
        g.bench_with_input(BenchmarkId::new("random_cloud", n), &scene, |b, s| {
            b.iter(|| s.bake(&params).expect("valid scene"))
        });
    }
    g.finish();
}

fn streamed(c: &mut Criterion) {
    let mut g = c.benchmark_group("bake_streamed");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    let dir = std::env::temp_dir().join(format!("penumbra-bench-bake-{}", std::process::id()));
    let path = dir.join("bench.pbc");
    for n in [1_000usize, 10_000] {
        let scene = Scene::from_segments(penumbra::scene::generate::random_cloud(n, 1));
        let params = BakeParams::default();
        g.bench_with_input(BenchmarkId::new("random_cloud", n), &scene, |b, s| {
            b.iter(|| {
                let plan = BakePlan::new(s, &params).expect("valid scene");
                plan.write(&path, penumbra::Progress::default())
                    .expect("write")
            })
        });
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(benches, bake_sizes, streamed);
criterion_main!(benches);
