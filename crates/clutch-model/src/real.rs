//! The scalar type the physics is written in.
//!
//! The plant runs in `f64`; the observer runs in `f32` on the ECU and in `f64` on a desktop.
//! Every transcendental goes through `libm`, so an `f32` computation gives the same bits on
//! the host and on a Cortex-M4F, and the arithmetic never fuses a multiply and an add.

use core::fmt::{Debug, Display};
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

/// A floating-point scalar: `f32` or `f64`.
pub trait Real:
    Copy
    + Default
    + Debug
    + Display
    + PartialOrd
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + AddAssign
    + SubAssign
    + MulAssign
    + Send
    + Sync
    + 'static
{
    /// 0.
    const ZERO: Self;
    /// 1.
    const ONE: Self;
    /// 2.
    const TWO: Self;
    /// 1/2.
    const HALF: Self;
    /// Machine epsilon.
    const EPSILON: Self;
    /// Largest finite value.
    const MAX: Self;
    /// Whether long sums of small increments need compensated (Kahan) summation to keep
    /// their rounding error below what the observer's tests require: `f32` yes; `f64`
    /// no (1.5 million rounded additions in a 150 s run drift by about 1e-10 relative).
    const COMPENSATED_SUMS: bool;

    /// Nearest value of this type (rounds an `f64` to `f32`).
    fn from_f64(x: f64) -> Self;
    /// Widen to `f64` (exact).
    fn to_f64(self) -> f64;
    /// Nearest value of this type to an integer (a direct conversion: `f32` code never
    /// goes through `f64`, which is software-emulated on a single-precision FPU).
    fn from_u32(x: u32) -> Self;
    /// Square root (`libm`); NaN for negative input, so callers guard.
    fn sqrt(self) -> Self;
    /// Exponential (`libm`).
    fn exp(self) -> Self;
    /// Absolute value.
    fn abs(self) -> Self;
    /// True unless NaN or infinite.
    fn is_finite(self) -> bool;
    /// Larger of two values; if one is NaN, the other.
    fn max(self, other: Self) -> Self;
    /// Smaller of two values; if one is NaN, the other.
    fn min(self, other: Self) -> Self;
    /// Round half away from zero to an `i32`, saturating at the `i32` range; NaN gives 0.
    /// (One hardware conversion on an FPU target: no detour through `f64`.)
    fn round_i32(self) -> i32;

    /// Square.
    #[inline]
    fn sq(self) -> Self {
        self * self
    }

    /// `self`, or `bound` if `self` is below it or NaN, for a `bound` that is never NaN.
    /// Equal values give `bound` (so only the sign of a zero can differ from
    /// [`max`](Self::max)). Written so that it compiles to one max instruction where there is
    /// one (`maxsd`/`maxss` on x86-64); `max` also handles a NaN `other`, at two comparisons.
    #[inline]
    fn at_least(self, bound: Self) -> Self {
        if self > bound {
            self
        } else {
            bound
        }
    }

    /// `self`, or `bound` if `self` is above it or NaN, for a `bound` that is never NaN (see
    /// [`at_least`](Self::at_least)).
    #[inline]
    fn at_most(self, bound: Self) -> Self {
        if self < bound {
            self
        } else {
            bound
        }
    }

    /// `self` limited to `[lo, hi]` (bounds that are not NaN) without the assertion of
    /// `clamp`; NaN maps to `lo`.
    #[inline]
    fn limit(self, lo: Self, hi: Self) -> Self {
        self.at_least(lo).at_most(hi)
    }
}

macro_rules! impl_real {
    ($t:ty, $compensated:expr, $exact:expr, $sqrt:path, $exp:path, $fabs:path, $round:path) => {
        impl Real for $t {
            const ZERO: Self = 0.0;
            const ONE: Self = 1.0;
            const TWO: Self = 2.0;
            const HALF: Self = 0.5;
            const EPSILON: Self = <$t>::EPSILON;
            const MAX: Self = <$t>::MAX;
            const COMPENSATED_SUMS: bool = $compensated;

            #[inline]
            fn from_f64(x: f64) -> Self {
                x as $t
            }
            #[inline]
            fn from_u32(x: u32) -> Self {
                x as $t
            }
            #[inline]
            fn to_f64(self) -> f64 {
                f64::from(self)
            }
            #[inline]
            fn sqrt(self) -> Self {
                $sqrt(self)
            }
            #[inline]
            fn exp(self) -> Self {
                $exp(self)
            }
            #[inline]
            fn abs(self) -> Self {
                $fabs(self)
            }
            #[inline]
            fn is_finite(self) -> bool {
                <$t>::is_finite(self)
            }
            // Plain comparisons: `f32::max` is a library call (`fmaxf`) on a Cortex-M4F,
            // which has no max instruction. Same results except the sign of a zero.
            #[inline]
            fn max(self, other: Self) -> Self {
                if other > self || self != self {
                    other
                } else {
                    self
                }
            }
            #[inline]
            fn min(self, other: Self) -> Self {
                if other < self || self != self {
                    other
                } else {
                    self
                }
            }
            #[inline]
            fn round_i32(self) -> i32 {
                // Below 2^23 (f32; 2^30 for f64, inside the i32 range) the truncation and
                // the fraction left are exact, so rounding half away from zero is two
                // comparisons: the same result as `round(self) as i32` without the call.
                // Beyond, `round` does it (`as` saturates and maps NaN to 0).
                if self.abs() < $exact {
                    let t = self as i32;
                    let frac = self - t as $t;
                    if frac >= 0.5 {
                        t + 1
                    } else if frac <= -0.5 {
                        t - 1
                    } else {
                        t
                    }
                } else {
                    $round(self) as i32
                }
            }
        }
    };
}

/// `VSQRT.F32` of the FPU, inline: one instruction of 14 cycles on a Cortex-M4F where
/// `libm::sqrtf` is an integer routine of some 40 instructions, used up to three times per
/// observer sub-step. An inline `asm!` cannot name a single-precision register on a target
/// without double precision, so the value travels in an integer register and the
/// instruction works in `s15`, which the block saves and restores itself: the compiler
/// sees a block that changes one integer register (and the flags) and nothing else, and
/// keeps its floating-point registers live across it (a call of a separate function
/// would make it save the sixteen caller-saved ones).
#[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
#[allow(unsafe_code)]
#[inline(always)]
fn vsqrt_f32(x: f32) -> f32 {
    let mut bits = x.to_bits();
    // SAFETY: the block pushes s15, computes the square root of `bits` in it, moves the
    // result back into `bits` and pops s15: every register but `bits` (declared inout)
    // and the stack pointer (restored; the stack below it is used, so no `nostack`) ends
    // as it began, and it touches no memory the program can see (`nomem`). It sets the
    // FPSCR's cumulative exception flags as any square root does, so no `preserves_flags`
    // (saving and restoring the FPSCR instead measured more instructions); its result
    // depends on its input only (`pure`).
    unsafe {
        core::arch::asm!(
            "vpush {{s15}}",
            "vmov s15, {b}",
            "vsqrt.f32 s15, s15",
            "vmov {b}, s15",
            "vpop {{s15}}",
            b = inout(reg) bits,
            options(pure, nomem),
        );
    }
    f32::from_bits(bits)
}

/// Square root of an f32: `VSQRT.F32` on a hard-float Arm target, `libm::sqrtf`
/// elsewhere. Both are the correctly rounded IEEE 754 square root, so the results are the
/// same bits (the firmware check compares every estimate with the host's).
#[inline]
fn sqrt_f32(x: f32) -> f32 {
    #[cfg(all(target_arch = "arm", target_abi = "eabihf"))]
    {
        vsqrt_f32(x)
    }
    #[cfg(not(all(target_arch = "arm", target_abi = "eabihf")))]
    {
        libm::sqrtf(x)
    }
}

impl_real!(f32, true, 8_388_608.0, sqrt_f32, libm::expf, libm::fabsf, libm::roundf);
impl_real!(f64, false, 1_073_741_824.0, libm::sqrt, libm::exp, libm::fabs, libm::round);

#[cfg(test)]
mod tests {
    use super::Real;

    #[test]
    fn limit_maps_nan_to_lower_bound() {
        assert_eq!(f64::NAN.limit(0.0, 1.0), 0.0);
        assert_eq!(2.0f32.limit(0.0, 1.0), 1.0);
        assert_eq!((-2.0f64).limit(0.0, 1.0), 0.0);
    }

    /// `at_least` / `at_most` against `max` / `min` for bounds that are not NaN: the same
    /// value everywhere (the same bits except for the sign of an equal zero), the bound for a
    /// NaN.
    fn bounds_agree_with_max_and_min<T: Real + core::fmt::Debug>() {
        let c = T::from_f64;
        let values = [-2.0, -1.0, -0.5, -0.0, 0.0, 1e-30, 0.5, 1.0, 3.0, f64::INFINITY, f64::NEG_INFINITY];
        for &b in &[-1.0, 0.0, 0.5, 1.0] {
            for &v in &values {
                let (v, b) = (c(v), c(b));
                assert_eq!(v.at_least(b), Real::max(v, b), "{v:?} {b:?}");
                assert_eq!(v.at_most(b), Real::min(v, b), "{v:?} {b:?}");
            }
            assert_eq!(T::from_f64(f64::NAN).at_least(c(b)), c(b));
            assert_eq!(T::from_f64(f64::NAN).at_most(c(b)), c(b));
        }
        // Equal values give the bound: only a zero's sign can tell.
        assert!(c(-0.0).at_least(c(0.0)).to_f64().is_sign_positive());
        assert!(Real::max(c(-0.0), c(0.0)).to_f64().is_sign_negative());
    }

    #[test]
    fn at_least_and_at_most_are_max_and_min_for_bounds() {
        bounds_agree_with_max_and_min::<f64>();
        bounds_agree_with_max_and_min::<f32>();
    }

    #[test]
    fn libm_functions_agree_with_std() {
        for &x in &[0.0, 0.25, 1.0, 2.0, 1e5] {
            assert!((Real::sqrt(x) - f64::sqrt(x)).abs() <= 1e-15 * x.max(1.0));
            assert!((Real::exp(-x / 1e5) - f64::exp(-x / 1e5)).abs() <= 1e-15);
        }
    }

    #[test]
    fn round_i32_is_round_half_away_from_zero() {
        let mut rng = 0x9e37_79b9_7f4a_7c15u64;
        let mut next = || {
            rng ^= rng << 13;
            rng ^= rng >> 7;
            rng ^= rng << 17;
            rng
        };
        for _ in 0..200_000 {
            let bits = next();
            // Values of every magnitude, halves exactly, and positions in micrometres.
            let h = (bits % 20_000) as f64 / 2.0 - 5_000.0;
            for v in
                [f64::from_bits(bits), h, -h, (bits % 1_000_000) as f64 * 1e-3, f64::from(f32::from_bits(bits as u32))]
            {
                assert_eq!(v.round_i32(), libm::round(v) as i32, "{v:e}");
                let f = v as f32;
                assert_eq!(f.round_i32(), libm::roundf(f) as i32, "{f:e}");
            }
        }
        let edges = [0.5f32, -0.5, 1.5, 2.5, 0.499_999_97, -0.499_999_97, 8_388_607.5, 8_388_608.0, 3e9, -3e9];
        for v in edges.into_iter().chain([f32::NAN, f32::INFINITY, f32::NEG_INFINITY]) {
            assert_eq!(v.round_i32(), libm::roundf(v) as i32, "{v:e}");
            assert_eq!(f64::from(v).round_i32(), libm::round(f64::from(v)) as i32, "{v:e}");
        }
        for v in [1_073_741_823.5f64, 1_073_741_824.5, 2_147_483_647.4, 2_147_483_647.6, -2_147_483_648.6] {
            assert_eq!(v.round_i32(), libm::round(v) as i32, "{v:e}");
        }
    }
}
