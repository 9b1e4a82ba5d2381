//! Observer injection and adaptation gains (Table IV).

use clutch_model::Real;

use nalgebra::Matrix2;

use crate::error::ConfigError;

/// Largest accepted `gamma_D`, N s^2/m^3 (see [`Gains::gamma_d`]).
const GAMMA_D_MAX: f64 = 1e12;

/// Largest accepted magnitude of an entry of Gamma, 1/(N m) (see [`Gains::gamma`]).
const GAMMA_MAX: f64 = 1e6;

/// A 2x2 matrix from its rows.
fn matrix<T: Real>(rows: [[T; 2]; 2]) -> Matrix2<T> {
    let [[a, b], [c, d]] = rows;
    Matrix2::new(a, b, c, d)
}

/// Gains of the observer (18)-(20). Defaults: Table IV.
///
/// Each gain has an accepted range ([`Gains::validate`]), given in its doc: wide enough for
/// the paper's gains, the x30 Gamma schedule and the Lyapunov proof's `l_y = 1.5e4`, narrow
/// enough that an exponent or unit mistake is caught before a run rather than as a fault at
/// every step. [`Config::validate`](crate::Config::validate) adds the limit of the explicit
/// Euler sub-step on the two injections.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(default, deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>, Gains<T>: Default"))
)]
pub struct Gains<T> {
    /// `l_y`, position injection (18a), 1/s. Table IV: 10. Accepted: 0 to 1e6 (a bandwidth
    /// of 1 MHz, beyond any position sensor).
    pub l_y: T,
    /// `l_v`, velocity injection (18b), N s/m. Table IV: 2000. Accepted: 0 to 1e8 (5e4 times
    /// the actuator's own damping of 2000 N s/m).
    pub l_v: T,
    /// `l_m`, chamber-A mass injection (18d), kg m^2 (so that `(l_m / V_A) (dy/dt - v_hat)`
    /// is kg/s). Table IV: 1e-5. Accepted: 0 to 1 (at `V_A = 1.5e-4` m^3 and a velocity
    /// error of 1 mm/s that injects 7 kg/s, 400 times the largest valve flow).
    pub l_m: T,
    /// `Gamma`, load adaptation gain (19), symmetric positive definite, 1/(N m):
    /// `dtheta_hat/dt = -Gamma phi (dy/dt - v_hat)`. Table IV: 0.1 I (x30 in 3-6 mm by the
    /// schedule). Accepted: entries of magnitude up to 1e6.
    pub gamma: [[T; 2]; 2],
    /// `gamma_D`, damping adaptation gain (20), N s^2/m^3:
    /// `dD_hat/dt = -gamma_D v_hat (dy/dt - v_hat)`. Table IV: 4e5. Accepted: above 0, up
    /// to 1e12 (at 10 mm/s and an error of 1 mm/s, 1e8 N s/m per second: 5e4 times the
    /// damping itself).
    pub gamma_d: T,
}

impl Default for Gains<f64> {
    /// Table IV: the paper's choice. `Config::paper()` takes it as it is, `Config::default()`
    /// with a tenth of its `l_m` (`DEFAULT_L_M`, docs/design.md §3.2).
    fn default() -> Self {
        Self { l_y: 10.0, l_v: 2000.0, l_m: 1e-5, gamma: [[0.1, 0.0], [0.0, 0.1]], gamma_d: 4e5 }
    }
}

impl Default for Gains<f32> {
    /// Table IV (the paper's choice) rounded to `f32`.
    fn default() -> Self {
        Gains::<f64>::default().cast()
    }
}

impl<T: Real> Gains<T> {
    /// The same gains in another float type.
    pub fn cast<U: Real>(&self) -> Gains<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Gains {
            l_y: c(self.l_y),
            l_v: c(self.l_v),
            l_m: c(self.l_m),
            gamma: [[c(self.gamma[0][0]), c(self.gamma[0][1])], [c(self.gamma[1][0]), c(self.gamma[1][1])]],
            gamma_d: c(self.gamma_d),
        }
    }

    /// Check the gains against their accepted ranges (in the field docs): `l_y`, `l_v`,
    /// `l_m` in `[0, max]`, `gamma_D` in `(0, 1e12]`, Gamma symmetric positive definite with
    /// entries of magnitude at most 1e6, everything finite.
    ///
    /// # Errors
    /// The first gain that breaks these conditions, with its value.
    pub fn validate(&self) -> Result<(), ConfigError> {
        for (field, value, requirement, max) in [
            ("l_y", self.l_y, "finite and in [0, 1e6] 1/s", 1e6),
            ("l_v", self.l_v, "finite and in [0, 1e8] N s/m", 1e8),
            ("l_m", self.l_m, "finite and in [0, 1] kg m^2", 1.0),
        ] {
            let v = value.to_f64();
            if !(v.is_finite() && v >= 0.0 && v <= max) {
                return Err(ConfigError::Gain { field, value: v, requirement });
            }
        }
        let gd = self.gamma_d.to_f64();
        if !(gd.is_finite() && gd > 0.0 && gd <= GAMMA_D_MAX) {
            return Err(ConfigError::Gain {
                field: "gamma_d",
                value: gd,
                requirement: "finite and in (0, 1e12] N s^2/m^3",
            });
        }
        let g = matrix(self.gamma).map(|x| x.to_f64());
        if let Some(&big) = g.iter().find(|x| !(x.abs() <= GAMMA_MAX)) {
            return Err(ConfigError::Gain {
                field: "gamma",
                value: big,
                requirement: "finite with entries in [-1e6, 1e6] 1/(N m)",
            });
        }
        // Symmetric positive definite: symmetric, and its Cholesky factor exists.
        if !(g.m12 == g.m21 && g.cholesky().is_some()) {
            return Err(ConfigError::GammaNotPositiveDefinite { g11: g.m11, g12: g.m12, g21: g.m21, g22: g.m22 });
        }
        Ok(())
    }

    /// `Gamma^-1` in `f64`, for the Lyapunov function (26) (an analysis quantity, never
    /// used in an update); `None` if Gamma is singular or the inverse is not finite.
    pub fn gamma_inverse(&self) -> Option<Matrix2<f64>> {
        let inv = matrix(self.gamma).map(|x| x.to_f64()).try_inverse()?;
        inv.iter().all(|x| x.is_finite()).then_some(inv)
    }
}
