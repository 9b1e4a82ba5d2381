//! The tracking controller that drives the valves in simulation.
//!
//! Not the paper's contribution: it only has to excite the plant the way the truck's
//! controller did. A cascade: position error to force demand (nominal load + PD), force to
//! chamber-A pressure demand, pressure error to mass-flow demand, mass flow to a supply or
//! exhaust duty through the inverse of (12)-(13), with a dead band in which both valves
//! stay closed. It runs once per PWM period and may use the true state.

use crate::error::{positive, ParamError};
use crate::plant::{Model, PlantState};
use crate::valve::{duty_for_opening, Duties};

/// Gains of the tracking controller.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct ControllerGains {
    /// Position gain, N/m.
    pub kp: f64,
    /// Velocity gain, N s/m.
    pub kd: f64,
    /// Time constant of the pressure loop, s.
    pub tau_p: f64,
    /// Pressure dead band: both valves stay closed while the pressure demand is this
    /// close to the chamber pressure, Pa.
    pub deadband: f64,
}

impl Default for ControllerGains {
    fn default() -> Self {
        Self { kp: 2e5, kd: 2e3, tau_p: 0.02, deadband: 2e3 }
    }
}

/// The cascade tracking controller, built on the nominal model.
#[derive(Debug, Clone, Copy)]
pub struct TrackingController {
    model: Model<f64>,
    gains: ControllerGains,
}

impl TrackingController {
    /// A controller on `model` (the nominal one: the controller does not know the truth's
    /// parameters, only its state).
    ///
    /// # Errors
    /// Non-positive or non-finite gains.
    pub fn new(model: Model<f64>, gains: ControllerGains) -> Result<Self, ParamError> {
        positive("controller.kp", gains.kp)?;
        positive("controller.kd", gains.kd)?;
        positive("controller.tau_p", gains.tau_p)?;
        positive("controller.deadband", gains.deadband)?;
        Ok(Self { model, gains })
    }

    /// The duties for the next PWM period, given the true state `x` and the reference
    /// position `r` (m) and slope `r_dot` (m/s).
    pub fn duties(&self, x: &PlantState<f64>, r: f64, r_dot: f64) -> Duties<f64> {
        let m = &self.model;
        let p = m.params();
        let g = &self.gains;
        let p_a = m.pressure_a(x.m_a, x.y);
        let p_b = m.pressure_b(x.m_b, x.y);
        // Force demand: nominal load and friction at the reference, plus PD on the error.
        let f_dem = m.load(r) + p.d * r_dot + p.f * x.z + g.kp * (r - x.y) + g.kd * (r_dot - x.v);
        // Pressure demand from the force balance of (1).
        let p_dem = ((f_dem + p.a_b * p_b + p.a_0 * p.p_0) / p.a_a).max(p.p_0).min(p.p_s);
        // Mass-flow demand: first-order pressure loop plus the flow that holds the pressure
        // while the chamber volume changes (isothermal).
        let w_dem = (m.volume_a(x.y) * (p_dem - p_a) / g.tau_p + p_a * p.a_a * x.v) / m.rt();
        let w_dead = m.volume_a(x.y) * g.deadband / (g.tau_p * m.rt());
        let (r_0, r_1) = (p.r_0, p.r_1);
        if w_dem > w_dead {
            let full = m.supply_flow(p_a);
            let opening = if full > 0.0 { w_dem / full } else { 1.0 };
            Duties { supp: duty_for_opening(opening, r_0, r_1), ex: 0.0 }
        } else if w_dem < -w_dead {
            let full = m.exhaust_flow(p_a);
            let opening = if full > 0.0 { -w_dem / full } else { 0.0 };
            Duties { supp: 0.0, ex: duty_for_opening(opening, r_0, r_1) }
        } else {
            Duties::CLOSED
        }
    }
}
