//! What goes into the observer (a sample) and what comes out (an estimate and a status).

use clutch_model::{Duties, Real};

use crate::input::{DutyCheck, PositionCheck};

/// One 1 ms sample: the measured position and the duties applied since the previous
/// sample.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Sample<T> {
    /// Measured piston position, m.
    pub position: T,
    /// PWM duties applied during the interval that ended at this sample.
    pub duties: Duties<T>,
}

/// Status of an estimate.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Status {
    /// The position check of this sample.
    pub position: PositionCheck,
    /// The duty check of this sample.
    pub duties: DutyCheck,
    /// Consecutive rejected positions up to and including this sample.
    pub misses: u32,
    /// True once `misses` reached the configured limit: the estimate is open-loop.
    pub stale: bool,
    /// True if the update produced a non-finite state and was undone (the previous
    /// estimate is kept). Cannot happen with validated gains and finite parameters; kept
    /// as a last guard so the state stays finite whatever happens.
    pub fault: bool,
}

impl Status {
    /// Every label [`Status::label`] can return. Bindings and recordings encode a status as
    /// its index here, so the order is part of the interface: append, never reorder.
    pub const LABELS: [&'static str; 9] = [
        "ok",
        "duty_clamped",
        "duty_non_finite",
        "reanchored",
        "rejected_jump",
        "rejected_out_of_range",
        "rejected_non_finite",
        "stale",
        "fault",
    ];

    /// True if the sample was used as it came.
    pub fn is_ok(&self) -> bool {
        self.position == PositionCheck::Accepted && self.duties == DutyCheck::Ok && !self.stale && !self.fault
    }

    /// True if the position of this sample was not used.
    pub fn rejected(&self) -> bool {
        !matches!(self.position, PositionCheck::Accepted | PositionCheck::Reanchored)
    }

    /// A short label of the most important condition: `ok`, `fault`, `stale`,
    /// `rejected_non_finite`, `rejected_out_of_range`, `rejected_jump`, `reanchored`,
    /// `duty_non_finite` or `duty_clamped`.
    pub fn label(&self) -> &'static str {
        if self.fault {
            return "fault";
        }
        if self.stale {
            return "stale";
        }
        match (self.position, self.duties) {
            (PositionCheck::NonFinite, _) => "rejected_non_finite",
            (PositionCheck::OutOfRange, _) => "rejected_out_of_range",
            (PositionCheck::Jump, _) => "rejected_jump",
            (PositionCheck::Reanchored, _) => "reanchored",
            (PositionCheck::Accepted, DutyCheck::NonFinite) => "duty_non_finite",
            (PositionCheck::Accepted, DutyCheck::Clamped) => "duty_clamped",
            (PositionCheck::Accepted, DutyCheck::Ok) => "ok",
        }
    }
}

/// The observer's estimate at the time of the sample just processed.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Serialize, serde::Deserialize))]
pub struct Estimate<T> {
    /// Position estimate `y_hat`, m (the reduced order reports the position it used).
    pub y_hat: T,
    /// Velocity estimate `v_hat`, m/s.
    pub v_hat: T,
    /// LuGre state estimate `z_hat`.
    pub z_hat: T,
    /// Chamber-A mass estimate `m_hat_A`, kg.
    pub m_hat_a: T,
    /// Chamber-B mass estimate `m_hat_B`, kg.
    pub m_hat_b: T,
    /// Chamber-A pressure estimate `p_hat_A = R T_0 m_hat_A / V_A(y)`, Pa.
    pub p_hat_a: T,
    /// Chamber-B pressure estimate `p_hat_B`, Pa.
    pub p_hat_b: T,
    /// Load parameter estimate `theta_hat`.
    pub theta_hat: [T; 2],
    /// Damping estimate `D_hat`, N s/m.
    pub d_hat: T,
    /// Coulomb friction level `F_hat`, N: the nominal `F` unless it is adapted.
    pub f_hat: T,
    /// Scales of the supply and exhaust conductances: 1 unless they are adapted.
    pub c_scale: [T; 2],
    /// Whether adaptation ran during this sample's interval.
    pub adapting: bool,
    /// What happened to the input.
    pub status: Status,
}

/// One scalar field of an estimate as recordings, the Python binding and the firmware
/// carry it: its record name, SI unit (`""` for a dimensionless one) and description.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct EstimateField {
    /// Name in records and arrays (`p_hat_a`, `theta_hat_1`, ...).
    pub name: &'static str,
    /// SI unit, `""` for a dimensionless field.
    pub unit: &'static str,
    /// What the field is.
    pub description: &'static str,
}

/// The one list of the scalar fields of an [`Estimate`], in record order: every
/// representation (the MCAP record and its JSON Schema, columns, the Python binding, the
/// firmware's record) is derived from it. Each entry is
/// `(name, unit, description, |e| accessor)`, the unit `""` for a dimensionless field;
/// `adapting` and `status` are not scalars and follow the list in every record.
///
/// The argument names a macro that receives the list, for code that needs one item per
/// field (struct fields, getters); tokens after the macro name are passed through to it in
/// brackets, before the list:
///
/// ```
/// macro_rules! names {
///     ([$prefix:literal] $(($name:ident, $unit:tt, $doc:literal, |$e:ident| $get:expr)),* $(,)?) => {
///         [$(concat!($prefix, stringify!($name))),*]
///     };
/// }
/// let names = clutch_observer::estimate_fields!(names, "estimate.");
/// assert_eq!(names[5], "estimate.p_hat_a");
/// assert_eq!(names.len(), clutch_observer::ESTIMATE_FIELD_COUNT);
/// ```
#[macro_export]
macro_rules! estimate_fields {
    ($callback:ident $(, $($pass:tt)*)?) => {
        $callback! {
            [$($($pass)*)?]
            (y_hat, "m", "estimated position", |e| e.y_hat),
            (v_hat, "m/s", "estimated velocity", |e| e.v_hat),
            (z_hat, "", "estimated normalised LuGre friction state, dimensionless", |e| e.z_hat),
            (m_hat_a, "kg", "estimated air mass in chamber A", |e| e.m_hat_a),
            (m_hat_b, "kg", "estimated air mass in chamber B", |e| e.m_hat_b),
            (p_hat_a, "Pa", "estimated pressure in chamber A", |e| e.p_hat_a),
            (p_hat_b, "Pa", "estimated pressure in chamber B", |e| e.p_hat_b),
            (theta_hat_1, "", "first load parameter estimate", |e| e.theta_hat[0]),
            (theta_hat_2, "", "second load parameter estimate", |e| e.theta_hat[1]),
            (d_hat, "N s/m", "viscous damping estimate", |e| e.d_hat),
            (f_hat, "N", "Coulomb friction level estimate", |e| e.f_hat),
            (c_supp_scale, "", "supply conductance scale estimate", |e| e.c_scale[0]),
            (c_ex_scale, "", "exhaust conductance scale estimate", |e| e.c_scale[1]),
        }
    };
}

macro_rules! field_table {
    ([] $(($name:ident, $unit:tt, $doc:literal, |$e:ident| $get:expr)),* $(,)?) => {
        /// Number of scalar fields of an [`Estimate`].
        pub const ESTIMATE_FIELD_COUNT: usize = [$(stringify!($name)),*].len();

        /// The scalar fields of an [`Estimate`] in record order
        /// ([`estimate_fields!`](crate::estimate_fields)).
        pub const ESTIMATE_FIELDS: [EstimateField; ESTIMATE_FIELD_COUNT] =
            [$(EstimateField { name: stringify!($name), unit: $unit, description: $doc }),*];

        impl<T: Real> Estimate<T> {
            /// The scalar fields in record order, [`ESTIMATE_FIELDS`].
            pub const FIELDS: [EstimateField; ESTIMATE_FIELD_COUNT] = ESTIMATE_FIELDS;

            /// The scalar fields' values, in the order of [`FIELDS`](Self::FIELDS).
            #[inline]
            pub fn values(&self) -> [T; ESTIMATE_FIELD_COUNT] {
                [$((|$e: &Self| $get)(self)),*]
            }
        }
    };
}

estimate_fields!(field_table);

impl<T: Real> Estimate<T> {
    /// True if every number is finite.
    pub fn is_finite(&self) -> bool {
        self.values().iter().all(|x| x.is_finite())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn values_follow_the_field_list() {
        let e = Estimate {
            y_hat: 1.0,
            v_hat: 2.0,
            z_hat: 3.0,
            m_hat_a: 4.0,
            m_hat_b: 5.0,
            p_hat_a: 6.0,
            p_hat_b: 7.0,
            theta_hat: [8.0, 9.0],
            d_hat: 10.0,
            f_hat: 11.0,
            c_scale: [12.0, 13.0],
            adapting: false,
            status: Status::default(),
        };
        assert_eq!(e.values(), [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0, 10.0, 11.0, 12.0, 13.0]);
        let names = Estimate::<f64>::FIELDS.map(|f| f.name);
        assert_eq!(names[5], "p_hat_a");
        assert_eq!(names[7], "theta_hat_1");
        assert!(!Estimate { d_hat: f64::NAN, ..e }.is_finite());
    }

    #[test]
    fn every_label_is_listed() {
        let positions = [
            PositionCheck::Accepted,
            PositionCheck::NonFinite,
            PositionCheck::OutOfRange,
            PositionCheck::Jump,
            PositionCheck::Reanchored,
        ];
        let duties = [DutyCheck::Ok, DutyCheck::Clamped, DutyCheck::NonFinite];
        let mut seen = [false; 9];
        for position in positions {
            for d in duties {
                for (stale, fault) in [(false, false), (true, false), (false, true)] {
                    let st = Status { position, duties: d, misses: 0, stale, fault };
                    let i = Status::LABELS.iter().position(|l| *l == st.label());
                    assert!(i.is_some(), "{} not in LABELS", st.label());
                    if let Some(i) = i {
                        seen[i] = true;
                    }
                }
            }
        }
        assert!(seen.iter().all(|&s| s), "a listed label is never produced: {seen:?}");
    }
}
