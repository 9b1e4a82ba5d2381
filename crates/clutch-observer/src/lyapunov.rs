//! The Lyapunov function (26), its time derivative along the code's own right-hand sides,
//! and the gain condition (30) of Proposition 1.
//!
//! With the gains of Table IV the condition (30) fails by about three orders of magnitude:
//! `2 K theta_max / l_v` is about 1e4 1/s against `l_y = 10` 1/s. The paper's gains are
//! empirical, and Proposition 1 does not cover them; [`gain_condition`] reports the margin
//! for any gains, and the property tests use gains that satisfy it.

use clutch_model::{Duties, Model, PlantState, Real};
use nalgebra::Vector2;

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

/// The estimation error `x~ = x - x_hat` of every state, truth minus estimate (or the
/// rate of that error), with `theta~` and `D~` against the truth model's parameters.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ErrorVector<T> {
    /// `y~`, m.
    pub y: T,
    /// `v~`, m/s.
    pub v: T,
    /// `z~`.
    pub z: T,
    /// `m~_A`, kg.
    pub m_a: T,
    /// `m~_B`, kg.
    pub m_b: T,
    /// `theta~ = theta - theta_hat`.
    pub theta: [T; 2],
    /// `D~ = D - D_hat`, N s/m.
    pub d: T,
}

impl<T: Real> ErrorVector<T> {
    /// `x - e`: the truth `x` (with `theta` and `D` from `model`'s parameters) minus the
    /// estimate `e`.
    pub fn between(model: &Model<T>, x: &PlantState<T>, e: &ObserverVector<T>) -> Self {
        let p = model.params();
        Self {
            y: x.y - e.y_hat,
            v: x.v - e.v_hat,
            z: x.z - e.z_hat,
            m_a: x.m_a - e.m_hat_a,
            m_b: x.m_b - e.m_hat_b,
            theta: [p.theta[0] - e.theta_hat[0], p.theta[1] - e.theta_hat[1]],
            d: p.d - e.d_hat,
        }
    }

    /// The rate of the error: the truth's rate `dx` (17) minus the estimate's rate `de`;
    /// the truth's `theta` and `D` are constant.
    pub fn rate(dx: &PlantState<T>, de: &ObserverVector<T>) -> Self {
        Self {
            y: dx.y - de.y_hat,
            v: dx.v - de.v_hat,
            z: dx.z - de.z_hat,
            m_a: dx.m_a - de.m_hat_a,
            m_b: dx.m_b - de.m_hat_b,
            theta: [-de.theta_hat[0], -de.theta_hat[1]],
            d: -de.d_hat,
        }
    }
}

/// The weights `c` of `V = sum c e^2 / 2` (26) for each scalar error; the `theta~` block
/// is weighted by `Gamma^-1`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Coefficients<T> {
    /// `alpha`.
    y: T,
    /// `M`.
    v: T,
    /// `F^2 / K_z`.
    z: T,
    /// `1 / gamma_D`.
    d: T,
    /// `A_A R T_0 / l_m`.
    m_a: T,
    /// `(A_B R T_0 / V_B,min)^2 / (D b_0)`.
    m_b: T,
}

impl<T: Real> Coefficients<T> {
    /// `None` if `l_m = 0` or `b_0 <= 0` or `V_B,min <= 0` (V is then undefined).
    fn new(model: &Model<T>, g: &Gains<T>, w: &Weights<T>) -> Option<Self> {
        let p = model.params();
        let rt = model.rt();
        if !(g.l_m > T::ZERO && w.b0 > T::ZERO && w.v_b_min > T::ZERO) {
            return None;
        }
        Some(Self {
            y: w.alpha,
            v: p.m,
            z: p.f * p.f / p.k_z,
            d: T::ONE / g.gamma_d,
            m_a: p.a_a * rt / g.l_m,
            m_b: (p.a_b * rt / w.v_b_min).sq() / (p.d * w.b0),
        })
    }
}

/// `a^T Gamma^-1 b` for two `theta` vectors, in `f64` (an analysis quantity, never in an
/// update). `None` if Gamma is singular.
fn theta_form<T: Real>(g: &Gains<T>, a: [T; 2], b: [T; 2]) -> Option<T> {
    let gi = g.gamma_inverse()?;
    let (a, b) = (Vector2::new(a[0].to_f64(), a[1].to_f64()), Vector2::new(b[0].to_f64(), b[1].to_f64()));
    Some(T::from_f64(a.dot(&(gi * b))))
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
    let c = Coefficients::new(model, g, w)?;
    let er = ErrorVector::between(model, x, e);
    let theta_term = theta_form(g, er.theta, er.theta)?;
    let sum = c.y * er.y.sq()
        + c.v * er.v.sq()
        + c.z * er.z.sq()
        + theta_term
        + c.d * er.d.sq()
        + c.m_a * er.m_a.sq()
        + c.m_b * er.m_b.sq();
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
    let c = Coefficients::new(model, g, w)?;
    let er = ErrorVector::between(model, x, e);
    let rate = ErrorVector::rate(dx, de);
    let terms = [
        c.y * er.y * rate.y,
        c.v * er.v * rate.v,
        c.z * er.z * rate.z,
        theta_form(g, er.theta, rate.theta)?,
        c.d * er.d * rate.d,
        c.m_a * er.m_a * rate.m_a,
        c.m_b * er.m_b * rate.m_b,
    ];
    let (mut sum, mut scale) = (T::ZERO, T::ZERO);
    for t in terms {
        sum += t;
        scale += t.abs();
    }
    Some((sum, scale))
}

/// `dV/dt` along the crates' own right-hand sides: the plant (17) (`Model::rhs`, mean-value
/// valves, no end stops) and the full-order observer (docs/design.md §4) with `dy/dt = v`, the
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
    let input = RhsInput {
        y: x.y,
        dy_dt: x.v,
        friction_speed: x.v.abs(),
        opening: model.mean_opening(u),
        gamma: g.gamma,
        gamma_f: T::ZERO,
        gamma_c: T::ZERO,
        dead_zone: T::ZERO,
    };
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
