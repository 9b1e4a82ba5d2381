//! One hour of measurements (3.6 M samples, a logger's file: measurements only) replayed
//! with one observer (`Config::default()`), streaming file to file: into protobuf (the
//! default) from a protobuf input, JSON to JSON (the format of earlier recordings), and
//! protobuf without the recorder's writer thread.

use std::hint::black_box;
use std::path::Path;

use clutch_lab::metadata;
use clutch_lab::observers::ObserverSpec;
use clutch_lab::replay::{replay_file_with, ReplayOptions};
use clutch_model::Scenario;
use clutch_observer::Config;
use clutch_recording::{Encoding, Measurement, Recorder, RecorderOptions};
use criterion::{criterion_group, criterion_main, Criterion};

fn write_hour(path: &Path, encoding: Encoding) {
    let sc = Scenario { duration: 3600.0, ..Scenario::realistic() };
    let options = RecorderOptions { encoding, ..RecorderOptions::default() };
    let mut rec =
        Recorder::create_with(path, &metadata::simulation_metadata("realistic", &sc, &[]), options).expect("recorder");
    for s in sc.simulate().expect("scenario") {
        rec.write_measurement(&Measurement::of(&s)).expect("write");
    }
    rec.finish().expect("finish");
}

fn benches(c: &mut Criterion) {
    let dir = std::env::temp_dir().join(format!("clutch-bench-replay-{}", std::process::id()));
    std::fs::create_dir_all(&dir).expect("dir");
    let specs = vec![ObserverSpec::new("default", Config::default())];
    let mut g = c.benchmark_group("replay_1h");
    g.sample_size(10);
    // As `clutch replay` writes files (chunks on the recorder's own thread), in both
    // encodings, and all on one thread (JSON on one thread is how replays wrote before).
    for (name, encoding, writer_thread) in [
        ("protobuf", Encoding::Protobuf, true),
        ("json", Encoding::Json, true),
        ("protobuf_one_thread", Encoding::Protobuf, false),
        ("json_one_thread", Encoding::Json, false),
    ] {
        let input = dir.join(format!("hour-{}.mcap", encoding.name()));
        if !input.exists() {
            write_hour(&input, encoding);
        }
        let output = dir.join(format!("hour-{name}-replay.mcap"));
        let options = ReplayOptions { encoding, writer_thread, ..ReplayOptions::default() };
        g.bench_function(name, |b| {
            b.iter(|| {
                let r = replay_file_with(&input, &output, &specs, options, |_| {}).expect("replay");
                black_box(r.samples)
            })
        });
        let (i, o) =
            (std::fs::metadata(&input).map_or(0, |m| m.len()), std::fs::metadata(&output).map_or(0, |m| m.len()));
        eprintln!("replay_1h/{name}: input {:.1} MB, output {:.1} MB", i as f64 / 1e6, o as f64 / 1e6);
    }
    g.finish();
    let _ = std::fs::remove_dir_all(&dir);
}

criterion_group!(replay, benches);
criterion_main!(replay);
