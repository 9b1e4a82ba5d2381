//! Tracking quality of the stand-in truck's controller per segment of the reference
//! (docs/design.md §7.8, issue 11), and the segment classification of simulated
//! runs with a jittered reference.

use clutch_model::{ControllerGains, Phase, Scenario, Tracking, TrackingMetrics};

/// Metrics of one run of `sc`.
fn track(sc: &Scenario) -> TrackingMetrics {
    let mut tr = Tracking::for_scenario(sc).unwrap();
    for s in sc.simulate().unwrap() {
        tr.add_sample(&s);
    }
    tr.metrics()
}

/// `clean` with 5 % reference jitter, so that the seed matters: the default `clean` has
/// neither jitter nor sensor noise in the loop (the controller uses the true state), and
/// every seed gives the same run.
fn jittered_clean(seed: u64) -> Scenario {
    let mut sc = Scenario { seed, ..Scenario::clean() };
    sc.reference.jitter = 0.05;
    sc
}

/// Issue 11's requirements on `clean`: overshoot of the 9 mm step and slip RMS, m.
const REQUIRED_OVERSHOOT: f64 = 0.3e-3;
const REQUIRED_SLIP_RMS: f64 = 0.1e-3;
/// Bounds asserted, from measurement (150 s, seeds 1-8, 5 % jitter; mean +- sd): overshoot
/// 0.015 +- 0.001 mm (at most 0.017 mm), 0 without jitter; slip RMS 0.0154 +- 0.0002 mm,
/// 0.0161 mm without jitter; whole-run RMS 0.037 +- 0.001 mm, 0.0345 mm without jitter.
/// About three times the largest measured value, and well inside the requirements.
const OVERSHOOT_BOUND: f64 = 0.05e-3;
const SLIP_RMS_BOUND: f64 = 0.04e-3;
const RUN_RMS_BOUND: f64 = 0.1e-3;

#[test]
fn clean_tracks_the_9_mm_step_and_the_slip() {
    const _: () = assert!(OVERSHOOT_BOUND < REQUIRED_OVERSHOOT && SLIP_RMS_BOUND < REQUIRED_SLIP_RMS);
    let runs: Vec<(String, Scenario)> = std::iter::once(("clean".to_string(), Scenario::clean()))
        .chain((1..=3).map(|seed| (format!("clean, jitter 0.05, seed {seed}"), jittered_clean(seed))))
        .collect();
    for (name, sc) in runs {
        let m = track(&sc);
        println!(
            "{name}: overshoot {:.4} mm ({} steps), slip RMS {:.4} mm, run RMS {:.4} mm",
            m.step.max_overshoot * 1e3,
            m.step.steps,
            m.slip.rms * 1e3,
            m.all.rms * 1e3
        );
        // 60 periods, one step each.
        assert_eq!(m.step.steps, 60, "{name}");
        assert!(m.step.max_overshoot <= OVERSHOOT_BOUND, "{name}: overshoot {}", m.step.max_overshoot);
        assert!(m.slip.rms <= SLIP_RMS_BOUND, "{name}: slip RMS {}", m.slip.rms);
        assert!(m.all.rms <= RUN_RMS_BOUND, "{name}: RMS {}", m.all.rms);
    }
}

/// Overshoot of the controller tracking the raw reference (no averaging window), m:
/// measured 0.29 mm over the first five periods (0.40 mm over 150 s, 0.43-0.48 mm with
/// jitter) with the default gains. The metric must see it: asserted above four times
/// [`OVERSHOOT_BOUND`].
const RAW_REFERENCE_OVERSHOOT: f64 = 0.2e-3;

#[test]
fn the_overshoot_metric_sees_an_overshooting_controller() {
    let sc = Scenario {
        duration: 12.5,
        controller: ControllerGains { smoothing: 0.0, ..ControllerGains::default() },
        ..Scenario::clean()
    };
    let m = track(&sc);
    println!("raw reference: overshoot {:.3} mm", m.step.max_overshoot * 1e3);
    assert!(m.step.max_overshoot > RAW_REFERENCE_OVERSHOOT, "{}", m.step.max_overshoot);
    assert!(m.step.max_overshoot > m.step.mean_overshoot && m.step.mean_overshoot > 0.0);
}

/// Bounds on `realistic` (PWM truth, conductance and friction mismatch), m, from
/// measurement over 150 s, seeds 1-8 with 5 % jitter, with the controller's adaptive
/// feedforward (mean +- sd): overshoot 0.087 +- 0.001 mm (the corrections learnt while the
/// 9 mm step arrives; 0 without the feedforward), slip RMS 0.0203 +- 0.0005 mm (0.0396
/// without), ramp-up RMS 0.123 +- 0.001 mm (0.167 without: the friction mismatch of
/// 30 N / kp, now learnt), run RMS 0.065 +- 0.001 mm (0.070 without). Margins of about 1.5
/// to 3; the overshoot bound stays inside issue 11's 0.3 mm.
const REALISTIC_OVERSHOOT_BOUND: f64 = 0.15e-3;
const REALISTIC_SLIP_RMS_BOUND: f64 = 0.04e-3;
const REALISTIC_RAMP_UP_RMS_BOUND: f64 = 0.2e-3;
const REALISTIC_RUN_RMS_BOUND: f64 = 0.1e-3;

#[test]
fn realistic_tracking_stays_within_its_measured_bounds() {
    for seed in [1, 2] {
        let mut sc = Scenario { seed, ..Scenario::realistic() };
        sc.reference.jitter = 0.05;
        let m = track(&sc);
        for p in Phase::ALL {
            let s = m.segment(p);
            println!(
                "realistic seed {seed} {:>9}: RMS {:.4} mm, max {:.4} mm",
                p.label(),
                s.rms * 1e3,
                s.max_abs * 1e3
            );
        }
        println!(
            "realistic seed {seed}: overshoot {:.4} mm, run RMS {:.4} mm",
            m.step.max_overshoot * 1e3,
            m.all.rms * 1e3
        );
        assert!(m.step.max_overshoot <= REALISTIC_OVERSHOOT_BOUND, "{}", m.step.max_overshoot);
        assert!(m.slip.rms <= REALISTIC_SLIP_RMS_BOUND, "{}", m.slip.rms);
        assert!(m.ramp_up.rms <= REALISTIC_RAMP_UP_RMS_BOUND, "{}", m.ramp_up.rms);
        assert!(m.all.rms <= REALISTIC_RUN_RMS_BOUND, "{}", m.all.rms);
    }
}

#[test]
fn samples_of_a_jittered_run_are_classified_by_their_own_period() {
    // Count the 1 ms samples of each phase in each period of a jittered run: each count is
    // the jittered duration of that piece in ms (+-1 for the boundary samples), and the
    // jittered durations differ from the nominal ones, so a classification by the nominal
    // times would fail.
    let sc = Scenario { duration: 10.0, ..jittered_clean(4) };
    let reference = *sc.simulate().unwrap().reference();
    let tr = Tracking::new(reference);
    let mut counts = [[0u32; 6]; 4];
    for s in sc.simulate().unwrap().skip(1) {
        let seg = reference.segment(s.t);
        let i = Phase::ALL.iter().position(|&p| p == tr.phase(s.t)).unwrap();
        // The engaged stretch of each period is two pieces: count the first one only.
        if seg.phase != Phase::Engaged || seg.start - 2.5 * seg.period as f64 <= 1e-9 {
            counts[seg.period.min(3) as usize][i] += 1;
        }
        assert_eq!(seg.phase, tr.phase(s.t));
    }
    let nominal_ms = [300.0, 150.0, 800.0, 100.0, 800.0, 100.0];
    let mut differs = 0;
    for (j, c) in counts.iter().enumerate().take(3) {
        let base = 2.5 * j as f64;
        for (i, phase) in Phase::ALL.iter().enumerate() {
            // The piece's own duration: walk to it from the period start.
            let mut seg = reference.segment(base + 1e-6);
            while seg.phase != *phase || (i == 0 && seg.start > base + 1e-9) {
                seg = reference.segment(seg.end + 1e-9);
            }
            let ms = (seg.end - seg.start) * 1e3;
            assert!((f64::from(c[i]) - ms).abs() <= 1.0, "period {j} {phase:?}: {} samples for {ms:.2} ms", c[i]);
            if (ms - nominal_ms[i]).abs() > 2.0 {
                differs += 1;
            }
        }
    }
    assert!(differs >= 6, "the jitter should move most pieces: {differs} of 18");
}

/// Observer feedback on `realistic` (seed 1, 150 s), largest error in the last 10 s, m:
/// measured 0.84 mm with the default observer from the paper's first initial condition
/// feeding the controller (0.79 mm with the true state). Over the first 40 s, while
/// theta_hat converges from (10, 10), the error reaches 7.3 mm: the whole-run maximum shows
/// the convergence, the settled part the loop. Bound about 40 % above the measurement.
const FED_SETTLED_MAX_BOUND: f64 = 1.2e-3;

#[test]
fn a_loop_closed_on_the_default_observer_stays_stable_and_tracks() {
    use clutch_lab::experiment::ObservedRun;
    use clutch_lab::observers::ObserverSpec;
    use clutch_model::{Feedback, FeedbackPosition};
    use clutch_observer::Config;

    let truth = track(&Scenario::realistic());
    let specs = vec![ObserverSpec::new("default", Config::default())];
    for position in [FeedbackPosition::Measured, FeedbackPosition::Estimated] {
        let sc =
            Scenario { feedback: Feedback::Observer { observer: "default".into(), position }, ..Scenario::realistic() };
        // The plain simulator cannot run it: it needs the observers.
        assert!(sc.simulate().is_err());
        let mut run = ObservedRun::start(&sc, &specs).unwrap();
        let mut tr = Tracking::for_scenario(&sc).unwrap();
        let mut n = 0;
        while let Some((s, est)) = run.next_sample() {
            tr.add_sample(&s);
            assert!(!est[0].status.fault, "{est:?}");
            n += 1;
        }
        let fed = tr.metrics();
        println!(
            "{position:?} position: settled max {:.3} mm (true state {:.3}), whole-run max {:.3} mm, RMS {:.3} mm (true state {:.3})",
            fed.settled.max_abs * 1e3,
            truth.settled.max_abs * 1e3,
            fed.all.max_abs * 1e3,
            fed.all.rms * 1e3,
            truth.all.rms * 1e3
        );
        assert_eq!(n, 150_001);
        assert!(fed.stable() && truth.stable());
        assert!(fed.settled.max_abs < FED_SETTLED_MAX_BOUND, "{}", fed.settled.max_abs);
        // The observer's loop is not better than the truth's, and it is a different run.
        assert!(fed.all.rms > truth.all.rms);
    }
}
