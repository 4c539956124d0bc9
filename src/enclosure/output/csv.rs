//! CSV: one row per surface, numbers in their shortest round-trip form ([`number`]),
//! text cells guarded against spreadsheet formula injection ([`field`]).

use super::Format;
use crate::enclosure::matrix::Matrix;
use crate::enclosure::radiosity::Solution;

/// Comma-separated values with a header line; a name with a comma, quote or line
/// break is quoted, and a name that a spreadsheet would run as a formula (starting with
/// `=`, `+`, `-`, `@`, a tab or a carriage return) is written with a `'` in front
/// (OWASP's advice). Numbers are never guarded: `-0.5` is a number, which a spreadsheet
/// reads as one, and a guard would make it text.
#[derive(Clone, Copy, Debug, Default)]
pub struct Csv;

/// A CSV text field: a leading `'` when a spreadsheet would read the text as a
/// formula, then quoted when it holds a comma, quote or line break.
pub(super) fn field(s: &str) -> String {
    let guarded;
    let s = if s.starts_with(['=', '+', '-', '@', '\t', '\r']) {
        guarded = format!("'{s}");
        guarded.as_str()
    } else {
        s
    };
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\""))
    } else {
        s.to_string()
    }
}

/// A number in the shorter of Rust's two shortest round-trip forms, plain (`0.25`) or
/// with an exponent (`1e308`, `1.5e-9`); the plain one on a tie. Both read back to the
/// same `f64`; `{}` alone writes 1e308 as 309 digits.
pub(super) fn number(x: f64) -> String {
    let plain = format!("{x}");
    let exp = format!("{x:e}");
    if exp.len() < plain.len() {
        exp
    } else {
        plain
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
                number(m.lengths[i]),
                number(m.row_sum(i))
            ));
            for j in 0..k {
                o.push(',');
                o.push_str(&number(m.f[i * k + j]));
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
                number(sol.lengths[i]),
                number(sol.emission[i]),
                number(sol.reflectance[i]),
                number(sol.radiosity[i]),
                number(sol.irradiance[i])
            ));
        }
        csv.into_bytes()
    }
}

#[cfg(test)]
mod tests {
    use super::{field, number};

    #[test]
    fn csv_numbers_printed_with_309_digits_use_an_exponent() {
        assert_eq!(number(1e308), "1e308");
        assert_eq!(number(1.5e-9), "1.5e-9");
        assert_eq!(number(0.25), "0.25");
        assert_eq!(number(-0.5), "-0.5");
        assert_eq!(number(100.0), "100");
        for x in [
            1e308,
            1.5e-9,
            0.1 + 0.2,
            f64::MIN_POSITIVE,
            123456.789,
            -7e-300,
        ] {
            assert_eq!(number(x).parse::<f64>().unwrap(), x, "{x} round-trips");
        }
    }

    #[test]
    fn csv_cells_starting_with_formula_characters_are_guarded() {
        assert_eq!(field("=HYPERLINK(\"x\")"), "\"'=HYPERLINK(\"\"x\"\")\"");
        assert_eq!(field("+1"), "'+1");
        assert_eq!(field("-wall"), "'-wall");
        assert_eq!(field("@SUM(A1)"), "'@SUM(A1)");
        assert_eq!(field("floor"), "floor");
        assert_eq!(field("a=b"), "a=b");
    }
}
