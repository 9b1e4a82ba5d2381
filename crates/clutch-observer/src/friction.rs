//! How the observer's LuGre state `z_hat` (18c) is driven: the speed in its `|.| z_hat`
//! term, and whether it is kept in the set `|z| <= 1` the true state never leaves.
//!
//! The paper drives (18c) with the measured speed `|dy/dt|`, which makes the `z~` error
//! dynamics linear and Proposition 1 possible. With a noisy position sensor the 1 ms
//! differences of `y` average about 0.023 m/s at rest: `(K_z/F) |dy/dt|` is then a decay of
//! several hundred per second, so `z_hat` forgets the presliding state within
//! milliseconds, and the friction that holds the piston at standstill goes into the load
//! and damping estimates and into `m_hat_A` instead (design ref. 10). The other choices
//! here trade the proof for robustness to that noise.

use clutch_model::Real;

use crate::error::{check_range, ConfigError};

/// The speed in the `|.| z_hat` term of (18c).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FrictionSpeed<T> {
    /// `|dy/dt|` of the sample interval, as the paper writes (18c).
    Measured,
    /// `|v_hat|` at the start of the interval, less `dead_band` (m/s), floored at 0.
    Estimated {
        /// Speeds up to this are taken as standstill, m/s.
        dead_band: T,
    },
    /// `dy/dt` low-passed with time constant `tau` (s), its magnitude less `dead_band`
    /// (m/s), floored at 0: the noise averages out before the magnitude is taken.
    Filtered {
        /// Time constant of the first-order low-pass, s.
        tau: T,
        /// Speeds up to this are taken as standstill, m/s.
        dead_band: T,
    },
}

/// Whether `z_hat` is kept in `[-1, 1]`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub enum FrictionState {
    /// As integrated (the paper).
    Free,
    /// Clamped into `[-1, 1]` after every sub-step: the true LuGre state of (6) stays there
    /// once inside, and with a slower speed in (18c) `z_hat` would otherwise integrate past
    /// the Coulomb level during slow sliding.
    Bounded,
}

/// The friction-state options of the observer.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, bound(deserialize = "T: serde::Deserialize<'de>, Friction<T>: Default")))]
pub struct Friction<T> {
    /// The speed in (18c). Paper: `Measured`.
    pub speed: FrictionSpeed<T>,
    /// Whether `z_hat` is bounded. Paper: `Free`.
    pub state: FrictionState,
}

impl Default for Friction<f64> {
    /// The paper's (18c).
    fn default() -> Self {
        Self { speed: FrictionSpeed::Measured, state: FrictionState::Free }
    }
}

impl<T: Real> Friction<T> {
    /// The same options in another float type.
    pub fn cast<U: Real>(&self) -> Friction<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        let speed = match self.speed {
            FrictionSpeed::Measured => FrictionSpeed::Measured,
            FrictionSpeed::Estimated { dead_band } => FrictionSpeed::Estimated { dead_band: c(dead_band) },
            FrictionSpeed::Filtered { tau, dead_band } => {
                FrictionSpeed::Filtered { tau: c(tau), dead_band: c(dead_band) }
            }
        };
        Friction { speed, state: self.state }
    }

    /// Check the options: dead bands in `[0, 1]` m/s, a filter time constant in
    /// `[1e-4, 10]` s.
    ///
    /// # Errors
    /// The first setting outside its range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        match self.speed {
            FrictionSpeed::Measured => {}
            FrictionSpeed::Estimated { dead_band } => {
                check_range("friction.speed.dead_band", dead_band, 0.0, 1.0)?;
            }
            FrictionSpeed::Filtered { tau, dead_band } => {
                check_range("friction.speed.tau", tau, 1e-4, 10.0)?;
                check_range("friction.speed.dead_band", dead_band, 0.0, 1.0)?;
            }
        }
        Ok(())
    }

    /// `max(|s| - dead_band, 0)`.
    #[inline]
    pub(crate) fn beyond(s: T, dead_band: T) -> T {
        (s.abs() - dead_band).max(T::ZERO)
    }

    /// Keep `z` in `[-1, 1]` if the state is bounded.
    #[inline]
    pub(crate) fn bound(&self, z: T) -> T {
        match self.state {
            FrictionState::Free => z,
            FrictionState::Bounded => z.max(-T::ONE).min(T::ONE),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn dead_band_and_bound() {
        assert_eq!(Friction::<f64>::beyond(-0.05, 0.01), 0.04);
        assert_eq!(Friction::<f64>::beyond(0.005, 0.01), 0.0);
        let free = Friction::default();
        let bounded = Friction { state: FrictionState::Bounded, ..free };
        assert_eq!(
            (free.bound(1.5), bounded.bound(1.5), bounded.bound(-3.0), bounded.bound(0.2)),
            (1.5, 1.0, -1.0, 0.2)
        );
        assert!(Friction { speed: FrictionSpeed::Filtered { tau: 0.0, dead_band: 0.0 }, ..free }.validate().is_err());
        assert!(Friction { speed: FrictionSpeed::Estimated { dead_band: -1.0 }, ..free }.validate().is_err());
    }
}
