//! Observer update per 1 ms sample, f64 and f32, full and reduced order, each configuration
//! at its own sub-steps (the paper's ten of 0.1 ms, the default's five of 0.2 ms; the
//! default at ten too, for a like-for-like comparison), for the paper's configuration
//! (`Config::paper()`: travel gating, Gamma schedule, projection), the project's default
//! (`Config::default()`: least-squares adaptation, pulsed valve timing, robust friction) and
//! the default of before it (`previous_default`: the gradient laws with a further adapted
//! Coulomb level, leakage and a dead zone), on the samples of a simulated realistic run:
//! the same run compares their costs (the default must stay within 1.5x the previous one).
//! `ukf_update` is the unscented Kalman filter peer on the same samples, on the default's
//! model and sub-steps (the default must cost at most a tenth of it). The per-sub-step cost
//! is the per-sample time over the count;
//! `substeps = 1` isolates one sub-step plus the per-sample work.
//! `observer_update_f64_compensated` is the same in `f64` with compensated (Kahan) sums, as
//! `f64` had them before `Real::COMPENSATED_SUMS`: the ratio to `observer_update_f64` in one
//! run is what dropping them saves.

use std::hint::black_box;

#[path = "../tests/common/kahan.rs"]
mod kahan;

use clutch_lab::ukf::{Ukf, UkfConfig};
use clutch_model::{Duties, Real, Scenario, SimSample};
use clutch_observer::{
    Adaptation, Config, Discretisation, ExtraAdaptation, Gating, Law, Leakage, Observer, Order, Sample, ValveTiming,
    DEFAULT_CONFIG_SUBSTEPS,
};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// The samples of a simulated 10 s realistic run in `T` (rounded to nearest for f32).
fn samples<T: Real>(run: &[SimSample]) -> Vec<Sample<T>> {
    let c = T::from_f64;
    run.iter()
        .map(|s| Sample { position: c(s.y_meas), duties: Duties { supp: c(s.duties.supp), ex: c(s.duties.ex) } })
        .collect()
}

/// The default observer of before the least-squares adaptation: the paper's gradient laws
/// with the robust friction, the Coulomb level adapted too (gain 3000 N/m in [150, 600] N),
/// leakage toward the nominal model at 0.1 1/s, a dead zone of 0.04 m/s, travel gating, no
/// Gamma schedule, mean-value valves and Table IV's mass injection.
fn previous_default() -> Config<f64> {
    let d = Config::default();
    Config {
        adaptation: Adaptation::Gradient,
        valve_timing: ValveTiming::MeanValue,
        gating: Gating::default(),
        gains: Config::paper().gains,
        extra_adaptation: ExtraAdaptation {
            coulomb: Some(Law { gain: 3000.0, min: 150.0, max: 600.0 }),
            conductances: None,
        },
        leakage: Leakage { theta: 0.1, d: 0.1, extra: 0.1 },
        dead_zone: 0.04,
        ..d
    }
}

fn bench_update<T: Real>(c: &mut Criterion, name: &str, samples: &[Sample<T>]) {
    let mut g = c.benchmark_group(format!("observer_update_{name}"));
    g.throughput(Throughput::Elements(1));
    let cases = [
        ("paper", Config::paper(), Order::Full, 10),
        ("paper", Config::paper(), Order::Reduced, 10),
        ("paper", Config::paper(), Order::Full, 1),
        ("default", Config::default(), Order::Full, DEFAULT_CONFIG_SUBSTEPS),
        ("default", Config::default(), Order::Reduced, DEFAULT_CONFIG_SUBSTEPS),
        ("default", Config::default(), Order::Full, 10),
        ("default", Config::default(), Order::Full, 1),
        ("previous_default", previous_default(), Order::Full, 10),
    ];
    for (which, base, order, substeps) in cases {
        let cfg: Config<T> =
            Config::<f64> { order, discretisation: Discretisation::Interval { substeps }, ..base }.cast();
        let id = BenchmarkId::new(format!("{which}_{order:?}"), format!("{substeps}_substeps"));
        g.bench_function(id, |b| {
            let mut obs = Observer::new(cfg, samples[0]).expect("config");
            let mut i = 1;
            b.iter(|| {
                // Cycle through the recording; restart at the end so the state stays plausible.
                if i == samples.len() {
                    obs = Observer::new(cfg, samples[0]).expect("config");
                    i = 1;
                }
                let e = obs.update(black_box(&samples[i]));
                i += 1;
                black_box(e)
            });
        });
    }
    g.finish();
}

/// The unscented Kalman filter peer per sample, on the same samples.
fn bench_ukf(c: &mut Criterion, samples: &[Sample<f64>]) {
    let mut g = c.benchmark_group("ukf_update");
    g.throughput(Throughput::Elements(1));
    g.bench_function("f64", |b| {
        let start = || Ukf::new(&Config::default(), UkfConfig::default(), samples[0]).expect("config");
        let mut ukf = start();
        let mut i = 1;
        b.iter(|| {
            if i == samples.len() {
                ukf = start();
                i = 1;
            }
            let e = ukf.update(black_box(&samples[i]));
            i += 1;
            black_box(e)
        });
    });
    g.finish();
}

fn benches(c: &mut Criterion) {
    let run: Vec<_> = Scenario { duration: 10.0, ..Scenario::realistic() }.simulate().expect("scenario").collect();
    bench_ukf(c, &samples(&run));
    bench_update::<f64>(c, "f64", &samples(&run));
    bench_update::<kahan::Kahan>(c, "f64_compensated", &samples(&run));
    bench_update::<f32>(c, "f32", &samples(&run));
}

criterion_group!(observer, benches);
criterion_main!(observer);
