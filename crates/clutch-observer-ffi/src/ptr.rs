//! The checks of every pointer that comes from C: NULL and misaligned pointers are errors,
//! never dereferenced.

use core::mem::MaybeUninit;

use crate::code::clutch_code_t;

/// `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` if `p` cannot point to a `T`.
#[inline]
fn check<T>(p: *const T) -> Result<(), clutch_code_t> {
    if p.is_null() {
        Err(clutch_code_t::CLUTCH_ERR_NULL)
    } else if !p.is_aligned() {
        Err(clutch_code_t::CLUTCH_ERR_MISALIGNED)
    } else {
        Ok(())
    }
}

/// Memory a function writes a `T` into (what was there before is never read).
///
/// # Errors
/// `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
#[inline]
pub(crate) fn out<'a, T>(p: *mut T) -> Result<&'a mut MaybeUninit<T>, clutch_code_t> {
    check(p)?;
    // SAFETY: non-NULL and aligned; the caller's contract (each function's `# Safety`)
    // is that it points to writable memory of `sizeof(T)` bytes that nothing else uses
    // during the call. `MaybeUninit` makes no claim about the bytes there.
    Ok(unsafe { &mut *p.cast::<MaybeUninit<T>>() })
}

/// A `T` a function reads; only for types that every bit pattern is a value of (plain
/// integers and floats: the C structs of this crate).
///
/// # Errors
/// `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
#[inline]
pub(crate) fn input<'a, T: Plain>(p: *const T) -> Result<&'a T, clutch_code_t> {
    check(p)?;
    // SAFETY: non-NULL and aligned; the caller's contract is that it points to a
    // readable `T`, and every bit pattern is a valid `T` (`Plain`).
    Ok(unsafe { &*p })
}

/// Memory a function reads and writes (the opaque observer), as bytes of unknown content.
///
/// # Errors
/// `CLUTCH_ERR_NULL`, `CLUTCH_ERR_MISALIGNED`.
#[inline]
pub(crate) fn inout<'a, T: Plain>(p: *mut T) -> Result<&'a mut T, clutch_code_t> {
    check(p)?;
    // SAFETY: as `input`, and writable with nothing else using it during the call.
    Ok(unsafe { &mut *p })
}

/// Types that every bit pattern is a value of: integers, floats and arrays of them.
///
/// # Safety
/// Implement it only for such types.
pub(crate) unsafe trait Plain {}
