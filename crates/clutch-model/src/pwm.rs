//! PWM and valve timing (Table III), and the pulse timing rule that makes the ramped
//! opening of the `Pwm` truth reproduce the identified mean opening map (12)-(13).
//!
//! # The rule
//!
//! Each PWM period of length `P` the valve is commanded on for an *effective command-on
//! time* `tau` from the start of the period, then off. While commanded on its opening
//! rises at `1 / t_o` (Table III opening time `t_o` = 0.5 ms) until fully open; while off
//! it falls at `1 / t_c` (closing time `t_c` = 2.5 ms) until closed. Driven with
//! `tau = u P`, as a plain ramp model does, the period mean of that opening is about
//! `u + (t_c - t_o) / (2 P)` = `u + 0.1` in mid range (0.17 at `u = 0.07`, where (12)-(13)
//! give 0.03): the slow closing adds area that the identified map does not have.
//! `R_0`/`R_1` were identified on the truck's own valves, so on the period mean the truth
//! must follow the map; [`PulseRule`] chooses `tau` per duty so that it does, exactly.
//!
//! Period mean of the opening as a function of `tau`, in the periodic steady state
//! (reached after at most one period from any opening, see below), with `s = P - tau`:
//!
//! ```text
//!                    | tau^2 (t_o + t_c) / (2 t_o^2 P)   0 <= tau <= t_o        (triangle)
//! ybar(tau) =        | (tau + (t_c - t_o) / 2) / P       t_o <= tau <= P - t_c  (trapezoid)
//!                    | 1 - s^2 (t_o + t_c) / (2 t_c^2 P) P - t_c <= tau <= P    (spill-over)
//! ```
//!
//! - Triangle: the pulse ends before the valve is fully open; it rises to `tau / t_o`
//!   and closes within the period.
//! - Trapezoid: open at 1 from `t_o` to `tau`, closed by `tau + t_c <= P`.
//! - Spill-over: the closing ramp of one pulse does not finish before the next pulse
//!   starts. In steady state the valve starts each period at `1 - s / t_c`, reopens to 1
//!   within the period (`tau >= P - t_c >= t_o >= t_o s / t_c`), and the area it misses
//!   is the two small triangles `s^2 / (2 t_c)` (closing) and `t_o s^2 / (2 t_c^2)`
//!   (reopening).
//!
//! The three pieces join with equal values at `tau = t_o` (`m = (t_o + t_c) / (2 P)`) and
//! at `tau = P - t_c` (`1 - m`), and `ybar` rises strictly from 0 at `tau = 0` to 1 at
//! `tau = P` (a valve that is never switched off stays fully open). Its inverse, the rule
//! the truth applies to the target `ybar = sat((u - R_0) / (R_1 - R_0))` of (12)-(13), is
//!
//! ```text
//!                    | t_o sqrt(ybar / m)                0 <= ybar <= m
//! tau(ybar) =        | P ybar - (t_c - t_o) / 2          m <= ybar <= 1 - m
//!                    | P - t_c sqrt((1 - ybar) / m)      1 - m <= ybar <= 1
//! ```
//!
//! so `u <= R_0` gives no pulse (`tau = 0`) and `u >= R_1` a valve that stays fully open
//! (`tau = P`). One comparison chain and at most one square root per valve and period.
//!
//! # What it means physically
//!
//! `u P - tau` is the valve driver's effective dead time. With the Table III timing and
//! `R_0, R_1 = 0.05, 0.75` it is a pull-in delay at small duties (0.48 ms at `u = 0.07`:
//! `tau` = 0.22 ms of a 0.7 ms command), zero at `u = 0.4`, and negative, a drop-out
//! (release) delay of the held armature, at large duties (-1.3 ms at `u = 0.7`). A
//! solenoid valve behaves like that: the armature needs current build-up before it moves,
//! and a held armature releases late. The ramps themselves, and so the within-period
//! ripple the observer must live with, stay those of Table III.
//!
//! # When no rule exists
//!
//! The pieces above need `t_o + t_c <= P`: a valve must be able to open fully and close
//! again within one period. Otherwise there is a pulse length at which the opening gains
//! per period exactly what it loses without reaching either bound; its steady state then
//! depends on the history, `ybar` jumps there, and the map is unreachable in between.
//! [`PulseRule::new`] rejects such a timing.

use crate::error::{positive, ParamError};
use crate::valve::mean_opening;

/// PWM and valve timing (Table III).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct ValveTiming {
    /// PWM period, s (100 Hz).
    pub pwm_period: f64,
    /// Time a valve takes to open fully, s (Table III: 0.5 ms).
    pub t_open: f64,
    /// Time a valve takes to close fully, s (Table III: 2.5 ms).
    pub t_close: f64,
}

impl Default for ValveTiming {
    fn default() -> Self {
        Self { pwm_period: 0.01, t_open: 0.5e-3, t_close: 2.5e-3 }
    }
}

/// The pulse timing rule of the `Pwm` truth (module docs): the effective command-on time
/// per PWM period for which the ramped opening's period mean equals (12)-(13).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PulseRule {
    /// PWM period `P`, s.
    period: f64,
    /// Opening time `t_o`, s.
    t_open: f64,
    /// Closing time `t_c`, s.
    t_close: f64,
    /// `R_0`, `R_1` of (12)-(13), dimensionless.
    r_0: f64,
    r_1: f64,
    /// `m = (t_o + t_c) / (2 P)`: the mean opening where the triangle piece ends.
    m: f64,
    /// `1 / m`.
    inv_m: f64,
}

impl PulseRule {
    /// The rule for a valve with timing `timing` and thresholds `r_0`, `r_1` (the truth's
    /// own, so that its period mean follows its own map).
    ///
    /// # Errors
    /// A non-positive or non-finite time; thresholds outside `0 <= R_0 < R_1 <= 1`; or
    /// `t_open + t_close > pwm_period` ([`ParamError::ValveTimingUnreachable`]): then no
    /// command-on time reproduces the map (module docs).
    pub fn new(timing: &ValveTiming, r_0: f64, r_1: f64) -> Result<Self, ParamError> {
        let period = positive("timing.pwm_period", timing.pwm_period)?;
        let t_open = positive("timing.t_open", timing.t_open)?;
        let t_close = positive("timing.t_close", timing.t_close)?;
        if !(0.0 <= r_0 && r_0 < r_1 && r_1 <= 1.0) {
            return Err(ParamError::ValveThresholds { r_0, r_1 });
        }
        if t_open + t_close > period {
            return Err(ParamError::ValveTimingUnreachable { t_open, t_close, pwm_period: period });
        }
        let m = (t_open + t_close) / (2.0 * period);
        Ok(Self { period, t_open, t_close, r_0, r_1, m, inv_m: 1.0 / m })
    }

    /// The PWM period, s.
    pub fn period(&self) -> f64 {
        self.period
    }

    /// Effective command-on time `tau` (s, in `[0, P]`, from the start of the period) for
    /// the duty `u`: `tau(sat((u - R_0) / (R_1 - R_0)))` (module docs). A NaN duty gives 0.
    #[inline]
    pub fn on_time(&self, u: f64) -> f64 {
        self.on_time_for_mean(mean_opening(u, self.r_0, self.r_1))
    }

    /// Effective command-on time (s) whose steady-state period-mean opening is `ybar`
    /// (limited to `[0, 1]`; NaN gives 0): the inverse of [`PulseRule::mean_of_on_time`].
    #[inline]
    pub fn on_time_for_mean(&self, ybar: f64) -> f64 {
        let (p, a, c, m) = (self.period, self.t_open, self.t_close, self.m);
        // NaN fails every comparison below except the first branch's negation: map it to 0.
        if !(ybar > 0.0) {
            0.0
        } else if ybar <= m {
            // Triangle: ybar = (tau / t_o)^2 m  =>  tau = t_o sqrt(ybar / m).
            a * libm::sqrt(ybar * self.inv_m)
        } else if ybar <= 1.0 - m {
            // Trapezoid: ybar = (tau + (t_c - t_o) / 2) / P.
            p * ybar - 0.5 * (c - a)
        } else if ybar < 1.0 {
            // Spill-over: 1 - ybar = (s / t_c)^2 m, s = P - tau.
            p - c * libm::sqrt((1.0 - ybar) * self.inv_m)
        } else {
            p
        }
    }

    /// Steady-state period mean of the ramped opening for command-on time `tau` (s,
    /// limited to `[0, P]`), dimensionless (module docs).
    pub fn mean_of_on_time(&self, tau: f64) -> f64 {
        let (p, a, c, m) = (self.period, self.t_open, self.t_close, self.m);
        let tau = tau.max(0.0).min(p);
        if tau <= a {
            // Triangle: tau^2 (t_o + t_c) / (2 t_o^2 P) = (tau / t_o)^2 m.
            let r = tau / a;
            r * r * m
        } else if tau <= p - c {
            // Trapezoid: (tau + (t_c - t_o) / 2) / P.
            (tau + 0.5 * (c - a)) / p
        } else {
            // Spill-over: 1 - s^2 (t_o + t_c) / (2 t_c^2 P) = 1 - (s / t_c)^2 m.
            let r = (p - tau) / c;
            1.0 - r * r * m
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rounding of the closed forms: a few ulps of 1 (the values are O(1)).
    const ROUND_TRIP: f64 = 1e-12;

    #[test]
    fn the_pieces_join_and_the_inverse_is_exact() {
        for timing in [
            ValveTiming::default(),
            ValveTiming { pwm_period: 0.01, t_open: 3e-3, t_close: 1e-3 },
            ValveTiming { pwm_period: 0.005, t_open: 1e-3, t_close: 4e-3 },
            ValveTiming { pwm_period: 0.02, t_open: 1e-4, t_close: 1e-4 },
        ] {
            for (r_0, r_1) in [(0.05, 0.75), (0.0, 1.0), (0.2, 0.3)] {
                let rule = PulseRule::new(&timing, r_0, r_1).unwrap();
                let (p, a, c) = (timing.pwm_period, timing.t_open, timing.t_close);
                // Continuity at the two joints, endpoints 0 and 1.
                let m = (a + c) / (2.0 * p);
                assert!((rule.mean_of_on_time(a) - m).abs() < ROUND_TRIP);
                assert!((rule.mean_of_on_time(p - c) - (1.0 - m)).abs() < ROUND_TRIP);
                assert_eq!(rule.mean_of_on_time(0.0), 0.0);
                assert_eq!(rule.mean_of_on_time(p), 1.0);
                // Strictly increasing, and the inverse undoes it.
                let mut prev = -1.0;
                for i in 0..=1000 {
                    let tau = p * f64::from(i) / 1000.0;
                    let y = rule.mean_of_on_time(tau);
                    assert!(y > prev, "{timing:?} tau = {tau}");
                    prev = y;
                    assert!((rule.on_time_for_mean(y) - tau).abs() < ROUND_TRIP * p, "{timing:?} tau = {tau}");
                }
                // The duty map: no pulse at or below R_0, always on at or above R_1.
                assert_eq!(rule.on_time(r_0), 0.0);
                assert_eq!(rule.on_time(0.0), 0.0);
                assert_eq!(rule.on_time(f64::NAN), 0.0);
                assert_eq!(rule.on_time(r_1), p);
                assert_eq!(rule.on_time(1.0), p);
            }
        }
    }

    #[test]
    fn the_plain_ramp_error_it_corrects() {
        // docs/design.md §2.5: a pulse of u P gives about 0.17 at u = 0.07, where
        // the map gives 0.03; the rule's pulse gives the map.
        let rule = PulseRule::new(&ValveTiming::default(), 0.05, 0.75).unwrap();
        assert!((rule.mean_of_on_time(0.07 * 0.01) - 0.17).abs() < 1e-12);
        let tau = rule.on_time(0.07);
        assert!((rule.mean_of_on_time(tau) - 0.02 / 0.7).abs() < 1e-12);
        // Pull-in delay at small duty, none at 0.4, release delay at large duty.
        assert!(0.07 * 0.01 - tau > 0.4e-3);
        assert!((rule.on_time(0.4) - 0.004).abs() < 1e-15);
        assert!(rule.on_time(0.7) - 0.007 > 1.2e-3);
    }

    #[test]
    fn timings_that_cannot_reach_the_map_are_rejected() {
        let bad = ValveTiming { pwm_period: 0.01, t_open: 5e-3, t_close: 6e-3 };
        let e = PulseRule::new(&bad, 0.05, 0.75).unwrap_err();
        assert!(matches!(e, ParamError::ValveTimingUnreachable { .. }), "{e}");
        assert!(e.to_string().contains("t_close = 0.006 s"), "{e}");
        let bad = ValveTiming { t_open: 0.0, ..ValveTiming::default() };
        assert!(matches!(PulseRule::new(&bad, 0.05, 0.75), Err(ParamError::NotPositive { .. })));
        assert!(matches!(PulseRule::new(&ValveTiming::default(), 0.8, 0.7), Err(ParamError::ValveThresholds { .. })));
        // The limit case t_o + t_c = P is reachable (the trapezoid piece is a point).
        let edge = ValveTiming { pwm_period: 0.01, t_open: 4e-3, t_close: 6e-3 };
        assert!(PulseRule::new(&edge, 0.05, 0.75).is_ok());
    }
}
