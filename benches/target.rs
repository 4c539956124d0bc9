//! Approximate queries (docs/design.md §5.1) against the exact path, one thread, in
//! process: ε .01 and .03 (each with its error estimate) and relative targets 1e-2,
//! 1e-3 and 1e-4, on band clouds of optical depth about 1 (1000 and 4000 occluders), a
//! long strip (1000 occluders between two 1000-long segments 1 apart: `penumbra scene
//! strip --n 1000`) a regular grating (`penumbra scene louvres --n 1000`) and a regular lattice
//! (`penumbra scene lattice --rows 20 --cols 200`). `studies/bench_targets.rs` prints the full table (with the true errors and
//! the enclosure job); this bench keeps the per-query times under criterion.

use criterion::{criterion_group, criterion_main, Criterion};
use penumbra::bake::BakeParams;
use penumbra::cache::{AlignedBytes, Cache};
use penumbra::query::{QueryOptions, Target};
use penumbra::scene::generate;
use penumbra::scene::Scene;
use penumbra::Segment;
use std::hint::black_box;

fn setup(b: generate::Bundled) -> (Cache<AlignedBytes>, Segment, Segment) {
    let scene = Scene::from_segments(b.segments.clone());
    let baked = scene.bake(&BakeParams::default()).expect("bake");
    (
        Cache::from_bytes(baked.to_aligned_bytes()).expect("open"),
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
    let cases = [
        ("band1000", generate::Bundled::band(1000, 1).expect("band")),
        ("band4000", generate::Bundled::band(4000, 1).expect("band")),
        (
            "strip1000",
            generate::Bundled::strip(1000, 1).expect("strip"),
        ),
        (
            "louvres1000",
            generate::Bundled::louvres(1000).expect("louvres"),
        ),
        (
            "lattice20x200",
            generate::Bundled::lattice(20, 200).expect("lattice"),
        ),
    ];
    for (name, b) in cases {
        let (cache, s1, s2) = setup(b);
        let mut opts: Vec<(String, QueryOptions)> = [0.01, 0.03]
            .iter()
            .map(|&eps| {
                let o = QueryOptions {
                    eps,
                    ..QueryOptions::default()
                };
                (format!("eps{eps}"), o)
            })
            .collect();
        for r in [1e-2, 1e-3, 1e-4] {
            let o = QueryOptions {
                target: Some(Target::Rel(r)),
                ..QueryOptions::default()
            };
            opts.push((format!("rel{r:e}"), o));
        }
        for (label, o) in &opts {
            g.bench_function(format!("{name}_{label}"), |b| {
                b.iter(|| {
                    pool.install(|| {
                        cache
                            .query(black_box(&s1), black_box(&s2), o)
                            .expect("query")
                    })
                })
            });
        }
        g.bench_function(format!("{name}_exact"), |b| {
            b.iter(|| {
                pool.install(|| {
                    cache
                        .query_exact(black_box(&s1), black_box(&s2))
                        .expect("exact")
                })
            })
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
