//! MCAP recordings of runs: one file per run, readable by Foxglove and the official `mcap`
//! tools, written by [`Recorder`], streamed back by [`Reader`], checked by [`doctor`].
//!
//! `docs/recording.md` is the same description for people who do not read Rust.
//!
//! # Layout of a file
//!
//! Each message is one flat record of named scalars, so every field plots directly in
//! Foxglove, in one of two encodings ([`Encoding`]; readers take both):
//!
//! - protobuf (the default; `message_encoding` and schema encoding `"protobuf"`, the schema
//!   a `FileDescriptorSet`): proto2 messages whose fields are numbered in record order;
//!   measurements and every `t` are `double`, the truth and the estimates `float`, `status`
//!   the enum `clutch.Status`. The reader maps the file's own descriptor to our fields by
//!   name, so other protobuf writers read too.
//! - JSON (`"json"`, JSON Schemas with schema encoding `"jsonschema"`): every number an
//!   `f64`, bit for bit.
//!
//! | topic | schema | fields (SI units) |
//! |---|---|---|
//! | `/measurements` | `clutch.Measurement` | `t` s, `position` m, `u_supp`, `u_ex` (PWM duties 0..1 applied during the interval that ended at this sample), `p_a_meas` Pa (optional: absent when not measured) |
//! | `/truth` (simulation only) | `clutch.Truth` | `t`, `y`, `v`, `z`, `m_a`, `m_b`, `p_a`, `p_b` |
//! | `/estimate/<name>` (one per observer: `full`, `reduced`, ...) | `clutch.Estimate` | `t`, `y_hat`, `v_hat`, `z_hat`, `m_hat_a`, `m_hat_b`, `p_hat_a`, `p_hat_b`, `theta_hat_1`, `theta_hat_2`, `d_hat`, `f_hat`, `c_supp_scale`, `c_ex_scale` (the further adapted parameters; missing in files of schema version 1, read as NaN), `adapting` (bool), `status` (string: `ok`, `duty_clamped`, `duty_non_finite`, `reanchored`, `rejected_jump`, `rejected_out_of_range`, `rejected_non_finite`, `stale` or `fault` (the labels of `clutch_observer::Status`)) |
//!
//! The schemas are [`MEASUREMENT_SCHEMA`], [`TRUTH_SCHEMA`] and [`ESTIMATE_SCHEMA`].
//!
//! **Time.** A record at time `t` has log time and publish time
//! `epoch_ns + round(t * 1e9)` ns since the Unix epoch; simulations use
//! [`SIMULATION_EPOCH_NS`] (2026-01-01T00:00:00Z), and `epoch_ns` is in the `clutch`
//! metadata record. Readers take `t` from the message, which keeps the full `f64`; the log
//! time is for tools. Each channel numbers its messages 0, 1, 2, ... (`sequence`).
//!
//! **Numbers.** In JSON finite values round-trip bit-exactly; JSON has no NaN or infinity:
//! a non-finite value is written as `null` and reads back as NaN (a non-finite `p_a_meas` is
//! omitted and reads back as `None`, in protobuf too). In protobuf, `double` fields are
//! exact and `float` fields are rounded to nearest, NaN and infinities kept.
//!
//! **Metadata.** Named string maps describe the run: the recorder always writes `clutch`
//! (`crate`, `crate_version`, `schema_version`, `epoch_ns`, and `metadata_crc32`, the CRC of
//! all these records: [`METADATA_CRC_KEY`]); callers add e.g. `params`, `gains`, `scenario`.
//! They come before the first chunk, and the reader checks them there
//! ([`Reader::metadata_status`]). A replay adds `replay` ([`REPLAY_METADATA`]), which marks an
//! output made from a damaged input ([`INPUT_DAMAGE_KEY`]).
//!
//! **Writing.** [`Recorder::create`] writes a temporary file beside the target and renames it
//! over the target at [`finish`](Recorder::finish) (see [`OutputFile`](crate::output::OutputFile)):
//! a failed run leaves an existing file as it was.
//!
//! **Chunks.** zstd-compressed chunks (level 1, for protobuf with a minimum match of 4
//! bytes; each chunk gathered in memory and compressed in one call by the recorder's own
//! MCAP writer) with CRCs, message indexes, and a summary section with statistics, chunk
//! and metadata indexes, and the data and summary section CRCs. A chunk is closed when it
//! would span more than one second of sample time (or 4 MiB of messages) and
//! is then flushed to the operating system, so a recorder that is killed loses at most the
//! last second. Chunks are cut by sample time, not wall time, so a run always gives the same
//! bytes.
//!
//! # Reading damaged files
//!
//! [`Reader`] streams (memory is bounded by one chunk), validates every CRC before it returns
//! a message, and ends a damaged or truncated file with a single error naming the byte offset
//! where the damage starts, after every message of the intact chunks before it. It never uses
//! the mcap crate's `MessageStream`; see [`Reader`] for the exact guarantees.
//!
//! ```
//! use clutch_lab::recording::{Item, Measurement, MetadataMap, Reader, Recorder, RecorderOptions};
//! # fn main() -> Result<(), clutch_lab::recording::RecordingError> {
//! let mut rec = Recorder::new(std::io::Cursor::new(Vec::new()), &MetadataMap::new(), RecorderOptions::default())?;
//! rec.write_measurement(&Measurement { t: 0.001, position: 0.002, u_supp: 0.5, u_ex: 0.0, p_a_meas: None })?;
//! let (file, _summary) = rec.finish_into_inner()?;
//! let bytes = file.into_inner();
//! let items: Vec<Item> = Reader::new(&bytes[..])?.collect::<Result<_, _>>()?;
//! assert_eq!(items.len(), 1);
//! assert_eq!(items[0].t(), 0.001);
//! # Ok(()) }
//! ```
#![deny(missing_docs)]

mod doctor;
mod error;
mod file_writer;
mod integrity;
mod proto;
mod reader;
mod schema;
mod sink;
mod walk;
mod wire;
mod writer;

use std::collections::BTreeMap;

/// Named metadata records: record name → (key → value).
pub type MetadataMap = BTreeMap<String, BTreeMap<String, String>>;

pub use doctor::{doctor, ChannelReport, DamagedChunk, Report};
pub use error::{DecodeError, RecordingError};
pub(crate) use integrity::check_data_section;
pub use integrity::{MetadataStatus, INPUT_DAMAGE_KEY, INPUT_METADATA_KEY, METADATA_CRC_KEY, REPLAY_METADATA};
pub use proto::PROTOBUF_ENCODING;
pub use reader::{read_columns, ChannelInfo, Columns, Item, Reader};
pub use schema::{
    is_estimate_name, Encoding, EstimateColumns, EstimateRecord, Measurement, MeasurementColumns, TruthColumns,
    TruthRecord, ESTIMATE_SCHEMA, ESTIMATE_SCHEMA_NAME, ESTIMATE_TOPIC_PREFIX, MEASUREMENT_SCHEMA,
    MEASUREMENT_SCHEMA_NAME, MEASUREMENT_TOPIC, MESSAGE_ENCODING, SCHEMA_ENCODING, SCHEMA_VERSION, SIMULATION_EPOCH_NS,
    TRUTH_SCHEMA, TRUTH_SCHEMA_NAME, TRUTH_TOPIC,
};
pub use walk::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
pub use writer::{
    Recorder, RecorderOptions, RecordingSummary, CLUTCH_METADATA, DEFAULT_CHUNK_BYTES, DEFAULT_CHUNK_DURATION_NS,
    DEFAULT_COMPRESSION_LEVEL, LIBRARY_PREFIX, PROTOBUF_MIN_MATCH,
};
