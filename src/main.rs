//! The `clutch` command-line program.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::{Args, Parser, Subcommand, ValueEnum};
use clutch_lab::experiment::ObservedRun;
use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_lab::recording::{self, Recorder};
use clutch_lab::replay::replay_file;
use clutch_lab::report::{report_file, FileReport, ReportOptions};
use clutch_lab::reproduce;
use clutch_model::{PlantKind, RunSummary, Scenario, SensorConfig};
use clutch_observer::{Config, Order};

/// Adaptive nonlinear observer for an electropneumatic clutch actuator: simulate the
/// paper's experiment, run the observers, record, replay, report.
#[derive(Debug, Parser)]
#[command(name = "clutch", version, about)]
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
    /// Observers to run, comma separated: `full`, `reduced`.
    #[arg(long, value_delimiter = ',', default_value = "full,reduced")]
    observers: Vec<String>,
    /// Initial load parameters theta0, `a,b` (default 10,10).
    #[arg(long, value_parser = pair)]
    theta0: Option<(f64, f64)>,
    /// Initial damping D0, N s/m (default 50).
    #[arg(long)]
    d0: Option<f64>,
    /// Observer configuration as JSON: one configuration (fields of the Rust `Config`,
    /// missing ones default) for every observer, or `{"observers": [{"name": ..,
    /// "config": {..}}, ..]}`.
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
    /// Run observers over the measurements of a recording and write a new recording.
    Replay {
        /// Input recording (MCAP with a `/measurements` channel of the documented schema).
        input: PathBuf,
        /// Output recording.
        #[arg(long)]
        out: PathBuf,
        #[command(flatten)]
        observers: ObserverArgs,
    },
    /// Table V, parameter values and load curves of a recording.
    Report {
        /// Recording.
        file: PathBuf,
        /// Table V window `start,end` in s (default: the last 10 s).
        #[arg(long, value_parser = pair)]
        window: Option<(f64, f64)>,
        /// Times at which to report the parameters, s.
        #[arg(long, value_delimiter = ',', default_value = "0,10,30,60,100,150")]
        times: Vec<f64>,
        /// Print JSON instead of tables.
        #[arg(long)]
        json: bool,
    },
    /// Check a recording: CRCs, counts against the summary, schemas of our channels.
    Doctor {
        /// Recording.
        file: PathBuf,
    },
}

type Result<T> = std::result::Result<T, String>;

/// Parse `a,b` into two finite numbers.
fn pair(text: &str) -> Result<(f64, f64)> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    match parts.as_slice() {
        [a, b] => {
            let (a, b) = (
                a.parse::<f64>().map_err(|e| format!("{a:?}: {e}"))?,
                b.parse::<f64>().map_err(|e| format!("{b:?}: {e}"))?,
            );
            if a.is_finite() && b.is_finite() {
                Ok((a, b))
            } else {
                Err(format!("{text:?}: values must be finite"))
            }
        }
        _ => Err(format!("{text:?}: expected two numbers separated by a comma")),
    }
}

fn make_scenario(a: &ScenarioArgs) -> Result<Scenario> {
    let mut sc = Scenario::by_name(&a.scenario)
        .ok_or_else(|| format!("unknown scenario {:?} (expected clean or realistic)", a.scenario))?;
    if !(a.duration.is_finite() && a.duration > 0.0) {
        return Err(format!("duration {} s must be positive", a.duration));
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
    Ok(sc)
}

fn observer_specs(a: &ObserverArgs) -> Result<Vec<ObserverSpec>> {
    let mut base = Config::default();
    if let Some(path) = &a.config {
        let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
        let value: serde_json::Value = serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        if let Some(list) = value.get("observers") {
            #[derive(serde::Deserialize)]
            struct Named {
                name: String,
                #[serde(default)]
                config: Config<f64>,
            }
            let named: Vec<Named> =
                serde_json::from_value(list.clone()).map_err(|e| format!("{}: observers: {e}", path.display()))?;
            if named.is_empty() {
                return Err(format!("{}: the observer list is empty", path.display()));
            }
            return Ok(named.into_iter().map(|n| ObserverSpec { name: n.name, config: n.config }).collect());
        }
        base = serde_json::from_value(value).map_err(|e| format!("{}: {e}", path.display()))?;
    }
    if let Some((t1, t2)) = a.theta0 {
        base.theta0 = [t1, t2];
    }
    if let Some(d0) = a.d0 {
        base.d0 = d0;
    }
    let mut specs = Vec::new();
    for name in &a.observers {
        let order: Order = name
            .parse()
            .map_err(|_| format!("unknown observer {name:?} (expected one of: {})", Order::NAMES.join(", ")))?;
        specs.push(ObserverSpec { name: name.clone(), config: Config { order, ..base } });
    }
    for s in &specs {
        s.config.validate().map_err(|e| format!("observer {}: {e}", s.name))?;
    }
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
            eprint!("\r{label}: {:5.1} %", 100.0 * f);
        }
    }
}

fn done(quiet: bool, label: &str, start: Instant) {
    if !quiet {
        eprintln!("\r{label}: done in {:.2} s", start.elapsed().as_secs_f64());
    }
}

fn simulate(quiet: bool, sa: &ScenarioArgs, oa: &ObserverArgs, out: Option<&Path>) -> Result<()> {
    let start = Instant::now();
    let sc = make_scenario(sa)?;
    let mut summary = RunSummary::default();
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
            let specs = observer_specs(oa)?;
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
            println!("recording          {} ({} messages, {} chunks)", path.display(), s.messages, s.chunks);
        }
    }
    done(quiet, "simulate", start);
    println!("samples            {}", summary.samples);
    println!("tracking error     rms {:.3} mm, max {:.3} mm", summary.rms_tracking * 1e3, summary.max_tracking * 1e3);
    println!("p_A range          {:.1} - {:.1} kPa", summary.p_a_range.0 / 1e3, summary.p_a_range.1 / 1e3);
    println!("p_B range          {:.1} - {:.1} kPa", summary.p_b_range.0 / 1e3, summary.p_b_range.1 / 1e3);
    Ok(())
}

fn replay(quiet: bool, input: &Path, out: &Path, oa: &ObserverArgs) -> Result<()> {
    let start = Instant::now();
    if input == out {
        return Err("the output must not be the input".into());
    }
    let specs = observer_specs(oa)?;
    let label = "replay";
    let mut last = Instant::now();
    let report = replay_file(input, out, &specs, |n| {
        if !quiet && start.elapsed().as_secs_f64() > 1.0 && last.elapsed().as_secs_f64() > 0.5 {
            last = Instant::now();
            eprint!("\r{label}: {n} samples");
        }
    })
    .map_err(|e| e.to_string())?;
    done(quiet, label, start);
    println!("replayed {} samples into {} ({} messages)", report.samples, out.display(), report.output.messages);
    for (name, e) in &report.last {
        println!("  {name}: theta_hat = ({:.3}, {:.3}), D_hat = {:.0}", e.theta_hat[0], e.theta_hat[1], e.d_hat);
    }
    if let Some(e) = report.input_damage {
        return Err(format!("input damaged, replayed the {} samples before the damage: {e}", report.samples));
    }
    Ok(())
}

fn report(file: &Path, window: Option<(f64, f64)>, times: &[f64], json: bool) -> Result<()> {
    if let Some((a, b)) = window {
        if a > b {
            return Err(format!("window {a},{b} must be two increasing times"));
        }
    }
    let r: FileReport =
        report_file(file, &ReportOptions { window, times: times.to_vec() }).map_err(|e| e.to_string())?;
    if r.measurements == 0 && r.channels.is_empty() {
        return Err(format!("{}: no clutch channels (/measurements, /estimate/...) in this file", file.display()));
    }
    if json {
        println!("{}", r.to_json());
    } else {
        print!("{}", r.to_markdown());
    }
    match r.damage {
        Some(d) => Err(format!("damaged file, reported up to the damage: {d}")),
        None => Ok(()),
    }
}

fn doctor(file: &Path) -> Result<()> {
    let r = recording::doctor(file);
    print!("{r}");
    if r.is_healthy() {
        Ok(())
    } else {
        Err(format!("{} is not healthy", file.display()))
    }
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and version go to stdout with success; usage errors to stderr with 2.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let q = cli.quiet;
    let result = match &cli.command {
        Command::Reproduce { out_dir, duration, seed } => {
            reproduce::reproduce(out_dir, *duration, *seed, q).map(|text| print!("{text}")).map_err(|e| e.to_string())
        }
        Command::Simulate { scenario, observers, out } => simulate(q, scenario, observers, out.as_deref()),
        Command::Replay { input, out, observers } => replay(q, input, out, observers),
        Command::Report { file, window, times, json } => report(file, *window, times, *json),
        Command::Doctor { file } => doctor(file),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("clutch: error: {e}");
            ExitCode::FAILURE
        }
    }
}
