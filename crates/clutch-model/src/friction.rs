//! Friction (5) and the simplified LuGre dynamics (6).

use crate::real::Real;

/// Friction force (5): `f_f(v, z) = D v + F z`, N, for velocity `v` (m/s), normalised
/// friction state `z`, damping `d` (N s/m) and Coulomb coefficient `f` (N).
#[inline]
pub fn friction_force<T: Real>(d: T, f: T, v: T, z: T) -> T {
    d * v + f * z
}

/// LuGre state rate (6): `dz/dt = (K_z / F) (v - |v| z)`, 1/s, for `kz_over_f = K_z / F`
/// (1/m).
///
/// `z` relaxes to `sign(v)` at the rate `(K_z / F) |v|`; `(F / K_z) z` is the pre-sliding
/// deflection in metres.
#[inline]
pub fn z_rate<T: Real>(kz_over_f: T, v: T, z: T) -> T {
    kz_over_f * (v - v.abs() * z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_steady_state_is_coulomb_plus_viscous() {
        // At z = sign(v), dz/dt = 0 and the force is D v + F sign(v).
        let kf = 6e6 / 300.0;
        assert_eq!(z_rate(kf, 0.01, 1.0), 0.0);
        assert_eq!(z_rate(kf, -0.01, -1.0), 0.0);
        assert_eq!(friction_force(2000.0, 300.0, 0.01, 1.0), 320.0);
        // Pre-sliding: from z = 0 the rate is (K_z / F) v.
        assert!((z_rate(kf, 1e-3, 0.0) - 20.0).abs() < 1e-12);
        assert!(z_rate(kf, -1e-3, 0.5) < 0.0);
    }
}
