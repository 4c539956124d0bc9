//! Moved from tests/api/bake_stream.rs: the streamed bake at every block size of its second
//! pass, and plans built from a hierarchy as given, refused by the streamed writer.

use crate::bake::tables::RowPath;
use crate::bake::{BakeParams, BakePlan, Hierarchy};
use crate::cache::{Cache, CacheError};
use crate::geometry::Segment;
use crate::scene::generate::{random_cloud, validation_scene, Rng};
use crate::scene::{Scene, SceneSegment};
use std::path::{Path, PathBuf};

fn temp_dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!(
        "penumbra-bake-unit-stream-{}-{name}",
        std::process::id()
    ));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A cloud in which a third of the segments are opaque, the others of uniform `t`.
fn translucent_cloud_a_third_opaque(n: usize, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    random_cloud(n, seed)
        .into_iter()
        .map(|s| SceneSegment {
            t: if rng.below(3) == 0 { 0.0 } else { rng.f64() },
            ..s
        })
        .collect()
}

/// Every file in `dir` whose name holds `.tmp-`.
fn temps_in(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp-"))
        .collect()
}

fn in_pool<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap()
        .install(f)
}

/// The streamed file is byte for byte `to_bytes` of the in-memory bake, on 1 and 2
/// threads and whatever the block size of the second pass (one row per block, an odd
/// number of rows, the default): scenes with translucent segments, k = 0 (one cell per
/// filtered row, fewer than the three stats), and a scene whose root is a leaf (no
/// table rows at all).
#[test]
fn streamed_file_equals_in_memory_bytes() {
    let d = temp_dir("equal");
    let small = BakeParams {
        n_theta: 16,
        r1_scales: 3,
        ..BakeParams::default()
    };
    let cases: Vec<(&str, Vec<SceneSegment>, BakeParams)> = vec![
        ("cloud", random_cloud(3000, 1), BakeParams::default()),
        (
            "translucent",
            translucent_cloud_a_third_opaque(1500, 7),
            small,
        ),
        ("validation", validation_scene(), BakeParams::default()),
        ("k0", random_cloud(800, 3), BakeParams { k: 0, ..small }),
        ("leaf-root", random_cloud(5, 2), BakeParams::default()),
    ];
    for (name, segs, params) in cases {
        let scene = Scene::from_segments(segs);
        let want = scene.bake(&params).unwrap().to_bytes();
        let rows = BakePlan::new(&scene, &params).unwrap().table_rows();
        if name == "leaf-root" {
            assert_eq!(rows, 0);
        } else {
            assert!(rows > 10, "{name}: {rows} rows");
        }
        let row_bytes = (params.table_kinds() + 3 + (1 << params.k)) * params.n_theta as usize * 4;
        for threads in [1, 2] {
            for block in [1, 7 * row_bytes, usize::MAX] {
                let p = d.join(format!("{name}-{threads}-{block}.pbc"));
                let plan = BakePlan::new(&scene, &params)
                    .unwrap()
                    .with_block_bytes(block);
                in_pool(threads, || {
                    plan.write(&p, crate::progress::Progress::default())
                })
                .unwrap();
                let got = std::fs::read(&p).unwrap();
                assert!(
                    got == want,
                    "{name}, {threads} threads, blocks of {block} bytes: {} bytes written, {} expected, first difference at {:?}",
                    got.len(),
                    want.len(),
                    got.iter().zip(&want).position(|(a, b)| a != b)
                );
                Cache::open(&p).unwrap().verify().unwrap();
                std::fs::remove_file(&p).unwrap();
            }
        }
    }
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// A plan of segments so far apart that box diagonals would overflow the tables
/// (`BakePlan::new` refuses such a scene, `from_hierarchy` takes the hierarchy as given)
/// is refused before anything is written: its segments are not a scene's (C-SEGMENT,
/// the coordinate cap), and the previous file and folder are left as they were. (The
/// tables' own check on the way out, C-TABLES, is tested on its own in the writer.)
#[test]
fn a_plan_beyond_the_coordinate_cap_is_refused_before_writing() {
    let d = temp_dir("nonfinite");
    let target = d.join("c.pbc");
    std::fs::write(&target, b"previous").unwrap();
    let mut segs = random_cloud(60, 5);
    for (i, s) in segs.iter_mut().enumerate().take(4) {
        let x = if i % 2 == 0 { -1e308 } else { 1e308 };
        s.seg = Segment::from_coords(x, 0.0, x, 1.0);
    }
    let params = BakeParams::default();
    let h = Hierarchy::build(&segs, &params.hierarchy_params());
    h.assert_well_formed();
    let plan = BakePlan::from_hierarchy(h, [0; 32], &params, RowPath::Direct).unwrap();
    let e = plan
        .write(&target, crate::progress::Progress::default())
        .unwrap_err();
    assert!(
        matches!(e.root(), CacheError::BadSegment { .. }),
        "expected BadSegment, got {e}"
    );
    assert!(e.to_string().contains("coordinate limit"), "{e}");
    assert!(matches!(e, CacheError::InvalidBaked(_)), "{e}");
    assert_eq!(std::fs::read(&target).unwrap(), b"previous");
    assert!(temps_in(&d).is_empty(), "{:?}", temps_in(&d));
    std::fs::remove_dir_all(&d).unwrap();
}

/// The streamed writer refuses, before creating anything, a plan whose hierarchy the
/// format forbids (a segment outside its leaf's box, taken as given by
/// `from_hierarchy`): the error names the segment, as `cache::write` would.
#[test]
fn a_plan_with_a_bad_hierarchy_is_refused_before_writing() {
    let d = temp_dir("badplan");
    let target = d.join("c.pbc");
    let params = BakeParams::default();
    let mut h = Hierarchy::build(&random_cloud(300, 8), &params.hierarchy_params());
    h.assert_well_formed();
    let moved = h.segments.len() / 2;
    h.segments[moved].seg = Segment::from_coords(5.0, 5.0, 6.0, 6.0);
    let plan = BakePlan::from_hierarchy(h.clone(), [0; 32], &params, RowPath::Direct).unwrap();
    let e = plan
        .write(&target, crate::progress::Progress::default())
        .unwrap_err();
    assert!(matches!(e, CacheError::InvalidBaked(_)), "{e}");
    assert!(
        matches!(e.root(), CacheError::BadSegment { .. }),
        "expected BadSegment, got {e}"
    );
    assert!(e.to_string().contains(&moved.to_string()), "{e}");
    // The same refusal as the in-memory writer's, word for word.
    let baked = plan.bake_in_memory(&|_, _| {}).unwrap();
    let e2 = baked.write(&target).unwrap_err();
    assert_eq!(e.to_string(), e2.to_string());
    assert_eq!(std::fs::read_dir(&d).unwrap().count(), 0);
    std::fs::remove_dir_all(&d).unwrap();
}
