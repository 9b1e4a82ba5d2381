//! Proposition 1 checked on the code: dV/dt <= 0 along the plant's and the observer's own
//! right-hand sides, on a stated domain, with gains that satisfy (30); and a mutation of
//! the adaptation law that the same property catches.

use clutch_model::{Duties, Model, Params, PlantState};
use clutch_observer::lyapunov::{b0, lyapunov_rate_from, restriction_slope, Domain, Weights};
use clutch_observer::{full_order_rhs, gain_condition, lyapunov, lyapunov_rate, Gains, ObserverVector, RhsInput};
use proptest::prelude::*;
use proptest::test_runner::{Config as PtConfig, TestCaseError, TestRunner};

/// Relative tolerance of dV/dt <= 0 against the sum of the magnitudes of its terms: the
/// cancelling cross terms of (28) are each up to about 1e9 times the rounding unit.
const REL_TOL: f64 = 1e-9;

fn model() -> Model<f64> {
    Params::default().validate().unwrap()
}

/// Gains that satisfy (30) with the best alpha: l_y = 1.5e4 against a requirement of
/// 2 K theta_max / l_v = 1.03e4 1/s at l_v = 2000 N s/m.
fn proof_gains() -> Gains<f64> {
    Gains { l_y: 1.5e4, gamma: [[0.1, 0.03], [0.03, 0.2]], ..Gains::default() }
}

fn cases() -> u32 {
    std::env::var("CLUTCH_PROPTEST_CASES").ok().and_then(|s| s.parse().ok()).unwrap_or(4000)
}

/// A point of the domain: truth, estimate, duties.
#[derive(Debug, Clone, Copy)]
struct Point {
    x: PlantState<f64>,
    e: ObserverVector<f64>,
    u: Duties<f64>,
}

fn points() -> impl Strategy<Value = Point> {
    let m = model();
    let p = *m.params();
    let d = Domain::standard(&m);
    // Position errors: uniform over the domain, or small (where the y~ terms no longer
    // dominate and the other terms of (28) decide).
    let y_err = prop_oneof![Just(None), (-2e-5..2e-5f64).prop_map(Some)];
    (
        (d.y.0..=d.y.1, -d.v_max..=d.v_max, -d.z_max..=d.z_max, d.p_a.0..=d.p_a.1, d.p_b.0..=d.p_b.1),
        (d.y.0..=d.y.1, -d.v_max..=d.v_max, -d.z_max..=d.z_max, d.p_a.0..=d.p_a.1, d.p_b.0..=d.p_b.1, y_err),
        (0.0..20.0f64, 0.0..20.0f64, 0.0..1e4f64, 0.0..=1.0f64, 0.0..=1.0f64),
    )
        .prop_map(move |((y, v, z, pa, pb), (yh, vh, zh, pah, pbh, y_err), (t1, t2, dh, us, ue))| {
            let yh = y_err.map_or(yh, |e| (y + e).max(d.y.0).min(d.y.1));
            Point {
                x: PlantState { y, v, z, m_a: m.mass_a(pa, y), m_b: m.mass_b(pb, y) },
                // The estimated masses are taken at the measured (true) y: p_hat = R T_0 m_hat / V(y).
                e: ObserverVector {
                    y_hat: yh,
                    v_hat: vh,
                    z_hat: zh,
                    m_hat_a: m.mass_a(pah, y),
                    m_hat_b: m.mass_b(pbh, y),
                    theta_hat: [t1, t2],
                    d_hat: dh,
                    // The paper's observer: nominal friction level and conductances.
                    f_hat: p.f,
                    c_scale: [1.0, 1.0],
                },
                u: Duties { supp: us, ex: ue },
            }
        })
}

fn weights(m: &Model<f64>, g: &Gains<f64>) -> Weights<f64> {
    let c = gain_condition(m, g, None);
    Weights::new(m, &Domain::standard(m), c.best_alpha)
}

#[test]
fn gain_condition_of_table_iv_fails_by_three_orders_of_magnitude() {
    let m = model();
    let c = gain_condition(&m, &Gains::default(), None);
    println!("Table IV: l_y = {} 1/s, (30) requires {:.4e} 1/s, margin {:.2e}", c.l_y, c.required_l_y, c.margin);
    assert!(!c.holds());
    assert!(c.margin > 3e-4 && c.margin < 3e-3, "{}", c.margin);
    // Best alpha = K theta_max gives the smallest requirement, 2 K theta_max / l_v.
    assert!((c.required_l_y - 2.0 * c.k_theta / 2000.0).abs() < 1e-6 * c.required_l_y);
    for a in [0.3, 0.9, 1.1, 3.0] {
        assert!(gain_condition(&m, &Gains::default(), Some(a * c.best_alpha)).required_l_y > c.required_l_y);
    }
    assert!(gain_condition(&m, &proof_gains(), None).holds());
}

#[test]
fn b0_bounds_the_secant_slope_of_w_r_on_the_domain() {
    let m = model();
    let d = Domain::standard(&m);
    let b = b0(&m, &d);
    assert!(b > 0.0);
    // Independent check: secant slopes -(w_r(m1) - w_r(m2)) / (m1 - m2) at fixed y on a grid.
    let mut worst = f64::INFINITY;
    for iy in 0..=10 {
        let y = d.y.1 * f64::from(iy) / 10.0;
        for i in 0..60 {
            for j in (i + 1)..60 {
                let pb = |k: i32| d.p_b.0 + (d.p_b.1 - d.p_b.0) * f64::from(k) / 59.0;
                let (p1, p2) = (pb(i), pb(j));
                let (m1, m2) = (m.mass_b(p1, y), m.mass_b(p2, y));
                let s = -(m.restriction_flow(p1) - m.restriction_flow(p2)) / (m1 - m2);
                worst = worst.min(s);
            }
        }
    }
    assert!(worst >= b * (1.0 - 1e-9), "{worst} < {b}");
    // ... and is attained at the domain's edge: lowest p_B, largest volume (y = 0).
    let (p1, p2) = (d.p_b.0, d.p_b.0 + 1.0);
    let edge = -(m.restriction_flow(p1) - m.restriction_flow(p2)) / (m.mass_b(p1, 0.0) - m.mass_b(p2, 0.0));
    assert!((edge - b).abs() < 1e-3 * b, "{edge} vs {b}");
    assert!(worst > b && worst < 1.5 * b);
    // The pressure slope is the analytic derivative of w_r.
    for p in [0.6e5, 0.9e5, 1.2e5, 5e5] {
        let h = 1.0;
        let fd = -(m.restriction_flow(p + h) - m.restriction_flow(p - h)) / (2.0 * h);
        assert!((fd - restriction_slope(&m, p)).abs() < 1e-6 * fd, "{p}");
    }
}

#[test]
fn v_is_positive_definite() {
    let m = model();
    let g = proof_gains();
    let w = weights(&m, &g);
    let x = PlantState { y: 3e-3, v: 0.01, z: 0.5, m_a: m.mass_a(3e5, 3e-3), m_b: m.mass_b(1.1e5, 3e-3) };
    let p = m.params();
    let at_truth = ObserverVector {
        y_hat: x.y,
        v_hat: x.v,
        z_hat: x.z,
        m_hat_a: x.m_a,
        m_hat_b: x.m_b,
        theta_hat: p.theta,
        d_hat: p.d,
        f_hat: p.f,
        c_scale: [1.0, 1.0],
    };
    assert_eq!(lyapunov(&m, &g, &w, &x, &at_truth), Some(0.0));
    let off = ObserverVector { v_hat: 0.02, ..at_truth };
    let v = lyapunov(&m, &g, &w, &x, &off).unwrap();
    assert!((v - 0.5 * p.m * 0.01f64.powi(2)).abs() < 1e-15);
    assert!(lyapunov(&m, &Gains { l_m: 0.0, ..g }, &w, &x, &off).is_none());
}

fn check(point: &Point, flip_adaptation: bool) -> Result<(), TestCaseError> {
    let m = model();
    let g = proof_gains();
    let w = weights(&m, &g);
    let Point { x, e, u } = *point;
    let (rate, scale) = if flip_adaptation {
        // Mutation: the adaptation law (19) with its sign flipped.
        let dx = m.rhs(&x, u);
        let input = RhsInput {
            y: x.y,
            dy_dt: x.v,
            friction_speed: x.v.abs(),
            opening: m.mean_opening(u),
            gamma: g.gamma,
            gamma_f: 0.0,
            gamma_c: 0.0,
            dead_zone: 0.0,
        };
        let mut de = full_order_rhs(&m, &g, &e, &input);
        de.theta_hat = [-de.theta_hat[0], -de.theta_hat[1]];
        lyapunov_rate_from(&m, &g, &w, &x, &dx, &e, &de).unwrap()
    } else {
        lyapunov_rate(&m, &g, &w, &x, u, &e).unwrap()
    };
    prop_assert!(rate <= REL_TOL * scale, "dV/dt = {rate:e} (scale {scale:e}) at {point:?}");
    Ok(())
}

#[test]
fn lyapunov_rate_is_non_positive_on_the_domain() {
    let mut runner = TestRunner::new(PtConfig { cases: cases(), failure_persistence: None, ..PtConfig::default() });
    runner.run(&points(), |p| check(&p, false)).unwrap();
}

#[test]
fn a_flipped_adaptation_sign_is_caught() {
    let mut runner = TestRunner::new(PtConfig { cases: cases(), failure_persistence: None, ..PtConfig::default() });
    let result = runner.run(&points(), |p| check(&p, true));
    assert!(result.is_err(), "the mutated adaptation law passed: the property cannot fail");
}

#[test]
fn gains_that_violate_30_can_break_the_decrease() {
    // With Table IV gains (30) fails; somewhere on the domain dV/dt > 0 (the condition is
    // sufficient, and not met, so the bound of (29) is not available).
    let m = model();
    let g = Gains::default();
    let w = weights(&m, &g);
    let mut runner = TestRunner::new(PtConfig { cases: cases(), failure_persistence: None, ..PtConfig::default() });
    let result = runner.run(&points(), |pt| {
        let (rate, scale) = lyapunov_rate(&m, &g, &w, &pt.x, pt.u, &pt.e).unwrap();
        prop_assert!(rate <= REL_TOL * scale);
        Ok(())
    });
    assert!(result.is_err());
}
