//! `clutch.calibrate`: `clutch_lab::calibration` on recordings, its result as plain values.

use std::path::PathBuf;

use clutch_lab::calibration::{
    calibrate as run_calibration, observer_config_text, read_recordings, to_markdown, CalibrationOptions, Parameter,
    PressureUse, DEFAULT_PARAMETERS,
};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use crate::arrays::Columns;
use crate::errors::{calibration_error, config_text_error};
use crate::params::Params;

/// Calibrate the plant model on the recordings at `paths` (the GIL released): `params` to
/// estimate (names as `clutch calibrate --params`; default c_supp, c_ex, f, k_z, theta,
/// d), `pressure` `"where_recorded"` (default), `"required"` or `"ignored"`; `threads` for
/// the Jacobian (default every core; the result does not depend on it); `starts` starting
/// points, the fit of lowest cost kept (`clutch calibrate --starts`). Returns the
/// calibration's fields as a `dict` (`clutch.CalibrationResult` wraps it).
#[pyfunction]
#[pyo3(signature = (paths, params = None, pressure = "where_recorded", threads = None, starts = 1))]
pub fn calibrate<'py>(
    py: Python<'py>,
    paths: Vec<PathBuf>,
    params: Option<Vec<String>>,
    pressure: &str,
    threads: Option<usize>,
    starts: usize,
) -> PyResult<Bound<'py, PyDict>> {
    let parameters = match params {
        None => DEFAULT_PARAMETERS.to_vec(),
        Some(names) => Parameter::parse_list(&names).map_err(|e| config_text_error(format!("params: {e}")))?,
    };
    let pressure = PressureUse::from_name(pressure).map_err(config_text_error)?;
    if threads == Some(0) {
        return Err(config_text_error("threads = 0: give at least one thread".to_owned()));
    }
    let options = CalibrationOptions { parameters, pressure, threads, starts, ..CalibrationOptions::default() };
    let names: Vec<String> = paths.iter().map(|p| p.display().to_string()).collect();
    let c = py
        .detach(|| read_recordings(&paths).and_then(|recs| run_calibration(recs, &options, &mut |_| {})))
        .map_err(|e| calibration_error(&e))?;
    let estimates = c
        .estimates
        .iter()
        .map(|e| {
            Columns::new(py)
                .item("parameter", e.parameter.name())?
                .item("unit", e.parameter.unit())?
                .item("start", e.start)?
                .item("value", e.value)?
                .item("standard_error", e.standard_error)?
                .item("relative_error", e.relative_error)?
                .item("truth", e.truth)?
                .item("identifiable", e.verdict.identifiable())?
                .item("reason", e.reason.clone())
                .map(Columns::finish)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let fits = c
        .fits
        .iter()
        .map(|f| {
            Columns::new(py)
                .item("name", f.name.clone())?
                .item("samples", f.samples)?
                .item("pressure_samples", f.pressure_samples)?
                .item("vents", f.vents)?
                .item("position_rms", f.position_rms)?
                .item("pressure_rms", f.pressure_rms)
                .map(Columns::finish)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let simulated = c
        .simulated
        .iter()
        .map(|s| {
            Columns::new(py)
                .f64("position", s.position.clone())?
                .f64("pressure", s.pressure.clone())
                .map(Columns::finish)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let starts = c
        .starts
        .iter()
        .map(|s| {
            let (cost, error) = match &s.outcome {
                Ok(cost) => (Some(*cost), None),
                Err(why) => (None, Some(why.clone())),
            };
            Columns::new(py)
                .item("start", s.start.clone())?
                .item("cost", cost)?
                .item("error", error)?
                .item("values", s.values.clone())?
                .item("kept", s.kept)
                .map(Columns::finish)
        })
        .collect::<PyResult<Vec<_>>>()?;
    let directions: Vec<(f64, Vec<f64>)> =
        c.directions.iter().map(|d| (d.relative_singular_value, d.components.clone())).collect();
    Columns::new(py)
        .item("paths", names.clone())?
        .item("estimates", estimates)?
        .item("params", Params(c.params))?
        .item("start", Params(c.start))?
        .item("correlation", c.correlation.clone())?
        .item("directions", directions)?
        .item("residual_variance", c.residual_variance)?
        .item("robust", c.robust)?
        .item("blocks", c.blocks)?
        .item("fits", fits)?
        .item("simulated", simulated)?
        .item("iterations", c.iterations)?
        .item("evaluations", c.evaluations)?
        .item("starts", starts)?
        .item("stop", format!("{:?}", c.stop).to_lowercase())?
        .item("cost", c.cost)?
        .item("identifiable", c.identifiable())?
        .item("config_json", observer_config_text(&c))?
        .item("markdown", to_markdown(&c, &names))
        .map(Columns::finish)
}
