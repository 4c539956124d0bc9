//! The spec's number grammar (S-NUM), checked byte by byte instead of trusting
//! `f64::from_str`, which also accepts `inf`, `NaN` and `infinity`; only text that
//! passed the grammar is handed to `f64::from_str`, for its correct rounding.

/// A field ends at a space, a tab, a comment, a CR or the end of the line.
#[inline]
pub(super) fn ends_field(b: Option<&u8>) -> bool {
    matches!(b, None | Some(b' ' | b'\t' | b'#' | b'\r'))
}

/// Powers of ten that are exact in binary64.
const POW10: [f64; 23] = [
    1e0, 1e1, 1e2, 1e3, 1e4, 1e5, 1e6, 1e7, 1e8, 1e9, 1e10, 1e11, 1e12, 1e13, 1e14, 1e15, 1e16,
    1e17, 1e18, 1e19, 1e20, 1e21, 1e22,
];

/// The spec's number grammar, checked byte by byte, then correctly rounded. `None` if
/// `text` is not a number; an overflow gives an infinity.
///
/// ```text
/// number   = [sign] mantissa [exponent]
/// mantissa = 1*DIGIT ["." *DIGIT] / "." 1*DIGIT
/// exponent = ("e" / "E") [sign] 1*DIGIT
/// ```
pub(crate) fn parse_number(text: &str) -> Option<f64> {
    match scan_number(text, 0) {
        Some((end, x)) if end == text.len() => Some(x),
        _ => None,
    }
}

/// The number that starts at byte `start` of `line` and ends where a field ends
/// ([`ends_field`]): its end and value, or `None` if the field is not a number.
///
/// Rounding: when the significant digits fit in 2^53 and the decimal exponent in
/// ±22, both operands are exact doubles and one IEEE multiply or divide is correctly
/// rounded (Clinger's fast path); every other case goes to `f64::from_str`, whose
/// grammar is a superset of this one, so only checked text reaches it.
pub(super) fn scan_number(line: &str, start: usize) -> Option<(usize, f64)> {
    let b = line.as_bytes();
    let mut i = start;
    let negative = b.get(i) == Some(&b'-');
    if matches!(b.get(i), Some(b'+' | b'-')) {
        i += 1;
    }
    // Significant digits, up to 19 (which always fit in a u64); more sends the number
    // to the slow path.
    let mut mantissa: u64 = 0;
    let mut significant = 0u32;
    let mut truncated = false;
    let mut exp10: i64 = 0;
    let mut digits = 0usize;
    let mut fraction = false;
    loop {
        match b.get(i) {
            Some(&c @ b'0'..=b'9') => {
                if significant < 19 {
                    mantissa = mantissa * 10 + u64::from(c - b'0');
                    if mantissa != 0 {
                        significant += 1;
                    }
                    if fraction {
                        exp10 -= 1;
                    }
                } else {
                    truncated = true;
                    if !fraction {
                        exp10 += 1;
                    }
                }
                digits += 1;
            }
            Some(b'.') if !fraction => fraction = true,
            _ => break,
        }
        i += 1;
    }
    if digits == 0 {
        return None;
    }
    if matches!(b.get(i), Some(b'e' | b'E')) {
        i += 1;
        let exp_negative = b.get(i) == Some(&b'-');
        if matches!(b.get(i), Some(b'+' | b'-')) {
            i += 1;
        }
        let mut e: i64 = 0;
        let mut exp_digits = 0usize;
        while let Some(&c @ b'0'..=b'9') = b.get(i) {
            // Saturate: beyond a million the value is 0 or infinite anyway.
            e = (e * 10 + i64::from(c - b'0')).min(1_000_000);
            exp_digits += 1;
            i += 1;
        }
        if exp_digits == 0 {
            return None;
        }
        exp10 += if exp_negative { -e } else { e };
    }
    if !ends_field(b.get(i)) {
        return None;
    }
    let signed = |x: f64| if negative { -x } else { x };
    if mantissa == 0 {
        // No non-zero digit was seen (truncation needs 19 of them).
        return Some((i, signed(0.0)));
    }
    if !truncated && mantissa <= 1 << 53 {
        if let Some(&p) = POW10.get(exp10.unsigned_abs() as usize) {
            let m = mantissa as f64;
            return Some((i, signed(if exp10 >= 0 { m * p } else { m / p })));
        }
    }
    line.get(start..i)?.parse::<f64>().ok().map(|x| (i, x))
}

/// A guess at what the user meant, for the most common non-numbers.
pub(super) fn hint_for(text: &str) -> &'static str {
    let lower = text.trim_start_matches(['+', '-']).to_ascii_lowercase();
    if matches!(lower.as_str(), "inf" | "infinity" | "nan") {
        " (only finite numbers are allowed)"
    } else if lower.starts_with("0x") {
        " (hexadecimal is not allowed)"
    } else if text.contains(',') {
        " (fields are separated by spaces or tabs; the decimal mark is '.')"
    } else {
        " (expected a decimal number like -1.5, .5 or 2e-3)"
    }
}
