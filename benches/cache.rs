//! Cache file: `open` time against file size (it must be flat: C-OPEN-COST in
//! formats/cache.md) and `verify` throughput.
//!
//! Caches of about 1 MB, 100 MB and 1 GB are baked once per run from generated scenes
//! (`penumbra::scene::generate::random_cloud`, streamed to a temp folder with
//! `penumbra::cache::write_plan` as `penumbra bake` does; the folder is removed at the
//! end). `n_theta` is chosen so that the tables bring the file to about the size asked.
//! `PENUMBRA_CACHE_BENCH_MB=1,100` picks other sizes.
//!
//!     cargo bench --bench cache

use criterion::{BenchmarkId, Criterion, Throughput};
use penumbra::bake::{BakeParams, BakePlan};
use penumbra::cache::Cache;
use penumbra::scene::generate::random_cloud;
use penumbra::scene::Scene;
use std::hint::black_box;
use std::path::PathBuf;
use std::time::{Duration, Instant};

struct Files {
    dir: PathBuf,
    caches: Vec<(String, PathBuf, u64)>,
}

impl Drop for Files {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.dir);
    }
}

/// The scene and parameters of a cache of about `mb` MB: a cloud of `1000 √mb`
/// segments (so that the node and segment sections are not trivial), cheap bake
/// parameters, and n_theta chosen so that the tables make up the rest of the size.
fn plan_for(mb: u64) -> BakePlan {
    let target = mb * 1_000_000;
    let n = (1000.0 * (mb as f64).sqrt()).round() as usize;
    let scene = Scene::from_segments(random_cloud(n.max(8), mb));
    let mut params = BakeParams {
        leaf_size: 4,
        n_theta: 4,
        n_r: 16,
        k: 1,
        r1_scales: 1,
        ..BakeParams::default()
    };
    // The hierarchy does not depend on n_theta: the first plan counts the table rows.
    let rows = BakePlan::new(&scene, &params).expect("plan").table_rows() as u64;
    let fixed = (4 * n as u64) * 56 + n as u64 * 48;
    let row = (rows * params.table_kinds() as u64 * 4).max(1);
    params.n_theta =
        (target.saturating_sub(fixed) / row).clamp(4, BakeParams::MAX_N_THETA as u64) as u32;
    BakePlan::new(&scene, &params).expect("plan")
}

fn make_files() -> Files {
    let sizes: Vec<u64> = std::env::var("PENUMBRA_CACHE_BENCH_MB")
        .ok()
        .map(|v| v.split(',').filter_map(|x| x.trim().parse().ok()).collect())
        .unwrap_or_else(|| vec![1, 100, 1000]);
    let dir = std::env::temp_dir().join(format!("penumbra-bench-cache-{}", std::process::id()));
    let mut files = Files {
        dir,
        caches: Vec::new(),
    };
    for mb in sizes {
        let t = Instant::now();
        let plan = plan_for(mb);
        let path = files.dir.join(format!("cloud-{mb}MB.pbc"));
        plan.write(&path, penumbra::Progress::default())
            .expect("bake the bench cache");
        let len = std::fs::metadata(&path).unwrap().len();
        let c = Cache::open(&path).unwrap();
        eprintln!(
            "baked {} ({} bytes, {} nodes, n_theta {}) in {:.1} s",
            path.display(),
            len,
            c.node_count(),
            c.params().n_theta,
            t.elapsed().as_secs_f64()
        );
        files.caches.push((format!("{mb}MB"), path, len));
    }
    files
}

fn bench_open(c: &mut Criterion, files: &Files) {
    let mut g = c.benchmark_group("cache_open_file");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (name, path, _) in &files.caches {
        // File open + map + header checks + unmap: what a query command pays.
        g.bench_with_input(BenchmarkId::from_parameter(name), path, |b, p| {
            b.iter(|| black_box(Cache::open(p).unwrap().node_count()))
        });
    }
    g.finish();

    let mut g = c.benchmark_group("cache_open_mapped");
    g.warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(2));
    for (name, path, _) in &files.caches {
        // The structural checks alone, on an existing map.
        let map = Cache::open(path).unwrap().into_inner();
        g.bench_with_input(BenchmarkId::from_parameter(name), &map, |b, m| {
            b.iter(|| black_box(Cache::from_bytes(&m[..]).unwrap().node_count()))
        });
    }
    g.finish();
}

fn bench_verify(c: &mut Criterion, files: &Files) {
    let mut g = c.benchmark_group("cache_verify");
    g.sample_size(10)
        .warm_up_time(Duration::from_millis(500))
        .measurement_time(Duration::from_secs(5));
    for (name, path, len) in &files.caches {
        let cache = Cache::open(path).unwrap();
        g.throughput(Throughput::Bytes(*len));
        g.bench_with_input(BenchmarkId::from_parameter(name), &cache, |b, c| {
            b.iter(|| c.verify().unwrap())
        });
    }
    g.finish();
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    let files = make_files();
    bench_open(&mut c, &files);
    bench_verify(&mut c, &files);
    c.final_summary();
}
