//! Levenberg-Marquardt for nonlinear least squares, `min 1/2 |r(x)|^2`, with a
//! forward-difference Jacobian whose columns are evaluated in parallel.
//!
//! # The iteration
//!
//! At `x` with residual `r` and Jacobian `J`, the step `delta` solves
//!
//! ```text
//! (J^T J + lambda diag(d)) delta = -J^T r
//! ```
//!
//! with `d_j` the largest `(J^T J)_jj` seen so far (Moré's scaling: the damping is the same
//! in every direction whatever the units of the coordinates, and it never shrinks, so that
//! a direction the data hardly constrain is damped as much as it was at the start). The
//! step is taken if the cost decreases; the gain ratio `rho` of the actual to the predicted
//! decrease `-g^T delta - 1/2 delta^T J^T J delta` sets the next `lambda` (Nielsen's rule:
//! `lambda max(1/3, 1 - (2 rho - 1)^3)` after a step, `lambda nu` with `nu` doubling after
//! each refusal), Madsen, Nielsen and Tingleff, "Methods for non-linear least squares
//! problems", 2004, section 3.2. A step longer than `max_step` in any coordinate is
//! shortened along its direction to that length (the predicted decrease is the shortened
//! step's): Moré's scaling of a direction the data hardly determine (the presliding
//! stiffness `K_z`, whose effect on the position is a few noise standard deviations) is so
//! small that its first undamped step would multiply it by ten or more, into parameters at
//! which the truth plant's friction state cannot be integrated.
//!
//! # When it stops
//!
//! The residual is in units of the measurement noise, so the cost has a statistical scale:
//! a change of `|r|^2` by 1 moves the estimate by about one standard error. The iteration
//! has converged when the quadratic model of the cost says that no step can decrease
//! `|r|^2` by more than `tolerance` times the residual variance `s^2 = |r|^2 / (N - p)`
//! (`g^T (J^T J)^-1 g`, the Gauss-Newton step's gain: what is left to the minimum is far
//! below a standard error), or when three accepted steps in a row each decreased `|r|^2` by
//! less than `s^2` (the model, along a direction the difference Jacobian hardly resolves,
//! can go on promising more than the steps deliver), or when an accepted step is below
//! `step_tolerance` in every coordinate while the damping is at most the curvature (so that the step is small because
//! the minimum is near, not because the damping holds it back), or when the gradient is
//! orthogonal to the residual to `1e-12`, or when no step decreases the cost while the
//! model promises less than `p s^2` (less than one standard error in all: the resolution of
//! the difference Jacobian, typically along a direction the data hardly determine). Anything
//! else within `max_iterations` is a
//! failure the caller reports: never a silently unconverged estimate. (The test is on the
//! predicted gain, not on a refused step: with a difference Jacobian, every step proposed
//! near the minimum can fail to decrease the cost though it is as low as it can be
//! resolved.)
//!
//! # Determinism
//!
//! Each Jacobian column is one evaluation of `r` at its own point, independent of the
//! others; the threads only decide which column is computed where. The result is the same
//! for any number of threads.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;

use nalgebra::{Cholesky, DMatrix, DVector};

/// A least-squares problem: `rows` residuals of a point `x`.
pub trait Residuals: Sync {
    /// Number of residual rows.
    fn rows(&self) -> usize;

    /// The residual at `x` into `out` (`rows` long); `false` where it cannot be evaluated
    /// (the step is then refused, as if it had increased the cost).
    fn residual(&self, x: &[f64], out: &mut [f64]) -> bool;
}

/// Settings of [`minimise`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Settings {
    /// Iterations (accepted steps) at most.
    pub max_iterations: usize,
    /// Convergence: a step that changes `|r|^2` by less than this times the residual
    /// variance (module docs).
    pub tolerance: f64,
    /// Convergence: a step below this in every coordinate.
    pub step_tolerance: f64,
    /// Forward-difference step of the Jacobian, in the coordinates of `x`.
    pub difference_step: f64,
    /// The largest change of any coordinate in one step: a longer step is shortened along
    /// its direction to this (in the calibration's logarithmic coordinates 0.5, a factor
    /// of 1.65). A direction the data hardly determine has a tiny scaling, and its
    /// undamped step can be long enough to leave the region where the model can be
    /// simulated at all.
    pub max_step: f64,
    /// Threads for the Jacobian columns (at least 1).
    pub threads: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Self {
            max_iterations: 50,
            tolerance: 1e-2,
            step_tolerance: 1e-9,
            difference_step: 1e-6,
            max_step: 0.5,
            threads: 1,
        }
    }
}

/// Why the iteration stopped, having converged.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Stop {
    /// The cost no longer changes on the scale of its noise: the quadratic model promises
    /// less than `tolerance` times the residual variance, or three steps in a row each
    /// decreased `|r|^2` by less than the residual variance.
    Cost,
    /// The step is below the step tolerance.
    Step,
    /// The gradient vanishes.
    Gradient,
    /// No step decreases the cost while what the quadratic model promises is below one
    /// standard error in all: the minimum as well as the difference Jacobian resolves it.
    Resolution,
}

/// One accepted step, for progress reports.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Iteration {
    /// Accepted steps so far.
    pub iteration: usize,
    /// The cost `1/2 |r|^2`.
    pub cost: f64,
    /// The damping.
    pub lambda: f64,
    /// Residual evaluations so far.
    pub evaluations: usize,
}

/// The minimum found.
#[derive(Debug, Clone, PartialEq)]
pub struct Minimum {
    /// The point.
    pub x: Vec<f64>,
    /// `1/2 |r|^2` there.
    pub cost: f64,
    /// The residual there.
    pub residual: Vec<f64>,
    /// The Jacobian there, `rows x p` (forward differences).
    pub jacobian: DMatrix<f64>,
    /// Accepted steps.
    pub iterations: usize,
    /// Residual evaluations.
    pub evaluations: usize,
    /// Why it stopped.
    pub stop: Stop,
}

/// Why [`minimise`] found no minimum.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum Failure {
    /// The residual cannot be evaluated at the starting point.
    #[error("the residual cannot be evaluated at the starting point")]
    Start,
    /// Neither a forward nor a backward difference of coordinate `index` can be evaluated.
    #[error("the Jacobian cannot be evaluated in coordinate {index}")]
    Jacobian {
        /// The coordinate.
        index: usize,
        /// Accepted steps before.
        iterations: usize,
    },
    /// The convergence test was not met.
    #[error("not converged after {iterations} iterations: {reason}")]
    NotConverged {
        /// Accepted steps.
        iterations: usize,
        /// Why it stopped.
        reason: &'static str,
        /// The relative decrease of the cost in the last accepted step.
        last_change: f64,
    },
}

/// Largest damping before the iteration gives up: a step this damped is a gradient step
/// of relative length 1e-12, below anything the cost can resolve.
const MAX_LAMBDA: f64 = 1e12;

/// Largest damping at which a small step counts as converged: at most the curvature itself
/// in each direction, so that the step is at least half the Gauss-Newton step.
const MAX_CONVERGED_LAMBDA: f64 = 1.0;

/// Starting damping, relative to the scaling `d`.
const START_LAMBDA: f64 = 1e-3;

/// Gain ratio below which a step is refused: it must achieve a small part of what it
/// predicts.
const MIN_GAIN: f64 = 1e-4;

/// Accepted steps in a row, each decreasing `|r|^2` by less than the residual variance
/// `s^2`, after which the cost is taken as converged ([`Stop::Cost`]).
const STALLED_STEPS: usize = 3;

/// Minimise `1/2 |r(x)|^2` from `x0`; `progress` sees every accepted step.
///
/// # Errors
/// See [`Failure`].
pub fn minimise(
    problem: &dyn Residuals,
    x0: &[f64],
    settings: &Settings,
    progress: &mut dyn FnMut(&Iteration),
) -> Result<Minimum, Failure> {
    let n = problem.rows();
    let p = x0.len();
    let mut x = x0.to_vec();
    let mut r = vec![0.0; n];
    if !problem.residual(&x, &mut r) || !r.iter().all(|v| v.is_finite()) {
        return Err(Failure::Start);
    }
    let mut evaluations = 1;
    let mut cost = half_square(&r);
    let mut jac = jacobian(problem, &x, &r, settings, 0)?;
    evaluations += p;
    let mut lambda = START_LAMBDA;
    let mut nu = 2.0;
    let mut scaling = vec![0.0_f64; p];
    let mut last_change = f64::NAN;
    let dof = (n.saturating_sub(p)).max(1) as f64;
    let mut trial = vec![0.0; n];
    // Accepted steps in a row that each gained less than the residual variance in |r|^2.
    let mut stalled = 0;
    for iteration in 1..=settings.max_iterations {
        let rv = DVector::from_column_slice(&r);
        let a = jac.tr_mul(&jac);
        let g = jac.tr_mul(&rv);
        let top = (0..p).map(|j| a[(j, j)]).fold(0.0, f64::max);
        for (j, d) in scaling.iter_mut().enumerate() {
            // A column the data never move keeps a tiny scaling, so the system stays
            // positive definite and its step stays 0 (its gradient is 0).
            *d = d.max(a[(j, j)]).max(1e-300).max(top * 1e-15);
        }
        let norm_r = (2.0 * cost).sqrt();
        let cosine = (0..p)
            .map(|j| if a[(j, j)] > 0.0 { g[j].abs() / (a[(j, j)].sqrt() * norm_r.max(1e-300)) } else { 0.0 })
            .fold(0.0, f64::max);
        if cosine <= 1e-12 {
            return Ok(Minimum {
                x,
                cost,
                residual: r,
                jacobian: jac,
                iterations: iteration - 1,
                evaluations,
                stop: Stop::Gradient,
            });
        }
        // The most any step can gain on the quadratic model, 1/2 g^T (J^T J)^-1 g: below the
        // cost's noise, the minimum is found.
        let noise = 2.0 * cost / dof;
        let remaining = 2.0 * gauss_newton_gain(&a, &g, &scaling);
        if remaining <= settings.tolerance * noise {
            return Ok(Minimum {
                x,
                cost,
                residual: r,
                jacobian: jac,
                iterations: iteration - 1,
                evaluations,
                stop: Stop::Cost,
            });
        }
        loop {
            let mut m = a.clone();
            for (j, d) in scaling.iter().enumerate() {
                m[(j, j)] += lambda * d;
            }
            let step = Cholesky::new(m).map(|c| {
                let delta = -c.solve(&g);
                let longest = delta.amax();
                if longest > settings.max_step {
                    delta * (settings.max_step / longest)
                } else {
                    delta
                }
            });
            let accepted = match step {
                None => None,
                Some(delta) => {
                    let predicted = -(g.dot(&delta)) - 0.5 * delta.dot(&(&a * &delta));
                    let x_new: Vec<f64> = x.iter().zip(delta.iter()).map(|(a, b)| a + b).collect();
                    evaluations += 1;
                    let ok = problem.residual(&x_new, &mut trial) && trial.iter().all(|v| v.is_finite());
                    let new_cost = if ok { half_square(&trial) } else { f64::INFINITY };
                    let gain = if predicted > 0.0 { (cost - new_cost) / predicted } else { -1.0 };
                    (gain > MIN_GAIN).then_some((delta, x_new, new_cost, gain))
                }
            };
            match accepted {
                Some((delta, x_new, new_cost, gain)) => {
                    last_change = (cost - new_cost) / cost.max(1e-300);
                    // (Only where the residual variance is estimated at all, as below.)
                    stalled = if n > 2 * p && 2.0 * (cost - new_cost) < noise { stalled + 1 } else { 0 };
                    x = x_new;
                    std::mem::swap(&mut r, &mut trial);
                    cost = new_cost;
                    lambda *= (1.0 - (2.0 * gain - 1.0).powi(3)).max(1.0 / 3.0);
                    nu = 2.0;
                    jac = jacobian(problem, &x, &r, settings, iteration)?;
                    evaluations += p;
                    progress(&Iteration { iteration, cost, lambda, evaluations });
                    // Steps that go on being accepted while each gains less than one
                    // standard error's worth: the cost no longer changes on its noise's
                    // scale, though the quadratic model, along a direction the difference
                    // Jacobian hardly resolves, still promises more.
                    // A small step says nothing while the damping is what keeps it small
                    // (a border of the region where the residual exists): it must be
                    // close to the Gauss-Newton step.
                    let small =
                        lambda <= MAX_CONVERGED_LAMBDA && delta.iter().all(|d| d.abs() <= settings.step_tolerance);
                    let stop = if stalled >= STALLED_STEPS {
                        Some(Stop::Cost)
                    } else if small {
                        Some(Stop::Step)
                    } else {
                        None
                    };
                    if let Some(stop) = stop {
                        return Ok(Minimum {
                            x,
                            cost,
                            residual: r,
                            jacobian: jac,
                            iterations: iteration,
                            evaluations,
                            stop,
                        });
                    }
                    break;
                }
                None => {
                    lambda *= nu;
                    nu *= 2.0;
                    if lambda > MAX_LAMBDA {
                        // Every step refused, with the quadratic model promising less than
                        // one standard error in all (|r|^2 by less than p s^2): the minimum as
                        // far as the difference Jacobian resolves it, typically along a
                        // direction the data hardly determine (its standard error says so).
                        // (Only where the residual variance is estimated at all: more
                        // residuals than twice the parameters.)
                        if n > 2 * p && remaining <= p as f64 * noise {
                            return Ok(Minimum {
                                x,
                                cost,
                                residual: r,
                                jacobian: jac,
                                iterations: iteration - 1,
                                evaluations,
                                stop: Stop::Resolution,
                            });
                        }
                        return Err(Failure::NotConverged {
                            iterations: iteration - 1,
                            reason: "no step decreases the cost, though its gradient does not vanish",
                            last_change,
                        });
                    }
                }
            }
        }
    }
    Err(Failure::NotConverged {
        iterations: settings.max_iterations,
        reason: "the iteration limit was reached",
        last_change,
    })
}

/// `1/2 g^T A^-1 g`, the decrease of the cost at the minimum of its quadratic model (a
/// vanishing damping keeps a singular `A` invertible).
fn gauss_newton_gain(a: &DMatrix<f64>, g: &DVector<f64>, scaling: &[f64]) -> f64 {
    let mut m = a.clone();
    for (j, d) in scaling.iter().enumerate() {
        m[(j, j)] += 1e-12 * d;
    }
    Cholesky::new(m).map_or(f64::INFINITY, |c| 0.5 * g.dot(&c.solve(g)))
}

fn half_square(r: &[f64]) -> f64 {
    0.5 * r.iter().map(|v| v * v).sum::<f64>()
}

/// The forward-difference Jacobian at `x` (residual `r`), a column per coordinate, the
/// columns spread over `settings.threads` threads. A coordinate whose forward point cannot
/// be evaluated takes the backward difference.
fn jacobian(
    problem: &dyn Residuals,
    x: &[f64],
    r: &[f64],
    settings: &Settings,
    iterations: usize,
) -> Result<DMatrix<f64>, Failure> {
    let (n, p) = (r.len(), x.len());
    let h = settings.difference_step;
    let next = AtomicUsize::new(0);
    let columns: Mutex<Vec<Option<Vec<f64>>>> = Mutex::new(vec![None; p]);
    let column = |j: usize| -> Option<Vec<f64>> {
        let mut out = vec![0.0; n];
        for sign in [1.0, -1.0] {
            let mut xj = x.to_vec();
            if let Some(v) = xj.get_mut(j) {
                *v += sign * h;
            }
            if problem.residual(&xj, &mut out) && out.iter().all(|v| v.is_finite()) {
                for (o, r0) in out.iter_mut().zip(r) {
                    *o = sign * (*o - r0) / h;
                }
                return Some(out);
            }
        }
        None
    };
    std::thread::scope(|scope| {
        for _ in 0..settings.threads.max(1).min(p.max(1)) {
            scope.spawn(|| loop {
                let j = next.fetch_add(1, Ordering::Relaxed);
                if j >= p {
                    break;
                }
                let c = column(j);
                if let Ok(mut all) = columns.lock() {
                    if let Some(slot) = all.get_mut(j) {
                        *slot = c;
                    }
                }
            });
        }
    });
    let columns = columns.into_inner().unwrap_or_default();
    let mut jac = DMatrix::zeros(n, p);
    for (j, c) in columns.into_iter().enumerate() {
        let c = c.ok_or(Failure::Jacobian { index: j, iterations })?;
        jac.column_mut(j).copy_from_slice(&c);
    }
    Ok(jac)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A problem given by a closure.
    struct Closure<F>(usize, F);

    impl<F: Fn(&[f64], &mut [f64]) -> bool + Sync> Residuals for Closure<F> {
        fn rows(&self) -> usize {
            self.0
        }
        fn residual(&self, x: &[f64], out: &mut [f64]) -> bool {
            (self.1)(x, out)
        }
    }

    fn run(problem: &dyn Residuals, x0: &[f64], settings: Settings) -> Result<Minimum, Failure> {
        minimise(problem, x0, &settings, &mut |_| {})
    }

    #[test]
    fn rosenbrock_from_the_classic_start() {
        // r = (10 (x2 - x1^2), 1 - x1): the minimum 0 at (1, 1), along a curved valley.
        let p = Closure(2, |x: &[f64], r: &mut [f64]| {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        });
        let m = run(&p, &[-1.2, 1.0], Settings { max_iterations: 200, ..Settings::default() }).unwrap();
        assert!((m.x[0] - 1.0).abs() < 1e-5 && (m.x[1] - 1.0).abs() < 1e-5, "{:?}", m.x);
        assert!(m.cost < 1e-10);
    }

    #[test]
    fn a_long_step_is_shortened_to_the_largest_step() {
        // r = (x1 - 2.5, 1e-3 (x2 - 0.3)): linear, so the Gauss-Newton step reaches the
        // minimum at once; shortened to 0.5 it takes at least five, and no point is tried
        // further than 0.5 (plus the difference step) from a point tried before it.
        let seen = Mutex::new(Vec::new());
        let p = Closure(2, |x: &[f64], r: &mut [f64]| {
            if let Ok(mut s) = seen.lock() {
                s.push(x.to_vec());
            }
            r[0] = x[0] - 2.5;
            r[1] = 1e-3 * (x[1] - 0.3);
            true
        });
        let m = run(&p, &[0.0, 0.0], Settings::default()).unwrap();
        assert!((m.x[0] - 2.5).abs() < 1e-6 && (m.x[1] - 0.3).abs() < 1e-4, "{:?}", m.x);
        assert!(m.iterations >= 5, "{}", m.iterations);
        let points = seen.lock().unwrap().clone();
        for (k, x) in points.iter().enumerate().skip(1) {
            let near = points[..k].iter().any(|y| x.iter().zip(y).all(|(a, b)| (a - b).abs() <= 0.5 + 1e-5));
            assert!(near, "point {k} {x:?} is a step of more than 0.5 from every earlier one");
        }
        // Without the bound the first step reaches the minimum (the others confirm it).
        let free = run(&p, &[0.0, 0.0], Settings { max_step: f64::INFINITY, ..Settings::default() }).unwrap();
        assert!(free.iterations < m.iterations && (free.x[0] - 2.5).abs() < 1e-6, "{free:?}");
    }

    #[test]
    fn an_exponential_fit_recovers_its_parameters_on_any_thread_count() {
        // y = a exp(-b t) + noise-free: recovered to the difference step's accuracy.
        let t: Vec<f64> = (0..200).map(|i| f64::from(i) * 0.05).collect();
        let data: Vec<f64> = t.iter().map(|t| 3.0 * (-0.7 * t).exp()).collect();
        let p = Closure(t.len(), |x: &[f64], r: &mut [f64]| {
            for ((ri, ti), di) in r.iter_mut().zip(&t).zip(&data) {
                *ri = x[0] * (-x[1] * ti).exp() - di;
            }
            true
        });
        let one = run(&p, &[1.0, 0.1], Settings::default()).unwrap();
        assert!((one.x[0] - 3.0).abs() < 1e-6 && (one.x[1] - 0.7).abs() < 1e-6, "{:?}", one.x);
        let four = run(&p, &[1.0, 0.1], Settings { threads: 4, ..Settings::default() }).unwrap();
        assert_eq!(one, four);
    }

    #[test]
    fn a_column_the_residual_ignores_stays_where_it_started() {
        // r = A x - b with a second coordinate that does not appear.
        let p = Closure(3, |x: &[f64], r: &mut [f64]| {
            r[0] = x[0] - 1.0;
            r[1] = 2.0 * x[0] - 2.0;
            r[2] = x[0] + 0.5;
            true
        });
        let m = run(&p, &[0.0, 0.25], Settings::default()).unwrap();
        assert_eq!(m.x[1], 0.25);
        // Least squares of (1, 2, 1) x = (1, 2, -0.5): x = 4.5 / 6, to within what the stop
        // test leaves (a gain below the residual's own noise: here 1.125 / (3 - 2)).
        assert!((m.x[0] - 0.75).abs() < 2e-3, "{:?}", m.x);
        assert!(m.jacobian.column(1).iter().all(|&v| v == 0.0));
    }

    #[test]
    fn points_that_cannot_be_evaluated_are_refused() {
        // The minimum of (x - 2)^2 with the region x > 1.5 undefined: the iteration ends at
        // its border from below, never evaluating beyond it successfully.
        let p = Closure(1, |x: &[f64], r: &mut [f64]| {
            r[0] = x[0] - 2.0;
            x[0] <= 1.5
        });
        let e = run(&p, &[0.0], Settings::default()).unwrap_err();
        assert!(matches!(e, Failure::NotConverged { .. }), "{e}");
        let bad_start = Closure(1, |_: &[f64], _: &mut [f64]| false);
        assert_eq!(run(&bad_start, &[0.0], Settings::default()).unwrap_err(), Failure::Start);
    }

    #[test]
    fn too_few_iterations_is_a_failure() {
        let p = Closure(2, |x: &[f64], r: &mut [f64]| {
            r[0] = 10.0 * (x[1] - x[0] * x[0]);
            r[1] = 1.0 - x[0];
            true
        });
        let e = run(&p, &[-1.2, 1.0], Settings { max_iterations: 3, ..Settings::default() }).unwrap_err();
        assert!(matches!(e, Failure::NotConverged { iterations: 3, .. }), "{e}");
    }
}
