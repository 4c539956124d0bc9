//! Bake a scene once, then answer form factors from its cache: to an error target, at
//! the paper's ε, exactly, and a batch of requests in parallel.
//!
//!     cargo run --release --example bake_and_query [SCENE]
//!
//! SCENE defaults to the bundled `scenes/validation.scene` (a light S1 and a screen S2
//! with 1100 small occluders between them); its S1 and S2 are the requests.

use penumbra::{BakeParams, Cache, Criterion, QueryOptions, Request, Scene, Segment, Target};
use penumbra::{BatchMethod, BatchOptions};

// Any error of the library converts with `?` (each is a `std::error::Error`); a program
// that keeps one type can use `penumbra::Result` and the umbrella `penumbra::Error`.
fn main() -> Result<(), Box<dyn std::error::Error>> {
    let scene_path = std::env::args()
        .nth(1)
        .unwrap_or_else(|| "scenes/validation.scene".into());
    let scene = Scene::load(&scene_path)?;

    // The bake: the cluster hierarchy and the θ-tables of every cluster, written as one
    // cache file (atomically, and the same scene gives the same bytes).
    let cache_path =
        std::env::temp_dir().join(format!("bake_and_query-{}.pbc", std::process::id()));
    scene.bake(&BakeParams::default())?.write(&cache_path)?;
    let cache = Cache::open(&cache_path)?;
    println!(
        "{scene_path}: {} segments, cache of {} bytes, {} clusters",
        scene.segments.len(),
        cache.len(),
        cache.node_count()
    );

    // The bundled scene's query: S1 a light facing +x, S2 a screen 3 away facing it.
    let s1 = Segment::from_coords(0.0, 0.5, 0.0, -0.5);
    let s2 = Segment::from_coords(3.0, -0.5, 3.0, 0.5);

    let exact = cache.query_exact(&s1, &s2)?;
    println!("exact          F = {:.10}", exact.form_factor);
    for target in [Target::Rel(1e-2), Target::Rel(1e-3), Target::Abs(1e-5)] {
        let opts = QueryOptions {
            target: Some(target),
            ..Default::default()
        };
        let a = cache.query(&s1, &s2, &opts)?;
        println!(
            "{:<14} F = {:.10}, estimated error {:.1e}, true error {:.1e}, {} of {} clusters visited approximated",
            format!("{} {}", target.name(), target.value()),
            a.form_factor,
            a.error_estimate,
            (a.form_factor - exact.form_factor).abs(),
            a.clusters_approximated,
            a.clusters_visited,
        );
    }
    let a = cache.query(
        &s1,
        &s2,
        &QueryOptions {
            eps: 0.01,
            criterion: Criterion::Paper,
            target: None,
        },
    )?;
    println!(
        "eps 0.01       F = {:.10}, estimated error {:.1e}",
        a.form_factor, a.error_estimate
    );

    // A batch: the screen cut into eight pieces, each answered to 1% in parallel (the
    // answers are the same on any number of threads).
    let requests: Vec<Request> = (0..8)
        .map(|k| {
            let (y0, y1) = (-0.5 + k as f64 / 8.0, -0.5 + (k + 1) as f64 / 8.0);
            Request {
                s1,
                s2: Segment::from_coords(3.0, y0, 3.0, y1),
                eps: 0.0,
                target: Some(Target::Rel(1e-2)),
                line: k + 1,
            }
        })
        .collect();
    let opts = BatchOptions {
        method: BatchMethod::Tables,
        ..Default::default()
    };
    let mut sum = 0.0;
    for (r, a) in requests.iter().zip(cache.query_batch(&requests, &opts)) {
        let a = a?;
        println!("piece {}        F = {:.10}", r.line, a.form_factor);
        sum += a.form_factor;
    }
    // Form factors to the pieces of a receiver add up to the form factor to the whole.
    println!("sum of pieces  F = {sum:.10}");
    std::fs::remove_file(&cache_path).ok();
    Ok(())
}
