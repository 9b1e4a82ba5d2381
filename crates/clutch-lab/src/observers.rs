//! A plain set of named observers fed one stream of samples: what replay, the experiment
//! and the studies share.

use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};

use clutch_recording::is_estimate_name;

/// One named observer: its name is the channel of its estimates (`/estimate/<name>`).
#[derive(Debug, Clone, PartialEq)]
pub struct ObserverSpec {
    /// Name, used as the channel name of its estimates (`/estimate/<name>`).
    pub name: String,
    /// Configuration (order, gains, initial estimates, ...).
    pub config: Config<f64>,
}

impl ObserverSpec {
    /// An observer called `name` with `config`.
    pub fn new(name: impl Into<String>, config: Config<f64>) -> Self {
        Self { name: name.into(), config }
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
        s.config.validate().map_err(|source| ObserverError::Config { name: s.name.clone(), source })?;
    }
    Ok(())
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
            (None | Some(Base::Default), None) => Config::default(),
            (Some(Base::Paper), None) => Config::paper(),
            (None | Some(Base::Default), Some(v)) => serde_json::from_value(v).map_err(context)?,
            (Some(Base::Paper), Some(v)) => {
                let mut merged = serde_json::to_value(Config::<f64>::paper()).map_err(context)?;
                merge(&mut merged, v);
                serde_json::from_value(merged).map_err(context)?
            }
        };
        Ok(ObserverSpec { name, config })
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

/// Named observers over one stream of samples, each started from the same first sample.
#[derive(Debug, Clone)]
pub struct ObserverSet {
    specs: Vec<ObserverSpec>,
    observers: Vec<Observer<f64>>,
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
                Observer::new(s.config, *first).map_err(|source| ObserverError::Config { name: s.name.clone(), source })
            })
            .collect::<Result<Vec<_>, _>>()?;
        let estimates = observers.iter().map(Observer::estimate).collect();
        Ok(Self { specs: specs.to_vec(), observers, estimates })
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

    /// Observer `i`, in spec order.
    pub fn observer(&self, i: usize) -> Option<&Observer<f64>> {
        self.observers.get(i)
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
