//! The cache format on well-formed input, through the public API: round trips, the
//! golden file, the positive rules of `formats/cache.md` (alignment, stale scenes) and
//! the commands. The rules that need the format's records (prefix layout, hash domain,
//! version compatibility) and the tests built on synthetic caches are in
//! `src/cache/tests/format.rs`, hostile input in `src/cache/tests/hostile/`.

use penumbra::bake::{BakeParams, Baked};
use penumbra::bake::{Hierarchy, Node};
use penumbra::cache::{AlignedBytes, Cache, CacheError, BUFFER_ALIGN};
use penumbra::geometry::{Aabb, DVec2, Segment};
use penumbra::scene::SceneSegment;
use std::path::{Path, PathBuf};

/// The golden bake: five nodes (an internal root, a leaf, an internal node with two
/// leaves), four segments with a non-trivial scene order, two table rows of four kinds
/// of four samples. Every number is a small dyadic rational: the bytes cannot depend on
/// the platform's float formatting or maths library.
fn small() -> Baked {
    let bx = |x0: f64, y0: f64, x1: f64, y1: f64| Aabb {
        min: DVec2::new(x0, y0),
        max: DVec2::new(x1, y1),
    };
    let node = |bbox, first_child, child_count, seg_start, seg_count, depth| Node {
        bbox,
        first_child,
        child_count,
        seg_start,
        seg_count,
        depth,
    };
    let nodes = vec![
        node(bx(0.0, 0.0, 4.0, 2.0), 1, 2, 0, 4, 0),
        node(bx(0.0, 0.0, 2.0, 2.0), 0, 0, 0, 2, 1),
        node(bx(2.0, 0.0, 4.0, 2.0), 3, 2, 2, 2, 1),
        node(bx(2.0, 0.0, 3.0, 2.0), 0, 0, 2, 1, 2),
        node(bx(3.0, 0.0, 4.0, 2.0), 0, 0, 3, 1, 2),
    ];
    let seg = |x0, y0, x1, y1, t| SceneSegment {
        seg: Segment::from_coords(x0, y0, x1, y1),
        t,
    };
    let segments = vec![
        seg(0.0, 0.0, 2.0, 2.0, 0.0),
        seg(0.5, 1.5, 1.5, 0.25, 0.5),
        seg(2.0, 1.0, 3.0, 1.0, 0.25),
        seg(3.5, 0.0, 3.5, 2.0, 1.0),
    ];
    let params = BakeParams {
        leaf_size: 2,
        max_depth: 2,
        n_theta: 4,
        n_r: 8,
        k: 1,
        density_cap: 8.0,
        r1_scales: 1,
    };
    let rows = 2;
    let n = rows * params.table_kinds() * params.n_theta as usize;
    Baked {
        params,
        scene_hash: *blake3::hash(b"golden scene").as_bytes(),
        hierarchy: Hierarchy {
            nodes,
            segments,
            order: vec![2, 0, 3, 1],
        },
        table_row: vec![0, u32::MAX, 1, u32::MAX, u32::MAX],
        tables: (0..n).map(|i| i as f32 / 32.0).collect(),
    }
}

/// `Baked` has no `PartialEq` (it is not this module's type): compare field by field,
/// floats by their bits so that -0.0 and NaN payloads count.
fn assert_same(a: &Baked, b: &Baked) {
    assert_eq!(a.params, b.params);
    assert_eq!(a.scene_hash, b.scene_hash);
    assert_eq!(a.hierarchy.nodes, b.hierarchy.nodes);
    assert_eq!(a.hierarchy.order, b.hierarchy.order);
    assert_eq!(a.hierarchy.segments.len(), b.hierarchy.segments.len());
    for (x, y) in a.hierarchy.segments.iter().zip(&b.hierarchy.segments) {
        let bits =
            |s: &SceneSegment| [s.seg.a.x, s.seg.a.y, s.seg.b.x, s.seg.b.y, s.t].map(f64::to_bits);
        assert_eq!(bits(x), bits(y));
    }
    assert_eq!(a.table_row, b.table_row);
    let bits = |t: &[f32]| t.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&a.tables), bits(&b.tables));
}

fn round_trip(baked: &Baked) {
    let bytes = baked.to_aligned_bytes();
    let c = Cache::from_bytes(&bytes).expect("open");
    c.verify().expect("verify");
    assert_same(&c.to_baked().expect("to_baked"), baked);
    assert_eq!(
        c.to_baked().unwrap().to_bytes(),
        bytes.as_ref(),
        "re-encoding changed the bytes"
    );
}

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "penumbra-cache-format-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    d
}

#[test]
fn round_trip_small() {
    round_trip(&small());
}

/// A real bake (hierarchy builder and tables by `penumbra::bake`), so that whatever
/// shapes the builder makes (3-child splits, degenerate boxes, deep leaves) are
/// covered by the format's rules.
#[test]
fn round_trip_real_bake() {
    for (n, seed) in [(1, 1), (40, 2), (300, 3)] {
        let scene =
            penumbra::scene::Scene::from_segments(penumbra::scene::generate::random_cloud(n, seed));
        let params = BakeParams {
            n_theta: 16,
            r1_scales: 2,
            leaf_size: 4,
            ..BakeParams::default()
        };
        let baked = scene.bake(&params).expect("bake");
        round_trip(&baked);
        let c = Cache::from_bytes(baked.to_aligned_bytes()).unwrap();
        c.check_scene(&scene.hash)
            .expect("fresh cache is not stale");
    }
}

/// Lower-case hexadecimal, as `verify` and `info` print hashes.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn golden_path() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("formats/golden/small-v1.pbc")
}

/// Any change to the bytes of a cache is a format change.
#[test]
fn golden_file_small_v1() {
    let bytes = small().to_bytes();
    let path = golden_path();
    if std::env::var_os("PENUMBRA_BLESS_GOLDEN").is_some() {
        penumbra::fs::write_atomic(&path, &bytes).unwrap();
    }
    let golden = std::fs::read(&path).expect("formats/golden/small-v1.pbc is missing");
    if golden != bytes {
        let first = golden
            .iter()
            .zip(&bytes)
            .position(|(a, b)| a != b)
            .unwrap_or(golden.len().min(bytes.len()));
        panic!(
            "the cache bytes of the golden bake changed (first difference at byte {first}; golden {} bytes, now {}): \
             bump the version and add a change-log line in formats/cache.md, then regenerate with \
             PENUMBRA_BLESS_GOLDEN=1 cargo test --release --test cache_format golden",
            golden.len(),
            bytes.len()
        );
    }
    // The committed file is read by this reader and holds the golden bake.
    let c = Cache::open(&path).unwrap();
    c.verify().unwrap();
    assert_eq!(c.version(), (1, 0));
    assert_same(&c.to_baked().unwrap(), &small());
}

#[test]
fn check_scene_detects_stale() {
    let c = Cache::from_bytes(small().to_aligned_bytes()).unwrap();
    c.check_scene(blake3::hash(b"golden scene").as_bytes())
        .unwrap();
    let e = c
        .check_scene(blake3::hash(b"golden scene, edited").as_bytes())
        .unwrap_err();
    assert!(matches!(e, CacheError::Stale { .. }));
    let msg = e.to_string();
    assert!(
        msg.contains("the scene changed since this cache was baked"),
        "{msg}"
    );
    assert!(msg.contains("penumbra bake SCENE"), "{msg}");
}

#[test]
fn aligned_bytes_alignment() {
    for len in [0, 1, 63, 64, 65, 1000] {
        let a = AlignedBytes::zeroed(len);
        assert_eq!(a.len(), len);
        assert_eq!(a.as_ptr() as usize % BUFFER_ALIGN, 0);
        let b = AlignedBytes::from_slice(&vec![3u8; len]);
        assert!(b.iter().all(|&x| x == 3));
        assert_eq!(b.as_ptr() as usize % 64, 0);
    }
}

fn penumbra(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_penumbra"))
        .args(args)
        .output()
        .unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn cli_verify_and_info() {
    let d = temp_dir("cli");
    let p = d.join("small.pbc");
    small().write(&p).unwrap();
    let ps = p.to_str().unwrap();
    let bytes = std::fs::read(&p).unwrap();

    let (code, out, err) = penumbra(&["verify", ps]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(
        out.trim(),
        format!(
            "ok: {ps}: {} bytes, hash {}",
            bytes.len(),
            hex(&bytes[24..56])
        )
    );

    let (code, out, err) = penumbra(&["info", ps, "--json"]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["format_version"], "1.0");
    assert_eq!(v["nodes"], 5);
    assert_eq!(v["leaves"], 3);
    assert_eq!(v["internal"], 2);
    assert_eq!(v["levels"], 3);
    assert_eq!(v["segments"], 4);
    assert_eq!(v["file_size"], bytes.len() as u64);
    assert_eq!(v["params"]["n_theta"], 4);
    assert_eq!(v["params"]["density_cap"], 8.0);
    assert_eq!(v["table_bytes_per_internal_cluster"], 4 * 4 * 4);
    assert_eq!(
        v["scene_hash"],
        hex(blake3::hash(b"golden scene").as_bytes())
    );
    assert_eq!(v["sections"][2]["name"], "tables");
    assert_eq!(v["sections"][2]["length"], 2 * 4 * 4 * 4);
    let (code, out, _) = penumbra(&["info", ps]);
    assert_eq!(code, 0);
    assert!(out.contains("5 (3 leaves, 2 internal)"), "{out}");
    assert!(out.contains("format version:   1.0"), "{out}");

    // A damaged cache: one `error:` line naming the file and the byte range, status 1.
    let mut bad = bytes.clone();
    let last = bad.len() - 1;
    bad[last] ^= 1;
    std::fs::write(&p, &bad).unwrap();
    let (code, out, err) = penumbra(&["verify", ps]);
    assert_eq!(code, 1);
    assert!(out.is_empty());
    assert_eq!(err.lines().count(), 1, "{err}");
    assert!(
        err.starts_with("error: ") && err.contains(ps) && err.contains("24..56"),
        "{err}"
    );
    // A missing file.
    let (code, _, err) = penumbra(&["info", d.join("nope.pbc").to_str().unwrap()]);
    assert_eq!(code, 1);
    assert!(
        err.starts_with("error: ") && err.contains("nope.pbc"),
        "{err}"
    );
    // Not a cache at all.
    std::fs::write(&p, b"0 0 1 1\n").unwrap();
    let (code, _, err) = penumbra(&["info", ps]);
    assert_eq!(code, 1);
    assert!(
        err.contains("not a penumbra cache") && err.contains(ps),
        "{err}"
    );
    // An empty file.
    std::fs::write(&p, b"").unwrap();
    let (code, _, err) = penumbra(&["verify", ps]);
    assert_eq!(code, 1);
    assert!(err.contains("truncated"), "{err}");
    std::fs::remove_dir_all(&d).unwrap();
}
