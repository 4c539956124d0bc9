//! `penumbra info`: what a cache holds, from its header and node table.

use super::hex;
use super::paths::outln;
use penumbra::bake::table;
use penumbra::cache::Cache;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    about = "Print a cache's version, bake parameters, scene hash, counts and sizes",
    long_about = "Print what a cache file holds (formats/cache.md): format version, bake \
parameters, the blake3 of the scene it was baked from, node / leaf / internal counts, levels, \
segment count, section sizes, table bytes per internal cluster and the file size. Reads the \
header and the node table through the checked accessors; it does not check the content hash \
(use `penumbra verify` for that)."
)]
pub struct Args {
    /// Cache file (written by `penumbra bake`).
    pub cache: PathBuf,
    /// Print one JSON object instead of text.
    #[arg(long)]
    pub json: bool,
}

pub fn run(args: Args) -> super::Result<()> {
    let cache = Cache::open(&args.cache)?;
    let mut leaves = 0u64;
    let mut max_depth = 0u32;
    for i in 0..cache.node_count() as usize {
        let n = cache.cluster(i).map_err(|e| e.in_file(&args.cache))?;
        leaves += n.is_leaf() as u64;
        max_depth = max_depth.max(n.depth());
    }
    let internal = cache.node_count() - leaves;
    let p = cache.params();
    let (major, minor) = cache.version();
    let row_bytes = cache.table_kinds() * cache.n_theta() * 4;
    let sections = cache.sections();
    if args.json {
        let v = serde_json::json!({
            "cache": args.cache.display().to_string(),
            "format_version": format!("{major}.{minor}"),
            "file_size": cache.len(),
            "content_hash": hex(cache.content_hash()),
            "scene_hash": hex(cache.scene_hash()),
            "params": {
                "leaf_size": p.leaf_size,
                "max_depth": p.max_depth,
                "n_theta": p.n_theta,
                "n_r": p.n_r,
                "k": p.k,
                "density_cap": p.density_cap,
                "r1_scales": p.r1_scales,
                "wavelet": "haar",
            },
            "nodes": cache.node_count(),
            "leaves": leaves,
            "internal": internal,
            "levels": max_depth as u64 + 1,
            "segments": cache.segment_count(),
            "table_kinds": cache.table_kinds(),
            "table_bytes_per_internal_cluster": row_bytes,
            "sections": sections
                .iter()
                .map(|s| serde_json::json!({"name": s.name, "kind": s.kind, "offset": s.offset, "length": s.length}))
                .collect::<Vec<_>>(),
        });
        outln!("{v}");
        return Ok(());
    }
    outln!("cache:            {}", args.cache.display());
    outln!("format version:   {major}.{minor}");
    outln!("file size:        {} bytes", cache.len());
    outln!(
        "content hash:     {} (checked by `penumbra verify`)",
        hex(cache.content_hash())
    );
    outln!("scene hash:       {}", hex(cache.scene_hash()));
    outln!(
        "bake parameters:  leaf_size={} max_depth={} n_theta={} n_r={} k={} density_cap={} r1_scales={} wavelet=haar",
        p.leaf_size, p.max_depth, p.n_theta, p.n_r, p.k, p.density_cap, p.r1_scales
    );
    outln!(
        "nodes:            {} ({leaves} leaves, {internal} internal)",
        cache.node_count()
    );
    outln!("levels:           {}", max_depth as u64 + 1);
    outln!("segments:         {}", cache.segment_count());
    outln!(
        "tables:           {} kinds (tau_bar, r2_filtered, r2_exact, r1 at {} scale(s)) x {} samples = {row_bytes} bytes per internal cluster",
        cache.table_kinds(),
        cache.table_kinds().saturating_sub(table::R1_FIRST as u64),
        cache.n_theta()
    );
    outln!("sections:");
    for s in &sections {
        outln!(
            "  {:<9} offset {:>12}  length {:>12} bytes",
            s.name,
            s.offset,
            s.length
        );
    }
    Ok(())
}
