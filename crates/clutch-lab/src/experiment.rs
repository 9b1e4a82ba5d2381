//! The paper's experiment in simulation (Section IV): one scenario streamed through a set of
//! observers, each sample with every observer's estimate; Table V and the parameter
//! trajectories from [`Scores`].

use clutch_model::{Feedback, FeedbackPosition, ParamError, PlantState, Scenario, SimSample, Simulator};
use clutch_observer::{Estimate, Sample};

use crate::metrics::{Score, Scores};
use crate::observers::{ObserverError, ObserverSet, ObserverSpec};

/// Errors of an experiment.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ExperimentError {
    /// The scenario cannot be simulated.
    #[error("scenario: {0}")]
    Scenario(#[from] ParamError),
    /// An observer configuration is invalid.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// The run produced no samples.
    #[error("the scenario produced no samples")]
    Empty,
    /// The scenario feeds the controller an observer that is not among the run's.
    #[error("the controller is fed by observer {name:?}, which is not among the observers ({available})")]
    FeedbackObserver {
        /// The observer named by the scenario.
        name: String,
        /// The observers of the run, comma separated.
        available: String,
    },
}

/// The observer sample of a simulated sample: what the sensor measured and the duties
/// applied during the interval that ended at it.
pub fn observer_sample(s: &SimSample) -> Sample<f64> {
    Sample { position: s.y_meas, duties: s.duties }
}

/// A simulation streamed through a set of observers.
///
/// ```
/// # use clutch_lab::experiment::ObservedRun;
/// # use clutch_lab::observers::ObserverSpec;
/// let sc = clutch_model::Scenario { duration: 0.1, ..clutch_model::Scenario::clean() };
/// let mut run = ObservedRun::start(&sc, &[ObserverSpec::new("full", Default::default())])?;
/// let mut n = 0;
/// while let Some((s, estimates)) = run.next_sample() {
///     assert_eq!(estimates.len(), 1);
///     n += 1;
/// }
/// assert_eq!(n, 101);
/// # Ok::<(), clutch_lab::experiment::ExperimentError>(())
/// ```
#[derive(Debug)]
pub struct ObservedRun {
    sim: Simulator,
    observers: ObserverSet,
    /// The first sample, not yet handed out.
    first: Option<SimSample>,
    /// The observer that feeds the controller, if the scenario says so.
    feedback: Option<(usize, FeedbackPosition)>,
    /// The last measured position.
    y_meas: f64,
}

impl ObservedRun {
    /// Start the simulation of `scenario` and every observer of `specs` from its first
    /// sample.
    ///
    /// # Errors
    /// An invalid scenario or observer configuration.
    ///
    /// With [`Feedback::Observer`], the controller is fed that observer's estimates at every
    /// step (the observer must be one of `specs`).
    pub fn start(scenario: &Scenario, specs: &[ObserverSpec]) -> Result<Self, ExperimentError> {
        let feedback = match &scenario.feedback {
            Feedback::Truth => None,
            Feedback::Observer { observer, position } => {
                let i = specs.iter().position(|s| &s.name == observer).ok_or_else(|| {
                    ExperimentError::FeedbackObserver {
                        name: observer.clone(),
                        available: specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(", "),
                    }
                })?;
                Some((i, *position))
            }
        };
        let mut sim = scenario.simulate_fed_back()?;
        let first = sim.next().ok_or(ExperimentError::Empty)?;
        let observers = ObserverSet::start(specs, &observer_sample(&first))?;
        Ok(Self { sim, observers, first: Some(first), feedback, y_meas: first.y_meas })
    }

    /// The state the controller is fed: the feedback observer's estimates, its pressures
    /// turned into masses at the position fed (so that the controller's pressures are the
    /// observer's).
    fn fed_state(&self) -> Option<PlantState<f64>> {
        let (i, position) = self.feedback?;
        let e = self.observers.estimates().get(i)?;
        let model = self.observers.observer(i)?.model();
        let y = match position {
            FeedbackPosition::Measured => self.y_meas,
            FeedbackPosition::Estimated => e.y_hat,
        };
        Some(PlantState { y, v: e.v_hat, z: e.z_hat, m_a: model.mass_a(e.p_hat_a, y), m_b: model.mass_b(e.p_hat_b, y) })
    }

    /// Samples the run yields in all, the first one included.
    pub fn len_total(&self) -> u64 {
        self.sim.len_total()
    }

    /// The observers.
    pub fn observers(&self) -> &ObserverSet {
        &self.observers
    }

    /// The next sample with every observer's estimate at its time (the initial estimates
    /// with the first sample); `None` at the end of the run.
    pub fn next_sample(&mut self) -> Option<(SimSample, &[Estimate<f64>])> {
        if let Some(first) = self.first.take() {
            return Some((first, self.observers.estimates()));
        }
        let fed = self.fed_state();
        let s = self.sim.next_with(fed.as_ref())?;
        self.y_meas = s.y_meas;
        Some((s, self.observers.update(&observer_sample(&s))))
    }
}

/// What one observer achieved.
#[derive(Debug, Clone)]
pub struct ObserverResult {
    /// The observer.
    pub spec: ObserverSpec,
    /// Its score.
    pub score: Score,
}

/// How a run is scored: the Table V window and the times at which parameters are reported.
#[derive(Debug, Clone, PartialEq)]
pub struct Scoring {
    /// Table V window `[start, end]`, s.
    pub window: (f64, f64),
    /// Times at which parameter values are kept, s.
    pub times: Vec<f64>,
}

impl Scoring {
    /// The paper's: Table V over the last 10 s of a run of `duration` s, parameters at
    /// [`REPORT_TIMES`](crate::metrics::REPORT_TIMES).
    pub fn paper(duration: f64) -> Self {
        Self { window: crate::metrics::table_v_window(duration), times: crate::metrics::REPORT_TIMES.to_vec() }
    }
}

/// Run `specs` over `scenario` in one streaming pass and score them; `on_sample` sees every
/// sample with the estimates (for recording and progress).
///
/// # Errors
/// An invalid scenario or observer configuration.
pub fn run(
    scenario: &Scenario,
    specs: &[ObserverSpec],
    scoring: &Scoring,
    mut on_sample: impl FnMut(&SimSample, &[Estimate<f64>]),
) -> Result<Vec<ObserverResult>, ExperimentError> {
    let mut run = ObservedRun::start(scenario, specs)?;
    let mut scores = Scores::new(run.observers().estimates(), scoring.window, &scoring.times);
    while let Some((s, estimates)) = run.next_sample() {
        // The initial estimates are not scored: they are the configuration's.
        if s.k > 0 {
            scores.add(s.t, estimates, Some(s.truth.p_a), Some(s.p_a_meas));
        }
        on_sample(&s, estimates);
    }
    Ok(specs.iter().cloned().zip(scores.finish()).map(|(spec, score)| ObserverResult { spec, score }).collect())
}
