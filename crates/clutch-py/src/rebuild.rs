//! What every parameter class shares (`Rebuild`): a readable `repr`, pickling and `replace`, all from
//! the keyword arguments that rebuild the object.

use pyo3::prelude::*;
use pyo3::types::PyDict;

/// A class whose keyword-only constructor can rebuild any instance.
pub trait Rebuild {
    /// The constructor's keyword arguments for this instance.
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>>;
}

/// `Name(field=value, ...)`, every value by its own `repr`.
pub fn repr<T>(slf: &Bound<'_, T>) -> PyResult<String>
where
    T: Rebuild + pyo3::PyClass<Frozen = pyo3::pyclass::boolean_struct::True> + Sync,
{
    let name = slf.as_any().get_type().qualname()?;
    let mut parts = Vec::new();
    for (k, v) in slf.get().kwargs(slf.py())?.iter() {
        parts.push(format!("{}={}", k, v.repr()?));
    }
    Ok(format!("{name}({})", parts.join(", ")))
}

/// A copy with some constructor arguments changed (validated like a new instance).
pub fn replace<'py, T>(slf: &Bound<'py, T>, changes: Option<&Bound<'py, PyDict>>) -> PyResult<Bound<'py, PyAny>>
where
    T: Rebuild + pyo3::PyClass<Frozen = pyo3::pyclass::boolean_struct::True> + Sync,
{
    let kwargs = slf.get().kwargs(slf.py())?;
    if let Some(c) = changes {
        kwargs.update(c.as_mapping())?;
    }
    slf.as_any().get_type().call((), Some(&kwargs))
}

/// The `#[pymethods]` block of a rebuildable class: the given methods plus `__repr__`,
/// `__getnewargs_ex__` (pickling and `copy` go through the constructor) and `replace`.
macro_rules! rebuild_methods {
    ($ty:ident { $($body:tt)* }) => {
        #[pyo3::pymethods]
        impl $ty {
            $($body)*

            fn __repr__(slf: &pyo3::Bound<'_, Self>) -> pyo3::PyResult<String> {
                $crate::rebuild::repr(slf)
            }

            /// Constructor arguments for pickling: `((), kwargs)`.
            fn __getnewargs_ex__<'py>(
                &self,
                py: pyo3::Python<'py>,
            ) -> pyo3::PyResult<((), pyo3::Bound<'py, pyo3::types::PyDict>)> {
                Ok(((), $crate::rebuild::Rebuild::kwargs(self, py)?))
            }

            /// A copy with the given fields changed, validated like a new instance.
            #[pyo3(signature = (**changes))]
            fn replace<'py>(
                slf: &pyo3::Bound<'py, Self>,
                changes: Option<&pyo3::Bound<'py, pyo3::types::PyDict>>,
            ) -> pyo3::PyResult<pyo3::Bound<'py, pyo3::PyAny>> {
                $crate::rebuild::replace(slf, changes)
            }
        }
    };
}

pub(crate) use rebuild_methods;

/// Fill a `dict` from `name => value` pairs.
macro_rules! kwargs {
    ($py:expr, { $($name:ident : $value:expr),* $(,)? }) => {{
        let d = pyo3::types::PyDict::new($py);
        $( pyo3::types::PyDictMethods::set_item(&d, stringify!($name), $value)?; )*
        Ok(d)
    }};
}

pub(crate) use kwargs;
