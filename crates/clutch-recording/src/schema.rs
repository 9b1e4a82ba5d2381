//! The records of a recording and their JSON Schemas (see the module docs and
//! `docs/recording.md` for the layout of a file).
//!
//! Each record is one flat JSON object of named scalars, so Foxglove can plot every field
//! directly. JSON has no NaN or infinity: a non-finite number is written as `null` and read
//! back as NaN (an absent or `null` optional field reads back as `None`). Finite `f64`
//! values round-trip bit-exactly (serde_json with `float_roundtrip`: shortest round-trip
//! formatting on write, correctly rounded parsing on read).

use clutch_model::{Duties, SimSample, TruthSample};
use clutch_observer::{Estimate, Sample, ESTIMATE_FIELD_COUNT};
use serde::{Deserialize, Serialize};

use crate::error::RecordingError;
use crate::proto::{self, Kind, ProtoField, ProtoRecord, Slots};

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

// Each record is generated from one field table: the struct (with serde), its columns, its
// JSON Schema and the conversions from the simulator and observer types. Adding a field is
// one line in its table (for estimates, `clutch_observer::estimate_fields!`).

/// The JSON Schema line of one number field: `,` and the property, with the unit after the
/// description unless the field is dimensionless (unit `""`).
macro_rules! schema_number {
    ($name:ident, "", $doc:literal) => {
        concat!(",\n    \"", stringify!($name), "\": { \"type\": \"number\", \"description\": \"", $doc, "\" }")
    };
    ($name:ident, $unit:tt, $doc:literal) => {
        concat!(
            ",\n    \"",
            stringify!($name),
            "\": { \"type\": \"number\", \"description\": \"",
            $doc,
            ", ",
            $unit,
            "\" }"
        )
    };
}

/// The opening of a JSON Schema (draft 2020-12) up to and including the `t` property.
macro_rules! schema_head {
    ($title:literal, $description:literal, $t_doc:literal) => {
        concat!(
            "{\n  \"$schema\": \"https://json-schema.org/draft/2020-12/schema\",\n  \"title\": \"",
            $title,
            "\",\n  \"description\": \"",
            $description,
            "\",\n  \"type\": \"object\",\n  \"properties\": {\n    \"t\": { \"type\": \"number\", \"description\": \"",
            $t_doc,
            "\" }"
        )
    };
}

/// The field docs of the Rust structs: the description and the unit.
macro_rules! field_doc {
    ("", $doc:literal) => {
        concat!($doc, ".")
    };
    ($unit:tt, $doc:literal) => {
        concat!($doc, ", ", $unit, ".")
    };
}

/// The measurement table: `(name, unit, description, |s| value of a simulated sample)`,
/// after `t` and before the optional `p_a_meas`.
macro_rules! measurement_fields {
    ($callback:ident) => {
        $callback! {
            (position, "m", "measured piston position y", |s| s.y_meas),
            (u_supp, "", "supply valve PWM duty applied during the interval that ended at this sample, 0..1", |s| s.duties.supp),
            (u_ex, "", "exhaust valve PWM duty applied during the interval that ended at this sample, 0..1", |s| s.duties.ex),
        }
    };
}

/// The truth table: `(name, unit, description, |x| value of the simulator's truth)`, after `t`.
macro_rules! truth_fields {
    ($callback:ident) => {
        $callback! {
            (y, "m", "piston position", |x| x.y),
            (v, "m/s", "piston velocity", |x| x.v),
            (z, "", "normalised LuGre friction state, dimensionless", |x| x.z),
            (m_a, "kg", "air mass in chamber A", |x| x.m_a),
            (m_b, "kg", "air mass in chamber B", |x| x.m_b),
            (p_a, "Pa", "pressure in chamber A", |x| x.p_a),
            (p_b, "Pa", "pressure in chamber B", |x| x.p_b),
        }
    };
}

macro_rules! measurement_record {
    ($(($name:ident, $unit:tt, $doc:literal, |$s:ident| $get:expr)),* $(,)?) => {
        /// One sample as the observer consumes it.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub struct Measurement {
            /// Sample time, s.
            #[serde(with = "nan_as_null")]
            pub t: f64,
            $(
                #[doc = field_doc!($unit, $doc)]
                #[serde(with = "nan_as_null")]
                pub $name: f64,
            )*
            /// Measured chamber A pressure, Pa; `None` (absent in the JSON) when not measured.
            #[serde(default, skip_serializing_if = "not_finite")]
            pub p_a_meas: Option<f64>,
        }

        impl Measurement {
            /// The column names, in record order.
            pub const FIELDS: &'static [&'static str] = &["t", $(stringify!($name),)* "p_a_meas"];

            /// The measurement of a simulated sample.
            pub fn of(sample: &SimSample) -> Self {
                Self { t: sample.t, $($name: (|$s: &SimSample| $get)(sample),)* p_a_meas: Some(sample.p_a_meas) }
            }

            /// The observer sample: the position and the duties applied during the interval
            /// that ended at this measurement.
            pub fn sample(&self) -> Sample<f64> {
                Sample { position: self.position, duties: Duties { supp: self.u_supp, ex: self.u_ex } }
            }
        }

        impl ProtoRecord for Measurement {
            const MESSAGE: &'static str = "Measurement";
            const PROTO_FIELDS: &'static [ProtoField] = &[
                ProtoField { name: "t", kind: Kind::Double, required: true },
                $(ProtoField { name: stringify!($name), kind: Kind::Double, required: true },)*
                ProtoField { name: "p_a_meas", kind: Kind::Double, required: false },
            ];

            fn encode_proto(&self, out: &mut Vec<u8>) -> Result<(), String> {
                let mut n = 1;
                proto::put_double(out, n, self.t);
                $(n += 1; proto::put_double(out, n, self.$name);)*
                n += 1;
                if let Some(p) = self.p_a_meas.filter(|p| p.is_finite()) {
                    proto::put_double(out, n, p);
                }
                Ok(())
            }

            fn from_slots(s: &Slots) -> Result<Self, String> {
                let f = Self::PROTO_FIELDS;
                let mut i = 0;
                let t = s.required(f, i)?;
                $(i += 1; let $name = s.required(f, i)?;)*
                i += 1;
                Ok(Self { t, $($name,)* p_a_meas: s.get(i).filter(|p| p.is_finite()) })
            }
        }

        /// The measurement channel as columns (`p_a_meas` NaN where not measured).
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct MeasurementColumns {
            /// Sample times, s.
            pub t: Vec<f64>,
            $(
                #[doc = field_doc!($unit, $doc)]
                pub $name: Vec<f64>,
            )*
            /// Measured chamber A pressure, Pa; NaN where not measured.
            pub p_a_meas: Vec<f64>,
        }

        impl MeasurementColumns {
            /// Append one measurement.
            pub fn push(&mut self, m: &Measurement) {
                self.t.push(m.t);
                $(self.$name.push(m.$name);)*
                self.p_a_meas.push(m.p_a_meas.unwrap_or(f64::NAN));
            }

            /// The columns by name, in record order ([`Measurement::FIELDS`]).
            pub fn into_named(self) -> Vec<(&'static str, Vec<f64>)> {
                vec![("t", self.t), $((stringify!($name), self.$name),)* ("p_a_meas", self.p_a_meas)]
            }

            /// Columns from named vectors of equal length; `p_a_meas` may be missing.
            ///
            /// # Errors
            /// The name of the first required column that is missing.
            pub fn from_named(mut get: impl FnMut(&str) -> Option<Vec<f64>>) -> Result<Self, &'static str> {
                let t = get("t").ok_or("t")?;
                $(let $name = get(stringify!($name)).ok_or(stringify!($name))?;)*
                let p_a_meas = get("p_a_meas").unwrap_or_else(|| vec![f64::NAN; t.len()]);
                Ok(Self { t, $($name,)* p_a_meas })
            }

            /// The lengths of the columns by name, in record order.
            pub fn lengths(&self) -> Vec<(&'static str, usize)> {
                vec![("t", self.t.len()), $((stringify!($name), self.$name.len()),)* ("p_a_meas", self.p_a_meas.len())]
            }

            /// Measurement `i` (`p_a_meas` `None` where NaN); `None` past the end.
            pub fn get(&self, i: usize) -> Option<Measurement> {
                Some(Measurement {
                    t: *self.t.get(i)?,
                    $($name: *self.$name.get(i)?,)*
                    p_a_meas: self.p_a_meas.get(i).copied().filter(|p| p.is_finite()),
                })
            }
        }

        /// JSON Schema (draft 2020-12) of [`Measurement`], as stored in the file.
        pub const MEASUREMENT_SCHEMA: &str = concat!(
            schema_head!(
                "clutch.Measurement",
                "One sample of the clutch actuator as the observer consumes it. Non-finite numbers are written as null.",
                "sample time, s"
            ),
            $(schema_number!($name, $unit, $doc),)*
            ",\n    \"p_a_meas\": { \"type\": \"number\", \"description\": \"measured chamber A pressure, Pa; absent (or null) when not measured\" }",
            "\n  },\n  \"required\": [\"t\"",
            $(", \"", stringify!($name), "\"",)*
            "]\n}"
        );
    };
}

macro_rules! truth_record {
    ($(($name:ident, $unit:tt, $doc:literal, |$x:ident| $get:expr)),* $(,)?) => {
        /// The simulated plant state at a sample time (simulation only), SI units.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub struct TruthRecord {
            /// Time, s.
            #[serde(with = "nan_as_null")]
            pub t: f64,
            $(
                #[doc = field_doc!($unit, $doc)]
                #[serde(with = "nan_as_null")]
                pub $name: f64,
            )*
        }

        impl TruthRecord {
            /// The column names, in record order.
            pub const FIELDS: &'static [&'static str] = &["t", $(stringify!($name)),*];

            /// The truth of a simulated sample.
            pub fn of(sample: &SimSample) -> Self {
                Self { t: sample.t, $($name: (|$x: &TruthSample| $get)(&sample.truth),)* }
            }
        }

        impl ProtoRecord for TruthRecord {
            const MESSAGE: &'static str = "Truth";
            const PROTO_FIELDS: &'static [ProtoField] = &[
                ProtoField { name: "t", kind: Kind::Double, required: true },
                $(ProtoField { name: stringify!($name), kind: Kind::Float, required: true },)*
            ];

            fn encode_proto(&self, out: &mut Vec<u8>) -> Result<(), String> {
                let mut n = 1;
                proto::put_double(out, n, self.t);
                $(n += 1; proto::put_float(out, n, self.$name);)*
                Ok(())
            }

            fn from_slots(s: &Slots) -> Result<Self, String> {
                let f = Self::PROTO_FIELDS;
                let mut i = 0;
                let t = s.required(f, i)?;
                $(i += 1; let $name = s.required(f, i)?;)*
                Ok(Self { t, $($name),* })
            }
        }

        /// The truth channel as columns.
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct TruthColumns {
            /// Times, s.
            pub t: Vec<f64>,
            $(
                #[doc = field_doc!($unit, $doc)]
                pub $name: Vec<f64>,
            )*
        }

        impl TruthColumns {
            /// Append one record.
            pub fn push(&mut self, r: &TruthRecord) {
                self.t.push(r.t);
                $(self.$name.push(r.$name);)*
            }

            /// The columns by name, in record order ([`TruthRecord::FIELDS`]).
            pub fn into_named(self) -> Vec<(&'static str, Vec<f64>)> {
                vec![("t", self.t), $((stringify!($name), self.$name)),*]
            }

            /// Columns from named vectors.
            ///
            /// # Errors
            /// The name of the first column that is missing.
            pub fn from_named(mut get: impl FnMut(&str) -> Option<Vec<f64>>) -> Result<Self, &'static str> {
                let t = get("t").ok_or("t")?;
                $(let $name = get(stringify!($name)).ok_or(stringify!($name))?;)*
                Ok(Self { t, $($name),* })
            }

            /// The lengths of the columns by name, in record order.
            pub fn lengths(&self) -> Vec<(&'static str, usize)> {
                vec![("t", self.t.len()), $((stringify!($name), self.$name.len())),*]
            }

            /// Record `i`; `None` past the end.
            pub fn get(&self, i: usize) -> Option<TruthRecord> {
                Some(TruthRecord { t: *self.t.get(i)?, $($name: *self.$name.get(i)?),* })
            }
        }

        /// JSON Schema (draft 2020-12) of [`TruthRecord`].
        pub const TRUTH_SCHEMA: &str = concat!(
            schema_head!("clutch.Truth", "Simulated plant state at a sample time (simulation only), SI units.", "time, s"),
            $(schema_number!($name, $unit, $doc),)*
            "\n  },\n  \"required\": [\"t\"",
            $(", \"", stringify!($name), "\"",)*
            "]\n}"
        );
    };
}

macro_rules! estimate_record {
    ([] $(($name:ident, $unit:tt, $doc:literal, |$e:ident| $get:expr)),* $(,)?) => {
        /// One observer's estimate at a sample time, SI units: `t`, the scalar fields of
        /// [`clutch_observer::ESTIMATE_FIELDS`], `adapting` and `status`. A scalar field
        /// missing from a message (a file written before the field existed) reads as NaN.
        #[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
        pub struct EstimateRecord {
            /// Time, s.
            #[serde(with = "nan_as_null")]
            pub t: f64,
            $(
                #[doc = field_doc!($unit, $doc)]
                #[serde(with = "nan_as_null", default = "nan")]
                pub $name: f64,
            )*
            /// Whether the parameter adaptation ran on this step.
            pub adapting: bool,
            /// Status of the step: "ok", "duty_clamped", "rejected_jump", "stale", ... (`clutch_observer::Status::LABELS`)
            pub status: String,
        }

        impl EstimateRecord {
            /// The column names, in record order.
            pub const FIELDS: &'static [&'static str] = &["t", $(stringify!($name),)* "adapting", "status"];

            /// The recorded form of `estimate` at time `t`.
            pub fn new(t: f64, estimate: &Estimate<f64>) -> Self {
                Self::from_values(t, estimate.values(), estimate.adapting, estimate.status.label().to_owned())
            }

            /// A record from the scalar values in the order of [`ESTIMATE_FIELDS`](clutch_observer::ESTIMATE_FIELDS).
            pub fn from_values(t: f64, values: [f64; ESTIMATE_FIELD_COUNT], adapting: bool, status: String) -> Self {
                let [$($name),*] = values;
                Self { t, $($name,)* adapting, status }
            }

            /// The scalar values in the order of [`ESTIMATE_FIELDS`](clutch_observer::ESTIMATE_FIELDS).
            pub fn values(&self) -> [f64; ESTIMATE_FIELD_COUNT] {
                [$(self.$name),*]
            }
        }

        impl ProtoRecord for EstimateRecord {
            const MESSAGE: &'static str = "Estimate";
            const PROTO_FIELDS: &'static [ProtoField] = &[
                ProtoField { name: "t", kind: Kind::Double, required: true },
                $(ProtoField { name: stringify!($name), kind: Kind::Float, required: false },)*
                ProtoField { name: "adapting", kind: Kind::Bool, required: true },
                ProtoField { name: "status", kind: Kind::Status, required: true },
            ];

            fn encode_proto(&self, out: &mut Vec<u8>) -> Result<(), String> {
                let mut n = 1;
                proto::put_double(out, n, self.t);
                $(n += 1; proto::put_float(out, n, self.$name);)*
                proto::put_bool(out, n + 1, self.adapting);
                proto::put_status(out, n + 2, &self.status)
            }

            fn from_slots(s: &Slots) -> Result<Self, String> {
                let f = Self::PROTO_FIELDS;
                let mut i = 0;
                let t = s.required(f, i)?;
                // A number the message does not carry (written before the field existed) is NaN.
                $(i += 1; let $name = s.get(i).unwrap_or(f64::NAN);)*
                let adapting = s.required(f, i + 1)? != 0.0;
                let status = s.status(f, i + 2)?;
                Ok(Self { t, $($name,)* adapting, status })
            }
        }

        /// One estimate channel as columns.
        #[derive(Debug, Clone, Default, PartialEq)]
        pub struct EstimateColumns {
            /// Times, s.
            pub t: Vec<f64>,
            $(
                #[doc = field_doc!($unit, $doc)]
                pub $name: Vec<f64>,
            )*
            /// Adaptation flags.
            pub adapting: Vec<bool>,
            /// Step statuses.
            pub status: Vec<String>,
        }

        impl EstimateColumns {
            /// Append one record.
            pub fn push(&mut self, r: EstimateRecord) {
                self.t.push(r.t);
                $(self.$name.push(r.$name);)*
                self.adapting.push(r.adapting);
                self.status.push(r.status);
            }

            /// The scalar columns by name, in the order of
            /// [`ESTIMATE_FIELDS`](clutch_observer::ESTIMATE_FIELDS) (`t`,
            /// `adapting` and `status` are fields of their own).
            pub fn scalars(&mut self) -> [(&'static str, Vec<f64>); ESTIMATE_FIELD_COUNT] {
                [$((stringify!($name), std::mem::take(&mut self.$name))),*]
            }

            /// Columns from their parts, the scalars in the order of
            /// [`ESTIMATE_FIELDS`](clutch_observer::ESTIMATE_FIELDS).
            pub fn from_parts(
                t: Vec<f64>,
                scalars: [Vec<f64>; ESTIMATE_FIELD_COUNT],
                adapting: Vec<bool>,
                status: Vec<String>,
            ) -> Self {
                let [$($name),*] = scalars;
                Self { t, $($name,)* adapting, status }
            }

            /// The lengths of the columns by name, in record order.
            pub fn lengths(&self) -> Vec<(&'static str, usize)> {
                let mut v = vec![("t", self.t.len())];
                v.extend([$((stringify!($name), self.$name.len())),*]);
                v.extend([("adapting", self.adapting.len()), ("status", self.status.len())]);
                v
            }

            /// Record `i`; `None` past the end.
            pub fn get(&self, i: usize) -> Option<EstimateRecord> {
                Some(EstimateRecord {
                    t: *self.t.get(i)?,
                    $($name: *self.$name.get(i)?,)*
                    adapting: *self.adapting.get(i)?,
                    status: self.status.get(i)?.clone(),
                })
            }
        }

        /// JSON Schema (draft 2020-12) of [`EstimateRecord`].
        pub const ESTIMATE_SCHEMA: &str = concat!(
            schema_head!("clutch.Estimate", "One observer's estimate at a sample time, SI units.", "time, s"),
            $(schema_number!($name, $unit, $doc),)*
            ",\n    \"adapting\": { \"type\": \"boolean\", \"description\": \"whether parameter adaptation ran on this step\" }",
            ",\n    \"status\": { \"type\": \"string\", \"description\": \"step status: ok, duty_clamped, duty_non_finite, reanchored, rejected_jump, rejected_out_of_range, rejected_non_finite, stale or fault\" }",
            "\n  },\n  \"required\": [\"t\"",
            $(", \"", stringify!($name), "\"",)*
            ", \"adapting\", \"status\"]\n}"
        );
    };
}

measurement_fields!(measurement_record);
truth_fields!(truth_record);
clutch_observer::estimate_fields!(estimate_record);

/// The value of an estimate field a message does not carry.
fn nan() -> f64 {
    f64::NAN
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

    /// The protobuf fields of this topic's record.
    pub(crate) fn proto_fields(&self) -> &'static [ProtoField] {
        match self {
            Self::Measurement => Measurement::PROTO_FIELDS,
            Self::Truth => TruthRecord::PROTO_FIELDS,
            Self::Estimate(_) => EstimateRecord::PROTO_FIELDS,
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

/// Whether `name` can form the topic `/estimate/<name>`: 1 to 64 ASCII letters, digits,
/// `_`, `-` or `.`.
pub fn is_estimate_name(name: &str) -> bool {
    (1..=64).contains(&name.len()) && name.bytes().all(|b| b.is_ascii_alphanumeric() || matches!(b, b'_' | b'-' | b'.'))
}

/// Checks an observer name for use in `/estimate/<name>` (see [`is_estimate_name`]).
pub(crate) fn check_estimate_name(name: &str) -> Result<(), RecordingError> {
    if is_estimate_name(name) {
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
    use crate::format::SIMULATION_EPOCH_NS;

    /// The properties of `schema` with their types, and its required names.
    fn schema_fields(schema: &str) -> (Vec<(String, String)>, Vec<String>) {
        let v: serde_json::Value = serde_json::from_str(schema).unwrap();
        let props = v["properties"].as_object().unwrap();
        let mut fields: Vec<(String, String)> =
            props.iter().map(|(k, p)| (k.clone(), p["type"].as_str().unwrap().to_owned())).collect();
        fields.sort();
        let mut required: Vec<String> =
            v["required"].as_array().unwrap().iter().map(|x| x.as_str().unwrap().to_owned()).collect();
        required.sort();
        (fields, required)
    }

    /// The fields of a serialised record with the JSON Schema type of each value.
    fn record_fields<T: Serialize>(record: &T) -> Vec<(String, String)> {
        let v = serde_json::to_value(record).unwrap();
        let mut fields: Vec<(String, String)> = v
            .as_object()
            .unwrap()
            .iter()
            .map(|(k, x)| {
                let ty = match x {
                    serde_json::Value::Number(_) => "number",
                    serde_json::Value::Bool(_) => "boolean",
                    serde_json::Value::String(_) => "string",
                    other => panic!("{k}: {other} is not a scalar"),
                };
                (k.clone(), ty.to_owned())
            })
            .collect();
        fields.sort();
        fields
    }

    #[test]
    fn schemas_describe_the_serialised_records() {
        // Every field written is in the schema with its type, and the schema lists nothing
        // else; every field is required except the optional measured pressure.
        let sim = SimSample { t: 0.5, y_meas: 1e-3, p_a_meas: 2e5, ..SimSample::default() };
        let m = Measurement::of(&sim);
        let truth = TruthRecord::of(&sim);
        let e = EstimateRecord::new(0.5, &Estimate { p_hat_a: 2e5, theta_hat: [4.0, 5.0], ..Estimate::default() });
        for (schema, fields, optional) in [
            (MEASUREMENT_SCHEMA, record_fields(&m), &["p_a_meas"][..]),
            (TRUTH_SCHEMA, record_fields(&truth), &[][..]),
            (ESTIMATE_SCHEMA, record_fields(&e), &[][..]),
        ] {
            let (props, required) = schema_fields(schema);
            assert_eq!(props, fields);
            let mut want: Vec<String> =
                fields.iter().map(|(k, _)| k.clone()).filter(|k| !optional.contains(&k.as_str())).collect();
            want.sort();
            assert_eq!(required, want);
        }
        // The column names of each record are its serialised field names, in record order.
        let names = |v: serde_json::Value| v.as_object().unwrap().keys().cloned().collect::<Vec<_>>();
        let sorted = |f: &[&str]| {
            let mut v: Vec<String> = f.iter().map(|s| s.to_string()).collect();
            v.sort();
            v
        };
        assert_eq!(sorted(Measurement::FIELDS), names(serde_json::to_value(&m).unwrap()));
        assert_eq!(sorted(TruthRecord::FIELDS), names(serde_json::to_value(&truth).unwrap()));
        assert_eq!(sorted(EstimateRecord::FIELDS), names(serde_json::to_value(&e).unwrap()));
        // The scalars of an estimate record are the observer's, in its order.
        assert_eq!(e.values()[5], 2e5);
        assert_eq!(EstimateRecord::FIELDS[1..=ESTIMATE_FIELD_COUNT], clutch_observer::ESTIMATE_FIELDS.map(|f| f.name));
    }

    #[test]
    fn protobuf_fields_are_the_record_fields_and_the_docs_show_them() {
        use super::proto::{descriptor_set, proto_source, Layout};
        assert_eq!(Measurement::PROTO_FIELDS.iter().map(|f| f.name).collect::<Vec<_>>(), Measurement::FIELDS);
        assert_eq!(TruthRecord::PROTO_FIELDS.iter().map(|f| f.name).collect::<Vec<_>>(), TruthRecord::FIELDS);
        assert_eq!(EstimateRecord::PROTO_FIELDS.iter().map(|f| f.name).collect::<Vec<_>>(), EstimateRecord::FIELDS);
        // Each descriptor set reads back into a layout for its own record.
        for (name, fields, set) in [
            (MEASUREMENT_SCHEMA_NAME, Measurement::PROTO_FIELDS, descriptor_set::<Measurement>()),
            (TRUTH_SCHEMA_NAME, TruthRecord::PROTO_FIELDS, descriptor_set::<TruthRecord>()),
            (ESTIMATE_SCHEMA_NAME, EstimateRecord::PROTO_FIELDS, descriptor_set::<EstimateRecord>()),
        ] {
            assert!(Layout::new(name, &set, fields).is_ok(), "{name}");
        }
        // docs/recording.md shows the schemas as they are.
        let docs = include_str!("../../../docs/recording.md");
        let want = format!(
            "<!-- proto:begin -->\n```proto\n{}\n{}\n{}```\n<!-- proto:end -->",
            proto_source::<Measurement>(),
            proto_source::<TruthRecord>(),
            proto_source::<EstimateRecord>()
        );
        assert!(docs.contains(&want), "docs/recording.md should show:\n{want}");
    }

    #[test]
    fn cut_protobuf_messages_are_errors_never_other_values() {
        use super::proto::{descriptor_set, Layout};
        let m = Measurement { t: 0.5, position: 1e-3, u_supp: 0.25, u_ex: 0.75, p_a_meas: Some(2e5) };
        let mut bytes = Vec::new();
        m.encode_proto(&mut bytes).unwrap();
        let layout =
            Layout::new(MEASUREMENT_SCHEMA_NAME, &descriptor_set::<Measurement>(), Measurement::PROTO_FIELDS).unwrap();
        let decode = |b: &[u8]| layout.decode(b).and_then(|s| Measurement::from_slots(&s));
        assert_eq!(decode(&bytes).unwrap(), m);
        // Cut anywhere: an error, except where only the optional pressure is lost.
        for n in 0..bytes.len() {
            match decode(&bytes[..n]) {
                Ok(back) => assert_eq!((n, back), (36, Measurement { p_a_meas: None, ..m.clone() })),
                Err(e) => assert!(e.contains("missing") || e.contains("ends inside"), "{n}: {e}"),
            }
        }
        // A field given the wrong wire type is named.
        let e = decode(&[0x08, 0x01]).unwrap_err();
        assert!(e.contains("field 1 has wire type 0"), "{e}");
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
