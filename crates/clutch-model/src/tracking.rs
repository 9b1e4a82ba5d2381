//! Tracking quality per segment of the reference sequence (docs/design.md §7.8: overshoot
//! and tracking RMS per segment of the sequence).
//!
//! [`Tracking`] is fed `(t, reference, y)` one sample at a time and classifies each sample
//! by the [`Phase`] its time belongs to, asking the [`Reference`] itself (so per-period
//! jitter is honoured). It does not care where `y` comes from: the true position of a run
//! with true-state feedback, or of a loop closed on an observer's estimates, or a
//! recording. [`Tracking::metrics`] gives a plain [`TrackingMetrics`]: per segment the RMS
//! and the largest magnitude of the error `reference - y`, and for the 9 mm step (ramp up
//! and hold) the overshoot above the open level.
//!
//! No allocation: it runs in constant memory for any run length.

use crate::reference::{Phase, Reference};

/// A tracking error this large once the run has settled (the last 10 s, the Table V
/// window), m, flags a loop that went unstable: 2 mm is several times the largest error of
/// the true-state loop on `realistic` (about 0.8 mm, on a jittered ramp down), and a
/// quarter of the stroke the reference uses. A loop closed on an observer that starts far
/// from the truth tracks badly until the observer has converged (several mm in the first
/// tens of seconds): that is convergence, reported by the whole-run maximum, not
/// instability.
pub const UNSTABLE_ERROR: f64 = 2e-3;

/// How long before the end of a scenario the settled part starts, s (the Table V window).
pub const SETTLED_WINDOW: f64 = 10.0;

/// Error statistics of one segment (or of the whole run). Positions in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct SegmentMetrics {
    /// Samples in the segment.
    pub samples: u64,
    /// RMS of `reference - y`, m (0 without samples).
    pub rms: f64,
    /// Largest `|reference - y|`, m (0 without samples).
    pub max_abs: f64,
}

/// Overshoot of the opening steps (ramp up and hold of each period). Positions in metres.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct StepMetrics {
    /// Steps seen (periods with at least one sample in the ramp up or the hold).
    pub steps: u64,
    /// Largest overshoot of any step, m: per step `max(0, max(y - y_open))` over its ramp
    /// up and hold, with `y_open` that period's (jittered) open level.
    pub max_overshoot: f64,
    /// Mean over the steps of the per-step overshoot, m.
    pub mean_overshoot: f64,
}

/// Tracking metrics of a run: one [`SegmentMetrics`] per phase, the whole run, the steps.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TrackingMetrics {
    /// Reference at 0 (clutch engaged).
    pub engaged: SegmentMetrics,
    /// Opening ramp.
    pub ramp_up: SegmentMetrics,
    /// Open hold.
    pub hold: SegmentMetrics,
    /// Fast partial re-engagement.
    pub ramp_down: SegmentMetrics,
    /// Slow slip ramp.
    pub slip: SegmentMetrics,
    /// Closing ramp.
    pub close: SegmentMetrics,
    /// Every sample.
    pub all: SegmentMetrics,
    /// The settled part: the samples from [`Tracking::settled_from`] on (the last 10 s of a
    /// scenario).
    pub settled: SegmentMetrics,
    /// The opening steps (ramp up and hold).
    pub step: StepMetrics,
}

impl TrackingMetrics {
    /// True if the loop tracked: every error finite and, once settled, below
    /// [`UNSTABLE_ERROR`] (a run without settled samples is judged on all of them).
    pub fn stable(&self) -> bool {
        let judged = if self.settled.samples > 0 { &self.settled } else { &self.all };
        self.all.max_abs.is_finite() && self.all.rms.is_finite() && judged.max_abs < UNSTABLE_ERROR
    }

    /// The metrics of one phase.
    pub fn segment(&self, phase: Phase) -> &SegmentMetrics {
        match phase {
            Phase::Engaged => &self.engaged,
            Phase::RampUp => &self.ramp_up,
            Phase::Hold => &self.hold,
            Phase::RampDown => &self.ramp_down,
            Phase::Slip => &self.slip,
            Phase::Close => &self.close,
        }
    }
}

/// Running sums of one segment.
#[derive(Debug, Clone, Copy, Default)]
struct Sums {
    n: u64,
    sum_sq: f64,
    max_abs: f64,
}

impl Sums {
    fn add(&mut self, e: f64) {
        self.n += 1;
        self.sum_sq += e * e;
        self.max_abs = self.max_abs.max(e.abs());
    }

    fn metrics(&self) -> SegmentMetrics {
        let rms = if self.n > 0 { libm::sqrt(self.sum_sq / self.n as f64) } else { 0.0 };
        SegmentMetrics { samples: self.n, rms, max_abs: self.max_abs }
    }
}

/// The step being accumulated: its period and running overshoot.
#[derive(Debug, Clone, Copy)]
struct OpenStep {
    period: u64,
    /// `max(0, max(y - y_open))` so far, m.
    overshoot: f64,
}

/// The tracking-metrics accumulator (module docs).
#[derive(Debug, Clone)]
pub struct Tracking {
    reference: Reference,
    phases: [Sums; 6],
    all: Sums,
    settled_from: f64,
    settled: Sums,
    steps: u64,
    overshoot_max: f64,
    overshoot_sum: f64,
    open: Option<OpenStep>,
}

fn index(phase: Phase) -> usize {
    match phase {
        Phase::Engaged => 0,
        Phase::RampUp => 1,
        Phase::Hold => 2,
        Phase::RampDown => 3,
        Phase::Slip => 4,
        Phase::Close => 5,
    }
}

impl Tracking {
    /// An empty accumulator that classifies times with `reference` (the one the run
    /// tracked, with its seed, so that jittered phase times are the run's own).
    pub fn new(reference: Reference) -> Self {
        Self {
            reference,
            phases: [Sums::default(); 6],
            all: Sums::default(),
            settled_from: f64::INFINITY,
            settled: Sums::default(),
            steps: 0,
            overshoot_max: 0.0,
            overshoot_sum: 0.0,
            open: None,
        }
    }

    /// The same accumulator with the settled part starting at `t` s (none by default).
    pub fn settled_from(self, t: f64) -> Self {
        Self { settled_from: t, ..self }
    }

    /// The reference that classifies the samples.
    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// The phase time `t` (s) belongs to.
    pub fn phase(&self, t: f64) -> Phase {
        self.reference.phase(t)
    }

    /// Add one sample: time `t` (s), the reference position the loop tracked (m) and the
    /// position `y` (m) to judge. Non-finite samples are skipped.
    pub fn add(&mut self, t: f64, reference: f64, y: f64) {
        if !(t.is_finite() && reference.is_finite() && y.is_finite()) {
            return;
        }
        let seg = self.reference.segment(t);
        let e = reference - y;
        if let Some(s) = self.phases.get_mut(index(seg.phase)) {
            s.add(e);
        }
        self.all.add(e);
        if t >= self.settled_from {
            self.settled.add(e);
        }
        match seg.phase {
            Phase::RampUp | Phase::Hold => {
                // The open level of this period: the end of its ramp up, the level of its hold.
                let level = seg.to;
                if self.open.is_some_and(|s| s.period != seg.period) {
                    self.close_step();
                }
                let step = self.open.get_or_insert(OpenStep { period: seg.period, overshoot: 0.0 });
                step.overshoot = step.overshoot.max(y - level);
            }
            _ => self.close_step(),
        }
    }

    fn close_step(&mut self) {
        if let Some(s) = self.open.take() {
            self.steps += 1;
            self.overshoot_max = self.overshoot_max.max(s.overshoot);
            self.overshoot_sum += s.overshoot;
        }
    }

    /// The metrics of the samples so far (a step still open counts).
    ///
    /// See also [`TrackingMetrics::stable`].
    pub fn metrics(&self) -> TrackingMetrics {
        let mut done = self.clone();
        done.close_step();
        let m = |p: Phase| done.phases.get(index(p)).map(Sums::metrics).unwrap_or_default();
        let mean_overshoot = if done.steps > 0 { done.overshoot_sum / done.steps as f64 } else { 0.0 };
        TrackingMetrics {
            engaged: m(Phase::Engaged),
            ramp_up: m(Phase::RampUp),
            hold: m(Phase::Hold),
            ramp_down: m(Phase::RampDown),
            slip: m(Phase::Slip),
            close: m(Phase::Close),
            all: done.all.metrics(),
            settled: done.settled.metrics(),
            step: StepMetrics { steps: done.steps, max_overshoot: done.overshoot_max, mean_overshoot },
        }
    }
}

#[cfg(feature = "std")]
mod std_glue {
    use super::Tracking;
    use crate::error::ParamError;
    use crate::reference::Reference;
    use crate::scenario::Scenario;
    use crate::simulator::SimSample;

    impl Tracking {
        /// An accumulator for runs of `scenario` (its reference configuration and seed),
        /// settled over its last [`SETTLED_WINDOW`](super::SETTLED_WINDOW) s.
        ///
        /// # Errors
        /// An invalid reference configuration.
        pub fn for_scenario(scenario: &Scenario) -> Result<Self, ParamError> {
            let settled = (scenario.duration - super::SETTLED_WINDOW).max(0.0);
            Ok(Self::new(Reference::new(scenario.reference, scenario.seed)?).settled_from(settled))
        }

        /// Add a simulated sample: its reference and its true position.
        pub fn add_sample(&mut self, s: &SimSample) {
            self.add(s.t, s.reference, s.truth.y);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::reference::ReferenceConfig;

    /// Sums of a few exact binary fractions: exact to rounding.
    const EXACT: f64 = 1e-15;

    #[test]
    fn errors_land_in_their_segments() {
        let r = Reference::new(ReferenceConfig::default(), 0).unwrap();
        let mut tr = Tracking::new(r);
        // Engaged at 0.1 s (error 1 mm), ramp up at 0.4 s (2 mm), hold at 1.0 s (-0.5 mm:
        // 0.5 mm overshoot) and at 1.2 s (0.25 mm), slip at 1.75 s (errors 3 and 4 mm).
        tr.add(0.1, 0.0, -1e-3);
        tr.add(0.4, r.at(0.4).0, r.at(0.4).0 - 2e-3);
        tr.add(1.0, 9e-3, 9.5e-3);
        tr.add(1.2, 9e-3, 8.75e-3);
        tr.add(1.75, 1.75e-3, 1.75e-3 - 3e-3);
        tr.add(1.8, 1.0e-3, 1.0e-3 + 4e-3);
        tr.add(f64::NAN, 0.0, 0.0);
        let m = tr.metrics();
        assert_eq!(m.engaged.samples, 1);
        assert!((m.engaged.rms - 1e-3).abs() < EXACT);
        assert!((m.ramp_up.max_abs - 2e-3).abs() < 1e-12);
        assert_eq!(m.hold.samples, 2);
        assert!((m.hold.max_abs - 0.5e-3).abs() < EXACT);
        assert!((m.slip.rms - (12.5f64).sqrt() * 1e-3).abs() < 1e-12);
        assert!((m.slip.max_abs - 4e-3).abs() < EXACT);
        assert_eq!((m.ramp_down.samples, m.close.samples), (0, 0));
        assert_eq!(m.all.samples, 6);
        assert_eq!(m.step.steps, 1);
        assert!((m.step.max_overshoot - 0.5e-3).abs() < 1e-12);
    }

    #[test]
    fn steps_are_counted_per_period() {
        let r = Reference::new(ReferenceConfig::default(), 0).unwrap();
        let mut tr = Tracking::new(r);
        // Two periods: 0.2 mm overshoot in the first, none (0.1 mm short) in the second.
        for (t, y) in [(1.0, 9.2e-3), (1.1, 9.0e-3), (2.5 + 1.0, 8.9e-3)] {
            tr.add(t, 9e-3, y);
        }
        let m = tr.metrics();
        assert_eq!(m.step.steps, 2);
        assert!((m.step.max_overshoot - 0.2e-3).abs() < 1e-12);
        assert!((m.step.mean_overshoot - 0.1e-3).abs() < 1e-12);
        // metrics() does not consume the open step.
        assert_eq!(tr.metrics(), m);
    }

    #[test]
    fn stability_is_judged_on_the_settled_part() {
        let r = Reference::new(ReferenceConfig::default(), 0).unwrap();
        // A 5 mm error while converging, then 1 mm once settled (from 10 s): stable.
        let mut tr = Tracking::new(r).settled_from(10.0);
        tr.add(1.0, 9e-3, 4e-3);
        tr.add(11.0, 9e-3, 8e-3);
        let m = tr.metrics();
        assert_eq!(m.settled.samples, 1);
        assert!((m.settled.max_abs - 1e-3).abs() < 1e-12 && (m.all.max_abs - 5e-3).abs() < 1e-12);
        assert!(m.stable());
        // 2.5 mm once settled: unstable.
        tr.add(12.0, 9e-3, 6.5e-3);
        assert!(!tr.metrics().stable());
        // Without a settled part, every sample counts.
        let mut tr = Tracking::new(r);
        tr.add(1.0, 9e-3, 4e-3);
        assert!(tr.metrics().settled.samples == 0 && !tr.metrics().stable());
        tr = Tracking::new(r);
        tr.add(1.0, 9e-3, 8.5e-3);
        assert!(tr.metrics().stable());
    }
}
