//! The `clutch` program: its commands work end to end, and its error paths exit non-zero
//! with a one-line message, never a panic.

use std::path::PathBuf;
use std::process::{Command, Output};

fn clutch(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clutch")).args(args).output().unwrap()
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("clutch-cli-tests-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

fn assert_clean_failure(o: &Output, code: i32, needle: &str) {
    let err = stderr(o);
    assert_eq!(o.status.code(), Some(code), "stderr: {err}");
    assert!(err.contains(needle), "{needle:?} not in {err:?}");
    assert!(!err.contains("panicked") && !err.contains("RUST_BACKTRACE"), "{err}");
}

#[test]
fn simulate_replay_report_doctor_end_to_end() {
    let d = dir("e2e");
    let sim = d.join("sim.mcap");
    let o = clutch(&["simulate", "--duration", "4", "--out", sim.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("tracking error"));
    let rep = d.join("replay.mcap");
    let o = clutch(&[
        "replay",
        sim.to_str().unwrap(),
        "--out",
        rep.to_str().unwrap(),
        "--observers",
        "full",
        "--theta0",
        "4,5",
        "--d0",
        "2000",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("replayed 4001 samples"), "{}", stdout(&o));
    let o = clutch(&["report", rep.to_str().unwrap(), "--window", "2,4"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("| full |"), "{}", stdout(&o));
    let o = clutch(&["report", sim.to_str().unwrap(), "--json"]);
    assert!(o.status.success());
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["channels"].as_array().unwrap().len(), 2);
    assert!(v["channels"][0]["mean_vs_true"].as_f64().unwrap() > 0.0);
    let o = clutch(&["doctor", rep.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stdout(&o));
}

#[test]
fn replay_takes_a_json_configuration() {
    let d = dir("config");
    let sim = d.join("sim.mcap");
    assert!(clutch(&["simulate", "--duration", "2", "--scenario", "clean", "--out", sim.to_str().unwrap(), "-q"])
        .status
        .success());
    let cfg = d.join("observers.json");
    std::fs::write(
        &cfg,
        r#"{"observers": [{"name": "n40", "config": {"discretisation": {"Interval": {"substeps": 40}}}},
                          {"name": "base"}]}"#,
    )
    .unwrap();
    let out = d.join("out.mcap");
    let o = clutch(&[
        "replay",
        sim.to_str().unwrap(),
        "--out",
        out.to_str().unwrap(),
        "--config",
        cfg.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("n40") && stdout(&o).contains("base"));
    // A bad configuration is a clear error.
    std::fs::write(&cfg, r#"{"gains": {"l_v": -3}}"#).unwrap();
    let o =
        clutch(&["replay", sim.to_str().unwrap(), "--out", out.to_str().unwrap(), "--config", cfg.to_str().unwrap()]);
    assert_clean_failure(&o, 1, "l_v");
}

#[test]
fn reproduce_writes_recording_and_report() {
    let d = dir("reproduce");
    let o = clutch(&["reproduce", "--duration", "12", "--out-dir", d.to_str().unwrap(), "--quiet"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("Table V") && text.contains("full_ic1") && text.contains("45.01"), "{text}");
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("| reduced_ic2 |") && md.contains("Final load curve"));
    assert!(d.join("realistic.mcap").metadata().unwrap().len() > 100_000);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    assert_eq!(json["channels"].as_array().unwrap().len(), 4);
}

#[test]
fn error_paths_exit_non_zero_with_a_clear_message() {
    let d = dir("errors");
    // Bad flags: usage error, exit 2.
    assert_clean_failure(&clutch(&["simulate", "--duration", "abc"]), 2, "invalid value");
    assert_clean_failure(&clutch(&["frobnicate"]), 2, "unrecognized subcommand");
    assert_clean_failure(&clutch(&["simulate", "--scenario", "moon", "--duration", "1"]), 1, "unknown scenario");
    assert_clean_failure(&clutch(&["simulate", "--duration=-1"]), 1, "must be positive");
    assert_clean_failure(
        &clutch(&["simulate", "--duration", "1", "--observers", "kalman", "--out", "x.mcap"]),
        1,
        "unknown observer",
    );
    // Missing file.
    let missing = d.join("missing.mcap");
    for cmd in ["report", "doctor"] {
        assert_clean_failure(&clutch(&[cmd, missing.to_str().unwrap()]), 1, "missing.mcap");
    }
    assert_clean_failure(
        &clutch(&["replay", missing.to_str().unwrap(), "--out", d.join("o.mcap").to_str().unwrap()]),
        1,
        "missing.mcap",
    );
    // Wrong file: not MCAP.
    let junk = d.join("junk.mcap");
    std::fs::write(&junk, b"plain text, not a recording").unwrap();
    for cmd in ["report", "doctor"] {
        assert_clean_failure(&clutch(&[cmd, junk.to_str().unwrap()]), 1, "junk.mcap");
    }
    // MCAP without our channels.
    let empty = d.join("empty.mcap");
    clutch_lab::recording::Recorder::create(&empty, &Default::default()).unwrap().finish().unwrap();
    assert_clean_failure(
        &clutch(&["replay", empty.to_str().unwrap(), "--out", d.join("o2.mcap").to_str().unwrap()]),
        1,
        "/measurements",
    );
    assert_clean_failure(&clutch(&["report", empty.to_str().unwrap()]), 1, "no clutch channels");
    // Help is not an error.
    let o = clutch(&["--help"]);
    assert!(o.status.success() && stdout(&o).contains("reproduce"));
}
