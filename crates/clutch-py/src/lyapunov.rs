//! Proposition 1's tools: the gain condition (30) and the Lyapunov function (26), plus the
//! load basis phi(y) of Appendix A for plotting load curves.

use clutch_model::PlantState;
use clutch_observer::{
    gain_condition as rust_gain_condition, lyapunov as rust_lyapunov, Domain, ObserverVector, Weights,
};
use numpy::PyArray1;
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{floats, required_column, same_length};
use crate::errors::param_error;
use crate::params::{Gains, Params};

/// The gain condition (30) of Proposition 1: `l_y > (alpha + K theta_max)^2 / (2 alpha l_v)`.
#[pyclass(module = "clutch", frozen)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainCondition(clutch_observer::GainCondition<f64>);

#[pymethods]
impl GainCondition {
    /// `K theta_max`, N/m: `K` of (27) times `||theta||`.
    #[getter]
    fn k_theta(&self) -> f64 {
        self.0.k_theta
    }
    /// The `alpha` used.
    #[getter]
    fn alpha(&self) -> f64 {
        self.0.alpha
    }
    /// The `alpha` that minimises the bound: `K theta_max`.
    #[getter]
    fn best_alpha(&self) -> f64 {
        self.0.best_alpha
    }
    /// The bound `l_y` must exceed, 1/s.
    #[getter]
    fn required_l_y(&self) -> f64 {
        self.0.required_l_y
    }
    /// The `l_y` of the gains, 1/s.
    #[getter]
    fn l_y(&self) -> f64 {
        self.0.l_y
    }
    /// `l_y / required_l_y`: above 1 the condition holds.
    #[getter]
    fn margin(&self) -> f64 {
        self.0.margin
    }
    /// True if (30) holds.
    #[getter]
    fn holds(&self) -> bool {
        self.0.holds()
    }

    fn __repr__(&self) -> String {
        let c = &self.0;
        format!(
            "GainCondition(margin={:?}, required_l_y={:?}, l_y={:?}, alpha={:?}, best_alpha={:?}, k_theta={:?}, holds={})",
            c.margin,
            c.required_l_y,
            c.l_y,
            c.alpha,
            c.best_alpha,
            c.k_theta,
            if c.holds() { "True" } else { "False" }
        )
    }
}

/// Evaluate the gain condition (30) for `gains` with `alpha` (the best one if `None`);
/// `theta_max` is `||theta||` of `params` (the truth's load weights).
#[pyfunction]
#[pyo3(signature = (params, gains, alpha = None))]
pub fn gain_condition(params: Params, gains: Gains, alpha: Option<f64>) -> PyResult<GainCondition> {
    let model = params.0.validate().map_err(|e| param_error(&e))?;
    Ok(GainCondition(rust_gain_condition(&model, &gains.0, alpha)))
}

/// The Lyapunov function (26) at every sample: `truth` holds arrays `y`, `v`, `z`, `m_a`,
/// `m_b` (the true state, with the true `theta` and `d` from `params`), `estimate` holds
/// `y_hat`, `v_hat`, `z_hat`, `m_hat_a`, `m_hat_b`, `theta_hat_1`, `theta_hat_2`, `d_hat`.
/// `alpha` defaults to the best one of the gain condition. Returns `None` where (26) is
/// undefined (`l_m = 0`).
#[pyfunction]
#[pyo3(signature = (params, gains, truth, estimate, alpha = None))]
pub fn lyapunov<'py>(
    py: Python<'py>,
    params: Params,
    gains: Gains,
    truth: &Bound<'py, PyDict>,
    estimate: &Bound<'py, PyDict>,
    alpha: Option<f64>,
) -> PyResult<Option<Bound<'py, PyArray1<f64>>>> {
    let model = params.0.validate().map_err(|e| param_error(&e))?;
    let alpha = alpha.unwrap_or_else(|| rust_gain_condition(&model, &gains.0, None).best_alpha);
    let w = Weights::new(&model, &Domain::standard(&model), alpha);
    let t = |name| required_column(truth, name, "truth");
    let e = |name| required_column(estimate, name, "estimate");
    let (y, v, z, m_a, m_b) = (t("y")?, t("v")?, t("z")?, t("m_a")?, t("m_b")?);
    let (y_hat, v_hat, z_hat, m_hat_a, m_hat_b) = (e("y_hat")?, e("v_hat")?, e("z_hat")?, e("m_hat_a")?, e("m_hat_b")?);
    let (th1, th2, d_hat) = (e("theta_hat_1")?, e("theta_hat_2")?, e("d_hat")?);
    let n = same_length(&[
        ("y", y.len()),
        ("v", v.len()),
        ("z", z.len()),
        ("m_a", m_a.len()),
        ("m_b", m_b.len()),
        ("y_hat", y_hat.len()),
        ("v_hat", v_hat.len()),
        ("z_hat", z_hat.len()),
        ("m_hat_a", m_hat_a.len()),
        ("m_hat_b", m_hat_b.len()),
        ("theta_hat_1", th1.len()),
        ("theta_hat_2", th2.len()),
        ("d_hat", d_hat.len()),
    ])?;
    let mut out = Vec::with_capacity(n);
    for i in 0..n {
        let x = PlantState { y: y[i], v: v[i], z: z[i], m_a: m_a[i], m_b: m_b[i] };
        let est = ObserverVector {
            y_hat: y_hat[i],
            v_hat: v_hat[i],
            z_hat: z_hat[i],
            m_hat_a: m_hat_a[i],
            m_hat_b: m_hat_b[i],
            theta_hat: [th1[i], th2[i]],
            d_hat: d_hat[i],
            // Proposition 1 is about the paper's observer: the nominal friction and valves.
            f_hat: model.params().f,
            c_scale: [1.0, 1.0],
        };
        match rust_lyapunov(&model, &gains.0, &w, &x, &est) {
            Some(value) => out.push(value),
            None => return Ok(None),
        }
    }
    Ok(Some(PyArray1::from_vec(py, out)))
}

/// `(phi_1, phi_2)` as arrays.
type Basis<'py> = (Bound<'py, PyArray1<f64>>, Bound<'py, PyArray1<f64>>);

/// The load basis `phi(y) = (phi_1, phi_2)` of Appendix A at positions `y` (m), N per unit
/// weight: the load is `phi_1 theta_1 + phi_2 theta_2`.
#[pyfunction]
pub fn load_basis<'py>(py: Python<'py>, params: Params, y: &Bound<'py, PyAny>) -> PyResult<Basis<'py>> {
    let model = params.0.validate().map_err(|e| param_error(&e))?;
    let y = floats("y", y)?;
    let (mut p1, mut p2) = (Vec::with_capacity(y.len()), Vec::with_capacity(y.len()));
    for &yi in &y {
        let phi = model.basis().phi(yi);
        p1.push(phi[0]);
        p2.push(phi[1]);
    }
    Ok((PyArray1::from_vec(py, p1), PyArray1::from_vec(py, p2)))
}
