//! The cluster hierarchy through its public surface: the layout check catches broken
//! hierarchies, non-finite input does not panic; generator determinism and the bundled
//! scene files. The split rule's own invariants are tested in src/bake/tests/.

use penumbra::bake::{Hierarchy, HierarchyParams};
use penumbra::scene::generate::{self, random_cloud, Bundled};
use penumbra::scene::SceneSegment;
use penumbra::Segment;

fn s(x0: f64, y0: f64, x1: f64, y1: f64) -> SceneSegment {
    SceneSegment::opaque(Segment::from_coords(x0, y0, x1, y1))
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

#[test]
#[should_panic(expected = "not a permutation")]
fn a_broken_order_is_caught() {
    let mut h = Hierarchy::build(
        &random_cloud(100, 1),
        &HierarchyParams {
            leaf_size: 4,
            max_depth: 16,
        },
    );
    h.order[1] = h.order[0];
    h.assert_well_formed();
}

#[test]
#[should_panic(expected = "does not continue its siblings")]
fn overlapping_ranges_are_caught() {
    let mut h = Hierarchy::build(
        &random_cloud(100, 1),
        &HierarchyParams {
            leaf_size: 4,
            max_depth: 16,
        },
    );
    // Make the last leaf overlap its left neighbour's range.
    let last = h.nodes.len() - 1;
    h.nodes[last].seg_start -= 1;
    h.nodes[last].seg_count += 1;
    h.assert_well_formed();
}

#[test]
#[should_panic(expected = "does not bound")]
fn a_loose_box_is_caught() {
    let mut h = Hierarchy::build(
        &random_cloud(100, 1),
        &HierarchyParams {
            leaf_size: 4,
            max_depth: 16,
        },
    );
    let last = h.nodes.len() - 1;
    h.nodes[last].bbox.max.x -= 1e-3;
    h.assert_well_formed();
}
#[test]
fn validation_scene_query_faces_itself() {
    let scene = Bundled::validation().segments;
    let (s1, s2) = (scene[0].seg, scene[1].seg);
    assert_eq!(
        (s1, s2),
        (
            generate::Bundled::validation().s1.unwrap(),
            generate::Bundled::validation().s2.unwrap()
        )
    );
    for b in [
        generate::Bundled::validation(),
        generate::Bundled::room(),
        generate::Bundled::blinds(),
    ] {
        let (s1, s2) = (b.s1.unwrap(), b.s2.unwrap());
        assert_eq!(
            (b.segments[0].seg, b.segments[1].seg),
            (s1, s2),
            "{}",
            b.name
        );
        for p in [s2.a, s2.b] {
            assert!(s1.side(p) > 0.0, "{}: S2 is not in front of S1", b.name);
        }
        for p in [s1.a, s1.b] {
            assert!(s2.side(p) > 0.0, "{}: S1 is not in front of S2", b.name);
        }
        for g in &b.segments {
            assert!(
                g.seg.a != g.seg.b && (0.0..=1.0).contains(&g.t),
                "{}: bad segment {g:?}",
                b.name
            );
        }
    }
}

#[test]
fn generators_are_deterministic() {
    assert_eq!(random_cloud(1000, 42), random_cloud(1000, 42));
    assert_ne!(random_cloud(1000, 42), random_cloud(1000, 43));
    assert_eq!(
        Bundled::validation().segments,
        Bundled::validation().segments
    );
    assert_eq!(
        generate::Bundled::room().segments,
        generate::Bundled::room().segments
    );
    assert_eq!(
        generate::Bundled::blinds().segments,
        generate::Bundled::blinds().segments
    );
    let a = generate::Bundled::validation().to_file_text("cmd");
    assert_eq!(a, generate::Bundled::validation().to_file_text("cmd"));
    // A prefix of a cloud does not depend on how many segments follow only through the
    // length scale: same midpoints and directions, lengths scaled.
    let (small, big) = (random_cloud(100, 7), random_cloud(200, 7));
    for (a, b) in small.iter().zip(&big) {
        assert_eq!(a.seg.midpoint(), b.seg.midpoint());
    }
}

#[test]
fn cloud_density_is_about_two_crossings_per_line() {
    // Crofton: mean crossings of a line through the unit square = n * mean length / 2.
    for n in [100usize, 10_000] {
        let c = random_cloud(n, 1);
        let mean: f64 = c.iter().map(|g| g.seg.length()).sum::<f64>() / n as f64;
        let crossings = n as f64 * mean / 2.0;
        assert!((crossings - 2.0).abs() < 0.1, "n {n}: {crossings}");
        assert!(c.iter().all(|g| {
            let m = g.seg.midpoint();
            (0.0..1.0).contains(&m.x) && (0.0..1.0).contains(&m.y)
        }));
    }
}

#[test]
fn the_bundled_scene_files_match_their_generators() {
    // The files in scenes/ are the output of `penumbra scene NAME`: regenerate them
    // with the command in their header if this fails.
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("scenes");
    for b in [
        generate::Bundled::validation(),
        generate::Bundled::room(),
        generate::Bundled::blinds(),
    ] {
        let path = dir.join(format!("{}.scene", b.name));
        let text =
            std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
        // What the command writes (the validation scene's header adds the figures of
        // its hierarchy to the library's notes), made by the same command line.
        let out = crate::support::cli::penumbra(&["scene", b.name]);
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let want = String::from_utf8(out.stdout).unwrap().replacen(
            &format!("# made by: penumbra scene {}\n", b.name),
            &format!(
                "# made by: penumbra scene {} -o scenes/{}.scene\n",
                b.name, b.name
            ),
            1,
        );
        assert!(want.starts_with(&b.to_file_text("-").lines().next().unwrap().to_string()));
        // Name the first differing line rather than dumping both files.
        let diff = text
            .lines()
            .zip(want.lines())
            .enumerate()
            .find(|(_, (a, b))| a != b);
        assert!(
            diff.is_none() && text.len() == want.len(),
            "{} is stale (regenerate it with `cargo run --release -- scene {} -o scenes/{}.scene`): {}",
            path.display(),
            b.name,
            b.name,
            match diff {
                Some((i, (a, b))) => format!("line {}: has {a:?}, expected {b:?}", i + 1),
                None => format!("{} bytes, expected {}", text.len(), want.len()),
            }
        );
        assert_eq!(text, want);
    }
}

#[test]
fn non_finite_coordinates_do_not_panic() {
    // The scene parser rejects them; the build must still not crash on them.
    let nan = f64::NAN;
    let inf = f64::INFINITY;
    let mut scene = random_cloud(200, 2);
    scene.push(s(nan, 0.0, 1.0, nan));
    scene.push(s(-inf, 0.0, inf, 1.0));
    scene.push(s(inf, inf, inf, -inf));
    let p = HierarchyParams {
        leaf_size: 2,
        max_depth: 16,
    };
    let h = Hierarchy::build(&scene, &p);
    assert_eq!(h.segments.len(), scene.len());
    assert!(leaf_multiplicity(&h).iter().all(|&m| m == 1));
    let mut order = h.order.clone();
    order.sort();
    assert_eq!(order, (0..scene.len() as u32).collect::<Vec<_>>());
}
