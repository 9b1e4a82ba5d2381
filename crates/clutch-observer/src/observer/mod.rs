//! The discrete-time adaptive observer (docs/design.md §5), full and reduced order.
//!
//! - [`full_order_rhs`] (`full.rs`) and [`reduced_order_rhs`] (`reduced.rs`): the continuous
//!   right-hand sides of the two orders, built on the part they share (`shared.rs`).
//! - `scheme.rs`: one sample interval in `N` Euler sub-steps (`Interval`, `PaperImpulse`,
//!   open-loop prediction).
//! - `state.rs`: the state vector and the `Copy` snapshot.
//! - This file: [`Observer`], which classifies each sample, integrates its interval and
//!   reports the estimate.

mod full;
mod reduced;
mod scheme;
mod shared;
mod state;

pub use full::full_order_rhs;
pub use reduced::reduced_order_rhs;
pub use shared::{observer_rhs, RhsInput};
pub use state::{ObserverState, ObserverVector};

use clutch_model::{Model, Real};

use crate::compensated::Acc;
use crate::config::{Config, Order, ValidConfig};
use crate::error::ConfigError;
use crate::estimate::{Estimate, Sample, Status};
use crate::gating::History;
use crate::input::{check_duties, Expectation, PositionCheck};
use crate::regression::{LeastSquares, Regression, RegressionConstants, RegressionInput, Undo};
use crate::valve_timing::PwmPhase;
use scheme::Scheme;
use state::Integrated;

/// The adaptive observer, full or reduced order, generic over `f32`/`f64`.
///
/// ```
/// use clutch_observer::{Config, Duties, Observer, Sample};
///
/// let mut obs = Observer::new(Config::<f32>::default(), Sample { position: 0.0, duties: Duties::CLOSED })?;
/// let est = obs.update(&Sample { position: 1e-5, duties: Duties { supp: 0.5, ex: 0.0 } });
/// assert!(est.p_hat_a > 1.013e5 && est.status.is_ok());
/// # Ok::<(), clutch_observer::ConfigError>(())
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Observer<T> {
    cfg: Config<T>,
    model: Model<T>,
    scheme: Scheme<T>,
    /// Accepted positions `[-margin, y_max + margin]`, m.
    range: (T, T),
    state: ObserverState<T>,
}

impl<T: Real> Observer<T> {
    /// Validate `config` and start from the first sample: `y_hat` at the measured
    /// position, `v_hat = z_hat = 0`, both chambers at `P_0` for that position's volumes,
    /// `theta_hat`, `D_hat` from the configuration.
    ///
    /// # Errors
    /// An invalid configuration, or a first position that is not finite or in range.
    pub fn new(config: Config<T>, first: Sample<T>) -> Result<Self, ConfigError> {
        Self::from_valid(config.validate()?, first)
    }

    /// Start from a configuration validated earlier.
    ///
    /// # Errors
    /// A first position that is not finite or in range.
    pub fn from_valid(valid: ValidConfig<T>, first: Sample<T>) -> Result<Self, ConfigError> {
        let ValidConfig { cfg, model } = valid;
        let p = model.params();
        let range = cfg.input.range(p.y_max);
        let y0 = first.position;
        if !(y0.is_finite() && y0 >= range.0 && y0 <= range.1) {
            return Err(ConfigError::FirstSample { value: y0.to_f64(), min: range.0.to_f64(), max: range.1.to_f64() });
        }
        let mut history = History::new(cfg.gating.window());
        history.push(y0);
        let integrated = Integrated {
            y_hat: Acc::new(y0),
            v_hat: T::ZERO,
            z_hat: T::ZERO,
            m_hat_a: Acc::new(model.mass_a(p.p_0, y0)),
            m_hat_b: Acc::new(model.mass_b(p.p_0, y0)),
            theta_hat: [Acc::new(cfg.theta0[0]), Acc::new(cfg.theta0[1])],
            d_hat: Acc::new(cfg.d0),
            f_hat: Acc::new(p.f),
            c_scale: [Acc::new(T::ONE), Acc::new(T::ONE)],
            y_prev: y0,
            delta_prev: T::ZERO,
            dy_dt_filtered: T::ZERO,
            speed_filtered: T::ZERO,
            pwm: PwmPhase::default(),
        };
        let scheme = Scheme::new(&cfg, &model);
        let regression = match &scheme.regression {
            Some(c) => Regression::new(c, [cfg.theta0[0], cfg.theta0[1], cfg.d0, p.f], integrated.m_hat_a.get(), y0),
            // Unused: any constants do.
            None => Regression::new(
                &RegressionConstants::new(
                    &LeastSquares::<f64>::default().cast(),
                    T::ONE,
                    cfg.sample_period,
                    ([T::ZERO; 2], [T::ONE; 2], [T::ZERO, T::ONE]),
                ),
                [T::ZERO; 4],
                T::ZERO,
                y0,
            ),
        };
        let mut state =
            ObserverState { integrated, history, regression, settle_left: 0, last: Estimate::default(), samples: 1 };
        let mut obs = Self { cfg, model, scheme, range, state };
        let pressures = obs.pressures(&state.integrated, y0);
        state.last = obs.make_estimate(&state.integrated, y0, pressures, false, Status::default());
        obs.state = state;
        Ok(obs)
    }

    /// The configuration.
    pub fn config(&self) -> &Config<T> {
        &self.cfg
    }

    /// The observer's model.
    pub fn model(&self) -> &Model<T> {
        &self.model
    }

    /// A copy of the complete state.
    pub fn state(&self) -> ObserverState<T> {
        self.state
    }

    /// Continue from a saved state (of an observer with the same configuration).
    pub fn restore(&mut self, state: ObserverState<T>) {
        self.state = state;
    }

    /// The estimate after the last sample.
    pub fn estimate(&self) -> Estimate<T> {
        self.state.last
    }

    /// The chamber pressures `(p_hat_A, p_hat_B)` of `x` at the position `y`.
    fn pressures(&self, x: &Integrated<T>, y: T) -> (T, T) {
        (self.model.pressure_a(x.m_hat_a.get(), y), self.model.pressure_b(x.m_hat_b.get(), y))
    }

    /// The estimate of `x` at the position `y`, with its `pressures` ([`Self::pressures`]).
    fn make_estimate(&self, x: &Integrated<T>, y: T, pressures: (T, T), adapting: bool, status: Status) -> Estimate<T> {
        let v = x.vector();
        let (p_hat_a, p_hat_b) = pressures;
        Estimate {
            y_hat: match self.cfg.order {
                Order::Full => v.y_hat,
                Order::Reduced => y,
            },
            v_hat: v.v_hat,
            z_hat: v.z_hat,
            m_hat_a: v.m_hat_a,
            m_hat_b: v.m_hat_b,
            p_hat_a,
            p_hat_b,
            theta_hat: v.theta_hat,
            d_hat: v.d_hat,
            f_hat: v.f_hat,
            c_scale: v.c_scale,
            adapting,
            status,
        }
    }

    /// Consume one sample and return the estimate at its time.
    ///
    /// Integrates the interval that ended at this sample (docs/design.md §5.1) with the duties
    /// applied during it: classify the sample, integrate its interval, report. Bad input
    /// never panics and never makes the state non-finite: see
    /// [`InputPolicy`](crate::InputPolicy) for what is rejected and what the status says.
    pub fn update(&mut self, sample: &Sample<T>) -> Estimate<T> {
        let policy = self.cfg.input;
        let last = self.state.last.status;
        // The integrated quantities are updated in place; this copy is what a fault rolls
        // back to (one copy per sample: on the Cortex-M4F each is a call of memcpy).
        let before = self.state.integrated;
        let least_squares = self.scheme.regression.is_some();

        // Classify.
        let (duties, duty_check) = check_duties(sample.duties);
        let opening = self.model.mean_opening(duties);
        let y = sample.position;
        let expect = Expectation {
            predicted: before.y_prev + before.v_hat * self.cfg.sample_period,
            misses: last.misses,
            stale: last.stale,
        };
        let check = policy.check_position(y, self.range, expect);

        // The least squares' rollback point, only where they run (the gradient laws leave
        // their state as it was set up: keeping and checking it would cost them for
        // nothing): a sample that pushes into the delay lines keeps what the push
        // overwrites, one that restarts the filters the whole state.
        let regression_before = match (least_squares, check) {
            (false, _) => Rollback::Nothing,
            (true, PositionCheck::Accepted | PositionCheck::Jump) => {
                Rollback::Pushes(self.state.regression.undo_point())
            }
            (true, _) => Rollback::Whole(self.state.regression),
        };
        let x = &mut self.state.integrated;
        let reg = least_squares.then_some(&mut self.state.regression);

        // Integrate.
        let (adapting, y_report) = match check {
            PositionCheck::Accepted => {
                let y0 = x.y_prev;
                let delta = y - y0;
                self.state.history.push(y);
                let adapt = self.cfg.gating.allows(&self.state.history) && self.state.settle_left == 0;
                self.state.settle_left = self.state.settle_left.saturating_sub(1);
                self.scheme.integrate(&self.cfg, &self.model, (x, reg), (y0, delta), opening, adapt);
                x.delta_prev = delta;
                x.y_prev = y;
                if let Some(c) = &self.scheme.regression {
                    // Least squares: the force balance of this sample, then the estimates.
                    let input = RegressionInput { y, p_b: self.model.pressure_b(x.m_hat_b.get(), y) };
                    if let Some([t1, t2, d, f, s]) = self.state.regression.update(c, &self.model, input, adapt) {
                        x.theta_hat[0].set(t1);
                        x.theta_hat[1].set(t2);
                        x.d_hat.set(d);
                        x.f_hat.set(f);
                        x.c_scale[1].set(T::ONE + s);
                    }
                }
                (adapt, y)
            }
            PositionCheck::Reanchored => {
                // After a long dropout the displacement since the last good sample is
                // unknown: predict this interval open-loop and restart from y.
                self.scheme.integrate_open_loop(&self.cfg, &self.model, (x, reg), y, opening, self.range);
                self.state.regression.restart(y);
                if self.cfg.order == Order::Full {
                    x.y_hat.set(y);
                }
                self.state.history.clear();
                self.state.history.push(y);
                self.state.settle_left = policy.settle;
                x.delta_prev = T::ZERO;
                x.y_prev = y;
                (false, y)
            }
            PositionCheck::NonFinite | PositionCheck::OutOfRange | PositionCheck::Jump => {
                let y0 = x.y_prev;
                self.scheme.integrate_open_loop(&self.cfg, &self.model, (x, reg), y0, opening, self.range);
                if let Some(c) = &self.scheme.regression {
                    if check == PositionCheck::Jump {
                        // A plausible position far from the observer's prediction: the
                        // regression, which does not depend on that prediction, filters it
                        // in (a glitch is one sample of a 5 Hz filter) without adapting.
                        let input = RegressionInput { y, p_b: self.model.pressure_b(x.m_hat_b.get(), y) };
                        self.state.regression.update(c, &self.model, input, false);
                    } else {
                        // No position: the filters start again at the next one.
                        let y_next = x.y_prev;
                        self.state.regression.restart(y_next);
                    }
                }
                (false, x.y_prev)
            }
        };

        // Report.
        let misses = if matches!(check, PositionCheck::Accepted | PositionCheck::Reanchored) {
            0
        } else {
            last.misses.saturating_add(1)
        };
        let mut status =
            Status { position: check, duties: duty_check, misses, stale: misses >= policy.stale_after, fault: false };
        self.state.samples = self.state.samples.saturating_add(1);
        // The fault check: every number of the state, and the pressures the estimate reports
        // (a mass near the largest number is finite, its pressure is not).
        let mut pressures = self.pressures(&self.state.integrated, y_report);
        let finite = self.state.integrated.is_finite() && pressures.0 * T::ZERO + pressures.1 * T::ZERO == T::ZERO;
        let y_report = if finite && (!least_squares || self.state.regression.is_finite()) {
            y_report
        } else {
            self.state.integrated = before;
            match regression_before {
                Rollback::Nothing => {}
                Rollback::Pushes(point) => self.state.regression.undo(&point),
                Rollback::Whole(r) => self.state.regression = r,
            }
            status.fault = true;
            pressures = self.pressures(&before, before.y_prev);
            before.y_prev
        };
        let est = self.make_estimate(&self.state.integrated, y_report, pressures, adapting && !status.fault, status);
        self.state.last = est;
        est
    }
}

/// What a fault rolls the least squares back to (`Observer::update`).
enum Rollback<T> {
    /// No least squares.
    Nothing,
    /// A sample that pushes into the delay lines.
    Pushes(Undo<T>),
    /// A sample that restarts the filters.
    Whole(Regression<T>),
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_model::Duties;

    fn sample(position: f64) -> Sample<f64> {
        Sample { position, duties: Duties { supp: 0.3, ex: 0.0 } }
    }

    /// The default observer after a second of a slow stroke (its delay lines hold different
    /// positions, the least squares adapt), and the last position.
    fn stroking() -> (Observer<f64>, f64) {
        let mut y = 2e-3;
        let mut obs = Observer::new(Config::default(), sample(y)).unwrap();
        for _ in 0..1000 {
            y += 1e-6;
            let e = obs.update(&sample(y));
            assert!(!e.status.fault);
        }
        (obs, y)
    }

    /// A sample whose update leaves a number non-finite is rolled back: the least squares'
    /// state, delay lines included, is what it was before the sample, whether the sample
    /// pushed into the delay lines (accepted, or a jump the regression filters in) or
    /// restarted the filters (no position).
    #[test]
    fn a_fault_rolls_the_least_squares_back_whatever_the_sample() {
        let cases = [
            ("accepted", 1e-6, false),
            ("jump", 5e-3, false),
            ("no position", f64::NAN, false),
            ("accepted, the least squares alone non-finite", 1e-6, true),
        ];
        let (start, y) = stroking();
        for (case, next, regression_alone) in cases {
            let mut obs = start;
            if regression_alone {
                // The least squares' open-loop chamber mass at the largest number: their
                // pressure force is infinite, the observer's own state stays finite.
                obs.state.regression.m_open = f64::MAX;
            } else {
                // The observer's chamber mass at the largest number: its pressure is
                // infinite (and, depending on the path, its interval goes non-finite),
                // while the least squares take the sample as they would otherwise.
                obs.state.integrated.m_hat_a.set(f64::MAX);
            }
            let before = obs.state;
            let e = obs.update(&sample(y + next));
            let expected = match case {
                "jump" => PositionCheck::Jump,
                "no position" => PositionCheck::NonFinite,
                _ => PositionCheck::Accepted,
            };
            assert_eq!(e.status.position, expected, "{case}");
            assert!(e.status.fault, "{case}: {e:?}");
            assert!(obs.state.regression == before.regression, "{case}");
            assert!(obs.state.integrated == before.integrated, "{case}");
            // Without the fault the same sample changes the regression (the rollback is
            // not a state that never moved).
            let mut clean = start;
            let kept = clean.state.regression;
            let e = clean.update(&sample(y + next));
            assert!(!e.status.fault && clean.state.regression != kept, "{case}");
        }
    }
}
