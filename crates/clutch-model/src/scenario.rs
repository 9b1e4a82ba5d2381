//! Scenario definitions: what is simulated, for how long, with which seeds.

use crate::controller::ControllerGains;
use crate::error::{in_range, positive, ParamError};
use crate::integrator::Integrator;
use crate::params::Params;
use crate::reference::ReferenceConfig;
use crate::sensor::SensorConfig;
use crate::truth::{PlantKind, TrueLoad, ValveTiming};

/// Everything a simulated run depends on. Two runs of equal scenarios are bit-identical.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// What the controller (and an observer) believes: the nominal parameters.
    pub nominal: Params<f64>,
    /// The truth's parameters; they may differ from `nominal` (model mismatch).
    pub truth: Params<f64>,
    /// Valve behaviour of the truth.
    pub plant: PlantKind,
    /// True load curve.
    pub load: TrueLoad,
    /// PWM and valve timing.
    pub timing: ValveTiming,
    /// Reference sequence.
    pub reference: ReferenceConfig,
    /// Tracking controller gains.
    pub controller: ControllerGains,
    /// Sensor imperfections.
    pub sensor: SensorConfig,
    /// Simulated time, s.
    pub duration: f64,
    /// Position sampling period `Ts`, s (1 ms).
    pub sample_period: f64,
    /// Truth integration steps per sample.
    pub truth_substeps: u32,
    /// Truth integrator.
    pub integrator: Integrator,
    /// Seed of every random draw (sensor noise, vibration phase, reference jitter).
    pub seed: u64,
}

/// Truth integration steps per 1 ms sample by default: 20 (50 us). Halving the step
/// changes p_A by far less than 0.1 kPa over the 150 s scenario (tests/model.rs).
pub const DEFAULT_TRUTH_SUBSTEPS: u32 = 20;

impl Scenario {
    /// The `clean` scenario: mean-value plant, ideal sensor, nominal parameters are the
    /// truth; 150 s. For consistency, convergence and Lyapunov checks.
    pub fn clean() -> Self {
        let p = Params::default();
        Self {
            nominal: p,
            truth: p,
            plant: PlantKind::MeanValue,
            load: TrueLoad::Basis,
            timing: ValveTiming::default(),
            reference: ReferenceConfig::default(),
            controller: ControllerGains::default(),
            sensor: SensorConfig::ideal(),
            duration: 150.0,
            sample_period: 1e-3,
            truth_substeps: DEFAULT_TRUTH_SUBSTEPS,
            integrator: Integrator::Rk4,
            seed: 1,
        }
    }

    /// The `realistic` scenario, the stand-in for the test truck: PWM plant; sensor noise,
    /// quantisation and vibration on; true valve conductances 5 % above (supply) and 5 %
    /// below (exhaust) nominal, Coulomb friction 10 % higher and `K_z` 10 % lower. The load
    /// stays the basis with `theta = (4, 5)`.
    pub fn realistic() -> Self {
        let nominal = Params::default();
        let truth = Params {
            c_supp: nominal.c_supp * 1.05,
            c_ex: nominal.c_ex * 0.95,
            f: nominal.f * 1.10,
            k_z: nominal.k_z * 0.90,
            ..nominal
        };
        Self { truth, plant: PlantKind::Pwm, sensor: SensorConfig::realistic(), ..Self::clean() }
    }

    /// Scenario by name: `clean` or `realistic`.
    pub fn by_name(name: &str) -> Option<Self> {
        match name {
            "clean" => Some(Self::clean()),
            "realistic" => Some(Self::realistic()),
            _ => None,
        }
    }

    /// Number of samples after the initial one: `duration / sample_period`, rounded.
    pub fn sample_count(&self) -> u64 {
        // Validated finite and positive before use; a saturating cast otherwise.
        libm::round(self.duration / self.sample_period) as u64
    }

    pub(crate) fn check(&self) -> Result<(), ParamError> {
        in_range("duration", self.duration, 0.0, 1e7)?;
        in_range("sample_period", self.sample_period, 1e-5, 0.1)?;
        positive("truth_substeps", f64::from(self.truth_substeps))?;
        let per = self.timing.pwm_period / self.sample_period;
        if (per - libm::round(per)).abs() > 1e-9 || per < 0.5 {
            return Err(ParamError::OutOfRange {
                field: "timing.pwm_period / sample_period (must be a whole number)",
                value: per,
                min: 1.0,
                max: f64::INFINITY,
            });
        }
        Ok(())
    }
}
