//! Observer configuration: model, gains, order, discretisation, gating, Gamma schedule,
//! projection and the bad-input policy. Validated once, in [`Config::validate`].

use clutch_model::{Model, Params, Real};

use core::str::FromStr;

use crate::error::{check_range, ConfigError};
use crate::extra::ExtraAdaptation;
use crate::friction::Friction;
use crate::gains::Gains;
use crate::gating::Gating;
use crate::input::InputPolicy;
use crate::leakage::Leakage;
use crate::projection::Projection;
use crate::regression::LeastSquares;
use crate::schedule::GammaSchedule;
use crate::valve_timing::ValveTiming;

/// Which observer.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Order {
    /// The full-order observer (18)-(20), with the position estimate `y_hat` (the paper's
    /// contribution; both `Config::paper()` and `Config::default()`).
    #[default]
    #[cfg_attr(feature = "serde", serde(alias = "Full"))]
    Full,
    /// The reduced-order baseline (the paper's reference \[24\]): no `y_hat` state, `phi`
    /// evaluated at the measured (interpolated) position.
    #[cfg_attr(feature = "serde", serde(alias = "Reduced"))]
    Reduced,
}

impl Order {
    /// The names of the orders, as the command line, the Python binding and the study files
    /// spell them.
    pub const NAMES: [&'static str; 2] = ["full", "reduced"];

    /// This order's name (one of [`NAMES`](Self::NAMES)).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Full => "full",
            Self::Reduced => "reduced",
        }
    }
}

impl FromStr for Order {
    type Err = ConfigError;

    /// `full` or `reduced`.
    fn from_str(name: &str) -> Result<Self, ConfigError> {
        match name {
            "full" => Ok(Self::Full),
            "reduced" => Ok(Self::Reduced),
            _ => Err(ConfigError::UnknownName { kind: "order", expected: "full, reduced" }),
        }
    }
}

/// How the continuous observer is discretised between 1 ms samples (docs/design.md §5.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(deny_unknown_fields))]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Discretisation {
    /// Default: when sample `y_k` arrives, integrate the interval `[t_(k-1), t_k]` that just
    /// ended in `substeps` explicit Euler steps, with `dy/dt = (y_k - y_(k-1)) / Ts` and the
    /// position interpolated linearly inside the interval.
    #[cfg_attr(feature = "serde", serde(alias = "Interval"))]
    Interval {
        /// Euler sub-steps per sample (10: 0.1 ms at 1 ms sampling, as on the dSPACE target).
        substeps: u16,
    },
    /// The literal reading of Appendix B as it runs in real time, for comparison: the
    /// displacement of the previous interval enters the first sub-step as an impulse, and
    /// all sub-steps hold the previous position. Biases `D_hat` (docs/design.md §5.2).
    #[cfg_attr(feature = "serde", serde(alias = "PaperImpulse"))]
    PaperImpulse {
        /// Euler sub-steps per sample.
        substeps: u16,
    },
}

impl Discretisation {
    /// Sub-steps per sample.
    pub fn substeps(&self) -> u16 {
        match *self {
            Self::Interval { substeps } | Self::PaperImpulse { substeps } => substeps,
        }
    }
}

impl Discretisation {
    /// The names of the schemes, as the command line and the Python binding spell them.
    pub const NAMES: [&'static str; 2] = ["interval", "paper_impulse"];

    /// This scheme's name (one of [`NAMES`](Self::NAMES)).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Interval { .. } => "interval",
            Self::PaperImpulse { .. } => "paper_impulse",
        }
    }

    /// The scheme called `name` with `substeps` sub-steps per sample.
    ///
    /// # Errors
    /// A name that is not one of [`NAMES`](Self::NAMES).
    pub fn from_name(name: &str, substeps: u16) -> Result<Self, ConfigError> {
        match name {
            "interval" => Ok(Self::Interval { substeps }),
            "paper_impulse" => Ok(Self::PaperImpulse { substeps }),
            _ => Err(ConfigError::UnknownName { kind: "discretisation", expected: "interval, paper_impulse" }),
        }
    }

    /// Check the number of sub-steps: 1 to 1000.
    ///
    /// # Errors
    /// A count outside that range.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range("discretisation.substeps", f64::from(self.substeps()), 1.0, 1000.0).map(|_| ())
    }
}

impl FromStr for Discretisation {
    type Err = ConfigError;

    /// `interval` or `paper_impulse`, with [`DEFAULT_SUBSTEPS`].
    fn from_str(name: &str) -> Result<Self, ConfigError> {
        Self::from_name(name, DEFAULT_SUBSTEPS)
    }
}

impl Default for Discretisation {
    /// [`Interval`](Self::Interval) with [`DEFAULT_SUBSTEPS`]: `Config::paper()`'s, the
    /// project's reading of Appendix B at the paper's 0.1 ms step (`Config::default()` uses
    /// the same scheme at [`DEFAULT_CONFIG_SUBSTEPS`])
    /// ([`PaperImpulse`](Self::PaperImpulse) is the literal reading, kept for comparison).
    fn default() -> Self {
        Self::Interval { substeps: DEFAULT_SUBSTEPS }
    }
}

/// How the load weights, the damping and the Coulomb level adapt.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>, LeastSquares<T>: Default"))
)]
#[cfg_attr(feature = "serde", serde(rename_all = "snake_case"))]
pub enum Adaptation<T> {
    /// The paper's gradient laws (19)-(20) on the injection error, with this configuration's
    /// gating, Gamma schedule, projection, further laws (`extra_adaptation`), leakage and
    /// dead zone.
    #[cfg_attr(feature = "serde", serde(alias = "Gradient"))]
    Gradient,
    /// Filtered-regressor least squares on the force balance (1) with an open-loop pressure
    /// prediction ([`regression`](crate::regression)); gated by `gating`, projected onto the
    /// `projection` box. `extra_adaptation`, `leakage`, `dead_zone` and the Gamma schedule do
    /// not apply to the parameters it estimates.
    #[cfg_attr(feature = "serde", serde(alias = "LeastSquares"))]
    LeastSquares(LeastSquares<T>),
}

impl<T> Adaptation<T> {
    /// The names of the choices, as the Python binding spells them.
    pub const NAMES: [&'static str; 2] = ["gradient", "least_squares"];

    /// This choice's name (one of [`NAMES`](Self::NAMES)).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Gradient => "gradient",
            Self::LeastSquares(_) => "least_squares",
        }
    }

    /// The least-squares settings, if that is the choice.
    pub fn least_squares(&self) -> Option<&LeastSquares<T>> {
        match self {
            Self::Gradient => None,
            Self::LeastSquares(ls) => Some(ls),
        }
    }
}

impl<T: Real> Adaptation<T> {
    /// The same choice in another float type.
    pub fn cast<U: Real>(&self) -> Adaptation<U> {
        match self {
            Self::Gradient => Adaptation::Gradient,
            Self::LeastSquares(ls) => Adaptation::LeastSquares(ls.cast()),
        }
    }
}

impl<T> Default for Adaptation<T> {
    /// The paper's choice, the gradient laws (19)-(20), which `Config::paper()` uses. The
    /// robust choice of `Config::default()` is [`LeastSquares`](Self::LeastSquares).
    fn default() -> Self {
        Self::Gradient
    }
}

/// Euler sub-steps per sample of [`Discretisation::default`] and of
/// [`Config::paper()`](Config::paper): ten sub-steps of 0.1 ms, as on the paper's target.
///
/// The choice is deliberate for the paper's gradient laws, which integrate (19)-(20) in the
/// sub-steps. On the clean 150 s recording with the observer started at the truth
/// (tests/observer.rs), the largest drift of (theta_hat, D_hat) is 1.3 % / 7.6 % with
/// 10 sub-steps, 0.6 % / 3.8 % with 20 and 0.3 % / 1.9 % with 40: the first-order error of
/// Euler, halving with the step, while the cost grows linearly with the count. Ten keeps
/// inside the 2 % / 10 % consistency bound at the paper's cost; the literal Appendix B
/// reading drifts 13.6 % / 93 % at the same cost. Raise it where the budget allows.
/// `Config::default()` uses [`DEFAULT_CONFIG_SUBSTEPS`].
pub const DEFAULT_SUBSTEPS: u16 = 10;

/// Euler sub-steps per sample of `Config::default()`: five of 0.2 ms.
///
/// Its least squares adapt once per sample from the filtered force balance, not in the
/// sub-steps, so the Euler drift that sets [`DEFAULT_SUBSTEPS`] for the gradient laws does
/// not arise; what the sub-steps still integrate (the velocity, the friction state, the
/// masses) loses nothing measurable at 0.2 ms. Chosen on seeds 1-16 (docs/accuracy.md):
/// against ten sub-steps, every full-order Table V mean of `truck`, `truck-mismatch`,
/// `realistic`, `realistic-pwm`, `clean+pwm` and `clean` within 0.02 kPa (the reduced
/// order's within 0.07) and every maximum within 0.3 kPa, for half the sub-steps' cost (an
/// update on a Cortex-M4F 30 % cheaper: 3226 instructions against 4592).
pub const DEFAULT_CONFIG_SUBSTEPS: u16 = 5;

/// Everything the observer needs besides the samples.
///
/// **Which observer.** Many fields have a paper's choice and a robust one (the friction
/// options, the adaptation, the valve timing, the gating, the Gamma schedule, the mass
/// injection `l_m`). [`Config::paper()`](Config::paper) and `Config::default()` are the only
/// places that pick between them; each sub-struct's `Default` says which of the two it is (or
/// that both configurations use it), and anything else that builds a `Config` (the command
/// line, the observer files, the Python binding, the C interface, the tests) starts from one of
/// the two and changes named fields. The table is in docs/design.md §1.1.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(
        default,
        deny_unknown_fields,
        bound(
            deserialize = "T: serde::Deserialize<'de>, Config<T>: Default, clutch_model::Params<T>: Default, Gains<T>: Default, InputPolicy<T>: Default, Friction<T>: Default, Leakage<T>: Default, LeastSquares<T>: Default"
        )
    )
)]
pub struct Config<T> {
    /// Nominal physical parameters (the observer's model). Their `theta` and `d` are used
    /// only by [`Leakage`] toward them (off by default and in the paper's observer); the
    /// estimates start from `theta0` and `d0`.
    pub params: Params<T>,
    /// Gains (Table IV by default).
    pub gains: Gains<T>,
    /// Full or reduced order.
    pub order: Order,
    /// How the valve flows (18d) are spread over a PWM period (the paper: evenly).
    pub valve_timing: ValveTiming,
    /// Discretisation.
    pub discretisation: Discretisation,
    /// Adaptation gating.
    pub gating: Gating<T>,
    /// Gamma schedule (x30 in 3-6 mm by default); `None` for constant Gamma.
    pub schedule: Option<GammaSchedule<T>>,
    /// Projection of `theta_hat` and `D_hat`.
    pub projection: Projection<T>,
    /// Bad-input policy.
    pub input: InputPolicy<T>,
    /// How the LuGre state estimate (18c) is driven.
    pub friction: Friction<T>,
    /// How `theta_hat`, `D_hat` (and `F_hat`) adapt: the paper's gradient laws or least
    /// squares on the force balance.
    pub adaptation: Adaptation<T>,
    /// Further adapted parameters (none in the paper).
    pub extra_adaptation: ExtraAdaptation<T>,
    /// Leakage of the adapted parameters toward the nominal model (none in the paper).
    pub leakage: Leakage<T>,
    /// Dead zone on the injection error in the adaptation laws, m/s: the laws see
    /// `e - dz sign(e)` where `|e| > dz` and 0 inside (0: none, the paper). The injections
    /// of (18a)-(18d) always use the whole error.
    pub dead_zone: T,
    /// The stroke's end stops in the observer's model, with this tolerance, m: while the
    /// position (`y_hat` in the full order, the measured `y` in the reduced one) is within
    /// it of `0` or `y_max` and the estimated net force pushes into that stop, `v_hat`
    /// is held at 0 as the stop holds the piston, and `y_hat` never leaves `[0, y_max]`
    /// (docs/design.md §5.10). Without it a piston held on a stop by a pressure its load
    /// cannot balance accelerates `v_hat` at the full net force, `y_hat` runs away from
    /// the measurement until the jump check refuses it, and the observer goes open loop.
    /// `None`: none (the paper's model has no stops). Default 0.05 mm, 2.5 standard
    /// deviations of the test truck's position noise.
    pub end_stops: Option<T>,
    /// Sampling period `Ts`, s. Default 1 ms.
    pub sample_period: T,
    /// Initial load parameters `theta_hat(0)`. Default (10, 10), the paper's first case.
    pub theta0: [T; 2],
    /// Initial damping `D_hat(0)`, N s/m. Default 50, the paper's first case.
    pub d0: T,
}

impl Default for Config<f64> {
    /// The project's default observer: the paper's full-order observer with Table IV gains,
    /// its parameters found by least squares instead of (19)-(20), made robust to a noisy
    /// position sensor (each choice measured with the study runner, docs/accuracy.md):
    ///
    /// - adaptation: [`Adaptation::LeastSquares`] with [`LeastSquares::default`]: `theta`,
    ///   `D`, the Coulomb level `F` and the exhaust valve's conductance scale from the
    ///   filtered force balance with an open-loop pressure prediction, unbiased by the
    ///   sensor noise and independent of any nominal `theta` or `D` (the model's
    ///   `params.theta` and `params.d` are not used);
    /// - gating `Always` (the regression updates only while the piston slides, by itself),
    ///   no Gamma schedule, no leakage, no dead zone, no further gradient laws (they are
    ///   options of the gradient adaptation only);
    /// - valve flows (18d) delivered from the start of each 10 ms PWM period
    ///   ([`ValveTiming::Pulsed`]), as the valve drivers of the truck deliver them;
    /// - a mass injection `l_m` of 1e-6, a tenth of Table IV's: with the valve timing and
    ///   the found parameters the flow model is good, and the injection mostly carries the
    ///   sensor's noise into the pressure;
    /// - [`DEFAULT_CONFIG_SUBSTEPS`] Euler sub-steps per sample (five of 0.2 ms, where the
    ///   paper's ten cost 1.4 times as much per update for the same estimates);
    /// - friction (18c): [`Friction::robust`] (speed `|dy/dt|` low-passed over 5 ms less
    ///   0.01 m/s, the deflection at rest driven by `dy/dt` low-passed over 0.3 s, `z_hat`
    ///   bounded).
    ///
    /// The initial condition is the paper's first, `theta0 = (10, 10)`, `D0 = 50`; from any
    /// other the estimates converge to the same values within the first tens of seconds.
    ///
    /// With [`Config::paper`], the only place that picks between the paper's and the robust
    /// choice of an option (see [`Config`]).
    fn default() -> Self {
        let paper = Self::paper();
        Self {
            gains: Gains { l_m: DEFAULT_L_M, ..paper.gains },
            valve_timing: ValveTiming::Pulsed { period: DEFAULT_PWM_PERIOD },
            friction: Friction::robust(),
            adaptation: Adaptation::LeastSquares(LeastSquares::default()),
            gating: Gating::Always,
            schedule: None,
            end_stops: Some(DEFAULT_END_STOP_TOLERANCE),
            discretisation: Discretisation::Interval { substeps: DEFAULT_CONFIG_SUBSTEPS },
            ..paper
        }
    }
}

/// The default's mass injection `l_m`, kg m^2 (Table IV: 1e-5). Chosen on seeds 101-108 of
/// `truck-mismatch`, `truck`, `realistic` and `clean+pwm` among 0 to 1e-5 (docs/accuracy.md):
/// 0 trusts the flow model entirely and loses `realistic` (13.95 kPa against 12.82 at 1e-6).
pub const DEFAULT_L_M: f64 = 1e-6;

/// The default's end-stop tolerance, m ([`Config::end_stops`]).
pub const DEFAULT_END_STOP_TOLERANCE: f64 = 5e-5;

/// The PWM period of the default's valve timing, samples: 10 ms at 1 ms sampling (100 Hz,
/// Table III).
pub const DEFAULT_PWM_PERIOD: u16 = 10;

/// The paper's observer in `f64`: see [`Config::paper`].
fn paper_f64() -> Config<f64> {
    Config {
        params: Params::default(),
        gains: Gains::default(),
        order: Order::Full,
        valve_timing: ValveTiming::MeanValue,
        discretisation: Discretisation::default(),
        gating: Gating::default(),
        schedule: Some(GammaSchedule::default()),
        projection: Projection::default(),
        input: InputPolicy::default(),
        friction: Friction::paper(),
        adaptation: Adaptation::Gradient,
        extra_adaptation: ExtraAdaptation::default(),
        leakage: Leakage::default(),
        dead_zone: 0.0,
        end_stops: None,
        sample_period: 1e-3,
        theta0: [10.0, 10.0],
        d0: 50.0,
    }
}

impl<T: Real> Config<T> {
    /// The paper's observer exactly (Section IV): Table I parameters, Table IV gains, full
    /// order, 10 Euler sub-steps per 1 ms sample, adaptation gated at standstill, Gamma x30
    /// in 3-6 mm, projection onto a wide box, the first initial condition of Fig. 5
    /// (`theta0 = (10, 10)`, `D0 = 50`). Kept beside any improved default so that the
    /// comparison with the paper's Table V stays reproducible.
    ///
    /// With `Config::default()`, the only place that picks between the paper's and the
    /// robust choice of an option (see [`Config`]).
    pub fn paper() -> Self {
        paper_f64().cast()
    }
}

impl Default for Config<f32> {
    fn default() -> Self {
        Config::<f64>::default().cast()
    }
}

impl<T: Real> Config<T> {
    /// The same configuration in another float type (rounded to nearest).
    pub fn cast<U: Real>(&self) -> Config<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        Config {
            params: self.params.cast(),
            gains: self.gains.cast(),
            order: self.order,
            valve_timing: self.valve_timing,
            discretisation: self.discretisation,
            gating: self.gating.cast(),
            schedule: self.schedule.map(|s| s.cast()),
            projection: self.projection.cast(),
            input: self.input.cast(),
            friction: self.friction.cast(),
            adaptation: self.adaptation.cast(),
            extra_adaptation: self.extra_adaptation.cast(),
            leakage: self.leakage.cast(),
            dead_zone: c(self.dead_zone),
            end_stops: self.end_stops.map(c),
            sample_period: c(self.sample_period),
            theta0: [c(self.theta0[0]), c(self.theta0[1])],
            d0: c(self.d0),
        }
    }

    /// Check everything once.
    ///
    /// # Errors
    /// The first setting that cannot be used, naming it and its value.
    pub fn validate(&self) -> Result<ValidConfig<T>, ConfigError> {
        let model = self.params.validate()?;
        self.gains.validate()?;
        self.discretisation.validate()?;
        self.valve_timing.validate()?;
        self.gating.validate()?;
        if let Some(s) = &self.schedule {
            s.validate()?;
        }
        self.projection.validate()?;
        self.input.validate()?;
        self.friction.validate()?;
        if let Some(ls) = self.adaptation.least_squares() {
            ls.validate()?;
        }
        self.extra_adaptation.validate(self.params.f)?;
        self.leakage.validate()?;
        check_range("dead_zone", self.dead_zone, 0.0, 10.0)?;
        if let Some(tol) = self.end_stops {
            check_range("end_stops", tol, 0.0, 1e-3)?;
        }
        check_range("sample_period", self.sample_period, 1e-6, 1.0)?;
        for (field, value) in [("theta0[0]", self.theta0[0]), ("theta0[1]", self.theta0[1]), ("d0", self.d0)] {
            check_range(field, value, -1e12, 1e12)?;
        }
        self.projection.check_inside(self.theta0, self.d0)?;
        self.check_euler_step()?;
        Ok(ValidConfig { cfg: *self, model })
    }
}

impl<T: Real> Config<T> {
    /// The limit of the explicit Euler sub-step `h = sample_period / substeps` on the two
    /// linear injections: (18a) `dy_hat/dt = ... - l_y (y_hat - y)` and (18b)
    /// `M dv_hat/dt = ... - l_v (v_hat - dy/dt)` each decay by the factor `1 - rate h` per
    /// sub-step, which diverges once `rate h >= 2` (`rate = l_y`, resp. `l_v / M`). The
    /// reduced order has no `y_hat` and is not limited by `l_y`. Table IV at 10 sub-steps of
    /// 0.1 ms: `l_y h = 1e-3`, `(l_v / M) h = 0.02`; the Lyapunov proof's `l_y = 1.5e4`: 1.5
    /// (at the default's five sub-steps of 0.2 ms: 3, refused; that gain needs eight or more).
    fn check_euler_step(&self) -> Result<(), ConfigError> {
        let h = self.sample_period.to_f64() / f64::from(self.discretisation.substeps());
        let m = self.params.m.to_f64();
        let l_y = (self.order == Order::Full).then_some(("l_y", self.gains.l_y.to_f64(), 1.0));
        let l_v = Some(("l_v", self.gains.l_v.to_f64(), 1.0 / m));
        for (field, value, per) in [l_y, l_v].into_iter().flatten() {
            let product = value * per * h;
            if !(product < EULER_LIMIT) {
                return Err(ConfigError::EulerUnstable { field, value, step: h, product });
            }
        }
        Ok(())
    }
}

/// `rate h` at which explicit Euler on `dx/dt = -rate x` stops being stable.
const EULER_LIMIT: f64 = 2.0;

/// A configuration that passed [`Config::validate`], with its model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ValidConfig<T> {
    pub(crate) cfg: Config<T>,
    pub(crate) model: Model<T>,
}

impl<T: Real> ValidConfig<T> {
    /// The configuration.
    pub fn config(&self) -> &Config<T> {
        &self.cfg
    }

    /// The observer's model.
    pub fn model(&self) -> &Model<T> {
        &self.model
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::friction::{FrictionDrive, FrictionSpeed, FrictionState};

    /// `from(name)` for each of `names` gives a choice whose `name()` is that name, each a
    /// different choice; any other name is refused with the list of `names`.
    fn round_trip<C: PartialEq + core::fmt::Debug>(
        names: &[&str],
        from: impl Fn(&str) -> Result<C, ConfigError>,
        name: impl Fn(&C) -> &'static str,
    ) {
        for (i, n) in names.iter().enumerate() {
            let c = from(n).unwrap();
            assert_eq!(name(&c), *n);
            for other in &names[i + 1..] {
                assert_ne!(from(other).unwrap(), c, "{n} and {other} name the same choice");
            }
        }
        for bad in ["", "Full", "always ", "paper"] {
            match from(bad) {
                Err(ConfigError::UnknownName { expected, .. }) => assert_eq!(expected, names.join(", ")),
                other => panic!("{bad:?} gave {other:?}"),
            }
        }
    }

    #[test]
    fn every_named_choice_round_trips_through_its_name() {
        round_trip(&Order::NAMES, str::parse::<Order>, Order::name);
        round_trip(&Discretisation::NAMES, str::parse::<Discretisation>, Discretisation::name);
        round_trip(&Gating::<f64>::NAMES, str::parse::<Gating<f64>>, Gating::name);
        round_trip(&FrictionDrive::NAMES, str::parse::<FrictionDrive>, FrictionDrive::name);
        round_trip(&FrictionState::NAMES, str::parse::<FrictionState>, FrictionState::name);
        round_trip(&FrictionSpeed::<f64>::NAMES, |n| FrictionSpeed::from_name(n, 0.002, 0.01), FrictionSpeed::name);
        // The parameters given by name land where they belong.
        assert_eq!(Discretisation::from_name("paper_impulse", 7), Ok(Discretisation::PaperImpulse { substeps: 7 }));
        assert_eq!(str::parse::<Discretisation>("interval"), Ok(Discretisation::default()));
        assert_eq!(str::parse::<Gating<f64>>("travel"), Ok(Gating::default()));
        assert_eq!(
            FrictionSpeed::from_name("filtered", 0.002, 0.01),
            Ok(FrictionSpeed::Filtered { tau: 0.01, dead_band: 0.002 })
        );
        assert_eq!(FrictionSpeed::from_name("agreed", 0.003, 0.01), Ok(FrictionSpeed::Agreed { dead_band: 0.003 }));
        assert_eq!(
            FrictionSpeed::from_name("estimated", 0.004, 0.01),
            Ok(FrictionSpeed::Estimated { dead_band: 0.004 })
        );
        // The choices named without a parser have their names in the same lists.
        assert_eq!(Adaptation::<f64>::Gradient.name(), Adaptation::<f64>::NAMES[0]);
        assert_eq!(Adaptation::LeastSquares(LeastSquares::<f64>::default()).name(), Adaptation::<f64>::NAMES[1]);
        assert_eq!(ValveTiming::MeanValue.name(), ValveTiming::NAMES[0]);
        assert_eq!(ValveTiming::Pulsed { period: 10 }.name(), ValveTiming::NAMES[1]);
    }
}
