//! The exact matrix against `penumbra ff` pair by pair on a scene file: times the
//! matrix (`Method::Exact`), then the exact pair integral (`visibility::form_factor`,
//! what `ff` runs) on every `stride`-th ordered pair, and prints the largest
//! difference and the pair-by-pair time extrapolated to all K(K−1) pairs.
//!
//! `cargo run --release --example matrix_vs_ff -- SCENE [STRIDE]`

use penumbra::enclosure::matrix::{compute_scene, MatrixOptions, Method};
use penumbra::scene::SceneSegment;
use std::time::Instant;

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let Some(path) = args.get(1) else {
        eprintln!("usage: matrix_vs_ff SCENE [STRIDE]");
        std::process::exit(2);
    };
    let stride: usize = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(1).max(1);
    let scene = penumbra::Scene::load(std::path::Path::new(path)).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let opts = MatrixOptions {
        method: Method::Exact,
        ..Default::default()
    };
    let t = Instant::now();
    let m = compute_scene(&scene, &opts).unwrap_or_else(|e| {
        eprintln!("error: {e}");
        std::process::exit(1)
    });
    let matrix_s = t.elapsed().as_secs_f64();
    if scene.surfaces.iter().any(|s| s.combine.is_some()) {
        println!("matrix {matrix_s:.3} s; combined surfaces: no pair-by-pair comparison");
        return;
    }
    let all: Vec<SceneSegment> = scene.segments.clone();
    let k = m.k();
    let seg = |i: usize| scene.segments[scene.surfaces[i].segment].seg;
    let (mut worst, mut n) = (0.0f64, 0usize);
    let mut worst_pair = (0, 0, 0.0, 0.0);
    let t = Instant::now();
    let mut idx = 0usize;
    for i in 0..k {
        for j in 0..k {
            if i == j {
                continue;
            }
            idx += 1;
            if idx % stride != 0 {
                continue;
            }
            let f = penumbra::visibility::form_factor(&seg(i), &seg(j), &all).unwrap();
            if (f - m.get(i, j)).abs() > worst {
                worst = (f - m.get(i, j)).abs();
                worst_pair = (i, j, m.get(i, j), f);
            }
            n += 1;
        }
    }
    let per_pair = t.elapsed().as_secs_f64() / n.max(1) as f64;
    let pairs = k * (k - 1);
    println!(
        "K {k}: matrix {matrix_s:.3} s ({} swaps, {} threads); ff on {n} of {pairs} pairs: \
         {:.3} ms each, {:.1} s for all (x{:.0} the matrix); largest |F - ff| {worst:.2e} \
         ({} -> {}: matrix {:e}, ff {:e})",
        m.directions,
        rayon::current_num_threads(),
        per_pair * 1e3,
        per_pair * pairs as f64,
        per_pair * pairs as f64 / matrix_s,
        m.names[worst_pair.0],
        m.names[worst_pair.1],
        worst_pair.2,
        worst_pair.3
    );
}
