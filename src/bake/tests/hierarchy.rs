//! Moved from tests/api/hierarchy.rs: the split rule's invariants (`assert_built_with`) on
//! random and degenerate scenes, determinism, and the figures of the validation scene.

use crate::bake::{Hierarchy, HierarchyParams};
use crate::geometry::Segment;
use crate::scene::generate::{random_cloud, validation_scene};
use crate::scene::SceneSegment;
use proptest::prelude::*;

/// `Hierarchy::build`, then its layout checked.
fn built(scene: &[SceneSegment], p: &HierarchyParams) -> Hierarchy {
    let h = Hierarchy::build(scene, p);
    h.assert_well_formed();
    h
}

fn s(x0: f64, y0: f64, x1: f64, y1: f64) -> SceneSegment {
    SceneSegment::opaque(Segment::from_coords(x0, y0, x1, y1))
}

/// Build, check every invariant, check that the reordered segments are the scene's.
fn build_checked(scene: &[SceneSegment], p: &HierarchyParams) -> Hierarchy {
    let h = Hierarchy::build(scene, p);
    h.assert_built_with(p);
    assert_eq!(h.segments.len(), scene.len());
    for (i, &o) in h.order.iter().enumerate() {
        assert_eq!(
            h.segments[i], scene[o as usize],
            "segments[{i}] is not scene[{o}]"
        );
    }
    h
}

fn same(a: &Hierarchy, b: &Hierarchy) {
    assert_eq!(a.nodes, b.nodes);
    assert_eq!(a.order, b.order);
    assert_eq!(a.segments, b.segments);
}

/// For each scene index, the number of leaves that hold it.
fn leaf_multiplicity(h: &Hierarchy) -> Vec<usize> {
    let mut m = vec![0; h.segments.len()];
    for nd in h.nodes.iter().filter(|n| n.is_leaf()) {
        for &o in &h.order[nd.seg_range()] {
            m[o as usize] += 1;
        }
    }
    m
}

fn params() -> impl Strategy<Value = HierarchyParams> {
    (0usize..12, 0usize..12).prop_map(|(leaf_size, max_depth)| HierarchyParams {
        leaf_size,
        max_depth,
    })
}

fn scene_strategy() -> impl Strategy<Value = Vec<SceneSegment>> {
    (1usize..2000, any::<u64>(), 0u32..3).prop_map(|(n, seed, kind)| match kind {
        0 => random_cloud(n, seed),
        // Snapped to a coarse grid: many equal coordinates and midpoints, so ties in
        // the median selection are common.
        1 => random_cloud(n, seed)
            .into_iter()
            .map(|g| {
                let q = |x: f64| (x * 8.0).round() / 8.0;
                let (a, b) = (g.seg.a, g.seg.b);
                let b = if q(a.x) == q(b.x) && q(a.y) == q(b.y) {
                    a + 0.125
                } else {
                    b
                };
                s(q(a.x), q(a.y), q(b.x), q(b.y))
            })
            .collect(),
        // Spread over many scales: clusters of tiny segments far apart.
        _ => random_cloud(n, seed)
            .into_iter()
            .enumerate()
            .map(|(i, g)| {
                let k = (i % 7) as i32;
                let sc = 10f64.powi(3 * k - 9);
                let off = 10f64.powi(k);
                s(
                    g.seg.a.x * sc + off,
                    g.seg.a.y * sc,
                    g.seg.b.x * sc + off,
                    g.seg.b.y * sc,
                )
            })
            .collect(),
    })
}

proptest! {
    #![proptest_config(ProptestConfig { rng_seed: proptest::test_runner::RngSeed::Fixed(0x9E4B_2026), ..ProptestConfig::with_cases(96) })]

    #[test]
    fn random_scenes_are_well_formed(scene in scene_strategy(), p in params()) {
        let h = build_checked(&scene, &p);
        prop_assert!(leaf_multiplicity(&h).iter().all(|&m| m == 1));
        prop_assert_eq!(h.subtree_size(0), h.nodes.len());
        prop_assert_eq!(h.leaf_count() + h.internal_count(), h.nodes.len());
        prop_assert!(h.levels() <= p.max_depth + 1);
        let again = built(&scene, &p);
        same(&h, &again);
    }
}

/// Degenerate scenes, by name: identical, collinear, coincident boxes, zero-width and
/// zero-height boxes, huge, tiny and subnormal coordinates, one segment, none.
fn degenerate_scenes() -> Vec<(&'static str, Vec<SceneSegment>)> {
    let n = 300;
    let identical: Vec<_> = (0..n).map(|_| s(0.25, 0.5, 0.75, 0.5)).collect();
    let collinear: Vec<_> = (0..n)
        .map(|i| {
            s(
                i as f64,
                2.0 * i as f64,
                i as f64 + 0.5,
                2.0 * i as f64 + 1.0,
            )
        })
        .collect();
    let on_one_line: Vec<_> = (0..n)
        .map(|i| s(i as f64, 0.0, i as f64 + 3.0, 0.0))
        .collect();
    // Same box, same midpoint: the two diagonals of a square, both ways round.
    let same_box: Vec<_> = (0..n)
        .map(|i| match i % 4 {
            0 => s(0.0, 0.0, 1.0, 1.0),
            1 => s(1.0, 1.0, 0.0, 0.0),
            2 => s(0.0, 1.0, 1.0, 0.0),
            _ => s(1.0, 0.0, 0.0, 1.0),
        })
        .collect();
    let vertical: Vec<_> = (0..n)
        .map(|i| s(0.0, i as f64 * 0.01, 0.0, i as f64 * 0.01 + 0.1))
        .collect();
    let horizontal: Vec<_> = (0..n)
        .map(|i| s((i % 17) as f64, 1.0, (i % 17) as f64 + 2.0, 1.0))
        .collect();
    let huge: Vec<_> = (0..n)
        .map(|i| {
            let x = (i as f64 - 150.0) * 1e300;
            s(x, -1e300, x + 1e300, 1.7e308 - 1e300 * (i % 3) as f64)
        })
        .collect();
    let extreme: Vec<_> = vec![
        s(-1.7e308, -1.7e308, 1.7e308, 1.7e308),
        s(1.7e308, -1.7e308, -1.7e308, 1.7e308),
        s(0.0, 0.0, 1.0, 0.0),
    ];
    let tiny: Vec<_> = (0..n)
        .map(|i| s(i as f64 * 1e-300, 0.0, i as f64 * 1e-300 + 1e-300, 3e-300))
        .collect();
    let subnormal: Vec<_> = (0..n)
        .map(|i| s(i as f64 * 5e-324, 0.0, 0.0, 5e-324))
        .filter(|g| g.seg.a != g.seg.b)
        .collect();
    let one = vec![s(0.0, 0.0, 1.0, 0.0)];
    let two_identical_and_one = vec![
        s(0.0, 0.0, 1.0, 0.0),
        s(0.0, 0.0, 1.0, 0.0),
        s(5.0, 5.0, 6.0, 5.0),
    ];
    let mixed: Vec<_> = identical
        .iter()
        .chain(&one)
        .chain(&same_box)
        .copied()
        .collect();

    vec![
        ("identical", identical),
        ("collinear", collinear),
        ("on one line", on_one_line),
        ("same box", same_box),
        ("zero-width boxes", vertical),
        ("zero-height boxes", horizontal),
        ("huge 1e300", huge),
        ("extreme 1.7e308", extreme),
        ("tiny 1e-300", tiny),
        ("subnormal", subnormal),
        ("one segment", one),
        ("two identical and one", two_identical_and_one),
        ("mixed", mixed),
        ("empty", Vec::new()),
    ]
}

#[test]
fn degenerate_inputs_do_not_panic_and_are_well_formed() {
    let cases = degenerate_scenes();
    for p in [
        HierarchyParams::default(),
        HierarchyParams {
            leaf_size: 0,
            max_depth: 40,
        },
        HierarchyParams {
            leaf_size: 3,
            max_depth: 2,
        },
        HierarchyParams {
            leaf_size: 1,
            max_depth: 0,
        },
    ] {
        for (name, scene) in &cases {
            let h = std::panic::catch_unwind(|| build_checked(scene, &p))
                .unwrap_or_else(|_| panic!("case {name:?} with {p:?} failed"));
            assert!(
                leaf_multiplicity(&h).iter().all(|&m| m == 1),
                "case {name:?}"
            );
            same(&h, &built(scene, &p));
        }
    }
}

#[test]
fn unseparable_segments_make_one_oversized_leaf() {
    let scene: Vec<_> = (0..50).map(|_| s(0.0, 0.0, 2.0, 2.0)).collect();
    let p = HierarchyParams {
        leaf_size: 4,
        max_depth: 16,
    };
    let h = build_checked(&scene, &p);
    assert_eq!(h.nodes.len(), 1);
    assert_eq!(h.nodes[0].seg_count, 50);
    assert_eq!(
        h.order,
        (0..50).collect::<Vec<u32>>(),
        "a leaf is in scene order"
    );
    // One separable segment among them: a split, then the identical ones stay together.
    let mut scene = scene;
    scene.push(s(10.0, 0.0, 11.0, 0.0));
    let h = build_checked(&scene, &p);
    assert!(h.nodes.len() > 1);
    assert!(h.nodes.iter().any(|n| n.is_leaf() && n.seg_count > 4));
}

#[test]
fn boxes_are_tight() {
    let scene = random_cloud(500, 3);
    let h = build_checked(
        &scene,
        &HierarchyParams {
            leaf_size: 4,
            max_depth: 16,
        },
    );
    for nd in &h.nodes {
        let mut b = crate::geometry::Aabb::EMPTY;
        for g in &h.segments[nd.seg_range()] {
            b = b.union(&crate::geometry::Aabb::from_segment(&g.seg));
        }
        assert_eq!(nd.bbox, b);
    }
}

/// Scene indices of each leaf, leaves in node order.
fn leaves(h: &Hierarchy) -> Vec<Vec<u32>> {
    h.nodes
        .iter()
        .filter(|n| n.is_leaf())
        .map(|n| h.order[n.seg_range()].to_vec())
        .collect()
}

#[test]
fn a_midpoint_on_the_cut_goes_up_and_leaves_are_in_scene_order() {
    // Short vertical segments with midpoints at x = 0, 0.5, 1 (twice each, scene
    // order shuffled): the box is [0, 1] x [0, 0.1], so the first cut is x = 0.5 and
    // the midpoints on it go up; the upper half [0.5, 1] is cut at 0.75.
    let xs = [1.0, 0.5, 0.0, 0.5, 1.0, 0.0];
    let scene: Vec<_> = xs.iter().map(|&x| s(x, 0.0, x, 0.1)).collect();
    let p = HierarchyParams {
        leaf_size: 1,
        max_depth: 16,
    };
    let h = build_checked(&scene, &p);
    assert_eq!(leaves(&h), vec![vec![2, 5], vec![1, 3], vec![0, 4]]);
    assert_eq!(h.nodes.len(), 4, "one level of three children");
    assert_eq!(h.nodes[0].child_count, 3);
}

#[test]
fn the_root_is_cut_at_the_centre_of_its_longer_side() {
    for seed in 0..8u64 {
        // A wide cloud: x in [0, 4], y in [0, 1]; the root's first cut is x = 2-ish
        // (the centre of its tight box) and the halves' cuts are at their centres too.
        let scene: Vec<_> = random_cloud(3000, seed)
            .into_iter()
            .map(|g| s(4.0 * g.seg.a.x, g.seg.a.y, 4.0 * g.seg.b.x, g.seg.b.y))
            .collect();
        let h = build_checked(&scene, &HierarchyParams::default());
        let root = h.nodes[0];
        let c = root.bbox.min.x * 0.5 + root.bbox.max.x * 0.5;
        let mid_x = |i: usize| {
            let g = &h.segments[i];
            g.seg.a.x * 0.5 + g.seg.b.x * 0.5
        };
        assert_eq!(root.child_count, 4, "seed {seed}");
        // Children are lower-lower, lower-upper, upper-lower, upper-upper: the first
        // two lie below x = c, the last two on or above it.
        for (k, ch) in h.nodes[root.children()].iter().enumerate() {
            for i in ch.seg_range() {
                assert_eq!(mid_x(i) >= c, k >= 2, "seed {seed}: child {k}, segment {i}");
            }
        }
        // The lower half [min.x, c] x [min.y, max.y] is 2 wide and 1 high (about):
        // cut at its x centre.
        let c2 = root.bbox.min.x * 0.5 + c * 0.5;
        for (k, ch) in h.nodes[root.children()].iter().take(2).enumerate() {
            for i in ch.seg_range() {
                assert_eq!(mid_x(i) >= c2, k == 1, "seed {seed}: child {k}");
            }
        }
    }
}

#[test]
fn cuts_that_separate_nothing_are_cut_again() {
    // A long segment spans the box [0, 10]: its midpoint is on the first cut x = 5, and
    // so are none of the others, which lie above it (x 6 to 9): every midpoint goes up.
    // The build must cut the upper half again, at 7.5, without making a level of it.
    let mut scene = vec![s(0.0, 0.0, 10.0, 0.0)];
    scene.extend((0..6).map(|i| s(6.0 + 0.5 * i as f64, 0.1, 6.1 + 0.5 * i as f64, 0.2)));
    let p = HierarchyParams {
        leaf_size: 1,
        max_depth: 16,
    };
    let h = build_checked(&scene, &p);
    // Midpoints 5, 6.05, 6.55, 7.05 go below 7.5, 7.55, 8.05, 8.55 above. The lower
    // half [5, 7.5] is cut at 6.25; the upper half [7.5, 10] at 8.75 separates nothing
    // and is cut again at 8.125.
    let root_children: Vec<Vec<u32>> = h.nodes[h.nodes[0].children()]
        .iter()
        .map(|n| h.order[n.seg_range()].to_vec())
        .collect();
    assert_eq!(
        root_children,
        vec![vec![0, 1], vec![2, 3], vec![4, 5], vec![6]]
    );
    assert_eq!(h.levels(), 3);
}

#[test]
fn midpoints_one_ulp_apart_are_still_separated() {
    // Two vertical lines one ulp apart: halving the box's long side (y) never
    // separates them, and the x side is too narrow to have a centre between its ends.
    // The fallback cut at the largest midpoint must separate them.
    let x1 = 1.0f64;
    let x2 = f64::from_bits(x1.to_bits() + 1);
    let scene: Vec<_> = (0..20)
        .map(|i| {
            let x = if i % 2 == 0 { x1 } else { x2 };
            s(x, 0.0, x, 1.0)
        })
        .collect();
    let p = HierarchyParams {
        leaf_size: 4,
        max_depth: 16,
    };
    let h = build_checked(&scene, &p);
    let l = leaves(&h);
    assert_eq!(l.len(), 2, "{l:?}");
    assert_eq!(l[0], (0..20).step_by(2).collect::<Vec<u32>>());
    assert_eq!(l[1], (1..20).step_by(2).collect::<Vec<u32>>());
}

#[test]
fn dense_clumps_go_deep_and_sparse_space_stays_shallow() {
    // 2000 tiny segments in a 0.01 square in one corner, 20 spread over the opposite
    // quarter. A median split would give both the same depth; the spatial one isolates
    // the sparse part near the top and subdivides the clump.
    let mut scene: Vec<_> = random_cloud(2000, 4)
        .into_iter()
        .map(|g| {
            let f = |p: crate::geometry::DVec2| p * 0.01;
            SceneSegment::opaque(Segment::new(f(g.seg.a), f(g.seg.b)))
        })
        .collect();
    let sparse = random_cloud(20, 5);
    scene.extend(sparse.iter().map(|g| {
        let f = |p: crate::geometry::DVec2| p * 0.4 + crate::geometry::DVec2::splat(0.55);
        SceneSegment::opaque(Segment::new(f(g.seg.a), f(g.seg.b)))
    }));
    let p = HierarchyParams::default();
    let h = build_checked(&scene, &p);
    let leaf_depth = |pred: &dyn Fn(u32) -> bool| {
        h.nodes
            .iter()
            .filter(|n| n.is_leaf() && h.order[n.seg_range()].iter().all(|&i| pred(i)))
            .map(|n| n.depth)
            .collect::<Vec<_>>()
    };
    let sparse_depths = leaf_depth(&|i| i >= 2000);
    let clump_depths = leaf_depth(&|i| i < 2000);
    let sparse_max = *sparse_depths.iter().max().unwrap();
    let clump_max = *clump_depths.iter().max().unwrap();
    assert!(
        sparse_max <= 3 && clump_max >= sparse_max + 3,
        "sparse leaves at depths {sparse_depths:?}, clump leaves down to {clump_max}"
    );
    // No leaf mixes the two: the first cuts already separate them.
    assert_eq!(
        sparse_depths.len() + clump_depths.len(),
        h.leaf_count(),
        "a leaf mixes clump and sparse segments"
    );
}

#[test]
fn max_depth_caps_input_built_against_the_rule() {
    // Midpoints in geometric progression: each cut at a box centre peels off only the
    // largest one or two, so without a cap the tree would be about n / 2 deep.
    let n = 400;
    let scene: Vec<_> = (0..n)
        .map(|i| {
            let x = 0.5f64.powi(i);
            s(x, 0.0, x, 1e-3 * x)
        })
        .collect();
    let deep = HierarchyParams {
        leaf_size: 1,
        max_depth: 1000,
    };
    let h = build_checked(&scene, &deep);
    assert!(h.levels() > 100, "{} levels", h.levels());
    for p in [
        HierarchyParams::default(),
        HierarchyParams {
            leaf_size: 1,
            max_depth: 5,
        },
    ] {
        let h = build_checked(&scene, &p);
        assert_eq!(h.levels(), p.max_depth + 1, "{p:?}");
        let at_cap: usize = h
            .nodes
            .iter()
            .filter(|n| n.is_leaf() && n.depth as usize == p.max_depth)
            .map(|n| n.seg_count as usize)
            .sum();
        assert!(at_cap > p.leaf_size, "{p:?}: the cap holds the rest");
    }
}

#[test]
fn two_builds_are_equal_even_on_another_thread() {
    let scene = random_cloud(20_000, 11);
    let p = HierarchyParams::default();
    let a = build_checked(&scene, &p);
    let b = std::thread::spawn(move || built(&scene, &p))
        .join()
        .unwrap();
    same(&a, &b);
}

#[test]
fn depth_grows_like_a_quadtree_on_even_density() {
    // On a uniform cloud two centre cuts a level make a near-regular quadtree: about
    // log4(n / leaf_size) + 1 levels, a level more where a cell happens to be crowded.
    for (n, leaf) in [(1000usize, 1usize), (4096, 1), (5000, 4), (100_000, 8)] {
        let h = build_checked(
            &random_cloud(n, 5),
            &HierarchyParams {
                leaf_size: leaf,
                max_depth: 30,
            },
        );
        let expect = ((n as f64 / leaf as f64).log(4.0)).ceil() as usize + 1;
        assert!(
            (expect..=expect + 2).contains(&h.levels()),
            "n {n} leaf {leaf}: {} levels, expected about {expect}",
            h.levels()
        );
    }
}

#[test]
fn subtree_sizes_add_up() {
    let h = build_checked(
        &random_cloud(3000, 9),
        &HierarchyParams {
            leaf_size: 3,
            max_depth: 16,
        },
    );
    for (k, nd) in h.nodes.iter().enumerate() {
        let below: usize = nd.children().map(|c| h.subtree_size(c)).sum();
        assert_eq!(h.subtree_size(k), 1 + below, "node {k}");
    }
    assert_eq!(h.subtree_size(h.nodes.len()), 0);
}

#[test]
fn validation_scene_has_the_papers_shape() {
    let scene = validation_scene();
    let p = HierarchyParams::default();
    assert!(
        p.leaf_size >= 2,
        "leaves of one segment make every node a cluster"
    );
    let h = build_checked(&scene, &p);
    assert_eq!(h.levels(), 7, "the paper's hierarchy has 7 levels");
    let central = h.count_nodes_within(|i| i >= 2);
    // Only the nodes on the paths to S1's and S2's leaves hold a query segment.
    assert!(central + 2 * h.levels() >= h.nodes.len() && central < h.nodes.len());
    // The paper: 383 sub-clusters. A balanced 4-way tree of 7 levels has at least
    // 1365 nodes; the spatial split should stay at a few hundred.
    assert!(
        (200..=600).contains(&central),
        "{central} central sub-clusters"
    );
    // S1 and S2 are far from the occluders: the first level isolates each.
    for q in [0u32, 1] {
        let leaf = h
            .nodes
            .iter()
            .find(|n| n.is_leaf() && h.order[n.seg_range()].contains(&q))
            .unwrap();
        assert_eq!((leaf.depth, leaf.seg_count), (1, 1), "segment {q}");
    }
    println!(
        "validation scene: {} segments, {} levels, {} nodes ({} internal, {} leaves), {} central-cluster sub-clusters, largest leaf {}",
        scene.len(),
        h.levels(),
        h.nodes.len(),
        h.internal_count(),
        h.leaf_count(),
        central,
        h.nodes.iter().filter(|n| n.is_leaf()).map(|n| n.seg_count).max().unwrap()
    );
}
