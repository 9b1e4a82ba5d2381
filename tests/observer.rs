//! The observer on simulated runs, against docs/design.md §5 and §10: consistency of the
//! discretisation, convergence, the realistic scenario (Table V), f32 against f64, bad
//! input, dropouts and spikes, a one-hour run. The right-hand side and the scheme against
//! hand computations: crates/clutch-observer/tests/hand_computed.rs.

mod common;

use clutch_model::{Duties, Params, Scenario, SimSample};
use clutch_observer::{
    Config, ConfigError, Discretisation, DutyCheck, Gains, Gating, Observer, Order, PositionCheck, Sample, ValveTiming,
};
use common::{clean, realistic, run, sample, sample32, table_v};

// ------------------------------------------------------------ consistency and convergence

/// Drift of (theta_hat, D_hat) from the truth over 150 s of the clean recording, started
/// at the truth: (max relative theta error, max relative D error).
fn drift_of(base: Config<f64>, disc: Discretisation) -> (f64, f64) {
    let cfg = Config { theta0: [4.0, 5.0], d0: 2000.0, discretisation: disc, ..base };
    let est = run(clean(), cfg);
    let th = est
        .iter()
        .map(|e| ((e.theta_hat[0] - 4.0) / 4.0).abs().max(((e.theta_hat[1] - 5.0) / 5.0).abs()))
        .fold(0.0, f64::max);
    let d = est.iter().map(|e| ((e.d_hat - 2000.0) / 2000.0).abs()).fold(0.0, f64::max);
    (th, d)
}

/// The drift of the paper's observer.
fn drift(disc: Discretisation) -> (f64, f64) {
    drift_of(Config::paper(), disc)
}

/// The default observer on a plant whose valves follow the mean-value model (`clean`):
/// the same observer with the valve timing of that plant. The pulsed timing of the default
/// is the truck's; on `clean` it is a model error of its own (mean 1.87 kPa against 0.23
/// with the matching timing, docs/accuracy.md).
fn default_mean_value() -> Config<f64> {
    Config { valve_timing: ValveTiming::MeanValue, ..Config::default() }
}

/// Drift bounds of the default observer (mean-value timing) started at the truth on the
/// clean recording (theta rel, D rel). The least squares do not stay at a start value (its
/// prior is wide): this bounds how far from the truth its estimates wander once the data
/// speak. Measured 0.26 % / 5.4 % (the paper's observer: 1.7 % / 5.8 %); bound at the 2 % / 10 %
/// of docs/design.md §10 for the paper's scheme.
const DEFAULT_DRIFT_BOUNDS: (f64, f64) = (0.02, 0.10);

#[test]
fn the_default_observer_started_at_the_truth_stays_there() {
    let (th, d) = drift_of(default_mean_value(), Discretisation::default());
    let (th_p, d_p) = drift(Discretisation::default());
    println!("max drift over 150 s from the truth: default {th:.4} / {d:.4}, paper {th_p:.4} / {d_p:.4}");
    assert!(th < DEFAULT_DRIFT_BOUNDS.0 && d < DEFAULT_DRIFT_BOUNDS.1, "{th} {d}");
}

#[test]
fn consistency_default_scheme_stays_at_the_truth_and_paper_impulse_drifts() {
    let (th, d) = drift(Discretisation::default());
    let (th_imp, d_imp) = drift(Discretisation::PaperImpulse { substeps: 10 });
    let (th_20, d_20) = drift(Discretisation::Interval { substeps: 20 });
    let (th_40, d_40) = drift(Discretisation::Interval { substeps: 40 });
    println!("max drift over 150 s from the truth (theta rel, D rel):");
    println!("  Interval N=10 (default): {th:.4} {d:.4}");
    println!("  Interval N=20:           {th_20:.4} {d_20:.4}");
    println!("  Interval N=40:           {th_40:.4} {d_40:.4}");
    println!("  PaperImpulse N=10:       {th_imp:.4} {d_imp:.4}");
    // docs/design.md §10: within 2 % / 10 % with the default scheme ...
    assert!(th < 0.02 && d < 0.10, "{th} {d}");
    // ... and the literal Appendix B reading drifts at least three times as much in D.
    assert!(d_imp > 3.0 * d, "{d_imp} vs {d}");
    // The remainder is the first-order error of the Euler sub-steps: it shrinks with N.
    assert!(d_20 < 0.7 * d && d_40 < 0.7 * d_20, "{d} {d_20} {d_40}");
}

/// Table V bounds on the clean scenario (max, mean), Pa, per initial condition. Measured
/// 4.2 / 1.3 kPa from (10, 10), D0 = 50 and 12.5 / 4.3 kPa from (1, 1), D0 = 5000.
const CLEAN_P_A_BOUNDS: [(f64, f64); 2] = [(8e3, 2.5e3), (20e3, 6e3)];

#[test]
fn converges_from_both_paper_initial_conditions() {
    for ((theta0, d0), bound) in
        [(([10.0, 10.0], 50.0), CLEAN_P_A_BOUNDS[0]), (([1.0, 1.0], 5000.0), CLEAN_P_A_BOUNDS[1])]
    {
        let mut paper = (0.0, 0.0);
        for (name, base) in [("paper", Config::paper()), ("default", default_mean_value())] {
            let est = run(clean(), Config { theta0, d0, ..base });
            let last = est.last().unwrap();
            let (max, mean) = table_v(&est, clean());
            println!(
                "clean, {name}, from theta0 = {theta0:?}, D0 = {d0}: theta_hat = ({:.3}, {:.3}), D_hat = {:.0}, |p_A error| max {:.2} kPa, mean {:.2} kPa",
                last.theta_hat[0], last.theta_hat[1], last.d_hat, max / 1e3, mean / 1e3
            );
            assert!(((last.theta_hat[0] - 4.0) / 4.0).abs() < 0.10 && ((last.theta_hat[1] - 5.0) / 5.0).abs() < 0.10);
            // D_hat: the default's within 2 % of the truth (measured 0.15 % from both starts);
            // the paper's laws move it slowly, measured 39 % of the way from D0 = 50 and 12.5 %
            // from 5000 in 150 s: at least 25 % and 6 % of the way, never past the truth by
            // more than a tenth of the distance.
            let way = (d0 - last.d_hat) / (d0 - 2000.0);
            let least = match (name, d0 < 2000.0) {
                ("paper", true) => 0.25,
                ("paper", false) => 0.06,
                _ => 0.98,
            };
            assert!((least..=1.1).contains(&way), "{name}: D_hat {} moved {way:.3} of the way from {d0}", last.d_hat);
            if name == "default" {
                assert!((last.d_hat / 2000.0 - 1.0).abs() < 0.02, "D_hat {}", last.d_hat);
            }
            assert!(max < bound.0 && mean < bound.1, "{max} {mean}");
            if name == "paper" {
                paper = (max, mean);
            } else {
                // The default never does worse than the paper's observer on the clean scenario.
                assert!(max <= paper.0 && mean <= paper.1, "default {max} {mean} against the paper's {paper:?}");
            }
        }
    }
}

/// The paper's observer on the realistic scenario (seed 1), bounds on the mean |p_A error|
/// over 140-150 s, Pa: (full, reduced) from each initial condition. Measured (with the
/// valve truth that follows (12)-(13) and the tracking controller) 19.0 / 30.0 kPa from
/// (10, 10), 50 and 34.7 / 34.5 kPa from (1, 1), 5000; the bounds leave about 25 %.
const PAPER_REALISTIC_MEAN_BOUNDS: [(f64, f64); 2] = [(25e3, 38e3), (44e3, 44e3)];

#[test]
fn realistic_scenario_table_v_of_the_paper_configuration() {
    println!(
        "Table V, realistic scenario (PWM plant, noise, vibration, quantisation), 140-150 s, paper's configuration:"
    );
    println!("  paper: full 45.01 / 6.01 kPa, reduced 75.86 / 8.44 kPa (max / mean)");
    for ((theta0, d0), bounds) in
        [([10.0, 10.0], 50.0), ([1.0, 1.0], 5000.0)].into_iter().zip(PAPER_REALISTIC_MEAN_BOUNDS)
    {
        let mut means = [0.0; 2];
        for (i, order) in [Order::Full, Order::Reduced].into_iter().enumerate() {
            let est = run(realistic(), Config { theta0, d0, order, ..Config::paper() });
            let (max, mean) = table_v(&est, realistic());
            let last = est.last().unwrap();
            println!(
                "  {order:?} from {theta0:?}, {d0}: {:.2} / {:.2} kPa, theta_hat = ({:.2}, {:.2}), D_hat = {:.0}",
                max / 1e3,
                mean / 1e3,
                last.theta_hat[0],
                last.theta_hat[1],
                last.d_hat
            );
            // No sample left the observer non-finite (a fault rolls the state back, so the
            // estimates themselves are finite whatever happens).
            assert!(est.iter().all(|e| !e.status.fault));
            means[i] = mean;
        }
        assert!(means[0] < bounds.0 && means[1] < bounds.1, "{means:?}");
        // From the paper's first initial condition the full order beats the reduced one, as
        // in the paper; from the second it does not on this plant (docs/accuracy.md).
        if theta0 == [10.0, 10.0] {
            assert!(means[0] < means[1], "full {} reduced {}", means[0], means[1]);
        }
    }
}

/// The default observer on the realistic scenario, seeds 1 and 2, from both of the paper's
/// initial conditions: the paper's Table V maximum (45.01 kPa over 140-150 s) and a mean
/// bound at the 16-seed measurement (8.97 +- 0.11 kPa, README) plus about 10 %; both
/// initial conditions end at the same estimates (the least squares forget their start);
/// the estimates at 150 s: theta_hat within 10 %, D_hat within 15 % of the truth (measured
/// 5.4 % and 0.9 %: the supply conductance's mismatch of `realistic` goes into theta, see
/// docs/accuracy.md). The paper's observer on the same run is worse (measured 19-21 kPa).
/// The paper's own mean of 6.01 kPa is not reached (issue notes: the conductance mismatch).
const GOAL_MAX: f64 = 45.01e3;
const REALISTIC_MEAN_BOUND: f64 = 10.0e3;

#[test]
fn the_default_observer_on_the_realistic_scenario_beats_the_papers_from_both_starts() {
    for seed in [1, 2] {
        let samples = common::realistic_seed(seed);
        let paper = table_v(&run(&samples, Config::paper()), &samples).1;
        let mut ends = Vec::new();
        for (theta0, d0) in [([10.0, 10.0], 50.0), ([1.0, 1.0], 5000.0)] {
            let est = run(&samples, Config { theta0, d0, ..Config::default() });
            let (max, mean) = table_v(&est, &samples);
            let last = est.last().unwrap();
            println!(
                "default, seed {seed}, from {theta0:?}, {d0}: {:.2} / {:.2} kPa (paper {:.2}), theta_hat = ({:.3}, {:.3}), D_hat = {:.0}, F_hat = {:.0}",
                max / 1e3, mean / 1e3, paper / 1e3, last.theta_hat[0], last.theta_hat[1], last.d_hat, last.f_hat
            );
            assert!(max <= GOAL_MAX && mean <= REALISTIC_MEAN_BOUND, "seed {seed} {theta0:?}: {max} {mean}");
            assert!(mean < paper, "seed {seed}: default {mean}, paper {paper}");
            assert!(((last.theta_hat[0] - 4.0) / 4.0).abs() < 0.10 && ((last.theta_hat[1] - 5.0) / 5.0).abs() < 0.10);
            assert!(((last.d_hat - 2000.0) / 2000.0).abs() < 0.15, "{}", last.d_hat);
            ends.push((last.theta_hat, last.d_hat));
        }
        let ((a, da), (b, db)) = (ends[0], ends[1]);
        assert!((a[0] - b[0]).abs() < 0.01 * a[0] && (a[1] - b[1]).abs() < 0.01 * a[1] && (da - db).abs() < 0.01 * da);
    }
}

/// The marks of the adaptation on the noise-free plants with mean-value valves, from the
/// paper's first initial condition (these scenarios have no random draw: one seed is all
/// of them), the default with the valve timing of that plant:
/// - exact model (`clean`): no worse than the paper's observer (1.46 kPa), and close to the
///   true `theta` and `D` held fixed;
/// - sensor on (`clean+sensor`): mean at most 3 kPa;
/// - calibration mismatch (`clean+mismatch`): position-only data put the conductance error
///   into `theta` and `D`, so adapting does not reach the true parameters held fixed;
///   bounded at the measurement plus about 20 %, and better than the paper's observer.
#[test]
fn the_default_adapts_on_the_noise_free_plants() {
    let mean_of = |samples: &[SimSample], cfg: Config<f64>| table_v(&run(samples, cfg), samples).1;
    let simulated = |spec: &str| -> Vec<SimSample> { Scenario::parse(spec).unwrap().simulate().unwrap().collect() };
    let (mismatch, with_sensor) = (simulated("clean+mismatch"), simulated("clean+sensor"));
    let fixed = Config { theta0: [4.0, 5.0], d0: 2000.0, gating: Gating::Never, ..default_mean_value() };
    let adapting = mean_of(&mismatch, default_mean_value());
    let held = mean_of(&mismatch, fixed);
    let mismatch_paper = mean_of(&mismatch, Config::paper());
    let sensor = mean_of(&with_sensor, default_mean_value());
    let (clean_default, clean_held, clean_paper) =
        (mean_of(clean(), default_mean_value()), mean_of(clean(), fixed), mean_of(clean(), Config::paper()));
    println!(
        "mean kPa: clean+mismatch adapting {:.2}, true theta and D fixed {:.2}, paper {:.2}; clean+sensor {:.2}; clean default {:.2}, held {:.2}, paper {:.2}",
        adapting / 1e3, held / 1e3, mismatch_paper / 1e3, sensor / 1e3, clean_default / 1e3, clean_held / 1e3, clean_paper / 1e3
    );
    assert!(
        clean_default <= clean_paper && clean_default <= 2.0 * clean_held + 100.0,
        "{clean_default} {clean_held} {clean_paper}"
    );
    assert!(sensor <= 3e3, "{sensor}");
    assert!(adapting <= MISMATCH_MEAN_BOUND && adapting < mismatch_paper, "{adapting} {mismatch_paper}");
}

/// Bound on the default's mean on `clean+mismatch`, Pa: measured 10.18 kPa (true theta and
/// D held fixed 6.28, the paper's observer 14.45; 12.35 before the exhaust was estimated).
const MISMATCH_MEAN_BOUND: f64 = 12.0e3;

// ------------------------------------------------------------ f32 against f64

/// f32 against f64 on the 150 s scenarios: 0.1 kPa in p_hat_A, 1e-4 relative in theta_hat
/// for the paper's gradient laws (measured about 0.15 Pa and 4e-7; plain f32 sums gave 52 Pa
/// and 7e-4). The default's least squares solve a 5x5 system each sample whose conditioning
/// follows the excitation: their bound on theta_hat is looser (see the measurement below).
const F32_P_A_BOUND: f64 = 100.0;
const F32_THETA_BOUND: f64 = 1e-4;
/// The default's bounds over the whole run, Pa and absolute in theta: measured 3398 Pa and
/// 0.14 (reduced order, `clean`, at 2.16 s and 1.83 s). The least squares solve a 5x5
/// system each sample whose conditioning follows the excitation: in the first strokes,
/// which carry little information, f32 rounding moves the unconstrained solution most (on
/// `clean` it carries theta_1 below its bound for 0.35 s and through 0.8 on its way back to
/// 4, where the two differ by 0.13), and the reduced order's p_hat_A follows theta_hat
/// through the force balance; the full order's y_hat does not pass it on (24 Pa). A
/// relative measure of theta means nothing where theta_1 passes near zero.
const F32_P_A_BOUND_LEAST_SQUARES: f64 = 5e3;
const F32_THETA_ABS_BOUND_LEAST_SQUARES: f64 = 0.25;
/// The default's bounds after the start-up, Pa and relative: measured 648 Pa (reduced
/// order, `realistic`) and 1.0e-3 (reduced order, `clean`). Once the data outweigh the
/// prior the two agree.
const F32_P_A_BOUND_SETTLED: f64 = 1.5e3;
const F32_THETA_BOUND_SETTLED: f64 = 3e-3;
/// When the start-up is over, s.
const F32_SETTLED_AFTER: f64 = 5.0;

#[test]
fn f32_observer_tracks_f64() {
    let mut failed = Vec::new();
    for (name, samples) in [("clean", clean()), ("realistic", realistic())] {
        for (order, base) in [
            (Order::Full, Config::paper()),
            (Order::Reduced, Config::paper()),
            (Order::Full, Config::default()),
            (Order::Reduced, Config::default()),
        ] {
            let cfg = Config { order, ..base };
            let mut a = Observer::new(cfg, sample(&samples[0])).unwrap();
            let mut b = Observer::new(cfg.cast::<f32>(), sample32(&samples[0])).unwrap();
            let which = if base == Config::paper() { "paper" } else { "default" };
            let (mut dp, mut dth, mut dth_abs) = (0.0f64, 0.0f64, 0.0f64);
            let (mut dp_settled, mut dth_settled) = (0.0f64, 0.0f64);
            for s in &samples[1..] {
                let (x, y) = (a.update(&sample(s)), b.update(&sample32(s)));
                let p = (x.p_hat_a - f64::from(y.p_hat_a)).abs();
                dp = dp.max(p);
                for i in 0..2 {
                    let d = (x.theta_hat[i] - f64::from(y.theta_hat[i])).abs();
                    dth_abs = dth_abs.max(d);
                    dth = dth.max(d / x.theta_hat[i]);
                    if s.t > F32_SETTLED_AFTER {
                        dth_settled = dth_settled.max(d / x.theta_hat[i]);
                    }
                }
                if s.t > F32_SETTLED_AFTER {
                    dp_settled = dp_settled.max(p);
                }
                assert_eq!(x.adapting, y.adapting, "gating decision differs at t = {}", s.t);
                assert_eq!(x.status, y.status, "sample decided differently at t = {}", s.t);
            }
            println!(
                "f32 vs f64, {name}, {which}, {order:?}: max |dp_hat_A| = {dp:.3} Pa, max |dtheta_hat| = {dth_abs:.2e} \
                 ({dth:.2e} relative); after {F32_SETTLED_AFTER} s {dp_settled:.3} Pa, {dth_settled:.2e} relative"
            );
            let ok = if which == "paper" {
                dp < F32_P_A_BOUND && dth < F32_THETA_BOUND
            } else {
                dp < F32_P_A_BOUND_LEAST_SQUARES
                    && dth_abs < F32_THETA_ABS_BOUND_LEAST_SQUARES
                    && dp_settled < F32_P_A_BOUND_SETTLED
                    && dth_settled < F32_THETA_BOUND_SETTLED
            };
            if !ok {
                failed.push(format!("{name} {which} {order:?}: {dp} Pa {dth_abs} {dp_settled} Pa {dth_settled}"));
            }
        }
    }
    assert!(failed.is_empty(), "{failed:?}");
}

// ------------------------------------------------------------ bad input, dropouts, spikes

#[test]
fn bad_duties_are_clamped_or_closed_and_reported() {
    let mut obs = Observer::new(Config::default(), Sample { position: 1e-3, duties: Duties::CLOSED }).unwrap();
    let e = obs.update(&Sample { position: 1e-3, duties: Duties { supp: 1.7, ex: -0.2 } });
    assert_eq!(e.status.duties, DutyCheck::Clamped);
    assert_eq!(e.status.label(), "duty_clamped");
    let e = obs.update(&Sample { position: 1e-3, duties: Duties { supp: f64::NAN, ex: 0.0 } });
    assert_eq!(e.status.duties, DutyCheck::NonFinite);
    // A NaN supply duty is a closed valve: the same as an explicit 0.
    let mut a = Observer::new(Config::default(), Sample { position: 1e-3, duties: Duties::CLOSED }).unwrap();
    let mut b = a;
    let ea = a.update(&Sample { position: 1e-3, duties: Duties { supp: f64::INFINITY, ex: 0.3 } });
    let eb = b.update(&Sample { position: 1e-3, duties: Duties { supp: 0.0, ex: 0.3 } });
    assert_eq!(ea.p_hat_a, eb.p_hat_a);
}

#[test]
fn bad_positions_are_rejected_and_flagged() {
    let cfg = Config::default();
    let mut obs = Observer::new(cfg, Sample { position: 2e-3, duties: Duties::CLOSED }).unwrap();
    for (y, check) in [
        (f64::NAN, PositionCheck::NonFinite),
        (0.5, PositionCheck::OutOfRange),
        (-0.01, PositionCheck::OutOfRange),
        (7e-3, PositionCheck::Jump),
    ] {
        let e = obs.update(&Sample { position: y, duties: Duties::CLOSED });
        assert_eq!(e.status.position, check, "{y}");
        assert!(e.status.rejected() && !e.adapting && e.is_finite());
    }
    assert_eq!(obs.estimate().status.misses, 4);
    let e = obs.update(&Sample { position: 2e-3, duties: Duties::CLOSED });
    assert!(e.status.is_ok() && e.status.misses == 0);
    // The first sample must be usable.
    assert!(matches!(
        Observer::new(cfg, Sample { position: f64::NAN, duties: Duties::CLOSED }),
        Err(ConfigError::FirstSample { .. })
    ));
}

/// Run the realistic recording with a corruption applied to samples [at, at + len); return
/// the estimates of the clean and the corrupted run.
fn corrupted(
    cfg: Config<f64>,
    at: usize,
    len: usize,
    f: impl Fn(f64) -> f64,
) -> (Vec<clutch_observer::Estimate<f64>>, Vec<clutch_observer::Estimate<f64>>) {
    let samples = &realistic()[..60_000];
    let reference = run(samples, cfg);
    let mut obs = Observer::new(cfg, sample(&samples[0])).unwrap();
    let mut out = vec![obs.estimate()];
    for (k, s) in samples.iter().enumerate().skip(1) {
        let mut x = sample(s);
        if (at..at + len).contains(&k) {
            x.position = f(x.position);
        }
        out.push(obs.update(&x));
    }
    (reference, out)
}

/// Samples after the corruption until `bad(k)` is false for good (within 30 s).
fn recovery(end: usize, len: usize, bad: impl Fn(usize) -> bool) -> usize {
    let horizon = (end + 30_000).min(len);
    (end..horizon).rev().find(|&k| bad(k)).map_or(0, |k| k + 1 - end)
}

/// Recovery bounds after a dropout of 20 ms or more in the fast opening ramp, ms: (the
/// states, p_hat_A within 5 kPa), for the paper's observer and the default.
///
/// A dropout there misses the adaptation of that ramp, and the friction state predicted
/// without a measurement differs from the measured one. The paper's observer (Gamma x30
/// in 3-6 mm) is back within 61 ms and never leaves the 5 kPa band (measured). The
/// default runs without that schedule (docs/accuracy.md: the schedule costs accuracy on
/// the realistic scenario): theta_hat comes out of the ramp about 5 % apart from the
/// undisturbed run (12.5 kPa of p_hat_A at the next ramp) and makes it up over the next
/// periods at the slower unscheduled rate: measured 10.0 s (states) and 10.9 s (5 kPa).
/// Bounds about 30 % above the measurements; 0.2 s where the measurement is 0.
const DROPOUT_RECOVERY_BOUNDS: [(&str, usize, usize); 2] = [("paper", 200, 200), ("default", 13_000, 14_000)];

/// Short dropouts (1-5 samples), any dropout in the slip and the spikes: back within this
/// many ms (measured up to 13 ms: the slip dropouts of the paper's observer).
const SHORT_RECOVERY_BOUND: usize = 20;

#[test]
fn dropouts_and_spikes_are_flagged_and_the_estimate_recovers() {
    // Dropouts of 1-100 samples in the fast opening ramp of period 8 (t = 20.32 s) and in
    // the slow slip (t = 21.6 s); 5 mm spikes of 1 and 3 samples at t = 21 s. Recovery is
    // measured against the undisturbed run: the states (|dv_hat| < 5 mm/s and
    // |dp_hat_A| < 15 kPa) and everything (|dp_hat_A| < 5 kPa).
    for (which, states_bound, all_bound) in DROPOUT_RECOVERY_BOUNDS {
        let cfg = if which == "paper" { Config::paper() } else { Config::default() };
        let (mut worst_states, mut worst_all) = (0, 0);
        let mut cases: Vec<(usize, usize, bool)> = Vec::new();
        for start in [20_320usize, 21_600] {
            for len in [1usize, 5, 20, 50, 100] {
                cases.push((start, len, false));
            }
        }
        cases.push((21_000, 1, true));
        cases.push((21_000, 3, true));
        for (start, len, spike) in cases {
            let (reference, out) =
                if spike { corrupted(cfg, start, len, |y| y + 5e-3) } else { corrupted(cfg, start, len, |_| f64::NAN) };
            let end = start + len;
            let expect = if spike { PositionCheck::Jump } else { PositionCheck::NonFinite };
            assert!(out[start..end].iter().all(|e| e.status.position == expect && !e.adapting));
            assert_eq!(out[end - 1].status.stale, !spike && len >= 20);
            assert!(out.iter().all(|e| !e.status.fault));
            let dp = |k: usize| (out[k].p_hat_a - reference[k].p_hat_a).abs();
            let dv = |k: usize| (out[k].v_hat - reference[k].v_hat).abs();
            // The states differ at a sample, and the next two: a stop's release one sample
            // apart (docs/design.md §5.10) is one sample of difference, not a state that
            // has not recovered.
            let apart = |k: usize| dv(k) > 5e-3 || dp(k) > 15e3;
            let r_states = recovery(end, out.len() - 2, |k| apart(k) && apart(k + 1) && apart(k + 2));
            let r_all = recovery(end, out.len(), |k| dp(k) > 5e3);
            let what = if spike { "5 mm spike" } else { "dropout" };
            println!("{which}: {what} of {len:3} samples at {:.2} s: states back after {r_states} ms, p_hat_A within 5 kPa after {r_all} ms", start as f64 / 1e3);
            if start == 20_320 && len >= 20 {
                worst_states = worst_states.max(r_states);
                worst_all = worst_all.max(r_all);
            } else {
                assert!(
                    r_states <= SHORT_RECOVERY_BOUND && r_all <= SHORT_RECOVERY_BOUND,
                    "{which} {what} {len} at {start}: {r_states} {r_all}"
                );
            }
        }
        assert!(worst_states < states_bound, "{which}: {worst_states}");
        assert!(worst_all < all_bound, "{which}: {worst_all}");
    }
}

#[test]
fn save_and_restore_continue_identically() {
    let samples = &clean()[..5000];
    let mut obs = Observer::new(Config::default(), sample(&samples[0])).unwrap();
    for s in &samples[1..2500] {
        obs.update(&sample(s));
    }
    let saved = obs.state();
    let tail: Vec<_> = samples[2500..].iter().map(|s| obs.update(&sample(s))).collect();
    let mut other = Observer::new(Config::default(), sample(&samples[0])).unwrap();
    other.restore(saved);
    let again: Vec<_> = samples[2500..].iter().map(|s| other.update(&sample(s))).collect();
    assert_eq!(tail, again);
}

#[test]
fn configuration_errors_name_the_setting() {
    let first = Sample { position: 0.0, duties: Duties::CLOSED };
    let bad = Config { gains: Gains { l_v: -1.0, ..Gains::default() }, ..Config::default() };
    assert!(matches!(Observer::new(bad, first), Err(ConfigError::Gain { field: "l_v", .. })));
    let bad = Config { gains: Gains { gamma: [[0.1, 0.5], [0.5, 0.1]], ..Gains::default() }, ..Config::default() };
    assert!(matches!(Observer::new(bad, first), Err(ConfigError::GammaNotPositiveDefinite { .. })));
    let bad = Config { discretisation: Discretisation::Interval { substeps: 0 }, ..Config::default() };
    assert!(Observer::new(bad, first).is_err());
    let bad = Config { gating: Gating::Travel { window: 65, min_travel: 1e-4 }, ..Config::default() };
    assert!(Observer::new(bad, first).is_err());
    let bad = Config { d0: 1e6, ..Config::default() };
    assert!(matches!(Observer::new(bad, first), Err(ConfigError::InitialOutsideBox { field: "d0", .. })));
    let bad = Config { params: Params { v_a0: 0.0, ..Params::default() }, ..Config::default() };
    let e = Observer::new(bad, first).unwrap_err();
    assert!(e.to_string().contains("v_a0"), "{e}");
}

// ------------------------------------------------------------ one hour

/// How far theta_hat and D_hat of the default may move in the last 30 min of the hour,
/// relative to their value at 30 min (the goal: under 2 %). Measured 0.57 % (theta) and
/// 0.69 % (D) on seed 1.
const HOUR_DRIFT_BOUND: f64 = 0.02;

#[test]
fn one_hour_with_adaptation_stays_bounded() {
    // 3.6 M samples of the realistic scenario, streamed: no buffer of the run. The paper's
    // observer and the default side by side.
    let sc = Scenario { duration: 3600.0, ..Scenario::realistic() };
    let mut sim = sc.simulate().unwrap();
    let first = sim.next().unwrap();
    let mut observers = [Config::paper(), Config::default()].map(|c| Observer::new(c, sample(&first)).unwrap());
    let mut worst_p = [0.0f64; 2];
    let mut th_lo = [[f64::INFINITY; 2]; 2];
    let mut th_hi = [[f64::NEG_INFINITY; 2]; 2];
    // Default: the parameters at 30 min and the largest relative move after.
    let (mut at_half, mut moved_theta, mut moved_d) = (None::<([f64; 2], f64)>, 0.0f64, 0.0f64);
    let mut n = 0u64;
    for s in sim {
        n += 1;
        for (i, obs) in observers.iter_mut().enumerate() {
            let e = obs.update(&sample(&s));
            assert!(!e.status.fault, "fault at {} s: {e:?}", s.t);
            if s.t > 600.0 {
                worst_p[i] = worst_p[i].max((e.p_hat_a - s.truth.p_a).abs());
                for j in 0..2 {
                    th_lo[i][j] = th_lo[i][j].min(e.theta_hat[j]);
                    th_hi[i][j] = th_hi[i][j].max(e.theta_hat[j]);
                }
            }
            if i == 1 && s.t >= 1800.0 {
                let (th0, d0) = *at_half.get_or_insert((e.theta_hat, e.d_hat));
                for (now, then) in e.theta_hat.iter().zip(th0) {
                    moved_theta = moved_theta.max(((now - then) / then).abs());
                }
                moved_d = moved_d.max(((e.d_hat - d0) / d0).abs());
            }
        }
    }
    assert_eq!(n, 3_600_000);
    for (i, name) in ["paper", "default"].into_iter().enumerate() {
        println!(
            "1 h, {name}: after 600 s max |p_A error| {:.1} kPa, theta_hat in [{:.2}, {:.2}] x [{:.2}, {:.2}], final D_hat {:.0}",
            worst_p[i] / 1e3,
            th_lo[i][0],
            th_hi[i][0],
            th_lo[i][1],
            th_hi[i][1],
            observers[i].estimate().d_hat
        );
        // Bounded: pressure error well inside the supply range.
        assert!(worst_p[i] < 150e3);
    }
    // The paper's laws drift under the sensor noise and the mismatch: measured theta_hat_1
    // down to the projection's floor (0.01) and D_hat up to 7447 N s/m by the end of the
    // hour; the projection keeps them bounded. The default (leakage, robust friction) stays
    // inside a decade of the truth, and settled.
    assert!(th_lo[1][0] > 0.4 && th_hi[1][0] < 40.0 && th_lo[1][1] > 0.5 && th_hi[1][1] < 50.0);
    println!(
        "1 h, default: in the last 30 min theta_hat moved {:.2} %, D_hat {:.2} %",
        100.0 * moved_theta,
        100.0 * moved_d
    );
    assert!(moved_theta < HOUR_DRIFT_BOUND && moved_d < HOUR_DRIFT_BOUND, "{moved_theta} {moved_d}");
}

#[test]
fn both_orders_accept_every_duty_and_position_combination_on_a_grid() {
    // Deterministic sweep complementing the proptest in tests/bad_input.rs.
    for order in [Order::Full, Order::Reduced] {
        let mut obs =
            Observer::new(Config { order, ..Config::default() }, Sample { position: 0.0, duties: Duties::CLOSED })
                .unwrap();
        for i in 0..2000 {
            let y = f64::from(i % 100) * 1.5e-4;
            let u = Duties { supp: f64::from(i % 7) / 6.0, ex: f64::from(i % 5) / 4.0 };
            let e = obs.update(&Sample { position: y, duties: u });
            // No fault, and the pressures stay physical: between vacuum and twice the
            // supply pressure whatever the positions jump to.
            assert!(!e.status.fault, "{order:?} sample {i}: {e:?}");
            let p_s = Params::<f64>::default().p_s;
            assert!(e.p_hat_a > 0.0 && e.p_hat_a < 2.0 * p_s && e.p_hat_b > 0.0 && e.p_hat_b < 2.0 * p_s, "{e:?}");
        }
    }
}

#[test]
fn state_round_trips_through_serde() {
    let samples = &realistic()[..3000];
    let mut obs = Observer::new(Config::default(), sample(&samples[0])).unwrap();
    for s in &samples[1..1500] {
        obs.update(&sample(s));
    }
    let json = serde_json::to_string(&obs.state()).unwrap();
    let mut other = Observer::new(Config::default(), sample(&samples[0])).unwrap();
    other.restore(serde_json::from_str(&json).unwrap());
    assert_eq!(other.state(), obs.state());
    for s in &samples[1500..] {
        assert_eq!(obs.update(&sample(s)), other.update(&sample(s)));
    }
    // The configuration too.
    let cfg: Config<f64> = serde_json::from_str(&serde_json::to_string(obs.config()).unwrap()).unwrap();
    assert_eq!(&cfg, obs.config());
}

#[test]
fn travel_gating_is_on_in_slow_motion_and_off_at_standstill_with_noise() {
    // Realistic sensor (noise, quantisation, vibration). Judge the gate against the true
    // motion over its own 60 ms window (difference of the half-window means of the true
    // position): clearly moving slowly (0.1-0.3 mm, i.e. 3-10 mm/s, the slip speeds) must
    // adapt; standing still (under 0.01 mm) must not, whatever the sensor noise does.
    // The travel rule itself (the default's least squares gate by sliding instead).
    let samples = realistic();
    let est = run(samples, Config { gating: Gating::default(), ..Config::default() });
    let y: Vec<f64> = samples.iter().map(|s| s.truth.y).collect();
    let (mut slow, mut slow_on, mut still, mut still_on) = (0u32, 0u32, 0u32, 0u32);
    for k in 60..samples.len() {
        let newer: f64 = y[k - 29..=k].iter().sum::<f64>() / 30.0;
        let older: f64 = y[k - 59..k - 29].iter().sum::<f64>() / 30.0;
        let travel = (newer - older).abs();
        if (0.1e-3..0.3e-3).contains(&travel) {
            slow += 1;
            slow_on += u32::from(est[k].adapting);
        } else if travel < 0.01e-3 {
            still += 1;
            still_on += u32::from(est[k].adapting);
        }
    }
    let (on_slow, on_still) = (f64::from(slow_on) / f64::from(slow), f64::from(still_on) / f64::from(still));
    println!(
        "travel gating: on {:.2} % of {slow} slowly moving samples, {:.3} % of {still} standing ones",
        100.0 * on_slow,
        100.0 * on_still
    );
    // Enough of both for the fractions to mean something: measured 8941 and 68 278 samples
    // with the tracking controller of docs/design.md §7.2 (which reaches the slip speeds
    // less often than the old one).
    assert!(slow > 7_000 && still > 40_000);
    assert!(on_slow > 0.99, "{on_slow}");
    assert!(on_still < 0.005, "{on_still}");
}
