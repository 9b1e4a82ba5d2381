//! Orifice flow (9)-(10), the valve set of chamber A (11)-(13) and the chamber-B outlet
//! restriction (14), with the pressure assignments of Table II.

use crate::real::Real;

/// Pressure-ratio function (10): `omega(r) = sqrt(1 - r^2)` on `[0, 1]`, 0 above 1.
///
/// Negative ratios (a negative low pressure, which only an estimate can have) count as 0.
#[inline]
pub fn omega<T: Real>(r: T) -> T {
    let r = r.at_least(T::ZERO);
    if r >= T::ONE {
        T::ZERO
    } else {
        (T::ONE - r * r).sqrt()
    }
}

/// Orifice mass flow (9), kg/s: `w = rho_0 C omega(p_l / p_h) p_h` from `p_h` to `p_l`.
///
/// Evaluated as `rho_0 C sqrt((p_h - p_l)(p_h + p_l))`, the same function without the
/// division: no NaN or infinity when `p_h` is 0 or the pressures cross, and no cancellation
/// near `r = 1`. Zero whenever `p_l >= p_h` (10) or `p_h <= 0`.
#[inline]
pub fn orifice_flow<T: Real>(rho_0: T, c: T, p_l: T, p_h: T) -> T {
    rho_0 * c * orifice_root(p_l, p_h)
}

/// The pressure factor of the orifice flow (9), Pa: `sqrt((p_h - p_l)(p_h + p_l))`, so that
/// `w = rho_0 C orifice_root(p_l, p_h)` ([`orifice_flow`], the same bits). Zero whenever
/// `p_l >= p_h` or `p_h <= 0`; a negative `p_l` counts as 0.
#[inline]
pub fn orifice_root<T: Real>(p_l: T, p_h: T) -> T {
    let p_l = p_l.at_least(T::ZERO);
    if p_h > p_l {
        ((p_h - p_l) * (p_h + p_l)).sqrt()
    } else {
        T::ZERO
    }
}

/// Mean valve opening (12)-(13): `sat_[0,1]((u - R_0) / (R_1 - R_0))` for PWM duty `u`.
///
/// A NaN duty gives 0 (a closed valve).
#[inline]
pub fn mean_opening<T: Real>(u: T, r_0: T, r_1: T) -> T {
    ((u - r_0) / (r_1 - r_0)).limit(T::ZERO, T::ONE)
}

/// Inverse of [`mean_opening`] on `(0, 1]`: the duty that gives mean opening `y`.
/// An opening of 0 maps to duty 0 (valve off), not to `R_0`.
#[inline]
pub fn duty_for_opening<T: Real>(y: T, r_0: T, r_1: T) -> T {
    let y = y.limit(T::ZERO, T::ONE);
    if y > T::ZERO {
        r_0 + y * (r_1 - r_0)
    } else {
        T::ZERO
    }
}

/// Opening of the two valves of chamber A, each in `[0, 1]`.
///
/// For the mean-value model this is (12)-(13) of the duties; a PWM plant passes the
/// instantaneous opening of each valve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Opening<T> {
    /// Supply valve opening, dimensionless.
    pub supp: T,
    /// Exhaust valve opening, dimensionless.
    pub ex: T,
}

/// PWM duties of the two on/off valves of chamber A, each in `[0, 1]`: the input `u`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Duties<T> {
    /// Supply valve duty `u_supp`, dimensionless.
    pub supp: T,
    /// Exhaust valve duty `u_ex`, dimensionless.
    pub ex: T,
}

impl<T: Real> Duties<T> {
    /// Both valves closed.
    pub const CLOSED: Self = Self { supp: T::ZERO, ex: T::ZERO };
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn omega_matches_definition() {
        assert_eq!(omega(0.0f64), 1.0);
        assert_eq!(omega(1.0f64), 0.0);
        assert_eq!(omega(2.0f64), 0.0);
        assert!((omega(0.6f64) - 0.8).abs() < 1e-15);
        assert_eq!(omega(-0.5f64), 1.0);
    }

    #[test]
    fn orifice_equals_the_ratio_form() {
        let (rho, c) = (1.185, 1.48e-8);
        for &(pl, ph) in &[(1e5, 9.5e5), (3e5, 4e5), (0.0, 2e5), (9.4e5, 9.5e5)] {
            let direct = rho * c * omega(pl / ph) * ph;
            let ours = orifice_flow(rho, c, pl, ph);
            assert!((ours - direct).abs() <= 1e-12 * direct.abs(), "{pl} {ph}");
        }
        assert_eq!(orifice_flow(rho, c, 5e5, 5e5), 0.0);
        assert_eq!(orifice_flow(rho, c, 6e5, 5e5), 0.0);
        assert_eq!(orifice_flow(rho, c, 0.0, 0.0), 0.0);
        assert_eq!(orifice_flow(rho, c, 1e5, -1.0), 0.0);
    }

    #[test]
    fn opening_and_its_inverse() {
        let (r0, r1) = (0.05, 0.75);
        assert_eq!(mean_opening(0.0, r0, r1), 0.0);
        assert_eq!(mean_opening(0.05, r0, r1), 0.0);
        assert!((mean_opening(0.4, r0, r1) - 0.5).abs() < 1e-15);
        assert_eq!(mean_opening(0.9, r0, r1), 1.0);
        assert_eq!(mean_opening(f64::NAN, r0, r1), 0.0);
        for i in 1..=100 {
            let y = f64::from(i) / 100.0;
            assert!((mean_opening(duty_for_opening(y, r0, r1), r0, r1) - y).abs() < 1e-12);
        }
        assert_eq!(duty_for_opening(0.0, r0, r1), 0.0);
    }
}
