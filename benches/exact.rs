//! Exact form factor (docs/design.md §2): the validation scene and random clouds.
//!
//! The 10^4 cloud takes minutes per evaluation (the exact sweep is O(n^2) in the
//! occluders that see both segments), so it is timed once, outside criterion's
//! sampling, and printed with the others for the record.

use criterion::{criterion_group, criterion_main, Criterion};
use penumbra::scene::generate::{random_cloud, Bundled};
use penumbra::visibility::form_factor_with_stats;
use penumbra::Segment;
use std::hint::black_box;
use std::time::Instant;

/// S1 under the unit square facing up, S2 above it facing down.
fn cloud_request() -> (Segment, Segment) {
    (
        Segment::from_coords(0.0, -0.5, 1.0, -0.5),
        Segment::from_coords(1.0, 1.5, 0.0, 1.5),
    )
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("exact_form_factor");
    g.sample_size(10);
    let scene = Bundled::validation().segments;
    g.bench_function("validation", |b| {
        b.iter(|| {
            form_factor_with_stats(
                black_box(&Bundled::validation().s1.unwrap()),
                black_box(&Bundled::validation().s2.unwrap()),
                black_box(&scene),
            )
            .unwrap()
        })
    });
    let (s1, s2) = cloud_request();
    for n in [100usize, 1000] {
        let cloud = random_cloud(n, 1);
        g.bench_function(format!("cloud_{n}"), |b| {
            b.iter(|| form_factor_with_stats(&s1, &s2, black_box(&cloud)).unwrap())
        });
    }
    g.finish();
    if std::env::var_os("PENUMBRA_BENCH_SKIP_10K").is_none() {
        let cloud = random_cloud(10_000, 1);
        let t = Instant::now();
        let (f, st) = form_factor_with_stats(&s1, &s2, &cloud).unwrap();
        println!(
            "exact_form_factor/cloud_10000 (one run): {:.2} s, F = {f:.12}, {st:?}",
            t.elapsed().as_secs_f64()
        );
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
