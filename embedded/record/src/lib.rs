//! The files the host generator writes and the firmware reads, in one place.
//!
//! - `samples.bin`: one record per 1 ms sample, sample 0 first (the one the observer
//!   starts from): `position`, `duties.supp`, `duties.ex`, each an `f32`, little-endian;
//!   [`SAMPLE_BYTES`] bytes per sample. The `f64` observer runs the same samples widened
//!   (exactly) to `f64`.
//! - `expected-{full,reduced}.bin` (`f32`) and `expected-{full,reduced}-f64.bin`: the host
//!   estimates of that sequence, one record per sample (the initial estimate first): the
//!   [`WORDS`] words of [`estimate_words`] (named by [`field_name`]), each stored in the
//!   width of the float type (4 or 8 bytes, little-endian).
//!
//! Bit patterns, not values, are compared: `0.0` and `-0.0`, or two NaNs, must not pass
//! for each other.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use clutch_model::{Duties, Real};
use clutch_observer::{
    Config, DutyCheck, Estimate, Order, PositionCheck, Sample, ESTIMATE_FIELDS, ESTIMATE_FIELD_COUNT,
};

/// The observer configuration both sides run, in `order`: `Config::default()`, or with the
/// `paper` feature `Config::paper()` (one definition, so the host and the firmware cannot
/// disagree on it).
pub fn config<T: Real>(order: Order) -> Config<T>
where
    Config<T>: Default,
{
    let base = if cfg!(feature = "paper") { Config::paper() } else { Config::default() };
    Config { order, ..base }
}

/// Bytes per sample in `samples.bin`.
pub const SAMPLE_BYTES: usize = 12;

/// Words per estimate record: the scalar fields of the observer's field table, then the
/// status word.
pub const WORDS: usize = ESTIMATE_FIELD_COUNT + 1;

/// Name of word `i` of an estimate record, for messages.
pub fn field_name(i: usize) -> &'static str {
    ESTIMATE_FIELDS.get(i).map_or("status", |f| f.name)
}

/// The float types the observer runs in, as stored.
pub trait Stored: Real {
    /// Bytes per word in an estimate record.
    const BYTES: usize;
    /// Name for messages and file names.
    const NAME: &'static str;
    /// The bit pattern, zero-extended.
    fn bits(self) -> u64;
    /// A stored `f32` sample value in this type (exact).
    fn widen(x: f32) -> Self;
}

impl Stored for f32 {
    const BYTES: usize = 4;
    const NAME: &'static str = "f32";
    fn bits(self) -> u64 {
        u64::from(self.to_bits())
    }
    fn widen(x: f32) -> Self {
        x
    }
}

impl Stored for f64 {
    const BYTES: usize = 8;
    const NAME: &'static str = "f64";
    fn bits(self) -> u64 {
        self.to_bits()
    }
    fn widen(x: f32) -> Self {
        f64::from(x)
    }
}

/// Bytes per estimate record of type `T`.
pub const fn estimate_bytes<T: Stored>() -> usize {
    WORDS * T::BYTES
}

/// One sample as it is stored.
pub fn encode_sample(s: &Sample<f32>) -> [u8; SAMPLE_BYTES] {
    let mut out = [0; SAMPLE_BYTES];
    for (chunk, x) in out.chunks_exact_mut(4).zip([s.position, s.duties.supp, s.duties.ex]) {
        chunk.copy_from_slice(&x.to_le_bytes());
    }
    out
}

/// The samples of a `samples.bin` image in type `T` (a trailing partial record is
/// ignored).
pub fn samples<T: Stored>(bytes: &[u8]) -> impl Iterator<Item = Sample<T>> + '_ {
    bytes.chunks_exact(SAMPLE_BYTES).map(|r| {
        let mut w = r.chunks_exact(4).map(|b| T::widen(f32::from_bits(word(b) as u32)));
        let mut next = || w.next().unwrap_or(T::ZERO);
        let position = next();
        let supp = next();
        let ex = next();
        Sample { position, duties: Duties { supp, ex } }
    })
}

/// The words of one estimate: the bits of every scalar field in the order of the field
/// table, then [`status_word`].
pub fn estimate_words<T: Stored>(e: &Estimate<T>) -> [u64; WORDS] {
    let mut words = [u64::from(status_word(e)); WORDS];
    for (w, v) in words.iter_mut().zip(e.values()) {
        *w = v.bits();
    }
    words
}

/// One estimate as it is stored, byte by byte.
pub fn encode_estimate<T: Stored>(e: &Estimate<T>) -> impl Iterator<Item = u8> {
    estimate_words(e).into_iter().flat_map(|w| w.to_le_bytes().into_iter().take(T::BYTES))
}

/// The estimate records of an `expected-*.bin` image of type `T`.
pub fn estimates<T: Stored>(bytes: &[u8]) -> impl Iterator<Item = [u64; WORDS]> + '_ {
    bytes.chunks_exact(estimate_bytes::<T>()).map(|r| {
        let mut out = [0; WORDS];
        for (w, b) in out.iter_mut().zip(r.chunks_exact(T::BYTES)) {
            *w = word(b);
        }
        out
    })
}

/// A little-endian word of up to 8 bytes.
fn word(b: &[u8]) -> u64 {
    b.iter().rev().fold(0, |acc, &x| acc << 8 | u64::from(x))
}

/// `adapting` (bit 0), the position check (bits 1-3), the duty check (bits 4-5), `stale`
/// (bit 6), `fault` (bit 7) and `misses` (bits 8-31, saturated) in one word.
pub fn status_word<T>(e: &Estimate<T>) -> u32 {
    let s = &e.status;
    let position = match s.position {
        PositionCheck::Accepted => 0,
        PositionCheck::NonFinite => 1,
        PositionCheck::OutOfRange => 2,
        PositionCheck::Jump => 3,
        PositionCheck::Reanchored => 4,
    };
    let duties = match s.duties {
        DutyCheck::Ok => 0,
        DutyCheck::Clamped => 1,
        DutyCheck::NonFinite => 2,
    };
    u32::from(e.adapting)
        | position << 1
        | duties << 4
        | u32::from(s.stale) << 6
        | u32::from(s.fault) << 7
        | s.misses.min(0x00ff_ffff) << 8
}
