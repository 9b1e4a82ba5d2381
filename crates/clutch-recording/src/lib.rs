#![doc = include_str!("../README.md")]
#![deny(missing_docs)]

mod columns;
pub mod csv;
mod doctor;
mod encoding;
mod error;
mod format;
mod integrity;
mod mcap;
pub mod output;
mod proto;
mod reader;
mod recorder;
mod schema;

pub use columns::{read_columns, write_columns, write_columns_pending, Columns};
pub use csv::{read_csv, CsvColumns, CsvError, CsvLog, CsvOptions};
pub use doctor::{doctor, ChannelReport, DamagedChunk, Report};
pub use encoding::Encoding;
pub use error::{DecodeError, RecordingError};
pub use format::{
    MetadataMap, CLUTCH_METADATA, INPUT_DAMAGE_KEY, INPUT_METADATA_KEY, JSON_MESSAGE_ENCODING, JSON_SCHEMA_ENCODING,
    LIBRARY_PREFIX, METADATA_CRC_KEY, PROTOBUF_ENCODING, REPLAY_METADATA, SCHEMA_VERSION, SIMULATION_EPOCH_NS,
};
pub use integrity::{check_data_section, MetadataStatus};
pub use mcap::{MAX_CHUNK_BYTES, MAX_RECORD_BYTES};
pub use reader::{ChannelInfo, Item, Reader};
pub use recorder::{
    Recorder, RecorderOptions, RecordingSummary, DEFAULT_CHUNK_BYTES, DEFAULT_CHUNK_DURATION_NS,
    DEFAULT_COMPRESSION_LEVEL, PROTOBUF_MIN_MATCH,
};
pub use schema::{
    is_estimate_name, EstimateColumns, EstimateRecord, Measurement, MeasurementColumns, TruthColumns, TruthRecord,
    ESTIMATE_SCHEMA, ESTIMATE_SCHEMA_NAME, ESTIMATE_TOPIC_PREFIX, MEASUREMENT_SCHEMA, MEASUREMENT_SCHEMA_NAME,
    MEASUREMENT_TOPIC, TRUTH_SCHEMA, TRUTH_SCHEMA_NAME, TRUTH_TOPIC,
};
