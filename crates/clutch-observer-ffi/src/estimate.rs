//! The estimate as C reads it.

use clutch_observer::{DutyCheck, Estimate, PositionCheck};

/// `position`: the sample's position was used.
pub const CLUTCH_POSITION_ACCEPTED: u8 = 0;
/// `position`: rejected, NaN or infinite.
pub const CLUTCH_POSITION_NON_FINITE: u8 = 1;
/// `position`: rejected, outside the stroke by more than the margin.
pub const CLUTCH_POSITION_OUT_OF_RANGE: u8 = 2;
/// `position`: rejected, implausibly far from the predicted position.
pub const CLUTCH_POSITION_JUMP: u8 = 3;
/// `position`: used after a stale estimate; the position history restarts from it.
pub const CLUTCH_POSITION_REANCHORED: u8 = 4;
/// `duties`: both duties were in [0, 1].
pub const CLUTCH_DUTIES_OK: u8 = 0;
/// `duties`: at least one duty was outside [0, 1] and was clamped.
pub const CLUTCH_DUTIES_CLAMPED: u8 = 1;
/// `duties`: at least one duty was NaN or infinite and counted as a closed valve.
pub const CLUTCH_DUTIES_NON_FINITE: u8 = 2;

/// The observer's estimate at the time of the sample just processed (float type `T`).
/// The first thirteen fields are the scalar fields of clutch-observer's estimate in its
/// record order (`ESTIMATE_FIELDS`).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct clutch_estimate<T> {
    /// Position estimate `y_hat`, m (the reduced order reports the position it used).
    pub y_hat: T,
    /// Velocity estimate `v_hat`, m/s.
    pub v_hat: T,
    /// LuGre friction state estimate `z_hat`, dimensionless.
    pub z_hat: T,
    /// Chamber-A air mass estimate `m_hat_A`, kg.
    pub m_hat_a: T,
    /// Chamber-B air mass estimate `m_hat_B`, kg.
    pub m_hat_b: T,
    /// Chamber-A pressure estimate `p_hat_A`, Pa.
    pub p_hat_a: T,
    /// Chamber-B pressure estimate `p_hat_B`, Pa.
    pub p_hat_b: T,
    /// Load parameter estimates `theta_hat`, dimensionless.
    pub theta_hat: [T; 2],
    /// Viscous damping estimate `D_hat`, N s/m.
    pub d_hat: T,
    /// Coulomb friction level `F_hat`, N (the nominal level unless the base adapts it).
    pub f_hat: T,
    /// Scales of the supply and exhaust valve conductances, dimensionless (1 unless the
    /// base adapts them).
    pub c_scale: [T; 2],
    /// Consecutive samples whose position was not used, up to and including this one.
    pub misses: u32,
    /// What happened to the position: a `CLUTCH_POSITION_*` constant.
    pub position: u8,
    /// What happened to the duties: a `CLUTCH_DUTIES_*` constant.
    pub duties: u8,
    /// Whether the parameters adapted during this sample's interval.
    pub adapting: bool,
    /// True once `misses` reached the base's limit (20 samples): the estimate is
    /// open-loop.
    pub stale: bool,
    /// True if the update produced a non-finite state and was undone (the previous
    /// estimate is kept).
    pub fault: bool,
}

/// The `float` estimate.
pub type clutch_estimate_t = clutch_estimate<f32>;
/// The `double` estimate.
pub type clutch_estimate_f64_t = clutch_estimate<f64>;

impl<T: Copy> From<&Estimate<T>> for clutch_estimate<T> {
    #[inline]
    fn from(e: &Estimate<T>) -> Self {
        let s = &e.status;
        Self {
            y_hat: e.y_hat,
            v_hat: e.v_hat,
            z_hat: e.z_hat,
            m_hat_a: e.m_hat_a,
            m_hat_b: e.m_hat_b,
            p_hat_a: e.p_hat_a,
            p_hat_b: e.p_hat_b,
            theta_hat: e.theta_hat,
            d_hat: e.d_hat,
            f_hat: e.f_hat,
            c_scale: e.c_scale,
            misses: s.misses,
            position: match s.position {
                PositionCheck::Accepted => CLUTCH_POSITION_ACCEPTED,
                PositionCheck::NonFinite => CLUTCH_POSITION_NON_FINITE,
                PositionCheck::OutOfRange => CLUTCH_POSITION_OUT_OF_RANGE,
                PositionCheck::Jump => CLUTCH_POSITION_JUMP,
                PositionCheck::Reanchored => CLUTCH_POSITION_REANCHORED,
            },
            duties: match s.duties {
                DutyCheck::Ok => CLUTCH_DUTIES_OK,
                DutyCheck::Clamped => CLUTCH_DUTIES_CLAMPED,
                DutyCheck::NonFinite => CLUTCH_DUTIES_NON_FINITE,
            },
            adapting: e.adapting,
            stale: s.stale,
            fault: s.fault,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use clutch_observer::{Status, ESTIMATE_FIELD_COUNT};

    #[test]
    fn the_scalars_come_first_in_record_order() {
        let e = Estimate {
            y_hat: 1.0f32,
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
            adapting: true,
            status: Status {
                position: PositionCheck::Jump,
                duties: DutyCheck::NonFinite,
                misses: 14,
                stale: false,
                fault: true,
            },
        };
        let c = clutch_estimate::from(&e);
        // SAFETY: `repr(C)`: the first fields are ESTIMATE_FIELD_COUNT consecutive f32s.
        let scalars = unsafe { *(&c as *const clutch_estimate_t).cast::<[f32; ESTIMATE_FIELD_COUNT]>() };
        assert_eq!(scalars, e.values());
        assert_eq!((c.misses, c.position, c.duties), (14, CLUTCH_POSITION_JUMP, CLUTCH_DUTIES_NON_FINITE));
        assert_eq!((c.adapting, c.stale, c.fault), (true, false, true));
    }
}
