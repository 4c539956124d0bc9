//! The Rust side of `python/bench.py`: the same batch through the library alone, to
//! measure what the Python binding adds.
//!
//!     cargo run --release -p penumbra-python --example rust_batch -- SCENE CACHE PAIRS.f64 RUNS
//!
//! PAIRS.f64 holds the pairs as little-endian f64, 8 a row (`numpy.ndarray.tofile`).
//! Prints, for each of RUNS runs, the wall and CPU seconds of the exact batch from the
//! scene (`visibility::form_factor` in parallel) and from the cache
//! (`Cache::query_batch`, exact), then the per-call time of one small exact form
//! factor.

use penumbra::query::{BatchMethod, BatchOptions, Request};
use penumbra::{Cache, Scene, Segment};
use rayon::prelude::*;
use std::time::Instant;

/// CPU seconds of the whole process (every thread), as Python's `time.process_time`.
fn cpu() -> f64 {
    let mut t = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: a valid pointer to a timespec; the clock exists on Linux.
    unsafe { libc::clock_gettime(libc::CLOCK_PROCESS_CPUTIME_ID, &mut t) };
    t.tv_sec as f64 + t.tv_nsec as f64 * 1e-9
}

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 5 {
        return Err("usage: rust_batch SCENE CACHE PAIRS.f64 RUNS".into());
    }
    let scene = Scene::load(&args[1])?;
    let cache = Cache::open(&args[2])?;
    let bytes = std::fs::read(&args[3])?;
    let runs: usize = args[4].parse()?;
    let v: Vec<f64> = bytes
        .chunks_exact(8)
        .map(|b| f64::from_le_bytes(b.try_into().unwrap_or([0; 8])))
        .collect();
    let requests: Vec<Request> = v
        .chunks_exact(8)
        .map(|p| Request {
            s1: Segment::from_coords(p[0], p[1], p[2], p[3]),
            s2: Segment::from_coords(p[4], p[5], p[6], p[7]),
            eps: 0.0,
            target: None,
            line: 0,
        })
        .collect();
    for _ in 0..runs {
        let c = cpu();
        let t = Instant::now();
        let f: Vec<f64> = requests
            .par_iter()
            .map(|r| {
                penumbra::visibility::form_factor(&r.s1, &r.s2, &scene.segments).unwrap_or(f64::NAN)
            })
            .collect();
        let scene_s = t.elapsed().as_secs_f64();
        let scene_cpu = cpu() - c;
        let c = cpu();
        let t = Instant::now();
        let opts = BatchOptions {
            method: BatchMethod::Exact,
            ..Default::default()
        };
        let answers = cache.query_batch(&requests, &opts);
        let cache_s = t.elapsed().as_secs_f64();
        let cache_cpu = cpu() - c;
        let sum: f64 = f.iter().sum();
        let sum_cache: f64 = answers
            .iter()
            .filter_map(|a| a.as_ref().ok())
            .map(|a| a.form_factor)
            .sum();
        println!(
            "scene_s {scene_s:.6} cache_s {cache_s:.6} sum {sum:.12} sum_cache {sum_cache:.12} \
             scene_cpu {scene_cpu:.6} cache_cpu {cache_cpu:.6}"
        );
    }
    // One small exact form factor (one occluder), as `penumbra.ff` computes it.
    let tiny = [penumbra::SceneSegment::opaque(Segment::from_coords(
        0.4, 0.5, 0.6, 0.5,
    ))];
    let (s1, s2) = (
        Segment::from_coords(0.0, 0.0, 1.0, 0.0),
        Segment::from_coords(1.0, 1.0, 0.0, 1.0),
    );
    let n = 20000;
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            penumbra::visibility::check_request(&s1, &s2)?;
            acc += penumbra::visibility::form_factor_with_stats(&s1, &s2, &tiny)?.0;
        }
        best = best.min(t.elapsed().as_secs_f64() / n as f64);
        std::hint::black_box(acc);
    }
    println!("small_ff_s {best:.9}");
    // S2 behind S1: nothing to integrate, F = 0 at once.
    let behind = Segment::from_coords(0.0, -1.0, 1.0, -1.0);
    let mut best0 = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut acc = 0.0;
        for _ in 0..n {
            penumbra::visibility::check_request(&s1, &behind)?;
            acc += penumbra::visibility::form_factor_with_stats(&s1, &behind, &tiny)?.0;
        }
        best0 = best0.min(t.elapsed().as_secs_f64() / n as f64);
        std::hint::black_box(acc);
    }
    println!("empty_ff_s {best0:.9}");
    Ok(())
}
