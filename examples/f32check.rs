use clutch_model::Scenario;
use clutch_observer::*;
fn main() {
    for sc in [Scenario::clean(), Scenario::realistic()] {
        let samples: Vec<clutch_model::SimSample> = sc.simulate().unwrap().collect();
        let gating = match std::env::args().nth(1).as_deref() { Some("always") => Gating::Always, _ => Gating::default() }; let cfg = Config::<f64> { gating, ..Config::default() };
        let s0 = &samples[0];
        let mut o64 = Observer::new(cfg, Sample { position: s0.y_meas, duties: s0.duties }).unwrap();
        let mut o32 = Observer::new(cfg.cast::<f32>(), Sample { position: s0.y_meas as f32, duties: clutch_model::Duties { supp: s0.duties.supp as f32, ex: s0.duties.ex as f32 } }).unwrap();
        let (mut dp, mut dth, mut dd): (f64, f64, f64) = (0.0, 0.0, 0.0);
        let t0 = std::time::Instant::now();
        for s in &samples[1..] {
            let a = o64.update(&Sample { position: s.y_meas, duties: s.duties });
            let b = o32.update(&Sample { position: s.y_meas as f32, duties: clutch_model::Duties { supp: s.duties.supp as f32, ex: s.duties.ex as f32 } });
            dp = dp.max((a.p_hat_a - f64::from(b.p_hat_a)).abs());
            for i in 0..2 { dth = dth.max(((a.theta_hat[i] - f64::from(b.theta_hat[i])) / a.theta_hat[i]).abs()); }
            dd = dd.max(((a.d_hat - f64::from(b.d_hat)) / a.d_hat).abs());
        }
        println!("{:?}: max dp {:.4} Pa, rel theta {:.2e}, rel D {:.2e}  ({:?})", sc.plant, dp, dth, dd, t0.elapsed());
    }
}
