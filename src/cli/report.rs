//! `clutch report`: Table V, parameter values and load curves of a recording, with the
//! checks of `--window` and `--times` against what the file holds.

use std::path::PathBuf;

use clap::Args;
use clutch_lab::metrics::{at_time, REPORT_TIMES};
use clutch_lab::report::{report_file, ReportOptions};
use clutch_model::Shortest;

use super::args::{finite, pair};
use super::console::{emit, warn};
use super::error::Error;

// The options of `report` (its help text is the doc comment of `Command::Report`).
#[derive(Debug, Args)]
pub struct ReportArgs {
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
}

/// `a to b s`.
fn span(a: f64, b: f64) -> String {
    format!("{} to {} s", Shortest(a), Shortest(b))
}

pub fn run(a: &ReportArgs) -> Result<(), Error> {
    if let Some((start, end)) = a.window {
        if !(start < end) {
            return Err(Error::WindowOrder { start, end });
        }
    }
    let times = a.times.clone().unwrap_or_else(|| REPORT_TIMES.to_vec());
    let r = report_file(&a.file, &ReportOptions { window: a.window, times: times.clone() })?;
    if r.measurements == 0 && r.channels.is_empty() {
        // A file cut before its channels is damaged, not a file of other channels.
        return Err(match r.damage {
            Some(d) => Error::ReportedDamage(d),
            None => Error::NoChannels { file: a.file.clone() },
        });
    }
    let (first, last) = (r.t_start, r.t_end);
    if let (Some((start, end)), true) = (a.window, r.measurements > 0) {
        // A window without measurements would give an empty Table V: an error. One that
        // only reaches past them is a warning: Table V covers the part inside.
        if end < first || start > last {
            return Err(Error::WindowOutside { start, end, measured: span(first, last) });
        }
        if start < first || end > last {
            warn(&format!(
                "window {},{} s reaches past the measurements ({}); Table V covers {}",
                Shortest(start),
                Shortest(end),
                span(first, last),
                span(start.max(first), end.min(last))
            ));
        }
    }
    if a.times.is_some() && !r.channels.is_empty() {
        // A time may fall past a short recording or into a gap: the rest of the table is
        // still useful, so this is a warning.
        for &t in &times {
            if !r.channels.iter().any(|c| c.params_at.iter().any(|p| at_time(p.0, t))) {
                warn(&format!(
                    "--times {}: no estimate at {} s (the measurements run from {}), not reported",
                    Shortest(t),
                    Shortest(t),
                    span(first, last)
                ));
            }
        }
    }
    if !r.crc_checked && r.damage.is_none() {
        warn(&format!(
            "{} stores no CRC over its messages (0 everywhere): damage to them could not be noticed",
            a.file.display()
        ));
    }
    if a.json {
        emit(&format!("{}\n", r.to_json()))?;
    } else {
        emit(&r.to_markdown())?;
    }
    match r.damage {
        Some(d) => Err(Error::ReportedDamage(d)),
        None => Ok(()),
    }
}
