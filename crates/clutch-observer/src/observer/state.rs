//! The observer's state: the continuous vector of (18)-(20), the integrated quantities the
//! discrete scheme updates, and the complete `Copy` snapshot.

use crate::compensated::Acc;
use crate::estimate::Estimate;
use crate::gating::History;
use crate::regression::Regression;
use crate::valve_timing::PwmPhase;

/// The continuous observer state `(y_hat, v_hat, z_hat, m_hat_A, m_hat_B, theta_hat,
/// D_hat)`, and the type of its time derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverVector<T> {
    /// `y_hat`, m (rate: m/s).
    pub y_hat: T,
    /// `v_hat`, m/s (rate: m/s^2).
    pub v_hat: T,
    /// `z_hat` (rate: 1/s).
    pub z_hat: T,
    /// `m_hat_A`, kg (rate: kg/s).
    pub m_hat_a: T,
    /// `m_hat_B`, kg (rate: kg/s).
    pub m_hat_b: T,
    /// `theta_hat` (rate: 1/s).
    pub theta_hat: [T; 2],
    /// `D_hat`, N s/m (rate: N/m).
    pub d_hat: T,
    /// `F_hat`, the Coulomb level, N (rate: N/s); the nominal `F` unless adapted.
    pub f_hat: T,
    /// Scales of the supply and exhaust conductances (rate: 1/s); 1 unless adapted.
    pub c_scale: [T; 2],
}

/// What the sub-steps integrate, and what a fault rolls back: the slow states in
/// compensated sums (see [`Acc`]), and the position the next interval starts from.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub(crate) struct Integrated<T> {
    pub(crate) y_hat: Acc<T>,
    pub(crate) v_hat: T,
    pub(crate) z_hat: T,
    pub(crate) m_hat_a: Acc<T>,
    pub(crate) m_hat_b: Acc<T>,
    pub(crate) theta_hat: [Acc<T>; 2],
    pub(crate) d_hat: Acc<T>,
    pub(crate) f_hat: Acc<T>,
    pub(crate) c_scale: [Acc<T>; 2],
    /// Position at the end of the last interval: the last accepted sample, or its
    /// open-loop extrapolation after rejected samples.
    pub(crate) y_prev: T,
    /// Displacement of the last interval (used by `PaperImpulse`).
    pub(crate) delta_prev: T,
    /// `dy/dt` low-passed for the filtered friction drives, m/s.
    pub(crate) dy_dt_filtered: T,
    /// `dy/dt` low-passed for [`FrictionSpeed::Filtered`](crate::FrictionSpeed), m/s.
    pub(crate) speed_filtered: T,
    /// Where the observer stands in the PWM period ([`ValveTiming`](crate::ValveTiming)).
    pub(crate) pwm: PwmPhase<T>,
}

impl<T: clutch_model::Real> Integrated<T> {
    /// The continuous state vector.
    pub(crate) fn vector(&self) -> ObserverVector<T> {
        ObserverVector {
            y_hat: self.y_hat.get(),
            v_hat: self.v_hat,
            z_hat: self.z_hat,
            m_hat_a: self.m_hat_a.get(),
            m_hat_b: self.m_hat_b.get(),
            theta_hat: [self.theta_hat[0].get(), self.theta_hat[1].get()],
            d_hat: self.d_hat.get(),
            f_hat: self.f_hat.get(),
            c_scale: [self.c_scale[0].get(), self.c_scale[1].get()],
        }
    }

    /// True if every number is finite.
    ///
    /// One product with zero per number: `x * 0` is a zero for every finite `x` and NaN for
    /// an infinity or a NaN, and a NaN stays in the sum; the same decision as testing each
    /// with `is_finite`, in a third of the instructions on a Cortex-M4F.
    pub(crate) fn is_finite(&self) -> bool {
        let v = self.vector();
        let all = [
            v.y_hat,
            v.v_hat,
            v.z_hat,
            v.m_hat_a,
            v.m_hat_b,
            v.theta_hat[0],
            v.theta_hat[1],
            v.d_hat,
            v.f_hat,
            v.c_scale[0],
            v.c_scale[1],
            self.y_prev,
            self.delta_prev,
            self.dy_dt_filtered,
            self.speed_filtered,
        ];
        let mut zero = T::ZERO;
        for x in all {
            zero += x * T::ZERO;
        }
        zero == T::ZERO
    }
}

/// The complete, `Copy` state of an observer: save it with
/// [`Observer::state`](super::Observer::state) and restore it with
/// [`Observer::restore`](super::Observer::restore).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(
        serialize = "T: clutch_model::Real + serde::Serialize",
        deserialize = "T: clutch_model::Real + serde::Deserialize<'de>"
    ))
)]
pub struct ObserverState<T> {
    // The field names are part of the serialised form: keep them.
    #[cfg_attr(feature = "serde", serde(rename = "core"))]
    pub(crate) integrated: Integrated<T>,
    pub(crate) history: History,
    /// The least-squares adaptation's filters and estimates (unused by the gradient laws).
    pub(crate) regression: Regression<T>,
    /// Samples left during which adaptation stays held after a re-anchoring.
    pub(crate) settle_left: u32,
    pub(crate) last: Estimate<T>,
    pub(crate) samples: u64,
}

impl<T: clutch_model::Real> ObserverState<T> {
    /// The continuous state vector.
    pub fn vector(&self) -> ObserverVector<T> {
        self.integrated.vector()
    }

    /// The estimate after the last sample.
    pub fn estimate(&self) -> Estimate<T> {
        self.last
    }

    /// Samples processed, the first one included.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}
