//! Moved from bake/density.rs: the exact sweep against direct products, merges, and
//! the cell and R2 integrals by hand.

use crate::bake::density::*;
use crate::geometry::DVec2;
use crate::geometry::{u, Segment};
use crate::rng::Rng;
use crate::scene::SceneSegment;

fn seg(x0: f64, y0: f64, x1: f64, y1: f64, t: f64) -> SceneSegment {
    SceneSegment {
        seg: Segment::from_coords(x0, y0, x1, y1),
        t,
    }
}

fn random_segments(rng: &mut Rng, n: usize) -> Vec<SceneSegment> {
    (0..n)
        .map(|i| {
            let (x, y) = (rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
            let a = rng.range(0.0, 6.3);
            let l = rng.range(0.01, 0.4);
            let t = if i % 3 == 0 { 0.0 } else { rng.range(0.0, 1.0) };
            seg(x, y, x + l * a.cos(), y + l * a.sin(), t)
        })
        .collect()
}

/// Density at `r` straight from the segments, in f64 (the reference the sweep's
/// exact sums must agree with).
fn direct_tau(segs: &[SceneSegment], c: DVec2, th: f64, r: f64) -> f64 {
    let uu = u(th);
    let mut tau = 1.0;
    for s in segs {
        let (ra, rb) = ((s.seg.a - c).dot(uu), (s.seg.b - c).dot(uu));
        if r > ra.min(rb) && r < ra.max(rb) {
            tau *= s.t;
        }
    }
    tau
}

#[test]
fn sweep_matches_the_direct_product() {
    let mut rng = Rng::new(5);
    let segs = random_segments(&mut rng, 400);
    let fx = Fixed::for_scene(&segs, 8.0);
    let c = DVec2::new(0.1, -0.05);
    let mut ev = Vec::new();
    for i in 0..16 {
        let th = i as f64 * std::f64::consts::PI / 16.0;
        ev.clear();
        leaf_events(&segs, c, u(th), &fx, &mut ev);
        assert!(ev.windows(2).all(|w| w[0].r <= w[1].r));
        let mut worst: f64 = 0.0;
        let mut pieces = 0;
        for_each_piece(&ev, -2.0, 2.0, 0, |a, b, cov| {
            pieces += 1;
            let want = direct_tau(&segs, c, th, 0.5 * (a + b));
            worst = worst.max((cov.tau(&fx) - want).abs() / want.max(1e-300));
        });
        assert!(pieces > 100);
        assert!(worst < 1e-9, "θ {th}: relative error {worst}");
    }
}

#[test]
fn density_returns_exactly_to_zero() {
    // Thousands of overlapping semi-transparent segments, then a gap: the gap's
    // density must be exactly 0, not a rounding residue.
    let mut rng = Rng::new(9);
    let mut segs: Vec<SceneSegment> = (0..3000)
        .map(|_| {
            let x = rng.range(-1.0, 0.0);
            seg(x, 0.0, x + rng.range(0.0, 0.9), 1.0, rng.range(1e-6, 1.0))
        })
        .collect();
    segs.push(seg(1.5, 0.0, 2.0, 0.0, 0.5));
    let fx = Fixed::for_scene(&segs, 8.0);
    let mut ev = Vec::new();
    leaf_events(&segs, DVec2::ZERO, u(0.0), &fx, &mut ev);
    let mut gap = None;
    for_each_piece(&ev, -2.0, 3.0, 0, |a, b, c| {
        if a <= 1.2 && b >= 1.2 {
            gap = Some(*c);
        }
    });
    let gap = gap.expect("a piece inside the gap");
    assert_eq!(gap, Cover::default());
    assert_eq!(gap.tau(&fx), 1.0);
}

#[test]
fn merging_shifted_children_equals_the_parent_built_directly() {
    let mut rng = Rng::new(21);
    let segs = random_segments(&mut rng, 300);
    let fx = Fixed::for_scene(&segs, 8.0);
    let th = 0.7;
    let uu = u(th);
    let centres = [
        DVec2::new(0.3, 0.1),
        DVec2::new(-0.4, 0.2),
        DVec2::new(0.0, -0.6),
    ];
    let parent_c = DVec2::new(0.05, -0.02);
    let chunks: Vec<&[SceneSegment]> = segs.chunks(100).collect();
    let lists: Vec<Vec<Event>> = chunks
        .iter()
        .zip(&centres)
        .map(|(s, &c)| {
            let mut v = Vec::new();
            leaf_events(s, c, uu, &fx, &mut v);
            v
        })
        .collect();
    let parts: Vec<(&[Event], f64)> = lists
        .iter()
        .zip(&centres)
        .map(|(l, &c)| (l.as_slice(), (c - parent_c).dot(uu)))
        .collect();
    let mut merged = Vec::new();
    let mut scratch = [Vec::new(), Vec::new()];
    merge_shifted(&parts, &mut merged, &mut scratch);
    let mut direct = Vec::new();
    leaf_events(&segs, parent_c, uu, &fx, &mut direct);
    assert_eq!(merged.len(), direct.len());
    assert!(merged.windows(2).all(|w| w[0].r <= w[1].r));
    let (mut pieces, mut s) = (Vec::new(), Vec::new());
    let a = tau_bar_and_r2(&merged, 1.6, &fx, &mut pieces);
    let b = tau_bar_and_r2(&direct, 1.6, &fx, &mut s);
    assert!(
        (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12,
        "{a:?} vs {b:?}"
    );
    // Two-way merge path.
    merged.clear();
    merge_shifted(&parts[..2], &mut merged, &mut scratch);
    assert_eq!(merged.len(), lists[0].len() + lists[1].len());
    assert!(merged.windows(2).all(|w| w[0].r <= w[1].r));
}

#[test]
fn tau_bar_and_r2_by_hand() {
    // One opaque segment covering [0, 1] of a box spanning [-1, 1]: τ̄ = 1/2,
    // R2² = 2 · (1/2)² = 1/2.
    let segs = [seg(0.0, 0.0, 1.0, 0.0, 0.0)];
    let fx = Fixed::for_scene(&segs, 8.0);
    let mut ev = Vec::new();
    leaf_events(&segs, DVec2::ZERO, u(0.0), &fx, &mut ev);
    let (tb, r2) = tau_bar_and_r2(&ev, 1.0, &fx, &mut Vec::new());
    assert!((tb - 0.5).abs() < 1e-15);
    assert!((r2 - 0.5f64.sqrt()).abs() < 1e-15);
    // A segment parallel to the lines is skipped; t = 1 is skipped.
    ev.clear();
    leaf_events(
        &[seg(0.0, 0.0, 0.0, 1.0, 0.0), seg(0.0, 0.0, 1.0, 0.0, 1.0)],
        DVec2::ZERO,
        u(0.0),
        &fx,
        &mut ev,
    );
    assert!(ev.is_empty());
}

#[test]
fn capped_cell_averages_by_hand() {
    // t = 0.5 on [-1, 0.5] and opaque on [0, 1], over [-1, 1] in 4 cells, cap 3.
    let d = std::f64::consts::LN_2;
    let segs = [seg(-1.0, 0.0, 0.5, 0.0, 0.5), seg(0.0, 5.0, 1.0, 5.0, 0.0)];
    let fx = Fixed::for_scene(&segs, 3.0);
    let mut ev = Vec::new();
    leaf_events(&segs, DVec2::ZERO, u(0.0), &fx, &mut ev);
    let mut cells = [0.0; 4];
    capped_cell_averages(&ev, 1.0, &fx, &mut cells);
    let want = [d, d, d + 3.0, 3.0];
    for (a, b) in cells.iter().zip(&want) {
        assert!((a - b).abs() < 1e-11, "{cells:?} vs {want:?}");
    }
    // A denser-than-cap transparent segment counts as the cap.
    ev.clear();
    leaf_events(
        &[seg(-1.0, 0.0, 1.0, 0.0, 1e-9)],
        DVec2::ZERO,
        u(0.0),
        &fx,
        &mut ev,
    );
    capped_cell_averages(&ev, 1.0, &fx, &mut cells);
    assert!(cells.iter().all(|&c| (c - 3.0).abs() < 1e-11), "{cells:?}");
}

#[test]
fn row_r2_weights_partial_cells() {
    // Cells of [-2, 2]: [-2,-1] [-1,0] [0,1] [1,2] with τ 9, 0, 1, 9; over |r| <= 0.5
    // only halves of the middle cells count: mean 1/2, R2² = 1 · (1/2)² = 1/4.
    let r2 = row_r2(&[9.0, 0.0, 1.0, 9.0], 2.0, 0.5);
    assert!((r2 - 0.5).abs() < 1e-15, "{r2}");
    assert_eq!(row_r2(&[0.0, 1.0], 1.0, 0.0), 0.0);
}

#[test]
fn fixed_scale_keeps_every_sum_in_range() {
    let clear = [seg(0.0, 0.0, 1.0, 0.0, 0.5)];
    assert_eq!(Fixed::for_scene(&clear, 8.0).scale, (40f64).exp2());
    // 10^6 nearly black segments: the scale drops so that their total fits.
    let black = vec![seg(0.0, 0.0, 1.0, 0.0, 1e-300); 1_000_000];
    let fx = Fixed::for_scene(&black, 700.0);
    assert!(fx.scale < (40f64).exp2());
    let q = fx.quantise(1e-300) as i128;
    assert!(q * 2 * 1_000_000 < 1i128 << 62);
    assert!(fx.qcap as i128 * 1_000_000 < 1i128 << 62);
}

#[test]
fn five_way_merges_stay_sorted_and_complete() {
    let mut rng = Rng::new(4);
    let segs = random_segments(&mut rng, 250);
    let fx = Fixed::for_scene(&segs, 8.0);
    let uu = u(2.1);
    let lists: Vec<Vec<Event>> = segs
        .chunks(50)
        .map(|s| {
            let mut v = Vec::new();
            leaf_events(s, DVec2::ZERO, uu, &fx, &mut v);
            v
        })
        .collect();
    let parts: Vec<(&[Event], f64)> = lists
        .iter()
        .enumerate()
        .map(|(k, l)| (l.as_slice(), 0.01 * k as f64))
        .collect();
    let mut out = Vec::new();
    merge_shifted(&parts, &mut out, &mut [Vec::new(), Vec::new()]);
    assert_eq!(out.len(), lists.iter().map(Vec::len).sum::<usize>());
    assert!(out.windows(2).all(|w| w[0].r <= w[1].r));
    assert_eq!(out.iter().map(|e| e.q as i128).sum::<i128>(), 0);
}
