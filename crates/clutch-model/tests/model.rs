//! Physics of clutch-model against docs/design.md §2 and §10: Appendix A, flows (15)-(16),
//! equilibrium, integrator order, truth step, controller tracking, PWM vs mean value,
//! determinism.

use clutch_model::{
    Duties, Integrator, LoadBasis, Model, Opening, ParamError, Params, PlantKind, PlantState, RunSummary, Scenario,
    TrueLoad, TruthPlant, TruthState, ValveTiming,
};

fn model() -> Model<f64> {
    Params::default().validate().unwrap()
}

// ---------------------------------------------------------------- Appendix A, load (4)

#[test]
fn appendix_a_conditions_hold() {
    for knots in [[0.0, 0.5e-3, 8e-3], [0.0, 0.8e-3, 6e-3], [0.2e-3, 1.0e-3, 10e-3]] {
        let b = LoadBasis::<f64>::from_knots(knots).unwrap();
        let [k1, k2, k3] = knots;
        let eps = 1e-12;
        // phi_1: value 400 at k2, zero slope at k2 (from the left), continuous at k1.
        assert!((b.phi(k2)[0] - 400.0).abs() < 1e-9);
        assert!((b.phi(k2 - eps)[0] - 400.0).abs() < 1e-4);
        assert!(b.dphi(k2 - eps)[0].abs() < 1e-3 * b.dphi(k1)[0]);
        assert!(b.phi(k1)[0].abs() < 1e-9);
        // phi_2: value and slope continuous at k2, zero slope at k3, linear part 1e5 (y - k1).
        assert!((b.phi(k2 - eps)[1] - b.phi(k2)[1]).abs() < 1e-6);
        assert!((b.phi(k2)[1] - 1e5 * (k2 - k1)).abs() < 1e-9);
        assert!((b.dphi(k2 - eps)[1] - b.dphi(k2)[1]).abs() < 1e-3);
        assert!((b.dphi(k2)[1] - 1e5).abs() < 1e-6);
        assert!(b.dphi(k3 - eps)[1].abs() < 1e-3);
        assert!((b.phi(k3 - eps)[1] - b.phi(k3)[1]).abs() < 1e-6);
        // Constant above k3 and zero below k1.
        assert_eq!(b.phi(k3 + 1e-3), b.phi(k3 + 5e-3));
        assert_eq!(b.phi(k1 - 1e-4), [0.0, 0.0]);
    }
}

#[test]
fn load_test_vector_of_the_design_reference() {
    // theta = (4, 5), knots (0, 0.5, 8) mm.
    let m = model();
    let expect = [
        (0.0, 0.0),
        (0.25, 1325.0),
        (0.5, 1850.0),
        (1.0, 2092.0),
        (2.0, 2525.0),
        (4.0, 3192.0),
        (6.0, 3592.0),
        (8.0, 3725.0),
    ];
    for (y_mm, f) in expect {
        let got = m.load(y_mm * 1e-3);
        // The reference rounds to whole newtons.
        assert!((got - f).abs() < 0.5, "f_l({y_mm} mm) = {got}, want {f}");
    }
}

#[test]
fn lipschitz_constant_k() {
    let b = LoadBasis::<f64>::from_knots([0.0, 0.5e-3, 8e-3]).unwrap();
    // docs/design.md §2.3: K = 1.60e6 1/m; exactly sqrt(1.6e6^2 + 1e5^2).
    assert!((b.k_max() - (1.6e6f64.powi(2) + 1e10).sqrt()).abs() < 1.0);
    // K bounds every finite difference of phi on a dense grid, and is nearly attained.
    let mut worst = 0.0f64;
    for i in 0..20_000 {
        let y0 = -1e-3 + f64::from(i) * 0.6e-6;
        let y1 = y0 + 1e-7;
        let (a, c) = (b.phi(y0), b.phi(y1));
        let n = (a[0] - c[0]).hypot(a[1] - c[1]) / 1e-7;
        worst = worst.max(n);
        assert!(n <= b.k_max() * (1.0 + 1e-9));
    }
    assert!(worst > 0.999 * b.k_max());
}

// ---------------------------------------------------------------- validation

#[test]
fn validation_names_the_field() {
    let p = Params::default();
    let e = Params { v_a0: -1e-4, ..p }.validate().unwrap_err();
    assert_eq!(e, ParamError::NotPositive { field: "v_a0", value: -1e-4 });
    assert!(e.to_string().contains("v_a0"));
    let e = Params { r_0: 0.8, r_1: 0.7, ..p }.validate().unwrap_err();
    assert!(matches!(e, ParamError::ValveThresholds { .. }), "{e}");
    let e = Params { knots: [0.0, 9e-3, 8e-3], ..p }.validate().unwrap_err();
    assert!(matches!(e, ParamError::KnotsOutOfOrder { .. }), "{e}");
    let e = Params { v_b0: 1e-4, ..p }.validate().unwrap_err();
    assert!(matches!(e, ParamError::VolumeBAtStroke { .. }), "{e}");
    let e = Params { m: f64::NAN, ..p }.validate().unwrap_err();
    assert!(matches!(e, ParamError::NotFinite { field: "m", .. }), "{e}");
    let e = Params { p_s: 9e4, ..p }.validate().unwrap_err();
    assert!(matches!(e, ParamError::SupplyBelowAmbient { .. }), "{e}");
    assert!(p.validate().is_ok());
    assert!(Params::<f32>::default().validate().is_ok());
}

// ---------------------------------------------------------------- flows (9)-(16)

#[test]
fn monotonicity_15_16_on_a_dense_grid() {
    let m = model();
    let p = *m.params();
    // (15): dw_v/dp_A <= 0 on [P_0, P_S] for every duty pair.
    for iu in 0..=20 {
        for ie in 0..=20 {
            let u = Duties { supp: f64::from(iu) / 20.0, ex: f64::from(ie) / 20.0 };
            let mut prev = m.valve_flow(p.p_0, u);
            for i in 1..=4000 {
                let p_a = p.p_0 + (p.p_s - p.p_0) * f64::from(i) / 4000.0;
                let w = m.valve_flow(p_a, u);
                assert!(w <= prev, "(15) fails at p_A = {p_a}, u = {u:?}");
                prev = w;
            }
        }
    }
    // (16): w_r strictly decreasing on [0, infinity) (checked to 3 P_S).
    let mut prev = m.restriction_flow(0.0);
    for i in 1..=200_000 {
        let p_b = 3.0 * p.p_s * f64::from(i) / 200_000.0;
        let w = m.restriction_flow(p_b);
        assert!(w < prev, "(16) fails at p_B = {p_b}");
        prev = w;
    }
}

#[test]
fn flow_directions() {
    let m = model();
    let p = *m.params();
    let open_supp = Duties { supp: 1.0, ex: 0.0 };
    let open_ex = Duties { supp: 0.0, ex: 1.0 };
    for p_a in [p.p_0, 2e5, 5e5, 9e5] {
        assert!(m.valve_flow(p_a, open_supp) > 0.0, "supply fills A at {p_a}");
        assert_eq!(m.valve_flow(p_a, Duties::CLOSED), 0.0);
    }
    for p_a in [1.2e5, 5e5, 9e5] {
        assert!(m.valve_flow(p_a, open_ex) < 0.0, "exhaust empties A at {p_a}");
    }
    // Exhaust cannot fill A below ambient; supply cannot push above P_S.
    assert_eq!(m.valve_flow(0.9e5, open_ex), 0.0);
    assert_eq!(m.valve_flow(p.p_s * 1.1, open_supp), 0.0);
    // Chamber B restriction in both directions, zero at ambient.
    assert!(m.restriction_flow(0.8e5) > 0.0);
    assert!(m.restriction_flow(1.5e5) < 0.0);
    assert_eq!(m.restriction_flow(p.p_0), 0.0);
    // Table III: 14 l/s supply at ambient density into an empty chamber.
    let q = m.supply_flow(0.0) / p.rho_0 * 1e3;
    assert!((q - 14.06).abs() < 0.05, "{q} l/s");
}

#[test]
fn no_nan_when_pressures_cross_or_vanish() {
    let m = model();
    let u = Duties { supp: 0.7, ex: 0.7 };
    for p in [0.0, -1.0, 1e-300, 1.013e5, 9.5e5, 9.5e5 + 1e-9, 1e7, f64::MIN_POSITIVE] {
        assert!(m.valve_flow(p, u).is_finite(), "{p}");
        assert!(m.restriction_flow(p).is_finite(), "{p}");
        let x =
            PlantState { y: 5e-3, v: 0.0, z: 0.0, m_a: m.mass_a(p.max(0.0), 5e-3), m_b: m.mass_b(p.max(0.0), 5e-3) };
        assert!(m.rhs(&x, u).is_finite(), "{p}");
    }
}

// ---------------------------------------------------------------- equilibrium, integrators

fn truth(kind: PlantKind, h: f64) -> TruthPlant {
    TruthPlant::new(model(), kind, TrueLoad::Basis, ValveTiming::default(), Integrator::Rk4, h).unwrap()
}

#[test]
fn rest_is_an_equilibrium() {
    let m = model();
    let x0 = m.rest_state(0.0);
    let dx = m.rhs(&x0, Duties::CLOSED);
    assert!(dx.y == 0.0 && dx.z == 0.0 && dx.m_a == 0.0 && dx.m_b.abs() < 1e-18);
    assert!(dx.v.abs() < 1e-9, "{}", dx.v);
    for kind in [PlantKind::MeanValue, PlantKind::Pwm] {
        let plant = truth(kind, 5e-5);
        let mut s = TruthState { x: x0, opening: Opening::default() };
        for k in 0..2000 {
            let t = f64::from(k) * 1e-3;
            plant.advance(&mut s, t, t + 1e-3, Duties::CLOSED, libm_floor(t / 0.01) * 0.01);
        }
        assert!(s.x.y.abs() < 1e-12 && s.x.v.abs() < 1e-12, "{kind:?}: {:?}", s.x);
        assert!((m.pressure_a(s.x.m_a, s.x.y) - m.params().p_0).abs() < 1e-6);
        assert!((m.pressure_b(s.x.m_b, s.x.y) - m.params().p_0).abs() < 1e-6);
    }
}

fn libm_floor(x: f64) -> f64 {
    x.floor()
}

#[test]
fn rk4_is_fourth_order_on_a_smooth_segment() {
    // Piston moving up with z saturated, p_B above ambient, supply open: every term smooth.
    let m = model();
    // p_A = 4.4 bar gives a net force of about +160 N: v stays positive over the segment.
    let x0 = PlantState { y: 5e-3, v: 0.02, z: 0.999, m_a: m.mass_a(4.4e5, 5e-3), m_b: m.mass_b(1.3e5, 5e-3) };
    let u = Duties { supp: 0.6, ex: 0.0 };
    let run = |n: u32| {
        let h = 2e-3 / f64::from(n);
        let mut x = x0;
        for i in 0..n {
            x = Integrator::Rk4.step(|_, x: &PlantState<f64>| m.rhs(x, u), f64::from(i) * h, x, h);
        }
        x
    };
    let exact = run(2048);
    assert!(exact.v > 0.0 && m.pressure_b(exact.m_b, exact.y) > m.params().p_0, "segment not smooth: {exact:?}");
    let err = |n| (run(n).y - exact.y).abs() / exact.y + (run(n).m_a - exact.m_a).abs() / exact.m_a;
    let order = (err(8) / err(16)).log2();
    let order2 = (err(16) / err(32)).log2();
    assert!((order - 4.0).abs() < 0.4 && (order2 - 4.0).abs() < 0.4, "observed orders {order}, {order2}");
    let order_euler = {
        let e = |n: u32| {
            let h = 2e-3 / f64::from(n);
            let mut x = x0;
            for i in 0..n {
                x = Integrator::Euler.step(|_, x: &PlantState<f64>| m.rhs(x, u), f64::from(i) * h, x, h);
            }
            (x.y - exact.y).abs() / exact.y + (x.m_a - exact.m_a).abs() / exact.m_a
        };
        (e(256) / e(512)).log2()
    };
    assert!((order_euler - 1.0).abs() < 0.2, "{order_euler}");
}

// ---------------------------------------------------------------- PWM valve truth

/// Largest allowed difference between the PWM truth's period-mean opening and the map
/// (12)-(13), as a fraction of full opening (docs/design.md §2.5: 1e-3).
const MEAN_OPENING_TOL: f64 = 1e-3;
/// Sampling step of the opening trace, s: 1000 samples per 10 ms period. The opening is
/// piecewise linear, so the trapezoid integral errs only in the steps that hold a kink, by
/// at most (1/t_open + 1/t_close) dt^2 / 8 = 3e-8 s each: 3e-6 of the period mean.
const TRACE_STEP: f64 = 1e-5;
/// Periods run before measuring: the pulse rule's steady state is reached after at most
/// one period from any opening (crate::pwm docs); one more for margin.
const WARM_UP_PERIODS: u32 = 2;
/// Periods measured.
const MEASURED_PERIODS: u32 = 3;

/// The instantaneous openings every `TRACE_STEP` over `periods` PWM periods at constant
/// duties, from `s`.
fn opening_trace(plant: &TruthPlant, s: &mut TruthState, duties: Duties<f64>, periods: u32) -> Vec<Opening<f64>> {
    let period = plant.timing().pwm_period;
    let steps = (period / TRACE_STEP).round() as u32;
    let mut out = vec![s.opening];
    for j in 0..periods {
        let start = f64::from(j) * period;
        for i in 0..steps {
            let t_a = start + f64::from(i) * TRACE_STEP;
            let t_b = if i + 1 == steps { start + period } else { t_a + TRACE_STEP };
            plant.advance(s, t_a, t_b, duties, start);
            out.push(s.opening);
        }
    }
    out
}

/// Trapezoid mean of a uniformly sampled trace.
fn trace_mean(trace: &[f64]) -> f64 {
    let sum: f64 = trace.windows(2).map(|w| 0.5 * (w[0] + w[1])).sum();
    sum / (trace.len() - 1) as f64
}

#[test]
fn pwm_period_mean_opening_follows_the_map_over_a_duty_sweep() {
    let m = model();
    let p = *m.params();
    let plant = truth(PlantKind::Pwm, TRACE_STEP);
    let mut worst = (0.0f64, 0.0);
    for i in 0..=100 {
        let u = f64::from(i) / 100.0;
        // Both valves over the whole sweep, at different duties (a swap would show).
        let duties = Duties { supp: u, ex: 1.0 - u };
        let mut s = TruthState { x: m.rest_state(0.0), opening: Opening::default() };
        opening_trace(&plant, &mut s, duties, WARM_UP_PERIODS);
        let trace = opening_trace(&plant, &mut s, duties, MEASURED_PERIODS);
        for (got, duty) in [
            (trace_mean(&trace.iter().map(|o| o.supp).collect::<Vec<_>>()), duties.supp),
            (trace_mean(&trace.iter().map(|o| o.ex).collect::<Vec<_>>()), duties.ex),
        ] {
            let want = clutch_model::valve::mean_opening(duty, p.r_0, p.r_1);
            let err = (got - want).abs();
            if err > worst.0 {
                worst = (err, duty);
            }
            assert!(err < MEAN_OPENING_TOL, "u = {duty}: period mean {got}, map {want}");
        }
    }
    println!("PWM period-mean opening against (12)-(13), u = 0..1: max error {:.2e} at u = {}", worst.0, worst.1);
}

/// Tolerance on a ramp rate read from the trace, relative: rounding only (the rates are
/// exact in every step inside a ramp).
const RAMP_RATE_TOL: f64 = 1e-6;

#[test]
fn pwm_opening_keeps_the_ripple_and_the_table_iii_ramps() {
    let m = model();
    let timing = ValveTiming::default();
    let plant = truth(PlantKind::Pwm, TRACE_STEP);
    // u = 0.07: triangle (the pulse ends before the valve is open); 0.4: trapezoid;
    // 0.7: the closing ramp spills into the next period.
    for u in [0.07, 0.4, 0.7] {
        let duties = Duties { supp: u, ex: u };
        let mut s = TruthState { x: m.rest_state(0.0), opening: Opening::default() };
        opening_trace(&plant, &mut s, duties, WARM_UP_PERIODS);
        let trace: Vec<f64> = opening_trace(&plant, &mut s, duties, 1).iter().map(|o| o.supp).collect();
        let slopes: Vec<f64> = trace.windows(2).map(|w| (w[1] - w[0]) / TRACE_STEP).collect();
        let rise = slopes.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        let fall = slopes.iter().copied().fold(f64::INFINITY, f64::min);
        let (lo, hi) = trace.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &o| (a.min(o), b.max(o)));
        let rule = plant.pulse_rule();
        let tau = rule.on_time(u);
        println!("u = {u}: tau = {:.3} ms, opening {lo:.3}..{hi:.3}, rates {rise:.1} / {fall:.1} 1/s", tau * 1e3);
        assert!((rise * timing.t_open - 1.0).abs() < RAMP_RATE_TOL, "u = {u}: rise {rise}");
        assert!((fall * timing.t_close + 1.0).abs() < RAMP_RATE_TOL, "u = {u}: fall {fall}");
        // Ripple between the opening left at the period start by the previous pulse's
        // closing ramp and the peak of this pulse's opening ramp.
        let spill = (1.0 - (timing.pwm_period - tau) / timing.t_close).max(0.0);
        let peak = (spill + tau / timing.t_open).min(1.0);
        // The trace samples the kinks only to within a step of the fastest ramp.
        let kink = TRACE_STEP / timing.t_open;
        assert!((lo - spill).abs() < kink && (hi - peak).abs() < kink, "u = {u}: {lo}..{hi}, want {spill}..{peak}");
        assert!(hi - lo > 0.4, "u = {u}: ripple {lo}..{hi}");
    }
}

// ---------------------------------------------------------------- 150 s scenario

/// The true chamber-A pressure of `sc`'s truth driven open loop by a recorded duty sequence
/// (one entry per 1 ms sample, as `SimSample::duties`), with `substeps` steps per sample, Pa.
fn replay_p_a(sc: &Scenario, duties: &[Duties<f64>], substeps: u32) -> Vec<f64> {
    let m = sc.truth.validate().unwrap();
    let h = sc.sample_period / f64::from(substeps);
    let plant = TruthPlant::new(m, sc.plant, sc.load.clone(), sc.timing, sc.integrator, h).unwrap();
    let per_period = (sc.timing.pwm_period / sc.sample_period).round() as usize;
    let mut s = TruthState { x: m.rest_state(0.0), opening: Opening::default() };
    let mut out = vec![m.pressure_a(s.x.m_a, s.x.y)];
    for (k, d) in duties.iter().enumerate().skip(1) {
        let j = k - 1;
        let t = |i: usize| i as f64 * sc.sample_period;
        plant.advance(&mut s, t(j), t(k), *d, t(j / per_period * per_period));
        out.push(m.pressure_a(s.x.m_a, s.x.y));
    }
    out
}

/// Halving the truth step changes p_A by less than 0.1 kPa (docs/design.md §2.6).
const STEP_HALVING_BOUND_PA: f64 = 100.0;
/// In closed loop the controller's dead band turns a difference of a fraction of a pascal
/// into an exhaust pulse one PWM period earlier or later, and its adaptive feedforward
/// remembers the difference: the two runs part sample by sample (measured on `realistic`:
/// 6.8 % of the samples more than 0.1 kPa apart, at most 10 kPa for a period) while their
/// statistics agree. Bounds on those: the run's mean true p_A within 0.1 kPa (the
/// integration bound itself) and the tracking RMS within 2 %.
const CLOSED_LOOP_MEAN_BOUND_PA: f64 = 100.0;
const CLOSED_LOOP_RMS_REL: f64 = 0.02;

#[test]
fn halving_the_truth_step_changes_p_a_by_less_than_0_1_kpa() {
    for base in [Scenario::clean(), Scenario::realistic()] {
        let fine = Scenario { truth_substeps: 2 * base.truth_substeps, ..base.clone() };
        let run: Vec<_> = base.simulate().unwrap().collect();
        // The integration: the same duty sequence (the base run's own) with h and h/2.
        // Measured 0.081 Pa (MeanValue) and 0.110 Pa (Pwm) at h = 100 us.
        let duties: Vec<_> = run.iter().map(|s| s.duties).collect();
        let coarse = replay_p_a(&base, &duties, base.truth_substeps);
        // The replay is the simulator's own computation, bit for bit.
        assert!(coarse.iter().zip(&run).all(|(a, s)| *a == s.truth.p_a));
        let halved = replay_p_a(&base, &duties, fine.truth_substeps);
        let d = coarse.iter().zip(&halved).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
        // The closed loop: each run with its own controller decisions, compared by statistics.
        let stats = |run: &[clutch_model::SimSample]| {
            let n = run.len() as f64;
            let mean_p = run.iter().map(|s| s.truth.p_a).sum::<f64>() / n;
            let rms = (run.iter().map(|s| (s.reference - s.truth.y).powi(2)).sum::<f64>() / n).sqrt();
            (mean_p, rms)
        };
        let fine_run: Vec<_> = fine.simulate().unwrap().collect();
        let ((p_h, rms_h), (p_h2, rms_h2)) = (stats(&run), stats(&fine_run));
        println!(
            "{:?}: max |p_A(h) - p_A(h/2)| = {d:.3} Pa open loop; closed loop: mean p_A {:.1} Pa apart, tracking RMS \
             {:.4} / {:.4} mm at h = {} us",
            base.plant,
            (p_h - p_h2).abs(),
            rms_h * 1e3,
            rms_h2 * 1e3,
            1e3 / f64::from(base.truth_substeps)
        );
        assert!(d < STEP_HALVING_BOUND_PA, "{d} Pa");
        assert!((p_h - p_h2).abs() < CLOSED_LOOP_MEAN_BOUND_PA, "{p_h} {p_h2}");
        assert!((rms_h / rms_h2 - 1.0).abs() < CLOSED_LOOP_RMS_REL, "{rms_h} {rms_h2}");
    }
}

/// RMS tracking error bounds, m, re-derived for the controller of issue 11 (reference
/// averaging, flatness feedforward, dead-beat pressure loop): measured 0.0345 mm (clean)
/// and 0.0675 mm (realistic) over 150 s, against 0.33 and 0.43 mm with the earlier PD and
/// first-order pressure loop. Margins of about 1.5.
const RMS_TRACKING_CLEAN: f64 = 0.05e-3;
const RMS_TRACKING_REALISTIC: f64 = 0.10e-3;
/// Largest distance from 9 mm in the open hold, m: measured 0.011 mm (clean) and 0.069 mm
/// (realistic, where the nominal friction compensation is 30 N short: 30 N / kp = 0.15 mm
/// at most), against 0.25 mm before.
const HOLD_BOUND: f64 = 0.1e-3;

#[test]
fn controller_tracks_the_reference() {
    for (sc, bound) in [(Scenario::clean(), RMS_TRACKING_CLEAN), (Scenario::realistic(), RMS_TRACKING_REALISTIC)] {
        let mut s = RunSummary::default();
        let mut hold_err: f64 = 0.0;
        for smp in sc.simulate().unwrap() {
            s.add(&smp);
            // In the open hold (0.6-1.2 s of each period) the piston sits near 9 mm.
            let local = smp.t % 2.5;
            if (0.6..1.2).contains(&local) {
                hold_err = hold_err.max((smp.truth.y - 9e-3).abs());
            }
        }
        println!(
            "{:?}: rms {:.4} mm, max {:.3} mm, hold {:.3} mm, p_A {:?}",
            sc.plant,
            s.rms_tracking * 1e3,
            s.max_tracking * 1e3,
            hold_err * 1e3,
            s.p_a_range
        );
        assert!(s.rms_tracking < bound, "{}", s.rms_tracking);
        // Coulomb friction and the 500 Pa dead band let the piston settle off 9 mm.
        assert!(hold_err < HOLD_BOUND, "{hold_err}");
        // The run exercises the pressure range of the experiment.
        assert!(s.p_a_range.0 >= 0.99e5 && s.p_a_range.1 > 3.5e5 && s.p_a_range.1 < 9.5e5, "{:?}", s.p_a_range);
    }
}

/// Bound on the difference of 10 ms (one PWM period) averages of p_A between the PWM and
/// the mean-value plant, both in closed loop with the same controller, Pa. Re-derived
/// after the PWM truth follows (12)-(13) on the period mean and the controller of issue
/// 11: measured 32.6 kPa over 30 s (56.3 kPa with the plain ramp valve and the earlier
/// controller, 16.7 kPa with the new valve and the earlier controller). The valve map
/// agrees now; what differs is the friction state at rest: the PWM plant's pulses come at
/// the start of each period, so it runs up to 0.2 mm ahead on the opening ramp, reaches
/// the hold from above and settles with the Coulomb friction partly reversed (z = -0.37
/// against 0.97: 1.34 F / A_A = 33 kPa lower, mean 24 kPa in the hold, 0.3-4.7 kPa in the
/// other segments).
const PWM_MEAN_BOUND_PA: f64 = 45e3;
/// Bound on the mean of that difference over the run, Pa (measured 8.1 kPa; 8.6 kPa
/// before).
const PWM_MEAN_AVG_BOUND_PA: f64 = 12e3;

#[test]
fn pwm_plant_follows_the_mean_value_plant_on_average() {
    let mv = Scenario { duration: 30.0, ..Scenario::clean() };
    let pwm = Scenario { plant: PlantKind::Pwm, ..mv.clone() };
    let (mut acc_a, mut acc_b, mut n) = (0.0, 0.0, 0);
    let (mut worst, mut sum, mut periods) = (0.0f64, 0.0, 0);
    for (a, b) in mv.simulate().unwrap().zip(pwm.simulate().unwrap()).skip(1) {
        acc_a += a.truth.p_a;
        acc_b += b.truth.p_a;
        n += 1;
        if n == 10 {
            let d = (acc_a - acc_b).abs() / 10.0;
            worst = worst.max(d);
            sum += d;
            periods += 1;
            (acc_a, acc_b, n) = (0.0, 0.0, 0);
        }
    }
    let mean = sum / f64::from(periods);
    println!("PWM vs mean value, 10 ms averages of p_A: max {:.2} kPa, mean {:.3} kPa", worst / 1e3, mean / 1e3);
    assert!(worst < PWM_MEAN_BOUND_PA && mean < PWM_MEAN_AVG_BOUND_PA);
    // The PWM plant is not the mean-value plant: the test would catch them being equal.
    assert!(worst > 100.0);
}

#[test]
fn same_seed_gives_bit_identical_runs() {
    let sc = Scenario {
        duration: 5.0,
        reference: clutch_model::ReferenceConfig { jitter: 0.05, ..Default::default() },
        ..Scenario::realistic()
    };
    let a: Vec<_> = sc.simulate().unwrap().collect();
    let b: Vec<_> = sc.simulate().unwrap().collect();
    assert_eq!(a.len(), 5001);
    assert!(a.iter().zip(&b).all(|(x, y)| x == y && x.y_meas.to_bits() == y.y_meas.to_bits()));
    let c: Vec<_> = Scenario { seed: 2, ..sc }.simulate().unwrap().collect();
    assert!(a.iter().zip(&c).any(|(x, y)| x.y_meas != y.y_meas));
}

#[test]
fn simulator_streams_and_collects_the_same_samples() {
    let sc = Scenario { duration: 1.0, ..Scenario::realistic() };
    let run = sc.simulate().unwrap().collect_run();
    let streamed: Vec<_> = sc.simulate().unwrap().collect();
    assert_eq!(run.len(), streamed.len());
    for (i, s) in streamed.iter().enumerate() {
        assert_eq!((run.t[i], run.y_meas[i], run.p_a[i], run.u_supp[i]), (s.t, s.y_meas, s.truth.p_a, s.duties.supp));
    }
    // SimSample 0 is the rest state at t = 0 with closed valves.
    assert_eq!((streamed[0].t, streamed[0].duties), (0.0, Duties::CLOSED));
    assert!((streamed[0].truth.p_a - 1.013e5).abs() < 1e-6);
}

#[test]
fn scenario_errors_are_reported() {
    let bad = Scenario { truth_substeps: 0, ..Scenario::clean() };
    assert!(bad.simulate().is_err());
    let bad = Scenario { duration: f64::NAN, ..Scenario::clean() };
    assert!(bad.simulate().is_err());
    let mut bad = Scenario::clean();
    bad.timing.pwm_period = 0.0105;
    assert!(bad.simulate().is_err());
    let mut bad = Scenario::clean();
    bad.truth.a_a = 0.0;
    assert!(matches!(bad.simulate(), Err(ParamError::NotPositive { field: "a_a", .. })));
}

#[test]
fn a_true_load_other_than_the_basis_changes_the_plant() {
    // Mismatch study: the truth's clutch spring 20 % stiffer than the basis says, as a
    // closure and as a table. The controller knows only the nominal load: without its
    // adaptive feedforward it settles where kp e carries the 745 N load error, at 6.06 mm.
    // With it (the default) the piston holds 9 mm once the corrections have been learnt, and
    // the pressure carries the load: 0.2 * 3725 N / A_A = 60.6 kPa more. Compared at 1.2 s
    // into the 21st period (51.2 s).
    use std::sync::Arc;
    let basis = model();
    let hold = |load: TrueLoad| {
        let sc = Scenario { duration: 51.2, load, ..Scenario::clean() };
        sc.simulate().unwrap().last().unwrap().truth
    };
    let nominal = hold(TrueLoad::Basis);
    let stiffer = hold(TrueLoad::Custom(Arc::new(move |y| 1.2 * basis.load(y))));
    let ys: Vec<f64> = (0..=160).map(|i| f64::from(i) * 1e-4).collect();
    let table = clutch_model::LoadTable::new(ys.clone(), ys.iter().map(|&y| 1.2 * basis.load(y)).collect()).unwrap();
    let tabulated = hold(TrueLoad::Table(table));
    // At rest the pressure force carries the load and the friction the state z holds:
    // A_A p_A - A_B p_B - A_0 P_0 - F z = f_l(y).
    let p = *basis.params();
    let carried = |s: &clutch_model::TruthSample| p.a_a * s.p_a - p.a_b * s.p_b - p.a_0 * p.p_0 - p.f * s.z;
    let expect = 0.2 * basis.load(9e-3);
    println!(
        "hold at 51.2 s: nominal {:.3} mm {:.1} kPa z {:.2}, +20 % load {:.3} mm {:.1} kPa z {:.2} (closure), \
         {:.3} mm {:.1} kPa (table); load carried {:.0} / {:.0} / {:.0} N",
        nominal.y * 1e3,
        nominal.p_a / 1e3,
        nominal.z,
        stiffer.y * 1e3,
        stiffer.p_a / 1e3,
        stiffer.z,
        tabulated.y * 1e3,
        tabulated.p_a / 1e3,
        carried(&nominal),
        carried(&stiffer),
        carried(&tabulated)
    );
    // Measured: all three within 0.03 mm of 9 mm; the load carried 3725 N against 4470 N
    // (745 N more, as expected), table and closure the same to 1 N. Bounds:
    // 0.05 mm; 60 N (a fifth of the Coulomb level, so the test fails if the pressure does
    // not carry the load); 20 N.
    for s in [nominal, stiffer, tabulated] {
        assert!((s.y - 9e-3).abs() < 0.05e-3, "{}", s.y);
    }
    // Without the adaptive feedforward the PD settles short of the hold (measured 6.06 mm).
    let mut pd = Scenario {
        duration: 51.2,
        load: TrueLoad::Custom(Arc::new(move |y| 1.2 * basis.load(y))),
        ..Scenario::clean()
    };
    pd.controller.adapt = 0.0;
    let short = pd.simulate().unwrap().last().unwrap().truth;
    assert!(short.y < 7e-3, "{}", short.y);
    assert!((carried(&stiffer) - carried(&nominal) - expect).abs() < 60.0, "{}", carried(&stiffer) - carried(&nominal));
    assert!((carried(&tabulated) - carried(&stiffer)).abs() < 20.0);
}
