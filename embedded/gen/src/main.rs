//! Writes the firmware's test data: a sample sequence from the simulator and the host
//! `f32` estimates of both observer orders for it (file formats: `clutch-embedded-record`).
//!
//! `gen [--seconds S] [--out DIR]`: `S` seconds of `Scenario::realistic()` (default 4:
//! one whole 2.5 s clutch period and the opening of the next), with the faults of
//! [`FAULTS`] injected so that the bad-input paths run on the target too, written to `DIR`
//! (default `data`) as `samples.bin` and, for `f32` and `f64`, the estimates of both orders:
//! `expected-full.bin`, `expected-reduced.bin`, `expected-full-f64.bin`,
//! `expected-reduced-f64.bin`.

use std::fs;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use clutch_embedded_record::{encode_estimate, encode_sample, estimate_bytes, samples, Stored};
use clutch_model::{Duties, Scenario};
use clutch_observer::{Config, Observer, Order, Sample};

/// Default length of the sequence, s: the 2.5 s period of the reference (disengage, hold,
/// re-engage, slow slip, close) and 1.5 s of the next, so that every phase is covered
/// with adaptation on and off.
const DEFAULT_SECONDS: f64 = 4.0;

/// What is wrong with a sample.
#[derive(Debug, Clone, Copy)]
enum Fault {
    /// The position reads NaN (sensor dropout).
    Dropout,
    /// The position jumps by this much, m (a spike).
    Spike(f32),
    /// The position reads this, m (outside the stroke).
    Position(f32),
    /// The supply duty reads this (NaN or outside [0, 1]).
    SupplyDuty(f32),
}

/// Injected faults: first sample, number of samples, fault. In the open hold at 9 mm of
/// the second period (t = 2.5 s + 0.45 s .. 1.25 s) and in its re-engagement: a 30 ms
/// dropout (stale after 20 ms, then re-anchored), a 2 mm spike, a position outside the
/// stroke, a NaN and an out-of-range duty.
const FAULTS: [(usize, usize, Fault); 5] = [
    (3200, 30, Fault::Dropout),
    (3500, 1, Fault::Spike(2e-3)),
    (3600, 1, Fault::Position(0.5)),
    (3700, 1, Fault::SupplyDuty(f32::NAN)),
    (3800, 2, Fault::SupplyDuty(1.25)),
];

fn inject(k: usize, s: &mut Sample<f32>) {
    for (first, len, fault) in FAULTS {
        if (first..first + len).contains(&k) {
            match fault {
                Fault::Dropout => s.position = f32::NAN,
                Fault::Spike(dy) => s.position += dy,
                Fault::Position(y) => s.position = y,
                Fault::SupplyDuty(u) => s.duties.supp = u,
            }
        }
    }
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("gen: {e}");
            ExitCode::FAILURE
        }
    }
}

fn run() -> Result<(), String> {
    let mut seconds = DEFAULT_SECONDS;
    let mut out = PathBuf::from("data");
    let mut args = std::env::args().skip(1);
    while let Some(a) = args.next() {
        let mut value = || args.next().ok_or_else(|| format!("{a} needs a value"));
        match a.as_str() {
            "--seconds" => seconds = value()?.parse().map_err(|e| format!("--seconds: {e}"))?,
            "--out" => out = PathBuf::from(value()?),
            _ => return Err(format!("unknown argument {a}; usage: gen [--seconds S] [--out DIR]")),
        }
    }

    // The recorded sequence: measured position and applied duties, rounded to f32 as an
    // ECU would receive them.
    let scenario = Scenario { duration: seconds, ..Scenario::realistic() };
    let sim = scenario.simulate().map_err(|e| format!("scenario: {e}"))?;
    let mut image = Vec::new();
    for (k, s) in sim.enumerate() {
        let mut sample =
            Sample { position: s.y_meas as f32, duties: Duties { supp: s.duties.supp as f32, ex: s.duties.ex as f32 } };
        inject(k, &mut sample);
        image.extend_from_slice(&encode_sample(&sample));
    }
    fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
    write(&out.join("samples.bin"), &image)?;

    // The host runs of exactly those bits, as the firmware will run them.
    expected::<f32>(&image, &out, "")?;
    expected::<f64>(&image, &out, "-f64")?;
    Ok(())
}

/// Run both orders in `T` over the samples of `image`; write `expected-<order><suffix>.bin`.
fn expected<T: Stored>(image: &[u8], out: &Path, suffix: &str) -> Result<(), String>
where
    Config<T>: Default,
{
    let seq: Vec<Sample<T>> = samples(image).collect();
    let (first, rest) = seq.split_first().ok_or("empty sample sequence")?;
    for (order, name) in [(Order::Full, "full"), (Order::Reduced, "reduced")] {
        let mut obs =
            Observer::new(clutch_embedded_record::config::<T>(order), *first).map_err(|e| format!("observer: {e}"))?;
        let mut bytes = Vec::with_capacity(seq.len() * estimate_bytes::<T>());
        bytes.extend(encode_estimate(&obs.estimate()));
        let (mut adapting, mut flagged) = (0usize, 0usize);
        for s in rest {
            let est = obs.update(s);
            adapting += usize::from(est.adapting);
            flagged += usize::from(!est.status.is_ok());
            bytes.extend(encode_estimate(&est));
        }
        let last = obs.estimate();
        write(&out.join(format!("expected-{name}{suffix}.bin")), &bytes)?;
        println!(
            "{} {name}: {} samples, adapting in {adapting}, bad input flagged in {flagged}; \
             final theta_hat = ({:.3}, {:.3}), D_hat = {:.2} N s/m, p_hat_A = {:.0} Pa",
            T::NAME,
            seq.len(),
            last.theta_hat[0],
            last.theta_hat[1],
            last.d_hat,
            last.p_hat_a
        );
    }
    Ok(())
}

fn write(path: &Path, bytes: &[u8]) -> Result<(), String> {
    fs::write(path, bytes).map_err(|e| format!("{}: {e}", path.display()))
}
