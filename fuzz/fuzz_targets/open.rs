//! Any bytes given to the cache reader: `open`, every accessor of every cluster,
//! `verify` and `to_baked` must return (an error or a value), never panic. Each input
//! is tried as is and with its declared length and content hash fixed up (by the rule
//! of formats/cache.md, written here again: blake3 of every byte but the hash field),
//! so that mutations reach the structural checks behind the hash.

#![no_main]

use libfuzzer_sys::fuzz_target;
use penumbra::cache::{AlignedBytes, Cache};

fn exercise(bytes: &AlignedBytes) {
    let Ok(c) = Cache::from_bytes(bytes) else { return };
    let _ = (c.params(), c.sections(), c.check_scene(&[0; 32]));
    for i in 0..(c.node_count() as usize).min(1 << 16) + 1 {
        if let Ok(n) = c.cluster(i) {
            let _ = (n.children(), n.bounds(), n.depth());
            if let Ok(segments) = n.segments() {
                segments.for_each(drop);
            }
            let _ = (n.tau_bar(), n.r2_filtered(), n.r2_exact());
            for k in 0..c.table_kinds() as usize + 1 {
                let _ = n.r1(k);
            }
        }
    }
    let baked = c.to_baked();
    if c.verify().is_ok() {
        // A verified file of the writer's own version is canonical.
        let baked = baked.expect("verify passed but to_baked failed");
        let again = baked.to_aligned_bytes();
        let written = Cache::from_bytes(&again).expect("a written cache opens");
        if c.version() == written.version() {
            assert_eq!(again.as_ref(), bytes.as_ref());
        }
    }
}

/// The content hash of formats/cache.md: blake3 of bytes 0..24 and 56.., stored at 24..56.
fn rehash(v: &mut [u8]) {
    let mut h = blake3::Hasher::new();
    h.update(&v[..24]);
    h.update(&v[56..]);
    v[24..56].copy_from_slice(h.finalize().as_bytes());
}

fuzz_target!(|data: &[u8]| {
    exercise(&AlignedBytes::from_slice(data));
    if data.len() >= 56 {
        let mut v = data.to_vec();
        let len = v.len() as u64;
        v[16..24].copy_from_slice(&len.to_le_bytes());
        rehash(&mut v);
        exercise(&AlignedBytes::from_slice(&v));
    }
});
