//! The settings a C integrator sets, and how they map onto `clutch_observer::Config`.
//!
//! The C struct carries the gains, the sample period, the initial estimates, the order
//! and the sub-steps. Everything else (the physical parameters, friction, gating,
//! projection, the bad-input policy, the further adapted parameters, ...) comes from the
//! base the struct names, `Config::default()` or `Config::paper()`, so that settings added
//! to clutch-observer later reach C programs through their base without a change here.

use clutch_model::Real;
use clutch_observer::{Config, Discretisation, Gains, Order, ValidConfig};

use crate::code::{self, clutch_code_t};
use crate::ptr::{self, Plain};

/// `base`: the project's default observer, `Config::default()`.
pub const CLUTCH_BASE_DEFAULT: u32 = 0;
/// `base`: the paper's observer exactly, `Config::paper()`.
pub const CLUTCH_BASE_PAPER: u32 = 1;
/// `order`: the full-order observer (18)-(20), with the position estimate `y_hat`.
pub const CLUTCH_ORDER_FULL: u32 = 0;
/// `order`: the reduced-order baseline (no `y_hat` state).
pub const CLUTCH_ORDER_REDUCED: u32 = 1;

/// The observer's configuration as C sets it (float type `T`: `float` or `double`).
/// Fill it with `clutch_config_default` or `clutch_config_paper`, change what you need,
/// check it with `clutch_config_check`. The ranges below are what the check accepts.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct clutch_config<T> {
    /// Where every setting not in this struct comes from: `CLUTCH_BASE_DEFAULT` or
    /// `CLUTCH_BASE_PAPER`.
    pub base: u32,
    /// `CLUTCH_ORDER_FULL` or `CLUTCH_ORDER_REDUCED`.
    pub order: u32,
    /// Euler sub-steps per sample, 1 to 1000 (5 in `clutch_config_default`, 10 in
    /// `clutch_config_paper`).
    pub substeps: u32,
    /// Sampling period `Ts`, s: 1e-6 to 1 (default 1e-3).
    pub sample_period: T,
    /// Initial load parameters `theta_hat(0)`, dimensionless: inside the base's
    /// projection box (default 10, 10).
    pub theta0: [T; 2],
    /// Initial damping `D_hat(0)`, N s/m: inside the base's projection box (default 50).
    pub d0: T,
    /// `l_y`, position injection (18a), 1/s: 0 to 1e6, and `l_y Ts / substeps < 2` (full
    /// order). Default 10.
    pub l_y: T,
    /// `l_v`, velocity injection (18b), N s/m: 0 to 1e8, and `l_v Ts / (substeps M) < 2`
    /// with the piston mass `M` of the base. Default 2000.
    pub l_v: T,
    /// `l_m`, chamber-A mass injection (18d), kg m^2: 0 to 1. 1e-6 in `clutch_config_default`,
    /// 1e-5 (Table IV) in `clutch_config_paper`.
    pub l_m: T,
    /// `Gamma`, load adaptation gain (19), 1/(N m), row by row: symmetric positive
    /// definite, entries of magnitude up to 1e6. Default 0.1 I.
    pub gamma: [[T; 2]; 2],
    /// `gamma_D`, damping adaptation gain (20), N s^2/m^3: above 0, up to 1e12. Default
    /// 4e5.
    pub gamma_d: T,
}

// SAFETY: integers and floats (`Base` is `f32` or `f64`).
unsafe impl<T: Base> Plain for clutch_config<T> {}

/// The `float` configuration (`clutch_observer_*`).
pub type clutch_config_t = clutch_config<f32>;
/// The `double` configuration (`clutch_observer_*_f64`).
pub type clutch_config_f64_t = clutch_config<f64>;

/// The float types of the C interface, `f32` and `f64`, with their default configuration.
pub trait Base: Real {
    /// `Config::default()` in this type.
    fn default_config() -> Config<Self>;
}

impl Base for f32 {
    fn default_config() -> Config<f32> {
        Config::default()
    }
}

impl Base for f64 {
    fn default_config() -> Config<f64> {
        Config::default()
    }
}

impl<T: Base> clutch_config<T> {
    /// The C settings of `config`, named as coming from `base`.
    fn of(base: u32, config: &Config<T>) -> Self {
        let g = &config.gains;
        Self {
            base,
            order: match config.order {
                Order::Full => CLUTCH_ORDER_FULL,
                Order::Reduced => CLUTCH_ORDER_REDUCED,
            },
            substeps: u32::from(config.discretisation.substeps()),
            sample_period: config.sample_period,
            theta0: config.theta0,
            d0: config.d0,
            l_y: g.l_y,
            l_v: g.l_v,
            l_m: g.l_m,
            gamma: g.gamma,
            gamma_d: g.gamma_d,
        }
    }

    /// The Rust configuration: the base with these settings in it (not yet validated).
    ///
    /// # Errors
    /// `CLUTCH_ERR_UNKNOWN_CHOICE` for an unknown base or order, `CLUTCH_ERR_OUT_OF_RANGE`
    /// for more sub-steps than a `u16` holds.
    pub(crate) fn to_config(self) -> Result<Config<T>, clutch_code_t> {
        let base = match self.base {
            CLUTCH_BASE_DEFAULT => T::default_config(),
            CLUTCH_BASE_PAPER => Config::paper(),
            _ => return Err(clutch_code_t::CLUTCH_ERR_UNKNOWN_CHOICE),
        };
        let order = match self.order {
            CLUTCH_ORDER_FULL => Order::Full,
            CLUTCH_ORDER_REDUCED => Order::Reduced,
            _ => return Err(clutch_code_t::CLUTCH_ERR_UNKNOWN_CHOICE),
        };
        let substeps = u16::try_from(self.substeps).map_err(|_| clutch_code_t::CLUTCH_ERR_OUT_OF_RANGE)?;
        // The base's scheme with the C integrator's sub-steps.
        let discretisation = match base.discretisation {
            Discretisation::Interval { .. } => Discretisation::Interval { substeps },
            Discretisation::PaperImpulse { .. } => Discretisation::PaperImpulse { substeps },
        };
        // Every field is set today; a gain added to clutch-observer later comes from the base.
        #[allow(clippy::needless_update)]
        let gains = Gains {
            l_y: self.l_y,
            l_v: self.l_v,
            l_m: self.l_m,
            gamma: self.gamma,
            gamma_d: self.gamma_d,
            ..base.gains
        };
        Ok(Config {
            order,
            discretisation,
            gains,
            sample_period: self.sample_period,
            theta0: self.theta0,
            d0: self.d0,
            ..base
        })
    }

    /// The validated Rust configuration.
    ///
    /// # Errors
    /// As [`to_config`](Self::to_config), then the code of the first `ConfigError`.
    pub(crate) fn validate(&self) -> Result<ValidConfig<T>, clutch_code_t> {
        self.to_config()?.validate().map_err(|e| code::config_error(&e))
    }

    /// A number that differs, but for chance, between two configurations that differ in
    /// any setting (FNV-1a over the bit patterns of the fields): a saved state is
    /// restored only into an observer whose configuration has the same tag.
    pub(crate) fn tag(&self) -> u32 {
        let mut h = crate::fnv::Fnv::new();
        for x in [self.base, self.order, self.substeps] {
            h.u64(u64::from(x));
        }
        let [[g11, g12], [g21, g22]] = self.gamma;
        let [t1, t2] = self.theta0;
        for x in [self.sample_period, t1, t2, self.d0, self.l_y, self.l_v, self.l_m, g11, g12, g21, g22, self.gamma_d] {
            h.u64(x.to_f64().to_bits());
        }
        h.finish()
    }
}

fn fill<T: Base>(out: *mut clutch_config<T>, base: u32, config: Config<T>) -> clutch_code_t {
    match ptr::out(out) {
        Ok(out) => {
            out.write(clutch_config::of(base, &config));
            clutch_code_t::CLUTCH_OK
        }
        Err(e) => e,
    }
}

fn check<T: Base>(config: *const clutch_config<T>) -> clutch_code_t {
    match ptr::input(config).and_then(|c| c.validate()) {
        Ok(_) => clutch_code_t::CLUTCH_OK,
        Err(e) => e,
    }
}

/// Fill `config` with the project's default observer, `Config::default()`
/// (`base = CLUTCH_BASE_DEFAULT`, full order, 10 sub-steps of a 1 ms sample, Table IV
/// gains, `theta0 = (10, 10)`, `d0 = 50` N s/m).
///
/// Returns `CLUTCH_OK`; `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` for a bad `config`.
///
/// # Safety
/// `config` is NULL or points to writable memory of `sizeof(clutch_config_t)` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_default(config: *mut clutch_config_t) -> clutch_code_t {
    fill(config, CLUTCH_BASE_DEFAULT, Config::default())
}

/// Fill `config` with the paper's observer exactly, `Config::paper()`
/// (`base = CLUTCH_BASE_PAPER`; the same C settings as the default, the base differs:
/// no robust friction, no leakage, a Gamma schedule, ...).
///
/// Returns `CLUTCH_OK`; `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` for a bad `config`.
///
/// # Safety
/// `config` is NULL or points to writable memory of `sizeof(clutch_config_t)` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_paper(config: *mut clutch_config_t) -> clutch_code_t {
    fill(config, CLUTCH_BASE_PAPER, Config::paper())
}

/// Check `config` as `clutch_observer_init` does (everything but the first sample).
///
/// Returns `CLUTCH_OK`, or the first problem: `CLUTCH_ERR_UNKNOWN_CHOICE` (`base`,
/// `order`), `CLUTCH_ERR_OUT_OF_RANGE` (`substeps`, `sample_period`, ...),
/// `CLUTCH_ERR_GAIN`, `CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE`,
/// `CLUTCH_ERR_EULER_UNSTABLE`, `CLUTCH_ERR_INITIAL_OUTSIDE_BOX`, `CLUTCH_ERR_PARAMS`,
/// `CLUTCH_ERR_CONFIG`; `CLUTCH_ERR_NULL` or `CLUTCH_ERR_MISALIGNED` for a bad `config`.
///
/// # Safety
/// `config` is NULL or points to a readable `clutch_config_t`.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_check(config: *const clutch_config_t) -> clutch_code_t {
    check(config)
}

/// `clutch_config_default` in `double`.
///
/// # Safety
/// `config` is NULL or points to writable memory of `sizeof(clutch_config_f64_t)` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_default_f64(config: *mut clutch_config_f64_t) -> clutch_code_t {
    fill(config, CLUTCH_BASE_DEFAULT, Config::default())
}

/// `clutch_config_paper` in `double`.
///
/// # Safety
/// `config` is NULL or points to writable memory of `sizeof(clutch_config_f64_t)` bytes.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_paper_f64(config: *mut clutch_config_f64_t) -> clutch_code_t {
    fill(config, CLUTCH_BASE_PAPER, Config::paper())
}

/// `clutch_config_check` in `double`.
///
/// # Safety
/// `config` is NULL or points to a readable `clutch_config_f64_t`.
#[no_mangle]
pub unsafe extern "C" fn clutch_config_check_f64(config: *const clutch_config_f64_t) -> clutch_code_t {
    check(config)
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_code_t::*;

    fn default() -> clutch_config_t {
        let mut c = core::mem::MaybeUninit::uninit();
        // SAFETY: a pointer to a local of the right type.
        assert_eq!(unsafe { clutch_config_default(c.as_mut_ptr()) }, CLUTCH_OK);
        // SAFETY: written above.
        unsafe { c.assume_init() }
    }

    #[test]
    fn the_bases_map_back_onto_their_rust_configurations() {
        let c = default();
        assert_eq!(c.to_config().unwrap(), Config::<f32>::default());
        let mut p = c;
        // SAFETY: a pointer to a local.
        assert_eq!(unsafe { clutch_config_paper(&mut p) }, CLUTCH_OK);
        assert_eq!(p.base, CLUTCH_BASE_PAPER);
        assert_eq!(p.to_config().unwrap(), Config::<f32>::paper());
        let mut d = clutch_config_f64_t::of(7, &Config::paper());
        // SAFETY: a pointer to a local.
        assert_eq!(unsafe { clutch_config_default_f64(&mut d) }, CLUTCH_OK);
        assert_eq!(d.to_config().unwrap(), Config::<f64>::default());
        // SAFETY: a pointer to a local.
        assert_eq!(unsafe { clutch_config_paper_f64(&mut d) }, CLUTCH_OK);
        assert_eq!(d.to_config().unwrap(), Config::<f64>::paper());
    }

    #[test]
    fn every_c_setting_reaches_the_rust_configuration() {
        let c = clutch_config_t {
            order: CLUTCH_ORDER_REDUCED,
            substeps: 20,
            sample_period: 2e-3,
            theta0: [5.0, 6.0],
            d0: 70.0,
            l_y: 11.0,
            l_v: 2100.0,
            l_m: 2e-5,
            gamma: [[0.2, 0.01], [0.01, 0.3]],
            gamma_d: 3e5,
            ..default()
        };
        let r = c.to_config().unwrap();
        let g = r.gains;
        assert_eq!(r.order, Order::Reduced);
        assert_eq!(r.discretisation, Discretisation::Interval { substeps: 20 });
        assert_eq!((r.sample_period, r.theta0, r.d0), (2e-3, [5.0, 6.0], 70.0));
        assert_eq!((g.l_y, g.l_v, g.l_m, g.gamma, g.gamma_d), (11.0, 2100.0, 2e-5, c.gamma, 3e5));
        // Everything else is the base's.
        let d = Config::<f32>::default();
        assert_eq!(
            Config { order: d.order, discretisation: d.discretisation, gains: d.gains, ..r },
            Config { sample_period: 2e-3, theta0: [5.0, 6.0], d0: 70.0, ..d }
        );
        // SAFETY: a pointer to a local.
        assert_eq!(unsafe { clutch_config_check(&c) }, CLUTCH_OK);
        // Each setting changes the tag.
        let tags = [
            c,
            clutch_config_t { base: CLUTCH_BASE_PAPER, ..c },
            clutch_config_t { order: CLUTCH_ORDER_FULL, ..c },
            clutch_config_t { substeps: 21, ..c },
            clutch_config_t { sample_period: 1e-3, ..c },
            clutch_config_t { theta0: [5.0, 7.0], ..c },
            clutch_config_t { d0: 71.0, ..c },
            clutch_config_t { l_y: 12.0, ..c },
            clutch_config_t { l_v: 2200.0, ..c },
            clutch_config_t { l_m: 3e-5, ..c },
            clutch_config_t { gamma: [[0.2, 0.01], [0.01, 0.4]], ..c },
            clutch_config_t { gamma_d: 4e5, ..c },
        ]
        .map(|c| c.tag());
        let mut unique = tags.to_vec();
        unique.sort_unstable();
        unique.dedup();
        assert_eq!(unique.len(), tags.len());
    }

    #[test]
    fn each_class_of_bad_configuration_has_its_code() {
        let c = default();
        let cases = [
            (clutch_config_t { base: 2, ..c }, CLUTCH_ERR_UNKNOWN_CHOICE),
            (clutch_config_t { order: 7, ..c }, CLUTCH_ERR_UNKNOWN_CHOICE),
            (clutch_config_t { substeps: 0, ..c }, CLUTCH_ERR_OUT_OF_RANGE),
            (clutch_config_t { substeps: 1001, ..c }, CLUTCH_ERR_OUT_OF_RANGE),
            (clutch_config_t { substeps: 65_546, ..c }, CLUTCH_ERR_OUT_OF_RANGE),
            (clutch_config_t { sample_period: 0.0, ..c }, CLUTCH_ERR_OUT_OF_RANGE),
            (clutch_config_t { sample_period: f32::NAN, ..c }, CLUTCH_ERR_OUT_OF_RANGE),
            (clutch_config_t { l_y: -1.0, ..c }, CLUTCH_ERR_GAIN),
            (clutch_config_t { gamma_d: f32::INFINITY, ..c }, CLUTCH_ERR_GAIN),
            (clutch_config_t { gamma: [[0.1, 0.2], [0.0, 0.1]], ..c }, CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE),
            (clutch_config_t { gamma: [[-0.1, 0.0], [0.0, 0.1]], ..c }, CLUTCH_ERR_GAMMA_NOT_POSITIVE_DEFINITE),
            (clutch_config_t { l_y: 1e5, ..c }, CLUTCH_ERR_EULER_UNSTABLE),
            (clutch_config_t { theta0: [1e9, 10.0], ..c }, CLUTCH_ERR_INITIAL_OUTSIDE_BOX),
        ];
        for (bad, want) in cases {
            // SAFETY: a pointer to a local.
            assert_eq!(unsafe { clutch_config_check(&bad) }, want, "{bad:?}");
            assert_eq!(bad.validate().err(), Some(want));
        }
        // SAFETY: NULL is allowed.
        assert_eq!(unsafe { clutch_config_check(core::ptr::null()) }, CLUTCH_ERR_NULL);
        // SAFETY: NULL is allowed.
        assert_eq!(unsafe { clutch_config_default(core::ptr::null_mut()) }, CLUTCH_ERR_NULL);
    }
}
