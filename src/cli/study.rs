//! `clutch study`: a grid of scenarios x seeds x observers on all cores, its tables.

use std::path::PathBuf;
use std::sync::Mutex;
use std::time::Instant;

use clap::Args;
use clutch_lab::observers::comparison_set;
use clutch_lab::simulate::check_duration;
use clutch_lab::study::{Study, StudyError, StudyOptions, StudyScenario};
use clutch_recording::output::{same_file, write};
use clutch_recording::Encoding;

use super::args::{encoding, seed_list, ObserverArgs, SeedList};
use super::console::{done, emit, note};
use super::error::{output_error, Error};

// The options of `study` (its help text is the doc comment of `Command::Study`).
#[derive(Debug, Args)]
pub struct StudyArgs {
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
}

pub fn run(quiet: bool, a: &StudyArgs) -> Result<(), Error> {
    let duration = check_duration(a.duration)?;
    if a.threads == Some(0) {
        return Err(Error::NoThreads);
    }
    let observers = a.observers.selection().specs_or(comparison_set)?;
    if observers.is_empty() && a.record_dir.is_none() {
        return Err(Error::NothingToDo);
    }
    let scenarios =
        a.scenarios.iter().map(|name| StudyScenario::parse(name, duration)).collect::<Result<Vec<_>, _>>()?;
    if let (Some(o), Some(j)) = (&a.out, &a.json) {
        if o == j || same_file(o, j) {
            return Err(Error::SameOutput { path: o.clone() });
        }
    }
    let study = Study { scenarios, seeds: a.seeds.0.clone(), observers };
    let options = StudyOptions { threads: a.threads, record_dir: a.record_dir.clone(), encoding: a.encoding };
    let start = Instant::now();
    let last = Mutex::new(Instant::now());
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
        .map_err(|e| match e {
            StudyError::RecordDir { path, source } => Error::Folder { option: "--record-dir", path, source },
            e => e.into(),
        })?;
    done(quiet, "study", start);
    if let (Some(dir), false) = (&a.record_dir, quiet) {
        let n = result.runs.len();
        note(format_args!("study: {n} recording{} in {}\n", if n == 1 { "" } else { "s" }, dir.display()));
    }
    let markdown = result.to_markdown();
    if let Some(path) = &a.out {
        write(path, &markdown).map_err(output_error(path))?;
    }
    if let Some(path) = &a.json {
        write(path, format!("{}\n", result.to_json())).map_err(output_error(path))?;
    }
    emit(&markdown)
}
