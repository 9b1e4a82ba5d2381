//! One simulated run as `clutch simulate` makes it: a scenario chosen by name with its
//! overrides ([`ScenarioChoice`]), the controller fed the truth or one observer's estimates
//! ([`feedback_of`]), the observers run and, with an output, recorded; with observer
//! feedback, the same run once more under true feedback to compare the tracking with
//! ([`simulate`]).

use std::path::Path;

use clutch_model::{
    Feedback, FeedbackPosition, ParamError, PlantKind, RunSummary, Scenario, SensorConfig, Shortest, Tracking,
    TrackingMetrics, UnknownScenario,
};
use clutch_recording::output::PendingFile;
use clutch_recording::{Encoding, Recorder, RecorderOptions, RecordingError, RecordingSummary};

use crate::experiment::{ExperimentError, ObservedRun, Threading};
use crate::metadata;
use crate::observers::ObserverSpec;

/// Why a run cannot be simulated.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SimulateError {
    /// A scenario name that does not parse.
    #[error(transparent)]
    Name(#[from] UnknownScenario),
    /// A duration that is not positive.
    #[error("duration {} s must be positive", Shortest(*.duration))]
    Duration {
        /// The duration given, s.
        duration: f64,
    },
    /// The scenario with its overrides is invalid.
    #[error("scenario: {0}")]
    Scenario(ParamError),
    /// A feedback whose position is neither the measured one nor `y_hat`.
    #[error("--feedback {arg:?}: {position:?} is not a position (expected NAME or NAME:y_hat)")]
    FeedbackPosition {
        /// The feedback as given.
        arg: String,
        /// The part after the colon.
        position: String,
    },
    /// A feedback from an observer that is not run.
    #[error("--feedback {name:?} is not among the observers run ({available})")]
    FeedbackObserver {
        /// The observer named.
        name: String,
        /// The observers run, comma separated.
        available: String,
    },
    /// The simulation or the tracking metrics cannot start.
    #[error(transparent)]
    Model(ParamError),
    /// The observed run cannot start.
    #[error(transparent)]
    Experiment(#[from] ExperimentError),
    /// The recording cannot be written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
}

/// `duration`, if it is a positive number of seconds.
///
/// # Errors
/// [`SimulateError::Duration`] for zero, a negative or a non-finite duration.
pub fn check_duration(duration: f64) -> Result<f64, SimulateError> {
    if duration.is_finite() && duration > 0.0 {
        Ok(duration)
    } else {
        Err(SimulateError::Duration { duration })
    }
}

/// A scenario by name ([`Scenario::parse`]: `realistic` or `clean` with `+`/`-` modifiers
/// and `@observer`) with the settings a run overrides.
#[derive(Debug, Clone, PartialEq)]
pub struct ScenarioChoice {
    /// The scenario's name.
    pub name: String,
    /// Simulated time, s.
    pub duration: f64,
    /// Seed of the sensor noise, vibration and reference jitter.
    pub seed: u64,
    /// The plant, if not the scenario's.
    pub plant: Option<PlantKind>,
    /// Sensor imperfections on (the realistic sensor) or off (an ideal one), if not as the
    /// scenario has them.
    pub noise: Option<bool>,
}

impl ScenarioChoice {
    /// The scenario, validated.
    ///
    /// # Errors
    /// A name that does not parse, a duration that is not positive, an invalid scenario.
    pub fn scenario(&self) -> Result<Scenario, SimulateError> {
        let mut sc = Scenario::parse(&self.name)?;
        sc.duration = check_duration(self.duration)?;
        sc.seed = self.seed;
        if let Some(plant) = self.plant {
            sc.plant = plant;
        }
        match self.noise {
            Some(true) => sc.sensor = SensorConfig::realistic(),
            Some(false) => sc.sensor = SensorConfig::ideal(),
            None => {}
        }
        sc.validate().map_err(SimulateError::Scenario)?;
        Ok(sc)
    }
}

/// The feedback `arg` names, `NAME` or `NAME:y_hat`: the estimates of observer `NAME` (one
/// of `specs`) with the measured position or with its position estimate.
///
/// # Errors
/// Another position, or an observer that is not among `specs`.
pub fn feedback_of(arg: &str, specs: &[ObserverSpec]) -> Result<Feedback, SimulateError> {
    let (name, position) = match arg.split_once(':') {
        None => (arg, FeedbackPosition::Measured),
        Some((name, "y_hat")) => (name, FeedbackPosition::Estimated),
        Some((_, other)) => {
            return Err(SimulateError::FeedbackPosition { arg: arg.to_owned(), position: other.to_owned() })
        }
    };
    if !specs.iter().any(|o| o.name == name) {
        let names: Vec<&str> = specs.iter().map(|o| o.name.as_str()).collect();
        return Err(SimulateError::FeedbackObserver { name: name.to_owned(), available: names.join(", ") });
    }
    Ok(Feedback::Observer { observer: name.to_owned(), position })
}

/// What a simulated run gave.
#[derive(Debug, Clone)]
pub struct Simulation {
    /// Samples and pressure ranges.
    pub summary: RunSummary,
    /// The tracking of the controller as it was fed (the true state, or an observer's
    /// estimates).
    pub tracking: TrackingMetrics,
    /// With observer feedback: the tracking of the same run under true feedback, to compare
    /// with.
    pub true_feedback: Option<TrackingMetrics>,
    /// The recording written, if one was asked for.
    pub recording: Option<RecordingSummary>,
}

impl Simulation {
    /// Whether the loop, as it was fed, tracked ([`TrackingMetrics::stable`]).
    pub fn stable(&self) -> bool {
        self.tracking.stable()
    }
}

/// Where a simulated run is recorded.
#[derive(Debug, Clone, Copy)]
pub struct RecordTo<'a> {
    /// The recording (complete, then put in place by the caller).
    pub path: &'a Path,
    /// Its message encoding.
    pub encoding: Encoding,
}

/// Simulates `scenario` (called `name` in the recording's metadata) with the observers
/// `specs` and, with `record`, writes the recording; `progress` sees the fraction done
/// every 1000 samples. Without a recording and with true feedback the observers are not
/// run at all (nothing would see their estimates). With observer feedback the scenario is
/// simulated a second time under true feedback, for [`Simulation::true_feedback`].
///
/// The recording comes back complete but not in place ([`PendingFile`]): an existing file of
/// its name stays as it was until the caller, who knows whether the command succeeded (a
/// loop that went unstable, a summary that could not be printed), commits it.
///
/// # Errors
/// A scenario that cannot be simulated, observers that cannot start, a recording that
/// cannot be written.
pub fn simulate(
    name: &str,
    scenario: &Scenario,
    specs: &[ObserverSpec],
    record: Option<RecordTo<'_>>,
    mut progress: impl FnMut(f64),
) -> Result<(Simulation, Option<PendingFile>), SimulateError> {
    let mut summary = RunSummary::default();
    let mut tracking = Tracking::for_scenario(scenario).map_err(SimulateError::Model)?;
    let mut recording = None;
    let mut pending = None;
    match record {
        None if scenario.feedback == Feedback::Truth => {
            let sim = scenario.simulate().map_err(SimulateError::Model)?;
            let total = sim.len_total() as f64;
            for s in sim {
                summary.add(&s);
                tracking.add_sample(&s);
                if s.k % 1000 == 0 {
                    progress(s.k as f64 / total);
                }
            }
        }
        None => {
            let mut run = ObservedRun::start(scenario, specs)?;
            let total = run.len_total() as f64;
            while let Some((s, _)) = run.next_sample() {
                summary.add(&s);
                tracking.add_sample(&s);
                if s.k % 1000 == 0 {
                    progress(s.k as f64 / total);
                }
            }
        }
        Some(RecordTo { path, encoding }) => {
            let md = metadata::simulation_metadata(name, scenario, specs);
            let options = RecorderOptions { encoding, ..RecorderOptions::default() };
            let mut rec = Recorder::create_with(path, &md, options)?;
            // The recorder compresses on a thread of its own and the plant gets one too where
            // there are two cores: on two cores these three threads measured faster than the
            // plant inline (benches/scenario.rs).
            let mut run = ObservedRun::start_with(scenario, specs, Threading::beside(1))?;
            let total = run.len_total() as f64;
            while let Some((s, est)) = run.next_sample() {
                summary.add(&s);
                tracking.add_sample(&s);
                let named = specs.iter().map(|o| o.name.as_str()).zip(est);
                rec.write_simulated(&s, named)?;
                if s.k % 1000 == 0 {
                    progress(s.k as f64 / total);
                }
            }
            let (file, written) = rec.finish_pending()?;
            recording = Some(written);
            pending = Some(file);
        }
    }
    // With observer feedback, the same run with true feedback for comparison.
    let true_feedback = if scenario.feedback == Feedback::Truth {
        None
    } else {
        let base = Scenario { feedback: Feedback::Truth, ..scenario.clone() };
        let mut t = Tracking::for_scenario(&base).map_err(SimulateError::Model)?;
        for s in base.simulate().map_err(SimulateError::Model)? {
            t.add_sample(&s);
        }
        Some(t.metrics())
    };
    Ok((Simulation { summary, tracking: tracking.metrics(), true_feedback, recording }, pending))
}
