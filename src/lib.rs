//! clutch: simulation, recording and replay around the adaptive observer.
pub use clutch_model as model;
pub use clutch_observer as observer;

pub mod experiment;
pub mod metrics;
pub mod recording;
pub mod records;
pub mod replay;
pub mod report;
pub mod reproduce;
