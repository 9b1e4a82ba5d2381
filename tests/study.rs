//! Studies: the grid runs in parallel with the same results for any number of threads, is
//! checked before anything runs, and aggregates over seeds.

use clutch_lab::observers::{ObserverError, ObserverSpec};
use clutch_lab::study::{Stat, Study, StudyError, StudyOptions, StudyScenario};
use clutch_observer::{Config, Order};

fn study(duration: f64) -> Study {
    Study {
        scenarios: vec![
            StudyScenario::parse("realistic", duration).unwrap(),
            StudyScenario::parse("clean+pwm", duration).unwrap(),
        ],
        seeds: vec![1, 2, 3],
        observers: vec![
            ObserverSpec::new("paper", Config::paper()),
            ObserverSpec::new("paper_reduced", Config { order: Order::Reduced, ..Config::paper() }),
        ],
    }
}

#[test]
fn results_are_the_same_for_one_and_two_threads() {
    let s = study(6.0);
    let one = s.run(&StudyOptions { threads: Some(1), ..Default::default() }, &|_, _| {}).unwrap();
    let two = s.run(&StudyOptions { threads: Some(2), ..Default::default() }, &|_, _| {}).unwrap();
    assert_eq!((one.threads, two.threads), (1, 2));
    assert_eq!(one.without_timing(), two.without_timing());
    // Report order: scenario by scenario, seeds as given, observers as given.
    let order: Vec<(String, u64)> = one.runs.iter().map(|r| (r.scenario.clone(), r.seed)).collect();
    assert_eq!(order[0], ("realistic".to_owned(), 1));
    assert_eq!(order[3], ("clean+pwm".to_owned(), 1));
    assert_eq!(one.runs[0].observers[1].observer, "paper_reduced");
    assert_eq!(one.runs[0].window, (0.0, 6.0));
    // Seeds differ (the sensor noise), so the runs do.
    assert_ne!(one.runs[0].observers[0].mean_true, one.runs[1].observers[0].mean_true);
    // The summary is the mean ± sd of the runs.
    let row = &one.summary[0];
    let means: Vec<f64> = one.runs[..3].iter().map(|r| r.observers[0].mean_true.unwrap()).collect();
    let want = Stat::of(&means).unwrap();
    assert_eq!(row.mean_true.unwrap(), want);
    assert_eq!((row.scenario.as_str(), row.observer.as_str()), ("realistic", "paper"));
    assert!(one.to_markdown().contains("| realistic | paper |"));
    let v: serde_json::Value = serde_json::from_str(&one.to_json()).unwrap();
    assert_eq!(v["runs"].as_array().unwrap().len(), 6);
}

#[test]
fn the_study_is_checked_before_anything_runs() {
    let mut s = study(1.0);
    s.observers.push(ObserverSpec::new("paper", Config::paper()));
    // Observer names are checked with the observers (each names a channel).
    assert!(matches!(
        s.run(&StudyOptions::default(), &|_, _| {}),
        Err(StudyError::Observer(ObserverError::DuplicateName { .. }))
    ));
    let mut s = study(1.0);
    s.scenarios.push(s.scenarios[0].clone());
    assert!(matches!(s.run(&StudyOptions::default(), &|_, _| {}), Err(StudyError::Duplicate { kind: "scenario", .. })));
    let mut s = study(1.0);
    s.seeds.clear();
    assert!(matches!(s.run(&StudyOptions::default(), &|_, _| {}), Err(StudyError::Empty(_))));
    let mut s = study(1.0);
    s.observers[0].config.gains.l_v = -1.0;
    let e = s.run(&StudyOptions::default(), &|_, _| {}).unwrap_err();
    assert!(e.to_string().contains("observer paper") && e.to_string().contains("l_v"), "{e}");
    assert!(StudyScenario::parse("realistic+rain", 1.0).is_err());
    let mut s = study(1.0);
    s.scenarios[0].scenario.duration = -1.0;
    assert!(matches!(s.run(&StudyOptions::default(), &|_, _| {}), Err(StudyError::Scenario(_))));
}

#[test]
fn stat_is_mean_and_sample_standard_deviation() {
    let s = Stat::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
    assert_eq!((s.n, s.mean, s.min, s.max), (4, 2.5, 1.0, 4.0));
    assert!((s.sd - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
    assert_eq!(Stat::of(&[7.0]).unwrap().sd, 0.0);
    assert!(Stat::of(&[]).is_none());
    assert_eq!(s.text(1.0, 1), "2.5 ± 1.3");
}

#[test]
fn observers_calibrated_per_run_start_from_the_calibration_or_from_their_own_initial_values() {
    use clutch_lab::calibration::{PressureUse, DEFAULT_PARAMETERS};
    use clutch_lab::observers::{Calibrated, CalibratedStart};
    let calibrated = |name: &str, pressure, initial| ObserverSpec {
        calibrated: Some(Calibrated { pressure, parameters: DEFAULT_PARAMETERS.to_vec(), initial }),
        ..ObserverSpec::new(name, Config::default())
    };
    // Seed 3 of the family: its supply conductance (5 % low, which the adaptation cannot
    // find), friction and stiffness are off the datasheet.
    let s = Study {
        scenarios: vec![StudyScenario::parse("truck", 30.0).unwrap()],
        seeds: vec![3],
        observers: vec![
            ObserverSpec::new("default", Config::default()),
            calibrated("from_calibration", PressureUse::Required, CalibratedStart::Calibrated),
            calibrated("from_ic1", PressureUse::Required, CalibratedStart::Configured),
            calibrated("position_only", PressureUse::Ignored, CalibratedStart::Configured),
        ],
    };
    let r = s.run(&StudyOptions { threads: Some(2), ..Default::default() }, &|_, _| {}).unwrap();
    let run = &r.runs[0];
    let by = |name: &str| run.observers.iter().find(|o| o.observer == name).unwrap();
    let mean = |name: &str| by(name).mean_true.unwrap();
    for name in ["from_calibration", "from_ic1", "position_only"] {
        println!("{name}: {:.2} kPa against the datasheet's {:.2}", mean(name) / 1e3, mean("default") / 1e3);
        // The calibrated valves remove most of the datasheet's pressure error.
        assert!(mean(name) < 0.5 * mean("default"), "{name}: {} against {}", mean(name), mean("default"));
    }
    // Started elsewhere, the two with the pressure share the model but not the estimates.
    assert_ne!(by("from_calibration").theta_hat, by("from_ic1").theta_hat);
    // An unknown start is named.
    let text = r#"{"observers": [{"name": "c", "calibrated": {"initial": "prior"}}]}"#;
    let e = clutch_lab::observers::ConfigFile::from_json(text).unwrap_err();
    assert!(e.contains("\"prior\"") && e.contains("calibrated, configured"), "{e}");
    assert_eq!(CalibratedStart::from_name("configured"), Ok(CalibratedStart::Configured));
}

/// Each run's table row shows the conductance scales of its own drawn truck beside the
/// observer's (1 where they are not adapted), the draw of the truck family for its seed.
#[test]
fn the_runs_table_shows_each_trucks_drawn_conductances() {
    let s = Study {
        scenarios: vec![StudyScenario::parse("truck", 1.0).unwrap()],
        seeds: vec![5, 6],
        observers: vec![ObserverSpec::new("default", Config::default())],
    };
    let r = s.run(&StudyOptions { threads: Some(1), ..Default::default() }, &|_, _| {}).unwrap();
    let text = r.to_markdown();
    assert!(text.contains("| conductance scales (truth) |"), "{text}");
    for (run, seed) in r.runs.iter().zip([5, 6]) {
        let k = clutch_model::family::TruthSpread::trucks().factors(seed).conductances;
        for (got, want) in run.truth.c_scale.iter().zip(k) {
            assert!((got - want).abs() < 1e-12, "seed {seed}: {got} against {want}");
        }
        let cell = format!("| 1.000, 1.000 ({:.3}, {:.3}) |", k[0], k[1]);
        let row = format!("| truck | {seed} | default |");
        let line = text.lines().find(|l| l.starts_with(&row)).unwrap_or_else(|| panic!("no row {row}: {text}"));
        assert!(line.contains(&cell), "{line} should hold {cell}");
    }
}
