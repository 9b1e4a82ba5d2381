//! The part of the continuous observer that both orders share: (18b)-(18e), (19) and (20),
//! and the dispatch to the right-hand side of an order.

use clutch_model::{Model, Opening, Real};

use super::state::ObserverVector;
use super::{full_order_rhs, reduced_order_rhs};
use crate::config::Order;
use crate::gains::Gains;

/// The measured signals the continuous observer is driven by at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhsInput<T> {
    /// Measured position `y`, m (used in the volumes and in (18a)).
    pub y: T,
    /// Measured velocity `dy/dt`, m/s. The discrete observer never differentiates `y`:
    /// it passes the displacement of a sub-step divided by the sub-step, so that
    /// `h l (dy/dt - v_hat)` is the increment of Appendix B.
    pub dy_dt: T,
    /// The speed in the `|.| z_hat` term of (18c), m/s: `|dy/dt|` in the paper (see
    /// [`FrictionSpeed`](crate::FrictionSpeed) for the alternatives).
    pub friction_speed: T,
    /// Valve openings (12)-(13) of the applied duties.
    pub opening: Opening<T>,
    /// Gamma in force (schedule applied).
    pub gamma: [[T; 2]; 2],
    /// `gamma_F` in force, N/m: 0 unless `F_hat` is adapted ([`ExtraAdaptation`](crate::ExtraAdaptation)).
    pub gamma_f: T,
    /// `gamma_C` in force, 1/m: 0 unless the conductance scales are adapted.
    pub gamma_c: T,
    /// Dead zone on the error the adaptation laws see, m/s (0: none).
    pub dead_zone: T,
}

/// Everything of (18b)-(20) that the two orders share; `y_phi` is where `phi` is evaluated
/// (`y_hat` in the full order, the measured `y` in the reduced one). The returned `y_hat`
/// rate is zero: each order sets its own.
#[inline(always)]
pub(crate) fn shared_rhs<T: Real>(
    model: &Model<T>,
    g: &Gains<T>,
    x: &ObserverVector<T>,
    inp: &RhsInput<T>,
    y_phi: T,
) -> ObserverVector<T> {
    // The injection factor (dy/dt - v_hat) of every correction term.
    let innov = inp.dy_dt - x.v_hat;
    let phi = model.basis().phi(y_phi);
    // Pressures from the estimated masses at the measured volumes, (2)-(3), evaluated as
    // (R T_0 / V) m: the volume factors do not wait for the masses, which keeps them off
    // the dependency chain from one sub-step's masses to the next.
    let inv_va = T::ONE / model.volume_a(inp.y);
    let p_a = (model.rt() * inv_va) * x.m_hat_a;
    let p_b = (model.rt() / model.volume_b(inp.y)) * x.m_hat_b;
    // (18b): M dv_hat/dt = -phi^T theta_hat - (D_hat v_hat + F z_hat) + pressure force + l_v (dy/dt - v_hat)
    let load = phi[0] * x.theta_hat[0] + phi[1] * x.theta_hat[1];
    let friction = clutch_model::friction::friction_force(x.d_hat, x.f_hat, x.v_hat, x.z_hat);
    let force = -load - friction + model.pressure_force(p_a, p_b) + g.l_v * innov;
    // (18c): dz_hat/dt = (K_z/F)(v_hat - |dy/dt| z_hat); the paper's |dy/dt| (not |v_hat|)
    // unless the configuration chooses another speed
    let dz = model.kz_over_f() * (x.v_hat - inp.friction_speed * x.z_hat);
    // (18d): dm_hat_A/dt = w_v(p_hat_A, u) + (l_m / V_A(y)) (dy/dt - v_hat), each valve's
    // flow rho_0 C sqrt((p_h - p_l)(p_h + p_l)) times its opening and its conductance scale
    // (1 unless adapted), the factors that do not wait for the mass multiplied first; a
    // closed valve contributes nothing (no square root, and no product with its opening)
    let o = inp.opening;
    let [c_supp, c_ex] = model.valve_conductances();
    // (w_c y, s w_c y) of each valve: the flow at scale 1 (for the scales' adaptation) and
    // the scaled flow (for the mass)
    let (w_supp, s_supp) = if o.supp > T::ZERO {
        let (g, r) = (c_supp * o.supp, model.supply_root(p_a));
        (g * r, (x.c_scale[0] * g) * r)
    } else {
        (T::ZERO, T::ZERO)
    };
    let (w_ex, s_ex) = if o.ex > T::ZERO {
        let (g, r) = (c_ex * o.ex, model.exhaust_root(p_a));
        (g * r, (x.c_scale[1] * g) * r)
    } else {
        (T::ZERO, T::ZERO)
    };
    let dm_a = (s_supp - s_ex) + g.l_m * inv_va * innov;
    // (18e): dm_hat_B/dt = w_r(p_hat_B)
    let dm_b = model.restriction_flow(p_b);
    // The error the adaptation laws see: the injection error less the dead zone
    // (ExtraAdaptation and Leakage are the other robust modifications; dead_zone.rs).
    let innov = crate::dead_zone::apply(innov, inp.dead_zone);
    // (19): dtheta_hat/dt = -Gamma phi (dy/dt - v_hat)
    let [[g11, g12], [g21, g22]] = inp.gamma;
    let dtheta = [-(g11 * phi[0] + g12 * phi[1]) * innov, -(g21 * phi[0] + g22 * phi[1]) * innov];
    // (20): dD_hat/dt = -gamma_D v_hat (dy/dt - v_hat); (21g) then reads dD~/dt = gamma_D v_hat v~
    let dd = -g.gamma_d * x.v_hat * innov;
    // Further adapted parameters (extra.rs): dF_hat/dt = -gamma_F z_hat e, and the
    // conductance scales ds/dt = +-gamma_C (w / w_ref) e with w_ref = rho_0 C P_S
    let df = -inp.gamma_f * x.z_hat * innov;
    let dc = if inp.gamma_c > T::ZERO {
        let k = inp.gamma_c * innov;
        [k * (w_supp * model.inv_supply_ref()), -k * (w_ex * model.inv_exhaust_ref())]
    } else {
        [T::ZERO; 2]
    };
    ObserverVector {
        y_hat: T::ZERO,
        v_hat: force * model.inv_m(),
        z_hat: dz,
        m_hat_a: dm_a,
        m_hat_b: dm_b,
        theta_hat: dtheta,
        d_hat: dd,
        f_hat: df,
        c_scale: dc,
    }
}

/// Right-hand side of the chosen order (docs/design.md §4).
#[inline(always)]
pub fn observer_rhs<T: Real>(
    order: Order,
    model: &Model<T>,
    gains: &Gains<T>,
    x: &ObserverVector<T>,
    input: &RhsInput<T>,
) -> ObserverVector<T> {
    match order {
        Order::Full => full_order_rhs(model, gains, x, input),
        Order::Reduced => reduced_order_rhs(model, gains, x, input),
    }
}
