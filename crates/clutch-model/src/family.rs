//! A family of trucks and a wearing clutch: truths that differ from the nominal model from
//! seed to seed ([`TruthSpread`]) and over the run ([`Drift`]).
//!
//! A production observer meets clutches that differ from the datasheet and from each
//! other, and that wear. A scenario with a spread draws its own truth for every seed: each
//! parameter of the spread is the scenario's `truth` times a factor drawn from the
//! parameter's range, as unit-to-unit spread and wear give them. The observer and the
//! controller keep the nominal model; only the simulated plant changes.
//!
//! The draws come from a stream of the seed of their own, always in the same order and all
//! seven of them, whichever ranges are collapsed: switching one group off (a range of
//! `(1, 1)`) leaves the factors of the others as they were, so `truck-mismatch` seed `k` is
//! the truck of `truck` seed `k` with its calibration made exact.

use crate::params::Params;
use crate::rng::Rng;

/// Stream of [`Rng`] the truth draws use (the sensor and the reference have their own).
const DRAW_STREAM: u64 = 0x7E0C_C0DE;

/// Ranges of the factors that multiply the truth's parameters, one draw per seed.
///
/// Each range is `(lo, hi)`; `(1, 1)` keeps that parameter at the scenario's truth. The
/// defaults ([`TruthSpread::trucks`]) are those of the family of trucks of docs/design.md §7.5.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct TruthSpread {
    /// `theta_1` and `theta_2`, each times its own factor uniform in the range. Trucks:
    /// (0.7, 1.3), the clutch load curve of one clutch against another and over its wear.
    pub theta: (f64, f64),
    /// `D` times a factor log-uniform in the range (uniform in its logarithm). Trucks:
    /// (0.5, 2), a damping known to a factor of two either way.
    pub d: (f64, f64),
    /// `F` times a factor uniform in the range. Trucks: (0.9, 1.2): seals that grip more
    /// with age more often than less.
    pub f: (f64, f64),
    /// `K_z` times a factor uniform in the range. Trucks: (0.8, 1.05).
    pub k_z: (f64, f64),
    /// `C_supp` and `C_ex`, each times its own factor uniform in the range. Trucks:
    /// (0.95, 1.05), the calibration of a valve to within 5 %.
    pub conductances: (f64, f64),
}

impl Default for TruthSpread {
    fn default() -> Self {
        Self::trucks()
    }
}

/// The factors one seed draws from a [`TruthSpread`].
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct TruthFactors {
    /// Factors of `theta_1` and `theta_2`.
    pub theta: [f64; 2],
    /// Factor of `D`.
    pub d: f64,
    /// Factor of `F`.
    pub f: f64,
    /// Factor of `K_z`.
    pub k_z: f64,
    /// Factors of `C_supp` and `C_ex`.
    pub conductances: [f64; 2],
}

impl TruthSpread {
    /// The family of trucks of docs/design.md §7.5: `theta_i` x U(0.7, 1.3), `D` x
    /// log-uniform(0.5, 2), `F` x U(0.9, 1.2), `K_z` x U(0.8, 1.05), each valve conductance
    /// x U(0.95, 1.05).
    pub fn trucks() -> Self {
        Self { theta: (0.7, 1.3), d: (0.5, 2.0), f: (0.9, 1.2), k_z: (0.8, 1.05), conductances: (0.95, 1.05) }
    }

    /// No spread: every range `(1, 1)`.
    pub fn none() -> Self {
        Self { theta: (1.0, 1.0), d: (1.0, 1.0), f: (1.0, 1.0), k_z: (1.0, 1.0), conductances: (1.0, 1.0) }
    }

    /// The factors of `seed`: seven uniform draws in a fixed order (`theta_1`, `theta_2`,
    /// `D`, `F`, `K_z`, `C_supp`, `C_ex`), each mapped onto its range.
    pub fn factors(&self, seed: u64) -> TruthFactors {
        let mut rng = Rng::new(seed, DRAW_STREAM);
        let mut uniform = |(lo, hi): (f64, f64)| {
            let u = rng.uniform();
            lo + (hi - lo) * u
        };
        let theta = [uniform(self.theta), uniform(self.theta)];
        // Log-uniform: uniform in the logarithm, then back (a collapsed range gives 1 exactly).
        let (d_lo, d_hi) = self.d;
        let ld = uniform((libm::log(d_lo), libm::log(d_hi)));
        let d = if d_lo == d_hi { d_lo } else { libm::exp(ld) };
        let f = uniform(self.f);
        let k_z = uniform(self.k_z);
        let conductances = [uniform(self.conductances), uniform(self.conductances)];
        TruthFactors { theta, d, f, k_z, conductances }
    }

    /// `truth` with the factors of `seed` applied.
    pub fn apply(&self, truth: &Params<f64>, seed: u64) -> Params<f64> {
        let k = self.factors(seed);
        Params {
            theta: [truth.theta[0] * k.theta[0], truth.theta[1] * k.theta[1]],
            d: truth.d * k.d,
            f: truth.f * k.f,
            k_z: truth.k_z * k.k_z,
            c_supp: truth.c_supp * k.conductances[0],
            c_ex: truth.c_ex * k.conductances[1],
            ..*truth
        }
    }

    /// Check the ranges: each finite with `0 < lo <= hi`, at most a factor of 10 either way.
    ///
    /// # Errors
    /// The first range outside that, named.
    pub fn check(&self) -> Result<(), crate::ParamError> {
        for (field, (lo, hi)) in [
            ("spread.theta", self.theta),
            ("spread.d", self.d),
            ("spread.f", self.f),
            ("spread.k_z", self.k_z),
            ("spread.conductances", self.conductances),
        ] {
            crate::error::in_range(field, lo, 0.1, 10.0)?;
            crate::error::in_range(field, hi, lo, 10.0)?;
        }
        Ok(())
    }
}

/// A clutch that wears while the truck drives: `theta` and `D` move linearly from the
/// truth at the start of the run to `(1 + theta) theta` and `(1 + d) D` at its end.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default, deny_unknown_fields))]
pub struct Drift {
    /// Relative change of both `theta_i` over the run. `wear`: +0.2.
    pub theta: f64,
    /// Relative change of `D` over the run. `wear`: -0.3.
    pub d: f64,
}

impl Default for Drift {
    fn default() -> Self {
        Self::wear()
    }
}

impl Drift {
    /// The `wear` drift of docs/design.md §7.5: `theta` 20 % up and `D` 30 % down.
    pub fn wear() -> Self {
        Self { theta: 0.2, d: -0.3 }
    }

    /// `truth` at time `t` of a run lasting `duration` (both s): the drift's share
    /// `t / duration` applied, clamped to the run.
    pub fn at(&self, truth: &Params<f64>, t: f64, duration: f64) -> Params<f64> {
        let s = if duration > 0.0 { (t / duration).max(0.0).min(1.0) } else { 0.0 };
        let kt = 1.0 + self.theta * s;
        Params { theta: [truth.theta[0] * kt, truth.theta[1] * kt], d: truth.d * (1.0 + self.d * s), ..*truth }
    }

    /// Check the changes: each in `[-0.9, 10]` (a parameter that stays positive).
    ///
    /// # Errors
    /// The first change outside that, named.
    pub fn check(&self) -> Result<(), crate::ParamError> {
        crate::error::in_range("drift.theta", self.theta, -0.9, 10.0)?;
        crate::error::in_range("drift.d", self.d, -0.9, 10.0)?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_fall_in_their_ranges_and_are_seeded() {
        let s = TruthSpread::trucks();
        let p = Params::default();
        for seed in 1..=200 {
            let k = s.factors(seed);
            for x in k.theta {
                assert!((0.7..=1.3).contains(&x), "{x}");
            }
            assert!((0.5..=2.0).contains(&k.d), "{}", k.d);
            assert!((0.9..=1.2).contains(&k.f) && (0.8..=1.05).contains(&k.k_z));
            for x in k.conductances {
                assert!((0.95..=1.05).contains(&x), "{x}");
            }
            let t = s.apply(&p, seed);
            assert_eq!(t.theta[1], p.theta[1] * k.theta[1]);
            assert_eq!((t.d, t.c_ex, t.m), (p.d * k.d, p.c_ex * k.conductances[1], p.m));
        }
        assert_eq!(s.factors(3), s.factors(3));
        assert_ne!(s.factors(3), s.factors(4));
    }

    #[test]
    fn the_damping_is_log_uniform() {
        // Half of the draws below the geometric mean of the range (1 for (0.5, 2)), a quarter
        // below 0.707: 4 standard errors of 2000 draws.
        let s = TruthSpread::trucks();
        let d: Vec<f64> = (0..2000).map(|seed| s.factors(seed).d).collect();
        let below = |x: f64| d.iter().filter(|&&v| v < x).count() as f64 / 2000.0;
        assert!((below(1.0) - 0.5).abs() < 0.045, "{}", below(1.0));
        assert!((below(core::f64::consts::FRAC_1_SQRT_2) - 0.25).abs() < 0.04);
    }

    #[test]
    fn a_collapsed_range_keeps_the_truth_and_leaves_the_other_draws() {
        let all = TruthSpread::trucks();
        let exact = TruthSpread { f: (1.0, 1.0), k_z: (1.0, 1.0), conductances: (1.0, 1.0), ..all };
        let p = Params::default();
        for seed in 1..=16 {
            let (a, b) = (all.apply(&p, seed), exact.apply(&p, seed));
            assert_eq!((a.theta, a.d), (b.theta, b.d));
            assert_eq!((b.f, b.k_z, b.c_supp, b.c_ex), (p.f, p.k_z, p.c_supp, p.c_ex));
        }
        assert_eq!(TruthSpread::none().apply(&p, 5), p);
        assert!(TruthSpread { d: (2.0, 1.0), ..all }.check().is_err());
        assert!(all.check().is_ok());
    }

    #[test]
    fn wear_moves_linearly_over_the_run() {
        let p = Params::default();
        let w = Drift::wear();
        assert_eq!(w.at(&p, 0.0, 3600.0), p);
        let mid = w.at(&p, 1800.0, 3600.0);
        assert!((mid.theta[0] - 4.4).abs() < 1e-12 && (mid.d - 1700.0).abs() < 1e-9);
        let end = w.at(&p, 3600.0, 3600.0);
        assert!((end.theta[1] - 6.0).abs() < 1e-12 && (end.d - 1400.0).abs() < 1e-9);
        // Held at the end after the run.
        assert_eq!(w.at(&p, 4000.0, 3600.0), end);
    }
}
