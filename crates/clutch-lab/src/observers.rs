//! A plain set of named observers fed one stream of samples: what replay, the experiment
//! and the studies share.

use clutch_model::{Model, Params};
use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};

use crate::ukf::{Ukf, UkfConfig};

use crate::recording::is_estimate_name;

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
}

/// What of a simulated run's own truth an oracle observer is given, per run: in a family
/// of trucks each seed's drawn truth.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Oracle {
    /// The load weights and damping: `params.theta`, `params.d`, `theta0`, `d0` set to the
    /// truth's (at the start of a wearing run).
    pub load: bool,
    /// The calibration: `params.c_supp`, `params.c_ex`, `params.f` and `params.k_z` set to
    /// the truth's.
    pub calibration: bool,
}

impl Oracle {
    /// True if the observer is given anything of the truth.
    pub fn any(&self) -> bool {
        self.load || self.calibration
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
        if self.calibration {
            c.params.c_supp = truth.c_supp;
            c.params.c_ex = truth.c_ex;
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
                "calibration" => o.calibration = true,
                other => return Err(format!("unknown part of the truth {other:?}: expected load, calibration")),
            }
        }
        Ok(o)
    }
}

impl ObserverSpec {
    /// An observer called `name` with `config`.
    pub fn new(name: impl Into<String>, config: Config<f64>) -> Self {
        Self { name: name.into(), config, oracle: Oracle::default(), ukf: None }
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

    /// The four observers of the paper's comparison: full and reduced order, each from the
    /// two initial conditions of Fig. 5 (`theta0 = (10, 10), D0 = 50` and
    /// `theta0 = (1, 1), D0 = 5000`), on top of `base`: `full_ic1`, `reduced_ic1`,
    /// `full_ic2`, `reduced_ic2`.
    pub fn paper_set(base: &Config<f64>) -> Vec<Self> {
        let mut v = Vec::new();
        for (tag, theta0, d0) in [("ic1", [10.0, 10.0], 50.0), ("ic2", [1.0, 1.0], 5000.0)] {
            for order in [Order::Full, Order::Reduced] {
                v.push(Self::new(format!("{}_{tag}", order.name()), Config { order, theta0, d0, ..*base }));
            }
        }
        v
    }
}

/// The observers `clutch reproduce` compares: the paper's four ([`ObserverSpec::paper_set`]
/// of [`Config::paper`]) and the project's default from both initial conditions,
/// `default_ic1` and `default_ic2`.
pub fn comparison_set() -> Vec<ObserverSpec> {
    let mut v = ObserverSpec::paper_set(&Config::paper());
    let d = Config::default();
    v.push(ObserverSpec::new("default_ic1", d));
    v.push(ObserverSpec::new("default_ic2", Config { theta0: [1.0, 1.0], d0: 5000.0, ..d }));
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

/// The observers of a JSON configuration file, the format of `clutch replay --config`
/// (README.md): one [`Config`] for every observer the command line names, or
/// `{"observers": [{"name": .., "base": "paper", "config": {..}}, ..]}`. Missing fields take
/// those of the entry's `base`: `"default"` ([`Config::default`], also without `base`) or
/// `"paper"` ([`Config::paper`]); an unknown field at any level is an error that names it.
#[derive(Debug, Clone, PartialEq)]
pub enum ConfigFile {
    /// One configuration for every observer.
    One {
        /// The configuration (boxed: it is large beside the other variant).
        config: Box<Config<f64>>,
        /// Whether the file sets `order` (which the observer names then cannot decide).
        sets_order: bool,
    },
    /// Named observers, each with its own configuration.
    Named(Vec<ObserverSpec>),
}

/// The configuration an entry of a [`ConfigFile`] starts from.
#[derive(Debug, Clone, Copy, Default, serde::Deserialize)]
#[serde(rename_all = "lowercase")]
enum Base {
    /// [`Config::default`].
    #[default]
    Default,
    /// [`Config::paper`].
    Paper,
    /// The unscented Kalman filter peer ([`Ukf`]) with [`UkfConfig::default`] noise, on the
    /// model and initial values of [`Config::default`].
    Ukf,
}

/// One entry of the `observers` list of a [`ConfigFile`].
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedEntry {
    name: String,
    #[serde(default)]
    base: Option<Base>,
    #[serde(default)]
    config: Option<serde_json::Value>,
    /// An oracle for error budgets: the parts of each simulated run's truth it is given
    /// (`"load"`, `"calibration"`).
    #[serde(default)]
    truth: Vec<String>,
    /// The noise model of a `"ukf"` entry, its fields over [`UkfConfig::default`].
    #[serde(default)]
    ukf: Option<serde_json::Value>,
}

/// True for the JSON of an enum variant with data, `{"Travel": {..}}`: one key, capitalised.
fn is_variant(m: &serde_json::Map<String, serde_json::Value>) -> bool {
    m.len() == 1 && m.keys().all(|k| k.starts_with(|c: char| c.is_ascii_uppercase()))
}

/// `patch` laid over `base`: structs merged field by field; an enum variant (`"Measured"`,
/// `{"Travel": {..}}`) replaced by another variant and merged with the same one; anything
/// else replaced.
fn merge(base: &mut serde_json::Value, patch: serde_json::Value) {
    match (base, patch) {
        (serde_json::Value::Object(b), serde_json::Value::Object(p))
            if !(is_variant(&p) && (!is_variant(b) || b.keys().ne(p.keys()))) =>
        {
            for (k, v) in p {
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v),
                    None => {
                        b.insert(k, v);
                    }
                }
            }
        }
        (slot, v) => *slot = v,
    }
}

impl NamedEntry {
    /// The entry's configuration: its `config` over its `base`.
    fn config(self) -> Result<ObserverSpec, String> {
        let name = self.name;
        let context = |e: serde_json::Error| format!("observer {name:?}: {e}");
        let config = match (self.base, self.config) {
            (None | Some(Base::Default | Base::Ukf), None) => Config::default(),
            (Some(Base::Paper), None) => Config::paper(),
            (None | Some(Base::Default | Base::Ukf), Some(v)) => serde_json::from_value(v).map_err(context)?,
            (Some(Base::Paper), Some(v)) => {
                let mut merged = serde_json::to_value(Config::<f64>::paper()).map_err(context)?;
                merge(&mut merged, v);
                serde_json::from_value(merged).map_err(context)?
            }
        };
        let ukf = match (self.base, self.ukf) {
            (Some(Base::Ukf), None) => Some(UkfConfig::default()),
            (Some(Base::Ukf), Some(v)) => Some(serde_json::from_value(v).map_err(context)?),
            (_, None) => None,
            (_, Some(_)) => {
                return Err(format!("observer {name:?}: \"ukf\" noise settings need \"base\": \"ukf\""));
            }
        };
        let oracle = Oracle::from_names(&self.truth).map_err(|e| format!("observer {name:?}: {e}"))?;
        Ok(ObserverSpec { name, config, oracle, ukf })
    }
}

/// The `{"observers": [..]}` form of a [`ConfigFile`].
#[derive(Debug, serde::Deserialize)]
#[serde(deny_unknown_fields)]
struct NamedList {
    observers: Vec<NamedEntry>,
}

impl ConfigFile {
    /// Parse the JSON `text`. Names and configurations are not validated here (see
    /// [`validate`]).
    ///
    /// # Errors
    /// Text that is not JSON, a value of the wrong type, an unknown field (named, with its
    /// line and column) or an empty observer list.
    pub fn from_json(text: &str) -> Result<Self, String> {
        let value: serde_json::Value = serde_json::from_str(text).map_err(|e| e.to_string())?;
        if value.get("observers").is_some() {
            let list: NamedList = serde_json::from_str(text).map_err(|e| e.to_string())?;
            if list.observers.is_empty() {
                return Err("the observer list is empty".to_owned());
            }
            Ok(Self::Named(list.observers.into_iter().map(NamedEntry::config).collect::<Result<_, _>>()?))
        } else {
            let config = Box::new(serde_json::from_str(text).map_err(|e| e.to_string())?);
            Ok(Self::One { config, sets_order: value.get("order").is_some() })
        }
    }
}

/// One running estimator of a set: the adaptive observer or the UKF peer.
#[derive(Debug, Clone)]
enum Estimator {
    Observer(Observer<f64>),
    Ukf(Box<Ukf>),
}

impl Estimator {
    fn start(spec: &ObserverSpec, first: &Sample<f64>) -> Result<Self, ConfigError> {
        match &spec.ukf {
            None => Observer::new(spec.config, *first).map(Self::Observer),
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

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_observer::{Discretisation, FrictionSpeed, Gating};

    fn named(text: &str) -> Vec<ObserverSpec> {
        match ConfigFile::from_json(text) {
            Ok(ConfigFile::Named(v)) => v,
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn entries_start_from_their_base() {
        let v = named(
            r#"{"observers": [
                {"name": "d"},
                {"name": "p", "base": "paper"},
                {"name": "p2", "base": "paper", "config": {"theta0": [1, 1], "d0": 5000, "order": "Reduced"}},
                {"name": "p3", "base": "paper", "config": {"gains": {"l_v": 3000}, "schedule": null,
                    "friction": {"speed": {"Filtered": {"tau": 0.005, "dead_band": 0.01}}},
                    "discretisation": {"PaperImpulse": {"substeps": 10}}, "gating": {"Travel": {"window": 30}}}},
                {"name": "d2", "base": "default", "config": {"d0": 60}}
            ]}"#,
        );
        assert_eq!(v[0].config, Config::default());
        assert_eq!(v[1].config, Config::paper());
        let p = Config::<f64>::paper();
        assert_eq!(v[2].config, Config { theta0: [1.0, 1.0], d0: 5000.0, order: Order::Reduced, ..p });
        let c = v[3].config;
        assert_eq!(c.gains.l_v, 3000.0);
        assert_eq!(c.gains.l_m, p.gains.l_m);
        assert!(c.schedule.is_none());
        assert_eq!(c.friction.speed, FrictionSpeed::Filtered { tau: 0.005, dead_band: 0.01 });
        assert_eq!(c.friction.drive, p.friction.drive);
        assert_eq!(c.discretisation, Discretisation::PaperImpulse { substeps: 10 });
        match (c.gating, p.gating) {
            (Gating::Travel { window, min_travel }, Gating::Travel { min_travel: m, .. }) => {
                assert_eq!((window, min_travel), (30, m));
            }
            other => panic!("{other:?}"),
        }
        assert_eq!(v[4].config, Config { d0: 60.0, ..Config::default() });
    }

    #[test]
    fn a_bad_base_or_field_is_an_error_that_names_it() {
        let e = ConfigFile::from_json(r#"{"observers": [{"name": "x", "base": "kalman"}]}"#).unwrap_err();
        assert!(e.contains("kalman"), "{e}");
        let e = ConfigFile::from_json(r#"{"observers": [{"name": "x", "base": "paper", "config": {"gainz": {}}}]}"#)
            .unwrap_err();
        assert!(e.contains("gainz") && e.contains("observer \"x\""), "{e}");
    }
}
