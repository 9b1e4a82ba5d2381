//! Leakage (sigma-modification) of the adapted parameters toward the nominal model.
//!
//! A gradient law integrates any persistent bias of the innovation for as long as the
//! adaptation runs. With leakage each law gets a term `-sigma (x_hat - x_nominal)`: the
//! estimate settles where the innovation's pull balances the pull toward the calibrated
//! value, which bounds the drift that a calibration mismatch or sensor noise can cause
//! whatever the excitation. The price is a bias toward the nominal value where the nominal
//! is wrong, of the order of the innovation's pull over `sigma`. The nominal values are
//! the observer's own `params` (`theta`, `d`, `f`) and 1 for the conductance scales; a
//! rate of 0 switches the leakage of that parameter off (the paper).
//!
//! Leakage is outside Proposition 1 (it adds a term to dV/dt that is negative only far
//! from the nominal values); the property tests check boundedness instead.

use clutch_model::Real;

use crate::error::{check_range, ConfigError};

/// Leakage rates toward the nominal values, 1/s.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(default, deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>, Leakage<T>: Default"))
)]
pub struct Leakage<T> {
    /// Toward the nominal `theta`, 1/s.
    pub theta: T,
    /// Toward the nominal `D`, 1/s.
    pub d: T,
    /// Toward the nominal `F` and conductance scales 1 (when they are adapted), 1/s.
    pub extra: T,
}

impl Default for Leakage<f64> {
    /// No leakage: the paper's choice, which both `Config::paper()` and `Config::default()`
    /// use (leakage is an option of the gradient adaptation, which the default replaces by
    /// least squares; it pulls toward the nominal `theta` and `D`, on which no score may
    /// rest: docs/design.md §7.6).
    fn default() -> Self {
        Self { theta: 0.0, d: 0.0, extra: 0.0 }
    }
}

impl<T: Real> Leakage<T> {
    /// The same rates in another float type.
    pub fn cast<U: Real>(&self) -> Leakage<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Leakage { theta: c(self.theta), d: c(self.d), extra: c(self.extra) }
    }

    /// Check the rates: each in `[0, 100]` 1/s (faster than the adaptation itself would
    /// make the estimates the nominal values).
    ///
    /// # Errors
    /// The first rate outside that range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range("leakage.theta", self.theta, 0.0, 100.0)?;
        check_range("leakage.d", self.d, 0.0, 100.0)?;
        check_range("leakage.extra", self.extra, 0.0, 100.0)?;
        Ok(())
    }

    /// True if any rate is not zero.
    #[inline]
    pub(crate) fn any(&self) -> bool {
        self.theta > T::ZERO || self.d > T::ZERO || self.extra > T::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn any_rate_alone_switches_the_leakage_on() {
        assert!(!Leakage::<f64>::default().any());
        for (theta, d, extra) in [(0.1, 0.0, 0.0), (0.0, 0.1, 0.0), (0.0, 0.0, 0.1)] {
            assert!(Leakage { theta, d, extra }.any(), "{theta} {d} {extra}");
        }
        // The f32 form decides alike.
        assert!(Leakage { theta: 0.0, d: 0.0, extra: 1e-3 }.cast::<f32>().any());
    }

    #[test]
    fn validate_names_the_rate_outside_its_range() {
        assert!(Leakage::<f64>::default().validate().is_ok());
        assert!(Leakage { theta: 100.0, d: 0.0, extra: 50.0 }.validate().is_ok());
        for (l, field) in [
            (Leakage { theta: -0.1, d: 0.0, extra: 0.0 }, "leakage.theta"),
            (Leakage { theta: 0.0, d: 100.5, extra: 0.0 }, "leakage.d"),
            (Leakage { theta: 0.0, d: 0.0, extra: f64::NAN }, "leakage.extra"),
        ] {
            match l.validate() {
                Err(ConfigError::OutOfRange { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{l:?}: {other:?}"),
            }
        }
    }
}
