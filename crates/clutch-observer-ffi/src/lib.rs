#![doc = include_str!("../README.md")]
#![no_std]
#![deny(missing_docs)]
// The C interface is raw pointers and exported symbols: `unsafe` is what this crate is
// for (the workspace denies it elsewhere). Every block says why it is sound.
#![allow(unsafe_code)]
#![deny(clippy::undocumented_unsafe_blocks)]
// The C names, as the header spells them.
#![allow(non_camel_case_types)]
#![cfg_attr(
    not(test),
    deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing, clippy::manual_clamp)
)]

// A static library is a final artifact and needs a panic runtime. Built in a profile that
// unwinds (the workspace's dev, test and release profiles: `cargo build`, `clippy` and
// `test` of the whole workspace), that is std's; the library for C programs is built in
// the `ffi` profile, which aborts, and links no std (scripts/ffi.sh checks the archive).
#[cfg(panic = "unwind")]
extern crate std;

pub mod code;
pub mod config;
pub mod estimate;
mod fnv;
pub mod observer;
#[cfg(panic = "abort")]
mod panic;
mod ptr;
pub mod state;
pub mod version;

pub use code::{clutch_code_name, clutch_code_t};
pub use config::{
    clutch_config, clutch_config_check, clutch_config_check_f64, clutch_config_default, clutch_config_default_f64,
    clutch_config_f64_t, clutch_config_paper, clutch_config_paper_f64, clutch_config_t, CLUTCH_BASE_DEFAULT,
    CLUTCH_BASE_PAPER, CLUTCH_ORDER_FULL, CLUTCH_ORDER_REDUCED,
};
pub use estimate::{clutch_estimate, clutch_estimate_f64_t, clutch_estimate_t};
pub use observer::{
    clutch_observer_estimate, clutch_observer_estimate_f64, clutch_observer_f64_t, clutch_observer_init,
    clutch_observer_init_f64, clutch_observer_t, clutch_observer_update, clutch_observer_update_f64,
    CLUTCH_OBSERVER_ALIGN, CLUTCH_OBSERVER_F64_SIZE, CLUTCH_OBSERVER_SIZE,
};
pub use state::{
    clutch_observer_restore, clutch_observer_restore_f64, clutch_observer_save, clutch_observer_save_f64,
    clutch_state_f64_t, clutch_state_t, CLUTCH_STATE_ALIGN, CLUTCH_STATE_F64_SIZE, CLUTCH_STATE_SIZE,
};
pub use version::clutch_version;
