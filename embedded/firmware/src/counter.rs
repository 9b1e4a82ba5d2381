//! Instructions executed by a piece of code, counted with SysTick under QEMU's `-icount`.
//!
//! With `-icount shift=N` QEMU advances its virtual clock by exactly `2^N` ns per guest
//! instruction, and SysTick (core clock, 25 MHz on mps2-an386) counts that clock. So the
//! ticks between two reads are a fixed multiple of the instructions executed between them.
//! The multiple is not assumed: [`Counter::new`] measures it on a block of exactly
//! [`CAL_INSNS`] `nop`s and checks it on twice as many. Without `-icount` the ticks follow
//! host time and the check fails. On silicon the same code would count core clock cycles
//! scaled by what the `nop`s cost (a Cortex-M4 may take them in fewer cycles than there
//! are `nop`s), so numbers from hardware need a calibration of their own.

use core::sync::atomic::{compiler_fence, Ordering};

use cortex_m::peripheral::syst::SystClkSource;
use cortex_m::peripheral::SYST;

/// Instructions in the calibration block.
pub const CAL_INSNS: u32 = 1000;

/// SysTick is a 24-bit down-counter.
const MASK: u32 = 0x00ff_ffff;

/// A calibrated instruction counter.
#[derive(Debug)]
pub struct Counter {
    /// Ticks for [`CAL_INSNS`] instructions.
    per_cal: u32,
}

/// Why the counter cannot be trusted.
#[derive(Debug)]
#[allow(dead_code)] // the fields are read by `Debug`, in the error message
pub enum CalibrationError {
    /// Twice the instructions did not give twice the ticks: not run under `-icount`.
    NotLinear {
        /// Ticks for `CAL_INSNS` instructions.
        one: u32,
        /// Ticks for `2 CAL_INSNS` instructions.
        two: u32,
    },
    /// SysTick does not count (or counts slower than one tick per instruction).
    TooCoarse {
        /// Ticks for `CAL_INSNS` instructions.
        one: u32,
    },
}

/// Ticks spent in `f` (wrapping once at most: up to 2^24 ticks).
#[inline(always)]
fn ticks<R>(f: impl FnOnce() -> R) -> (R, u32) {
    compiler_fence(Ordering::SeqCst);
    let t0 = SYST::get_current();
    compiler_fence(Ordering::SeqCst);
    let r = f();
    compiler_fence(Ordering::SeqCst);
    let t1 = SYST::get_current();
    compiler_fence(Ordering::SeqCst);
    (r, t0.wrapping_sub(t1) & MASK)
}

/// Ticks of a call to `f`, always with the same machine code around the call, so that the
/// differences between the calibration functions are exactly their extra instructions.
#[inline(never)]
fn ticks_of(f: fn()) -> u32 {
    ticks(f).1
}

/// A call that executes nothing but its return.
#[inline(never)]
fn nops_0() {
    compiler_fence(Ordering::SeqCst);
}

/// A call that executes exactly [`CAL_INSNS`] more instructions than [`nops_0`].
#[inline(never)]
fn nops_1000() {
    // SAFETY: `nop`s only; no memory, stack or flags are touched.
    unsafe { core::arch::asm!(".rept 1000", "nop", ".endr", options(nomem, nostack, preserves_flags)) }
}

/// A call that executes exactly `2 CAL_INSNS` more instructions than [`nops_0`].
#[inline(never)]
fn nops_2000() {
    // SAFETY: as above.
    unsafe { core::arch::asm!(".rept 2000", "nop", ".endr", options(nomem, nostack, preserves_flags)) }
}

impl Counter {
    /// Start SysTick on the core clock (no interrupt) and calibrate.
    ///
    /// # Errors
    /// If the tick count is not proportional to the instruction count.
    pub fn new(mut syst: SYST) -> Result<Self, CalibrationError> {
        syst.disable_interrupt();
        syst.set_clock_source(SystClkSource::Core);
        syst.set_reload(MASK);
        syst.clear_current();
        syst.enable_counter();
        // Twice: the first pass through each read runs it in freshly translated code, where
        // QEMU re-translates the block at the I/O access and the count is off by about one
        // instruction (measured: 3198 instead of 3200 ticks per 1000 nops, then exact).
        let (mut t0, mut t1, mut t2) = (0, 0, 0);
        for _ in 0..2 {
            t0 = ticks_of(nops_0);
            t1 = ticks_of(nops_1000);
            t2 = ticks_of(nops_2000);
        }
        let one = t1.saturating_sub(t0);
        let two = t2.saturating_sub(t0);
        if one < CAL_INSNS {
            return Err(CalibrationError::TooCoarse { one });
        }
        // Each reading is exact to one tick, and a tick is less than one instruction.
        if two.abs_diff(2 * one) > 2 {
            return Err(CalibrationError::NotLinear { one, two });
        }
        Ok(Self { per_cal: one })
    }

    /// Ticks for [`CAL_INSNS`] instructions.
    pub fn ticks_per_cal(&self) -> u32 {
        self.per_cal
    }

    /// Run `f` and count the instructions between the two SysTick reads around it: the
    /// call, `f` and its return, and whatever the compiler schedules between the reads
    /// (a few register moves; call this from a small non-inlined function).
    #[inline(always)]
    pub fn count<R>(&self, f: impl FnOnce() -> R) -> (R, u32) {
        let (r, t) = ticks(f);
        let t = u64::from(t);
        let per = u64::from(self.per_cal);
        let insns = (t * u64::from(CAL_INSNS) + per / 2) / per;
        (r, u32::try_from(insns).unwrap_or(u32::MAX))
    }
}
