//! Replay: deterministic, equal to the live run, streaming, tolerant of damaged input.

use std::path::PathBuf;

use clutch_lab::experiment::ObservedRun;
use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_lab::recording::{read_columns, Recorder};
use clutch_lab::replay::{replay_file, ReplayError};
use clutch_model::Scenario;
use clutch_observer::{Config, Order};

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("clutch-replay-tests-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn specs() -> Vec<ObserverSpec> {
    vec![
        ObserverSpec::new("full", Config { order: Order::Full, ..Config::default() }),
        ObserverSpec::new("reduced", Config { order: Order::Reduced, ..Config::default() }),
    ]
}

/// Simulate `duration` s of the realistic scenario with both observers into `path`.
fn simulate_to(path: &std::path::Path, duration: f64) {
    let sc = Scenario { duration, ..Scenario::realistic() };
    let specs = specs();
    let mut rec = Recorder::create(path, &metadata::simulation_metadata("realistic", &sc, &specs)).unwrap();
    let mut run = ObservedRun::start(&sc, &specs).unwrap();
    while let Some((s, _)) = run.next_sample() {
        rec.write_simulated(&s, run.observers().named()).unwrap();
    }
    rec.finish().unwrap();
}

#[test]
fn replay_of_a_simulated_run_equals_the_live_run_and_is_deterministic() {
    let d = dir("live");
    let live = d.join("live.mcap");
    simulate_to(&live, 6.0);
    let (a, b) = (d.join("a.mcap"), d.join("b.mcap"));
    let ra = replay_file(&live, &a, &specs(), |_| {}).unwrap();
    replay_file(&live, &b, &specs(), |_| {}).unwrap();
    assert_eq!(ra.samples, 6001);
    assert!(ra.input_damage.is_none());
    let (cl, ca, cb) = (read_columns(&live).unwrap(), read_columns(&a).unwrap(), read_columns(&b).unwrap());
    // Replaying twice gives identical estimates, and identical files.
    assert_eq!(ca.estimates, cb.estimates);
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    // The replay of the live run's own file reproduces its estimates bit for bit.
    for name in ["full", "reduced"] {
        let (x, y) = (&cl.estimates[name], &ca.estimates[name]);
        assert_eq!(x.t.len(), 6001);
        assert!(x.p_hat_a.iter().zip(&y.p_hat_a).all(|(p, q)| p.to_bits() == q.to_bits()), "{name}");
        assert_eq!(x, y, "{name}");
    }
    // Measurements and truth are carried over.
    assert_eq!(cl.measurements, ca.measurements);
    assert_eq!(cl.truth, ca.truth);
    // The output describes its observers and where it came from.
    assert!(ca.metadata.contains_key("observer.full") && ca.metadata.contains_key("replay"));
    assert!(ca.metadata.contains_key("truth_params"));
}

#[test]
fn replay_with_another_configuration_changes_the_estimates() {
    let d = dir("config");
    let live = d.join("live.mcap");
    simulate_to(&live, 3.0);
    let out = d.join("out.mcap");
    let other = vec![ObserverSpec {
        name: "fast".into(),
        config: Config { theta0: [4.0, 5.0], d0: 2000.0, ..Config::default() },
    }];
    replay_file(&live, &out, &other, |_| {}).unwrap();
    let (cl, co) = (read_columns(&live).unwrap(), read_columns(&out).unwrap());
    assert_eq!(co.estimates.keys().collect::<Vec<_>>(), vec!["fast"]);
    assert_ne!(cl.estimates["full"].theta_hat_1, co.estimates["fast"].theta_hat_1);
}

#[test]
fn a_truncated_input_replays_up_to_the_damage() {
    let d = dir("damage");
    let live = d.join("live.mcap");
    simulate_to(&live, 5.0);
    let bytes = std::fs::read(&live).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 6 / 10]).unwrap();
    let out = d.join("out.mcap");
    let r = replay_file(&cut, &out, &specs(), |_| {}).unwrap();
    let e = r.input_damage.expect("damage reported");
    assert!(e.to_string().contains("cut.mcap"), "{e}");
    // Complete 1 s chunks replayed: more than 2 s of the 5 s.
    assert!(r.samples > 2000 && r.samples < 5001, "{}", r.samples);
    // The output itself is complete and healthy.
    assert_eq!(read_columns(&out).unwrap().measurements.t.len() as u64, r.samples);
    assert!(clutch_lab::recording::doctor(&out).is_healthy());
}

#[test]
fn inputs_that_cannot_replay_give_clear_errors() {
    let d = dir("errors");
    let out = d.join("out.mcap");
    // Missing file.
    let e = replay_file(&d.join("missing.mcap"), &out, &specs(), |_| {}).unwrap_err();
    assert!(matches!(e, ReplayError::Input(_)) && e.to_string().contains("missing.mcap"), "{e}");
    // Not MCAP.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"this is not an mcap file at all").unwrap();
    let e = replay_file(&junk, &out, &specs(), |_| {}).unwrap_err();
    assert!(e.to_string().contains("junk.mcap"), "{e}");
    // MCAP without measurements: no output left behind.
    let empty = d.join("empty.mcap");
    Recorder::create(&empty, &Default::default()).unwrap().finish().unwrap();
    let e = replay_file(&empty, &out, &specs(), |_| {}).unwrap_err();
    assert!(matches!(e, ReplayError::NoMeasurements { .. }), "{e}");
    assert!(!out.exists());
}
