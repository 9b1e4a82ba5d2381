//! The observer's `f64` sums are plain additions (`Real::COMPENSATED_SUMS` is false for
//! `f64`): the Kahan steps sat on the longest dependency chain of a sub-step. This checks
//! that the choice costs no accuracy that matters: an `f64` observer with compensated sums
//! (a newtype of `f64` that asks for them) and the plain one agree within 1e-4 Pa in
//! p_hat_A and 1e-9 relative in theta_hat over the 150 s `realistic` run, for the paper's
//! configuration and the default. Measured: 3e-9 Pa (paper) and 3e-7 Pa (default).

mod common;

use core::fmt;
use core::ops::{Add, AddAssign, Div, Mul, MulAssign, Neg, Sub, SubAssign};

use clutch_model::{Duties, Real};
use clutch_observer::{Config, Observer, Sample};
use common::realistic;

/// An `f64` whose sums in the observer are compensated, as they were before.
#[derive(Debug, Clone, Copy, Default, PartialEq, PartialOrd)]
struct Kahan(f64);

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

#[test]
fn plain_f64_sums_agree_with_compensated_ones() {
    let samples = realistic();
    for (name, base) in [("paper", Config::<f64>::paper()), ("default", Config::default())] {
        let sample = |s: &clutch_model::SimSample| Sample { position: s.y_meas, duties: s.duties };
        let ksample = |s: &clutch_model::SimSample| Sample {
            position: Kahan(s.y_meas),
            duties: Duties { supp: Kahan(s.duties.supp), ex: Kahan(s.duties.ex) },
        };
        let mut plain = Observer::new(base, sample(&samples[0])).unwrap();
        let mut kahan = Observer::new(base.cast::<Kahan>(), ksample(&samples[0])).unwrap();
        let (mut dp, mut dth) = (0.0f64, 0.0f64);
        for s in &samples[1..] {
            let (a, b) = (plain.update(&sample(s)), kahan.update(&ksample(s)));
            dp = dp.max((a.p_hat_a - b.p_hat_a.0).abs());
            for i in 0..2 {
                dth = dth.max(((a.theta_hat[i] - b.theta_hat[i].0) / a.theta_hat[i]).abs());
            }
            assert_eq!(a.adapting, b.adapting, "{name}: gating differs at t = {}", s.t);
        }
        println!("{name}: plain against compensated f64 sums: max |dp_hat_A| = {dp:.3e} Pa, max rel |dtheta_hat| = {dth:.2e}");
        assert!(dp < 1e-4 && dth < 1e-9, "{name}: {dp} Pa, {dth}");
        // The two are different computations: the test compares something.
        assert!(dp > 0.0, "{name}: identical results, the compensation is not exercised");
    }
}
