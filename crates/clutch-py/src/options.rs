//! The robustness options of `Config`: `Friction` (how the LuGre state estimate is
//! driven), `LeastSquares` (the least-squares adaptation), `Law` and `ExtraAdaptation`
//! (further adapted parameters of the gradient laws) and `Leakage`. Each is a newtype over
//! the Rust type, validated at construction (`clutch.ConfigError`).

use clutch_observer::{
    ExtraAdaptation as RustExtra, Friction as RustFriction, FrictionSpeed, Law as RustLaw, Leakage as RustLeakage,
    LeastSquares as RustLs,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::errors::{config_error, config_option_error};
use crate::rebuild::{kwargs, rebuild_methods, Rebuild};

fn friction_default() -> RustFriction<f64> {
    RustFriction::default()
}

/// The default time constant of the filtered speed: that of the default friction speed.
fn speed_tau_default() -> f64 {
    friction_default().speed.tau().copied().unwrap_or(0.005)
}

/// The default dead band: that of the default friction speed.
fn dead_band_default() -> f64 {
    friction_default().speed.dead_band().copied().unwrap_or(0.0)
}

/// How the LuGre state estimate `z_hat` (18c) is driven: `speed` `"measured"` (`|dy/dt|`,
/// the paper), `"estimated"` (`|v_hat|`) or `"filtered"` (low-passed `dy/dt`), less
/// `dead_band` (m/s) for the last two; `drive` `"estimate"` (`v_hat`, the paper),
/// `"filtered"` or `"filtered_at_rest"`; `filter_tau` (s) the low-pass of the filtered
/// choices; `state` `"free"` (the paper) or `"bounded"` (`|z_hat| <= 1`). The defaults are
/// the project's (`Friction.paper()` is the paper's).
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Friction(pub RustFriction<f64>);

impl Rebuild for Friction {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let f = &self.0;
        kwargs!(py, {
            speed: f.speed.name(),
            dead_band: f.speed.dead_band().copied().unwrap_or(dead_band_default()),
            speed_tau: f.speed.tau().copied().unwrap_or(speed_tau_default()),
            drive: f.drive.name(),
            filter_tau: f.filter_tau,
            state: f.state.name(),
        })
    }
}

fn option<T>(argument: &str, value: &str, parsed: Result<T, clutch_observer::ConfigError>) -> PyResult<T> {
    parsed.map_err(|e| config_option_error("unknown_option", argument, format!("{argument} = {value:?}: {e}")))
}

rebuild_methods!(Friction {
    #[new]
    #[pyo3(signature = (*, speed = friction_default().speed.name(), dead_band = dead_band_default(),
        speed_tau = speed_tau_default(), drive = friction_default().drive.name(),
        filter_tau = friction_default().filter_tau, state = friction_default().state.name()), text_signature = "(*, speed='filtered', dead_band=0.01, speed_tau=0.005, drive='filtered_at_rest', filter_tau=0.3, state='bounded')")]
    fn new(speed: &str, dead_band: f64, speed_tau: f64, drive: &str, filter_tau: f64, state: &str) -> PyResult<Self> {
        let f = RustFriction {
            speed: option("speed", speed, FrictionSpeed::from_name(speed, dead_band, speed_tau))?,
            drive: option("drive", drive, drive.parse())?,
            filter_tau,
            state: option("state", state, state.parse())?,
        };
        f.validate().map_err(|e| config_error(&e))?;
        Ok(Self(f))
    }

    /// The paper's (18c): measured speed, driven by `v_hat`, `z_hat` free.
    #[staticmethod]
    fn paper() -> Self {
        Self(RustFriction::paper())
    }

    /// `"measured"`, `"estimated"` or `"filtered"`.
    #[getter] fn speed(&self) -> &'static str { self.0.speed.name() }
    /// Dead band of the estimated or filtered speed, m/s.
    #[getter] fn dead_band(&self) -> f64 { self.0.speed.dead_band().copied().unwrap_or(dead_band_default()) }
    /// Time constant of the filtered speed's low-pass, s.
    #[getter] fn speed_tau(&self) -> f64 { self.0.speed.tau().copied().unwrap_or(speed_tau_default()) }
    /// `"estimate"`, `"filtered"` or `"filtered_at_rest"`.
    #[getter] fn drive(&self) -> &'static str { self.0.drive.name() }
    /// Time constant of the `dy/dt` low-pass, s.
    #[getter] fn filter_tau(&self) -> f64 { self.0.filter_tau }
    /// `"free"` or `"bounded"`.
    #[getter] fn state(&self) -> &'static str { self.0.state.name() }
});

/// The gain and the projection interval `[min, max]` of one further adapted parameter.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Law(pub RustLaw<f64>);

impl Rebuild for Law {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { gain: self.0.gain, min: self.0.min, max: self.0.max })
    }
}

rebuild_methods!(Law {
    #[new]
    #[pyo3(signature = (*, gain, min, max))]
    fn new(gain: f64, min: f64, max: f64) -> PyResult<Self> {
        // The law alone; whether its interval holds the nominal value is checked when the
        // Config that uses it is built.
        let law = RustLaw { gain, min, max };
        law.validate().map_err(|e| config_error(&e))?;
        Ok(Self(law))
    }

    /// Adaptation gain.
    #[getter] fn gain(&self) -> f64 { self.0.gain }
    /// Lower end of the projection interval.
    #[getter] fn min(&self) -> f64 { self.0.min }
    /// Upper end of the projection interval.
    #[getter] fn max(&self) -> f64 { self.0.max }
});

/// Further adapted parameters: the Coulomb level `coulomb` (gain in N/m, interval in N) and
/// the conductance scales `conductances` (gain in 1/m, interval dimensionless); `None`
/// keeps the nominal value. `ExtraAdaptation()` adapts neither (the paper).
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ExtraAdaptation(pub RustExtra<f64>);

impl Rebuild for ExtraAdaptation {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { coulomb: self.0.coulomb.map(Law), conductances: self.0.conductances.map(Law) })
    }
}

rebuild_methods!(ExtraAdaptation {
    #[new]
    #[pyo3(signature = (*, coulomb = None, conductances = None), text_signature = "(*, coulomb=None, conductances=None)")]
    fn new(coulomb: Option<Law>, conductances: Option<Law>) -> Self {
        Self(RustExtra { coulomb: coulomb.map(|l| l.0), conductances: conductances.map(|l| l.0) })
    }

    /// The Coulomb-level law, or `None`.
    #[getter] fn coulomb(&self) -> Option<Law> { self.0.coulomb.map(Law) }
    /// The conductance-scale law, or `None`.
    #[getter] fn conductances(&self) -> Option<Law> { self.0.conductances.map(Law) }
});

/// Leakage rates (1/s) of the adapted parameters toward the nominal model: `theta`, `d`,
/// and `extra` for the further adapted ones. `Leakage()` has none (the paper).
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Leakage(pub RustLeakage<f64>);

impl Rebuild for Leakage {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { theta: self.0.theta, d: self.0.d, extra: self.0.extra })
    }
}

fn leakage_default() -> RustLeakage<f64> {
    RustLeakage::default()
}

rebuild_methods!(Leakage {
    #[new]
    #[pyo3(signature = (*, theta = leakage_default().theta, d = leakage_default().d, extra = leakage_default().extra), text_signature = "(*, theta=0.0, d=0.0, extra=0.0)")]
    fn new(theta: f64, d: f64, extra: f64) -> PyResult<Self> {
        let l = RustLeakage { theta, d, extra };
        l.validate().map_err(|e| config_error(&e))?;
        Ok(Self(l))
    }

    /// Toward the nominal `theta`, 1/s.
    #[getter] fn theta(&self) -> f64 { self.0.theta }
    /// Toward the nominal `D`, 1/s.
    #[getter] fn d(&self) -> f64 { self.0.d }
    /// Toward the nominal further parameters, 1/s.
    #[getter] fn extra(&self) -> f64 { self.0.extra }
});

fn ls_default() -> RustLs<f64> {
    RustLs::default()
}

/// The least-squares adaptation of `theta`, `D` and the Coulomb level `F` from the filtered
/// force balance (the Rust `clutch_observer::regression`): `bandwidth` (Hz) of the
/// regression filter, `memory` (s) of its forgetting, `residual` (N) the standard deviation
/// of what the model does not explain, `prior` the initial standard deviations of
/// `(theta_1, theta_2, D, F)`, `coulomb` whether `F` is estimated, `smoothing` (samples),
/// `speed_noise` (m/s) and `rest_sigmas` the friction state's smoothing and dead band,
/// `sliding_only` and `settle` which samples update the estimates, `f_range` (N) the
/// interval of `F`. The defaults are the project's observer's.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LeastSquares(pub RustLs<f64>);

impl Rebuild for LeastSquares {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let l = &self.0;
        kwargs!(py, {
            bandwidth: l.bandwidth,
            memory: l.memory,
            residual: l.residual,
            prior: (l.prior[0], l.prior[1], l.prior[2], l.prior[3]),
            coulomb: l.coulomb,
            smoothing: l.smoothing,
            speed_noise: l.speed_noise,
            rest_sigmas: l.rest_sigmas,
            sliding_only: l.sliding_only,
            settle: l.settle,
            f_range: (l.f_range[0], l.f_range[1]),
            exhaust_prior: l.exhaust_prior,
        })
    }
}

rebuild_methods!(LeastSquares {
    #[new]
    #[pyo3(signature = (*, bandwidth = ls_default().bandwidth, memory = ls_default().memory,
        residual = ls_default().residual,
        prior = (ls_default().prior[0], ls_default().prior[1], ls_default().prior[2], ls_default().prior[3]),
        coulomb = ls_default().coulomb, smoothing = ls_default().smoothing, speed_noise = ls_default().speed_noise,
        rest_sigmas = ls_default().rest_sigmas, sliding_only = ls_default().sliding_only, settle = ls_default().settle,
        f_range = (ls_default().f_range[0], ls_default().f_range[1]), exhaust_prior = ls_default().exhaust_prior),
        text_signature = "(*, bandwidth=10.0, memory=30.0, residual=20.0, prior=(10.0, 10.0, 5000.0, 300.0), coulomb=True, smoothing=33, speed_noise=0.0005, rest_sigmas=3.0, sliding_only=True, settle=4.0, f_range=(150.0, 600.0), exhaust_prior=0.01)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        bandwidth: f64,
        memory: f64,
        residual: f64,
        prior: (f64, f64, f64, f64),
        coulomb: bool,
        smoothing: u16,
        speed_noise: f64,
        rest_sigmas: f64,
        sliding_only: bool,
        settle: f64,
        f_range: (f64, f64),
        exhaust_prior: f64,
    ) -> PyResult<Self> {
        let l = RustLs {
            bandwidth,
            memory,
            residual,
            prior: [prior.0, prior.1, prior.2, prior.3],
            coulomb,
            smoothing,
            speed_noise,
            rest_sigmas,
            sliding_only,
            settle,
            f_range: [f_range.0, f_range.1],
            exhaust_prior,
        };
        l.validate().map_err(|e| config_error(&e))?;
        Ok(Self(l))
    }

    /// Corner of the regression filter, Hz.
    #[getter] fn bandwidth(&self) -> f64 { self.0.bandwidth }
    /// Memory of the forgetting, s.
    #[getter] fn memory(&self) -> f64 { self.0.memory }
    /// Standard deviation of the regression's residual, N.
    #[getter] fn residual(&self) -> f64 { self.0.residual }
    /// Initial standard deviations of `theta_1`, `theta_2`, `D` (N s/m), `F` (N).
    #[getter] fn prior(&self) -> (f64, f64, f64, f64) { (self.0.prior[0], self.0.prior[1], self.0.prior[2], self.0.prior[3]) }
    /// Whether the Coulomb level is estimated.
    #[getter] fn coulomb(&self) -> bool { self.0.coulomb }
    /// Largest half-width of the friction state's centred difference, samples.
    #[getter] fn smoothing(&self) -> u16 { self.0.smoothing }
    /// The noise the smoothed velocity may keep, m/s.
    #[getter] fn speed_noise(&self) -> f64 { self.0.speed_noise }
    /// Dead band of the friction state, in standard deviations of the speed's noise.
    #[getter] fn rest_sigmas(&self) -> f64 { self.0.rest_sigmas }
    /// Whether the estimates move only while the piston slides.
    #[getter] fn sliding_only(&self) -> bool { self.0.sliding_only }
    /// How long the piston must have slid, in time constants of one filter stage.
    #[getter] fn settle(&self) -> f64 { self.0.settle }
    /// Interval of `F_hat`, N.
    #[getter] fn f_range(&self) -> (f64, f64) { (self.0.f_range[0], self.0.f_range[1]) }
    /// Initial standard deviation of the exhaust conductance's relative error (0: the
    /// nominal exhaust conductance is kept).
    #[getter] fn exhaust_prior(&self) -> f64 { self.0.exhaust_prior }
});
