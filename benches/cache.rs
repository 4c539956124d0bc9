//! Cache file: `open` time against file size (it must be flat: C-OPEN-COST in
//! formats/cache.md) and `verify` throughput.
//!
//! Synthetic caches of about 1 MB, 100 MB and 1 GB are written once per run to a temp
//! folder (removed at the end). `PENUMBRA_CACHE_BENCH_MB=1,100` picks other sizes.
//!
//!     cargo bench --bench cache

use criterion::{BenchmarkId, Criterion, Throughput};
use penumbra::cache::synthetic::{synthetic, SyntheticSpec};
use penumbra::cache::{self, Cache};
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

/// A quadtree deep enough that the node and segment sections are not trivial, and
/// n_theta chosen so that the tables bring the file to about `mb` MB.
fn spec_for(mb: u64) -> SyntheticSpec {
    let target = mb * 1_000_000;
    let levels = match mb {
        0..=4 => 5,
        5..=300 => 8,
        _ => 9,
    };
    let mut s = SyntheticSpec {
        levels,
        segs_per_leaf: 4,
        n_theta: 1,
        r1_scales: 5,
        seed: mb,
    };
    let fixed = s.node_count() * 56 + s.leaf_count() * s.segs_per_leaf as u64 * 48;
    let row = s.internal_count() * s.params().table_kinds() as u64 * 4;
    s.n_theta = (target.saturating_sub(fixed) / row).max(1) as u32;
    s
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
        let spec = spec_for(mb);
        let t = Instant::now();
        let baked = synthetic(&spec);
        let path = files.dir.join(format!("synthetic-{mb}MB.pbc"));
        cache::write(&path, &baked).expect("write the bench cache");
        let len = std::fs::metadata(&path).unwrap().len();
        eprintln!(
            "wrote {} ({} bytes, {} nodes, n_theta {}) in {:.1} s",
            path.display(),
            len,
            spec.node_count(),
            spec.n_theta,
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
