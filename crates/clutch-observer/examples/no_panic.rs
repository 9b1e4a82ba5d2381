//! Proof that the observer update has no reachable panic: every function marked
//! `#[no_panic]` fails to link if the optimiser cannot remove all panic paths from it.
//! Built by the test command (`--profile nopanic`). The proof is about the code, so it
//! covers every option at once (the configuration is run-time data); `main` then runs
//! each option of every choice once, in f32 and f64, so that each path also executes.

use clutch_model::Duties;
use clutch_observer::{
    Config, Discretisation, Estimate, Friction, FrictionDrive, FrictionSpeed, FrictionState, Gating, Observer, Order,
    Sample,
};
use no_panic::no_panic;

#[no_panic]
#[inline(never)]
fn update_f32(obs: &mut Observer<f32>, s: &Sample<f32>) -> Estimate<f32> {
    obs.update(s)
}

#[no_panic]
#[inline(never)]
fn update_f64(obs: &mut Observer<f64>, s: &Sample<f64>) -> Estimate<f64> {
    obs.update(s)
}

/// The paper's observer, the default, and the default with each option of every choice.
fn configurations() -> Vec<(String, Config<f64>)> {
    let d = Config::default();
    let mut v = vec![("paper".to_owned(), Config::paper()), ("default".to_owned(), d)];
    let speeds = [
        FrictionSpeed::Measured,
        FrictionSpeed::Estimated { dead_band: 0.01 },
        FrictionSpeed::Agreed { dead_band: 0.01 },
        FrictionSpeed::Filtered { tau: 0.005, dead_band: 0.01 },
    ];
    for speed in speeds {
        for drive in [FrictionDrive::Estimate, FrictionDrive::Filtered, FrictionDrive::FilteredAtRest] {
            for state in [FrictionState::Free, FrictionState::Bounded] {
                let friction = Friction { speed, drive, state, ..Friction::robust() };
                v.push((format!("{speed:?} {drive:?} {state:?}"), Config { friction, ..d }));
            }
        }
    }
    v.push(("paper impulse".to_owned(), Config { discretisation: Discretisation::PaperImpulse { substeps: 10 }, ..d }));
    for gating in [Gating::Always, Gating::Never] {
        v.push((format!("{gating:?}"), Config { gating, ..d }));
    }
    v.push(("schedule".to_owned(), Config { schedule: Config::paper().schedule, ..d }));
    v
}

fn main() {
    let first = Sample { position: 0.0, duties: Duties::CLOSED };
    let configs = configurations();
    for order in [Order::Full, Order::Reduced] {
        for (name, cfg) in &configs {
            let cfg = Config { order, ..*cfg };
            let mut a = Observer::new(cfg.cast::<f32>(), first).unwrap_or_else(|e| panic!("{name}: {e}"));
            let mut b = Observer::new(cfg, Sample { position: 0.0, duties: Duties::CLOSED })
                .unwrap_or_else(|e| panic!("{name}: {e}"));
            let mut last = 0.0;
            for k in 0..1000u16 {
                // A ramp with a dropout and a jump in it, so that the checks run too.
                let y = match k {
                    500..=519 => f32::NAN,
                    700 => 0.5,
                    _ => f32::from(k % 100) * 1e-5,
                };
                let u =
                    Duties { supp: if k % 200 < 100 { 0.5 } else { 0.0 }, ex: if k % 200 < 100 { 0.0 } else { 0.4 } };
                last = update_f32(&mut a, &Sample { position: y, duties: u }).p_hat_a;
                let u64 = Duties { supp: f64::from(u.supp), ex: f64::from(u.ex) };
                update_f64(&mut b, &Sample { position: f64::from(y), duties: u64 });
            }
            assert!(last.is_finite(), "{name}");
        }
        println!("{order:?}: {} configurations run 1 s each, no panic path in update", configs.len());
    }
}
