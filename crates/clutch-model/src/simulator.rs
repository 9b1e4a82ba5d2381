//! The closed-loop simulator: reference, controller, truth plant and sensor, streamed one
//! 1 ms sample at a time.

use std::vec::Vec;

use crate::controller::TrackingController;
use crate::error::ParamError;
use crate::family::Drift;
use crate::params::Params;
use crate::plant::{Model, PlantState};
use crate::reference::Reference;
use crate::scenario::{Feedback, Scenario};
use crate::sensor::Sensor;
use crate::truth::{TruthPlant, TruthState};
use crate::valve::Duties;

/// The true state at a sample, with the chamber pressures.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthSample {
    /// Position, m.
    pub y: f64,
    /// Velocity, m/s.
    pub v: f64,
    /// LuGre state, dimensionless.
    pub z: f64,
    /// Chamber-A air mass, kg.
    pub m_a: f64,
    /// Chamber-B air mass, kg.
    pub m_b: f64,
    /// Chamber-A pressure, Pa.
    pub p_a: f64,
    /// Chamber-B pressure, Pa.
    pub p_b: f64,
}

/// One 1 ms sample of a simulated run.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SimSample {
    /// Sample index, 0 for the initial sample.
    pub k: u64,
    /// Time, s.
    pub t: f64,
    /// Measured position, m.
    pub y_meas: f64,
    /// Duties applied during the interval that ended at this sample (closed for `k = 0`).
    pub duties: Duties<f64>,
    /// Measured chamber-A pressure (validation only), Pa.
    pub p_a_meas: f64,
    /// Reference position, m.
    pub reference: f64,
    /// The true state.
    pub truth: TruthSample,
}

/// A streaming simulation; an iterator over [`SimSample`]s, `k = 0..=n`.
#[derive(Debug, Clone)]
pub struct Simulator {
    truth: TruthPlant,
    controller: TrackingController,
    reference: Reference,
    sensor: Sensor,
    state: TruthState,
    duties: Duties<f64>,
    /// The wear of the truth over the run, with the seed's truth at its start and the
    /// run's duration.
    drift: Option<(Drift, Params<f64>, f64)>,
    ts: f64,
    per_period: u64,
    k: u64,
    n: u64,
}

impl Scenario {
    /// Start a streaming simulation of this scenario.
    ///
    /// # Errors
    /// Any parameter or setting that cannot describe a physical run, or a scenario whose
    /// controller is fed by an observer ([`ParamError::FeedbackNeedsObservers`]: use
    /// [`simulate_fed_back`](Self::simulate_fed_back) and feed it the estimates).
    pub fn simulate(&self) -> Result<Simulator, ParamError> {
        if self.feedback != Feedback::Truth {
            return Err(ParamError::FeedbackNeedsObservers);
        }
        Simulator::new(self)
    }

    /// Start a streaming simulation whose controller the caller feeds, with
    /// [`Simulator::next_with`], whatever [`feedback`](Self::feedback) says (a sample
    /// stepped with `next` or `next_with(None)` feeds it the true state).
    ///
    /// # Errors
    /// Any parameter or setting that cannot describe a physical run.
    pub fn simulate_fed_back(&self) -> Result<Simulator, ParamError> {
        Simulator::new(self)
    }

    /// Check every parameter and setting, as [`simulate`](Self::simulate) does, without
    /// keeping the simulator: for commands that must validate before they open a file.
    ///
    /// # Errors
    /// As [`simulate`](Self::simulate).
    pub fn validate(&self) -> Result<(), ParamError> {
        Simulator::new(self).map(drop)
    }
}

impl Simulator {
    pub(crate) fn new(sc: &Scenario) -> Result<Self, ParamError> {
        sc.check()?;
        let truth_model = sc.true_params().validate()?;
        let nominal: Model<f64> = sc.nominal.validate()?;
        let h_max = sc.sample_period / f64::from(sc.truth_substeps);
        let truth = TruthPlant::new(truth_model, sc.plant, sc.load.clone(), sc.timing, sc.integrator, h_max)?;
        let state = TruthState { x: truth_model.rest_state(0.0), opening: Default::default() };
        Ok(Self {
            truth,
            controller: TrackingController::new(nominal, sc.controller, sc.timing.pwm_period)?,
            reference: Reference::new(sc.reference, sc.seed)?,
            sensor: Sensor::new(sc.sensor, sc.seed)?,
            state,
            duties: Duties::CLOSED,
            drift: sc.drift.map(|d| (d, sc.true_params(), sc.duration)),
            ts: sc.sample_period,
            per_period: libm::round(sc.timing.pwm_period / sc.sample_period) as u64,
            k: 0,
            n: sc.sample_count(),
        })
    }

    /// Number of samples this run yields in all (`n + 1`, with the initial one).
    pub fn len_total(&self) -> u64 {
        self.n + 1
    }

    /// The truth plant.
    pub fn truth(&self) -> &TruthPlant {
        &self.truth
    }

    /// The reference sequence the loop tracks (with the scenario's seed and jitter).
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    fn sample(&mut self, t: f64, duties: Duties<f64>) -> SimSample {
        let x: PlantState<f64> = self.state.x;
        let m = self.truth.model();
        let p_a = m.pressure_a(x.m_a, x.y);
        let p_b = m.pressure_b(x.m_b, x.y);
        SimSample {
            k: self.k,
            t,
            y_meas: self.sensor.position(t, x.y),
            duties,
            p_a_meas: self.sensor.pressure(p_a),
            reference: self.reference.at(t).0,
            truth: TruthSample { y: x.y, v: x.v, z: x.z, m_a: x.m_a, m_b: x.m_b, p_a, p_b },
        }
    }

    /// Collect the rest of the run into columns.
    pub fn collect_run(self) -> Run {
        let mut run = Run::with_capacity(usize::try_from(self.n + 1).unwrap_or(0));
        for s in self {
            run.push(&s);
        }
        run
    }
}

impl Simulator {
    /// The next sample, with the controller fed `feedback` instead of the true state if
    /// given (it uses it at the start of each PWM period; see [`Feedback`]).
    pub fn next_with(&mut self, feedback: Option<&PlantState<f64>>) -> Option<SimSample> {
        if self.k > self.n {
            return None;
        }
        if self.k == 0 {
            let s = self.sample(0.0, Duties::CLOSED);
            self.k = 1;
            return Some(s);
        }
        let j = self.k - 1;
        let t_a = j as f64 * self.ts;
        let t_b = self.k as f64 * self.ts;
        // Duties are latched at the start of each PWM period from the true state.
        let period_index = j / self.per_period;
        let period_start = (period_index * self.per_period) as f64 * self.ts;
        if j.is_multiple_of(self.per_period) {
            let fed = feedback.unwrap_or(&self.state.x);
            self.duties = self.controller.duties(fed, &self.reference, t_a);
        }
        let duties = self.duties;
        if let Some((drift, start, duration)) = &self.drift {
            // A wearing clutch: the load and damping of the middle of this sample interval.
            let p = drift.at(start, 0.5 * (t_a + t_b), *duration);
            self.truth.retune(p.theta, p.d);
        }
        self.truth.advance(&mut self.state, t_a, t_b, duties, period_start);
        let s = self.sample(t_b, duties);
        self.k += 1;
        Some(s)
    }
}

impl Iterator for Simulator {
    type Item = SimSample;

    fn next(&mut self) -> Option<SimSample> {
        self.next_with(None)
    }

    fn size_hint(&self) -> (usize, Option<usize>) {
        let left = usize::try_from((self.n + 1).saturating_sub(self.k)).unwrap_or(usize::MAX);
        (left, Some(left))
    }
}

/// The columns of a [`Run`]: `(name, unit, description, |s| value of a sample)`, one line
/// per column (the Python `Run` takes its names from here).
macro_rules! run_columns {
    ($(($name:ident, $unit:literal, $doc:literal, |$s:ident| $get:expr)),* $(,)?) => {
        /// A whole run in columns, one `Vec` per signal of [`SimSample`].
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct Run {
            $(
                #[doc = concat!($doc, " (", $unit, ").")]
                pub $name: Vec<f64>,
            )*
        }

        impl Run {
            /// The column names, in order.
            pub const FIELDS: &'static [&'static str] = &[$(stringify!($name)),*];

            fn with_capacity(n: usize) -> Self {
                Self { $($name: Vec::with_capacity(n)),* }
            }

            /// Append one sample.
            pub fn push(&mut self, sample: &SimSample) {
                $(self.$name.push((|$s: &SimSample| $get)(sample));)*
            }

            /// The columns by name, in the order of [`FIELDS`](Self::FIELDS).
            pub fn into_named(self) -> Vec<(&'static str, Vec<f64>)> {
                vec![$((stringify!($name), self.$name)),*]
            }
        }
    };
}

run_columns! {
    (t, "s", "sample time", |s| s.t),
    (y_meas, "m", "measured position", |s| s.y_meas),
    (u_supp, "-", "supply duty applied during the interval that ended at the sample", |s| s.duties.supp),
    (u_ex, "-", "exhaust duty applied during the interval that ended at the sample", |s| s.duties.ex),
    (p_a_meas, "Pa", "measured chamber-A pressure (validation only)", |s| s.p_a_meas),
    (reference, "m", "reference position", |s| s.reference),
    (y, "m", "true position", |s| s.truth.y),
    (v, "m/s", "true velocity", |s| s.truth.v),
    (z, "-", "true LuGre state", |s| s.truth.z),
    (m_a, "kg", "true chamber-A air mass", |s| s.truth.m_a),
    (m_b, "kg", "true chamber-B air mass", |s| s.truth.m_b),
    (p_a, "Pa", "true chamber-A pressure", |s| s.truth.p_a),
    (p_b, "Pa", "true chamber-B pressure", |s| s.truth.p_b),
}

impl Run {
    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// True if there are no samples.
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }
}

/// Running summary of a simulation: tracking error and pressure range.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RunSummary {
    /// Samples seen.
    pub samples: u64,
    /// RMS of `reference - y` (true position), m.
    pub rms_tracking: f64,
    /// Largest `|reference - y|`, m.
    pub max_tracking: f64,
    /// Smallest and largest true chamber-A pressure, Pa.
    pub p_a_range: (f64, f64),
    /// Smallest and largest true chamber-B pressure, Pa.
    pub p_b_range: (f64, f64),
    sum_sq: f64,
}

impl Default for RunSummary {
    fn default() -> Self {
        Self {
            samples: 0,
            rms_tracking: 0.0,
            max_tracking: 0.0,
            p_a_range: (f64::INFINITY, f64::NEG_INFINITY),
            p_b_range: (f64::INFINITY, f64::NEG_INFINITY),
            sum_sq: 0.0,
        }
    }
}

impl RunSummary {
    /// Add one sample.
    pub fn add(&mut self, s: &SimSample) {
        let e = s.reference - s.truth.y;
        self.samples += 1;
        self.sum_sq += e * e;
        self.rms_tracking = (self.sum_sq / self.samples as f64).sqrt();
        self.max_tracking = self.max_tracking.max(e.abs());
        self.p_a_range = (self.p_a_range.0.min(s.truth.p_a), self.p_a_range.1.max(s.truth.p_a));
        self.p_b_range = (self.p_b_range.0.min(s.truth.p_b), self.p_b_range.1.max(s.truth.p_b));
    }
}
