//! Save and restore: the observer's complete state in an opaque blob C allocates (to keep
//! in RAM for a rollback, or in non-volatile memory across a power cycle).

use core::mem::{align_of, size_of, MaybeUninit};

use clutch_observer::ObserverState;

use crate::code::clutch_code_t;
use crate::observer::{clutch_observer_f64_t, clutch_observer_t, magic, Opaque, CLUTCH_OBSERVER_ALIGN};
use crate::ptr::{self, Plain};

/// Bytes of a `clutch_state_t` (the `float` observer's state: 1264 bytes today, and room
/// to spare as in `CLUTCH_OBSERVER_SIZE`).
pub const CLUTCH_STATE_SIZE: usize = 1536;
/// Bytes of a `clutch_state_f64_t` (2192 today).
pub const CLUTCH_STATE_F64_SIZE: usize = 2560;
/// Alignment of both states, bytes.
pub const CLUTCH_STATE_ALIGN: usize = CLUTCH_OBSERVER_ALIGN;

/// The saved state of a `float` observer, opaque. It holds no pointers: its bytes can be
/// copied, stored and read back as they are, within one build of the library.
#[repr(C)]
#[derive(Debug)]
pub struct clutch_state_t {
    opaque: [u64; 192],
}

/// The saved state of a `double` observer, opaque.
#[repr(C)]
#[derive(Debug)]
pub struct clutch_state_f64_t {
    opaque: [u64; 320],
}

// SAFETY: arrays of integers.
unsafe impl Plain for clutch_state_t {}
// SAFETY: arrays of integers.
unsafe impl Plain for clutch_state_f64_t {}

/// What the bytes of a state are: its marker, the tag of the configuration it was saved
/// from, the state.
#[repr(C)]
struct Saved<T> {
    magic: u32,
    tag: u32,
    state: MaybeUninit<ObserverState<T>>,
}

/// A saved state of the observer `O`.
trait Blob: Plain + Sized {
    type Observer: Opaque;
    const MAGIC: u32;

    fn saved(&mut self) -> &mut Saved<<Self::Observer as Opaque>::T> {
        // SAFETY: the size and alignment checks below; `Saved` is two `u32`s and a
        // `MaybeUninit`.
        unsafe { &mut *(self as *mut Self).cast() }
    }

    fn saved_ref(&self) -> &Saved<<Self::Observer as Opaque>::T> {
        // SAFETY: as `saved`.
        unsafe { &*(self as *const Self).cast() }
    }
}

impl Blob for clutch_state_t {
    type Observer = clutch_observer_t;
    const MAGIC: u32 = magic("clutch_state_t", size_of::<ObserverState<f32>>());
}

impl Blob for clutch_state_f64_t {
    type Observer = clutch_observer_f64_t;
    const MAGIC: u32 = magic("clutch_state_f64_t", size_of::<ObserverState<f64>>());
}

const _: () = {
    assert!(size_of::<clutch_state_t>() == CLUTCH_STATE_SIZE);
    assert!(size_of::<clutch_state_f64_t>() == CLUTCH_STATE_F64_SIZE);
    assert!(align_of::<clutch_state_t>() == CLUTCH_STATE_ALIGN);
    assert!(align_of::<clutch_state_f64_t>() == CLUTCH_STATE_ALIGN);
    assert!(
        size_of::<Saved<f32>>() <= CLUTCH_STATE_SIZE,
        "the f32 observer state outgrew CLUTCH_STATE_SIZE: raise it (and the array length), regenerate the header"
    );
    assert!(
        size_of::<Saved<f64>>() <= CLUTCH_STATE_F64_SIZE,
        "the f64 observer state outgrew CLUTCH_STATE_F64_SIZE: raise it (and the array length), regenerate the header"
    );
    assert!(align_of::<Saved<f32>>() <= CLUTCH_STATE_ALIGN && align_of::<Saved<f64>>() <= CLUTCH_STATE_ALIGN);
};

fn save<B: Blob>(obs: *const B::Observer, out: *mut B) -> clutch_code_t {
    let (slot, out) = match (ptr::input(obs), ptr::inout(out)) {
        (Ok(o), Ok(b)) => (o.slot_ref(), b.saved()),
        (Err(e), _) | (_, Err(e)) => return e,
    };
    match slot.get::<B::Observer>() {
        Ok(o) => {
            out.state.write(o.state());
            out.tag = slot.tag;
            out.magic = B::MAGIC;
            clutch_code_t::CLUTCH_OK
        }
        Err(e) => e,
    }
}

fn restore<B: Blob>(obs: *mut B::Observer, saved: *const B) -> clutch_code_t {
    let (slot, saved) = match (ptr::inout(obs), ptr::input(saved)) {
        (Ok(o), Ok(b)) => (o.slot(), b.saved_ref()),
        (Err(e), _) | (_, Err(e)) => return e,
    };
    let tag = slot.tag;
    let o = match slot.get_mut::<B::Observer>() {
        Ok(o) => o,
        Err(e) => return e,
    };
    if saved.magic != B::MAGIC || saved.tag != tag {
        return clutch_code_t::CLUTCH_ERR_STATE_MISMATCH;
    }
    // SAFETY: the marker and the tag are written only after `save` wrote the state of an
    // observer of this build and this configuration (the blob's contract with C: its
    // bytes are those `save` left, or none that carry the marker).
    o.restore(unsafe { saved.state.assume_init_read() });
    clutch_code_t::CLUTCH_OK
}

/// Save the complete state of `observer` into `state` (the observer is not changed).
///
/// Returns `CLUTCH_OK`; `CLUTCH_ERR_NOT_INITIALISED` (nothing written),
/// `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` for a bad pointer.
///
/// # Safety
/// `observer` is NULL or a `clutch_observer_t` that only these calls have written;
/// `state` is NULL or points to `CLUTCH_STATE_SIZE` writable bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_save(
    observer: *const clutch_observer_t,
    state: *mut clutch_state_t,
) -> clutch_code_t {
    save(observer, state)
}

/// Continue `observer` from a state saved from it, or from another observer set up with
/// the same configuration (every field of `clutch_config_t` equal), by this build of the
/// library: the following updates give exactly the estimates they gave after the save.
///
/// Returns `CLUTCH_OK`; `CLUTCH_ERR_STATE_MISMATCH` (observer unchanged) for a state of
/// another configuration, another library build, or bytes never written by
/// `clutch_observer_save` (zeroed memory, say); `CLUTCH_ERR_NOT_INITIALISED`,
/// `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
///
/// # Safety
/// `observer` as for `clutch_observer_update`; `state` is NULL or points to
/// `CLUTCH_STATE_SIZE` readable bytes, which, if `clutch_observer_save` wrote them, have
/// not been changed since (a corrupted copy from non-volatile memory needs a checksum of
/// the caller's).
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_restore(
    observer: *mut clutch_observer_t,
    state: *const clutch_state_t,
) -> clutch_code_t {
    restore(observer, state)
}

/// `clutch_observer_save` in `double`.
///
/// # Safety
/// As `clutch_observer_save`, with `CLUTCH_STATE_F64_SIZE` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_save_f64(
    observer: *const clutch_observer_f64_t,
    state: *mut clutch_state_f64_t,
) -> clutch_code_t {
    save(observer, state)
}

/// `clutch_observer_restore` in `double`.
///
/// # Safety
/// As `clutch_observer_restore`, with `CLUTCH_STATE_F64_SIZE` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_observer_restore_f64(
    observer: *mut clutch_observer_f64_t,
    state: *const clutch_state_f64_t,
) -> clutch_code_t {
    restore(observer, state)
}
