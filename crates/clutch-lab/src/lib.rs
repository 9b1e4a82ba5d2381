//! clutch-lab: the std library around the adaptive observer of
//! `clutch-observer`, on the plant model of `clutch-model`.
//!
//! - [`experiment`]: several observers over one streamed scenario, Table V metrics.
//! - [`recording`]: MCAP files (writer, damage-tolerant reader, doctor).
//! - [`replay`], [`report`], [`reproduce`]: what the `clutch` program runs.
//! - [`records`]: conversions between simulator/observer types and recorded messages.
#![deny(missing_docs)]
/// The plant model crate.
pub use clutch_model as model;
/// The observer crate.
pub use clutch_observer as observer;

pub mod experiment;
pub mod metrics;
pub mod recording;
pub mod records;
pub mod replay;
pub mod report;
pub mod reproduce;
