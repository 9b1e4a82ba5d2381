//! The `f32` observer on the Cortex-M4F: the recorded sequence through both orders, every
//! estimate compared bit for bit with the host run, every update's instructions counted,
//! and the costs of the two libm calls of the update (see lib.rs for the output).
#![no_std]
#![no_main]

use clutch_firmware::counter::Counter;
use clutch_firmware::{check_all, exit, start, Run};
use clutch_observer::{ConfigError, Estimate, Observer, Order, Sample};
use cortex_m_rt::entry;
use cortex_m_semihosting::hprintln;

/// The code under test and measurement: one observer update. Never inlined, so that the
/// counter brackets exactly one call and the call-graph check (`reach`) has a root with a
/// fixed name.
#[no_mangle]
#[inline(never)]
fn observer_update_f32(obs: &mut Observer<f32>, sample: &Sample<f32>) -> Estimate<f32> {
    obs.update(sample)
}

/// Construction and validation, kept out of the update so that the call-graph check can
/// tell the two apart (validation and the load basis are computed in `f64`).
#[no_mangle]
#[inline(never)]
fn observer_new_f32(order: Order, first: Sample<f32>) -> Result<Observer<f32>, ConfigError> {
    Observer::new(clutch_embedded_record::config(order), first)
}

#[entry]
fn main() -> ! {
    let runs = [
        Run { order: Order::Full, name: "full", expected: include_bytes!("../../data/expected-full.bin") },
        Run { order: Order::Reduced, name: "reduced", expected: include_bytes!("../../data/expected-reduced.bin") },
    ];
    let Some(counter) = start() else { exit(false) };
    let ok = check_all(&counter, &runs, observer_new_f32, observer_update_f32);
    libm_costs(&counter);
    exit(ok)
}

/// What libm's software `sqrtf` (which the update no longer calls: it uses `vsqrt.f32`)
/// and `expf` cost here, for the record; `x` is a typical pressure ratio and exponent.
fn libm_costs(counter: &Counter) {
    let (_, sqrt) = counted_f32(counter, libm::sqrtf, 0.6);
    let (_, exp) = counted_f32(counter, libm::expf, -0.02);
    hprintln!("COST sqrtf={} expf={} instructions per call (call and return included)", sqrt, exp);
}

#[inline(never)]
fn counted_f32(counter: &Counter, f: fn(f32) -> f32, x: f32) -> (f32, u32) {
    let x = core::hint::black_box(x);
    counter.count(|| f(x))
}
