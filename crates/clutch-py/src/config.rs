//! `Config`, the observer configuration, and the small classes it is made of:
//! `TravelGating`, `GammaSchedule`, `ProjectionBox`, `InputPolicy`. Each is a newtype over
//! the Rust type and is validated at construction (`clutch.ConfigError`).

use clutch_lab::observers::ObserverSpec;
use clutch_lab::ukf::{UkfConfig, UkfParams};
use clutch_observer::gating::{DEFAULT_MIN_TRAVEL, DEFAULT_TRAVEL_WINDOW};
use clutch_observer::projection::{DEFAULT_D_MAX, DEFAULT_D_MIN, DEFAULT_THETA_MAX, DEFAULT_THETA_MIN};
use clutch_observer::{
    Adaptation, Config as RustConfig, ConfigError, Discretisation, GammaSchedule as RustSchedule, Gating,
    InputPolicy as RustPolicy, Order, Projection, ValidConfig, ValveTiming,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::Numbers;
use crate::errors::{config_error, config_option_error};
use crate::options::{ExtraAdaptation, Friction, Leakage, LeastSquares};
use crate::params::{Gains, Params};
use crate::rebuild::{kwargs, rebuild_methods, Rebuild};

fn base() -> RustConfig<f64> {
    RustConfig::default()
}

/// A part's own validation, as a Python exception.
fn check(result: Result<(), ConfigError>) -> PyResult<()> {
    result.map_err(|e| config_error(&e))
}

/// Adaptation on while the measured position travels: the half-window means of the last
/// `window` samples differ by at least `min_travel` (m). The default gating.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TravelGating {
    window: u16,
    min_travel: f64,
}

impl Rebuild for TravelGating {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { window: self.window, min_travel: self.min_travel })
    }
}

rebuild_methods!(TravelGating {
    #[new]
    #[pyo3(signature = (*, window = DEFAULT_TRAVEL_WINDOW, min_travel = DEFAULT_MIN_TRAVEL), text_signature = "(*, window=60, min_travel=5e-05)")]
    fn new(window: u16, min_travel: f64) -> PyResult<Self> {
        check(Gating::Travel { window, min_travel }.validate())?;
        Ok(Self { window, min_travel })
    }

    /// Window length, samples (even, 2 to 64).
    #[getter] fn window(&self) -> u16 { self.window }
    /// Travel threshold between the half-window means, m.
    #[getter] fn min_travel(&self) -> f64 { self.min_travel }
});

/// Gamma multiplied by `factor` while the position lies in `[lo, hi]` (m); the paper's
/// schedule is x30 in 3-6 mm.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GammaSchedule(pub RustSchedule<f64>);

fn schedule_default() -> RustSchedule<f64> {
    RustSchedule::default()
}

impl Rebuild for GammaSchedule {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { lo: self.0.lo, hi: self.0.hi, factor: self.0.factor })
    }
}

rebuild_methods!(GammaSchedule {
    #[new]
    #[pyo3(signature = (*, lo = schedule_default().lo, hi = schedule_default().hi, factor = schedule_default().factor), text_signature = "(*, lo=0.003, hi=0.006, factor=30.0)")]
    fn new(lo: f64, hi: f64, factor: f64) -> PyResult<Self> {
        let s = RustSchedule { lo, hi, factor };
        check(s.validate())?;
        Ok(Self(s))
    }

    /// Lower end of the region, m.
    #[getter] fn lo(&self) -> f64 { self.0.lo }
    /// Upper end of the region, m.
    #[getter] fn hi(&self) -> f64 { self.0.hi }
    /// Gain factor inside the region.
    #[getter] fn factor(&self) -> f64 { self.0.factor }
});

/// Projection of `theta_hat` into `[theta_min, theta_max]` and of `D_hat` into
/// `[d_min, d_max]` (N s/m) after every adaptation sub-step.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProjectionBox {
    theta_min: (f64, f64),
    theta_max: (f64, f64),
    d_min: f64,
    d_max: f64,
}

impl ProjectionBox {
    fn rust(&self) -> Projection<f64> {
        Projection::Box {
            theta_min: [self.theta_min.0, self.theta_min.1],
            theta_max: [self.theta_max.0, self.theta_max.1],
            d_min: self.d_min,
            d_max: self.d_max,
        }
    }

    fn from_rust(p: Projection<f64>) -> Option<Self> {
        match p {
            Projection::Box { theta_min, theta_max, d_min, d_max } => Some(Self {
                theta_min: (theta_min[0], theta_min[1]),
                theta_max: (theta_max[0], theta_max[1]),
                d_min,
                d_max,
            }),
            _ => None,
        }
    }
}

impl Rebuild for ProjectionBox {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        kwargs!(py, { theta_min: self.theta_min, theta_max: self.theta_max, d_min: self.d_min, d_max: self.d_max })
    }
}

rebuild_methods!(ProjectionBox {
    #[new]
    #[pyo3(signature = (*, theta_min = Numbers::of(DEFAULT_THETA_MIN),
        theta_max = Numbers::of(DEFAULT_THETA_MAX), d_min = DEFAULT_D_MIN, d_max = DEFAULT_D_MAX), text_signature = "(*, theta_min=(0.01, 0.01), theta_max=(100.0, 100.0), d_min=1.0, d_max=100000.0)")]
    fn new(theta_min: Numbers<2>, theta_max: Numbers<2>, d_min: f64, d_max: f64) -> PyResult<Self> {
        let pair = |n: Numbers<2>| (n.0[0], n.0[1]);
        let b = Self { theta_min: pair(theta_min), theta_max: pair(theta_max), d_min, d_max };
        check(b.rust().validate())?;
        Ok(b)
    }

    /// Lower bounds of `theta_hat`.
    #[getter] fn theta_min(&self) -> (f64, f64) { self.theta_min }
    /// Upper bounds of `theta_hat`.
    #[getter] fn theta_max(&self) -> (f64, f64) { self.theta_max }
    /// Lower bound of `D_hat`, N s/m.
    #[getter] fn d_min(&self) -> f64 { self.d_min }
    /// Upper bound of `D_hat`, N s/m.
    #[getter] fn d_max(&self) -> f64 { self.d_max }
});

/// What the observer does with samples it cannot trust: positions outside the stroke by
/// more than `margin` (m) or `max_jump` (m) from the prediction are rejected; after
/// `stale_after` misses the estimate is stale; adaptation is held for `settle` samples
/// after re-anchoring.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct InputPolicy(pub RustPolicy<f64>);

fn policy_default() -> RustPolicy<f64> {
    RustPolicy::default()
}

impl Rebuild for InputPolicy {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let p = &self.0;
        kwargs!(py, { margin: p.margin, max_jump: p.max_jump, stale_after: p.stale_after, settle: p.settle })
    }
}

rebuild_methods!(InputPolicy {
    #[new]
    #[pyo3(signature = (*, margin = policy_default().margin, max_jump = policy_default().max_jump,
        stale_after = policy_default().stale_after, settle = policy_default().settle), text_signature = "(*, margin=0.001, max_jump=0.001, stale_after=20, settle=200)")]
    fn new(margin: f64, max_jump: f64, stale_after: u32, settle: u32) -> PyResult<Self> {
        let p = RustPolicy { margin, max_jump, stale_after, settle };
        check(p.validate())?;
        Ok(Self(p))
    }

    /// Tolerance outside the stroke `[0, y_max]`, m.
    #[getter] fn margin(&self) -> f64 { self.0.margin }
    /// Largest plausible change of position per sample beyond the prediction, m.
    #[getter] fn max_jump(&self) -> f64 { self.0.max_jump }
    /// Consecutive misses after which the estimate is stale.
    #[getter] fn stale_after(&self) -> u32 { self.0.stale_after }
    /// Samples after a re-anchoring during which adaptation stays held.
    #[getter] fn settle(&self) -> u32 { self.0.settle }
});

/// The `gating` argument: `"always"`, `"never"` or a `TravelGating`.
#[derive(Debug, Clone, FromPyObject, IntoPyObject)]
pub enum GatingArg {
    /// `"always"` or `"never"` (or `"travel"`, the default travel rule).
    Name(String),
    /// The travel rule with its settings.
    Travel(TravelGating),
}

/// A choice by name (`order`, `discretisation`, `gating`), as the Rust names parse it; the
/// message names the argument and the value given.
fn by_name<T>(argument: &str, value: &str, parsed: Result<T, ConfigError>) -> PyResult<T> {
    parsed.map_err(|e| config_option_error("unknown_option", argument, format!("{argument} = {value:?}: {e}")))
}

fn gating_rust(g: &GatingArg) -> PyResult<Gating<f64>> {
    match g {
        GatingArg::Name(s) => by_name("gating", s, s.parse()),
        GatingArg::Travel(t) => Ok(Gating::Travel { window: t.window, min_travel: t.min_travel }),
    }
}

/// The `adaptation` argument: `"gradient"` (the paper's laws) or a `LeastSquares`.
#[derive(Debug, Clone, FromPyObject, IntoPyObject)]
pub enum AdaptationArg {
    /// `"gradient"`, or `"least_squares"` with its default settings.
    Name(String),
    /// The least squares with their settings.
    LeastSquares(LeastSquares),
}

fn adaptation_rust(a: &AdaptationArg) -> PyResult<Adaptation<f64>> {
    match a {
        AdaptationArg::Name(s) => match s.as_str() {
            "gradient" => Ok(Adaptation::Gradient),
            "least_squares" => Ok(Adaptation::LeastSquares(clutch_observer::LeastSquares::default())),
            other => Err(config_option_error(
                "unknown_option",
                "adaptation",
                format!("adaptation = {other:?}: expected \"gradient\", \"least_squares\" or a LeastSquares"),
            )),
        },
        AdaptationArg::LeastSquares(l) => Ok(Adaptation::LeastSquares(l.0)),
    }
}

fn adaptation_py(a: Adaptation<f64>) -> AdaptationArg {
    match a {
        Adaptation::Gradient => AdaptationArg::Name("gradient".into()),
        Adaptation::LeastSquares(l) => AdaptationArg::LeastSquares(LeastSquares(l)),
    }
}

/// The valve timing from its name and period: `"mean_value"` or `"pulsed"`.
fn timing_rust(name: &str, period: u16) -> PyResult<ValveTiming> {
    match name {
        "mean_value" => Ok(ValveTiming::MeanValue),
        "pulsed" => Ok(ValveTiming::Pulsed { period }),
        other => Err(config_option_error(
            "unknown_option",
            "valve_timing",
            format!("valve_timing = {other:?}: expected \"mean_value\" or \"pulsed\""),
        )),
    }
}

/// The PWM period of a valve timing, samples (the default's where mean-value).
fn timing_period(t: ValveTiming) -> u16 {
    match t {
        ValveTiming::Pulsed { period } => period,
        ValveTiming::MeanValue => clutch_observer::config::DEFAULT_PWM_PERIOD,
    }
}

fn gating_py(g: Gating<f64>) -> GatingArg {
    match g {
        Gating::Travel { window, min_travel } => GatingArg::Travel(TravelGating { window, min_travel }),
        other => GatingArg::Name(other.name().into()),
    }
}

/// Everything the observer needs besides the samples: model parameters, gains, order,
/// discretisation, gating, Gamma schedule, projection, bad-input policy, sampling period
/// and initial estimates. Defaults: the paper's first initial condition,
/// `theta0 = (10, 10)`, `d0 = 50`.
///
/// The defaults are the project's observer (`Config.paper()` is the paper's): see the
/// Rust `clutch_observer::Config::default`. `order` is `"full"` or `"reduced"`; `discretisation` is `"interval"` (default) or
/// `"paper_impulse"` (the literal Appendix B reading), with `substeps` Euler sub-steps per
/// sample (5 by default, the paper's 10 in `Config.paper()`); `gating` is `"always"`,
/// `"never"` or a `TravelGating`; `schedule` and
/// `projection` may be `None`.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config(pub ValidConfig<f64>);

impl Config {
    /// The configuration.
    pub fn rust(&self) -> &RustConfig<f64> {
        self.0.config()
    }

    /// Wrap a Rust configuration, validating it.
    ///
    /// # Errors
    /// `clutch.ConfigError` or `clutch.ParamError`.
    pub fn from_rust(cfg: RustConfig<f64>) -> PyResult<Self> {
        cfg.validate().map(Self).map_err(|e| config_error(&e))
    }
}

impl Rebuild for Config {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let c = self.rust();
        kwargs!(py, {
            params: Params(c.params),
            gains: Gains(c.gains),
            order: c.order.name(),
            valve_timing: c.valve_timing.name(),
            pwm_period: timing_period(c.valve_timing),
            adaptation: adaptation_py(c.adaptation),
            discretisation: c.discretisation.name(),
            substeps: c.discretisation.substeps(),
            gating: gating_py(c.gating),
            schedule: c.schedule.map(GammaSchedule),
            projection: ProjectionBox::from_rust(c.projection),
            input: InputPolicy(c.input),
            friction: Friction(c.friction),
            extra_adaptation: ExtraAdaptation(c.extra_adaptation),
            leakage: Leakage(c.leakage),
            dead_zone: c.dead_zone,
            end_stops: c.end_stops,
            sample_period: c.sample_period,
            theta0: (c.theta0[0], c.theta0[1]),
            d0: c.d0,
        })
    }
}

rebuild_methods!(Config {
    #[new]
    #[pyo3(signature = (*, params = Params(base().params), gains = Gains(base().gains), order = base().order.name(),
        valve_timing = base().valve_timing.name(), pwm_period = timing_period(base().valve_timing),
        adaptation = adaptation_py(base().adaptation), discretisation = base().discretisation.name(), substeps = base().discretisation.substeps(),
        gating = gating_py(base().gating), schedule = base().schedule.map(GammaSchedule),
        projection = ProjectionBox::from_rust(base().projection), input = InputPolicy(base().input),
        friction = Friction(base().friction), extra_adaptation = ExtraAdaptation(base().extra_adaptation),
        leakage = Leakage(base().leakage), dead_zone = base().dead_zone, end_stops = base().end_stops,
        sample_period = base().sample_period, theta0 = Numbers::of(base().theta0), d0 = base().d0), text_signature = "(*, params=..., gains=..., order='full', valve_timing='pulsed', pwm_period=10, adaptation=..., discretisation='interval', substeps=5, gating='always', schedule=None, projection=..., input=..., friction=..., extra_adaptation=..., leakage=..., dead_zone=0.0, end_stops=5e-05, sample_period=0.001, theta0=(10.0, 10.0), d0=50.0)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        params: Params,
        gains: Gains,
        order: &str,
        valve_timing: &str,
        pwm_period: u16,
        adaptation: AdaptationArg,
        discretisation: &str,
        substeps: u16,
        gating: GatingArg,
        schedule: Option<GammaSchedule>,
        projection: Option<ProjectionBox>,
        input: InputPolicy,
        friction: Friction,
        extra_adaptation: ExtraAdaptation,
        leakage: Leakage,
        dead_zone: f64,
        end_stops: Option<f64>,
        sample_period: f64,
        theta0: Numbers<2>,
        d0: f64,
    ) -> PyResult<Self> {
        let order: Order = by_name("order", order, order.parse())?;
        let discretisation = by_name("discretisation", discretisation, Discretisation::from_name(discretisation, substeps))?;
        Self::from_rust(RustConfig {
            params: params.0,
            gains: gains.0,
            order,
            valve_timing: timing_rust(valve_timing, pwm_period)?,
            adaptation: adaptation_rust(&adaptation)?,
            discretisation,
            gating: gating_rust(&gating)?,
            schedule: schedule.map(|s| s.0),
            projection: projection.map_or(Projection::None, |b| b.rust()),
            input: input.0,
            friction: friction.0,
            extra_adaptation: extra_adaptation.0,
            leakage: leakage.0,
            dead_zone,
            end_stops,
            sample_period,
            theta0: theta0.0,
            d0,
        })
    }

    /// The paper's observer exactly: Table IV gains and the settings of its Section IV
    /// (`clutch_observer::Config::paper`), beside any improved default.
    #[staticmethod]
    fn paper() -> PyResult<Self> {
        Self::from_rust(RustConfig::<f64>::paper())
    }

    /// This configuration as JSON text, every field spelt as the `clutch` program's
    /// `--config` files spell it (`Config.from_json` and `clutch replay --config` read it
    /// back to the same configuration).
    #[allow(clippy::wrong_self_convention)] // a Python method: `self` by reference
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string_pretty(self.rust()).map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))
    }

    /// A configuration from JSON text in the form of `to_json` and of the `clutch` program's
    /// `--config` files. Without `over` every field is needed; with it (for example
    /// `over=Config()`, as the program reads a file of one configuration) the fields given
    /// replace those of `over` (what `clutch calibrate --out` writes: the calibrated
    /// `params`, `theta0` and `d0`). An unknown or repeated key at any level, or a value that
    /// does not validate, raises `clutch.ConfigError`.
    #[staticmethod]
    #[pyo3(signature = (text, over = None))]
    fn from_json(py: Python<'_>, text: &str, over: Option<Config>) -> PyResult<Self> {
        warn_old_spellings(py, text)?;
        let config = match over {
            None => clutch_lab::metadata::config_from_json(text),
            Some(base) => clutch_lab::observers::config_over(base.rust(), text),
        }
        .map_err(|e| crate::errors::config_text_error(format!("Config.from_json: {e}")))?;
        Self::from_rust(config)
    }

    /// This configuration as a `dict` of plain values (`json.loads(self.to_json())`).
    #[allow(clippy::wrong_self_convention)] // a Python method: `self` by reference
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        py.import("json")?.call_method1("loads", (self.to_json()?,))
    }

    /// A configuration from a `dict` in the form of `to_dict`.
    #[staticmethod]
    fn from_dict(py: Python<'_>, d: &Bound<'_, PyAny>) -> PyResult<Self> {
        let text: String = py.import("json")?.call_method1("dumps", (d,))?.extract()?;
        Self::from_json(py, &text, None)
    }

    /// Nominal physical parameters: the observer's model (its `theta` and `d` only by the
    /// leakage of the gradient laws).
    #[getter] fn params(&self) -> Params { Params(self.rust().params) }
    /// Injection and adaptation gains.
    #[getter] fn gains(&self) -> Gains { Gains(self.rust().gains) }
    /// `"full"` or `"reduced"`.
    #[getter] fn order(&self) -> &'static str { self.rust().order.name() }
    /// `"mean_value"` or `"pulsed"`: how the valve flows are spread over a PWM period.
    #[getter] fn valve_timing(&self) -> &'static str { self.rust().valve_timing.name() }
    /// The PWM period of the pulsed valve timing, samples.
    #[getter] fn pwm_period(&self) -> u16 { timing_period(self.rust().valve_timing) }
    /// `"gradient"` or the `LeastSquares` settings.
    #[getter] fn adaptation(&self) -> AdaptationArg { adaptation_py(self.rust().adaptation) }
    /// `"interval"` or `"paper_impulse"`.
    #[getter] fn discretisation(&self) -> &'static str { self.rust().discretisation.name() }
    /// Euler sub-steps per sample.
    #[getter] fn substeps(&self) -> u16 { self.rust().discretisation.substeps() }
    /// `"always"`, `"never"` or a `TravelGating`.
    #[getter] fn gating(&self) -> GatingArg { gating_py(self.rust().gating) }
    /// The Gamma schedule, or `None` for a constant Gamma.
    #[getter] fn schedule(&self) -> Option<GammaSchedule> { self.rust().schedule.map(GammaSchedule) }
    /// The projection box, or `None`.
    #[getter] fn projection(&self) -> Option<ProjectionBox> { ProjectionBox::from_rust(self.rust().projection) }
    /// The bad-input policy.
    #[getter] fn input(&self) -> InputPolicy { InputPolicy(self.rust().input) }
    /// How the LuGre state estimate is driven.
    #[getter] fn friction(&self) -> Friction { Friction(self.rust().friction) }
    /// Further adapted parameters.
    #[getter] fn extra_adaptation(&self) -> ExtraAdaptation { ExtraAdaptation(self.rust().extra_adaptation) }
    /// Leakage toward the nominal model.
    #[getter] fn leakage(&self) -> Leakage { Leakage(self.rust().leakage) }
    /// Dead zone on the error the adaptation laws see, m/s (0: none).
    #[getter] fn dead_zone(&self) -> f64 { self.rust().dead_zone }
    /// Tolerance of the stroke's end stops in the observer's model, m (`None`: no stops,
    /// the paper's model).
    #[getter] fn end_stops(&self) -> Option<f64> { self.rust().end_stops }
    /// Sampling period `Ts`, s.
    #[getter] fn sample_period(&self) -> f64 { self.rust().sample_period }
    /// Initial `theta_hat`.
    #[getter] fn theta0(&self) -> (f64, f64) { (self.rust().theta0[0], self.rust().theta0[1]) }
    /// Initial `D_hat`, N s/m.
    #[getter] fn d0(&self) -> f64 { self.rust().d0 }
});

fn ukf_default() -> UkfConfig {
    UkfConfig::default()
}

/// The joint unscented Kalman filter peer (the Rust `clutch_lab::ukf`): the plant state and
/// `ln theta`, `ln D` (with `coulomb` also `ln F`, with `conductances` the two valve scales)
/// as random walks, on the nominal model and initial values of `config`. `alpha` spreads
/// the sigma points; `measurement` (m) is the position noise; the `q_*` are the process
/// noise intensities per sqrt(s) (position m, velocity m/s, friction state, masses relative
/// to ambient, the logarithms of the load and damping, of `F`, the scales), the `p0_*` the
/// initial standard deviations. Used where a `Config` is: `[("ukf", clutch.Ukf())]`.
#[pyclass(module = "clutch", frozen, eq, from_py_object)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ukf {
    config: Config,
    noise: UkfConfig,
}

impl Ukf {
    /// The base configuration and the noise model.
    pub fn parts(&self) -> (&Config, &UkfConfig) {
        (&self.config, &self.noise)
    }
}

impl Rebuild for Ukf {
    fn kwargs<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let u = &self.noise;
        kwargs!(py, {
            config: self.config,
            coulomb: u.estimate.coulomb,
            conductances: u.estimate.conductances,
            alpha: u.alpha,
            measurement: u.measurement,
            q_position: u.q_position,
            q_velocity: u.q_velocity,
            q_friction: u.q_friction,
            q_mass: u.q_mass,
            q_load: u.q_load,
            q_coulomb: u.q_coulomb,
            q_conductances: u.q_conductances,
            p0_theta: u.p0_theta,
            p0_damping: u.p0_damping,
            p0_coulomb: u.p0_coulomb,
            p0_conductances: u.p0_conductances,
        })
    }
}

rebuild_methods!(Ukf {
    #[new]
    #[pyo3(signature = (*, config = None, coulomb = ukf_default().estimate.coulomb,
        conductances = ukf_default().estimate.conductances, alpha = ukf_default().alpha,
        measurement = ukf_default().measurement, q_position = ukf_default().q_position,
        q_velocity = ukf_default().q_velocity, q_friction = ukf_default().q_friction, q_mass = ukf_default().q_mass,
        q_load = ukf_default().q_load, q_coulomb = ukf_default().q_coulomb,
        q_conductances = ukf_default().q_conductances, p0_theta = ukf_default().p0_theta,
        p0_damping = ukf_default().p0_damping, p0_coulomb = ukf_default().p0_coulomb,
        p0_conductances = ukf_default().p0_conductances), text_signature = "(*, config=None, coulomb=False, conductances=False, alpha=0.3, measurement=2.47e-05, q_position=..., q_velocity=0.03, q_friction=..., q_mass=0.003, q_load=0.01, q_coulomb=..., q_conductances=..., p0_theta=..., p0_damping=..., p0_coulomb=..., p0_conductances=...)")]
    #[allow(clippy::too_many_arguments)]
    fn new(
        config: Option<Config>,
        coulomb: bool,
        conductances: bool,
        alpha: f64,
        measurement: f64,
        q_position: f64,
        q_velocity: f64,
        q_friction: f64,
        q_mass: f64,
        q_load: f64,
        q_coulomb: f64,
        q_conductances: f64,
        p0_theta: f64,
        p0_damping: f64,
        p0_coulomb: f64,
        p0_conductances: f64,
    ) -> PyResult<Self> {
        let config = match config {
            Some(c) => c,
            None => Config::from_rust(RustConfig::default())?,
        };
        let noise = UkfConfig {
            estimate: UkfParams { coulomb, conductances },
            alpha,
            measurement,
            q_position,
            q_velocity,
            q_friction,
            q_mass,
            q_load,
            q_coulomb,
            q_conductances,
            p0_theta,
            p0_damping,
            p0_coulomb,
            p0_conductances,
        };
        noise.validate().map_err(|e| config_error(&e))?;
        Ok(Self { config, noise })
    }

    /// The nominal model, sample period, input policy and initial values.
    #[getter] fn config(&self) -> Config { self.config }
    /// Whether `F` is estimated too.
    #[getter] fn coulomb(&self) -> bool { self.noise.estimate.coulomb }
    /// Whether the conductance scales are estimated too.
    #[getter] fn conductances(&self) -> bool { self.noise.estimate.conductances }
    /// Spread of the sigma points.
    #[getter] fn alpha(&self) -> f64 { self.noise.alpha }
    /// Position measurement noise, m.
    #[getter] fn measurement(&self) -> f64 { self.noise.measurement }
    /// Process noise of the velocity, m/s per sqrt(s).
    #[getter] fn q_velocity(&self) -> f64 { self.noise.q_velocity }
    /// Process noise of the chamber masses, relative, per sqrt(s).
    #[getter] fn q_mass(&self) -> f64 { self.noise.q_mass }
    /// Random walk of `ln theta` and `ln D`, per sqrt(s).
    #[getter] fn q_load(&self) -> f64 { self.noise.q_load }
});

/// One observer as Python passes it: a `Config` (the adaptive observer) or a `Ukf`.
#[derive(Debug, Clone, FromPyObject, IntoPyObject)]
pub enum EstimatorArg {
    /// The adaptive observer.
    Observer(Config),
    /// The unscented Kalman filter peer.
    Ukf(Ukf),
}

/// Observers as Python passes them, `(name, Config or Ukf)` pairs, as the library's
/// `ObserverSpec`s.
#[derive(Debug, Clone, FromPyObject)]
pub struct Observers(Vec<(String, EstimatorArg)>);

impl Observers {
    /// No observer.
    pub fn none() -> Self {
        Self(Vec::new())
    }

    /// The observers, in the order given.
    pub fn specs(self) -> Vec<ObserverSpec> {
        self.0
            .into_iter()
            .map(|(name, e)| match e {
                EstimatorArg::Observer(c) => ObserverSpec::new(name, *c.rust()),
                EstimatorArg::Ukf(u) => ObserverSpec::ukf(name, *u.config.rust(), u.noise),
            })
            .collect()
    }
}

/// A `DeprecationWarning` for each enum choice of `text` spelt as before snake_case
/// (`"Reduced"`, `{"LeastSquares": ..}`): read as the new spelling.
fn warn_old_spellings(py: Python<'_>, text: &str) -> PyResult<()> {
    let category = py.get_type::<pyo3::exceptions::PyDeprecationWarning>();
    for (old, new) in clutch_lab::observers::old_spellings(text) {
        let message = std::ffi::CString::new(format!("{old:?} is the old spelling of {new:?}: read as {new:?}"))
            .map_err(|e| pyo3::exceptions::PyValueError::new_err(e.to_string()))?;
        PyErr::warn(py, &category, &message, 1)?;
    }
    Ok(())
}

/// The observers of a `clutch --config` file (JSON text or a path to it), as
/// `(name, Config or Ukf)` pairs: `{"observers": [{"name": .., "base": "paper", "config":
/// {..}}, ..]}`, each entry's fields over its base, as the program reads them (the files of
/// docs/studies, for one). Entries given part of the truth (`"truth"`, error budgets of
/// simulated studies) raise `clutch.ConfigError`, as does a file of one configuration for
/// every observer (read it with `Config.from_json`).
#[pyfunction]
pub fn load_observers(source: &Bound<'_, PyAny>) -> PyResult<Vec<(String, EstimatorArg)>> {
    let text: String = if let Ok(text) = source.extract::<String>() {
        if text.trim_start().starts_with('{') {
            text
        } else {
            std::fs::read_to_string(&text)
                .map_err(|e| pyo3::exceptions::PyOSError::new_err((e.raw_os_error(), e.to_string(), text.clone())))?
        }
    } else {
        let path: std::path::PathBuf = source.extract()?;
        std::fs::read_to_string(&path).map_err(|e| {
            pyo3::exceptions::PyOSError::new_err((e.raw_os_error(), e.to_string(), path.display().to_string()))
        })?
    };
    warn_old_spellings(source.py(), &text)?;
    let file = clutch_lab::observers::ConfigFile::from_json(&text).map_err(crate::errors::config_text_error)?;
    let specs = match file {
        clutch_lab::observers::ConfigFile::Named(specs) => specs,
        clutch_lab::observers::ConfigFile::One { .. } => {
            return Err(crate::errors::config_text_error(
                "this is one configuration for every observer, not a list of named observers: read it with Config.from_json".to_owned(),
            ));
        }
    };
    if let Some(s) = specs.iter().find(|s| s.oracle.any()) {
        return Err(crate::errors::config_text_error(format!(
            "observer {:?} is given part of the truth (\"truth\"), which only a simulated study of the program can give",
            s.name
        )));
    }
    if let Some(s) = specs.iter().find(|s| s.calibrated.is_some()) {
        return Err(crate::errors::config_text_error(format!(
            "observer {:?} is calibrated per run (\"calibrated\"), which only a simulated study of the program does: \
             in Python, calibrate with clutch.calibrate and use its config()",
            s.name
        )));
    }
    clutch_lab::observers::validate(&specs).map_err(|e| crate::errors::config_text_error(e.to_string()))?;
    observer_pairs(specs)
}

/// The library's observers as `(name, Config or Ukf)` pairs.
///
/// # Errors
/// A configuration that does not validate (the library's sets all do).
pub fn observer_pairs(specs: Vec<ObserverSpec>) -> PyResult<Vec<(String, EstimatorArg)>> {
    specs
        .into_iter()
        .map(|s| {
            let config = Config::from_rust(s.config)?;
            Ok((
                s.name,
                match s.ukf {
                    None => EstimatorArg::Observer(config),
                    Some(noise) => EstimatorArg::Ukf(Ukf { config, noise }),
                },
            ))
        })
        .collect()
}
