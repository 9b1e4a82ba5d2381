//! The `f64` observer on the Cortex-M4F, whose FPU is single precision only: every
//! operation is a compiler-builtins soft-float call. Shows that the `f64` observer builds,
//! runs and matches the host bit for bit on the target too, and what it costs; the
//! product runs `f32` (src/main.rs).
#![no_std]
#![no_main]

use clutch_firmware::{check_all, exit, start, Run};
use clutch_observer::{ConfigError, Estimate, Observer, Order, Sample};
use cortex_m_rt::entry;

/// One update (the call-graph root of this image).
#[no_mangle]
#[inline(never)]
fn observer_update_f64(obs: &mut Observer<f64>, sample: &Sample<f64>) -> Estimate<f64> {
    obs.update(sample)
}

#[no_mangle]
#[inline(never)]
fn observer_new_f64(order: Order, first: Sample<f64>) -> Result<Observer<f64>, ConfigError> {
    Observer::new(clutch_embedded_record::config(order), first)
}

#[entry]
fn main() -> ! {
    let runs = [
        Run { order: Order::Full, name: "full-f64", expected: include_bytes!("../../../data/expected-full-f64.bin") },
        Run {
            order: Order::Reduced,
            name: "reduced-f64",
            expected: include_bytes!("../../../data/expected-reduced-f64.bin"),
        },
    ];
    let Some(counter) = start() else { exit(false) };
    exit(check_all(&counter, &runs, observer_new_f64, observer_update_f64))
}
