#![doc = include_str!("../README.md")]
#![cfg_attr(not(feature = "std"), no_std)]
#![deny(missing_docs)]
#![cfg_attr(not(test), deny(clippy::unwrap_used, clippy::expect_used, clippy::panic))]

pub mod error;
#[cfg(feature = "std")]
pub mod family;
pub mod friction;
pub mod integrator;
pub mod load;
pub mod number;
pub mod params;
pub mod plant;
pub mod pwm;
pub mod real;
pub mod reference;
pub mod rng;
pub mod sensor;
pub mod tracking;
pub mod valve;

pub mod controller;
#[cfg(feature = "std")]
pub mod scenario;
#[cfg(feature = "std")]
pub mod simulator;
#[cfg(feature = "std")]
pub mod truth;

pub use controller::{ControllerGains, TrackingController};
pub use error::ParamError;
pub use integrator::{Integrable, Integrator};
pub use load::LoadBasis;
pub use number::Shortest;
pub use params::Params;
pub use plant::{Model, PlantState};
pub use pwm::{PulseRule, ValveTiming};
pub use real::Real;
pub use reference::{Phase, Reference, ReferenceConfig, Segment};
pub use rng::Rng;
pub use sensor::{Sensor, SensorConfig, Vibration};
pub use tracking::{SegmentMetrics, StepMetrics, Tracking, TrackingMetrics, SETTLED_WINDOW, UNSTABLE_ERROR};
pub use valve::{Duties, Opening};

#[cfg(feature = "std")]
pub use family::{Drift, TruthFactors, TruthSpread};
#[cfg(feature = "std")]
pub use scenario::{
    Feedback, FeedbackPosition, Scenario, UnknownScenario, DEFAULT_TRUTH_SUBSTEPS, SCENARIO_BASES, SCENARIO_MODIFIERS,
};
#[cfg(feature = "std")]
pub use simulator::{Run, RunSummary, SimSample, Simulator, TruthSample};
#[cfg(feature = "std")]
pub use truth::{LoadTable, PlantKind, TrueLoad, TruthPlant, TruthState};
