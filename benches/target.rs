//! Target-error queries (docs/design.md §5.1) on band clouds of optical depth about 1:
//! one query at relative targets 1e-2 and 1e-3 against the exact path, one thread, in
//! process. `examples/bench_targets.rs` prints the full table (with the true errors and
//! the enclosure job); this bench keeps the per-query times under criterion.

use criterion::{criterion_group, criterion_main, Criterion};
use penumbra::bake::{bake, BakeParams};
use penumbra::cache::{to_aligned_bytes, AlignedBytes, Cache};
use penumbra::query::{query, query_exact, QueryOptions, Target};
use penumbra::scene::generate;
use penumbra::scene::Scene;
use penumbra::Segment;
use std::hint::black_box;

fn setup(n: usize) -> (Cache<AlignedBytes>, Segment, Segment) {
    let b = generate::band_bundled(n, 1).expect("band");
    let scene = Scene::from_segments(b.segments.clone());
    let baked = bake(&scene, &BakeParams::default()).expect("bake");
    (
        Cache::from_bytes(to_aligned_bytes(&baked)).expect("open"),
        b.s1.expect("s1"),
        b.s2.expect("s2"),
    )
}

fn bench(c: &mut Criterion) {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .expect("pool");
    let mut g = c.benchmark_group("target_query");
    g.sample_size(10);
    for n in [1000usize, 4000] {
        let (cache, s1, s2) = setup(n);
        for r in [1e-2, 1e-3] {
            let o = QueryOptions {
                target: Some(Target::Rel(r)),
                ..QueryOptions::default()
            };
            g.bench_function(format!("band{n}_rel{r:e}"), |b| {
                b.iter(|| {
                    pool.install(|| {
                        query(&cache, black_box(&s1), black_box(&s2), &o).expect("query")
                    })
                })
            });
        }
        g.bench_function(format!("band{n}_exact"), |b| {
            b.iter(|| query_exact(&cache, black_box(&s1), black_box(&s2)).expect("exact"))
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
