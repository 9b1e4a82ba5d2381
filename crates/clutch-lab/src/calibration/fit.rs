//! The calibration itself ([`calibrate`]): the output-error problem of the recordings,
//! minimised by Levenberg-Marquardt from the starting model, and what the optimum says
//! ([`Calibration`]: the estimates, their standard errors and correlations, which are
//! identifiable, how well the model fits).
//!
//! Two stages where `K_z` is among the parameters: first every other parameter, with the
//! presliding stiffness held at its starting value, then all of them from that optimum.
//! `K_z` moves the position by a few noise standard deviations; while the load, damping and
//! valves are still far off, the fit can lower the cost by raising `K_z` tenfold (a
//! friction that acts at once hides part of the misfit), into stiffnesses at which the
//! integration of the friction state is no longer accurate, and end there without a
//! minimum (truck seed 25 and the calibration run of seed 34 did). Released once the motion
//! is fitted, it goes to its own minimum.
//!
//! From several starts where [`CalibrationOptions::starts`] asks for them: the output error
//! is not convex, and a start far enough off can end at a local minimum that fits worse
//! than the right one while every parameter looks well determined there (truck seed 29
//! from θ and D 30 % below the datasheet: D 90 % low, F 46 % high, at 3.6 times the cost of
//! the minimum every other start finds). The further starts are the starting model with
//! every estimated parameter moved by the factor `e^0.3` ([`START_SPREAD`]) up or down,
//! all up, all down, then in the balanced patterns of a Hadamard matrix; the fit of lowest
//! cost is kept, and [`Calibration::starts`] says where each one ended.

use std::path::Path;

use clutch_model::Params;
use clutch_recording::read_columns;

use super::error::CalibrationError;
use super::identifiability::{Direction, Identifiability, Verdict};
use super::levenberg_marquardt::{minimise, Failure, Iteration, Residuals, Settings, Stop};
use super::output_error::{OutputError, PressureUse, SensorNoise, Simulated};
use super::parameter::{Parameter, DEFAULT_PARAMETERS};
use super::recording::CalibrationRecording;

/// Truth integration steps per sample of the calibration's simulation by default: 5
/// (200 us at 1 ms sampling, steps also ending at every valve edge and ramp end). Against
/// the 10 of the `truck` recordings' own truth the simulated pressure differs by at most
/// 1.4 Pa and the position by 0.09 um over 150 s (seed 3), a thousandth of the sensors'
/// noise, at half the cost.
pub const DEFAULT_CALIBRATION_SUBSTEPS: u32 = 5;

/// Largest relative standard error of an identifiable parameter by default: 10 %, the
/// loosest accuracy the project asks of a calibrated parameter (`K_z` and `D`).
pub const DEFAULT_MAX_RELATIVE_ERROR: f64 = 0.1;

/// Starting points of a calibration by default: the starting model alone.
pub const DEFAULT_STARTS: usize = 1;

/// Most starting points of a calibration: the starting model, all up, all down, and both
/// signs of the seven balanced rows of an 8x8 Hadamard matrix (seven or more parameters;
/// fewer leave fewer distinct patterns).
pub const MAX_STARTS: usize = 17;

/// How far a further starting point lies from the starting model, in the logarithm of
/// each estimated parameter: `e^0.3 = 1.35` up or down.
pub const START_SPREAD: f64 = 0.3;

/// What to estimate and how.
#[derive(Debug, Clone, PartialEq)]
pub struct CalibrationOptions {
    /// The parameters to estimate (the others keep the starting model's values).
    pub parameters: Vec<Parameter>,
    /// Which outputs to compare.
    pub pressure: PressureUse,
    /// The starting model; `None` for the nominal parameters the recordings' metadata has
    /// (`params`), else [`Params::default`] (the datasheet).
    pub start: Option<Params<f64>>,
    /// The sensor noise each output is scaled by.
    pub noise: SensorNoise,
    /// Truth integration steps per sample.
    pub substeps: u32,
    /// Largest relative standard error of an identifiable parameter.
    pub max_relative_error: f64,
    /// The optimiser's limits and tolerances (its `threads` are replaced by `threads`).
    pub optimiser: Settings,
    /// Threads for the Jacobian's columns; `None` for every core. The result does not
    /// depend on it.
    pub threads: Option<usize>,
    /// Starting points, 1 to [`MAX_STARTS`]: the starting model and `starts - 1` others
    /// around it (module docs); the fit of lowest cost is kept. Each costs a whole fit.
    pub starts: usize,
}

impl Default for CalibrationOptions {
    fn default() -> Self {
        Self {
            parameters: DEFAULT_PARAMETERS.to_vec(),
            pressure: PressureUse::WhereRecorded,
            start: None,
            noise: SensorNoise::default(),
            substeps: DEFAULT_CALIBRATION_SUBSTEPS,
            max_relative_error: DEFAULT_MAX_RELATIVE_ERROR,
            optimiser: Settings::default(),
            threads: None,
            starts: DEFAULT_STARTS,
        }
    }
}

/// One estimated parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct Estimate {
    /// Which.
    pub parameter: Parameter,
    /// Its starting value (SI).
    pub start: f64,
    /// Its estimate (SI).
    pub value: f64,
    /// Standard error (SI; infinite in a flat direction), robust where there are enough
    /// blocks (see [`Identifiability`]).
    pub standard_error: f64,
    /// Standard error relative to the estimate.
    pub relative_error: f64,
    /// Standard error from white residuals (SI).
    pub white_standard_error: f64,
    /// The recordings' simulated truth, where their metadata has one and all agree.
    pub truth: Option<f64>,
    /// Whether the recordings determine it.
    pub verdict: Verdict,
    /// Why not, in words.
    pub reason: Option<String>,
}

/// How the model fits one recording at the optimum.
#[derive(Debug, Clone, PartialEq)]
pub struct RecordingFit {
    /// The recording.
    pub name: String,
    /// Samples compared (from the end of the first vent).
    pub samples: usize,
    /// Of which with the pressure compared.
    pub pressure_samples: usize,
    /// Vents found (the natural segments' boundaries).
    pub vents: usize,
    /// RMS of `y_sim - y_meas` over the compared samples, m, at the start and the optimum.
    pub position_rms: (f64, f64),
    /// RMS of `p_sim - p_meas` where compared, Pa, at the start and the optimum (NaN
    /// without pressure).
    pub pressure_rms: (f64, f64),
    /// Duty changes inside a PWM period (0 for a driver latching once per period).
    pub changes_inside_periods: usize,
}

/// The result of a calibration.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibration {
    /// The estimated parameters, in the order of [`Parameter`].
    pub estimates: Vec<Estimate>,
    /// The whole calibrated model: the starting model with the estimates.
    pub params: Params<f64>,
    /// The starting model.
    pub start: Params<f64>,
    /// Correlation of the estimates, in the order of `estimates`.
    pub correlation: Vec<Vec<f64>>,
    /// The directions of parameter space, best determined first.
    pub directions: Vec<Direction>,
    /// `|r|^2 / (N - p)` at the optimum.
    pub residual_variance: f64,
    /// Whether the standard errors are the robust ones.
    pub robust: bool,
    /// Blocks (engagements) of the robust errors.
    pub blocks: usize,
    /// Each recording's fit.
    pub fits: Vec<RecordingFit>,
    /// Which outputs were compared.
    pub pressure: PressureUse,
    /// The sensor noise the outputs were scaled by.
    pub noise: SensorNoise,
    /// Truth integration steps per sample.
    pub substeps: u32,
    /// The limit of an identifiable parameter's relative standard error.
    pub max_relative_error: f64,
    /// Accepted Levenberg-Marquardt steps of the fit kept.
    pub iterations: usize,
    /// Simulations of the recordings, over every start.
    pub evaluations: usize,
    /// Where the fit from each starting point ended, the starting model first.
    pub starts: Vec<StartFit>,
    /// Why the optimiser stopped.
    pub stop: Stop,
    /// The cost `1/2 |r|^2` at the start and at the optimum.
    pub cost: (f64, f64),
    /// The outputs of the calibrated model, one per recording, at every sample (for a
    /// figure of the fit against the measurements).
    pub simulated: Vec<Simulated>,
}

/// Where the fit from one starting point ended.
#[derive(Debug, Clone, PartialEq)]
pub struct StartFit {
    /// The estimated parameters' starting values (SI), in the order of
    /// [`Calibration::estimates`].
    pub start: Vec<f64>,
    /// The cost `1/2 |r|^2` at the minimum it found, or why the fit failed.
    pub outcome: Result<f64, String>,
    /// The estimated parameters at that minimum (empty if the fit failed).
    pub values: Vec<f64>,
    /// Whether it is the fit kept (the lowest cost).
    pub kept: bool,
}

impl Calibration {
    /// Whether every estimated parameter is identifiable.
    pub fn identifiable(&self) -> bool {
        self.estimates.iter().all(|e| e.verdict.identifiable())
    }

    /// `Ok` if every parameter is identifiable.
    ///
    /// # Errors
    /// [`CalibrationError::NotIdentifiable`] listing each parameter that is not, with why.
    pub fn require_identifiable(&self) -> Result<(), CalibrationError> {
        let list: Vec<String> = self
            .estimates
            .iter()
            .filter_map(|e| e.reason.as_ref().map(|why| format!("{} ({why})", e.parameter)))
            .collect();
        if list.is_empty() {
            Ok(())
        } else {
            Err(CalibrationError::NotIdentifiable { list })
        }
    }
}

/// Read and prepare the recordings at `paths`.
///
/// # Errors
/// A file that cannot be read or is damaged ([`CalibrationError::Read`]), or whose
/// measurements cannot drive the model ([`CalibrationError::Data`]).
pub fn read_recordings<P: AsRef<Path>>(paths: &[P]) -> Result<Vec<CalibrationRecording>, CalibrationError> {
    paths
        .iter()
        .map(|path| {
            let name = path.as_ref().display().to_string();
            let columns = read_columns(path)
                .map_err(|source| CalibrationError::Read { name: name.clone(), source: Box::new(source) })?;
            CalibrationRecording::from_columns(&name, &columns)
        })
        .collect()
}

/// The starting model: the options' own, else the nominal parameters of the recordings'
/// metadata (which must agree), else the datasheet's.
fn starting_model(
    recordings: &[CalibrationRecording],
    options: &CalibrationOptions,
) -> Result<Params<f64>, CalibrationError> {
    if let Some(p) = options.start {
        return Ok(p);
    }
    let mut recorded = recordings.iter().filter_map(|r| r.nominal.map(|p| (r, p)));
    let Some((first, nominal)) = recorded.next() else { return Ok(Params::default()) };
    if let Some((other, _)) = recorded.find(|(_, p)| *p != nominal) {
        return Err(CalibrationError::NominalDiffers { first: first.name.clone(), other: other.name.clone() });
    }
    Ok(nominal)
}

impl Residuals for OutputError {
    fn rows(&self) -> usize {
        self.len()
    }

    fn residual(&self, x: &[f64], out: &mut [f64]) -> bool {
        OutputError::residual(self, x, out)
    }
}

/// Calibrate the parameters of `options` on `recordings`; `progress` sees every accepted
/// step of the optimiser.
///
/// The result says which parameters are identifiable; it is returned either way (use
/// [`Calibration::require_identifiable`] before using the parameters).
///
/// # Errors
/// No recording; bad options or starting model; a recording without pressure where it is
/// required; a model that cannot be simulated from the start; an optimiser that does not
/// converge.
pub fn calibrate(
    recordings: Vec<CalibrationRecording>,
    options: &CalibrationOptions,
    progress: &mut dyn FnMut(&Progress),
) -> Result<Calibration, CalibrationError> {
    if options.parameters.is_empty() {
        return Err(CalibrationError::Settings("no parameter to calibrate".to_owned()));
    }
    if !(options.max_relative_error > 0.0) {
        return Err(CalibrationError::Settings(format!(
            "the limit of the relative standard error must be positive, not {}",
            options.max_relative_error
        )));
    }
    if !(1..=MAX_STARTS).contains(&options.starts) {
        return Err(CalibrationError::Settings(format!(
            "the number of starts must be 1 to {MAX_STARTS}, not {}",
            options.starts
        )));
    }
    let start = starting_model(&recordings, options)?;
    let p = options.parameters.len();
    let threads = options.threads.unwrap_or_else(crate::experiment::cores).max(1);
    let settings = Settings { threads, ..options.optimiser };
    let from_start = Stages::new(&recordings, start, options)?;
    let problem0 = &from_start.whole;
    if problem0.is_empty() {
        return Err(CalibrationError::Settings("no sample left to compare".to_owned()));
    }
    let before = problem0.simulated(&start).map_err(|_| simulation_failure(problem0))?;
    let start_cost = cost_at(problem0, &vec![0.0; p]);
    // Every start's fit; the first failure is the calibration's if none succeeds (`no_fit`
    // if none even reported one).
    let no_fit = simulation_failure(problem0);
    let origins = start_points(&start, &options.parameters, options.starts);
    let mut starts = Vec::with_capacity(origins.len());
    let mut kept: Option<(usize, Stages, Fitted)> = None;
    let mut first_failure = None;
    let mut evaluations = 0;
    let n = origins.len();
    let mut from_start = Some(from_start);
    for (k, origin) in origins.into_iter().enumerate() {
        let initial: Vec<f64> = options.parameters.iter().map(|q| q.get(&origin)).collect();
        let stages = match from_start.take().map_or_else(|| Stages::new(&recordings, origin, options), Ok) {
            Ok(stages) => stages,
            Err(e) => {
                starts.push(StartFit { start: initial, outcome: Err(e.to_string()), values: Vec::new(), kept: false });
                continue;
            }
        };
        let mut report = |it: &Iteration| progress(&Progress { start: k + 1, starts: n, step: it });
        match stages.fit(&settings, &mut report) {
            Ok(fitted) => {
                evaluations += fitted.evaluations;
                let reached = stages.whole.params_at(&fitted.minimum.x);
                starts.push(StartFit {
                    start: initial,
                    outcome: Ok(fitted.minimum.cost),
                    values: options.parameters.iter().map(|q| q.get(&reached)).collect(),
                    kept: false,
                });
                if kept.as_ref().is_none_or(|(_, _, best)| fitted.minimum.cost < best.minimum.cost) {
                    kept = Some((k, stages, fitted));
                }
            }
            Err(e) => {
                starts.push(StartFit { start: initial, outcome: Err(e.to_string()), values: Vec::new(), kept: false });
                first_failure.get_or_insert(e);
            }
        }
    }
    let Some((chosen, stages, fitted)) = kept else {
        return Err(first_failure.unwrap_or(no_fit));
    };
    if let Some(s) = starts.get_mut(chosen) {
        s.kept = true;
    }
    let (problem, minimum, origin) = (&stages.whole, fitted.minimum, stages.origin);
    let params = problem.params_at(&minimum.x);
    let after = problem.simulated(&params)?;
    let parameters = problem.parameters().to_vec();
    // Coordinate standard errors into relative errors and units (the coordinates are those
    // of the start the kept fit came from).
    let initial: Vec<f64> = parameters.iter().map(|q| q.get(&start)).collect();
    let origins: Vec<f64> = parameters.iter().map(|q| q.get(&origin)).collect();
    let values: Vec<f64> = parameters.iter().map(|q| q.get(&params)).collect();
    let slopes: Vec<f64> = parameters.iter().zip(&origins).zip(&values).map(|((q, s), v)| q.slope(*s, *v)).collect();
    let relative: Vec<f64> = slopes.iter().zip(&values).map(|(d, v)| (d / v).abs()).collect();
    let analysis = Identifiability::analyse(
        &parameters,
        &minimum.jacobian,
        &minimum.residual,
        problem.block_ends(),
        &relative,
        options.max_relative_error,
    );
    let truth = common_truth(problem.recordings());
    let estimates = parameters
        .iter()
        .enumerate()
        .map(|(j, &q)| Estimate {
            parameter: q,
            start: initial[j],
            value: values[j],
            standard_error: analysis.standard_errors[j] * slopes[j].abs(),
            relative_error: analysis.standard_errors[j] * relative[j],
            white_standard_error: analysis.white_standard_errors[j] * slopes[j].abs(),
            truth: truth.map(|t| q.get(&t)),
            verdict: analysis.verdicts[j].clone(),
            reason: analysis.reason(&parameters, j),
        })
        .collect();
    let fits = fits(problem, &before, &after);
    Ok(Calibration {
        estimates,
        params,
        start,
        correlation: analysis.correlation,
        directions: analysis.directions,
        residual_variance: analysis.residual_variance,
        robust: analysis.robust,
        blocks: analysis.blocks,
        fits,
        pressure: options.pressure,
        noise: options.noise,
        substeps: options.substeps,
        max_relative_error: options.max_relative_error,
        iterations: fitted.iterations,
        evaluations,
        starts,
        stop: minimum.stop,
        cost: (start_cost, minimum.cost),
        simulated: after,
    })
}

/// What the optimiser reports after each accepted step.
#[derive(Debug, Clone, Copy)]
pub struct Progress<'a> {
    /// The start being fitted, from 1.
    pub start: usize,
    /// Starts in all.
    pub starts: usize,
    /// The step.
    pub step: &'a Iteration,
}

/// The starting model and up to `count - 1` others around it (module docs): fewer where few
/// parameters leave fewer distinct patterns (two for one parameter, eight for four).
fn start_points(start: &Params<f64>, parameters: &[Parameter], count: usize) -> Vec<Params<f64>> {
    // Sylvester's 8x8 Hadamard matrix: row i, column j is (-1)^popcount(i & j). Row 0 is
    // all up; the others are balanced.
    let sign = |row: usize, j: usize| if (row & j).count_ones().is_multiple_of(2) { 1.0 } else { -1.0 };
    let mut patterns: Vec<Vec<f64>> = Vec::new();
    for row in 0..8 {
        for s in [1.0, -1.0] {
            let pattern: Vec<f64> = (0..parameters.len()).map(|j| s * sign(row, j % 8)).collect();
            if !patterns.contains(&pattern) {
                patterns.push(pattern);
            }
        }
    }
    core::iter::once(*start)
        .chain(patterns.iter().map(|pattern| {
            let mut p = *start;
            for (q, s) in parameters.iter().zip(pattern) {
                q.set(&mut p, q.get(start) * (s * START_SPREAD).exp());
            }
            p
        }))
        .take(count)
        .collect()
}

/// The problems of one start: the whole fit and, where `K_z` is estimated, the first stage
/// without it (module docs).
struct Stages {
    origin: Params<f64>,
    first: Option<OutputError>,
    whole: OutputError,
    parameters: Vec<Parameter>,
}

/// One start's minimum, with the accepted steps and simulations of both stages.
struct Fitted {
    minimum: super::levenberg_marquardt::Minimum,
    iterations: usize,
    evaluations: usize,
}

impl Stages {
    fn new(
        recordings: &[CalibrationRecording],
        origin: Params<f64>,
        options: &CalibrationOptions,
    ) -> Result<Self, CalibrationError> {
        let parameters = options.parameters.clone();
        // The presliding stiffness is released only once the others have found the motion
        // (module docs): its first stage is the fit without it, from the start.
        let first = if parameters.len() > 1 && parameters.contains(&Parameter::KZ) {
            let without: Vec<Parameter> = parameters.iter().copied().filter(|&q| q != Parameter::KZ).collect();
            Some(OutputError::new(
                recordings.to_vec(),
                origin,
                without,
                options.pressure,
                options.noise,
                options.substeps,
            )?)
        } else {
            None
        };
        let whole = OutputError::new(
            recordings.to_vec(),
            origin,
            parameters.clone(),
            options.pressure,
            options.noise,
            options.substeps,
        )?;
        Ok(Self { origin, first, whole, parameters })
    }

    fn fit(&self, settings: &Settings, progress: &mut dyn FnMut(&Iteration)) -> Result<Fitted, CalibrationError> {
        let p = self.parameters.len();
        // The first stage's optimum, where it converges, is where the whole fit starts; where
        // it does not, the whole fit starts from the starting model.
        let (from, earlier) = match &self.first {
            Some(stage) => match minimise(stage, &vec![0.0; p - 1], settings, progress) {
                Ok(m) => {
                    let reached = stage.params_at(&m.x);
                    let x: Vec<f64> =
                        self.parameters.iter().map(|q| q.coordinate(q.get(&self.origin), q.get(&reached))).collect();
                    (x, (m.iterations, m.evaluations))
                }
                Err(_) => (vec![0.0; p], (0, 0)),
            },
            None => (vec![0.0; p], (0, 0)),
        };
        let problem = &self.whole;
        let minimum = minimise(problem, &from, settings, progress).map_err(|e| match e {
            Failure::Start => simulation_failure(problem),
            Failure::Jacobian { index, iterations } => CalibrationError::Diverged {
                parameter: problem.parameters().get(index).map_or_else(String::new, |q| q.name().to_owned()),
                iterations,
            },
            Failure::NotConverged { iterations, reason, last_change } => {
                CalibrationError::NotConverged { iterations, reason: reason.to_owned(), last_change }
            }
        })?;
        let (iterations, evaluations) = (earlier.0 + minimum.iterations, earlier.1 + minimum.evaluations);
        Ok(Fitted { minimum, iterations, evaluations })
    }
}

fn simulation_failure(problem: &OutputError) -> CalibrationError {
    let name = problem.recordings().first().map(|r| r.name.clone()).unwrap_or_default();
    CalibrationError::Simulation { name }
}

fn cost_at(problem: &OutputError, x: &[f64]) -> f64 {
    let mut r = vec![0.0; problem.len()];
    if problem.residual(x, &mut r) {
        0.5 * r.iter().map(|v| v * v).sum::<f64>()
    } else {
        f64::INFINITY
    }
}

/// The simulated truth of the recordings, if every one has it and all agree.
fn common_truth(recordings: &[CalibrationRecording]) -> Option<Params<f64>> {
    let first = recordings.first()?.truth?;
    recordings.iter().all(|r| r.truth == Some(first)).then_some(first)
}

/// The RMS residuals of each recording at the start and at the optimum.
fn fits(problem: &OutputError, before: &[Simulated], after: &[Simulated]) -> Vec<RecordingFit> {
    problem
        .recordings()
        .iter()
        .zip(problem.layout())
        .zip(before.iter().zip(after))
        .map(|((rec, (_, samples)), (b, a))| {
            let rms = |sim: &Simulated, pressure: bool| {
                let (mut sum, mut count) = (0.0, 0usize);
                for &(k, with_p) in samples {
                    let e = if pressure {
                        if !with_p {
                            continue;
                        }
                        sim.pressure[k] - rec.pressure[k]
                    } else {
                        sim.position[k] - rec.position[k]
                    };
                    sum += e * e;
                    count += 1;
                }
                if count == 0 {
                    f64::NAN
                } else {
                    (sum / count as f64).sqrt()
                }
            };
            RecordingFit {
                name: rec.name.clone(),
                samples: samples.len(),
                pressure_samples: samples.iter().filter(|(_, p)| *p).count(),
                vents: rec.vent_ends.len(),
                position_rms: (rms(b, false), rms(a, false)),
                pressure_rms: (rms(b, true), rms(a, true)),
                changes_inside_periods: rec.changes_inside_periods,
            }
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn further_starts_move_every_estimated_parameter_up_or_down_in_balanced_patterns() {
        let start = Params::default();
        let parameters = [Parameter::CSupp, Parameter::F, Parameter::Theta1, Parameter::D];
        assert_eq!(start_points(&start, &parameters, 1), vec![start]);
        // Four parameters see the first four columns: eight distinct patterns.
        let points = start_points(&start, &parameters, MAX_STARTS);
        assert_eq!(points.len(), 9);
        assert_eq!(start_points(&start, &DEFAULT_PARAMETERS, MAX_STARTS).len(), MAX_STARTS);
        assert_eq!(start_points(&start, &[Parameter::D], MAX_STARTS).len(), 3);
        let up = START_SPREAD.exp();
        let factors = |p: &Params<f64>| -> Vec<f64> { parameters.iter().map(|q| q.get(p) / q.get(&start)).collect() };
        let near = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| (x / y - 1.0).abs() < 1e-12);
        assert!(near(&factors(&points[1]), &[up; 4]), "all up: {:?}", factors(&points[1]));
        assert!(near(&factors(&points[2]), &[1.0 / up; 4]), "all down");
        // Row 1 of the Hadamard matrix alternates, row 2 goes in pairs, each with both signs.
        assert!(near(&factors(&points[3]), &[up, 1.0 / up, up, 1.0 / up]));
        assert!(near(&factors(&points[4]), &[1.0 / up, up, 1.0 / up, up]));
        assert!(near(&factors(&points[5]), &[up, up, 1.0 / up, 1.0 / up]));
        // Every point differs from every other; what is not estimated keeps its value.
        for (i, a) in points.iter().enumerate() {
            assert_eq!((a.c_ex, a.k_z, a.theta[1], a.m), (start.c_ex, start.k_z, start.theta[1], start.m));
            for b in &points[i + 1..] {
                assert!(!near(&factors(a), &factors(b)), "{i}");
            }
        }
    }
}
