//! The bake of a big random cloud, for the figures of the report: time, peak memory
//! (VmHWM from /proc/self/status) and table bytes.
//!
//!     cargo run --release --example bake_big -- 1000000 [SEED] [--leaf-size N] [--write CACHE]
//!
//! The scene is `penumbra::generate::random_cloud(n, seed)` (opaque segments in the
//! unit square, about two crossings per line), baked with `BakeParams::default()`
//! (or another leaf size).

use penumbra::bake::{self, BakeParams};
use penumbra::scene::Scene;
use std::time::Instant;

fn vm_hwm() -> String {
    std::fs::read_to_string("/proc/self/status")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("VmHWM"))
                .map(|l| l.split_whitespace().skip(1).collect::<Vec<_>>().join(" "))
        })
        .unwrap_or_else(|| "unknown".into())
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let seed: u64 = args.get(1).and_then(|a| a.parse().ok()).unwrap_or(1);
    let write = args
        .iter()
        .position(|a| a == "--write")
        .and_then(|i| args.get(i + 1))
        .cloned();
    let t0 = Instant::now();
    let scene = Scene::from_segments(penumbra::generate::random_cloud(n, seed));
    let t_gen = t0.elapsed();
    println!(
        "scene: {n} segments (seed {seed}) in {:.2} s, VmHWM {}",
        t_gen.as_secs_f64(),
        vm_hwm()
    );
    let mut params = BakeParams::default();
    if let Some(l) = args
        .iter()
        .position(|a| a == "--leaf-size")
        .and_then(|i| args.get(i + 1))
    {
        params.leaf_size = l.parse().unwrap_or(params.leaf_size);
    }
    let t1 = Instant::now();
    let baked = match bake::bake(&scene, &params) {
        Ok(b) => b,
        Err(e) => {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
    };
    let t_bake = t1.elapsed();
    let h = &baked.hierarchy;
    println!(
        "bake: {:.2} s on {} threads; {} levels, {} internal clusters, {} leaves",
        t_bake.as_secs_f64(),
        rayon::current_num_threads(),
        h.levels(),
        h.internal_count(),
        h.leaf_count()
    );
    println!(
        "tables: {} bytes per internal cluster, {} bytes in all ({:.1} MiB)",
        params.table_bytes_per_cluster(),
        baked.tables.len() * 4,
        (baked.tables.len() * 4) as f64 / (1 << 20) as f64
    );
    println!("peak memory after bake: VmHWM {}", vm_hwm());
    if let Some(path) = write {
        let t2 = Instant::now();
        if let Err(e) = penumbra::cache::write(std::path::Path::new(&path), &baked) {
            eprintln!("error: {e}");
            std::process::exit(1);
        }
        let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        println!(
            "write: {path} ({size} bytes) in {:.2} s, VmHWM {}",
            t2.elapsed().as_secs_f64(),
            vm_hwm()
        );
    }
}
