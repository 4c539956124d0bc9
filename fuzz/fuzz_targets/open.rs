//! Any bytes given to the cache reader: `open`, every accessor, `verify` and `to_baked`
//! must return (an error or a value), never panic. Each input is tried as is and with
//! its declared length and content hash fixed up, so that mutations reach the
//! structural checks behind the hash.

#![no_main]

use libfuzzer_sys::fuzz_target;
use penumbra::cache::format::{rehash, NodeRecord};
use penumbra::cache::{AlignedBytes, Cache, FORMAT_MAJOR, FORMAT_MINOR};

fn exercise(bytes: &AlignedBytes) {
    let Ok(c) = Cache::from_bytes(bytes) else { return };
    let _ = (c.params(), c.sections(), c.check_scene(&[0; 32]));
    for i in 0..(c.node_count() as usize).min(1 << 16) + 1 {
        if let Ok(n) = c.node(i) {
            let _ = c.segments(n);
            for k in 0..c.table_kinds() as usize + 1 {
                let _ = c.node_table(n, k);
            }
        }
    }
    for i in 0..(c.segment_count() as usize).min(1 << 16) + 1 {
        let _ = c.segment(i);
    }
    let forged = NodeRecord {
        seg_start: u32::MAX,
        seg_count: u32::MAX,
        ..zeroed_node()
    };
    let _ = c.segments(&forged);
    let baked = c.to_baked();
    if c.verify().is_ok() {
        // A verified file of this version is canonical.
        let baked = baked.expect("verify passed but to_baked failed");
        if c.version() == (FORMAT_MAJOR, FORMAT_MINOR) {
            assert_eq!(baked.to_bytes(), bytes.as_ref());
        }
    }
}

fn zeroed_node() -> NodeRecord {
    NodeRecord {
        min: [0.0; 2],
        max: [0.0; 2],
        first_child: 0,
        child_count: 0,
        seg_start: 0,
        seg_count: 0,
        depth: 0,
        table_row: 0,
    }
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
