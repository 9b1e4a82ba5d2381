//! Shared helpers of the integration tests: cached scenario runs and the observer driver.
#![allow(dead_code)]

use std::sync::OnceLock;

use clutch_model::{Duties, Real, Scenario, SimSample};
use clutch_observer::{Config, Estimate, Observer, Sample};

/// The 150 s `clean` run, simulated once per test binary.
pub fn clean() -> &'static [SimSample] {
    static RUN: OnceLock<Vec<SimSample>> = OnceLock::new();
    RUN.get_or_init(|| Scenario::clean().simulate().unwrap().collect())
}

/// The 150 s `realistic` run, simulated once per test binary.
pub fn realistic() -> &'static [SimSample] {
    static RUN: OnceLock<Vec<SimSample>> = OnceLock::new();
    RUN.get_or_init(|| Scenario::realistic().simulate().unwrap().collect())
}

/// The 150 s `realistic` run with `seed`.
pub fn realistic_seed(seed: u64) -> Vec<SimSample> {
    if seed == 1 {
        return realistic().to_vec();
    }
    Scenario { seed, ..Scenario::realistic() }.simulate().unwrap().collect()
}

pub fn sample(s: &SimSample) -> Sample<f64> {
    Sample { position: s.y_meas, duties: s.duties }
}

pub fn sample32(s: &SimSample) -> Sample<f32> {
    sample_as(s)
}

/// The observer sample of `s` in any number type (rounded to nearest).
pub fn sample_as<T: Real>(s: &SimSample) -> Sample<T> {
    let c = T::from_f64;
    Sample { position: c(s.y_meas), duties: Duties { supp: c(s.duties.supp), ex: c(s.duties.ex) } }
}

/// Run an f64 observer over a recording; one estimate per sample, the first included.
pub fn run(samples: &[SimSample], cfg: Config<f64>) -> Vec<Estimate<f64>> {
    let mut obs = Observer::new(cfg, sample(&samples[0])).unwrap();
    let mut out = Vec::with_capacity(samples.len());
    out.push(obs.estimate());
    out.extend(samples[1..].iter().map(|s| obs.update(&sample(s))));
    out
}

/// Table V: max and mean |p_hat_A - p_A| over 140 s <= t <= 150 s, Pa.
pub fn table_v(est: &[Estimate<f64>], samples: &[SimSample]) -> (f64, f64) {
    let (mut max, mut sum, mut n) = (0.0f64, 0.0, 0u32);
    for (e, s) in est.iter().zip(samples) {
        if s.t >= 140.0 - 1e-9 {
            let d = (e.p_hat_a - s.truth.p_a).abs();
            max = max.max(d);
            sum += d;
            n += 1;
        }
    }
    (max, sum / f64::from(n))
}
