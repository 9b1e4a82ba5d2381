//! The observer's equations and discrete scheme against hand computations
//! (docs/design.md §4 and §5): the right-hand side against an independent evaluation, one interval of the
//! default scheme, the literal Appendix B reading, the gradient laws with leakage and the
//! further laws, the open-loop prediction, the default friction drive. None needs a
//! simulation, so they run with the crate's own tests (and catch its mutants there:
//! docs/testing.md).

use clutch_model::{Duties, Params, Rng};
use clutch_observer::{
    full_order_rhs, reduced_order_rhs, Config, Discretisation, Gains, Gating, Observer, ObserverVector, PositionCheck,
    Projection, RhsInput, Sample,
};

// ------------------------------------------------------------ independent right-hand side

/// Gains of the further adapted parameters (extra.rs): `(gamma_F, gamma_C)`.
type ExtraGains = (f64, f64);

/// The observer of docs/design.md §4 written out from the formulas, sharing no code with the
/// crates: basis coefficients in closed form, flows in the ratio form of (9)-(10); with the
/// further adapted `F_hat` and conductance scales of extra.rs.
#[allow(clippy::too_many_arguments)]
fn independent_rhs(
    p: &Params<f64>,
    g: &Gains<f64>,
    x: &ObserverVector<f64>,
    y: f64,
    dy: f64,
    u: Duties<f64>,
    reduced: bool,
    (gamma_f, gamma_c): ExtraGains,
) -> ObserverVector<f64> {
    let [_, k2, k3] = p.knots;
    let a1 = -400.0 / (k2 * k2);
    let b1 = 800.0 / k2;
    let a2 = -1e5 / (2.0 * (k3 - k2));
    let b2 = -2.0 * a2 * k3;
    let c2 = 1e5 * k2 - a2 * k2 * k2 - b2 * k2;
    let phi = |y: f64| -> [f64; 2] {
        if y < 0.0 {
            [0.0, 0.0]
        } else if y < k2 {
            [a1 * y * y + b1 * y, 1e5 * y]
        } else if y < k3 {
            [400.0, a2 * y * y + b2 * y + c2]
        } else {
            [400.0, a2 * k3 * k3 + b2 * k3 + c2]
        }
    };
    let omega = |r: f64| if r <= 1.0 { (1.0 - r * r).sqrt() } else { 0.0 };
    let w = |c: f64, pl: f64, ph: f64| p.rho_0 * c * omega(pl / ph) * ph;
    let sat = |u: f64| ((u - p.r_0) / (p.r_1 - p.r_0)).clamp(0.0, 1.0);
    let va = p.v_a0 + p.a_a * y;
    let vb = p.v_b0 - p.a_b * y;
    let pa = p.r * p.t_0 * x.m_hat_a / va;
    let pb = p.r * p.t_0 * x.m_hat_b / vb;
    let y_phi = if reduced { y } else { x.y_hat };
    let ph = phi(y_phi);
    let e = dy - x.v_hat;
    let force = -(ph[0] * x.theta_hat[0] + ph[1] * x.theta_hat[1]) - x.d_hat * x.v_hat - x.f_hat * x.z_hat
        + p.a_a * p.r * p.t_0 * x.m_hat_a / va
        - p.a_b * p.r * p.t_0 * x.m_hat_b / vb
        - p.a_0 * p.p_0
        + g.l_v * e;
    let (w_supp, w_ex) = (w(p.c_supp, pa, p.p_s) * sat(u.supp), w(p.c_ex, p.p_0, pa) * sat(u.ex));
    let wv = x.c_scale[0] * w_supp - x.c_scale[1] * w_ex;
    let wr = if pb < p.p_0 { w(p.c_r, pb, p.p_0) } else { -w(p.c_r, p.p_0, pb) };
    ObserverVector {
        y_hat: if reduced { dy } else { x.v_hat + g.l_y * (y - x.y_hat) },
        v_hat: force / p.m,
        z_hat: p.k_z / p.f * (x.v_hat - dy.abs() * x.z_hat),
        m_hat_a: wv + g.l_m / va * e,
        m_hat_b: wr,
        theta_hat: [
            -(g.gamma[0][0] * ph[0] + g.gamma[0][1] * ph[1]) * e,
            -(g.gamma[1][0] * ph[0] + g.gamma[1][1] * ph[1]) * e,
        ],
        d_hat: -g.gamma_d * x.v_hat * e,
        f_hat: -gamma_f * x.z_hat * e,
        c_scale: [
            gamma_c * w_supp / (p.rho_0 * p.c_supp * p.p_s) * e,
            -gamma_c * w_ex / (p.rho_0 * p.c_ex * p.p_s) * e,
        ],
    }
}

/// The paper's observer as the hand computations integrate it: the discretisation
/// `discretisation`, adapting at every sample, without the Gamma schedule or the projection.
fn hand_config(discretisation: Discretisation) -> Config<f64> {
    Config { discretisation, gating: Gating::Always, schedule: None, projection: Projection::None, ..Config::paper() }
}

fn close(a: f64, b: f64, rel: f64, abs: f64) -> bool {
    (a - b).abs() <= rel * a.abs().max(b.abs()) + abs
}

fn vec_close(a: &ObserverVector<f64>, b: &ObserverVector<f64>) -> bool {
    let (x, y) = (a, b);
    let rel = 1e-10;
    close(x.y_hat, y.y_hat, rel, 1e-18)
        && close(x.v_hat, y.v_hat, rel, 1e-12)
        && close(x.z_hat, y.z_hat, rel, 1e-10)
        && close(x.m_hat_a, y.m_hat_a, rel, 1e-18)
        && close(x.m_hat_b, y.m_hat_b, rel, 1e-18)
        && close(x.theta_hat[0], y.theta_hat[0], rel, 1e-14)
        && close(x.theta_hat[1], y.theta_hat[1], rel, 1e-14)
        && close(x.d_hat, y.d_hat, rel, 1e-10)
        && close(x.f_hat, y.f_hat, rel, 1e-10)
        && close(x.c_scale[0], y.c_scale[0], rel, 1e-14)
        && close(x.c_scale[1], y.c_scale[1], rel, 1e-14)
}

#[test]
fn rhs_matches_an_independent_evaluation_at_random_points() {
    let p = Params::default();
    let model = p.validate().unwrap();
    let g = Gains { gamma: [[0.1, 0.02], [0.02, 0.3]], ..Gains::default() };
    let mut rng = Rng::new(11, 0);
    let mut u01 = || rng.uniform();
    for i in 0..5000 {
        let y = -1e-3 + 17e-3 * u01();
        let x = ObserverVector {
            y_hat: -1e-3 + 17e-3 * u01(),
            v_hat: 0.6 * (u01() - 0.5),
            z_hat: 2.0 * (u01() - 0.5),
            m_hat_a: model.mass_a(0.5e5 + 1e6 * u01(), y),
            m_hat_b: model.mass_b(0.3e5 + 1e6 * u01(), y),
            theta_hat: [20.0 * u01(), 20.0 * u01()],
            d_hat: 5000.0 * u01(),
            f_hat: 200.0 + 200.0 * u01(),
            c_scale: [0.8 + 0.4 * u01(), 0.8 + 0.4 * u01()],
        };
        let dy = 0.6 * (u01() - 0.5);
        let u = Duties { supp: u01(), ex: u01() };
        // Half the points with the further adaptation on.
        let extra = if i % 2 == 0 { (0.0, 0.0) } else { (1e4 * u01(), 10.0 * u01()) };
        let input = RhsInput {
            y,
            dy_dt: dy,
            friction_speed: dy.abs(),
            opening: model.mean_opening(u),
            gamma: g.gamma,
            gamma_f: extra.0,
            gamma_c: extra.1,
            dead_zone: 0.0,
        };
        for reduced in [false, true] {
            let ours = if reduced {
                reduced_order_rhs(&model, &g, &x, &input)
            } else {
                full_order_rhs(&model, &g, &x, &input)
            };
            let theirs = independent_rhs(&p, &g, &x, y, dy, u, reduced, extra);
            assert!(vec_close(&ours, &theirs), "point {i} reduced={reduced}:\n{ours:?}\n{theirs:?}");
        }
    }
}

#[test]
fn one_interval_step_matches_a_hand_computation() {
    // Two Euler sub-steps of 0.5 ms over one 1 ms interval, computed here from the
    // independent right-hand side: positions at the sub-step midpoints, dy/dt = delta/Ts,
    // z updated exactly, adaptation always on, no schedule, no projection.
    let p = Params::default();
    let g = Gains::default();
    let cfg = Config { theta0: [3.0, 6.0], d0: 1500.0, ..hand_config(Discretisation::Interval { substeps: 2 }) };
    let model = p.validate().unwrap();
    let (y0, y1) = (2.0e-3, 2.03e-3);
    let u = Duties { supp: 0.55, ex: 0.0 };
    let mut obs = Observer::new(cfg, Sample { position: y0, duties: Duties::CLOSED }).unwrap();
    let est = obs.update(&Sample { position: y1, duties: u });

    let (ts, h) = (1e-3, 0.5e-3);
    let dy = (y1 - y0) / ts;
    let mut x = ObserverVector {
        y_hat: y0,
        v_hat: 0.0,
        z_hat: 0.0,
        m_hat_a: p.p_0 * (p.v_a0 + p.a_a * y0) / (p.r * p.t_0),
        m_hat_b: p.p_0 * (p.v_b0 - p.a_b * y0) / (p.r * p.t_0),
        theta_hat: [3.0, 6.0],
        d_hat: 1500.0,
        f_hat: p.f,
        c_scale: [1.0, 1.0],
    };
    for y in [y0 + 0.25 * (y1 - y0), y0 + 0.75 * (y1 - y0)] {
        let d = independent_rhs(&p, &g, &x, y, dy, u, false, (0.0, 0.0));
        let kz = p.k_z / p.f;
        x = ObserverVector {
            y_hat: x.y_hat + h * d.y_hat,
            v_hat: x.v_hat + h * d.v_hat,
            z_hat: x.z_hat * (-kz * dy.abs() * h).exp() + kz * h * x.v_hat,
            m_hat_a: x.m_hat_a + h * d.m_hat_a,
            m_hat_b: x.m_hat_b + h * d.m_hat_b,
            theta_hat: [x.theta_hat[0] + h * d.theta_hat[0], x.theta_hat[1] + h * d.theta_hat[1]],
            d_hat: x.d_hat + h * d.d_hat,
            ..x
        };
    }
    let got = obs.state().vector();
    assert!(vec_close(&got, &x), "\n{got:?}\n{x:?}");
    assert!(close(est.p_hat_a, model.pressure_a(x.m_hat_a, y1), 1e-12, 0.0));
    assert!(est.adapting && est.status.is_ok());
    // The step did something: the supply valve raised the pressure and theta moved.
    assert!(est.p_hat_a > p.p_0 + 1e3 && est.theta_hat != [3.0, 6.0]);
}

#[test]
fn leakage_pulls_each_parameter_toward_the_nominal_at_its_own_rate() {
    // The gradient laws with vanishing gains, so that only the leakage moves the estimates:
    // over a sample of N Euler sub-steps of h each, x_hat - x_nominal shrinks by the factor
    // (1 - h sigma)^N, each parameter at its own rate. The nominal F and conductance scales
    // are where those estimates start: they must not move at all.
    let d = Config::default();
    let tiny = 1e-12;
    let p = d.params;
    let (sigma_theta, sigma_d, sigma_extra) = (0.5, 2.0, 1.0);
    let cfg = Config {
        adaptation: clutch_observer::Adaptation::Gradient,
        gating: clutch_observer::Gating::Always,
        gains: clutch_observer::Gains { gamma: [[tiny, 0.0], [0.0, tiny]], gamma_d: tiny, ..d.gains },
        leakage: clutch_observer::Leakage { theta: sigma_theta, d: sigma_d, extra: sigma_extra },
        extra_adaptation: clutch_observer::ExtraAdaptation {
            coulomb: Some(clutch_observer::Law { gain: tiny, min: 150.0, max: 600.0 }),
            conductances: Some(clutch_observer::Law { gain: tiny, min: 0.5, max: 2.0 }),
        },
        theta0: [p.theta[0] + 1.0, p.theta[1] - 2.0],
        d0: p.d + 400.0,
        ..d
    };
    let n = f64::from(cfg.discretisation.substeps());
    let h = cfg.sample_period / n;
    let rest = clutch_observer::Sample { position: 0.0, duties: Duties::CLOSED };
    let mut obs = Observer::new(cfg, rest).unwrap();
    let mut adapted = 0i32;
    for _ in 0..300 {
        let e = obs.update(&rest);
        adapted += i32::from(e.adapting);
    }
    assert!(adapted > 100, "the leakage ran in {adapted} samples only");
    let e = obs.estimate();
    let shrink = |sigma: f64| (1.0 - h * sigma).powf(n * f64::from(adapted));
    let want_theta = [p.theta[0] + 1.0 * shrink(sigma_theta), p.theta[1] - 2.0 * shrink(sigma_theta)];
    let want_d = p.d + 400.0 * shrink(sigma_d);
    for (i, (got, want)) in e.theta_hat.iter().zip(want_theta).enumerate() {
        assert!((got - want).abs() < 1e-6, "theta_hat[{i}] {got} against {want}");
    }
    assert!((e.d_hat - want_d).abs() < 1e-3, "D_hat {} against {want_d}", e.d_hat);
    assert!((e.f_hat - p.f).abs() < 1e-9, "F_hat {} left the nominal {}", e.f_hat, p.f);
    assert!(e.c_scale.iter().all(|s| (s - 1.0).abs() < 1e-12), "scales {:?} left 1", e.c_scale);
    // The rates differ, so the distances shrank by different factors: a rate taken from
    // another parameter would show.
    assert!((shrink(sigma_theta) - shrink(sigma_d)).abs() > 0.05);
}

/// The default friction drive (`FrictionDrive::FilteredAtRest`): the filtered displacement
/// rate `v_f` at rest, blending into `v_hat` as the filtered speed reaches the dead band,
/// `v_f + min(1, s / dead_band) (v_hat - v_f)`, held over the interval. Moving fast (`s`
/// beyond the dead band) it is `v_hat` of the interval's start, close to the paper's drive
/// (`v_hat` of each sub-step) and far from `v_f`; with a dead band no speed reaches, `v_f`.
#[test]
fn the_default_friction_drive_blends_the_filtered_rate_into_the_velocity_estimate() {
    use clutch_observer::{Discretisation, Friction, FrictionDrive, FrictionSpeed};
    // At ten sub-steps, where the shares below were measured: the blend is formed once per
    // interval whatever the count, but how far the paper's drive saturates z_hat depends on
    // the step (at the default's five the share of the wide dead band below is 0.38).
    let discretisation = Discretisation::Interval { substeps: 10 };
    let base = Config::<f64> { discretisation, ..Config::default() };
    assert_eq!(base.friction.drive, FrictionDrive::FilteredAtRest);
    // 40 ms of a steady stroke at 0.1 m/s (ten times the dead band), then one more sample:
    // the observer, started far off, has v_hat and v_f of opposite signs there.
    let v = 0.1;
    let mut obs = Observer::new(base, Sample { position: 1e-3, duties: Duties::CLOSED }).unwrap();
    let duties = Duties { supp: 0.6, ex: 0.0 };
    for k in 1..=40 {
        obs.update(&Sample { position: 1e-3 + v * 1e-3 * f64::from(k), duties });
    }
    let state = obs.state();
    let next = Sample { position: 1e-3 + v * 41e-3, duties };
    let step = |friction: Friction<f64>| {
        let cfg = Config { friction, ..base };
        let mut o = Observer::new(cfg, Sample { position: 1e-3, duties: Duties::CLOSED }).unwrap();
        o.restore(state);
        o.update(&next)
    };
    let with = |drive| Friction { drive, ..base.friction };
    let blended = step(with(FrictionDrive::FilteredAtRest));
    let estimate = step(with(FrictionDrive::Estimate));
    let filtered = step(with(FrictionDrive::Filtered));
    let z = |e: &clutch_observer::Estimate<f64>| e.z_hat;
    assert!(z(&estimate) < -0.5 && z(&filtered) > z(&estimate) + 0.5, "{} {}", z(&estimate), z(&filtered));
    // Moving: within 2 % of the paper's drive (1.1 % measured: v_hat held over the
    // interval), ever so far from the filtered rate's.
    assert!((z(&blended) - z(&estimate)).abs() < 0.02 * z(&estimate).abs(), "{} {}", z(&blended), z(&estimate));
    // A dead band of 1 m/s, ten times the speed: the weight is about 0.1, the drive a tenth
    // of the way from v_f to v_hat; the friction state moves a fifth of the way (measured
    // 0.20: the paper's drive saturates it at its bound -1).
    let FrictionSpeed::Filtered { tau, .. } = base.friction.speed else { panic!("{:?}", base.friction.speed) };
    let wide = Friction { speed: FrictionSpeed::Filtered { tau, dead_band: 1.0 }, ..base.friction };
    let [b, e, f] = [FrictionDrive::FilteredAtRest, FrictionDrive::Estimate, FrictionDrive::Filtered]
        .map(|drive| z(&step(Friction { drive, ..wide })));
    let share = (b - f) / (e - f);
    assert!((0.05..0.35).contains(&share), "{share}: {b} between {f} and {e}");
}

// ------------------------------------------------------------ hand-computed schemes and laws

/// The robust modifications of the gradient laws as the reference integrates them: leakage
/// rates `(theta, d, extra)` toward the nominal `Params` (and 1 for the conductance scales),
/// and the gains `(gamma_F, gamma_C)` of the further laws.
#[derive(Clone, Copy)]
struct Laws {
    leakage: (f64, f64, f64),
    extra: ExtraGains,
}

/// One explicit Euler sub-step of length `h` of the full-order observer written out from
/// docs/design.md §5.1 and the laws' formulas, independently of the crates: the rates at the
/// sub-step's start, `z_hat` decayed by `z_decay` and driven by `v_hat`, the parameters
/// moved only if `laws` is given (no projection: the tests keep inside the bounds).
#[allow(clippy::too_many_arguments)]
fn reference_substep(
    p: &Params<f64>,
    g: &Gains<f64>,
    x: &ObserverVector<f64>,
    (y, dy, z_decay): (f64, f64, f64),
    u: Duties<f64>,
    laws: Option<Laws>,
    h: f64,
) -> ObserverVector<f64> {
    let extra = laws.map_or((0.0, 0.0), |l| l.extra);
    let mut d = independent_rhs(p, g, x, y, dy, u, false, extra);
    let kz = p.k_z / p.f;
    let mut next = ObserverVector {
        y_hat: x.y_hat + h * d.y_hat,
        v_hat: x.v_hat + h * d.v_hat,
        z_hat: x.z_hat * z_decay + kz * h * x.v_hat,
        m_hat_a: x.m_hat_a + h * d.m_hat_a,
        m_hat_b: x.m_hat_b + h * d.m_hat_b,
        ..*x
    };
    if let Some(Laws { leakage: (s_theta, s_d, s_extra), extra: (gamma_f, gamma_c) }) = laws {
        for i in 0..2 {
            d.theta_hat[i] -= s_theta * (x.theta_hat[i] - p.theta[i]);
            d.c_scale[i] -= s_extra * (x.c_scale[i] - 1.0);
            next.theta_hat[i] = x.theta_hat[i] + h * d.theta_hat[i];
            if gamma_c > 0.0 {
                next.c_scale[i] = x.c_scale[i] + h * d.c_scale[i];
            }
        }
        next.d_hat = x.d_hat + h * (d.d_hat - s_d * (x.d_hat - p.d));
        if gamma_f > 0.0 {
            next.f_hat = x.f_hat + h * (d.f_hat - s_extra * (x.f_hat - p.f));
        }
    }
    next
}

/// The observer's vector right after construction at position `y0`, as docs/design.md §5
/// starts it: at rest, chambers at ambient pressure, the configured initial parameters.
fn initial_vector(p: &Params<f64>, y0: f64, theta0: [f64; 2], d0: f64) -> ObserverVector<f64> {
    ObserverVector {
        y_hat: y0,
        v_hat: 0.0,
        z_hat: 0.0,
        m_hat_a: p.p_0 * (p.v_a0 + p.a_a * y0) / (p.r * p.t_0),
        m_hat_b: p.p_0 * (p.v_b0 - p.a_b * y0) / (p.r * p.t_0),
        theta_hat: theta0,
        d_hat: d0,
        f_hat: p.f,
        c_scale: [1.0, 1.0],
    }
}

/// A slow supply stroke: positions 1 ms apart that accelerate, so that every interval's
/// displacement differs from the one before.
fn stroke(k: u32) -> f64 {
    2.0e-3 + 2.0e-6 * f64::from(k * k)
}

#[test]
fn paper_impulse_steps_match_a_hand_computation() {
    // Appendix B read literally (docs/design.md §5.2): in each interval the displacement of
    // the previous one enters the first sub-step as the impulse delta_(k-1) / h with the
    // exact friction decay exp(-(K_z/F) |delta_(k-1)|), the other sub-steps see dy/dt = 0,
    // and every sub-step holds the previous position.
    let p = Params::<f64>::default();
    let g = Gains::default();
    let n = 4;
    let cfg = Config { theta0: [3.0, 6.0], d0: 1500.0, ..hand_config(Discretisation::PaperImpulse { substeps: n }) };
    let h = cfg.sample_period / f64::from(n);
    let kz = p.k_z / p.f;
    let u = Duties { supp: 0.55, ex: 0.0 };
    let mut obs = Observer::new(cfg, Sample { position: stroke(0), duties: Duties::CLOSED }).unwrap();
    // The first interval holds the start position, where chamber B is at ambient pressure
    // exactly: its restriction flow sqrt(1 - (p_0 / p_B)^2) is at the point of infinite
    // slope, where rounding alone decides the flow. The reference starts from the state
    // after it; the intervals with an impulse follow.
    obs.update(&Sample { position: stroke(1), duties: u });
    let mut x = obs.state().vector();
    let laws = Some(Laws { leakage: (0.0, 0.0, 0.0), extra: (0.0, 0.0) });
    let mut delta_prev = stroke(1) - stroke(0);
    for k in 2..=7 {
        let (y_prev, y) = (stroke(k - 1), stroke(k));
        obs.update(&Sample { position: y, duties: u });
        for i in 0..n {
            let (dy, z_decay) = if i == 0 { (delta_prev / h, (-kz * f64::abs(delta_prev)).exp()) } else { (0.0, 1.0) };
            x = reference_substep(&p, &g, &x, (y_prev, dy, z_decay), u, laws, h);
        }
        delta_prev = y - y_prev;
        let got = obs.state().vector();
        assert!(vec_close(&got, &x), "interval {k}\n{got:?}\n{x:?}");
    }
    // The impulse did its work: the friction state and D_hat moved away from their starts.
    assert!(x.z_hat.abs() > 1e-3 && (x.d_hat - 1500.0).abs() > 1e-3, "{x:?}");
}

#[test]
fn gradient_laws_with_leakage_and_the_further_laws_match_a_hand_computation() {
    // The gradient laws (19)-(20) with the adapted Coulomb level and conductance scales of
    // extra.rs, each leaking toward a nominal that is not where it starts (theta, D) or
    // that it soon leaves (F, the scales), over the default Interval scheme: every
    // parameter's rate is its law's less sigma (x_hat - x_nominal), Euler-integrated.
    let p = Params::default();
    let g = Gains::default();
    let n = 4;
    let (gamma_f, gamma_c) = (2e6, 300.0);
    let leakage = (3.0, 5.0, 20.0);
    let law = |gain, min, max| Some(clutch_observer::Law { gain, min, max });
    let cfg = Config {
        theta0: [3.0, 6.0],
        d0: 1500.0,
        leakage: clutch_observer::Leakage { theta: leakage.0, d: leakage.1, extra: leakage.2 },
        extra_adaptation: clutch_observer::ExtraAdaptation {
            coulomb: law(gamma_f, 1.0, 1e4),
            conductances: law(gamma_c, 1e-2, 1e2),
        },
        ..hand_config(Discretisation::Interval { substeps: n })
    };
    let h = cfg.sample_period / f64::from(n);
    let kz = p.k_z / p.f;
    // Both valves open, so that both scales have a flow to adapt on.
    let u = Duties { supp: 0.7, ex: 0.5 };
    let mut obs = Observer::new(cfg, Sample { position: stroke(0), duties: Duties::CLOSED }).unwrap();
    let mut x = initial_vector(&p, stroke(0), [3.0, 6.0], 1500.0);
    let laws = Some(Laws { leakage, extra: (gamma_f, gamma_c) });
    for k in 1..=8 {
        let (y_prev, y) = (stroke(k - 1), stroke(k));
        let dy = (y - y_prev) / cfg.sample_period;
        let z_decay = (-kz * dy.abs() * h).exp();
        obs.update(&Sample { position: y, duties: u });
        for i in 0..n {
            let frac = (f64::from(i) + 0.5) / f64::from(n);
            x = reference_substep(&p, &g, &x, (y_prev + frac * (y - y_prev), dy, z_decay), u, laws, h);
        }
        let got = obs.state().vector();
        assert!(vec_close(&got, &x), "interval {k}\n{got:?}\n{x:?}");
    }
    // Every further parameter moved, by more than the tolerance a wrong coefficient hides in.
    assert!((x.f_hat - p.f).abs() > 1e-2 && x.c_scale.iter().all(|s| (s - 1.0).abs() > 1e-4), "{x:?}");
    // The same run without the leakage ends elsewhere: the leakage terms are in the check.
    let mut free = Observer::new(
        Config { leakage: clutch_observer::Leakage::default(), ..cfg },
        Sample { position: stroke(0), duties: Duties::CLOSED },
    )
    .unwrap();
    for k in 1..=8 {
        free.update(&Sample { position: stroke(k), duties: u });
    }
    let f = free.state().vector();
    assert!(!vec_close(&f, &x) && (f.c_scale[0] - x.c_scale[0]).abs() > 1e-6, "{f:?}");
}

#[test]
fn the_open_loop_prediction_matches_a_hand_computation() {
    // A sample without a usable position (docs/design.md §5.8): the interval is predicted
    // without injection (l_y = 0 and dy/dt = v_hat, so every l (dy/dt - v_hat) vanishes),
    // without adaptation, the volumes at the position extrapolated with v_hat to each
    // sub-step's middle, and the extrapolated position is the start of the next interval.
    let p = Params::default();
    let n = 4;
    let cfg = hand_config(Discretisation::Interval { substeps: n });
    let h = cfg.sample_period / f64::from(n);
    let kz = p.k_z / p.f;
    let u = Duties { supp: 0.6, ex: 0.0 };
    let mut obs = Observer::new(cfg, Sample { position: stroke(0), duties: Duties::CLOSED }).unwrap();
    for k in 1..=20 {
        obs.update(&Sample { position: stroke(k), duties: u });
    }
    let mut x = obs.state().vector();
    // The state moves and y_hat is off the measured position: a kept l_y would show.
    assert!(x.v_hat.abs() > 1e-3 && (x.y_hat - stroke(20)).abs() > 1e-7, "{x:?}");
    let no_injection = Gains { l_y: 0.0, ..cfg.gains };
    let mut y = stroke(20);
    for _ in 0..2 {
        let est = obs.update(&Sample { position: f64::NAN, duties: u });
        assert_eq!(est.status.position, PositionCheck::NonFinite);
        assert!(!est.adapting && !est.status.fault);
        for _ in 0..n {
            let v = x.v_hat;
            x = reference_substep(&p, &no_injection, &x, (y + 0.5 * h * v, v, (-kz * v.abs() * h).exp()), u, None, h);
            y += h * v;
        }
        let got = obs.state().vector();
        assert!(vec_close(&got, &x), "\n{got:?}\n{x:?}");
        // The next interval starts at the extrapolated position.
        assert!(close(est.p_hat_a, obs.model().pressure_a(x.m_hat_a, y), 1e-12, 0.0), "{} {y}", est.p_hat_a);
    }
}

#[test]
fn the_gradient_laws_adapt_only_where_the_gating_allows_and_the_least_squares_do_not_run() {
    let u = Duties { supp: 0.6, ex: 0.0 };
    // The paper's laws with the gate shut: nothing moves, no sample is reported adapting.
    let cfg = Config { gating: Gating::Never, ..Config::paper() };
    let mut obs = Observer::new(cfg, Sample { position: stroke(0), duties: Duties::CLOSED }).unwrap();
    for k in 1..=200 {
        let e = obs.update(&Sample { position: stroke(k), duties: u });
        assert!(!e.adapting && e.theta_hat == cfg.theta0 && e.d_hat == cfg.d0, "{k}: {e:?}");
    }
    // The default's least squares replace the gradient laws: the laws' gains (a thousandth
    // of them, the least the validation allows being 0) change nothing.
    let run = |gains: Gains<f64>| {
        let cfg = Config { gains, ..Config::default() };
        let mut obs = Observer::new(cfg, Sample { position: stroke(0), duties: Duties::CLOSED }).unwrap();
        // Strokes of ±5 mm at 1 Hz, each sample's duties pushing the way it moves.
        (1..=4000)
            .map(|k| {
                let phase = 2.0 * core::f64::consts::PI * f64::from(k) / 1000.0;
                let duties = if phase.cos() > 0.0 { u } else { Duties { supp: 0.0, ex: 0.6 } };
                obs.update(&Sample { position: 7.5e-3 + 5e-3 * phase.sin(), duties })
            })
            .last()
            .unwrap()
    };
    let g = Config::<f64>::default().gains;
    let (with, without) =
        (run(g), run(Gains { gamma: g.gamma.map(|r| r.map(|x| 1e-3 * x)), gamma_d: 1e-3 * g.gamma_d, ..g }));
    assert!(with.theta_hat != Config::<f64>::default().theta0, "the least squares never moved: {with:?}");
    assert_eq!(with, without);
}
