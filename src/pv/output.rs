//! A run's table as files: CSV (one line per step), NumPy `.npy` (`<f8`, shape
//! `(steps, columns)`, the columns of the CSV after its first two) and a JSON summary
//! (the columns' names, sums, means and maxima over the daylight steps, the counts and
//! the time). NaN marks the nights.

use super::run::Results;

/// The CSV: `timestamp,night,` then the columns; one line per step. `timestamps` are
/// written as given (the step's index where there are none).
pub(crate) fn csv(r: &Results, timestamps: &[String]) -> Vec<u8> {
    use std::fmt::Write;
    let mut s = String::with_capacity(64 + r.values.len() * 12);
    s.push_str("timestamp,night");
    for c in &r.columns {
        s.push(',');
        s.push_str(&c.name());
    }
    s.push('\n');
    let n = r.columns.len();
    for t in 0..r.steps {
        match timestamps.get(t).filter(|x| !x.is_empty()) {
            Some(ts) => s.push_str(ts),
            None => {
                let _ = write!(s, "{t}");
            }
        }
        s.push_str(if r.night[t] { ",1" } else { ",0" });
        for v in &r.values[t * n..(t + 1) * n] {
            if v.is_nan() {
                s.push_str(",NaN");
            } else {
                let _ = write!(s, ",{v}");
            }
        }
        s.push('\n');
    }
    s.into_bytes()
}

/// The table as `.npy` (format 1.0, `<f8`, C order, shape `(steps, columns)`).
pub(crate) fn npy(r: &Results) -> Vec<u8> {
    let mut header = format!(
        "{{'descr': '<f8', 'fortran_order': False, 'shape': ({}, {}), }}",
        r.steps,
        r.columns.len()
    );
    let unpadded = 10 + header.len() + 1;
    header.push_str(&" ".repeat((64 - unpadded % 64) % 64));
    header.push('\n');
    let mut out = Vec::with_capacity(10 + header.len() + 8 * r.values.len());
    out.extend_from_slice(b"\x93NUMPY\x01\x00");
    out.extend_from_slice(&(header.len() as u16).to_le_bytes());
    out.extend_from_slice(header.as_bytes());
    for x in &r.values {
        out.extend_from_slice(&x.to_le_bytes());
    }
    out
}

/// Per column: `(sum, mean, max)` over the daylight steps.
pub(crate) fn column_stats(r: &Results) -> Vec<(f64, f64, f64)> {
    (0..r.columns.len())
        .map(|c| {
            let mut sum = 0.0;
            let mut max = f64::NEG_INFINITY;
            let mut n = 0usize;
            for v in r.column(c) {
                if !v.is_nan() {
                    sum += v;
                    max = max.max(v);
                    n += 1;
                }
            }
            let mean = if n > 0 { sum / n as f64 } else { f64::NAN };
            (sum, mean, if n > 0 { max } else { f64::NAN })
        })
        .collect()
}

/// The JSON summary.
#[cfg(feature = "json")]
pub(crate) fn summary_json(r: &Results, inputs: &[(&str, String)]) -> Vec<u8> {
    let stats = column_stats(r);
    let num = |x: f64| {
        if x.is_finite() {
            serde_json::json!(x)
        } else {
            serde_json::Value::Null
        }
    };
    let cols: Vec<serde_json::Value> = r
        .columns
        .iter()
        .zip(&stats)
        .map(|(c, s)| {
            serde_json::json!({
                "name": c.name(),
                "row": c.row,
                "side": c.side.name(),
                "cell": c.cell,
                "quantity": c.quantity.name(),
                "sum": num(s.0),
                "mean": num(s.1),
                "max": num(s.2),
            })
        })
        .collect();
    let mut inp = serde_json::Map::new();
    for (k, v) in inputs {
        inp.insert((*k).to_string(), serde_json::json!(v));
    }
    let st = &r.stats;
    let v = serde_json::json!({
        "inputs": inp,
        "steps": r.steps,
        "daylight_steps": st.daylight,
        "night_steps": r.steps - st.daylight,
        "seconds": st.seconds,
        "surfaces_per_step": if st.daylight > 0 { st.surfaces as f64 / st.daylight as f64 } else { 0.0 },
        "sweep_swaps": st.swaps,
        "sweep_points": st.points,
        "note": "sums and means are over the daylight steps, W/m² (a sum over hourly steps is Wh/m²)",
        "columns": cols,
    });
    let mut out = serde_json::to_vec_pretty(&v).unwrap_or_default();
    out.push(b'\n');
    out
}
