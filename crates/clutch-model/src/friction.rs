//! Friction (5) and the simplified LuGre dynamics (6).

use crate::real::Real;

/// Friction force (5): `f_f(v, z) = D v + F z`, N, for velocity `v` (m/s), normalised
/// friction state `z`, damping `d` (N s/m) and Coulomb coefficient `f` (N).
#[inline]
pub fn friction_force<T: Real>(d: T, f: T, v: T, z: T) -> T {
    d * v + f * z
}

/// LuGre state rate (6): `dz/dt = (K_z / F) (v - |v| z)`, 1/s.
///
/// `z` relaxes to `sign(v)` at the rate `(K_z / F) |v|`; `(F / K_z) z` is the pre-sliding
/// deflection in metres.
#[inline]
pub fn z_rate<T: Real>(k_z: T, f: T, v: T, z: T) -> T {
    (k_z / f) * (v - v.abs() * z)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sliding_steady_state_is_coulomb_plus_viscous() {
        // At z = sign(v), dz/dt = 0 and the force is D v + F sign(v).
        assert_eq!(z_rate(6e6, 300.0, 0.01, 1.0), 0.0);
        assert_eq!(z_rate(6e6, 300.0, -0.01, -1.0), 0.0);
        assert_eq!(friction_force(2000.0, 300.0, 0.01, 1.0), 320.0);
        // Pre-sliding: from z = 0 the rate is (K_z / F) v.
        assert!((z_rate(6e6, 300.0, 1e-3, 0.0) - 20.0).abs() < 1e-12);
        assert!(z_rate(6e6, 300.0, -1e-3, 0.5) < 0.0);
    }
}
