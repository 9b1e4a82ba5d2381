//! Numpy conversion, in one place: 1-D float arrays in (float64, or float32 converted;
//! a plain sequence of floats also works), named arrays out as a `dict`.

use numpy::{PyArray1, PyArrayDescrMethods, PyArrayMethods, PyUntypedArray, PyUntypedArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::input_error;

/// The values of the 1-D array (or sequence of floats) `obj`, copied as `f64`. `name` is
/// the argument name, for the error message.
///
/// # Errors
/// `clutch.InputError`: not 1-D, a dtype that is not real numbers (complex, bool, object,
/// strings), or not numbers.
pub fn floats(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<f64>> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            let msg = format!("{name} must be a 1-D array, got shape {}", shape(arr.shape()));
            return Err(input_error("shape", name, msg));
        }
        if let Ok(a) = arr.cast::<PyArray1<f64>>() {
            return Ok(a.readonly().as_array().to_vec());
        }
        if let Ok(a) = arr.cast::<PyArray1<f32>>() {
            return Ok(a.readonly().as_array().iter().map(|&x| f64::from(x)).collect());
        }
        // Integers and other real dtypes are converted, as a list of ints is.
        let kind = arr.dtype().kind();
        if matches!(kind, b'i' | b'u' | b'f') {
            let converted = arr.call_method1("astype", ("float64",))?;
            if let Ok(a) = converted.cast::<PyArray1<f64>>() {
                return Ok(a.readonly().as_array().to_vec());
            }
        }
        let dtype = arr.dtype().str().map(|s| s.to_string()).unwrap_or_default();
        let msg = format!(
            "{name} has dtype {dtype}; expected real numbers (float64, or an integer or float dtype, converted)"
        );
        return Err(input_error("dtype", name, msg));
    }
    obj.extract::<Vec<f64>>().map_err(|_| {
        let msg = format!("{name} must be a 1-D float64 array or a sequence of floats");
        input_error("dtype", name, msg)
    })
}

/// A shape as Python writes it: `(2, 3)`, `(4,)`, `()`.
fn shape(dims: &[usize]) -> String {
    match dims {
        [one] => format!("({one},)"),
        _ => format!("({})", dims.iter().map(ToString::to_string).collect::<Vec<_>>().join(", ")),
    }
}

/// Check that the named columns are non-empty and of equal length; returns the length.
///
/// # Errors
/// `clutch.InputError` naming the first column whose length differs, or the first one if
/// all are empty.
pub fn same_length(columns: &[(&str, usize)]) -> PyResult<usize> {
    let Some(&(first, n)) = columns.first() else { return Ok(0) };
    for &(name, len) in columns {
        if len != n {
            let msg = format!("{name} has {len} samples but {first} has {n}: lengths must be equal");
            return Err(input_error("length", name, msg));
        }
    }
    if n == 0 {
        return Err(input_error("empty", first, format!("{first} is empty: at least one sample is needed")));
    }
    Ok(n)
}

/// Builds a `dict` of named numpy arrays without copying the vectors.
#[derive(Debug)]
pub struct Columns<'py> {
    dict: Bound<'py, PyDict>,
}

impl<'py> Columns<'py> {
    /// An empty `dict`.
    pub fn new(py: Python<'py>) -> Self {
        Self { dict: PyDict::new(py) }
    }

    /// Add a float64 array.
    pub fn f64(self, name: &str, v: Vec<f64>) -> PyResult<Self> {
        self.dict.set_item(name, PyArray1::from_vec(self.dict.py(), v))?;
        Ok(self)
    }

    /// Add a bool array.
    pub fn bool(self, name: &str, v: Vec<bool>) -> PyResult<Self> {
        self.dict.set_item(name, PyArray1::from_vec(self.dict.py(), v))?;
        Ok(self)
    }

    /// Add a uint8 array.
    pub fn u8(self, name: &str, v: Vec<u8>) -> PyResult<Self> {
        self.dict.set_item(name, PyArray1::from_vec(self.dict.py(), v))?;
        Ok(self)
    }

    /// Add any other value.
    pub fn item(self, name: &str, v: impl IntoPyObject<'py>) -> PyResult<Self> {
        self.dict.set_item(name, v)?;
        Ok(self)
    }

    /// The `dict`.
    pub fn finish(self) -> Bound<'py, PyDict> {
        self.dict
    }
}

/// The float array `name` of a `dict` of columns, if present.
///
/// # Errors
/// As [`floats`].
pub fn column(dict: &Bound<'_, PyDict>, name: &str) -> PyResult<Option<Vec<f64>>> {
    match dict.get_item(name)? {
        Some(v) if !v.is_none() => floats(name, &v).map(Some),
        _ => Ok(None),
    }
}

/// The float array `name` of a `dict` of columns; `clutch.InputError` if it is missing.
///
/// # Errors
/// Missing, or as [`floats`].
pub fn required_column(dict: &Bound<'_, PyDict>, name: &str, what: &str) -> PyResult<Vec<f64>> {
    column(dict, name)?.ok_or_else(|| input_error("missing", name, format!("{what} needs a column {name:?}")))
}

/// The values of a 1-D bool array (or sequence of bools) `obj`.
///
/// # Errors
/// `clutch.InputError`: not 1-D, or not bools.
pub fn bools(name: &str, obj: &Bound<'_, PyAny>) -> PyResult<Vec<bool>> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            let msg = format!("{name} must be a 1-D array, got shape {}", shape(arr.shape()));
            return Err(input_error("shape", name, msg));
        }
        if let Ok(a) = arr.cast::<PyArray1<bool>>() {
            return Ok(a.readonly().as_array().to_vec());
        }
    }
    obj.extract::<Vec<bool>>()
        .map_err(|_| input_error("dtype", name, format!("{name} must be a 1-D bool array or a sequence of bools")))
}

/// Status labels from a 1-D array of codes (uint8, into `STATUS_LABELS`) or a sequence of
/// label strings.
///
/// # Errors
/// `clutch.InputError`: neither.
pub fn labels(name: &str, obj: &Bound<'_, PyAny>, label_of: impl Fn(u8) -> &'static str) -> PyResult<Vec<String>> {
    if let Ok(arr) = obj.cast::<PyUntypedArray>() {
        if arr.ndim() != 1 {
            let msg = format!("{name} must be a 1-D array, got shape {}", shape(arr.shape()));
            return Err(input_error("shape", name, msg));
        }
        if let Ok(a) = arr.cast::<PyArray1<u8>>() {
            return Ok(a.readonly().as_array().iter().map(|&c| label_of(c).to_owned()).collect());
        }
    }
    if let Ok(v) = obj.extract::<Vec<String>>() {
        return Ok(v);
    }
    obj.extract::<Vec<u8>>().map(|v| v.into_iter().map(|c| label_of(c).to_owned()).collect()).map_err(|_| {
        input_error("dtype", name, format!("{name} must be uint8 status codes or a sequence of status labels"))
    })
}

/// `N` numbers given as any sequence (a tuple, a list, a 1-D numpy array of a real dtype):
/// the argument type of `theta`, `theta0`, the projection box's bounds and the like.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Numbers<const N: usize>(pub [f64; N]);

impl<const N: usize> Numbers<N> {
    /// From a tuple-like array (the defaults of the signatures).
    pub const fn of(values: [f64; N]) -> Self {
        Self(values)
    }
}

impl<'a, 'py, const N: usize> FromPyObject<'a, 'py> for Numbers<N> {
    type Error = PyErr;

    fn extract(obj: pyo3::Borrowed<'a, 'py, PyAny>) -> PyResult<Self> {
        let bad = || {
            pyo3::exceptions::PyTypeError::new_err(format!(
                "expected {N} numbers (a tuple, a list or a 1-D array), got {}",
                obj.repr().map(|r| r.to_string()).unwrap_or_else(|_| "an object without a repr".to_owned())
            ))
        };
        if obj.is_instance_of::<pyo3::types::PyString>() {
            return Err(bad());
        }
        let values: Vec<f64> = if obj.cast::<PyUntypedArray>().is_ok() {
            floats("value", &obj.to_owned()).map_err(|_| bad())?
        } else {
            obj.extract().map_err(|_| bad())?
        };
        let values: [f64; N] = values.try_into().map_err(|_| bad())?;
        Ok(Self(values))
    }
}
