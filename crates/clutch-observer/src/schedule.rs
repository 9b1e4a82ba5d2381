//! Gamma schedule: the paper raises Gamma 30 times in the region 3-6 mm (Section IV).

use clutch_model::Real;

use crate::error::{check_range, ConfigError};

/// Gamma times `factor` while the position at which `phi` is evaluated lies in `[lo, hi]`.
///
/// The paper motivates the region by the steep real load curve there; the B-spline basis
/// is steepest in 0-0.5 mm instead (docs/design.md §9.7), and the region is kept as the paper
/// ran it.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
pub struct GammaSchedule<T> {
    /// Lower end of the region, m. Default 3 mm.
    pub lo: T,
    /// Upper end of the region, m. Default 6 mm.
    pub hi: T,
    /// Gain factor inside the region. Default 30.
    pub factor: T,
}

impl Default for GammaSchedule<f64> {
    /// The paper's choice: Gamma x30 in 3-6 mm (Section IV), which `Config::paper()` uses.
    /// `Config::default()` has no schedule (`Config::schedule` is `None`).
    fn default() -> Self {
        Self { lo: 3e-3, hi: 6e-3, factor: 30.0 }
    }
}

impl<T: Real> GammaSchedule<T> {
    /// The same schedule in another float type.
    pub fn cast<U: Real>(&self) -> GammaSchedule<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        GammaSchedule { lo: c(self.lo), hi: c(self.hi), factor: c(self.factor) }
    }

    /// The factor at position `y` (m).
    #[inline]
    pub fn factor_at(&self, y: T) -> T {
        if y >= self.lo && y <= self.hi {
            self.factor
        } else {
            T::ONE
        }
    }

    /// The Gamma in force at position `y` (m): `gamma` times [`factor_at`](Self::factor_at).
    #[inline]
    pub fn gamma_at(&self, gamma: [[T; 2]; 2], y: T) -> [[T; 2]; 2] {
        let f = self.factor_at(y);
        let [[a, b], [c, d]] = gamma;
        [[a * f, b * f], [c * f, d * f]]
    }

    /// Check the schedule: the region inside `[-1, 1]` m and increasing, the factor in
    /// `[1e-6, 1e6]`.
    ///
    /// # Errors
    /// The first setting outside its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range("schedule.lo", self.lo, -1.0, 1.0)?;
        check_range("schedule.hi", self.hi, self.lo.to_f64(), 1.0)?;
        check_range("schedule.factor", self.factor, 1e-6, 1e6)?;
        Ok(())
    }
}
