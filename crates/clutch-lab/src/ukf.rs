//! A joint unscented Kalman filter: the estimator a user would pick instead of the adaptive
//! observer, run beside it as a peer in studies and replays.
//!
//! The filter estimates the plant state of (17), `(y, v, z, m_A, m_B)`, jointly with the
//! unknown parameters as random walks: by default the load weights `theta_1`, `theta_2`
//! and the damping `D` (the paper's adapted parameters), optionally the Coulomb level `F`
//! and the two valve-conductance scales. It uses the same nominal model as the observer
//! (the observer configuration's `params`: mean-value valves (12)-(13), LuGre friction,
//! the load basis of Appendix A) and the same samples: the measured position and the duties
//! applied since the previous sample.
//!
//! - **Prediction**: each of the `2n + 1` sigma points is integrated over the sample
//!   interval in the observer's explicit Euler sub-steps (the configuration's: five of
//!   0.2 ms on `Config::default()`), the friction state with the exact decay of its
//!   `|v| z` term, the valve flows delivered over the sub-steps by the configuration's
//!   valve timing exactly as the observer delivers them (`PwmPhase`: pulsed from each PWM
//!   period's start on the default, at the mean opening with the paper's timing), and the
//!   piston held by the end stops where the configuration has them; then the process noise
//!   of the interval is added.
//! - **Update**: the position is linear in the state, so the measurement update is the
//!   Kalman filter's own, with the sensor's noise variance.
//! - **Parameters**: `theta_i`, `D` and `F` are estimated as logarithms (they stay
//!   positive, and a random walk in the logarithm is a relative one); the conductance
//!   scales as themselves.
//! - **Scaling**: the state is kept in units near 1 (mm, cm/s, ambient chamber masses) so
//!   that the covariance is well conditioned.
//!
//! Bad input is handled as the observer does ([`InputPolicy`]): a position that is not
//! finite, out of range or an implausible jump from the prediction is not used (predicted
//! only, reported in the status), duties are clamped into `[0, 1]`; a covariance that
//! stops being positive definite is repaired (symmetrised, its diagonal floored) and, should
//! that fail, the filter keeps its last state and reports a fault.

use clutch_model::{friction, Duties, Model, Opening, PlantState};
use clutch_observer::{
    Config, ConfigError, DutyCheck, Estimate, InputPolicy, PositionCheck, PwmPhase, Sample, Status, ValveTiming,
};
use nalgebra::{DMatrix, DVector};

/// Which parameters the filter estimates as random walks (beside the plant state).
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UkfParams {
    /// The Coulomb level `F` (the nominal `F` otherwise).
    pub coulomb: bool,
    /// The supply and exhaust conductance scales (1 otherwise).
    pub conductances: bool,
}

impl Default for UkfParams {
    /// `theta` and `D` only: the paper's adapted parameters.
    fn default() -> Self {
        Self { coulomb: false, conductances: false }
    }
}

/// The noise model and initial uncertainty of the filter. Every intensity is per second of
/// a continuous white noise, so the variance added over a sample interval is the intensity
/// times the interval; each value is a standard deviation in the unit it names.
///
/// Defaults tuned once on `truck` and `realistic` seeds 101-103 (never the scored seeds),
/// 150 s, by the Table V mean over a grid of the velocity and mass noises (0.01-0.1 m/s,
/// 0.002-0.03 per sqrt(s); docs/accuracy.md): 0.03 and 0.003 with the sigma points at
/// `alpha` = 0.3.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct UkfConfig {
    /// The parameters estimated besides `theta` and `D`.
    pub estimate: UkfParams,
    /// Spread of the sigma points, `alpha` of the scaled unscented transform (they lie at
    /// `alpha sqrt(n)` standard deviations; `beta = 2`, `kappa = 0`). In `(0, 1]`.
    pub alpha: f64,
    /// Position measurement noise, m: the sensor's noise, quantisation and vibration
    /// together (0.02 mm, 0.01 mm / sqrt(12), 0.02 mm / sqrt(2)).
    pub measurement: f64,
    /// Process noise of the position, m per sqrt(s).
    pub q_position: f64,
    /// Process noise of the velocity, m/s per sqrt(s): unmodelled forces (the PWM ripple of
    /// the pressure, friction the LuGre model does not have).
    pub q_velocity: f64,
    /// Process noise of the friction state, 1 per sqrt(s).
    pub q_friction: f64,
    /// Process noise of the chamber masses, relative to the ambient mass of each chamber
    /// at `y = 0`, per sqrt(s): the valve model's error.
    pub q_mass: f64,
    /// Random walk of `ln theta_i` and `ln D`, per sqrt(s).
    pub q_load: f64,
    /// Random walk of `ln F`, per sqrt(s).
    pub q_coulomb: f64,
    /// Random walk of the conductance scales, per sqrt(s).
    pub q_conductances: f64,
    /// Initial standard deviation of `ln theta_i`.
    pub p0_theta: f64,
    /// Initial standard deviation of `ln D`.
    pub p0_damping: f64,
    /// Initial standard deviation of `ln F`.
    pub p0_coulomb: f64,
    /// Initial standard deviation of the conductance scales.
    pub p0_conductances: f64,
}

impl Default for UkfConfig {
    fn default() -> Self {
        Self {
            estimate: UkfParams::default(),
            alpha: 0.3,
            measurement: 2.47e-5,
            q_position: 1e-6,
            q_velocity: 0.03,
            q_friction: 1.0,
            q_mass: 0.003,
            q_load: 0.01,
            q_coulomb: 0.01,
            q_conductances: 0.002,
            p0_theta: 1.0,
            p0_damping: 2.0,
            p0_coulomb: 0.2,
            p0_conductances: 0.05,
        }
    }
}

impl UkfConfig {
    /// Check every value: finite, the noises positive, at most 1e6.
    ///
    /// # Errors
    /// The first value outside its range, named.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if !(self.alpha > 0.0 && self.alpha <= 1.0) {
            return Err(ConfigError::OutOfRange { field: "ukf.alpha", value: self.alpha, min: 0.0, max: 1.0 });
        }
        let fields = [
            ("ukf.measurement", self.measurement),
            ("ukf.q_position", self.q_position),
            ("ukf.q_velocity", self.q_velocity),
            ("ukf.q_friction", self.q_friction),
            ("ukf.q_mass", self.q_mass),
            ("ukf.q_load", self.q_load),
            ("ukf.q_coulomb", self.q_coulomb),
            ("ukf.q_conductances", self.q_conductances),
            ("ukf.p0_theta", self.p0_theta),
            ("ukf.p0_damping", self.p0_damping),
            ("ukf.p0_coulomb", self.p0_coulomb),
            ("ukf.p0_conductances", self.p0_conductances),
        ];
        for (field, value) in fields {
            if !(value.is_finite() && value > 0.0 && value <= 1e6) {
                return Err(ConfigError::OutOfRange { field, value, min: f64::MIN_POSITIVE, max: 1e6 });
            }
        }
        Ok(())
    }
}

/// Scale of the position, m.
const Y_SCALE: f64 = 1e-3;
/// Scale of the velocity, m/s.
const V_SCALE: f64 = 1e-2;
/// Where each quantity sits in the state vector.
const Y: usize = 0;
const V: usize = 1;
const Z: usize = 2;
const MA: usize = 3;
const MB: usize = 4;
const TH1: usize = 5;
const TH2: usize = 6;
const LD: usize = 7;
/// Smallest variance on the diagonal after a repair, in the scaled units.
const VARIANCE_FLOOR: f64 = 1e-18;

/// The joint unscented Kalman filter (module docs).
#[derive(Debug, Clone)]
pub struct Ukf {
    model: Model<f64>,
    cfg: UkfConfig,
    policy: InputPolicy<f64>,
    substeps: u16,
    ts: f64,
    /// The configuration's valve timing, and where the filter stands in the PWM period:
    /// the valve flows are delivered over the sub-steps exactly as the observer's are.
    timing: ValveTiming,
    pwm: PwmPhase<f64>,
    /// The openings of the present sample's sub-steps (reused).
    openings: Vec<Opening<f64>>,
    /// The end stops of the configuration's model (`Config::end_stops`): a sigma point's
    /// piston past `0` or `y_max` is put back on the stop, its speed into it removed.
    stops: bool,
    /// Ambient masses of the chambers at `y = 0`, kg: the scales of the mass states.
    mass_scale: [f64; 2],
    /// Index of `ln F` and of the conductance scales, if estimated.
    i_f: Option<usize>,
    i_c: Option<usize>,
    x: DVector<f64>,
    p: DMatrix<f64>,
    /// Process noise added per sample, diagonal, scaled units.
    q: DVector<f64>,
    weights_mean: Vec<f64>,
    weights_cov: Vec<f64>,
    gamma: f64,
    /// Sigma points after the prediction, one per column (reused).
    sigma: DMatrix<f64>,
    range: (f64, f64),
    /// Intervals of the means of `ln theta_i`, `ln D`, `ln F` and the scales (the
    /// configuration's projection box; `F` and the scales within a factor of two).
    bounds: [(f64, f64); 11],
    misses: u32,
    last: Estimate<f64>,
}

impl Ukf {
    /// A filter on the nominal model of `config` (its `params`, `sample_period`, sub-steps,
    /// input policy and initial `theta0`, `D0`), started from the first sample like the
    /// observer: `y` at the measured position, at rest, both chambers at ambient pressure.
    ///
    /// # Errors
    /// An invalid configuration or noise model, or a first position that is not finite or
    /// in range.
    pub fn new(config: &Config<f64>, noise: UkfConfig, first: Sample<f64>) -> Result<Self, ConfigError> {
        let valid = config.validate()?;
        noise.validate()?;
        let model = *valid.model();
        let p = *model.params();
        let policy = config.input;
        let range = policy.range(p.y_max);
        let y0 = first.position;
        if !(y0.is_finite() && y0 >= range.0 && y0 <= range.1) {
            return Err(ConfigError::FirstSample { value: y0, min: range.0, max: range.1 });
        }
        let mass_scale = [model.mass_a(p.p_0, 0.0), model.mass_b(p.p_0, 0.0)];
        let mut n = 8;
        let i_f = noise.estimate.coulomb.then(|| {
            n += 1;
            n - 1
        });
        let i_c = noise.estimate.conductances.then(|| {
            n += 2;
            n - 2
        });
        let mut x = DVector::zeros(n);
        x[Y] = y0 / Y_SCALE;
        x[MA] = model.mass_a(p.p_0, y0) / mass_scale[0];
        x[MB] = model.mass_b(p.p_0, y0) / mass_scale[1];
        x[TH1] = config.theta0[0].max(1e-6).ln();
        x[TH2] = config.theta0[1].max(1e-6).ln();
        x[LD] = config.d0.max(1e-6).ln();
        let mut p0 = DVector::zeros(n);
        // The first sample fixes the position to the sensor's noise; at rest, ambient.
        p0[Y] = (noise.measurement / Y_SCALE).powi(2);
        p0[V] = 1e-4;
        p0[Z] = 0.01;
        p0[MA] = 1e-4;
        p0[MB] = 1e-4;
        p0[TH1] = noise.p0_theta.powi(2);
        p0[TH2] = noise.p0_theta.powi(2);
        p0[LD] = noise.p0_damping.powi(2);
        let ts = config.sample_period;
        let mut q = DVector::zeros(n);
        q[Y] = (noise.q_position / Y_SCALE).powi(2) * ts;
        q[V] = (noise.q_velocity / V_SCALE).powi(2) * ts;
        q[Z] = noise.q_friction.powi(2) * ts;
        q[MA] = noise.q_mass.powi(2) * ts;
        q[MB] = noise.q_mass.powi(2) * ts;
        q[TH1] = noise.q_load.powi(2) * ts;
        q[TH2] = noise.q_load.powi(2) * ts;
        q[LD] = noise.q_load.powi(2) * ts;
        if let Some(i) = i_f {
            x[i] = p.f.ln();
            p0[i] = noise.p0_coulomb.powi(2);
            q[i] = noise.q_coulomb.powi(2) * ts;
        }
        if let Some(i) = i_c {
            for j in [i, i + 1] {
                x[j] = 1.0;
                p0[j] = noise.p0_conductances.powi(2);
                q[j] = noise.q_conductances.powi(2) * ts;
            }
        }
        // Scaled unscented transform (beta = 2, kappa = 0): lambda = alpha^2 n - n, the sigma
        // points at +-sqrt(n + lambda) = alpha sqrt(n) standard deviations, the weights
        // 1 / (2 (n + lambda)) and, at the centre, lambda / (n + lambda) in the mean and that
        // plus 1 - alpha^2 + beta in the covariance.
        let nf = n as f64;
        let a2 = noise.alpha * noise.alpha;
        let lambda = a2 * nf - nf;
        let mut weights_mean = vec![1.0 / (2.0 * (nf + lambda)); 2 * n + 1];
        let mut weights_cov = weights_mean.clone();
        if let (Some(m), Some(c)) = (weights_mean.first_mut(), weights_cov.first_mut()) {
            *m = lambda / (nf + lambda);
            *c = lambda / (nf + lambda) + 1.0 - a2 + 2.0;
        }
        let (th_lo, th_hi, d_lo, d_hi) = match config.projection {
            clutch_observer::Projection::Box { theta_min, theta_max, d_min, d_max } => {
                (theta_min, theta_max, d_min.max(1e-6), d_max)
            }
            clutch_observer::Projection::None => ([1e-6; 2], [1e6; 2], 1e-6, 1e9),
        };
        let mut bounds = [(f64::NEG_INFINITY, f64::INFINITY); 11];
        bounds[TH1] = (th_lo[0].max(1e-6).ln(), th_hi[0].max(1e-6).ln());
        bounds[TH2] = (th_lo[1].max(1e-6).ln(), th_hi[1].max(1e-6).ln());
        bounds[LD] = (d_lo.ln(), d_hi.ln());
        if let Some(i) = i_f {
            bounds[i] = ((0.5 * p.f).ln(), (2.0 * p.f).ln());
        }
        if let Some(i) = i_c {
            bounds[i] = (0.5, 2.0);
            bounds[i + 1] = (0.5, 2.0);
        }
        let mut ukf = Self {
            model,
            bounds,
            cfg: noise,
            policy,
            substeps: config.discretisation.substeps(),
            stops: config.end_stops.is_some(),
            timing: config.valve_timing,
            pwm: PwmPhase::default(),
            openings: Vec::new(),
            ts,
            mass_scale,
            i_f,
            i_c,
            x,
            p: DMatrix::from_diagonal(&p0),
            q,
            weights_mean,
            weights_cov,
            gamma: (nf + lambda).sqrt(),
            sigma: DMatrix::zeros(n, 2 * n + 1),
            range,
            misses: 0,
            last: Estimate::default(),
        };
        ukf.last = ukf.estimate_now(Status::default(), y0);
        Ok(ukf)
    }

    /// The noise model.
    pub fn config(&self) -> &UkfConfig {
        &self.cfg
    }

    /// The estimate after the last sample.
    pub fn estimate(&self) -> Estimate<f64> {
        self.last
    }

    /// The state's dimension: 8, plus 1 with `F`, plus 2 with the conductance scales.
    pub fn dimension(&self) -> usize {
        self.x.len()
    }

    /// The standard deviations of the state, in SI units for `y`, `v`, `z`, the masses and
    /// the conductance scales, and of the logarithms for `theta_i`, `D`, `F`.
    pub fn standard_deviations(&self) -> Vec<f64> {
        let scale = |i: usize| match i {
            Y => Y_SCALE,
            V => V_SCALE,
            MA => self.mass_scale[0],
            MB => self.mass_scale[1],
            _ => 1.0,
        };
        (0..self.x.len()).map(|i| self.p[(i, i)].max(0.0).sqrt() * scale(i)).collect()
    }

    /// Consume one sample and return the estimate at its time.
    pub fn update(&mut self, sample: &Sample<f64>) -> Estimate<f64> {
        let (duties, duty_check) = clamp_duties(sample.duties);
        let opening = self.model.mean_opening(duties);
        // A fault takes the PWM phase back with the state, as the observer's rollback does.
        let pwm_before = self.pwm;
        self.pwm.begin_sample(self.timing, opening);
        let (timing, substeps) = (self.timing, self.substeps);
        let mut openings = core::mem::take(&mut self.openings);
        openings.clear();
        openings.extend((0..substeps).map(|_| self.pwm.next(timing, opening, substeps)));
        let (x0, p0) = (self.x.clone(), self.p.clone());
        let predicted = self.predict(&openings);
        self.openings = openings;
        let y = sample.position;
        let allowed = self.policy.max_jump * f64::from(self.misses.saturating_add(1));
        let check = if !y.is_finite() {
            PositionCheck::NonFinite
        } else if y < self.range.0 || y > self.range.1 {
            PositionCheck::OutOfRange
        } else if self.misses >= self.policy.stale_after {
            PositionCheck::Reanchored
        } else if (y - self.x[Y] * Y_SCALE).abs() > allowed {
            PositionCheck::Jump
        } else {
            PositionCheck::Accepted
        };
        let used = matches!(check, PositionCheck::Accepted | PositionCheck::Reanchored);
        let mut fault = !predicted;
        if used && !fault {
            fault = !self.correct(y);
        }
        // The parameters' means stay in their intervals (the observer's projection box), the
        // masses non-negative.
        for (v, (lo, hi)) in self.x.iter_mut().zip(self.bounds).skip(TH1) {
            *v = v.max(lo).min(hi);
        }
        self.x[MA] = self.x[MA].max(0.0);
        self.x[MB] = self.x[MB].max(0.0);
        if fault || !self.x.iter().all(|v| v.is_finite()) {
            self.x = x0;
            self.p = p0;
            self.pwm = pwm_before;
            fault = true;
        }
        self.misses = if used { 0 } else { self.misses.saturating_add(1) };
        let status = Status {
            position: check,
            duties: duty_check,
            misses: self.misses,
            stale: self.misses >= self.policy.stale_after,
            fault,
        };
        let y_report = if used { y } else { self.x[Y] * Y_SCALE };
        self.last = self.estimate_now(status, y_report);
        self.last
    }

    /// The estimate of the current state; the pressures at the volumes of position `y`.
    fn estimate_now(&self, status: Status, y: f64) -> Estimate<f64> {
        let m = &self.model;
        let (m_a, m_b) = (self.x[MA] * self.mass_scale[0], self.x[MB] * self.mass_scale[1]);
        let c_scale = self.i_c.map_or([1.0, 1.0], |i| [self.x[i], self.x[i + 1]]);
        Estimate {
            y_hat: self.x[Y] * Y_SCALE,
            v_hat: self.x[V] * V_SCALE,
            z_hat: self.x[Z],
            m_hat_a: m_a,
            m_hat_b: m_b,
            p_hat_a: m.pressure_a(m_a, y),
            p_hat_b: m.pressure_b(m_b, y),
            theta_hat: [self.x[TH1].exp(), self.x[TH2].exp()],
            d_hat: self.x[LD].exp(),
            f_hat: self.i_f.map_or(m.params().f, |i| self.x[i].exp()),
            c_scale,
            adapting: !status.rejected(),
            status,
        }
    }

    /// The sigma points of the current mean and covariance, one per column; false if the
    /// covariance cannot be factored even after a repair.
    fn sigma_points(&mut self) -> bool {
        let n = self.x.len();
        let chol = match self.p.clone().cholesky() {
            Some(c) => c,
            None => {
                repair(&mut self.p);
                match self.p.clone().cholesky() {
                    Some(c) => c,
                    None => return false,
                }
            }
        };
        let l = chol.l() * self.gamma;
        self.sigma.column_mut(0).copy_from(&self.x);
        for j in 0..n {
            let col = l.column(j);
            self.sigma.column_mut(1 + j).copy_from(&(&self.x + col));
            self.sigma.column_mut(1 + n + j).copy_from(&(&self.x - col));
        }
        true
    }

    /// Propagate the mean and covariance over one sample interval; false on a covariance
    /// that cannot be factored.
    fn predict(&mut self, openings: &[Opening<f64>]) -> bool {
        if !self.sigma_points() {
            return false;
        }
        let n = self.x.len();
        for j in 0..self.sigma.ncols() {
            let mut s: Vec<f64> = self.sigma.column(j).iter().copied().collect();
            self.propagate(&mut s, openings);
            self.sigma.column_mut(j).copy_from_slice(&s);
        }
        let mut mean = DVector::zeros(n);
        for (j, w) in self.weights_mean.iter().enumerate() {
            mean += self.sigma.column(j) * *w;
        }
        let mut cov = DMatrix::from_diagonal(&self.q);
        for (j, w) in self.weights_cov.iter().enumerate() {
            let d = self.sigma.column(j) - &mean;
            cov += &d * d.transpose() * *w;
        }
        self.x = mean;
        self.p = cov;
        true
    }

    /// The Kalman update with the measured position `y` (m); false on a non-positive
    /// innovation variance.
    fn correct(&mut self, y: f64) -> bool {
        let r = (self.cfg.measurement / Y_SCALE).powi(2);
        let s = self.p[(Y, Y)] + r;
        if !(s > 0.0 && s.is_finite()) {
            return false;
        }
        let k: DVector<f64> = self.p.column(Y) / s;
        let innovation = y / Y_SCALE - self.x[Y];
        self.x += &k * innovation;
        self.p -= &k * k.transpose() * s;
        // Keep the covariance symmetric against rounding.
        let sym = (&self.p + self.p.transpose()) * 0.5;
        self.p = sym;
        true
    }

    /// One sigma point `s` (scaled state) integrated over the sample interval.
    fn propagate(&self, s: &mut [f64], openings: &[Opening<f64>]) {
        let m = &self.model;
        let p = m.params();
        let h = self.ts / f64::from(self.substeps);
        let (ms_a, ms_b) = (self.mass_scale[0], self.mass_scale[1]);
        let get = |i: usize| s.get(i).copied().unwrap_or(0.0);
        // Parameters of this sigma point, held over the interval (logarithms kept in range).
        let _ = friction::friction_force::<f64>;
        let theta = [get(TH1).min(20.0).exp(), get(TH2).min(20.0).exp()];
        let d = get(LD).min(20.0).exp();
        let f = self.i_f.map_or(p.f, |i| get(i).min(20.0).exp());
        let kz_over_f = p.k_z / f;
        let [c_supp, c_ex] = self.i_c.map_or([1.0, 1.0], |i| [get(i), get(i + 1)]);
        let (mut y, mut v, mut z) = (get(Y) * Y_SCALE, get(V) * V_SCALE, get(Z));
        let (mut m_a, mut m_b) = (get(MA) * ms_a, get(MB) * ms_b);
        for &opening in openings {
            let p_a = m.pressure_a(m_a, y);
            let p_b = m.pressure_b(m_b, y);
            let phi = m.basis().phi(y);
            let load = phi[0] * theta[0] + phi[1] * theta[1];
            // The damping is integrated implicitly (a sigma point far out in ln D would make
            // explicit Euler diverge once D h / M > 2); the rest of (1) explicitly.
            let force = -load - friction::friction_force(0.0, f, v, z) + m.pressure_force(p_a, p_b);
            let w_supp = if opening.supp > 0.0 { c_supp * m.supply_flow(p_a) * opening.supp } else { 0.0 };
            let w_ex = if opening.ex > 0.0 { c_ex * m.exhaust_flow(p_a) * opening.ex } else { 0.0 };
            let dm_b = m.restriction_flow(p_b);
            // The |v| z part of the LuGre state integrated exactly, as in the observer.
            let z_next = z * (-(kz_over_f * v.abs() * h)).exp() + kz_over_f * h * v;
            y += h * v;
            v = (v + h * force * m.inv_m()) / (1.0 + h * d * m.inv_m());
            z = z_next;
            m_a = (m_a + h * (w_supp - w_ex)).max(0.0);
            m_b = (m_b + h * dm_b).max(0.0);
            if self.stops {
                // The stops as the truth plants have them: inelastic and rigid.
                let x = m.end_stop_clamp(PlantState { y, v, z, m_a, m_b });
                (y, v) = (x.y, x.v);
            }
        }
        let mut set = |i: usize, value: f64| {
            if let Some(slot) = s.get_mut(i) {
                *slot = value;
            }
        };
        set(Y, y / Y_SCALE);
        set(V, v / V_SCALE);
        set(Z, z);
        set(MA, m_a / ms_a);
        set(MB, m_b / ms_b);
    }
}

/// Duties clamped into `[0, 1]`, a non-finite one as a closed valve, as the observer does.
fn clamp_duties(u: Duties<f64>) -> (Duties<f64>, DutyCheck) {
    let mut check = DutyCheck::Ok;
    let mut fix = |x: f64| {
        if !x.is_finite() {
            check = DutyCheck::NonFinite;
            0.0
        } else if !(0.0..=1.0).contains(&x) {
            if check == DutyCheck::Ok {
                check = DutyCheck::Clamped;
            }
            x.max(0.0).min(1.0)
        } else {
            x
        }
    };
    let d = Duties { supp: fix(u.supp), ex: fix(u.ex) };
    (d, check)
}

/// Make `p` symmetric with a diagonal of at least [`VARIANCE_FLOOR`].
fn repair(p: &mut DMatrix<f64>) {
    let sym = (&*p + p.transpose()) * 0.5;
    *p = sym;
    for i in 0..p.nrows() {
        if !(p[(i, i)] >= VARIANCE_FLOOR) {
            p[(i, i)] = VARIANCE_FLOOR;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_model::Scenario;

    fn run(sc: &Scenario, noise: UkfConfig) -> (Vec<f64>, Ukf) {
        let mut sim = sc.simulate().unwrap();
        let first = sim.next().unwrap();
        let mut ukf =
            Ukf::new(&Config::default(), noise, Sample { position: first.y_meas, duties: first.duties }).unwrap();
        let mut err = Vec::new();
        for s in sim {
            let e = ukf.update(&Sample { position: s.y_meas, duties: s.duties });
            if s.t >= sc.duration - 2.5 {
                err.push((e.p_hat_a - s.truth.p_a).abs());
            }
        }
        (err, ukf)
    }

    #[test]
    fn on_the_exact_plant_it_finds_the_pressure_and_the_load() {
        // Clean plant, 25 s from the paper's first initial condition: the last period's
        // pressure within 1 kPa (measured 0.13 kPa), theta within 5 % (measured 0.3 %, 2 %).
        let sc = Scenario { duration: 25.0, ..Scenario::clean() };
        let (err, ukf) = run(&sc, UkfConfig::default());
        let mean = err.iter().sum::<f64>() / err.len() as f64;
        let e = ukf.estimate();
        println!("clean 25 s: mean {mean:.0} Pa, theta {:?}, D {:.0}", e.theta_hat, e.d_hat);
        assert!(mean < 1e3, "{mean}");
        assert!((e.theta_hat[0] / 4.0 - 1.0).abs() < 0.05 && (e.theta_hat[1] / 5.0 - 1.0).abs() < 0.05, "{e:?}");
    }

    #[test]
    fn bad_samples_are_reported_and_the_state_stays_finite() {
        let first = Sample { position: 0.0, duties: Duties::CLOSED };
        let mut ukf = Ukf::new(&Config::default(), UkfConfig::default(), first).unwrap();
        let e = ukf.update(&Sample { position: f64::NAN, duties: Duties { supp: 2.0, ex: f64::NAN } });
        assert_eq!((e.status.position, e.status.duties), (PositionCheck::NonFinite, DutyCheck::NonFinite));
        let e = ukf.update(&Sample { position: 1.0, duties: Duties::CLOSED });
        assert_eq!(e.status.position, PositionCheck::OutOfRange);
        assert!(e.is_finite());
        let e = ukf.update(&Sample { position: 1e-5, duties: Duties::CLOSED });
        assert!(e.status.is_ok() && e.is_finite(), "{e:?}");
        assert!(Ukf::new(&Config::default(), UkfConfig { q_mass: -1.0, ..UkfConfig::default() }, first).is_err());
        assert!(Ukf::new(&Config::default(), UkfConfig::default(), Sample { position: f64::NAN, ..first }).is_err());
    }

    /// A sigma point driven into a stop does not pass it, as the truth's piston does not,
    /// when the configuration has end stops; without them it passes through.
    #[test]
    fn a_sigma_point_stops_at_the_end_stops_of_the_configuration() {
        let y_max = Config::<f64>::default().params.y_max;
        for (y0, v0, stop) in [(1e-5, -1.0, 0.0), (y_max - 1e-5, 1.0, y_max)] {
            let first = Sample { position: y0, duties: Duties::CLOSED };
            let closed = [Opening { supp: 0.0, ex: 0.0 }; 5];
            let with = Ukf::new(&Config::default(), UkfConfig::default(), first).unwrap();
            let without =
                Ukf::new(&Config { end_stops: None, ..Config::default() }, UkfConfig::default(), first).unwrap();
            let mut s: Vec<f64> = with.x.iter().copied().collect();
            s[V] = v0 / V_SCALE;
            let mut t = s.clone();
            with.propagate(&mut s, &closed);
            without.propagate(&mut t, &closed);
            // On the stop or back off it (the friction state the fast motion wound up may
            // push the piston away), never past it.
            assert!((s[Y] * Y_SCALE - stop) * v0 <= 0.0, "{s:?}");
            assert!((t[Y] * Y_SCALE - stop) * v0 > 1e-4, "without stops it passes: {t:?}");
        }
    }

    /// The sigma points see the valve flows as the observer of the same configuration
    /// delivers them: pulsed from the period's start on the default, spread evenly with
    /// mean-value timing.
    #[test]
    fn the_valve_flows_follow_the_configurations_timing() {
        let first = Sample { position: 1e-3, duties: Duties::CLOSED };
        let duties = Duties { supp: 0.6, ex: 0.0 };
        for config in [Config::default(), Config { valve_timing: ValveTiming::MeanValue, ..Config::default() }] {
            let mut ukf = Ukf::new(&config, UkfConfig::default(), first).unwrap();
            let opening = ukf.model.mean_opening(duties);
            let mut pwm = PwmPhase::default();
            let n = config.discretisation.substeps();
            for _ in 0..3 {
                ukf.update(&Sample { position: 1e-3, duties });
                pwm.begin_sample(config.valve_timing, opening);
                let want: Vec<Opening<f64>> = (0..n).map(|_| pwm.next(config.valve_timing, opening, n)).collect();
                assert_eq!(ukf.openings, want);
            }
            let total: f64 = ukf.openings.iter().map(|o| o.supp).sum();
            match config.valve_timing {
                // The third sample of a 10-sample period at a 0.6 duty: fully open.
                ValveTiming::Pulsed { .. } => assert_eq!(total, f64::from(n)),
                ValveTiming::MeanValue => assert!(ukf.openings.iter().all(|o| *o == opening)),
            }
            assert!(opening.supp > 0.0 && opening.supp < 1.0, "{opening:?}");
            // A fault takes the PWM phase back with the state, as the observer's rollback.
            let (x, pwm) = (ukf.x.clone(), ukf.pwm);
            ukf.p[(0, 0)] = f64::NAN;
            let e = ukf.update(&Sample { position: 1e-3, duties });
            assert!(e.status.fault, "{e:?}");
            assert_eq!((&ukf.x, ukf.pwm), (&x, pwm));
        }
    }

    #[test]
    fn the_extra_parameters_extend_the_state() {
        let first = Sample { position: 0.0, duties: Duties::CLOSED };
        let all = UkfConfig { estimate: UkfParams { coulomb: true, conductances: true }, ..UkfConfig::default() };
        let ukf = Ukf::new(&Config::default(), all, first).unwrap();
        assert_eq!(ukf.dimension(), 11);
        let e = ukf.estimate();
        assert!((e.f_hat - 300.0).abs() < 1e-9 && e.c_scale == [1.0, 1.0], "{e:?}");
        assert_eq!(Ukf::new(&Config::default(), UkfConfig::default(), first).unwrap().dimension(), 8);
    }
}
