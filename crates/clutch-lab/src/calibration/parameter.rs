//! The parameters a calibration can estimate ([`Parameter`]), how `--params` names them,
//! and the coordinates the optimiser moves them in.

use clutch_model::Params;

/// One estimable parameter of the plant model (17).
///
/// The optimiser works in dimensionless coordinates `x` (every parameter 0 at the starting
/// value): the logarithm of the ratio to the starting value for the parameters that must
/// stay positive, so a step of 0.01 is 1 % whatever the unit and no step makes them
/// negative; the load weights, which may have either sign, relative to their starting
/// magnitude.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Hash)]
pub enum Parameter {
    /// `C_supp`, supply valve conductance, m^3/(s Pa).
    CSupp,
    /// `C_ex`, exhaust valve conductance, m^3/(s Pa).
    CEx,
    /// `C_r`, chamber-B outlet conductance, m^3/(s Pa).
    CR,
    /// `F`, Coulomb friction, N.
    F,
    /// `K_z`, pre-sliding stiffness, N/m.
    KZ,
    /// `theta_1`, first load weight.
    Theta1,
    /// `theta_2`, second load weight.
    Theta2,
    /// `D`, viscous damping, N s/m.
    D,
    /// `M`, moving mass, kg.
    M,
    /// `V_A,0`, chamber-A volume at `y = 0`, m^3.
    VA0,
    /// `V_B,0`, chamber-B volume at `y = 0`, m^3.
    VB0,
    /// `P_S`, supply pressure, Pa.
    PS,
}

/// The parameters of `--params` by default: what a truck's unit-to-unit spread and wear move
/// (the `truck` family draws exactly these).
pub const DEFAULT_PARAMETERS: [Parameter; 7] =
    [Parameter::CSupp, Parameter::CEx, Parameter::F, Parameter::KZ, Parameter::Theta1, Parameter::Theta2, Parameter::D];

/// Every parameter, in the order of the tables.
pub const ALL_PARAMETERS: [Parameter; 12] = [
    Parameter::CSupp,
    Parameter::CEx,
    Parameter::CR,
    Parameter::F,
    Parameter::KZ,
    Parameter::Theta1,
    Parameter::Theta2,
    Parameter::D,
    Parameter::M,
    Parameter::VA0,
    Parameter::VB0,
    Parameter::PS,
];

/// The names `--params` accepts, for messages: `theta` is both load weights.
pub const PARAMETER_NAMES: &str =
    "c_supp, c_ex, c_r, f, k_z, theta (both weights), theta[0], theta[1], d, m, v_a0, v_b0, p_s";

impl Parameter {
    /// The field's name as in [`Params`] (`theta[0]` for a load weight).
    pub fn name(self) -> &'static str {
        match self {
            Self::CSupp => "c_supp",
            Self::CEx => "c_ex",
            Self::CR => "c_r",
            Self::F => "f",
            Self::KZ => "k_z",
            Self::Theta1 => "theta[0]",
            Self::Theta2 => "theta[1]",
            Self::D => "d",
            Self::M => "m",
            Self::VA0 => "v_a0",
            Self::VB0 => "v_b0",
            Self::PS => "p_s",
        }
    }

    /// The SI unit of the value, for tables.
    pub fn unit(self) -> &'static str {
        match self {
            Self::CSupp | Self::CEx | Self::CR => "m^3/(s Pa)",
            Self::F => "N",
            Self::KZ => "N/m",
            Self::Theta1 | Self::Theta2 => "-",
            Self::D => "N s/m",
            Self::M => "kg",
            Self::VA0 | Self::VB0 => "m^3",
            Self::PS => "Pa",
        }
    }

    /// The parameters a `--params` list names, in the order of [`ALL_PARAMETERS`], each
    /// once: `theta` is both weights, names are trimmed and case-sensitive.
    ///
    /// # Errors
    /// An unknown or empty name, or a list naming nothing.
    pub fn parse_list<S: AsRef<str>>(names: &[S]) -> Result<Vec<Self>, String> {
        let mut chosen = Vec::new();
        for name in names {
            let name = name.as_ref().trim();
            let found: &[Self] = match name {
                "theta" => &[Self::Theta1, Self::Theta2],
                other => match ALL_PARAMETERS.iter().find(|p| p.name() == other) {
                    Some(p) => core::slice::from_ref(p),
                    None => return Err(format!("unknown parameter {name:?} (expected {PARAMETER_NAMES})")),
                },
            };
            chosen.extend_from_slice(found);
        }
        if chosen.is_empty() {
            return Err(format!("no parameter to calibrate (expected some of {PARAMETER_NAMES})"));
        }
        chosen.sort_unstable();
        chosen.dedup();
        Ok(chosen)
    }

    /// The parameter's value in `p`.
    pub fn get(self, p: &Params<f64>) -> f64 {
        match self {
            Self::CSupp => p.c_supp,
            Self::CEx => p.c_ex,
            Self::CR => p.c_r,
            Self::F => p.f,
            Self::KZ => p.k_z,
            Self::Theta1 => p.theta[0],
            Self::Theta2 => p.theta[1],
            Self::D => p.d,
            Self::M => p.m,
            Self::VA0 => p.v_a0,
            Self::VB0 => p.v_b0,
            Self::PS => p.p_s,
        }
    }

    /// Set the parameter's value in `p`.
    pub fn set(self, p: &mut Params<f64>, value: f64) {
        let slot = match self {
            Self::CSupp => &mut p.c_supp,
            Self::CEx => &mut p.c_ex,
            Self::CR => &mut p.c_r,
            Self::F => &mut p.f,
            Self::KZ => &mut p.k_z,
            Self::Theta1 => &mut p.theta[0],
            Self::Theta2 => &mut p.theta[1],
            Self::D => &mut p.d,
            Self::M => &mut p.m,
            Self::VA0 => &mut p.v_a0,
            Self::VB0 => &mut p.v_b0,
            Self::PS => &mut p.p_s,
        };
        *slot = value;
    }

    /// Whether the optimiser moves the parameter in its logarithm (it must stay positive):
    /// every parameter but the load weights.
    pub fn logarithmic(self) -> bool {
        !matches!(self, Self::Theta1 | Self::Theta2)
    }

    /// The value at coordinate `x` for the starting value `start`: `start e^x`, or
    /// `start + |start| x` for a load weight (`start + x` where it starts at 0).
    pub fn value(self, start: f64, x: f64) -> f64 {
        if self.logarithmic() {
            start * x.exp()
        } else {
            start + scale(start) * x
        }
    }

    /// The coordinate of `value` for the starting value `start` (the inverse of
    /// [`value`](Self::value)).
    pub fn coordinate(self, start: f64, value: f64) -> f64 {
        if self.logarithmic() {
            (value / start).ln()
        } else {
            (value - start) / scale(start)
        }
    }

    /// `d value / d x` at `value` (the Jacobian of the coordinates, for standard errors in
    /// the parameter's unit).
    pub fn slope(self, start: f64, value: f64) -> f64 {
        if self.logarithmic() {
            value
        } else {
            scale(start)
        }
    }
}

/// The magnitude a load weight's coordinate is relative to.
fn scale(start: f64) -> f64 {
    if start == 0.0 {
        1.0
    } else {
        start.abs()
    }
}

impl std::fmt::Display for Parameter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_parse_and_round_trip() {
        assert_eq!(
            Parameter::parse_list(&["theta", "c_supp", "d", "c_supp"]).unwrap(),
            [Parameter::CSupp, Parameter::Theta1, Parameter::Theta2, Parameter::D]
        );
        for p in ALL_PARAMETERS {
            assert_eq!(Parameter::parse_list(&[p.name()]).unwrap(), [p]);
        }
        let e = Parameter::parse_list(&["c_supp", "mass"]).unwrap_err();
        assert!(e.contains("\"mass\"") && e.contains("k_z"), "{e}");
        assert!(Parameter::parse_list::<&str>(&[]).is_err());
    }

    #[test]
    fn coordinates_start_at_zero_and_set_what_they_get() {
        let base = Params::default();
        for p in ALL_PARAMETERS {
            let start = p.get(&base);
            assert_eq!(p.value(start, 0.0), start);
            let mut q = base;
            p.set(&mut q, p.value(start, 0.01));
            let v = p.get(&q);
            assert!((v / start - 1.0 - 0.01).abs() < 1e-4, "{p}: {v} from {start}");
            // The slope is the derivative of the value (a central difference).
            let h = 1e-6;
            let fd = (p.value(start, 0.01 + h) - p.value(start, 0.01 - h)) / (2.0 * h);
            assert!((p.slope(start, v) / fd - 1.0).abs() < 1e-8, "{p}");
        }
        assert_eq!(Parameter::Theta1.value(0.0, 0.5), 0.5);
    }
}
