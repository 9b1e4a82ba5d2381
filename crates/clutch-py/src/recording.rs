//! MCAP recordings through `clutch_lab::recording` and `clutch_lab::replay`: read a file into
//! arrays, write arrays into a file, replay a file with observers.

use std::collections::BTreeMap;
use std::path::PathBuf;

use clutch_lab::experiment::ObserverSpec;
use clutch_lab::recording::{
    read_columns, EstimateRecord, Measurement, MetadataMap, Recorder, RecordingSummary, TruthRecord,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::{bools, column, labels, required_column, same_length, Columns};
use crate::config::Config;
use crate::errors::{experiment_error, input_error, recording_error};
use crate::observer::{status_code, status_label, Estimate};

/// Read a whole recording into arrays (the GIL released): a `dict` with `metadata`
/// (record name -> key -> value), `measurements` (`t`, `position`, `u_supp`, `u_ex`,
/// `p_a_meas`, NaN where not measured), `truth` (`t`, `y`, `v`, `z`, `m_a`, `m_b`, `p_a`,
/// `p_b`; `None` without a truth channel) and `estimates` (observer name -> the arrays of
/// `run_observer` plus `t`). Any damage raises `clutch.RecordingError`.
#[pyfunction]
pub fn read_recording(py: Python<'_>, path: PathBuf) -> PyResult<Bound<'_, PyDict>> {
    let c = py.detach(|| read_columns(&path)).map_err(|e| recording_error(&e))?;
    let m = c.measurements;
    let measurements = Columns::new(py)
        .f64("t", m.t)?
        .f64("position", m.position)?
        .f64("u_supp", m.u_supp)?
        .f64("u_ex", m.u_ex)?
        .f64("p_a_meas", m.p_a_meas)?
        .finish();
    let truth = if c.truth.t.is_empty() {
        None
    } else {
        let t = c.truth;
        Some(
            Columns::new(py)
                .f64("t", t.t)?
                .f64("y", t.y)?
                .f64("v", t.v)?
                .f64("z", t.z)?
                .f64("m_a", t.m_a)?
                .f64("m_b", t.m_b)?
                .f64("p_a", t.p_a)?
                .f64("p_b", t.p_b)?
                .finish(),
        )
    };
    let estimates = PyDict::new(py);
    for (name, e) in c.estimates {
        let status: Vec<u8> = e.status.iter().map(|s| status_code(s)).collect();
        let cols = Columns::new(py)
            .f64("t", e.t)?
            .f64("y_hat", e.y_hat)?
            .f64("v_hat", e.v_hat)?
            .f64("z_hat", e.z_hat)?
            .f64("m_hat_a", e.m_hat_a)?
            .f64("m_hat_b", e.m_hat_b)?
            .f64("p_hat_a", e.p_hat_a)?
            .f64("p_hat_b", e.p_hat_b)?
            .f64("theta_hat_1", e.theta_hat_1)?
            .f64("theta_hat_2", e.theta_hat_2)?
            .f64("d_hat", e.d_hat)?
            .bool("adapting", e.adapting)?
            .u8("status", status)?
            .item("status_labels", e.status)?
            .finish();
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

/// The estimate columns of one observer, as records to write.
fn estimate_records(name: &str, t: &[f64], d: &Bound<'_, PyDict>) -> PyResult<Vec<EstimateRecord>> {
    let what = format!("estimates[{name:?}]");
    let f = |field: &str| required_column(d, field, &what);
    let (y_hat, v_hat, z_hat, m_hat_a, m_hat_b) = (f("y_hat")?, f("v_hat")?, f("z_hat")?, f("m_hat_a")?, f("m_hat_b")?);
    let (p_hat_a, p_hat_b, th1, th2, d_hat) =
        (f("p_hat_a")?, f("p_hat_b")?, f("theta_hat_1")?, f("theta_hat_2")?, f("d_hat")?);
    let adapting = match d.get_item("adapting")? {
        Some(a) => bools("adapting", &a)?,
        None => vec![false; t.len()],
    };
    let status = match d.get_item("status")? {
        Some(s) => labels("status", &s, status_label)?,
        None => vec!["ok".to_owned(); t.len()],
    };
    same_length(&[
        ("t", t.len()),
        ("y_hat", y_hat.len()),
        ("v_hat", v_hat.len()),
        ("z_hat", z_hat.len()),
        ("m_hat_a", m_hat_a.len()),
        ("m_hat_b", m_hat_b.len()),
        ("p_hat_a", p_hat_a.len()),
        ("p_hat_b", p_hat_b.len()),
        ("theta_hat_1", th1.len()),
        ("theta_hat_2", th2.len()),
        ("d_hat", d_hat.len()),
        ("adapting", adapting.len()),
        ("status", status.len()),
    ])?;
    Ok((0..t.len())
        .map(|i| EstimateRecord {
            t: t[i],
            y_hat: y_hat[i],
            v_hat: v_hat[i],
            z_hat: z_hat[i],
            m_hat_a: m_hat_a[i],
            m_hat_b: m_hat_b[i],
            p_hat_a: p_hat_a[i],
            p_hat_b: p_hat_b[i],
            theta_hat_1: th1[i],
            theta_hat_2: th2[i],
            d_hat: d_hat[i],
            adapting: adapting[i],
            status: status[i].clone(),
        })
        .collect())
}

/// Write arrays into a new recording at `path` (replacing it), sample by sample as a live
/// recorder would: each measurement, then the truth and every estimate at its time.
///
/// `measurements` needs `t`, `position`, `u_supp`, `u_ex` (`p_a_meas` optional, NaN =
/// not measured); `truth`, if given, `y`, `v`, `z`, `m_a`, `m_b`, `p_a`, `p_b`; each
/// estimate the arrays of `run_observer` (`adapting` and `status` optional). Every array
/// has the length of `t`. `metadata` adds named string maps. Returns the summary:
/// `messages`, `chunks`, `topic_messages`.
#[pyfunction]
#[pyo3(signature = (path, measurements, truth = None, estimates = None, metadata = None))]
pub fn write_recording<'py>(
    py: Python<'py>,
    path: PathBuf,
    measurements: &Bound<'py, PyDict>,
    truth: Option<&Bound<'py, PyDict>>,
    estimates: Option<&Bound<'py, PyDict>>,
    metadata: Option<MetadataMap>,
) -> PyResult<Bound<'py, PyDict>> {
    let m = |f: &str| required_column(measurements, f, "measurements");
    let (t, position, u_supp, u_ex) = (m("t")?, m("position")?, m("u_supp")?, m("u_ex")?);
    let p_a_meas = column(measurements, "p_a_meas")?;
    let n = same_length(&[
        ("t", t.len()),
        ("position", position.len()),
        ("u_supp", u_supp.len()),
        ("u_ex", u_ex.len()),
        ("p_a_meas", p_a_meas.as_ref().map_or(t.len(), Vec::len)),
    ])?;
    let truth = match truth {
        None => None,
        Some(d) => {
            let f = |field: &str| required_column(d, field, "truth");
            let cols = [f("y")?, f("v")?, f("z")?, f("m_a")?, f("m_b")?, f("p_a")?, f("p_b")?];
            let names = ["y", "v", "z", "m_a", "m_b", "p_a", "p_b"];
            let mut lens = vec![("t", n)];
            lens.extend(names.iter().zip(&cols).map(|(name, c)| (*name, c.len())));
            same_length(&lens)?;
            Some(cols)
        }
    };
    let mut est: Vec<(String, Vec<EstimateRecord>)> = Vec::new();
    if let Some(e) = estimates {
        for (name, d) in e.iter() {
            let name: String = name.extract()?;
            let d = d
                .cast::<PyDict>()
                .map_err(|_| input_error("dtype", &name, format!("estimates[{name:?}] must be a dict of arrays")))?;
            est.push((name.clone(), estimate_records(&name, &t, d)?));
        }
    }
    let metadata = metadata.unwrap_or_default();
    let summary = py
        .detach(|| {
            let mut rec = Recorder::create(&path, &metadata)?;
            for i in 0..n {
                let p_a = p_a_meas.as_ref().map(|p| p[i]).filter(|p| p.is_finite());
                rec.write_measurement(&Measurement {
                    t: t[i],
                    position: position[i],
                    u_supp: u_supp[i],
                    u_ex: u_ex[i],
                    p_a_meas: p_a,
                })?;
                if let Some([y, v, z, m_a, m_b, p_a, p_b]) = &truth {
                    rec.write_truth(&TruthRecord {
                        t: t[i],
                        y: y[i],
                        v: v[i],
                        z: z[i],
                        m_a: m_a[i],
                        m_b: m_b[i],
                        p_a: p_a[i],
                        p_b: p_b[i],
                    })?;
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

/// Replay the measurements of the recording `input` with `observers` (pairs of a name and
/// a `Config`) and write `output`: the measurements, the truth if the input has one, and
/// every observer's estimates (`clutch_lab::replay`, the GIL released). Returns `samples`,
/// `messages`, `chunks`, `topic_messages`, `input_damage` (the error text if the input
/// was damaged part-way: everything before it was replayed) and `last` (name -> the last
/// `Estimate`).
#[pyfunction]
pub fn replay<'py>(
    py: Python<'py>,
    input: PathBuf,
    output: PathBuf,
    observers: Vec<(String, Config)>,
) -> PyResult<Bound<'py, PyDict>> {
    let specs: Vec<ObserverSpec> =
        observers.into_iter().map(|(name, c)| ObserverSpec { name, config: *c.rust() }).collect();
    let report =
        py.detach(|| clutch_lab::replay::replay_file(&input, &output, &specs, |_| {})).map_err(|e| replay_error(&e))?;
    let last: BTreeMap<String, Estimate> = report.last.into_iter().map(|(n, e)| (n, Estimate(e))).collect();
    Ok(Columns::new(py)
        .item("samples", report.samples)?
        .item("messages", report.output.messages)?
        .item("chunks", report.output.chunks)?
        .item("topic_messages", report.output.topic_messages)?
        .item("input_damage", report.input_damage.map(|e| e.to_string()))?
        .item("last", last)?
        .finish())
}

fn replay_error(e: &clutch_lab::replay::ReplayError) -> PyErr {
    use clutch_lab::replay::ReplayError;
    match e {
        ReplayError::Input(r) | ReplayError::Output(r) => recording_error(r),
        ReplayError::Observer(x) => experiment_error(x),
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
