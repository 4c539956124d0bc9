//! Regular families of occluders between the band's plates (`penumbra scene grating`,
//! `fences`, `pinholes`, `rings`): the periodic structures a target query must judge
//! honestly (docs/design.md §5.1). Each puts the band's plates first (segments 0 and
//! 1, facing each other) and its occluders after them.
//!
//! As every generator (see the module above), they use only `+ - * /` and `sqrt`: the
//! rings' angles come from [`cos_sin`], a fixed Taylor series, so that their corners are
//! the same bits on every platform.

use super::{check_count, seg, Bundled, GenerateError, BAND_S1, BAND_S2};
use crate::geometry::DVec2;
use crate::scene::SceneSegment;

/// Left end of the span the straight families cover, as the band's clouds do.
const X0: f64 = -1.0;
/// Width of that span: lines from S1 to S2 cross `y ∈ [0.6, 1.4]` within it.
const WIDTH: f64 = 3.0;

/// The scene of a family: the band's plates, then `occluders`.
fn bundled(name: &'static str, occluders: Vec<SceneSegment>, notes: Vec<String>) -> Bundled {
    let mut segments = vec![SceneSegment::opaque(BAND_S1), SceneSegment::opaque(BAND_S2)];
    segments.extend(occluders);
    Bundled {
        name,
        segments,
        s1: Some(BAND_S1),
        s2: Some(BAND_S2),
        surfaces: Vec::new(),
        enclosure: false,
        notes,
    }
}

impl Bundled {
    /// A grating of `n` equal vertical slats between the band's plates: slat `k` at
    /// `x = -1 + (k + ½)·d` (period `d = 3/n`) from `y = 1 − d` to `y = 1 + d`, so
    /// that lines within about 27° of the vertical pass between two slats and steeper
    /// ones do not. The integrand is periodic in ρ with period `d cos θ`.
    pub fn grating(n: usize) -> Result<Bundled, GenerateError> {
        check_count("n", n, 1, "a grating needs at least one slat", 2)?;
        let d = WIDTH / n as f64;
        let slats = (0..n)
            .map(|k| {
                let x = X0 + (k as f64 + 0.5) * d;
                seg(x, 1.0 - d, x, 1.0 + d)
            })
            .collect();
        Ok(bundled(
            "grating",
            slats,
            vec![
                format!("{n} equal opaque vertical slats (segments 2..), every {d:?} over x in [-1, 2],"),
                format!("each from y = {:?} to y = {:?} (twice the period tall).", 1.0 - d, 1.0 + d),
            ],
        ))
    }

    /// `rows` picket fences between the band's plates: row `i` at
    /// `y = 0.6 + (i + ½)·0.8/rows` holds `n` horizontal pickets of half the period
    /// `d = 3/n`, picket `k` over `x ∈ [-1 + (k + s_i)·d, -1 + (k + s_i + ½)·d]`, row
    /// `i` shifted by `s_i = i/rows` of a period. Two rows or more close every vertical
    /// line; slanted lines find the gaps where rows stagger.
    pub fn fences(rows: usize, n: usize) -> Result<Bundled, GenerateError> {
        check_count("rows", rows, 1, "a fence needs at least one row", 2)?;
        check_count("n", n, 1, "a fence needs at least one picket", 2)?;
        check_count(
            "rows x n",
            rows.saturating_mul(n),
            1,
            "a fence needs a picket",
            2,
        )?;
        let d = WIDTH / n as f64;
        let dy = 0.8 / rows as f64;
        let mut pickets = Vec::with_capacity(rows * n);
        for i in 0..rows {
            let y = 0.6 + (i as f64 + 0.5) * dy;
            let shift = i as f64 / rows as f64;
            for k in 0..n {
                let x = X0 + (k as f64 + shift) * d;
                pickets.push(seg(x, y, x + 0.5 * d, y));
            }
        }
        Ok(bundled(
            "fences",
            pickets,
            vec![
                format!("{rows} rows of {n} opaque horizontal pickets (segments 2..) of length {:?},", 0.5 * d),
                format!("period {d:?} over x in [-1, 2], rows {dy:?} apart in [0.6, 1.4], each shifted a {rows}th of a period."),
            ],
        ))
    }

    /// An opaque wall at `y = 1` across `x ∈ [-1, 2]` between the band's plates,
    /// pierced by `n` pinholes of width `d/20` (period `d = 3/n`), hole `k` centred at
    /// `x = -1 + (k + ½)·d`: the wall is the `n + 1` opaque pieces between them. Light
    /// reaches S2 only through the holes (F about 5% of the unoccluded value).
    pub fn pinholes(n: usize) -> Result<Bundled, GenerateError> {
        check_count("n", n, 1, "a wall needs at least one pinhole", 3)?;
        let d = WIDTH / n as f64;
        let w = d / 20.0;
        let mut pieces = Vec::with_capacity(n + 1);
        let mut left = X0;
        for k in 0..n {
            let c = X0 + (k as f64 + 0.5) * d;
            pieces.push(seg(left, 1.0, c - 0.5 * w, 1.0));
            left = c + 0.5 * w;
        }
        pieces.push(seg(left, 1.0, X0 + WIDTH, 1.0));
        Ok(bundled(
            "pinholes",
            pieces,
            vec![
                format!(
                    "An opaque wall on y = 1 over x in [-1, 2] (segments 2..), in {} pieces around",
                    n + 1
                ),
                format!("{n} pinholes of width {w:?}, every {d:?}."),
            ],
        ))
    }

    /// `rings` concentric rings around `(0.5, 1)` between the band's plates, ring `j`
    /// of radius `0.15 + 0.5·(j + 1)/rings` (the outermost 0.65) made of `n` equal
    /// chords, each spanning 90% of its `2π/n` of angle (10% gaps): a structure
    /// periodic in angle instead of in ρ.
    pub fn rings(rings: usize, n: usize) -> Result<Bundled, GenerateError> {
        check_count(
            "rings",
            rings,
            1,
            "a scene of rings needs at least one ring",
            2,
        )?;
        check_count("n", n, 3, "a ring needs at least three chords", 2)?;
        check_count(
            "rings x n",
            rings.saturating_mul(n),
            3,
            "a ring needs chords",
            2,
        )?;
        let centre = DVec2::new(0.5, 1.0);
        let step = 2.0 * std::f64::consts::PI / n as f64;
        let mut chords = Vec::with_capacity(rings * n);
        for j in 0..rings {
            let r = 0.15 + 0.5 * (j as f64 + 1.0) / rings as f64;
            for k in 0..n {
                let a = k as f64 * step;
                let (ca, sa) = cos_sin(a + 0.05 * step);
                let (cb, sb) = cos_sin(a + 0.95 * step);
                let p = centre + r * DVec2::new(ca, sa);
                let q = centre + r * DVec2::new(cb, sb);
                chords.push(SceneSegment::opaque(crate::geometry::Segment::new(p, q)));
            }
        }
        Ok(bundled(
            "rings",
            chords,
            vec![
                format!("{rings} concentric rings around (0.5, 1) (segments 2..), radii 0.15 + 0.5 (j + 1) / {rings},"),
                format!("each of {n} opaque chords spanning 90% of their 1/{n} of a turn."),
            ],
        ))
    }
}

/// `(cos a, sin a)` for `a ∈ [0, 2π]`, by Taylor series of fixed length at the
/// argument brought to `[-π, π]`: only `+ - * /`, evaluated in a fixed order, so the
/// same bits on every platform (the platform's `sin` and `cos` differ in their last
/// bit). Accurate to a few 1e-16 (the terms past the 30th are below 1e-18).
pub(super) fn cos_sin(a: f64) -> (f64, f64) {
    let x = if a > std::f64::consts::PI {
        a - 2.0 * std::f64::consts::PI
    } else {
        a
    };
    let x2 = x * x;
    let (mut c, mut s) = (0.0, 0.0);
    // Horner from the highest term down: cos = Σ (-x²)^k / (2k)!, sin = x Σ (-x²)^k / (2k+1)!.
    for k in (0..16).rev() {
        let k = k as f64;
        c = 1.0 - x2 * c / ((2.0 * k + 1.0) * (2.0 * k + 2.0));
        s = 1.0 - x2 * s / ((2.0 * k + 2.0) * (2.0 * k + 3.0));
    }
    (c, x * s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn occluders(b: &Bundled) -> Vec<crate::geometry::Segment> {
        assert_eq!(b.s1, Some(BAND_S1));
        assert_eq!(b.s2, Some(BAND_S2));
        assert_eq!(b.segments[0], SceneSegment::opaque(BAND_S1));
        assert_eq!(b.segments[1], SceneSegment::opaque(BAND_S2));
        b.segments[2..].iter().map(|s| s.seg).collect()
    }

    #[test]
    fn cos_sin_agrees_with_the_platforms_to_rounding() {
        for i in 0..=1000 {
            let a = i as f64 * 2.0 * std::f64::consts::PI / 1000.0;
            let (c, s) = cos_sin(a);
            assert!((c - a.cos()).abs() <= 4e-15, "cos {a}: {c} vs {}", a.cos());
            assert!((s - a.sin()).abs() <= 4e-15, "sin {a}: {s} vs {}", a.sin());
        }
    }

    #[test]
    fn grating_slats_are_equal_vertical_and_periodic() {
        let b = Bundled::grating(300).unwrap();
        let s = occluders(&b);
        assert_eq!(s.len(), 300);
        let d = 3.0 / 300.0;
        for (k, g) in s.iter().enumerate() {
            assert_eq!(g.a.x, g.b.x, "slat {k} is vertical");
            assert!(
                ((g.b.y - g.a.y) - 2.0 * d).abs() <= 1e-15,
                "slat {k} is 2d tall"
            );
            assert!(
                ((g.a.y + g.b.y) / 2.0 - 1.0).abs() <= 1e-15,
                "slat {k} centred on y = 1"
            );
            assert!(
                (g.a.x - (-1.0 + (k as f64 + 0.5) * d)).abs() <= 1e-14,
                "slat {k} at its period"
            );
        }
        assert_eq!(Bundled::grating(300).unwrap(), b, "deterministic");
    }

    #[test]
    fn fence_pickets_fill_half_a_period_and_rows_stagger() {
        let (rows, n) = (4, 100);
        let b = Bundled::fences(rows, n).unwrap();
        let s = occluders(&b);
        assert_eq!(s.len(), rows * n);
        let d = 3.0 / n as f64;
        for i in 0..rows {
            let row = &s[i * n..(i + 1) * n];
            let y = row[0].a.y;
            assert!(y > 0.6 && y < 1.4);
            for (k, p) in row.iter().enumerate() {
                assert_eq!((p.a.y, p.b.y), (y, y), "row {i} is horizontal");
                assert!(
                    (p.b.x - p.a.x - 0.5 * d).abs() <= 1e-14,
                    "picket {k} half a period"
                );
                let start = -1.0 + (k as f64 + i as f64 / rows as f64) * d;
                assert!(
                    (p.a.x - start).abs() <= 1e-13,
                    "row {i} picket {k} at {start}"
                );
            }
        }
    }

    #[test]
    fn pinhole_wall_leaves_exactly_its_holes_open() {
        let n = 50;
        let b = Bundled::pinholes(n).unwrap();
        let s = occluders(&b);
        assert_eq!(s.len(), n + 1);
        let d = 3.0 / n as f64;
        assert_eq!(s[0].a.x, -1.0);
        assert_eq!(s[n].b.x, 2.0);
        let mut open = 0.0;
        for w in s.windows(2) {
            assert_eq!((w[0].a.y, w[0].b.y), (1.0, 1.0));
            let hole = w[1].a.x - w[0].b.x;
            assert!((hole - d / 20.0).abs() <= 1e-14, "hole of {hole}");
            open += hole;
        }
        let covered: f64 = s.iter().map(|p| p.b.x - p.a.x).sum();
        assert!((open + covered - 3.0).abs() <= 1e-12, "{open} + {covered}");
    }

    #[test]
    fn ring_chords_lie_on_their_circles_with_equal_gaps() {
        let (rings, n) = (3, 40);
        let b = Bundled::rings(rings, n).unwrap();
        let s = occluders(&b);
        assert_eq!(s.len(), rings * n);
        let c = DVec2::new(0.5, 1.0);
        for j in 0..rings {
            let r = 0.15 + 0.5 * (j as f64 + 1.0) / rings as f64;
            let chord = 2.0 * r * (0.45 * 2.0 * std::f64::consts::PI / n as f64).sin();
            let gap = 2.0 * r * (0.05 * 2.0 * std::f64::consts::PI / n as f64).sin();
            let ring = &s[j * n..(j + 1) * n];
            for (k, g) in ring.iter().enumerate() {
                assert!(
                    ((g.a - c).length() - r).abs() <= 1e-14,
                    "ring {j} chord {k}"
                );
                assert!(
                    ((g.b - c).length() - r).abs() <= 1e-14,
                    "ring {j} chord {k}"
                );
                assert!(
                    (g.length() - chord).abs() <= 1e-14,
                    "ring {j} chord {k} length"
                );
                let next = &ring[(k + 1) % n];
                assert!(
                    ((next.a - g.b).length() - gap).abs() <= 1e-14,
                    "gap after {k}"
                );
            }
            // Inside the band's plates: no chord reaches S1 or S2.
            assert!(ring.iter().all(|g| g.a.y > 0.1 && g.a.y < 1.9));
        }
    }

    #[test]
    fn families_refuse_counts_they_cannot_build() {
        assert!(matches!(
            Bundled::grating(0),
            Err(GenerateError::TooFew { param: "n", .. })
        ));
        assert!(matches!(
            Bundled::fences(0, 5),
            Err(GenerateError::TooFew { param: "rows", .. })
        ));
        assert!(matches!(
            Bundled::fences(2, 0),
            Err(GenerateError::TooFew { param: "n", .. })
        ));
        assert!(matches!(
            Bundled::pinholes(0),
            Err(GenerateError::TooFew { param: "n", .. })
        ));
        assert!(matches!(
            Bundled::rings(1, 2),
            Err(GenerateError::TooFew { param: "n", .. })
        ));
        assert!(matches!(
            Bundled::rings(0, 8),
            Err(GenerateError::TooFew { param: "rings", .. })
        ));
        assert!(matches!(
            Bundled::grating(usize::MAX),
            Err(GenerateError::TooMany { .. })
        ));
        assert!(matches!(
            Bundled::fences(1 << 40, 1 << 40),
            Err(GenerateError::TooMany { .. })
        ));
    }
}
