//! Enclosures for the matrix and radiosity tests, built with the public API only:
//! a box cut into wall pieces, and random clutter inside it.
#![allow(dead_code)]

use penumbra::scene::generate::Rng;
use penumbra::scene::SceneSegment;
use penumbra::{DVec2, Segment};
use std::f64::consts::PI;

/// Walls of the box `[min, max]`, each side cut into equal pieces (`pieces` in all,
/// shared by the sides in proportion to their lengths, at least one each), fronts
/// facing inward, named `wall0`, `wall1`, ... counter-clockwise from `min`. A closed
/// enclosure: consecutive pieces share their ends exactly.
pub fn box_walls(min: DVec2, max: DVec2, pieces: usize) -> Vec<(String, Segment)> {
    let corners = [min, DVec2::new(max.x, min.y), max, DVec2::new(min.x, max.y)];
    let sides: Vec<(DVec2, DVec2)> = (0..4).map(|i| (corners[i], corners[(i + 1) % 4])).collect();
    let perim: f64 = sides.iter().map(|(a, b)| (*b - *a).length()).sum();
    let mut counts: Vec<usize> = sides
        .iter()
        .map(|(a, b)| (((*b - *a).length() / perim * pieces as f64).round() as usize).max(1))
        .collect();
    // Make the total exact: adjust the longest side.
    let total: usize = counts.iter().sum();
    let longest = (0..4)
        .max_by(|&x, &y| {
            let lx = (sides[x].1 - sides[x].0).length();
            let ly = (sides[y].1 - sides[y].0).length();
            lx.total_cmp(&ly)
        })
        .unwrap_or(0);
    if total != pieces.max(4) {
        let want = pieces.max(4) as i64 - (total as i64 - counts[longest] as i64);
        counts[longest] = want.max(1) as usize;
    }
    let mut out = Vec::new();
    for (s, &(a, b)) in sides.iter().enumerate() {
        let c = counts[s];
        for p in 0..c {
            // Counter-clockwise walk: the left normal points inward.
            let pa = if p == 0 {
                a
            } else {
                a + (b - a) * (p as f64 / c as f64)
            };
            let pb = if p + 1 == c {
                b
            } else {
                a + (b - a) * ((p + 1) as f64 / c as f64)
            };
            out.push((format!("wall{}", out.len()), Segment::new(pa, pb)));
        }
    }
    out
}

/// Test clutter: `n` segments with uniform random centres in the box `[min, max]`,
/// uniform random angles and lengths uniform in `[0.5, 1.5] × 4.8 / n`, all with
/// transmittance `t` (the benchmark scenes themselves are `generate::band_cloud`).
pub fn random_segments(n: usize, min: DVec2, max: DVec2, t: f64, seed: u64) -> Vec<SceneSegment> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let c = DVec2::new(rng.range(min.x, max.x), rng.range(min.y, max.y));
            let ang = rng.range(0.0, PI);
            let len = rng.range(0.5, 1.5) * 4.8 / n as f64;
            let d = DVec2::new(ang.cos(), ang.sin()) * (0.5 * len);
            SceneSegment {
                seg: Segment::new(c - d, c + d),
                t,
            }
        })
        .collect()
}
