//! The whole 150 s closed-loop scenario (PWM plant, controller, sensor, full- and
//! reduced-order observers), without and with MCAP recording.

use std::hint::black_box;

use clutch_lab::experiment::{self, ObservedRun, Scoring, Threading};
use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_model::Scenario;
use clutch_observer::{Config, Order};
use clutch_recording::{Encoding, Recorder, RecorderOptions};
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
    // The plant on a thread of its own (the default), on the observers' thread, and as it
    // was before: on the observers' thread with the truth step of 50 us.
    let before = Scenario { truth_substeps: 20, ..sc.clone() };
    for (name, scenario, threading) in [
        ("simulate_and_observe", &sc, Threading::Background),
        ("simulate_and_observe_one_thread", &sc, Threading::Inline),
        ("simulate_and_observe_one_thread_truth_50us", &before, Threading::Inline),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let scoring = Scoring::paper(scenario.duration);
                let r = experiment::run_with(scenario, &specs, &scoring, threading, |_, _| {}).expect("run");
                black_box(r)
            })
        });
    }
    // Recording as `clutch simulate --record` and `reproduce` record (protobuf, chunks
    // compressed and written by the recorder's own thread, the plant on a third thread where
    // there are two cores), with the plant inline, in JSON (the encoding of earlier files),
    // and all on one thread (JSON on one thread is how recordings were written before).
    let recording = Threading::beside(1);
    for (name, encoding, background, threading) in [
        ("simulate_observe_record", Encoding::Protobuf, true, recording),
        ("simulate_observe_record_plant_inline", Encoding::Protobuf, true, Threading::Inline),
        ("simulate_observe_record_json", Encoding::Json, true, recording),
        ("simulate_observe_record_one_thread", Encoding::Protobuf, false, Threading::Inline),
        ("simulate_observe_record_json_one_thread", Encoding::Json, false, Threading::Inline),
    ] {
        g.bench_function(name, |b| {
            b.iter(|| {
                let md = metadata::simulation_metadata("realistic", &sc, &specs);
                let options = RecorderOptions { encoding, ..RecorderOptions::default() };
                let rec =
                    Recorder::new(std::io::Cursor::new(Vec::with_capacity(64 << 20)), &md, options).expect("recorder");
                let mut rec = if background { rec.in_background().expect("thread") } else { rec };
                let mut run = ObservedRun::start_with(&sc, &specs, threading).expect("run");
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
