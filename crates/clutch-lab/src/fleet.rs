//! Fleet replay: many recordings replayed on all cores, one output per input, and a summary
//! table of every file and observer (Table V where the input has the truth or a measured
//! pressure, the final parameters, the status).
//!
//! A damaged input is replayed up to its damage and listed as damaged; an input that cannot
//! be replayed at all (missing, not MCAP, no measurements) is listed with its error. Neither
//! stops the other files. Each file is replayed by [`replay_file_with`], so each output is
//! the file a single `replay` would write, byte for byte, whatever the number of threads.

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use serde::Serialize;

use crate::observers::ObserverSpec;
use crate::replay::{replay_file_with, ReplayError, ReplayOptions, ReplayReport};

/// Errors that stop a fleet replay before it starts.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum FleetError {
    /// No input was given or found.
    #[error("no recordings to replay (give files, folders or glob patterns)")]
    NoInputs,
    /// A glob pattern does not parse.
    #[error("bad pattern {pattern:?}: {detail}")]
    Pattern {
        /// The pattern.
        pattern: String,
        /// What is wrong with it.
        detail: String,
    },
    /// A folder cannot be listed.
    #[error("{}: {source}", path.display())]
    Folder {
        /// The folder.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// The output folder cannot be created.
    #[error("{}: {source}", path.display())]
    OutDir {
        /// The folder.
        path: PathBuf,
        /// The operating system's reason.
        source: std::io::Error,
    },
    /// Two inputs would write the same output.
    #[error("{first} and {second} would both write {output}: replay them into different folders")]
    SameOutput {
        /// One input.
        first: PathBuf,
        /// The other input.
        second: PathBuf,
        /// The output both would write.
        output: PathBuf,
    },
    /// A report file (the summary table, its JSON) names an input, an output or another
    /// report, under any spelling or link.
    #[error("{option} {}: that is {clash}; give it a name of its own", path.display())]
    ReportPath {
        /// The option or argument that names the report (`--summary`, `--json`).
        option: String,
        /// The report's path.
        path: PathBuf,
        /// What else the path names, as text: "the input ...", "the output of ...".
        clash: String,
    },
    /// `threads` is 0.
    #[error("threads must be at least 1")]
    NoThreads,
    /// The outputs are not one per input.
    #[error("{inputs} inputs but {outputs} outputs: give one output per input")]
    Outputs {
        /// Inputs given.
        inputs: usize,
        /// Outputs given.
        outputs: usize,
    },
    /// The observers are invalid.
    #[error(transparent)]
    Observer(#[from] crate::observers::ObserverError),
}

/// The recordings an argument list names, in order, each once: a file as it is (a missing
/// one too: its replay then fails and is listed), a folder's `*.mcap` files (recursively,
/// sorted), and the matches of a glob pattern (`*`, `?`, `[..]`; sorted) for an argument that
/// is not an existing path. A pattern without a match is kept, to be listed as missing.
///
/// # Errors
/// A pattern that does not parse, a folder that cannot be read, or no argument at all.
pub fn resolve_inputs(args: &[PathBuf]) -> Result<Vec<PathBuf>, FleetError> {
    let mut out: Vec<PathBuf> = Vec::new();
    for arg in args {
        if arg.is_dir() {
            let mut found = Vec::new();
            mcap_files(arg, &mut found)?;
            found.sort();
            out.extend(found);
        } else if !arg.exists() && arg.to_str().is_some_and(|s| s.contains(['*', '?', '['])) {
            let pattern = arg.to_string_lossy();
            let paths = glob::glob(&pattern)
                .map_err(|e| FleetError::Pattern { pattern: pattern.to_string(), detail: e.to_string() })?;
            let mut found: Vec<PathBuf> = paths.filter_map(Result::ok).filter(|p| p.is_file()).collect();
            found.sort();
            if found.is_empty() {
                out.push(arg.clone());
            }
            out.extend(found);
        } else {
            out.push(arg.clone());
        }
    }
    let mut seen = std::collections::BTreeSet::new();
    out.retain(|p| seen.insert(p.clone()));
    if out.is_empty() {
        return Err(FleetError::NoInputs);
    }
    Ok(out)
}

fn mcap_files(dir: &Path, out: &mut Vec<PathBuf>) -> Result<(), FleetError> {
    let entries = std::fs::read_dir(dir).map_err(|source| FleetError::Folder { path: dir.to_owned(), source })?;
    for entry in entries {
        let path = entry.map_err(|source| FleetError::Folder { path: dir.to_owned(), source })?.path();
        if path.is_dir() {
            mcap_files(&path, out)?;
        } else if path.extension().is_some_and(|e| e == "mcap") {
            out.push(path);
        }
    }
    Ok(())
}

/// The output of each input: `out_dir/<input's file name>`.
///
/// # Errors
/// Two inputs with the same file name.
pub fn output_paths(inputs: &[PathBuf], out_dir: &Path) -> Result<Vec<PathBuf>, FleetError> {
    let mut outputs: Vec<PathBuf> = Vec::with_capacity(inputs.len());
    for input in inputs {
        let name = input.file_name().map_or_else(|| "recording.mcap".into(), |n| n.to_owned());
        let output = out_dir.join(name);
        if let Some(k) = outputs.iter().position(|o| *o == output) {
            return Err(FleetError::SameOutput { first: inputs[k].clone(), second: input.clone(), output });
        }
        outputs.push(output);
    }
    Ok(outputs)
}

pub use clutch_recording::output::names_one_file;
use clutch_recording::output::OutputPlan;

/// What a fleet replay will do, checked before anything is written: the inputs the
/// arguments name ([`resolve_inputs`]), the output of each in the folder
/// ([`output_paths`]), and the observers.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FleetPlan {
    /// The inputs, in order, each once.
    pub inputs: Vec<PathBuf>,
    /// The output of each input.
    pub outputs: Vec<PathBuf>,
    /// The folder of the outputs.
    pub out_dir: PathBuf,
}

impl FleetPlan {
    /// The plan of replaying what `args` name into `out_dir` with `specs`.
    ///
    /// # Errors
    /// Invalid observers, or as [`resolve_inputs`] and [`output_paths`].
    pub fn new(args: &[PathBuf], out_dir: &Path, specs: &[ObserverSpec]) -> Result<Self, FleetError> {
        crate::observers::validate(specs)?;
        let inputs = resolve_inputs(args)?;
        let outputs = output_paths(&inputs, out_dir)?;
        Ok(Self { inputs, outputs, out_dir: out_dir.to_owned() })
    }

    /// Checks the report files `reports` (an option name and a path each) before anything
    /// runs: none may be an input, the output of an input or another report, under any
    /// spelling or link ([`names_one_file`]).
    ///
    /// # Errors
    /// [`FleetError::ReportPath`] naming the first clash.
    pub fn check_reports(&self, reports: &[(&str, &Path)]) -> Result<(), FleetError> {
        let mut plan = OutputPlan::new();
        for input in &self.inputs {
            plan.input(input);
        }
        for (input, output) in self.inputs.iter().zip(&self.outputs) {
            plan.known(format!("the output {} of {}", output.display(), input.display()), output);
        }
        for &(option, path) in reports {
            plan.output(option, path).map_err(|c| FleetError::ReportPath {
                option: c.what,
                path: c.path,
                clash: c.clash,
            })?;
        }
        Ok(())
    }

    /// Creates the output folder (and its parents) if it is missing.
    ///
    /// # Errors
    /// [`FleetError::OutDir`] with the operating system's reason.
    pub fn create_out_dir(&self) -> Result<(), FleetError> {
        std::fs::create_dir_all(&self.out_dir)
            .map_err(|source| FleetError::OutDir { path: self.out_dir.clone(), source })
    }

    /// Creates the output folder and replays every input ([`replay_many`]).
    ///
    /// # Errors
    /// As [`create_out_dir`](Self::create_out_dir) and [`replay_many`].
    pub fn replay(
        &self,
        specs: &[ObserverSpec],
        options: FleetOptions,
        progress: &(dyn Fn(usize, usize) + Sync),
    ) -> Result<FleetReport, FleetError> {
        self.create_out_dir()?;
        replay_many(&self.inputs, &self.outputs, specs, options, progress)
    }
}

/// How a fleet replay runs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FleetOptions {
    /// Worker threads (default: every core); the outputs do not depend on it.
    pub threads: Option<usize>,
    /// How each file is replayed (without a writer thread per file when the fleet uses
    /// every core).
    pub replay: ReplayOptions,
}

impl FleetOptions {
    /// Checks the options (done by [`replay_many`] too, before anything runs).
    ///
    /// # Errors
    /// [`FleetError::NoThreads`] for `threads` 0.
    pub fn validate(&self) -> Result<(), FleetError> {
        if self.threads == Some(0) {
            return Err(FleetError::NoThreads);
        }
        Ok(())
    }
}

/// What became of one input.
#[derive(Debug)]
pub enum Outcome {
    /// Replayed; if the input was damaged, up to the damage (`report.input_damage`).
    Replayed(Box<ReplayReport>),
    /// Not replayed: why (nothing was written).
    Failed(ReplayError),
}

/// One input of a fleet replay.
#[derive(Debug)]
pub struct FileResult {
    /// The input.
    pub input: PathBuf,
    /// Its output: where it was written (beside the planned one for a damaged input replayed
    /// with [`DamagedOutput::Beside`](crate::replay::DamagedOutput::Beside)).
    pub output: PathBuf,
    /// What happened.
    pub outcome: Outcome,
    /// Wall time of its replay, s.
    pub wall_s: f64,
}

impl FileResult {
    /// `ok`, `damaged` (replayed up to the damage, or with damaged metadata not copied) or
    /// `failed`.
    pub fn status(&self) -> &'static str {
        match &self.outcome {
            Outcome::Replayed(r) if r.damage().is_some() => "damaged",
            Outcome::Replayed(_) => "ok",
            Outcome::Failed(_) => "failed",
        }
    }

    /// The damage or the failure, as text.
    pub fn error(&self) -> Option<String> {
        match &self.outcome {
            Outcome::Replayed(r) => r.damage(),
            Outcome::Failed(e) => Some(e.to_string()),
        }
    }

    /// One row per observer (one row without an observer for a failed file).
    pub fn rows(&self) -> Vec<FleetRow> {
        let base = FleetRow {
            file: self.input.display().to_string(),
            output: self.output.display().to_string(),
            status: self.status(),
            error: self.error(),
            samples: 0,
            observer: None,
            max_vs_true_kpa: None,
            mean_vs_true_kpa: None,
            max_vs_measured_kpa: None,
            mean_vs_measured_kpa: None,
            theta_hat_1: None,
            theta_hat_2: None,
            d_hat: None,
            f_hat: None,
            wall_s: self.wall_s,
        };
        let Outcome::Replayed(report) = &self.outcome else { return vec![base] };
        if report.last.is_empty() {
            return vec![FleetRow { samples: report.samples, ..base }];
        }
        let k = |x: Option<f64>| x.map(|v| v / 1e3);
        report
            .last
            .iter()
            .map(|(name, e)| {
                let tv = report.scores.iter().find(|(n, _)| n == name).map(|(_, t)| *t);
                FleetRow {
                    samples: report.samples,
                    observer: Some(name.clone()),
                    max_vs_true_kpa: k(tv.and_then(|t| t.vs_true.max())),
                    mean_vs_true_kpa: k(tv.and_then(|t| t.vs_true.mean())),
                    max_vs_measured_kpa: k(tv.and_then(|t| t.vs_measured.max())),
                    mean_vs_measured_kpa: k(tv.and_then(|t| t.vs_measured.mean())),
                    theta_hat_1: Some(e.theta_hat[0]),
                    theta_hat_2: Some(e.theta_hat[1]),
                    d_hat: Some(e.d_hat),
                    f_hat: Some(e.f_hat),
                    ..base.clone()
                }
            })
            .collect()
    }
}

/// One file and observer of the summary (kPa over the last 10 s of the file).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FleetRow {
    /// The input.
    pub file: String,
    /// Its output.
    pub output: String,
    /// `ok`, `damaged` or `failed`.
    pub status: &'static str,
    /// The damage or the failure.
    pub error: Option<String>,
    /// Measurements replayed.
    pub samples: u64,
    /// The observer (none for a failed file or a replay without observers).
    pub observer: Option<String>,
    /// Table V max against the truth, kPa (files with `/truth`).
    pub max_vs_true_kpa: Option<f64>,
    /// Table V mean against the truth, kPa.
    pub mean_vs_true_kpa: Option<f64>,
    /// Table V max against `p_a_meas`, kPa (files that measured the pressure).
    pub max_vs_measured_kpa: Option<f64>,
    /// Table V mean against `p_a_meas`, kPa.
    pub mean_vs_measured_kpa: Option<f64>,
    /// Final `theta_hat_1`.
    pub theta_hat_1: Option<f64>,
    /// Final `theta_hat_2`.
    pub theta_hat_2: Option<f64>,
    /// Final `D_hat`, N s/m.
    pub d_hat: Option<f64>,
    /// Final `F_hat`, N.
    pub f_hat: Option<f64>,
    /// Wall time of the file's replay, s.
    pub wall_s: f64,
}

/// A whole fleet replay.
#[derive(Debug)]
pub struct FleetReport {
    /// Every input, in the order given.
    pub files: Vec<FileResult>,
    /// Threads used.
    pub threads: usize,
    /// Wall time, s.
    pub wall_s: f64,
}

#[derive(Serialize)]
struct FleetJson<'a> {
    files: usize,
    ok: usize,
    damaged: usize,
    failed: usize,
    threads: usize,
    wall_s: f64,
    rows: &'a [FleetRow],
}

impl FleetReport {
    /// Files with the status `status`.
    pub fn count(&self, status: &str) -> usize {
        self.files.iter().filter(|f| f.status() == status).count()
    }

    /// Every row, file by file.
    pub fn rows(&self) -> Vec<FleetRow> {
        self.files.iter().flat_map(FileResult::rows).collect()
    }

    /// The summary as Markdown: a line of counts, the table, and the damaged and failed files
    /// with their errors.
    pub fn to_markdown(&self) -> String {
        let mut s = format!(
            "Replayed {} files on {} threads in {:.2} s: {} ok, {} damaged (replayed up to the damage), {} failed.\n\n",
            self.files.len(),
            self.threads,
            self.wall_s,
            self.count("ok"),
            self.count("damaged"),
            self.count("failed")
        );
        s.push_str("Table V over the last 10 s of each file, kPa: against the recorded truth and against the measured pressure.\n\n");
        s.push_str("| file | status | samples | observer | max vs true | mean vs true | max vs measured | mean vs measured | θ̂_1 | θ̂_2 | D̂ | F̂ | wall (s) |\n");
        s.push_str("|---|---|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|\n");
        let p = |x: Option<f64>, digits: usize| x.map_or_else(|| "-".to_owned(), |v| format!("{v:.digits$}"));
        for r in self.rows() {
            s.push_str(&format!(
                "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.2} |\n",
                r.file,
                r.status,
                r.samples,
                r.observer.as_deref().unwrap_or("-"),
                p(r.max_vs_true_kpa, 2),
                p(r.mean_vs_true_kpa, 2),
                p(r.max_vs_measured_kpa, 2),
                p(r.mean_vs_measured_kpa, 2),
                p(r.theta_hat_1, 3),
                p(r.theta_hat_2, 3),
                p(r.d_hat, 0),
                p(r.f_hat, 0),
                r.wall_s
            ));
        }
        let bad: Vec<&FileResult> = self.files.iter().filter(|f| f.status() != "ok").collect();
        if !bad.is_empty() {
            s.push_str("\nDamaged or failed:\n\n");
            for f in bad {
                s.push_str(&format!("- {} ({}): {}\n", f.input.display(), f.status(), f.error().unwrap_or_default()));
            }
        }
        s
    }

    /// The summary as JSON: counts, threads, wall time and every row.
    pub fn to_json(&self) -> String {
        let rows = self.rows();
        let j = FleetJson {
            files: self.files.len(),
            ok: self.count("ok"),
            damaged: self.count("damaged"),
            failed: self.count("failed"),
            threads: self.threads,
            wall_s: self.wall_s,
            rows: &rows,
        };
        serde_json::to_string_pretty(&j).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }
}

/// Replays each of `inputs` into the matching `outputs` with the observers `specs` on
/// `options.threads` threads (default every core). `progress(done, all)` is called after each
/// file, from the worker that finished it.
///
/// # Errors
/// Invalid observers or unequal `inputs` and `outputs`; each file's own errors are in its
/// [`FileResult`].
pub fn replay_many(
    inputs: &[PathBuf],
    outputs: &[PathBuf],
    specs: &[ObserverSpec],
    options: FleetOptions,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<FleetReport, FleetError> {
    crate::observers::validate(specs)?;
    crate::observers::refuse_oracles(specs)?;
    options.validate()?;
    if inputs.is_empty() {
        return Err(FleetError::NoInputs);
    }
    if inputs.len() != outputs.len() {
        return Err(FleetError::Outputs { inputs: inputs.len(), outputs: outputs.len() });
    }
    let start = Instant::now();
    let cores = crate::experiment::cores();
    let threads = options.threads.unwrap_or(cores).min(inputs.len());
    // Every core replays a file: a writer thread per file would only compete for them.
    let replay = ReplayOptions { writer_thread: threads < cores, ..options.replay };
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let results: Mutex<Vec<Option<FileResult>>> = Mutex::new((0..inputs.len()).map(|_| None).collect());
    std::thread::scope(|scope| {
        for _ in 0..threads {
            scope.spawn(|| loop {
                let i = next.fetch_add(1, Ordering::Relaxed);
                let (Some(input), Some(output)) = (inputs.get(i), outputs.get(i)) else { break };
                let t0 = Instant::now();
                let (outcome, written) = match replay_file_with(input, output, specs, replay, |_| {}) {
                    Ok(report) => {
                        // Beside the output for a damaged input (`DamagedOutput::Beside`).
                        let written = report.written.clone().unwrap_or_else(|| output.clone());
                        (Outcome::Replayed(Box::new(report)), written)
                    }
                    Err(e) => (Outcome::Failed(e), output.clone()),
                };
                let result =
                    FileResult { input: input.clone(), output: written, outcome, wall_s: t0.elapsed().as_secs_f64() };
                if let Ok(mut r) = results.lock() {
                    if let Some(slot) = r.get_mut(i) {
                        *slot = Some(result);
                    }
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, inputs.len());
            });
        }
    });
    let files = results.into_inner().unwrap_or_else(|p| p.into_inner()).into_iter().flatten().collect();
    Ok(FleetReport { files, threads, wall_s: start.elapsed().as_secs_f64() })
}
