//! Timing of the observer update against the time its sub-steps stand for.
//!
//! `cargo run --release --example budget` prints ns per 1 ms sample and per sub-step (the
//! paper's ten of 0.1 ms, the default's five of 0.2 ms) for f32 and f64, full and reduced
//! order, with the paper's configuration and the project's default, on samples of a
//! simulated realistic run. The criterion benches (`cargo bench --bench observer`) measure
//! the same with statistics.

use std::hint::black_box;
use std::time::Instant;

use clutch_model::{Duties, Real, Scenario};
use clutch_observer::{Config, Observer, Order, Sample};

fn measure<T: Real>(base: Config<f64>, order: Order, samples: &[Sample<T>], repeats: usize) -> f64
where
    Config<T>: Copy,
{
    let cfg: Config<T> = Config::<f64> { order, ..base }.cast();
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let mut obs = Observer::new(cfg, samples[0]).expect("valid configuration");
        let start = Instant::now();
        for s in &samples[1..] {
            black_box(obs.update(black_box(s)));
        }
        best = best.min(start.elapsed().as_secs_f64() / (samples.len() - 1) as f64);
    }
    best * 1e9
}

fn main() {
    let run: Vec<_> = Scenario { duration: 20.0, ..Scenario::realistic() }.simulate().expect("scenario").collect();
    let s64: Vec<Sample<f64>> = run.iter().map(|s| Sample { position: s.y_meas, duties: s.duties }).collect();
    let s32: Vec<Sample<f32>> = run
        .iter()
        .map(|s| Sample {
            position: s.y_meas as f32,
            duties: Duties { supp: s.duties.supp as f32, ex: s.duties.ex as f32 },
        })
        .collect();
    println!("observer update on {} samples of the realistic scenario (best of 5)", run.len() - 1);
    println!("{:<24} {:>12} {:>14} {:>22}", "", "ns/sample", "ns/sub-step", "of the sub-step's time");
    for (which, base) in [("paper", Config::paper()), ("default", Config::default())] {
        let n = f64::from(base.discretisation.substeps());
        let h_ns = base.sample_period * 1e9 / n;
        for order in [Order::Full, Order::Reduced] {
            for (name, ns) in [("f64", measure(base, order, &s64, 5)), ("f32", measure(base, order, &s32, 5))] {
                let per_step = ns / n;
                println!(
                    "{:<24} {:>12.1} {:>14.1} {:>21.3}%",
                    format!("{which} {order:?} {name}"),
                    ns,
                    per_step,
                    per_step / h_ns * 100.0
                );
            }
        }
    }
}
