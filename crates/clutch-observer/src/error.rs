//! The one error type of this crate.

use clutch_model::{ParamError, Shortest};

/// An observer configuration that cannot be used, or a first sample it cannot start from.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ConfigError {
    /// The physical parameters are invalid.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A gain is negative, zero where it must be positive, or not finite.
    #[error("gain {field} = {} must be {requirement}", Shortest(*.value))]
    Gain {
        /// Gain name as in [`Gains`](crate::Gains).
        field: &'static str,
        /// The value given.
        value: f64,
        /// What the value must be.
        requirement: &'static str,
    },
    /// An injection gain is too large for the explicit Euler sub-step: on its own, the
    /// injection would make the estimate diverge (`rate h >= 2`, with `rate = l_y` for (18a)
    /// and `l_v / M` for (18b)).
    #[error(
        "gain {field} = {} is too large for the sub-step h = {} s: {field} h{per_mass} = {} per sub-step, \
         explicit Euler needs less than 2 (lower the gain or raise discretisation.substeps)",
        Shortest(*.value),
        Shortest(*.step),
        Shortest(*.product),
        per_mass = if *.field == "l_v" { " / M" } else { "" }
    )]
    EulerUnstable {
        /// `l_y` or `l_v`.
        field: &'static str,
        /// The gain given.
        value: f64,
        /// The sub-step `h = sample_period / substeps`, s.
        step: f64,
        /// `rate h`, which must stay below 2.
        product: f64,
    },
    /// The adaptation gain matrix Gamma is not symmetric positive definite.
    #[error(
        "gamma = [[{}, {}], [{}, {}]] must be symmetric positive definite",
        Shortest(*.g11),
        Shortest(*.g12),
        Shortest(*.g21),
        Shortest(*.g22)
    )]
    GammaNotPositiveDefinite {
        /// `Gamma[0][0]`.
        g11: f64,
        /// `Gamma[0][1]`.
        g12: f64,
        /// `Gamma[1][0]`.
        g21: f64,
        /// `Gamma[1][1]`.
        g22: f64,
    },
    /// A setting is outside its allowed range.
    #[error(
        "setting {field} = {} outside [{}, {}]",
        Shortest(*.value),
        Shortest(*.min),
        Shortest(*.max)
    )]
    OutOfRange {
        /// Setting name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
    /// An initial parameter estimate lies outside the projection box.
    #[error(
        "initial {field} = {} outside the projection box [{}, {}]",
        Shortest(*.value),
        Shortest(*.min),
        Shortest(*.max)
    )]
    InitialOutsideBox {
        /// `theta_hat[0]`, `theta_hat[1]` or `d_hat`.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Box lower bound.
        min: f64,
        /// Box upper bound.
        max: f64,
    },
    /// A name that does not denote any choice of its kind.
    #[error("unknown {kind} (expected one of: {expected})")]
    UnknownName {
        /// What was named: `order`, `discretisation`, `gating`.
        kind: &'static str,
        /// The names there are.
        expected: &'static str,
    },
    /// The first sample, from which the observer starts, is not a usable position.
    #[error(
        "first position sample {} m is not finite or outside [{}, {}] m",
        Shortest(*.value),
        Shortest(*.min),
        Shortest(*.max)
    )]
    FirstSample {
        /// The position given, m.
        value: f64,
        /// Lower bound of accepted positions, m.
        min: f64,
        /// Upper bound of accepted positions, m.
        max: f64,
    },
}

pub(crate) fn check_range<T: clutch_model::Real>(
    field: &'static str,
    value: T,
    min: f64,
    max: f64,
) -> Result<T, ConfigError> {
    let v = value.to_f64();
    if v.is_finite() && v >= min && v <= max {
        Ok(value)
    } else {
        Err(ConfigError::OutOfRange { field, value: v, min, max })
    }
}
