//! How the observer spreads a PWM period's valve flow over the period.
//!
//! The map (12)-(13) gives the mean opening of a valve over a PWM period. A driver that
//! switches the valve on at the start of each period, for as long as its duty asks, delivers
//! the period's flow early in it. Spread evenly over the period, as the mean-value model (17)
//! does, the observer's chamber mass lags the truth's by up to half a period during every
//! partial-duty phase (a ramp, the slip): a few milliseconds, which the force balance reads as
//! damping and the pressure estimate as an error of tens of kPa while the valves modulate.
//!
//! With [`ValveTiming::Pulsed`] each period's flow is delivered from its start, for the
//! fraction of the period the mean opening gives (a rectangle of the same area: each sub-step
//! opens by its overlap with the first `opening x period` of the period). The mean over the
//! period is exactly (12)-(13); what changes is when the mass arrives. A period starts where
//! the duties change (the ECU latches them once per period) and every `period` samples after,
//! so the observer needs no clock of the driver's: a run of equal duties keeps counting.
//! The valves' own opening and closing ramps (Table III) are not modelled: they are short
//! against the period, and only the centre of the flow matters at the observer's bandwidth.

use clutch_model::{Opening, Real};

use crate::error::{check_range, ConfigError};

/// How the valve flows (18d) are spread over a PWM period.
///
/// There is no `Default`: `Config::paper()` picks [`ValveTiming::MeanValue`] (the paper's
/// choice) and `Config::default()` picks [`ValveTiming::Pulsed`] with a period of 10 samples
/// (the robust choice), docs/design.md §5.5.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum ValveTiming {
    /// Evenly, at the mean opening (12)-(13) (the paper's model (17)): the paper's choice.
    #[cfg_attr(feature = "serde", serde(alias = "MeanValue"))]
    MeanValue,
    /// From the start of each period, for the fraction of it the mean opening gives: the
    /// robust choice.
    #[cfg_attr(feature = "serde", serde(alias = "Pulsed"))]
    Pulsed {
        /// The PWM period, samples (10: 100 Hz at 1 ms sampling).
        period: u16,
    },
}

impl ValveTiming {
    /// The names of the choices, as the Python binding spells them.
    pub const NAMES: [&'static str; 2] = ["mean_value", "pulsed"];

    /// This choice's name (one of [`NAMES`](Self::NAMES)).
    pub fn name(&self) -> &'static str {
        match self {
            Self::MeanValue => "mean_value",
            Self::Pulsed { .. } => "pulsed",
        }
    }

    /// Check the period: 1 to 1000 samples.
    ///
    /// # Errors
    /// A period outside that range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if let Self::Pulsed { period } = self {
            check_range("valve_timing.period", f64::from(*period), 1.0, 1000.0)?;
        }
        Ok(())
    }
}

/// Where the observer stands in the PWM period: the openings of each sub-step under a
/// [`ValveTiming`], from the duties alone. Public so that another estimator on the same
/// model (the UKF peer of the lab crate) delivers the valve flows exactly as the observer
/// does: [`PwmPhase::begin_sample`] once per sample, then [`PwmPhase::next`] once per
/// sub-step.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PwmPhase<T> {
    /// Samples since the present period started.
    phase: u16,
    /// Sub-steps since the present sample started.
    substep: u16,
    /// The mean openings (supply, exhaust) of the last sample.
    last: [T; 2],
}

impl<T: Real> PwmPhase<T> {
    /// Before the sub-steps of a sample with mean openings `opening`: a change of the
    /// openings starts a period, otherwise the phase advances by a sample.
    #[inline]
    pub fn begin_sample(&mut self, timing: ValveTiming, opening: Opening<T>) {
        if let ValveTiming::Pulsed { period } = timing {
            let now = [opening.supp, opening.ex];
            self.phase = if now != self.last || self.phase.saturating_add(1) >= period { 0 } else { self.phase + 1 };
            self.last = now;
            self.substep = 0;
        }
    }

    /// The openings of the next sub-step (of `substeps` per sample) of a sample whose mean
    /// openings are `opening`.
    #[inline(always)]
    pub fn next(&mut self, timing: ValveTiming, opening: Opening<T>, substeps: u16) -> Opening<T> {
        match timing {
            ValveTiming::MeanValue => opening,
            ValveTiming::Pulsed { period } => {
                let at = T::from_u32(u32::from(self.phase) * u32::from(substeps) + u32::from(self.substep));
                let length = T::from_u32(u32::from(period) * u32::from(substeps));
                self.substep = self.substep.saturating_add(1);
                // The overlap of this sub-step with the first `opening x length` sub-steps.
                let pulse = |o: T| (o * length - at).limit(T::ZERO, T::ONE);
                Opening { supp: pulse(opening.supp), ex: pulse(opening.ex) }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_pulse_delivers_the_period_mean_from_the_period_start() {
        let timing = ValveTiming::Pulsed { period: 10 };
        let mut p = PwmPhase::<f64>::default();
        let o = Opening { supp: 0.37, ex: 0.0 };
        let (mut sum, mut first_half) = (0.0, 0.0);
        for k in 0..10 {
            p.begin_sample(timing, if k == 0 { Opening { supp: 0.37, ex: 0.0 } } else { o });
            for i in 0..10 {
                let q = p.next(timing, o, 10);
                sum += q.supp;
                if k * 10 + i < 50 {
                    first_half += q.supp;
                }
                assert_eq!(q.ex, 0.0);
            }
        }
        // The mean over the period is the mean opening; all of it in the first 37 % of it.
        assert!((sum / 100.0 - 0.37).abs() < 1e-12, "{sum}");
        assert!((first_half - sum).abs() < 1e-12);
        // A change of the duties restarts the period; equal ones keep counting.
        p.begin_sample(timing, Opening { supp: 0.5, ex: 0.0 });
        assert_eq!(p.phase, 0);
        p.begin_sample(timing, Opening { supp: 0.5, ex: 0.0 });
        assert_eq!(p.phase, 1);
        // Mean-value timing leaves the opening as it is.
        assert_eq!(p.next(ValveTiming::MeanValue, o, 10), o);
        assert!(ValveTiming::Pulsed { period: 0 }.validate().is_err());
    }
}
