//! The discrete-time adaptive observer (design ref. 5): full and reduced order.

mod full;
mod reduced;

pub use full::full_order_rhs;
pub use reduced::reduced_order_rhs;

use clutch_model::{Duties, Model, Opening, Real};

use crate::compensated::Acc;
use crate::config::{Config, Discretisation, Order, ValidConfig};
use crate::error::ConfigError;
use crate::estimate::{DutyCheck, Estimate, PositionCheck, Sample, Status};
use crate::gains::Gains;
use crate::gating::{Gating, History};

/// The continuous observer state `(y_hat, v_hat, z_hat, m_hat_A, m_hat_B, theta_hat,
/// D_hat)`, and the type of its time derivative.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverVector<T> {
    /// `y_hat`, m (rate: m/s).
    pub y_hat: T,
    /// `v_hat`, m/s (rate: m/s^2).
    pub v_hat: T,
    /// `z_hat` (rate: 1/s).
    pub z_hat: T,
    /// `m_hat_A`, kg (rate: kg/s).
    pub m_hat_a: T,
    /// `m_hat_B`, kg (rate: kg/s).
    pub m_hat_b: T,
    /// `theta_hat` (rate: 1/s).
    pub theta_hat: [T; 2],
    /// `D_hat`, N s/m (rate: N/m).
    pub d_hat: T,
}

/// The measured signals the continuous observer is driven by at one instant.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RhsInput<T> {
    /// Measured position `y`, m (used in the volumes and in (18a)).
    pub y: T,
    /// Measured velocity `dy/dt`, m/s. The discrete observer never differentiates `y`:
    /// it passes the displacement of a sub-step divided by the sub-step, so that
    /// `h l (dy/dt - v_hat)` is the increment of Appendix B.
    pub dy_dt: T,
    /// Valve openings (12)-(13) of the applied duties.
    pub opening: Opening<T>,
    /// Gamma in force (schedule applied).
    pub gamma: [[T; 2]; 2],
}

/// Everything of (18b)-(20) that the two orders share; `y_phi` is where `phi` is evaluated.
#[inline]
fn shared_rhs<T: Real>(
    model: &Model<T>,
    g: &Gains<T>,
    x: &ObserverVector<T>,
    inp: &RhsInput<T>,
    y_phi: T,
) -> ObserverVector<T> {
    let p = model.params();
    // The injection factor (dy/dt - v_hat) of every correction term.
    let innov = inp.dy_dt - x.v_hat;
    let phi = model.basis().phi(y_phi);
    // Pressures from the estimated masses at the measured volumes, (2)-(3).
    let inv_va = T::ONE / model.volume_a(inp.y);
    let p_a = model.rt() * x.m_hat_a * inv_va;
    let p_b = model.pressure_b(x.m_hat_b, inp.y);
    // (18b): M dv_hat/dt = -phi^T theta_hat - (D_hat v_hat + F z_hat) + pressure force + l_v (dy/dt - v_hat)
    let load = phi[0] * x.theta_hat[0] + phi[1] * x.theta_hat[1];
    let friction = clutch_model::friction::friction_force(x.d_hat, p.f, x.v_hat, x.z_hat);
    let force = -load - friction + model.pressure_force(p_a, p_b) + g.l_v * innov;
    // (18c): dz_hat/dt = (K_z/F)(v_hat - |dy/dt| z_hat); note |dy/dt|, not |v_hat|
    let dz = model.kz_over_f() * (x.v_hat - inp.dy_dt.abs() * x.z_hat);
    // (18d): dm_hat_A/dt = w_v(p_hat_A, u) + (l_m / V_A(y)) (dy/dt - v_hat)
    let dm_a = model.valve_flow_opening(p_a, inp.opening) + g.l_m * inv_va * innov;
    // (18e): dm_hat_B/dt = w_r(p_hat_B)
    let dm_b = model.restriction_flow(p_b);
    // (19): dtheta_hat/dt = -Gamma phi (dy/dt - v_hat)
    let [[g11, g12], [g21, g22]] = inp.gamma;
    let dtheta = [-(g11 * phi[0] + g12 * phi[1]) * innov, -(g21 * phi[0] + g22 * phi[1]) * innov];
    // (20): dD_hat/dt = -gamma_D v_hat (dy/dt - v_hat); (21g) then reads dD~/dt = gamma_D v_hat v~
    let dd = -g.gamma_d * x.v_hat * innov;
    ObserverVector {
        y_hat: T::ZERO,
        v_hat: force * model.inv_m(),
        z_hat: dz,
        m_hat_a: dm_a,
        m_hat_b: dm_b,
        theta_hat: dtheta,
        d_hat: dd,
    }
}

/// Right-hand side of the chosen order (section 4 of the design reference).
#[inline]
pub fn observer_rhs<T: Real>(
    order: Order,
    model: &Model<T>,
    gains: &Gains<T>,
    x: &ObserverVector<T>,
    input: &RhsInput<T>,
) -> ObserverVector<T> {
    match order {
        Order::Full => full_order_rhs(model, gains, x, input),
        Order::Reduced => reduced_order_rhs(model, gains, x, input),
    }
}

/// The integrated quantities: what a sub-step changes, and what a fault rolls back.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
struct Core<T> {
    y_hat: Acc<T>,
    v_hat: T,
    z_hat: T,
    m_hat_a: Acc<T>,
    m_hat_b: Acc<T>,
    theta_hat: [Acc<T>; 2],
    d_hat: Acc<T>,
    /// Position at the end of the last interval: the last accepted sample, or its
    /// open-loop extrapolation after rejected samples.
    y_prev: T,
    /// Displacement of the last interval (used by `PaperImpulse`).
    delta_prev: T,
}

impl<T: Real> Core<T> {
    fn vector(&self) -> ObserverVector<T> {
        ObserverVector {
            y_hat: self.y_hat.get(),
            v_hat: self.v_hat,
            z_hat: self.z_hat,
            m_hat_a: self.m_hat_a.get(),
            m_hat_b: self.m_hat_b.get(),
            theta_hat: [self.theta_hat[0].get(), self.theta_hat[1].get()],
            d_hat: self.d_hat.get(),
        }
    }

    fn is_finite(&self) -> bool {
        let v = self.vector();
        [
            v.y_hat,
            v.v_hat,
            v.z_hat,
            v.m_hat_a,
            v.m_hat_b,
            v.theta_hat[0],
            v.theta_hat[1],
            v.d_hat,
            self.y_prev,
            self.delta_prev,
        ]
        .iter()
        .all(|x| x.is_finite())
    }
}

/// The complete, `Copy` state of an observer: save it with [`Observer::state`] and
/// restore it with [`Observer::restore`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct ObserverState<T> {
    core: Core<T>,
    history: History,
    /// Samples left during which adaptation stays held after a re-anchoring.
    settle_left: u32,
    last: Estimate<T>,
    samples: u64,
}

impl<T: Real> ObserverState<T> {
    /// The continuous state vector.
    pub fn vector(&self) -> ObserverVector<T> {
        self.core.vector()
    }

    /// The estimate after the last sample.
    pub fn estimate(&self) -> Estimate<T> {
        self.last
    }

    /// Samples processed, the first one included.
    pub fn samples(&self) -> u64 {
        self.samples
    }
}

/// Constants of the discrete scheme, computed once at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Derived<T> {
    n: u16,
    /// Sub-step `h = Ts / N`, s.
    h: T,
    /// `1 / Ts`, 1/s.
    inv_ts: T,
    /// `1 / N`.
    inv_n: T,
    /// `K_z / F`, 1/m.
    kz_over_f: T,
    y_lo: T,
    y_hi: T,
}

/// The signals of one sub-step: measured position, `dy/dt`, the exact decay factor of
/// `z_hat` over the sub-step, and the valve openings.
#[derive(Debug, Clone, Copy)]
struct Substep<T> {
    y: T,
    dy_dt: T,
    z_decay: T,
    opening: Opening<T>,
}

/// The adaptive observer, full or reduced order, generic over `f32`/`f64`.
///
/// ```
/// use clutch_observer::{Config, Observer, Sample};
/// use clutch_model::Duties;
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
    k: Derived<T>,
    st: ObserverState<T>,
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
        let n = cfg.discretisation.substeps();
        let k = Derived {
            n,
            h: cfg.sample_period / T::from_u32(u32::from(n)),
            inv_ts: T::ONE / cfg.sample_period,
            inv_n: T::ONE / T::from_u32(u32::from(n)),
            kz_over_f: p.k_z / p.f,
            y_lo: -cfg.input.margin,
            y_hi: p.y_max + cfg.input.margin,
        };
        let y0 = first.position;
        if !(y0.is_finite() && y0 >= k.y_lo && y0 <= k.y_hi) {
            return Err(ConfigError::FirstSample { value: y0.to_f64(), min: k.y_lo.to_f64(), max: k.y_hi.to_f64() });
        }
        let window = match cfg.gating {
            Gating::Travel { window, .. } => window,
            Gating::Always | Gating::Never => 0,
        };
        let mut history = History::new(window);
        history.push(y0);
        let core = Core {
            y_hat: Acc::new(y0),
            v_hat: T::ZERO,
            z_hat: T::ZERO,
            m_hat_a: Acc::new(model.mass_a(p.p_0, y0)),
            m_hat_b: Acc::new(model.mass_b(p.p_0, y0)),
            theta_hat: [Acc::new(cfg.theta0[0]), Acc::new(cfg.theta0[1])],
            d_hat: Acc::new(cfg.d0),
            y_prev: y0,
            delta_prev: T::ZERO,
        };
        let mut st = ObserverState { core, history, settle_left: 0, last: Estimate::default(), samples: 1 };
        let mut obs = Self { cfg, model, k, st };
        st.last = obs.make_estimate(&st.core, y0, false, Status::default());
        obs.st = st;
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
        self.st
    }

    /// Continue from a saved state (of an observer with the same configuration).
    pub fn restore(&mut self, state: ObserverState<T>) {
        self.st = state;
    }

    /// The estimate after the last sample.
    pub fn estimate(&self) -> Estimate<T> {
        self.st.last
    }

    fn make_estimate(&self, core: &Core<T>, y: T, adapting: bool, status: Status) -> Estimate<T> {
        let v = core.vector();
        Estimate {
            y_hat: match self.cfg.order {
                Order::Full => v.y_hat,
                Order::Reduced => y,
            },
            v_hat: v.v_hat,
            z_hat: v.z_hat,
            m_hat_a: v.m_hat_a,
            m_hat_b: v.m_hat_b,
            p_hat_a: self.model.pressure_a(v.m_hat_a, y),
            p_hat_b: self.model.pressure_b(v.m_hat_b, y),
            theta_hat: v.theta_hat,
            d_hat: v.d_hat,
            adapting,
            status,
        }
    }

    /// Clamp the duties into `[0, 1]`; NaN or infinite duties count as closed valves.
    fn check_duties(u: Duties<T>) -> (Duties<T>, DutyCheck) {
        let mut check = DutyCheck::Ok;
        let mut fix = |x: T| {
            if !x.is_finite() {
                check = DutyCheck::NonFinite;
                T::ZERO
            } else if x < T::ZERO || x > T::ONE {
                if check == DutyCheck::Ok {
                    check = DutyCheck::Clamped;
                }
                x.max(T::ZERO).min(T::ONE)
            } else {
                x
            }
        };
        let d = Duties { supp: fix(u.supp), ex: fix(u.ex) };
        (d, check)
    }

    /// Consume one sample and return the estimate at its time.
    ///
    /// Integrates the interval that ended at this sample (design ref. 5) with the duties
    /// applied during it. Bad input never panics and never makes the state non-finite: see
    /// [`InputPolicy`](crate::InputPolicy) for what is rejected and what the status says.
    pub fn update(&mut self, sample: &Sample<T>) -> Estimate<T> {
        // Only the integrated quantities are copied: the rest is updated in place.
        let before = self.st.core;
        let mut core = before;
        let (duties, duty_check) = Self::check_duties(sample.duties);
        let opening = self.model.mean_opening(duties);
        let y = sample.position;
        let policy = self.cfg.input;
        let prev_misses = self.st.last.status.misses;
        let was_stale = self.st.last.status.stale;
        let predicted = core.y_prev + core.v_hat * self.cfg.sample_period;
        let allowed_jump = policy.max_jump * T::from_u32(prev_misses.saturating_add(1));
        let check = if !y.is_finite() {
            PositionCheck::NonFinite
        } else if y < self.k.y_lo || y > self.k.y_hi {
            PositionCheck::OutOfRange
        } else if was_stale {
            PositionCheck::Reanchored
        } else if (y - predicted).abs() > allowed_jump {
            PositionCheck::Jump
        } else {
            PositionCheck::Accepted
        };

        let (adapting, y_report) = match check {
            PositionCheck::Accepted => {
                let y0 = core.y_prev;
                let delta = y - y0;
                self.st.history.push(y);
                let adapt = self.gate(&self.st.history) && self.st.settle_left == 0;
                self.st.settle_left = self.st.settle_left.saturating_sub(1);
                self.integrate(&mut core, y0, delta, opening, adapt);
                core.delta_prev = delta;
                core.y_prev = y;
                (adapt, y)
            }
            PositionCheck::Reanchored => {
                // After a long dropout the displacement since the last good sample is
                // unknown: predict this interval open-loop and restart from y.
                self.integrate_open_loop(&mut core, y, opening);
                if self.cfg.order == Order::Full {
                    core.y_hat.set(y);
                }
                self.st.history.clear();
                self.st.history.push(y);
                self.st.settle_left = policy.settle;
                core.delta_prev = T::ZERO;
                core.y_prev = y;
                (false, y)
            }
            PositionCheck::NonFinite | PositionCheck::OutOfRange | PositionCheck::Jump => {
                let y0 = core.y_prev;
                self.integrate_open_loop(&mut core, y0, opening);
                (false, core.y_prev)
            }
        };
        let misses = if matches!(check, PositionCheck::Accepted | PositionCheck::Reanchored) {
            0
        } else {
            prev_misses.saturating_add(1)
        };
        let mut status =
            Status { position: check, duties: duty_check, misses, stale: misses >= policy.stale_after, fault: false };
        let y_report = if core.is_finite() {
            y_report
        } else {
            core = before;
            status.fault = true;
            before.y_prev
        };
        self.st.core = core;
        self.st.samples = self.st.samples.saturating_add(1);
        let est = self.make_estimate(&core, y_report, adapting && !status.fault, status);
        self.st.last = est;
        est
    }

    fn gate(&self, history: &History) -> bool {
        match self.cfg.gating {
            Gating::Always => true,
            Gating::Never => false,
            Gating::Travel { window, min_travel } => history.travelled(window, min_travel),
        }
    }

    /// The Gamma in force at position `y_phi`.
    #[inline]
    fn gamma_at(&self, y_phi: T) -> [[T; 2]; 2] {
        let f = self.cfg.schedule.map_or(T::ONE, |s| s.factor_at(y_phi));
        let [[a, b], [c, d]] = self.cfg.gains.gamma;
        [[a * f, b * f], [c * f, d * f]]
    }

    /// One explicit Euler sub-step of length `h` (design ref. 5), with the exact update
    /// of the `|dy/dt| z_hat` part of (18c): `z' = z exp(-(K_z/F)|dy/dt| h) + (K_z/F) h v_hat`.
    /// Plain Euler of that term is unstable once `(K_z/F)|dy/dt| h > 2`.
    #[inline]
    fn substep(&self, st: &mut Core<T>, gains: &Gains<T>, step: Substep<T>, adapt: bool) {
        let Substep { y, dy_dt, z_decay, opening } = step;
        let h = self.k.h;
        let x = st.vector();
        let y_phi = match self.cfg.order {
            Order::Full => x.y_hat,
            Order::Reduced => y,
        };
        let input = RhsInput { y, dy_dt, opening, gamma: self.gamma_at(y_phi) };
        let d = observer_rhs(self.cfg.order, &self.model, gains, &x, &input);
        if self.cfg.order == Order::Full {
            st.y_hat.add(h * d.y_hat);
        }
        st.v_hat = x.v_hat + h * d.v_hat;
        // Deviation from plain Euler of (18c), see above.
        st.z_hat = x.z_hat * z_decay + self.k.kz_over_f * h * x.v_hat;
        st.m_hat_a.add(h * d.m_hat_a);
        st.m_hat_b.add(h * d.m_hat_b);
        if adapt {
            let proj = &self.cfg.projection;
            // (19)-(20), Euler, then projected onto the box.
            for (acc, rate) in st.theta_hat.iter_mut().zip(d.theta_hat) {
                acc.add(h * rate);
            }
            let th = proj.theta([st.theta_hat[0].get(), st.theta_hat[1].get()]);
            st.theta_hat[0].set(th[0]);
            st.theta_hat[1].set(th[1]);
            st.d_hat.add(h * d.d_hat);
            st.d_hat.set(proj.d(st.d_hat.get()));
        }
    }

    /// Integrate the interval `[t_(k-1), t_k]` that started at measured position `y0` and
    /// moved by `delta`.
    fn integrate(&self, st: &mut Core<T>, y0: T, delta: T, opening: Opening<T>, adapt: bool) {
        let gains = self.cfg.gains;
        let (n, h) = (self.k.n, self.k.h);
        match self.cfg.discretisation {
            Discretisation::Interval { .. } => {
                // dy/dt = (y_k - y_(k-1)) / Ts, constant on the interval; y interpolated at
                // the middle of each sub-step.
                let dy_dt = delta * self.k.inv_ts;
                let z_decay = (-(self.k.kz_over_f * dy_dt.abs() * h)).exp();
                for i in 0..n {
                    let frac = (T::from_u32(u32::from(i)) + T::HALF) * self.k.inv_n;
                    self.substep(st, &gains, Substep { y: y0 + frac * delta, dy_dt, z_decay, opening }, adapt);
                }
            }
            Discretisation::PaperImpulse { .. } => {
                // Appendix B read literally: the increment of the previous interval enters
                // the first sub-step, y_(k-1) is held for all of them.
                let impulse = st.delta_prev / h;
                let z_first = (-(self.k.kz_over_f * st.delta_prev.abs())).exp();
                for i in 0..n {
                    let (dy_dt, z_decay) = if i == 0 { (impulse, z_first) } else { (T::ZERO, T::ONE) };
                    self.substep(st, &gains, Substep { y: y0, dy_dt, z_decay, opening }, adapt);
                }
            }
        }
    }

    /// Predict an interval without a measurement: no injection (`l_y = 0` and
    /// `dy/dt = v_hat`, so every `l (dy/dt - v_hat)` vanishes), no adaptation, and the
    /// position for the volumes extrapolated with `v_hat` from `y0`.
    fn integrate_open_loop(&self, st: &mut Core<T>, y0: T, opening: Opening<T>) {
        let gains = Gains { l_y: T::ZERO, ..self.cfg.gains };
        let h = self.k.h;
        let mut y = y0;
        for _ in 0..self.k.n {
            let v = st.v_hat;
            let z_decay = (-(self.k.kz_over_f * v.abs() * h)).exp();
            self.substep(st, &gains, Substep { y: y + T::HALF * h * v, dy_dt: v, z_decay, opening }, false);
            y += h * v;
        }
        // Keep the extrapolated position inside the accepted range.
        st.y_prev = y.max(self.k.y_lo).min(self.k.y_hi);
        st.delta_prev = T::ZERO;
    }
}
