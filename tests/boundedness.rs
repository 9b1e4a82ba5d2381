//! The gradient laws outside Proposition 1 (with the default's pulsed or the mean-value
//! valve timing; leakage toward the nominal model, the dead zone on the adaptation error,
//! the further adapted Coulomb level and conductance scales; the filtered friction speed,
//! the bounded friction state): no Lyapunov decrease
//! is claimed for them, so this checks what is claimed instead, boundedness, from random
//! priors (initial estimates anywhere in a wide range). Long runs (20 s, 20 000 samples) on random admissible
//! inputs, a plant whose Coulomb level and valve conductances differ from the model, and
//! random sensor noise: every estimate stays finite, every adapted parameter inside its
//! box, and the Lyapunov function (26) of the error stays bounded.
//!
//! The default (least squares, and the end stops in its model) is checked the same way,
//! with its own measured bound: (26) is no certificate for it either. Its control is the
//! default without the end stops: on these inputs (random duties that hold the piston on a
//! stop against pressures its load cannot balance) `v_hat` then accelerates at the full
//! net force, `y_hat` leaves the measurement until the jump check refuses it, and the
//! observer runs open loop (at ten sub-steps y_hat 0.38 m on a 15 mm stroke; V 8.6e14 times
//! its reference; 1.8e14 at five).

use clutch_model::{Duties, Integrator, Model, Params, PlantState, Rng};
use clutch_observer::lyapunov::{Domain, Weights};
use clutch_observer::{
    gain_condition, lyapunov, Adaptation, Config, ExtraAdaptation, Friction, FrictionDrive, FrictionSpeed,
    FrictionState, Gating, Law, Leakage, LeastSquares, Observer, ObserverVector, Projection, Sample, ValveTiming,
    EXHAUST_RANGE,
};
use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, RngSeed, TestRunner};

fn cases() -> u32 {
    std::env::var("CLUTCH_BOUNDEDNESS_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(64)
}

/// A runner over a fixed sequence of random cases (`CLUTCH_BOUNDEDNESS_CASES` of them), so
/// that the bounds below stand on the cases they were measured on.
fn runner() -> TestRunner {
    TestRunner::new(PtConfig {
        cases: cases(),
        failure_persistence: None,
        rng_seed: RngSeed::Fixed(20_261_214),
        ..PtConfig::default()
    })
}

/// One random run: the observer's options, the plant's mismatch and the input.
#[derive(Debug, Clone, Copy)]
struct Case {
    pulsed: bool,
    speed: u8,
    drive: u8,
    leakage: f64,
    dead_zone: f64,
    gain_scale: f64,
    theta0: [f64; 2],
    d0: f64,
    f_ratio: f64,
    c_ratio: [f64; 2],
    noise: f64,
    seed: u64,
    /// The default's prior standard deviation of the exhaust scale (its least squares).
    exhaust_prior: f64,
}

fn case() -> impl Strategy<Value = Case> {
    (
        (0u8..3, 0u8..3, (0.0..0.2f64, 0.0..0.05f64), 0.0..2.0f64),
        ((1.0..20.0f64, 1.0..20.0f64), 10.0..1e4f64),
        (0.8..1.2f64, (0.9..1.1f64, 0.9..1.1f64), 0.0..5e-5f64, any::<u64>()),
        (any::<bool>(), 0.005..0.5f64),
    )
        .prop_map(
            |(
                (speed, drive, (leakage, dead_zone), gain_scale),
                ((t1, t2), d0),
                (f_ratio, (cs, ce), noise, seed),
                (pulsed, exhaust_prior),
            )| {
                Case {
                    pulsed,
                    speed,
                    drive,
                    leakage,
                    dead_zone,
                    gain_scale,
                    theta0: [t1, t2],
                    d0,
                    f_ratio,
                    c_ratio: [cs, ce],
                    noise,
                    seed,
                    exhaust_prior,
                }
            },
        )
}

/// The conductance-scale law of the mechanisms study (`conductance_scales`).
const CONDUCTANCE_LAW: Law<f64> = Law { gain: 3.0, min: 0.5, max: 2.0 };

/// The Coulomb law of the gradient adaptation (the default of before the least squares).
const COULOMB_LAW: Law<f64> = Law { gain: 3000.0, min: 150.0, max: 600.0 };

/// The default observer with the gradient laws and the options of `c`; with `free`, the friction state unbounded
/// (the paper's), the control that shows the property can fail.
fn config(c: &Case, free: bool) -> Config<f64> {
    let d = Config::default();
    let speed = match c.speed {
        0 => FrictionSpeed::Filtered { tau: 0.005, dead_band: 0.01 },
        1 => FrictionSpeed::Estimated { dead_band: 0.01 },
        _ => FrictionSpeed::Agreed { dead_band: 0.01 },
    };
    let drive = [FrictionDrive::FilteredAtRest, FrictionDrive::Filtered, FrictionDrive::Estimate][usize::from(c.drive)];
    let law = |l: Law<f64>| Some(Law { gain: l.gain * c.gain_scale, ..l });
    Config {
        adaptation: Adaptation::Gradient,
        // The gradient laws with the gains and gating they were designed with (Table IV,
        // travel gating: the default before the least squares).
        gains: Config::paper().gains,
        gating: Gating::default(),
        valve_timing: if c.pulsed { d.valve_timing } else { ValveTiming::MeanValue },
        friction: Friction {
            speed,
            drive,
            state: if free { FrictionState::Free } else { FrictionState::Bounded },
            ..Friction::robust()
        },
        // The gradient laws' options: leakage, dead zone and
        // both further laws, the conductance scales too, with the gains of the study scaled.
        leakage: Leakage { theta: c.leakage, d: c.leakage, extra: c.leakage },
        dead_zone: c.dead_zone,
        extra_adaptation: ExtraAdaptation { coulomb: law(COULOMB_LAW), conductances: law(CONDUCTANCE_LAW) },
        theta0: c.theta0,
        d0: c.d0,
        // As the gradient laws were measured: the end stops came with the least squares.
        end_stops: None,
        ..d
    }
}

/// Piecewise-constant random duties: pieces of 5-500 ms, each valve closed half the time.
struct Input {
    rng: Rng,
    left: u32,
    duties: Duties<f64>,
}

impl Input {
    fn next(&mut self) -> Duties<f64> {
        if self.left == 0 {
            self.left = 5 + (self.rng.uniform() * 495.0) as u32;
            let pick = |r: &mut Rng| if r.uniform() < 0.5 { 0.0 } else { r.uniform() };
            let supp = pick(&mut self.rng);
            let ex = pick(&mut self.rng);
            self.duties = Duties { supp, ex };
        }
        self.left -= 1;
        self.duties
    }
}

/// Largest V over the run relative to max(V(0), V_1), where V_1 is V of a moderate error
/// (1 mm, 0.1 m/s, 0.5 in z, 50 kPa in both chambers, 1 in each theta, 500 N s/m): the
/// quantity the property bounds.
fn run(c: &Case, free: bool) -> Result<f64, TestCaseError> {
    run_config(c, config(c, free), !free)
}

/// The default observer (least squares, end stops) from the case's prior, with its valve
/// timing.
fn default_config(c: &Case) -> Config<f64> {
    let d = Config::default();
    Config {
        valve_timing: if c.pulsed { d.valve_timing } else { ValveTiming::MeanValue },
        theta0: c.theta0,
        d0: c.d0,
        adaptation: match d.adaptation {
            Adaptation::LeastSquares(ls) => {
                Adaptation::LeastSquares(LeastSquares { exhaust_prior: c.exhaust_prior, ..ls })
            }
            other => other,
        },
        ..d
    }
}

/// As [`run`] for the configuration `cfg`; `bounded_z`: check `|z_hat| <= 1`.
fn run_config(c: &Case, cfg: Config<f64>, bounded_z: bool) -> Result<f64, TestCaseError> {
    let nominal = Params::default();
    let model: Model<f64> = nominal.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
    let truth_params = Params {
        f: nominal.f * c.f_ratio,
        c_supp: nominal.c_supp * c.c_ratio[0],
        c_ex: nominal.c_ex * c.c_ratio[1],
        ..nominal
    };
    let plant: Model<f64> = truth_params.validate().map_err(|e| TestCaseError::fail(e.to_string()))?;
    let gains = cfg.gains;
    let weights = Weights::new(&model, &Domain::standard(&model), gain_condition(&model, &gains, None).best_alpha);
    let mut rng = Rng::new(c.seed, 1);
    let mut input = Input { rng: Rng::new(c.seed, 2), left: 0, duties: Duties::CLOSED };
    let mut x: PlantState<f64> = plant.rest_state(0.0);
    let measure = |x: &PlantState<f64>, rng: &mut Rng| x.y + c.noise * rng.normal();
    let mut obs = Observer::new(cfg, Sample { position: measure(&x, &mut rng), duties: Duties::CLOSED })
        .map_err(|e| TestCaseError::fail(e.to_string()))?;
    let v_of = |x: &PlantState<f64>, e: &ObserverVector<f64>| lyapunov(&model, &gains, &weights, x, e);
    let v0 = v_of(&x, &obs.state().vector()).ok_or_else(|| TestCaseError::fail("V undefined"))?;
    let p = *model.params();
    let pa = model.pressure_a(x.m_a, x.y);
    let pb = model.pressure_b(x.m_b, x.y);
    let moderate = ObserverVector {
        y_hat: x.y + 1e-3,
        v_hat: x.v + 0.1,
        z_hat: x.z + 0.5,
        m_hat_a: model.mass_a(pa + 50e3, x.y),
        m_hat_b: model.mass_b(pb + 50e3, x.y),
        theta_hat: [p.theta[0] + 1.0, p.theta[1] + 1.0],
        d_hat: p.d + 500.0,
        f_hat: p.f,
        c_scale: [1.0, 1.0],
    };
    let v1 = v_of(&x, &moderate).ok_or_else(|| TestCaseError::fail("V undefined"))?;
    let reference = v0.max(v1);
    let Projection::Box { theta_min, theta_max, d_min, d_max } = cfg.projection else {
        return Err(TestCaseError::fail("the configuration has a projection box"));
    };
    // The Coulomb level's interval: its gradient law's, or the least squares'.
    let f_range = match (cfg.extra_adaptation.coulomb, cfg.adaptation.least_squares()) {
        (Some(law), _) => (law.min, law.max),
        (None, Some(ls)) => (ls.f_range[0], ls.f_range[1]),
        (None, None) => (p.f, p.f),
    };
    // The conductance scales' intervals: the gradient law's, or for the exhaust the least
    // squares' (within EXHAUST_RANGE of 1 while they estimate it).
    let law = cfg.extra_adaptation.conductances.map_or((1.0, 1.0), |law| (law.min, law.max));
    let exhaust = match cfg.adaptation.least_squares() {
        Some(ls) if ls.exhaust_prior > 0.0 => (1.0 - EXHAUST_RANGE, 1.0 + EXHAUST_RANGE),
        _ => law,
    };
    let scales = [law, exhaust];
    let h = 1e-4;
    let mut worst = 0.0f64;
    for k in 1..=20_000u32 {
        let u = input.next();
        for i in 0..10 {
            let t = f64::from(k - 1) * 1e-3 + f64::from(i) * h;
            let dx = |_: f64, s: &PlantState<f64>| plant.end_stop_rate(s, plant.rhs(s, u));
            x = plant.end_stop_clamp(Integrator::Rk4.step(dx, t, x, h));
        }
        prop_assert!(x.is_finite(), "plant left its domain at {k} ms: {x:?}");
        let e = obs.update(&Sample { position: measure(&x, &mut rng), duties: u });
        // A state that left the finite numbers is rolled back and flagged: none may be.
        prop_assert!(!e.status.fault, "{k} ms: {e:?}");
        for (i, th) in e.theta_hat.into_iter().enumerate() {
            prop_assert!((theta_min[i]..=theta_max[i]).contains(&th), "theta_hat {th} at {k} ms");
        }
        prop_assert!((d_min..=d_max).contains(&e.d_hat), "D_hat {} at {k} ms", e.d_hat);
        prop_assert!((f_range.0..=f_range.1).contains(&e.f_hat), "F_hat {} at {k} ms", e.f_hat);
        for (s, range) in e.c_scale.into_iter().zip(scales) {
            prop_assert!((range.0..=range.1).contains(&s), "scale {s} at {k} ms");
        }
        if bounded_z {
            prop_assert!(e.z_hat.abs() <= 1.0, "z_hat {} at {k} ms", e.z_hat);
        }
        let v = v_of(&x, &obs.state().vector()).ok_or_else(|| TestCaseError::fail("V undefined"))?;
        worst = worst.max(v / reference);
    }
    Ok(worst)
}

/// Bound on max V / max(V(0), V_1) over a run (see `run`): measured up to 46.7 (both valve
/// timings) over the default 64 cases and 49.2 over 200; the free friction state of the
/// control reaches 2093 within the first 24 cases (and 8e16 within 200). About three times
/// the largest bounded measurement.
const V_RATIO_BOUND: f64 = 150.0;

/// Runs `ratio` on every case and checks it against `bound`: the result of the property
/// (the first case over the bound, shrunk) and the largest ratio seen.
fn ratios(bound: f64, ratio: impl Fn(&Case) -> Result<f64, TestCaseError>) -> (Result<(), String>, f64) {
    let mut runner = runner();
    let worst = std::cell::Cell::new(0.0f64);
    let result = runner.run(&case(), |c| {
        let r = ratio(&c)?;
        worst.set(worst.get().max(r));
        prop_assert!(r <= bound, "max V / reference = {r} for {c:?}");
        Ok(())
    });
    (result.map_err(|e| e.to_string()), worst.get())
}

#[test]
fn the_robust_laws_keep_estimates_parameters_and_v_bounded() {
    let (result, worst) = ratios(V_RATIO_BOUND, |c| run(c, false));
    println!("largest max V / max(V(0), V_1) over {} runs of 20 s: {worst:.3}", cases());
    result.unwrap();
}

#[test]
fn an_unbounded_friction_state_breaks_the_bound() {
    // Control: the same runs with the friction state left free, which the study found to
    // diverge with the filtered speed; the property must catch it.
    let (result, worst) = ratios(V_RATIO_BOUND, |c| run(c, true));
    println!("free friction state: largest max V / reference {worst:.3}");
    assert!(result.is_err(), "the free friction state stayed within the bound: the property cannot fail");
}

/// Bound on the same ratio for the default (least squares with the exhaust scale and its
/// prior drawn from 0.005 to 0.5, end stops): measured up to 284 over the default 64 cases
/// and 449 over 200 (171 and 285 before the exhaust was estimated), most of it the lag of
/// `y_hat` behind a stroke before the least squares have moved a far prior (up to 8 mm
/// against the 1 mm of the reference error); without the end stops the control exceeds it
/// within the first cases (1.8e14). About two and a half times the largest measurement
/// over the default cases, 1.6 times over 200.
const DEFAULT_V_RATIO_BOUND: f64 = 700.0;

#[test]
fn the_default_least_squares_with_end_stops_stay_bounded() {
    // The default observer (least squares, end stops) on the same inputs: random duties that
    // hold the piston on its stops for hundreds of milliseconds against pressures its load
    // cannot balance, from the case's random prior.
    let (result, worst) = ratios(DEFAULT_V_RATIO_BOUND, |c| run_config(c, default_config(c), true));
    println!("default: largest max V / max(V(0), V_1) over {} runs of 20 s: {worst:.3}", cases());
    result.unwrap();
}

#[test]
fn the_default_without_end_stops_breaks_the_bound() {
    // Control: without the stops in its model, the default's v_hat accelerates at the full
    // net force while the stop holds the piston, y_hat leaves the measurement until the jump
    // check refuses it, and the observer runs open loop: the property must catch it.
    let (result, worst) =
        ratios(DEFAULT_V_RATIO_BOUND, |c| run_config(c, Config { end_stops: None, ..default_config(c) }, true));
    println!("default without end stops: largest max V / reference {worst:.3}");
    assert!(result.is_err(), "the default without end stops stayed within the bound: the property cannot fail");
}
