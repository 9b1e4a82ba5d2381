//! Table V metrics: max and mean |p_hat_A - p_A| over a time window, streamed; and the
//! running score of each observer of a set (Table V, parameter values at chosen times,
//! adaptation and status counts).

use clutch_observer::Estimate;

/// Length of the Table V window, s: the paper reports 140 s <= t <= 150 s of its run.
pub const TABLE_V_SPAN: f64 = 10.0;

/// The Table V window of a run that ends at `t_end`: its last [`TABLE_V_SPAN`] seconds.
pub fn table_v_window(t_end: f64) -> (f64, f64) {
    ((t_end - TABLE_V_SPAN).max(0.0), t_end)
}

/// Default times at which parameter values are reported, s.
pub const REPORT_TIMES: [f64; 6] = [0.0, 10.0, 30.0, 60.0, 100.0, 150.0];

/// True if the sample time `t` is the report time `at` (sample times are multiples of 1 ms).
pub fn at_time(t: f64, at: f64) -> bool {
    (t - at).abs() < 0.5e-3
}

/// Streaming max and mean of an absolute error inside `[t_start, t_end]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ErrorWindow {
    /// Window start, s.
    pub t_start: f64,
    /// Window end, s.
    pub t_end: f64,
    max: f64,
    sum: f64,
    n: u64,
}

impl ErrorWindow {
    /// An empty accumulator for `[t_start, t_end]`.
    pub fn new(t_start: f64, t_end: f64) -> Self {
        Self { t_start, t_end, max: 0.0, sum: 0.0, n: 0 }
    }

    /// Add the error `estimate - reference` at time `t` (ignored outside the window or if
    /// either value is not finite).
    pub fn add(&mut self, t: f64, estimate: f64, reference: f64) {
        // Sample times are multiples of 1 ms; allow for their rounding at the window edges.
        if t >= self.t_start - 1e-9 && t <= self.t_end + 1e-9 && estimate.is_finite() && reference.is_finite() {
            let e = (estimate - reference).abs();
            self.max = self.max.max(e);
            self.sum += e;
            self.n += 1;
        }
    }

    /// Largest error, or `None` if the window saw no sample.
    pub fn max(&self) -> Option<f64> {
        (self.n > 0).then_some(self.max)
    }

    /// Mean error, or `None` if the window saw no sample.
    pub fn mean(&self) -> Option<f64> {
        (self.n > 0).then(|| self.sum / self.n as f64)
    }

    /// Samples in the window.
    pub fn count(&self) -> u64 {
        self.n
    }
}

/// Table V for one observer: the error against the true and against the measured pressure.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TableV {
    /// `|p_hat_A - p_A|` against the simulated truth, Pa.
    pub vs_true: ErrorWindow,
    /// `|p_hat_A - p_A,meas|` against the pressure sensor, Pa (what the paper could measure).
    pub vs_measured: ErrorWindow,
}

impl TableV {
    /// Accumulators for `[t_start, t_end]`.
    pub fn new(t_start: f64, t_end: f64) -> Self {
        Self { vs_true: ErrorWindow::new(t_start, t_end), vs_measured: ErrorWindow::new(t_start, t_end) }
    }
}

/// Parameter estimates of one observer at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ParamPoint {
    /// Time, s.
    pub t: f64,
    /// `theta_hat`.
    pub theta_hat: [f64; 2],
    /// `D_hat`, N s/m.
    pub d_hat: f64,
}

/// What one observer achieved over a run.
#[derive(Debug, Clone, PartialEq)]
pub struct Score {
    /// Table V metrics.
    pub table_v: TableV,
    /// Parameters at the requested times.
    pub params_at: Vec<ParamPoint>,
    /// The last estimate.
    pub last: Estimate<f64>,
    /// Samples with adaptation on.
    pub adapting: u64,
    /// Samples with a non-ok status.
    pub flagged: u64,
}

/// The scores of a set of observers, fed their estimates sample by sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Scores {
    times: Vec<f64>,
    scores: Vec<Score>,
}

impl Scores {
    /// Scores for the observers whose initial estimates are `initial`, with Table V over
    /// `window` (s) and parameters reported at `times` (s).
    pub fn new(initial: &[Estimate<f64>], window: (f64, f64), times: &[f64]) -> Self {
        let score = |e: &Estimate<f64>| Score {
            table_v: TableV::new(window.0, window.1),
            params_at: Vec::new(),
            last: *e,
            adapting: 0,
            flagged: 0,
        };
        Self { times: times.to_vec(), scores: initial.iter().map(score).collect() }
    }

    /// Add the estimates at time `t`; `truth_p_a` and `measured_p_a` (Pa) feed Table V when
    /// known.
    pub fn add(&mut self, t: f64, estimates: &[Estimate<f64>], truth_p_a: Option<f64>, measured_p_a: Option<f64>) {
        for (r, e) in self.scores.iter_mut().zip(estimates) {
            if let Some(p) = truth_p_a {
                r.table_v.vs_true.add(t, e.p_hat_a, p);
            }
            if let Some(p) = measured_p_a {
                r.table_v.vs_measured.add(t, e.p_hat_a, p);
            }
            for &ti in &self.times {
                if at_time(t, ti) {
                    r.params_at.push(ParamPoint { t, theta_hat: e.theta_hat, d_hat: e.d_hat });
                }
            }
            r.adapting += u64::from(e.adapting);
            r.flagged += u64::from(!e.status.is_ok());
            r.last = *e;
        }
    }

    /// The scores, in the order of the estimates.
    pub fn finish(self) -> Vec<Score> {
        self.scores
    }
}

/// The paper's Table V (test truck, 140-150 s): (max, mean) in kPa.
pub const PAPER_TABLE_V: [(&str, f64, f64); 2] = [("full", 45.01, 6.01), ("reduced", 75.86, 8.44)];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn window_statistics() {
        let mut w = ErrorWindow::new(1.0, 2.0);
        assert_eq!(w.max(), None);
        w.add(0.5, 10.0, 0.0);
        w.add(1.0, 3.0, 1.0);
        w.add(1.5, -1.0, 1.0);
        w.add(2.0, f64::NAN, 1.0);
        w.add(2.5, 100.0, 0.0);
        assert_eq!((w.max(), w.mean(), w.count()), (Some(2.0), Some(2.0), 2));
    }
}
