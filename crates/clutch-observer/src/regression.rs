//! Adaptation by filtered-regressor least squares: the load weights, the damping, the
//! Coulomb level and the exhaust valve's conductance estimated from the force balance (1)
//! itself, not from the injection error.
//!
//! # Why not the injection error
//!
//! The paper's laws (19)-(20) integrate the injection error `e = dy/dt - v_hat` times a
//! regressor. Three things keep them from finding a truck's parameters:
//!
//! - The chamber-mass injection (18d) answers a force error within tens of milliseconds (at
//!   the 9 mm hold its rate is some 80 1/s against the load law's 8 1/s), so the error the
//!   laws see is mostly gone before they can use it, and at rest the pressure estimate simply
//!   follows whatever `theta_hat` says.
//! - `v_hat` carries the noise of the 1 ms position differences, correlated with the noise
//!   of `e` (the observer filters the one into the other): `v_hat e` has a mean that drives
//!   `D_hat` with the sensor noise alone.
//! - Their gains are fixed: `D_hat` moves only during the ramps, so slowly at the paper's
//!   `gamma_D` that it keeps its initial value for minutes.
//!
//! # The regression
//!
//! Every sample, the force balance of the actuator,
//!
//! ```text
//! M d2y/dt2 + D dy/dt + phi(y)^T theta + F z = A_A p_A - A_B p_B - A_0 P_0        (1), (4), (5)
//! ```
//!
//! is passed, every term of it, through the same second-order low-pass
//! `L(s) = omega^2 / (s + omega)^2` (two first-order stages, exact for a signal held over
//! the sample). Filtering commutes with differencing, so the filtered acceleration and
//! velocity are the second and first centred differences of the filtered position: nothing
//! differentiates the sensor noise beyond the filter's bandwidth, and at 5 Hz the filtered
//! terms carry hundredths of a newton of it. The velocity and the acceleration, being a
//! stationary signal's first and second centred differences, are uncorrelated at the same
//! instant, so the noise does not bias the damping either. All terms are aligned at the
//! middle of the two differences, the sample before the last.
//!
//! The pressure in it is not the observer's estimate (which the mass injection makes agree
//! with `theta_hat`, whatever it is) but an **open-loop prediction**: the chamber-A mass
//! integrated from the valve flows (11) alone, at the measured volumes, in the observer's
//! own sub-steps and with its valve timing ([`ValveTiming`](crate::ValveTiming): spread
//! evenly, the flow of a pulsed valve lags by up to half a PWM period, which the regression
//! reads as damping); chamber B as the observer integrates it (it has no injection). The
//! prediction does not drift: every exhaust to ambient pins its pressure to `P_0`, as it
//! does the truth's, whatever the conductances.
//!
//! The friction state in it is the regression's own: (6) driven by the measured velocity
//! (low-passed over 5 ms), so that nothing in the regression depends on the observer's
//! estimates, which depend on the parameters it estimates. The regression `Y = psi^T x`
//! with `x = (theta_1, theta_2, D, F, s_ex)`, `psi = (L phi_1(y), L phi_2(y), L dy/dt, L z,
//! -L S)` and `Y = L(A_A p_A,open - A_B p_hat_B - A_0 P_0) - M L d2y/dt2` is solved by recursive
//! least squares with forgetting (each variance grows at `1 / memory` between the data,
//! up to its initial value: a direction the data do not excite regains at most its prior
//! uncertainty, so the gain cannot wind up during a long standstill). The recursion is
//! unconstrained; what the observer is given is each estimate clipped to its interval.
//! Holding a parameter at a bound inside the recursion loses what the held steps carried,
//! and a start-up that crossed the bounds could leave every estimate on one
//! (docs/accuracy.md). The estimates replace (19)-(20) and the Coulomb law; the
//! observer's injections and everything else stay as configured.
//!
//! # The exhaust conductance
//!
//! `1 + s_ex` scales the exhaust valve's conductance. The open-loop pressure force is, to
//! first order, `F_open(0) + s_ex S` with `S` its sensitivity to `s_ex`: the difference of a
//! second open-loop prediction, integrated alike with the exhaust 1 % up, from the first,
//! over 0.01. So the nominal prediction stays in `Y` and `-S` is one more regressor. `S` is
//! zero until the exhaust opens and back at zero after every vent, where both predictions
//! reach `P_0`. The observer's exhaust flow (18d) takes the estimate. The supply valve's
//! conductance is not estimated: it trades with the scale of the load (below).
//!
//! # What it converges to
//!
//! On an exact model the truth. Where the valve conductances differ from the nominal ones,
//! the exhaust's is found, and the other parameters are those that make the nominal supply
//! valve agree with the motion: from position and duties alone, the scale of the pressure
//! above ambient and the scale of the load curve cannot be told apart (docs/accuracy.md),
//! and the nominal supply conductance is the only anchor of that scale. Outside
//! Proposition 1: the boundedness property test covers it.

use clutch_model::{Model, Opening, Real};

use crate::error::{check_range, ConfigError};
use crate::ring::{Mark, Ring};

/// Number of parameters of the regression with a prior of their own in
/// [`LeastSquares::prior`]: `theta_1`, `theta_2`, `D`, `F` (the exhaust's has
/// [`LeastSquares::exhaust_prior`]).
pub const REGRESSION_PARAMS: usize = 4;

/// Parameters the regression estimates in all: the four and the exhaust conductance's
/// relative error `s_ex` (its scale is `1 + s_ex`), if [`LeastSquares::exhaust_prior`] is
/// positive.
const EST: usize = REGRESSION_PARAMS + 1;

/// Scale of each parameter inside the regression (so that the covariance is of order 1 in
/// every direction): `theta_i` as they are (a unit is 400 N on the plateau), `D` in
/// 1000 N s/m, `F` in 100 N, `s_ex` in percent.
const PARAM_SCALE: [f64; EST] = [1.0, 1.0, 1000.0, 100.0, 0.01];

/// Relative step of the exhaust conductance in the perturbed open-loop prediction, whose
/// difference from the nominal one over the step is the sensitivity regressor of `s_ex`.
const ETA: f64 = 0.01;

/// Interval of `s_ex`: the exhaust conductance within 20 % of the nominal one (four times
/// the spread of the `truck` family).
pub const EXHAUST_RANGE: f64 = 0.2;

/// Half-width of the centred difference that moves the regression's LuGre state, samples:
/// its displacement per sample at `t_(k-N)` is `(y_k - y_(k-2N-1)) / (2N + 1)`, the step of a
/// moving average of `2N + 1` samples centred there. With N = 33 (67 ms) the 0.028 m/s noise
/// of a 1 ms difference falls to 0.4 mm/s and vibration above 15 Hz to a sixth or less,
/// well below the slowest ramp (the slip, 3.1 mm/s). The regression works N samples in the
/// past, every term delayed alike, so nothing is out of step.
const DELAY: usize = 33;

/// Positions kept: the centred difference spans `2 N + 2` of them.
const SPAN: usize = 2 * DELAY + 2;

/// Time constant of the running estimate of the position noise, s.
const NOISE_TIME: f64 = 5.0;

/// Largest half-width the delay lines hold, samples.
pub const MAX_SMOOTHING: u16 = DELAY as u16;

/// Settings of the filtered-regressor least squares (module docs).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(default, deny_unknown_fields, bound(deserialize = "T: serde::Deserialize<'de>, LeastSquares<T>: Default"))
)]
pub struct LeastSquares<T> {
    /// Corner of the regression filter `omega / (2 pi)`, Hz. Default 10 Hz: below the PWM
    /// frequency and the sensor's noise and vibration, above the reference's ramps. Chosen
    /// with the exhaust estimated on seeds 1-16 of `truck-mismatch`, `truck` and `realistic`
    /// among 7, 8.5, 10, 12, 15 and 20 Hz (with `settle` 3 and 4): at 7 Hz the sensor noise
    /// biases the exhaust estimate through the friction regressor (docs/accuracy.md).
    pub bandwidth: T,
    /// Memory of the exponential forgetting, s (the forgetting factor per sample is
    /// `1 - Ts / memory`). Default 30 s: a dozen cycles of the reference, short against
    /// wear.
    pub memory: T,
    /// Standard deviation of the regression's residual, N: what the model does not explain
    /// (the PWM ripple and timing the mean-value valves miss). Sets the weight of the data
    /// against the initial uncertainty. Default 20 N.
    pub residual: T,
    /// Initial standard deviations of `theta_1`, `theta_2`, `D` (N s/m) and `F` (N): how far
    /// from `theta0`, `D0` and the nominal `F` the truth may be. Default 10, 10, 5000, 300.
    pub prior: [T; REGRESSION_PARAMS],
    /// Initial standard deviation of the exhaust conductance's relative error `s_ex`
    /// (dimensionless); 0 keeps the nominal exhaust conductance. Default 0.01: the data
    /// outweigh it within a few cycles (0.005 to 0.05 give the same Table V to 0.05 kPa on
    /// seeds 1-16 of `truck`, `truck-mismatch` and `realistic`), and it keeps the first
    /// strokes, which carry little information, from throwing the estimate far (with 0.05
    /// the f32 and f64 reduced-order observers on `clean` took 42 s to agree again). Its
    /// regressor is the sensitivity of the open-loop pressure force to
    /// the exhaust conductance, from a second open-loop prediction with that conductance 1 %
    /// up; the observer's exhaust flow (18d) is scaled by `1 + s_ex`, projected onto
    /// `[-0.2, 0.2]`. The supply conductance is not estimated: from position and duties it
    /// is not separable from the scale of the load curve (docs/accuracy.md).
    pub exhaust_prior: T,
    /// Also estimate the Coulomb level `F` (the nominal `F` otherwise). Default on.
    pub coulomb: bool,
    /// Largest half-width `N` of the centred difference that drives the regression's
    /// friction state, samples (at most [`MAX_SMOOTHING`]); the regression lags the samples
    /// by as many. Default 33 (67 ms).
    pub smoothing: u16,
    /// The noise the smoothed velocity may keep, m/s: the half-width actually used is the
    /// smallest (of at least one sample) that brings the measured position noise down to
    /// it, so that an exact sensor keeps the friction state exact and a noisy one averages
    /// over up to `smoothing` samples. Default 0.5 mm/s, a sixth of the slowest ramp.
    pub speed_noise: T,
    /// The friction state holds while the smoothed speed is below this many standard
    /// deviations of its noise (a dead band of 0 on an exact sensor). Default 3.
    pub rest_sigmas: T,
    /// Update the estimates only while the piston slides (the smoothed speed beyond the
    /// dead band), where the friction state is known; at rest it is whatever presliding
    /// left. Default on.
    pub sliding_only: bool,
    /// With `sliding_only`: how long the piston must have slid before a sample counts, in
    /// time constants of one filter stage (`1 / omega`), so that nothing the filters still
    /// remember was a friction transition. Default 4 (64 ms at 10 Hz).
    pub settle: T,
    /// Interval of `F_hat`, N. Default 0.5 to 2 times the nominal level... set by
    /// [`Config::default`](crate::Config): here 150 to 600 N.
    pub f_range: [T; 2],
}

impl Default for LeastSquares<f32> {
    /// The robust choice (see the `f64` impl) rounded to `f32`.
    fn default() -> Self {
        LeastSquares::<f64>::default().cast()
    }
}

impl Default for LeastSquares<f64> {
    /// The robust choice: the settings `Config::default()` adapts with (each field's doc gives
    /// its value and why). The paper has no least squares: `Config::paper()` adapts by the
    /// gradient laws (19)-(20) instead.
    fn default() -> Self {
        Self {
            bandwidth: 10.0,
            memory: 30.0,
            residual: 20.0,
            prior: [10.0, 10.0, 5000.0, 300.0],
            coulomb: true,
            smoothing: 33,
            speed_noise: 5e-4,
            rest_sigmas: 3.0,
            sliding_only: true,
            settle: 4.0,
            f_range: [150.0, 600.0],
            exhaust_prior: 0.01,
        }
    }
}

impl<T: Real> LeastSquares<T> {
    /// The same settings in another float type.
    pub fn cast<U: Real>(&self) -> LeastSquares<U> {
        let c = |x: T| U::from_f64(x.to_f64());
        LeastSquares {
            bandwidth: c(self.bandwidth),
            memory: c(self.memory),
            residual: c(self.residual),
            prior: self.prior.map(c),
            coulomb: self.coulomb,
            smoothing: self.smoothing,
            speed_noise: c(self.speed_noise),
            rest_sigmas: c(self.rest_sigmas),
            sliding_only: self.sliding_only,
            settle: c(self.settle),
            f_range: [c(self.f_range[0]), c(self.f_range[1])],
            exhaust_prior: c(self.exhaust_prior),
        }
    }

    /// Check the settings: bandwidth 0.01 to 100 Hz, memory 0.1 s to a day, residual and
    /// prior positive, the `F` interval increasing within 1e5 N.
    ///
    /// # Errors
    /// The first setting outside its range, named.
    pub fn validate(&self) -> Result<(), ConfigError> {
        check_range("adaptation.bandwidth", self.bandwidth, 0.01, 100.0)?;
        check_range("adaptation.memory", self.memory, 0.1, 86_400.0)?;
        check_range("adaptation.residual", self.residual, 1e-6, 1e6)?;
        check_range("adaptation.speed_noise", self.speed_noise, 1e-6, 1.0)?;
        check_range("adaptation.rest_sigmas", self.rest_sigmas, 0.0, 100.0)?;
        check_range("adaptation.settle", self.settle, 0.0, 100.0)?;
        check_range("adaptation.smoothing", T::from_u32(u32::from(self.smoothing)), 1.0, f64::from(MAX_SMOOTHING))?;
        const FIELDS: [&str; REGRESSION_PARAMS] =
            ["adaptation.prior[0]", "adaptation.prior[1]", "adaptation.prior[2]", "adaptation.prior[3]"];
        for (field, p) in FIELDS.into_iter().zip(self.prior) {
            check_range(field, p, 1e-9, 1e9)?;
        }
        check_range("adaptation.exhaust_prior", self.exhaust_prior, 0.0, 0.5)?;
        check_range("adaptation.f_range[0]", self.f_range[0], 0.0, 1e5)?;
        check_range("adaptation.f_range[1]", self.f_range[1], self.f_range[0].to_f64(), 1e5)?;
        Ok(())
    }
}

/// Signals the regression filters besides the position.
const SIGNALS: usize = 5;

/// A second-order low-pass of two identical first-order stages, per sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct LowPass<T> {
    a: T,
    b: T,
}

impl<T: Real> LowPass<T> {
    fn at(x: T) -> Self {
        Self { a: x, b: x }
    }

    /// `a · 0 + b · 0`: a zero if both stages are finite, NaN otherwise.
    #[inline(always)]
    fn zero(&self) -> T {
        self.a * T::ZERO + self.b * T::ZERO
    }

    /// One sample with input `u` held, stage gain `g = 1 - exp(-omega Ts)`; the output.
    #[inline]
    fn step(&mut self, u: T, g: T) -> T {
        self.a += g * (u - self.a);
        self.b += g * (self.a - self.b);
        self.b
    }
}

/// The running state of the regression (in the observer's `Copy` state).
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(
    feature = "serde",
    serde(bound(serialize = "T: Real + serde::Serialize", deserialize = "T: Real + serde::Deserialize<'de>"))
)]
pub(crate) struct Regression<T> {
    /// The open-loop chamber-A mass, kg.
    pub(crate) m_open: T,
    /// The same with the exhaust conductance (1 + ETA) times nominal, kg (while `s_ex` is
    /// estimated; equal to `m_open` otherwise).
    m_open_s: T,
    /// The last N + 1 sensitivities of the open-loop pressure force to `s_ex`, N.
    forces_s: Ring<T, { DELAY + 1 }>,
    /// The regression's own LuGre state (6), at the regression's instant `N` samples back,
    /// driven by the centred difference of the measured position.
    z: T,
    /// Samples seen in all (the noise estimate's count; never restarted).
    observed: u32,
    /// Samples since the friction state last was in transition (`|z| < 0.99`).
    sliding_for: u32,
    /// Running estimate of the position noise's variance, m^2: the mean square of the
    /// second difference over 6 (the signal's own second difference is some 1 um at most,
    /// against 50 um of a 0.02 mm noise).
    noise: T,
    /// The last `2 N + 2` measured positions, m.
    positions: Ring<T, SPAN>,
    /// The last `N + 1` open-loop pressure forces, N.
    forces: Ring<T, { DELAY + 1 }>,
    /// Filtered position at this sample and the two before, m.
    y: [T; 3],
    y_filter: LowPass<T>,
    /// Filters of `phi_1`, `phi_2`, `z` and the pressure force.
    filters: [LowPass<T>; SIGNALS],
    /// Their outputs at the previous sample (the regression's instant).
    previous: [T; SIGNALS],
    /// Samples filtered since the last (re)start: the regression waits until the filters
    /// have forgotten their start.
    warm: u32,
    /// Estimates in regression units (`PARAM_SCALE`).
    x: [T; EST],
    /// Their information matrix (the inverse of the covariance), in the same units.
    p: [[T; EST]; EST],
}

/// The sum of `v * 0` over `values`: a zero if every value is finite, NaN otherwise.
#[inline(always)]
fn zero_sum<T: Real>(values: &[T]) -> T {
    let mut zero = T::ZERO;
    for &v in values {
        zero += v * T::ZERO;
    }
    zero
}

/// A rollback point of the regression ([`Regression::undo_point`]).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Undo<T> {
    m_open: T,
    m_open_s: T,
    forces_s: Mark<T>,
    z: T,
    observed: u32,
    sliding_for: u32,
    noise: T,
    positions: Mark<T>,
    forces: Mark<T>,
    y: [T; 3],
    y_filter: LowPass<T>,
    filters: [LowPass<T>; SIGNALS],
    previous: [T; SIGNALS],
    warm: u32,
    x: [T; EST],
    p: [[T; EST]; EST],
}

/// Constants of the regression, computed once.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct RegressionConstants<T> {
    /// Stage gain of the filters.
    g: T,
    /// Forgetting factor per sample.
    lambda: T,
    /// Residual variance, N^2.
    r: T,
    /// Prior information of each parameter (the inverse of its initial variance),
    /// regression units: the floor of the information matrix.
    p0: [T; EST],
    /// Whether each parameter is estimated.
    active: [bool; EST],
    /// Whether `s_ex` is (the perturbed prediction runs only then).
    exhaust: bool,
    scale: [T; EST],
    /// `1 / Ts`, `1 / Ts^2`.
    inv_ts: T,
    inv_ts2: T,
    /// Samples before the regression starts: five time constants of the filter.
    warm_up: u32,
    /// `K_z / F` of the nominal model, 1/m.
    kz_over_f: T,
    /// Whether the estimates move only while the piston slides.
    sliding_only: bool,
    /// The regression's delay and the largest half-width, samples.
    half: usize,
    /// `sqrt(2) / (Ts speed_noise)`: the smoothed span (in samples) that brings a position
    /// noise `sigma` down to `speed_noise` is `sigma` times this.
    span_per_noise: T,
    /// `rest_sigmas sqrt(2)`: the dead band, as a displacement per sample, is this times
    /// the position noise over the span.
    rest_factor: T,
    /// Gain per sample of the running noise estimate.
    noise_gain: T,
    /// Samples the filters remember (three time constants of one stage).
    memory_samples: u32,
    /// Projection interval of each parameter, SI.
    lo: [T; EST],
    hi: [T; EST],
}

impl<T: Real> RegressionConstants<T> {
    pub(crate) fn new(ls: &LeastSquares<T>, kz_over_f: T, ts: T, bounds: ([T; 2], [T; 2], [T; 2])) -> Self {
        let omega = T::from_f64(core::f64::consts::TAU) * ls.bandwidth;
        let g = T::ONE - (-(omega * ts)).exp();
        let lambda = T::ONE - ts / ls.memory;
        let scale = PARAM_SCALE.map(T::from_f64);
        // The prior information 1 / prior^2 of each parameter (regression units); a parameter
        // that is not estimated keeps a unit information and a zero regressor (rls).
        let active = [true, true, true, ls.coulomb, ls.exhaust_prior > T::ZERO];
        let p0 = core::array::from_fn(|i| {
            let sd = if i < REGRESSION_PARAMS { ls.prior.get(i).copied().unwrap_or(T::ONE) } else { ls.exhaust_prior };
            let s = sd / scale.get(i).copied().unwrap_or(T::ONE);
            if active.get(i).copied().unwrap_or(false) {
                T::ONE / (s * s)
            } else {
                T::ONE
            }
        });
        // The delay line filled and five time constants of one stage, or the noise estimate's
        // first second, whichever is longer, in samples.
        let filters = (T::from_f64(5.0) / (omega * ts)).round_i32().max(2) as u32 + 2 * u32::from(ls.smoothing) + 2;
        let warm_up = filters.max((T::ONE / ts).round_i32().max(1) as u32);
        let (th_lo, th_hi) = (bounds.0, bounds.1);
        let (d_lo, d_hi) = (bounds.2[0], bounds.2[1]);
        Self {
            g,
            lambda,
            r: ls.residual * ls.residual,
            p0,
            active,
            exhaust: ls.exhaust_prior > T::ZERO,
            scale,
            inv_ts: T::ONE / ts,
            inv_ts2: T::ONE / (ts * ts),
            warm_up,
            kz_over_f,
            sliding_only: ls.sliding_only,
            half: usize::from(ls.smoothing).min(DELAY),
            span_per_noise: T::from_f64(core::f64::consts::SQRT_2) / (ts * ls.speed_noise),
            rest_factor: ls.rest_sigmas * T::from_f64(core::f64::consts::SQRT_2),
            noise_gain: T::ONE - (-(ts / T::from_f64(NOISE_TIME))).exp(),
            memory_samples: (ls.settle / (omega * ts)).round_i32().max(0) as u32,
            lo: [th_lo[0], th_lo[1], d_lo, ls.f_range[0], T::from_f64(-EXHAUST_RANGE)],
            hi: [th_hi[0], th_hi[1], d_hi, ls.f_range[1], T::from_f64(EXHAUST_RANGE)],
        }
    }
}

/// What the regression is fed at the end of each accepted sample.
#[derive(Debug, Clone, Copy)]
pub(crate) struct RegressionInput<T> {
    /// Measured position, m.
    pub(crate) y: T,
    /// The chamber-B pressure estimate, Pa (chamber B has no injection: an open-loop
    /// prediction from the measured positions).
    pub(crate) p_b: T,
}

impl<T: Real> Regression<T> {
    /// Start with the estimates `x0 = (theta_1, theta_2, D, F)` and the mass of chamber A
    /// `m_a` (kg) at position `y` (m).
    pub(crate) fn new(c: &RegressionConstants<T>, x0: [T; REGRESSION_PARAMS], m_a: T, y: T) -> Self {
        let mut p = [[T::ZERO; EST]; EST];
        for (i, (row, p0)) in p.iter_mut().zip(c.p0).enumerate() {
            if let Some(d) = row.get_mut(i) {
                *d = p0;
            }
        }
        Self {
            m_open: m_a,
            m_open_s: m_a,
            forces_s: Ring::filled(T::ZERO),
            z: T::ZERO,
            noise: T::ZERO,
            sliding_for: 0,
            observed: 0,
            positions: Ring::filled(y),
            forces: Ring::filled(T::ZERO),
            y: [y; 3],
            y_filter: LowPass::at(y),
            filters: [LowPass::at(T::ZERO); SIGNALS],
            previous: [T::ZERO; SIGNALS],
            warm: 0,
            x: core::array::from_fn(|i| {
                x0.get(i).copied().unwrap_or(T::ZERO) / c.scale.get(i).copied().unwrap_or(T::ONE)
            }),
            p,
        }
    }

    /// True if every number of the state is finite (a product with zero per number, as
    /// `Integrated::is_finite`). One plain loop per array: the chained iterator this
    /// replaces spent some 18 instructions per number on a Cortex-M4F, most of the check's
    /// cost (the decision is the same: a sum of zeros is a zero in any order, and a NaN
    /// stays a NaN).
    pub(crate) fn is_finite(&self) -> bool {
        let zero = zero_sum(&self.x)
            + zero_sum(&self.y)
            + zero_sum(&self.previous)
            + zero_sum(self.positions.stored())
            + zero_sum(self.forces.stored())
            + zero_sum(self.forces_s.stored())
            + self.m_open_s * T::ZERO
            + self.p.iter().fold(self.z * T::ZERO + self.m_open * T::ZERO, |acc, row| acc + zero_sum(row))
            + self.filters.iter().fold(self.y_filter.zero() + self.noise * T::ZERO, |acc, f| acc + f.zero());
        zero == T::ZERO
    }

    /// One sub-step of the open-loop chamber-A mass: `dm/dt = w_v(p, u)` (11) at the
    /// measured volume of position `y`, with the sub-step's valve openings (those the
    /// observer's flows use, [`ValveTiming`](crate::ValveTiming)), without injection; the
    /// observer's supply scale (`supply_scale`, 1 unless adapted) is applied as in (18d), the
    /// exhaust conductance is the nominal one. While `s_ex` is estimated, the same for the
    /// perturbed prediction with the exhaust conductance `1 + ETA` times nominal.
    #[inline(always)]
    pub(crate) fn substep(
        &mut self,
        c: &RegressionConstants<T>,
        model: &Model<T>,
        y: T,
        opening: Opening<T>,
        supply_scale: T,
        h: T,
    ) {
        let rt_v = model.rt() / model.volume_a(y);
        let p_a = rt_v * self.m_open;
        let [c_supp, c_ex] = model.valve_conductances();
        let k_supp = supply_scale * c_supp * opening.supp;
        let k_ex = c_ex * opening.ex;
        let mut w_supp = T::ZERO;
        if opening.supp > T::ZERO {
            w_supp = k_supp * model.supply_root(p_a);
        }
        let mut w = w_supp;
        if opening.ex > T::ZERO {
            w -= k_ex * model.exhaust_root(p_a);
        }
        self.m_open = (self.m_open + h * w).at_least(T::ZERO);
        if c.exhaust {
            // The supply flow at the nominal prediction's pressure: its change with the
            // pressure (under 0.1 % per kPa below 5 bar) is left out of the sensitivity,
            // and a sub-step without the exhaust costs no root.
            let mut w_s = w_supp;
            if opening.ex > T::ZERO {
                w_s -= (k_ex * T::from_f64(1.0 + ETA)) * model.exhaust_root(rt_v * self.m_open_s);
            }
            self.m_open_s = (self.m_open_s + h * w_s).at_least(T::ZERO);
        }
    }

    /// What an update ([`Regression::update`], one push into each delay line) and the
    /// sub-steps before it change, to take them back with [`Regression::undo`] after a fault:
    /// every number but the delay lines, whose pushes are taken back from their marks. A
    /// third of the state's size: the copy of the whole state cost some 330 instructions per
    /// sample on a Cortex-M4F. Not for a sample that restarts the filters (which refills a
    /// delay line): that rollback needs the whole state.
    pub(crate) fn undo_point(&self) -> Undo<T> {
        // Every field named: one added to the state must be added here too.
        let Self {
            m_open,
            m_open_s,
            forces_s,
            z,
            observed,
            sliding_for,
            noise,
            positions,
            forces,
            y,
            y_filter,
            filters,
            previous,
            warm,
            x,
            p,
        } = self;
        Undo {
            m_open: *m_open,
            m_open_s: *m_open_s,
            forces_s: forces_s.mark(),
            z: *z,
            observed: *observed,
            sliding_for: *sliding_for,
            noise: *noise,
            positions: positions.mark(),
            forces: forces.mark(),
            y: *y,
            y_filter: *y_filter,
            filters: *filters,
            previous: *previous,
            warm: *warm,
            x: *x,
            p: *p,
        }
    }

    /// The state at `point`, provided at most one update and its sub-steps came after it.
    pub(crate) fn undo(&mut self, point: &Undo<T>) {
        // Every field named, as in `undo_point`: one left out is an unused variable.
        let Undo {
            m_open,
            m_open_s,
            forces_s,
            z,
            observed,
            sliding_for,
            noise,
            positions,
            forces,
            y,
            y_filter,
            filters,
            previous,
            warm,
            x,
            p,
        } = *point;
        self.m_open = m_open;
        self.m_open_s = m_open_s;
        self.forces_s.rewind(forces_s);
        self.z = z;
        self.observed = observed;
        self.sliding_for = sliding_for;
        self.noise = noise;
        self.positions.rewind(positions);
        self.forces.rewind(forces);
        self.y = y;
        self.y_filter = y_filter;
        self.filters = filters;
        self.previous = previous;
        self.warm = warm;
        self.x = x;
        self.p = p;
    }

    /// Restart the filters at the present signals (after a dropout: the samples missed
    /// leave them meaningless); the estimates and their covariance are kept.
    pub(crate) fn restart(&mut self, y: T) {
        self.y = [y; 3];
        self.y_filter = LowPass::at(y);
        self.positions = Ring::filled(y);
        self.warm = 0;
    }

    /// One accepted sample: filter the terms of (1) and, once warm and if `adapt`, update the
    /// estimates. Returns the estimates `(theta_1, theta_2, D, F, s_ex)` within their
    /// intervals, SI, if they moved ([`Regression::rls`]).
    pub(crate) fn update(
        &mut self,
        c: &RegressionConstants<T>,
        model: &Model<T>,
        input: RegressionInput<T>,
        adapt: bool,
    ) -> Option<[T; EST]> {
        let p = model.params();
        let p_a = model.pressure_a(self.m_open, input.y);
        let f_open = model.pressure_force(p_a, input.p_b);
        self.forces.push(f_open);
        let sensitivity = if c.exhaust {
            // The two forces differ only by the pressure of chamber A.
            (model.pressure_a(self.m_open_s, input.y) - p_a) * (p.a_a * T::from_f64(1.0 / ETA))
        } else {
            T::ZERO
        };
        self.forces_s.push(sensitivity);
        self.positions.push(input.y);
        // The regression's instant is N samples back: its position and force, and the
        // friction state (6) there, driven by the centred difference around it (the |dy| z
        // part integrated exactly over the displacement of one sample).
        let (y, force) = (self.positions.get(c.half), self.forces.get(c.half));
        let sensitivity = self.forces_s.get(c.half);
        // The position noise, and the narrowest span around the regression's instant that
        // brings it down to `speed_noise` (odd, at most the delay line's).
        let d2 = self.positions.get(0) - T::TWO * self.positions.get(1) + self.positions.get(2);
        // A running mean over the first samples, then an exponential one.
        self.observed = self.observed.saturating_add(1);
        let gain = (T::ONE / T::from_u32(self.observed)).at_least(c.noise_gain);
        self.noise += gain * (d2 * d2 * T::from_f64(1.0 / 6.0) - self.noise);
        let sigma = self.noise.sqrt();
        let n = ((sigma * c.span_per_noise - T::ONE) * T::HALF).round_i32().max(1).min(c.half as i32) as usize;
        let span = T::from_u32(2 * n as u32 + 1);
        let step = (self.positions.get(c.half - n) - self.positions.get(c.half + n + 1)) / span;
        // At rest (below the dead band) the state holds, as the truth's presliding state does
        // while the noise moves the measurement.
        let sliding = step.abs() > c.rest_factor * sigma / span;
        if sliding {
            let k = c.kz_over_f * step;
            self.z = (self.z * (-(k.abs())).exp() + k).limit(-T::ONE, T::ONE);
        }
        // Sliding for as long as the filters remember: every term in their memory has the
        // friction at its Coulomb level, where the friction state is known exactly.
        self.sliding_for =
            if sliding && self.z.abs() > T::from_f64(0.99) { self.sliding_for.saturating_add(1) } else { 0 };
        let settled = self.sliding_for > c.memory_samples;
        let adapt = adapt && (settled || !c.sliding_only);
        let phi = model.basis().phi(y);
        let signals = [phi[0], phi[1], self.z, force, sensitivity];
        let mut now = [T::ZERO; SIGNALS];
        for ((f, s), o) in self.filters.iter_mut().zip(signals).zip(now.iter_mut()) {
            *o = f.step(s, c.g);
        }
        let [y0, y1, _] = self.y;
        self.y = [self.y_filter.step(y, c.g), y0, y1];
        let previous = core::mem::replace(&mut self.previous, now);
        self.warm = self.warm.saturating_add(1);
        if adapt && self.warm > c.warm_up {
            // Centred at the sample before the last: filtered velocity and acceleration.
            let [ya, yb, yc] = self.y;
            let velocity = (ya - yc) * (T::HALF * c.inv_ts);
            let acceleration = ((ya - yb) - (yb - yc)) * c.inv_ts2;
            let [l1, l2, lz, lf, ls] = previous;
            // Regressors in the scaled units: psi_i * scale_i.
            let [k0, k1, k2, k3, k4] = c.scale;
            let psi = [l1 * k0, l2 * k1, velocity * k2, lz * k3, -(ls * k4)];
            let mut target = lf - p.m * acceleration;
            // A parameter that is not estimated: its term moves to the target, its regressor
            // is zero.
            let mut used = [T::ZERO; EST];
            for (((u, psi_i), x_i), on) in used.iter_mut().zip(psi).zip(self.x).zip(c.active) {
                if on {
                    *u = psi_i;
                } else {
                    target -= psi_i * x_i;
                }
            }
            return self.rls(c, used, target);
        }
        None
    }

    /// Recursive least squares in information form on `target = psi^T x` (module docs):
    ///
    /// ```text
    /// R <- lambda R + (1 - lambda) R_0 + psi psi^T / r,    x <- x + R^-1 psi (target - psi^T x) / r
    /// ```
    ///
    /// the exact least-squares update of a cost that forgets old data at `1 / memory` and
    /// keeps the prior information `R_0 = diag(1 / prior^2)` anchored at the present
    /// estimate: in a direction the data stop exciting the information falls back to `R_0`
    /// (the gain never exceeds the initial one) and the estimate stays where it is. A
    /// parameter that is not estimated has a zero regressor: its estimate never moves.
    /// Returns the estimates within their intervals ([`Regression::projected`]), SI; `None`
    /// (nothing changed) if the information is not positive definite.
    fn rls(&mut self, c: &RegressionConstants<T>, psi: [T; EST], target: T) -> Option<[T; EST]> {
        let inv_r = T::ONE / c.r;
        let keep = T::ONE - c.lambda;
        // The upper triangle, mirrored (the same numbers as the full loop: the update is
        // symmetric term by term).
        for i in 0..EST {
            let psi_i = psi.get(i).copied().unwrap_or(T::ZERO);
            for j in i..EST {
                let floor = if i == j { c.p0.get(i).copied().unwrap_or(T::ZERO) } else { T::ZERO };
                let psi_j = psi.get(j).copied().unwrap_or(T::ZERO);
                let Some(rij) = self.p.get_mut(i).and_then(|row| row.get_mut(j)) else { continue };
                *rij = c.lambda * *rij + keep * floor + psi_i * psi_j * inv_r;
                let v = *rij;
                if let Some(rji) = self.p.get_mut(j).and_then(|row| row.get_mut(i)) {
                    *rji = v;
                }
            }
        }
        // The step of the unconstrained least squares: the estimate stays the minimiser of
        // the cost whatever the intervals, so that a start-up that carries it outside (the
        // first strokes carry little information) is undone by the data that follow, as if
        // the intervals were not there.
        let error = (target - dot(&psi, &self.x)) * inv_r;
        let l = cholesky(&self.p)?;
        let u = solve_factored(&l, psi);
        for ((x, ui), on) in self.x.iter_mut().zip(u).zip(c.active) {
            if on {
                *x += ui * error;
            }
        }
        Some(self.projected(c))
    }

    /// The estimates within their intervals, SI: each unconstrained estimate clipped to its
    /// interval. The unconstrained ones are first kept within ten widths of each interval
    /// either side, a guard against numbers that mean nothing, that data within the model's
    /// range never reach. Clipping is continuous in the estimates, so f32 and f64 agree to
    /// their rounding. Refitting the parameters coupled with a clipped one (the minimiser of
    /// the cost over the box) was tried: a greedy refit gave the same Table V as clipping on
    /// seeds 1-16, and the exact minimiser cost some 650 Cortex-M4F instructions more in every
    /// sample with a parameter outside, its largest update over the goal of 5000
    /// (docs/design.md §5.7). A parameter that is not estimated is as it started.
    fn projected(&mut self, c: &RegressionConstants<T>) -> [T; EST] {
        let mut out = [T::ZERO; EST];
        for ((((o, x), (lo, hi)), s), on) in
            out.iter_mut().zip(self.x.iter_mut()).zip(c.lo.iter().zip(c.hi)).zip(c.scale).zip(c.active)
        {
            let v = *x * s;
            *o = v;
            if on && !(v >= *lo && v <= hi) {
                let width = T::from_f64(10.0) * (hi - *lo);
                if v < *lo - width {
                    *x = (*lo - width) / s;
                } else if v > hi + width {
                    *x = (hi + width) / s;
                }
                *o = v.limit(*lo, hi);
            }
        }
        out
    }
}

/// The Cholesky factor `L` of a symmetric positive definite `R` (`R = L L^T`); `None` if
/// `R` is not positive definite.
fn cholesky<T: Real>(r: &[[T; EST]; EST]) -> Option<[[T; EST]; EST]> {
    let at = |m: &[[T; EST]; EST], i: usize, j: usize| m.get(i).and_then(|row| row.get(j)).copied().unwrap_or(T::ZERO);
    let mut l = [[T::ZERO; EST]; EST];
    for j in 0..EST {
        let mut d = at(r, j, j);
        for k in 0..j {
            let x = at(&l, j, k);
            d -= x * x;
        }
        if !(d > T::ZERO) {
            return None;
        }
        let ljj = d.sqrt();
        if let Some(x) = l.get_mut(j).and_then(|row| row.get_mut(j)) {
            *x = ljj;
        }
        let inv = T::ONE / ljj;
        for i in (j + 1)..EST {
            let mut s = at(r, i, j);
            for k in 0..j {
                s -= at(&l, i, k) * at(&l, j, k);
            }
            if let Some(x) = l.get_mut(i).and_then(|row| row.get_mut(j)) {
                *x = s * inv;
            }
        }
    }
    Some(l)
}

/// The solution `u` of `L L^T u = v` for the Cholesky factor `L` (the two triangular
/// solves).
fn solve_factored<T: Real>(l: &[[T; EST]; EST], v: [T; EST]) -> [T; EST] {
    let at = |m: &[[T; EST]; EST], i: usize, j: usize| m.get(i).and_then(|row| row.get(j)).copied().unwrap_or(T::ZERO);
    // L w = v
    let mut w = v;
    for i in 0..EST {
        let mut s = w.get(i).copied().unwrap_or(T::ZERO);
        for k in 0..i {
            s -= at(l, i, k) * w.get(k).copied().unwrap_or(T::ZERO);
        }
        if let Some(x) = w.get_mut(i) {
            *x = s / at(l, i, i);
        }
    }
    // L^T u = w
    let mut u = w;
    for i in (0..EST).rev() {
        let mut s = u.get(i).copied().unwrap_or(T::ZERO);
        for k in (i + 1)..EST {
            s -= at(l, k, i) * u.get(k).copied().unwrap_or(T::ZERO);
        }
        if let Some(x) = u.get_mut(i) {
            *x = s / at(l, i, i);
        }
    }
    u
}

/// The solution `u` of `R u = v` for a symmetric positive definite `R`; `None` if `R` is
/// not positive definite.
#[cfg(test)]
fn solve_spd<T: Real>(r: &[[T; EST]; EST], v: [T; EST]) -> Option<[T; EST]> {
    Some(solve_factored(&cholesky(r)?, v))
}

/// `a . b`.
#[inline]
fn dot<T: Real>(a: &[T; EST], b: &[T; EST]) -> T {
    let mut s = T::ZERO;
    for (x, y) in a.iter().zip(b) {
        s += *x * *y;
    }
    s
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_model::{Params, Rng};

    fn constants(ls: &LeastSquares<f64>) -> RegressionConstants<f64> {
        let p = Params::<f64>::default();
        RegressionConstants::new(ls, p.k_z / p.f, 1e-3, ([0.01; 2], [100.0; 2], [1.0, 1e5]))
    }

    #[test]
    fn settings_out_of_range_are_named() {
        let ok = LeastSquares::<f64>::default();
        assert_eq!(ok.validate(), Ok(()));
        let cases: [(&str, LeastSquares<f64>); 15] = [
            ("adaptation.bandwidth", LeastSquares { bandwidth: 0.0, ..ok }),
            ("adaptation.memory", LeastSquares { memory: 0.01, ..ok }),
            ("adaptation.residual", LeastSquares { residual: 0.0, ..ok }),
            ("adaptation.speed_noise", LeastSquares { speed_noise: 2.0, ..ok }),
            ("adaptation.rest_sigmas", LeastSquares { rest_sigmas: -1.0, ..ok }),
            ("adaptation.settle", LeastSquares { settle: f64::NAN, ..ok }),
            ("adaptation.smoothing", LeastSquares { smoothing: 0, ..ok }),
            ("adaptation.smoothing", LeastSquares { smoothing: MAX_SMOOTHING + 1, ..ok }),
            ("adaptation.prior[0]", LeastSquares { prior: [0.0, 10.0, 5000.0, 300.0], ..ok }),
            ("adaptation.prior[3]", LeastSquares { prior: [10.0, 10.0, 5000.0, 1e10], ..ok }),
            ("adaptation.f_range[0]", LeastSquares { f_range: [-1.0, 600.0], ..ok }),
            ("adaptation.f_range[1]", LeastSquares { f_range: [600.0, 150.0], ..ok }),
            ("adaptation.f_range[1]", LeastSquares { f_range: [150.0, 2e5], ..ok }),
            ("adaptation.exhaust_prior", LeastSquares { exhaust_prior: -0.01, ..ok }),
            ("adaptation.exhaust_prior", LeastSquares { exhaust_prior: 0.6, ..ok }),
        ];
        for (field, ls) in cases {
            match ls.validate() {
                Err(ConfigError::OutOfRange { field: f, .. }) => assert_eq!(f, field),
                other => panic!("{field}: {other:?}"),
            }
        }
    }

    #[test]
    fn a_filter_stage_pair_follows_its_step_response() {
        // Two first-order stages of gain g from 0, the input 1 held, the second fed the
        // first's new value: after k samples the first is 1 - q^k and the second
        // g sum_j q^(k-j) (1 - q^j) = 1 - q^k - k g q^k (q = 1 - g), by hand.
        let g = 0.2f64;
        let q = 1.0 - g;
        let mut f = LowPass::at(0.0);
        let mut q_k = 1.0;
        for k in 1..=30 {
            let out = f.step(1.0, g);
            q_k *= q;
            let (a, b) = (1.0 - q_k, 1.0 - q_k - f64::from(k) * g * q_k);
            assert!((f.a - a).abs() < 1e-12 && (out - b).abs() < 1e-12, "k = {k}: {f:?} against {a}, {b}");
        }
        // Started at a value, held there: it stays.
        let mut f = LowPass::at(2.5);
        assert_eq!((f.a, f.b), (2.5, 2.5));
        assert_eq!(f.step(2.5, g), 2.5);
    }

    #[test]
    fn a_new_regression_holds_its_start_and_its_prior() {
        let c = constants(&LeastSquares::default());
        let x0 = [4.0, 5.0, 2000.0, 300.0];
        let mut reg = Regression::new(&c, x0, 1e-3, 2e-3);
        assert_eq!(reg.projected(&c), [4.0, 5.0, 2000.0, 300.0, 0.0]);
        // In regression units: theta as they are, D in 1000 N s/m, F in 100 N, s_ex in %.
        assert_eq!(reg.x, [4.0, 5.0, 2.0, 3.0, 0.0]);
        for (i, row) in reg.p.iter().enumerate() {
            for (j, v) in row.iter().enumerate() {
                assert_eq!(*v, if i == j { c.p0[i] } else { 0.0 }, "({i}, {j})");
            }
        }
        // Prior information 1 / prior^2 in those units: D's 5000 N s/m is 5 units, the
        // exhaust's 0.01 is 1 %.
        assert!((c.p0[2] - 1.0 / 25.0).abs() < 1e-15 && (c.p0[0] - 0.01).abs() < 1e-15, "{:?}", c.p0);
        assert!((c.p0[4] - 1.0).abs() < 1e-12 && c.exhaust, "{:?}", c.p0);
        assert!(reg.positions.iter().all(|y| y == 2e-3) && reg.m_open == 1e-3 && reg.m_open_s == 1e-3);
        assert!(reg.is_finite());
        // Without the exhaust: a unit information and not estimated.
        let off = constants(&LeastSquares { exhaust_prior: 0.0, ..LeastSquares::default() });
        assert!(!off.exhaust && !off.active[4] && off.p0[4] == 1.0);
    }

    #[test]
    fn a_number_that_is_not_finite_anywhere_in_the_state_is_seen() {
        let c = constants(&LeastSquares::default());
        let reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], 1e-3, 2e-3);
        let spoiled: [fn(&mut Regression<f64>); 14] = [
            |r| r.noise = f64::INFINITY,
            |r| r.y_filter.a = f64::NAN,
            |r| r.filters[3].a = f64::NAN,
            |r| r.filters[0].b = f64::INFINITY,
            |r| r.x[2] = f64::NAN,
            |r| r.y[1] = f64::INFINITY,
            |r| r.previous[3] = f64::NAN,
            |r| r.positions.push(f64::NAN),
            |r| r.forces.push(f64::NEG_INFINITY),
            |r| r.z = f64::NAN,
            |r| r.p[1][3] = f64::INFINITY,
            |r| r.m_open = f64::NAN,
            |r| r.m_open_s = f64::INFINITY,
            |r| r.forces_s.push(f64::NAN),
        ];
        for (k, spoil) in spoiled.iter().enumerate() {
            let mut r = reg;
            spoil(&mut r);
            assert!(!r.is_finite(), "case {k}");
        }
    }

    /// The datasheet's model, the default constants, a piston at 4 mm, a 0.1 ms sub-step and
    /// the chamber-A mass at 4 bar there.
    fn at_4_bar() -> (Model<f64>, RegressionConstants<f64>, f64, f64, f64) {
        let model = Params::<f64>::default().validate().unwrap();
        let (y, h) = (4e-3, 1e-4);
        let m0 = model.mass_a(4e5, y);
        (model, constants(&LeastSquares::default()), y, h, m0)
    }

    #[test]
    fn the_open_loop_mass_follows_the_valve_flows() {
        // One sub-step against the model's own flows, with the observer's supply scale folded
        // into the opening and the exhaust at its nominal conductance (1 + ETA times it in
        // the perturbed prediction): both valves open, one at a time, both closed, and an
        // exhaust that would empty the chamber within the step (the mass stops at 0).
        let (model, c, y, h, m0) = at_4_bar();
        let scale = 1.1;
        for (supp, ex) in [(0.6, 0.3), (0.8, 0.0), (0.0, 0.5), (0.0, 0.0)] {
            let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], m0, y);
            reg.substep(&c, &model, y, Opening { supp, ex }, scale, h);
            let p_a = model.pressure_a(m0, y);
            let w = model.valve_flow_opening(p_a, Opening { supp: scale * supp, ex });
            let w_s = model.valve_flow_opening(p_a, Opening { supp: scale * supp, ex: 1.01 * ex });
            let (want, want_s) = (m0 + h * w, m0 + h * w_s);
            assert!((reg.m_open - want).abs() <= 1e-12 * m0, "({supp}, {ex}): {} against {want}", reg.m_open);
            assert!((reg.m_open_s - want_s).abs() <= 1e-12 * m0, "({supp}, {ex}): {}", reg.m_open_s);
            assert_eq!(reg.m_open == m0, supp == 0.0 && ex == 0.0);
            assert_eq!(reg.m_open_s == reg.m_open, ex == 0.0);
        }
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], m0, y);
        reg.substep(&c, &model, y, Opening { supp: 0.0, ex: 1.0 }, 1.0, 1.0);
        assert_eq!((reg.m_open, reg.m_open_s), (0.0, 0.0));
        // Without the exhaust estimated the perturbed prediction does not run.
        let off = constants(&LeastSquares { exhaust_prior: 0.0, ..LeastSquares::default() });
        let mut reg = Regression::new(&off, [4.0, 5.0, 2000.0, 300.0], m0, y);
        reg.substep(&off, &model, y, Opening { supp: 0.0, ex: 0.5 }, 1.0, h);
        assert!(reg.m_open < m0 && reg.m_open_s == m0);
    }

    #[test]
    fn the_exhaust_regressor_is_the_sensitivity_of_the_pressure_force() {
        // Venting from 4 bar for 20 ms: the regressor pushed is the difference of the
        // perturbed and the nominal chamber-A pressure times A_A over ETA, and it is what a
        // second, independent integration with the exhaust 1 % up gives: negative (a
        // stronger exhaust empties the chamber faster), growing while the valve is open.
        let (model, c, y, h, m0) = at_4_bar();
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], m0, y);
        let (mut m, mut m_up) = (m0, m0);
        let mut last = 0.0;
        for k in 0..20 {
            for _ in 0..10 {
                reg.substep(&c, &model, y, Opening { supp: 0.0, ex: 1.0 }, 1.0, h);
                m += h * model.valve_flow_opening(model.pressure_a(m, y), Opening { supp: 0.0, ex: 1.0 });
                m_up += h * model.valve_flow_opening(model.pressure_a(m_up, y), Opening { supp: 0.0, ex: 1.01 });
            }
            reg.update(&c, &model, RegressionInput { y, p_b: 1.2e5 }, false);
            let s = reg.forces_s.get(0);
            let want = (model.pressure_a(m_up, y) - model.pressure_a(m, y)) * model.params().a_a / 0.01;
            assert!((s - want).abs() <= 1e-6 * want.abs(), "sample {k}: {s} against {want}");
            assert!(s < last, "sample {k}: {s} after {last}");
            last = s;
        }
    }

    #[test]
    fn a_restart_forgets_the_signals_and_keeps_the_estimates() {
        let model = Params::<f64>::default().validate().unwrap();
        let c = constants(&LeastSquares::default());
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], model.mass_a(2e5, 2e-3), 2e-3);
        for k in 0..500 {
            let y = 2e-3 + 1e-3 * (f64::from(k) * 0.01).sin();
            reg.update(&c, &model, RegressionInput { y, p_b: 1.2e5 }, false);
        }
        let (x, p, noise) = (reg.x, reg.p, reg.noise);
        reg.restart(5e-3);
        assert_eq!((reg.x, reg.p, reg.noise, reg.warm), (x, p, noise, 0));
        assert_eq!(reg.y, [5e-3; 3]);
        assert_eq!((reg.y_filter.a, reg.y_filter.b), (5e-3, 5e-3));
        assert!(reg.positions.iter().all(|y| y == 5e-3));
    }

    /// The regression fed `n` samples of a piston at `y(k)` with a fixed chamber-B pressure.
    fn fed(c: &RegressionConstants<f64>, adapt: bool, n: u32, y: impl Fn(u32) -> f64) -> Regression<f64> {
        let model = Params::<f64>::default().validate().unwrap();
        let mut reg = Regression::new(c, [4.0, 5.0, 2000.0, 300.0], model.mass_a(3e5, y(0)), y(0));
        for k in 1..=n {
            reg.substep(c, &model, y(k), Opening { supp: 0.3, ex: 0.0 }, 1.0, 1e-3);
            reg.update(c, &model, RegressionInput { y: y(k), p_b: 1.2e5 }, adapt);
        }
        reg
    }

    #[test]
    fn the_friction_state_follows_the_smoothed_displacement_by_hand() {
        // A sine, without noise and with a 15 um white noise: the noise estimate, the
        // half-width it picks, the centred displacement over that span and the friction
        // state (6) integrated over it, sample by sample from the module's definitions,
        // against the regression's.
        let ls = LeastSquares::default();
        let c = constants(&ls);
        let kz_over_f = Params::<f64>::default().k_z / Params::<f64>::default().f;
        let (ts, half) = (1e-3, usize::from(ls.smoothing));
        let mut rng = Rng::new(13, 4);
        for noise_level in [0.0, 15e-6] {
            let ys: [f64; 3001] = core::array::from_fn(|k| {
                let t = k as f64 * ts;
                5e-3 + 2e-3 * (t * 2.0 * core::f64::consts::PI * 0.7).sin() + noise_level * rng.normal()
            });
            let y = |k: u32| ys[k as usize];
            let model = Params::<f64>::default().validate().unwrap();
            let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], model.mass_a(3e5, y(0)), y(0));
            // Position `age` samples back at sample k (the delay line starts filled with y(0)).
            let at = |k: u32, age: usize| y(k.saturating_sub(age as u32));
            let (mut noise, mut z, mut last, mut partial) = (0.0f64, 0.0f64, 0usize, 0u32);
            for k in 1..=3000u32 {
                reg.update(&c, &model, RegressionInput { y: y(k), p_b: 1.2e5 }, false);
                let d2 = at(k, 0) - 2.0 * at(k, 1) + at(k, 2);
                let gain = (1.0 / f64::from(k)).max(1.0 - (-ts / 5.0f64).exp());
                noise += gain * (d2 * d2 / 6.0 - noise);
                let sigma = noise.sqrt();
                // The narrowest odd span 2n + 1 that brings sigma sqrt(2) / (span Ts) to the
                // speed noise asked for, at least 3 samples, at most the delay line's.
                let wanted = sigma * 2f64.sqrt() / (ts * ls.speed_noise);
                let n = ((wanted - 1.0) / 2.0).round().clamp(1.0, half as f64) as usize;
                last = n;
                let span = (2 * n + 1) as f64;
                let step = (at(k, half - n) - at(k, half + n + 1)) / span;
                if step.abs() > ls.rest_sigmas * 2f64.sqrt() * sigma / span {
                    let kk = kz_over_f * step;
                    z = (z * (-kk.abs()).exp() + kk).clamp(-1.0, 1.0);
                }
                assert!((reg.noise - noise).abs() <= 1e-9 * noise, "{noise_level}, {k}: {} against {noise}", reg.noise);
                assert!((reg.z - z).abs() < 1e-9, "{noise_level}, {k}: {} against {z}", reg.z);
                partial += u32::from(z.abs() < 0.99);
            }
            // The state went through its transitions (at the reversals), not only +-1.
            assert!(partial > 20, "{noise_level}: {partial}");
            if noise_level > 0.0 {
                // 15 um over 2n + 1 samples: n about 21, inside its limits.
                assert!((15..=27).contains(&last), "{last}");
            }
        }
    }

    #[test]
    fn the_first_sample_that_adapts_is_the_first_after_the_filters_memory() {
        // At rest until the filters are warm, then sliding: the estimates first move at the
        // sample at which the friction state has been saturated for more than
        // `memory_samples` samples (three time constants of a filter stage), not one sooner.
        let model = Params::<f64>::default().validate().unwrap();
        let c = constants(&LeastSquares::default());
        let y = |k: u32| 5e-3 + 3e-3 * (f64::from(k.saturating_sub(1500)) * 1e-3 * core::f64::consts::PI).sin();
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], model.mass_a(3e5, y(0)), y(0));
        let mut first = None;
        for k in 1..=4000 {
            let before = reg.x;
            reg.update(&c, &model, RegressionInput { y: y(k), p_b: 1.2e5 }, true);
            if reg.x != before {
                first = Some((k, reg.sliding_for, reg.warm));
                break;
            }
        }
        let (k, sliding_for, warm) = first.unwrap();
        assert_eq!(sliding_for, c.memory_samples + 1, "sample {k}");
        assert!(warm > c.warm_up, "sample {k}");
    }

    #[test]
    fn a_piston_held_still_stops_the_adaptation() {
        // Sliding (the state at -1 or 1 for long), then held still on an exact sensor: once
        // the regression's instant, N samples back, and its span have reached the hold, the
        // displacement is 0, below the dead band: not sliding, and the estimates stay.
        let c = constants(&LeastSquares::default());
        let slide = |k: u32| 5e-3 + 3e-3 * (f64::from(k.min(3000)) * 1e-3 * core::f64::consts::PI).sin();
        let moved = fed(&c, true, 3000, slide);
        assert_ne!(moved.x, [4.0, 5.0, 2.0, 3.0, 0.0]);
        assert!(moved.z.abs() > 0.99 && moved.sliding_for > c.memory_samples, "{} {}", moved.z, moved.sliding_for);
        let after = 3000 + 2 * c.half as u32 + 2;
        let held = fed(&c, true, after, slide);
        assert_eq!(held.sliding_for, 0);
        assert_eq!(fed(&c, true, after + 3000, slide).x, held.x);
    }

    #[test]
    fn the_estimates_move_only_while_the_piston_has_slid_long_enough() {
        // A sine of 3 mm at 0.5 Hz slides most of the time; at rest (a constant position) the
        // friction state is unknown and nothing may move, unless `sliding_only` is off; not
        // before the filters are warm; never without `adapt`.
        let slide = |k: u32| 5e-3 + 3e-3 * (f64::from(k) * 1e-3 * core::f64::consts::PI).sin();
        let rest = |_: u32| 5e-3;
        let c = constants(&LeastSquares::default());
        let start = [4.0, 5.0, 2.0, 3.0, 0.0];
        assert_ne!(fed(&c, true, 4000, slide).x, start);
        assert_eq!(fed(&c, false, 4000, slide).x, start);
        assert_eq!(fed(&c, true, 4000, rest).x, start);
        assert_eq!(fed(&c, true, c.warm_up, slide).x, start);
        let anywhere = constants(&LeastSquares { sliding_only: false, ..LeastSquares::default() });
        assert_ne!(fed(&anywhere, true, 4000, rest).x, start);
        // Sliding counts only once the filters have forgotten the last transition: with a
        // memory longer than any stroke of the sine, nothing moves.
        let long = constants(&LeastSquares { settle: 60.0, ..LeastSquares::default() });
        assert_eq!(fed(&long, true, 4000, slide).x, start);
    }

    #[test]
    fn one_least_squares_step_by_hand() {
        // The default residual (20 N, r = 400 N^2) and a regressor on D alone: the information
        // stays diagonal, R_DD = lambda p0 + (1 - lambda) p0 + psi^2 / r, the others keep p0,
        // and D moves by psi (target - psi x) / (r R_DD); then a regressor on theta_1 and D
        // together adds psi psi^T / r off the diagonal too.
        let c = constants(&LeastSquares::default());
        assert_eq!(c.r, 400.0);
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], 0.0, 0.0);
        let p0 = c.p0;
        reg.rls(&c, [0.0, 0.0, 3.0, 0.0, 0.0], 9.0);
        let r_dd = c.lambda * p0[2] + (1.0 - c.lambda) * p0[2] + 9.0 / 400.0;
        for (i, (row, p0_i)) in reg.p.iter().zip(p0).enumerate() {
            for (j, v) in row.iter().enumerate() {
                let want = if i != j {
                    0.0
                } else if i == 2 {
                    r_dd
                } else {
                    p0_i
                };
                assert!((v - want).abs() <= 1e-15 * want.abs().max(1e-12), "R[{i}][{j}]: {v}");
            }
        }
        let d = 2.0 + 3.0 * (9.0 - 3.0 * 2.0) / (400.0 * r_dd);
        assert!((reg.x[2] - d).abs() < 1e-14, "{} against {d}", reg.x[2]);
        assert_eq!([reg.x[0], reg.x[1], reg.x[3], reg.x[4]], [4.0, 5.0, 3.0, 0.0]);
        let before = reg.p;
        reg.rls(&c, [2.0, 0.0, 1.0, 0.0, 0.0], 0.0);
        let step = |i: usize, j: usize, pi: f64, pj: f64| {
            let floor = if i == j { p0[i] } else { 0.0 };
            c.lambda * before[i][j] + (1.0 - c.lambda) * floor + pi * pj / 400.0
        };
        let psi = [2.0, 0.0, 1.0, 0.0, 0.0];
        for (i, (row, psi_i)) in reg.p.iter().zip(psi).enumerate() {
            for (j, (v, psi_j)) in row.iter().zip(psi).enumerate() {
                let want = step(i, j, psi_i, psi_j);
                assert!((v - want).abs() <= 1e-14 * want.abs().max(1e-12), "R[{i}][{j}]");
            }
        }
        assert!(reg.p[0][2] > 0.0 && reg.p[0][2] == reg.p[2][0]);
    }

    #[test]
    fn a_step_past_a_bound_is_taken_and_only_the_estimate_reported_stops_there_by_hand() {
        // The box of `constants`: theta in [0.01, 100], D in [1, 1e5] N s/m (0.001 to 100 in
        // regression units of 1000 N s/m). One step each, from the prior information.
        let ls = LeastSquares { residual: 1.0, ..LeastSquares::default() };
        let c = constants(&ls);
        let start = [4.0, 5.0, 2000.0, 300.0];
        // D alone, carried above its bound to 152 in regression units (an error of 150 R_DD,
        // R_DD = 1 + 1 / 25): the least squares take the step, the estimate reported stops
        // at 1e5 N s/m and nothing else moves.
        let mut reg = Regression::new(&c, start, 0.0, 0.0);
        let r_dd = c.p0[2] + 1.0;
        let out = reg.rls(&c, [0.0, 0.0, 1.0, 0.0, 0.0], 2.0 + 150.0 * r_dd).unwrap();
        assert_eq!(out, [4.0, 5.0, 1e5, 300.0, 0.0]);
        assert!((reg.x[2] - 152.0).abs() < 1e-9, "{:?}", reg.x);
        // The next datum back inside: the estimate reported follows the least squares in.
        let x = reg.x[2];
        let back = reg.rls(&c, [0.0, 0.0, 1.0, 0.0, 0.0], 0.0).unwrap();
        assert!(reg.x[2] < x && back[2] == reg.x[2] * 1000.0, "{back:?} {:?}", reg.x);
        // Carried far beyond: the least squares stop at the guard, ten widths of the
        // interval below it.
        let mut reg = Regression::new(&c, start, 0.0, 0.0);
        let out = reg.rls(&c, [0.0, 1.0, 0.0, 0.0, 0.0], -1e9).unwrap();
        assert_eq!(out, [4.0, 0.01, 2000.0, 300.0, 0.0]);
        assert_eq!(reg.x[1], 0.01 - 10.0 * (100.0 - 0.01));
        // theta_1 and theta_2 together (theta_2's prior 0.5, so that it cannot take the whole
        // error): the full step carries theta_1 to about 200 and theta_2 to about 5.5; the
        // estimate reported holds theta_1 at 100 and theta_2 where the step put it.
        let c = constants(&LeastSquares { prior: [10.0, 0.5, 5000.0, 300.0], ..ls });
        let mut reg = Regression::new(&c, start, 0.0, 0.0);
        let out = reg.rls(&c, [1.0, 1.0, 0.0, 0.0, 0.0], 209.0).unwrap();
        assert!(reg.x[0] > 150.0 && reg.x[1] > 5.0, "{:?}", reg.x);
        assert_eq!(out, [100.0, reg.x[1], 2000.0, 300.0, 0.0]);
    }

    #[test]
    fn the_cholesky_solve_solves() {
        // A random symmetric positive definite R = A A^T + I and a random v: R u = v.
        let mut rng = Rng::new(3, 0);
        for _ in 0..50 {
            let a: [[f64; EST]; EST] = core::array::from_fn(|_| core::array::from_fn(|_| rng.normal()));
            let r: [[f64; EST]; EST] = core::array::from_fn(|i| {
                core::array::from_fn(|j| {
                    (0..EST).map(|k| a[i][k] * a[j][k]).sum::<f64>() + if i == j { 1.0 } else { 0.0 }
                })
            });
            let v: [f64; EST] = core::array::from_fn(|_| rng.normal());
            let u = solve_spd(&r, v).unwrap();
            for i in 0..EST {
                let back: f64 = (0..EST).map(|j| r[i][j] * u[j]).sum();
                assert!((back - v[i]).abs() < 1e-10, "{back} {}", v[i]);
            }
        }
        // Not positive definite: refused, not a wrong answer; a pivot of exactly 0 too.
        let mut r = [[0.0; EST]; EST];
        r[0][0] = -1.0;
        assert!(solve_spd(&r, [1.0; EST]).is_none());
        let mut r = [[0.0; EST]; EST];
        for (i, row) in r.iter_mut().enumerate().take(EST - 1) {
            row[i] = 1.0;
        }
        assert!(solve_spd(&r, [1.0; EST]).is_none());
    }

    #[test]
    fn the_estimate_reported_is_the_unconstrained_one_clipped_and_the_guard_holds() {
        // Random unconstrained estimates, inside, below and above each interval, some far
        // beyond the guard: the estimate reported is each clipped to its interval (SI), the
        // recursion's own is untouched inside the guard and stopped at it beyond, and a
        // parameter that is not estimated is reported as it is.
        let ls = LeastSquares { residual: 1.0, exhaust_prior: 0.1, ..LeastSquares::default() };
        let c = constants(&ls);
        let mut rng = Rng::new(17, 3);
        let (mut clipped, mut guarded) = (0, 0);
        for case in 0..300 {
            let xu: [f64; EST] = core::array::from_fn(|i| {
                let (lo, hi) = (c.lo[i] / c.scale[i], c.hi[i] / c.scale[i]);
                let w = hi - lo;
                lo + w * (0.5 + if case % 10 == 0 { 20.0 } else { 0.9 } * rng.normal())
            });
            let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], 0.0, 0.0);
            reg.x = xu;
            let out = reg.projected(&c);
            for i in 0..EST {
                let v = xu[i] * c.scale[i];
                assert_eq!(out[i], v.clamp(c.lo[i], c.hi[i]), "case {case}, parameter {i}");
                let width = 10.0 * (c.hi[i] - c.lo[i]);
                let guard = (v.clamp(c.lo[i] - width, c.hi[i] + width) - reg.x[i] * c.scale[i]).abs();
                assert!(guard <= 1e-12 * width, "case {case}, parameter {i}: {} against {v}", reg.x[i]);
                if (c.lo[i] - width..=c.hi[i] + width).contains(&v) {
                    assert_eq!(reg.x[i], xu[i], "case {case}, parameter {i}: moved inside the guard");
                } else {
                    guarded += 1;
                }
                clipped += usize::from(out[i] != v);
            }
        }
        assert!(clipped > 300 && guarded > 20, "{clipped} {guarded}");
        // Not estimated: reported as it is, whatever the interval.
        let c = constants(&LeastSquares { coulomb: false, ..ls });
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], 0.0, 0.0);
        reg.x[3] = 1e3;
        assert_eq!(reg.projected(&c)[3], 1e5);
    }

    #[test]
    fn least_squares_recover_the_parameters_of_noisy_linear_data() {
        // target = psi . x_true + noise, psi random: the estimate reaches x_true within a few
        // standard errors, and a parameter that is not estimated stays where it started. The
        // exhaust's prior as wide as the others' (0.1, the information floor 0.01 in percent
        // units): the default 1 % floors it a hundred times higher, which slows its approach
        // to a truth 2.5 % away (1.6e-3 left after these samples, 6e-5 after ten times as
        // many); at 0.1 every estimate ends within 1.6e-4.
        let ls = LeastSquares { residual: 1.0, exhaust_prior: 0.1, ..LeastSquares::default() };
        let c = constants(&ls);
        let truth = [4.2, 5.3, 1.9, 3.1, 2.5];
        let mut reg = Regression::new(&c, [10.0, 10.0, 50.0, 300.0], 0.0, 0.0);
        let mut rng = Rng::new(5, 1);
        for _ in 0..20_000 {
            let psi: [f64; EST] = core::array::from_fn(|_| 100.0 * rng.normal());
            let target = dot(&psi, &truth) + rng.normal();
            reg.rls(&c, psi, target);
        }
        for (x, t) in reg.x.iter().zip(truth) {
            assert!((x - t).abs() < 1e-3, "{:?}", reg.x);
        }
        // F and the exhaust not estimated: a zero regressor and the unit information leave
        // them alone.
        let fixed = LeastSquares { coulomb: false, exhaust_prior: 0.0, ..ls };
        let c = constants(&fixed);
        let mut reg = Regression::new(&c, [10.0, 10.0, 50.0, 300.0], 0.0, 0.0);
        for _ in 0..2000 {
            let psi = [100.0 * rng.normal(), 100.0 * rng.normal(), 100.0 * rng.normal(), 0.0, 0.0];
            reg.rls(&c, psi, dot(&psi, &truth));
        }
        assert_eq!((reg.x[3], reg.x[4]), (3.0, 0.0));
    }

    #[test]
    fn a_bound_holds_only_what_it_reports_and_the_least_squares_keep_the_truth() {
        // Data from x = (150, 2, 1, 1, 1) (theta_1 far above its box of [0.01, 100]) with a
        // regressor that couples theta_1 to theta_2: the least squares find theta_1 = 150 and
        // theta_2 = 2 as if there were no box, the estimate reported holds theta_1 at 100 and
        // the others at the least squares' values.
        let ls = LeastSquares { residual: 1.0, ..LeastSquares::default() };
        let c = constants(&ls);
        let mut reg = Regression::new(&c, [10.0, 10.0, 1000.0, 100.0], 0.0, 0.0);
        let mut rng = Rng::new(9, 2);
        let mut out = None;
        for _ in 0..20_000 {
            let a = rng.normal();
            let psi = [a, a + 0.1 * rng.normal(), rng.normal(), rng.normal(), rng.normal()];
            let target = psi[0] * 150.0 + psi[1] * 2.0 + psi[2] + psi[3] + psi[4];
            out = reg.rls(&c, psi, target);
        }
        let out = out.unwrap();
        assert!((reg.x[0] - 150.0).abs() < 0.05 && (reg.x[1] - 2.0).abs() < 0.05, "{:?}", reg.x);
        assert_eq!(out[0], 100.0);
        assert_eq!(out[1], reg.x[1]);
    }

    #[test]
    fn the_estimate_is_the_batch_least_squares_whatever_the_bounds_crossed_on_the_way() {
        // A start-up that carries every estimate outside its interval (the first strokes: few,
        // ill-conditioned data), then data within: the recursion stays the batch least squares
        // with the prior at the start, x = (R_0 + sum psi psi^T)^-1 (R_0 x_0 + sum psi t) (a
        // day's memory: no forgetting to speak of), and the estimate reported, within the
        // intervals, is that solution once it is inside them. Holding a parameter at its
        // bound in the recursion (what these least squares did before) loses the start-up's
        // information for good.
        let ls = LeastSquares { residual: 1.0, memory: 86_400.0, exhaust_prior: 0.1, ..LeastSquares::default() };
        let c = constants(&ls);
        let x0 = [10.0, 10.0, 50.0, 300.0];
        let mut reg = Regression::new(&c, x0, 0.0, 0.0);
        let start = reg.x;
        let mut rng = Rng::new(21, 4);
        let mut info = reg.p;
        let mut rhs: [f64; EST] = core::array::from_fn(|i| c.p0[i] * start[i]);
        let away = [130.0, -30.0, 110.0, 0.0, 25.0];
        let truth = [4.2, 5.3, 1.9, 3.1, 2.5];
        let mut outside = 0;
        let mut out = [0.0; EST];
        for k in 0..3000 {
            let psi: [f64; EST] = core::array::from_fn(|_| rng.normal());
            let target = dot(&psi, if k < 20 { &away } else { &truth });
            out = reg.rls(&c, psi, target).unwrap();
            if k < 20 && (0..EST).all(|i| out[i] == c.lo[i] || out[i] == c.hi[i]) {
                outside += 1;
            }
            for i in 0..EST {
                rhs[i] += psi[i] * target;
                for j in 0..EST {
                    info[i][j] += psi[i] * psi[j];
                }
            }
        }
        assert!(outside > 0, "the start-up never carried every estimate outside");
        let batch = solve_spd(&info, rhs).unwrap();
        for i in 0..EST {
            assert!((reg.x[i] - batch[i]).abs() < 1e-4 * batch[i].abs().max(1.0), "{:?} against {batch:?}", reg.x);
            assert!((out[i] - batch[i] * c.scale[i]).abs() < 1e-4 * c.scale[i], "{out:?}");
        }
    }

    #[test]
    fn the_noise_estimate_finds_the_sensor_noise_and_the_friction_state_slides() {
        // A piston at rest with a 20 um white position noise: the estimate is 20 um within
        // 5 %, and the friction state, held at rest by the 3-sigma dead band, hardly moves (one
        // sample in some 370 passes the band: measured 0.027 after 20 s).
        let c = constants(&LeastSquares::default());
        let model = Params::<f64>::default().validate().unwrap();
        let mut reg = Regression::new(&c, [4.0, 5.0, 2000.0, 300.0], model.mass_a(1.013e5, 2e-3), 2e-3);
        let mut rng = Rng::new(11, 3);
        for _ in 0..20_000 {
            let y = 2e-3 + 20e-6 * rng.normal();
            reg.update(&c, &model, RegressionInput { y, p_b: 1.013e5 }, false);
        }
        let sigma = reg.noise.sqrt();
        assert!((sigma / 20e-6 - 1.0).abs() < 0.05, "{sigma}");
        assert!(reg.z.abs() < 0.1, "{}", reg.z);
        // Sliding down at 3 mm/s through the same noise: the state reaches -1.
        for k in 0..2000 {
            let y = 2e-3 - 3e-3 * f64::from(k) * 1e-3 + 20e-6 * rng.normal();
            reg.update(&c, &model, RegressionInput { y: y.max(0.0), p_b: 1.013e5 }, false);
        }
        assert!(reg.z < -0.99, "{}", reg.z);
    }
}
