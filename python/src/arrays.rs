//! Arrays and numbers from Python, checked before any work: the dtype (`TypeError`),
//! the shape, the memory layout and every value (`ValueError` naming the row and the
//! column). Inputs are borrowed, never copied.

use crate::core::MAX_ABS_COORDINATE;
use crate::errors::{Error, Kind};
use numpy::{PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;

/// A float64 array borrowed read-only.
pub struct Rows<'py> {
    pub array: numpy::PyReadonlyArray2<'py, f64>,
}

impl Rows<'_> {
    /// The rows' values, row-major.
    pub fn values(&self) -> &[f64] {
        // Checked C-contiguous and aligned in `rows`.
        self.array.as_slice().unwrap_or(&[])
    }
}

/// `array` itself if its data is aligned for f64, else an aligned copy. An array
/// unpickled from out-of-band buffers (as Dask sends them) can start at any byte.
fn aligned<'py>(array: &Bound<'py, PyAny>) -> Result<Bound<'py, PyAny>, Error> {
    let flags = array
        .getattr("flags")
        .and_then(|f| f.getattr("aligned"))
        .and_then(|a| a.extract::<bool>())
        .unwrap_or(false);
    if flags {
        return Ok(array.clone());
    }
    array
        .py()
        .import("numpy")
        .and_then(|np| np.call_method1("require", (array, "float64", "CA")))
        .map_err(|e| Error::value(format!("cannot align the array: {e}")))
}

/// A number as Python prints it (`nan`, `inf`, `-inf`, shortest round trip otherwise).
pub fn py_float(x: f64) -> String {
    if x.is_nan() {
        "nan".into()
    } else if x.is_infinite() {
        if x > 0.0 {
            "inf".into()
        } else {
            "-inf".into()
        }
    } else {
        format!("{x:?}")
    }
}

fn type_name(obj: &Bound<'_, PyAny>) -> String {
    obj.get_type()
        .name()
        .map(|n| n.to_string())
        .unwrap_or_else(|_| "?".into())
}

/// `obj` as an (M, `columns.len()`) C-contiguous float64 array of finite values, whose
/// magnitude is at most `MAX_ABS_COORDINATE` when `coordinates` (the scene format's cap).
pub fn rows<'py>(
    obj: &Bound<'py, PyAny>,
    name: &str,
    columns: &[&str],
    coordinates: bool,
) -> Result<Rows<'py>, Error> {
    let n = columns.len();
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(Error::new(
            Kind::Type,
            format!(
                "{name} must be a numpy array of shape (M, {n}) and dtype float64, not {} \
                 (use numpy.asarray({name}, dtype=numpy.float64))",
                type_name(obj)
            ),
        ));
    };
    let dtype = untyped.dtype();
    if !dtype.is_equiv_to(&numpy::dtype::<f64>(obj.py())) {
        return Err(Error::new(
            Kind::Type,
            format!(
                "{name} must have dtype float64, not {} (convert with {name}.astype(numpy.float64))",
                dtype
                    .str()
                    .map(|s| s.to_string())
                    .unwrap_or_else(|_| "?".into())
            ),
        ));
    }
    let shape = untyped.shape();
    if shape.len() != 2 || shape[1] != n {
        return Err(Error::value(format!(
            "{name} must have shape (M, {n}) (columns {}), not {:?}",
            columns.join(", "),
            shape
        )));
    }
    if !untyped.is_c_contiguous() {
        return Err(Error::value(format!(
            "{name} must be C-contiguous (a view such as a transpose or a strided slice is \
             not): pass numpy.ascontiguousarray({name})"
        )));
    }
    let obj = aligned(obj)?;
    let typed = obj
        .cast::<numpy::PyArray2<f64>>()
        .map_err(|e| Error::new(Kind::Type, format!("{name}: {e}")))?;
    let array = typed
        .try_readonly()
        .map_err(|e| Error::value(format!("{name}: {e}")))?;
    let values = array
        .as_slice()
        .map_err(|e| Error::value(format!("{name}: {e}")))?;
    if let Some(k) = values
        .iter()
        .position(|v| !v.is_finite() || (coordinates && v.abs() > MAX_ABS_COORDINATE))
    {
        let v = values[k];
        let why = if v.is_finite() {
            format!("beyond the coordinate limit of ±{MAX_ABS_COORDINATE:e}")
        } else {
            "not a finite number".into()
        };
        return Err(Error::value(format!(
            "{name}[{}, {}] ({}) is {}: {why}",
            k / n,
            k % n,
            columns[k % n],
            py_float(v)
        )));
    }
    Ok(Rows { array })
}

/// An optional per-row column: `None` gives `default` on every row, a number that value
/// on every row, an array (float64, shape (rows,)) one value a row. Values must be
/// finite.
pub fn column(
    obj: Option<&Bound<'_, PyAny>>,
    name: &str,
    rows: usize,
    default: f64,
) -> Result<Vec<f64>, Error> {
    let Some(obj) = obj.filter(|o| !o.is_none()) else {
        return Ok(vec![default; rows]);
    };
    if obj.cast::<PyUntypedArray>().is_err() {
        if let Ok(x) = obj.extract::<f64>() {
            if !x.is_finite() {
                return Err(Error::value(format!(
                    "{name} is {}: not a finite number",
                    py_float(x)
                )));
            }
            return Ok(vec![x; rows]);
        }
        // A list or tuple of numbers, one a row.
        if let Ok(v) = obj.extract::<Vec<f64>>() {
            return checked_column(v, name, rows);
        }
    }
    let Ok(untyped) = obj.cast::<PyUntypedArray>() else {
        return Err(Error::new(
            Kind::Type,
            format!(
                "{name} must be a number, a sequence of {rows} numbers or a float64 array of shape ({rows},), not {}",
                type_name(obj)
            ),
        ));
    };
    if !untyped.dtype().is_equiv_to(&numpy::dtype::<f64>(obj.py())) {
        return Err(Error::new(
            Kind::Type,
            format!("{name} must have dtype float64 (convert with {name}.astype(numpy.float64))"),
        ));
    }
    if untyped.shape() != [rows] {
        return Err(Error::value(format!(
            "{name} must have shape ({rows},) (one value per segment), not {:?}",
            untyped.shape()
        )));
    }
    let obj = aligned(obj)?;
    let typed = obj
        .cast::<numpy::PyArray1<f64>>()
        .map_err(|e| Error::new(Kind::Type, format!("{name}: {e}")))?;
    let view = typed
        .try_readonly()
        .map_err(|e| Error::value(format!("{name}: {e}")))?;
    // Any layout: this is a copy into the scene anyway.
    checked_column(view.as_array().iter().copied().collect(), name, rows)
}

fn checked_column(values: Vec<f64>, name: &str, rows: usize) -> Result<Vec<f64>, Error> {
    if values.len() != rows {
        return Err(Error::value(format!(
            "{name} must have shape ({rows},) (one value per segment), not ({},)",
            values.len()
        )));
    }
    if let Some(k) = values.iter().position(|v| !v.is_finite()) {
        return Err(Error::value(format!(
            "{name}[{k}] is {}: not a finite number",
            py_float(values[k])
        )));
    }
    Ok(values)
}

/// A segment argument: four finite numbers `(x0, y0, x1, y1)` with distinct ends.
pub fn segment(obj: &Bound<'_, PyAny>, name: &str) -> Result<[f64; 4], Error> {
    let v: [f64; 4] = obj.extract().map_err(|_| {
        Error::new(
            Kind::Type,
            format!(
                "{name} must be four numbers (x0, y0, x1, y1), not {}",
                type_name(obj)
            ),
        )
    })?;
    const FIELDS: [&str; 4] = ["x0", "y0", "x1", "y1"];
    for (k, x) in v.iter().enumerate() {
        if !x.is_finite() || x.abs() > MAX_ABS_COORDINATE {
            return Err(Error::value(format!(
                "{name}[{k}] ({}) is {}: every coordinate must be a finite number of magnitude at most {MAX_ABS_COORDINATE:e}",
                FIELDS[k],
                py_float(*x)
            )));
        }
    }
    if v[0] == v[2] && v[1] == v[3] {
        return Err(Error::value(format!(
            "{name} has zero length: both ends are at ({:?}, {:?})",
            v[0], v[1]
        )));
    }
    Ok(v)
}

/// Rows of pairs with a zero-length S1 or S2, refused before any work.
pub fn check_pair_lengths(values: &[f64], name: &str) -> Result<(), Error> {
    for (row, p) in values.chunks_exact(8).enumerate() {
        for (which, s) in [("S1", &p[..4]), ("S2", &p[4..])] {
            if s[0] == s[2] && s[1] == s[3] {
                return Err(Error::value(format!(
                    "{name}[{row}]: {which} has zero length (both ends at ({:?}, {:?}))",
                    s[0], s[1]
                )));
            }
        }
    }
    Ok(())
}
