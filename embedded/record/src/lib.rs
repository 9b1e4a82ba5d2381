//! The two files the host generator writes and the firmware reads, in one place.
//!
//! - `samples.bin`: one record per 1 ms sample, sample 0 first (the one the observer
//!   starts from): `position`, `duties.supp`, `duties.ex`, each an `f32`, little-endian;
//!   [`SAMPLE_BYTES`] bytes per sample.
//! - `expected-full.bin`, `expected-reduced.bin`: the host `f32` estimates of that
//!   sequence, one record per sample (the initial estimate first): the bits of every field
//!   of [`Estimate`] as [`WORDS`] little-endian `u32`, in the order of [`FIELDS`].
//!
//! Bit patterns, not values, are compared: `0.0` and `-0.0`, or two NaNs, must not pass
//! for each other.
#![no_std]
#![deny(missing_docs)]
#![forbid(unsafe_code)]
#![deny(clippy::unwrap_used, clippy::expect_used, clippy::panic, clippy::indexing_slicing)]

use clutch_model::Duties;
use clutch_observer::{DutyCheck, Estimate, PositionCheck, Sample};

/// Bytes per sample in `samples.bin`.
pub const SAMPLE_BYTES: usize = 12;

/// Words per estimate in `expected-*.bin`.
pub const WORDS: usize = 11;

/// Bytes per estimate in `expected-*.bin`.
pub const ESTIMATE_BYTES: usize = 4 * WORDS;

/// Names of the words of an estimate record, for messages.
pub const FIELDS: [&str; WORDS] = [
    "y_hat",
    "v_hat",
    "z_hat",
    "m_hat_a",
    "m_hat_b",
    "p_hat_a",
    "p_hat_b",
    "theta_hat[0]",
    "theta_hat[1]",
    "d_hat",
    "status",
];

/// One sample as it is stored.
pub fn encode_sample(s: &Sample<f32>) -> [u8; SAMPLE_BYTES] {
    let mut out = [0; SAMPLE_BYTES];
    for (chunk, x) in out.chunks_exact_mut(4).zip([s.position, s.duties.supp, s.duties.ex]) {
        chunk.copy_from_slice(&x.to_le_bytes());
    }
    out
}

/// The samples of a `samples.bin` image (a trailing partial record is ignored).
pub fn samples(bytes: &[u8]) -> impl Iterator<Item = Sample<f32>> + '_ {
    bytes.chunks_exact(SAMPLE_BYTES).map(|r| {
        let mut w = r.chunks_exact(4).map(|b| f32::from_bits(word(b)));
        let mut next = || w.next().unwrap_or(f32::NAN);
        let position = next();
        let supp = next();
        let ex = next();
        Sample { position, duties: Duties { supp, ex } }
    })
}

/// The stored words of one estimate.
pub fn estimate_words(e: &Estimate<f32>) -> [u32; WORDS] {
    [
        e.y_hat.to_bits(),
        e.v_hat.to_bits(),
        e.z_hat.to_bits(),
        e.m_hat_a.to_bits(),
        e.m_hat_b.to_bits(),
        e.p_hat_a.to_bits(),
        e.p_hat_b.to_bits(),
        e.theta_hat[0].to_bits(),
        e.theta_hat[1].to_bits(),
        e.d_hat.to_bits(),
        status_word(e),
    ]
}

/// One estimate as it is stored.
pub fn encode_estimate(e: &Estimate<f32>) -> [u8; ESTIMATE_BYTES] {
    let mut out = [0; ESTIMATE_BYTES];
    for (chunk, w) in out.chunks_exact_mut(4).zip(estimate_words(e)) {
        chunk.copy_from_slice(&w.to_le_bytes());
    }
    out
}

/// The estimate records of an `expected-*.bin` image.
pub fn estimates(bytes: &[u8]) -> impl Iterator<Item = [u32; WORDS]> + '_ {
    bytes.chunks_exact(ESTIMATE_BYTES).map(|r| {
        let mut out = [0; WORDS];
        for (w, b) in out.iter_mut().zip(r.chunks_exact(4)) {
            *w = word(b);
        }
        out
    })
}

/// A little-endian word from a 4-byte chunk.
fn word(b: &[u8]) -> u32 {
    b.try_into().map_or(0, u32::from_le_bytes)
}

/// `adapting` (bit 0), the position check (bits 1-3), the duty check (bits 4-5), `stale`
/// (bit 6), `fault` (bit 7) and `misses` (bits 8-31, saturated) in one word.
pub fn status_word(e: &Estimate<f32>) -> u32 {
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
