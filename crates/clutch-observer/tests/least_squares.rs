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

/// The default with its nominal theta, D scaled by `k` and its nominal F (where F_hat starts,
/// and the K_z / F of the regression's friction state) by `k_f`, started from the paper's
/// first initial condition, its valve timing the exact plant's.
fn config(k: f64, k_f: f64) -> Config<f64> {
    let mut c = Config::default();
    c.params.theta = [c.params.theta[0] * k, c.params.theta[1] * k];
    c.params.d *= k;
    c.params.f *= k_f;
    Config { theta0: [10.0, 10.0], d0: 50.0, valve_timing: ValveTiming::MeanValue, ..c }
}

#[test]
fn on_the_exact_model_the_least_squares_find_the_truth() {
    let sc = Scenario { duration: 90.0, ..Scenario::clean() };
    let samples: Vec<SimSample> = sc.simulate().unwrap().collect();
    let truth = sc.true_params();
    // Every nominal 30 % off the truth, both ways. Measured over 90 s: theta within 0.12 %,
    // D 1.6 %, F 0.8 %, the exhaust scale 0.1 % (the nominal K_z / F shapes the regression's
    // friction state; with the exhaust not estimated F came within 0.17 %).
    let err = |x: f64, t: f64| (x / t - 1.0).abs();
    for k in [0.7, 1.3] {
        let e = run(&samples, config(k, k));
        println!(
            "nominal x{k}: theta {:?}, D {:.1}, F {:.2}, exhaust scale {:.4}",
            e.theta_hat, e.d_hat, e.f_hat, e.c_scale[1]
        );
        assert!(err(e.theta_hat[0], truth.theta[0]) < 2e-3 && err(e.theta_hat[1], truth.theta[1]) < 2e-3, "{e:?}");
        assert!(err(e.d_hat, truth.d) < 3e-2, "D {}", e.d_hat);
        assert!(err(e.f_hat, truth.f) < 1.5e-2, "F {}", e.f_hat);
        assert!((e.c_scale[1] - 1.0).abs() < 3e-3 && e.c_scale[0] == 1.0, "{:?}", e.c_scale);
    }
    // The nominal theta and D do not enter the least squares: the same estimates to the bit.
    let (low, high) = (run(&samples, config(0.7, 0.7)), run(&samples, config(1.3, 0.7)));
    assert_eq!((low.theta_hat, low.d_hat, low.f_hat), (high.theta_hat, high.d_hat, high.f_hat));
    // With the Coulomb level not estimated its term, at the nominal level, moves to the
    // target. The nominal F is the truth here on purpose: this checks that path exactly (a
    // wrong F would pass its error on to theta and D), it scores nothing.
    let ls = LeastSquares { coulomb: false, exhaust_prior: 0.0, ..LeastSquares::default() };
    let fixed = run(&samples, Config { adaptation: Adaptation::LeastSquares(ls), ..config(0.7, 1.0) });
    assert!(
        err(fixed.theta_hat[0], truth.theta[0]) < 2e-3 && err(fixed.theta_hat[1], truth.theta[1]) < 2e-3,
        "{fixed:?}"
    );
    assert!(err(fixed.d_hat, truth.d) < 1e-2, "D {}", fixed.d_hat);
    assert_eq!(fixed.f_hat, truth.f);
}
