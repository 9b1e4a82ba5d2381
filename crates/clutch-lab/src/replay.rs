//! Replay: run observers over the measurements of a recording and write a new recording
//! with the measurements, the truth (if the input has it) and the new estimates.
//!
//! Any MCAP file whose `/measurements` channel follows the documented schema replays,
//! whoever wrote it. Estimates already in the input are not copied. The input is streamed:
//! memory stays bounded by one chunk whatever the length of the recording.
//!
//! The input's metadata records are copied only when they are verified (their CRC, or the
//! data section CRC in a pass over the file first); the output never carries a record that
//! differs from what was written. An output made from a damaged input says so: its `replay`
//! record has [`INPUT_DAMAGE_KEY`], which [`doctor`](clutch_recording::doctor) reports.

use std::collections::{BTreeMap, VecDeque};
use std::fs::File;
use std::io::{BufReader, Read, Seek, Write};
use std::path::{Path, PathBuf};

use clutch_model::Shortest;
use clutch_observer::Estimate;

use crate::metadata;
use crate::metrics::{table_v_window, TableV, TABLE_V_SPAN};
use crate::observers::{self, ObserverError, ObserverSet, ObserverSpec};
use clutch_recording::output::{same_file, OutputFile, PendingFile};
use clutch_recording::{
    check_data_section, Encoding, EstimateRecord, Item, MetadataMap, MetadataStatus, Reader, Recorder, RecorderOptions,
    RecordingError, RecordingSummary, CLUTCH_METADATA, INPUT_DAMAGE_KEY, INPUT_METADATA_KEY, REPLAY_METADATA,
    SIMULATION_EPOCH_NS,
};

/// Errors of a replay.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum ReplayError {
    /// The input cannot be opened or read at all.
    #[error("{0}")]
    Input(RecordingError),
    /// The output cannot be written.
    #[error("output: {0}")]
    Output(RecordingError),
    /// The input has no measurements.
    #[error("{file}: no messages on /measurements (not a clutch recording, or empty)")]
    NoMeasurements {
        /// The input.
        file: String,
    },
    /// Measurement times go backwards.
    #[error(
        "{file}: measurement at t = {} s follows t = {} s (times must not decrease)",
        Shortest(*.t),
        Shortest(*.previous)
    )]
    OutOfOrder {
        /// The input.
        file: String,
        /// Previous time, s.
        previous: f64,
        /// This time, s.
        t: f64,
    },
    /// An observer cannot start.
    #[error(transparent)]
    Observer(#[from] ObserverError),
}

/// How a replay writes its output.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReplayOptions {
    /// Message encoding of the output (default protobuf).
    pub encoding: Encoding,
    /// Write the output file's chunks on a thread of their own (default), so that
    /// compression runs on another core ([`Recorder::in_background`]). A fleet that
    /// already keeps every core busy replays without it.
    pub writer_thread: bool,
    /// Where the output of a damaged input goes (default: where any other output goes).
    pub damaged: DamagedOutput,
}

impl Default for ReplayOptions {
    fn default() -> Self {
        Self { encoding: Encoding::default(), writer_thread: true, damaged: DamagedOutput::default() }
    }
}

/// Where [`replay_file_with`] puts the output of a damaged input (see
/// [`ReplayReport::damage`]): what could be read before the damage, with the damage recorded.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum DamagedOutput {
    /// Over the output, as the output of an intact input: the replay did what it could.
    #[default]
    Replace,
    /// Beside the output under a new name, `<stem>.damaged<ext>` (then `.damaged-2`, ...;
    /// never the name of an existing file, [`PendingFile::keep_beside`]), the output left as it
    /// was: for callers to whom a damaged input is a failure (`clutch replay`).
    Beside,
}

impl DamagedOutput {
    /// The tag of the name beside the output ([`Beside`](Self::Beside)).
    pub const TAG: &'static str = "damaged";
}

/// The last [`TABLE_V_SPAN`] seconds of a replay: every observer's `p_hat_A` and the
/// measured pressure per sample, the true pressure per truth record. Bounded memory: a
/// little more than the window is kept.
#[derive(Debug, Default)]
struct Trailing {
    observers: usize,
    /// `(t, p_a_meas or NaN)` per sample.
    samples: VecDeque<(f64, f64)>,
    /// `p_hat_A` of each observer per sample, `observers` values per sample.
    p_hat: VecDeque<f64>,
    /// `(t, p_a)` per truth record.
    truth: VecDeque<(f64, f64)>,
}

impl Trailing {
    /// Keep a little more than the window, for the rounding of sample times.
    const KEEP: f64 = TABLE_V_SPAN + 0.5;

    fn add_sample(&mut self, t: f64, p_a_meas: Option<f64>, estimates: impl Iterator<Item = f64>) {
        self.samples.push_back((t, p_a_meas.unwrap_or(f64::NAN)));
        self.p_hat.extend(estimates);
        while self.samples.front().is_some_and(|(t0, _)| *t0 < t - Self::KEEP) {
            self.samples.pop_front();
            for _ in 0..self.observers {
                self.p_hat.pop_front();
            }
        }
    }

    fn add_truth(&mut self, t: f64, p_a: f64) {
        self.truth.push_back((t, p_a));
        while self.truth.front().is_some_and(|(t0, _)| *t0 < t - Self::KEEP) {
            self.truth.pop_front();
        }
    }

    /// Table V of each observer over the last [`TABLE_V_SPAN`] s of the samples; truth
    /// records are matched to samples by time.
    fn scores(&self) -> Vec<TableV> {
        let Some(&(t_end, _)) = self.samples.back() else { return Vec::new() };
        let (t0, t1) = table_v_window(t_end);
        let mut out = vec![TableV::new(t0, t1); self.observers];
        let mut truth = self.truth.iter().peekable();
        for (k, &(t, p_meas)) in self.samples.iter().enumerate() {
            // The truth record of this sample time, if any (both streams are in time order).
            while truth.peek().is_some_and(|(tt, _)| *tt < t - 0.5e-6) {
                truth.next();
            }
            let p_true = truth.peek().filter(|(tt, _)| (tt - t).abs() <= 0.5e-6).map(|(_, p)| *p);
            for (i, table_v) in out.iter_mut().enumerate() {
                let Some(&p_hat) = self.p_hat.get(k * self.observers + i) else { continue };
                if let Some(p) = p_true {
                    table_v.vs_true.add(t, p_hat, p);
                }
                table_v.vs_measured.add(t, p_hat, p_meas);
            }
        }
        out
    }
}

/// What a replay did.
#[derive(Debug)]
pub struct ReplayReport {
    /// Measurements replayed.
    pub samples: u64,
    /// The output's summary.
    pub output: RecordingSummary,
    /// The input was damaged or truncated here: everything before was replayed and the
    /// output is complete.
    pub input_damage: Option<RecordingError>,
    /// The last estimate of each observer, in the order given.
    pub last: Vec<(String, Estimate<f64>)>,
    /// What was known of the input's metadata: copied into the output only when
    /// [`Verified`](MetadataStatus::Verified).
    pub input_metadata: MetadataStatus,
    /// Table V of each observer (in the order given) over the last 10 s of the samples:
    /// against the recorded truth (if the input has `/truth`) and the measured pressure (if
    /// it has `p_a_meas`); a side without data has no samples (`max()` is `None`).
    pub scores: Vec<(String, TableV)>,
    /// Whether the input had metadata records at all.
    pub input_has_metadata: bool,
    /// Whether any CRC of the input was checked ([`Reader::crc_checked`]); without one,
    /// damage to it could not have been noticed.
    pub input_crc_checked: bool,
    /// Whether the input stores no CRC over its messages ([`Reader::crc_absent`]): the
    /// samples replayed before a damage could not be checked either.
    pub input_crc_absent: bool,
    /// Where the output is: its target or, for a damaged input replayed with
    /// [`DamagedOutput::Beside`], the name beside it; `None` while it is pending
    /// ([`replay_file_pending`]).
    pub written: Option<PathBuf>,
}

impl ReplayReport {
    /// The damage of the input, if it was damaged: where it stopped the replay, or its
    /// metadata (whose records then were not copied); the output records it either way.
    pub fn damage(&self) -> Option<String> {
        match (&self.input_damage, &self.input_metadata) {
            (Some(e), MetadataStatus::Damaged(why)) => Some(format!("{e}; metadata: {why}")),
            (Some(e), _) => Some(e.to_string()),
            (None, MetadataStatus::Damaged(why)) => Some(format!("metadata: {why}")),
            (None, _) => None,
        }
    }
}

/// Replay `input` into `output` with the observers `specs`; `progress` sees the number of
/// measurements done every 10 000.
///
/// The observers are checked and `output` is compared with `input` (by identity:
/// [`same_file`]) before either is opened. The output is written through an [`OutputFile`]:
/// an existing `output` is replaced only when the replay succeeds, and stays byte for byte as
/// it was after any error.
///
/// # Errors
/// Invalid observers (a bad or repeated name, an invalid configuration), an output that is
/// the input ([`RecordingError::SameFile`]), an unreadable input, an unwritable output, an
/// input without measurements, or measurement times that decrease. Damage after the start of
/// the input is not an error: it is reported in [`ReplayReport::input_damage`].
pub fn replay_file(
    input: &Path,
    output: &Path,
    specs: &[ObserverSpec],
    progress: impl FnMut(u64),
) -> Result<ReplayReport, ReplayError> {
    replay_file_with(input, output, specs, ReplayOptions::default(), progress)
}

/// [`replay_file`] with options.
///
/// # Errors
/// As [`replay_file`].
pub fn replay_file_with(
    input: &Path,
    output: &Path,
    specs: &[ObserverSpec],
    options: ReplayOptions,
    progress: impl FnMut(u64),
) -> Result<ReplayReport, ReplayError> {
    let (pending, mut report) = replay_file_pending(input, output, specs, options, progress)?;
    let placed = match (options.damaged, report.damage()) {
        (DamagedOutput::Beside, Some(_)) => pending.keep_beside(DamagedOutput::TAG),
        _ => pending.commit(),
    };
    let written =
        placed.map_err(|source| ReplayError::Output(RecordingError::Create { path: output.to_owned(), source }))?;
    report.written = Some(written);
    Ok(report)
}

/// [`replay_file_with`], the output left complete under its temporary name ([`PendingFile`])
/// for the caller to commit or keep beside once it knows whether the command succeeded
/// (`options.damaged` is the caller's business then).
///
/// # Errors
/// As [`replay_file`].
pub fn replay_file_pending(
    input: &Path,
    output: &Path,
    specs: &[ObserverSpec],
    options: ReplayOptions,
    progress: impl FnMut(u64),
) -> Result<(PendingFile, ReplayReport), ReplayError> {
    // Everything that can be checked is checked before a file is opened.
    observers::validate(specs)?;
    observers::refuse_oracles(specs)?;
    if same_file(input, output) {
        let e = RecordingError::SameFile { input: input.to_owned(), output: output.to_owned() };
        return Err(ReplayError::Output(e));
    }
    let reader = Reader::open(input).map_err(ReplayError::Input)?;
    let file = input.display().to_string();
    // Metadata without a CRC of its own is checked by a pass to the data section CRC
    // (without decompressing) before any of it is used; only in a regular file, which can
    // be read twice (not a pipe).
    let metadata = match reader.metadata_status() {
        MetadataStatus::Unverified if std::fs::metadata(input).is_ok_and(|m| m.is_file()) => match File::open(input) {
            Ok(f) => check_data_section(BufReader::with_capacity(1 << 16, f)),
            Err(_) => MetadataStatus::Unverified,
        },
        status => status.clone(),
    };
    let out = OutputFile::create(output)
        .map_err(|source| ReplayError::Output(RecordingError::Create { path: output.to_owned(), source }))?;
    // Dropped on an error, the output file removes its temporary file: an existing output
    // stays as it was.
    let label = output.display().to_string();
    let start = if options.writer_thread { Recorder::in_background } else { Ok };
    let destination = Destination { writer: out, label: &label, start };
    let (out, report) = replay_into(reader, &metadata, destination, &file, specs, options, progress)?;
    let pending = out.finish().map_err(|e| ReplayError::Output(RecordingError::Write { file: label, source: e }))?;
    Ok((pending, report))
}

/// Metadata of the replay's output: the input's records, if `status` says they are as
/// written, without the writer's own record and the input's observers; the new observers;
/// and the `replay` record: where the data came from, whether the input's metadata was
/// copied, and the input's damage if it is known to be damaged (or was made from a damaged
/// file itself).
fn output_metadata(input: &MetadataMap, status: &MetadataStatus, file: &str, specs: &[ObserverSpec]) -> MetadataMap {
    let mut replay = BTreeMap::new();
    replay.insert("source".to_string(), file.to_string());
    replay.insert("observers".to_string(), specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(","));
    let mut md = MetadataMap::new();
    match status {
        MetadataStatus::Verified => {
            md = input
                .iter()
                .filter(|(k, _)| {
                    k.as_str() != CLUTCH_METADATA
                        && k.as_str() != REPLAY_METADATA
                        && !k.starts_with("observer.")
                        && !k.starts_with("gains.")
                })
                .map(|(k, v)| (k.clone(), v.clone()))
                .collect();
            replay.insert(INPUT_METADATA_KEY.to_string(), "copied".to_string());
            if let Some(damage) = input.get(REPLAY_METADATA).and_then(|r| r.get(INPUT_DAMAGE_KEY)) {
                replay.insert(
                    INPUT_DAMAGE_KEY.to_string(),
                    format!("the input was replayed from a damaged file: {damage}"),
                );
            }
        }
        MetadataStatus::Damaged(why) => {
            replay.insert(INPUT_METADATA_KEY.to_string(), format!("not copied: damaged: {why}"));
            replay.insert(INPUT_DAMAGE_KEY.to_string(), format!("metadata: {why}"));
        }
        _ if input.is_empty() => {
            replay.insert(INPUT_METADATA_KEY.to_string(), "none in the input".to_string());
        }
        _ => {
            let why = "not copied: it could not be verified (no metadata CRC, and no data section CRC reached)";
            replay.insert(INPUT_METADATA_KEY.to_string(), why.to_string());
        }
    }
    md.insert(REPLAY_METADATA.into(), replay);
    metadata::add_observers(&mut md, specs);
    md
}

/// Replay from any reader into any writer (the streaming core of [`replay_file`]).
///
/// # Errors
/// As [`replay_file`].
pub fn replay<R: Read, W: Write + Seek>(
    reader: Reader<R>,
    writer: W,
    file: &str,
    specs: &[ObserverSpec],
    progress: impl FnMut(u64),
) -> Result<ReplayReport, ReplayError> {
    observers::validate(specs)?;
    observers::refuse_oracles(specs)?;
    let metadata = reader.metadata_status().clone();
    let destination = Destination { writer, label: "<memory>", start: Ok };
    replay_into(reader, &metadata, destination, file, specs, ReplayOptions::default(), progress)
        .map(|(_, report)| report)
}

/// Where a replay writes: the writer, the name its errors give it, and what the recorder
/// becomes before the replay starts (for a file, one with a writer thread).
struct Destination<'a, W: Write + Seek> {
    writer: W,
    label: &'a str,
    start: fn(Recorder<W>) -> Result<Recorder<W>, RecordingError>,
}

/// The streaming core: replays into `destination` and hands its writer back finished. `metadata` is
/// what is known of the input's metadata.
fn replay_into<R: Read, W: Write + Seek>(
    mut reader: Reader<R>,
    metadata: &MetadataStatus,
    destination: Destination<'_, W>,
    file: &str,
    specs: &[ObserverSpec],
    options: ReplayOptions,
    mut progress: impl FnMut(u64),
) -> Result<(W, ReplayReport), ReplayError> {
    let md = output_metadata(reader.metadata(), metadata, file, specs);
    // The epoch of the log times: from verified metadata; else, in a file of ours, the one
    // the first message's log time implies (a chunk's CRC protects it); else the default.
    let recorded = reader.metadata().get(CLUTCH_METADATA).and_then(|m| m.get("epoch_ns")).and_then(|s| s.parse().ok());
    let epoch_ns = match metadata {
        MetadataStatus::Verified => recorded,
        _ => reader.implied_epoch_ns().filter(|_| reader.is_ours()),
    }
    .unwrap_or(SIMULATION_EPOCH_NS);
    let recorder = RecorderOptions { epoch_ns, encoding: options.encoding, ..RecorderOptions::default() };
    let rec = Recorder::with_name(destination.writer, &md, recorder, destination.label.to_owned())
        .map_err(ReplayError::Output)?;
    let mut rec = (destination.start)(rec).map_err(ReplayError::Output)?;
    let mut observers: Option<ObserverSet> = None;
    let mut samples = 0u64;
    let mut previous = f64::NEG_INFINITY;
    let mut input_damage = None;
    let mut trailing = Trailing { observers: specs.len(), ..Trailing::default() };
    for item in reader.by_ref() {
        match item {
            Ok(Item::Measurement(m)) => {
                if m.t < previous {
                    return Err(ReplayError::OutOfOrder { file: file.to_string(), previous, t: m.t });
                }
                previous = m.t;
                let set = match observers.as_mut() {
                    None => observers.insert(ObserverSet::start(specs, &m.sample())?),
                    Some(set) => {
                        set.update(&m.sample());
                        set
                    }
                };
                rec.write_measurement(&m).map_err(ReplayError::Output)?;
                for (name, e) in set.named() {
                    rec.write_estimate(name, &EstimateRecord::new(m.t, e)).map_err(ReplayError::Output)?;
                }
                trailing.add_sample(m.t, m.p_a_meas, set.named().map(|(_, e)| e.p_hat_a));
                samples += 1;
                if samples.is_multiple_of(10_000) {
                    progress(samples);
                }
            }
            Ok(Item::Truth(t)) => {
                trailing.add_truth(t.t, t.p_a);
                rec.write_truth(&t).map_err(ReplayError::Output)?;
            }
            Ok(Item::Estimate { .. }) => {}
            Err(e) => {
                input_damage = Some(e);
                break;
            }
        }
    }
    if samples == 0 {
        return match input_damage {
            Some(e) => Err(ReplayError::Input(e)),
            None => Err(ReplayError::NoMeasurements { file: file.to_string() }),
        };
    }
    if let Some(e) = &input_damage {
        // Found after the data started: a second `replay` record, after the data, says so.
        let mut marked = md.get(REPLAY_METADATA).cloned().unwrap_or_default();
        let text = match marked.get(INPUT_DAMAGE_KEY) {
            Some(before) => format!("{before}; {e}"),
            None => e.to_string(),
        };
        marked.insert(INPUT_DAMAGE_KEY.to_string(), text);
        rec.write_metadata(REPLAY_METADATA, marked).map_err(ReplayError::Output)?;
    }
    let (writer, output) = rec.finish_into_inner().map_err(ReplayError::Output)?;
    let last = observers.map(|set| set.named().map(|(n, e)| (n.to_owned(), *e)).collect()).unwrap_or_default();
    let input_metadata = metadata.clone();
    let scores = specs.iter().map(|s| s.name.clone()).zip(trailing.scores()).collect();
    let report = ReplayReport {
        samples,
        output,
        input_damage,
        last,
        input_metadata,
        scores,
        input_has_metadata: !reader.metadata().is_empty(),
        input_crc_checked: reader.crc_checked(),
        input_crc_absent: reader.crc_absent(),
        written: None,
    };
    Ok((writer, report))
}
