//! Calibration (`clutch_lab::calibration`, docs/calibration.md): a truck's parameters
//! found from a recording of it, within the accuracy each parameter is asked for, the same
//! on any number of threads, and bad recordings refused with their reason.

use clutch_lab::calibration::{
    calibrate, observer_config, CalibrationError, CalibrationOptions, CalibrationRecording, Parameter, PressureUse,
    MAX_STARTS,
};
use clutch_lab::metadata::simulation_metadata;
use clutch_model::{Params, Scenario};
use clutch_recording::{Columns, Measurement};

/// A `truck` run (seed `seed`, `duration` s) as the recording `clutch simulate` writes.
fn truck(seed: u64, duration: f64) -> (Columns, Params<f64>) {
    let sc = Scenario { seed, duration, ..Scenario::truck() };
    let mut c = Columns { metadata: simulation_metadata("truck", &sc, &[]), ..Columns::default() };
    for s in sc.simulate().unwrap() {
        c.measurements.push(&Measurement::of(&s));
    }
    (c, sc.true_params())
}

fn options(pressure: PressureUse, threads: usize) -> CalibrationOptions {
    CalibrationOptions { pressure, threads: Some(threads), ..CalibrationOptions::default() }
}

/// The accuracy the project asks of a calibration with the pressure (relative): valve
/// conductances 1 %, Coulomb friction 3 %, `K_z` 10 %, load weights 2 %, damping 10 %.
fn tolerance(q: Parameter) -> f64 {
    match q {
        Parameter::CSupp | Parameter::CEx => 0.01,
        Parameter::F => 0.03,
        Parameter::KZ | Parameter::D => 0.10,
        Parameter::Theta1 | Parameter::Theta2 => 0.02,
        _ => 0.0,
    }
}

#[test]
fn a_truck_recorded_with_its_pressure_gives_back_its_truth() {
    // Seed 5: conductances, friction and stiffness all drawn away from the datasheet.
    let (columns, truth) = truck(5, 40.0);
    let rec = CalibrationRecording::from_columns("truck-5", &columns).unwrap();
    let c = calibrate(vec![rec], &options(PressureUse::Required, 2), &mut |_| {}).unwrap();
    c.require_identifiable().unwrap();
    for e in &c.estimates {
        let t = e.parameter.get(&truth);
        assert_eq!(e.truth, Some(t));
        let err = (e.value / t - 1.0).abs();
        assert!(err < tolerance(e.parameter), "{}: {} against {t} ({:.3} %)", e.parameter, e.value, 100.0 * err);
        // The datasheet was off by more than the calibration is: it moved toward the truth.
        assert!((e.start / t - 1.0).abs() > err, "{}", e.parameter);
    }
    // The fit reaches the sensors' noise: 2 kPa and about 0.02 mm (plus vibration).
    let fit = &c.fits[0];
    assert!(fit.pressure_rms.1 < 2.2e3 && fit.pressure_rms.0 > 5e3, "{fit:?}");
    assert!(fit.position_rms.1 < 30e-6 && fit.position_rms.1 < fit.position_rms.0, "{fit:?}");
    // The observer configuration carries the calibrated model and starts from it.
    let cfg = observer_config(&c);
    assert_eq!(cfg["params"]["c_supp"].as_f64(), Some(c.params.c_supp));
    assert_eq!(cfg["theta0"][1].as_f64(), Some(c.params.theta[1]));
    assert_eq!(cfg["d0"].as_f64(), Some(c.params.d));
}

#[test]
fn the_result_does_not_depend_on_the_thread_count() {
    let (columns, _) = truck(2, 12.0);
    let rec = CalibrationRecording::from_columns("truck-2", &columns).unwrap();
    let one = calibrate(vec![rec.clone()], &options(PressureUse::Required, 1), &mut |_| {}).unwrap();
    let two = calibrate(vec![rec], &options(PressureUse::Required, 2), &mut |_| {}).unwrap();
    assert_eq!(one, two);
}

#[test]
fn bad_recordings_and_settings_are_refused_with_their_reason() {
    let (columns, _) = truck(1, 8.0);
    // No pressure where it is required.
    let mut without = columns.clone();
    without.measurements.p_a_meas.iter_mut().for_each(|p| *p = f64::NAN);
    let rec = CalibrationRecording::from_columns("bench", &without).unwrap();
    let e = calibrate(vec![rec], &options(PressureUse::Required, 1), &mut |_| {}).unwrap_err();
    assert!(matches!(e, CalibrationError::NoPressure { .. }) && e.to_string().contains("--position-only"), "{e}");
    // A gap in the times, a duty out of range, a recording too short: named.
    let mut gap = columns.clone();
    for t in gap.measurements.t.iter_mut().skip(3000) {
        *t += 0.01;
    }
    let e = CalibrationRecording::from_columns("gappy", &gap).unwrap_err();
    assert!(matches!(e, CalibrationError::Data { .. }) && e.to_string().starts_with("gappy:"), "{e}");
    let mut duty = columns.clone();
    duty.measurements.u_supp[2000] = 1.5;
    assert!(matches!(CalibrationRecording::from_columns("duty", &duty), Err(CalibrationError::Data { .. })));
    let mut short = columns.clone();
    for v in [&mut short.measurements.t, &mut short.measurements.position, &mut short.measurements.u_supp] {
        v.truncate(1000);
    }
    short.measurements.u_ex.truncate(1000);
    short.measurements.p_a_meas.truncate(1000);
    assert!(matches!(CalibrationRecording::from_columns("short", &short), Err(CalibrationError::Data { .. })));
    // Nothing to estimate, nothing to calibrate on.
    let rec = CalibrationRecording::from_columns("r", &columns).unwrap();
    let none = CalibrationOptions { parameters: vec![], ..options(PressureUse::WhereRecorded, 1) };
    assert!(matches!(calibrate(vec![rec.clone()], &none, &mut |_| {}), Err(CalibrationError::Settings(_))));
    assert!(calibrate(vec![], &options(PressureUse::WhereRecorded, 1), &mut |_| {}).is_err());
    // No start, or more than there are patterns for.
    for starts in [0, MAX_STARTS + 1] {
        let o = CalibrationOptions { starts, ..options(PressureUse::WhereRecorded, 1) };
        let e = calibrate(vec![rec.clone()], &o, &mut |_| {}).unwrap_err();
        assert!(matches!(e, CalibrationError::Settings(_)) && e.to_string().contains("starts"), "{e}");
    }
}

#[test]
fn a_start_that_ends_at_a_local_minimum_is_outdone_by_another() {
    // Truck seed 29 from theta and D 30 % below the datasheet: the fit from there ends at a
    // minimum with D 90 % low and F 46 % high where every parameter looks well determined;
    // the starts 1.35 times up and down both find the truth's, at less than a third of
    // the cost, and that one is kept.
    let (columns, truth) = truck(29, 150.0);
    let rec = CalibrationRecording::from_columns("truck-29", &columns).unwrap();
    let d = Params::default();
    let low = Params { theta: [0.7 * d.theta[0], 0.7 * d.theta[1]], d: 0.7 * d.d, ..d };
    let o = CalibrationOptions { start: Some(low), starts: 3, ..options(PressureUse::Required, 2) };
    let mut seen = [0usize; 3];
    let c = calibrate(vec![rec], &o, &mut |p| {
        assert_eq!(p.starts, 3);
        seen[p.start - 1] += 1;
    })
    .unwrap();
    assert!(seen.iter().all(|&n| n > 0), "progress of every start: {seen:?}");
    c.require_identifiable().unwrap();
    let cost = |k: usize| *c.starts[k].outcome.as_ref().unwrap();
    let kept = c.starts.iter().position(|s| s.kept).unwrap();
    assert_ne!(kept, 0);
    assert_eq!(c.cost.1, cost(kept));
    assert!(cost(0) > 3.0 * cost(kept), "{:?}", c.starts);
    let d_index = c.estimates.iter().position(|e| e.parameter == Parameter::D).unwrap();
    assert!(c.starts[0].values[d_index] < 0.5 * truth.d, "{:?}", c.starts[0]);
    // The other two agree with each other, and with the truth within the asked accuracy.
    assert!((cost(1) / cost(2) - 1.0).abs() < 1e-6);
    for (j, e) in c.estimates.iter().enumerate() {
        let err = (e.value / e.parameter.get(&truth) - 1.0).abs();
        assert!(err < tolerance(e.parameter), "{}: {:.3} %", e.parameter, 100.0 * err);
        assert!((c.starts[1].values[j] / c.starts[2].values[j] - 1.0).abs() < 1e-3, "{}", e.parameter);
        assert_eq!(e.start, e.parameter.get(&low));
    }
}

#[test]
fn given_the_truth_the_model_reproduces_the_simulated_run() {
    use clutch_lab::calibration::{OutputError, SensorNoise, DEFAULT_PARAMETERS};
    let sc = Scenario { seed: 2, duration: 12.0, ..Scenario::truck() };
    let mut columns = Columns { metadata: simulation_metadata("truck", &sc, &[]), ..Columns::default() };
    let mut truth_y = Vec::new();
    let mut truth_p = Vec::new();
    for s in sc.simulate().unwrap() {
        columns.measurements.push(&Measurement::of(&s));
        truth_y.push(s.truth.y);
        truth_p.push(s.truth.p_a);
    }
    let rec = CalibrationRecording::from_columns("truck-2", &columns).unwrap();
    let first = rec.first_compared();
    assert!(first > 0 && first < truth_y.len() / 2, "{first}");
    let truth = sc.true_params();
    let problem = OutputError::new(
        vec![rec],
        truth,
        DEFAULT_PARAMETERS.to_vec(),
        PressureUse::Required,
        SensorNoise::default(),
        sc.truth_substeps,
    )
    .unwrap();
    let sim = &problem.simulated(&truth).unwrap()[0];
    // From the end of the first vent on, the model driven by the recorded duties is the
    // simulation's truth plant: the same states, to rounding.
    let dy = (first..truth_y.len()).map(|k| (sim.position[k] - truth_y[k]).abs()).fold(0.0, f64::max);
    let dp = (first..truth_p.len()).map(|k| (sim.pressure[k] - truth_p[k]).abs()).fold(0.0, f64::max);
    assert!(dy < 1e-9 && dp < 1e-3, "position {dy} m, pressure {dp} Pa");
    // With the datasheet's model instead, the outputs differ far beyond rounding.
    let nominal = &problem.simulated(&sc.nominal).unwrap()[0];
    let dp = (first..truth_p.len()).map(|k| (nominal.pressure[k] - truth_p[k]).abs()).fold(0.0, f64::max);
    assert!(dp > 5e3, "{dp}");
}

#[test]
fn the_pressure_choices_read_by_name() {
    for name in PressureUse::NAMES {
        assert!(PressureUse::from_name(name).is_ok(), "{name}");
    }
    assert_eq!(PressureUse::from_name("ignored"), Ok(PressureUse::Ignored));
    let e = PressureUse::from_name("always").unwrap_err();
    assert!(e.contains("\"always\"") && e.contains("where_recorded, required, ignored"), "{e}");
}

#[test]
fn a_fit_whose_first_step_would_leave_the_model_converges() {
    // Truck seed 25: from the datasheet the presliding stiffness K_z is so weakly
    // determined that the optimiser's first undamped step multiplied it by 14, where the
    // plant's friction state cannot be integrated, and the fit stopped there (Diverged).
    // Steps are now at most a factor of 1.65 per parameter.
    calibrated_within(25, PressureUse::Required, tolerance);
}

/// Calibrate the 150 s `truck` run of `seed` comparing `pressure`: it converges, every
/// parameter identifiable and within `within` of the seed's truth.
fn calibrated_within(
    seed: u64,
    pressure: PressureUse,
    within: fn(Parameter) -> f64,
) -> clutch_lab::calibration::Calibration {
    let (columns, truth) = truck(seed, 150.0);
    let rec = CalibrationRecording::from_columns(&format!("truck-{seed}"), &columns).unwrap();
    let c = calibrate(vec![rec], &options(pressure, 2), &mut |_| {}).unwrap();
    c.require_identifiable().unwrap();
    for e in &c.estimates {
        let err = (e.value / e.parameter.get(&truth) - 1.0).abs();
        assert!(err < within(e.parameter), "seed {seed}, {}: {:.3} %", e.parameter, 100.0 * err);
    }
    c
}

#[test]
fn a_fit_that_creeps_at_its_noise_floor_stops_there() {
    // Truck seed 27 from the position alone: at its minimum the quadratic model, along the
    // supply-conductance/load direction the difference Jacobian hardly resolves, went on
    // promising more than the steps gave, and the fit ran to its 50-step limit with the
    // cost constant to seven digits (NotConverged). Three steps in a row that each gain
    // less than the residual variance now end it.
    // From the position alone the load and the supply trade off (docs/calibration.md):
    // within 3 %, every parameter (measured at most 2.4 % on this seed, D).
    let c = calibrated_within(27, PressureUse::Ignored, |_| 0.03);
    assert!(c.iterations < 50, "{} steps", c.iterations);
}
