//! [`ObserverSelection`]: which observers a command runs, from the options that name them
//! (`--observers`, `--theta0`, `--d0`, `--config` of the `clutch` program), and how those
//! options combine.

use std::path::PathBuf;

use clutch_observer::{Config, Order};

use super::{validate, ConfigFile, ObserverError, ObserverSpec};

/// Why the observers of an [`ObserverSelection`] cannot be run.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum SelectionError {
    /// The configuration file cannot be read.
    #[error("{}: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The configuration file is not a [`ConfigFile`].
    #[error("{}: {detail}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// What is wrong, with its line and column.
        detail: String,
    },
    /// A file that names its observers, and an option that would apply to all of them.
    #[error("{}: names its observers, so {option} cannot be given too", path.display())]
    NamedWithOption {
        /// The file.
        path: PathBuf,
        /// The option (`--observers`, `--theta0`, `--d0`).
        option: &'static str,
    },
    /// A single configuration that sets the order, which the observer names decide.
    #[error(
        "{}: sets `order`, which --observers decides; give observers with their own orders as \
         {{\"observers\": [{{\"name\": .., \"config\": {{..}}}}]}}",
        path.display()
    )]
    SetsOrder {
        /// The file.
        path: PathBuf,
    },
    /// `--observers none` with settings for observers.
    #[error("--observers none runs no observer: --theta0, --d0 and --config do not apply")]
    NoneWithSettings,
    /// An observer name that is not an order.
    #[error("unknown observer {name:?} (expected one of: {})", Order::NAMES.join(", "))]
    UnknownObserver {
        /// The name given.
        name: String,
    },
    /// The observers are invalid (a name, a configuration).
    #[error(transparent)]
    Observer(#[from] ObserverError),
}

/// The observers a command runs, as its options name them.
///
/// Without a file, `names` are orders (`full`, `reduced`; default both), each observer
/// [`Config::default`] with `theta0` and `d0` over it; `["none"]` is no observer at all. A
/// file of one configuration replaces the default (it must leave the order to the names); a
/// file of named observers is the whole set, and then neither names nor `theta0` nor `d0`
/// may be given.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ObserverSelection {
    /// Observer names (`--observers`).
    pub names: Option<Vec<String>>,
    /// Initial load parameters (`--theta0`).
    pub theta0: Option<[f64; 2]>,
    /// Initial damping, N s/m (`--d0`).
    pub d0: Option<f64>,
    /// A [`ConfigFile`] (`--config`).
    pub config: Option<PathBuf>,
}

impl ObserverSelection {
    /// Whether nothing is selected (the command's own default applies).
    pub fn is_empty(&self) -> bool {
        self.names.is_none() && self.config.is_none() && self.theta0.is_none() && self.d0.is_none()
    }

    /// The observers, validated (names, configurations); `fallback` when nothing is
    /// selected.
    ///
    /// # Errors
    /// As [`specs`](Self::specs), or invalid `fallback` observers.
    pub fn specs_or(&self, fallback: impl FnOnce() -> Vec<ObserverSpec>) -> Result<Vec<ObserverSpec>, SelectionError> {
        if self.is_empty() {
            let specs = fallback();
            validate(&specs)?;
            return Ok(specs);
        }
        self.specs()
    }

    /// The observers, validated (names, configurations).
    ///
    /// # Errors
    /// A file that cannot be read or parsed, options that do not combine (see
    /// [`ObserverSelection`]), an unknown name, an invalid observer.
    pub fn specs(&self) -> Result<Vec<ObserverSpec>, SelectionError> {
        let file = match &self.config {
            None => None,
            Some(path) => {
                let text = std::fs::read_to_string(path)
                    .map_err(|source| SelectionError::Read { path: path.clone(), source })?;
                let file = ConfigFile::from_json(&text)
                    .map_err(|detail| SelectionError::Parse { path: path.clone(), detail })?;
                Some((path, file))
            }
        };
        let specs = match file {
            Some((path, ConfigFile::Named(specs))) => {
                let given = [
                    ("--observers", self.names.is_some()),
                    ("--theta0", self.theta0.is_some()),
                    ("--d0", self.d0.is_some()),
                ];
                if let Some((option, _)) = given.iter().find(|(_, given)| *given) {
                    return Err(SelectionError::NamedWithOption { path: path.clone(), option });
                }
                specs
            }
            one => {
                let mut base = Config::default();
                if let Some((path, ConfigFile::One { config, sets_order })) = one {
                    if sets_order {
                        return Err(SelectionError::SetsOrder { path: path.clone() });
                    }
                    base = *config;
                }
                if let Some(theta0) = self.theta0 {
                    base.theta0 = theta0;
                }
                if let Some(d0) = self.d0 {
                    base.d0 = d0;
                }
                let names = self.names.clone().unwrap_or_else(|| vec!["full".into(), "reduced".into()]);
                if names == ["none"] {
                    if self.theta0.is_some() || self.d0.is_some() || self.config.is_some() {
                        return Err(SelectionError::NoneWithSettings);
                    }
                    return Ok(Vec::new());
                }
                let mut specs = Vec::new();
                for name in names {
                    let order: Order =
                        name.parse().map_err(|_| SelectionError::UnknownObserver { name: name.clone() })?;
                    specs.push(ObserverSpec::new(name, Config { order, ..base }));
                }
                specs
            }
        };
        validate(&specs)?;
        Ok(specs)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn selection(names: &[&str]) -> ObserverSelection {
        ObserverSelection { names: Some(names.iter().map(|n| (*n).to_owned()).collect()), ..Default::default() }
    }

    #[test]
    fn names_are_orders_over_the_default_with_the_initial_values() {
        let s = ObserverSelection { theta0: Some([1.0, 2.0]), d0: Some(60.0), ..selection(&["reduced", "full"]) };
        let specs = s.specs().unwrap();
        let base = Config { theta0: [1.0, 2.0], d0: 60.0, ..Config::default() };
        assert_eq!(
            specs,
            [
                ObserverSpec::new("reduced", Config { order: Order::Reduced, ..base }),
                ObserverSpec::new("full", Config { order: Order::Full, ..base }),
            ]
        );
        let both = ObserverSelection { d0: Some(60.0), ..Default::default() }.specs().unwrap();
        assert_eq!(both.iter().map(|s| s.name.as_str()).collect::<Vec<_>>(), ["full", "reduced"]);
    }

    #[test]
    fn the_fallback_applies_only_to_an_empty_selection() {
        let fallback = || vec![ObserverSpec::new("mine", Config::paper())];
        assert_eq!(ObserverSelection::default().specs_or(fallback).unwrap(), fallback());
        assert_eq!(selection(&["full"]).specs_or(fallback).unwrap()[0].name, "full");
    }

    #[test]
    fn options_that_do_not_combine_are_errors_that_say_so() {
        let e = ObserverSelection { d0: Some(5.0), ..selection(&["none"]) }.specs().unwrap_err();
        assert!(matches!(e, SelectionError::NoneWithSettings), "{e}");
        assert!(selection(&["none"]).specs().unwrap().is_empty());
        let e = selection(&["kalman"]).specs().unwrap_err();
        assert!(e.to_string().contains("unknown observer \"kalman\" (expected one of: full, reduced)"), "{e}");
        let e = selection(&["full", "full"]).specs().unwrap_err();
        assert!(matches!(e, SelectionError::Observer(ObserverError::DuplicateName { .. })), "{e}");
        let e = ObserverSelection { config: Some("/nonexistent/observers.json".into()), ..Default::default() }
            .specs()
            .unwrap_err();
        assert!(matches!(e, SelectionError::Read { .. }) && e.to_string().starts_with("/nonexistent"), "{e}");
    }
}
