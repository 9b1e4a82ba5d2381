//! Compensated (Kahan) accumulation of small Euler increments.
//!
//! In `f32` a slow state such as `theta_hat` receives increments around 1e-4 of its value
//! every 0.1 ms; plain rounding of 1.5 million such additions in a 150 s run drifts by far
//! more than the 1e-4 relative agreement with `f64` that the tests require. Each
//! accumulator carries the rounding error of its last addition into the next one.
//!
//! In `f64` ([`Real::COMPENSATED_SUMS`] false) the sums are plain: the same run drifts by
//! about 1e-10 relative at worst, and the compensation's two extra additions sit on the
//! longest dependency chain of a sub-step (the chamber mass). `tests/summation.rs`
//! compares the two over 150 s (at most 3e-7 Pa apart); `cargo bench --bench observer`
//! times both in one run (`observer_update_f64` against `observer_update_f64_compensated`:
//! 0.89-0.95 in a quiet run, within the noise in others).

use clutch_model::Real;

/// A sum with its running compensation.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Acc<T> {
    sum: T,
    /// Negative of the low-order part lost so far.
    c: T,
}

impl<T: Real> Acc<T> {
    /// An accumulator holding `v`.
    #[inline]
    pub fn new(v: T) -> Self {
        Self { sum: v, c: T::ZERO }
    }

    /// The current value.
    #[inline]
    pub fn get(&self) -> T {
        self.sum
    }

    /// Add `x` (Kahan's compensated step; a plain addition where the type needs none).
    #[inline]
    pub fn add(&mut self, x: T) {
        if !T::COMPENSATED_SUMS {
            self.sum += x;
            return;
        }
        let y = x - self.c;
        let t = self.sum + y;
        self.c = (t - self.sum) - y;
        self.sum = t;
    }

    /// Replace the value (projection, re-anchoring); the compensation restarts.
    #[inline]
    pub fn set(&mut self, v: T) {
        if !T::COMPENSATED_SUMS {
            // No compensation to keep or restart (it stays 0).
            self.sum = v;
            return;
        }
        if v != self.sum {
            self.sum = v;
            self.c = T::ZERO;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::Acc;
    use clutch_model::Real;

    /// `n` additions of `inc` to 4, plainly and through an accumulator.
    fn sums<T: Real>(inc: T, n: u32) -> (T, T) {
        let (mut plain, mut acc) = (T::from_f64(4.0), Acc::new(T::from_f64(4.0)));
        for _ in 0..n {
            plain += inc;
            acc.add(inc);
        }
        (plain, acc.get())
    }

    #[test]
    fn compensated_sum_beats_plain_f32() {
        let inc = 1.234_567e-4f32;
        let (plain, acc) = sums(inc, 1_000_000);
        let exact = 4.0 + 1e6 * f64::from(inc);
        let e_plain = (f64::from(plain) - exact).abs();
        let e_acc = (f64::from(acc) - exact).abs();
        assert!(e_acc < 1e-6 && e_plain > 100.0 * e_acc, "{e_plain} {e_acc}");
    }

    #[test]
    fn f64_sums_are_plain_and_close_enough() {
        let inc = 1.234_567e-4f64;
        let (plain, acc) = sums(inc, 1_500_000);
        // Plain in f64: the same bits as a plain sum, and within 1e-10 relative of exact
        // (measured 1.6e-11: a constant increment rounds the same way every time).
        assert_eq!(acc, plain);
        let exact = 4.0 + 1.5e6 * inc;
        assert!(((plain - exact) / exact).abs() < 1e-10, "{plain} {exact}");
        // A projection's set is a plain assignment too.
        let mut a = Acc::new(4.0f64);
        a.add(inc);
        a.set(5.0);
        a.add(inc);
        assert_eq!(a.get(), 5.0 + inc);
    }
}
