//! The paper's experiment in simulation (Section IV): one scenario, several observers fed
//! the same samples in a single streaming pass, Table V and the parameter trajectories.

use clutch_model::{ParamError, Scenario, SimSample};
use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};

use crate::metrics::TableV;

/// One observer of an experiment.
#[derive(Debug, Clone)]
pub struct ObserverSpec {
    /// Name, used as the channel name of its estimates (`/estimate/<name>`).
    pub name: String,
    /// Configuration (order, gains, initial estimates, ...).
    pub config: Config<f64>,
}

impl ObserverSpec {
    /// The four observers of the paper's comparison: full and reduced order, each from the
    /// two initial conditions of Fig. 5 (`theta0 = (10, 10), D0 = 50` and
    /// `theta0 = (1, 1), D0 = 5000`), on top of `base`.
    pub fn paper_set(base: &Config<f64>) -> Vec<Self> {
        let mut v = Vec::new();
        for (tag, theta0, d0) in [("ic1", [10.0, 10.0], 50.0), ("ic2", [1.0, 1.0], 5000.0)] {
            for (order_name, order) in [("full", Order::Full), ("reduced", Order::Reduced)] {
                v.push(Self { name: format!("{order_name}_{tag}"), config: Config { order, theta0, d0, ..*base } });
            }
        }
        v
    }
}

/// Parameter estimates of one observer at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamPoint {
    /// Time, s.
    pub t: f64,
    /// `theta_hat`.
    pub theta_hat: [f64; 2],
    /// `D_hat`, N s/m.
    pub d_hat: f64,
}

/// What one observer achieved.
#[derive(Debug, Clone)]
pub struct ObserverResult {
    /// The observer.
    pub spec: ObserverSpec,
    /// Table V metrics.
    pub table_v: TableV,
    /// Parameters at the requested times.
    pub params_at: Vec<ParamPoint>,
    /// The last estimate.
    pub last: Estimate<f64>,
    /// Samples with adaptation on.
    pub adapting: u64,
    /// Samples with a non-ok status.
    pub flagged: u64,
}

/// Errors of an experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The scenario cannot be simulated.
    #[error("scenario: {0}")]
    Scenario(#[from] ParamError),
    /// An observer configuration is invalid.
    #[error("observer {name}: {source}")]
    Observer {
        /// Observer name.
        name: String,
        /// What is wrong.
        source: ConfigError,
    },
    /// The run produced no samples.
    #[error("the scenario produced no samples")]
    Empty,
}

/// A running bank of observers over one stream of samples.
#[derive(Debug)]
pub struct Bank {
    observers: Vec<(Observer<f64>, ObserverResult)>,
    times: Vec<f64>,
}

/// Convert a simulator sample into an observer sample.
pub fn observer_sample(s: &SimSample) -> Sample<f64> {
    Sample { position: s.y_meas, duties: s.duties }
}

impl Bank {
    /// Start every observer from the first sample.
    ///
    /// # Errors
    /// The first observer whose configuration or first sample is invalid.
    pub fn new(
        specs: &[ObserverSpec],
        first: Sample<f64>,
        window: (f64, f64),
        times: &[f64],
    ) -> Result<Self, ExperimentError> {
        let mut observers = Vec::with_capacity(specs.len());
        for spec in specs {
            let obs = Observer::new(spec.config, first)
                .map_err(|source| ExperimentError::Observer { name: spec.name.clone(), source })?;
            let result = ObserverResult {
                spec: spec.clone(),
                table_v: TableV::new(window.0, window.1),
                params_at: Vec::new(),
                last: obs.estimate(),
                adapting: 0,
                flagged: 0,
            };
            observers.push((obs, result));
        }
        Ok(Self { observers, times: times.to_vec() })
    }

    /// Feed one sample at time `t`; `truth_p_a` and `measured_p_a` (Pa) feed Table V when
    /// known. Returns the estimates in the order of the specs.
    pub fn update(
        &mut self,
        t: f64,
        sample: &Sample<f64>,
        truth_p_a: Option<f64>,
        measured_p_a: Option<f64>,
        out: &mut Vec<Estimate<f64>>,
    ) {
        out.clear();
        for (obs, r) in &mut self.observers {
            let e = obs.update(sample);
            if let Some(p) = truth_p_a {
                r.table_v.vs_true.add(t, e.p_hat_a, p);
            }
            if let Some(p) = measured_p_a {
                r.table_v.vs_measured.add(t, e.p_hat_a, p);
            }
            for &ti in &self.times {
                if (t - ti).abs() < 0.5e-3 {
                    r.params_at.push(ParamPoint { t, theta_hat: e.theta_hat, d_hat: e.d_hat });
                }
            }
            r.adapting += u64::from(e.adapting);
            r.flagged += u64::from(!e.status.is_ok());
            r.last = e;
            out.push(e);
        }
    }

    /// The initial estimates, in the order of the specs.
    pub fn initial(&self) -> Vec<Estimate<f64>> {
        self.observers.iter().map(|(o, _)| o.estimate()).collect()
    }

    /// Finish: the results in the order of the specs.
    pub fn finish(self) -> Vec<ObserverResult> {
        self.observers.into_iter().map(|(_, r)| r).collect()
    }
}

/// Default times at which parameter values are reported, s.
pub const REPORT_TIMES: [f64; 6] = [0.0, 10.0, 30.0, 60.0, 100.0, 150.0];

/// Run `specs` over `scenario` in one streaming pass; `on_sample` sees every sample with
/// the estimates (for recording), `progress` the fraction done.
///
/// # Errors
/// An invalid scenario or observer configuration.
pub fn run(
    scenario: &Scenario,
    specs: &[ObserverSpec],
    window: (f64, f64),
    times: &[f64],
    mut on_sample: impl FnMut(&SimSample, &[Estimate<f64>]),
    mut progress: impl FnMut(f64),
) -> Result<Vec<ObserverResult>, ExperimentError> {
    let mut sim = scenario.simulate()?;
    let total = sim.len_total() as f64;
    let first = sim.next().ok_or(ExperimentError::Empty)?;
    let mut bank = Bank::new(specs, observer_sample(&first), window, times)?;
    let init = bank.initial();
    on_sample(&first, &init);
    let mut out = Vec::with_capacity(specs.len());
    for s in sim {
        bank.update(s.t, &observer_sample(&s), Some(s.truth.p_a), Some(s.p_a_meas), &mut out);
        on_sample(&s, &out);
        if s.k % 1000 == 0 {
            progress(s.k as f64 / total);
        }
    }
    Ok(bank.finish())
}
