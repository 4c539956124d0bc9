//! The Haar transform of a row of `n = 2^J` cell averages, and the scale filter of
//! docs/design.md §4.
//!
//! # Normalisation and layout
//!
//! The averaging Haar transform is used (pairs `(x, y)` become `a = (x + y) / 2` and
//! `d = (x - y) / 2`, inverse `x = a + d`, `y = a - d`) rather than the orthonormal
//! one, because then every approximation coefficient *is* the mean of the cells it
//! covers: "drop the fine details" and "average over coarser cells" are the same
//! operation, which is what lets the bake keep only the coarse rows (see
//! [`crate::bake`](mod@crate::bake)).
//!
//! The transformed row `c` of length `n = 2^J` holds:
//! - `c[0]`: the mean of the whole row;
//! - `c[2^j .. 2^(j+1)]`, for the *level* `j = 0 .. J`: the `2^j` detail coefficients of
//!   level `j`. On a row that spans `[-R, R]`, a level-`j` coefficient is supported on
//!   a block of width `2R / 2^j` and measures the difference between its two halves of
//!   width `2R / 2^(j+1)`. Level 0 is the coarsest, level `J - 1` the finest (it
//!   compares neighbouring cells).
//!
//! # The filter
//!
//! [`filter`] with `keep = k` keeps the mean and the details of levels `j < k` and sets
//! the levels `j >= k` to zero, i.e. it keeps exactly the coefficients `c[0 .. 2^k]`.
//! After the inverse transform the row is constant on `2^k` blocks of `n / 2^k` cells,
//! each block holding the mean of its cells: with a row spanning a cluster's diagonal
//! `2R`, the variations finer than `2R / 2^k` (the cluster's size over `2^k`) are gone
//! and the coarser ones are untouched. `keep = 0` leaves only the mean; `keep = J`
//! drops nothing (the identity, up to rounding).

/// Why a row cannot be transformed.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub(crate) enum WaveletError {
    /// The Haar transform needs a power-of-two length: pad or resample the row to
    /// `2^J` cells.
    #[error("row length {0} is not a power of two >= 1")]
    NotPowerOfTwo(usize),
    /// `keep` counts levels `0 .. log2(len)`: use at most `log2(len)`.
    #[error("cannot keep {keep} levels of a row of {len} cells (at most log2({len}))")]
    TooManyLevels {
        /// The levels asked for.
        keep: u32,
        /// The row's length.
        len: usize,
    },
}

fn levels_of(len: usize) -> Result<u32, WaveletError> {
    if len == 0 || !len.is_power_of_two() {
        return Err(WaveletError::NotPowerOfTwo(len));
    }
    Ok(len.trailing_zeros())
}

/// In-place forward transform (layout in the module docs). `scratch` is resized to
/// `row.len()`; pass the same buffer again to avoid allocating.
pub(crate) fn forward(row: &mut [f64], scratch: &mut Vec<f64>) -> Result<(), WaveletError> {
    levels_of(row.len())?;
    scratch.clear();
    scratch.resize(row.len(), 0.0);
    // Each pass halves the prefix `row[..len]`: averages go to the front half, details
    // to the back half, which is exactly where the finer level belongs.
    let mut len = row.len();
    while len > 1 {
        let half = len / 2;
        for i in 0..half {
            let (x, y) = (row[2 * i], row[2 * i + 1]);
            scratch[i] = 0.5 * (x + y);
            scratch[half + i] = 0.5 * (x - y);
        }
        row[..len].copy_from_slice(&scratch[..len]);
        len = half;
    }
    Ok(())
}

/// In-place inverse of [`forward`].
pub(crate) fn inverse(coef: &mut [f64], scratch: &mut Vec<f64>) -> Result<(), WaveletError> {
    levels_of(coef.len())?;
    scratch.clear();
    scratch.resize(coef.len(), 0.0);
    let mut len = 1;
    while len < coef.len() {
        for i in 0..len {
            let (a, d) = (coef[i], coef[len + i]);
            scratch[2 * i] = a + d;
            scratch[2 * i + 1] = a - d;
        }
        coef[..2 * len].copy_from_slice(&scratch[..2 * len]);
        len *= 2;
    }
    Ok(())
}

/// Zero the detail levels `j >= keep` of a transformed row (see the module docs):
/// keeps `coef[0 .. 2^keep]`.
pub(crate) fn filter(coef: &mut [f64], keep: u32) -> Result<(), WaveletError> {
    let levels = levels_of(coef.len())?;
    if keep > levels {
        return Err(WaveletError::TooManyLevels {
            keep,
            len: coef.len(),
        });
    }
    coef[1usize << keep..].fill(0.0);
    Ok(())
}

/// Forward transform, [`filter`], inverse: the row with its levels `j >= keep` dropped.
pub(crate) fn smooth(
    row: &mut [f64],
    keep: u32,
    scratch: &mut Vec<f64>,
) -> Result<(), WaveletError> {
    forward(row, scratch)?;
    filter(row, keep)?;
    inverse(row, scratch)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    fn random_row(rng: &mut Rng, n: usize) -> Vec<f64> {
        (0..n).map(|_| rng.range(-3.0, 5.0)).collect()
    }

    #[test]
    fn perfect_reconstruction() {
        let mut rng = Rng::new(7);
        let mut s = Vec::new();
        for j in 0..=10 {
            let n = 1usize << j;
            let orig = random_row(&mut rng, n);
            let mut row = orig.clone();
            forward(&mut row, &mut s).unwrap();
            inverse(&mut row, &mut s).unwrap();
            for (a, b) in orig.iter().zip(&row) {
                assert!((a - b).abs() <= 1e-13, "n = {n}: {a} vs {b}");
            }
        }
    }

    #[test]
    fn coefficients_are_means_and_half_differences() {
        // Hand-checkable: [1, 3, 5, 11] -> mean 5, level-0 detail (2 - 8) / 2 = -3,
        // level-1 details (1 - 3) / 2 = -1 and (5 - 11) / 2 = -3.
        let mut row = vec![1.0, 3.0, 5.0, 11.0];
        forward(&mut row, &mut Vec::new()).unwrap();
        assert_eq!(row, vec![5.0, -3.0, -1.0, -3.0]);
    }

    #[test]
    fn filter_keeps_exactly_the_coarse_levels() {
        let mut rng = Rng::new(11);
        let mut s = Vec::new();
        let n = 64;
        for keep in 0..=6u32 {
            let orig = random_row(&mut rng, n);
            let mut coef = orig.clone();
            forward(&mut coef, &mut s).unwrap();
            let before = coef.clone();
            filter(&mut coef, keep).unwrap();
            let kept = 1usize << keep;
            assert_eq!(&coef[..kept], &before[..kept], "levels < {keep} untouched");
            assert!(
                coef[kept..].iter().all(|&c| c == 0.0),
                "levels >= {keep} dropped"
            );
            inverse(&mut coef, &mut s).unwrap();
            // The result is the block means over 2^keep blocks.
            let block = n / kept;
            for b in 0..kept {
                let mean: f64 = orig[b * block..(b + 1) * block].iter().sum::<f64>() / block as f64;
                for &v in &coef[b * block..(b + 1) * block] {
                    assert!(
                        (v - mean).abs() <= 1e-12,
                        "keep {keep} block {b}: {v} vs {mean}"
                    );
                }
            }
        }
    }

    #[test]
    fn keeping_every_level_is_the_identity() {
        let mut rng = Rng::new(3);
        let orig = random_row(&mut rng, 128);
        let mut row = orig.clone();
        smooth(&mut row, 7, &mut Vec::new()).unwrap();
        for (a, b) in orig.iter().zip(&row) {
            assert!((a - b).abs() <= 1e-13);
        }
    }

    #[test]
    fn bad_lengths_and_levels_are_errors() {
        let mut s = Vec::new();
        assert_eq!(
            forward(&mut [1.0, 2.0, 3.0], &mut s),
            Err(WaveletError::NotPowerOfTwo(3))
        );
        assert_eq!(
            inverse(&mut [], &mut s),
            Err(WaveletError::NotPowerOfTwo(0))
        );
        assert_eq!(
            filter(&mut [0.0; 8], 4),
            Err(WaveletError::TooManyLevels { keep: 4, len: 8 })
        );
        // A single cell is a valid row with zero levels.
        let mut one = [2.5];
        smooth(&mut one, 0, &mut s).unwrap();
        assert_eq!(one, [2.5]);
    }
}
