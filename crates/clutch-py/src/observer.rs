//! The observer from Python: `run_observer` (a whole run, the GIL released), the stepping
//! `Observer`, its `Estimate` and its `ObserverState` snapshot.

use std::time::Instant;

use clutch_model::Duties;
use clutch_observer::{
    Config as RustConfig, Estimate as RustEstimate, Observer as RustObserver, ObserverState as RustState, Sample,
    ESTIMATE_FIELDS, ESTIMATE_FIELD_COUNT,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{floats, same_length, Columns};
use crate::config::Config;
use crate::errors::{config_error, config_option_error};

/// Status labels in the order of their codes (`Estimates.status` holds the code): the
/// observer crate's list.
pub const STATUS_LABELS: [&str; 9] = clutch_observer::Status::LABELS;

/// Code of a status label that is not one of [`STATUS_LABELS`] (from another writer).
pub const STATUS_OTHER: u8 = 255;

/// The code of a label.
pub fn status_code(label: &str) -> u8 {
    STATUS_LABELS.iter().position(|l| *l == label).and_then(|i| u8::try_from(i).ok()).unwrap_or(STATUS_OTHER)
}

/// The label of a code (`"other"` for an unknown one).
pub fn status_label(code: u8) -> &'static str {
    STATUS_LABELS.get(usize::from(code)).copied().unwrap_or("other")
}

/// Every field of a run of estimates, one vector each: the scalar fields in the order of
/// `clutch_observer::ESTIMATE_FIELDS`, then `adapting` and the status codes.
#[derive(Debug)]
pub struct EstimateColumns {
    scalars: [Vec<f64>; ESTIMATE_FIELD_COUNT],
    adapting: Vec<bool>,
    status: Vec<u8>,
}

impl EstimateColumns {
    pub fn with_capacity(n: usize) -> Self {
        Self {
            scalars: core::array::from_fn(|_| Vec::with_capacity(n)),
            adapting: Vec::with_capacity(n),
            status: Vec::with_capacity(n),
        }
    }

    pub fn push(&mut self, e: &RustEstimate<f64>) {
        for (column, value) in self.scalars.iter_mut().zip(e.values()) {
            column.push(value);
        }
        self.adapting.push(e.adapting);
        self.status.push(status_code(e.status.label()));
    }

    /// The columns as a `dict` of numpy arrays (no copy).
    pub fn into_dict(self, py: Python<'_>) -> PyResult<Bound<'_, PyDict>> {
        let mut cols = Columns::new(py);
        for (field, column) in ESTIMATE_FIELDS.iter().zip(self.scalars) {
            cols = cols.f64(field.name, column)?;
        }
        Ok(cols.bool("adapting", self.adapting)?.u8("status", self.status)?.finish())
    }
}

fn sample(position: f64, supp: f64, ex: f64) -> Sample<f64> {
    Sample { position, duties: Duties { supp, ex } }
}

/// The three input columns, checked.
fn inputs(
    position: &Bound<'_, PyAny>,
    u_supp: &Bound<'_, PyAny>,
    u_ex: &Bound<'_, PyAny>,
) -> PyResult<(Vec<f64>, Vec<f64>, Vec<f64>)> {
    let (y, s, e) = (floats("position", position)?, floats("u_supp", u_supp)?, floats("u_ex", u_ex)?);
    same_length(&[("position", y.len()), ("u_supp", s.len()), ("u_ex", e.len())])?;
    Ok((y, s, e))
}

/// Start from sample 0 and update with every later one: the Rust loop of a batch run.
fn batch(
    config: &Config,
    y: &[f64],
    s: &[f64],
    e: &[f64],
    mut each: impl FnMut(&RustEstimate<f64>),
) -> Result<(), clutch_observer::ConfigError> {
    let mut samples = y.iter().zip(s).zip(e).map(|((&y, &s), &e)| sample(y, s, e));
    let Some(first) = samples.next() else { return Ok(()) };
    let mut obs = RustObserver::from_valid(config.0, first)?;
    each(&obs.estimate());
    for smp in samples {
        each(&obs.update(&smp));
    }
    Ok(())
}

/// Run the observer over whole arrays in one call, the GIL released.
///
/// Sample 0 starts the observer (its estimate is the initial one); every later sample goes
/// through `update`. Returns a `dict` of arrays of the same length as the input: float64
/// `y_hat`, `v_hat`, `z_hat`, `m_hat_a`, `m_hat_b`, `p_hat_a`, `p_hat_b`, `theta_hat_1`,
/// `theta_hat_2`, `d_hat`, bool `adapting` and uint8 `status` (codes into
/// `STATUS_LABELS`).
#[pyfunction]
pub fn run_observer<'py>(
    py: Python<'py>,
    config: Config,
    position: &Bound<'py, PyAny>,
    u_supp: &Bound<'py, PyAny>,
    u_ex: &Bound<'py, PyAny>,
) -> PyResult<Bound<'py, PyDict>> {
    let (y, s, e) = inputs(position, u_supp, u_ex)?;
    let cols = py
        .detach(|| {
            let mut cols = EstimateColumns::with_capacity(y.len());
            batch(&config, &y, &s, &e, |est| cols.push(est)).map(|()| cols)
        })
        .map_err(|e| config_error(&e))?;
    cols.into_dict(py)
}

/// Seconds the Rust loop of `run_observer` takes on these arrays, estimates collected into
/// a `Vec` as a Rust caller would, without any Python conversion: the best of `repeat`
/// runs. For `scripts/bench_python.py`.
#[pyfunction]
#[pyo3(signature = (config, position, u_supp, u_ex, repeat = 3))]
pub fn time_observer(
    py: Python<'_>,
    config: Config,
    position: &Bound<'_, PyAny>,
    u_supp: &Bound<'_, PyAny>,
    u_ex: &Bound<'_, PyAny>,
    repeat: u32,
) -> PyResult<f64> {
    let (y, s, e) = inputs(position, u_supp, u_ex)?;
    py.detach(|| {
        let mut best = f64::INFINITY;
        for _ in 0..repeat.max(1) {
            let start = Instant::now();
            let mut out: Vec<RustEstimate<f64>> = Vec::with_capacity(y.len());
            batch(&config, &y, &s, &e, |est| out.push(*est))?;
            std::hint::black_box(&out);
            best = best.min(start.elapsed().as_secs_f64());
        }
        Ok(best)
    })
    .map_err(|e| config_error(&e))
}

/// One estimate of the observer, at the time of the sample just processed.
#[pyclass(module = "clutch", frozen, eq)]
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate(pub RustEstimate<f64>);

/// The methods of `Estimate`: a getter per entry of the field table, then the methods
/// passed in brackets.
macro_rules! estimate_methods {
    ([$($methods:tt)*] $(($name:ident, $unit:tt, $doc:literal, |$e:ident| $get:expr)),* $(,)?) => {
        #[pymethods]
        impl Estimate {
            $(
                #[doc = concat!($doc, " (", $unit, ").")]
                #[getter]
                fn $name(&self) -> f64 {
                    (|$e: &RustEstimate<f64>| $get)(&self.0)
                }
            )*

            $($methods)*
        }
    };
}

clutch_observer::estimate_fields! { estimate_methods,
    /// `theta_hat`, the load-parameter estimate.
    #[getter]
    fn theta_hat(&self) -> (f64, f64) {
        (self.0.theta_hat[0], self.0.theta_hat[1])
    }
    /// Whether adaptation ran during this sample's interval.
    #[getter]
    fn adapting(&self) -> bool {
        self.0.adapting
    }
    /// Status label: `ok`, `rejected_jump`, `stale`, ... (see `STATUS_LABELS`).
    #[getter]
    fn status(&self) -> &'static str {
        self.0.status.label()
    }
    /// Status code: the index of `status` in `STATUS_LABELS`.
    #[getter]
    fn status_code(&self) -> u8 {
        status_code(self.0.status.label())
    }
    /// Consecutive rejected positions up to and including this sample.
    #[getter]
    fn misses(&self) -> u32 {
        self.0.status.misses
    }
    /// Every field as a `dict` (the keys of the arrays of `run_observer`).
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = &self.0;
        let mut cols = Columns::new(py);
        for (field, value) in ESTIMATE_FIELDS.iter().zip(e.values()) {
            cols = cols.item(field.name, value)?;
        }
        Ok(cols.item("adapting", e.adapting)?.item("status", status_code(e.status.label()))?.finish())
    }
    fn __repr__(&self) -> String {
        let e = &self.0;
        let fields: Vec<String> =
            ESTIMATE_FIELDS.iter().zip(e.values()).map(|(f, v)| format!("{}={v:?}", f.name)).collect();
        format!(
            "Estimate({}, adapting={}, status={:?})",
            fields.join(", "),
            if e.adapting { "True" } else { "False" },
            e.status.label()
        )
    }
}

/// A complete snapshot of an observer: pass it to `Observer.restore` to continue from it.
/// Picklable (bit-exact); remembers the configuration it belongs to.
#[pyclass(module = "clutch", frozen)]
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverState {
    config: RustConfig<f64>,
    state: RustState<f64>,
}

#[pymethods]
impl ObserverState {
    /// The snapshot as JSON text (every float round-trips exactly).
    fn to_json(&self) -> PyResult<String> {
        serde_json::to_string(&(&self.config, &self.state))
            .map_err(|e| config_option_error("state_json", "state", format!("cannot encode the state: {e}")))
    }

    /// A snapshot from the text of `to_json`.
    #[staticmethod]
    fn from_json(text: &str) -> PyResult<Self> {
        let (config, state) = serde_json::from_str(text)
            .map_err(|e| config_option_error("state_json", "state", format!("not an observer state: {e}")))?;
        Ok(Self { config, state })
    }

    /// Samples processed, the first one included.
    #[getter]
    fn samples(&self) -> u64 {
        self.state.samples()
    }

    /// The estimate after the last sample.
    #[getter]
    fn estimate(&self) -> Estimate {
        Estimate(self.state.estimate())
    }

    fn __reduce__<'py>(slf: &Bound<'py, Self>) -> PyResult<(Bound<'py, PyAny>, (String,))> {
        Ok((slf.get_type().getattr("from_json")?, (slf.get().to_json()?,)))
    }

    fn __eq__(&self, other: &Bound<'_, PyAny>) -> bool {
        other.cast::<ObserverState>().is_ok_and(|o| o.get() == self)
    }

    fn __repr__(&self) -> String {
        format!("<ObserverState after {} samples>", self.state.samples())
    }
}

/// The observer, one sample at a time, for notebooks and for driving it from other code.
///
/// `Observer(config, position, u_supp=0, u_ex=0)` starts from the first sample;
/// `update(position, u_supp, u_ex)` consumes the next one (the duties applied since the
/// previous sample) and returns its `Estimate`.
#[pyclass(module = "clutch")]
#[derive(Debug)]
pub struct Observer(RustObserver<f64>);

#[pymethods]
impl Observer {
    #[new]
    #[pyo3(signature = (config, position, u_supp = 0.0, u_ex = 0.0))]
    fn new(config: Config, position: f64, u_supp: f64, u_ex: f64) -> PyResult<Self> {
        RustObserver::from_valid(config.0, sample(position, u_supp, u_ex)).map(Self).map_err(|e| config_error(&e))
    }

    /// Consume one sample (the measured position and the duties applied since the previous
    /// sample) and return the estimate at its time.
    fn update(&mut self, position: f64, u_supp: f64, u_ex: f64) -> Estimate {
        Estimate(self.0.update(&sample(position, u_supp, u_ex)))
    }

    /// The estimate after the last sample.
    fn estimate(&self) -> Estimate {
        Estimate(self.0.estimate())
    }

    /// A snapshot of the complete state.
    fn state(&self) -> ObserverState {
        ObserverState { config: *self.0.config(), state: self.0.state() }
    }

    /// Continue from a snapshot of an observer with the same configuration.
    fn restore(&mut self, state: &ObserverState) -> PyResult<()> {
        if state.config != *self.0.config() {
            let msg = "the state belongs to an observer with another configuration".to_owned();
            return Err(config_option_error("state_mismatch", "state", msg));
        }
        self.0.restore(state.state);
        Ok(())
    }

    /// The configuration.
    #[getter]
    fn config(&self) -> PyResult<Config> {
        Config::from_rust(*self.0.config())
    }

    fn __repr__(&self) -> String {
        format!("<Observer {:?} after {} samples>", self.0.config().order, self.0.state().samples())
    }
}
