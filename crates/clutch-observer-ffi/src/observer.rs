//! The opaque observer C allocates, and the calls that create, update and read it.

use core::mem::{align_of, size_of, MaybeUninit};

use clutch_model::Duties;
use clutch_observer::{Observer, Sample};

use crate::code::{self, clutch_code_t};
use crate::config::{clutch_config, clutch_config_f64_t, clutch_config_t, Base};
use crate::estimate::{clutch_estimate, clutch_estimate_f64_t, clutch_estimate_t};
use crate::fnv::Fnv;
use crate::ptr::{self, Plain};

/// Bytes of a `clutch_observer_t` (the `float` observer). It holds the observer (1992
/// bytes on a 64-bit host, the least-squares adaptation's delay lines and filters among
/// them; crates/clutch-observer/README.md has the Cortex-M4F's) and some 300 bytes to
/// spare, so that options added to clutch-observer later do not change this interface; a
/// compile-time check fails if the observer outgrows it.
pub const CLUTCH_OBSERVER_SIZE: usize = 2304;
/// Bytes of a `clutch_observer_f64_t` (the `double` observer: 3592 today).
pub const CLUTCH_OBSERVER_F64_SIZE: usize = 4096;
/// Alignment of both observers, bytes (that of `uint64_t`, which they are made of).
pub const CLUTCH_OBSERVER_ALIGN: usize = 8;

/// The `float` observer, opaque: place it anywhere (static memory, the stack), set it up
/// with `clutch_observer_init`, and touch it only through the `clutch_observer_*` calls.
/// It holds no pointers: a copy of its bytes is a copy of the observer.
#[repr(C)]
#[derive(Debug)]
pub struct clutch_observer_t {
    opaque: [u64; 288],
}

/// The `double` observer, opaque: as `clutch_observer_t`, for the `*_f64` calls.
#[repr(C)]
#[derive(Debug)]
pub struct clutch_observer_f64_t {
    opaque: [u64; 512],
}

// SAFETY: arrays of integers.
unsafe impl Plain for clutch_observer_t {}
// SAFETY: arrays of integers.
unsafe impl Plain for clutch_observer_f64_t {}

/// What the bytes of an opaque observer are: a marker written last by a successful init
/// (`MAGIC`), the tag of its configuration, the observer.
#[repr(C)]
pub(crate) struct Slot<T> {
    pub(crate) magic: u32,
    pub(crate) tag: u32,
    pub(crate) observer: MaybeUninit<Observer<T>>,
}

/// An opaque observer of float type `T`.
pub(crate) trait Opaque: Plain + Sized {
    type T: Base;
    /// The marker of a set-up observer: differs by float type, library version and the
    /// observer's size, so that bytes of another build are not taken for an observer.
    const MAGIC: u32;

    fn slot(&mut self) -> &mut Slot<Self::T> {
        // SAFETY: the size and alignment checks below hold for both implementations,
        // `Slot` is `repr(C)` of two `u32`s (any bit pattern) and a `MaybeUninit`.
        unsafe { &mut *(self as *mut Self).cast::<Slot<Self::T>>() }
    }

    fn slot_ref(&self) -> &Slot<Self::T> {
        // SAFETY: as `slot`.
        unsafe { &*(self as *const Self).cast::<Slot<Self::T>>() }
    }
}

/// The marker of a type called `name` holding a `size`-byte value.
pub(crate) const fn magic(name: &str, size: usize) -> u32 {
    Fnv::new()
        .bytes(name.as_bytes())
        .bytes(env!("CARGO_PKG_VERSION").as_bytes())
        .bytes(&(size as u64).to_le_bytes())
        .finish()
}

impl Opaque for clutch_observer_t {
    type T = f32;
    const MAGIC: u32 = magic("clutch_observer_t", size_of::<Observer<f32>>());
}

impl Opaque for clutch_observer_f64_t {
    type T = f64;
    const MAGIC: u32 = magic("clutch_observer_f64_t", size_of::<Observer<f64>>());
}

// The C header's constants are the sizes of these types, and the observers fit in them.
const _: () = {
    assert!(size_of::<clutch_observer_t>() == CLUTCH_OBSERVER_SIZE);
    assert!(size_of::<clutch_observer_f64_t>() == CLUTCH_OBSERVER_F64_SIZE);
    assert!(align_of::<clutch_observer_t>() == CLUTCH_OBSERVER_ALIGN);
    assert!(align_of::<clutch_observer_f64_t>() == CLUTCH_OBSERVER_ALIGN);
    assert!(
        size_of::<Slot<f32>>() <= CLUTCH_OBSERVER_SIZE,
        "the f32 observer outgrew CLUTCH_OBSERVER_SIZE: raise it (and the array length), regenerate the header"
    );
    assert!(
        size_of::<Slot<f64>>() <= CLUTCH_OBSERVER_F64_SIZE,
        "the f64 observer outgrew CLUTCH_OBSERVER_F64_SIZE: raise it (and the array length), regenerate the header"
    );
    assert!(align_of::<Slot<f32>>() <= CLUTCH_OBSERVER_ALIGN && align_of::<Slot<f64>>() <= CLUTCH_OBSERVER_ALIGN);
};

impl<T> Slot<T> {
    /// The set-up observer.
    ///
    /// # Errors
    /// `CLUTCH_ERR_NOT_INITIALISED` unless a successful init marked the slot.
    #[inline]
    pub(crate) fn get<O: Opaque<T = T>>(&self) -> Result<&Observer<T>, clutch_code_t> {
        if self.magic != O::MAGIC {
            return Err(clutch_code_t::CLUTCH_ERR_NOT_INITIALISED);
        }
        // SAFETY: the marker is written only after init wrote the observer, and cleared
        // first by every init; the calls of this crate are the only writers of the
        // bytes (the type's contract with C).
        Ok(unsafe { self.observer.assume_init_ref() })
    }

    /// The set-up observer, to change.
    ///
    /// # Errors
    /// As [`get`](Self::get).
    #[inline]
    pub(crate) fn get_mut<O: Opaque<T = T>>(&mut self) -> Result<&mut Observer<T>, clutch_code_t> {
        if self.magic != O::MAGIC {
            return Err(clutch_code_t::CLUTCH_ERR_NOT_INITIALISED);
        }
        // SAFETY: as in `get`.
        Ok(unsafe { self.observer.assume_init_mut() })
    }
}

fn init<O: Opaque>(
    out: *mut O,
    config: *const clutch_config<O::T>,
    position: O::T,
    supp: O::T,
    ex: O::T,
) -> clutch_code_t {
    let slot = match ptr::inout(out) {
        Ok(o) => o.slot(),
        Err(e) => return e,
    };
    slot.magic = 0;
    let config = match ptr::input(config) {
        Ok(c) => c,
        Err(e) => return e,
    };
    let first = Sample { position, duties: Duties { supp, ex } };
    match config.validate().and_then(|v| Observer::from_valid(v, first).map_err(|e| code::config_error(&e))) {
        Ok(obs) => {
            slot.observer.write(obs);
            slot.tag = config.tag();
            slot.magic = O::MAGIC;
            clutch_code_t::CLUTCH_OK
        }
        Err(e) => e,
    }
}

#[inline(always)]
fn update<O: Opaque>(
    obs: *mut O,
    position: O::T,
    supp: O::T,
    ex: O::T,
    estimate: *mut clutch_estimate<O::T>,
) -> clutch_code_t {
    let (slot, out) = match (ptr::inout(obs), ptr::out(estimate)) {
        (Ok(o), Ok(e)) => (o.slot(), e),
        (Err(e), _) | (_, Err(e)) => return e,
    };
    let obs = match slot.get_mut::<O>() {
        Ok(o) => o,
        Err(e) => return e,
    };
    let est = obs.update(&Sample { position, duties: Duties { supp, ex } });
    out.write(clutch_estimate::from(&est));
    code::status(&est.status)
}

fn estimate<O: Opaque>(obs: *const O, estimate: *mut clutch_estimate<O::T>) -> clutch_code_t {
    let (slot, out) = match (ptr::input(obs), ptr::out(estimate)) {
        (Ok(o), Ok(e)) => (o.slot_ref(), e),
        (Err(e), _) | (_, Err(e)) => return e,
    };
    let est = match slot.get::<O>() {
        Ok(o) => o.estimate(),
        Err(e) => return e,
    };
    out.write(clutch_estimate::from(&est));
    code::status(&est.status)
}

/// Validate `config` and set up `observer` from the first sample: `y_hat` at the
/// measured position, `v_hat = z_hat = 0`, both chambers at ambient pressure,
/// `theta_hat = theta0`, `D_hat = d0`. Runs once, at start-up: it computes the model
/// (in double precision, also in the `float` observer).
///
/// `position`: the first measured piston position, m, within the stroke [0, 0.015] m
/// of the base (and its 1 mm margin). `duty_supply`, `duty_exhaust`: the PWM duties of
/// the supply and exhaust valves, [0, 1].
///
/// Returns `CLUTCH_OK`; or, leaving `observer` not set up (later calls on it return
/// `CLUTCH_ERR_NOT_INITIALISED`): a configuration error (see `clutch_config_check`),
/// `CLUTCH_ERR_FIRST_SAMPLE` for a position that is not finite or outside the stroke,
/// `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` for a bad pointer.
///
/// # Safety
/// `observer` is NULL or points to `CLUTCH_OBSERVER_SIZE` writable bytes; `config` is
/// NULL or points to a readable `clutch_config_t`.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_init(
    observer: *mut clutch_observer_t,
    config: *const clutch_config_t,
    position: f32,
    duty_supply: f32,
    duty_exhaust: f32,
) -> clutch_code_t {
    init(observer, config, position, duty_supply, duty_exhaust)
}

/// Consume one sample (every 1 ms by default) and write the estimate at its time into
/// `estimate`.
///
/// `position`: the measured piston position, m (the stroke is [0, 0.015] m). A position
/// that is NaN or infinite, outside the stroke by more than 1 mm, or more than 1 mm per
/// sample from the prediction is not used: the interval is predicted open-loop.
/// `duty_supply`, `duty_exhaust`: the PWM duties of the supply and exhaust valves applied
/// during the interval that ended at this sample, [0, 1]; outside values are clamped,
/// NaN or infinite ones count as a closed valve.
///
/// Returns `CLUTCH_OK` or a positive code saying what was wrong with the sample
/// (`CLUTCH_DUTY_CLAMPED`, `CLUTCH_DUTY_NON_FINITE`, `CLUTCH_REANCHORED`,
/// `CLUTCH_REJECTED_JUMP`, `CLUTCH_REJECTED_OUT_OF_RANGE`,
/// `CLUTCH_REJECTED_NON_FINITE`, `CLUTCH_STALE`, `CLUTCH_FAULT`); the estimate is written
/// and finite in every one of these cases. Negative, with nothing read or written:
/// `CLUTCH_ERR_NOT_INITIALISED`, `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
///
/// # Safety
/// `observer` is NULL or a `clutch_observer_t` that only these calls have written;
/// `estimate` is NULL or points to writable memory for a `clutch_estimate_t`.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_update(
    observer: *mut clutch_observer_t,
    position: f32,
    duty_supply: f32,
    duty_exhaust: f32,
    estimate: *mut clutch_estimate_t,
) -> clutch_code_t {
    update(observer, position, duty_supply, duty_exhaust, estimate)
}

/// Write the estimate after the last sample (after init: the initial one) into
/// `estimate`, without changing the observer.
///
/// Returns the code `clutch_observer_update` returned for it (`CLUTCH_OK` after init), or
/// `CLUTCH_ERR_NOT_INITIALISED`, `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
///
/// # Safety
/// As `clutch_observer_update`; `observer` is only read.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_estimate(
    observer: *const clutch_observer_t,
    estimate: *mut clutch_estimate_t,
) -> clutch_code_t {
    self::estimate(observer, estimate)
}

/// `clutch_observer_init` in `double`.
///
/// # Safety
/// As `clutch_observer_init`, with `CLUTCH_OBSERVER_F64_SIZE` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_init_f64(
    observer: *mut clutch_observer_f64_t,
    config: *const clutch_config_f64_t,
    position: f64,
    duty_supply: f64,
    duty_exhaust: f64,
) -> clutch_code_t {
    init(observer, config, position, duty_supply, duty_exhaust)
}

/// `clutch_observer_update` in `double`.
///
/// # Safety
/// As `clutch_observer_update`.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_update_f64(
    observer: *mut clutch_observer_f64_t,
    position: f64,
    duty_supply: f64,
    duty_exhaust: f64,
    estimate: *mut clutch_estimate_f64_t,
) -> clutch_code_t {
    update(observer, position, duty_supply, duty_exhaust, estimate)
}

/// `clutch_observer_estimate` in `double`.
///
/// # Safety
/// As `clutch_observer_estimate`.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_estimate_f64(
    observer: *const clutch_observer_f64_t,
    estimate: *mut clutch_estimate_f64_t,
) -> clutch_code_t {
    self::estimate(observer, estimate)
}
