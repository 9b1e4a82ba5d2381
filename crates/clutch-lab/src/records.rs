//! Conversions between the simulator and observer types and the recorded messages, and
//! the metadata that makes a recording describe itself.

use std::collections::BTreeMap;

use clutch_model::{Params, Scenario, SimSample};
use clutch_observer::{Config, Estimate};
use serde::Serialize;

use crate::experiment::ObserverSpec;
use crate::recording::{EstimateRecord, Measurement, MetadataMap, TruthRecord};

/// The measurement of a simulated sample.
pub fn measurement(s: &SimSample) -> Measurement {
    Measurement { t: s.t, position: s.y_meas, u_supp: s.duties.supp, u_ex: s.duties.ex, p_a_meas: Some(s.p_a_meas) }
}

/// The truth of a simulated sample.
pub fn truth(s: &SimSample) -> TruthRecord {
    let x = &s.truth;
    TruthRecord { t: s.t, y: x.y, v: x.v, z: x.z, m_a: x.m_a, m_b: x.m_b, p_a: x.p_a, p_b: x.p_b }
}

/// The recorded form of an estimate at time `t`.
pub fn estimate(t: f64, e: &Estimate<f64>) -> EstimateRecord {
    EstimateRecord {
        t,
        y_hat: e.y_hat,
        v_hat: e.v_hat,
        z_hat: e.z_hat,
        m_hat_a: e.m_hat_a,
        m_hat_b: e.m_hat_b,
        p_hat_a: e.p_hat_a,
        p_hat_b: e.p_hat_b,
        theta_hat_1: e.theta_hat[0],
        theta_hat_2: e.theta_hat[1],
        d_hat: e.d_hat,
        adapting: e.adapting,
        status: e.status.label().to_string(),
    }
}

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
    md.insert("scenario".into(), scenario);
    md.insert("truth_params".into(), flatten(&sc.truth));
    md.insert("params".into(), flatten(&sc.nominal));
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

/// The nominal parameters recorded in a file (`params`), or the defaults.
pub fn recorded_params(md: &MetadataMap) -> Option<Params<f64>> {
    let map = md.get("params")?;
    let mut obj = serde_json::Map::new();
    for (k, v) in map {
        let value = serde_json::from_str(v).unwrap_or_else(|_| serde_json::Value::String(v.clone()));
        obj.insert(k.clone(), value);
    }
    serde_json::from_value(serde_json::Value::Object(obj)).ok()
}

/// Parse an observer configuration from JSON text (fields as in [`Config`]; missing fields
/// take the defaults).
///
/// # Errors
/// The JSON parser's message.
pub fn config_from_json(text: &str) -> Result<Config<f64>, String> {
    serde_json::from_str(text).map_err(|e| e.to_string())
}
