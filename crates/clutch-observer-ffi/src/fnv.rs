//! FNV-1a, 32 bits: the tags that tie a saved state to its observer's configuration and
//! to this library's layout. Not a checksum against tampering: a guard against mix-ups.

/// A running FNV-1a hash.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Fnv(u32);

impl Fnv {
    pub(crate) const fn new() -> Self {
        Self(0x811c_9dc5)
    }

    pub(crate) const fn bytes(mut self, b: &[u8]) -> Self {
        let mut i = 0;
        while i < b.len() {
            // `i < b.len()`: in bounds (a `const fn` cannot use an iterator).
            #[allow(clippy::indexing_slicing)]
            let x = b[i];
            self.0 = (self.0 ^ x as u32).wrapping_mul(0x0100_0193);
            i += 1;
        }
        self
    }

    pub(crate) fn u64(&mut self, x: u64) {
        *self = self.bytes(&x.to_le_bytes());
    }

    pub(crate) const fn finish(self) -> u32 {
        self.0
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn known_vectors() {
        // The published FNV-1a 32-bit values of "" and "a".
        assert_eq!(Fnv::new().finish(), 0x811c_9dc5);
        assert_eq!(Fnv::new().bytes(b"a").finish(), 0xe40c_292c);
        assert_eq!(Fnv::new().bytes(b"foobar").finish(), 0xbf9c_f968);
    }
}
