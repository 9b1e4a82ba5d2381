//! Dead zone on the error that drives the adaptation laws.
//!
//! The laws (19)-(20) and the further laws of `extra.rs` integrate the injection error
//! `e = dy/dt - v_hat` times a regressor. Whatever part of `e` is not caused by a parameter
//! error (sensor noise, and the small persistent error that a calibration mismatch leaves)
//! is integrated as well, and moves the parameters for as long as the adaptation runs. With
//! a dead zone of width `dz` the laws see
//!
//! ```text
//! e_dz = e - dz   (e > dz),    0   (|e| <= dz),    e + dz   (e < -dz)
//! ```
//!
//! continuous in `e`, so that the parameters move only while the error is larger than what
//! the noise and the mismatch explain. The injections of (18a)-(18d) keep the whole error.
//! Combined with leakage, the estimates relax toward the nominal model while the error
//! stays inside the zone. A dead zone is outside Proposition 1: along the error inside the
//! zone dV/dt gets the sign of the unmodified terms only; the property tests check
//! boundedness instead. `0` switches it off (the paper).

use clutch_model::Real;

/// `e` less a dead zone of half-width `dz` (m/s): 0 inside `[-dz, dz]`, shifted toward 0
/// by `dz` outside; `e` unchanged when `dz` is 0, and NaN for a NaN `e`.
#[inline(always)]
pub fn apply<T: Real>(e: T, dz: T) -> T {
    if dz > T::ZERO {
        // A NaN error stays NaN (the update's fault check then rolls the state back).
        if e.abs() <= dz {
            T::ZERO
        } else if e > T::ZERO {
            e - dz
        } else {
            e + dz
        }
    } else {
        e
    }
}

#[cfg(test)]
mod tests {
    use super::apply;

    #[test]
    fn dead_zone_is_continuous_and_odd() {
        assert_eq!(apply(0.5f64, 0.0), 0.5);
        assert_eq!(apply(0.01f64, 0.02), 0.0);
        assert_eq!(apply(-0.02f64, 0.02), 0.0);
        assert!((apply(0.05f64, 0.02) - 0.03).abs() < 1e-15);
        assert!((apply(-0.05f64, 0.02) + 0.03).abs() < 1e-15);
        // Continuous at the edges of the zone.
        assert!(apply(0.020_000_1f64, 0.02).abs() < 1e-6);
        assert!(apply(f64::NAN, 0.0).is_nan() && apply(f64::NAN, 0.02).is_nan());
        assert!(apply(f32::INFINITY, 0.02) == f32::INFINITY && apply(f32::NEG_INFINITY, 0.02) == f32::NEG_INFINITY);
    }
}
