//! Further adapted parameters, beyond the paper's `theta` and `D`: the Coulomb friction
//! level `F` and a scale on each valve conductance, which a calibrated actuator still gets
//! wrong by several percent (docs/design.md §7.4).
//!
//! Without them the adaptation of `theta` and `D` absorbs the calibration mismatch: on the
//! clean mean-value plant with the `realistic` mismatch and a perfect sensor, the paper's
//! observer ends 14 kPa off on the mean where the true `theta` and `D` held fixed give
//! 3-4 kPa (docs/accuracy.md).
//!
//! The laws, with the same innovation `e = dy/dt - v_hat` as (19)-(20), gated and projected
//! like them:
//!
//! ```text
//! dF_hat/dt      = -gamma_F z_hat e                                   (from V, as (20))
//! ds_supp/dt     =  gamma_C (w_c,supp(p_hat_A) y_supp / w_ref,supp) e
//! ds_ex/dt       = -gamma_C (w_c,ex(p_hat_A) y_ex / w_ref,ex) e
//! ```
//!
//! with `w_ref = rho_0 C P_S` the largest flow of each valve, so that the regressors are
//! dimensionless in `[0, 1]`. `F_hat` enters (18b) as `F_hat z_hat` (the `K_z / F` of (18c)
//! stays nominal); the scales multiply the two flows of (18d). The `F` law follows from (26)
//! with a term `F~^2 / (2 gamma_F)` exactly as (20) does for `D`; the conductance laws are
//! gradient laws on the innovation, outside Proposition 1 (the chamber-mass error they would
//! need is not measured): their boundedness is checked by a property test.

use clutch_model::Real;

use crate::error::{check_range, ConfigError};

/// The gain and the projection interval of one further adapted parameter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct Law<T> {
    /// Adaptation gain (units in [`ExtraAdaptation`]).
    pub gain: T,
    /// Lower end of the projection interval.
    pub min: T,
    /// Upper end of the projection interval.
    pub max: T,
}

impl<T: Real> Law<T> {
    /// The same law in another float type.
    pub fn cast<U: Real>(&self) -> Law<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Law { gain: c(self.gain), min: c(self.min), max: c(self.max) }
    }

    /// Check the law on its own: gain in `[0, 1e12]`, an interval `0 <= min <= max <= 1e5`.
    ///
    /// # Errors
    /// The first setting outside its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.validate_as("law.gain", "law.min", "law.max", 1e5)
    }

    fn validate_as(
        &self,
        gain: &'static str,
        min: &'static str,
        max: &'static str,
        hi: f64,
    ) -> Result<(), ConfigError> {
        check_range(gain, self.gain, 0.0, 1e12)?;
        check_range(min, self.min, 0.0, hi)?;
        check_range(max, self.max, self.min.to_f64(), hi)?;
        Ok(())
    }

    /// `x` projected onto `[min, max]`.
    #[inline]
    pub(crate) fn project(&self, x: T) -> T {
        x.limit(self.min, self.max)
    }
}

/// Which further parameters are adapted; `None` keeps the nominal value (the paper).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>")))]
pub struct ExtraAdaptation<T> {
    /// The Coulomb level `F_hat`, N, from the nominal `F`: gain `gamma_F` in N/m (the rate
    /// is `gamma_F z_hat e` with `e` in m/s), interval in N.
    pub coulomb: Option<Law<T>>,
    /// The scales of the supply and exhaust conductances, from 1: gain `gamma_C` in 1/m,
    /// interval dimensionless (for both scales).
    pub conductances: Option<Law<T>>,
}

impl<T> Default for ExtraAdaptation<T> {
    /// Nothing further adapted: the paper's choice, which both `Config::paper()` and
    /// `Config::default()` use (these laws are options of the gradient adaptation, which the
    /// default replaces by least squares).
    fn default() -> Self {
        Self { coulomb: None, conductances: None }
    }
}

impl<T: Real> ExtraAdaptation<T> {
    /// The same settings in another float type.
    pub fn cast<U: Real>(&self) -> ExtraAdaptation<U> {
        ExtraAdaptation { coulomb: self.coulomb.map(|l| l.cast()), conductances: self.conductances.map(|l| l.cast()) }
    }

    /// Check the laws: gains `>= 0`, intervals increasing, `F` within `[0, 1e5]` N and the
    /// scales within `[0, 100]`, and the nominal values (`nominal_f`, scale 1) inside them.
    ///
    /// # Errors
    /// The first setting outside its range.
    pub fn validate(&self, nominal_f: T) -> Result<(), ConfigError> {
        if let Some(l) = &self.coulomb {
            l.validate_as(
                "extra_adaptation.coulomb.gain",
                "extra_adaptation.coulomb.min",
                "extra_adaptation.coulomb.max",
                1e5,
            )?;
            check_range("params.f (inside extra_adaptation.coulomb)", nominal_f, l.min.to_f64(), l.max.to_f64())?;
        }
        if let Some(l) = &self.conductances {
            l.validate_as(
                "extra_adaptation.conductances.gain",
                "extra_adaptation.conductances.min",
                "extra_adaptation.conductances.max",
                100.0,
            )?;
            check_range("1 (inside extra_adaptation.conductances)", T::ONE, l.min.to_f64(), l.max.to_f64())?;
        }
        Ok(())
    }

    /// The gains in force: `(gamma_F, gamma_C)`, zero for a parameter that is not adapted.
    #[inline]
    pub(crate) fn gains(&self) -> (T, T) {
        (self.coulomb.map_or(T::ZERO, |l| l.gain), self.conductances.map_or(T::ZERO, |l| l.gain))
    }
}
