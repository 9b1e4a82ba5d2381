#![doc = include_str!("../README.md")]
#![no_std]
#![deny(missing_docs)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing, clippy::manual_clamp)
)]

pub mod compensated;
pub mod config;
pub mod dead_zone;
pub mod error;
pub mod estimate;
pub mod extra;
pub mod friction;
pub mod gains;
pub mod gating;
pub mod input;
pub mod leakage;
pub mod lyapunov;
pub mod observer;
pub mod projection;
pub mod regression;
mod ring;
pub mod schedule;
pub mod valve_timing;

pub use config::{Adaptation, Config, Discretisation, Order, ValidConfig, DEFAULT_CONFIG_SUBSTEPS, DEFAULT_SUBSTEPS};
pub use error::ConfigError;
pub use estimate::{Estimate, EstimateField, Sample, Status, ESTIMATE_FIELDS, ESTIMATE_FIELD_COUNT};
pub use extra::{ExtraAdaptation, Law};
pub use friction::{Friction, FrictionDrive, FrictionSpeed, FrictionState};
pub use gains::Gains;
pub use gating::Gating;
pub use input::{DutyCheck, InputPolicy, PositionCheck};
pub use leakage::Leakage;
pub use lyapunov::{gain_condition, lyapunov, lyapunov_rate, Domain, GainCondition, Weights};
pub use observer::{
    full_order_rhs, observer_rhs, reduced_order_rhs, Observer, ObserverState, ObserverVector, RhsInput,
};
pub use projection::Projection;
pub use regression::{LeastSquares, EXHAUST_RANGE};
pub use schedule::GammaSchedule;
pub use valve_timing::{PwmPhase, ValveTiming};

// The types of clutch-model that this crate's public API names (`Sample::duties`,
// `Config::params`, the `Real` bound, `ValidConfig::model`, `ConfigError::Params`,
// `RhsInput::opening`, the Lyapunov forms), so that a firmware depends on this crate
// alone; the whole model crate is there as `clutch_observer::model`.
pub use clutch_model as model;
pub use clutch_model::{Duties, Model, Opening, ParamError, Params, PlantState, Real};
