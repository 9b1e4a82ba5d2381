//! The Lyapunov function (26), its time derivative along the code's own right-hand sides,
//! and the gain condition (30) of Proposition 1.
//!
//! With the gains of Table IV the condition (30) fails by about three orders of magnitude:
//! `2 K theta_max / l_v` is about 1e4 1/s against `l_y = 10` 1/s. The paper's gains are
//! empirical, and Proposition 1 does not cover them; [`gain_condition`] reports the margin
//! for any gains, and the property tests use gains that satisfy it.

use clutch_model::{Duties, Model, PlantState, Real};

use crate::gains::Gains;
use crate::observer::{full_order_rhs, ObserverVector, RhsInput};

/// The domain on which `b_0` is computed and the property tests sample states.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Domain<T> {
    /// Position range, m.
    pub y: (T, T),
    /// Largest speed, m/s.
    pub v_max: T,
    /// Largest `|z|`.
    pub z_max: T,
    /// Chamber-A pressure range, Pa.
    pub p_a: (T, T),
    /// Chamber-B pressure range, Pa. Must exclude 0: `dw_r/dp_B = 0` at `p_B = 0`.
    pub p_b: (T, T),
}

impl<T: Real> Domain<T> {
    /// The stated domain: `y` in `[0, y_max]`, `|v| <= 0.5` m/s, `|z| <= 1`, `p_A` in
    /// `[P_0, P_S]`, `p_B` in `[P_0 / 2, P_S]`.
    pub fn standard(model: &Model<T>) -> Self {
        let p = model.params();
        Self {
            y: (T::ZERO, p.y_max),
            v_max: T::HALF,
            z_max: T::ONE,
            p_a: (p.p_0, p.p_s),
            p_b: (p.p_0 * T::HALF, p.p_s),
        }
    }
}

/// `-d w_r / d p_B` at `p_B`, kg/(s Pa), from (9)-(10) and (14): `rho_0 C_r p_B /
/// sqrt(|P_0^2 - p_B^2|)` (infinite at `p_B = P_0`).
pub fn restriction_slope<T: Real>(model: &Model<T>, p_b: T) -> T {
    let p = model.params();
    let gap = (p.p_0 * p.p_0 - p_b * p_b).abs();
    if gap > T::ZERO {
        p.rho_0 * p.c_r * p_b / gap.sqrt()
    } else {
        T::MAX
    }
}

/// `b_0` of (23): a lower bound on `b(t) = -d w_r / d m_B` over the domain, 1/s.
///
/// `-dw_r/dm_B = -(dw_r/dp_B) R T_0 / V_B(y)`. The pressure slope grows toward `P_0` from
/// both sides, so its minimum over `[p_lo, p_hi]` is at an end; the volume factor is
/// smallest at the largest volume, `V_B` at the lowest position.
pub fn b0<T: Real>(model: &Model<T>, domain: &Domain<T>) -> T {
    let slope = restriction_slope(model, domain.p_b.0).min(restriction_slope(model, domain.p_b.1));
    slope * model.rt() / model.volume_b(domain.y.0)
}

/// The constants of (26) besides the gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Weights<T> {
    /// `alpha > 0`, weight of `y~^2`.
    pub alpha: T,
    /// `b_0 > 0` of (23), 1/s.
    pub b0: T,
    /// `V_B,min = inf_y V_B(y)`, m^3.
    pub v_b_min: T,
}

impl<T: Real> Weights<T> {
    /// Weights for `alpha` on `domain`.
    pub fn new(model: &Model<T>, domain: &Domain<T>, alpha: T) -> Self {
        Self { alpha, b0: b0(model, domain), v_b_min: model.volume_b(domain.y.1) }
    }
}

/// The error `x - x_hat` of every state, truth minus estimate; `theta` and `D` from the
/// truth model's parameters.
fn errors<T: Real>(model: &Model<T>, x: &PlantState<T>, e: &ObserverVector<T>) -> ObserverVector<T> {
    let p = model.params();
    ObserverVector {
        y_hat: x.y - e.y_hat,
        v_hat: x.v - e.v_hat,
        z_hat: x.z - e.z_hat,
        m_hat_a: x.m_a - e.m_hat_a,
        m_hat_b: x.m_b - e.m_hat_b,
        theta_hat: [p.theta[0] - e.theta_hat[0], p.theta[1] - e.theta_hat[1]],
        d_hat: p.d - e.d_hat,
    }
}

/// Coefficients `c_i` of `V = sum c_i e_i^2 / 2` (26), except the `theta` block.
fn coefficients<T: Real>(model: &Model<T>, g: &Gains<T>, w: &Weights<T>) -> Option<[T; 7]> {
    let p = model.params();
    let rt = model.rt();
    if !(g.l_m > T::ZERO && w.b0 > T::ZERO && w.v_b_min > T::ZERO) {
        return None;
    }
    let cb = (p.a_b * rt / w.v_b_min).sq() / (p.d * w.b0);
    Some([w.alpha, p.m, p.f * p.f / p.k_z, T::ONE / g.gamma_d, p.a_a * rt / g.l_m, cb, T::ZERO])
}

/// Lyapunov function (26) for true state `x` (with the truth's `theta`, `D` in `model`)
/// and estimate `e`:
///
/// ```text
/// V = a/2 y~^2 + M/2 v~^2 + F^2/(2 K_z) z~^2 + 1/2 theta~^T Gamma^-1 theta~ + D~^2/(2 gamma_D)
///     + A_A R T_0/(2 l_m) m~_A^2 + 1/(2 D b_0) (A_B R T_0 / V_B,min)^2 m~_B^2
/// ```
///
/// `None` if `l_m = 0` or `b_0 <= 0` (the function is then undefined).
pub fn lyapunov<T: Real>(
    model: &Model<T>,
    g: &Gains<T>,
    w: &Weights<T>,
    x: &PlantState<T>,
    e: &ObserverVector<T>,
) -> Option<T> {
    let c = coefficients(model, g, w)?;
    let er = errors(model, x, e);
    let gi = g.gamma_inverse();
    let th = er.theta_hat;
    let theta_term = th[0] * (gi[0][0] * th[0] + gi[0][1] * th[1]) + th[1] * (gi[1][0] * th[0] + gi[1][1] * th[1]);
    let sum = c[0] * er.y_hat.sq()
        + c[1] * er.v_hat.sq()
        + c[2] * er.z_hat.sq()
        + theta_term
        + c[3] * er.d_hat.sq()
        + c[4] * er.m_hat_a.sq()
        + c[5] * er.m_hat_b.sq();
    Some(T::HALF * sum)
}

/// `dV/dt` from given time derivatives of the truth (`dx`, the plant (17)) and of the
/// estimate (`de`, the observer). The truth's `theta` and `D` are constant.
///
/// Returns `(dV/dt, scale)`, where `scale` is the sum of the magnitudes of the terms: a
/// relative tolerance on `dV/dt <= 0` is taken against it.
pub fn lyapunov_rate_from<T: Real>(
    model: &Model<T>,
    g: &Gains<T>,
    w: &Weights<T>,
    x: &PlantState<T>,
    dx: &PlantState<T>,
    e: &ObserverVector<T>,
    de: &ObserverVector<T>,
) -> Option<(T, T)> {
    let c = coefficients(model, g, w)?;
    let er = errors(model, x, e);
    // Error rates: truth rate minus estimate rate; theta and D of the truth are constant.
    let rate = ObserverVector {
        y_hat: dx.y - de.y_hat,
        v_hat: dx.v - de.v_hat,
        z_hat: dx.z - de.z_hat,
        m_hat_a: dx.m_a - de.m_hat_a,
        m_hat_b: dx.m_b - de.m_hat_b,
        theta_hat: [-de.theta_hat[0], -de.theta_hat[1]],
        d_hat: -de.d_hat,
    };
    let gi = g.gamma_inverse();
    let (th, dth) = (er.theta_hat, rate.theta_hat);
    let terms = [
        c[0] * er.y_hat * rate.y_hat,
        c[1] * er.v_hat * rate.v_hat,
        c[2] * er.z_hat * rate.z_hat,
        th[0] * (gi[0][0] * dth[0] + gi[0][1] * dth[1]) + th[1] * (gi[1][0] * dth[0] + gi[1][1] * dth[1]),
        c[3] * er.d_hat * rate.d_hat,
        c[4] * er.m_hat_a * rate.m_hat_a,
        c[5] * er.m_hat_b * rate.m_hat_b,
    ];
    let (mut sum, mut scale) = (T::ZERO, T::ZERO);
    for t in terms {
        sum += t;
        scale += t.abs();
    }
    Some((sum, scale))
}

/// `dV/dt` along the crates' own right-hand sides: the plant (17) (`Model::rhs`, mean-value
/// valves, no end stops) and the full-order observer (section 4) with `dy/dt = v`, the
/// measured `y` equal to the true one, constant Gamma, no gating and no projection.
pub fn lyapunov_rate<T: Real>(
    model: &Model<T>,
    g: &Gains<T>,
    w: &Weights<T>,
    x: &PlantState<T>,
    u: Duties<T>,
    e: &ObserverVector<T>,
) -> Option<(T, T)> {
    let dx = model.rhs(x, u);
    let input = RhsInput { y: x.y, dy_dt: x.v, opening: model.mean_opening(u), gamma: g.gamma };
    let de = full_order_rhs(model, g, e, &input);
    lyapunov_rate_from(model, g, w, x, &dx, e, &de)
}

/// The gain condition (30) of Proposition 1 for given gains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GainCondition<T> {
    /// `K theta_max`, N/m: `K` of (27) times `||theta||`.
    pub k_theta: T,
    /// The `alpha` used.
    pub alpha: T,
    /// `alpha` that minimises the bound: `K theta_max`.
    pub best_alpha: T,
    /// `(alpha + K theta_max)^2 / (2 alpha l_v)`, 1/s: `l_y` must exceed it.
    pub required_l_y: T,
    /// The `l_y` of the gains, 1/s.
    pub l_y: T,
    /// `l_y / required_l_y`: above 1 the condition holds.
    pub margin: T,
}

impl<T: Real> GainCondition<T> {
    /// True if (30) holds.
    pub fn holds(&self) -> bool {
        self.l_y > self.required_l_y
    }
}

/// Evaluate (30) for the gains with `alpha` (or the best `alpha` if `None`); `theta_max` is
/// `||theta||` of `model`'s parameters.
pub fn gain_condition<T: Real>(model: &Model<T>, g: &Gains<T>, alpha: Option<T>) -> GainCondition<T> {
    let th = model.params().theta;
    let k_theta = model.basis().k_max() * (th[0] * th[0] + th[1] * th[1]).sqrt();
    let best = k_theta;
    let a = alpha.unwrap_or(best);
    let required = (a + k_theta).sq() / (T::TWO * a * g.l_v);
    GainCondition { k_theta, alpha: a, best_alpha: best, required_l_y: required, l_y: g.l_y, margin: g.l_y / required }
}
