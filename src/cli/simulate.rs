//! `clutch simulate`: one run, its summary, and with `--out` its recording.

use std::fmt::Write as _;
use std::path::PathBuf;
use std::time::Instant;

use clap::Args;
use clutch_lab::simulate::{feedback_of, simulate, RecordTo};
use clutch_model::TrackingMetrics;
use clutch_recording::Encoding;

use super::args::{encoding, ObserverArgs, ScenarioArgs};
use super::console::{done, emit, progress};
use super::error::Error;

// The options of `simulate` (its help text is the doc comment of `Command::Simulate`).
#[derive(Debug, Args)]
pub struct SimulateArgs {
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
}

/// Tracking errors in mm.
fn tracking(m: &TrackingMetrics) -> String {
    format!(
        "rms {:.3} mm, max {:.3} mm (last 10 s {:.3} mm), overshoot {:.3} mm, slip rms {:.3} mm",
        m.all.rms * 1e3,
        m.all.max_abs * 1e3,
        m.settled.max_abs * 1e3,
        m.step.max_overshoot * 1e3,
        m.slip.rms * 1e3
    )
}

pub fn run(quiet: bool, a: &SimulateArgs) -> Result<(), Error> {
    let start = Instant::now();
    // Everything is validated before a file is opened.
    let choice = a.scenario.choice();
    let mut sc = choice.scenario()?;
    let specs = a.observers.selection().specs()?;
    if let Some(arg) = &a.feedback {
        sc.feedback = feedback_of(arg, &specs)?;
    }
    let record = a.out.as_deref().map(|path| RecordTo { path, encoding: a.encoding });
    let run = simulate(&choice.name, &sc, &specs, record, progress(quiet, "simulate"))?;
    done(quiet, "simulate", start);
    let mut text = String::new();
    if let (Some(path), Some(s)) = (&a.out, &run.recording) {
        let _ = writeln!(text, "recording          {} ({} messages, {} chunks)", path.display(), s.messages, s.chunks);
    }
    let _ = writeln!(text, "samples            {}", run.summary.samples);
    let _ = writeln!(text, "controller fed     {}", sc.feedback.label());
    let _ = writeln!(text, "tracking error     {}", tracking(&run.tracking));
    if let Some(t) = &run.true_feedback {
        let _ = writeln!(text, "  true feedback    {}", tracking(t));
        if !run.stable() {
            let _ = writeln!(text, "  UNSTABLE         the loop closed on the observer's estimates did not settle");
        }
    }
    let (p_a, p_b) = (run.summary.p_a_range, run.summary.p_b_range);
    let _ = writeln!(text, "p_A range          {:.1} - {:.1} kPa", p_a.0 / 1e3, p_a.1 / 1e3);
    let _ = writeln!(text, "p_B range          {:.1} - {:.1} kPa", p_b.0 / 1e3, p_b.1 / 1e3);
    emit(&text)?;
    if run.stable() {
        Ok(())
    } else {
        Err(Error::Unstable)
    }
}
