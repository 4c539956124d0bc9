//! A dense LU factorisation with partial pivoting, kept to solve several right-hand
//! sides (the thermal solve needs two: the radiosities and their error propagation),
//! and a compensated dot product for the residuals of iterative refinement.

use rayon::prelude::*;

/// `P A = L U`, L unit lower triangular stored below the diagonal of `a`, U on and
/// above it.
pub(super) struct Lu {
    k: usize,
    a: Vec<f64>,
    perm: Vec<usize>,
}

/// Rows below which the trailing update runs on one thread (spawning costs more).
const PARALLEL_ROWS: usize = 64;

impl Lu {
    /// Factor the row-major `k × k` matrix `a`. A zero pivot is kept (the matrix is
    /// singular); [`Lu::solve`] then gives non-finite values, which the caller refuses.
    /// Each trailing row is updated by the same operations whatever the thread count,
    /// so the factors do not depend on it.
    pub(super) fn factor(mut a: Vec<f64>, k: usize) -> Lu {
        let mut perm: Vec<usize> = (0..k).collect();
        for c in 0..k {
            let p = (c..k)
                .max_by(|&x, &y| a[x * k + c].abs().total_cmp(&a[y * k + c].abs()))
                .unwrap_or(c);
            if p != c {
                for j in 0..k {
                    a.swap(p * k + j, c * k + j);
                }
                perm.swap(p, c);
            }
            let piv = a[c * k + c];
            if piv == 0.0 {
                continue;
            }
            let (head, tail) = a.split_at_mut((c + 1) * k);
            let pivot_row = &head[c * k..(c + 1) * k];
            let update = |row: &mut [f64]| {
                let l = row[c] / piv;
                row[c] = l;
                if l != 0.0 {
                    for j in c + 1..k {
                        row[j] -= l * pivot_row[j];
                    }
                }
            };
            if k - c > PARALLEL_ROWS {
                tail.par_chunks_mut(k).for_each(update);
            } else {
                tail.chunks_mut(k).for_each(update);
            }
        }
        Lu { k, a, perm }
    }

    /// `x` with `A x = rhs`.
    pub(super) fn solve(&self, rhs: &[f64]) -> Vec<f64> {
        let (k, a) = (self.k, &self.a);
        let mut y: Vec<f64> = self.perm.iter().map(|&p| rhs[p]).collect();
        for i in 0..k {
            let mut s = y[i];
            for j in 0..i {
                s -= a[i * k + j] * y[j];
            }
            y[i] = s;
        }
        for i in (0..k).rev() {
            let mut s = y[i];
            for j in i + 1..k {
                s -= a[i * k + j] * y[j];
            }
            y[i] = s / a[i * k + i];
        }
        y
    }
}

/// Compensated dot product (Ogita, Rump and Oishi's Dot2): the sum of products as if
/// computed in twice the precision, then rounded once.
#[derive(Default, Clone, Copy)]
pub(super) struct Dot2 {
    s: f64,
    c: f64,
}

impl Dot2 {
    /// Add `x · y`.
    pub(super) fn add(&mut self, x: f64, y: f64) {
        let p = x * y;
        let e = x.mul_add(y, -p);
        let t = self.s + p;
        let z = t - self.s;
        let err = (self.s - (t - z)) + (p - z);
        self.s = t;
        self.c += err + e;
    }

    /// The sum.
    pub(super) fn value(&self) -> f64 {
        self.s + self.c
    }
}

#[cfg(test)]
mod tests {
    use super::{Dot2, Lu};

    #[test]
    fn lu_solves_a_system_that_needs_pivoting() {
        // The first pivot is 0: without the row swap the elimination divides by it.
        let a = vec![0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 2.0, 0.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let b: Vec<f64> = (0..3)
            .map(|i| (0..3).map(|j| a[i * 3 + j] * x[j]).sum())
            .collect();
        let got = Lu::factor(a, 3).solve(&b);
        for (g, w) in got.iter().zip(x) {
            assert!((g - w).abs() < 1e-14, "{got:?}");
        }
    }

    #[test]
    fn lu_of_a_singular_matrix_gives_non_finite_values() {
        let got = Lu::factor(vec![1.0, 1.0, 1.0, 1.0], 2).solve(&[1.0, 2.0]);
        assert!(got.iter().any(|x| !x.is_finite()), "{got:?}");
    }

    #[test]
    fn dot2_keeps_what_plain_summation_loses() {
        let mut d = Dot2::default();
        d.add(1e16, 1.0);
        d.add(1.0, 1.0);
        d.add(-1e16, 1.0);
        assert_eq!(d.value(), 1.0);
    }
}
