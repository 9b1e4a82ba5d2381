//! The whole 150 s closed-loop scenario (PWM plant, controller, sensor, full- and
//! reduced-order observers), without and with MCAP recording.

use std::hint::black_box;

use clutch_lab::experiment::{self, ObservedRun, Scoring};
use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_lab::recording::{Encoding, Recorder, RecorderOptions};
use clutch_model::Scenario;
use clutch_observer::{Config, Order};
use criterion::{criterion_group, criterion_main, Criterion};

fn specs() -> Vec<ObserverSpec> {
    [("full", Order::Full), ("reduced", Order::Reduced)]
        .into_iter()
        .map(|(n, order)| ObserverSpec::new(n, Config { order, ..Config::default() }))
        .collect()
}

fn benches(c: &mut Criterion) {
    let sc = Scenario::realistic();
    let specs = specs();
    let mut g = c.benchmark_group("scenario_150s");
    g.sample_size(10);
    g.bench_function("simulate_and_observe", |b| {
        b.iter(|| {
            let r = experiment::run(&sc, &specs, &Scoring::paper(sc.duration), |_, _| {}).expect("run");
            black_box(r)
        })
    });
    // Recording as files are recorded (protobuf, chunks written by the recorder's own thread),
    // in JSON (the encoding of earlier files), and all on the simulating thread (JSON on one
    // thread is how recordings were written before).
    for (name, encoding, background) in [
        ("simulate_observe_record", Encoding::Protobuf, true),
        ("simulate_observe_record_json", Encoding::Json, true),
        ("simulate_observe_record_one_thread", Encoding::Protobuf, false),
        ("simulate_observe_record_json_one_thread", Encoding::Json, false),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let md = metadata::simulation_metadata("realistic", &sc, &specs);
                let options = RecorderOptions { encoding, ..RecorderOptions::default() };
                let rec =
                    Recorder::new(std::io::Cursor::new(Vec::with_capacity(64 << 20)), &md, options).expect("recorder");
                let mut rec = if background { rec.in_background().expect("thread") } else { rec };
                let mut run = ObservedRun::start(&sc, &specs).expect("run");
                while let Some((s, _)) = run.next_sample() {
                    rec.write_simulated(&s, run.observers().named()).expect("write");
                }
                black_box(rec.finish_into_inner().expect("finish").0.into_inner().len())
            })
        });
    }
    g.finish();
}

criterion_group!(scenario, benches);
criterion_main!(scenario);
