//! An `f64` that asks the observer for compensated (Kahan) sums, as `f64` had them before
//! `Real::COMPENSATED_SUMS`: shared by tests/summation.rs (accuracy) and benches/observer.rs
//! (cost), each including this file as a module.

use core::fmt;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use clutch_model::Real;

/// An `f64` whose sums in the observer are compensated, as they were before.
#[derive(Debug, Clone, Copy, Default, PartialEq, PartialOrd)]
pub struct Kahan(pub f64);

macro_rules! binary {
    ($tr:ident, $f:ident, $atr:ident, $af:ident, $op:tt) => {
        impl $tr for Kahan {
            type Output = Self;
            fn $f(self, o: Self) -> Self {
                Kahan(self.0 $op o.0)
            }
        }
        impl $atr for Kahan {
            fn $af(&mut self, o: Self) {
                self.0 = self.0 $op o.0;
            }
        }
    };
}
binary!(Add, add, AddAssign, add_assign, +);
binary!(Sub, sub, SubAssign, sub_assign, -);
binary!(Mul, mul, MulAssign, mul_assign, *);

impl Div for Kahan {
    type Output = Self;
    fn div(self, o: Self) -> Self {
        Kahan(self.0 / o.0)
    }
}

impl Neg for Kahan {
    type Output = Self;
    fn neg(self) -> Self {
        Kahan(-self.0)
    }
}

impl fmt::Display for Kahan {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        self.0.fmt(f)
    }
}

impl Real for Kahan {
    const ZERO: Self = Kahan(0.0);
    const ONE: Self = Kahan(1.0);
    const TWO: Self = Kahan(2.0);
    const HALF: Self = Kahan(0.5);
    const EPSILON: Self = Kahan(f64::EPSILON);
    const MAX: Self = Kahan(f64::MAX);
    const COMPENSATED_SUMS: bool = true;

    fn from_f64(x: f64) -> Self {
        Kahan(x)
    }
    fn to_f64(self) -> f64 {
        self.0
    }
    fn from_u32(x: u32) -> Self {
        Kahan(f64::from(x))
    }
    fn sqrt(self) -> Self {
        Kahan(Real::sqrt(self.0))
    }
    fn exp(self) -> Self {
        Kahan(Real::exp(self.0))
    }
    fn abs(self) -> Self {
        Kahan(Real::abs(self.0))
    }
    fn is_finite(self) -> bool {
        self.0.is_finite()
    }
    fn max(self, o: Self) -> Self {
        Kahan(Real::max(self.0, o.0))
    }
    fn min(self, o: Self) -> Self {
        Kahan(Real::min(self.0, o.0))
    }
    fn round_i32(self) -> i32 {
        self.0.round_i32()
    }
}
