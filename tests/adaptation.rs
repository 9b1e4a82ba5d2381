//! The default observer's adaptation (least squares on the force balance, docs/design.md §5.7):
//! it finds each truck's load and damping from any prior, does not use a nominal `theta` or
//! `D`, is consistent on the exact model, follows a wearing clutch and beats the unscented
//! Kalman filter peer. Every scored run gives the observer a nominal model whose `theta` and
//! `D` are not the truth (the prior rule of docs/design.md §7.6).

mod common;

use clutch_lab::ukf::{Ukf, UkfConfig};
use clutch_model::{Scenario, SimSample};
use clutch_observer::{Config, Estimate, Observer, ValveTiming};
use common::{run, sample, table_v};

/// The two initial conditions of the paper's Fig. 5.
const INITIAL: [([f64; 2], f64); 2] = [([10.0, 10.0], 50.0), ([1.0, 1.0], 5000.0)];

fn simulate(name: &str, seed: u64, duration: f64) -> (Scenario, Vec<SimSample>) {
    let sc = Scenario { seed, duration, ..Scenario::parse(name).unwrap() };
    let samples = sc.simulate().unwrap().collect();
    (sc, samples)
}

/// A nominal model with `theta` and `D` scaled by `k` (the rest the datasheet's).
fn nominal_scaled(k: f64) -> Config<f64> {
    let mut c = Config::default();
    c.params.theta = [c.params.theta[0] * k, c.params.theta[1] * k];
    c.params.d *= k;
    c
}

/// The goals of the family of trucks without calibration error (`truck-mismatch`, each
/// seed its own theta and D): theta_hat within 3 % and D_hat within 20 % of the seed's truth
/// at 150 s, Table V mean at most 4.5 kPa. Measured on seeds 1-16 (`clutch study`,
/// docs/accuracy.md): theta within 1.6 %, D within 15 %, 0.80 +- 0.43 kPa.
const THETA_GOAL: f64 = 0.03;
const D_GOAL: f64 = 0.20;
const TRUCK_MISMATCH_MEAN_GOAL: f64 = 4.5e3;

#[test]
fn the_default_finds_each_trucks_load_and_damping_from_both_initial_conditions() {
    for seed in [1, 2, 3] {
        let (sc, samples) = simulate("truck-mismatch", seed, 150.0);
        let truth = sc.true_params();
        let mut last = Vec::new();
        for (theta0, d0) in INITIAL {
            let est = run(&samples, Config { theta0, d0, ..Config::default() });
            let (max, mean) = table_v(&est, &samples);
            let e = est.last().copied().unwrap_or_default();
            let err = |hat: f64, t: f64| (hat / t - 1.0).abs();
            println!(
                "truck-mismatch seed {seed} from {theta0:?}, {d0}: {:.2} / {:.2} kPa, theta {:.3} {:.3} (truth {:.3} {:.3}), D {:.0} ({:.0})",
                max / 1e3,
                mean / 1e3,
                e.theta_hat[0],
                e.theta_hat[1],
                truth.theta[0],
                truth.theta[1],
                e.d_hat,
                truth.d
            );
            assert!(
                err(e.theta_hat[0], truth.theta[0]) < THETA_GOAL && err(e.theta_hat[1], truth.theta[1]) < THETA_GOAL
            );
            assert!(err(e.d_hat, truth.d) < D_GOAL, "{} against {}", e.d_hat, truth.d);
            assert!(mean < TRUCK_MISMATCH_MEAN_GOAL, "{mean}");
            // No fault and nothing rejected on a run with nothing wrong in its samples.
            assert!(est.iter().all(|x| x.status.is_ok()), "a sample was flagged");
            last.push(e);
        }
        // The estimates forget where they started: both initial conditions end within
        // 0.5 % of each other (measured: theta within 0.03 %, D within 0.2 %, seed 3).
        let (a, b) = (last[0], last[1]);
        assert!((a.theta_hat[0] / b.theta_hat[0] - 1.0).abs() < 5e-3 && (a.d_hat / b.d_hat - 1.0).abs() < 5e-3);
    }
}

#[test]
fn the_default_does_not_use_a_nominal_theta_or_d() {
    // The nominal theta and D at the truth, 30 % low and 30 % high: the same estimates, bit
    // for bit, on `realistic` (whose nominal is its truth) and on a truck.
    for (name, seed) in [("realistic", 1), ("truck", 2)] {
        let (_, samples) = simulate(name, seed, 30.0);
        let runs: Vec<Vec<Estimate<f64>>> =
            [1.0, 0.7, 1.3].into_iter().map(|k| run(&samples, nominal_scaled(k))).collect();
        assert!(runs[1] == runs[0] && runs[2] == runs[0], "{name}: the nominal theta or D changed an estimate");
    }
    // The test can fail: the gradient laws' leakage toward the nominal values does use them.
    let (_, samples) = simulate("realistic", 1, 10.0);
    let leaky = |k: f64| {
        let mut c = Config { adaptation: clutch_observer::Adaptation::Gradient, ..nominal_scaled(k) };
        c.leakage = clutch_observer::Leakage { theta: 0.1, d: 0.1, extra: 0.0 };
        run(&samples, c)
    };
    assert!(leaky(1.0) != leaky(0.7));
}

/// Consistency on the exact model (`clean`: mean-value plant, ideal sensor), with the
/// observer's valve timing that of the plant (mean-value): theta_hat within 1 % of the truth
/// and a Table V mean of at most 1 kPa at 150 s, from both initial conditions and with the
/// nominal theta, D 30 % off. Measured 0.0 % and 0.23 kPa.
const CLEAN_THETA_GOAL: f64 = 0.01;
const CLEAN_MEAN_GOAL: f64 = 1e3;

#[test]
fn on_the_exact_model_the_estimates_converge_to_the_truth() {
    let samples = common::clean();
    for (theta0, d0) in INITIAL {
        for k in [0.7, 1.3] {
            let cfg = Config { theta0, d0, valve_timing: ValveTiming::MeanValue, ..nominal_scaled(k) };
            let est = run(samples, cfg);
            let (_, mean) = table_v(&est, samples);
            let e = est.last().copied().unwrap_or_default();
            println!(
                "clean from {theta0:?}, {d0}, nominal x{k}: {:.3} kPa, theta {:?}, D {:.0}",
                mean / 1e3,
                e.theta_hat,
                e.d_hat
            );
            assert!(
                (e.theta_hat[0] / 4.0 - 1.0).abs() < CLEAN_THETA_GOAL
                    && (e.theta_hat[1] / 5.0 - 1.0).abs() < CLEAN_THETA_GOAL
            );
            assert!(mean < CLEAN_MEAN_GOAL, "{mean}");
        }
    }
}

/// A clutch wearing over an hour (`wear`: theta 20 % up and D 30 % down): theta_hat within
/// 5 % of the moving truth over the last 1800 s and a Table V mean over the last 10 s of at
/// most 6.01 kPa. Measured on seed 1: 0.6 % and 0.65 kPa.
const WEAR_THETA_GOAL: f64 = 0.05;
const WEAR_MEAN_GOAL: f64 = 6.01e3;

#[test]
fn a_wearing_clutch_is_followed_over_an_hour() {
    let sc = Scenario { duration: 3600.0, ..Scenario::parse("wear").unwrap() };
    let start = sc.true_params();
    let drift = sc.drift.unwrap();
    let mut sim = sc.simulate().unwrap();
    let first = sim.next().unwrap();
    let mut obs = Observer::new(Config::default(), sample(&first)).unwrap();
    let (mut worst, mut sum, mut n) = (0.0_f64, 0.0, 0u32);
    for s in sim {
        let e = obs.update(&sample(&s));
        if s.t >= 1800.0 {
            let truth = drift.at(&start, s.t, 3600.0);
            for (hat, t) in e.theta_hat.iter().zip(truth.theta) {
                worst = worst.max((hat / t - 1.0).abs());
            }
        }
        if s.t >= 3590.0 {
            sum += (e.p_hat_a - s.truth.p_a).abs();
            n += 1;
        }
    }
    let mean = sum / f64::from(n);
    println!(
        "wear, seed 1: theta within {:.2} % over the last 1800 s, {:.2} kPa over the last 10 s",
        worst * 100.0,
        mean / 1e3
    );
    assert!(worst < WEAR_THETA_GOAL && mean < WEAR_MEAN_GOAL, "{worst} {mean}");
}

#[test]
fn the_default_beats_the_kalman_filter_peer_and_the_papers_observer_on_realistic() {
    // Seed 1 of `realistic` (seeds 21-36 in docs/accuracy.md: 8.97 against the UKF's 13.90
    // and the paper's 20.83 kPa).
    let samples = common::realistic();
    let (_, default) = table_v(&run(samples, Config::default()), samples);
    let (_, paper) = table_v(&run(samples, Config::paper()), samples);
    let mut ukf = Ukf::new(&Config::default(), UkfConfig::default(), sample(&samples[0])).unwrap();
    let est: Vec<Estimate<f64>> =
        std::iter::once(ukf.estimate()).chain(samples[1..].iter().map(|s| ukf.update(&sample(s)))).collect();
    let (_, peer) = table_v(&est, samples);
    println!(
        "realistic seed 1, Table V mean: default {:.2}, UKF {:.2}, paper {:.2} kPa",
        default / 1e3,
        peer / 1e3,
        paper / 1e3
    );
    assert!(default < peer && default < paper, "{default} {peer} {paper}");
}

/// A nominal Coulomb level 30 % low on the truck whose start-up carried every estimate
/// onto a bound and left it there (`truck` seed 23: from 1.33 s the first strokes' few data
/// took theta_hat, D_hat, F_hat and the exhaust scale past their intervals; held at the
/// bounds, the observer's prediction left the measurement, every sample after was rejected
/// as a jump and nothing adapted again: 47 kPa at 150 s). Over 30 s from both initial
/// conditions: nothing rejected, theta_hat within 5 % and D_hat within 30 % of the truth,
/// and theta_hat within 1 % of its value with the datasheet's F. Measured: theta within
/// 1.7 %, D within 23 %, 0.19 % apart, from both.
#[test]
fn a_start_up_that_crosses_the_bounds_does_not_leave_the_estimates_there() {
    let (sc, samples) = simulate("truck", 23, 30.0);
    let truth = sc.true_params();
    for (theta0, d0) in INITIAL {
        let mut low = Config { theta0, d0, ..Config::default() };
        low.params.f *= 0.7;
        let est = run(&samples, low);
        let reference = run(&samples, Config { theta0, d0, ..Config::default() });
        let (e, r) = (est.last().copied().unwrap_or_default(), reference.last().copied().unwrap_or_default());
        let err = |hat: f64, t: f64| (hat / t - 1.0).abs();
        let theta = err(e.theta_hat[0], truth.theta[0]).max(err(e.theta_hat[1], truth.theta[1]));
        let apart = err(e.theta_hat[0], r.theta_hat[0]).max(err(e.theta_hat[1], r.theta_hat[1]));
        println!(
            "truck seed 23, F 30 % low, from {theta0:?}, {d0}: theta within {:.2} %, D within {:.1} %, {:.2} % from the datasheet's F",
            theta * 100.0,
            err(e.d_hat, truth.d) * 100.0,
            apart * 100.0
        );
        assert!(est.iter().all(|x| x.status.is_ok()), "a sample was rejected");
        assert!(theta < 0.05 && err(e.d_hat, truth.d) < 0.3 && apart < 0.01, "{e:?}");
    }
}
