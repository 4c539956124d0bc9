//! Identities imposed on a computed matrix: reciprocity, or closure with reciprocity.

use super::{Enforce, Matrix, MatrixError};

/// Sinkhorn sweeps of closure at most: a cap, so that a scaling that stalls still ends.
const CLOSURE_MAX_SWEEPS: usize = 10_000;
/// Closure stops when every row sums to 1 within this (relative to its length).
const CLOSURE_TOLERANCE: f64 = 1e-14;

/// Impose reciprocity or closure on `m` in place.
pub(crate) fn enforce(m: &mut Matrix, how: Enforce) -> Result<(), MatrixError> {
    let k = m.k();
    if how == Enforce::Closure {
        // Closure is a claim about the scene; a raw row that contradicts it is refused
        // rather than rescaled (an open scene's 0.414 would silently become 1).
        if let Some(d) = m.closure_defects(true).into_iter().next() {
            return Err(MatrixError::ClosureRowFar {
                name: d.name,
                sum: d.sum,
                allowed: d.allowed,
            });
        }
    }
    // G_ij = A_i F_ij is symmetric in exact arithmetic; work on its symmetric part.
    let mut g = vec![0.0; k * k];
    for i in 0..k {
        for j in 0..k {
            let s = 0.5 * (m.lengths[i] * m.f[i * k + j] + m.lengths[j] * m.f[j * k + i]);
            g[i * k + j] = s;
        }
    }
    if how == Enforce::Closure {
        // Symmetric Sinkhorn scaling: G'_ij = x_i G_ij x_j stays symmetric (so
        // reciprocity survives), and x is iterated so that rows of G' sum to A_i. Plain
        // row scaling would break reciprocity; IPF on rows then columns alternately
        // converges to the same symmetric fixed point, more slowly.
        for i in 0..k {
            if g[i * k..(i + 1) * k].iter().sum::<f64>() <= 0.0 {
                return Err(MatrixError::ClosureZeroRow(m.names[i].clone()));
            }
        }
        let mut x = vec![1.0; k];
        for _ in 0..CLOSURE_MAX_SWEEPS {
            let mut worst = 0.0f64;
            for i in 0..k {
                let r: f64 = (0..k).map(|j| g[i * k + j] * x[j]).sum::<f64>() * x[i];
                worst = worst.max((r / m.lengths[i] - 1.0).abs());
                x[i] *= (m.lengths[i] / r).sqrt();
            }
            if worst <= CLOSURE_TOLERANCE {
                break;
            }
        }
        for i in 0..k {
            for j in 0..k {
                g[i * k + j] *= x[i] * x[j];
            }
        }
        for i in 0..k {
            for j in i..k {
                let s = 0.5 * (g[i * k + j] + g[j * k + i]);
                g[i * k + j] = s;
                g[j * k + i] = s;
            }
        }
    }
    for i in 0..k {
        for j in 0..k {
            m.f[i * k + j] = g[i * k + j] / m.lengths[i];
        }
    }
    Ok(())
}
