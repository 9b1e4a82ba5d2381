//! Tracking per segment of the reference sequence, over seeds: mean +- sd of RMS, max
//! |error| and the 9 mm step's overshoot.
//!
//! ```text
//! cargo run --release -p clutch-model --example tracking -- [clean|realistic] [seeds] [jitter] [duration]
//! ```
//! e.g. `-- realistic 8 0.05 150` runs seeds 1..=8 with 5 % reference jitter for 150 s.

use clutch_model::{Phase, Scenario, Tracking, TrackingMetrics};

fn mean_sd(xs: &[f64]) -> (f64, f64) {
    let n = xs.len() as f64;
    let mean = xs.iter().sum::<f64>() / n;
    let var = if xs.len() > 1 { xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0) } else { 0.0 };
    (mean, var.sqrt())
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let name = args.get(1).map_or("clean", String::as_str);
    let seeds: u64 = args.get(2).and_then(|s| s.parse().ok()).unwrap_or(8);
    let jitter: f64 = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(0.0);
    let duration: f64 = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(150.0);
    let base = Scenario::by_name(name).expect("scenario: clean or realistic");
    let runs: Vec<TrackingMetrics> = std::thread::scope(|scope| {
        let handles: Vec<_> = (1..=seeds)
            .collect::<Vec<_>>()
            .chunks(seeds.div_ceil(2) as usize)
            .map(|chunk| {
                let chunk = chunk.to_vec();
                let base = base.clone();
                scope.spawn(move || {
                    chunk
                        .into_iter()
                        .map(|seed| {
                            let mut sc = Scenario { seed, duration, ..base.clone() };
                            sc.reference.jitter = jitter;
                            let mut tr = Tracking::for_scenario(&sc).expect("reference");
                            for s in sc.simulate().expect("scenario") {
                                tr.add_sample(&s);
                            }
                            tr.metrics()
                        })
                        .collect::<Vec<_>>()
                })
            })
            .collect();
        handles.into_iter().flat_map(|h| h.join().expect("thread")).collect()
    });
    println!("{name}, seeds 1..={seeds}, jitter {jitter}, {duration} s; mm, mean +- sd over seeds");
    println!("{:<10} {:>17} {:>17}", "segment", "rms", "max |e|");
    let row = |label: &str, f: &dyn Fn(&TrackingMetrics) -> (f64, f64)| {
        let (a, b): (Vec<f64>, Vec<f64>) = runs.iter().map(f).unzip();
        let ((ma, sa), (mb, sb)) = (mean_sd(&a), mean_sd(&b));
        println!("{label:<10} {:>8.4} +- {:<6.4} {:>8.4} +- {:<6.4}", ma * 1e3, sa * 1e3, mb * 1e3, sb * 1e3);
    };
    for p in Phase::ALL {
        row(p.label(), &|m| (m.segment(p).rms, m.segment(p).max_abs));
    }
    row("all", &|m| (m.all.rms, m.all.max_abs));
    let (a, b): (Vec<f64>, Vec<f64>) = runs.iter().map(|m| (m.step.max_overshoot, m.step.mean_overshoot)).unzip();
    let ((ma, sa), (mb, sb)) = (mean_sd(&a), mean_sd(&b));
    println!("step overshoot: max {:.4} +- {:.4}, mean {:.4} +- {:.4}", ma * 1e3, sa * 1e3, mb * 1e3, sb * 1e3);
}
