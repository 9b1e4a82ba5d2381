//! The `clutch` command-line program.

use std::process::ExitCode;
use std::time::Instant;

use clap::{Parser, Subcommand};
use clutch::experiment::{self, ObserverSpec, REPORT_TIMES};
use clutch::metrics::PAPER_TABLE_V;
use clutch_model::{RunSummary, Scenario};
use clutch_observer::Config;

/// Adaptive nonlinear observer for an electropneumatic clutch actuator: simulate the
/// paper's experiment, run the observers, report.
#[derive(Debug, Parser)]
#[command(name = "clutch", version, about)]
struct Cli {
    /// No progress output on stderr.
    #[arg(long, short, global = true)]
    quiet: bool,
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// The paper's experiment in simulation: realistic scenario, 150 s, both initial
    /// conditions, full and reduced order; prints Table V beside the paper's numbers.
    Reproduce {
        /// Scenario: `realistic` (the test-truck stand-in) or `clean`.
        #[arg(long, default_value = "realistic")]
        scenario: String,
        /// Simulated time, s.
        #[arg(long, default_value_t = 150.0)]
        duration: f64,
        /// Seed of the sensor noise, vibration and reference jitter.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
    /// Simulate a scenario and print a summary (tracking error, pressure range).
    Simulate {
        /// Scenario: `realistic` or `clean`.
        #[arg(long, default_value = "realistic")]
        scenario: String,
        /// Simulated time, s.
        #[arg(long, default_value_t = 150.0)]
        duration: f64,
        /// Seed.
        #[arg(long, default_value_t = 1)]
        seed: u64,
    },
}

fn scenario(name: &str, duration: f64, seed: u64) -> Result<Scenario, String> {
    let mut sc =
        Scenario::by_name(name).ok_or_else(|| format!("unknown scenario {name:?} (expected clean or realistic)"))?;
    if !(duration.is_finite() && duration > 0.0) {
        return Err(format!("duration {duration} s must be positive"));
    }
    sc.duration = duration;
    sc.seed = seed;
    Ok(sc)
}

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

fn kpa(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{:.2}", v / 1e3))
}

fn reproduce(quiet: bool, sc: &Scenario) -> Result<(), String> {
    let start = Instant::now();
    let specs = ObserverSpec::paper_set(&Config::default());
    let window = ((sc.duration - 10.0).max(0.0), sc.duration);
    let results = experiment::run(sc, &specs, window, &REPORT_TIMES, |_, _| {}, progress(quiet, "reproduce"))
        .map_err(|e| e.to_string())?;
    if !quiet {
        eprintln!("\rreproduce: done in {:.1} s", start.elapsed().as_secs_f64());
    }
    println!("Table V, |p_hat_A - p_A| over {:.0}-{:.0} s, kPa ({:?} plant):", window.0, window.1, sc.plant);
    println!(
        "{:<16} {:>9} {:>9} {:>11} {:>11}   theta_hat          D_hat",
        "observer", "max true", "mean true", "max meas.", "mean meas."
    );
    for r in &results {
        let t = &r.table_v;
        println!(
            "{:<16} {:>9} {:>9} {:>11} {:>11}   ({:.3}, {:.3})  {:.0}",
            r.spec.name,
            kpa(t.vs_true.max()),
            kpa(t.vs_true.mean()),
            kpa(t.vs_measured.max()),
            kpa(t.vs_measured.mean()),
            r.last.theta_hat[0],
            r.last.theta_hat[1],
            r.last.d_hat
        );
    }
    for (name, max, mean) in PAPER_TABLE_V {
        println!("paper {name:<10} {max:>9.2} {mean:>9.2}   (test truck, measured pressure)");
    }
    Ok(())
}

fn simulate(quiet: bool, sc: &Scenario) -> Result<(), String> {
    let start = Instant::now();
    let mut summary = RunSummary::default();
    let mut pr = progress(quiet, "simulate");
    let sim = sc.simulate().map_err(|e| e.to_string())?;
    let total = sim.len_total() as f64;
    for s in sim {
        summary.add(&s);
        if s.k % 1000 == 0 {
            pr(s.k as f64 / total);
        }
    }
    if !quiet {
        eprintln!("\rsimulate: done in {:.2} s", start.elapsed().as_secs_f64());
    }
    println!("samples            {}", summary.samples);
    println!("tracking error     rms {:.3} mm, max {:.3} mm", summary.rms_tracking * 1e3, summary.max_tracking * 1e3);
    println!("p_A range          {:.1} - {:.1} kPa", summary.p_a_range.0 / 1e3, summary.p_a_range.1 / 1e3);
    println!("p_B range          {:.1} - {:.1} kPa", summary.p_b_range.0 / 1e3, summary.p_b_range.1 / 1e3);
    Ok(())
}

fn main() -> ExitCode {
    let cli = match Cli::try_parse() {
        Ok(c) => c,
        Err(e) => {
            // Help and version go to stdout with success; usage errors to stderr.
            let _ = e.print();
            return if e.use_stderr() { ExitCode::from(2) } else { ExitCode::SUCCESS };
        }
    };
    let result = match &cli.command {
        Command::Reproduce { scenario: name, duration, seed } => {
            scenario(name, *duration, *seed).and_then(|sc| reproduce(cli.quiet, &sc))
        }
        Command::Simulate { scenario: name, duration, seed } => {
            scenario(name, *duration, *seed).and_then(|sc| simulate(cli.quiet, &sc))
        }
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("clutch: error: {e}");
            ExitCode::FAILURE
        }
    }
}
