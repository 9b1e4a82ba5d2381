//! Calibration: a truck's parameters identified offline from recorded runs, by minimising
//! the output error of the plant model (17) driven by the recorded duties (`clutch
//! calibrate`, docs/calibration.md).
//!
//! - [`recording`]: a recording checked and prepared (evenly spaced samples, duties, the
//!   PWM period's phase, the vents).
//! - [`output_error`]: the residual, the truth plant simulated from the duties against the
//!   measured position and pressure.
//! - [`levenberg_marquardt`]: the optimiser.
//! - [`identifiability`]: what the optimum's Jacobian says about each parameter.
//! - [`fit`]: [`calibrate`], and the [`Calibration`] it returns.
//! - [`report`]: the calibration as a Markdown report and as an observer configuration.

mod error;
pub mod fit;
pub mod identifiability;
pub mod levenberg_marquardt;
pub mod output_error;
pub mod parameter;
pub mod recording;
pub mod report;

pub use error::CalibrationError;
pub use fit::{
    calibrate, read_recordings, Calibration, CalibrationOptions, Estimate, Progress, RecordingFit, StartFit,
    DEFAULT_STARTS, MAX_STARTS, START_SPREAD,
};
pub use identifiability::{Direction, Identifiability, Verdict};
pub use output_error::{OutputError, PressureUse, SensorNoise};
pub use parameter::PARAMETER_NAMES;
pub use parameter::{Parameter, DEFAULT_PARAMETERS};
pub use recording::CalibrationRecording;
pub use report::{observer_config, observer_config_text, to_markdown};
