//! `clutch calibrate`: a truck's parameters identified from recorded runs, written as the
//! observer configuration that `simulate`, `study`, `replay` and Python take.

use std::path::PathBuf;

use clap::Args;
use clutch_lab::calibration::{
    calibrate, observer_config_text, read_recordings, to_markdown, CalibrationOptions, Parameter, PressureUse,
    Progress, DEFAULT_PARAMETERS, MAX_STARTS,
};
use clutch_recording::output::{write_pending, OutputPlan};

use super::console::{emit, note};
use super::error::{output_error, Error};

// The options of `calibrate` (its help text is the doc comment of `Command::Calibrate`).
#[derive(Debug, Args)]
pub struct CalibrateArgs {
    /// Recordings of one actuator (MCAP, as `simulate`, `study --record-dir` or `import`
    /// write them): the measured position, the duties and, where recorded, p_a_meas.
    #[arg(required = true)]
    recordings: Vec<PathBuf>,
    /// Compare the chamber-A pressure too; every recording must have it (a test bench or
    /// an instrumented truck).
    #[arg(long, conflicts_with = "position_only")]
    with_pressure: bool,
    /// Compare the position alone, as a production truck records it (some parameters are
    /// then not identifiable; the report says which).
    #[arg(long)]
    position_only: bool,
    /// The parameters to estimate, comma separated [default: c_supp,c_ex,f,k_z,theta,d]:
    /// c_supp, c_ex, c_r, f, k_z, theta (both weights), theta[0], theta[1], d, m, v_a0,
    /// v_b0, p_s. The others keep the starting model's values.
    #[arg(long, value_delimiter = ',')]
    params: Option<Vec<String>>,
    /// Write the calibrated model as an observer configuration (`--config` of `simulate`,
    /// `study` and `replay`; `clutch.Config.from_json(text, over=clutch.Config())` in
    /// Python); written only if every parameter is identifiable.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Write the Markdown report (also printed) to this file.
    #[arg(long)]
    report: Option<PathBuf>,
    /// Accept parameters that are not identifiable (they are listed) and write `--out`
    /// anyway.
    #[arg(long)]
    allow_unidentifiable: bool,
    /// Threads for the Jacobian [default: every core]; the result does not depend on it.
    #[arg(long)]
    threads: Option<usize>,
    /// Fit from this many starting points (1 to 17) and keep the fit of lowest cost: the
    /// starting model, then every parameter 1.35 times up, down, and in balanced patterns.
    /// Against a local minimum when the start may be far off; each costs a whole fit.
    #[arg(long, default_value_t = 1)]
    starts: usize,
    /// No progress on stderr.
    #[arg(short, long)]
    quiet: bool,
}

pub fn run(a: &CalibrateArgs) -> Result<(), Error> {
    let parameters = match &a.params {
        None => DEFAULT_PARAMETERS.to_vec(),
        Some(names) => Parameter::parse_list(names).map_err(|e| Error::Usage(format!("--params: {e}")))?,
    };
    if a.threads == Some(0) {
        return Err(Error::Usage("--threads 0: give at least one thread".to_owned()));
    }
    // Every file is planned before anything is read or written.
    let mut plan = OutputPlan::new();
    for r in &a.recordings {
        plan.input(r);
    }
    if let Some(out) = &a.out {
        plan.output("--out", out)?;
    }
    if let Some(report) = &a.report {
        plan.output("--report", report)?;
    }
    let recordings = read_recordings(&a.recordings)?;
    let pressure = if a.with_pressure {
        PressureUse::Required
    } else if a.position_only {
        PressureUse::Ignored
    } else {
        PressureUse::WhereRecorded
    };
    if !(1..=MAX_STARTS).contains(&a.starts) {
        return Err(Error::Usage(format!("--starts {}: give 1 to {MAX_STARTS}", a.starts)));
    }
    let options = CalibrationOptions {
        parameters,
        pressure,
        threads: a.threads,
        starts: a.starts,
        ..CalibrationOptions::default()
    };
    let quiet = a.quiet;
    let mut progress = |p: &Progress| {
        if !quiet {
            let it = p.step;
            let of = if p.starts > 1 { format!("start {} of {}, ", p.start, p.starts) } else { String::new() };
            note(format_args!(
                "calibrate: {of}step {:2}, cost {:.6e}, {} simulations\n",
                it.iteration, it.cost, it.evaluations
            ));
        }
    };
    let calibration = calibrate(recordings, &options, &mut progress)?;
    let names: Vec<String> = a.recordings.iter().map(|p| p.display().to_string()).collect();
    let markdown = to_markdown(&calibration, &names);
    let identifiable = calibration.require_identifiable();
    // Files are complete under temporary names before the report is printed, and replace
    // their targets only after it.
    let report = match &a.report {
        Some(path) => Some((path, write_pending(path, &markdown).map_err(output_error(path))?)),
        None => None,
    };
    let config = match (&a.out, &identifiable) {
        (Some(path), Ok(())) => Some((path, pending_config(path, &calibration)?)),
        (Some(path), Err(_)) if a.allow_unidentifiable => Some((path, pending_config(path, &calibration)?)),
        _ => None,
    };
    emit(&markdown)?;
    if let Some((path, file)) = report {
        file.commit().map_err(output_error(path))?;
    }
    if let Err(e) = identifiable {
        if !a.allow_unidentifiable {
            if a.out.is_some() {
                note(format_args!("clutch: --out not written: a parameter is not identifiable\n"));
            }
            return Err(e.into());
        }
        super::console::warn(&e.to_string());
    }
    if let Some((path, file)) = config {
        file.commit().map_err(output_error(path))?;
        note(format_args!("calibrate: wrote {}\n", path.display()));
    }
    Ok(())
}

fn pending_config(
    path: &std::path::Path,
    calibration: &clutch_lab::calibration::Calibration,
) -> Result<clutch_recording::output::PendingFile, Error> {
    write_pending(path, observer_config_text(calibration)).map_err(output_error(path))
}
