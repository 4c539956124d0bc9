//! `penumbra verify`: the full content hash and structural walk of a cache.

use super::hex;
use super::paths::outln;
use penumbra::cache::Cache;
use std::path::PathBuf;

#[derive(clap::Args)]
#[command(
    about = "Check a cache completely: its blake3 content hash and every record",
    long_about = "Check a cache file completely (formats/cache.md): the blake3 hash of its \
content, then every node, segment and table value and the shape of the tree. Prints \
`ok: CACHE: N bytes, hash HEX` and exits 0, or prints one `error:` line saying what is wrong \
and where (byte offset or header field) and exits 1. Time is linear in the file size."
)]
pub struct Args {
    /// Cache file (written by `penumbra bake`).
    pub cache: PathBuf,
}

pub fn run(args: Args) -> super::Result<()> {
    let cache = Cache::open(&args.cache)?;
    cache.verify().map_err(|e| e.in_file(&args.cache))?;
    outln!(
        "ok: {}: {} bytes, hash {}",
        args.cache.display(),
        cache.len(),
        hex(cache.content_hash())
    );
    Ok(())
}
