//! Replay: run observers over the measurements of a recording and write a new recording
//! with the measurements, the truth (if the input has it) and the new estimates.
//!
//! Any MCAP file whose `/measurements` channel follows the documented schema replays,
//! whoever wrote it. Estimates already in the input are not copied. The input is streamed:
//! memory stays bounded by one chunk whatever the length of the recording.

use std::io::{Read, Seek, Write};
use std::path::Path;

use clutch_model::Shortest;
use clutch_observer::Estimate;

use crate::metadata;
use crate::observers::{self, ObserverError, ObserverSet, ObserverSpec};
use crate::output::{same_file, OutputFile};
use crate::recording::{
    EstimateRecord, Item, MetadataMap, Reader, Recorder, RecorderOptions, RecordingError, RecordingSummary,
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
    // Everything that can be checked is checked before a file is opened.
    observers::validate(specs)?;
    if same_file(input, output) {
        let e = RecordingError::SameFile { input: input.to_owned(), output: output.to_owned() };
        return Err(ReplayError::Output(e));
    }
    let reader = Reader::open(input).map_err(ReplayError::Input)?;
    let file = input.display().to_string();
    let out = OutputFile::create(output)
        .map_err(|source| ReplayError::Output(RecordingError::Create { path: output.to_owned(), source }))?;
    // Dropped on an error, the output file removes its temporary file: an existing output
    // stays as it was.
    let label = output.display().to_string();
    let (mut out, report) = replay_into(reader, out, &file, &label, specs, progress)?;
    out.commit().map_err(|e| ReplayError::Output(RecordingError::Write { file: label, source: e.into() }))?;
    Ok(report)
}

/// Metadata of the replay's output: the input's, without the writer's own record and the
/// input's observers, plus the new observers and where the data came from.
fn output_metadata(input: &MetadataMap, file: &str, specs: &[ObserverSpec]) -> MetadataMap {
    let mut md: MetadataMap = input
        .iter()
        .filter(|(k, _)| {
            k.as_str() != crate::recording::CLUTCH_METADATA && !k.starts_with("observer.") && !k.starts_with("gains.")
        })
        .map(|(k, v)| (k.clone(), v.clone()))
        .collect();
    let mut replay = std::collections::BTreeMap::new();
    replay.insert("source".to_string(), file.to_string());
    replay.insert("observers".to_string(), specs.iter().map(|s| s.name.as_str()).collect::<Vec<_>>().join(","));
    md.insert("replay".into(), replay);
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
    replay_into(reader, writer, file, "<memory>", specs, progress).map(|(_, report)| report)
}

/// The streaming core: replays into `writer` (errors name it `label`) and hands it back
/// finished.
fn replay_into<R: Read, W: Write + Seek>(
    mut reader: Reader<R>,
    writer: W,
    file: &str,
    label: &str,
    specs: &[ObserverSpec],
    mut progress: impl FnMut(u64),
) -> Result<(W, ReplayReport), ReplayError> {
    let md = output_metadata(reader.metadata(), file, specs);
    let epoch_ns = reader
        .metadata()
        .get(crate::recording::CLUTCH_METADATA)
        .and_then(|m| m.get("epoch_ns"))
        .and_then(|s| s.parse().ok())
        .unwrap_or(crate::recording::SIMULATION_EPOCH_NS);
    let options = RecorderOptions { epoch_ns, ..RecorderOptions::default() };
    let mut rec =
        Recorder::with_label(writer, &md, options, label.to_owned(), |_| Ok(())).map_err(ReplayError::Output)?;
    let mut observers: Option<ObserverSet> = None;
    let mut samples = 0u64;
    let mut previous = f64::NEG_INFINITY;
    let mut input_damage = None;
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
                samples += 1;
                if samples.is_multiple_of(10_000) {
                    progress(samples);
                }
            }
            Ok(Item::Truth(t)) => rec.write_truth(&t).map_err(ReplayError::Output)?,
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
    let (writer, output) = rec.finish_into_inner().map_err(ReplayError::Output)?;
    let last = observers.map(|set| set.named().map(|(n, e)| (n.to_owned(), *e)).collect()).unwrap_or_default();
    Ok((writer, ReplayReport { samples, output, input_damage, last }))
}
