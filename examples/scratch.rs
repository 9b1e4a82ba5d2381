use clutch_model::*;
use clutch_observer::*;
fn run(sc: &Scenario, cfg: Config<f64>) -> (Vec<Estimate<f64>>, Vec<clutch_model::SimSample>) {
    let samples: Vec<clutch_model::SimSample> = sc.simulate().unwrap().collect();
    let first = clutch_observer::Sample { position: samples[0].y_meas, duties: samples[0].duties };
    let mut obs = Observer::new(cfg, first).unwrap();
    let mut out = vec![obs.estimate()];
    for s in &samples[1..] {
        out.push(obs.update(&clutch_observer::Sample { position: s.y_meas, duties: s.duties }));
    }
    (out, samples)
}
fn table_v(est: &[Estimate<f64>], s: &[clutch_model::SimSample]) -> (f64, f64) {
    let mut mx: f64 = 0.0; let mut sum = 0.0; let mut n = 0.0;
    for (e, s) in est.iter().zip(s) { if s.t >= 140.0 { let d = (e.p_hat_a - s.truth.p_a).abs(); mx = mx.max(d); sum += d; n += 1.0; } }
    (mx / 1e3, sum / n / 1e3)
}
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let what = args.get(1).map(|s| s.as_str()).unwrap_or("all");
    let t0 = std::time::Instant::now();
    if what == "all" || what == "consist" {
        let sc = Scenario::clean();
        for disc in [Discretisation::Interval { substeps: 10 }, Discretisation::Interval { substeps: 40 }, Discretisation::PaperImpulse { substeps: 10 }] {
            for gating in [Gating::Always, Gating::default()] {
            let cfg = Config { theta0: [4.0, 5.0], d0: 2000.0, discretisation: disc, gating, ..Config::default() };
            let (e, s) = run(&sc, cfg);
            let l = e.last().unwrap();
            let maxd = e.iter().map(|e| (e.d_hat - 2000.0).abs()).fold(0.0, f64::max);
            let maxth = e.iter().map(|e| ((e.theta_hat[0] - 4.0) / 4.0).abs().max(((e.theta_hat[1] - 5.0) / 5.0).abs())).fold(0.0, f64::max);
            let e60 = &e[60000];
            println!("{disc:?} {gating:?}: final theta {:?} D {:.1}; at 60s D {:.1} th {:?}; max rel th {:.4} max |dD| {:.1}; tableV {:?}", l.theta_hat, l.d_hat, e60.d_hat, e60.theta_hat, maxth, maxd, table_v(&e, &s));
            }
        }
    }
    if what == "all" || what == "conv" {
        let sc = Scenario::clean();
        for (th, d) in [([10.0, 10.0], 50.0), ([1.0, 1.0], 5000.0)] {
            for order in [Order::Full, Order::Reduced] {
                let cfg = Config { theta0: th, d0: d, order, ..Config::default() };
                let (e, s) = run(&sc, cfg);
                let l = e.last().unwrap();
                println!("clean {order:?} {th:?} {d}: theta {:?} D {:.1} tableV {:?}", l.theta_hat, l.d_hat, table_v(&e, &s));
            }
        }
    }
    if what == "all" || what == "real" {
        let sc = Scenario::realistic();
        for (th, d) in [([10.0, 10.0], 50.0), ([1.0, 1.0], 5000.0)] {
            for order in [Order::Full, Order::Reduced] {
                let cfg = Config { theta0: th, d0: d, order, ..Config::default() };
                let (e, s) = run(&sc, cfg);
                let l = e.last().unwrap();
                let adapt = e.iter().filter(|e| e.adapting).count();
                println!("realistic {order:?} {th:?} {d}: theta {:?} D {:.1} tableV {:?} adapting {:.1}%", l.theta_hat, l.d_hat, table_v(&e, &s), adapt as f64 / e.len() as f64 * 100.0);
            }
        }
    }
    println!("{:?}", t0.elapsed());
}
