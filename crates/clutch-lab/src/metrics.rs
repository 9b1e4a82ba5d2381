//! Table V metrics: max and mean |p_hat_A - p_A| over a time window, streamed.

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
