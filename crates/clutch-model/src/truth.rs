//! Truth plants for simulation: the mean-value model (17) and a PWM plant whose valves
//! switch with the Table III opening and closing times and, on the period mean, follow the
//! identified map (12)-(13).

use std::fmt;
use std::sync::Arc;
use std::vec::Vec;

use crate::error::{in_range, positive, ParamError};
use crate::integrator::Integrator;
use crate::plant::{Model, PlantState};
use crate::pwm::PulseRule;
pub use crate::pwm::ValveTiming;
use crate::valve::{Duties, Opening};

/// How the truth turns duties into valve openings.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum PlantKind {
    /// Exactly (17): the mean valve opening (12)-(13) of the duty, constant over the
    /// PWM period.
    #[default]
    #[cfg_attr(feature = "serde", serde(alias = "MeanValue"))]
    MeanValue,
    /// Each valve switched on and off at the PWM frequency; its opening ramps up in the
    /// opening time and down in the closing time, and the flow is the orifice flow times
    /// the instantaneous opening. The effective command-on time of each pulse follows
    /// [`PulseRule`], so the period-mean opening is exactly (12)-(13) of the truth's own
    /// `R_0`/`R_1` and what differs from the mean-value model is the within-period ripple.
    #[cfg_attr(feature = "serde", serde(alias = "Pwm"))]
    Pwm,
}

/// A load curve given as a table, interpolated linearly and held constant outside.
#[derive(Debug, Clone, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct LoadTable {
    y: Vec<f64>,
    f: Vec<f64>,
}

impl LoadTable {
    /// A table of positions `y` (m, strictly increasing) and loads `f` (N).
    ///
    /// # Errors
    /// Fewer than two points, lengths that differ, non-finite values or positions that do
    /// not increase.
    pub fn new(y: Vec<f64>, f: Vec<f64>) -> Result<Self, ParamError> {
        if y.len() < 2 || y.len() != f.len() {
            return Err(ParamError::OutOfRange {
                field: "load_table.len",
                value: y.len() as f64,
                min: 2.0,
                max: f.len() as f64,
            });
        }
        for w in y.windows(2) {
            if let [a, b] = *w {
                positive("load_table.y step", b - a)?;
            }
        }
        for &v in y.iter().chain(f.iter()) {
            in_range("load_table value", v, -1e9, 1e9)?;
        }
        Ok(Self { y, f })
    }

    /// Load at position `y`, N.
    pub fn load(&self, y: f64) -> f64 {
        let i = self.y.partition_point(|&yi| yi <= y);
        match (i.checked_sub(1).and_then(|j| self.y.get(j).zip(self.f.get(j))), self.y.get(i).zip(self.f.get(i))) {
            (Some((&y0, &f0)), Some((&y1, &f1))) => f0 + (f1 - f0) * (y - y0) / (y1 - y0),
            (Some((_, &f0)), None) => f0,
            (None, Some((_, &f1))) => f1,
            (None, None) => 0.0,
        }
    }
}

/// The true clutch load of a simulation.
#[derive(Clone, Default)]
pub enum TrueLoad {
    /// The model's own basis (4) with the truth parameters' `theta`.
    #[default]
    Basis,
    /// A tabulated curve, for model-mismatch studies.
    Table(LoadTable),
    /// Any function of position (m) to load (N).
    Custom(Arc<dyn Fn(f64) -> f64 + Send + Sync>),
}

impl fmt::Debug for TrueLoad {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Basis => f.write_str("Basis"),
            Self::Table(t) => f.debug_tuple("Table").field(t).finish(),
            Self::Custom(_) => f.write_str("Custom(..)"),
        }
    }
}

/// State of a truth plant: the plant state and the instantaneous valve openings.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct TruthState {
    /// Plant state (17).
    pub x: PlantState<f64>,
    /// Instantaneous openings (PWM plant; the mean-value plant keeps them at the mean).
    pub opening: Opening<f64>,
}

/// A truth plant: model, valve behaviour, load and integration settings.
#[derive(Debug, Clone)]
pub struct TruthPlant {
    model: Model<f64>,
    kind: PlantKind,
    load: TrueLoad,
    timing: ValveTiming,
    pulse: PulseRule,
    integrator: Integrator,
    h_max: f64,
}

/// Segments shorter than this (s) are rounding residue of breakpoint arithmetic.
const MIN_SEGMENT: f64 = 1e-13;

impl TruthPlant {
    /// A truth plant integrating with steps of at most `h_max` seconds.
    ///
    /// # Errors
    /// Non-positive timing or step, or a valve timing with which no pulse reproduces
    /// (12)-(13) ([`ParamError::ValveTimingUnreachable`], checked for every kind so that a
    /// scenario does not become invalid when its plant kind changes).
    pub fn new(
        model: Model<f64>,
        kind: PlantKind,
        load: TrueLoad,
        timing: ValveTiming,
        integrator: Integrator,
        h_max: f64,
    ) -> Result<Self, ParamError> {
        let p = model.params();
        let pulse = PulseRule::new(&timing, p.r_0, p.r_1)?;
        in_range("truth step", h_max, 1e-8, 1e-2)?;
        Ok(Self { model, kind, load, timing, pulse, integrator, h_max })
    }

    /// The truth's model (its parameters may differ from the observer's).
    pub fn model(&self) -> &Model<f64> {
        &self.model
    }

    /// Change the truth's load weights `theta` and damping `D` (N s/m) for what follows:
    /// a clutch that wears while it runs. The weights must be finite and the damping
    /// positive (the simulator's drift keeps them so); a value that is not is ignored.
    pub fn retune(&mut self, theta: [f64; 2], d: f64) {
        if theta.iter().all(|t| t.is_finite()) && d.is_finite() && d > 0.0 {
            self.model = self.model.with_load_and_damping(theta, d);
        }
    }

    /// The valve behaviour.
    pub fn kind(&self) -> PlantKind {
        self.kind
    }

    /// The PWM and valve timing.
    pub fn timing(&self) -> &ValveTiming {
        &self.timing
    }

    /// The pulse timing rule of the PWM plant (from the timing and the truth's `R_0`/`R_1`).
    pub fn pulse_rule(&self) -> &PulseRule {
        &self.pulse
    }

    /// True load at position `y`, N.
    pub fn load(&self, y: f64) -> f64 {
        match &self.load {
            TrueLoad::Basis => self.model.load(y),
            TrueLoad::Table(t) => t.load(y),
            TrueLoad::Custom(f) => f(y),
        }
    }

    fn rhs(&self, x: &PlantState<f64>, o: Opening<f64>) -> PlantState<f64> {
        self.model.end_stop_rate(x, self.model.rhs_with(x, o, self.load(x.y)))
    }

    /// Integrate `[t_a, t_b]` with openings linear in time, `o(t) = o_a + rate (t - t_a)`.
    fn segment(
        &self,
        x: PlantState<f64>,
        t_a: f64,
        t_b: f64,
        o_a: Opening<f64>,
        rate: Opening<f64>,
    ) -> PlantState<f64> {
        let span = t_b - t_a;
        let n = libm::ceil(span / self.h_max).max(1.0);
        let h = span / n;
        let mut x = x;
        // n is a small whole number (span <= one sample, h_max >= 1e-8 s).
        for i in 0..n as u32 {
            let t0 = t_a + f64::from(i) * h;
            x = self.integrator.step(
                |t, x: &PlantState<f64>| {
                    let dt = t - t_a;
                    let o = Opening { supp: o_a.supp + rate.supp * dt, ex: o_a.ex + rate.ex * dt };
                    self.rhs(x, o)
                },
                t0,
                x,
                h,
            );
            x = self.model.end_stop_clamp(x);
        }
        x
    }

    /// Advance the state over `[t_a, t_b]` with the duties latched at `period_start` (s).
    /// The interval must lie within one PWM period.
    pub fn advance(&self, s: &mut TruthState, t_a: f64, t_b: f64, duties: Duties<f64>, period_start: f64) {
        match self.kind {
            PlantKind::MeanValue => {
                let o = self.model.mean_opening(duties);
                s.opening = o;
                s.x = self.segment(s.x, t_a, t_b, o, Opening::default());
            }
            PlantKind::Pwm => self.advance_pwm(s, t_a, t_b, duties, period_start),
        }
    }

    fn advance_pwm(&self, s: &mut TruthState, t_a: f64, t_b: f64, duties: Duties<f64>, period_start: f64) {
        let tm = &self.timing;
        // Each valve is commanded on from the period start for its effective command-on
        // time tau(u), chosen so that the period mean of the ramped opening is (12)-(13)
        // (PulseRule); O(1) per valve, at most one square root.
        let on_until = |u: f64| period_start + self.pulse.on_time(u);
        let (on_s, on_x) = (on_until(duties.supp), on_until(duties.ex));
        let ramp = |on: bool| {
            if on {
                1.0 / tm.t_open
            } else {
                -1.0 / tm.t_close
            }
        };
        // Time at which a ramp starting at opening o reaches its bound.
        let saturates = |t: f64, on: bool, o: f64| match (on, o) {
            (true, o) if o < 1.0 => t + (1.0 - o) * tm.t_open,
            (false, o) if o > 0.0 => t + o * tm.t_close,
            _ => f64::INFINITY,
        };
        let mut t = t_a;
        // Each pass ends at an edge, a saturation or t_b: at most a handful per sample.
        for _ in 0..64 {
            if t_b - t <= MIN_SEGMENT {
                break;
            }
            let (cmd_s, cmd_x) = (t < on_s, t < on_x);
            let edge = |on: f64| if on > t { on } else { f64::INFINITY };
            let next = t_b.min(edge(on_s)).min(edge(on_x)).min(saturates(t, cmd_s, s.opening.supp)).min(saturates(
                t,
                cmd_x,
                s.opening.ex,
            ));
            let rate = Opening {
                supp: if saturates(t, cmd_s, s.opening.supp).is_finite() { ramp(cmd_s) } else { 0.0 },
                ex: if saturates(t, cmd_x, s.opening.ex).is_finite() { ramp(cmd_x) } else { 0.0 },
            };
            // At least a sliver, and at least the next representable time: late in a long run
            // (from about 8200 s a second's last bit is 1.8e-12 s) a valve a rounding short
            // of its bound saturates sooner than `t` can resolve, and the pass would
            // otherwise end where it began and leave the sample unfinished.
            let next = next.max(t + MIN_SEGMENT).max(t.next_up()).min(t_b);
            s.x = self.segment(s.x, t, next, s.opening, rate);
            let dt = next - t;
            s.opening = Opening {
                supp: (s.opening.supp + rate.supp * dt).max(0.0).min(1.0),
                ex: (s.opening.ex + rate.ex * dt).max(0.0).min(1.0),
            };
            // Snap a ramp that ended here onto its bound (rounding of the breakpoint).
            for (o, on) in [(&mut s.opening.supp, cmd_s), (&mut s.opening.ex, cmd_x)] {
                if (*o - if on { 1.0 } else { 0.0 }).abs() < 1e-9 {
                    *o = if on { 1.0 } else { 0.0 };
                }
            }
            t = next;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;

    #[test]
    fn load_table_interpolates_and_holds() {
        let t = LoadTable::new(vec![0.0, 1e-3, 2e-3], vec![0.0, 100.0, 150.0]).unwrap();
        assert_eq!(t.load(-1.0), 0.0);
        assert!((t.load(0.5e-3) - 50.0).abs() < 1e-9);
        assert!((t.load(1.5e-3) - 125.0).abs() < 1e-9);
        assert_eq!(t.load(1.0), 150.0);
        assert!(LoadTable::new(vec![0.0, 0.0], vec![1.0, 2.0]).is_err());
        assert!(LoadTable::new(vec![0.0], vec![1.0]).is_err());
    }

    fn plant(kind: PlantKind, load: TrueLoad, timing: ValveTiming) -> TruthPlant {
        let model = Params::default().validate().unwrap();
        TruthPlant::new(model, kind, load, timing, Integrator::Rk4, 1e-4).unwrap()
    }

    #[test]
    fn a_plant_keeps_its_kind_timing_and_load() {
        let timing = ValveTiming { pwm_period: 0.02, t_open: 0.6e-3, t_close: 2.0e-3 };
        let p = plant(PlantKind::Pwm, TrueLoad::Basis, timing);
        assert_eq!(p.kind(), PlantKind::Pwm);
        assert_eq!(*p.timing(), timing);
        assert_eq!(plant(PlantKind::MeanValue, TrueLoad::Basis, timing).kind(), PlantKind::MeanValue);
        // Each load variant is what the plant's load returns.
        for y in [-1e-3, 0.3e-3, 2e-3, 7e-3, 12e-3] {
            assert_eq!(p.load(y), p.model().load(y), "basis at {y}");
        }
        let table = LoadTable::new(vec![0.0, 1e-2], vec![100.0, 300.0]).unwrap();
        let p = plant(PlantKind::MeanValue, TrueLoad::Table(table.clone()), timing);
        assert!((p.load(5e-3) - 200.0).abs() < 1e-9);
        assert_eq!(p.load(2e-3), table.load(2e-3));
        let p = plant(PlantKind::MeanValue, TrueLoad::Custom(Arc::new(|y| 2.5e5 * y - 7.0)), timing);
        assert_eq!(p.load(4e-3), 2.5e5 * 4e-3 - 7.0);
    }

    #[test]
    fn a_true_load_prints_its_variant() {
        assert_eq!(format!("{:?}", TrueLoad::Basis), "Basis");
        let table = LoadTable::new(vec![0.0, 1e-3], vec![0.0, 1.0]).unwrap();
        assert_eq!(format!("{:?}", TrueLoad::Table(table.clone())), format!("Table({table:?})"));
        assert_eq!(format!("{:?}", TrueLoad::Custom(Arc::new(|y| y))), "Custom(..)");
    }

    #[test]
    fn retune_changes_theta_and_d_and_ignores_what_is_not_a_load_and_a_damping() {
        let mut p = plant(PlantKind::MeanValue, TrueLoad::Basis, ValveTiming::default());
        p.retune([4.4, 5.5], 1500.0);
        assert_eq!((p.model().params().theta, p.model().params().d), ([4.4, 5.5], 1500.0));
        // The load follows the new weights.
        assert_eq!(p.load(3e-3), p.model().basis().load(3e-3, [4.4, 5.5]));
        let kept = *p.model().params();
        for (theta, d) in [
            ([f64::NAN, 5.0], 1000.0),
            ([4.0, f64::INFINITY], 1000.0),
            ([4.0, 5.0], f64::NAN),
            ([4.0, 5.0], f64::INFINITY),
            ([4.0, 5.0], 0.0),
            ([4.0, 5.0], -10.0),
        ] {
            p.retune(theta, d);
            assert_eq!(*p.model().params(), kept, "retune({theta:?}, {d}) must be ignored");
        }
    }

    /// `x` integrated by hand through `phases` of (duration, opening of the ramped valve at
    /// its start, its rate), each in steps of at most 0.1 ms, the other valve closed.
    fn by_hand(model: &Model<f64>, x: PlantState<f64>, supply: bool, phases: &[(f64, f64, f64)]) -> PlantState<f64> {
        let mut x = x;
        for &(span, o_a, rate) in phases {
            let n = (span / 1e-4).ceil();
            let h = span / n;
            let rhs = |t: f64, x: &PlantState<f64>| {
                let o = o_a + rate * t;
                let o = if supply { Opening { supp: o, ex: 0.0 } } else { Opening { supp: 0.0, ex: o } };
                model.end_stop_rate(x, model.rhs_with(x, o, model.load(x.y)))
            };
            for i in 0..n as u32 {
                x = model.end_stop_clamp(Integrator::Rk4.step(rhs, f64::from(i) * h, x, h));
            }
        }
        x
    }

    #[test]
    fn ramps_are_integrated_in_steps_of_at_most_h_max_and_end_where_the_valve_saturates() {
        // Table III: a valve opens in 0.5 ms and closes in 2.5 ms. From an opening o0, a
        // valve commanded on ramps at 1/t_open for (1 - o0) t_open and then stays open; one
        // commanded off ramps at -1/t_close for o0 t_close and then stays closed.
        // Integrated here piece by piece from the model's own right-hand side, over spans
        // whose saturation falls inside a step of the whole span. A single step per piece,
        // the opening ramping the wrong way inside a piece, or a piece that ends anywhere
        // but where the valve saturates changes the chamber masses by far more than the
        // rounding allowed.
        let model = Params::default().validate().unwrap();
        let timing = ValveTiming::default();
        let p = TruthPlant::new(model, PlantKind::Pwm, TrueLoad::Basis, timing, Integrator::Rk4, 1e-4).unwrap();
        let x0 = PlantState { y: 4e-3, v: 0.0, z: 0.0, m_a: model.mass_a(3e5, 4e-3), m_b: model.mass_b(1.2e5, 4e-3) };
        let close_to = |a: f64, b: f64| (a - b).abs() <= 1e-12 * b.abs().max(1e-12);
        for supply in [true, false] {
            let at = if supply { "supply" } else { "exhaust" };
            let on = if supply { Duties { supp: 0.6, ex: 0.0 } } else { Duties { supp: 0.0, ex: 0.6 } };
            let opening = |o: f64| if supply { Opening { supp: o, ex: 0.0 } } else { Opening { supp: 0.0, ex: o } };
            for (command, o0, span) in
                [(true, 0.0, 0.87e-3), (true, 0.4, 0.87e-3), (false, 1.0, 2.83e-3), (false, 0.3, 2.83e-3)]
            {
                let (ramp, rate, end) = if command {
                    ((1.0 - o0) * timing.t_open, 1.0 / timing.t_open, 1.0)
                } else {
                    (o0 * timing.t_close, -1.0 / timing.t_close, 0.0)
                };
                let mut s = TruthState { x: x0, opening: opening(o0) };
                p.advance(&mut s, 0.0, span, if command { on } else { Duties::CLOSED }, 0.0);
                let x = by_hand(&model, x0, supply, &[(ramp, o0, rate), (span - ramp, end, 0.0)]);
                let case = format!("{at}, {} from {o0}", if command { "on" } else { "off" });
                assert!(close_to(s.x.m_a, x.m_a) && close_to(s.x.m_b, x.m_b), "{case}: {:?} against {x:?}", s.x);
                assert!(close_to(s.x.y, x.y) && close_to(s.x.v, x.v), "{case}: {:?} against {x:?}", s.x);
                assert_eq!(if supply { s.opening.supp } else { s.opening.ex }, end, "{case}");
            }
            // The supply filled chamber A, the exhaust emptied it.
            let mut s = TruthState { x: x0, opening: Opening::default() };
            p.advance(&mut s, 0.0, 1e-3, on, 0.0);
            assert_eq!(s.x.m_a > x0.m_a, supply, "{at}");
        }
    }

    #[test]
    fn a_sample_late_in_a_long_run_is_integrated_to_its_end() {
        // Three hours in, a second is 2^13 times coarser than at the start: a valve a hair
        // short of fully open (just outside the snap onto the bound) saturates sooner than
        // the time can resolve, and the sample must still be integrated to its end, as the
        // same sample at the start of a run is.
        let model = Params::default().validate().unwrap();
        let p = plant(PlantKind::Pwm, TrueLoad::Basis, ValveTiming::default());
        let x0 = PlantState { y: 4e-3, v: 0.0, z: 0.0, m_a: model.mass_a(3e5, 4e-3), m_b: model.mass_b(1.2e5, 4e-3) };
        let opening = Opening { supp: 1.0 - 1.0001e-9, ex: 0.0 };
        let duties = Duties { supp: 0.6, ex: 0.0 };
        let run = |t_a: f64| {
            let mut s = TruthState { x: x0, opening };
            p.advance(&mut s, t_a, t_a + 1e-3, duties, t_a);
            s
        };
        let (early, late) = (run(0.0), run(1e4));
        assert!(early.x.m_a > x0.m_a * 1.01, "{:?}", early.x);
        assert!((late.x.m_a / early.x.m_a - 1.0).abs() < 1e-9, "{:?} against {:?}", late.x, early.x);
        assert!((late.x.y - early.x.y).abs() < 1e-12, "{:?} against {:?}", late.x, early.x);
        assert_eq!(late.opening.supp, 1.0);
    }

    #[test]
    fn pwm_opening_follows_ramps() {
        // Valve opens in 0.5 ms and closes in 2.5 ms. A 60 % duty is commanded on for
        // tau = P (0.6 - R_0) / (R_1 - R_0) - (t_c - t_o) / 2 = 7.857 ms - 1 ms (the
        // trapezoid piece of the pulse rule): from closed it is fully open from 0.5 ms to
        // tau, then closes by tau + 2.5 ms = 9.357 ms.
        let model = Params::default().validate().unwrap();
        let plant =
            TruthPlant::new(model, PlantKind::Pwm, TrueLoad::Basis, ValveTiming::default(), Integrator::Rk4, 1e-4)
                .unwrap();
        let tau = plant.pulse_rule().on_time(0.6);
        assert!((tau - (0.01 * 0.55 / 0.7 - 1e-3)).abs() < 1e-15, "{tau}");
        let mut s = TruthState { x: model.rest_state(0.0), opening: Opening::default() };
        let duties = Duties { supp: 0.6, ex: 0.0 };
        for k in 1..=10 {
            let t_a = f64::from(k - 1) * 1e-3;
            plant.advance(&mut s, t_a, t_a + 1e-3, duties, 0.0);
            let t = f64::from(k) * 1e-3;
            // Ramps of Table III around the pulse [0, tau).
            let want = if t < tau { (t / 0.5e-3).min(1.0) } else { (1.0 - (t - tau) / 2.5e-3).max(0.0) };
            assert!((s.opening.supp - want).abs() < 1e-9, "t = {t}: {} against {want}", s.opening.supp);
        }
        assert_eq!(s.opening.ex, 0.0);
    }

    #[test]
    fn pwm_timing_that_cannot_reach_the_map_is_rejected() {
        let model = Params::default().validate().unwrap();
        let timing = ValveTiming { pwm_period: 2e-3, ..ValveTiming::default() };
        let e = TruthPlant::new(model, PlantKind::Pwm, TrueLoad::Basis, timing, Integrator::Rk4, 1e-4).unwrap_err();
        assert!(matches!(e, ParamError::ValveTimingUnreachable { .. }), "{e}");
    }
}
