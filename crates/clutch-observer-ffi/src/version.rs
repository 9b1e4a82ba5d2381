//! The library's version.

use core::ffi::c_char;

/// The library's version, `"MAJOR.MINOR.PATCH"`, as a NUL-terminated string that lives as
/// long as the program (the version of the clutch workspace it was built from).
#[no_mangle]
pub extern "C" fn clutch_version() -> *const c_char {
    const VERSION: &str = concat!(env!("CARGO_PKG_VERSION"), "\0");
    VERSION.as_ptr().cast()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_version_is_the_crates() {
        // SAFETY: a static NUL-terminated literal.
        let v = unsafe { core::ffi::CStr::from_ptr(clutch_version()) };
        assert_eq!(v.to_str().unwrap(), env!("CARGO_PKG_VERSION"));
    }
}
