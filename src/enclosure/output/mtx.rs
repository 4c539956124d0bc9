//! Matrix Market exchange format (coordinate, real, general) of the matrix F: the
//! sparse text format that scipy (`scipy.io.mmread`), Julia (`MatrixMarket.jl`) and
//! MATLAB (`mmread.m`) read. Only the entries that are not 0 are written, so a large
//! enclosure whose surfaces see few others makes a small file.

use super::Format;
use crate::enclosure::matrix::Matrix;
use std::fmt::Write;

/// `%%MatrixMarket matrix coordinate real general`, then comment lines (`%`) naming
/// the surfaces in row order (`% i name length`, 1-based, names with non-ASCII
/// characters written as `\u{…}`), then `K K NNZ`, then one line `i j F_ij` per entry
/// that is not 0, row by row and by column within a row, 1-based, each value the
/// shortest decimal that reads back to the same binary64.
#[derive(Clone, Copy, Debug, Default)]
pub struct Mtx;

impl Format<Matrix> for Mtx {
    fn render(&self, m: &Matrix) -> Vec<u8> {
        let k = m.k();
        let nnz = m.f.iter().filter(|x| **x != 0.0).count();
        let mut s = String::with_capacity(64 * k + 40 * nnz);
        s.push_str("%%MatrixMarket matrix coordinate real general\n");
        s.push_str("% penumbra view factors: entry (i, j) is F_ij, the fraction of what leaves surface i that reaches surface j\n");
        for (i, (name, len)) in m.names.iter().zip(&m.lengths).enumerate() {
            let _ = writeln!(s, "% {} {} {len:?}", i + 1, ascii(name));
        }
        let _ = writeln!(s, "{k} {k} {nnz}");
        for i in 0..k {
            for j in 0..k {
                let x = m.f[i * k + j];
                if x != 0.0 {
                    let _ = writeln!(s, "{} {} {x:?}", i + 1, j + 1);
                }
            }
        }
        s.into_bytes()
    }
}

/// The name with every character outside printable ASCII escaped, so that the file is
/// plain ASCII as the format asks.
fn ascii(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_graphic() {
                c.to_string()
            } else {
                format!("\\u{{{:x}}}", c as u32)
            }
        })
        .collect()
}
