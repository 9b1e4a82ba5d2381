//! Named observers: [`ObserverSpec`], the sets the project compares, [`ObserverSet`] (a
//! plain set of named observers fed one stream of samples: what replay, the experiment and
//! the studies share), the `--config` file format ([`ConfigFile`]) and how the options of a
//! command select observers ([`ObserverSelection`]).

mod config_file;
mod selection;

pub use config_file::ConfigFile;
pub use selection::{ObserverSelection, SelectionError};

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
