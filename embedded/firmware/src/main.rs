//! `clutch-observer` on a Cortex-M4F: the recorded sample sequence of `data/` through the
//! `f32` observer, full and reduced order, every estimate compared bit for bit with the
//! host run, and the instructions of every update counted.
//!
//! Output (semihosting stdout), parsed by scripts/embedded.sh:
//! - `FPU ...`: the floating-point state the comparison depends on;
//! - `ICOUNT <order> updates=<n> total=<insns> mean=<insns> max=<insns> min=<insns>`;
//! - `BITEXACT <order> <n> estimates`, or `MISMATCH ...` naming the sample and fields;
//!   then the semihosting exit status: success only if everything matched.
#![no_std]
#![no_main]

mod counter;

use clutch_embedded_record::{estimate_words, estimates, samples, FIELDS};
use clutch_observer::{Config, ConfigError, Estimate, Observer, Order, Sample};
use cortex_m::peripheral::scb::FpuAccessMode;
use cortex_m::peripheral::{Peripherals, SCB};
use cortex_m_rt::{entry, exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprintln};

use crate::counter::{Counter, CAL_INSNS};

/// Written by the generator (`cargo gen`); formats in `clutch-embedded-record`.
static SAMPLES: &[u8] = include_bytes!("../../data/samples.bin");
static EXPECTED_FULL: &[u8] = include_bytes!("../../data/expected-full.bin");
static EXPECTED_REDUCED: &[u8] = include_bytes!("../../data/expected-reduced.bin");

/// The code under test and measurement: one observer update. Never inlined, so that the
/// counter brackets exactly one call and the call-graph check (`reach`) has a root with a
/// fixed name.
#[no_mangle]
#[inline(never)]
fn observer_update_f32(obs: &mut Observer<f32>, sample: &Sample<f32>) -> Estimate<f32> {
    obs.update(sample)
}

/// One counted update: the bracket of SysTick reads in a function of its own, so that
/// the compiler has nothing else to schedule into it.
#[inline(never)]
fn counted_update(counter: &Counter, obs: &mut Observer<f32>, sample: &Sample<f32>) -> (Estimate<f32>, u32) {
    counter.count(|| observer_update_f32(obs, sample))
}

/// Construction and validation, kept out of the update so that the call-graph check can
/// tell the two apart (validation compares in `f64`; see embedded/README.md).
#[no_mangle]
#[inline(never)]
fn observer_new_f32(order: Order, first: Sample<f32>) -> Result<Observer<f32>, ConfigError> {
    Observer::new(Config::<f32> { order, ..Config::default() }, first)
}

#[entry]
fn main() -> ! {
    let ok = run();
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    #[allow(clippy::empty_loop)]
    loop {}
}

fn run() -> bool {
    let Some(p) = Peripherals::take() else {
        hprintln!("ERROR peripherals taken twice");
        return false;
    };
    if !fpu_is_ieee() {
        return false;
    }
    let counter = match Counter::new(p.SYST) {
        Ok(c) => c,
        Err(e) => {
            hprintln!("ERROR instruction counter: {:?} (run under qemu -icount)", e);
            return false;
        }
    };
    hprintln!("COUNTER {} SysTick ticks per {} instructions", counter.ticks_per_cal(), CAL_INSNS);
    libm_costs(&counter);
    let full = check(&counter, Order::Full, "full", EXPECTED_FULL);
    let reduced = check(&counter, Order::Reduced, "reduced", EXPECTED_REDUCED);
    full && reduced
}

/// The host runs f32 in IEEE 754 binary32 with subnormals, NaN propagation and
/// round-to-nearest; the M4F FPU must be enabled (cortex-m-rt does it at reset for
/// eabihf targets) and in that mode too (FPSCR after reset: FZ = 0, DN = 0, RMode = 0).
fn fpu_is_ieee() -> bool {
    let access = SCB::fpu_access_mode();
    let fpscr = cortex_m::register::fpscr::read();
    let ieee = !fpscr.fz() && !fpscr.dn() && fpscr.rmode().is_nearest();
    hprintln!(
        "FPU access={:?} FPSCR=0x{:08x} FZ={} DN={} RMode={}",
        access,
        fpscr.bits(),
        u8::from(fpscr.fz()),
        u8::from(fpscr.dn()),
        if fpscr.rmode().is_nearest() { "nearest" } else { "other" }
    );
    if access == FpuAccessMode::Disabled || !ieee {
        hprintln!("ERROR the FPU is not enabled in IEEE mode: f32 results cannot match the host");
        return false;
    }
    true
}

/// What the two libm calls of the update cost here (software `sqrtf`: the M4F's
/// `vsqrt.f32` is not used), for the record; `x` is a typical pressure ratio and exponent.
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

/// Instruction counts of the updates of one run.
#[derive(Debug)]
struct Stats {
    n: u32,
    total: u64,
    max: u32,
    min: u32,
}

impl Stats {
    fn add(&mut self, insns: u32) {
        self.n += 1;
        self.total += u64::from(insns);
        self.max = self.max.max(insns);
        self.min = self.min.min(insns);
    }
}

/// Run one order over the whole sequence; false on the first estimate that differs.
fn check(counter: &Counter, order: Order, name: &str, expected: &[u8]) -> bool {
    let mut seq = samples(SAMPLES);
    let mut want = estimates(expected);
    let Some(first) = seq.next() else {
        hprintln!("ERROR {} no samples", name);
        return false;
    };
    let (made, new_insns) = counter.count(|| observer_new_f32(order, first));
    let mut obs = match made {
        Ok(o) => {
            hprintln!("NEW {} {} instructions (validation in f64, once)", name, new_insns);
            o
        }
        Err(_) => {
            hprintln!("ERROR {} the observer rejected its configuration or first sample", name);
            return false;
        }
    };
    if !same(name, 0, &obs.estimate(), want.next()) {
        return false;
    }
    let mut stats = Stats { n: 0, total: 0, max: 0, min: u32::MAX };
    for (k, s) in (1u32..).zip(seq) {
        let (est, insns) = counted_update(counter, &mut obs, &s);
        stats.add(insns);
        if !same(name, k, &est, want.next()) {
            return false;
        }
    }
    if want.next().is_some() {
        hprintln!("MISMATCH {} the host has more estimates than the {} samples", name, stats.n + 1);
        return false;
    }
    let mean = stats.total.checked_div(u64::from(stats.n)).unwrap_or(0);
    hprintln!(
        "ICOUNT {} updates={} total={} mean={} max={} min={}",
        name,
        stats.n,
        stats.total,
        mean,
        stats.max,
        stats.min
    );
    hprintln!("BITEXACT {} {} estimates", name, stats.n + 1);
    true
}

/// Compare every word of estimate `k` with the host's; print the differing ones.
fn same(name: &str, k: u32, est: &Estimate<f32>, want: Option<[u32; clutch_embedded_record::WORDS]>) -> bool {
    let Some(want) = want else {
        hprintln!("MISMATCH {} sample {}: the host has no estimate for it", name, k);
        return false;
    };
    let got = estimate_words(est);
    if got == want {
        return true;
    }
    for ((field, g), w) in FIELDS.iter().zip(got).zip(want) {
        if g != w {
            hprintln!("MISMATCH {} sample {} {}: firmware 0x{:08x} host 0x{:08x}", name, k, field, g, w);
        }
    }
    false
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    hprintln!("ERROR hard fault at pc=0x{:08x}", frame.pc());
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("ERROR panic: {}", info);
    debug::exit(debug::EXIT_FAILURE);
    #[allow(clippy::empty_loop)]
    loop {}
}
