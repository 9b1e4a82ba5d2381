//! The least-squares adaptation (regression.rs) end to end, in the crate's own tests: on the
//! exact model (the `clean` scenario, mean-value valves, no sensor noise) the default
//! observer finds theta, D and F from a nominal model 30 % off, and an observer whose
//! adaptation is held keeps them. The workspace's tests/adaptation.rs measures the same on
//! every scenario; this one is here so that a fault in the regression fails the crate.

use clutch_model::{Scenario, SimSample};
use clutch_observer::{Adaptation, Config, Estimate, LeastSquares, Observer, Sample, ValveTiming};

fn run(samples: &[SimSample], cfg: Config<f64>) -> Estimate<f64> {
    let at = |s: &SimSample| Sample { position: s.y_meas, duties: s.duties };
    let mut obs = Observer::new(cfg, at(&samples[0])).unwrap();
    let mut last = obs.estimate();
    for s in &samples[1..] {
        last = obs.update(&at(s));
        assert!(!last.status.fault, "fault at t = {}", s.t);
    }
    last
}

/// The default with its nominal theta, D scaled by `k` and started from the paper's first
/// initial condition, its valve timing the exact plant's.
fn config(k: f64) -> Config<f64> {
    let mut c = Config::default();
    c.params.theta = [c.params.theta[0] * k, c.params.theta[1] * k];
    c.params.d *= k;
    Config { theta0: [10.0, 10.0], d0: 50.0, valve_timing: ValveTiming::MeanValue, ..c }
}

#[test]
fn on_the_exact_model_the_least_squares_find_the_truth() {
    let sc = Scenario { duration: 90.0, ..Scenario::clean() };
    let samples: Vec<SimSample> = sc.simulate().unwrap().collect();
    let truth = sc.true_params();
    // Measured over 90 s: theta within 0.03 %, D 0.2 %, F 0.05 %.
    let err = |x: f64, t: f64| (x / t - 1.0).abs();
    let low = run(&samples, config(0.7));
    assert!(err(low.theta_hat[0], truth.theta[0]) < 2e-3 && err(low.theta_hat[1], truth.theta[1]) < 2e-3, "{low:?}");
    assert!(err(low.d_hat, truth.d) < 1e-2, "D {}", low.d_hat);
    assert!(err(low.f_hat, truth.f) < 5e-3, "F {}", low.f_hat);
    // The nominal theta and D do not enter the least squares: the same estimates to the bit.
    let high = run(&samples, config(1.3));
    assert_eq!((low.theta_hat, low.d_hat, low.f_hat), (high.theta_hat, high.d_hat, high.f_hat));
    // With the Coulomb level not estimated its term, at the nominal (here the true) level,
    // moves to the target: theta and D as before, F where it is.
    let ls = LeastSquares { coulomb: false, ..LeastSquares::default() };
    let fixed = run(&samples, Config { adaptation: Adaptation::LeastSquares(ls), ..config(0.7) });
    assert!(
        err(fixed.theta_hat[0], truth.theta[0]) < 2e-3 && err(fixed.theta_hat[1], truth.theta[1]) < 2e-3,
        "{fixed:?}"
    );
    assert!(err(fixed.d_hat, truth.d) < 1e-2, "D {}", fixed.d_hat);
    assert_eq!(fixed.f_hat, truth.f);
}
