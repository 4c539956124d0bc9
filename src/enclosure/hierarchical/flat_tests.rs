//! Flat clusters (surfaces on one line, facing one way) and the proof that the shaft
//! between two of them is empty: it must never call clear a pair that an occluder or
//! a surface separates, and it must spare the pairs of an empty shaft their rays.

use super::tests::{assert_agrees_with_dense, hier};
use super::*;
use crate::geometry::{DVec2, Segment};
use crate::rng::Rng;

/// Two facing walls of `n` pieces of 0.05 (y = 0 facing up, y = 2 facing down) and a
/// two-sided lamp between them at y ≈ 1.45, plus `extra` scene lines.
fn plates(n: usize, extra: &str) -> Scene {
    let mut text = String::from("#penumbra-scene 2\n");
    for i in 0..n {
        let (x0, x1) = (i as f64 * 0.05, (i + 1) as f64 * 0.05);
        text += &format!("{x0} 0 {x1} 0 reflectance=0.6\n");
    }
    let w = n as f64 * 0.05;
    for i in 0..n {
        let (x0, x1) = (w - i as f64 * 0.05, w - (i + 1) as f64 * 0.05);
        text += &format!("{x0} 2 {x1} 2 reflectance=0.6\n");
    }
    let c = 0.5 * w;
    text += &format!("{} 1.5 {} 1.5 emission=1\n", c - 0.5, c + 0.5);
    text += &format!("{} 1.4 {} 1.4 emission=1\n", c + 0.5, c - 0.5);
    text += extra;
    crate::scene::parse(text.as_bytes(), "plates.scene").unwrap()
}

fn tree_of(scene: &Scene) -> (bake::Baked, tree::Tree) {
    let baked = bake::bake(scene, &bake_params()).unwrap();
    let rho: Vec<f64> = scene.surfaces.iter().map(|s| s.reflectance).collect();
    let t = tree::build(scene, &baked, &rho);
    (baked, t)
}

/// The surfaces under node `n`.
fn members(t: &tree::Tree, n: u32) -> Vec<u32> {
    match t.nodes[n as usize].surface {
        Some(s) => vec![s],
        None => t.children(n).iter().flat_map(|&c| members(t, c)).collect(),
    }
}

#[test]
fn flat_span_holds_exactly_its_collinear_members() {
    let scene = plates(40, "");
    let (_, t) = tree_of(&scene);
    let mut flat_clusters = 0;
    for (id, nd) in t.nodes.iter().enumerate() {
        let m = members(&t, id as u32);
        let same_line = m.iter().all(|&s| {
            let (a, b) = (t.seg[s as usize].a, t.seg[s as usize].b);
            let (a0, n0) = (t.seg[m[0] as usize].a, t.normal[m[0] as usize]);
            n0.dot(t.normal[s as usize]) > 1.0 - 1e-12
                && (a - a0).dot(n0).abs() < 1e-12
                && (b - a0).dot(n0).abs() < 1e-12
        });
        assert_eq!(nd.flat.is_some(), same_line, "node {id}: {m:?}");
        let Some(span) = nd.flat else { continue };
        if nd.surface.is_none() {
            flat_clusters += 1;
        }
        // Oriented like its members, and reaching exactly their extreme ends.
        let n0 = t.normal[m[0] as usize];
        assert!(span.normal().dot(n0) > 1.0 - 1e-12, "node {id}");
        let dir = span.b - span.a;
        let us: Vec<f64> = m
            .iter()
            .flat_map(|&s| [t.seg[s as usize].a, t.seg[s as usize].b])
            .map(|q| (q - span.a).dot(dir) / dir.length_squared())
            .collect();
        let lo = us.iter().cloned().fold(f64::INFINITY, f64::min);
        let hi = us.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
        assert!(lo.abs() < 1e-12 && (hi - 1.0).abs() < 1e-12, "node {id}");
    }
    // The walls' pieces group into flat clusters below the root (which mixes both
    // walls and the lamp, and is not flat).
    assert!(flat_clusters >= 10, "{flat_clusters} flat clusters");
    assert!(t.nodes[t.root as usize].flat.is_none());
}

#[test]
fn clear_shaft_only_when_nothing_meets_it() {
    let p = |x: f64, y: f64| DVec2::new(x, y);
    let bottom = Segment {
        a: p(0.0, 0.0),
        b: p(2.0, 0.0),
    };
    let top = Segment {
        a: p(2.0, 2.0),
        b: p(0.0, 2.0),
    };
    let run = |extra: &str, a: &Segment, b: &Segment| {
        let scene = plates(4, extra);
        let (baked, t) = tree_of(&scene);
        let rays = rays::Rays::new(&baked, &t);
        shaft::clear(&rays, a, b)
    };
    // The lamp (x in −0.4..0.6 beside walls of 4 pieces) is in the shaft of spans
    // over it, not of spans beside it.
    assert!(!run("", &bottom, &top), "the lamp lies in the shaft");
    let right = Segment {
        a: p(3.0, 0.0),
        b: p(5.0, 0.0),
    };
    let right_top = Segment {
        a: p(5.0, 2.0),
        b: p(3.0, 2.0),
    };
    assert!(run("", &right, &right_top));
    // An occluder (opaque or not) inside the shaft, a surface inside: not clear.
    assert!(!run("4 1 4.1 1.1 0.9\n", &right, &right_top));
    assert!(!run("4 1 4.1 1.1 0\n", &right, &right_top));
    assert!(!run("4.1 1 4 1 reflectance=0.5\n", &right, &right_top));
    // Touching only the shaft's edge (on the line x = 3 from y = 0 to 2), or lying
    // on a span's own line: clear.
    assert!(run("3 0.5 3 1.5 0\n", &right, &right_top));
    assert!(run("5 0 6 0 0\n", &right, &right_top));
    // Facing away from each other: nothing to prove.
    let down = Segment {
        a: p(5.0, 0.0),
        b: p(3.0, 0.0),
    };
    assert!(!run("", &down, &right_top));
}

#[test]
fn clear_shaft_never_hides_a_blocker_from_random_lines() {
    // Random small occluders; whenever the shaft is called clear, no line between
    // random points of the two spans crosses one.
    let mut rng = Rng::new(15);
    let a = Segment::from_coords(3.0, 0.0, 5.0, 0.3);
    let b = Segment::from_coords(4.5, 2.0, 3.2, 1.8);
    let mut cleared = 0;
    for _ in 0..200 {
        let mut extra = String::new();
        let mut occ = Vec::new();
        for _ in 0..3 {
            let (x, y) = (2.5 + 3.0 * rng.f64(), -0.5 + 3.0 * rng.f64());
            let (dx, dy) = (0.3 * rng.f64() - 0.15, 0.3 * rng.f64() - 0.15);
            extra += &format!("{x} {y} {} {} 0\n", x + dx, y + dy);
            occ.push(Segment::from_coords(x, y, x + dx, y + dy));
        }
        let scene = plates(4, &extra);
        let (baked, t) = tree_of(&scene);
        let rays = rays::Rays::new(&baked, &t);
        if !shaft::clear(&rays, &a, &b) {
            continue;
        }
        cleared += 1;
        for _ in 0..200 {
            let (u, v) = (rng.f64(), rng.f64());
            let x = a.a + (a.b - a.a) * u;
            let y = b.a + (b.b - b.a) * v;
            let line = Segment { a: x, b: y };
            for o in &occ {
                let d = line.b - line.a;
                let e = o.b - o.a;
                let den = d.perp_dot(e);
                if den == 0.0 {
                    continue;
                }
                let w = o.a - line.a;
                let (s, r) = (w.perp_dot(e) / den, w.perp_dot(d) / den);
                assert!(
                    !(s > 0.0 && s < 1.0 && r > 0.0 && r < 1.0),
                    "clear, but {o:?} crosses {line:?}"
                );
            }
        }
    }
    assert!(
        cleared >= 20,
        "only {cleared} of 200 clear: the test tests little"
    );
}

#[test]
fn flat_pairs_in_an_empty_shaft_split_on_the_sampling_floor() {
    // Two facing walls of 100 pieces: a pair of wall clusters with nothing between
    // them had, from 8 unanimous rays, a visibility uncertainty of 1/9 of its
    // coupling and split down to the pieces (19.8 links per element). Proved clear,
    // its visibility is exactly 1: 7.5 links per element.
    let scene = plates(100, "");
    let h = hier(&scene, 0.01);
    let per_element = h.links as f64 / h.elements as f64;
    assert!(per_element <= 10.0, "{per_element} links per element");
    assert_agrees_with_dense(&h, &scene, "two facing walls");
}
