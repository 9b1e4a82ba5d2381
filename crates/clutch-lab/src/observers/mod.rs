//! Named observers: [`ObserverSpec`], the sets the project compares, [`ObserverSet`] (a
//! plain set of named observers fed one stream of samples: what replay, the experiment and
//! the studies share), the `--config` file format ([`ConfigFile`]) and how the options of a
//! command select observers ([`ObserverSelection`]).

mod config_file;
mod selection;

pub use config_file::{config_over, modernise, old_spellings, ConfigFile};
pub use selection::{renamed, ObserverSelection, SelectionError};

use clutch_model::{Model, Params};
use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};
use clutch_recording::is_estimate_name;

use crate::ukf::{Ukf, UkfConfig};

/// One named observer: its name is the channel of its estimates (`/estimate/<name>`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverSpec {
    /// Name, used as the channel name of its estimates (`/estimate/<name>`).
    pub name: String,
    /// Configuration (order, gains, initial estimates, ...).
    pub config: Config<f64>,
    /// What of a simulated run's truth the observer is given: nothing for an estimator. An
    /// oracle exists for error budgets only (what the structure achieves when it knows a
    /// parameter), and its results say so.
    pub oracle: Oracle,
    /// `Some` for the unscented Kalman filter peer ([`Ukf`]) with this noise model instead
    /// of the adaptive observer; it takes its nominal model, sample period, sub-steps, input
    /// policy and initial `theta0`, `D0` from `config`.
    pub ukf: Option<UkfConfig>,
    /// `Some` for an observer whose nominal model a study calibrates per run
    /// ([`Calibrated`]): on a second run of the same truck, then scored on this one.
    pub calibrated: Option<Calibrated>,
}

/// How a study calibrates an observer's nominal model for each run: it simulates a second
/// run of the same truck (the run's own truth; another seed, so another sensor noise and
/// reference jitter: seed + [`CALIBRATION_SEED_OFFSET`]; no wear), calibrates `parameters`
/// on its recording ([`crate::calibration`]) and starts the observer from the calibrated
/// model (`params`, and unless `initial` says otherwise with `theta0`, `d0` the calibrated
/// `theta`, `D`). An honest estimator: it sees measurements only, of another run.
#[derive(Debug, Clone, PartialEq)]
pub struct Calibrated {
    /// Which outputs the calibration compares.
    pub pressure: crate::calibration::PressureUse,
    /// The parameters it estimates.
    pub parameters: Vec<crate::calibration::Parameter>,
    /// Where the observer's load weights and damping start.
    pub initial: CalibratedStart,
}

/// Where an observer calibrated per run starts its load weights and damping.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum CalibratedStart {
    /// At the calibrated `theta`, `D` (an ECU starts from its stored calibration).
    #[default]
    Calibrated,
    /// At the configuration's `theta0`, `d0`: only the calibrated model is taken, so that
    /// the adaptation must find the load from the initial conditions of the paper.
    Configured,
}

impl CalibratedStart {
    /// The names of the choices, as an observers file spells them.
    pub const NAMES: [&'static str; 2] = ["calibrated", "configured"];

    /// The choice called `name` (one of [`NAMES`](Self::NAMES)).
    ///
    /// # Errors
    /// Any other name, with the list.
    pub fn from_name(name: &str) -> Result<Self, String> {
        match name {
            "calibrated" => Ok(Self::Calibrated),
            "configured" => Ok(Self::Configured),
            other => Err(format!("initial {other:?}: expected {}", Self::NAMES.join(", "))),
        }
    }
}

/// The seed of a study's calibration run is the scored run's seed plus this.
pub const CALIBRATION_SEED_OFFSET: u64 = 1_000_000;

impl Calibrated {
    /// `config` with the calibrated model `params`, started as `initial` says.
    pub fn apply(&self, config: &Config<f64>, params: &Params<f64>) -> Config<f64> {
        match self.initial {
            CalibratedStart::Calibrated => Config { params: *params, theta0: params.theta, d0: params.d, ..*config },
            CalibratedStart::Configured => Config { params: *params, ..*config },
        }
    }

    /// True if `other` calibrates the same way (the same fit serves both).
    pub fn same_fit(&self, other: &Self) -> bool {
        self.pressure == other.pressure && self.parameters == other.parameters
    }
}

/// What of a simulated run's own truth an oracle observer is given, per run: in a family
/// of trucks each seed's drawn truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Oracle {
    /// The load weights and damping: `params.theta`, `params.d`, `theta0`, `d0` set to the
    /// truth's (at the start of a wearing run).
    pub load: bool,
    /// The supply valve's calibration: `params.c_supp` set to the truth's.
    pub supply: bool,
    /// The exhaust valve's calibration: `params.c_ex` set to the truth's.
    pub exhaust: bool,
    /// The friction calibration: `params.f` and `params.k_z` set to the truth's.
    pub friction: bool,
}

impl Oracle {
    /// True if the observer is given anything of the truth.
    pub fn any(&self) -> bool {
        self.load || self.calibration()
    }

    /// True if the observer is given any of the calibration (a conductance or friction).
    pub fn calibration(&self) -> bool {
        self.supply || self.exhaust || self.friction
    }

    /// `config` given the parts of the truth `truth` this oracle names.
    pub fn apply(&self, config: &Config<f64>, truth: &Params<f64>) -> Config<f64> {
        let mut c = *config;
        if self.load {
            c.params.theta = truth.theta;
            c.params.d = truth.d;
            c.theta0 = truth.theta;
            c.d0 = truth.d;
        }
        if self.supply {
            c.params.c_supp = truth.c_supp;
        }
        if self.exhaust {
            c.params.c_ex = truth.c_ex;
        }
        if self.friction {
            c.params.f = truth.f;
            c.params.k_z = truth.k_z;
        }
        c
    }

    /// The parts named as the `truth` list of an observers file spells them.
    fn from_names(names: &[String]) -> Result<Self, String> {
        let mut o = Self::default();
        for n in names {
            match n.as_str() {
                "load" => o.load = true,
                "calibration" => (o.supply, o.exhaust, o.friction) = (true, true, true),
                "conductances" => (o.supply, o.exhaust) = (true, true),
                "supply" => o.supply = true,
                "exhaust" => o.exhaust = true,
                "friction" => o.friction = true,
                other => {
                    return Err(format!(
                        "unknown part of the truth {other:?}: expected load, calibration, conductances, supply, exhaust, friction"
                    ))
                }
            }
        }
        Ok(o)
    }
}

impl ObserverSpec {
    /// An observer called `name` with `config`.
    pub fn new(name: impl Into<String>, config: Config<f64>) -> Self {
        Self { name: name.into(), config, oracle: Oracle::default(), ukf: None, calibrated: None }
    }

    /// The unscented Kalman filter peer called `name` with the noise model `noise`, on the
    /// nominal model and initial values of `config`.
    pub fn ukf(name: impl Into<String>, config: Config<f64>, noise: UkfConfig) -> Self {
        Self { ukf: Some(noise), ..Self::new(name, config) }
    }

    /// This observer as it runs on a simulation whose truth is `truth`: its configuration
    /// with what its [`Oracle`] names of the truth, itself otherwise.
    pub fn for_truth(&self, truth: &Params<f64>) -> Self {
        Self { config: self.oracle.apply(&self.config, truth), ..self.clone() }
    }

    /// The four observers of the paper's comparison on top of `base`, named `prefix` with
    /// the suffixes of [`named`]: full and reduced order, each from the two initial
    /// conditions of Fig. 5 ([`IC1`], [`IC2`]): `prefix`, `prefix_reduced`, `prefix_ic2`,
    /// `prefix_reduced_ic2`.
    pub fn paper_set(prefix: &str, base: &Config<f64>) -> Vec<Self> {
        let mut v = Vec::new();
        for ic in [IC1, IC2] {
            for order in [Order::Full, Order::Reduced] {
                v.push(Self::new(variant_name(prefix, order, ic == IC2), with_initial(base, order, ic)));
            }
        }
        v
    }
}

/// The first initial condition of the paper's Fig. 5: `theta0 = (10, 10)`, `D0 = 50`.
pub const IC1: ([f64; 2], f64) = ([10.0, 10.0], 50.0);
/// The second initial condition of the paper's Fig. 5: `theta0 = (1, 1)`, `D0 = 5000`.
pub const IC2: ([f64; 2], f64) = ([1.0, 1.0], 5000.0);

/// The configurations every command, Python and the documents call by one name.
pub const BASES: [&str; 2] = ["default", "paper"];

/// The name of a variant of `prefix`: `_reduced` for the reduced order, `_ic2` for the
/// second initial condition ([`IC2`]), in that order.
pub fn variant_name(prefix: &str, order: Order, ic2: bool) -> String {
    let reduced = if order == Order::Reduced { "_reduced" } else { "" };
    let ic = if ic2 { "_ic2" } else { "" };
    format!("{prefix}{reduced}{ic}")
}

/// `base` of `order` from the initial condition `ic`.
fn with_initial(base: &Config<f64>, order: Order, ic: ([f64; 2], f64)) -> Config<f64> {
    Config { order, theta0: ic.0, d0: ic.1, ..*base }
}

/// The configuration a name stands for: `<base>[_reduced][_ic2]`, where `base` is
/// `default` ([`Config::default`]), `paper` ([`Config::paper`]) or `config` (`config`, a
/// user's file, when given), `_reduced` the reduced order (else the base's own order) and
/// `_ic2` the second initial condition ([`IC2`]); without `_ic2` the base's own initial
/// values. `None` for any other name.
pub fn named(name: &str, config: Option<&Config<f64>>) -> Option<Config<f64>> {
    let (rest, ic2) = match name.strip_suffix("_ic2") {
        Some(rest) => (rest, true),
        None => (name, false),
    };
    let (base, order) = match rest.strip_suffix("_reduced") {
        Some(base) => (base, Order::Reduced),
        None => (rest, Order::Full),
    };
    let base = match base {
        "default" => Config::default(),
        "paper" => Config::paper(),
        "config" => *config?,
        _ => return None,
    };
    // `config` without `_reduced` is the file's configuration as it is, its order included.
    let order = if order == Order::Reduced { order } else { base.order };
    let c = Config { order, ..base };
    Some(if ic2 { with_initial(&c, order, IC2) } else { c })
}

/// The observers `clutch reproduce` compares: the paper's four ([`ObserverSpec::paper_set`]
/// of [`Config::paper`], `paper`, `paper_reduced`, `paper_ic2`, `paper_reduced_ic2`) and
/// the project's default from both initial conditions, `default` and `default_ic2`.
pub fn comparison_set() -> Vec<ObserverSpec> {
    let mut v = ObserverSpec::paper_set("paper", &Config::paper());
    let d = Config::default();
    v.push(ObserverSpec::new("default", d));
    v.push(ObserverSpec::new("default_ic2", with_initial(&d, Order::Full, IC2)));
    v
}

/// A set of observers that cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ObserverError {
    /// One observer's configuration (or the first sample) is unusable.
    #[error("observer {name}: {source}")]
    Config {
        /// Observer name.
        name: String,
        /// What is wrong.
        source: ConfigError,
    },
    /// Two observers have the same name, so their estimates would share one channel.
    #[error("observer name {name:?} is given twice: each observer needs its own channel /estimate/<name>")]
    DuplicateName {
        /// The name.
        name: String,
    },
    /// An oracle (given the run's truth) where there is no simulated truth to give it.
    #[error("observer {name:?} is given the truth of a simulated run (\"truth\" in its entry): a replay has no simulated truth to give it")]
    Oracle {
        /// The name.
        name: String,
    },
    /// A name that cannot form the topic `/estimate/<name>`.
    #[error("observer name {name:?} is not 1 to 64 ASCII letters, digits, '_', '-' or '.'")]
    InvalidName {
        /// The name.
        name: String,
    },
}

/// Check everything about `specs` that does not need a sample: every name forms a topic
/// (`/estimate/<name>`), no name is given twice, every configuration validates. Commands
/// call it before they open a file; [`ObserverSet::start`] calls it too.
///
/// # Errors
/// The first name or configuration that is unusable.
pub fn validate(specs: &[ObserverSpec]) -> Result<(), ObserverError> {
    check_names(specs)?;
    for s in specs {
        let named = |source| ObserverError::Config { name: s.name.clone(), source };
        s.config.validate().map_err(named)?;
        if let Some(u) = &s.ukf {
            u.validate().map_err(named)?;
        }
    }
    Ok(())
}

/// Refuse oracles (observers given a simulated run's truth) where the samples are not
/// simulated: replays of recordings.
///
/// # Errors
/// The first oracle of `specs`.
pub fn refuse_oracles(specs: &[ObserverSpec]) -> Result<(), ObserverError> {
    match specs.iter().find(|s| s.oracle.any()) {
        Some(s) => Err(ObserverError::Oracle { name: s.name.clone() }),
        None => Ok(()),
    }
}

/// Every name forms a topic and none is given twice.
fn check_names(specs: &[ObserverSpec]) -> Result<(), ObserverError> {
    let mut seen = std::collections::BTreeSet::new();
    for s in specs {
        if !is_estimate_name(&s.name) {
            return Err(ObserverError::InvalidName { name: s.name.clone() });
        }
        if !seen.insert(s.name.as_str()) {
            return Err(ObserverError::DuplicateName { name: s.name.clone() });
        }
    }
    Ok(())
}

/// One running estimator of a set: the adaptive observer or the UKF peer.
#[derive(Debug, Clone)]
enum Estimator {
    Observer(Box<Observer<f64>>),
    Ukf(Box<Ukf>),
}

impl Estimator {
    fn start(spec: &ObserverSpec, first: &Sample<f64>) -> Result<Self, ConfigError> {
        match &spec.ukf {
            None => Observer::new(spec.config, *first).map(|o| Self::Observer(Box::new(o))),
            Some(noise) => Ukf::new(&spec.config, *noise, *first).map(|u| Self::Ukf(Box::new(u))),
        }
    }

    fn update(&mut self, sample: &Sample<f64>) -> Estimate<f64> {
        match self {
            Self::Observer(o) => o.update(sample),
            Self::Ukf(u) => u.update(sample),
        }
    }

    fn estimate(&self) -> Estimate<f64> {
        match self {
            Self::Observer(o) => o.estimate(),
            Self::Ukf(u) => u.estimate(),
        }
    }
}

/// Named observers over one stream of samples, each started from the same first sample.
#[derive(Debug, Clone)]
pub struct ObserverSet {
    specs: Vec<ObserverSpec>,
    observers: Vec<Estimator>,
    models: Vec<Model<f64>>,
    estimates: Vec<Estimate<f64>>,
}

impl ObserverSet {
    /// Start every observer from the first sample.
    ///
    /// # Errors
    /// As [`validate`], or the first observer that cannot start from this sample.
    pub fn start(specs: &[ObserverSpec], first: &Sample<f64>) -> Result<Self, ObserverError> {
        // The configurations are validated by `Observer::new`.
        check_names(specs)?;
        let observers = specs
            .iter()
            .map(|s| {
                Estimator::start(s, first).map_err(|source| ObserverError::Config { name: s.name.clone(), source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let models = specs
            .iter()
            .map(|s| s.config.params.validate())
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| ObserverError::Config { name: String::new(), source: e.into() })?;
        let estimates = observers.iter().map(Estimator::estimate).collect();
        Ok(Self { specs: specs.to_vec(), observers, models, estimates })
    }

    /// Feed the next sample to every observer; their estimates, in the order of the specs.
    pub fn update(&mut self, sample: &Sample<f64>) -> &[Estimate<f64>] {
        for (obs, e) in self.observers.iter_mut().zip(&mut self.estimates) {
            *e = obs.update(sample);
        }
        &self.estimates
    }

    /// The latest estimates (the initial ones before the first update), in spec order.
    pub fn estimates(&self) -> &[Estimate<f64>] {
        &self.estimates
    }

    /// The nominal model of observer `i`, in spec order.
    pub fn model(&self, i: usize) -> Option<&Model<f64>> {
        self.models.get(i)
    }

    /// The observers' specs.
    pub fn specs(&self) -> &[ObserverSpec] {
        &self.specs
    }

    /// The latest estimate of each observer with its name.
    pub fn named(&self) -> impl Iterator<Item = (&str, &Estimate<f64>)> {
        self.specs.iter().map(|s| s.name.as_str()).zip(&self.estimates)
    }
}
