//! Proof that the observer update has no reachable panic: every function marked
//! `#[no_panic]` fails to link if the optimiser cannot remove all panic paths from it.
//! Built by the test command in release mode:
//! `cargo build --release -p clutch-observer --example no_panic`.

use clutch_observer::{Estimate, Observer, Sample};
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

fn main() {
    use clutch_model::Duties;
    use clutch_observer::{Config, Order};
    let first = Sample { position: 0.0, duties: Duties::CLOSED };
    for order in [Order::Full, Order::Reduced] {
        let mut a =
            Observer::new(Config::<f32> { order, ..Config::default() }, first).unwrap_or_else(|e| panic!("{e}"));
        let mut b = Observer::new(
            Config::<f64> { order, ..Config::<f64>::default() },
            Sample { position: 0.0, duties: Duties::CLOSED },
        )
        .unwrap_or_else(|e| panic!("{e}"));
        let mut last = 0.0;
        for k in 0..1000u16 {
            let y = f32::from(k % 100) * 1e-5;
            let u = Duties { supp: 0.5, ex: 0.0 };
            last = update_f32(&mut a, &Sample { position: y, duties: u }).p_hat_a;
            update_f64(&mut b, &Sample { position: f64::from(y), duties: Duties { supp: 0.5, ex: 0.0 } });
        }
        println!("{order:?}: p_hat_A after 1 s = {last:.0} Pa, no panic path in update");
    }
}
