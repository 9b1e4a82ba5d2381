//! Table I: the physical parameters of the actuator, with their provenance.

use crate::error::{finite, in_range, positive, ParamError};
use crate::load::LoadBasis;
use crate::real::Real;

/// Physical parameters of the clutch actuator (Table I), SI units throughout.
///
/// The defaults are those of docs/design.md §3.1; each field says where its
/// value comes from. Build a [`Model`] with [`Params::validate`], which checks every field
/// once; the physics functions then take the validated model.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(default, deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>, Params<T>: Default"))
)]
pub struct Params<T> {
    /// `M`, piston and rod mass, kg. Textbook problem on this actuator (secondary source).
    /// Accepted: 1 g to 1 t.
    pub m: T,
    /// `A_A`, piston area on the chamber-A side, m^2. Textbook. Accepted: 1 mm^2 to 1 m^2.
    pub a_a: T,
    /// `A_B`, piston area on the chamber-B side, m^2. Textbook. Accepted: 1 mm^2 to 1 m^2.
    pub a_b: T,
    /// `A_0`, rod area on which the ambient pressure acts, m^2. Derived as `A_A - A_B`, so
    /// that with `p_B = P_0` the pressure force is the paper's `A_A (p_A - P_0)`. Accepted:
    /// above 0, up to 1 m^2.
    pub a_0: T,
    /// `V_A,0`, chamber-A volume at `y = 0`, m^3. Textbook. Accepted: 1 mm^3 to 1 m^3.
    pub v_a0: T,
    /// `V_B,0`, chamber-B volume at `y = 0`, m^3. Proposed (must exceed `A_B y_max`).
    /// Accepted: 1 mm^3 to 1 m^3.
    pub v_b0: T,
    /// `P_0`, ambient pressure, Pa (absolute). Standard atmosphere. Accepted: 0.1 to 2 bar
    /// (sea level is 1.013 bar, the highest roads about 0.5 bar).
    pub p_0: T,
    /// `P_S`, supply pressure, Pa (absolute). Truck air system, 8-10 bar. Accepted: above
    /// `P_0`, up to 100 bar (ten times a truck's air system).
    pub p_s: T,
    /// `T_0`, air temperature, K. Standard air. Accepted: 150 K to 500 K.
    pub t_0: T,
    /// `R`, specific gas constant of air, J/(kg K). Accepted: 10 to 1e4 (the heaviest
    /// gases are near 30, hydrogen 4124).
    pub r: T,
    /// `rho_0`, air density at ambient conditions, kg/m^3. Accepted: 1e-3 to 100.
    pub rho_0: T,
    /// `C_supp`, supply valve conductance of (9), m^3/(s Pa). Derived from Table III:
    /// 14 l/s maximum volumetric flow at `P_S`. Accepted for every conductance: above 0, up
    /// to 1e-5 (10 m^3/s at 10 bar, a thousand times the largest valve of Table III).
    pub c_supp: T,
    /// `C_ex`, exhaust valve conductance, m^3/(s Pa). Derived from Table III: 16 l/s.
    pub c_ex: T,
    /// `C_r`, conductance of the chamber-B outlet restriction, m^3/(s Pa). Proposed.
    pub c_r: T,
    /// `R_0`, PWM duty at which a valve starts to open (12)-(13), dimensionless.
    /// Derived: 0.5 ms opening time in a 10 ms PWM period.
    pub r_0: T,
    /// `R_1`, PWM duty at which a valve is fully open, dimensionless. Derived: a valve
    /// that is off for less than its 2.5 ms closing time never closes.
    pub r_1: T,
    /// `D`, viscous damping coefficient (5), N s/m. Textbook. Accepted: above 0, up to 1e6.
    pub d: T,
    /// `F`, Coulomb friction coefficient (5), N. Proposed (hysteresis about +-24 kPa).
    /// Accepted: above 0, up to 1e5 N (ten times the largest pressure force, `A_A P_S`).
    pub f: T,
    /// `K_z`, pre-sliding stiffness (6), N/m. Proposed (about 50 um pre-sliding).
    /// Accepted: above 0, up to 1e12.
    pub k_z: T,
    /// `theta`, weights of the load basis (4), dimensionless. Paper Fig. 2. Accepted:
    /// `|theta_i| <= 1e4` (`phi_1` is 400 N per unit: 4 MN, far above any clutch load).
    pub theta: [T; 2],
    /// `k = (k1, k2, k3)`, knots of the load basis (Appendix A), m. Accepted: increasing,
    /// in `[0, 1]` m.
    pub knots: [T; 3],
    /// `y_max`, piston stroke: the plant's end stops are at 0 and `y_max`, m. Accepted:
    /// above 0, up to 1 m.
    pub y_max: T,
}

impl Default for Params<f64> {
    fn default() -> Self {
        let a_a = 0.0123;
        let a_b = 0.0115;
        Self {
            m: 10.0,
            a_a,
            a_b,
            a_0: a_a - a_b,
            v_a0: 1.48e-4,
            v_b0: 2.5e-4,
            p_0: 1.013e5,
            p_s: 9.5e5,
            t_0: 298.0,
            r: 287.0,
            rho_0: 1.185,
            c_supp: 1.48e-8,
            c_ex: 1.68e-8,
            c_r: 2e-8,
            r_0: 0.05,
            r_1: 0.75,
            d: 2000.0,
            f: 300.0,
            k_z: 6e6,
            theta: [4.0, 5.0],
            knots: [0.0, 0.5e-3, 8e-3],
            y_max: 15e-3,
        }
    }
}

impl Default for Params<f32> {
    fn default() -> Self {
        Params::<f64>::default().cast()
    }
}

impl<T: Real> Params<T> {
    /// The same parameters in another float type (rounded to nearest).
    pub fn cast<U: Real>(&self) -> Params<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Params {
            m: c(self.m),
            a_a: c(self.a_a),
            a_b: c(self.a_b),
            a_0: c(self.a_0),
            v_a0: c(self.v_a0),
            v_b0: c(self.v_b0),
            p_0: c(self.p_0),
            p_s: c(self.p_s),
            t_0: c(self.t_0),
            r: c(self.r),
            rho_0: c(self.rho_0),
            c_supp: c(self.c_supp),
            c_ex: c(self.c_ex),
            c_r: c(self.c_r),
            r_0: c(self.r_0),
            r_1: c(self.r_1),
            d: c(self.d),
            f: c(self.f),
            k_z: c(self.k_z),
            theta: [c(self.theta[0]), c(self.theta[1])],
            knots: [c(self.knots[0]), c(self.knots[1]), c(self.knots[2])],
            y_max: c(self.y_max),
        }
    }

    /// Check every field against its accepted range (given in its doc: wide enough for any
    /// pneumatic clutch actuator, narrow enough to catch a unit or exponent mistake) and
    /// solve the load basis from the knots (the work of
    /// [`Params::validate`], which wraps the result in a [`Model`](crate::Model)).
    ///
    /// # Errors
    /// The first field that cannot describe a physical actuator, with its value.
    pub(crate) fn check(&self) -> Result<LoadBasis<T>, ParamError> {
        let g = |x: T| x.to_f64();
        // (field, value, smallest, largest accepted value), the reasons in the field docs.
        // Every one must be positive: that is checked first, so that a sign error says so.
        for (field, value, min, max) in [
            ("m", self.m, 1e-3, 1e3),
            ("a_a", self.a_a, 1e-6, 1.0),
            ("a_b", self.a_b, 1e-6, 1.0),
            ("a_0", self.a_0, 0.0, 1.0),
            ("v_a0", self.v_a0, 1e-9, 1.0),
            ("v_b0", self.v_b0, 1e-9, 1.0),
            ("p_0", self.p_0, 1e4, 2e5),
            ("p_s", self.p_s, 0.0, 1e7),
            ("t_0", self.t_0, 150.0, 500.0),
            ("r", self.r, 10.0, 1e4),
            ("rho_0", self.rho_0, 1e-3, 100.0),
            ("c_supp", self.c_supp, 0.0, 1e-5),
            ("c_ex", self.c_ex, 0.0, 1e-5),
            ("c_r", self.c_r, 0.0, 1e-5),
            ("d", self.d, 0.0, 1e6),
            ("f", self.f, 0.0, 1e5),
            ("k_z", self.k_z, 0.0, 1e12),
            ("y_max", self.y_max, 0.0, 1.0),
        ] {
            let v = positive(field, g(value))?;
            in_range(field, v, min, max)?;
        }
        in_range("theta[0]", g(self.theta[0]), -1e4, 1e4)?;
        in_range("theta[1]", g(self.theta[1]), -1e4, 1e4)?;
        for (field, k) in [("knots[0]", self.knots[0]), ("knots[1]", self.knots[1]), ("knots[2]", self.knots[2])] {
            in_range(field, g(k), 0.0, 1.0)?;
        }
        if self.p_s <= self.p_0 {
            return Err(ParamError::SupplyBelowAmbient { p_s: g(self.p_s), p_0: g(self.p_0) });
        }
        let (r_0, r_1) = (finite("r_0", g(self.r_0))?, finite("r_1", g(self.r_1))?);
        if !(0.0 <= r_0 && r_0 < r_1 && r_1 <= 1.0) {
            return Err(ParamError::ValveThresholds { r_0, r_1 });
        }
        let v_b_end = g(self.v_b0) - g(self.a_b) * g(self.y_max);
        if v_b_end <= 0.0 {
            return Err(ParamError::VolumeBAtStroke { volume: v_b_end });
        }
        LoadBasis::from_knots(self.knots)
    }
}
