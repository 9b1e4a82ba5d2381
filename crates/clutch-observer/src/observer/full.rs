//! The full-order observer (18)-(20), continuous time.

use clutch_model::{Model, Real};

use super::shared::{shared_rhs, RhsInput};
use super::state::ObserverVector;
use crate::gains::Gains;

/// Right-hand side of the full-order observer (18)-(20) (docs/design.md §4):
///
/// ```text
/// dy_hat/dt   = v_hat + l_y (y - y_hat)                                          (18a)
/// M dv_hat/dt = -phi(y_hat)^T theta_hat - D_hat v_hat - F z_hat
///               + A_A R T_0 m_hat_A / V_A(y) - A_B R T_0 m_hat_B / V_B(y) - A_0 P_0
///               + l_v (dy/dt - v_hat)                                            (18b)
/// dz_hat/dt   = (K_z/F) (v_hat - |dy/dt| z_hat)                                  (18c)
/// dm_hat_A/dt = w_v(p_hat_A, u) + (l_m / V_A(y)) (dy/dt - v_hat)                 (18d)
/// dm_hat_B/dt = w_r(p_hat_B)                                                     (18e)
/// dtheta_hat/dt = -Gamma phi(y_hat) (dy/dt - v_hat)                              (19)
/// dD_hat/dt     = -gamma_D v_hat (dy/dt - v_hat)                                 (20)
/// ```
///
/// The volumes use the measured `y`, not `y_hat`. `input.gamma` is the Gamma in force (the
/// schedule applied); `input.opening` the valve opening (12)-(13) of the duties.
#[inline(always)]
pub fn full_order_rhs<T: Real>(
    model: &Model<T>,
    gains: &Gains<T>,
    x: &ObserverVector<T>,
    input: &RhsInput<T>,
) -> ObserverVector<T> {
    let mut d = shared_rhs(model, gains, x, input, x.y_hat);
    // (18a): dy_hat/dt = v_hat + l_y (y - y_hat)
    d.y_hat = x.v_hat + gains.l_y * (input.y - x.y_hat);
    d
}
