//! The `clutch` program: its commands work end to end, and its error paths exit non-zero
//! with a one-line message, never a panic.

use std::path::{Path, PathBuf};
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
        "default",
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
    assert!(stdout(&o).contains("| default |"), "{}", stdout(&o));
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
        r#"{"observers": [{"name": "n40", "config": {"discretisation": {"interval": {"substeps": 40}}}},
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
    assert!(text.contains("Table V") && text.contains("paper") && text.contains("45.01"), "{text}");
    let md = std::fs::read_to_string(d.join("report.md")).unwrap();
    assert!(md.contains("| paper_reduced_ic2 |") && md.contains("Final load curve"));
    assert!(d.join("realistic.mcap").metadata().unwrap().len() > 100_000);
    let json: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("report.json")).unwrap()).unwrap();
    // The paper's four observers and the default from both initial conditions.
    let channels = json["channels"].as_array().unwrap();
    assert_eq!(channels.len(), 6);
    assert!(md.contains("| default |") && md.contains("| default_ic2 |"), "{md}");
    assert!(md.contains("Tracking") && md.contains("observer `default`"), "{md}");
}

#[test]
fn one_name_per_observer_in_every_command() {
    let d = empty_dir("names");
    let rec = |name: &str| d.join(name).to_str().unwrap().to_owned();
    let estimates = |name: &str| {
        let cols = clutch_recording::read_columns(d.join(name)).unwrap();
        cols.estimates.keys().cloned().collect::<Vec<_>>()
    };
    // simulate and replay: the default pair, named as reproduce and the study name them.
    let o = clutch(&["simulate", "--duration", "1", "--out", &rec("sim.mcap"), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(estimates("sim.mcap"), ["default", "default_reduced"]);
    let o = clutch(&["replay", &rec("sim.mcap"), "--out", &rec("r.mcap"), "--observers", "paper,paper_ic2", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(estimates("r.mcap"), ["paper", "paper_ic2"]);
    let o = clutch(&["reproduce", "--duration", "1", "--out-dir", d.join("repro").to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let repro = clutch_recording::read_columns(d.join("repro/realistic.mcap")).unwrap();
    let names: Vec<_> = repro.estimates.keys().cloned().collect();
    assert_eq!(names, ["default", "default_ic2", "paper", "paper_ic2", "paper_reduced", "paper_reduced_ic2"]);
    // The old names still work, say so, and are written under the new ones.
    let o = clutch(&["replay", &rec("sim.mcap"), "--out", &rec("old.mcap"), "--observers", "full,reduced", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("note: --observers full is deprecated: it is read as default"), "{}", stderr(&o));
    assert_eq!(estimates("old.mcap"), ["default", "default_reduced"]);
    // A file of one configuration is `config`, beside the named ones.
    let cfg = d.join("mine.json");
    std::fs::write(&cfg, r#"{"theta0": [4, 5]}"#).unwrap();
    let cfg = cfg.to_str().unwrap();
    let o = clutch(&["replay", &rec("sim.mcap"), "--out", &rec("c.mcap"), "--config", cfg, "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(estimates("c.mcap"), ["config", "config_reduced"]);
    let o = clutch(&[
        "replay",
        &rec("sim.mcap"),
        "--out",
        &rec("c2.mcap"),
        "--config",
        cfg,
        "--observers",
        "config,paper",
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let c2 = clutch_recording::read_columns(d.join("c2.mcap")).unwrap();
    assert_eq!(c2.estimates["config"].theta_hat_1[0], 4.0);
    assert_eq!(c2.estimates["paper"].theta_hat_1[0], 10.0);
    // The plant as Python and the JSON spell it, and as before.
    for plant in ["mean_value", "mean-value", "pwm"] {
        let o = clutch(&["simulate", "--duration", "0.2", "--plant", plant, "--observers", "none", "-q"]);
        assert!(o.status.success(), "{plant}: {}", stderr(&o));
    }
    // A file in the spelling of before (CamelCase choices) reads the same, with a note.
    let old = d.join("old.json");
    std::fs::write(&old, r#"{"discretisation": {"Interval": {"substeps": 20}}, "adaptation": "Gradient"}"#).unwrap();
    let new = d.join("new.json");
    std::fs::write(&new, r#"{"discretisation": {"interval": {"substeps": 20}}, "adaptation": "gradient"}"#).unwrap();
    for (file, out) in [(&old, "o.mcap"), (&new, "n.mcap")] {
        let o = clutch(&["replay", &rec("sim.mcap"), "--out", &rec(out), "--config", file.to_str().unwrap(), "-q"]);
        assert!(o.status.success(), "{}", stderr(&o));
        let noted = stderr(&o).contains("\"Interval\" is the old spelling of \"interval\" (deprecated)");
        assert_eq!(noted, file == &old, "{}", stderr(&o));
    }
    let (o, n) = (
        clutch_recording::read_columns(d.join("o.mcap")).unwrap(),
        clutch_recording::read_columns(d.join("n.mcap")).unwrap(),
    );
    assert_eq!(o.estimates, n.estimates);
    let o = clutch(&["replay", &rec("sim.mcap"), "--out", &rec("x.mcap"), "--observers", "fast", "-q"]);
    assert_clean_failure(&o, 1, "unknown observer \"fast\": expected default, paper, each with _reduced and/or _ic2");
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
    clutch_recording::Recorder::create(&empty, &Default::default()).unwrap().finish().unwrap();
    assert_clean_failure(
        &clutch(&["replay", empty.to_str().unwrap(), "--out", d.join("o2.mcap").to_str().unwrap()]),
        1,
        "/measurements",
    );
    assert_clean_failure(&clutch(&["report", empty.to_str().unwrap()]), 1, "no clutch channels");
    // Help is not an error.
    let o = clutch(&["--help"]);
    assert!(o.status.success() && stdout(&o).contains("reproduce"));
    // A file that is not there is that, not a report on a recording.
    let o = clutch(&["doctor", "/nonexistent/run.mcap"]);
    assert_clean_failure(&o, 1, "cannot open /nonexistent/run.mcap");
    assert!(o.stdout.is_empty(), "{}", stdout(&o));
}

/// `clutch` run in `dir` (for relative spellings of paths).
fn clutch_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_clutch")).current_dir(dir).args(args).output().unwrap()
}

/// A fresh, empty folder.
fn empty_dir(name: &str) -> PathBuf {
    let d = dir(name);
    std::fs::remove_dir_all(&d).unwrap();
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The names in `d`, sorted.
fn names(d: &Path) -> Vec<String> {
    let mut v: Vec<String> =
        std::fs::read_dir(d).unwrap().map(|e| e.unwrap().file_name().into_string().unwrap()).collect();
    v.sort();
    v
}

/// A short clean simulation recorded at `path`.
fn simulated(path: &Path) {
    let o = clutch(&["simulate", "--duration", "1", "--scenario", "clean", "--out", path.to_str().unwrap(), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn replay_refuses_its_input_under_every_spelling() {
    let d = empty_dir("same-file");
    let input = d.join("in.mcap");
    simulated(&input);
    let original = std::fs::read(&input).unwrap();
    std::os::unix::fs::symlink("in.mcap", d.join("soft.mcap")).unwrap();
    std::fs::hard_link(&input, d.join("hard.mcap")).unwrap();
    let parent = format!("../{}/in.mcap", d.file_name().unwrap().to_str().unwrap());
    let absolute = input.to_str().unwrap().to_owned();
    let cases = [
        ("in.mcap", "in.mcap"),
        ("in.mcap", "./in.mcap"),
        ("in.mcap", absolute.as_str()),
        ("in.mcap", parent.as_str()),
        ("in.mcap", "soft.mcap"),
        ("in.mcap", "hard.mcap"),
        ("soft.mcap", "in.mcap"),
        ("hard.mcap", "./soft.mcap"),
    ];
    for (from, to) in cases {
        let o = clutch_in(&d, &["replay", from, "--out", to, "-q"]);
        assert_clean_failure(&o, 1, "is the input file");
        assert_eq!(std::fs::read(&input).unwrap(), original, "replay {from} --out {to} changed the input");
    }
    assert_eq!(names(&d), ["hard.mcap", "in.mcap", "soft.mcap"]);
    // Another file is fine.
    let o = clutch_in(&d, &["replay", "soft.mcap", "--out", "other.mcap", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

/// An MCAP file whose `/measurements` are CBOR, not JSON.
fn cbor_measurements(path: &Path) {
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(path).unwrap())).unwrap();
    let channel = w.add_channel(0, "/measurements", "cbor", &Default::default()).unwrap();
    for i in 0..10u32 {
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: i, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, b"\xa1\x61t\x00").unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn failed_runs_leave_an_existing_output_byte_identical() {
    let d = empty_dir("precious");
    let input = d.join("in.mcap");
    simulated(&input);
    let precious = d.join("precious.mcap");
    simulated(&precious);
    let original = std::fs::read(&precious).unwrap();
    let empty = d.join("empty.mcap");
    clutch_recording::Recorder::create(&empty, &Default::default()).unwrap().finish().unwrap();
    let cbor = d.join("cbor.mcap");
    cbor_measurements(&cbor);
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &std::fs::read(&input).unwrap()[..3000]).unwrap();
    let bad_name = d.join("bad-name.json");
    std::fs::write(&bad_name, r#"{"observers": [{"name": "no spaces"}]}"#).unwrap();
    let twice = d.join("twice.json");
    std::fs::write(&twice, r#"{"observers": [{"name": "a"}, {"name": "a", "config": {"order": "reduced"}}]}"#).unwrap();
    let before = names(&d);
    let missing = d.join("missing.mcap");
    let (p, i) = (precious.to_str().unwrap(), input.to_str().unwrap());
    let runs: [(&[&str], &str); 10] = [
        (&["simulate", "--duration", "1e12", "--out", p], "duration = 1e12"),
        (&["simulate", "--duration", "1", "--observers", "kalman", "--out", p], "unknown observer"),
        (&["simulate", "--duration", "1", "--d0", "1e300", "--out", p], "d0 = 1e300"),
        (&["replay", cbor.to_str().unwrap(), "--out", p], "encoding \"cbor\""),
        (&["replay", empty.to_str().unwrap(), "--out", p], "/measurements"),
        (&["replay", cut.to_str().unwrap(), "--out", p], "truncated"),
        (&["replay", missing.to_str().unwrap(), "--out", p], "missing.mcap"),
        (&["replay", i, "--out", p, "--config", bad_name.to_str().unwrap()], "\"no spaces\""),
        (&["replay", i, "--out", p, "--config", twice.to_str().unwrap()], "\"a\" is given twice"),
        (&["replay", i, "--out", p, "--observers", "default,default"], "\"default\" is given twice"),
    ];
    for (args, needle) in runs {
        let o = clutch(&[args, &["-q"][..]].concat());
        assert_clean_failure(&o, 1, needle);
        assert_eq!(std::fs::read(&precious).unwrap(), original, "{args:?} changed the existing output");
        assert_eq!(names(&d), before, "{args:?} left a file behind");
    }
    // reproduce checks its arguments before it touches its folder.
    let out_dir = d.join("reproduce");
    std::fs::create_dir_all(&out_dir).unwrap();
    std::fs::write(out_dir.join("report.md"), "older report").unwrap();
    let o = clutch(&["reproduce", "--duration", "1e12", "--out-dir", out_dir.to_str().unwrap(), "-q"]);
    assert_clean_failure(&o, 1, "duration = 1e12");
    assert_eq!(names(&out_dir), ["report.md"]);
    assert_eq!(std::fs::read(out_dir.join("report.md")).unwrap(), b"older report");
}

#[test]
fn a_killed_run_leaves_the_old_output_and_a_readable_temporary_file() {
    let d = empty_dir("killed");
    let precious = d.join("precious.mcap");
    simulated(&precious);
    let original = std::fs::read(&precious).unwrap();
    let mut child = Command::new(env!("CARGO_BIN_EXE_clutch"))
        .args(["simulate", "--duration", "3000", "--out", precious.to_str().unwrap(), "-q"])
        .stdout(std::process::Stdio::null())
        .spawn()
        .unwrap();
    // Wait until a few chunks of the new recording are on disk (the temporary file grows by a
    // whole chunk at a time), then kill it: SIGKILL, no cleanup.
    let start = std::time::Instant::now();
    let temp = loop {
        let partial = names(&d).into_iter().find(|n| n.starts_with("precious.mcap.partial-")).map(|n| d.join(n));
        if let Some(p) = partial.filter(|p| p.metadata().is_ok_and(|m| m.len() > 1_000_000)) {
            break p;
        }
        assert!(start.elapsed() < std::time::Duration::from_secs(120), "no temporary file grew: {:?}", names(&d));
        std::thread::sleep(std::time::Duration::from_millis(20));
    };
    child.kill().unwrap();
    assert!(!child.wait().unwrap().success());
    assert_eq!(std::fs::read(&precious).unwrap(), original, "the killed run changed the old output");
    assert_eq!(names(&d).len(), 2, "{:?}", names(&d));
    // The temporary file reads up to its last complete chunk, then says where it stops.
    let mut reader = clutch_recording::Reader::open(&temp).unwrap();
    let items = reader.by_ref().take_while(Result::is_ok).count();
    assert!(items > 10_000, "{items} messages recovered");
    assert!(reader.metadata_status().is_verified());
    let o = clutch(&["doctor", temp.to_str().unwrap()]);
    assert_clean_failure(&o, 1, "is not healthy");
    assert!(stdout(&o).contains("truncated"), "{}", stdout(&o));
}

/// Every command that prints, with arguments that succeed (run in `d`).
fn printing_commands(d: &Path) -> Vec<Vec<String>> {
    let rec = d.join("rec.mcap");
    simulated(&rec);
    let r = rec.to_str().unwrap().to_owned();
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    vec![
        s(&["reproduce", "--duration", "1", "--out-dir", d.join("rep").to_str().unwrap(), "-q"]),
        s(&["simulate", "--duration", "1", "-q"]),
        s(&["simulate", "--duration", "1", "--scenario", "clean", "--out", d.join("sim.mcap").to_str().unwrap(), "-q"]),
        s(&["replay", &r, "--out", d.join("replayed.mcap").to_str().unwrap(), "-q"]),
        s(&["report", &r]),
        s(&["report", &r, "--json"]),
        s(&["doctor", &r]),
        s(&["--help"]),
        s(&["--version"]),
    ]
}

#[test]
fn a_full_or_closed_stdout_is_an_error_or_a_quiet_exit_never_a_panic() {
    let d = empty_dir("stdout");
    for args in printing_commands(&d) {
        // A full disk: one line on stderr, exit status 1.
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(&args).stdout(full).output().unwrap();
        assert_clean_failure(&o, 1, "cannot write to stdout");
        assert_eq!(stderr(&o).lines().count(), 1, "{args:?}: {}", stderr(&o));
        // A pipe whose reader is gone before anything is written: quiet, status 141.
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(&args).stdout(writer).output().unwrap();
        assert_eq!(o.status.code(), Some(141), "{args:?}: {}", stderr(&o));
        assert_eq!(stderr(&o), "", "{args:?}");
    }
}

#[test]
fn nonsense_in_the_observer_arguments_is_an_error_naming_it() {
    let d = empty_dir("nonsense");
    let input = d.join("in.mcap");
    simulated(&input);
    let out = d.join("out.mcap");
    let replay = |config: &str| {
        let path = d.join("config.json");
        std::fs::write(&path, config).unwrap();
        clutch(&["replay", input.to_str().unwrap(), "--out", out.to_str().unwrap(), "--config", path.to_str().unwrap()])
    };
    for (config, needle) in [
        // Unknown keys, at every level.
        (r#"{"theta_0": [1, 1], "D0": 5000}"#, "unknown field `theta_0`"),
        (r#"{"gains": {"l_yy": 3}}"#, "unknown field `l_yy`"),
        (r#"{"params": {"mass": 3}}"#, "unknown field `mass`"),
        (r#"{"input": {"margin": 0.001, "stale": 3}}"#, "unknown field `stale`"),
        (r#"{"schedule": {"lo": 0.003, "hi": 0.006, "factor": 30, "width": 1}}"#, "unknown field `width`"),
        (r#"{"gating": {"travel": {"window": 60, "min_travel": 5e-5, "max": 1}}}"#, "unknown field `max`"),
        (r#"{"observers": [{"name": "a", "confg": {}}]}"#, "unknown field `confg`"),
        (r#"{"observers": [{"name": "a"}], "extra": 1}"#, "unknown field `extra`"),
        // Duplicate names.
        (r#"{"observers": [{"name": "a"}, {"name": "a", "config": {"order": "reduced"}}]}"#, "\"a\" is given twice"),
        // Gains and parameters outside their documented ranges, numbers in their shortest form.
        (r#"{"gains": {"l_y": 1e300}}"#, "l_y = 1e300 must be finite and in [0, 1e6]"),
        (r#"{"gains": {"gamma_d": 1e13}}"#, "gamma_d = 1e13"),
        (r#"{"gains": {"gamma": [[1e7, 0], [0, 1]]}}"#, "gamma = 1e7"),
        (r#"{"gains": {"l_v": 3e5}}"#, "l_v = 300000 is too large for the sub-step h = 0.0002 s"),
        (r#"{"params": {"m": 1e6}}"#, "m = 1e6 outside [0.001, 1000]"),
        (r#"{"params": {"p_0": 1e300}}"#, "p_0 = 1e300"),
    ] {
        let o = replay(config);
        assert_clean_failure(&o, 1, needle);
        assert!(!out.exists(), "{config}");
    }
    // The Lyapunov proof's gains pass at the paper's ten sub-steps; at the default's five,
    // l_y h = 3 is refused, naming the way out.
    let proof = r#""gains": {"l_y": 15000, "gamma": [[0.1, 0.03], [0.03, 0.2]]}"#;
    let o = replay(&format!(r#"{{{proof}, "discretisation": {{"interval": {{"substeps": 10}}}}}}"#));
    assert!(o.status.success(), "{}", stderr(&o));
    let o = replay(&format!("{{{proof}}}"));
    assert_clean_failure(&o, 1, "l_y = 15000 is too large for the sub-step h = 0.0002 s");
    assert!(stderr(&o).contains("raise discretisation.substeps"), "{}", stderr(&o));
    let (i, o) = (input.to_str().unwrap(), out.to_str().unwrap());
    // A whole configuration as Python's Config.to_json() writes it, its order included:
    // `config` is that configuration, alone by default.
    let whole = d.join("whole.json");
    let mut reduced = serde_json::to_value(clutch_observer::Config::<f64>::default()).unwrap();
    reduced["order"] = "reduced".into();
    std::fs::write(&whole, reduced.to_string()).unwrap();
    let run = clutch(&["replay", i, "--out", o, "--config", whole.to_str().unwrap(), "-q"]);
    assert!(run.status.success(), "{}", stderr(&run));
    let cols = clutch_recording::read_columns(o).unwrap();
    assert_eq!(cols.estimates.keys().collect::<Vec<_>>(), ["config"]);
    assert!(cols.metadata["observer.config"]["order"].contains("reduced"), "{:?}", cols.metadata["observer.config"]);
    // A file of one configuration that no name uses would be ignored: refused.
    let unused =
        clutch(&["replay", i, "--out", o, "--config", whole.to_str().unwrap(), "--observers", "default,paper"]);
    assert_clean_failure(&unused, 1, "none of --observers default,paper is one of them");
    assert_clean_failure(
        &clutch(&["replay", i, "--out", o, "--observers", "default,default"]),
        1,
        "\"default\" is given twice",
    );
    let named = d.join("named.json");
    std::fs::write(&named, r#"{"observers": [{"name": "a"}]}"#).unwrap();
    for flag in [["--observers", "default"], ["--d0", "5000"], ["--theta0", "1,1"]] {
        let o = clutch(&[&["replay", i, "--out", o, "--config", named.to_str().unwrap()][..], &flag[..]].concat());
        assert_clean_failure(&o, 1, &format!("so {} cannot be given too", flag[0]));
    }
}

#[test]
fn report_windows_and_times_outside_the_data_are_refused_or_warned() {
    let d = empty_dir("window");
    let rec = d.join("rec.mcap");
    // 1 s of data, 0 to 1 s.
    simulated(&rec);
    let r = rec.to_str().unwrap();
    // Outside the data, or empty: an error, and nothing on stdout.
    for (window, needle) in [("30,40", "lies outside the measurements (0 to 1 s)"), ("-5,-1", "lies outside")] {
        let o = clutch(&["report", r, "--window", window]);
        assert_clean_failure(&o, 1, needle);
        assert_eq!(stdout(&o), "");
    }
    for window in ["0.5,0.5", "0.8,0.2"] {
        assert_clean_failure(&clutch(&["report", r, "--window", window]), 1, "the start must be before the end");
    }
    // Partly outside: the report, and a warning saying what Table V covers.
    let o = clutch(&["report", r, "--window", "0.5,10"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("warning: window 0.5,10 s reaches past") && stderr(&o).contains("covers 0.5 to 1 s"));
    // Times: not a number is a usage error naming it; a time without estimates a warning.
    assert_clean_failure(&clutch(&["report", r, "--times", "0,nan"]), 2, "'nan'");
    let o = clutch(&["report", r, "--times", "0,0.5,1000", "--json"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("--times 1000: no estimate at 1000 s"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("--times 0.5"), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_str(&stdout(&o)).unwrap();
    assert_eq!(v["channels"][0]["params_at"].as_array().unwrap().len(), 2);
    // The default times are only those inside the recording: no warning.
    let o = clutch(&["report", r]);
    assert!(o.status.success() && stderr(&o).is_empty(), "{}", stderr(&o));
}

#[test]
fn doctor_accepts_another_schema_name_with_the_documented_fields() {
    let d = empty_dir("schema-name");
    let path = d.join("acme.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema = br#"{"type": "object", "properties": {"t": {"type": "number"}, "position": {"type": "number"},
                      "u_supp": {"type": "number"}, "u_ex": {"type": "number"}}}"#;
    let schema = w.add_schema("acme.ClutchSample", "jsonschema", schema).unwrap();
    let channel = w.add_channel(schema, "/measurements", "json", &Default::default()).unwrap();
    for i in 0..50u32 {
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: i, log_time: 0, publish_time: 0 };
        let m = format!(r#"{{"t": {}, "position": 0.001, "u_supp": 0.5, "u_ex": 0}}"#, f64::from(i) * 1e-3);
        w.write_to_known_channel(&header, m.as_bytes()).unwrap();
    }
    w.finish().unwrap();
    let o = clutch(&["doctor", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stdout(&o));
    assert!(stdout(&o).contains("note: /measurements has schema \"acme.ClutchSample\""), "{}", stdout(&o));
}

#[test]
fn a_replay_of_damaged_metadata_carries_none_of_it_and_says_so() {
    let d = empty_dir("metadata");
    let input = d.join("in.mcap");
    simulated(&input);
    let bytes = std::fs::read(&input).unwrap();
    let find = |needle: &[u8]| bytes.windows(needle.len()).position(|w| w == needle).unwrap();
    let (i, o) = (d.join("damaged.mcap"), d.join("out.mcap"));
    // One flip in the epoch, one in the true parameters: each would flow into the output.
    for (what, at) in [("epoch_ns", find(b"1767225600000000000") + 9), ("truth_params", find(b"truth_params") + 40)] {
        let mut damaged = bytes.clone();
        damaged[at] ^= 0x01;
        std::fs::write(&i, &damaged).unwrap();
        let r = clutch(&["replay", i.to_str().unwrap(), "--out", o.to_str().unwrap(), "-q"]);
        assert_clean_failure(&r, 1, "input damaged");
        // Beside --out, which was never written.
        let kept = d.join("out.damaged.mcap");
        assert!(stderr(&r).contains(kept.to_str().unwrap()) && !o.exists(), "{}", stderr(&r));
        let doc = clutch(&["doctor", kept.to_str().unwrap()]);
        assert_clean_failure(&doc, 1, "is not healthy");
        assert!(stdout(&doc).contains("made by replaying a damaged input"), "{what}: {}", stdout(&doc));
        let cols = clutch_recording::read_columns(&kept).unwrap();
        std::fs::remove_file(&kept).unwrap();
        assert!(!cols.metadata.contains_key("truth_params") && !cols.metadata.contains_key("scenario"), "{what}");
        assert_eq!(cols.metadata["clutch"]["epoch_ns"], "1767225600000000000", "{what}");
        assert_eq!(cols.measurements.t.len(), 1001, "{what}");
        // The damaged input itself is reported, metadata first.
        let doc = clutch(&["doctor", i.to_str().unwrap()]);
        assert!(stdout(&doc).contains("problem: metadata: the metadata records read have CRC"), "{}", stdout(&doc));
    }
}

/// A JSON value without its wall times and thread count (the only fields that may differ
/// between two runs of a study).
fn without_timing(mut v: serde_json::Value) -> serde_json::Value {
    if let Some(o) = v.as_object_mut() {
        o.remove("wall_s");
        o.remove("threads");
        for value in o.values_mut() {
            *value = without_timing(value.take());
        }
    } else if let Some(a) = v.as_array_mut() {
        for value in a.iter_mut() {
            *value = without_timing(value.take());
        }
    }
    v
}

#[test]
fn study_runs_a_grid_writes_markdown_and_json_and_ignores_the_thread_count() {
    let d = empty_dir("study");
    let run = |threads: &str, tag: &str| {
        let (md, json) = (d.join(format!("{tag}.md")), d.join(format!("{tag}.json")));
        let o = clutch(&[
            "study",
            "--scenarios",
            "clean,realistic-sensor",
            "--seeds",
            "1-2",
            "--duration",
            "3",
            "--observers",
            "default,default_reduced",
            "--threads",
            threads,
            "--out",
            md.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
        assert!(stderr(&o).contains("study: 4/4 runs"), "progress: {}", stderr(&o));
        let text = stdout(&o);
        assert!(
            text.contains("Table V over 2 seeds") && text.contains("| realistic-sensor | default_reduced |"),
            "{text}"
        );
        assert_eq!(std::fs::read_to_string(&md).unwrap(), text);
        let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
        assert_eq!(v["runs"].as_array().unwrap().len(), 4);
        assert_eq!(v["seeds"], serde_json::json!([1, 2]));
        v
    };
    let one = run("1", "one");
    let two = run("2", "two");
    assert_eq!(one["threads"], 1);
    assert_eq!(two["threads"], 2);
    assert_eq!(without_timing(one), without_timing(two));
    // Without observers named: the paper's four and the default from both initial conditions.
    let o = clutch(&["study", "--scenarios", "clean", "--seeds", "3", "--duration", "2", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    for name in ["paper", "paper_reduced_ic2", "default", "default_ic2"] {
        assert!(stdout(&o).contains(&format!("| clean | {name} |")), "{name}: {}", stdout(&o));
    }
    // Recordings on request, one per run.
    let rec = d.join("recordings");
    let o = clutch(&[
        "study",
        "--scenarios",
        "clean",
        "--seeds",
        "1,2",
        "--duration",
        "1",
        "--observers",
        "default",
        "--record-dir",
        rec.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(names(&rec), ["clean-seed1.mcap", "clean-seed2.mcap"]);
}

#[test]
fn study_arguments_are_checked_before_anything_runs() {
    let d = empty_dir("study-errors");
    let md = d.join("t.md");
    let base = ["study", "--duration", "1", "--observers", "default"];
    let with = |extra: &[&str]| {
        let mut args: Vec<&str> = base.to_vec();
        args.extend_from_slice(extra);
        clutch(&args)
    };
    assert_clean_failure(&with(&["--seeds", "3-1"]), 2, "after the last");
    assert_clean_failure(&with(&["--seeds", "1,1"]), 2, "given twice");
    assert_clean_failure(&with(&["--seeds", "x"]), 2, "seed");
    assert_clean_failure(&with(&["--scenarios", "moon"]), 1, "unknown scenario part");
    assert_clean_failure(&with(&["--scenarios", "clean,clean"]), 1, "used twice");
    assert_clean_failure(&with(&["--scenarios", "clean@kalman"]), 1, "kalman");
    assert_clean_failure(&with(&["--threads", "0"]), 1, "at least one thread");
    assert_clean_failure(
        &with(&["--out", md.to_str().unwrap(), "--json", md.to_str().unwrap()]),
        1,
        "is the file of --out",
    );
    assert!(names(&d).is_empty(), "{:?}", names(&d));
}

#[test]
fn study_without_observers_records_a_fleet() {
    // `--observers none --record-dir`: a folder of recordings (measurements and truth) to
    // replay later, as a fleet is made; nothing is scored, and the output says so.
    let d = empty_dir("study-none");
    let rec = d.join("fleet");
    let json = d.join("study.json");
    let o = clutch(&[
        "study",
        "--scenarios",
        "clean,realistic",
        "--seeds",
        "1-2",
        "--duration",
        "2",
        "--observers",
        "none",
        "--record-dir",
        rec.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("No observer was scored") && !text.contains("Table V"), "{text}");
    assert!(stderr(&o).contains("4 recordings"), "{}", stderr(&o));
    assert_eq!(names(&rec), ["clean-seed1.mcap", "clean-seed2.mcap", "realistic-seed1.mcap", "realistic-seed2.mcap"]);
    for name in names(&rec) {
        let path = rec.join(&name);
        let o = clutch(&["doctor", path.to_str().unwrap()]);
        let report = stdout(&o);
        assert!(o.status.success(), "{name}: {report}{}", stderr(&o));
        assert!(report.contains("/measurements") && report.contains("/truth"), "{name}: {report}");
        assert!(!report.contains("/estimate/"), "{name}: {report}");
        let columns = clutch_recording::read_columns(&path).unwrap();
        assert_eq!(columns.measurements.t.len(), 2001, "{name}");
        assert_eq!(columns.truth.t.len(), 2001, "{name}");
        assert!(columns.estimates.is_empty(), "{name}");
    }
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    assert_eq!(v["runs"].as_array().unwrap().len(), 4);
    assert!(v["summary"].as_array().unwrap().is_empty());
    // The seeds are the seeds of a study with observers: the same measurements.
    let with = d.join("with");
    let o = clutch(&[
        "study",
        "--scenarios",
        "clean",
        "--seeds",
        "2",
        "--duration",
        "2",
        "--observers",
        "default",
        "--record-dir",
        with.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let measurements = |p: PathBuf| clutch_recording::read_columns(p).unwrap().measurements;
    assert_eq!(measurements(rec.join("clean-seed2.mcap")), measurements(with.join("clean-seed2.mcap")));
    // Without a folder there is nothing to do.
    let o = clutch(&["study", "--scenarios", "clean", "--seeds", "1", "--duration", "1", "--observers", "none"]);
    assert_clean_failure(&o, 1, "--record-dir");
}

#[test]
fn simulate_with_observer_feedback_reports_both_trackings() {
    let d = empty_dir("feedback");
    let out = d.join("fed.mcap");
    // Started at the truth with a tight prior, as an ECU starts from its stored
    // calibration and its confidence in it: 6 s are too short for the least squares to
    // converge from a wide prior with the position estimate fed back.
    let stored = d.join("stored.json");
    std::fs::write(
        &stored,
        r#"{"adaptation": {"least_squares": {"prior": [0.4, 0.5, 200, 30]}}, "theta0": [4, 5], "d0": 2000}"#,
    )
    .unwrap();
    let stored = stored.to_str().unwrap();
    let o = clutch(&[
        "simulate",
        "--scenario",
        "clean",
        "--duration",
        "6",
        "--observers",
        "config",
        "--feedback",
        "config",
        "--config",
        stored,
        "--out",
        out.to_str().unwrap(),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert!(text.contains("controller fed     observer config"), "{text}");
    assert!(text.contains("true feedback") && !text.contains("UNSTABLE"), "{text}");
    assert!(clutch(&["doctor", out.to_str().unwrap()]).status.success());
    // Without a recording too, and with the position estimate.
    let with_position = |config: Option<&str>| {
        // With a file of one configuration, its observer is called `config`.
        let (name, fed) = if config.is_some() { ("config", "config:y_hat") } else { ("default", "default:y_hat") };
        let mut args =
            vec!["simulate", "--scenario", "clean", "--duration", "3", "--observers", name, "--feedback", fed];
        if let Some(c) = config {
            args.extend(["--config", c]);
        }
        args.push("-q");
        clutch(&args)
    };
    let o = with_position(Some(stored));
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains("observer config, y_hat"), "{}", stdout(&o));
    // A loop that does not settle is reported, with exit status 1: the position estimate
    // fed back for 3 s from the default's start (10, 10), 50 with its wide prior.
    let o = with_position(None);
    assert!(stdout(&o).contains("UNSTABLE"), "{}", stdout(&o));
    assert_clean_failure(&o, 1, "went unstable");
    // The fed observer must be among those run.
    assert_clean_failure(
        &clutch(&["simulate", "--duration", "1", "--observers", "default", "--feedback", "default_reduced"]),
        1,
        "not among the observers",
    );
    assert_clean_failure(&clutch(&["simulate", "--duration", "1", "--feedback", "default:x"]), 1, "not a position");
}

#[test]
fn measurements_only_recordings_and_both_encodings() {
    let d = empty_dir("logger");
    let p = |n: &str| d.join(n).to_str().unwrap().to_owned();
    // `--observers none`: measurements and truth only, as a logger (plus the simulator) writes.
    let o = clutch(&["simulate", "--duration", "3", "--observers", "none", "--out", &p("log.mcap"), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let o = clutch(&["doctor", &p("log.mcap")]);
    let text = stdout(&o);
    assert!(o.status.success() && text.contains("/measurements") && !text.contains("/estimate/"), "{text}");
    let o = clutch(&["simulate", "--observers", "none", "--d0", "5", "--duration", "1"]);
    assert_clean_failure(&o, 1, "--observers none runs no observer");
    // The same run in JSON: readable, larger, the same measurements; replays of either give the
    // same estimates.
    let o = clutch(&[
        "simulate",
        "--duration",
        "3",
        "--observers",
        "none",
        "--encoding",
        "json",
        "--out",
        &p("log.json.mcap"),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let (pb, js) =
        (std::fs::metadata(p("log.mcap")).unwrap().len(), std::fs::metadata(p("log.json.mcap")).unwrap().len());
    // Measured 1.42x (the 16-byte message index of every message is the same in both).
    assert!(js > pb * 13 / 10, "json {js} B, protobuf {pb} B");
    for (input, out) in [("log.mcap", "a.mcap"), ("log.json.mcap", "b.mcap")] {
        let o = clutch(&["replay", &p(input), "--out", &p(out), "--observers", "default", "-q"]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let (a, b) =
        (clutch_recording::read_columns(p("a.mcap")).unwrap(), clutch_recording::read_columns(p("b.mcap")).unwrap());
    assert_eq!(a.measurements, b.measurements);
    assert_eq!(a.estimates, b.estimates);
    assert_eq!(a.estimates["default"].t.len(), 3001);
    let measurements = |path: String| clutch_recording::read_columns(path).unwrap().measurements;
    // A replay without observers re-encodes: JSON in, protobuf out, the same measurements.
    let o = clutch(&["replay", &p("log.json.mcap"), "--out", &p("c.mcap"), "--observers", "none", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert_eq!(measurements(p("c.mcap")), measurements(p("log.json.mcap")));
    let o = clutch(&["simulate", "--encoding", "cbor", "--duration", "1"]);
    assert_clean_failure(&o, 2, "unknown encoding \"cbor\"");
}

#[test]
fn replay_of_a_fleet_lists_every_file_and_never_stops_at_a_bad_one() {
    let d = empty_dir("fleet");
    let runs = d.join("runs");
    std::fs::create_dir_all(runs.join("day2")).unwrap();
    for (k, name) in [(1, "runs/a.mcap"), (2, "runs/day2/b.mcap"), (3, "runs/c.mcap")] {
        let seed = k.to_string();
        let o = clutch(&[
            "simulate",
            "--duration",
            "11",
            "--seed",
            &seed,
            "--observers",
            "none",
            "--out",
            d.join(name).to_str().unwrap(),
            "-q",
        ]);
        assert!(o.status.success(), "{}", stderr(&o));
    }
    let a = std::fs::read(runs.join("a.mcap")).unwrap();
    std::fs::write(runs.join("d-cut.mcap"), &a[..a.len() / 2]).unwrap();
    std::fs::write(runs.join("notes.txt"), "not a recording").unwrap();
    let out = d.join("out");
    let (md, js) = (d.join("summary.md"), d.join("summary.json"));
    let args = |threads: &str, out: &Path| {
        vec![
            "replay".to_owned(),
            runs.to_str().unwrap().to_owned(),
            d.join("missing.mcap").to_str().unwrap().to_owned(),
            "--out-dir".to_owned(),
            out.to_str().unwrap().to_owned(),
            "--observers".to_owned(),
            "default,default_reduced".to_owned(),
            "--threads".to_owned(),
            threads.to_owned(),
            "--summary".to_owned(),
            md.to_str().unwrap().to_owned(),
            "--json".to_owned(),
            js.to_str().unwrap().to_owned(),
            "-q".to_owned(),
        ]
    };
    let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(args("2", &out)).output().unwrap();
    // Exit 1 (two bad files), after replaying the rest and writing the summary.
    assert_clean_failure(&o, 1, "2 of 5 files were damaged or could not be replayed");
    assert_eq!(names(&out), ["a.mcap", "b.mcap", "c.mcap", "d-cut.damaged.mcap"]);
    let text = stdout(&o);
    assert_eq!(std::fs::read_to_string(&md).unwrap(), text);
    assert!(text.contains("Replayed 5 files on 2 threads") && text.contains("3 ok, 1 damaged"), "{text}");
    assert!(text.contains("| default |") && text.contains("missing.mcap (failed)"), "{text}");
    let v: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(&js).unwrap()).unwrap();
    assert_eq!((v["files"].as_u64(), v["ok"].as_u64(), v["failed"].as_u64()), (Some(5), Some(3), Some(1)));
    let rows = v["rows"].as_array().unwrap();
    assert_eq!(rows.len(), 3 * 2 + 2 + 1);
    let ok =
        rows.iter().find(|r| r["file"].as_str().unwrap().ends_with("c.mcap") && r["observer"] == "default").unwrap();
    assert!(ok["mean_vs_true_kpa"].as_f64().unwrap() > 0.0 && ok["theta_hat_1"].as_f64().is_some(), "{ok}");
    // One thread gives the same outputs, byte for byte.
    let one = d.join("one");
    let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(args("1", &one)).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    for name in ["a.mcap", "b.mcap", "c.mcap", "d-cut.damaged.mcap"] {
        assert_eq!(std::fs::read(out.join(name)).unwrap(), std::fs::read(one.join(name)).unwrap(), "{name}");
    }
    // Again over an existing output of the damaged input: it stays as it was.
    std::fs::write(out.join("d-cut.mcap"), "older").unwrap();
    let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(args("2", &out)).output().unwrap();
    assert_eq!(o.status.code(), Some(1));
    assert_eq!(std::fs::read(out.join("d-cut.mcap")).unwrap(), b"older");
    assert!(out.join("d-cut.damaged-2.mcap").exists(), "{:?}", names(&out));
    // Refused before anything runs: two inputs of one name, --out with many inputs.
    let o = clutch(&[
        "replay",
        runs.join("a.mcap").to_str().unwrap(),
        out.join("a.mcap").to_str().unwrap(),
        "--out-dir",
        d.join("x").to_str().unwrap(),
    ]);
    assert_clean_failure(&o, 1, "would both write");
    assert!(!d.join("x").exists());
    let o = clutch(&[
        "replay",
        runs.join("a.mcap").to_str().unwrap(),
        runs.join("c.mcap").to_str().unwrap(),
        "--out",
        d.join("y.mcap").to_str().unwrap(),
    ]);
    assert_clean_failure(&o, 1, "--out takes one input");
    let o = clutch(&["replay", runs.to_str().unwrap(), "--out-dir", d.join("z").to_str().unwrap(), "--threads", "0"]);
    assert_clean_failure(&o, 1, "--threads: threads must be at least 1");
    assert!(!d.join("z").exists());
}

#[test]
fn fleet_summaries_never_overwrite_an_input_an_output_or_each_other() {
    let d = empty_dir("fleet-summary");
    let input = d.join("in.mcap");
    simulated(&input);
    let original = std::fs::read(&input).unwrap();
    std::os::unix::fs::symlink("in.mcap", d.join("soft.mcap")).unwrap();
    let o_dir = d.join("o");
    let (i, o) = (input.to_str().unwrap(), o_dir.to_str().unwrap());
    let out_of_input = o_dir.join("in.mcap");
    let cases: [(&[&str], &str); 6] = [
        (&["--out-dir", o, "--json", i], "--json"),
        (&["--out-dir", ".", "--summary", "in.mcap"], "the input"),
        (&["--out-dir", o, "--summary", "./soft.mcap"], "the input"),
        (&["--out-dir", o, "--json", out_of_input.to_str().unwrap()], "the output"),
        (&["--out-dir", o, "--summary", "x.md", "--json", "./x.md"], "the file of --summary"),
        (&["--out-dir", "o", "--summary", "o/../o/in.mcap"], "the output"),
    ];
    for (args, needle) in cases {
        let out = clutch_in(&d, &[&["replay", "in.mcap", "-q"][..], args].concat());
        assert_clean_failure(&out, 1, needle);
        assert_eq!(std::fs::read(&input).unwrap(), original, "{args:?} changed the input");
        assert_eq!(names(&d), ["in.mcap", "soft.mcap"], "{args:?} wrote something");
    }
    // The options of a fleet without one are a usage error, not silently ignored.
    for option in [&["--summary", "s.md"][..], &["--json", "s.json"], &["--threads", "2"]] {
        let out = clutch_in(&d, &[&["replay", "in.mcap", "--out", "r.mcap", "-q"][..], option].concat());
        assert_clean_failure(&out, 2, "applies to a fleet replay only");
        assert_eq!(names(&d), ["in.mcap", "soft.mcap"], "{option:?} wrote something");
    }
    // Names of their own are fine.
    let out = clutch_in(&d, &["replay", "in.mcap", "--out-dir", "o", "--summary", "s.md", "--json", "s.json", "-q"]);
    assert!(out.status.success(), "{}", stderr(&out));
    assert_eq!(names(&d), ["in.mcap", "o", "s.json", "s.md", "soft.mcap"]);
}

#[test]
fn failed_commands_never_replace_an_existing_output() {
    let d = empty_dir("replaced-on-success");
    let input = d.join("in.mcap");
    simulated(&input);
    let old = d.join("old.mcap");
    std::fs::write(&old, "an older output").unwrap();
    let (i, p) = (input.to_str().unwrap(), old.to_str().unwrap());
    let unchanged = |what: &str, extra: &[&str]| {
        assert_eq!(std::fs::read(&old).unwrap(), b"an older output", "{what} replaced --out");
        let mut want: Vec<String> = ["in.mcap", "old.mcap"].iter().chain(extra).map(|s| s.to_string()).collect();
        want.sort();
        assert_eq!(names(&d), want, "{what}");
    };
    // A full stdout and a closed one, for a replay and a simulation.
    let replay = ["replay", i, "--out", p, "-q"];
    let simulate = ["simulate", "--duration", "1", "--scenario", "clean", "--out", p, "-q"];
    for args in [&replay[..], &simulate] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(args).stdout(full).output().unwrap();
        assert_clean_failure(&o, 1, "cannot write to stdout");
        unchanged(&format!("{args:?} into /dev/full"), &[]);
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).args(args).stdout(writer).output().unwrap();
        assert_eq!(o.status.code(), Some(141), "{args:?}: {}", stderr(&o));
        unchanged(&format!("{args:?} into a closed pipe"), &[]);
    }
    // An unstable loop (the position estimate fed back from far off, 3 s): its recording is
    // kept beside --out, under a name of its own.
    let unstable = ["--observers", "default", "--feedback", "default:y_hat", "--theta0", "4,5", "--d0", "2000"];
    let o = clutch(&[&["simulate", "--duration", "3", "--out", p, "-q"][..], &unstable].concat());
    assert_clean_failure(&o, 1, "went unstable");
    assert!(stderr(&o).contains("old.unstable.mcap") && stderr(&o).contains("--out was left as it was"));
    unchanged("an unstable simulation", &["old.unstable.mcap"]);
    assert!(clutch(&["doctor", d.join("old.unstable.mcap").to_str().unwrap()]).status.success());
    // A damaged input: what could be read goes beside --out, never over a file there.
    let bytes = std::fs::read(&input).unwrap();
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &bytes[..bytes.len() * 2 / 3]).unwrap();
    std::fs::write(d.join("old.damaged.mcap"), "someone else's").unwrap();
    let o = clutch(&["replay", cut.to_str().unwrap(), "--out", p, "-q"]);
    assert_clean_failure(&o, 1, "input damaged: --out was left as it was");
    assert!(stderr(&o).contains("old.damaged-2.mcap"), "{}", stderr(&o));
    assert!(stdout(&o).contains("into a file beside"), "{}", stdout(&o));
    unchanged("a damaged input", &["cut.mcap", "old.damaged-2.mcap", "old.damaged.mcap", "old.unstable.mcap"]);
    assert_eq!(std::fs::read(d.join("old.damaged.mcap")).unwrap(), b"someone else's");
    let doc = clutch(&["doctor", d.join("old.damaged-2.mcap").to_str().unwrap()]);
    assert!(stdout(&doc).contains("made by replaying a damaged input"), "{}", stdout(&doc));
    // Success replaces it.
    assert!(clutch(&replay).status.success());
    assert_ne!(std::fs::read(&old).unwrap(), b"an older output");
}

#[test]
fn every_output_of_study_and_reproduce_is_planned_and_replaced_only_on_success() {
    let d = empty_dir("output-plan");
    let run = |args: &[&str]| clutch_in(&d, args);
    let study = ["study", "--seeds", "1", "--duration", "1", "--observers", "default", "-q"];
    let with = |extra: &[&str]| run(&[&study[..], extra].concat());
    // No output may be another, however it is spelt; nothing is created on a refusal.
    let clashes = [
        (
            ["--record-dir", "rec", "--out", "rec/realistic-seed1.mcap"],
            "is the file of the recording of realistic seed 1",
        ),
        (["--record-dir", "rec", "--json", "./rec/../rec/realistic-seed1.mcap"], "is the file of the recording"),
        (["--out", "t.md", "--json", "./t.md"], "is the file of --out t.md"),
    ];
    for (extra, said) in clashes {
        assert_clean_failure(&with(&extra), 1, said);
        assert!(names(&d).is_empty(), "{extra:?}: {:?}", names(&d));
    }
    // Options of a mode the command is not in are usage errors.
    assert_clean_failure(&with(&["--encoding", "json"]), 2, "--record-dir");
    assert_clean_failure(&run(&["simulate", "--duration", "1", "--encoding", "json"]), 2, "--out");
    // A study or a reproduction whose tables cannot be printed replaces none of its files.
    std::fs::create_dir(d.join("rec")).unwrap();
    std::fs::create_dir(d.join("repro")).unwrap();
    let old = [("rec/realistic-seed1.mcap", "old recording"), ("t.md", "old tables"), ("t.json", "old json")];
    let old_repro = [("repro/realistic.mcap", "old"), ("repro/report.md", "old"), ("repro/report.json", "old")];
    for (name, text) in old.iter().chain(&old_repro) {
        std::fs::write(d.join(name), text).unwrap();
    }
    let unchanged = |what: &str| {
        for (name, text) in old.iter().chain(&old_repro) {
            assert_eq!(std::fs::read_to_string(d.join(name)).unwrap(), *text, "{what} replaced {name}");
        }
        assert_eq!(names(&d.join("rec")), ["realistic-seed1.mcap"], "{what}");
        assert_eq!(names(&d.join("repro")), ["realistic.mcap", "report.json", "report.md"], "{what}");
    };
    let full_study: Vec<&str> = [&study[..], &["--record-dir", "rec", "--out", "t.md", "--json", "t.json"]].concat();
    let repro = ["reproduce", "--duration", "1", "--out-dir", "repro", "-q"];
    for args in [&full_study[..], &repro] {
        let full = std::fs::OpenOptions::new().write(true).open("/dev/full").unwrap();
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).current_dir(&d).args(args).stdout(full).output().unwrap();
        assert_clean_failure(&o, 1, "cannot write to stdout");
        unchanged(&format!("{args:?} into /dev/full"));
        let (reader, writer) = std::io::pipe().unwrap();
        drop(reader);
        let o = Command::new(env!("CARGO_BIN_EXE_clutch")).current_dir(&d).args(args).stdout(writer).output().unwrap();
        assert_eq!(o.status.code(), Some(141), "{args:?}: {}", stderr(&o));
        unchanged(&format!("{args:?} into a closed pipe"));
    }
    // Success replaces them all.
    assert!(run(&full_study).status.success());
    assert!(run(&repro).status.success());
    for (name, text) in old.iter().chain(&old_repro) {
        assert_ne!(std::fs::read_to_string(d.join(name)).unwrap_or_default(), *text, "{name} was not replaced");
    }
    assert!(clutch_in(&d, &["doctor", "rec/realistic-seed1.mcap"]).status.success());
    assert!(clutch_in(&d, &["doctor", "repro/realistic.mcap"]).status.success());
}

/// CRC-32 (IEEE), as MCAP stores it.
fn crc32(bytes: &[u8]) -> u32 {
    let mut crc = !0u32;
    for &b in bytes {
        crc ^= u32::from(b);
        for _ in 0..8 {
            crc = if crc & 1 == 1 { (crc >> 1) ^ 0xEDB8_8320 } else { crc >> 1 };
        }
    }
    !crc
}

/// The offset of the first record with `opcode` after the leading magic.
fn record_at(bytes: &[u8], opcode: u8) -> usize {
    let mut at = 8;
    while bytes[at] != opcode {
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    at
}

/// 500 JSON measurements on a `/measurements` channel of another writer, and the end of
/// its file.
fn json_measurements<W: std::io::Write + std::io::Seek>(w: &mut mcap::Writer<W>) {
    let channel = w.add_channel(0, "/measurements", "json", &Default::default()).unwrap();
    for i in 0..500u32 {
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: i, log_time: i.into(), publish_time: 0 };
        let m = format!(r#"{{"t": {}, "position": 0.001, "u_supp": 0.5, "u_ex": 0}}"#, f64::from(i) * 1e-3);
        w.write_to_known_channel(&header, m.as_bytes()).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn files_without_crcs_are_said_to_be_unchecked_and_metadata_damage_fails_every_command() {
    let d = empty_dir("crcs");
    // Another writer's file without any CRC: read, and said on stderr.
    let path = d.join("no-crcs.mcap");
    let options = mcap::WriteOptions::new()
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false);
    let mut w = options.clone().create(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    json_measurements(&mut w);
    let p = path.to_str().unwrap();
    let out = d.join("out.mcap");
    for args in [&["report", p][..], &["replay", p, "--out", out.to_str().unwrap(), "-q"]] {
        let o = clutch(args);
        assert!(o.status.success(), "{args:?}: {}", stderr(&o));
        assert!(stderr(&o).contains("stores no CRC over its messages (0 everywhere)"), "{args:?}: {}", stderr(&o));
        // It has no metadata at all: nothing to warn about.
        assert!(!stderr(&o).contains("could not be verified"), "{args:?}: {}", stderr(&o));
    }
    // Ours are checked: no such warning.
    let input = d.join("in.mcap");
    simulated(&input);
    let o = clutch(&["report", input.to_str().unwrap()]);
    assert!(o.status.success() && !stderr(&o).contains("CRC"), "{}", stderr(&o));
    // Our metadata (its own CRC verified) in a file whose messages no CRC covers: still said,
    // as the metadata's CRC does not protect the messages.
    let with_md = d.join("no-crcs-our-metadata.mcap");
    let ours = std::fs::read(&input).unwrap();
    let summary = mcap::Summary::read(&ours).unwrap().unwrap();
    let mut w = options.create(std::io::BufWriter::new(std::fs::File::create(&with_md).unwrap())).unwrap();
    for index in &summary.metadata_indexes {
        w.write_metadata(&mcap::read::metadata(&ours, index).unwrap()).unwrap();
    }
    json_measurements(&mut w);
    let o = clutch(&["report", with_md.to_str().unwrap()]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("stores no CRC over its messages"), "{}", stderr(&o));
    // One flip in the metadata, the data section CRC recomputed: only the metadata's own
    // CRC notices, and every command fails on it alike.
    let mut bytes = std::fs::read(&input).unwrap();
    let at = bytes.windows(12).position(|w| w == b"truth_params").unwrap() + 40;
    bytes[at] ^= 0x01;
    let data_end = record_at(&bytes, 0x0f);
    let crc = crc32(&bytes[..data_end]);
    bytes[data_end + 9..data_end + 13].copy_from_slice(&crc.to_le_bytes());
    let damaged = d.join("metadata.mcap");
    std::fs::write(&damaged, &bytes).unwrap();
    let m = damaged.to_str().unwrap();
    let replayed = d.join("replayed.mcap");
    for (args, needle) in [
        (&["doctor", m][..], "is not healthy"),
        (&["report", m], "damaged file, reported up to the damage: metadata:"),
        (&["replay", m, "--out", replayed.to_str().unwrap(), "-q"], "input damaged"),
    ] {
        assert_clean_failure(&clutch(args), 1, needle);
    }
    assert!(!replayed.exists() && d.join("replayed.damaged.mcap").exists());
}

#[test]
fn report_names_a_folder_and_a_cut_file_as_what_they_are() {
    let d = empty_dir("report-messages");
    let input = d.join("in.mcap");
    simulated(&input);
    assert_clean_failure(&clutch(&["report", d.to_str().unwrap()]), 1, "is a directory");
    let cut = d.join("cut.mcap");
    std::fs::write(&cut, &std::fs::read(&input).unwrap()[..100]).unwrap();
    let o = clutch(&["report", cut.to_str().unwrap()]);
    assert_clean_failure(&o, 1, "truncated at byte 100");
    assert!(!stderr(&o).contains("no clutch channels"), "{}", stderr(&o));
}

#[test]
fn import_turns_a_csv_log_into_a_recording_that_replays_and_names_bad_rows_by_line() {
    let d = empty_dir("import");
    let run = |args: &[&str]| clutch_in(&d, args);
    // A log as a bench writes it: its own column names, mm, percent, kPa, a pressure
    // missing in some rows, times not starting at 0, `;` separated.
    let sim = d.join("sim.mcap");
    simulated(&sim);
    let m = clutch_recording::read_columns(&sim).unwrap().measurements;
    let mut csv = String::from("# bench 3, run 7\ntime_s;pos_mm;duty_a_pct;duty_b_pct;p_kpa\n");
    for i in 0..m.t.len() {
        let p = if i % 10 == 3 { String::new() } else { format!("{}", m.p_a_meas[i] / 1e3) };
        csv.push_str(&format!(
            "{};{};{};{};{p}\n",
            100.0 + m.t[i],
            m.position[i] * 1e3,
            m.u_supp[i] * 100.0,
            m.u_ex[i] * 100.0
        ));
    }
    std::fs::write(d.join("log.csv"), &csv).unwrap();
    let columns = "t=time_s,position=pos_mm:mm,u_supp=duty_a_pct:%,u_ex=duty_b_pct:%,p_a_meas=p_kpa:kPa";
    let import =
        ["import", "log.csv", "--out", "run.mcap", "--delimiter", ";", "--columns", columns, "--start-at-zero"];
    let o = run(&import);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stdout(&o).contains(&format!("imported {} rows", m.t.len())), "{}", stdout(&o));
    let back = clutch_recording::read_columns(d.join("run.mcap")).unwrap().measurements;
    assert_eq!(back.t.len(), m.t.len());
    for i in 0..m.t.len() {
        assert!((back.t[i] - m.t[i]).abs() < 1e-9, "t at {i}");
        assert!((back.position[i] - m.position[i]).abs() < 1e-15, "position at {i}");
        assert!((back.u_supp[i] - m.u_supp[i]).abs() < 1e-15 && (back.u_ex[i] - m.u_ex[i]).abs() < 1e-15);
        if i % 10 == 3 {
            assert!(back.p_a_meas[i].is_nan(), "p_a_meas at {i}");
        } else {
            assert!((back.p_a_meas[i] - m.p_a_meas[i]).abs() < 1e-9, "p_a_meas at {i}");
        }
    }
    let doctor = run(&["doctor", "run.mcap"]);
    assert!(doctor.status.success() && stdout(&doctor).contains("import"), "{}", stdout(&doctor));
    let o = run(&["replay", "run.mcap", "--out", "replayed.mcap", "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    // Bad rows are named by their line (the comment is line 1, the header line 2); a failed
    // import leaves an existing output as it was.
    let good = std::fs::read(d.join("run.mcap")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(str::to_owned).collect();
    let bad_with = |lines: &[String], columns: &str, extra: &[&str]| {
        std::fs::write(d.join("bad.csv"), lines.join("\n")).unwrap();
        let mut args = vec!["import", "bad.csv", "--out", "run.mcap", "--delimiter", ";", "--columns", columns];
        args.extend_from_slice(extra);
        let o = run(&args);
        assert_eq!(std::fs::read(d.join("run.mcap")).unwrap(), good, "a failed import replaced --out");
        o
    };
    let bad = |lines: &[String], extra: &[&str]| bad_with(lines, columns, extra);
    lines.swap(10, 11);
    assert_clean_failure(&bad(&lines, &[]), 1, "line 12: t = ");
    lines.swap(10, 11);
    lines.remove(500);
    let o = bad(&lines, &[]);
    assert_clean_failure(&o, 1, "1 gap in the times");
    assert!(stderr(&o).contains("line 501 (2 ms after"), "{}", stderr(&o));
    let o =
        run(&["import", "bad.csv", "--out", "gappy.mcap", "--delimiter", ";", "--columns", columns, "--allow-gaps"]);
    assert!(o.status.success() && stderr(&o).contains("gap before line 501"), "{}", stderr(&o));
    lines[20] = lines[20].replacen(';', ";x", 1);
    assert_clean_failure(&bad(&lines, &["--allow-gaps"]), 1, "line 21, column \"pos_mm\"");
    let nope = columns.replace("position=pos_mm:mm", "position=nope");
    assert_clean_failure(&bad_with(&lines, &nope, &[]), 1, "no column \"nope\" for position");
    let inch = columns.replace("pos_mm:mm", "pos_mm:inch");
    assert_clean_failure(&bad_with(&lines, &inch, &[]), 1, "unknown unit \"inch\"");
    let o = run(&["import", "bad.csv", "--out", "x.mcap", "--delimiter", "ab"]);
    assert_clean_failure(&o, 2, "one ASCII character");
    // A unit left out (millimetres read as metres) is imported, with a warning.
    let metres = columns.replace("position=pos_mm:mm", "position=pos_mm");
    let o = run(&["import", "log.csv", "--out", "m.mcap", "--delimiter", ";", "--columns", &metres, "--start-at-zero"]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(stderr(&o).contains("beyond any clutch stroke (about 0.015 m): is its unit given"), "{}", stderr(&o));
    assert!(!stderr(&o).contains("sampled every"), "{}", stderr(&o));
    // The output may not be the input, and the encoding applies.
    assert_clean_failure(&run(&["import", "log.csv", "--out", "./log.csv"]), 1, "is the input log.csv");
    assert_eq!(std::fs::read_to_string(d.join("log.csv")).unwrap(), csv);
    let mut json = import.to_vec();
    json[3] = "run.json.mcap";
    json.extend(["--encoding", "json"]);
    let o = run(&json);
    assert!(o.status.success(), "{}", stderr(&o));
    let json = clutch_recording::read_columns(d.join("run.json.mcap")).unwrap().measurements;
    let bits = |c: &[f64]| c.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert!(bits(&json.t) == bits(&back.t) && bits(&json.position) == bits(&back.position));
    assert!(bits(&json.p_a_meas) == bits(&back.p_a_meas), "the JSON recording holds other pressures");
}

#[test]
fn calibrate_writes_the_trucks_model_as_an_observer_configuration_only_when_it_succeeds() {
    let d = empty_dir("calibrate");
    let p = |n: &str| d.join(n).to_str().unwrap().to_owned();
    let o = clutch(&[
        "simulate",
        "--scenario",
        "truck",
        "--seed",
        "4",
        "--duration",
        "20",
        "--observers",
        "none",
        "--out",
        &p("t.mcap"),
        "-q",
    ]);
    assert!(o.status.success(), "{}", stderr(&o));
    let args = ["calibrate", &p("t.mcap"), "--with-pressure", "--out", &p("p.json"), "--report", &p("r.md")];
    let o = clutch(&args);
    assert!(o.status.success(), "{}", stderr(&o));
    let text = stdout(&o);
    assert_eq!(std::fs::read_to_string(d.join("r.md")).unwrap(), text);
    assert!(text.contains("| c_supp | m^3/(s Pa) |") && text.contains("| d | N s/m |"), "{text}");
    assert!(stderr(&o).contains("calibrate: step  1"), "progress: {}", stderr(&o));
    let config: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(d.join("p.json")).unwrap()).unwrap();
    assert_eq!(config.as_object().unwrap().keys().collect::<Vec<_>>(), ["d0", "params", "theta0"]);
    // The file is the program's --config: the observer `config` starts from that model.
    let o = clutch(&["replay", &p("t.mcap"), "--out", &p("rep.mcap"), "--config", &p("p.json"), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let rep = clutch_recording::read_columns(d.join("rep.mcap")).unwrap();
    assert_eq!(rep.estimates.keys().collect::<Vec<_>>(), ["config", "config_reduced"]);
    // (Estimates are recorded as float32.)
    let d0 = config["d0"].as_f64().unwrap();
    assert!((rep.estimates["config"].d_hat[0] / d0 - 1.0).abs() < 1e-6, "{} {d0}", rep.estimates["config"].d_hat[0]);
    // The same bytes on one thread.
    let p1 = p("p1.json");
    let one = [&args[..3], &["--out", &p1, "--threads", "1", "-q"]].concat();
    assert!(clutch(&one).status.success());
    assert_eq!(std::fs::read(d.join("p.json")).unwrap(), std::fs::read(d.join("p1.json")).unwrap());
    // A log without the pressure, calibrated --with-pressure: refused, --out left alone.
    let m = clutch_recording::read_columns(d.join("t.mcap")).unwrap().measurements;
    let mut csv = String::from("t,position,u_supp,u_ex\n");
    for k in 0..m.t.len() {
        csv.push_str(&format!("{},{},{},{}\n", m.t[k], m.position[k], m.u_supp[k], m.u_ex[k]));
    }
    std::fs::write(d.join("log.csv"), csv).unwrap();
    assert!(clutch(&["import", &p("log.csv"), "--out", &p("log.mcap")]).status.success());
    let before = std::fs::read(d.join("p.json")).unwrap();
    let o = clutch(&["calibrate", &p("log.mcap"), "--with-pressure", "--out", &p("p.json"), "-q"]);
    assert_clean_failure(&o, 1, "no chamber-A pressure (p_a_meas) was recorded: calibrate with --position-only");
    assert_eq!(std::fs::read(d.join("p.json")).unwrap(), before);
    // A run that never opens the supply valve nor moves: nothing it says depends on C_supp
    // or F. The report, then exit status 1 and no --out.
    let mut still = String::from("t,position,u_supp,u_ex,p_a_meas\n");
    for k in 0..8001 {
        still.push_str(&format!("{},0,0,1,101300\n", k as f64 * 1e-3));
    }
    std::fs::write(d.join("still.csv"), still).unwrap();
    assert!(clutch(&["import", &p("still.csv"), "--out", &p("still.mcap")]).status.success());
    let o = clutch(&["calibrate", &p("still.mcap"), "--params", "c_supp,f", "--out", &p("still.json"), "-q"]);
    assert_clean_failure(&o, 1, "not identifiable from these recordings: c_supp (the recordings do not excite it");
    assert!(stdout(&o).contains("| c_supp |") && stderr(&o).contains("--out not written"), "{}", stdout(&o));
    assert!(!d.join("still.json").exists());
    let o = clutch(&[
        "calibrate",
        &p("still.mcap"),
        "--params",
        "c_supp",
        "--out",
        &p("still.json"),
        "--allow-unidentifiable",
        "-q",
    ]);
    assert!(o.status.success() && d.join("still.json").exists(), "{}", stderr(&o));
    // Usage errors and clashes, before anything is read.
    assert_clean_failure(&clutch(&["calibrate", &p("t.mcap"), "--params", "k_zz"]), 2, "unknown parameter \"k_zz\"");
    assert_clean_failure(&clutch(&["calibrate", &p("t.mcap"), "--starts", "0"]), 2, "--starts 0: give 1 to 17");
    assert_clean_failure(&clutch(&["calibrate", &p("t.mcap"), "--starts", "18"]), 2, "--starts 18: give 1 to 17");
    assert_clean_failure(
        &clutch(&["calibrate", &p("t.mcap"), "--with-pressure", "--position-only"]),
        2,
        "cannot be used",
    );
    assert_clean_failure(&clutch(&["calibrate", &p("t.mcap"), "--out", &p("t.mcap")]), 1, "is the input");
    assert_clean_failure(&clutch(&["calibrate", &p("missing.mcap")]), 1, "missing.mcap");
    assert_eq!(std::fs::read(d.join("p.json")).unwrap(), before);
}
