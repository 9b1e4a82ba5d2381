//! MCAP recordings through `clutch_recording` and `clutch_lab::replay`: read a file into
//! arrays, write arrays into a file, replay a file with observers.

use std::collections::BTreeMap;
use std::path::PathBuf;

use clutch_lab::fleet::{self, FileResult, FleetOptions};
use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_lab::replay::ReplayOptions;
use clutch_observer::ESTIMATE_FIELDS;
use clutch_recording::{
    is_estimate_name, read_columns, Encoding, EstimateRecord, MeasurementColumns, MetadataMap, MetadataStatus,
    Recorder, RecorderOptions, RecordingError, RecordingSummary, TruthColumns,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{bools, column, labels, required_column, same_length, Columns};
use crate::config::Config;
use crate::errors::{input_error, observer_error, recording_error};
use crate::observer::{status_code, status_label, Estimate};
use crate::params::Params;
use crate::scenario::Scenario;

/// Named float columns as a `dict` of numpy arrays.
fn float_dict<'py>(py: Python<'py>, columns: Vec<(&'static str, Vec<f64>)>) -> PyResult<Bound<'py, PyDict>> {
    let mut cols = Columns::new(py);
    for (name, column) in columns {
        cols = cols.f64(name, column)?;
    }
    Ok(cols.finish())
}

/// Read a whole recording into arrays (the GIL released): a `dict` with `metadata`
/// (record name -> key -> value), `measurements` (`t`, `position`, `u_supp`, `u_ex`,
/// `p_a_meas`, NaN where not measured), `truth` (`t`, `y`, `v`, `z`, `m_a`, `m_b`, `p_a`,
/// `p_b`; `None` without a truth channel) and `estimates` (observer name -> the arrays of
/// `run_observer` plus `t`). Any damage raises `clutch.RecordingError`.
#[pyfunction]
pub fn read_recording(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let c = py.detach(|| read_columns(&path)).map_err(|e| recording_error(&e))?;
    let measurements = float_dict(py, c.measurements.into_named())?;
    let truth = if c.truth.t.is_empty() { None } else { Some(float_dict(py, c.truth.into_named())?) };
    let estimates = PyDict::new(py);
    for (name, mut e) in c.estimates {
        let status: Vec<u8> = e.status.iter().map(|s| status_code(s)).collect();
        let mut cols = Columns::new(py).f64("t", std::mem::take(&mut e.t))?;
        for (field, column) in e.scalars() {
            cols = cols.f64(field, column)?;
        }
        let cols = cols.bool("adapting", e.adapting)?.u8("status", status)?.item("status_labels", e.status)?.finish();
        estimates.set_item(name, cols)?;
    }
    Ok(Columns::new(py)
        .item("metadata", c.metadata)?
        .item("measurements", measurements)?
        .item("truth", truth)?
        .item("estimates", estimates)?
        .finish())
}

fn summary_dict<'py>(py: Python<'py>, s: RecordingSummary) -> PyResult<Bound<'py, PyDict>> {
    Ok(Columns::new(py)
        .item("messages", s.messages)?
        .item("chunks", s.chunks)?
        .item("topic_messages", s.topic_messages)?
        .finish())
}

/// The float columns of `d` that the `from_named` constructors ask for, converted; a
/// conversion error is kept and reported after the constructor returns.
fn named_columns<T>(
    d: &Bound<'_, PyDict>,
    what: &str,
    build: impl FnOnce(&mut dyn FnMut(&str) -> Option<Vec<f64>>) -> Result<T, &'static str>,
) -> PyResult<T> {
    let mut failure = None;
    let mut get = |name: &str| match column(d, name) {
        Ok(c) => c,
        Err(e) => {
            failure.get_or_insert(e);
            None
        }
    };
    let built = build(&mut get);
    if let Some(e) = failure {
        return Err(e);
    }
    built.map_err(|name| input_error("missing", name, format!("{what} needs a column {name:?}")))
}

/// Check that every named length equals `t`'s.
fn check_lengths(lengths: &[(&str, usize)]) -> PyResult<usize> {
    same_length(lengths)
}

/// The estimate columns of one observer, as records to write.
fn estimate_records(name: &str, t: &[f64], d: &Bound<'_, PyDict>) -> PyResult<Vec<EstimateRecord>> {
    let what = format!("estimates[{name:?}]");
    let mut scalars = Vec::with_capacity(ESTIMATE_FIELDS.len());
    for field in ESTIMATE_FIELDS {
        scalars.push(required_column(d, field.name, &what)?);
    }
    let adapting = match d.get_item("adapting")? {
        Some(a) => bools("adapting", &a)?,
        None => vec![false; t.len()],
    };
    let status = match d.get_item("status")? {
        Some(s) => labels("status", &s, status_label)?,
        None => vec!["ok".to_owned(); t.len()],
    };
    let mut lengths = vec![("t", t.len())];
    lengths.extend(ESTIMATE_FIELDS.iter().zip(&scalars).map(|(f, c)| (f.name, c.len())));
    lengths.extend([("adapting", adapting.len()), ("status", status.len())]);
    check_lengths(&lengths)?;
    Ok((0..t.len())
        .map(|i| {
            let values = core::array::from_fn(|k| scalars[k][i]);
            EstimateRecord::from_values(t[i], values, adapting[i], status[i].clone())
        })
        .collect())
}

/// Write arrays into a new recording at `path`, sample by sample as a live recorder would:
/// each measurement, then the truth and every estimate at its time. The arrays and names are
/// checked first; the file is written beside `path` and renamed over it only when complete,
/// so an existing file is replaced only on success.
///
/// `measurements` needs `t`, `position`, `u_supp`, `u_ex` (`p_a_meas` optional, NaN =
/// not measured); `truth`, if given, `y`, `v`, `z`, `m_a`, `m_b`, `p_a`, `p_b`; each
/// estimate the arrays of `run_observer` (`adapting` and `status` optional). Every array
/// has the length of `t`. `metadata` adds named string maps. Returns the summary:
/// `messages`, `chunks`, `topic_messages`.
#[pyfunction]
#[pyo3(signature = (path, measurements, truth = None, estimates = None, metadata = None, encoding = "protobuf"))]
#[allow(clippy::too_many_arguments)]
pub fn write_recording<'py>(
    py: Python<'py>,
    path: PathBuf,
    measurements: &Bound<'py, PyDict>,
    truth: Option<&Bound<'py, PyDict>>,
    estimates: Option<&Bound<'py, PyDict>>,
    metadata: Option<MetadataMap>,
    encoding: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let m = named_columns(measurements, "measurements", |get| MeasurementColumns::from_named(get))?;
    let n = check_lengths(&m.lengths())?;
    let truth = match truth {
        None => None,
        Some(d) => {
            // The truth's times are the measurements'.
            let cols = named_columns(d, "truth", |get| {
                TruthColumns::from_named(|name| if name == "t" { Some(m.t.clone()) } else { get(name) })
            })?;
            check_lengths(&cols.lengths())?;
            Some(cols)
        }
    };
    let mut est: Vec<(String, Vec<EstimateRecord>)> = Vec::new();
    if let Some(e) = estimates {
        for (name, d) in e.iter() {
            let name: String = name.extract()?;
            // Checked before the file is opened.
            if !is_estimate_name(&name) {
                let e = RecordingError::InvalidEstimateName { name };
                return Err(recording_error(&e));
            }
            let d = d
                .cast::<PyDict>()
                .map_err(|_| input_error("dtype", &name, format!("estimates[{name:?}] must be a dict of arrays")))?;
            est.push((name.clone(), estimate_records(&name, &m.t, d)?));
        }
    }
    let encoding = encoding_of(encoding)?;
    let metadata = metadata.unwrap_or_default();
    let summary = py
        .detach(|| {
            let mut rec =
                Recorder::create_with(&path, &metadata, RecorderOptions { encoding, ..RecorderOptions::default() })?;
            for i in 0..n {
                if let Some(measurement) = m.get(i) {
                    rec.write_measurement(&measurement)?;
                }
                if let Some(record) = truth.as_ref().and_then(|c| c.get(i)) {
                    rec.write_truth(&record)?;
                }
                for (name, records) in &est {
                    rec.write_estimate(name, &records[i])?;
                }
            }
            rec.finish()
        })
        .map_err(|e| recording_error(&e))?;
    summary_dict(py, summary)
}

/// The metadata records of a simulated run, as the Rust program writes them: `scenario`
/// (named `name`), `params` and `truth_params` (the nominal and the true parameters) and,
/// for each `(name, Config)` of `observers`, `observer.<name>` and `gains.<name>`.
#[pyfunction]
#[pyo3(signature = (scenario, observers = Vec::new(), name = "custom"))]
pub fn simulation_metadata(scenario: &Scenario, observers: Vec<(String, Config)>, name: &str) -> MetadataMap {
    let specs: Vec<ObserverSpec> = observers.into_iter().map(|(n, c)| ObserverSpec::new(n, *c.rust())).collect();
    metadata::simulation_metadata(name, &scenario.0, &specs)
}

/// A metadata record of `params`: each field's value as JSON text (as the Rust program
/// writes `params` and `truth_params`).
#[pyfunction]
pub fn params_metadata(params: &Params) -> BTreeMap<String, String> {
    metadata::params_metadata(&params.0)
}

/// `Params` from a metadata record written as `params_metadata` writes it (missing fields
/// take the defaults); `None` if it does not describe valid parameters.
#[pyfunction]
pub fn params_from_metadata(record: BTreeMap<String, String>) -> Option<Params> {
    metadata::params_from_record(&record).map(Params)
}

/// Replay the measurements of the recording `input` with `observers` (pairs of a name and
/// a `Config`) and write `output`: the measurements, the truth if the input has one, and
/// every observer's estimates (`clutch_lab::replay`, the GIL released). The observers are
/// checked and `output` must not be `input` (by identity) before either is opened; an
/// existing `output` is replaced only on success. Returns `samples`, `messages`, `chunks`,
/// `topic_messages`, `input_damage` (the error text if the input was damaged: everything
/// before the damage was replayed, and the output records it), `input_metadata`
/// (`verified`, `unverified` or `damaged: ...`; the input's metadata is copied only when
/// verified) and `last` (name -> the last `Estimate`).
#[pyfunction]
#[pyo3(signature = (input, output, observers, encoding = "protobuf"))]
pub fn replay<'py>(
    py: Python<'py>,
    input: PathBuf,
    output: PathBuf,
    observers: Vec<(String, Config)>,
    encoding: &str,
) -> PyResult<Bound<'py, PyDict>> {
    let options = ReplayOptions { encoding: encoding_of(encoding)?, ..ReplayOptions::default() };
    let specs: Vec<ObserverSpec> = observers.into_iter().map(|(name, c)| ObserverSpec::new(name, *c.rust())).collect();
    let report = py
        .detach(|| clutch_lab::replay::replay_file_with(&input, &output, &specs, options, |_| {}))
        .map_err(|e| replay_error(&e))?;
    let last: BTreeMap<String, Estimate> = report.last.into_iter().map(|(n, e)| (n, Estimate(e))).collect();
    Ok(Columns::new(py)
        .item("samples", report.samples)?
        .item("messages", report.output.messages)?
        .item("chunks", report.output.chunks)?
        .item("topic_messages", report.output.topic_messages)?
        .item("input_damage", report.input_damage.map(|e| e.to_string()))?
        .item("input_metadata", metadata_label(&report.input_metadata))?
        .item("last", last)?
        .finish())
}

/// `verified`, `unverified` or `damaged: <why>`.
fn metadata_label(status: &MetadataStatus) -> String {
    match status {
        MetadataStatus::Verified => "verified".to_owned(),
        MetadataStatus::Damaged(why) => format!("damaged: {why}"),
        _ => "unverified".to_owned(),
    }
}

fn replay_error(e: &clutch_lab::replay::ReplayError) -> PyErr {
    use clutch_lab::replay::ReplayError;
    match e {
        ReplayError::Input(r) | ReplayError::Output(r) => recording_error(r),
        ReplayError::Observer(x) => observer_error(x),
        other => crate::errors::recording_kind_error(replay_kind(other), other.to_string()),
    }
}

fn replay_kind(e: &clutch_lab::replay::ReplayError) -> &'static str {
    use clutch_lab::replay::ReplayError;
    match e {
        ReplayError::NoMeasurements { .. } => "no_measurements",
        ReplayError::OutOfOrder { .. } => "out_of_order",
        _ => "other",
    }
}

/// The encoding named `name` ("protobuf" or "json"), or `clutch.InputError`.
pub fn encoding_of(name: &str) -> PyResult<Encoding> {
    Encoding::parse(name).ok_or_else(|| {
        input_error(
            "value",
            "encoding",
            format!("unknown encoding {name:?} (expected one of {})", Encoding::NAMES.join(", ")),
        )
    })
}

/// The summary rows of one replayed file as JSON text (`clutch_lab::fleet::FleetRow`).
fn rows_json(result: &FileResult) -> String {
    serde_json::to_string(&result.rows()).unwrap_or_else(|e| format!("[{{\"error\": \"{e}\"}}]"))
}

/// Replay one file for a fleet (`clutch_lab::fleet`), the GIL released: the file's summary
/// rows as JSON text. A damaged, missing or unreadable input is a row with its status and
/// error, never an exception; invalid observers raise `clutch.ConfigError`.
#[pyfunction]
#[pyo3(signature = (input, output, observers, encoding = "protobuf"))]
pub fn replay_rows(
    py: Python<'_>,
    input: PathBuf,
    output: PathBuf,
    observers: Vec<(String, Config)>,
    encoding: &str,
) -> PyResult<String> {
    // A task of a Dask worker: one core, so no writer thread of its own.
    let replay = ReplayOptions { encoding: encoding_of(encoding)?, writer_thread: false };
    let options = FleetOptions { threads: Some(1), replay };
    let specs: Vec<ObserverSpec> = observers.into_iter().map(|(name, c)| ObserverSpec::new(name, *c.rust())).collect();
    let report = py
        .detach(|| fleet::replay_many(&[input], &[output], &specs, options, &|_, _| {}))
        .map_err(|e| fleet_error(&e))?;
    Ok(report.files.first().map_or_else(|| "[]".to_owned(), rows_json))
}

/// Replay many files on `threads` threads (default every core) into `out_dir`, the GIL
/// released (`clutch_lab::fleet`): inputs are files, folders (their `*.mcap`) or glob
/// patterns. Returns the summary rows as JSON text and the Markdown summary.
#[pyfunction]
#[pyo3(signature = (inputs, out_dir, observers, threads = None, encoding = "protobuf"))]
pub fn replay_many(
    py: Python<'_>,
    inputs: Vec<PathBuf>,
    out_dir: PathBuf,
    observers: Vec<(String, Config)>,
    threads: Option<usize>,
    encoding: &str,
) -> PyResult<(String, String)> {
    let options = FleetOptions {
        threads,
        replay: ReplayOptions { encoding: encoding_of(encoding)?, ..ReplayOptions::default() },
    };
    options.validate().map_err(|e| input_error("value", "threads", e.to_string()))?;
    let specs: Vec<ObserverSpec> = observers.into_iter().map(|(name, c)| ObserverSpec::new(name, *c.rust())).collect();
    let report = py
        .detach(|| {
            let inputs = fleet::resolve_inputs(&inputs)?;
            let outputs = fleet::output_paths(&inputs, &out_dir)?;
            std::fs::create_dir_all(&out_dir)
                .map_err(|source| fleet::FleetError::Folder { path: out_dir.clone(), source })?;
            fleet::replay_many(&inputs, &outputs, &specs, options, &|_, _| {})
        })
        .map_err(|e| fleet_error(&e))?;
    let rows = serde_json::to_string(&report.rows()).unwrap_or_else(|e| format!("[{{\"error\": \"{e}\"}}]"));
    Ok((rows, report.to_markdown()))
}

/// The inputs `inputs` name (files, folders, glob patterns) and their outputs in `out_dir`,
/// checked as `replay_many` checks them (and the observers), without replaying: the plan a
/// Dask client submits file by file.
#[pyfunction]
pub fn fleet_plan(
    inputs: Vec<PathBuf>,
    out_dir: PathBuf,
    observers: Vec<(String, Config)>,
) -> PyResult<(Vec<String>, Vec<String>)> {
    let specs: Vec<ObserverSpec> = observers.into_iter().map(|(name, c)| ObserverSpec::new(name, *c.rust())).collect();
    clutch_lab::observers::validate(&specs).map_err(|e| observer_error(&e))?;
    let inputs = fleet::resolve_inputs(&inputs).map_err(|e| fleet_error(&e))?;
    let outputs = fleet::output_paths(&inputs, &out_dir).map_err(|e| fleet_error(&e))?;
    let text = |v: Vec<PathBuf>| v.into_iter().map(|p| p.to_string_lossy().into_owned()).collect();
    Ok((text(inputs), text(outputs)))
}

fn fleet_error(e: &fleet::FleetError) -> PyErr {
    match e {
        fleet::FleetError::Observer(x) => observer_error(x),
        fleet::FleetError::Folder { source, .. } => {
            pyo3::exceptions::PyOSError::new_err((source.raw_os_error().unwrap_or(0), e.to_string()))
        }
        other => input_error("value", "inputs", other.to_string()),
    }
}
