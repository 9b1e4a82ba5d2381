//! The one error type of this crate.

use crate::number::Shortest;

/// A parameter set or scenario setting that cannot describe a physical actuator.
///
/// Each variant names the offending field and carries its value (in SI units).
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum ParamError {
    /// A value is NaN or infinite.
    #[error("parameter {field} = {} is not finite", Shortest(*.value))]
    NotFinite {
        /// Field name as in [`Params`](crate::Params).
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A value that must be strictly positive is zero or negative.
    #[error("parameter {field} = {} must be positive", Shortest(*.value))]
    NotPositive {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The supply pressure does not exceed the ambient pressure.
    #[error("supply pressure p_s = {} Pa must exceed ambient p_0 = {} Pa", Shortest(*.p_s), Shortest(*.p_0))]
    SupplyBelowAmbient {
        /// Supply pressure, Pa.
        p_s: f64,
        /// Ambient pressure, Pa.
        p_0: f64,
    },
    /// The valve thresholds of (12)-(13) are not `0 <= R_0 < R_1 <= 1`.
    #[error("valve thresholds need 0 <= r_0 < r_1 <= 1, got r_0 = {}, r_1 = {}", Shortest(*.r_0), Shortest(*.r_1))]
    ValveThresholds {
        /// Command at which the valve starts to open.
        r_0: f64,
        /// Command at which the valve is fully open.
        r_1: f64,
    },
    /// The load-basis knots are not strictly increasing and non-negative.
    #[error(
        "load knots must satisfy 0 <= k1 < k2 < k3, got ({}, {}, {}) m",
        Shortest(*.k1),
        Shortest(*.k2),
        Shortest(*.k3)
    )]
    KnotsOutOfOrder {
        /// First knot, m.
        k1: f64,
        /// Second knot, m.
        k2: f64,
        /// Third knot, m.
        k3: f64,
    },
    /// Chamber B would have no volume left at full stroke.
    #[error("chamber B volume v_b0 - a_b y_max = {} m^3 at y_max must be positive", Shortest(*.volume))]
    VolumeBAtStroke {
        /// `V_B(y_max)`, m^3.
        volume: f64,
    },
    /// The valve cannot open fully and close again within one PWM period, so no pulse
    /// timing makes the `Pwm` truth's period-mean opening follow (12)-(13) (see
    /// [`PulseRule`](crate::PulseRule)).
    #[error(
        "valve timing cannot reproduce the mean opening map (12)-(13): t_open = {t_open} s plus \
         t_close = {t_close} s exceeds the PWM period {pwm_period} s"
    )]
    ValveTimingUnreachable {
        /// Opening time, s.
        t_open: f64,
        /// Closing time, s.
        t_close: f64,
        /// PWM period, s.
        pwm_period: f64,
    },
    /// The scenario feeds the controller an observer's estimates, which the simulator alone
    /// cannot produce.
    #[error(
        "the scenario feeds the controller an observer's estimates: run it with its observers (clutch_lab::experiment::ObservedRun)"
    )]
    FeedbackNeedsObservers,
    /// A value is outside the range the setting allows.
    #[error(
        "setting {field} = {} outside [{}, {}]",
        Shortest(*.value),
        Shortest(*.min),
        Shortest(*.max)
    )]
    OutOfRange {
        /// Field name.
        field: &'static str,
        /// The value given.
        value: f64,
        /// Smallest allowed value.
        min: f64,
        /// Largest allowed value.
        max: f64,
    },
}

pub(crate) fn finite(field: &'static str, value: f64) -> Result<f64, ParamError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ParamError::NotFinite { field, value })
    }
}

pub(crate) fn positive(field: &'static str, value: f64) -> Result<f64, ParamError> {
    finite(field, value)?;
    if value > 0.0 {
        Ok(value)
    } else {
        Err(ParamError::NotPositive { field, value })
    }
}

pub(crate) fn in_range(field: &'static str, value: f64, min: f64, max: f64) -> Result<f64, ParamError> {
    finite(field, value)?;
    if (min..=max).contains(&value) {
        Ok(value)
    } else {
        Err(ParamError::OutOfRange { field, value, min, max })
    }
}
