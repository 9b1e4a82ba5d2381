//! Studies: a grid of scenarios x seeds x named observer configurations, run in parallel
//! on all cores, reported per run and as mean +- sd over the seeds.
//!
//! One seed is an anecdote: every accuracy claim of the project comes from a study. Each
//! run (one scenario with one seed) simulates once and feeds every observer the same
//! samples; runs are independent, so the results are the same for any number of threads
//! (only the wall times differ).

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use clutch_model::{Feedback, Params, Scenario, SegmentMetrics, Tracking, TrackingMetrics};
use serde::Serialize;

use crate::experiment::{ExperimentError, ObservedRun, Threading};
use crate::metadata;
use crate::metrics::{table_v_window, Scores, PAPER_TABLE_V};
use crate::observers::{ObserverError, ObserverSpec};
use clutch_recording::output::PendingFile;
use clutch_recording::{Encoding, Recorder, RecorderOptions, RecordingError};

/// A named scenario of a study (the name is how tables and files refer to it).
#[derive(Debug, Clone)]
pub struct StudyScenario {
    /// Name, e.g. `realistic` or `clean+pwm` (see [`Scenario::parse`]).
    pub name: String,
    /// The scenario; its `seed` is replaced by each seed of the study.
    pub scenario: Scenario,
}

impl StudyScenario {
    /// The scenario called `name` ([`Scenario::parse`]: a base and `+`/`-` modifiers),
    /// lasting `duration` s.
    ///
    /// # Errors
    /// A name that does not parse.
    pub fn parse(name: &str, duration: f64) -> Result<Self, StudyError> {
        let scenario = Scenario::parse(name).map_err(|e| StudyError::Scenario(e.to_string()))?;
        Ok(Self { name: name.to_owned(), scenario: Scenario { duration, ..scenario } })
    }
}

/// The seeds `1..=n`: the default of a study is `1..=8`.
pub fn seeds(n: u64) -> Vec<u64> {
    (1..=n).collect()
}

/// Default number of seeds of a study.
pub const DEFAULT_SEEDS: u64 = 8;

/// What to run.
#[derive(Debug, Clone)]
pub struct Study {
    /// The scenarios.
    pub scenarios: Vec<StudyScenario>,
    /// The seeds each scenario runs with.
    pub seeds: Vec<u64>,
    /// The observers every run feeds.
    pub observers: Vec<ObserverSpec>,
}

/// How to run it.
#[derive(Debug, Clone, Default)]
pub struct StudyOptions {
    /// Worker threads; `None` for every core.
    pub threads: Option<usize>,
    /// Write each run's recording into this folder (`<scenario>-seed<k>.mcap`; created, with
    /// its parents, once the study is validated); `None` writes nothing.
    pub record_dir: Option<PathBuf>,
    /// Message encoding of those recordings.
    pub encoding: Encoding,
}

/// Errors of a study.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum StudyError {
    /// A scenario name that does not parse, or a scenario that cannot be simulated.
    #[error("scenario: {0}")]
    Scenario(String),
    /// An observer that cannot start.
    #[error(transparent)]
    Observer(#[from] ObserverError),
    /// The grid is empty.
    #[error("the study is empty: {0}")]
    Empty(&'static str),
    /// Two observers or two scenarios share a name.
    #[error("{kind} name {name:?} is used twice")]
    Duplicate {
        /// `observer`, `scenario` or `recording file`.
        kind: &'static str,
        /// The name.
        name: String,
    },
    /// A run failed.
    #[error("{scenario} seed {seed}: {source}")]
    Run {
        /// Scenario name.
        scenario: String,
        /// Seed.
        seed: u64,
        /// What went wrong.
        source: ExperimentError,
    },
    /// The calibration run of an observer that is calibrated per run failed.
    #[error("{scenario} seed {seed}: calibrating {observer}: {source}")]
    Calibration {
        /// Scenario name.
        scenario: String,
        /// Seed of the scored run.
        seed: u64,
        /// The calibrated observer.
        observer: String,
        /// What went wrong.
        source: crate::calibration::CalibrationError,
    },
    /// A recording could not be written.
    #[error(transparent)]
    Recording(#[from] RecordingError),
    /// The folder of the recordings cannot be created.
    #[error("{}: {source}", path.display())]
    RecordDir {
        /// The folder.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
}

/// What one observer achieved in one run.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ObserverOutcome {
    /// Observer name.
    pub observer: String,
    /// Table V: max |p_hat_A - p_A| against the true pressure over the window, Pa.
    pub max_true: Option<f64>,
    /// Table V: mean |p_hat_A - p_A| against the true pressure, Pa.
    pub mean_true: Option<f64>,
    /// Max against the measured pressure, Pa.
    pub max_measured: Option<f64>,
    /// Mean against the measured pressure, Pa.
    pub mean_measured: Option<f64>,
    /// `theta_hat` at the end of the run.
    pub theta_hat: [f64; 2],
    /// `D_hat` at the end of the run, N s/m.
    pub d_hat: f64,
    /// `F_hat` at the end of the run, N (the nominal `F` unless adapted).
    pub f_hat: f64,
    /// The conductance scales at the end of the run (1 unless adapted).
    pub c_scale: [f64; 2],
    /// Fraction of samples with adaptation on.
    pub adapting: f64,
    /// Samples whose status was not `ok`.
    pub flagged: u64,
    /// Relative errors of the final `theta_hat` against the truth at the end of the run
    /// (`theta_hat_i / theta_i - 1`).
    pub theta_error: [f64; 2],
    /// Relative error of the final `D_hat`.
    pub d_error: f64,
    /// Relative error of the final `F_hat`.
    pub f_error: f64,
    /// Largest relative error of either `theta_hat_i` against the truth of the moment over
    /// the second half of the run (a wearing clutch moves it).
    pub theta_error_late: f64,
    /// The parts of the run's truth the observer was given (an oracle), empty for an
    /// estimator.
    pub oracle: String,
}

/// The truth of a run at its end: the parameters the observers adapt, and the conductance
/// scales (the truth's conductance over the nominal one, comparable to the adapted scales).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct RunTruth {
    /// `theta`.
    pub theta: [f64; 2],
    /// `D`, N s/m.
    pub d: f64,
    /// `F`, N.
    pub f: f64,
    /// `K_z`, N/m.
    pub k_z: f64,
    /// `C_supp / C_supp,nominal`, `C_ex / C_ex,nominal`.
    pub c_scale: [f64; 2],
}

impl RunTruth {
    fn of(truth: &clutch_model::Params<f64>, nominal: &clutch_model::Params<f64>) -> Self {
        Self {
            theta: truth.theta,
            d: truth.d,
            f: truth.f,
            k_z: truth.k_z,
            c_scale: [truth.c_supp / nominal.c_supp, truth.c_ex / nominal.c_ex],
        }
    }
}

/// The calibrated model of the truck of `sc`: `plan`'s parameters calibrated on a second
/// run of it (the run's truth, seed + [`CALIBRATION_SEED_OFFSET`](crate::observers::CALIBRATION_SEED_OFFSET),
/// no wear), on one thread (the study's runs are what run in parallel).
fn calibration_of(
    sc: &Scenario,
    plan: &crate::observers::Calibrated,
) -> Result<Params<f64>, crate::calibration::CalibrationError> {
    use crate::calibration::{calibrate, CalibrationError, CalibrationOptions, CalibrationRecording};
    let second = Scenario {
        truth: sc.true_params(),
        spread: None,
        drift: None,
        seed: sc.seed.wrapping_add(crate::observers::CALIBRATION_SEED_OFFSET),
        ..sc.clone()
    };
    let mut columns = clutch_recording::Columns {
        metadata: metadata::simulation_metadata("calibration", &second, &[]),
        ..Default::default()
    };
    let samples = second.simulate().map_err(CalibrationError::Model)?;
    for s in samples {
        columns.measurements.push(&clutch_recording::Measurement::of(&s));
    }
    let rec = CalibrationRecording::from_columns("calibration run", &columns)?;
    let options = CalibrationOptions {
        parameters: plan.parameters.clone(),
        pressure: plan.pressure,
        threads: Some(1),
        ..CalibrationOptions::default()
    };
    let c = calibrate(vec![rec], &options, &mut |_| {})?;
    c.require_identifiable()?;
    Ok(c.params)
}

/// The label of an oracle: the parts of the truth it is given, comma separated.
fn oracle_label(o: &crate::observers::Oracle) -> String {
    let mut parts = Vec::new();
    if o.load {
        parts.push("load");
    }
    if o.supply && o.exhaust && o.friction {
        parts.push("calibration");
    } else {
        match (o.supply, o.exhaust) {
            (true, true) => parts.push("conductances"),
            (true, false) => parts.push("supply"),
            (false, true) => parts.push("exhaust"),
            (false, false) => {}
        }
        if o.friction {
            parts.push("friction");
        }
    }
    parts.join(", ")
}

/// One run: one scenario with one seed.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct RunResult {
    /// Scenario name.
    pub scenario: String,
    /// Seed.
    pub seed: u64,
    /// The Table V window, s.
    pub window: (f64, f64),
    /// Each observer, in the order of the study's observers.
    pub observers: Vec<ObserverOutcome>,
    /// The run's truth at its end (drawn for its seed in a family of trucks).
    pub truth: RunTruth,
    /// What the controller was fed: `truth` or `observer <name>`.
    pub feedback: String,
    /// Tracking of the reference by the true position, per segment.
    pub tracking: TrackingMetrics,
    /// False if the loop went unstable ([`TrackingMetrics::stable`]).
    pub stable: bool,
    /// Wall time of the run, s (the only field that depends on the machine).
    pub wall_s: f64,
}

/// Mean, sample standard deviation and range of one metric over the seeds.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Stat {
    /// Values.
    pub n: usize,
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one value).
    pub sd: f64,
    /// Smallest value.
    pub min: f64,
    /// Largest value.
    pub max: f64,
}

impl Stat {
    /// The statistics of `values`; `None` if there are none.
    pub fn of(values: &[f64]) -> Option<Self> {
        let n = values.len();
        if n == 0 {
            return None;
        }
        let mean = values.iter().sum::<f64>() / n as f64;
        let var = if n > 1 { values.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / (n - 1) as f64 } else { 0.0 };
        let min = values.iter().copied().fold(f64::INFINITY, f64::min);
        let max = values.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        Some(Self { n, mean, sd: var.sqrt(), min, max })
    }

    /// `mean ± sd` scaled by `scale`, with `digits` decimals.
    pub fn text(&self, scale: f64, digits: usize) -> String {
        format!("{:.digits$} ± {:.digits$}", self.mean * scale, self.sd * scale)
    }
}

/// One observer in one scenario over all seeds.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SummaryRow {
    /// Scenario name.
    pub scenario: String,
    /// Observer name.
    pub observer: String,
    /// Table V max against the true pressure, Pa.
    pub max_true: Option<Stat>,
    /// Table V mean against the true pressure, Pa.
    pub mean_true: Option<Stat>,
    /// Max against the measured pressure, Pa.
    pub max_measured: Option<Stat>,
    /// Mean against the measured pressure, Pa.
    pub mean_measured: Option<Stat>,
    /// Final `theta_hat_1`.
    pub theta_hat_1: Option<Stat>,
    /// Final `theta_hat_2`.
    pub theta_hat_2: Option<Stat>,
    /// Final `D_hat`, N s/m.
    pub d_hat: Option<Stat>,
    /// Final `F_hat`, N.
    pub f_hat: Option<Stat>,
    /// Final supply conductance scale.
    pub c_supp_scale: Option<Stat>,
    /// Final exhaust conductance scale.
    pub c_ex_scale: Option<Stat>,
    /// `|theta_hat_1 / theta_1 - 1|` at the end of each run.
    pub theta_1_error: Option<Stat>,
    /// `|theta_hat_2 / theta_2 - 1|`.
    pub theta_2_error: Option<Stat>,
    /// `|D_hat / D - 1|`.
    pub d_error: Option<Stat>,
    /// `|F_hat / F - 1|`.
    pub f_error: Option<Stat>,
    /// The largest relative error of `theta_hat` over the second half of each run.
    pub theta_error_late: Option<Stat>,
    /// The parts of the truth the observer was given (an oracle), empty for an estimator.
    pub oracle: String,
}

/// The tracking of one scenario over all seeds, positions in metres.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct TrackingRow {
    /// Scenario name.
    pub scenario: String,
    /// What the controller was fed.
    pub feedback: String,
    /// RMS of `reference - y` over each run.
    pub rms: Option<Stat>,
    /// Largest `|reference - y|` of each run.
    pub max: Option<Stat>,
    /// Largest overshoot of the 9 mm step in each run.
    pub overshoot: Option<Stat>,
    /// Largest error in the last 10 s (settled), m.
    pub settled_max: Option<Stat>,
    /// RMS per segment: engaged, ramp up, hold, ramp down, slip, close.
    pub segment_rms: Vec<(String, Option<Stat>)>,
    /// Largest error per segment, in the same order.
    pub segment_max: Vec<(String, Option<Stat>)>,
    /// Runs whose loop went unstable.
    pub unstable: usize,
}

/// The segments of the reference in report order, with their metrics.
fn segments(t: &TrackingMetrics) -> [(&'static str, SegmentMetrics); 6] {
    [
        ("engaged", t.engaged),
        ("ramp up", t.ramp_up),
        ("hold", t.hold),
        ("ramp down", t.ramp_down),
        ("slip", t.slip),
        ("close", t.close),
    ]
}

/// Everything a study found.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StudyResult {
    /// The seeds.
    pub seeds: Vec<u64>,
    /// Every run, scenario by scenario, seeds in the order given.
    pub runs: Vec<RunResult>,
    /// Mean ± sd over the seeds, per scenario and observer.
    pub summary: Vec<SummaryRow>,
    /// Tracking per scenario over the seeds.
    pub tracking: Vec<TrackingRow>,
    /// Worker threads used.
    pub threads: usize,
    /// Wall time of the whole study, s.
    pub wall_s: f64,
}

fn check_unique<'a>(kind: &'static str, names: impl Iterator<Item = &'a str>) -> Result<(), StudyError> {
    let mut seen = std::collections::BTreeSet::new();
    for name in names {
        if !seen.insert(name) {
            return Err(StudyError::Duplicate { kind, name: name.to_owned() });
        }
    }
    Ok(())
}

impl Study {
    /// Check everything before anything runs: a non-empty grid, unique names, scenarios
    /// that simulate and observers that start. No observer is a valid study (it only
    /// simulates and records); [`Study::run`] refuses it without a record folder.
    ///
    /// # Errors
    /// The first problem found.
    pub fn validate(&self) -> Result<(), StudyError> {
        if self.scenarios.is_empty() {
            return Err(StudyError::Empty("no scenario"));
        }
        if self.seeds.is_empty() {
            return Err(StudyError::Empty("no seed"));
        }
        crate::observers::validate(&self.observers)?;
        check_unique("scenario", self.scenarios.iter().map(|s| s.name.as_str()))?;
        for s in &self.scenarios {
            s.scenario.simulate_fed_back().map_err(|e| StudyError::Scenario(format!("{}: {e}", s.name)))?;
            if let Feedback::Observer { observer, .. } = &s.scenario.feedback {
                if !self.observers.iter().any(|o| &o.name == observer) {
                    return Err(StudyError::Scenario(format!(
                        "{}: the controller is fed by observer {observer:?}, which is not among the observers",
                        s.name
                    )));
                }
            }
        }
        Ok(())
    }

    /// The runs of the grid, in report order: `(scenario index, seed)`.
    fn units(&self) -> Vec<(usize, u64)> {
        (0..self.scenarios.len()).flat_map(|i| self.seeds.iter().map(move |&s| (i, s))).collect()
    }

    /// Run the study; `progress` sees `(runs done, runs in all)` after every run. Without
    /// observers each run is only simulated and recorded (measurements and truth), and the
    /// result has the tracking and no scores.
    ///
    /// # Errors
    /// An invalid study (nothing runs then): also no observer and no record folder, as
    /// there is then nothing to do; or the first run that fails.
    pub fn run(
        &self,
        options: &StudyOptions,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<StudyResult, StudyError> {
        let (result, recordings) = self.run_pending(options, progress)?;
        recordings.commit()?;
        Ok(result)
    }

    /// The files `--record-dir` gets: `<scenario>-seed<k>.mcap` for every run (with the
    /// run's scenario and seed), in the order of the runs (scenario by scenario, seeds in
    /// order).
    ///
    /// # Errors
    /// [`StudyError::Duplicate`] when two scenarios' names give one file name.
    pub fn record_paths(&self, dir: &Path) -> Result<Vec<(String, u64, PathBuf)>, StudyError> {
        let mut paths: Vec<(String, u64, PathBuf)> = Vec::new();
        for &(scenario, seed) in &self.units() {
            let name = self.scenarios.get(scenario).map_or("", |s| s.name.as_str());
            let path = record_path(dir, name, seed);
            if paths.iter().any(|(_, _, p)| *p == path) {
                return Err(StudyError::Duplicate { kind: "recording file", name: path.display().to_string() });
            }
            paths.push((name.to_owned(), seed, path));
        }
        Ok(paths)
    }

    /// As [`run`](Self::run), with the recordings complete but not in place: an existing
    /// file in the record folder is replaced only by [`PendingRecordings::commit`], once the
    /// caller knows that the whole command succeeded (a failed run leaves every one of them
    /// as it was).
    ///
    /// # Errors
    /// As [`run`](Self::run).
    pub fn run_pending(
        &self,
        options: &StudyOptions,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<(StudyResult, PendingRecordings), StudyError> {
        if self.observers.is_empty() && options.record_dir.is_none() {
            return Err(StudyError::Empty("no observer to score and no record folder to write"));
        }
        self.validate()?;
        if let Some(dir) = &options.record_dir {
            self.record_paths(dir)?;
            std::fs::create_dir_all(dir).map_err(|source| StudyError::RecordDir { path: dir.clone(), source })?;
        }
        let start = Instant::now();
        let units = self.units();
        let cores = crate::experiment::cores();
        let threads = options.threads.unwrap_or(cores).clamp(1, units.len().max(1));
        // Each run simulates on a second thread only where cores would otherwise idle.
        let threading = if 2 * threads <= cores { Threading::Background } else { Threading::Inline };
        let next = AtomicUsize::new(0);
        let done = AtomicUsize::new(0);
        let results: Mutex<Vec<Option<Result<RunOutput, StudyError>>>> =
            Mutex::new((0..units.len()).map(|_| None).collect());
        std::thread::scope(|scope| {
            for _ in 0..threads {
                scope.spawn(|| loop {
                    let i = next.fetch_add(1, Ordering::Relaxed);
                    let Some(&(scenario, seed)) = units.get(i) else { break };
                    let result =
                        self.run_one(scenario, seed, options.record_dir.as_deref(), options.encoding, threading);
                    let failed = result.is_err();
                    if let Ok(mut r) = results.lock() {
                        if let Some(slot) = r.get_mut(i) {
                            *slot = Some(result);
                        }
                    }
                    progress(done.fetch_add(1, Ordering::Relaxed) + 1, units.len());
                    if failed {
                        // Stop handing out work: the study fails with this run's error.
                        next.store(units.len(), Ordering::Relaxed);
                    }
                });
            }
        });
        let mut runs = Vec::with_capacity(units.len());
        let mut recordings = PendingRecordings::default();
        for r in results.into_inner().unwrap_or_default() {
            match r {
                Some(r) => {
                    let (run, file) = r?;
                    runs.push(run);
                    recordings.files.extend(file);
                }
                None => return Err(StudyError::Empty("a run did not finish")),
            }
        }
        let summary = self.summarise(&runs);
        let tracking = self.summarise_tracking(&runs);
        Ok((
            StudyResult {
                seeds: self.seeds.clone(),
                runs,
                summary,
                tracking,
                threads,
                wall_s: start.elapsed().as_secs_f64(),
            },
            recordings,
        ))
    }

    fn run_one(
        &self,
        scenario: usize,
        seed: u64,
        record_dir: Option<&Path>,
        encoding: Encoding,
        threading: Threading,
    ) -> Result<RunOutput, StudyError> {
        let start = Instant::now();
        let spec = self.scenarios.get(scenario).ok_or(StudyError::Empty("no scenario"))?;
        let sc = Scenario { seed, ..spec.scenario.clone() };
        let fail = |source: ExperimentError| StudyError::Run { scenario: spec.name.clone(), seed, source };
        // This run's truth (its seed's draw in a family of trucks) and the observers as they
        // run on it (an oracle is given part of it).
        let truth = sc.true_params();
        let mut observers: Vec<ObserverSpec> = self.observers.iter().map(|o| o.for_truth(&truth)).collect();
        // Observers calibrated per run start from a calibration on another run of this truck.
        let mut calibrations: Vec<(crate::observers::Calibrated, Params<f64>)> = Vec::new();
        for o in observers.iter_mut() {
            let Some(plan) = o.calibrated.clone() else { continue };
            let params = match calibrations.iter().find(|(p, _)| p.same_fit(&plan)) {
                Some((_, params)) => *params,
                None => {
                    let params = calibration_of(&sc, &plan).map_err(|source| StudyError::Calibration {
                        scenario: spec.name.clone(),
                        seed,
                        observer: o.name.clone(),
                        source,
                    })?;
                    calibrations.push((plan.clone(), params));
                    params
                }
            };
            o.config = plan.apply(&o.config, &params);
        }
        let mut run = ObservedRun::start_with(&sc, &observers, threading).map_err(fail)?;
        let window = table_v_window(sc.duration);
        let mut scores = Scores::new(run.observers().estimates(), window, &[]);
        let mut tracking = Tracking::for_scenario(&sc).map_err(|e| fail(e.into()))?;
        let mut late = vec![0.0_f64; observers.len()];
        let late_start = 0.5 * sc.duration;
        let mut recorder = match record_dir {
            Some(dir) => {
                let path = record_path(dir, &spec.name, seed);
                let md = metadata::simulation_metadata(&spec.name, &sc, &observers);
                let recorder = RecorderOptions { encoding, ..RecorderOptions::default() };
                Some(Recorder::create_with(path, &md, recorder)?)
            }
            None => None,
        };
        while let Some((s, estimates)) = run.next_sample() {
            if s.k > 0 {
                scores.add(s.t, estimates, Some(s.truth.p_a), Some(s.p_a_meas));
            }
            if s.t >= late_start {
                let theta = match &sc.drift {
                    Some(d) => d.at(&truth, s.t, sc.duration).theta,
                    None => truth.theta,
                };
                for (worst, e) in late.iter_mut().zip(estimates) {
                    for (hat, th) in e.theta_hat.iter().zip(theta) {
                        *worst = worst.max((hat / th - 1.0).abs());
                    }
                }
            }
            tracking.add_sample(&s);
            if let Some(rec) = recorder.as_mut() {
                rec.write_simulated(&s, run.observers().named())?;
            }
        }
        let pending = match recorder {
            Some(rec) => Some(rec.finish_pending()?.0),
            None => None,
        };
        let samples = run.len_total().max(1) as f64;
        let end = sc.true_params_at(sc.duration);
        let outcomes = observers
            .iter()
            .zip(scores.finish())
            .zip(late)
            .map(|((o, score), theta_error_late)| {
                let t = &score.table_v;
                let rel = |hat: f64, truth: f64| hat / truth - 1.0;
                ObserverOutcome {
                    observer: o.name.clone(),
                    max_true: t.vs_true.max(),
                    mean_true: t.vs_true.mean(),
                    max_measured: t.vs_measured.max(),
                    mean_measured: t.vs_measured.mean(),
                    theta_hat: score.last.theta_hat,
                    d_hat: score.last.d_hat,
                    f_hat: score.last.f_hat,
                    c_scale: score.last.c_scale,
                    adapting: score.adapting as f64 / samples,
                    flagged: score.flagged,
                    theta_error: [
                        rel(score.last.theta_hat[0], end.theta[0]),
                        rel(score.last.theta_hat[1], end.theta[1]),
                    ],
                    d_error: rel(score.last.d_hat, end.d),
                    f_error: rel(score.last.f_hat, end.f),
                    theta_error_late,
                    oracle: oracle_label(&o.oracle),
                }
            })
            .collect();
        let tracking = tracking.metrics();
        let run = RunResult {
            scenario: spec.name.clone(),
            seed,
            window,
            observers: outcomes,
            truth: RunTruth::of(&end, &sc.nominal),
            feedback: sc.feedback.label(),
            stable: tracking.stable(),
            tracking,
            wall_s: start.elapsed().as_secs_f64(),
        };
        Ok((run, pending))
    }

    fn summarise_tracking(&self, runs: &[RunResult]) -> Vec<TrackingRow> {
        self.scenarios
            .iter()
            .map(|s| {
                let of: Vec<&RunResult> = runs.iter().filter(|r| r.scenario == s.name).collect();
                let stat = |f: &dyn Fn(&TrackingMetrics) -> f64| {
                    Stat::of(&of.iter().map(|r| f(&r.tracking)).collect::<Vec<_>>())
                };
                let per = |max: bool| {
                    (0..6)
                        .map(|i| {
                            let name = segments(&TrackingMetrics::default())[i].0.to_owned();
                            let values = stat(&|t| {
                                let m = segments(t)[i].1;
                                if max {
                                    m.max_abs
                                } else {
                                    m.rms
                                }
                            });
                            (name, values)
                        })
                        .collect()
                };
                TrackingRow {
                    scenario: s.name.clone(),
                    feedback: s.scenario.feedback.label(),
                    rms: stat(&|t| t.all.rms),
                    max: stat(&|t| t.all.max_abs),
                    overshoot: stat(&|t| t.step.max_overshoot),
                    settled_max: stat(&|t| t.settled.max_abs),
                    segment_rms: per(false),
                    segment_max: per(true),
                    unstable: of.iter().filter(|r| !r.stable).count(),
                }
            })
            .collect()
    }

    fn summarise(&self, runs: &[RunResult]) -> Vec<SummaryRow> {
        let mut rows = Vec::new();
        for s in &self.scenarios {
            for (k, o) in self.observers.iter().enumerate() {
                let outcomes: Vec<&ObserverOutcome> =
                    runs.iter().filter(|r| r.scenario == s.name).filter_map(|r| r.observers.get(k)).collect();
                let stat = |f: &dyn Fn(&ObserverOutcome) -> Option<f64>| {
                    Stat::of(&outcomes.iter().filter_map(|x| f(x)).collect::<Vec<_>>())
                };
                rows.push(SummaryRow {
                    scenario: s.name.clone(),
                    observer: o.name.clone(),
                    max_true: stat(&|x| x.max_true),
                    mean_true: stat(&|x| x.mean_true),
                    max_measured: stat(&|x| x.max_measured),
                    mean_measured: stat(&|x| x.mean_measured),
                    theta_hat_1: stat(&|x| Some(x.theta_hat[0])),
                    theta_hat_2: stat(&|x| Some(x.theta_hat[1])),
                    d_hat: stat(&|x| Some(x.d_hat)),
                    f_hat: stat(&|x| Some(x.f_hat)),
                    c_supp_scale: stat(&|x| Some(x.c_scale[0])),
                    c_ex_scale: stat(&|x| Some(x.c_scale[1])),
                    theta_1_error: stat(&|x| Some(x.theta_error[0].abs())),
                    theta_2_error: stat(&|x| Some(x.theta_error[1].abs())),
                    d_error: stat(&|x| Some(x.d_error.abs())),
                    f_error: stat(&|x| Some(x.f_error.abs())),
                    theta_error_late: stat(&|x| Some(x.theta_error_late)),
                    oracle: oracle_label(&o.oracle),
                });
            }
        }
        rows
    }
}

/// A scenario name as a file name: `+`, `-`, `@`, `.` and `_` kept, anything else not
/// alphanumeric as `_`.
/// One run's result and its recording, complete but not yet in place.
type RunOutput = (RunResult, Option<PendingFile>);

/// The recording of `scenario`'s run with `seed` in the record folder `dir`.
pub fn record_path(dir: &Path, scenario: &str, seed: u64) -> PathBuf {
    dir.join(format!("{}-seed{seed}.mcap", file_stem(scenario)))
}

/// The recordings of a study ([`Study::run_pending`]), complete under temporary names.
#[derive(Debug, Default)]
pub struct PendingRecordings {
    files: Vec<PendingFile>,
}

impl PendingRecordings {
    /// How many recordings wait.
    pub fn len(&self) -> usize {
        self.files.len()
    }

    /// Whether none waits.
    pub fn is_empty(&self) -> bool {
        self.files.is_empty()
    }

    /// Puts every recording in place (each replacing the file of its name).
    ///
    /// # Errors
    /// [`StudyError::Recording`] for the first that could not be renamed; the ones not yet
    /// placed are removed, their targets untouched.
    pub fn commit(self) -> Result<(), StudyError> {
        for file in self.files {
            let target = file.target().to_owned();
            file.commit().map_err(|source| {
                StudyError::Recording(RecordingError::Write { file: target.display().to_string(), source })
            })?;
        }
        Ok(())
    }
}

fn file_stem(name: &str) -> String {
    name.chars()
        .map(|c| if c.is_ascii_alphanumeric() || matches!(c, '+' | '-' | '_' | '.' | '@') { c } else { '_' })
        .collect()
}

/// An observer's name in the tables, with the parts of the truth an oracle is given.
fn observer_label(name: &str, oracle: &str) -> String {
    if oracle.is_empty() {
        name.to_owned()
    } else {
        format!("{name} (oracle: {oracle})")
    }
}

fn kpa(s: &Option<Stat>) -> String {
    s.map_or_else(|| "-".to_owned(), |s| s.text(1e-3, 2))
}

fn plain(s: &Option<Stat>, digits: usize) -> String {
    s.map_or_else(|| "-".to_owned(), |s| s.text(1.0, digits))
}

impl StudyResult {
    /// The results without the wall times: equal for any number of threads.
    pub fn without_timing(&self) -> Self {
        let mut r = self.clone();
        r.wall_s = 0.0;
        r.threads = 0;
        for run in &mut r.runs {
            run.wall_s = 0.0;
        }
        r
    }

    /// The summary and the runs as Markdown tables.
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let seeds = self.seeds.iter().map(u64::to_string).collect::<Vec<_>>().join(", ");
        if self.summary.is_empty() {
            let _ = writeln!(
                s,
                "### No observer was scored\n\n{} runs over {} seed{} ({seeds}) simulated without an observer.",
                self.runs.len(),
                self.seeds.len(),
                if self.seeds.len() == 1 { "" } else { "s" }
            );
        } else {
            self.scores_markdown(&mut s, &seeds);
        }
        self.tracking_markdown(&mut s);
        if !self.summary.is_empty() {
            self.runs_markdown(&mut s);
        }
        let _ = writeln!(s, "\n{} runs on {} threads in {:.1} s.", self.runs.len(), self.threads, self.wall_s);
        s
    }

    /// Table V and the parameter errors of the summary.
    fn scores_markdown(&self, s: &mut String, seeds: &str) {
        let _ = writeln!(
            s,
            "### Table V over {} seed{} ({seeds}): mean ± sd, kPa\n",
            self.seeds.len(),
            if self.seeds.len() == 1 { "" } else { "s" }
        );
        let _ = writeln!(
            s,
            "| scenario | observer | max vs true | mean vs true | max vs measured | mean vs measured | θ̂_1 | θ̂_2 | D̂ (N s/m) | F̂ (N) | conductance scales |"
        );
        let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for r in &self.summary {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {}, {} |",
                r.scenario,
                observer_label(&r.observer, &r.oracle),
                kpa(&r.max_true),
                kpa(&r.mean_true),
                kpa(&r.max_measured),
                kpa(&r.mean_measured),
                plain(&r.theta_hat_1, 3),
                plain(&r.theta_hat_2, 3),
                plain(&r.d_hat, 0),
                plain(&r.f_hat, 1),
                plain(&r.c_supp_scale, 3),
                plain(&r.c_ex_scale, 3)
            );
        }
        for (name, max, mean) in PAPER_TABLE_V {
            let _ = writeln!(s, "| paper (test truck) | {name} order | | | {max:.2} | {mean:.2} | | | | | |");
        }
        let _ = writeln!(
            s,
            "\n### Parameters against each run's own truth: |relative error| at the end, %, mean ± sd (worst seed)\n"
        );
        let _ = writeln!(s, "| scenario | observer | θ̂_1 | θ̂_2 | D̂ | F̂ | θ̂ over the second half, largest |");
        let _ = writeln!(s, "|---|---|---:|---:|---:|---:|---:|");
        let pct = |x: &Option<Stat>| {
            x.map_or_else(|| "-".to_owned(), |s| format!("{} ({:.1})", s.text(100.0, 1), 100.0 * s.max))
        };
        for r in &self.summary {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} | {} | {} |",
                r.scenario,
                observer_label(&r.observer, &r.oracle),
                pct(&r.theta_1_error),
                pct(&r.theta_2_error),
                pct(&r.d_error),
                pct(&r.f_error),
                pct(&r.theta_error_late)
            );
        }
    }

    /// The tracking tables.
    fn tracking_markdown(&self, s: &mut String) {
        let _ = writeln!(s, "\n### Tracking of the reference, mm (mean ± sd over the seeds)\n");
        let _ = write!(s, "| scenario | controller fed | RMS | max | max, last 10 s | overshoot |");
        let names: Vec<String> =
            self.tracking.first().map(|t| t.segment_rms.iter().map(|(n, _)| n.clone()).collect()).unwrap_or_default();
        for n in &names {
            let _ = write!(s, " RMS {n} |");
        }
        let _ = writeln!(s, " unstable runs |");
        let _ = writeln!(s, "|---|---|---:|---:|---:|---:|{}---:|", "---:|".repeat(names.len()));
        let mm = |x: &Option<Stat>| x.map_or_else(|| "-".to_owned(), |s| s.text(1e3, 3));
        for t in &self.tracking {
            let _ = write!(
                s,
                "| {} | {} | {} | {} | {} | {} |",
                t.scenario,
                t.feedback,
                mm(&t.rms),
                mm(&t.max),
                mm(&t.settled_max),
                mm(&t.overshoot)
            );
            for (_, v) in &t.segment_rms {
                let _ = write!(s, " {} |", mm(v));
            }
            let _ = writeln!(s, " {} |", t.unstable);
        }
        let _ = writeln!(s, "\nLargest error per segment, mm:\n");
        let _ = write!(s, "| scenario | controller fed |");
        for n in &names {
            let _ = write!(s, " {n} |");
        }
        let _ = writeln!(s);
        let _ = writeln!(s, "|---|---|{}", "---:|".repeat(names.len()));
        for t in &self.tracking {
            let _ = write!(s, "| {} | {} |", t.scenario, t.feedback);
            for (_, v) in &t.segment_max {
                let _ = write!(s, " {} |", mm(v));
            }
            let _ = writeln!(s);
        }
    }

    /// The table of every run and observer.
    fn runs_markdown(&self, s: &mut String) {
        let _ = writeln!(s, "\n### Runs\n");
        let _ = writeln!(
            s,
            "| scenario | seed | observer | max vs true | mean vs true | θ̂_1 (θ_1) | θ̂_2 (θ_2) | D̂ (D) | F̂ (F) | conductance scales (truth) | adapting | wall (s) |"
        );
        let _ = writeln!(s, "|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
        for run in &self.runs {
            let t = &run.truth;
            for o in &run.observers {
                let k = |x: Option<f64>| x.map_or_else(|| "-".to_owned(), |v| format!("{:.2}", v / 1e3));
                let _ = writeln!(
                    s,
                    "| {} | {} | {} | {} | {} | {:.3} ({:.3}) | {:.3} ({:.3}) | {:.0} ({:.0}) | {:.0} ({:.0}) | {:.3}, {:.3} ({:.3}, {:.3}) | {:.0} % | {:.2} |",
                    run.scenario,
                    run.seed,
                    observer_label(&o.observer, &o.oracle),
                    k(o.max_true),
                    k(o.mean_true),
                    o.theta_hat[0],
                    t.theta[0],
                    o.theta_hat[1],
                    t.theta[1],
                    o.d_hat,
                    t.d,
                    o.f_hat,
                    t.f,
                    o.c_scale[0],
                    o.c_scale[1],
                    t.c_scale[0],
                    t.c_scale[1],
                    100.0 * o.adapting,
                    run.wall_s
                );
            }
        }
    }

    /// Everything as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

#[cfg(test)]
mod tests {
    use super::oracle_label;
    use crate::observers::Oracle;

    #[test]
    fn an_oracle_is_labelled_by_the_parts_it_is_given() {
        let o = |load, supply, exhaust, friction| Oracle { load, supply, exhaust, friction };
        assert_eq!(oracle_label(&o(false, false, false, false)), "");
        assert_eq!(oracle_label(&o(true, true, true, true)), "load, calibration");
        assert_eq!(oracle_label(&o(false, true, true, false)), "conductances");
        assert_eq!(oracle_label(&o(false, true, false, false)), "supply");
        assert_eq!(oracle_label(&o(false, false, true, true)), "exhaust, friction");
        assert_eq!(oracle_label(&o(true, false, false, true)), "load, friction");
    }
}
