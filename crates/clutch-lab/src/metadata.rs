//! The metadata that makes a recording describe itself: the scenario, the parameters of the
//! truth and of the observers' model, each observer's configuration; and reading them back.

use std::collections::BTreeMap;

use clutch_model::{Params, Scenario};
use clutch_observer::Config;
use serde::Serialize;

use crate::observers::ObserverSpec;
use clutch_recording::MetadataMap;

/// A serialisable value as a flat string map: each top-level field becomes a key, nested
/// values are JSON text.
fn flatten<T: Serialize>(value: &T) -> BTreeMap<String, String> {
    let mut out = BTreeMap::new();
    match serde_json::to_value(value) {
        Ok(serde_json::Value::Object(map)) => {
            for (k, v) in map {
                let text = match v {
                    serde_json::Value::String(s) => s,
                    other => other.to_string(),
                };
                out.insert(k, text);
            }
        }
        Ok(other) => {
            out.insert("value".into(), other.to_string());
        }
        Err(e) => {
            out.insert("error".into(), e.to_string());
        }
    }
    out
}

/// Metadata of a simulated run: the scenario, the truth and nominal parameters, and each
/// observer's configuration (`observer.<name>`).
pub fn simulation_metadata(name: &str, sc: &Scenario, observers: &[ObserverSpec]) -> MetadataMap {
    let mut md = MetadataMap::new();
    let mut scenario = BTreeMap::new();
    scenario.insert("name".into(), name.to_string());
    scenario.insert("plant".into(), format!("{:?}", sc.plant));
    scenario.insert("duration".into(), sc.duration.to_string());
    scenario.insert("sample_period".into(), sc.sample_period.to_string());
    scenario.insert("truth_substeps".into(), sc.truth_substeps.to_string());
    scenario.insert("integrator".into(), format!("{:?}", sc.integrator));
    scenario.insert("seed".into(), sc.seed.to_string());
    scenario.insert("load".into(), format!("{:?}", sc.load));
    for (k, v) in flatten(&sc.sensor) {
        scenario.insert(format!("sensor.{k}"), v);
    }
    for (k, v) in flatten(&sc.timing) {
        scenario.insert(format!("timing.{k}"), v);
    }
    for (k, v) in flatten(&sc.reference) {
        scenario.insert(format!("reference.{k}"), v);
    }
    for (k, v) in flatten(&sc.controller) {
        scenario.insert(format!("controller.{k}"), v);
    }
    if let Some(spread) = &sc.spread {
        for (k, v) in flatten(spread) {
            scenario.insert(format!("spread.{k}"), v);
        }
    }
    if let Some(drift) = &sc.drift {
        for (k, v) in flatten(drift) {
            scenario.insert(format!("drift.{k}"), v);
        }
    }
    md.insert("scenario".into(), scenario);
    // The truth of this run (drawn for its seed in a family of trucks; at the start of a
    // wearing run).
    md.insert("truth_params".into(), params_metadata(&sc.true_params()));
    md.insert("params".into(), params_metadata(&sc.nominal));
    add_observers(&mut md, observers);
    md
}

/// Add each observer's configuration as `observer.<name>` (and its gains as
/// `gains.<name>`).
pub fn add_observers(md: &mut MetadataMap, observers: &[ObserverSpec]) {
    for o in observers {
        md.insert(format!("observer.{}", o.name), flatten(&o.config));
        md.insert(format!("gains.{}", o.name), flatten(&o.config.gains));
    }
}

/// The true load parameters of a recording, if its metadata has them (`truth_params`).
pub fn true_theta(md: &MetadataMap) -> Option<[f64; 2]> {
    let text = md.get("truth_params")?.get("theta")?;
    let v: Vec<f64> = serde_json::from_str(text).ok()?;
    match v.as_slice() {
        [a, b] => Some([*a, *b]),
        _ => None,
    }
}

/// A parameter set as a metadata record: each field's value as JSON text (as `params` and
/// `truth_params` are written).
pub fn params_metadata(params: &Params<f64>) -> BTreeMap<String, String> {
    flatten(params)
}

/// The parameters of a metadata record written by [`params_metadata`] (missing fields take
/// the defaults); `None` if the record does not describe valid parameters.
pub fn params_from_record(record: &BTreeMap<String, String>) -> Option<Params<f64>> {
    let mut obj = serde_json::Map::new();
    for (k, v) in record {
        let value = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.clone()));
        obj.insert(k.clone(), value);
    }
    let params: Params<f64> = serde_json::from_value(serde_json::Value::Object(obj)).ok()?;
    params.validate().ok().map(|_| params)
}

/// The nominal parameters recorded in a file (`params`), if valid.
pub fn recorded_params(md: &MetadataMap) -> Option<Params<f64>> {
    params_from_record(md.get("params")?)
}

/// Parse an observer configuration from JSON text (fields as in [`Config`]; missing fields
/// take the defaults), as strictly as a `--config` file.
///
/// # Errors
/// The JSON parser's message: an unknown or repeated key, an array for an object, a wrong
/// type.
pub fn config_from_json(text: &str) -> Result<Config<f64>, String> {
    crate::strict_json::from_str(text)
}
