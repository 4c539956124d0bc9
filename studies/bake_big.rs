//! The bake of a big random cloud, for the figures of docs/design.md: time, peak memory
//! (VmHWM from /proc/self/status) and table bytes.
//!
//!     cargo run --release --example bake_big -- 1000000 [SEED] [--leaf-size N]
//!         [--write CACHE] [--in-memory]
//!
//! The scene is `penumbra::scene::generate::random_cloud(n, seed)` (opaque segments in the
//! unit square, about two crossings per line), baked with `BakeParams::default()`
//! (or another leaf size). By default the bake is streamed to its cache
//! (`BakePlan::write`, what `penumbra bake` does): to CACHE, or to a
//! temporary file that is removed at the end. `--in-memory` bakes into a `Baked` value
//! first (`Scene::bake`) and then writes it with `Baked::write` if
//! `--write` is given: the way every bake went before streaming, for comparison.

use penumbra::bake::{BakeParams, BakePlan};
use penumbra::scene::Scene;
use std::path::PathBuf;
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

fn fail(e: impl std::fmt::Display) -> ! {
    eprintln!("error: {e}");
    std::process::exit(1);
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let n: usize = args
        .first()
        .and_then(|a| a.parse().ok())
        .unwrap_or(1_000_000);
    let seed: u64 = args
        .get(1)
        .filter(|a| !a.starts_with("--"))
        .and_then(|a| a.parse().ok())
        .unwrap_or(1);
    let write = args
        .iter()
        .position(|a| a == "--write")
        .and_then(|i| args.get(i + 1))
        .map(PathBuf::from);
    let in_memory = args.iter().any(|a| a == "--in-memory");
    let t0 = Instant::now();
    let scene = Scene::from_segments(penumbra::scene::generate::random_cloud(n, seed));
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
    if in_memory {
        let baked = scene.bake(&params).unwrap_or_else(|e| fail(e));
        let h = &baked.hierarchy;
        println!(
            "bake in memory: {:.2} s on {} threads; {} levels, {} internal clusters, {} leaves",
            t1.elapsed().as_secs_f64(),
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
            baked.write(&path).unwrap_or_else(|e| fail(e));
            let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
            println!(
                "write: {} ({size} bytes) in {:.2} s, VmHWM {}",
                path.display(),
                t2.elapsed().as_secs_f64(),
                vm_hwm()
            );
        }
        return;
    }
    let plan = BakePlan::new(&scene, &params).unwrap_or_else(|e| fail(e));
    drop(scene);
    let (path, remove) = match write {
        Some(p) => (p, false),
        None => (
            std::env::temp_dir().join(format!("bake_big-{}.pbc", std::process::id())),
            true,
        ),
    };
    plan.write(&path, penumbra::Progress::default())
        .unwrap_or_else(|e| fail(e));
    let size = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
    let h = &plan.hierarchy;
    println!(
        "bake streamed to {} ({size} bytes): {:.2} s on {} threads; {} levels, {} internal clusters, {} leaves",
        path.display(),
        t1.elapsed().as_secs_f64(),
        rayon::current_num_threads(),
        h.levels(),
        h.internal_count(),
        h.leaf_count()
    );
    println!(
        "tables: {} bytes per internal cluster, {} bytes in all; per-θ store {} bytes",
        params.table_bytes_per_cluster(),
        plan.table_rows() as u64 * params.table_bytes_per_cluster(),
        plan.store_bytes()
    );
    println!("peak memory: VmHWM {}", vm_hwm());
    if remove {
        let _ = std::fs::remove_file(&path);
    }
}
