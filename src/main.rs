//! The `clutch` command-line program.

use std::fmt::Write as _;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use clutch_lab::experiment::{ObservedRun, Threading};
use clutch_lab::fleet::{self, FleetOptions};
use clutch_lab::metadata;
use clutch_lab::metrics::{at_time, REPORT_TIMES};
use clutch_lab::observers::{self, ConfigFile, ObserverSpec};
use clutch_lab::replay::{replay_file_with, ReplayOptions};
use clutch_lab::report::{report_file, FileReport, ReportOptions};
use clutch_lab::reproduce;
use clutch_lab::study::{Study, StudyOptions, StudyScenario};
use clutch_model::{
    Feedback, FeedbackPosition, PlantKind, RunSummary, Scenario, SensorConfig, Shortest, Tracking, TrackingMetrics,
    UNSTABLE_ERROR,
};
use clutch_observer::{Config, Order};
use clutch_recording::{self as recording, Encoding, Recorder, RecorderOptions};

/// Adaptive nonlinear observer for an electropneumatic clutch actuator: simulate the
/// paper's experiment, run the observers, record, replay, report.
#[derive(Debug, Parser)]
#[command(
    name = "clutch",
    version,
    about,
    after_help = "Files are written whole: a new file replaces an existing one only when the command succeeds.\n\
                  Exit status: 0 success, 1 error (one line on stderr), 2 bad usage, 141 stdout closed early."
)]
struct Cli {
    /// No progress output on stderr.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Clone, Copy, ValueEnum)]
enum PlantArg {
    /// Exactly (17): mean valve openings.
    MeanValue,
    /// Valves switched at the PWM frequency with opening and closing times.
    Pwm,
}

#[derive(Debug, Args)]
struct ScenarioArgs {
    /// Scenario: `realistic` (the test-truck stand-in) or `clean`, with `+`/`-` modifiers
    /// (`clean+pwm`, `realistic-sensor`, `clean+mismatch`; see `clutch study --help`).
    #[arg(long, default_value = "realistic")]
    scenario: String,
    /// Simulated time, s.
    #[arg(long, default_value_t = 150.0)]
    duration: f64,
    /// Seed of the sensor noise, vibration and reference jitter.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Override the scenario's plant.
    #[arg(long, value_enum)]
    plant: Option<PlantArg>,
    /// Sensor imperfections on or off (default: as the scenario).
    #[arg(long)]
    noise: Option<bool>,
}

#[derive(Debug, Args)]
struct ObserverArgs {
    /// Observers to run, comma separated: `full`, `reduced` [default: full,reduced]; `none`
    /// for none (`simulate` and `replay` then record the measurements and the truth only).
    #[arg(long, value_delimiter = ',')]
    observers: Option<Vec<String>>,
    /// Initial load parameters theta0, `a,b` (default 10,10).
    #[arg(long, value_parser = pair)]
    theta0: Option<(f64, f64)>,
    /// Initial damping D0, N s/m (default 50).
    #[arg(long)]
    d0: Option<f64>,
    /// Observer configuration as JSON: one configuration (fields of the Rust `Config`,
    /// missing ones default, unknown ones an error) for every observer of `--observers`, or
    /// `{"observers": [{"name": .., "config": {..}}, ..]}` (then without `--observers`,
    /// `--theta0`, `--d0`).
    #[arg(long)]
    config: Option<PathBuf>,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The paper's experiment in simulation: realistic scenario, 150 s, both initial
    /// conditions, full and reduced order; writes the recording and a Markdown report with
    /// Table V beside the paper's numbers.
    Reproduce {
        /// Output folder.
        #[arg(long, default_value = "out/reproduce")]
        out_dir: PathBuf,
        /// Simulated time, s.
        #[arg(long, default_value_t = 150.0)]
        duration: f64,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Message encoding of the recording: `protobuf` (compact, the default) or `json`.
        #[arg(long, default_value = "protobuf", value_parser = encoding)]
        encoding: Encoding,
    },
    /// Simulate a scenario; print a summary, and with `--out` record measurements, truth
    /// and the observers' estimates.
    Simulate {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        observers: ObserverArgs,
        /// Feed the tracking controller the estimates of this observer (one of the
        /// observers run) instead of the true state, as an ECU would: its v_hat, z_hat,
        /// p_hat_A and p_hat_B with the measured position (`NAME:y_hat` for its position
        /// estimate). The summary then compares the tracking with that of true feedback.
        #[arg(long)]
        feedback: Option<String>,
        /// Recording to write (MCAP).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Message encoding of the recording: `protobuf` (compact, the default) or `json`.
        #[arg(long, default_value = "protobuf", value_parser = encoding)]
        encoding: Encoding,
    },
    /// A study: every scenario with every seed, each run feeding all observers the same
    /// samples, in parallel on all cores; prints Table V (mean ± sd over the seeds, final
    /// parameters) and the tracking table as Markdown, and writes them with `--out` and
    /// `--json`. The results do not depend on `--threads`.
    Study {
        /// Scenarios, comma separated: `realistic`, `clean`, with `+`/`-` modifiers (`clean+pwm`,
        /// `realistic-sensor`, ...) and `@observer` to feed the controller that observer's
        /// estimates (`realistic@default_ic1`).
        #[arg(long, value_delimiter = ',', default_value = "realistic")]
        scenarios: Vec<String>,
        /// Seeds: `1-8` (a range), `1,3,5` or `4`.
        #[arg(long, default_value = "1-8", value_parser = seed_list)]
        seeds: SeedList,
        /// Simulated time of each run, s.
        #[arg(long, default_value_t = 150.0)]
        duration: f64,
        #[command(flatten)]
        observers: ObserverArgs,
        /// Worker threads [default: every core].
        #[arg(long)]
        threads: Option<usize>,
        /// Write each run's recording into this folder (`<scenario>-seed<k>.mcap`).
        #[arg(long)]
        record_dir: Option<PathBuf>,
        /// Message encoding of the recordings: `protobuf` (compact, the default) or `json`.
        #[arg(long, default_value = "protobuf", value_parser = encoding)]
        encoding: Encoding,
        /// Write the Markdown tables to this file too.
        #[arg(long)]
        out: Option<PathBuf>,
        /// Write every result (per run and summary) as JSON to this file.
        #[arg(long)]
        json: Option<PathBuf>,
    },
    /// Run observers over the measurements of recordings and write new recordings. A
    /// damaged input is replayed up to the damage, its metadata copied only if verified; the
    /// output records the damage (`doctor` reports it) and the exit status is 1. With
    /// `--out-dir`, every input (files, folders of `*.mcap`, glob patterns) is replayed on
    /// all cores into that folder, and a summary table lists each file and observer (Table
    /// V over its last 10 s, final parameters, status); a damaged or unreadable file is
    /// listed and does not stop the others.
    Replay {
        /// Input recordings (MCAP with a `/measurements` channel of the documented schema).
        #[arg(required = true)]
        inputs: Vec<PathBuf>,
        /// Output recording of a single input: not the input (under any spelling or link);
        /// replaced only when the replay succeeds.
        #[arg(long, conflicts_with = "out_dir", required_unless_present = "out_dir")]
        out: Option<PathBuf>,
        /// Folder for the outputs of many inputs, each named as its input.
        #[arg(long)]
        out_dir: Option<PathBuf>,
        /// Worker threads with `--out-dir` [default: every core].
        #[arg(long, requires = "out_dir")]
        threads: Option<usize>,
        /// With `--out-dir`: write the summary table (Markdown) to this file too.
        #[arg(long, requires = "out_dir")]
        summary: Option<PathBuf>,
        /// With `--out-dir`: write the summary as JSON to this file.
        #[arg(long, requires = "out_dir")]
        json: Option<PathBuf>,
        #[command(flatten)]
        observers: ObserverArgs,
        /// Message encoding of the recording: `protobuf` (compact, the default) or `json`.
        #[arg(long, default_value = "protobuf", value_parser = encoding)]
        encoding: Encoding,
    },
    /// Table V, parameter values and load curves of a recording.
    Report {
        /// Recording.
        file: PathBuf,
        /// Table V window `start,end` in s, inside the measurements (default: the last 10 s).
        #[arg(long, value_parser = pair, allow_hyphen_values = true)]
        window: Option<(f64, f64)>,
        /// Times at which to report the parameters, s [default: 0,10,30,60,100,150, those
        /// within the recording]; a time without estimates is a warning.
        #[arg(long, value_delimiter = ',', value_parser = finite, allow_hyphen_values = true)]
        times: Option<Vec<f64>>,
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Check a recording: CRCs (the metadata's too), counts against the summary, that our
    /// channels have what the reader needs, and the damage a replay recorded.
    Doctor {
        /// Recording.
        file: PathBuf,
    },
}

/// Why a command stopped early.
#[derive(Debug)]
enum Failure {
    /// An error: one line on stderr, exit status 1.
    Error(String),
    /// The reader of stdout went away (`clutch ... | head`).
    BrokenPipe,
}

impl From<String> for Failure {
    fn from(message: String) -> Self {
        Self::Error(message)
    }
}

type Result<T> = std::result::Result<T, Failure>;

/// Exit status when stdout is closed early: 128 + SIGPIPE (13), what a shell reports for a
/// program that SIGPIPE ended. Rust ignores SIGPIPE, so without this every `println!` into a
/// closed pipe would panic; exiting quietly with 141 behaves like the C tools a pipeline is
/// built from, and `set -o pipefail` scripts can still tell that the output was cut short
/// (status 0 would claim the whole output was delivered).
const BROKEN_PIPE_STATUS: u8 = 141;

/// A failed write to stdout: quiet for a closed pipe, an error otherwise (a full disk).
fn stdout_failure(e: io::Error) -> Failure {
    if e.kind() == io::ErrorKind::BrokenPipe {
        Failure::BrokenPipe
    } else {
        Failure::Error(format!("cannot write to stdout: {e}"))
    }
}

/// Writes `text` to stdout and flushes it: the only way this program prints results.
fn emit(text: &str) -> Result<()> {
    let mut stdout = io::stdout().lock();
    stdout.write_all(text.as_bytes()).and_then(|()| stdout.flush()).map_err(stdout_failure)
}

/// Writes to stderr, best effort: progress and warnings must not stop a run, and when
/// stderr itself is gone there is nobody left to tell.
fn note(args: std::fmt::Arguments<'_>) {
    let _ = io::stderr().lock().write_fmt(args);
}

/// Parse a finite number.
fn finite(text: &str) -> std::result::Result<f64, String> {
    let x = text.trim().parse::<f64>().map_err(|e| format!("{text:?}: {e}"))?;
    if x.is_finite() {
        Ok(x)
    } else {
        Err(format!("{text:?}: the value must be finite"))
    }
}

/// Parse `a,b` into two finite numbers.
/// A `--encoding` value.
fn encoding(text: &str) -> std::result::Result<Encoding, String> {
    text.parse()
}

fn pair(text: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    match parts.as_slice() {
        [a, b] => Ok((finite(a)?, finite(b)?)),
        _ => Err(format!("{text:?}: expected two numbers separated by a comma")),
    }
}

/// The seeds of a study.
#[derive(Debug, Clone)]
struct SeedList(Vec<u64>);

/// Parse `1-8`, `1,3,5` or `4` (comma-separated seeds and inclusive ranges).
fn seed_list(text: &str) -> std::result::Result<SeedList, String> {
    let mut seeds = Vec::new();
    for part in text.split(',') {
        let part = part.trim();
        let number = |t: &str| t.trim().parse::<u64>().map_err(|e| format!("seed {t:?} in {text:?}: {e}"));
        match part.split_once('-') {
            Some((a, b)) => {
                let (a, b) = (number(a)?, number(b)?);
                if a > b {
                    return Err(format!("seed range {part:?}: the first seed is after the last"));
                }
                if b - a >= 100_000 {
                    return Err(format!("seed range {part:?}: more than 100000 seeds"));
                }
                seeds.extend(a..=b);
            }
            None => seeds.push(number(part)?),
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    if let Some(dup) = seeds.iter().find(|s| !seen.insert(**s)) {
        return Err(format!("seed {dup} is given twice in {text:?}"));
    }
    Ok(SeedList(seeds))
}

fn make_scenario(a: &ScenarioArgs) -> Result<Scenario> {
    let mut sc = Scenario::parse(&a.scenario).map_err(|e| e.to_string())?;
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(format!("duration {} s must be positive", Shortest(a.duration)).into());
    }
    sc.duration = a.duration;
    sc.seed = a.seed;
    match a.plant {
        Some(PlantArg::MeanValue) => sc.plant = PlantKind::MeanValue,
        Some(PlantArg::Pwm) => sc.plant = PlantKind::Pwm,
        None => {}
    }
    match a.noise {
        Some(true) => sc.sensor = SensorConfig::realistic(),
        Some(false) => sc.sensor = SensorConfig::ideal(),
        None => {}
    }
    sc.validate().map_err(|e| format!("scenario: {e}"))?;
    Ok(sc)
}

/// The observers the arguments describe, validated (names, configurations); `fallback`
/// when the arguments name none (no `--observers`, no `--config`).
fn observer_specs_or(a: &ObserverArgs, fallback: impl FnOnce() -> Vec<ObserverSpec>) -> Result<Vec<ObserverSpec>> {
    if a.observers.is_none() && a.config.is_none() && a.theta0.is_none() && a.d0.is_none() {
        let specs = fallback();
        observers::validate(&specs).map_err(|e| e.to_string())?;
        return Ok(specs);
    }
    observer_specs(a)
}

/// The observers the arguments describe, validated (names, configurations).
fn observer_specs(a: &ObserverArgs) -> Result<Vec<ObserverSpec>> {
    let file = match &a.config {
        None => None,
        Some(path) => {
            let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
            let file = ConfigFile::from_json(&text).map_err(|e| format!("{}: {e}", path.display()))?;
            Some((path, file))
        }
    };
    let specs = match file {
        Some((path, ConfigFile::Named(specs))) => {
            let flags =
                [("--observers", a.observers.is_some()), ("--theta0", a.theta0.is_some()), ("--d0", a.d0.is_some())];
            if let Some((flag, _)) = flags.iter().find(|(_, given)| *given) {
                return Err(format!("{}: names its observers, so {flag} cannot be given too", path.display()).into());
            }
            specs
        }
        one => {
            let mut base = Config::default();
            if let Some((path, ConfigFile::One { config, sets_order })) = one {
                if sets_order {
                    return Err(format!(
                        "{}: sets `order`, which --observers decides; give observers with their own orders as \
                         {{\"observers\": [{{\"name\": .., \"config\": {{..}}}}]}}",
                        path.display()
                    )
                    .into());
                }
                base = *config;
            }
            if let Some((t1, t2)) = a.theta0 {
                base.theta0 = [t1, t2];
            }
            if let Some(d0) = a.d0 {
                base.d0 = d0;
            }
            let names = a.observers.clone().unwrap_or_else(|| vec!["full".into(), "reduced".into()]);
            if names == ["none"] {
                if a.theta0.is_some() || a.d0.is_some() || a.config.is_some() {
                    return Err("--observers none runs no observer: --theta0, --d0 and --config do not apply"
                        .to_owned()
                        .into());
                }
                return Ok(Vec::new());
            }
            let mut specs = Vec::new();
            for name in names {
                let order: Order = name
                    .parse()
                    .map_err(|_| format!("unknown observer {name:?} (expected one of: {})", Order::NAMES.join(", ")))?;
                specs.push(ObserverSpec { name, config: Config { order, ..base } });
            }
            specs
        }
    };
    observers::validate(&specs).map_err(|e| e.to_string())?;
    Ok(specs)
}

/// Progress on stderr once a run takes more than a second.
fn progress(quiet: bool, label: &str) -> impl FnMut(f64) {
    let start = Instant::now();
    let label = label.to_string();
    let mut last = 0.0;
    move |f: f64| {
        let el = start.elapsed().as_secs_f64();
        if !quiet && el > 1.0 && el - last > 0.5 {
            last = el;
            note(format_args!("\r{label}: {:5.1} %", 100.0 * f));
        }
    }
}

fn done(quiet: bool, label: &str, start: Instant) {
    if !quiet {
        note(format_args!("\r{label}: done in {:.2} s\n", start.elapsed().as_secs_f64()));
    }
}

/// The `--feedback` argument: `NAME` or `NAME:y_hat`.
fn feedback_of(arg: &str, specs: &[ObserverSpec]) -> Result<Feedback> {
    let (name, position) = match arg.split_once(':') {
        None => (arg, FeedbackPosition::Measured),
        Some((name, "y_hat")) => (name, FeedbackPosition::Estimated),
        Some((_, other)) => {
            return Err(format!("--feedback {arg:?}: {other:?} is not a position (expected NAME or NAME:y_hat)").into())
        }
    };
    if !specs.iter().any(|o| o.name == name) {
        let names: Vec<&str> = specs.iter().map(|o| o.name.as_str()).collect();
        return Err(format!("--feedback {name:?} is not among the observers run ({})", names.join(", ")).into());
    }
    Ok(Feedback::Observer { observer: name.to_owned(), position })
}

fn simulate(
    quiet: bool,
    sa: &ScenarioArgs,
    oa: &ObserverArgs,
    feedback: Option<&str>,
    out: Option<&Path>,
    encoding: Encoding,
) -> Result<()> {
    let start = Instant::now();
    // Everything is validated before a file is opened.
    let mut sc = make_scenario(sa)?;
    let specs = observer_specs(oa)?;
    if let Some(arg) = feedback {
        sc.feedback = feedback_of(arg, &specs)?;
    }
    let mut summary = RunSummary::default();
    let mut tracking = Tracking::for_scenario(&sc).map_err(|e| e.to_string())?;
    let mut text = String::new();
    let mut pr = progress(quiet, "simulate");
    match out {
        None if sc.feedback == Feedback::Truth => {
            let sim = sc.simulate().map_err(|e| e.to_string())?;
            let total = sim.len_total() as f64;
            for s in sim {
                summary.add(&s);
                tracking.add_sample(&s);
                if s.k % 1000 == 0 {
                    pr(s.k as f64 / total);
                }
            }
        }
        None => {
            let mut run = ObservedRun::start(&sc, &specs).map_err(|e| e.to_string())?;
            let total = run.len_total() as f64;
            while let Some((s, _)) = run.next_sample() {
                summary.add(&s);
                tracking.add_sample(&s);
                if s.k % 1000 == 0 {
                    pr(s.k as f64 / total);
                }
            }
        }
        Some(path) => {
            let md = metadata::simulation_metadata(&sa.scenario, &sc, &specs);
            let options = RecorderOptions { encoding, ..RecorderOptions::default() };
            let mut rec = Recorder::create_with(path, &md, options).map_err(|e| e.to_string())?;
            // The recorder compresses on a thread of its own and the plant gets one too where
            // there are two cores: on two cores these three threads measured faster than the
            // plant inline (benches/scenario.rs).
            let mut run = ObservedRun::start_with(&sc, &specs, Threading::beside(1)).map_err(|e| e.to_string())?;
            let total = run.len_total() as f64;
            while let Some((s, est)) = run.next_sample() {
                summary.add(&s);
                tracking.add_sample(&s);
                let named = specs.iter().map(|o| o.name.as_str()).zip(est);
                rec.write_simulated(&s, named).map_err(|e| e.to_string())?;
                if s.k % 1000 == 0 {
                    pr(s.k as f64 / total);
                }
            }
            let s = rec.finish().map_err(|e| e.to_string())?;
            let _ =
                writeln!(text, "recording          {} ({} messages, {} chunks)", path.display(), s.messages, s.chunks);
        }
    }
    let fed = tracking.metrics();
    // With observer feedback, the same run with true feedback for comparison.
    let truth = if sc.feedback == Feedback::Truth {
        None
    } else {
        let base = Scenario { feedback: Feedback::Truth, ..sc.clone() };
        let mut t = Tracking::for_scenario(&base).map_err(|e| e.to_string())?;
        for s in base.simulate().map_err(|e| e.to_string())? {
            t.add_sample(&s);
        }
        Some(t.metrics())
    };
    done(quiet, "simulate", start);
    let _ = writeln!(text, "samples            {}", summary.samples);
    let _ = writeln!(text, "controller fed     {}", sc.feedback.label());
    let mm = |m: &TrackingMetrics| {
        format!(
            "rms {:.3} mm, max {:.3} mm (last 10 s {:.3} mm), overshoot {:.3} mm, slip rms {:.3} mm",
            m.all.rms * 1e3,
            m.all.max_abs * 1e3,
            m.settled.max_abs * 1e3,
            m.step.max_overshoot * 1e3,
            m.slip.rms * 1e3
        )
    };
    let _ = writeln!(text, "tracking error     {}", mm(&fed));
    if let Some(t) = &truth {
        let _ = writeln!(text, "  true feedback    {}", mm(t));
        if !fed.stable() {
            let _ = writeln!(text, "  UNSTABLE         the loop closed on the observer's estimates did not settle");
        }
    }
    let _ =
        writeln!(text, "p_A range          {:.1} - {:.1} kPa", summary.p_a_range.0 / 1e3, summary.p_a_range.1 / 1e3);
    let _ =
        writeln!(text, "p_B range          {:.1} - {:.1} kPa", summary.p_b_range.0 / 1e3, summary.p_b_range.1 / 1e3);
    emit(&text)?;
    if fed.stable() {
        Ok(())
    } else {
        Err(format!("the tracking loop went unstable (error beyond {} mm in the last 10 s)", UNSTABLE_ERROR * 1e3)
            .into())
    }
}

struct StudyArgs<'a> {
    scenarios: &'a [String],
    seeds: &'a SeedList,
    duration: f64,
    observers: &'a ObserverArgs,
    threads: Option<usize>,
    record_dir: Option<&'a Path>,
    encoding: Encoding,
    out: Option<&'a Path>,
    json: Option<&'a Path>,
}

fn study(quiet: bool, a: &StudyArgs<'_>) -> Result<()> {
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(format!("duration {} s must be positive", Shortest(a.duration)).into());
    }
    if a.threads == Some(0) {
        return Err("--threads 0: at least one thread".to_owned().into());
    }
    let observers = observer_specs_or(a.observers, observers::comparison_set)?;
    let mut scenarios = Vec::with_capacity(a.scenarios.len());
    for name in a.scenarios {
        scenarios.push(StudyScenario::parse(name, a.duration).map_err(|e| e.to_string())?);
    }
    let (out, json) = (a.out.map(Path::to_path_buf), a.json.map(Path::to_path_buf));
    if let (Some(o), Some(j)) = (&out, &json) {
        if o == j || clutch_recording::output::same_file(o, j) {
            return Err(format!("--out and --json name the same file {}", o.display()).into());
        }
    }
    if let Some(dir) = a.record_dir {
        std::fs::create_dir_all(dir).map_err(|e| format!("--record-dir {}: {e}", dir.display()))?;
    }
    let study = Study { scenarios, seeds: a.seeds.0.clone(), observers };
    let options =
        StudyOptions { threads: a.threads, record_dir: a.record_dir.map(Path::to_path_buf), encoding: a.encoding };
    let start = Instant::now();
    let last = std::sync::Mutex::new(Instant::now());
    let result = study
        .run(&options, &|done, all| {
            if quiet {
                return;
            }
            let Ok(mut last) = last.lock() else { return };
            if done == all || last.elapsed().as_secs_f64() > 0.5 {
                *last = Instant::now();
                let el = start.elapsed().as_secs_f64();
                note(format_args!("\rstudy: {done}/{all} runs, {el:.1} s"));
            }
        })
        .map_err(|e| e.to_string())?;
    done(quiet, "study", start);
    let markdown = result.to_markdown();
    if let Some(path) = &out {
        clutch_recording::output::write(path, &markdown).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(path) = &json {
        clutch_recording::output::write(path, format!("{}\n", result.to_json()))
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    emit(&markdown)
}

/// `replay --out-dir`: every input into the folder, on all cores, and the summary.
#[allow(clippy::too_many_arguments)]
fn replay_fleet(
    quiet: bool,
    args: &[PathBuf],
    dir: &Path,
    oa: &ObserverArgs,
    threads: Option<usize>,
    encoding: Encoding,
    summary: Option<&Path>,
    json: Option<&Path>,
) -> Result<()> {
    // Everything is checked before a file is opened.
    let specs = observer_specs(oa)?;
    let options = FleetOptions { threads, replay: ReplayOptions { encoding, ..ReplayOptions::default() } };
    options.validate().map_err(|e| format!("--threads: {e}"))?;
    let inputs = fleet::resolve_inputs(args).map_err(|e| e.to_string())?;
    let outputs = fleet::output_paths(&inputs, dir).map_err(|e| e.to_string())?;
    std::fs::create_dir_all(dir).map_err(|e| format!("--out-dir {}: {e}", dir.display()))?;
    let bar = if quiet {
        indicatif::ProgressBar::hidden()
    } else {
        let bar = indicatif::ProgressBar::new(inputs.len() as u64);
        if let Ok(style) =
            indicatif::ProgressStyle::with_template("replay {bar:30} {pos}/{len} files, {elapsed_precise}, eta {eta}")
        {
            bar.set_style(style);
        }
        bar
    };
    let report = fleet::replay_many(&inputs, &outputs, &specs, options, &|done, _| bar.set_position(done as u64))
        .map_err(|e| e.to_string())?;
    bar.finish_and_clear();
    let markdown = report.to_markdown();
    if let Some(path) = summary {
        clutch_recording::output::write(path, &markdown).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some(path) = json {
        clutch_recording::output::write(path, format!("{}\n", report.to_json()))
            .map_err(|e| format!("{}: {e}", path.display()))?;
    }
    emit(&markdown)?;
    let bad = report.count("damaged") + report.count("failed");
    if bad > 0 {
        return Err(
            format!("{bad} of {} files were damaged or could not be replayed (listed above)", inputs.len()).into()
        );
    }
    Ok(())
}

fn replay(quiet: bool, input: &Path, out: &Path, oa: &ObserverArgs, encoding: Encoding) -> Result<()> {
    let start = Instant::now();
    let specs = observer_specs(oa)?;
    let label = "replay";
    let mut last = Instant::now();
    // `replay_file` refuses an output that is the input and replaces the output only on
    // success.
    let report = replay_file_with(input, out, &specs, ReplayOptions { encoding, ..ReplayOptions::default() }, |n| {
        if !quiet && start.elapsed().as_secs_f64() > 1.0 && last.elapsed().as_secs_f64() > 0.5 {
            last = Instant::now();
            note(format_args!("\r{label}: {n} samples"));
        }
    })
    .map_err(|e| e.to_string())?;
    done(quiet, label, start);
    let mut text = String::new();
    let _ = writeln!(
        text,
        "replayed {} samples into {} ({} messages)",
        report.samples,
        out.display(),
        report.output.messages
    );
    for (name, e) in &report.last {
        let _ = writeln!(
            text,
            "  {name}: theta_hat = ({:.3}, {:.3}), D_hat = {:.0}",
            e.theta_hat[0], e.theta_hat[1], e.d_hat
        );
    }
    emit(&text)?;
    if !report.input_metadata.is_verified() && report.input_damage.is_none() {
        note(format_args!(
            "clutch: warning: the metadata of {} could not be verified and was not copied\n",
            input.display()
        ));
    }
    if let Some(e) = report.input_damage {
        return Err(format!(
            "input damaged: {} holds the {} samples read before the damage and records the damage (`clutch doctor` \
             reports it): {e}",
            out.display(),
            report.samples
        )
        .into());
    }
    Ok(())
}

fn report(file: &Path, window: Option<(f64, f64)>, times: Option<&[f64]>, json: bool) -> Result<()> {
    if let Some((a, b)) = window {
        if !(a < b) {
            return Err(format!("window {},{}: the start must be before the end", Shortest(a), Shortest(b)).into());
        }
    }
    let explicit_times = times.is_some();
    let times = times.map_or_else(|| REPORT_TIMES.to_vec(), <[f64]>::to_vec);
    let r: FileReport =
        report_file(file, &ReportOptions { window, times: times.clone() }).map_err(|e| e.to_string())?;
    if r.measurements == 0 && r.channels.is_empty() {
        return Err(
            format!("{}: no clutch channels (/measurements, /estimate/...) in this file", file.display()).into()
        );
    }
    let (first, last) = (r.t_start, r.t_end);
    let span = |a: f64, b: f64| format!("{} to {} s", Shortest(a), Shortest(b));
    if let (Some((a, b)), true) = (window, r.measurements > 0) {
        // A window without measurements would give an empty Table V: an error. One that
        // only reaches past them is a warning: Table V covers the part inside.
        if b < first || a > last {
            return Err(format!(
                "window {},{} s lies outside the measurements ({}): Table V would be empty",
                Shortest(a),
                Shortest(b),
                span(first, last)
            )
            .into());
        }
        if a < first || b > last {
            note(format_args!(
                "clutch: warning: window {},{} s reaches past the measurements ({}); Table V covers {}\n",
                Shortest(a),
                Shortest(b),
                span(first, last),
                span(a.max(first), b.min(last))
            ));
        }
    }
    if explicit_times && !r.channels.is_empty() {
        // A time may fall past a short recording or into a gap: the rest of the table is
        // still useful, so this is a warning.
        for &t in &times {
            if !r.channels.iter().any(|c| c.params_at.iter().any(|p| at_time(p.0, t))) {
                note(format_args!(
                    "clutch: warning: --times {}: no estimate at {} s (the measurements run from {}), not reported\n",
                    Shortest(t),
                    Shortest(t),
                    span(first, last)
                ));
            }
        }
    }
    if json {
        emit(&format!("{}\n", r.to_json()))?;
    } else {
        emit(&r.to_markdown())?;
    }
    match r.damage {
        Some(d) => Err(format!("damaged file, reported up to the damage: {d}").into()),
        None => Ok(()),
    }
}

fn doctor(file: &Path) -> Result<()> {
    let r = recording::doctor(file);
    emit(&r.to_string())?;
    if r.is_healthy() {
        Ok(())
    } else {
        Err(format!("{} is not healthy", file.display()).into())
    }
}

/// The exit status of a result; an error's message goes to stderr.
fn exit(result: Result<()>) -> ExitCode {
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(Failure::BrokenPipe) => ExitCode::from(BROKEN_PIPE_STATUS),
        Err(Failure::Error(e)) => {
            note(format_args!("clutch: error: {e}\n"));
            ExitCode::FAILURE
        }
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) if e.use_stderr() => {
            // Usage errors: on stderr, exit status 2.
            let _ = e.print();
            return ExitCode::from(2);
        }
        // Help and version: on stdout, success, and a failed write like any other output.
        Err(e) => return exit(e.print().map_err(stdout_failure)),
    };
    let q = cli.quiet;
    let result = match &cli.command {
        Command::Reproduce { out_dir, duration, seed, encoding } => {
            reproduce::reproduce(out_dir, *duration, *seed, *encoding, q)
                .map_err(|e| Failure::Error(e.to_string()))
                .and_then(|text| emit(&text))
        }
        Command::Simulate { scenario, observers, feedback, out, encoding } => {
            simulate(q, scenario, observers, feedback.as_deref(), out.as_deref(), *encoding)
        }
        Command::Study { scenarios, seeds, duration, observers, threads, record_dir, encoding, out, json } => study(
            q,
            &StudyArgs {
                scenarios,
                seeds,
                duration: *duration,
                observers,
                threads: *threads,
                record_dir: record_dir.as_deref(),
                encoding: *encoding,
                out: out.as_deref(),
                json: json.as_deref(),
            },
        ),
        Command::Replay { inputs, out: Some(out), observers, encoding, .. } => match &inputs[..] {
            [input] => replay(q, input, out, observers, *encoding),
            _ => Err("--out takes one input; give --out-dir for many".to_owned().into()),
        },
        Command::Replay { inputs, out: None, out_dir: Some(dir), threads, summary, json, observers, encoding } => {
            replay_fleet(q, inputs, dir, observers, *threads, *encoding, summary.as_deref(), json.as_deref())
        }
        Command::Replay { .. } => Err("give --out or --out-dir".to_owned().into()),
        Command::Report { file, window, times, json } => report(file, *window, times.as_deref(), *json),
        Command::Doctor { file } => doctor(file),
    };
    exit(result)
}
