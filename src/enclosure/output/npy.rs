//! NumPy `.npy` (format version 1.0) of the matrix F.

use super::Format;
use crate::enclosure::matrix::Matrix;

/// A NumPy array file: `<f8`, C order, shape (K, K), row i holding F_ij from surface
/// i. The header is padded with spaces to a multiple of 64 bytes, as NumPy itself
/// writes it.
#[derive(Clone, Copy, Debug, Default)]
pub struct Npy;

impl Format<Matrix> for Npy {
    fn render(&self, m: &Matrix) -> Vec<u8> {
        let k = m.k();
        let mut header =
            format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({k}, {k}), }}");
        // magic (6) + version (2) + header length (2) + header + '\n'
        let unpadded = 10 + header.len() + 1;
        header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
        header.push('\n');
        let mut out = Vec::with_capacity(10 + header.len() + 8 * m.f.len());
        out.extend_from_slice(b"\x93NUMPY\x01\x00");
        out.extend_from_slice(&(header.len() as u16).to_le_bytes());
        out.extend_from_slice(header.as_bytes());
        for x in &m.f {
            out.extend_from_slice(&x.to_le_bytes());
        }
        out
    }
}
