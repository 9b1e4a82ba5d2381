//! What both firmware images share: the instruction counter, the FPU check, the run of
//! one observer order over the recorded sequence with its bit-for-bit comparison, and the
//! runtime (exit, panic and fault handlers, all ending in a semihosting exit).
//!
//! The images: `clutch-firmware` (src/main.rs), the `f32` observer, which is what an M4F
//! runs and what the instruction bound and the no-f64 check are about; and
//! `clutch-firmware-f64` (src/bin/f64.rs), the `f64` observer on the same samples, to show
//! it builds, runs and matches on the target too (in software floating point).
//!
//! Output (semihosting stdout), parsed by scripts/embedded.sh:
//! - `FPU ...`: the floating-point state the comparison depends on;
//! - `NEW <run> <insns> ...`: instructions of construction and validation;
//! - `ICOUNT <run> updates=<n> total=<insns> mean=<insns> max=<insns> min=<insns>`;
//! - `BITEXACT <run> <n> estimates`, or `MISMATCH <run> ...` naming the sample and fields;
//!
//! then the semihosting exit status: success only if everything matched.
#![no_std]

pub mod counter;

use clutch_embedded_record::{estimate_words, estimates, field_name, samples, Stored, WORDS};
use clutch_observer::{ConfigError, Estimate, Observer, Order, Sample};
use cortex_m::peripheral::scb::FpuAccessMode;
use cortex_m::peripheral::{Peripherals, SCB};
use cortex_m_rt::{exception, ExceptionFrame};
use cortex_m_semihosting::{debug, hprintln};

use crate::counter::{Counter, CAL_INSNS};

/// The recorded sequence, written by the generator (`cargo gen`); formats in
/// `clutch-embedded-record`.
pub static SAMPLES: &[u8] = include_bytes!("../../data/samples.bin");

/// Construction of an observer of one order from the first sample.
pub type New<T> = fn(Order, Sample<T>) -> Result<Observer<T>, ConfigError>;

/// One observer update.
pub type Update<T> = fn(&mut Observer<T>, &Sample<T>) -> Estimate<T>;

/// One run: an order, its name in the output, and the host's estimates.
#[derive(Debug, Clone, Copy)]
pub struct Run<'a> {
    /// Observer order.
    pub order: Order,
    /// Name in the output lines.
    pub name: &'a str,
    /// The host estimates (`expected-*.bin`).
    pub expected: &'a [u8],
}

/// Check the FPU and start the instruction counter; `None` (after saying why) if the
/// results or the counts could not be trusted.
pub fn start() -> Option<Counter> {
    let Some(p) = Peripherals::take() else {
        hprintln!("ERROR peripherals taken twice");
        return None;
    };
    if !fpu_is_ieee() {
        return None;
    }
    match Counter::new(p.SYST) {
        Ok(c) => {
            hprintln!("COUNTER {} SysTick ticks per {} instructions", c.ticks_per_cal(), CAL_INSNS);
            Some(c)
        }
        Err(e) => {
            hprintln!("ERROR instruction counter: {:?} (run under qemu -icount)", e);
            None
        }
    }
}

/// Do every run; true if all matched.
pub fn check_all<T: Stored>(counter: &Counter, runs: &[Run<'_>], new: New<T>, update: Update<T>) -> bool {
    let mut ok = true;
    for run in runs {
        ok &= check(counter, run, new, update);
    }
    ok
}

/// The host runs f32 and f64 in IEEE 754 with subnormals, NaN propagation and
/// round-to-nearest; the M4F FPU must be enabled (cortex-m-rt does it at reset for
/// eabihf targets) and in that mode too (FPSCR after reset: FZ = 0, DN = 0, RMode = 0).
/// The recorded sequence does not produce subnormals (it also matches with FZ = 1), so
/// this check, not the comparison, is what guards the mode.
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
        hprintln!("ERROR the FPU is not enabled in IEEE mode: results cannot match the host");
        return false;
    }
    true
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

/// One counted update: the bracket of SysTick reads in a function of its own, so that
/// the compiler has nothing else to schedule into it.
#[inline(never)]
fn counted_update<T: Stored>(
    counter: &Counter,
    update: Update<T>,
    obs: &mut Observer<T>,
    sample: &Sample<T>,
) -> (Estimate<T>, u32) {
    counter.count(|| update(obs, sample))
}

/// Run one order over the whole sequence; false on the first estimate that differs.
fn check<T: Stored>(counter: &Counter, run: &Run<'_>, new: New<T>, update: Update<T>) -> bool {
    let name = run.name;
    let mut seq = samples::<T>(SAMPLES);
    let mut want = estimates::<T>(run.expected);
    let Some(first) = seq.next() else {
        hprintln!("ERROR {} no samples", name);
        return false;
    };
    let (made, new_insns) = counter.count(|| new(run.order, first));
    let mut obs = match made {
        Ok(o) => o,
        Err(_) => {
            hprintln!("ERROR {} the observer rejected its configuration or first sample", name);
            return false;
        }
    };
    hprintln!("NEW {} {} instructions (construction and validation, once)", name, new_insns);
    if !same(name, 0, &obs.estimate(), want.next()) {
        return false;
    }
    let mut stats = Stats { n: 0, total: 0, max: 0, min: u32::MAX };
    for (k, s) in (1u32..).zip(seq) {
        let (est, insns) = counted_update(counter, update, &mut obs, &s);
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
fn same<T: Stored>(name: &str, k: u32, est: &Estimate<T>, want: Option<[u64; WORDS]>) -> bool {
    let Some(want) = want else {
        hprintln!("MISMATCH {} sample {}: the host has no estimate for it", name, k);
        return false;
    };
    let got = estimate_words(est);
    if got == want {
        return true;
    }
    for (i, (g, w)) in got.iter().zip(want).enumerate() {
        if *g != w {
            hprintln!("MISMATCH {} sample {} {}: firmware 0x{:x} host 0x{:x}", name, k, field_name(i), g, w);
        }
    }
    false
}

/// End the QEMU run: exit status 0 if `ok`, 1 otherwise.
pub fn exit(ok: bool) -> ! {
    debug::exit(if ok { debug::EXIT_SUCCESS } else { debug::EXIT_FAILURE });
    #[allow(clippy::empty_loop)]
    loop {}
}

#[exception]
unsafe fn HardFault(frame: &ExceptionFrame) -> ! {
    hprintln!("ERROR hard fault at pc=0x{:08x}", frame.pc());
    exit(false)
}

#[panic_handler]
fn panic(info: &core::panic::PanicInfo) -> ! {
    hprintln!("ERROR panic: {}", info);
    exit(false)
}
