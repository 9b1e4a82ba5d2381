//! The MCAP recording layer: round trip, damaged and truncated files, a killed recorder,
//! foreign files and the doctor.

use std::collections::BTreeMap;
use std::io::{BufRead, BufReader, Cursor, Seek, SeekFrom, Write};
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use clutch_model::Rng;
use clutch_recording::{
    doctor, read_columns, write_columns, Encoding, EstimateColumns, EstimateRecord, Item, Measurement, MetadataMap,
    MetadataStatus, Reader, Recorder, RecorderOptions, RecordingError, TruthColumns, TruthRecord, SIMULATION_EPOCH_NS,
};

/// Sample period of the synthetic runs: 1 ms, the rate of the paper's experiment.
const DT: f64 = 1e-3;

/// Synthetic but varied data: sines of several frequencies plus seeded noise, every channel
/// of a simulated run with two observers.
struct Synth {
    rng: Rng,
    k: u64,
}

impl Synth {
    fn new(seed: u64) -> Self {
        Self { rng: Rng::new(seed, 7), k: 0 }
    }

    /// The four records of the next sample time, in the order a simulation writes them.
    fn next_sample(&mut self) -> [Item; 4] {
        let t = self.k as f64 * DT;
        self.k += 1;
        let r = &mut self.rng;
        let s = |f: f64, phase: f64| (std::f64::consts::TAU * f * t + phase).sin();
        let y = 0.0075 + 0.006 * s(0.5, 0.0) + 1e-5 * r.normal();
        let measurement = Measurement {
            t,
            position: y + 2e-6 * r.normal(),
            u_supp: (0.5 + 0.5 * s(2.0, 0.3)).clamp(0.0, 1.0),
            u_ex: r.uniform(),
            // Pressure measured on roughly two samples in three.
            p_a_meas: (!r.next_u64().is_multiple_of(3)).then(|| 3e5 + 1e5 * s(0.5, 1.0) + 500.0 * r.normal()),
        };
        let truth = TruthRecord {
            t,
            y,
            v: 0.006 * std::f64::consts::PI * s(0.5, std::f64::consts::FRAC_PI_2),
            z: 1e-6 * s(3.0, 0.1),
            m_a: 2e-4 + 5e-5 * s(0.5, 1.0),
            m_b: 1e-4 + 1e-5 * r.normal(),
            p_a: 3e5 + 1e5 * s(0.5, 1.0),
            p_b: 1.013_25e5 + 10.0 * r.normal(),
        };
        let estimate = |r: &mut Rng, scale: f64, status: &str| EstimateRecord {
            y_hat: y + scale * 1e-5 * r.normal(),
            v_hat: truth.v + scale * 1e-3 * r.normal(),
            z_hat: truth.z * 0.9,
            m_hat_a: truth.m_a * (1.0 + scale * 0.01 * r.normal()),
            m_hat_b: truth.m_b,
            p_hat_a: truth.p_a + scale * 1000.0 * r.normal(),
            p_hat_b: truth.p_b + scale * 100.0 * r.normal(),
            theta_hat_1: 1500.0 + 10.0 * (-t).exp() * r.normal(),
            theta_hat_2: -3.2e5 * (1.0 - (-t).exp()),
            d_hat: 5.0 * s(0.1, 0.0),
            // Every other scalar: a number of its own.
            ..EstimateRecord::from_values(
                t,
                std::array::from_fn(|_| r.normal()),
                r.next_u64().is_multiple_of(2),
                status.to_owned(),
            )
        };
        let full = estimate(r, 1.0, "ok");
        let statuses = ["ok", "rejected_jump", "stale", "duty_clamped"];
        let status = statuses[(r.next_u64() % 4) as usize];
        let reduced = estimate(r, 2.0, status);
        [
            Item::Measurement(measurement),
            Item::Truth(truth),
            Item::Estimate { name: "full".to_owned(), record: full },
            Item::Estimate { name: "reduced".to_owned(), record: reduced },
        ]
    }
}

fn metadata() -> MetadataMap {
    let mut m = MetadataMap::new();
    let map =
        |pairs: &[(&str, &str)]| pairs.iter().map(|(k, v)| (k.to_string(), v.to_string())).collect::<BTreeMap<_, _>>();
    m.insert("params".into(), map(&[("p_s", "800000"), ("v_a0", "1.2e-5"), ("note", "ünïcode ok")]));
    m.insert("gains".into(), map(&[("l_y", "200"), ("l_v", "1e4"), ("gamma", "[1e-3, 2e-3]")]));
    m.insert("scenario".into(), map(&[("duration_s", "10"), ("seed", "42")]));
    m
}

fn write_item<W: Write + Seek>(rec: &mut Recorder<W>, item: &Item) -> Result<(), RecordingError> {
    match item {
        Item::Measurement(m) => rec.write_measurement(m),
        Item::Truth(r) => rec.write_truth(r),
        Item::Estimate { name, record } => rec.write_estimate(name, record),
    }
}

/// The bits of every number of an item, and its other fields.
fn bits(item: &Item) -> (Vec<u64>, Option<(&str, bool, &str)>) {
    match item {
        Item::Measurement(m) => {
            let p = m.p_a_meas.map_or(vec![0, 0], |p| vec![1, p.to_bits()]);
            ([m.t, m.position, m.u_supp, m.u_ex].iter().map(|x| x.to_bits()).chain(p).collect(), None)
        }
        Item::Truth(r) => {
            ([r.t, r.y, r.v, r.z, r.m_a, r.m_b, r.p_a, r.p_b].iter().map(|x| x.to_bits()).collect(), None)
        }
        Item::Estimate { name, record: e } => (
            [
                e.t,
                e.y_hat,
                e.v_hat,
                e.z_hat,
                e.m_hat_a,
                e.m_hat_b,
                e.p_hat_a,
                e.p_hat_b,
                e.theta_hat_1,
                e.theta_hat_2,
                e.d_hat,
            ]
            .iter()
            .map(|x| x.to_bits())
            .collect(),
            Some((name.as_str(), e.adapting, e.status.as_str())),
        ),
    }
}

/// Bit-exact comparison of two item lists (distinguishes 0.0 from -0.0, unlike `==`).
fn same(a: &[Item], b: &[Item]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(x, y)| bits(x) == bits(y))
}

/// An item as a file of `encoding` stores it: protobuf keeps the measurements and every `t`
/// as `double` and the other numbers as `float`.
fn stored(item: Item, encoding: Encoding) -> Item {
    if encoding == Encoding::Json {
        return item;
    }
    let f = |x: f64| f64::from(x as f32);
    match item {
        Item::Measurement(m) => Item::Measurement(m),
        Item::Truth(r) => Item::Truth(TruthRecord {
            t: r.t,
            y: f(r.y),
            v: f(r.v),
            z: f(r.z),
            m_a: f(r.m_a),
            m_b: f(r.m_b),
            p_a: f(r.p_a),
            p_b: f(r.p_b),
        }),
        Item::Estimate { name, record } => Item::Estimate {
            name,
            record: EstimateRecord::from_values(record.t, record.values().map(f), record.adapting, record.status),
        },
    }
}

/// A synthetic run of `samples` sample times, recorded in memory; the items as stored.
fn record(seed: u64, samples: u64, options: RecorderOptions) -> (Vec<u8>, Vec<Item>) {
    let mut synth = Synth::new(seed);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &metadata(), options).unwrap();
    let mut items = Vec::new();
    for _ in 0..samples {
        for item in synth.next_sample() {
            write_item(&mut rec, &item).unwrap();
            items.push(stored(item, options.encoding));
        }
    }
    let (cursor, summary) = rec.finish_into_inner().unwrap();
    assert_eq!(summary.messages, items.len() as u64);
    (cursor.into_inner(), items)
}

/// Reads everything a reader gives: the items before the first error, and the error.
fn read_all(bytes: &[u8]) -> (Vec<Item>, Option<RecordingError>, Option<MetadataMap>) {
    let mut reader = match Reader::new(bytes) {
        Ok(r) => r,
        Err(e) => return (Vec::new(), Some(e), None),
    };
    let mut items = Vec::new();
    let mut error = None;
    for item in reader.by_ref() {
        match item {
            Ok(i) => {
                assert!(error.is_none(), "an item after the error");
                items.push(i);
            }
            Err(e) => {
                assert!(error.is_none(), "two errors: {error:?} and {e}");
                error = Some(e);
            }
        }
    }
    (items, error, Some(reader.metadata().clone()))
}

fn temp_path(name: &str) -> PathBuf {
    let dir = std::env::temp_dir().join(format!("clutch-recording-tests-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    dir.join(name)
}

#[test]
fn round_trip_is_bit_exact() {
    // Hard cases for float formatting and parsing, then random bit patterns.
    let mut hard = vec![
        0.0,
        -0.0,
        5e-324,
        -2.225_073_858_507_201e-308,
        f64::MIN_POSITIVE,
        f64::MAX,
        f64::MIN,
        0.1 + 0.2,
        1.0 / 3.0,
        9_007_199_254_740_993.0,
        123_456_789.012_345_68,
        2.0_f64.powi(-1074) * 3.0,
        1e23,
        8.988_465_674_311_579e307,
    ];
    let mut rng = Rng::new(3, 0);
    while hard.len() < 4000 {
        let x = f64::from_bits(rng.next_u64());
        if x.is_finite() {
            hard.push(x);
        }
    }
    for encoding in [Encoding::Protobuf, Encoding::Json] {
        round_trip(&hard, encoding);
    }
}

/// Writes 1000 sample times of every channel with numbers from `hard`, reads them back and
/// checks them bit for bit against what the encoding stores, and checks the MCAP framing
/// with the mcap crate's own reader.
fn round_trip(hard: &[f64], encoding: Encoding) {
    let mut items = Vec::new();
    let mut xs = hard.iter().copied().cycle();
    let mut x = || xs.next().unwrap();
    for k in 0..1000u32 {
        let t = f64::from(k) * 1e-3 + 1e-9 * x().rem_euclid(1.0);
        items.push(Item::Measurement(Measurement {
            t,
            position: x(),
            u_supp: x(),
            u_ex: x(),
            p_a_meas: (k % 2 == 0).then(&mut x),
        }));
        items.push(Item::Truth(TruthRecord { t, y: x(), v: x(), z: x(), m_a: x(), m_b: x(), p_a: x(), p_b: x() }));
        for (name, status) in [("full", "ok"), ("reduced", "duty_clamped")] {
            // JSON carries any text; protobuf the labels of the status enum.
            let status = match encoding {
                Encoding::Json => format!("{status} \"quoted\" \\ {k}"),
                Encoding::Protobuf => clutch_observer::Status::LABELS[(k as usize) % 9].to_owned(),
            };
            items.push(Item::Estimate {
                name: name.to_owned(),
                record: EstimateRecord::from_values(t, std::array::from_fn(|_| x()), k % 3 == 0, status),
            });
        }
    }
    let options = RecorderOptions { encoding, ..RecorderOptions::default() };
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &metadata(), options).unwrap();
    for item in &items {
        write_item(&mut rec, item).unwrap();
    }
    let (cursor, _) = rec.finish_into_inner().unwrap();
    let bytes = cursor.into_inner();

    let (back, error, meta) = read_all(&bytes);
    assert!(error.is_none(), "{error:?}");
    let want: Vec<Item> = items.iter().cloned().map(|i| stored(i, encoding)).collect();
    assert!(same(&back, &want), "{encoding}: items differ after the round trip");
    let meta = meta.unwrap();
    let mut want = metadata();
    let ours = &meta["clutch"];
    assert_eq!(ours["crate_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(ours["epoch_ns"], SIMULATION_EPOCH_NS.to_string());
    want.insert("clutch".into(), ours.clone());
    assert_eq!(meta, want);

    // Log times and sequence numbers, read with the mcap crate's own reader (the file is
    // intact): log_time = epoch + round(t * 1e9), sequences 0, 1, 2, ... per channel.
    let mut next_seq: BTreeMap<String, u32> = BTreeMap::new();
    let mut n = 0;
    for (msg, item) in mcap::MessageStream::new(&bytes).unwrap().zip(&items) {
        let msg = msg.unwrap();
        let expected = SIMULATION_EPOCH_NS + (item.t() * 1e9).round() as u64;
        assert_eq!(msg.log_time, expected);
        assert_eq!(msg.publish_time, expected);
        let seq = next_seq.entry(msg.channel.topic.clone()).or_insert(0);
        assert_eq!(msg.sequence, *seq, "{}", msg.channel.topic);
        *seq += 1;
        let schema = msg.channel.schema.as_ref().unwrap();
        assert_eq!(
            (schema.encoding.as_str(), msg.channel.message_encoding.as_str()),
            (encoding.schema_encoding(), encoding.message_encoding())
        );
        n += 1;
    }
    assert_eq!(n, items.len());
    assert_eq!(next_seq.keys().collect::<Vec<_>>(), ["/estimate/full", "/estimate/reduced", "/measurements", "/truth"]);

    // Protobuf refuses a status that is not a label, naming it.
    if encoding == Encoding::Protobuf {
        let mut rec = Recorder::new(Cursor::new(Vec::new()), &metadata(), options).unwrap();
        let bad = EstimateRecord::from_values(0.0, [0.0; clutch_observer::ESTIMATE_FIELD_COUNT], false, "oops".into());
        let e = rec.write_estimate("full", &bad).unwrap_err();
        assert!(e.to_string().contains("\"oops\" is not one of ok, duty_clamped"), "{e}");
    }
}

#[test]
fn file_round_trip_into_columns() {
    let path = temp_path("columns.mcap");
    let mut synth = Synth::new(11);
    let mut rec = Recorder::create(&path, &metadata()).unwrap();
    let mut items = Vec::new();
    for _ in 0..2500 {
        for item in synth.next_sample() {
            write_item(&mut rec, &item).unwrap();
            items.push(stored(item, Encoding::default()));
        }
    }
    let summary = rec.finish().unwrap();
    assert_eq!(summary.messages, 10_000);
    assert_eq!(summary.topic_messages["/estimate/reduced"], 2500);
    // 2.5 s of data at one chunk per second of sample time.
    assert_eq!(summary.chunks, 3);

    let cols = read_columns(&path).unwrap();
    assert_eq!(cols.measurements.t.len(), 2500);
    assert_eq!(cols.truth.p_b.len(), 2500);
    assert_eq!(cols.estimates.keys().collect::<Vec<_>>(), ["full", "reduced"]);
    let mut k = [0usize; 4];
    for item in &items {
        match item {
            Item::Measurement(m) => {
                let c = &cols.measurements;
                let i = k[0];
                assert_eq!(
                    [c.t[i], c.position[i], c.u_supp[i], c.u_ex[i]].map(f64::to_bits),
                    [m.t, m.position, m.u_supp, m.u_ex].map(f64::to_bits)
                );
                assert_eq!(c.p_a_meas[i].to_bits(), m.p_a_meas.unwrap_or(f64::NAN).to_bits());
                k[0] += 1;
            }
            Item::Truth(r) => {
                assert_eq!(cols.truth.p_a[k[1]].to_bits(), r.p_a.to_bits());
                k[1] += 1;
            }
            Item::Estimate { name, record } => {
                let (c, i) = if name == "full" {
                    (&cols.estimates["full"], &mut k[2])
                } else {
                    (&cols.estimates["reduced"], &mut k[3])
                };
                assert_eq!(c.theta_hat_2[*i].to_bits(), record.theta_hat_2.to_bits());
                assert_eq!(c.status[*i], record.status);
                assert_eq!(c.adapting[*i], record.adapting);
                *i += 1;
            }
        }
    }
    assert!(cols.measurements.p_a_meas.iter().any(|p| p.is_nan()));
    assert_eq!(cols.metadata["scenario"]["seed"], "42");
    let report = doctor(&path);
    assert!(report.is_healthy(), "{report}");
    assert_eq!(report.chunks, 3);
    assert_eq!(report.channels.iter().map(|c| c.messages).sum::<u64>(), 10_000);
    assert!(report.channels.iter().all(|c| c.summary_messages == Some(c.messages)));
    assert!(report.to_string().contains("OK: every check passed"), "{report}");
    std::fs::remove_file(&path).unwrap();
}

/// `write_columns` of the columns read back writes the file the recorder wrote, byte for
/// byte (the estimate channels in the order given); another order gives other bytes and the
/// same columns; a column of another length is refused before a file is opened.
#[test]
fn written_columns_are_the_file_a_recorder_writes() {
    let original = temp_path("columns-original.mcap");
    let mut synth = Synth::new(12);
    let mut rec = Recorder::create(&original, &metadata()).unwrap();
    for _ in 0..1500 {
        for item in synth.next_sample() {
            write_item(&mut rec, &item).unwrap();
        }
    }
    rec.finish().unwrap();
    let cols = read_columns(&original).unwrap();
    let write = |path: &PathBuf, names: &[&str], truth: &TruthColumns| {
        let estimates: Vec<(String, EstimateColumns)> =
            names.iter().map(|n| ((*n).to_owned(), cols.estimates[*n].clone())).collect();
        let options = RecorderOptions::default();
        write_columns(path, &cols.metadata, &cols.measurements, Some(truth), &estimates, options)
    };
    let copy = temp_path("columns-copy.mcap");
    let summary = write(&copy, &["full", "reduced"], &cols.truth).unwrap();
    assert_eq!((summary.messages, summary.chunks), (6000, 2));
    assert!(std::fs::read(&copy).unwrap() == std::fs::read(&original).unwrap());
    let swapped = temp_path("columns-swapped.mcap");
    write(&swapped, &["reduced", "full"], &cols.truth).unwrap();
    assert!(std::fs::read(&swapped).unwrap() != std::fs::read(&original).unwrap());
    // Compared as text: the unmeasured pressures are NaN, which equals nothing.
    assert_eq!(format!("{:?}", read_columns(&swapped).unwrap()), format!("{cols:?}"));
    let short = TruthColumns { p_a: cols.truth.p_a[..10].to_vec(), ..cols.truth.clone() };
    let refused = temp_path("columns-refused.mcap");
    let e = write(&refused, &["full"], &short).unwrap_err();
    assert!(matches!(e, RecordingError::ColumnLength { len: 10, expected: 1500, .. }), "{e}");
    assert!(e.to_string().contains("truth.p_a"), "{e}");
    assert!(!refused.exists());
    for path in [original, copy, swapped] {
        std::fs::remove_file(path).unwrap();
    }
}

#[test]
fn chunks_span_one_second_of_samples() {
    let (bytes, items) = record(5, 10_000, RecorderOptions::default());
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let chunks = &summary.chunk_indexes;
    // 10 s of samples at 1 ms: ten chunks, each spanning less than one second.
    assert_eq!(chunks.len(), 10);
    for c in chunks {
        assert!(c.message_end_time - c.message_start_time < 1_000_000_000);
        assert_eq!(c.compression, "zstd");
    }
    let stats = summary.stats.unwrap();
    assert_eq!(stats.message_count, items.len() as u64);
    assert_eq!(stats.metadata_count, 4);
    // A byte bound closes chunks early for high-rate data.
    let small = RecorderOptions { chunk_bytes: 64 << 10, ..RecorderOptions::default() };
    let (bytes, _) = record(5, 2000, small);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    assert!(summary.chunk_indexes.len() > 10);
    // The bound counts message records; the first chunk also holds the schema and channel
    // records (under 8 KiB).
    for (i, c) in summary.chunk_indexes.iter().enumerate() {
        let bound = if i == 0 { 72 << 10 } else { 64 << 10 };
        assert!(c.uncompressed_size <= bound, "chunk {i}: {} bytes", c.uncompressed_size);
    }
}

/// Message counts of each chunk, in file order, from the intact file's indexes.
fn chunk_extents(bytes: &[u8]) -> Vec<(u64, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    let mut out: Vec<(u64, usize)> = summary
        .chunk_indexes
        .iter()
        .map(|ci| {
            let n = summary.read_message_indexes(bytes, ci).unwrap().values().map(Vec::len).sum();
            (ci.chunk_start_offset + ci.chunk_length, n)
        })
        .collect();
    out.sort_unstable();
    out
}

#[test]
fn truncation_at_every_percent_returns_the_complete_chunks() {
    let (bytes, items) = record(42, 10_000, RecorderOptions::default());
    let extents = chunk_extents(&bytes);
    assert_eq!(extents.iter().map(|e| e.1).sum::<usize>(), items.len());
    for percent in 0..=100u64 {
        let cut = (bytes.len() as u64 * percent / 100) as usize;
        let (got, error, _) = read_all(&bytes[..cut]);
        assert!(same(&got, &items[..got.len()]), "{percent} %: not a prefix of what was written");
        if percent == 100 {
            assert!(error.is_none(), "{error:?}");
            assert_eq!(got.len(), items.len());
            continue;
        }
        let complete: Vec<_> = extents.iter().filter(|(end, _)| *end <= cut as u64).collect();
        let expected: usize = complete.iter().map(|e| e.1).sum();
        assert_eq!(got.len(), expected, "{percent} %: messages of complete chunks");
        match error {
            Some(RecordingError::NotMcap { .. }) => assert_eq!(percent, 0),
            Some(e @ RecordingError::Truncated { offset, file_len, .. }) => {
                assert_eq!(file_len, cut as u64);
                assert!(offset <= file_len);
                let last_end = complete.last().map_or(0, |e| e.0);
                assert!(offset >= last_end, "{percent} %: damage at {offset} before the end of a good chunk");
                let msg = e.to_string();
                assert!(msg.contains(&format!("byte {offset}")) && msg.contains("truncated"), "{msg}");
            }
            other => panic!("{percent} %: expected a truncation error, got {other:?}"),
        }
    }
}

#[test]
fn bit_flips_are_reported_and_never_change_what_is_returned() {
    // 2 s of data in chunks of a quarter second: every kind of record is hit often.
    let options = RecorderOptions { chunk_duration_ns: 250_000_000, ..RecorderOptions::default() };
    let (bytes, items) = record(9, 2000, options);
    let original_meta = read_all(&bytes).2.unwrap();
    const FLIPS: u64 = 2400;
    let len = bytes.len() as u64;
    let mut rng = Rng::new(2024, 1);
    let positions: Vec<(u64, u8)> = (0..FLIPS)
        .map(|i| {
            let r = rng.next_u64();
            // One in ten in the first 2 KiB (magic, header, metadata, first chunk header), one in
            // ten in the last 4 KiB (summary, footer, end magic), the rest anywhere.
            let pos = match i % 10 {
                0 => r % 2048,
                1 => len - 1 - r % 4096,
                _ => r % len,
            };
            (pos, (rng.next_u64() % 8) as u8)
        })
        .collect();
    let check = |chunk: &[(u64, u8)]| {
        let mut damaged = bytes.clone();
        let mut lost = 0usize;
        for &(pos, bit) in chunk {
            damaged.copy_from_slice(&bytes);
            damaged[pos as usize] ^= 1 << bit;
            let (got, error, meta) = read_all(&damaged);
            assert!(same(&got, &items[..got.len()]), "flip of bit {bit} at byte {pos} changed a message");
            // Every byte of an MCAP file is covered by a CRC or checked as structure: a flip
            // is always noticed, and data is never lost silently.
            let Some(error) = error else { panic!("flip of bit {bit} at byte {pos} went unnoticed") };
            assert!(!error.to_string().is_empty());
            if meta.is_some_and(|m| m != original_meta) || got.len() < items.len() {
                lost += 1;
            }
        }
        lost
    };
    let (a, b) = positions.split_at(positions.len() / 2);
    let lost = std::thread::scope(|s| {
        let h = s.spawn(|| check(a));
        check(b) + h.join().unwrap()
    });
    // Most flips land in chunk data and end the stream there.
    assert!(lost > FLIPS as usize / 2, "only {lost} flips lost data");
}

/// Environment variable that turns `killed_recorder_child` into the recorder process.
const CHILD_ENV: &str = "CLUTCH_RECORDING_TEST_CHILD_OUT";
const CHILD_SEED: u64 = 77;

/// Not a test on its own: run by `killed_recorder_leaves_all_but_the_last_chunk` as a child
/// process that records a long run until it is killed. Ignored in normal runs, so it does
/// not count as a passing test; the parent runs it with `--include-ignored`.
#[test]
#[ignore = "child process of killed_recorder_leaves_all_but_the_last_chunk"]
fn killed_recorder_child() {
    let Ok(path) = std::env::var(CHILD_ENV) else {
        return;
    };
    let mut rec = Recorder::create(&path, &metadata()).unwrap();
    let mut synth = Synth::new(CHILD_SEED);
    let mut flushed = 0;
    // Ten minutes of samples; slowed down so that the parent kills it mid-run.
    for _ in 0..600_000 {
        for item in synth.next_sample() {
            write_item(&mut rec, &item).unwrap();
        }
        if rec.messages_flushed() != flushed {
            flushed = rec.messages_flushed();
            println!("CHILD-FLUSHED {flushed}");
            std::thread::sleep(Duration::from_millis(20));
        }
    }
    println!("CHILD-FINISHED");
    rec.finish().unwrap();
}

#[test]
fn killed_recorder_leaves_all_but_the_last_chunk() {
    // In a folder of its own, over an older recording of the same name: the kill must leave
    // that file as it was, plus the recorder's temporary file.
    let dir = temp_path("killed");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("killed.mcap");
    let (older, _) = record(1, 100, RecorderOptions::default());
    std::fs::write(&path, &older).unwrap();
    let mut child = Command::new(std::env::current_exe().unwrap())
        .args(["--exact", "killed_recorder_child", "--include-ignored", "--nocapture", "--test-threads=1"])
        .env(CHILD_ENV, &path)
        .stdout(Stdio::piped())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let stdout = child.stdout.take().unwrap();
    let start = Instant::now();
    let mut reported = 0u64;
    let mut lines = BufReader::new(stdout).lines();
    // Kill it once three seconds of data (three chunks of 4000 messages) are on disk.
    while reported < 12_000 {
        let line = lines.next().expect("the child ended early").unwrap();
        assert!(!line.contains("CHILD-FINISHED"), "the child finished before it was killed");
        if let Some(i) = line.find("CHILD-FLUSHED ") {
            reported = line[i + 14..].trim().parse().unwrap();
        }
        assert!(start.elapsed() < Duration::from_secs(60), "the child is too slow");
    }
    child.kill().unwrap(); // SIGKILL: no destructor, no finish().
    let status = child.wait().unwrap();
    assert!(!status.success());

    assert_eq!(std::fs::read(&path).unwrap(), older, "the kill changed the older file");
    let others: Vec<PathBuf> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| *p != path).collect();
    let [partial] = &others[..] else { panic!("expected one temporary file besides the target: {others:?}") };
    assert!(partial.file_name().unwrap().to_str().unwrap().starts_with("killed.mcap.partial-"), "{partial:?}");
    let bytes = std::fs::read(partial).unwrap();
    let (got, error, meta) = read_all(&bytes);
    assert!(
        got.len() as u64 >= reported,
        "recovered {} messages, the child had flushed {reported} before it was killed",
        got.len()
    );
    let mut synth = Synth::new(CHILD_SEED);
    let mut expected = Vec::new();
    while expected.len() < got.len() {
        expected.extend(synth.next_sample().map(|i| stored(i, Encoding::default())));
    }
    assert!(same(&got, &expected[..got.len()]));
    assert!(matches!(error, Some(RecordingError::Truncated { .. })), "{error:?}");
    assert_eq!(meta.unwrap()["scenario"]["seed"], "42");
    let report = doctor(partial);
    assert!(!report.is_healthy());
    assert!(report.damage_offset.is_some(), "{report}");
    assert!(report.to_string().contains("truncated"), "{report}");
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn a_file_that_is_not_mcap_is_rejected_clearly() {
    let path = temp_path("not-mcap.mcap");
    std::fs::write(&path, "t,position\n0.0,0.001\n").unwrap();
    let err = Reader::open(&path).unwrap_err();
    assert!(matches!(err, RecordingError::NotMcap { .. }));
    let msg = err.to_string();
    assert!(msg.contains("not an MCAP file") && msg.contains("not-mcap.mcap"), "{msg}");
    for bytes in [&b""[..], b"\x89MCAP0", b"\x89MCAP1\r\n rest of some other version"] {
        assert!(matches!(Reader::new(bytes), Err(RecordingError::NotMcap { .. })));
    }
    let report = doctor(&path);
    assert!(!report.is_healthy());
    assert!(report.to_string().contains("not an MCAP file"), "{report}");
    let missing = Reader::open(temp_path("does-not-exist.mcap")).unwrap_err();
    assert!(matches!(missing, RecordingError::Open { .. }), "{missing}");
    std::fs::remove_file(&path).unwrap();
}

/// An MCAP file from "another program": `topic` with the given schema name.
fn foreign_file(name: &str, topic: &str, schema_name: &str) -> PathBuf {
    let path = temp_path(name);
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema =
        w.add_schema(schema_name, "jsonschema", br#"{"type":"object","properties":{"x":{"type":"number"}}}"#).unwrap();
    let channel = w.add_channel(schema, topic, "json", &BTreeMap::new()).unwrap();
    for i in 0..10u32 {
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: u64::from(i), publish_time: 0 };
        w.write_to_known_channel(&header, format!(r#"{{"x":{i}}}"#).as_bytes()).unwrap();
    }
    w.finish().unwrap();
    path
}

#[test]
fn doctor_reports_files_without_our_channels_or_schemas() {
    let other = foreign_file("other.mcap", "/imu", "sensor_msgs.Imu");
    let report = doctor(&other);
    assert!(!report.is_healthy());
    assert!(report.problems.iter().any(|p| p.contains("no /measurements channel") && p.contains("/imu")), "{report}");
    // The reader skips foreign topics without error.
    let (got, error, _) = read_all(&std::fs::read(&other).unwrap());
    assert!(got.is_empty() && error.is_none(), "{error:?}");

    let wrong = foreign_file("wrong-schema.mcap", "/measurements", "acme.Position");
    let report = doctor(&wrong);
    // The fields the reader needs are missing: a problem. The other name alone is a note.
    assert!(
        report.problems.iter().any(|p| p.contains("acme.Position") && p.contains("lacks the fields t, position")),
        "{report}"
    );
    assert!(report.notes.iter().any(|n| n.contains("acme.Position") && n.contains("clutch.Measurement")), "{report}");
    // ... and a message that does not fit our schema is a clear error with its place.
    let (_, error, _) = read_all(&std::fs::read(&wrong).unwrap());
    let msg = error.unwrap().to_string();
    assert!(msg.contains("/measurements") && msg.contains("clutch.Measurement"), "{msg}");
    std::fs::remove_file(&other).unwrap();
    std::fs::remove_file(&wrong).unwrap();
}

/// A file of "another program" with valid measurements on `/measurements` under the schema
/// `schema_name` with the JSON Schema properties `properties` (required: `t`, `position`).
fn measurements_with_schema(name: &str, schema_name: &str, properties: &str) -> PathBuf {
    let path = temp_path(name);
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema = format!(r#"{{"type":"object","properties":{{{properties}}},"required":["t","position"]}}"#);
    let schema = w.add_schema(schema_name, "jsonschema", schema.as_bytes()).unwrap();
    let channel = w.add_channel(schema, "/measurements", "json", &BTreeMap::new()).unwrap();
    for i in 0..100u32 {
        let t = f64::from(i) * DT;
        let log_time = SIMULATION_EPOCH_NS + u64::from(i) * 1_000_000;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: i, log_time, publish_time: log_time };
        let m = Measurement { t, position: 1e-3, u_supp: 0.5, u_ex: 0.0, p_a_meas: None };
        w.write_to_known_channel(&header, &serde_json::to_vec(&m).unwrap()).unwrap();
    }
    w.finish().unwrap();
    path
}

#[test]
fn doctor_checks_what_the_reader_needs() {
    let all = r#""t":{"type":"number"},"position":{"type":"number"},"u_supp":{"type":"number"},
                 "u_ex":{"type":["number","null"]},"p_a_meas":{"type":"number"},"note":{"type":"string"}"#;
    // Another schema name with every documented field: healthy, and the name is a note.
    let acme = measurements_with_schema("acme.mcap", "acme.ClutchSample", all);
    let report = doctor(&acme);
    assert!(report.is_healthy(), "{report}");
    assert!(report.notes.iter().any(|n| n.contains("acme.ClutchSample")), "{report}");
    assert_eq!(read_all(&std::fs::read(&acme).unwrap()).0.len(), 100);
    // Our name without the optional p_a_meas: healthy, nothing to note.
    let required = r#""t":{"type":"number"},"position":{"type":"number"},"u_supp":{"type":"number"},"u_ex":{}"#;
    let lean = measurements_with_schema("lean.mcap", "clutch.Measurement", required);
    let report = doctor(&lean);
    assert!(report.is_healthy() && report.notes.is_empty(), "{report}");
    // A required field missing, or of a type the reader cannot take: problems naming it.
    let no_u_ex = r#""t":{"type":"number"},"position":{"type":"number"},"u_supp":{"type":"number"}"#;
    let report = doctor(measurements_with_schema("no-u-ex.mcap", "clutch.Measurement", no_u_ex));
    assert!(report.problems.iter().any(|p| p.contains("lacks the fields u_ex")), "{report}");
    let text_position = r#""t":{"type":"number"},"position":{"type":"string"},"u_supp":{},"u_ex":{}"#;
    let report = doctor(measurements_with_schema("string.mcap", "clutch.Measurement", text_position));
    assert!(report.problems.iter().any(|p| p.contains("field position") && p.contains("string")), "{report}");
    for name in ["acme.mcap", "lean.mcap", "no-u-ex.mcap", "string.mcap"] {
        std::fs::remove_file(temp_path(name)).unwrap();
    }
}

#[test]
fn doctor_locates_damaged_chunks() {
    let (mut bytes, _) = record(4, 5000, RecorderOptions::default());
    let extents = chunk_extents(&bytes);
    let summary = mcap::Summary::read(&bytes).unwrap().unwrap();
    let mut starts: Vec<u64> = summary.chunk_indexes.iter().map(|c| c.chunk_start_offset).collect();
    starts.sort_unstable();
    // Damage the middle of chunks 2 and 4 (of 5).
    for k in [1usize, 3] {
        let mid = (starts[k] + extents[k].0) / 2;
        bytes[mid as usize] ^= 0x10;
    }
    let path = temp_path("damaged.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let report = doctor(&path);
    assert!(!report.is_healthy());
    assert_eq!(report.damage_offset, Some(starts[1]), "{report}");
    assert_eq!(report.damaged_chunks.iter().map(|c| c.offset).collect::<Vec<_>>(), [starts[1], starts[3]], "{report}");
    assert_eq!(report.intact_chunks_after_damage, 2, "{report}");
    let text = report.to_string();
    assert!(text.contains(&format!("DAMAGED from byte {}", starts[1])), "{text}");
    assert!(text.contains(&format!("chunk at byte {}", starts[3])), "{text}");
    std::fs::remove_file(&path).unwrap();
}

/// A writer whose disk fills up after `room` bytes.
struct FullDisk {
    inner: Cursor<Vec<u8>>,
    room: u64,
}

impl Write for FullDisk {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        if self.inner.position() + buf.len() as u64 > self.room {
            return Err(std::io::Error::other("no space left on device"));
        }
        self.inner.write(buf)
    }
    fn flush(&mut self) -> std::io::Result<()> {
        Ok(())
    }
}

impl Seek for FullDisk {
    fn seek(&mut self, pos: SeekFrom) -> std::io::Result<u64> {
        self.inner.seek(pos)
    }
}

/// Writes 3000 synthetic sample times (seed 1) and finishes: the first error, from a write or
/// from `finish`; panics if there is none.
fn first_write_error<W: Write + Seek>(mut rec: Recorder<W>) -> RecordingError {
    let mut synth = Synth::new(1);
    for _ in 0..3000 {
        for item in synth.next_sample() {
            if let Err(e) = write_item(&mut rec, &item) {
                return e;
            }
        }
    }
    rec.finish().unwrap_err()
}

#[test]
fn write_errors_are_reported_and_drop_does_not_panic() {
    // The disk fills in the second chunk: a write (which closes the first chunk) or finish()
    // must say so.
    let full = || FullDisk { inner: Cursor::new(Vec::new()), room: 400_000 };
    let failure = first_write_error(Recorder::new(full(), &metadata(), RecorderOptions::default()).unwrap());
    assert!(failure.to_string().contains("no space left on device"), "{failure}");

    // A recorder into a writer of the caller's, dropped without finish(), neither panics nor
    // loses the data: the mcap writer completes the file.
    let mut bytes = Vec::new();
    {
        let mut rec = Recorder::new(Cursor::new(&mut bytes), &metadata(), RecorderOptions::default()).unwrap();
        let mut synth = Synth::new(2);
        for _ in 0..1500 {
            for item in synth.next_sample() {
                write_item(&mut rec, &item).unwrap();
            }
        }
    }
    let (got, error, _) = read_all(&bytes);
    assert!(error.is_none(), "{error:?}");
    assert_eq!(got.len(), 6000);
    // A recorder of a file, dropped without finish() (after an error), leaves an existing file
    // as it was and no temporary file.
    let dir = temp_path("dropped");
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("dropped.mcap");
    std::fs::write(&path, b"an older file").unwrap();
    {
        let mut rec = Recorder::create(&path, &metadata()).unwrap();
        let mut synth = Synth::new(2);
        for _ in 0..1500 {
            for item in synth.next_sample() {
                write_item(&mut rec, &item).unwrap();
            }
        }
    }
    assert_eq!(std::fs::read(&path).unwrap(), b"an older file");
    assert_eq!(std::fs::read_dir(&dir).unwrap().count(), 1);
    // A recorder on a full disk dropped without finish() does not panic either.
    let mut rec =
        Recorder::new(FullDisk { inner: Cursor::new(Vec::new()), room: 2000 }, &metadata(), RecorderOptions::default());
    if let Ok(rec) = rec.as_mut() {
        let _ = rec.write_measurement(&Measurement { t: 0.0, position: 0.0, u_supp: 0.0, u_ex: 0.0, p_a_meas: None });
    }
    drop(rec);
    std::fs::remove_dir_all(&dir).unwrap();
}

#[test]
fn bad_times_and_names_are_refused() {
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &MetadataMap::new(), RecorderOptions::default()).unwrap();
    let m = |t| Measurement { t, position: 0.0, u_supp: 0.0, u_ex: 0.0, p_a_meas: None };
    let err = rec.write_measurement(&m(f64::NAN)).unwrap_err();
    assert!(matches!(err, RecordingError::InvalidTime { .. }), "{err}");
    // Before the epoch.
    assert!(rec.write_measurement(&m(-1.8e9)).is_err());
    let e = EstimateRecord::from_values(0.0, [0.0; clutch_observer::ESTIMATE_FIELD_COUNT], false, "ok".into());
    for bad in ["", "a/b", "with space", &"x".repeat(65)] {
        assert!(matches!(rec.write_estimate(bad, &e), Err(RecordingError::InvalidEstimateName { .. })), "{bad:?}");
    }
    rec.write_estimate("full-2.v1_x", &e).unwrap();
    let (cursor, summary) = rec.finish_into_inner().unwrap();
    assert_eq!(summary.messages, 1);
    let (got, error, _) = read_all(&cursor.into_inner());
    assert!(error.is_none());
    assert!(matches!(&got[..], [Item::Estimate { name, .. }] if name == "full-2.v1_x"));
}

/// Byte ranges `[start, end)` of the metadata records of an intact file, from its metadata
/// index.
fn metadata_ranges(bytes: &[u8]) -> Vec<(usize, usize)> {
    let summary = mcap::Summary::read(bytes).unwrap().unwrap();
    summary.metadata_indexes.iter().map(|m| (m.offset as usize, (m.offset + m.length) as usize)).collect()
}

#[test]
fn metadata_is_checked_before_the_data() {
    let (bytes, items) = record(6, 3000, RecorderOptions::default());
    let ranges = metadata_ranges(&bytes);
    assert_eq!(ranges.len(), 4);
    let first_chunk = mcap::Summary::read(&bytes).unwrap().unwrap().chunk_indexes[0].chunk_start_offset as usize;
    assert!(ranges.iter().all(|&(_, end)| end <= first_chunk), "metadata after the data");
    // Intact: verified as soon as the reader is open, before any message.
    let reader = Reader::new(&bytes[..]).unwrap();
    assert_eq!(reader.metadata_status(), &MetadataStatus::Verified);
    // Cut after the first chunk (a killed recorder): still verified, by the recorder's CRC.
    let reader = Reader::new(&bytes[..first_chunk + 100]).unwrap();
    assert_eq!(reader.metadata_status(), &MetadataStatus::Verified);
    // A flip in any byte of a metadata record's strings is damage before the first message,
    // and the messages still come, unchanged, up to the data section CRC that reports it.
    let mut rng = Rng::new(17, 3);
    for _ in 0..200 {
        let (start, end) = ranges[(rng.next_u64() % ranges.len() as u64) as usize];
        // The strings: past the opcode, record length and name length.
        let pos = start + 13 + (rng.next_u64() % (end - start - 13) as u64) as usize;
        let mut damaged = bytes.clone();
        damaged[pos] ^= 1 << (rng.next_u64() % 8);
        let Ok(reader) = Reader::new(&damaged[..]) else { continue };
        let status = reader.metadata_status().clone();
        let (got, error, _) = read_all(&damaged);
        assert!(error.is_some(), "flip at {pos} unnoticed");
        assert!(same(&got, &items[..got.len()]), "flip at {pos} changed a message");
        // Structure flips (a length) end the stream at the metadata; content flips are caught
        // by the CRC and the stream goes on.
        if !got.is_empty() {
            assert!(matches!(status, MetadataStatus::Damaged(_)), "flip at {pos}: {status:?}");
            assert_eq!(got.len(), items.len());
        }
    }
    // A file without the CRC (another writer) is unverified until its data section CRC.
    let mut old = MetadataMap::new();
    old.insert("params".into(), BTreeMap::from([("p_s".to_string(), "8e5".to_string())]));
    let mut w = mcap::Writer::new(Cursor::new(Vec::new())).unwrap();
    w.write_metadata(&mcap::records::Metadata { name: "params".into(), metadata: old["params"].clone() }).unwrap();
    w.finish().unwrap();
    let foreign = w.into_inner().into_inner();
    let mut reader = Reader::new(&foreign[..]).unwrap();
    assert_eq!(reader.metadata_status(), &MetadataStatus::Verified, "reached the data section CRC on open");
    assert!(reader.next().is_none());
    // Cut inside the data end record: the data section CRC is never reached.
    let cut = &foreign[..metadata_ranges(&foreign)[0].1 + 5];
    let mut reader = Reader::new(cut).unwrap();
    assert!(matches!(reader.next(), Some(Err(RecordingError::Truncated { .. }))));
    assert_eq!(reader.metadata_status(), &MetadataStatus::Unverified);
    assert_eq!(reader.metadata()["params"]["p_s"], "8e5");
}

/// A `FileDescriptorSet` with one proto3 message `acme.Sample` of the given fields
/// `(name, number, type)`.
fn acme_descriptor(fields: &[(&str, i32, prost_types::field_descriptor_proto::Type)]) -> Vec<u8> {
    use prost::Message as _;
    use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
    let field = fields
        .iter()
        .map(|(name, number, ty)| FieldDescriptorProto {
            name: Some((*name).to_owned()),
            number: Some(*number),
            r#type: Some(*ty as i32),
            label: Some(prost_types::field_descriptor_proto::Label::Optional as i32),
            ..FieldDescriptorProto::default()
        })
        .collect();
    let file = FileDescriptorProto {
        name: Some("acme/sample.proto".into()),
        package: Some("acme".into()),
        message_type: vec![DescriptorProto { name: Some("Sample".into()), field, ..DescriptorProto::default() }],
        syntax: Some("proto3".into()),
        ..FileDescriptorProto::default()
    };
    FileDescriptorSet { file: vec![file] }.encode_to_vec()
}

#[test]
fn protobuf_from_another_writer_reads_by_field_name() {
    use prost_types::field_descriptor_proto::Type;
    // Another numbering, a float position, an extra int field and a string that we skip,
    // another schema name, no p_a_meas: read by name, the extras skipped.
    let set = acme_descriptor(&[
        ("counter", 1, Type::Int64),
        ("u_ex", 3, Type::Double),
        ("t", 7, Type::Double),
        ("position", 9, Type::Float),
        ("u_supp", 20, Type::Double),
        ("note", 21, Type::String),
    ]);
    let path = temp_path("acme.mcap");
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
    let schema = w.add_schema("acme.Sample", "protobuf", &set).unwrap();
    let channel = w.add_channel(schema, "/measurements", "protobuf", &BTreeMap::new()).unwrap();
    for k in 0..500u32 {
        let t = f64::from(k) * 1e-3;
        let mut m = Vec::new();
        // counter (varint, field 1), u_ex (fixed64, 3), t (fixed64, 7), position (fixed32, 9),
        // u_supp (fixed64, 20: a two-byte key), note (length-delimited, 21).
        m.extend([0x08, (k % 100) as u8]);
        m.push(3 << 3 | 1);
        m.extend(0.25f64.to_le_bytes());
        m.push(7 << 3 | 1);
        m.extend(t.to_le_bytes());
        m.push(9 << 3 | 5);
        m.extend((0.001f32 * k as f32).to_le_bytes());
        m.extend([(20 << 3 | 1) as u8 | 0x80, 0x01]);
        m.extend(0.5f64.to_le_bytes());
        m.extend([(21 << 3 | 2) as u8 | 0x80, 0x01, 2, b'h', b'i']);
        let header = mcap::records::MessageHeader {
            channel_id: channel,
            sequence: k,
            log_time: SIMULATION_EPOCH_NS + u64::from(k) * 1_000_000,
            publish_time: SIMULATION_EPOCH_NS + u64::from(k) * 1_000_000,
        };
        w.write_to_known_channel(&header, &m).unwrap();
    }
    w.finish().unwrap();
    drop(w);
    let cols = read_columns(&path).unwrap();
    assert_eq!(cols.measurements.t.len(), 500);
    assert_eq!(cols.measurements.t[123], 0.123);
    assert_eq!(cols.measurements.position[123], f64::from(0.001f32 * 123.0));
    assert!(cols.measurements.u_supp.iter().all(|u| *u == 0.5) && cols.measurements.u_ex.iter().all(|u| *u == 0.25));
    assert!(cols.measurements.p_a_meas.iter().all(|p| p.is_nan()));
    let report = doctor(&path);
    assert!(report.is_healthy(), "{report}");
    assert!(
        report.to_string().contains("has schema \"acme.Sample\", documented as \"clutch.Measurement\""),
        "{report}"
    );
    std::fs::remove_file(&path).unwrap();
}

#[test]
fn protobuf_schemas_the_reader_cannot_use_are_reported() {
    use prost_types::field_descriptor_proto::Type;
    for (fields, want) in [
        (
            vec![("t", 1, Type::Double), ("u_supp", 2, Type::Double), ("u_ex", 3, Type::Double)],
            "lacks the fields position",
        ),
        (
            vec![
                ("t", 1, Type::Double),
                ("position", 2, Type::String),
                ("u_supp", 3, Type::Double),
                ("u_ex", 4, Type::Double),
            ],
            "gives field position the type string, the reader needs double or float",
        ),
    ] {
        let path = temp_path("acme-bad.mcap");
        let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(&path).unwrap())).unwrap();
        let schema = w.add_schema("acme.Sample", "protobuf", &acme_descriptor(&fields)).unwrap();
        let channel = w.add_channel(schema, "/measurements", "protobuf", &BTreeMap::new()).unwrap();
        let header = mcap::records::MessageHeader { channel_id: channel, sequence: 0, log_time: 0, publish_time: 0 };
        w.write_to_known_channel(&header, &[]).unwrap();
        w.finish().unwrap();
        drop(w);
        let report = doctor(&path);
        assert!(!report.is_healthy());
        assert!(report.to_string().contains(want), "{report}");
        let e = read_columns(&path).unwrap_err();
        assert!(matches!(e, RecordingError::Schema { .. }) && e.to_string().contains(want), "{e}");
        std::fs::remove_file(&path).unwrap();
    }
}

#[test]
fn a_writer_thread_writes_the_same_bytes_and_reports_a_full_disk() {
    // The same messages through a recorder with a writer thread and one without: the same
    // bytes, and the flushed count catches up.
    let options = RecorderOptions { chunk_duration_ns: 250_000_000, ..RecorderOptions::default() };
    let (direct, items) = record(8, 3000, options);
    let mut rec = Recorder::new(Cursor::new(Vec::new()), &metadata(), options).unwrap().in_background().unwrap();
    let mut synth = Synth::new(8);
    for _ in 0..3000 {
        for item in synth.next_sample() {
            write_item(&mut rec, &item).unwrap();
        }
    }
    rec.flush().unwrap();
    assert_eq!(rec.messages_flushed(), items.len() as u64);
    let (cursor, summary) = rec.finish_into_inner().unwrap();
    assert_eq!(summary.messages, items.len() as u64);
    assert_eq!(cursor.into_inner(), direct);

    // A full disk: reported by a later write, flush or finish, never a panic.
    let rec = Recorder::new(FullDisk { inner: Cursor::new(Vec::new()), room: 100_000 }, &metadata(), options).unwrap();
    let failure = first_write_error(rec.in_background().unwrap());
    assert!(failure.to_string().contains("no space left on device"), "{failure}");
}

/// A `/measurements` file of the official mcap writer in another writer's protobuf schema
/// `acme.Sample` (`syntax`: "proto2" or "proto3"; its own field numbers, `p_a_meas` declared
/// `optional`), each message written as a proto3 writer writes it: fields equal to 0 left out.
fn foreign_protobuf(path: &std::path::Path, syntax: &str, samples: &[[f64; 4]]) {
    use prost::Message as _;
    use prost_types::field_descriptor_proto::{Label, Type};
    use prost_types::{DescriptorProto, FieldDescriptorProto, FileDescriptorProto, FileDescriptorSet};
    let names = ["position", "u_ex", "t", "u_supp", "p_a_meas"];
    let field = names
        .iter()
        .zip([7, 3, 1, 12, 5])
        .map(|(name, number)| FieldDescriptorProto {
            name: Some((*name).to_owned()),
            number: Some(number),
            label: Some(Label::Optional as i32),
            r#type: Some(Type::Double as i32),
            proto3_optional: (syntax == "proto3" && *name == "p_a_meas").then_some(true),
            oneof_index: (syntax == "proto3" && *name == "p_a_meas").then_some(0),
            ..FieldDescriptorProto::default()
        })
        .collect();
    let oneof_decl = if syntax == "proto3" {
        vec![prost_types::OneofDescriptorProto { name: Some("_p_a_meas".to_owned()), ..Default::default() }]
    } else {
        Vec::new()
    };
    let message = DescriptorProto { name: Some("Sample".to_owned()), field, oneof_decl, ..DescriptorProto::default() };
    let file = FileDescriptorProto {
        name: Some("acme/sample.proto".to_owned()),
        package: Some("acme".to_owned()),
        message_type: vec![message],
        syntax: Some(syntax.to_owned()),
        ..FileDescriptorProto::default()
    };
    let schema = FileDescriptorSet { file: vec![file] }.encode_to_vec();
    let mut w = mcap::Writer::new(std::io::BufWriter::new(std::fs::File::create(path).unwrap())).unwrap();
    let schema = w.add_schema("acme.Sample", "protobuf", &schema).unwrap();
    let channel = w.add_channel(schema, "/measurements", "protobuf", &Default::default()).unwrap();
    for (i, [t, position, u_supp, u_ex]) in samples.iter().enumerate() {
        let mut m = Vec::new();
        for (number, x) in [(1, t), (7, position), (12, u_supp), (3, u_ex)] {
            if *x != 0.0 {
                prost::encoding::double::encode(number, x, &mut m);
            }
        }
        let log_time = (t * 1e9) as u64;
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: i as u32, log_time, publish_time: 0 };
        w.write_to_known_channel(&header, &m).unwrap();
    }
    w.finish().unwrap();
}

#[test]
fn proto3_fields_left_out_are_zero_and_proto2_fields_left_out_are_missing() {
    let d = std::env::temp_dir().join(format!("clutch-recording-proto3-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    // Duty 0 in most samples, the first at t = 0: a proto3 writer leaves all of that out.
    let samples: Vec<[f64; 4]> =
        (0..100).map(|k| [k as f64 * 1e-3, 1e-3, if k % 10 == 0 { 0.5 } else { 0.0 }, 0.0]).collect();
    let proto3 = d.join("proto3.mcap");
    foreign_protobuf(&proto3, "proto3", &samples);
    let cols = clutch_recording::read_columns(&proto3).unwrap();
    let m = &cols.measurements;
    assert_eq!(m.t.len(), samples.len());
    for (k, s) in samples.iter().enumerate() {
        assert_eq!([m.t[k], m.position[k], m.u_supp[k], m.u_ex[k]], *s, "sample {k}");
        // Declared `optional`: left out is not measured, not 0 Pa.
        assert!(m.p_a_meas[k].is_nan(), "sample {k}");
    }
    assert!(clutch_recording::doctor(&proto3).problems.is_empty(), "{}", clutch_recording::doctor(&proto3));
    // The same bytes under a proto2 schema: a field left out is not set, and t is required.
    let proto2 = d.join("proto2.mcap");
    foreign_protobuf(&proto2, "proto2", &samples);
    let e = clutch_recording::read_columns(&proto2).unwrap_err().to_string();
    assert!(e.contains("field t is missing"), "{e}");
}

/// A `/measurements` file (JSON) of the official mcap writer with `options`.
fn foreign_json(path: &std::path::Path, options: mcap::WriteOptions) {
    let file = std::io::BufWriter::new(std::fs::File::create(path).unwrap());
    let mut w = options.chunk_size(Some(2000)).create(file).unwrap();
    let channel = w.add_channel(0, "/measurements", "json", &Default::default()).unwrap();
    for i in 0..200u32 {
        let header =
            mcap::records::MessageHeader { channel_id: channel, sequence: i, log_time: i.into(), publish_time: 0 };
        let m = format!(r#"{{"t": {}, "position": 0.001, "u_supp": 0.5, "u_ex": 0}}"#, f64::from(i) * 1e-3);
        w.write_to_known_channel(&header, m.as_bytes()).unwrap();
    }
    w.finish().unwrap();
}

/// The start of every record of an MCAP file after the leading magic, with its opcode.
fn records(bytes: &[u8]) -> Vec<(usize, u8)> {
    let mut out = Vec::new();
    let mut at = 8;
    while at + 9 <= bytes.len() - 8 {
        out.push((at, bytes[at]));
        at += 9 + u64::from_le_bytes(bytes[at + 1..at + 9].try_into().unwrap()) as usize;
    }
    out
}

/// The footer's summary CRC recomputed over the (edited) summary section.
fn reseal_summary(bytes: &mut [u8]) {
    let footer = bytes.len() - 8 - 29;
    let start = u64::from_le_bytes(bytes[footer + 9..footer + 17].try_into().unwrap()) as usize;
    let crc = crc32fast::hash(&bytes[start..footer + 25]);
    bytes[footer + 25..footer + 29].copy_from_slice(&crc.to_le_bytes());
}

#[test]
fn doctor_takes_files_without_statistics_or_crcs_and_compares_the_summary_with_the_data() {
    // Statistics are optional in MCAP: a note, not a problem.
    let path = temp_path("no-statistics.mcap");
    foreign_json(&path, mcap::WriteOptions::new().emit_statistics(false));
    let r = doctor(&path);
    assert!(r.problems.is_empty(), "{r}");
    assert!(r.notes.iter().any(|n| n.contains("no statistics record")), "{r}");
    // Without any CRC: checked is not claimed, and said.
    let path = temp_path("no-crcs.mcap");
    let options = mcap::WriteOptions::new()
        .calculate_chunk_crcs(false)
        .calculate_data_section_crc(false)
        .calculate_summary_section_crc(false);
    foreign_json(&path, options);
    let r = doctor(&path);
    assert!(r.problems.is_empty(), "{r}");
    assert!(r.notes.iter().any(|n| n.contains("no CRC of this file was checked")), "{r}");
    assert!(
        r.chunks > 1
            && r.to_string().contains(&format!("CRCs: 0 of {} chunks checked; data section not checked", r.chunks)),
        "{r}"
    );
    let mut reader = Reader::open(&path).unwrap();
    assert_eq!(reader.by_ref().filter(Result::is_ok).count(), 200);
    assert!(!reader.crc_checked());
    // A chunk index edited and the summary CRC recomputed: every CRC holds, the comparison
    // with the data section does not.
    let path = temp_path("edited-summary.mcap");
    foreign_json(&path, mcap::WriteOptions::new());
    assert!(doctor(&path).problems.is_empty(), "{}", doctor(&path));
    let mut bytes = std::fs::read(&path).unwrap();
    let (index, _) = *records(&bytes).iter().find(|(_, op)| *op == 0x08).unwrap();
    // Its message end time, a u64 after the start time.
    bytes[index + 17] ^= 0x40;
    reseal_summary(&mut bytes);
    std::fs::write(&path, &bytes).unwrap();
    let r = doctor(&path);
    assert!(r.problems.iter().any(|p| p.contains("gives its message end time as")), "{r}");
    // Our own file with a chunk CRC and the data section CRC zeroed: damage, not "checked".
    let (mut bytes, _) = record(3, 3000, RecorderOptions::default());
    let all = records(&bytes);
    let (chunk, _) = *all.iter().find(|(_, op)| *op == 0x06).unwrap();
    bytes[chunk + 33..chunk + 37].fill(0);
    let (data_end, _) = *all.iter().find(|(_, op)| *op == 0x0f).unwrap();
    bytes[data_end + 9..data_end + 13].fill(0);
    let path = temp_path("zeroed-crcs.mcap");
    std::fs::write(&path, &bytes).unwrap();
    let r = doctor(&path);
    assert!(r.problems.iter().any(|p| p.contains("the chunk stores no CRC (0)")), "{r}");
}
