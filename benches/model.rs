//! The plant right-hand side (17) and one RK4 step of the truth plant, at states of a
//! simulated run.

use std::hint::black_box;

use clutch_model::{Duties, Integrator, Params, PlantState, Scenario};
use criterion::{criterion_group, criterion_main, Criterion};

fn benches(c: &mut Criterion) {
    let model = Params::default().validate().expect("params");
    let run: Vec<_> = Scenario { duration: 5.0, ..Scenario::clean() }.simulate().expect("scenario").collect();
    let states: Vec<(PlantState<f64>, Duties<f64>)> = run
        .iter()
        .map(|s| {
            (PlantState { y: s.truth.y, v: s.truth.v, z: s.truth.z, m_a: s.truth.m_a, m_b: s.truth.m_b }, s.duties)
        })
        .collect();
    let mut i = 0;
    c.bench_function("plant_rhs", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let (x, u) = &states[i];
            black_box(model.rhs(black_box(x), *u))
        })
    });
    c.bench_function("plant_rk4_step_100us", |b| {
        b.iter(|| {
            i = (i + 1) % states.len();
            let (x, u) = states[i];
            black_box(Integrator::Rk4.step(|_, x: &PlantState<f64>| model.rhs(x, u), 0.0, black_box(x), 1e-4))
        })
    });
}

criterion_group!(model, benches);
criterion_main!(model);
