//! The validated model and the plant right-hand side (17).

use crate::error::ParamError;
use crate::friction::{friction_force, z_rate};
use crate::load::LoadBasis;
use crate::params::Params;
use crate::real::Real;
use crate::valve::{mean_opening, orifice_flow, orifice_root, Duties, Opening};

/// Plant state `x = (y, v, z, m_A, m_B)` of (17).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct PlantState<T> {
    /// Piston position `y`, m (0 = clutch engaged).
    pub y: T,
    /// Piston velocity `v`, m/s.
    pub v: T,
    /// Normalised LuGre friction state `z`, dimensionless.
    pub z: T,
    /// Air mass in chamber A, kg.
    pub m_a: T,
    /// Air mass in chamber B, kg.
    pub m_b: T,
}

impl<T: Real> PlantState<T> {
    /// `self + k d`, component-wise (an integrator stage).
    #[inline]
    #[must_use]
    pub fn add_scaled(self, k: T, d: Self) -> Self {
        Self {
            y: self.y + k * d.y,
            v: self.v + k * d.v,
            z: self.z + k * d.z,
            m_a: self.m_a + k * d.m_a,
            m_b: self.m_b + k * d.m_b,
        }
    }

    /// True if every component is finite.
    pub fn is_finite(&self) -> bool {
        self.y.is_finite() && self.v.is_finite() && self.z.is_finite() && self.m_a.is_finite() && self.m_b.is_finite()
    }
}

/// A validated parameter set with the load basis solved from its knots: the physics.
///
/// Built only by [`Params::validate`], so every method may assume physical parameters.
/// Every equation of the model exists once, here and in the modules it calls; the plant
/// simulation and the observer both use it.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Model<T> {
    p: Params<T>,
    basis: LoadBasis<T>,
    rt: T,
    /// `1 / M`, 1/kg.
    inv_m: T,
    /// `K_z / F`, 1/m.
    kz_over_f: T,
    /// `1 / (rho_0 C_supp P_S)` and `1 / (rho_0 C_ex P_S)`, s/kg.
    inv_flow_ref: [T; 2],
}

impl<T: Real> Params<T> {
    /// Check every field once and build the model the physics functions use.
    ///
    /// # Errors
    /// The first field that cannot describe a physical actuator, with its value.
    pub fn validate(&self) -> Result<Model<T>, ParamError> {
        Ok(Model::from_validated(*self, self.check()?))
    }
}

impl<T: Real> Model<T> {
    pub(crate) fn from_validated(p: Params<T>, basis: LoadBasis<T>) -> Self {
        let inv_flow_ref = [T::ONE / (p.rho_0 * p.c_supp * p.p_s), T::ONE / (p.rho_0 * p.c_ex * p.p_s)];
        Self { p, basis, rt: p.r * p.t_0, inv_m: T::ONE / p.m, kz_over_f: p.k_z / p.f, inv_flow_ref }
    }

    /// The same model with load weights `theta` and damping `d` (N s/m) instead of its own
    /// (the basis and every derived constant do not depend on them). For a truth that
    /// changes during a run; the caller keeps `d` positive and both finite.
    pub fn with_load_and_damping(&self, theta: [T; 2], d: T) -> Self {
        Self { p: Params { theta, d, ..self.p }, ..*self }
    }

    /// The parameters this model was built from.
    #[inline]
    pub fn params(&self) -> &Params<T> {
        &self.p
    }

    /// The load basis of Appendix A.
    #[inline]
    pub fn basis(&self) -> &LoadBasis<T> {
        &self.basis
    }

    /// `R T_0`, J/kg.
    #[inline]
    pub fn rt(&self) -> T {
        self.rt
    }

    /// `1 / M`, 1/kg.
    #[inline]
    pub fn inv_m(&self) -> T {
        self.inv_m
    }

    /// `1 / (rho_0 C_supp P_S)`, s/kg: the reciprocal of the largest supply flow (from
    /// vacuum into the supply pressure), which makes a flow a dimensionless fraction.
    #[inline]
    pub fn inv_supply_ref(&self) -> T {
        self.inv_flow_ref[0]
    }

    /// `1 / (rho_0 C_ex P_S)`, s/kg: the same for the exhaust valve.
    #[inline]
    pub fn inv_exhaust_ref(&self) -> T {
        self.inv_flow_ref[1]
    }

    /// `K_z / F` of (6), 1/m.
    #[inline]
    pub fn kz_over_f(&self) -> T {
        self.kz_over_f
    }

    /// Chamber-A volume `V_A(y) = V_A,0 + A_A y`, m^3.
    #[inline]
    pub fn volume_a(&self, y: T) -> T {
        self.p.v_a0 + self.p.a_a * y
    }

    /// Chamber-B volume `V_B(y) = V_B,0 - A_B y`, m^3.
    #[inline]
    pub fn volume_b(&self, y: T) -> T {
        self.p.v_b0 - self.p.a_b * y
    }

    /// Chamber-A pressure (2): `p_A = R T_0 m_A / V_A(y)`, Pa.
    #[inline]
    pub fn pressure_a(&self, m_a: T, y: T) -> T {
        self.rt * m_a / self.volume_a(y)
    }

    /// Chamber-B pressure (3): `p_B = R T_0 m_B / V_B(y)`, Pa.
    #[inline]
    pub fn pressure_b(&self, m_b: T, y: T) -> T {
        self.rt * m_b / self.volume_b(y)
    }

    /// Chamber-A air mass for pressure `p` (Pa) at position `y` (m), kg: inverse of (2).
    #[inline]
    pub fn mass_a(&self, p: T, y: T) -> T {
        p * self.volume_a(y) / self.rt
    }

    /// Chamber-B air mass for pressure `p` (Pa) at position `y` (m), kg: inverse of (3).
    #[inline]
    pub fn mass_b(&self, p: T, y: T) -> T {
        p * self.volume_b(y) / self.rt
    }

    /// Clutch load (4) with the model's own `theta`, N.
    #[inline]
    pub fn load(&self, y: T) -> T {
        self.basis.load(y, self.p.theta)
    }

    /// Supply flow `w_c,supp(p_A)` of a fully open valve, Table II (`p_l = p_A`,
    /// `p_h = P_S`), kg/s.
    #[inline]
    pub fn supply_flow(&self, p_a: T) -> T {
        orifice_flow(self.p.rho_0, self.p.c_supp, p_a, self.p.p_s)
    }

    /// Exhaust flow `w_c,ex(p_A)` of a fully open valve, Table II (`p_l = P_0`,
    /// `p_h = p_A`), kg/s out of chamber A.
    #[inline]
    pub fn exhaust_flow(&self, p_a: T) -> T {
        orifice_flow(self.p.rho_0, self.p.c_ex, self.p.p_0, p_a)
    }

    /// The pressure factor of the supply flow, `sqrt((P_S - p_A)(P_S + p_A))`, Pa:
    /// `w_c,supp(p_A) = rho_0 C_supp` times it (see [`orifice_root`]).
    #[inline]
    pub fn supply_root(&self, p_a: T) -> T {
        orifice_root(p_a, self.p.p_s)
    }

    /// The pressure factor of the exhaust flow, `sqrt((p_A - P_0)(p_A + P_0))`, Pa.
    #[inline]
    pub fn exhaust_root(&self, p_a: T) -> T {
        orifice_root(self.p.p_0, p_a)
    }

    /// The conductances `rho_0 C_supp` and `rho_0 C_ex` of the two valves, kg/(s Pa): a
    /// fully open valve's flow is its conductance times its pressure factor.
    #[inline]
    pub fn valve_conductances(&self) -> [T; 2] {
        [self.p.rho_0 * self.p.c_supp, self.p.rho_0 * self.p.c_ex]
    }

    /// Mean valve openings (12)-(13) for the duties `u`.
    #[inline]
    pub fn mean_opening(&self, u: Duties<T>) -> Opening<T> {
        Opening { supp: mean_opening(u.supp, self.p.r_0, self.p.r_1), ex: mean_opening(u.ex, self.p.r_0, self.p.r_1) }
    }

    /// Valve-set flow (11) into chamber A for given valve openings, kg/s:
    /// `w_v = w_c,supp(p_A) y_supp - w_c,ex(p_A) y_ex`.
    #[inline]
    pub fn valve_flow_opening(&self, p_a: T, o: Opening<T>) -> T {
        // A closed valve contributes nothing: skip its square root (the controller rarely
        // opens both).
        let supply = if o.supp > T::ZERO { self.supply_flow(p_a) * o.supp } else { T::ZERO };
        let exhaust = if o.ex > T::ZERO { self.exhaust_flow(p_a) * o.ex } else { T::ZERO };
        supply - exhaust
    }

    /// Valve-set flow (11) into chamber A for PWM duties `u` (mean-value model), kg/s.
    #[inline]
    pub fn valve_flow(&self, p_a: T, u: Duties<T>) -> T {
        self.valve_flow_opening(p_a, self.mean_opening(u))
    }

    /// Outlet-restriction flow (14) into chamber B, kg/s: `w_r = w_in - w_out`, inflow
    /// from ambient when `p_B < P_0`, outflow when `p_B > P_0` (Table II).
    #[inline]
    pub fn restriction_flow(&self, p_b: T) -> T {
        let (rho, c, p_0) = (self.p.rho_0, self.p.c_r, self.p.p_0);
        if p_b < p_0 {
            orifice_flow(rho, c, p_b, p_0)
        } else {
            -orifice_flow(rho, c, p_0, p_b)
        }
    }

    /// Net pressure force on the piston, N: `A_A p_A - A_B p_B - A_0 P_0`.
    #[inline]
    pub fn pressure_force(&self, p_a: T, p_b: T) -> T {
        self.p.a_a * p_a - self.p.a_b * p_b - self.p.a_0 * self.p.p_0
    }

    /// Right-hand side of (17) with the mean-value valve model and the model's own load:
    /// `dx/dt = f(x, u)`. No end stops (see [`Model::rhs_with`]).
    #[inline]
    pub fn rhs(&self, x: &PlantState<T>, u: Duties<T>) -> PlantState<T> {
        self.rhs_with(x, self.mean_opening(u), self.load(x.y))
    }

    /// Right-hand side of (17) for given valve openings and clutch load `f_l` (N):
    ///
    /// ```text
    /// dy/dt   = v
    /// M dv/dt = -f_l - (D v + F z) + A_A p_A - A_B p_B - A_0 P_0
    /// dz/dt   = (K_z/F)(v - |v| z)
    /// dm_A/dt = w_v(p_A, opening),  dm_B/dt = w_r(p_B)
    /// ```
    ///
    /// No end stops: a truth plant adds them with [`Model::end_stop_rate`] and
    /// [`Model::end_stop_clamp`].
    #[inline]
    pub fn rhs_with(&self, x: &PlantState<T>, o: Opening<T>, f_l: T) -> PlantState<T> {
        let p = &self.p;
        let p_a = self.pressure_a(x.m_a, x.y);
        let p_b = self.pressure_b(x.m_b, x.y);
        let force = -f_l - friction_force(p.d, p.f, x.v, x.z) + self.pressure_force(p_a, p_b);
        PlantState {
            y: x.v,
            v: force * self.inv_m,
            z: z_rate(self.kz_over_f, x.v, x.z),
            m_a: self.valve_flow_opening(p_a, o),
            m_b: self.restriction_flow(p_b),
        }
    }

    /// End stops in the right-hand side: a piston resting on a stop (`y <= 0` moving down
    /// or `y >= y_max` moving up) is held there while the net force pushes into the stop.
    ///
    /// The stops are inelastic and rigid; together with [`Model::end_stop_clamp`] after
    /// each step they keep `y` in `[0, y_max]`. Only truth plants use them: the observer's
    /// estimate is never clamped.
    #[inline]
    pub fn end_stop_rate(&self, x: &PlantState<T>, mut dx: PlantState<T>) -> PlantState<T> {
        let at_low = x.y <= T::ZERO && x.v <= T::ZERO && dx.v <= T::ZERO;
        let at_high = x.y >= self.p.y_max && x.v >= T::ZERO && dx.v >= T::ZERO;
        if at_low || at_high {
            dx.y = T::ZERO;
            dx.v = T::ZERO;
            // Friction state rests with the piston.
            dx.z = T::ZERO;
        }
        dx
    }

    /// Inelastic impact: a state past a stop is put back on it with its velocity into the
    /// stop removed.
    #[inline]
    pub fn end_stop_clamp(&self, mut x: PlantState<T>) -> PlantState<T> {
        if x.y <= T::ZERO {
            x.y = T::ZERO;
            x.v = x.v.max(T::ZERO);
        } else if x.y >= self.p.y_max {
            x.y = self.p.y_max;
            x.v = x.v.min(T::ZERO);
        }
        x
    }

    /// The rest state: both chambers at `P_0` at position `y`, at rest.
    pub fn rest_state(&self, y: T) -> PlantState<T> {
        PlantState { y, v: T::ZERO, z: T::ZERO, m_a: self.mass_a(self.p.p_0, y), m_b: self.mass_b(self.p.p_0, y) }
    }
}
