//! The position sensor (1 ms sampling with noise, quantisation and engine vibration) and
//! the validation pressure sensor of chamber A.

use crate::error::{in_range, ParamError};
use crate::rng::Rng;

/// Sinusoidal engine vibration seen by the position sensor.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Vibration {
    /// Amplitude, m.
    pub amplitude: f64,
    /// Frequency, Hz.
    pub frequency: f64,
}

/// Sensor imperfections; each one is switched off with `None`.
#[derive(Debug, Clone, Copy, PartialEq)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
#[cfg_attr(feature = "serde", serde(default))]
pub struct SensorConfig {
    /// Standard deviation of white Gaussian position noise, m (docs/design.md §7.3: 0.02 mm).
    pub noise_std: Option<f64>,
    /// Quantisation step of the position reading, m (docs/design.md §7.3: 0.01 mm).
    pub quantum: Option<f64>,
    /// Engine vibration (docs/design.md §7.3: 0.02 mm at 30 Hz; the phase is drawn from the seed).
    pub vibration: Option<Vibration>,
    /// Standard deviation of the chamber-A pressure measurement noise, Pa (2 kPa). This
    /// pressure is recorded for validation only; the observer never sees it.
    pub pressure_noise_std: Option<f64>,
}

impl SensorConfig {
    /// The production sensor of docs/design.md §7.3: every imperfection on.
    pub fn realistic() -> Self {
        Self {
            noise_std: Some(0.02e-3),
            quantum: Some(0.01e-3),
            vibration: Some(Vibration { amplitude: 0.02e-3, frequency: 30.0 }),
            pressure_noise_std: Some(2e3),
        }
    }

    /// A perfect sensor: the true position and pressure.
    pub fn ideal() -> Self {
        Self { noise_std: None, quantum: None, vibration: None, pressure_noise_std: None }
    }
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self::realistic()
    }
}

/// A seeded sensor.
#[derive(Debug, Clone)]
pub struct Sensor {
    cfg: SensorConfig,
    position_rng: Rng,
    pressure_rng: Rng,
    phase: f64,
}

impl Sensor {
    /// A sensor with imperfections `cfg`, drawing its noise from `seed`.
    ///
    /// # Errors
    /// Negative or non-finite noise levels, a non-positive quantum, or a vibration outside
    /// 0-1 mm and 0-10 kHz.
    pub fn new(cfg: SensorConfig, seed: u64) -> Result<Self, ParamError> {
        if let Some(s) = cfg.noise_std {
            in_range("sensor.noise_std", s, 0.0, 1e-2)?;
        }
        if let Some(q) = cfg.quantum {
            in_range("sensor.quantum", q, 1e-9, 1e-3)?;
        }
        if let Some(v) = cfg.vibration {
            in_range("sensor.vibration.amplitude", v.amplitude, 0.0, 1e-3)?;
            in_range("sensor.vibration.frequency", v.frequency, 0.0, 1e4)?;
        }
        if let Some(s) = cfg.pressure_noise_std {
            in_range("sensor.pressure_noise_std", s, 0.0, 1e6)?;
        }
        let mut phase_rng = Rng::new(seed, 3);
        Ok(Self {
            cfg,
            position_rng: Rng::new(seed, 1),
            pressure_rng: Rng::new(seed, 2),
            phase: core::f64::consts::TAU * phase_rng.uniform(),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }

    /// Position reading (m) at time `t` (s) for true position `y` (m).
    pub fn position(&mut self, t: f64, y: f64) -> f64 {
        let mut m = y;
        if let Some(v) = self.cfg.vibration {
            m += v.amplitude * libm::sin(core::f64::consts::TAU * v.frequency * t + self.phase);
        }
        if let Some(s) = self.cfg.noise_std {
            m += s * self.position_rng.normal();
        }
        if let Some(q) = self.cfg.quantum {
            m = libm::round(m / q) * q;
        }
        m
    }

    /// Chamber-A pressure reading (Pa) for true pressure `p` (Pa).
    pub fn pressure(&mut self, p: f64) -> f64 {
        match self.cfg.pressure_noise_std {
            Some(s) => p + s * self.pressure_rng.normal(),
            None => p,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ideal_sensor_is_exact() {
        let mut s = Sensor::new(SensorConfig::ideal(), 1).unwrap();
        assert_eq!(s.position(0.3, 1.234e-3), 1.234e-3);
        assert_eq!(s.pressure(2e5), 2e5);
    }

    #[test]
    fn quantisation_and_noise_levels() {
        let cfg = SensorConfig { vibration: None, pressure_noise_std: None, ..SensorConfig::realistic() };
        let mut s = Sensor::new(cfg, 9).unwrap();
        let n = 20_000;
        let mut sum2 = 0.0;
        for i in 0..n {
            let m = s.position(f64::from(i) * 1e-3, 4e-3);
            let steps = m / 1e-5;
            assert!((steps - steps.round()).abs() < 1e-6, "not quantised: {m}");
            sum2 += (m - 4e-3).powi(2);
        }
        // Noise 0.02 mm plus uniform quantisation error q^2/12: rms about 0.0202 mm.
        let rms = (sum2 / f64::from(n)).sqrt();
        assert!((rms - 2.02e-5).abs() < 0.1e-5, "{rms}");
    }

    #[test]
    fn vibration_amplitude() {
        let cfg = SensorConfig { noise_std: None, quantum: None, ..SensorConfig::realistic() };
        let mut s = Sensor::new(cfg, 3).unwrap();
        let peak = (0..1000).map(|i| (s.position(f64::from(i) * 1e-4, 0.0)).abs()).fold(0.0, f64::max);
        assert!((peak - 2e-5).abs() < 1e-7, "{peak}");
    }

    #[test]
    fn rejects_bad_levels() {
        let cfg = SensorConfig { quantum: Some(0.0), ..SensorConfig::realistic() };
        assert!(Sensor::new(cfg, 0).is_err());
        let cfg = SensorConfig { noise_std: Some(f64::NAN), ..SensorConfig::realistic() };
        assert!(Sensor::new(cfg, 0).is_err());
    }
}
