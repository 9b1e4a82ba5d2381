//! Reports on a recording: Table V (max and mean |p_hat_A - p_A| in a window, against the
//! true and against the measured pressure), parameter values at chosen times, and the final
//! load curve of each observer beside the true one. As text, Markdown and JSON.

use std::collections::{BTreeMap, HashMap};
use std::fmt::Write as _;
use std::path::Path;

use clutch_model::{LoadBasis, Params};
use serde::Serialize;

use crate::metadata;
use crate::metrics::{at_time, table_v_window, ErrorWindow, PAPER_TABLE_V};
use clutch_recording::{EstimateRecord, Item, Reader, RecordingError};

/// What to report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ReportOptions {
    /// Table V window `[start, end]`, s; default the last 10 s of the recording.
    pub window: Option<(f64, f64)>,
    /// Times at which to report the parameter estimates, s.
    pub times: Vec<f64>,
}

/// Metrics of one estimate channel.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct ChannelReport {
    /// Observer name (`/estimate/<name>`).
    pub name: String,
    /// Estimates read.
    pub samples: u64,
    /// Max |p_hat_A - p_A| against the truth in the window, Pa.
    pub max_vs_true: Option<f64>,
    /// Mean |p_hat_A - p_A| against the truth in the window, Pa.
    pub mean_vs_true: Option<f64>,
    /// Max |p_hat_A - p_A,meas| against the measured pressure in the window, Pa.
    pub max_vs_measured: Option<f64>,
    /// Mean |p_hat_A - p_A,meas| in the window, Pa.
    pub mean_vs_measured: Option<f64>,
    /// `(t, theta_hat_1, theta_hat_2, d_hat)` at the requested times (nearest sample).
    pub params_at: Vec<(f64, f64, f64, f64)>,
    /// The last estimate's `(t, theta_hat_1, theta_hat_2, d_hat)`.
    pub last: Option<(f64, f64, f64, f64)>,
    /// Samples with adaptation on.
    pub adapting: u64,
    /// Samples whose status was not `ok`.
    pub flagged: u64,
}

/// One point of the load curves, N.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct LoadPoint {
    /// Position, m.
    pub y: f64,
    /// True load, N (from the recorded truth parameters), if known.
    pub truth: Option<f64>,
    /// `phi(y)^T theta_hat` at the end of each channel, by channel name, N.
    pub estimated: BTreeMap<String, f64>,
}

/// The report of one recording.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FileReport {
    /// The file.
    pub file: String,
    /// Measurements read.
    pub measurements: u64,
    /// Time of the first measurement, s (infinite without measurements).
    pub t_start: f64,
    /// Time of the last measurement, s.
    pub t_end: f64,
    /// The Table V window, s.
    pub window: (f64, f64),
    /// Whether the metadata was verified (see
    /// [`Reader::metadata_status`](clutch_recording::Reader::metadata_status)); unverified
    /// metadata is not used: no true parameters, the default knots.
    pub metadata_verified: bool,
    /// True load parameters, if recorded (and verified).
    pub true_theta: Option<[f64; 2]>,
    /// Per observer.
    pub channels: Vec<ChannelReport>,
    /// Final load curves.
    pub load_curve: Vec<LoadPoint>,
    /// Damage found while reading (everything before it was used), or in the metadata (which
    /// then was not used), if any.
    pub damage: Option<String>,
    /// Whether any CRC of the file was checked ([`Reader::crc_checked`]): without one,
    /// damage could not have been noticed.
    #[serde(skip)]
    pub crc_checked: bool,
}

/// Sample key: time in microseconds.
fn key(t: f64) -> i64 {
    // Sample times are multiples of 1 ms; finite by construction of the readers' items.
    (t * 1e6).round() as i64
}

fn last_measurement_time(path: &Path) -> Result<f64, RecordingError> {
    let mut t_end = f64::NEG_INFINITY;
    for item in Reader::open(path)? {
        match item {
            Ok(Item::Measurement(m)) => t_end = t_end.max(m.t),
            Ok(_) => {}
            Err(_) => break,
        }
    }
    Ok(t_end)
}

#[derive(Default)]
struct Acc {
    samples: u64,
    window: Vec<(i64, f64)>,
    params_at: Vec<(f64, f64, f64, f64)>,
    last: Option<EstimateRecord>,
    adapting: u64,
    flagged: u64,
}

/// Report on the recording at `path`.
///
/// # Errors
/// A file that cannot be opened or is not MCAP. Damage later in the file is reported in
/// [`FileReport::damage`], with everything before it used.
pub fn report_file(path: &Path, opts: &ReportOptions) -> Result<FileReport, RecordingError> {
    let window = match opts.window {
        Some(w) => w,
        None => table_v_window(last_measurement_time(path)?),
    };
    let in_window = |t: f64| t >= window.0 - 1e-9 && t <= window.1 + 1e-9;
    let mut reader = Reader::open(path)?;
    let mut truth: HashMap<i64, f64> = HashMap::new();
    let mut measured: HashMap<i64, f64> = HashMap::new();
    let mut channels: BTreeMap<String, Acc> = BTreeMap::new();
    let (mut measurements, mut t_start, mut t_end, mut damage) = (0u64, f64::INFINITY, f64::NEG_INFINITY, None);
    for item in reader.by_ref() {
        match item {
            Ok(Item::Measurement(m)) => {
                measurements += 1;
                t_start = t_start.min(m.t);
                t_end = t_end.max(m.t);
                if let (true, Some(p)) = (in_window(m.t), m.p_a_meas) {
                    measured.insert(key(m.t), p);
                }
            }
            Ok(Item::Truth(r)) => {
                if in_window(r.t) {
                    truth.insert(key(r.t), r.p_a);
                }
            }
            Ok(Item::Estimate { name, record }) => {
                let acc = channels.entry(name).or_default();
                acc.samples += 1;
                acc.adapting += u64::from(record.adapting);
                acc.flagged += u64::from(record.status != "ok");
                if in_window(record.t) {
                    acc.window.push((key(record.t), record.p_hat_a));
                }
                if opts.times.iter().any(|&ti| at_time(record.t, ti)) {
                    acc.params_at.push((record.t, record.theta_hat_1, record.theta_hat_2, record.d_hat));
                }
                acc.last = Some(record);
            }
            Err(e) => {
                damage = Some(e.to_string());
                break;
            }
        }
    }
    // Metadata is used only when it is known to be as written; damaged metadata is damage
    // of the file, as `doctor` and `replay` take it.
    let metadata_verified = reader.metadata_status().is_verified();
    if let clutch_recording::MetadataStatus::Damaged(why) = reader.metadata_status() {
        let metadata = format!("metadata: {why}");
        damage = Some(damage.map_or(metadata.clone(), |d| format!("{d}; {metadata}")));
    }
    let crc_checked = reader.crc_checked();
    let md = if metadata_verified { reader.metadata().clone() } else { Default::default() };
    let true_theta = metadata::true_theta(&md);
    let params = metadata::recorded_params(&md).unwrap_or_default();
    let basis = LoadBasis::<f64>::from_knots(params.knots).or_else(|_| LoadBasis::from_knots(Params::default().knots));
    let mut load_curve = Vec::new();
    if let Ok(basis) = basis {
        for i in 0..=20 {
            let y = f64::from(i) * 0.5e-3;
            let estimated = channels
                .iter()
                .filter_map(|(n, a)| {
                    a.last.as_ref().map(|l| (n.clone(), basis.load(y, [l.theta_hat_1, l.theta_hat_2])))
                })
                .collect();
            load_curve.push(LoadPoint { y, truth: true_theta.map(|th| basis.load(y, th)), estimated });
        }
    }
    let channels = channels
        .into_iter()
        .map(|(name, a)| {
            let (mut vt, mut vm) = (ErrorWindow::new(window.0, window.1), ErrorWindow::new(window.0, window.1));
            for &(k, p_hat) in &a.window {
                let t = k as f64 * 1e-6;
                if let Some(&p) = truth.get(&k) {
                    vt.add(t, p_hat, p);
                }
                if let Some(&p) = measured.get(&k) {
                    vm.add(t, p_hat, p);
                }
            }
            ChannelReport {
                name,
                samples: a.samples,
                max_vs_true: vt.max(),
                mean_vs_true: vt.mean(),
                max_vs_measured: vm.max(),
                mean_vs_measured: vm.mean(),
                params_at: a.params_at,
                last: a.last.map(|l| (l.t, l.theta_hat_1, l.theta_hat_2, l.d_hat)),
                adapting: a.adapting,
                flagged: a.flagged,
            }
        })
        .collect();
    Ok(FileReport {
        file: path.display().to_string(),
        measurements,
        t_start,
        t_end,
        window,
        metadata_verified,
        true_theta,
        channels,
        load_curve,
        damage,
        crc_checked,
    })
}

/// A pressure in Pa as kPa with two decimals, `-` when there is none.
pub(crate) fn kpa(x: Option<f64>) -> String {
    x.map_or_else(|| "-".to_string(), |v| format!("{:.2}", v / 1e3))
}

impl FileReport {
    /// The report as JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).unwrap_or_else(|e| format!("{{\"error\": \"{e}\"}}"))
    }

    /// The report as Markdown tables (also readable as plain text).
    pub fn to_markdown(&self) -> String {
        let mut s = String::new();
        let _ =
            writeln!(s, "Recording `{}`: {} measurements, last at {:.3} s.", self.file, self.measurements, self.t_end);
        if let Some(d) = &self.damage {
            let _ = writeln!(s, "\n**Damaged:** {d}. Everything before the damage was used.");
        }
        if !self.metadata_verified {
            let _ = writeln!(s, "\nThe metadata could not be verified: the true parameters are not shown.");
        }
        let _ = writeln!(s, "\n### Table V: |p̂_A - p_A| over {:.0}-{:.0} s (kPa)\n", self.window.0, self.window.1);
        let _ = writeln!(s, "| observer | max vs true | mean vs true | max vs measured | mean vs measured |");
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for c in &self.channels {
            let _ = writeln!(
                s,
                "| {} | {} | {} | {} | {} |",
                c.name,
                kpa(c.max_vs_true),
                kpa(c.mean_vs_true),
                kpa(c.max_vs_measured),
                kpa(c.mean_vs_measured)
            );
        }
        for (name, max, mean) in PAPER_TABLE_V {
            let _ = writeln!(s, "| paper, {name} order (test truck) | | | {max:.2} | {mean:.2} |");
        }
        let _ = writeln!(s, "\n### Parameter estimates\n");
        let _ = writeln!(s, "| observer | t (s) | θ̂_1 | θ̂_2 | D̂ (N s/m) |");
        let _ = writeln!(s, "|---|---:|---:|---:|---:|");
        for c in &self.channels {
            let mut rows = c.params_at.clone();
            if let Some(l) = c.last {
                if rows.last().is_none_or(|r| r.0 != l.0) {
                    rows.push(l);
                }
            }
            for (t, t1, t2, d) in rows {
                let _ = writeln!(s, "| {} | {t:.1} | {t1:.3} | {t2:.3} | {d:.0} |", c.name);
            }
        }
        if let Some(th) = self.true_theta {
            let _ = writeln!(s, "| truth | | {:.3} | {:.3} | |", th[0], th[1]);
        }
        if !self.load_curve.is_empty() {
            let names: Vec<&String> = self.load_curve.first().map(|p| p.estimated.keys().collect()).unwrap_or_default();
            let _ = writeln!(s, "\n### Final load curve φ(y)ᵀθ̂ (N)\n");
            let _ = write!(s, "| y (mm) | truth |");
            for n in &names {
                let _ = write!(s, " {n} |");
            }
            let _ = writeln!(s);
            let _ = writeln!(s, "|---:|---:|{}", "---:|".repeat(names.len()));
            for p in self.load_curve.iter().step_by(2) {
                let _ = write!(s, "| {:.1} | {} |", p.y * 1e3, p.truth.map_or("-".into(), |v| format!("{v:.0}")));
                for n in &names {
                    let _ = write!(s, " {:.0} |", p.estimated.get(*n).copied().unwrap_or(f64::NAN));
                }
                let _ = writeln!(s);
            }
        }
        s
    }
}
