//! CSV: one row per surface, numbers in Rust's shortest round-trip form.

use super::Format;
use crate::enclosure::matrix::Matrix;
use crate::enclosure::radiosity::Solution;

/// Comma-separated values with a header line; a name with a comma, quote or line
/// break is quoted.
#[derive(Clone, Copy, Debug, Default)]
pub struct Csv;

/// A CSV field, quoted when it holds a comma, quote or line break.
fn field(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

impl Format<Matrix> for Csv {
    /// Header `surface,length,row_sum,<name_1>,...,<name_K>`, then one row per surface
    /// i with F_i1 .. F_iK.
    fn render(&self, m: &Matrix) -> Vec<u8> {
        let mut o = String::from("surface,length,row_sum");
        for n in &m.names {
            o.push(',');
            o.push_str(&field(n));
        }
        o.push('\n');
        let k = m.k();
        for i in 0..k {
            o.push_str(&format!(
                "{},{},{}",
                field(&m.names[i]),
                m.lengths[i],
                m.row_sum(i)
            ));
            for j in 0..k {
                o.push_str(&format!(",{}", m.f[i * k + j]));
            }
            o.push('\n');
        }
        o.into_bytes()
    }
}

impl Format<Solution> for Csv {
    /// Header `surface,length,emission,reflectance,radiosity,irradiance`, then one row
    /// per (combined) surface.
    fn render(&self, sol: &Solution) -> Vec<u8> {
        let mut csv = String::from("surface,length,emission,reflectance,radiosity,irradiance\n");
        for i in 0..sol.names.len() {
            csv.push_str(&format!(
                "{},{},{},{},{},{}\n",
                field(&sol.names[i]),
                sol.lengths[i],
                sol.emission[i],
                sol.reflectance[i],
                sol.radiosity[i],
                sol.irradiance[i]
            ));
        }
        csv.into_bytes()
    }
}
