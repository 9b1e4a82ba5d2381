//! The `clutch` command-line program.

use std::fmt::Write as _;
use std::io::{self, Write as _};
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use clutch_lab::experiment::ObservedRun;
use clutch_lab::metadata;
use clutch_lab::metrics::{at_time, REPORT_TIMES};
use clutch_lab::observers::{self, ConfigFile, ObserverSpec};
use clutch_lab::recording::{self, Recorder};
use clutch_lab::replay::replay_file;
use clutch_lab::report::{report_file, FileReport, ReportOptions};
use clutch_lab::reproduce;
use clutch_model::{PlantKind, RunSummary, Scenario, SensorConfig, Shortest};
use clutch_observer::{Config, Order};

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
    /// Scenario: `realistic` (the test-truck stand-in) or `clean`.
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
    /// Observers to run, comma separated: `full`, `reduced` [default: full,reduced].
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
    },
    /// Simulate a scenario; print a summary, and with `--out` record measurements, truth
    /// and the observers' estimates.
    Simulate {
        #[command(flatten)]
        scenario: ScenarioArgs,
        #[command(flatten)]
        observers: ObserverArgs,
        /// Recording to write (MCAP).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Run observers over the measurements of a recording and write a new recording. A
    /// damaged input is replayed up to the damage, its metadata copied only if verified; the
    /// output records the damage (`doctor` reports it) and the exit status is 1.
    Replay {
        /// Input recording (MCAP with a `/measurements` channel of the documented schema).
        input: PathBuf,
        /// Output recording: not the input (under any spelling or link); replaced only when
        /// the replay succeeds.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        observers: ObserverArgs,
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
fn pair(text: &str) -> std::result::Result<(f64, f64), String> {
    let parts: Vec<&str> = text.split(',').collect();
    match parts.as_slice() {
        [a, b] => Ok((finite(a)?, finite(b)?)),
        _ => Err(format!("{text:?}: expected two numbers separated by a comma")),
    }
}

fn make_scenario(a: &ScenarioArgs) -> Result<Scenario> {
    let mut sc = Scenario::by_name(&a.scenario)
        .ok_or_else(|| format!("unknown scenario {:?} (expected clean or realistic)", a.scenario))?;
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

fn simulate(quiet: bool, sa: &ScenarioArgs, oa: &ObserverArgs, out: Option<&Path>) -> Result<()> {
    let start = Instant::now();
    // Everything is validated before a file is opened.
    let sc = make_scenario(sa)?;
    let specs = observer_specs(oa)?;
    let mut summary = RunSummary::default();
    let mut text = String::new();
    match out {
        None => {
            let mut pr = progress(quiet, "simulate");
            let sim = sc.simulate().map_err(|e| e.to_string())?;
            let total = sim.len_total() as f64;
            for s in sim {
                summary.add(&s);
                if s.k % 1000 == 0 {
                    pr(s.k as f64 / total);
                }
            }
        }
        Some(path) => {
            let md = metadata::simulation_metadata(&sa.scenario, &sc, &specs);
            let mut rec = Recorder::create(path, &md).map_err(|e| e.to_string())?;
            let mut run = ObservedRun::start(&sc, &specs).map_err(|e| e.to_string())?;
            let total = run.len_total() as f64;
            let mut pr = progress(quiet, "simulate");
            while let Some((s, est)) = run.next_sample() {
                summary.add(&s);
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
    done(quiet, "simulate", start);
    let _ = writeln!(text, "samples            {}", summary.samples);
    let (rms, max) = (summary.rms_tracking * 1e3, summary.max_tracking * 1e3);
    let _ = writeln!(text, "tracking error     rms {rms:.3} mm, max {max:.3} mm");
    let _ =
        writeln!(text, "p_A range          {:.1} - {:.1} kPa", summary.p_a_range.0 / 1e3, summary.p_a_range.1 / 1e3);
    let _ =
        writeln!(text, "p_B range          {:.1} - {:.1} kPa", summary.p_b_range.0 / 1e3, summary.p_b_range.1 / 1e3);
    emit(&text)
}

fn replay(quiet: bool, input: &Path, out: &Path, oa: &ObserverArgs) -> Result<()> {
    let start = Instant::now();
    let specs = observer_specs(oa)?;
    let label = "replay";
    let mut last = Instant::now();
    // `replay_file` refuses an output that is the input and replaces the output only on
    // success.
    let report = replay_file(input, out, &specs, |n| {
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
        Command::Reproduce { out_dir, duration, seed } => reproduce::reproduce(out_dir, *duration, *seed, q)
            .map_err(|e| Failure::Error(e.to_string()))
            .and_then(|text| emit(&text)),
        Command::Simulate { scenario, observers, out } => simulate(q, scenario, observers, out.as_deref()),
        Command::Replay { input, out, observers } => replay(q, input, out, observers),
        Command::Report { file, window, times, json } => report(file, *window, times.as_deref(), *json),
        Command::Doctor { file } => doctor(file),
    };
    exit(result)
}
