//! Scenario definitions: what is simulated, for how long, with which seeds.

use crate::controller::ControllerGains;
use crate::error::{in_range, positive, ParamError};
use crate::family::{Drift, TruthSpread};
use crate::integrator::Integrator;
use crate::params::Params;
use crate::reference::ReferenceConfig;
use crate::sensor::SensorConfig;
use crate::truth::{PlantKind, TrueLoad, ValveTiming};
use std::borrow::ToOwned;
use std::format;
use std::string::String;

/// Everything a simulated run depends on. Two runs of equal scenarios are bit-identical.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// What the controller (and an observer) believes: the nominal parameters.
    pub nominal: Params<f64>,
    /// The truth's parameters; they may differ from `nominal` (model mismatch). With a
    /// [`spread`](Self::spread) each seed's truth is drawn around them: use
    /// [`true_params`](Self::true_params) for the truth of a run.
    pub truth: Params<f64>,
    /// A family of trucks: each seed draws its own truth around `truth` (`None`: the truth
    /// is `truth` for every seed).
    pub spread: Option<TruthSpread>,
    /// A clutch that wears over the run: `theta` and `D` move linearly from the seed's
    /// truth (`None`: constant).
    pub drift: Option<Drift>,
    /// Valve behaviour of the truth.
    pub plant: PlantKind,
    /// True load curve.
    pub load: TrueLoad,
    /// PWM and valve timing.
    pub timing: ValveTiming,
    /// Reference sequence.
    pub reference: ReferenceConfig,
    /// Tracking controller gains.
    pub controller: ControllerGains,
    /// Sensor imperfections.
    pub sensor: SensorConfig,
    /// Simulated time, s.
    pub duration: f64,
    /// Position sampling period `Ts`, s (1 ms).
    pub sample_period: f64,
    /// Truth integration steps per sample.
    pub truth_substeps: u32,
    /// Truth integrator.
    pub integrator: Integrator,
    /// Seed of every random draw (sensor noise, vibration phase, reference jitter).
    pub seed: u64,
    /// What the tracking controller is fed: the true state, or an observer's estimates.
    pub feedback: Feedback,
}

/// What the tracking controller is fed.
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub enum Feedback {
    /// The true state (default): the controller only has to excite the plant the way the
    /// truck's controller did.
    #[default]
    Truth,
    /// The estimates of the observer called `observer`, as an ECU would run the loop:
    /// `v_hat`, `z_hat`, `p_hat_A`, `p_hat_B`, and the position `position` says. The
    /// simulator cannot run observers: run such a scenario through
    /// `clutch_lab::experiment::ObservedRun` with that observer among its own.
    Observer {
        /// Name of the observer.
        observer: String,
        /// Which position the controller is fed.
        position: FeedbackPosition,
    },
}

/// The position an observer-fed controller uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum FeedbackPosition {
    /// The measured position, as a production ECU with its position sensor (default).
    #[default]
    Measured,
    /// The observer's `y_hat` (the reduced order reports the measured position anyway).
    Estimated,
}

impl Feedback {
    /// Feedback from observer `name` with the measured position.
    pub fn observer(name: impl Into<String>) -> Self {
        Self::Observer { observer: name.into(), position: FeedbackPosition::Measured }
    }

    /// A short label: `truth` or `observer <name>` (with `, y_hat` for the estimated
    /// position).
    pub fn label(&self) -> String {
        match self {
            Self::Truth => "truth".to_owned(),
            Self::Observer { observer, position: FeedbackPosition::Measured } => format!("observer {observer}"),
            Self::Observer { observer, position: FeedbackPosition::Estimated } => format!("observer {observer}, y_hat"),
        }
    }
}

/// The bases of [`Scenario::parse`].
pub const SCENARIO_BASES: [&str; 4] = ["clean", "realistic", "truck", "wear"];

/// The modifiers of [`Scenario::parse`].
pub const SCENARIO_MODIFIERS: [&str; 10] =
    ["pwm", "noise", "quantisation", "vibration", "sensor", "conductances", "friction", "mismatch", "load", "wear"];

/// A scenario name that [`Scenario::parse`] does not know.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error(
    "unknown scenario part {part:?} in {spec:?}: expected clean, realistic, truck or wear, then +/- any of pwm, noise, quantisation, vibration, sensor, conductances, friction, mismatch, load, wear, then optionally @observer or @observer:y_hat"
)]
pub struct UnknownScenario {
    /// The part that is not known.
    pub part: String,
    /// The whole name.
    pub spec: String,
}

/// Truth integration steps per 1 ms sample by default: 10 (100 us; steps also end at
/// every valve edge and ramp end). Halving the step changes p_A by 0.23 Pa at most for the
/// same duties (crates/clutch-model/tests/model.rs). In closed loop such a difference moves an exhaust pulse of
/// the controller's dead band by a PWM period, and its adaptive feedforward remembers it:
/// the runs part sample by sample while their statistics agree (mean p_A within 3 Pa,
/// tracking RMS to 0.2 %). At 200 us the open-loop difference was 0.4 Pa and the
/// dead-band shifts persisted without the feedforward (21 % of the samples), which is why
/// the step is not longer.
pub const DEFAULT_TRUTH_SUBSTEPS: u32 = 10;

impl Scenario {
    /// The `clean` scenario: mean-value plant, ideal sensor, nominal parameters are the
    /// truth; 150 s. For consistency, convergence and Lyapunov checks.
    pub fn clean() -> Self {
        let p = Params::default();
        Self {
            nominal: p,
            truth: p,
            spread: None,
            drift: None,
            plant: PlantKind::MeanValue,
            load: TrueLoad::Basis,
            timing: ValveTiming::default(),
            reference: ReferenceConfig::default(),
            controller: ControllerGains::default(),
            sensor: SensorConfig::ideal(),
            duration: 150.0,
            sample_period: 1e-3,
            truth_substeps: DEFAULT_TRUTH_SUBSTEPS,
            integrator: Integrator::Rk4,
            seed: 1,
            feedback: Feedback::Truth,
        }
    }

    /// The `realistic` scenario, the stand-in for the test truck: PWM plant; sensor noise,
    /// quantisation and vibration on; true valve conductances 5 % above (supply) and 5 %
    /// below (exhaust) nominal, Coulomb friction 10 % higher and `K_z` 10 % lower. The load
    /// stays the basis with `theta = (4, 5)`.
    pub fn realistic() -> Self {
        let nominal = Params::default();
        let truth = Params {
            c_supp: nominal.c_supp * 1.05,
            c_ex: nominal.c_ex * 0.95,
            f: nominal.f * 1.10,
            k_z: nominal.k_z * 0.90,
            ..nominal
        };
        Self { truth, plant: PlantKind::Pwm, sensor: SensorConfig::realistic(), ..Self::clean() }
    }

    /// The `truck` scenario, a family of trucks: the `realistic` plant and sensor, and each
    /// seed its own truth drawn around the nominal model ([`TruthSpread::trucks`]: `theta`,
    /// `D`, the Coulomb level, `K_z` and both valve conductances). The observer and the
    /// controller keep the nominal model.
    pub fn truck() -> Self {
        let realistic = Self::realistic();
        Self { truth: realistic.nominal, spread: Some(TruthSpread::trucks()), ..realistic }
    }

    /// The `wear` scenario: the `realistic` plant and sensor with a calibrated actuator (the
    /// valves and the friction as the nominal model has them) whose clutch wears over the
    /// run ([`Drift::wear`]: `theta` 20 % up and `D` 30 % down, linearly), meant for runs of
    /// an hour. It asks one question, whether the adaptation follows a moving clutch; the
    /// calibration mismatch of `realistic` on top is `realistic+wear`.
    pub fn wear() -> Self {
        let realistic = Self::realistic();
        Self { truth: realistic.nominal, drift: Some(Drift::wear()), ..realistic }
    }

    /// Scenario by name: one of [`SCENARIO_BASES`].
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "clean" => Some(Self::clean()),
            "realistic" => Some(Self::realistic()),
            "truck" => Some(Self::truck()),
            "wear" => Some(Self::wear()),
            _ => None,
        }
    }

    /// The true parameters of this scenario's run with its seed: `truth`, or, with a
    /// [`spread`](Self::spread), the seed's draw around it; at the start of the run where
    /// it [`drift`](Self::drift)s.
    pub fn true_params(&self) -> Params<f64> {
        match &self.spread {
            Some(s) => s.apply(&self.truth, self.seed),
            None => self.truth,
        }
    }

    /// The true parameters at time `t` (s) of the run: [`true_params`](Self::true_params)
    /// with the drift's share of `t / duration` applied.
    pub fn true_params_at(&self, t: f64) -> Params<f64> {
        let p = self.true_params();
        match &self.drift {
            Some(d) => d.at(&p, t, self.duration),
            None => p,
        }
    }

    /// A named scenario with imperfections switched on (`+`) or off (`-`), for error
    /// budgets: `clean+pwm`, `clean+noise+quantisation`, `realistic-sensor`,
    /// `realistic-pwm-mismatch`, `truck-mismatch`, `truck+wear`, ... The base is one of
    /// [`SCENARIO_BASES`]; each modifier is one of [`SCENARIO_MODIFIERS`]:
    ///
    /// | modifier | on | off |
    /// |---|---|---|
    /// | `pwm` | the `Pwm` truth | the `MeanValue` truth |
    /// | `noise`, `quantisation`, `vibration` | that position-sensor imperfection of the realistic sensor | a perfect reading in that respect |
    /// | `sensor` | all three, and the 2 kPa noise of the validation pressure | none of them |
    /// | `conductances` | true valve conductances +5 % (supply) and -5 % (exhaust) of nominal | the nominal ones |
    /// | `friction` | true Coulomb friction +10 % and `K_z` -10 % of nominal | the nominal ones |
    /// | `mismatch` | both of the above | neither |
    /// | `load` | the true load parameters `theta` 10 % above nominal (the adaptation must find them: no prior); for a family (`truck`), drawn | the nominal ones |
    /// | `wear` | `theta` 20 % up and `D` 30 % down over the run ([`Drift::wear`]) | constant |
    ///
    /// On a family of trucks (`truck`), `conductances`, `friction`, `mismatch` and `load`
    /// switch the draws of those parameters on (their family ranges) or off (the nominal
    /// values), leaving the other draws of each seed as they were: `truck-mismatch` draws
    /// `theta` and `D` only.
    ///
    /// A suffix `@name` feeds the controller the estimates of the observer `name` with the
    /// measured position ([`Feedback::Observer`]), `@name:y_hat` with its position estimate:
    /// `realistic@default`.
    ///
    /// # Errors
    /// The text of the first part that is not a base or a modifier.
    pub fn parse(spec: &str) -> Result<Self, UnknownScenario> {
        let unknown = |part: &str| UnknownScenario { part: part.to_owned(), spec: spec.to_owned() };
        let (spec_body, feedback) = match spec.split_once('@') {
            None => (spec, Feedback::Truth),
            Some((body, fed)) => {
                let (name, position) = match fed.split_once(':') {
                    None => (fed, FeedbackPosition::Measured),
                    Some((name, "y_hat")) => (name, FeedbackPosition::Estimated),
                    Some(_) => return Err(unknown(fed)),
                };
                if name.is_empty() {
                    return Err(unknown("@"));
                }
                (body, Feedback::Observer { observer: name.to_owned(), position })
            }
        };
        let mut sc = Self::parse_body(spec_body, spec)?;
        sc.feedback = feedback;
        Ok(sc)
    }

    fn parse_body(spec: &str, whole: &str) -> Result<Self, UnknownScenario> {
        let unknown = |part: &str| UnknownScenario { part: part.to_owned(), spec: whole.to_owned() };
        let split = spec.find(['+', '-']).unwrap_or(spec.len());
        let (base, mut rest) = spec.split_at(split);
        let mut sc = Self::by_name(base).ok_or_else(|| unknown(base))?;
        let realistic = Self::realistic();
        let trucks = TruthSpread::trucks();
        while let Some(sign) = rest.chars().next() {
            let tail = &rest[1..];
            let end = tail.find(['+', '-']).unwrap_or(tail.len());
            let (modifier, next) = tail.split_at(end);
            let on = sign == '+';
            let sensor = |real: SensorConfig| if on { real } else { SensorConfig::ideal() };
            match modifier {
                "pwm" => sc.plant = if on { PlantKind::Pwm } else { PlantKind::MeanValue },
                "noise" => sc.sensor.noise_std = sensor(realistic.sensor).noise_std,
                "quantisation" => sc.sensor.quantum = sensor(realistic.sensor).quantum,
                "vibration" => sc.sensor.vibration = sensor(realistic.sensor).vibration,
                "sensor" => sc.sensor = sensor(realistic.sensor),
                "load" => match sc.spread.as_mut() {
                    Some(spread) => spread.theta = if on { trucks.theta } else { (1.0, 1.0) },
                    None => {
                        let k = if on { 1.1 } else { 1.0 };
                        sc.truth.theta = [sc.nominal.theta[0] * k, sc.nominal.theta[1] * k];
                    }
                },
                "wear" => sc.drift = on.then(Drift::wear),
                "conductances" | "friction" | "mismatch" => {
                    let (conductances, friction) = (modifier != "friction", modifier != "conductances");
                    match sc.spread.as_mut() {
                        Some(spread) => {
                            let range = |r: (f64, f64)| if on { r } else { (1.0, 1.0) };
                            if conductances {
                                spread.conductances = range(trucks.conductances);
                            }
                            if friction {
                                spread.f = range(trucks.f);
                                spread.k_z = range(trucks.k_z);
                            }
                        }
                        None => {
                            let from = if on { realistic.truth } else { sc.nominal };
                            if conductances {
                                sc.truth.c_supp = from.c_supp;
                                sc.truth.c_ex = from.c_ex;
                            }
                            if friction {
                                sc.truth.f = from.f;
                                sc.truth.k_z = from.k_z;
                            }
                        }
                    }
                }
                _ => return Err(unknown(&rest[..=end])),
            }
            rest = next;
        }
        Ok(sc)
    }

    /// Number of samples after the initial one: `duration / sample_period`, rounded.
    pub fn sample_count(&self) -> u64 {
        // Validated finite and positive before use; a saturating cast otherwise.
        libm::round(self.duration / self.sample_period) as u64
    }

    pub(crate) fn check(&self) -> Result<(), ParamError> {
        in_range("duration", self.duration, 0.0, 1e7)?;
        if let Some(s) = &self.spread {
            s.check()?;
        }
        if let Some(d) = &self.drift {
            d.check()?;
        }
        in_range("sample_period", self.sample_period, 1e-5, 0.1)?;
        positive("truth_substeps", f64::from(self.truth_substeps))?;
        let per = self.timing.pwm_period / self.sample_period;
        if (per - libm::round(per)).abs() > 1e-9 || per < 0.5 {
            return Err(ParamError::OutOfRange {
                field: "timing.pwm_period / sample_period (must be a whole number)",
                value: per,
                min: 1.0,
                max: f64::INFINITY,
            });
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::Params;
    use crate::sensor::SensorConfig;

    #[test]
    fn modifiers_switch_single_imperfections() {
        let (clean, realistic) = (Scenario::clean(), Scenario::realistic());
        let pwm = Scenario::parse("clean+pwm").unwrap();
        assert_eq!((pwm.plant, pwm.sensor, pwm.truth), (PlantKind::Pwm, clean.sensor, clean.truth));
        let noise = Scenario::parse("clean+noise").unwrap();
        assert_eq!(noise.sensor, SensorConfig { noise_std: realistic.sensor.noise_std, ..SensorConfig::ideal() });
        let q = Scenario::parse("clean+quantisation+vibration").unwrap();
        assert_eq!((q.sensor.noise_std, q.sensor.quantum), (None, realistic.sensor.quantum));
        assert_eq!(q.sensor.vibration, realistic.sensor.vibration);
        let c = Scenario::parse("clean+conductances").unwrap();
        assert_eq!((c.truth.c_supp, c.truth.f), (realistic.truth.c_supp, clean.truth.f));
        let f = Scenario::parse("clean+friction").unwrap();
        assert_eq!((f.truth.c_ex, f.truth.k_z), (clean.truth.c_ex, realistic.truth.k_z));
        // Switching everything on is the realistic scenario; off again is the clean one.
        let all = Scenario::parse("clean+pwm+sensor+mismatch").unwrap();
        assert_eq!((all.plant, all.sensor, all.truth), (realistic.plant, realistic.sensor, realistic.truth));
        let none = Scenario::parse("realistic-pwm-sensor-mismatch").unwrap();
        assert_eq!((none.plant, none.sensor, none.truth), (clean.plant, clean.sensor, clean.truth));
        assert_eq!(Scenario::parse("realistic").unwrap().truth, realistic.truth);
        let load = Scenario::parse("realistic+load").unwrap();
        assert_eq!(
            (load.truth.theta, load.nominal.theta, load.truth.c_supp),
            ([4.4, 5.5], [4.0, 5.0], realistic.truth.c_supp)
        );
    }

    #[test]
    fn a_family_draws_its_truth_per_seed() {
        let truck = Scenario::parse("truck").unwrap();
        let (a, b) = (Scenario { seed: 1, ..truck.clone() }, Scenario { seed: 2, ..truck.clone() });
        assert_ne!(a.true_params(), b.true_params());
        assert_eq!(
            (truck.plant, truck.sensor, truck.nominal),
            (PlantKind::Pwm, SensorConfig::realistic(), Params::default())
        );
        // The observer's and the controller's model stays the datasheet's.
        assert_eq!(truck.nominal, Scenario::clean().nominal);
        // `-mismatch` keeps the seed's theta and D and makes the calibration exact.
        let exact = Scenario { seed: 1, ..Scenario::parse("truck-mismatch").unwrap() };
        let (t, e, n) = (a.true_params(), exact.true_params(), exact.nominal);
        assert_eq!((e.theta, e.d), (t.theta, t.d));
        assert_eq!((e.f, e.k_z, e.c_supp, e.c_ex), (n.f, n.k_z, n.c_supp, n.c_ex));
        assert_ne!((t.f, t.c_supp), (n.f, n.c_supp));
        // `-load` keeps the nominal load on a family; `+conductances` restores that draw only.
        let no_load = Scenario { seed: 1, ..Scenario::parse("truck-load").unwrap() };
        assert_eq!((no_load.true_params().theta, no_load.true_params().d), (n.theta, t.d));
        let c = Scenario { seed: 1, ..Scenario::parse("truck-mismatch+conductances").unwrap() }.true_params();
        assert_eq!((c.c_supp, c.c_ex, c.f), (t.c_supp, t.c_ex, n.f));
    }

    #[test]
    fn wear_drifts_the_truth_over_the_run() {
        let wear = Scenario { duration: 100.0, ..Scenario::parse("wear").unwrap() };
        assert_eq!(
            (wear.truth, wear.plant, wear.sensor),
            (Params::default(), PlantKind::Pwm, SensorConfig::realistic())
        );
        assert_eq!(Scenario::parse("realistic+wear").unwrap().truth, Scenario::realistic().truth);
        let end = wear.true_params_at(100.0);
        assert!((end.theta[0] - 1.2 * wear.truth.theta[0]).abs() < 1e-12 && (end.d - 0.7 * wear.truth.d).abs() < 1e-9);
        assert_eq!(wear.true_params_at(0.0), wear.true_params());
        assert!(Scenario::parse("truck+wear").unwrap().drift.is_some());
        assert!(Scenario::parse("wear-wear").unwrap().drift.is_none());
        // The simulated truth follows it: its damping half-way through is the drift's.
        let mut sim = Scenario { duration: 2.0, ..wear }.simulate().unwrap();
        for _ in 0..=1000 {
            sim.next();
        }
        let d = sim.truth().model().params().d;
        assert!((d - wear.truth.d * (1.0 - 0.3 * 0.9995 / 2.0)).abs() < 1e-6, "{d}");
    }

    #[test]
    fn unknown_parts_are_named() {
        assert_eq!(Scenario::parse("moon").unwrap_err().part, "moon");
        assert_eq!(Scenario::parse("clean+rain").unwrap_err().part, "+rain");
        assert_eq!(Scenario::parse("clean+").unwrap_err().part, "+");
        assert!(Scenario::parse("").is_err());
        assert!(Scenario::parse("realistic@").is_err());
        assert_eq!(Scenario::parse("realistic@full:v_hat").unwrap_err().part, "full:v_hat");
    }

    #[test]
    fn a_suffix_feeds_the_controller_an_observer() {
        let sc = Scenario::parse("realistic-sensor@paper").unwrap();
        assert_eq!(sc.feedback, Feedback::observer("paper"));
        assert_eq!(sc.sensor, SensorConfig::ideal());
        let y = Scenario::parse("clean@full:y_hat").unwrap();
        assert_eq!(y.feedback, Feedback::Observer { observer: "full".into(), position: FeedbackPosition::Estimated });
        assert!(matches!(y.simulate(), Err(ParamError::FeedbackNeedsObservers)));
        assert!(y.simulate_fed_back().is_ok());
    }
}
