//! MCAP write and read throughput: 20 s of a simulated run with measurements, truth and two
//! estimate channels (80 000 messages), in protobuf (the default) and in JSON.

use std::hint::black_box;
use std::io::Cursor;

use clutch_lab::experiment::ObservedRun;
use clutch_lab::observers::ObserverSpec;
use clutch_model::{Scenario, SimSample};
use clutch_observer::{Config, Estimate, Order};
use clutch_recording::{Encoding, MetadataMap, Reader, Recorder, RecorderOptions};
use criterion::{criterion_group, criterion_main, Criterion, Throughput};

fn benches(c: &mut Criterion) {
    let sc = Scenario { duration: 20.0, ..Scenario::realistic() };
    let specs: Vec<ObserverSpec> = [("full", Order::Full), ("reduced", Order::Reduced)]
        .into_iter()
        .map(|(n, order)| ObserverSpec::new(n, Config { order, ..Config::default() }))
        .collect();
    let mut rows: Vec<(SimSample, Vec<Estimate<f64>>)> = Vec::new();
    let mut run = ObservedRun::start(&sc, &specs).expect("run");
    while let Some((s, e)) = run.next_sample() {
        rows.push((s, e.to_vec()));
    }
    let write = |rows: &[(SimSample, Vec<Estimate<f64>>)], encoding: Encoding| {
        let options = RecorderOptions { encoding, ..RecorderOptions::default() };
        let mut rec = Recorder::new(Cursor::new(Vec::new()), &MetadataMap::new(), options).expect("rec");
        for (s, e) in rows {
            rec.write_simulated(s, specs.iter().map(|o| o.name.as_str()).zip(e)).expect("write");
        }
        rec.finish_into_inner().expect("finish").0.into_inner()
    };
    let messages = 4 * rows.len() as u64;
    let mut g = c.benchmark_group("mcap");
    g.sample_size(10);
    for (name, encoding) in [("protobuf", Encoding::Protobuf), ("json", Encoding::Json)] {
        let bytes = write(&rows, encoding);
        eprintln!("mcap/{name}: {:.1} bytes per message in the file", bytes.len() as f64 / messages as f64);
        g.throughput(Throughput::Elements(messages));
        g.bench_function(format!("write_messages_{name}"), |b| b.iter(|| black_box(write(&rows, encoding).len())));
        g.bench_function(format!("read_messages_{name}"), |b| {
            b.iter(|| {
                let n = Reader::new(&bytes[..]).expect("reader").filter(|i| i.is_ok()).count();
                assert_eq!(n as u64, messages);
                black_box(n)
            })
        });
    }
    g.finish();
}

criterion_group!(mcap, benches);
criterion_main!(mcap);
