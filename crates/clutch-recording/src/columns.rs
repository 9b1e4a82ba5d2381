//! Whole recordings as columns: [`read_columns`] reads a file into them, [`write_columns`]
//! writes them into a new file sample by sample, as a live recorder would.

use std::collections::BTreeMap;
use std::path::Path;

use crate::error::RecordingError;
use crate::format::MetadataMap;
use crate::output::PendingFile;
use crate::reader::{Item, Reader};
use crate::recorder::{Recorder, RecorderOptions, RecordingSummary};
use crate::schema::{check_estimate_name, EstimateColumns, MeasurementColumns, TruthColumns};

/// A whole recording as columns.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Columns {
    /// The metadata records.
    pub metadata: MetadataMap,
    /// `/measurements`.
    pub measurements: MeasurementColumns,
    /// `/truth` (empty for real data).
    pub truth: TruthColumns,
    /// `/estimate/<name>` by name.
    pub estimates: BTreeMap<String, EstimateColumns>,
}

impl Columns {
    /// Appends one item.
    pub fn push(&mut self, item: Item) {
        match item {
            Item::Measurement(m) => self.measurements.push(&m),
            Item::Truth(r) => self.truth.push(&r),
            Item::Estimate { name, record } => self.estimates.entry(name).or_default().push(record),
        }
    }
}

/// Reads a whole file into columns; any damage is an error (use [`Reader`] to get the valid
/// part of a damaged file).
pub fn read_columns(path: impl AsRef<Path>) -> Result<Columns, RecordingError> {
    let mut reader = Reader::open(path)?;
    let mut columns = Columns::default();
    for item in reader.by_ref() {
        columns.push(item?);
    }
    columns.metadata = reader.metadata().clone();
    Ok(columns)
}

/// Writes a new recording at `path` from columns, sample by sample as a live recorder
/// would: measurement `i`, then truth record `i` and estimate `i` of each observer, in the
/// order of `estimates` (which is the order of their channels). The recording is written
/// beside `path` and renamed over it only when complete ([`Recorder::create_with`]), so an
/// existing file is replaced only on success.
///
/// # Errors
/// A column whose length is not that of the measurement times, or an observer name that
/// cannot form a topic (both before the file is opened); a time that cannot be logged, a
/// status that cannot be encoded, a failed write.
pub fn write_columns(
    path: impl AsRef<Path>,
    metadata: &MetadataMap,
    measurements: &MeasurementColumns,
    truth: Option<&TruthColumns>,
    estimates: &[(String, EstimateColumns)],
    options: RecorderOptions,
) -> Result<RecordingSummary, RecordingError> {
    let (file, summary) = write_columns_pending(path, metadata, measurements, truth, estimates, options)?;
    let target = file.target().display().to_string();
    file.commit().map_err(|source| RecordingError::Write { file: target, source })?;
    Ok(summary)
}

/// As [`write_columns`], with the file complete but not in place: it replaces `path` only
/// when the caller commits it (once the whole command has succeeded).
///
/// # Errors
/// As [`write_columns`].
pub fn write_columns_pending(
    path: impl AsRef<Path>,
    metadata: &MetadataMap,
    measurements: &MeasurementColumns,
    truth: Option<&TruthColumns>,
    estimates: &[(String, EstimateColumns)],
    options: RecorderOptions,
) -> Result<(PendingFile, RecordingSummary), RecordingError> {
    let n = measurements.t.len();
    let mut lengths: Vec<(String, usize)> = Vec::new();
    let mut add = |prefix: &str, columns: Vec<(&'static str, usize)>| {
        lengths.extend(columns.into_iter().map(|(name, len)| (format!("{prefix}{name}"), len)));
    };
    add("measurements.", measurements.lengths());
    if let Some(truth) = truth {
        add("truth.", truth.lengths());
    }
    for (name, columns) in estimates {
        check_estimate_name(name)?;
        add(&format!("estimates[{name:?}]."), columns.lengths());
    }
    if let Some((column, len)) = lengths.into_iter().find(|(_, len)| *len != n) {
        return Err(RecordingError::ColumnLength { column, len, expected: n });
    }
    let mut rec = Recorder::create_with(path, metadata, options)?;
    for i in 0..n {
        if let Some(m) = measurements.get(i) {
            rec.write_measurement(&m)?;
        }
        if let Some(r) = truth.and_then(|c| c.get(i)) {
            rec.write_truth(&r)?;
        }
        for (name, columns) in estimates {
            if let Some(r) = columns.get(i) {
                rec.write_estimate(name, &r)?;
            }
        }
    }
    rec.finish_pending()
}
