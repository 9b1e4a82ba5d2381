//! Observer update per 1 ms sample (10 sub-steps of 0.1 ms), f64 and f32, full and reduced
//! order, for the paper's configuration (`Config::paper()`: travel gating, Gamma schedule,
//! projection) and the project's default (`Config::default()`: robust friction, further
//! adapted Coulomb level, leakage, a dead zone on the adaptation error), on the samples of
//! a simulated realistic run: the same run compares the cost of the two (the default must
//! stay within 1.5x the paper's). The per-sub-step cost is the per-sample time over 10;
//! `substeps = 1` isolates one sub-step plus the per-sample work.
//! `observer_update_f64_compensated` is the same in `f64` with compensated (Kahan) sums, as
//! `f64` had them before `Real::COMPENSATED_SUMS`: the ratio to `observer_update_f64` in one
//! run is what dropping them saves.

use std::hint::black_box;

#[path = "../tests/common/kahan.rs"]
mod kahan;

use clutch_model::{Duties, Real, Scenario, SimSample};
use clutch_observer::{Config, Discretisation, Observer, Order, Sample};
use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};

/// The samples of a simulated 10 s realistic run in `T` (rounded to nearest for f32).
fn samples<T: Real>(run: &[SimSample]) -> Vec<Sample<T>> {
    let c = T::from_f64;
    run.iter()
        .map(|s| Sample { position: c(s.y_meas), duties: Duties { supp: c(s.duties.supp), ex: c(s.duties.ex) } })
        .collect()
}

fn bench_update<T: Real>(c: &mut Criterion, name: &str, samples: &[Sample<T>]) {
    let mut g = c.benchmark_group(format!("observer_update_{name}"));
    g.throughput(Throughput::Elements(1));
    let cases = [
        ("paper", Config::paper(), Order::Full, 10),
        ("paper", Config::paper(), Order::Reduced, 10),
        ("paper", Config::paper(), Order::Full, 1),
        ("default", Config::default(), Order::Full, 10),
        ("default", Config::default(), Order::Reduced, 10),
        ("default", Config::default(), Order::Full, 1),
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

fn benches(c: &mut Criterion) {
    let run: Vec<_> = Scenario { duration: 10.0, ..Scenario::realistic() }.simulate().expect("scenario").collect();
    bench_update::<f64>(c, "f64", &samples(&run));
    bench_update::<kahan::Kahan>(c, "f64_compensated", &samples(&run));
    bench_update::<f32>(c, "f32", &samples(&run));
}

criterion_group!(observer, benches);
criterion_main!(observer);
