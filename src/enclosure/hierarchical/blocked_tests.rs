//! The "certainly blocked" test on degenerate geometry and against brute force: it
//! must never call a pair blocked that a line joins.

use super::*;
use crate::rng::Rng;

fn p(x: f64, y: f64) -> DVec2 {
    DVec2::new(x, y)
}

fn walls(segs: &[(f64, f64, f64, f64)]) -> Walls {
    let s: Vec<(Segment, bool)> = segs
        .iter()
        .map(|&(a, b, c, d)| (Segment::from_coords(a, b, c, d), true))
        .collect();
    Walls::new(&s)
}

fn corners(x0: f64, y0: f64, x1: f64, y1: f64) -> Vec<DVec2> {
    vec![p(x0, y0), p(x1, y0), p(x0, y1), p(x1, y1)]
}

fn centre(pts: &[DVec2]) -> DVec2 {
    pts.iter().fold(DVec2::ZERO, |a, b| a + *b) / pts.len() as f64
}

/// Both searches (the tree's candidates, and every chain) agree.
fn blocked(w: &Walls, a: &[DVec2], b: &[DVec2]) -> bool {
    let fast = w.blocked(a, b, centre(a), centre(b));
    assert_eq!(fast, w.blocked_by_any(a, b), "candidate search differs");
    fast
}

#[test]
fn blocked_by_a_wall_between_two_boxes() {
    let w = walls(&[(0.0, -10.0, 0.0, 10.0)]);
    let (a, b) = (corners(-2.0, -1.0, -1.0, 1.0), corners(1.0, -1.0, 2.0, 1.0));
    assert!(blocked(&w, &a, &b));
    assert!(blocked(&w, &b, &a), "either order");
    // Both on one side: nothing between them.
    assert!(!blocked(&w, &a, &corners(-4.0, -1.0, -3.0, 1.0)));
}

#[test]
fn blocked_not_when_the_line_passes_through_a_box_corner() {
    // The wall's line x + y = 0 goes through the corner (−1, 1) of the first box.
    let w = walls(&[(-5.0, 5.0, 5.0, -5.0)]);
    let a = corners(-2.0, 0.0, -1.0, 1.0);
    let b = corners(1.0, 0.0, 2.0, 1.0);
    assert!(!blocked(&w, &a, &b));
    // Moved off the line by far more than the margin, it is blocked.
    let a2 = corners(-2.0, 0.0, -1.0, 0.99);
    assert!(blocked(&w, &a2, &b));
}

#[test]
fn blocked_not_for_elements_on_the_wall_line() {
    // Two elements lying on the wall's own line (collinear): not on opposite sides.
    let w = walls(&[(0.0, -10.0, 0.0, 10.0)]);
    let on = vec![p(0.0, 11.0), p(0.0, 12.0)];
    let on2 = vec![p(0.0, -12.0), p(0.0, -11.0)];
    assert!(!blocked(&w, &on, &on2));
    // One on the line, one beside it.
    assert!(!blocked(
        &w,
        &[p(0.0, 1.0), p(0.0, 2.0)],
        &corners(1.0, 0.0, 2.0, 1.0)
    ));
    // A degenerate (zero-width) box beside the wall still counts.
    let flat = vec![p(-1.0, 0.0), p(-1.0, 1.0)];
    assert!(blocked(&w, &flat, &corners(1.0, 0.0, 2.0, 1.0)));
}

#[test]
fn blocked_not_when_the_wall_only_touches_the_shaft() {
    let (a, b) = (corners(-2.0, -1.0, -1.0, 1.0), corners(1.0, -1.0, 2.0, 1.0));
    // The hull meets x = 0 in y ∈ [−1, 1]: a wall of exactly that span leaves the
    // lines along the hull's edges free.
    assert!(!blocked(&walls(&[(0.0, -1.0, 0.0, 1.0)]), &a, &b));
    assert!(blocked(&walls(&[(0.0, -1.01, 0.0, 1.01)]), &a, &b));
    // Boxes offset along the wall: the hull meets x = 0 in [4/3, 11/3], whose ends
    // are not at corners of either box but on the lines (−1, 0)–(2, 4) and
    // (−2, 1)–(1, 5).
    let (a, b) = (corners(-2.0, 0.0, -1.0, 1.0), corners(1.0, 4.0, 2.0, 5.0));
    assert!(!blocked(
        &walls(&[(0.0, 4.0 / 3.0, 0.0, 11.0 / 3.0)]),
        &a,
        &b
    ));
    assert!(!blocked(&walls(&[(0.0, 1.34, 0.0, 3.7)]), &a, &b));
    assert!(!blocked(&walls(&[(0.0, 1.3, 0.0, 3.66)]), &a, &b));
    assert!(blocked(&walls(&[(0.0, 1.33, 0.0, 3.67)]), &a, &b));
}

#[test]
fn blocked_not_by_a_parallel_segment() {
    // A wall along the shaft (parallel to the line joining the boxes), between and
    // beside them.
    let (a, b) = (corners(-2.0, -1.0, -1.0, 1.0), corners(1.0, -1.0, 2.0, 1.0));
    for y in [0.0, 0.5, 1.0, 3.0] {
        assert!(!blocked(&walls(&[(-10.0, y, 10.0, y)]), &a, &b), "y = {y}");
    }
}

#[test]
fn blocked_by_a_chain_of_pieces_but_not_through_a_gap_or_a_corner() {
    let (a, b) = (corners(-2.0, -1.0, -1.0, 1.0), corners(1.0, -1.0, 2.0, 1.0));
    // A wall face cut into pieces, end to end: one chain.
    let pieces: Vec<(f64, f64, f64, f64)> = (0..20)
        .map(|i| {
            let y = |k: i32| -5.0 + 0.5 * k as f64;
            (0.0, y(i), 0.0, y(i + 1))
        })
        .collect();
    let w = walls(&pieces);
    assert_eq!(w.len(), 1);
    assert!(blocked(&w, &a, &b));
    // The same with one piece missing (a door): light passes.
    let mut door = pieces.clone();
    door.remove(10);
    let w = walls(&door);
    assert_eq!(w.len(), 2);
    assert!(!blocked(&w, &a, &b));
    // A gap of 1e-9 is a gap too.
    let w = walls(&[(0.0, -5.0, 0.0, 0.0), (0.0, 1e-9, 0.0, 5.0)]);
    assert!(!blocked(&w, &a, &b));
    // Two pieces meeting at a corner are two chains, and neither covers the shaft.
    let w = walls(&[(0.0, -5.0, 0.0, 0.0), (0.0, 0.0, 5.0, 5.0)]);
    assert_eq!(w.len(), 2);
    assert!(!blocked(&w, &a, &b));
    // A transparent segment is no wall.
    let w = Walls::new(&[(Segment::from_coords(0.0, -9.0, 0.0, 9.0), false)]);
    assert_eq!(w.len(), 0);
    assert!(!w.blocked(&a, &b, centre(&a), centre(&b)));
}

#[test]
fn blocked_at_huge_and_tiny_coordinates() {
    for scale in [1e-6, 1.0, 1e6] {
        let off = DVec2::splat(1e3 * scale);
        let sc = |v: Vec<DVec2>| v.into_iter().map(|x| x * scale + off).collect::<Vec<_>>();
        let a = sc(corners(-2.0, -1.0, -1.0, 1.0));
        let b = sc(corners(1.0, -1.0, 2.0, 1.0));
        let (c, d) = (p(0.0, -1.01) * scale + off, p(0.0, 1.01) * scale + off);
        let w = walls(&[(c.x, c.y, d.x, d.y)]);
        assert!(blocked(&w, &a, &b), "scale {scale}");
        let (c, d) = (p(0.0, -0.99) * scale + off, p(0.0, 0.99) * scale + off);
        let w = walls(&[(c.x, c.y, d.x, d.y)]);
        assert!(!blocked(&w, &a, &b), "scale {scale}");
    }
}

/// Does the segment a b meet any of the pieces (ends included)?
fn hits_any(a: DVec2, b: DVec2, pieces: &[Segment]) -> bool {
    pieces.iter().any(|s| meets(a, b - a, s.a, s.b))
}

#[test]
fn blocked_pairs_are_never_joined_by_a_line_brute_force() {
    // Random boxes and elements on either side of random walls cut into pieces (their
    // ends rounded, so not exactly collinear): whenever the test says blocked, every
    // segment from a point of one hull to a point of the other, the corner-to-corner
    // ones and random ones, meets a piece.
    let mut rng = Rng::new(15);
    let (mut claimed, mut tried) = (0, 0);
    for _ in 0..400 {
        let (w0, w1) = (
            p(rng.range(-3.0, 3.0), rng.range(-3.0, -1.0)),
            p(rng.range(-3.0, 3.0), rng.range(1.0, 3.0)),
        );
        let k = 1 + (rng.f64() * 8.0) as usize;
        let pieces: Vec<Segment> = (0..k)
            .map(|i| {
                let f = |i: usize| w0 + (w1 - w0) * (i as f64 / k as f64);
                Segment::new(f(i), f(i + 1))
            })
            .collect();
        let w = Walls::new(&pieces.iter().map(|s| (*s, true)).collect::<Vec<_>>());
        let node = |rng: &mut Rng, side: f64| -> Vec<DVec2> {
            let c = p(side * rng.range(0.1, 4.0), rng.range(-3.0, 3.0));
            if rng.f64() < 0.5 {
                let (hx, hy) = (rng.range(0.0, 1.0), rng.range(0.0, 1.0));
                corners(c.x - hx, c.y - hy, c.x + hx, c.y + hy)
            } else {
                let d = p(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
                vec![c - d, c + d]
            }
        };
        let (a, b) = (node(&mut rng, -1.0), node(&mut rng, 1.0));
        tried += 1;
        if !blocked(&w, &a, &b) {
            continue;
        }
        claimed += 1;
        for x in &a {
            for y in &b {
                assert!(hits_any(*x, *y, &pieces), "corner line {x} {y} passes");
            }
        }
        let inside = |rng: &mut Rng, v: &[DVec2]| {
            let ws: Vec<f64> = v.iter().map(|_| rng.f64()).collect();
            let s: f64 = ws.iter().sum();
            v.iter()
                .zip(&ws)
                .fold(DVec2::ZERO, |acc, (x, wt)| acc + *x * (*wt / s))
        };
        for _ in 0..200 {
            let (x, y) = (inside(&mut rng, &a), inside(&mut rng, &b));
            assert!(hits_any(x, y, &pieces), "line {x} {y} passes");
        }
    }
    // The test is not vacuous: it proves a fair share blocked.
    assert!(claimed * 10 >= tried, "{claimed} of {tried}");
    assert!(claimed < tried, "and not all");
}
