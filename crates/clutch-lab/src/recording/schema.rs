//! The records of a recording and their JSON Schemas (see the module docs and
//! `docs/recording.md` for the layout of a file).
//!
//! Each record is one flat JSON object of named scalars, so Foxglove can plot every field
//! directly. JSON has no NaN or infinity: a non-finite number is written as `null` and read
//! back as NaN (an absent or `null` optional field reads back as `None`). Finite `f64`
//! values round-trip bit-exactly (serde_json with `float_roundtrip`: shortest round-trip
//! formatting on write, correctly rounded parsing on read).

use serde::{Deserialize, Serialize};

use super::error::RecordingError;

/// Topic of the measurement channel.
pub const MEASUREMENT_TOPIC: &str = "/measurements";
/// Topic of the simulation truth channel (simulated runs only).
pub const TRUTH_TOPIC: &str = "/truth";
/// Prefix of the estimate topics: observer `full` publishes on `/estimate/full`.
pub const ESTIMATE_TOPIC_PREFIX: &str = "/estimate/";

/// Schema name of [`Measurement`].
pub const MEASUREMENT_SCHEMA_NAME: &str = "clutch.Measurement";
/// Schema name of [`TruthRecord`].
pub const TRUTH_SCHEMA_NAME: &str = "clutch.Truth";
/// Schema name of [`EstimateRecord`].
pub const ESTIMATE_SCHEMA_NAME: &str = "clutch.Estimate";

/// MCAP message encoding of every channel.
pub const MESSAGE_ENCODING: &str = "json";
/// MCAP schema encoding of every schema.
pub const SCHEMA_ENCODING: &str = "jsonschema";

/// Version of this layout, written into the `clutch` metadata record as `schema_version`.
pub const SCHEMA_VERSION: &str = "1";

/// Start of simulated time on the Unix epoch: 2026-01-01T00:00:00Z = 1 767 225 600 s,
/// in nanoseconds. A sample at simulation time `t` is logged at
/// `SIMULATION_EPOCH_NS + round(t * 1e9)`.
pub const SIMULATION_EPOCH_NS: u64 = 1_767_225_600_000_000_000;

/// One sample as the observer consumes it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Measurement {
    /// Sample time, s.
    #[serde(with = "nan_as_null")]
    pub t: f64,
    /// Measured piston position y, m.
    #[serde(with = "nan_as_null")]
    pub position: f64,
    /// Supply valve PWM duty applied during the interval that ended at this sample, 0..1.
    #[serde(with = "nan_as_null")]
    pub u_supp: f64,
    /// Exhaust valve PWM duty applied during the interval that ended at this sample, 0..1.
    #[serde(with = "nan_as_null")]
    pub u_ex: f64,
    /// Measured chamber A pressure, Pa; `None` (absent in the JSON) when not measured.
    #[serde(default, skip_serializing_if = "not_finite")]
    pub p_a_meas: Option<f64>,
}

/// The simulated plant state at a sample time (simulation only), SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TruthRecord {
    /// Time, s.
    #[serde(with = "nan_as_null")]
    pub t: f64,
    /// Piston position y, m.
    #[serde(with = "nan_as_null")]
    pub y: f64,
    /// Piston velocity v, m/s.
    #[serde(with = "nan_as_null")]
    pub v: f64,
    /// Normalised LuGre friction state z (dimensionless; `F z / K_z` is the deflection).
    #[serde(with = "nan_as_null")]
    pub z: f64,
    /// Air mass in chamber A, kg.
    #[serde(with = "nan_as_null")]
    pub m_a: f64,
    /// Air mass in chamber B, kg.
    #[serde(with = "nan_as_null")]
    pub m_b: f64,
    /// Pressure in chamber A, Pa.
    #[serde(with = "nan_as_null")]
    pub p_a: f64,
    /// Pressure in chamber B, Pa.
    #[serde(with = "nan_as_null")]
    pub p_b: f64,
}

/// One observer's estimate at a sample time, SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EstimateRecord {
    /// Time, s.
    #[serde(with = "nan_as_null")]
    pub t: f64,
    /// Estimated position ŷ, m.
    #[serde(with = "nan_as_null")]
    pub y_hat: f64,
    /// Estimated velocity v̂, m/s.
    #[serde(with = "nan_as_null")]
    pub v_hat: f64,
    /// Estimated normalised LuGre friction state ẑ (dimensionless).
    #[serde(with = "nan_as_null")]
    pub z_hat: f64,
    /// Estimated air mass in chamber A, m̂_A, kg.
    #[serde(with = "nan_as_null")]
    pub m_hat_a: f64,
    /// Estimated air mass in chamber B, m̂_B, kg.
    #[serde(with = "nan_as_null")]
    pub m_hat_b: f64,
    /// Estimated pressure in chamber A, p̂_A, Pa.
    #[serde(with = "nan_as_null")]
    pub p_hat_a: f64,
    /// Estimated pressure in chamber B, p̂_B, Pa.
    #[serde(with = "nan_as_null")]
    pub p_hat_b: f64,
    /// First load parameter estimate θ̂_1 (units of the load basis, see the model docs).
    #[serde(with = "nan_as_null")]
    pub theta_hat_1: f64,
    /// Second load parameter estimate θ̂_2.
    #[serde(with = "nan_as_null")]
    pub theta_hat_2: f64,
    /// Viscous damping estimate D̂, N s/m.
    #[serde(with = "nan_as_null")]
    pub d_hat: f64,
    /// Whether the parameter adaptation ran on this step.
    pub adapting: bool,
    /// Status of the step: "ok", "duty_clamped", "rejected_jump", "stale", ... (`clutch_observer::Status::LABELS`)
    pub status: String,
}

fn not_finite(x: &Option<f64>) -> bool {
    !x.is_some_and(f64::is_finite)
}

/// Serde adapter: a finite f64 as a JSON number, anything else as `null`; `null` reads as NaN.
mod nan_as_null {
    use serde::{Deserialize, Deserializer, Serializer};

    pub(super) fn serialize<S: Serializer>(x: &f64, s: S) -> Result<S::Ok, S::Error> {
        if x.is_finite() {
            s.serialize_f64(*x)
        } else {
            s.serialize_none()
        }
    }

    pub(super) fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
        Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
    }
}

/// JSON Schema (draft 2020-12) of [`Measurement`], as stored in the file.
pub const MEASUREMENT_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "clutch.Measurement",
  "description": "One sample of the clutch actuator as the observer consumes it. Non-finite numbers are written as null.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "sample time, s" },
    "position": { "type": "number", "description": "measured piston position y, m" },
    "u_supp": { "type": "number", "description": "supply valve PWM duty applied during the interval that ended at this sample, 0..1" },
    "u_ex": { "type": "number", "description": "exhaust valve PWM duty applied during the interval that ended at this sample, 0..1" },
    "p_a_meas": { "type": "number", "description": "measured chamber A pressure, Pa; absent (or null) when not measured" }
  },
  "required": ["t", "position", "u_supp", "u_ex"]
}"#;

/// JSON Schema (draft 2020-12) of [`TruthRecord`].
pub const TRUTH_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "clutch.Truth",
  "description": "Simulated plant state at a sample time (simulation only), SI units.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "time, s" },
    "y": { "type": "number", "description": "piston position, m" },
    "v": { "type": "number", "description": "piston velocity, m/s" },
    "z": { "type": "number", "description": "normalised LuGre friction state, dimensionless" },
    "m_a": { "type": "number", "description": "air mass in chamber A, kg" },
    "m_b": { "type": "number", "description": "air mass in chamber B, kg" },
    "p_a": { "type": "number", "description": "pressure in chamber A, Pa" },
    "p_b": { "type": "number", "description": "pressure in chamber B, Pa" }
  },
  "required": ["t", "y", "v", "z", "m_a", "m_b", "p_a", "p_b"]
}"#;

/// JSON Schema (draft 2020-12) of [`EstimateRecord`].
pub const ESTIMATE_SCHEMA: &str = r#"{
  "$schema": "https://json-schema.org/draft/2020-12/schema",
  "title": "clutch.Estimate",
  "description": "One observer's estimate at a sample time, SI units.",
  "type": "object",
  "properties": {
    "t": { "type": "number", "description": "time, s" },
    "y_hat": { "type": "number", "description": "estimated position, m" },
    "v_hat": { "type": "number", "description": "estimated velocity, m/s" },
    "z_hat": { "type": "number", "description": "estimated normalised LuGre friction state, dimensionless" },
    "m_hat_a": { "type": "number", "description": "estimated air mass in chamber A, kg" },
    "m_hat_b": { "type": "number", "description": "estimated air mass in chamber B, kg" },
    "p_hat_a": { "type": "number", "description": "estimated pressure in chamber A, Pa" },
    "p_hat_b": { "type": "number", "description": "estimated pressure in chamber B, Pa" },
    "theta_hat_1": { "type": "number", "description": "first load parameter estimate" },
    "theta_hat_2": { "type": "number", "description": "second load parameter estimate" },
    "d_hat": { "type": "number", "description": "viscous damping estimate, N s/m" },
    "adapting": { "type": "boolean", "description": "whether parameter adaptation ran on this step" },
    "status": { "type": "string", "description": "step status: ok, duty_clamped, duty_non_finite, reanchored, rejected_jump, rejected_out_of_range, rejected_non_finite, stale or fault" }
  },
  "required": ["t", "y_hat", "v_hat", "z_hat", "m_hat_a", "m_hat_b", "p_hat_a", "p_hat_b",
               "theta_hat_1", "theta_hat_2", "d_hat", "adapting", "status"]
}"#;

/// Which of our channels a topic is, if any.
#[derive(Debug, Clone, PartialEq, Eq)]
pub(crate) enum Topic {
    Measurement,
    Truth,
    Estimate(String),
}

impl Topic {
    /// Classifies a topic name; `None` for a topic that is not ours.
    pub(crate) fn parse(topic: &str) -> Option<Self> {
        if topic == MEASUREMENT_TOPIC {
            Some(Self::Measurement)
        } else if topic == TRUTH_TOPIC {
            Some(Self::Truth)
        } else {
            topic
                .strip_prefix(ESTIMATE_TOPIC_PREFIX)
                .filter(|name| !name.is_empty())
                .map(|name| Self::Estimate(name.to_owned()))
        }
    }

    /// The schema name and JSON Schema this topic must carry.
    pub(crate) fn schema(&self) -> (&'static str, &'static str) {
        match self {
            Self::Measurement => (MEASUREMENT_SCHEMA_NAME, MEASUREMENT_SCHEMA),
            Self::Truth => (TRUTH_SCHEMA_NAME, TRUTH_SCHEMA),
            Self::Estimate(_) => (ESTIMATE_SCHEMA_NAME, ESTIMATE_SCHEMA),
        }
    }
}

/// Checks an observer name for use in `/estimate/<name>`: 1 to 64 ASCII letters, digits,
/// `_`, `-` or `.`.
pub(crate) fn check_estimate_name(name: &str) -> Result<(), RecordingError> {
    let ok = (1..=64).contains(&name.len())
        && name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'));
    if ok {
        Ok(())
    } else {
        Err(RecordingError::InvalidEstimateName { name: name.to_owned() })
    }
}

/// `epoch_ns + round(t * 1e9)`, or an error when `t` is not finite or the result does not fit
/// in `u64` nanoseconds.
pub(crate) fn log_time_ns(epoch_ns: u64, t: f64, topic: &str) -> Result<u64, RecordingError> {
    let ns = (t * 1e9).round();
    let bad = || RecordingError::InvalidTime { topic: topic.to_owned(), t };
    if !ns.is_finite() {
        return Err(bad());
    }
    // The cast saturates for huge values; the range check below then rejects them.
    let total = i128::from(epoch_ns) + ns as i128;
    u64::try_from(total).map_err(|_| bad())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schemas_are_json_listing_every_field() {
        for (schema, fields) in [
            (MEASUREMENT_SCHEMA, &["t", "position", "u_supp", "u_ex", "p_a_meas"][..]),
            (TRUTH_SCHEMA, &["t", "y", "v", "z", "m_a", "m_b", "p_a", "p_b"][..]),
            (
                ESTIMATE_SCHEMA,
                &[
                    "t",
                    "y_hat",
                    "v_hat",
                    "z_hat",
                    "m_hat_a",
                    "m_hat_b",
                    "p_hat_a",
                    "p_hat_b",
                    "theta_hat_1",
                    "theta_hat_2",
                    "d_hat",
                    "adapting",
                    "status",
                ][..],
            ),
        ] {
            let v: serde_json::Value = serde_json::from_str(schema).unwrap();
            let props = v["properties"].as_object().unwrap();
            let names: Vec<&str> = props.keys().map(String::as_str).collect();
            let mut want = fields.to_vec();
            want.sort_unstable();
            let mut got = names.clone();
            got.sort_unstable();
            assert_eq!(got, want);
        }
    }

    #[test]
    fn log_time_rounds_and_rejects_bad_times() {
        assert_eq!(log_time_ns(SIMULATION_EPOCH_NS, 0.0015, "x").unwrap(), SIMULATION_EPOCH_NS + 1_500_000);
        assert_eq!(log_time_ns(1000, -0.000_000_5, "x").unwrap(), 500);
        assert!(log_time_ns(0, -1.0, "x").is_err());
        assert!(log_time_ns(0, f64::NAN, "x").is_err());
        assert!(log_time_ns(0, 1e300, "x").is_err());
    }

    #[test]
    fn non_finite_numbers_become_null() {
        let m = Measurement { t: 1.0, position: f64::NAN, u_supp: 0.5, u_ex: 0.0, p_a_meas: Some(f64::INFINITY) };
        let s = serde_json::to_string(&m).unwrap();
        assert_eq!(s, r#"{"t":1.0,"position":null,"u_supp":0.5,"u_ex":0.0}"#);
        let back: Measurement = serde_json::from_str(&s).unwrap();
        assert!(back.position.is_nan());
        assert_eq!(back.p_a_meas, None);
    }
}
