//! The one result type of every call: a condition of the sample, or an error.

use core::ffi::c_char;

use clutch_observer::{ConfigError, DutyCheck, PositionCheck, Status};

/// What a call did. `CLUTCH_OK` (0): done. Positive (update and estimate only): done, and
/// the sample had this condition; the estimate is valid (the codes 0 to 8 are the status
/// labels of clutch-observer, `Status::LABELS`, in their order). Negative: an error;
/// nothing was written except where a function says otherwise.
///
/// `clutch_code_name` gives each code's name as a string.
#[repr(i32)]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum clutch_code_t {
    /// Done; the sample was used as it came.
    CLUTCH_OK = 0,
    /// A duty was outside [0, 1] and was clamped into it.
    CLUTCH_DUTY_CLAMPED = 1,
    /// A duty was NaN or infinite and counted as a closed valve.
    CLUTCH_DUTY_NON_FINITE = 2,
    /// The first usable position after a stale estimate: the position history restarts
    /// from it and adaptation is held for a while.
    CLUTCH_REANCHORED = 3,
    /// The position jumped implausibly far from the prediction and was not used (the
    /// interval was predicted open-loop).
    CLUTCH_REJECTED_JUMP = 4,
    /// The position was outside the stroke (with its margin) and was not used.
    CLUTCH_REJECTED_OUT_OF_RANGE = 5,
    /// The position was NaN or infinite and was not used.
    CLUTCH_REJECTED_NON_FINITE = 6,
    /// Too many positions in a row were not used: the estimate is open-loop.
    CLUTCH_STALE = 7,
    /// The update produced a non-finite state and was undone: the estimate is the
    /// previous one.
    CLUTCH_FAULT = 8,
    /// A pointer argument was NULL.
    CLUTCH_ERR_NULL = -1,
    /// A pointer argument was not aligned for its type (the `*_ALIGN` constants).
    CLUTCH_ERR_MISALIGNED = -2,
    /// The observer was not set up by a successful `clutch_observer_init` (zeroed memory,
    /// or its last init failed).
    CLUTCH_ERR_NOT_INITIALISED = -3,
    /// The state was not saved by this library version from an observer of the same
    /// configuration (or was never saved at all).
    CLUTCH_ERR_STATE_MISMATCH = -4,
    /// `base` or `order` of the configuration is none of its constants.
    CLUTCH_ERR_UNKNOWN_CHOICE = -5,
    /// The physical parameters of the base configuration are invalid.
    CLUTCH_ERR_PARAMS = -6,
    /// A gain is negative, zero where it must be positive, above its range or not finite.
    CLUTCH_ERR_GAIN = -7,
    /// `gamma` is not symmetric positive definite.
    CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE = -8,
    /// `l_y` or `l_v` is too large for the Euler sub-step `sample_period / substeps`.
    CLUTCH_ERR_EULER_UNSTABLE = -9,
    /// A setting (`substeps`, `sample_period`, `theta0`, `d0`, ...) is outside its range.
    CLUTCH_ERR_OUT_OF_RANGE = -10,
    /// `theta0` or `d0` lies outside the projection box of the base configuration.
    CLUTCH_ERR_INITIAL_OUTSIDE_BOX = -11,
    /// The first position is not finite or outside the stroke (with its margin).
    CLUTCH_ERR_FIRST_SAMPLE = -12,
    /// Another configuration error (a check added to clutch-observer after this code
    /// list).
    CLUTCH_ERR_CONFIG = -13,
}

use clutch_code_t::*;

/// The code of a configuration error: one per class of `ConfigError`.
pub(crate) fn config_error(e: &ConfigError) -> clutch_code_t {
    match e {
        ConfigError::Params(_) => CLUTCH_ERR_PARAMS,
        ConfigError::Gain { .. } => CLUTCH_ERR_GAIN,
        ConfigError::EulerUnstable { .. } => CLUTCH_ERR_EULER_UNSTABLE,
        ConfigError::GammaNotPositiveDefinite { .. } => CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE,
        ConfigError::OutOfRange { .. } => CLUTCH_ERR_OUT_OF_RANGE,
        ConfigError::InitialOutsideBox { .. } => CLUTCH_ERR_INITIAL_OUTSIDE_BOX,
        ConfigError::UnknownName { .. } => CLUTCH_ERR_UNKNOWN_CHOICE,
        ConfigError::FirstSample { .. } => CLUTCH_ERR_FIRST_SAMPLE,
        _ => CLUTCH_ERR_CONFIG,
    }
}

/// The code of an estimate's status: its most important condition, in the precedence of
/// `Status::label` (a unit test holds the two together).
#[inline]
pub(crate) fn status(s: &Status) -> clutch_code_t {
    if s.fault {
        return CLUTCH_FAULT;
    }
    if s.stale {
        return CLUTCH_STALE;
    }
    match (s.position, s.duties) {
        (PositionCheck::NonFinite, _) => CLUTCH_REJECTED_NON_FINITE,
        (PositionCheck::OutOfRange, _) => CLUTCH_REJECTED_OUT_OF_RANGE,
        (PositionCheck::Jump, _) => CLUTCH_REJECTED_JUMP,
        (PositionCheck::Reanchored, _) => CLUTCH_REANCHORED,
        (PositionCheck::Accepted, DutyCheck::NonFinite) => CLUTCH_DUTY_NON_FINITE,
        (PositionCheck::Accepted, DutyCheck::Clamped) => CLUTCH_DUTY_CLAMPED,
        (PositionCheck::Accepted, DutyCheck::Ok) => CLUTCH_OK,
    }
}

/// The name of a code as a NUL-terminated string that lives as long as the program:
/// `"ok"`, the status labels of clutch-observer for the positive codes
/// (`"rejected_non_finite"`, ...), the error's name without its prefix for the negative
/// ones (`"null"`, `"gain"`, ...), and `"unknown"` for any other number.
#[no_mangle]
pub extern "C" fn clutch_code_name(code: i32) -> *const c_char {
    let name = match code {
        0 => c"ok",
        1 => c"duty_clamped",
        2 => c"duty_non_finite",
        3 => c"reanchored",
        4 => c"rejected_jump",
        5 => c"rejected_out_of_range",
        6 => c"rejected_non_finite",
        7 => c"stale",
        8 => c"fault",
        -1 => c"null",
        -2 => c"misaligned",
        -3 => c"not_initialised",
        -4 => c"state_mismatch",
        -5 => c"unknown_choice",
        -6 => c"params",
        -7 => c"gain",
        -8 => c"gamma_not_positive_definite",
        -9 => c"euler_unstable",
        -10 => c"out_of_range",
        -11 => c"initial_outside_box",
        -12 => c"first_sample",
        -13 => c"config",
        _ => c"unknown",
    };
    name.as_ptr()
}

#[cfg(test)]
mod tests {
    use super::*;
    use core::ffi::CStr;
    use std::vec::Vec;

    fn name(code: i32) -> &'static str {
        // SAFETY: clutch_code_name returns a pointer to a static NUL-terminated literal.
        unsafe { CStr::from_ptr(clutch_code_name(code)) }.to_str().unwrap()
    }

    #[test]
    fn status_codes_are_the_labels_in_their_order() {
        let positions = [
            PositionCheck::Accepted,
            PositionCheck::NonFinite,
            PositionCheck::OutOfRange,
            PositionCheck::Jump,
            PositionCheck::Reanchored,
        ];
        let duties = [DutyCheck::Ok, DutyCheck::Clamped, DutyCheck::NonFinite];
        let mut seen = [false; Status::LABELS.len()];
        for position in positions {
            for d in duties {
                for (stale, fault) in [(false, false), (true, false), (false, true), (true, true)] {
                    let s = Status { position, duties: d, misses: 3, stale, fault };
                    let code = status(&s) as i32;
                    assert_eq!(Status::LABELS[code as usize], s.label(), "{s:?}");
                    assert_eq!(name(code), s.label());
                    seen[code as usize] = true;
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a status code is never produced: {seen:?}");
    }

    #[test]
    fn every_code_has_its_own_name() {
        let codes = (-13..=8).map(name).collect::<Vec<_>>();
        assert!(codes.iter().all(|n| *n != "unknown"));
        let mut unique = codes.clone();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), codes.len());
        assert_eq!(name(9), "unknown");
        assert_eq!(name(-14), "unknown");
        assert_eq!(name(i32::MIN), "unknown");
        assert_eq!(name(CLUTCH_ERR_CONFIG as i32), "config");
    }
}
