//! The reduced-order baseline (the paper's reference \[24\]), continuous time.

use clutch_model::{Model, Real};

use super::shared::{shared_rhs, RhsInput};
use super::state::ObserverVector;
use crate::gains::Gains;

/// Right-hand side of the reduced-order observer: (18b)-(20) without the `y_hat` state,
/// with `phi` evaluated at the measured position `y`:
///
/// ```text
/// M dv_hat/dt = -phi(y)^T theta_hat - D_hat v_hat - F z_hat + ... + l_v (dy/dt - v_hat)
/// dtheta_hat/dt = -Gamma phi(y) (dy/dt - v_hat)
/// ```
///
/// The other equations are those of [`full_order_rhs`](super::full_order_rhs). The returned
/// `y_hat` rate is `dy/dt`, so that a reported `y_hat` follows the measurement.
#[inline(always)]
pub fn reduced_order_rhs<T: Real>(
    model: &Model<T>,
    gains: &Gains<T>,
    x: &ObserverVector<T>,
    input: &RhsInput<T>,
) -> ObserverVector<T> {
    let mut d = shared_rhs(model, gains, x, input, input.y);
    d.y_hat = input.dy_dt;
    d
}
