//! The observer's `f64` sums are plain additions (`Real::COMPENSATED_SUMS` is false for
//! `f64`): the Kahan steps sat on the longest dependency chain of a sub-step. This checks
//! that the choice costs no accuracy that matters: an `f64` observer with compensated sums
//! (a newtype of `f64` that asks for them) and the plain one agree within 1e-4 Pa in
//! p_hat_A and 1e-9 relative in theta_hat over the 150 s `realistic` run, for the paper's
//! configuration and the default. Measured: 3e-9 Pa (paper) and 3e-7 Pa (default).

mod common;
#[path = "common/kahan.rs"]
mod kahan;

use clutch_observer::{Config, Observer};
use common::{realistic, sample, sample_as};
use kahan::Kahan;

#[test]
fn plain_f64_sums_agree_with_compensated_ones() {
    let samples = realistic();
    for (name, base) in [("paper", Config::<f64>::paper()), ("default", Config::default())] {
        let ksample = sample_as::<Kahan>;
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
