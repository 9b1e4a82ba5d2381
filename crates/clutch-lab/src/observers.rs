//! A plain set of named observers fed one stream of samples: what replay, the experiment
//! and the studies share.

use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};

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

/// An observer that cannot start.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[error("observer {name}: {source}")]
pub struct ObserverError {
    /// Observer name.
    pub name: String,
    /// What is wrong.
    pub source: ConfigError,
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
    /// The first observer whose configuration or first sample is invalid.
    pub fn start(specs: &[ObserverSpec], first: &Sample<f64>) -> Result<Self, ObserverError> {
        let observers = specs
            .iter()
            .map(|s| Observer::new(s.config, *first).map_err(|source| ObserverError { name: s.name.clone(), source }))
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
