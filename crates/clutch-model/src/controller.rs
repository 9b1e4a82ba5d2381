//! The tracking controller that drives the valves in simulation.
//!
//! Not the paper's contribution: it has to excite the plant the way the truck's controller
//! did, and so track the reference the way a production controller does (docs/design.md §7.2:
//! an overshooting stand-in spends time in the load plateau the truck did not).
//! It runs once per PWM period `h`, at the period start `t`, and its duties are latched for
//! the period. It uses the nominal model and the true state.
//!
//! # Structure
//!
//! 1. **Target.** The reference averaged over a window of `+-w` (`smoothing`), which needs
//!    a preview of `w` of the reference (the ECU plans the engagement, so it knows it):
//!    ```text
//!    r_s(t) = mean of r over [t - w, t + w]
//!    dr_s/dt = (r(t + w) - r(t - w)) / (2 w),   d2r_s/dt2 = (r'(t + w) - r'(t - w)) / (2 w)
//!    ```
//!    The piecewise-linear reference has corners the piston cannot follow (a slope step of
//!    60 mm/s at the 9 mm step); `r_s` has bounded acceleration, never overshoots a level
//!    (the average of a monotone piece is monotone) and cuts each corner by at most
//!    `|slope step| w / 4` (0.22 mm at the 60 mm/s corners with `w` = 15 ms).
//! 2. **Force demand** for the end of the period: (1) inverted on the target (feedforward of
//!    the reference's slope and curvature through the nominal model, corrected by the
//!    adaptive feedforward below) plus PID on the error `e = r_s(t) - y` (the integral is off
//!    by default, see [`ControllerGains::ki`]):
//!    ```text
//!    f_dem = M r_s''(t+h) + (D + c_D) r_s'(t+h) + f_l(r_s(t+h)) + c_1 phi_1(r_s(t+h)) + c_2 phi_2(r_s(t+h))
//!            + (F + c_F) z_ff + kp e + kd (r_s'(t) - v) + ki sum(e h)
//!    ```
//!    The pressure ramps over the period from its value at `t` to its demand at `t + h`, so
//!    a demand equal to the feedforward at `t + h` follows the feedforward's own linear
//!    interpolation through the period. `z_ff = sign(r_s'(t + h))` while the target moves
//!    (sliding friction, (6) at steady velocity), otherwise the current `z` (friction at
//!    rest holds whatever it holds; the compensation leaves it alone).
//!
//!    **Adaptive feedforward.** A truck's clutch is not the datasheet's: its load weights,
//!    Coulomb level and damping differ, and a PD then settles where `kp e` carries the
//!    difference (3 mm short of the hold against a 30 % stiffer clutch). Integral action
//!    along the model's own regressors learns the difference: every period
//!    ```text
//!    c_i += adapt w_i (psi_i / s_i^2) e h,    psi = (phi_1(y), phi_2(y), z, v)
//!    ```
//!    with the typical magnitudes `s` of the regressors and the relative rates `w` (module
//!    constants), each `c_i` bounded to `[-1, 2]` times its nominal value, and held, like
//!    the integral, while the pressure demand is saturated. A plain integral cannot do it:
//!    the load error at the 9 mm hold and on the 0.5-3 mm slip differ, and the friction
//!    error changes sign with the motion.
//! 3. **Pressure demand** from the force balance of (1), with `p_B` one Euler step of
//!    (3), (14) ahead: `p_A,dem = (f_dem + A_B p_B(t+h) + A_0 P_0) / A_A` in `[P_0, P_S]`.
//! 4. **Mass-flow demand**, dead-beat: the chamber-A mass that has the demanded pressure at
//!    the predicted end-of-period volume, reached in one period:
//!    `w_dem = (p_A,dem V_A(y_1) / (R T_0) - m_A) / h`, `y_1 = y + h (v + r_s'(t+h)) / 2`.
//! 5. **Duty.** Opening `w_dem / w_c(p_mid)` of the supply (or exhaust) valve at the mean
//!    pressure of the period `p_mid = (p_A + p_A,dem) / 2`, through the inverse of
//!    (12)-(13). Both valves stay closed while the demand is within the dead band of the
//!    pressure the chamber would have with closed valves.
//!
//! # What it cannot do
//!
//! - Engaged, the piston rests where the clutch load falls to the Coulomb friction:
//!   `f_l(y) = F` at y = 45 um (F = 300 N; 50 um with the `realistic` truth's 330 N). The
//!   actuator is single-acting: nothing but the clutch load pushes the piston toward 0, the
//!   exhaust cannot take chamber A below ambient, and chamber B only vents. No controller
//!   removes that residual; it is the model's engaged rest position.
//! - The exhaust empties chamber A at about 2.6 kPa/ms from the 430 kPa hold, so the
//!   reversal of Coulomb friction at the start of the 9 mm -> 3 mm ramp (2 F / A_A = 49 kPa)
//!   takes some 20 ms: the piston starts that ramp late.
//! - Against a truth whose friction differs from the nominal one, the ramps lag by about
//!   `Delta F / kp` (30 N / 2e5 N/m = 0.15 mm in `realistic`) until the adaptive
//!   feedforward has learnt the difference (some tens of seconds); without it, against a
//!   truth load other than the nominal one, the piston settles where `kp e` carries the
//!   load error.

use crate::error::{in_range, positive, ParamError};
use crate::plant::{Model, PlantState};
use crate::reference::Reference;
use crate::valve::{duty_for_opening, Duties};

/// Gains of the tracking controller (module docs). Defaults tuned on the `clean` and
/// `realistic` scenarios, 150 s, seeds 1-8, with and without 5 % reference jitter.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct ControllerGains {
    /// Position gain `kp`, N/m. 2e5: 0.1 mm of error is 20 N, 1.6 kPa of chamber pressure.
    pub kp: f64,
    /// Velocity gain `kd`, N s/m. 2e3, equal to the damping `D`: more (8e3) makes the loop,
    /// delayed by the latched period, overshoot by 0.5-0.7 mm.
    pub kd: f64,
    /// Integral gain `ki`, N/(m s). 0 (no integral action) by default: in `realistic` the
    /// friction mismatch changes sign with the direction of motion and an integrator trades
    /// ramp lag for hold and ramp-down error (at 2e6, jittered, seeds 1-8: ramp-up RMS
    /// 0.167 -> 0.121 mm, hold 0.070 -> 0.108 mm, ramp down 0.103 -> 0.181 mm). Set it for
    /// a true load other than the nominal one: against a 20 % stiffer clutch the PD settles
    /// where `kp e` carries the load error, 3 mm short of the 9 mm hold; 2e6 brings it to
    /// 9 mm within 0.5 s.
    pub ki: f64,
    /// Largest magnitude of the integral force `ki * integral of e dt`, N. 1000 N: more than
    /// a 20 % load error on the 3725 N plateau.
    pub integral_limit: f64,
    /// Rate of the adaptive feedforward, N/(m s): how fast the corrections of the nominal
    /// load weights, Coulomb level and damping grow per metre of tracking error (module
    /// docs, step 2; 0 switches it off). The default is chosen on the `truck` family with
    /// the true state fed back.
    pub adapt: f64,
    /// Pressure dead band, Pa: both valves stay closed while the pressure demand is this
    /// close to the pressure the chamber would have with closed valves. 500 Pa (6 N, 2 % of
    /// the Coulomb friction) keeps the valves from chattering at rest.
    pub deadband: f64,
    /// Half-width `w` of the window over which the reference is averaged, s (0: the raw
    /// reference, which overshoots the 9 mm step by 0.4-0.5 mm). 15 ms: shorter windows
    /// cut the corners less but start the friction reversal before the 9 mm -> 3 mm ramp
    /// later (ramp-down RMS 0.18 mm at 10 ms against 0.09 mm, jittered `clean`).
    pub smoothing: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self {
            kp: 2e5,
            kd: 2e3,
            ki: 0.0,
            integral_limit: 1000.0,
            adapt: ADAPT_DEFAULT,
            deadband: 500.0,
            smoothing: 0.015,
        }
    }
}

/// Slope of the target above which the friction feedforward takes the sliding value
/// `F sign(v)`, m/s: 0.1 mm/s, far below the slowest ramp (the slip ramp, 3.1 mm/s) and
/// far above rounding of the window differences.
const MOVING: f64 = 1e-4;

/// Default [`ControllerGains::adapt`], N/(m s). Chosen on `truck` seeds 1-16 with the true
/// state fed back (RMS of the whole run, mm, worst seed / mean): 2.5e5 gives 0.152 / 0.101,
/// 5e5 0.110 / 0.084, 1e6 0.097 / 0.077, 2e6 0.102 / 0.078 (and `realistic` 0.062 at 1e6,
/// 0.067 without the feedforward); at 8e6 every loop goes unstable. Faster is better only
/// until the corrections ripple within a cycle.
const ADAPT_DEFAULT: f64 = 1e6;

/// Typical magnitudes of the adaptive feedforward's regressors `(phi_1, phi_2, z, v)`
/// (N per unit weight, N per unit weight, 1, m/s): the plateau values of the basis, the
/// sliding friction state and the speed of the opening ramp. Each correction's rate is
/// divided by its square, so that [`ControllerGains::adapt`] is the rate of the force each
/// correction adds at its typical regressor.
const ADAPT_SCALE: [f64; 4] = [400.0, 425.0, 1.0, 0.06];

/// Relative rates of the four corrections. The friction and damping corrections run at 0.3:
/// their regressors change sign with the motion, and at the load weights' rate they ripple
/// within a cycle (`truck` seeds 1-16, worst seed's RMS: 0.110 mm at 1, 0.097 at 0.3).
const ADAPT_WEIGHT: [f64; 4] = [1.0, 1.0, 0.3, 0.3];

/// The cascade tracking controller, built on the nominal model.
#[derive(Debug, Clone, Copy)]
pub struct TrackingController {
    model: Model<f64>,
    gains: ControllerGains,
    period: f64,
    /// Integral force `ki * integral of e dt`, N.
    integral: f64,
    /// The adaptive feedforward's corrections of the nominal model: `(theta_1, theta_2, F
    /// (N), D (N s/m))`, added to the nominal values in the force demand.
    correction: [f64; 4],
}

impl TrackingController {
    /// A controller on `model` (the nominal one: the controller does not know the truth's
    /// parameters, only its state) that runs every `period` seconds (the PWM period).
    ///
    /// # Errors
    /// Non-positive or non-finite gains or period, or a smoothing window outside
    /// `[0, 1]` s.
    pub fn new(model: Model<f64>, gains: ControllerGains, period: f64) -> Result<Self, ParamError> {
        positive("controller.kp", gains.kp)?;
        positive("controller.kd", gains.kd)?;
        in_range("controller.ki", gains.ki, 0.0, 1e12)?;
        in_range("controller.integral_limit", gains.integral_limit, 0.0, 1e6)?;
        in_range("controller.adapt", gains.adapt, 0.0, 1e12)?;
        positive("controller.deadband", gains.deadband)?;
        in_range("controller.smoothing", gains.smoothing, 0.0, 1.0)?;
        positive("controller.period", period)?;
        Ok(Self { model, gains, period, integral: 0.0, correction: [0.0; 4] })
    }

    /// The gains.
    pub fn gains(&self) -> &ControllerGains {
        &self.gains
    }

    /// The adaptive feedforward's corrections of the nominal model so far: `theta_1`,
    /// `theta_2`, `F` (N), `D` (N s/m).
    pub fn correction(&self) -> [f64; 4] {
        self.correction
    }

    /// One period of the adaptive feedforward (module docs, step 2): each correction moves
    /// along its regressor at the state, `(phi_1(y), phi_2(y), z, v)`, times the tracking
    /// error `e` (m), scaled by [`ADAPT_SCALE`]; then bounded to `[-1, 2]` times its
    /// nominal value (a clutch with no load left or three times the datasheet's).
    fn adapt(&mut self, x: &PlantState<f64>, e: f64) {
        let k = self.gains.adapt * self.period * e;
        if k == 0.0 {
            return;
        }
        let p = self.model.params();
        let phi = self.model.basis().phi(x.y);
        let regressor = [phi[0], phi[1], x.z, x.v];
        let nominal = [p.theta[0], p.theta[1], p.f, p.d];
        for ((((c, r), s), w), n) in
            self.correction.iter_mut().zip(regressor).zip(ADAPT_SCALE).zip(ADAPT_WEIGHT).zip(nominal)
        {
            let bound = n.abs();
            *c = (*c + w * k * r / (s * s)).max(-bound).min(2.0 * bound);
        }
    }

    /// The target at time `t` (s): the averaged reference `r_s` (m), its slope (m/s) and
    /// its curvature (m/s^2) (module docs, step 1).
    pub fn target(&self, reference: &Reference, t: f64) -> (f64, f64, f64) {
        let w = self.gains.smoothing;
        if w > 0.0 {
            let (r_a, rd_a) = reference.at(t - w);
            let (r_b, rd_b) = reference.at(t + w);
            // r_s = mean of r over [t - w, t + w]; its derivatives are the window differences.
            (reference.mean(t - w, t + w), (r_b - r_a) / (2.0 * w), (rd_b - rd_a) / (2.0 * w))
        } else {
            let (r, rd) = reference.at(t);
            (r, rd, 0.0)
        }
    }

    /// The duties for the PWM period that starts at `t` (s), from the state `x` (the true
    /// one in simulation) and the reference the loop tracks.
    pub fn duties(&mut self, x: &PlantState<f64>, reference: &Reference, t: f64) -> Duties<f64> {
        let model = self.model;
        let m = &model;
        let p = m.params();
        let gains = self.gains;
        let g = &gains;
        let h = self.period;
        let p_a = m.pressure_a(x.m_a, x.y);
        let p_b = m.pressure_b(x.m_b, x.y);
        let (r_0, rd_0, _) = self.target(reference, t);
        let (r_1, rd_1, rdd_1) = self.target(reference, t + h);
        // Sliding friction while the target moves, the present friction state at rest.
        let z_ff = if rd_1 > MOVING {
            1.0
        } else if rd_1 < -MOVING {
            -1.0
        } else {
            x.z
        };
        // (1) inverted on the target at t + h with the corrected load, friction and damping,
        // plus PD on the error at t.
        let e = r_0 - x.y;
        let [c1, c2, c_f, c_d] = self.correction;
        let phi_1 = m.basis().phi(r_1);
        let f_dem = p.m * rdd_1
            + (p.d + c_d) * rd_1
            + m.load(r_1)
            + c1 * phi_1[0]
            + c2 * phi_1[1]
            + (p.f + c_f) * z_ff
            + g.kp * e
            + g.kd * (rd_0 - x.v)
            + self.integral;
        // Mean velocity over the period, and the position and chamber-B pressure at its end:
        // (3) with (14), dp_B/dt = (R T_0 w_r(p_B) + p_B A_B v) / V_B(y).
        let v_bar = 0.5 * (x.v + rd_1);
        let y_1 = x.y + h * v_bar;
        let p_b_1 = p_b + h * (m.rt() * m.restriction_flow(p_b) + p_b * p.a_b * v_bar) / m.volume_b(x.y);
        // Force balance of (1): A_A p_A = f_dem + A_B p_B + A_0 P_0.
        let p_raw = (f_dem + p.a_b * p_b_1 + p.a_0 * p.p_0) / p.a_a;
        let p_dem = p_raw.max(p.p_0).min(p.p_s);
        // Integral of the error, limited, and held while the pressure demand is saturated
        // in the error's direction (engaged, the piston rests above 0 with chamber A at P_0:
        // no wind-up).
        let saturated = (p_raw < p.p_0 && e < 0.0) || (p_raw > p.p_s && e > 0.0);
        if !saturated {
            self.integral = (self.integral + g.ki * e * h).max(-g.integral_limit).min(g.integral_limit);
            self.adapt(x, e);
        }
        let v_a_1 = m.volume_a(y_1);
        // Pressure at the end of the period with both valves closed (isothermal (2)).
        let p_closed = m.rt() * x.m_a / v_a_1;
        if (p_dem - p_closed).abs() < g.deadband {
            return Duties::CLOSED;
        }
        // Dead-beat mass flow: m_A(t + h) = p_dem V_A(y_1) / (R T_0).
        let w_dem = (p_dem * v_a_1 / m.rt() - x.m_a) / h;
        let p_mid = 0.5 * (p_a + p_dem);
        let (r_0v, r_1v) = (p.r_0, p.r_1);
        if w_dem > 0.0 {
            let full = m.supply_flow(p_mid);
            let opening = if full > 0.0 { w_dem / full } else { 1.0 };
            Duties { supp: duty_for_opening(opening, r_0v, r_1v), ex: 0.0 }
        } else {
            let full = m.exhaust_flow(p_mid);
            let opening = if full > 0.0 { -w_dem / full } else { 0.0 };
            Duties { supp: 0.0, ex: duty_for_opening(opening, r_0v, r_1v) }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::reference::ReferenceConfig;

    fn controller(smoothing: f64) -> (TrackingController, Reference) {
        let model = Params::default().validate().unwrap();
        let gains = ControllerGains { smoothing, ..ControllerGains::default() };
        let c = TrackingController::new(model, gains, 0.01).unwrap();
        (c, Reference::new(ReferenceConfig::default(), 0).unwrap())
    }

    #[test]
    fn the_target_averages_the_reference() {
        let (c, r) = controller(0.015);
        // Mid-ramp (0.30-0.45 s, 60 mm/s): the average of a linear piece is the piece.
        let (y, v, a) = c.target(&r, 0.375);
        assert!((y - 4.5e-3).abs() < 1e-12 && (v - 0.06).abs() < 1e-12 && a.abs() < 1e-9);
        // At the corner into the hold: w/4 below it, half the slope, deceleration 0.06 / 2w.
        let (y, v, a) = c.target(&r, 0.45);
        assert!((y - (9e-3 - 0.06 * 0.015 / 4.0)).abs() < 1e-12, "{y}");
        assert!((v - 0.03).abs() < 1e-12 && (a + 0.06 / 0.03).abs() < 1e-9, "{v} {a}");
        // Never above the open level.
        assert!((0..200).all(|i| c.target(&r, 0.3 + f64::from(i) * 1e-3).0 <= 9e-3 + 1e-15));
        // No smoothing: the raw reference.
        let (c, r) = controller(0.0);
        assert_eq!(c.target(&r, 0.45), (9e-3, 0.0, 0.0));
    }

    #[test]
    fn duties_at_rest_and_in_motion() {
        let (mut c, r) = controller(0.015);
        let model = Params::default().validate().unwrap();
        // Engaged at rest on the reference: both valves closed (ambient chamber, demand at
        // or below ambient).
        assert_eq!(c.duties(&model.rest_state(0.0), &r, 0.1), Duties::CLOSED);
        // At the start of the opening ramp the supply opens, the exhaust stays shut.
        let d = c.duties(&model.rest_state(0.0), &r, 0.29);
        assert!(d.supp > model.params().r_0 && d.ex == 0.0, "{d:?}");
        // Far above the target with a full chamber: exhaust.
        let mut x = model.rest_state(9e-3);
        x.m_a = model.mass_a(6e5, 9e-3);
        let d = c.duties(&x, &r, 0.1);
        assert!(d.ex > model.params().r_0 && d.supp == 0.0, "{d:?}");
    }

    #[test]
    fn rejects_bad_gains() {
        let model = Params::default().validate().unwrap();
        let g = ControllerGains::default();
        assert!(TrackingController::new(model, ControllerGains { kp: 0.0, ..g }, 0.01).is_err());
        assert!(TrackingController::new(model, ControllerGains { smoothing: -1.0, ..g }, 0.01).is_err());
        assert!(TrackingController::new(model, g, f64::NAN).is_err());
    }
}
