//! The discrete-time scheme of docs/design.md §5.1 and §5.2: how one sample interval is
//! integrated in `N` explicit Euler sub-steps, in the default `Interval` reading, in the
//! literal Appendix B reading (`PaperImpulse`), and open-loop when the sample cannot be used
//! (docs/design.md §5.8).

use clutch_model::{Model, Opening, Real};

use super::shared::{observer_rhs, RhsInput};
use super::state::Integrated;
use crate::config::{Config, Discretisation, Order};
use crate::friction::{Friction, FrictionDrive, FrictionSpeed};
use crate::gains::Gains;
use crate::projection::Projection;
use crate::regression::{Regression, RegressionConstants};

/// Distance from an end stop within which a sample checks the stops in its sub-steps, m:
/// three times what the fastest stroke (0.17 m/s) covers in a 1 ms sample.
const STOP_REACH: f64 = 5e-4;

/// Constants of the discrete scheme, computed once at construction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(crate) struct Scheme<T> {
    /// Sub-steps per sample `N`.
    substeps: u16,
    /// Sub-step `h = Ts / N`, s.
    h: T,
    /// `1 / Ts`, 1/s.
    inv_ts: T,
    /// `1 / N`.
    inv_n: T,
    /// `K_z / F`, 1/m.
    kz_over_f: T,
    /// Gain per sample of the drive's `dy/dt` low-pass, `1 - exp(-Ts / tau)`, 0 when unused.
    drive_filter: T,
    /// The same for the `Filtered` speed's low-pass.
    speed_filter: T,
    /// Constants of the least-squares adaptation, if configured.
    pub(crate) regression: Option<RegressionConstants<T>>,
    /// The end stops: the positions at or below and at or above which the piston is on
    /// one (`tol` and `y_max - tol` for the measured position of the reduced order, the
    /// stops themselves for `y_hat`, which is put on them exactly), if configured.
    stops: Option<(T, T)>,
    /// The stroke `y_max`, m.
    y_max: T,
    /// Whether the order is the full one (it integrates `y_hat`).
    full: bool,
}

/// The signals of one sub-step: measured position, `dy/dt`, the speed of (18c) and the
/// exact decay factor of `z_hat` it gives over the sub-step, and the valve openings.
#[derive(Debug, Clone, Copy)]
struct Substep<T> {
    y: T,
    dy_dt: T,
    speed: T,
    z_decay: T,
    /// The velocity that drives (18c), `None` for `v_hat`.
    z_drive: Option<T>,
    opening: Opening<T>,
    /// Whether the sample is near enough to an end stop for the stops to be checked.
    near_stop: bool,
}

impl<T: Real> Scheme<T> {
    /// The constants for `cfg` on `model`.
    pub(crate) fn new(cfg: &Config<T>, model: &Model<T>) -> Self {
        let p = model.params();
        let n = cfg.discretisation.substeps();
        Self {
            substeps: n,
            h: cfg.sample_period / T::from_u32(u32::from(n)),
            inv_ts: T::ONE / cfg.sample_period,
            inv_n: T::ONE / T::from_u32(u32::from(n)),
            kz_over_f: p.k_z / p.f,
            drive_filter: if cfg.friction.filters_drive() {
                T::ONE - (-(cfg.sample_period / cfg.friction.filter_tau)).exp()
            } else {
                T::ZERO
            },
            speed_filter: cfg.friction.speed.tau().map_or(T::ZERO, |&tau| T::ONE - (-(cfg.sample_period / tau)).exp()),
            stops: cfg.end_stops.map(|tol| {
                let tol = if cfg.order == Order::Full { T::ZERO } else { tol };
                (tol, p.y_max - tol)
            }),
            y_max: p.y_max,
            full: cfg.order == Order::Full,
            regression: cfg.adaptation.least_squares().map(|ls| {
                let wide = (T::from_f64(1e-12), T::from_f64(1e12));
                let bounds = match cfg.projection {
                    Projection::Box { theta_min, theta_max, d_min, d_max } => (theta_min, theta_max, [d_min, d_max]),
                    Projection::None => ([wide.0; 2], [wide.1; 2], [wide.0, wide.1]),
                };
                RegressionConstants::new(ls, p.k_z / p.f, cfg.sample_period, bounds)
            }),
        }
    }

    /// One explicit Euler sub-step of length `h` (docs/design.md §5.1), with the exact update
    /// of the `|dy/dt| z_hat` part of (18c): `z' = z exp(-(K_z/F)|dy/dt| h) + (K_z/F) h v_hat`.
    /// Plain Euler of that term is unstable once `(K_z/F)|dy/dt| h > 2`.
    #[inline(always)]
    fn substep(
        &self,
        cfg: &Config<T>,
        model: &Model<T>,
        gains: &Gains<T>,
        x: &mut Integrated<T>,
        step: Substep<T>,
        adapt: bool,
    ) {
        let Substep { y, dy_dt, speed, z_decay, z_drive, opening, near_stop } = step;
        let h = self.h;
        let v = x.vector();
        let y_phi = match cfg.order {
            Order::Full => v.y_hat,
            Order::Reduced => y,
        };
        let gamma = match &cfg.schedule {
            Some(s) => s.gamma_at(gains.gamma, y_phi),
            None => gains.gamma,
        };
        let (gamma_f, gamma_c) = cfg.extra_adaptation.gains();
        let input =
            RhsInput { y, dy_dt, friction_speed: speed, opening, gamma, gamma_f, gamma_c, dead_zone: cfg.dead_zone };
        let d = observer_rhs(cfg.order, model, gains, &v, &input);
        if cfg.order == Order::Full {
            x.y_hat.add(h * d.y_hat);
        }
        x.v_hat = v.v_hat + h * d.v_hat;
        if let (Some((low, high)), true) = (self.stops, near_stop) {
            // The stops (docs/design.md §5.10): held while the net force pushes into one,
            // the velocity into it removed, y_hat kept on the stroke. Checked only in a
            // sample that starts within STOP_REACH of a stop (near_stop).
            if y_phi <= low {
                if v.v_hat <= T::ZERO && d.v_hat <= T::ZERO {
                    x.v_hat = T::ZERO;
                }
            } else if y_phi >= high && v.v_hat >= T::ZERO && d.v_hat >= T::ZERO {
                x.v_hat = T::ZERO;
            }
            if cfg.order == Order::Full {
                let y_hat = x.y_hat.get();
                if y_hat < T::ZERO {
                    x.y_hat.set(T::ZERO);
                    x.v_hat = x.v_hat.at_least(T::ZERO);
                } else if y_hat > self.y_max {
                    x.y_hat.set(self.y_max);
                    x.v_hat = x.v_hat.at_most(T::ZERO);
                }
            }
        }
        // Deviation from plain Euler of (18c), see above; bounded if configured, and driven
        // by v_hat unless the configuration says otherwise.
        let drive = z_drive.unwrap_or(v.v_hat);
        x.z_hat = cfg.friction.bound(v.z_hat * z_decay + self.kz_over_f * h * drive);
        x.m_hat_a.add(h * d.m_hat_a);
        x.m_hat_b.add(h * d.m_hat_b);
        if adapt {
            let proj = &cfg.projection;
            let mut d = d;
            if cfg.leakage.any() {
                // Leakage toward the nominal model (leakage.rs): rate -= sigma (x_hat - x_nominal).
                let (l, p) = (&cfg.leakage, model.params());
                d.theta_hat[0] -= l.theta * (v.theta_hat[0] - p.theta[0]);
                d.theta_hat[1] -= l.theta * (v.theta_hat[1] - p.theta[1]);
                d.d_hat -= l.d * (v.d_hat - p.d);
                d.f_hat -= l.extra * (v.f_hat - p.f);
                d.c_scale[0] -= l.extra * (v.c_scale[0] - T::ONE);
                d.c_scale[1] -= l.extra * (v.c_scale[1] - T::ONE);
            }
            // (19)-(20), Euler, then projected onto the box.
            for (acc, rate) in x.theta_hat.iter_mut().zip(d.theta_hat) {
                acc.add(h * rate);
            }
            let th = proj.theta([x.theta_hat[0].get(), x.theta_hat[1].get()]);
            x.theta_hat[0].set(th[0]);
            x.theta_hat[1].set(th[1]);
            x.d_hat.add(h * d.d_hat);
            x.d_hat.set(proj.d(x.d_hat.get()));
            let extra = &cfg.extra_adaptation;
            if let Some(law) = &extra.coulomb {
                x.f_hat.add(h * d.f_hat);
                x.f_hat.set(law.project(x.f_hat.get()));
            }
            if let Some(law) = &extra.conductances {
                for (acc, rate) in x.c_scale.iter_mut().zip(d.c_scale) {
                    acc.add(h * rate);
                    acc.set(law.project(acc.get()));
                }
            }
        }
    }

    /// Integrate the interval `[t_(k-1), t_k]` that started at measured position `y0` and
    /// moved by `delta`, with the duties' `opening`; adapt if `adapt`.
    // One call site (Observer::update): inlined, so that every build of it (the Rust
    // firmware, the C interface) gets the same code; the C library kept it out of line.
    #[inline(always)]
    pub(crate) fn integrate(
        &self,
        cfg: &Config<T>,
        model: &Model<T>,
        (x, mut reg): (&mut Integrated<T>, Option<&mut Regression<T>>),
        (y0, delta): (T, T),
        opening: Opening<T>,
        adapt: bool,
    ) {
        let gains = &cfg.gains;
        let h = self.h;
        // The gradient laws adapt only where the least squares do not.
        let adapt = adapt && reg.is_none();
        x.pwm.begin_sample(cfg.valve_timing, opening);
        match cfg.discretisation {
            Discretisation::Interval { .. } => {
                // dy/dt = (y_k - y_(k-1)) / Ts, constant on the interval; y interpolated at
                // the middle of each sub-step.
                let dy_dt = delta * self.inv_ts;
                let (speed, raw) = self.friction_speed(cfg, x, dy_dt);
                let z_decay = self.z_decay(speed);
                let z_drive = match cfg.friction.drive {
                    FrictionDrive::Estimate => None,
                    FrictionDrive::Filtered => Some(x.dy_dt_filtered),
                    FrictionDrive::FilteredAtRest => cfg.friction.speed.dead_band().map(|&db| {
                        // v_f + min(1, s_raw / dead_band) (v_hat - v_f), see FrictionDrive.
                        let w = if db > T::ZERO { (raw / db).at_most(T::ONE) } else { T::ONE };
                        x.dy_dt_filtered + w * (x.v_hat - x.dy_dt_filtered)
                    }),
                };
                let near_stop = self.near_stop(y0, x);
                for i in 0..self.substeps {
                    let frac = (T::from_u32(u32::from(i)) + T::HALF) * self.inv_n;
                    let o = x.pwm.next(cfg.valve_timing, opening, self.substeps);
                    let step = Substep { y: y0 + frac * delta, dy_dt, speed, z_decay, z_drive, opening: o, near_stop };
                    if let (Some(r), Some(c)) = (reg.as_deref_mut(), &self.regression) {
                        r.substep(c, model, step.y, o, x.c_scale[0].get(), h);
                    }
                    self.substep(cfg, model, gains, x, step, adapt);
                }
            }
            Discretisation::PaperImpulse { .. } => {
                // Appendix B read literally: the increment of the previous interval enters
                // the first sub-step, y_(k-1) is held for all of them.
                // The speed of (18c) is the impulse's: this reading is kept literal whatever
                // the friction options say.
                let impulse = x.delta_prev / h;
                let z_first = (-(self.kz_over_f * x.delta_prev.abs())).exp();
                let near_stop = self.near_stop(y0, x);
                for i in 0..self.substeps {
                    let (dy_dt, z_decay) = if i == 0 { (impulse, z_first) } else { (T::ZERO, T::ONE) };
                    let o = x.pwm.next(cfg.valve_timing, opening, self.substeps);
                    let step =
                        Substep { y: y0, dy_dt, speed: dy_dt.abs(), z_decay, z_drive: None, opening: o, near_stop };
                    if let (Some(r), Some(c)) = (reg.as_deref_mut(), &self.regression) {
                        r.substep(c, model, y0, o, x.c_scale[0].get(), h);
                    }
                    self.substep(cfg, model, gains, x, step, adapt);
                }
            }
        }
    }

    /// Whether a sample that starts at measured position `y0` with the estimate `x` may
    /// touch an end stop within it: `y0` or `y_hat` within [`STOP_REACH`] of one (a sample
    /// moves either by a fraction of that). Two comparisons per sample; the sub-steps of
    /// the others skip the stops.
    #[inline]
    fn near_stop(&self, y0: T, x: &Integrated<T>) -> bool {
        if self.stops.is_none() {
            return false;
        }
        let reach = T::from_f64(STOP_REACH);
        // The reduced order has no y_hat of its own: the measured position is its position.
        let y_hat = if self.full { x.y_hat.get() } else { y0 };
        y0.min(y_hat) <= reach || y0.max(y_hat) >= self.y_max - reach
    }

    /// The exact decay of `z_hat` over one sub-step at friction speed `speed`:
    /// `exp(-(K_z/F) speed h)`; 1 at rest without calling `exp` (the same value: a
    /// dead-banded speed is exactly 0 for much of a run, and `expf` is some 40 instructions
    /// on a Cortex-M4F).
    #[inline]
    fn z_decay(&self, speed: T) -> T {
        if speed == T::ZERO {
            T::ONE
        } else {
            (-(self.kz_over_f * speed * self.h)).exp()
        }
    }

    /// The speed in (18c) for an interval with displacement rate `dy_dt`, and the speed
    /// signal before the dead band; updates the low-passes.
    #[inline]
    fn friction_speed(&self, cfg: &Config<T>, x: &mut Integrated<T>, dy_dt: T) -> (T, T) {
        if cfg.friction.filters_drive() {
            x.dy_dt_filtered += self.drive_filter * (dy_dt - x.dy_dt_filtered);
        }
        let (raw, dead_band) = match cfg.friction.speed {
            FrictionSpeed::Measured => (dy_dt.abs(), T::ZERO),
            FrictionSpeed::Estimated { dead_band } => (x.v_hat.abs(), dead_band),
            FrictionSpeed::Agreed { dead_band } => (x.v_hat.abs().min(dy_dt.abs()), dead_band),
            FrictionSpeed::Filtered { dead_band, .. } => {
                x.speed_filtered += self.speed_filter * (dy_dt - x.speed_filtered);
                (x.speed_filtered.abs(), dead_band)
            }
        };
        (Friction::beyond(raw, dead_band), raw)
    }

    /// Predict an interval without a measurement: no injection (`l_y = 0` and
    /// `dy/dt = v_hat`, so every `l (dy/dt - v_hat)` vanishes), no adaptation, and the
    /// position for the volumes extrapolated with `v_hat` from `y0`. Leaves the
    /// extrapolated position, clamped into `range`, as the start of the next interval.
    pub(crate) fn integrate_open_loop(
        &self,
        cfg: &Config<T>,
        model: &Model<T>,
        (x, mut reg): (&mut Integrated<T>, Option<&mut Regression<T>>),
        y0: T,
        opening: Opening<T>,
        range: (T, T),
    ) {
        let gains = Gains { l_y: T::ZERO, ..cfg.gains };
        let h = self.h;
        let mut y = y0;
        x.pwm.begin_sample(cfg.valve_timing, opening);
        let near_stop = self.near_stop(y0, x);
        for _ in 0..self.substeps {
            let v = x.v_hat;
            let speed = v.abs();
            let z_decay = self.z_decay(speed);
            // Without a measurement the prediction is the paper's: v_hat drives (18c).
            let o = x.pwm.next(cfg.valve_timing, opening, self.substeps);
            let step =
                Substep { y: y + T::HALF * h * v, dy_dt: v, speed, z_decay, z_drive: None, opening: o, near_stop };
            // The open-loop mass of the least squares follows the valves whatever the position.
            if let (Some(r), Some(c)) = (reg.as_deref_mut(), &self.regression) {
                r.substep(c, model, step.y, o, x.c_scale[0].get(), h);
            }
            self.substep(cfg, model, &gains, x, step, false);
            y += h * v;
        }
        // Keep the extrapolated position inside the accepted range.
        x.y_prev = y.limit(range.0, range.1);
        x.delta_prev = T::ZERO;
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::estimate::Sample;
    use crate::observer::Observer;
    use clutch_model::{Duties, Params};

    fn observer_at(cfg: Config<f64>, y: f64) -> Observer<f64> {
        Observer::new(cfg, Sample { position: y, duties: Duties::CLOSED }).unwrap()
    }

    #[test]
    fn a_sample_checks_the_stops_only_within_reach_of_one() {
        let cfg = Config::<f64>::default();
        let (y_max, reach) = (cfg.params.y_max, STOP_REACH);
        let obs = observer_at(cfg, 5e-3);
        let (s, x) = (&obs.scheme, &obs.state.integrated);
        // y_hat (5 mm) far from both stops: the measured position decides.
        for (y0, near) in [
            (0.0, true),
            (reach, true),
            (1.01 * reach, false),
            (5e-3, false),
            (y_max - 1.01 * reach, false),
            (y_max - reach, true),
            (y_max, true),
        ] {
            assert_eq!(s.near_stop(y0, x), near, "y0 = {y0}");
        }
        // The full order's own position near a stop, the measured one far: near.
        for y_hat in [0.2e-3, y_max - 0.2e-3] {
            let mut moved = *x;
            moved.y_hat.set(y_hat);
            assert!(s.near_stop(5e-3, &moved), "y_hat = {y_hat}");
        }
        // The reduced order has no position of its own; without stops nothing is near.
        let reduced = observer_at(Config { order: Order::Reduced, ..cfg }, 5e-3);
        let mut r = reduced.state.integrated;
        r.y_hat.set(0.0);
        assert!(!reduced.scheme.near_stop(5e-3, &r));
        let none = observer_at(Config { end_stops: None, ..cfg }, 0.0);
        assert!(!none.scheme.near_stop(0.0, &none.state.integrated));
    }

    /// An observer started on `stop` and fed `samples` samples of the piston resting there
    /// with the valves at `duties`; whether no estimate raised a fault.
    fn on_a_stop(order: Order, stop: f64, duties: Duties<f64>, samples: usize) -> (Observer<f64>, bool) {
        let cfg = Config { order, ..Config::default() };
        let mut obs = observer_at(cfg, stop);
        let mut ok = true;
        for _ in 0..samples {
            ok &= !obs.update(&Sample { position: stop, duties }).status.fault;
        }
        (obs, ok)
    }

    #[test]
    fn the_stops_hold_the_piston_while_the_force_pushes_into_them_and_release_it() {
        let y_max = Params::default().y_max;
        let exhaust = Duties { supp: 0.0, ex: 1.0 };
        let supply = Duties { supp: 1.0, ex: 0.0 };
        for order in [Order::Full, Order::Reduced] {
            // Vented on the lower stop (the ambient pressure on the rod side pushes down)
            // and pressurised on the upper one: held, the velocity exactly 0.
            for (stop, duties) in [(0.0, exhaust), (y_max, supply)] {
                let (obs, ok) = on_a_stop(order, stop, duties, 300);
                let x = obs.state.integrated;
                assert!(ok, "{order:?} at {stop}: a fault");
                assert_eq!(x.v_hat, 0.0, "{order:?} at {stop}");
                if order == Order::Full {
                    assert_eq!(x.y_hat.get(), stop, "{order:?}");
                }
            }
            // On the lower stop with the supply open the pressure lifts the piston off: the
            // velocity estimate leaves 0 upward while the sensor still reads the stop.
            let (mut obs, _) = on_a_stop(order, 0.0, exhaust, 100);
            let lifted = (0..300).any(|_| {
                obs.update(&Sample { position: 0.0, duties: supply });
                obs.state.integrated.v_hat > 0.0
            });
            assert!(lifted, "{order:?}: held on the lower stop against the pressure");
        }
    }

    #[test]
    fn the_friction_speeds_are_the_low_passes_of_the_displacement_rate() {
        // The default: the speed of (18c) low-passed over 5 ms, the drive's rate over 0.3 s,
        // each `s_k = s_(k-1) + (1 - exp(-Ts / tau)) (dy/dt - s_(k-1))` from 0, so after n
        // samples of a constant rate r, `r (1 - exp(-n Ts / tau))`.
        let cfg = Config::<f64>::default();
        let FrictionSpeed::Filtered { tau, dead_band } = cfg.friction.speed else { panic!("{:?}", cfg.friction.speed) };
        let obs = observer_at(cfg, 2e-3);
        let mut x = obs.state.integrated;
        let (rate, n) = (0.05, 25);
        let mut last = (0.0, 0.0);
        for _ in 0..n {
            last = obs.scheme.friction_speed(&cfg, &mut x, rate);
        }
        let after = |tau: f64| rate * (1.0 - Real::exp(-(f64::from(n) * cfg.sample_period / tau)));
        assert!((x.speed_filtered - after(tau)).abs() < 1e-12, "{} {}", x.speed_filtered, after(tau));
        assert!((x.dy_dt_filtered - after(cfg.friction.filter_tau)).abs() < 1e-12, "{}", x.dy_dt_filtered);
        // The speed returned is the filtered one beyond the dead band, with the raw speed.
        assert_eq!(last, (x.speed_filtered - dead_band, x.speed_filtered));
    }
}
