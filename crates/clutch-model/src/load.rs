//! Clutch load (4) and the B-spline basis of Appendix A.

use nalgebra::{Matrix3, RowVector3, Vector3};

use crate::error::{finite, ParamError};
use crate::real::Real;

/// Value of `phi_1` at `k2` and above (Appendix A), N per unit of `theta_1`.
pub const PHI1_PLATEAU: f64 = 400.0;
/// Slope of the linear piece of `phi_2` on `[k1, k2)` (Appendix A), N/m per unit of
/// `theta_2`. The paper's text says "one"; its matrix `B_2` imposes `1e5` (docs/design.md §9.1).
pub const PHI2_SLOPE: f64 = 1e5;

/// The two load basis functions `phi(y) = (phi_1(y), phi_2(y))` of Appendix A, with the
/// polynomial coefficients solved from the knots.
///
/// ```text
/// phi_1(y) = 0                        y < k1
///          = a1 s^2 + b1 s, s = y-k1  k1 <= y < k2     value 400 and slope 0 at k2
///          = 400                      y >= k2
/// phi_2(y) = 0                        y < k1
///          = 1e5 (y - k1)             k1 <= y < k2
///          = a2 y^2 + b2 y + c2       k2 <= y < k3     value and slope 1e5 join at k2,
///          = phi_2(k3)                y >= k3          slope 0 at k3
/// ```
///
/// The paper writes `phi_1` in `y` rather than `y - k1`; the two agree for its knots
/// (`k1 = 0`), and the shifted form keeps `phi_1` continuous at `k1` for any knots.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LoadBasis<T> {
    k: [T; 3],
    a1: T,
    b1: T,
    a2: T,
    b2: T,
    c2: T,
    phi1_top: T,
    phi2_top: T,
    slope2: T,
    k_max: T,
}

/// Solve the 3x3 system `a x = b` (rows of `a`) by LU decomposition with partial pivoting.
/// Returns `None` if the matrix is singular or the result is not finite. Used only when a
/// basis is built, never in an update.
fn solve3(a: [[f64; 3]; 3], b: [f64; 3]) -> Option<[f64; 3]> {
    let [r0, r1, r2] = a;
    let m = Matrix3::from_rows(&[RowVector3::from(r0), RowVector3::from(r1), RowVector3::from(r2)]);
    let x = m.lu().solve(&Vector3::from(b))?;
    let x = [x.x, x.y, x.z];
    x.iter().all(|v| v.is_finite()).then_some(x)
}

impl<T: Real> LoadBasis<T> {
    /// Solve `xi_i = A_i^-1 B_i` (Appendix A) for knots `k = (k1, k2, k3)` in metres.
    ///
    /// The coefficients are solved in `f64` and rounded to `T`, so an `f32` basis is the
    /// nearest `f32` copy of the `f64` one.
    ///
    /// # Errors
    /// [`ParamError::KnotsOutOfOrder`] unless `0 <= k1 < k2 < k3`; [`ParamError::NotFinite`]
    /// if a knot is not finite.
    pub fn from_knots(knots: [T; 3]) -> Result<Self, ParamError> {
        let k1 = finite("knots[0]", knots[0].to_f64())?;
        let k2 = finite("knots[1]", knots[1].to_f64())?;
        let k3 = finite("knots[2]", knots[2].to_f64())?;
        // Knots closer than a nanometre would make A_i numerically singular.
        if !(k1 >= 0.0 && k2 - k1 > 1e-9 && k3 - k2 > 1e-9) {
            return Err(ParamError::KnotsOutOfOrder { k1, k2, k3 });
        }
        let err = ParamError::KnotsOutOfOrder { k1, k2, k3 };
        // phi_1 in s = y - k1, so A_1 uses s2 = k2 - k1:
        //   [s2^2 s2; 2 s2 1] [a1 b1]^T = [400 0]^T
        let s2 = k2 - k1;
        let xi1 =
            solve3([[s2 * s2, s2, 0.0], [2.0 * s2, 1.0, 0.0], [0.0, 0.0, 1.0]], [PHI1_PLATEAU, 0.0, 0.0]).ok_or(err)?;
        // A_2 [a2 b2 c2]^T = B_2 = [1e5 (k2 - k1), 1e5, 0]^T
        let xi2 = solve3(
            [[k2 * k2, k2, 1.0], [2.0 * k2, 1.0, 0.0], [2.0 * k3, 1.0, 0.0]],
            [PHI2_SLOPE * (k2 - k1), PHI2_SLOPE, 0.0],
        )
        .ok_or(err)?;
        let [a1, b1, _] = xi1;
        let [a2, b2, c2] = xi2;
        let phi1_top = (a1 * s2 + b1) * s2;
        let phi2_top = (a2 * k3 + b2) * k3 + c2;
        // K = max_y ||d phi/dy||, at k1: on [k1, k2) the slope of phi_1 falls linearly from
        // b1 to 0 (Appendix A's zero slope at k2) beside phi_2's constant 1e5, and on
        // [k2, k3) phi_1 is flat while the slope of phi_2 falls from 1e5 to 0.
        let k_max = (b1 * b1 + PHI2_SLOPE * PHI2_SLOPE).sqrt();
        let c = T::from_f64;
        Ok(Self {
            k: knots,
            a1: c(a1),
            b1: c(b1),
            a2: c(a2),
            b2: c(b2),
            c2: c(c2),
            phi1_top: c(phi1_top),
            phi2_top: c(phi2_top),
            slope2: c(PHI2_SLOPE),
            k_max: c(k_max),
        })
    }

    /// The knots `(k1, k2, k3)`, m.
    pub fn knots(&self) -> [T; 3] {
        self.k
    }

    /// Coefficients `(a1, b1)` of `phi_1` (in `y - k1`) and `(a2, b2, c2)` of `phi_2`.
    pub fn coefficients(&self) -> ([T; 2], [T; 3]) {
        ([self.a1, self.b1], [self.a2, self.b2, self.c2])
    }

    /// `phi(y)`, the basis at position `y` (m). NaN in, 0 out (the first branch).
    #[inline]
    pub fn phi(&self, y: T) -> [T; 2] {
        let [k1, k2, k3] = self.k;
        if !(y >= k1) {
            return [T::ZERO, T::ZERO];
        }
        if y < k2 {
            let s = y - k1;
            return [(self.a1 * s + self.b1) * s, self.slope2 * s];
        }
        if y < k3 {
            return [self.phi1_top, (self.a2 * y + self.b2) * y + self.c2];
        }
        [self.phi1_top, self.phi2_top]
    }

    /// `d phi / dy` at `y`, 1/m (right derivative at the knots).
    #[inline]
    pub fn dphi(&self, y: T) -> [T; 2] {
        let [k1, k2, k3] = self.k;
        if !(y >= k1) {
            return [T::ZERO, T::ZERO];
        }
        if y < k2 {
            return [T::TWO * self.a1 * (y - k1) + self.b1, self.slope2];
        }
        if y < k3 {
            return [T::ZERO, T::TWO * self.a2 * y + self.b2];
        }
        [T::ZERO, T::ZERO]
    }

    /// Clutch load (4): `f_l(y) = phi(y)^T theta`, N.
    #[inline]
    pub fn load(&self, y: T, theta: [T; 2]) -> T {
        let [p1, p2] = self.phi(y);
        p1 * theta[0] + p2 * theta[1]
    }

    /// `K = max_y ||d phi/dy||`, 1/m: the Lipschitz constant of `phi` used in (27) and (30).
    pub fn k_max(&self) -> T {
        self.k_max
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const KNOTS: [f64; 3] = [0.0, 0.5e-3, 8e-3];

    #[test]
    fn rejects_unordered_knots() {
        assert!(LoadBasis::<f64>::from_knots([0.0, 8e-3, 0.5e-3]).is_err());
        // k2 below k1 with k3 above both: only the first gap is wrong.
        assert!(LoadBasis::<f64>::from_knots([2e-3, 1e-3, 8e-3]).is_err());
        // A gap must exceed a nanometre: exactly 1e-9 m is refused, in either gap.
        assert!(LoadBasis::<f64>::from_knots([0.0, 1e-9, 8e-3]).is_err());
        let k2 = 1e-9f64.next_up().next_up();
        assert_eq!((k2 + 1e-9) - k2, 1e-9);
        assert!(LoadBasis::<f64>::from_knots([0.0, k2, k2 + 1e-9]).is_err());
        assert!(LoadBasis::<f64>::from_knots([0.0, 2e-9, 4e-9]).is_ok());
        assert!(LoadBasis::<f64>::from_knots([1e-3, 1e-3, 8e-3]).is_err());
        assert!(LoadBasis::<f64>::from_knots([-1e-3, 1e-3, 8e-3]).is_err());
        assert!(LoadBasis::<f64>::from_knots([0.0, f64::NAN, 8e-3]).is_err());
    }

    #[test]
    fn keeps_its_knots() {
        let knots = [0.2e-3, 1.0e-3, 10e-3];
        assert_eq!(LoadBasis::<f64>::from_knots(knots).unwrap().knots(), knots);
    }

    /// The pieces by hand from the coefficients, the upper piece including its lower knot.
    fn pieces(b: &LoadBasis<f64>, y: f64) -> ([f64; 2], [f64; 2]) {
        let [k1, k2, k3] = b.knots();
        let ([a1, b1], [a2, b2, c2]) = b.coefficients();
        let s = y - k1;
        let top2 = (a2 * k3 + b2) * k3 + c2;
        if y < k1 {
            ([0.0, 0.0], [0.0, 0.0])
        } else if y < k2 {
            ([(a1 * s + b1) * s, PHI2_SLOPE * s], [2.0 * a1 * s + b1, PHI2_SLOPE])
        } else if y < k3 {
            ([b.phi1_top, (a2 * y + b2) * y + c2], [0.0, 2.0 * a2 * y + b2])
        } else {
            ([b.phi1_top, top2], [0.0, 0.0])
        }
    }

    #[test]
    fn each_knot_belongs_to_the_piece_above_it() {
        // At k2 and k3 the two neighbouring pieces agree in value only up to rounding and
        // the slopes differ (phi_2's from 1e5 to the quadratic's, phi_1's to 0): the doc's
        // convention is the right-hand piece, bit for bit.
        for knots in
            [KNOTS, [0.2e-3, 1.0e-3, 10e-3], [0.0, 0.8e-3, 6e-3], [0.137e-3, 0.911e-3, 7.77e-3], [0.0, 0.3e-3, 9.1e-3]]
        {
            let b = LoadBasis::<f64>::from_knots(knots).unwrap();
            for y in knots {
                let (phi, dphi) = pieces(&b, y);
                assert_eq!(b.phi(y), phi, "phi at the knot {y}");
                assert_eq!(b.dphi(y), dphi, "dphi at the knot {y}");
            }
        }
    }

    #[test]
    fn an_f32_basis_is_flat_from_k3_on() {
        // In f32 the quadratic evaluated at k3 is not exactly the plateau (rounded from
        // f64) and its slope there not exactly 0: k3 must take the plateau's values.
        for knots in [[0.0f32, 0.5e-3, 8e-3], [0.137e-3, 0.911e-3, 7.77e-3], [0.0, 0.3e-3, 9.1e-3]] {
            let b = LoadBasis::<f32>::from_knots(knots).unwrap();
            let k3 = knots[2];
            assert_eq!(b.phi(k3), b.phi(k3 + 1e-3), "phi at k3 = {k3}");
            assert_eq!(b.dphi(k3), [0.0, 0.0], "dphi at k3 = {k3}");
        }
    }

    #[test]
    fn k_max_is_the_largest_slope_norm_for_any_knots() {
        // ||dphi|| sampled densely on each piece, its ends included from both sides: for
        // knots where phi_1 is steep (a short first piece) and where it is gentle and the
        // quadratic piece of phi_2 short, so that a wrong slope of phi_2's piece would
        // exceed the maximum (at k1, where phi_1 is steepest) instead of hiding below it.
        for knots in [KNOTS, [0.2e-3, 1.0e-3, 10e-3], [0.0, 5e-3, 6e-3], [1e-3, 9e-3, 9.2e-3], [0.0, 2e-3, 2.5e-3]] {
            let b = LoadBasis::<f64>::from_knots(knots).unwrap();
            let [k1, _, k3] = knots;
            let n = 20_000;
            let mut worst = 0.0f64;
            let mut points: std::vec::Vec<f64> =
                (0..=n).map(|i| k1 - 1e-3 + (k3 - k1 + 2e-3) * f64::from(i) / f64::from(n)).collect();
            for k in knots {
                points.extend([k, k - 1e-12 * k3, k + 1e-12 * k3]);
            }
            for y in points {
                let [d1, d2] = b.dphi(y);
                worst = worst.max(d1.hypot(d2));
            }
            assert!((b.k_max() - worst).abs() <= 1e-6 * worst, "knots {knots:?}: K = {} against {worst}", b.k_max());
        }
    }

    #[test]
    fn dphi_is_the_derivative_of_phi_inside_each_piece() {
        // Central differences of phi against dphi, at points away from the knots, for knots
        // with k1 > 0 so that a shift by k1 that is missing or doubled shows.
        let knots = [0.2e-3, 1.0e-3, 10e-3];
        let b = LoadBasis::<f64>::from_knots(knots).unwrap();
        let dy = 1e-9;
        for y in [0.1e-3, 0.3e-3, 0.6e-3, 0.95e-3, 1.2e-3, 4e-3, 9.5e-3, 12e-3] {
            let (lo, hi) = (b.phi(y - dy), b.phi(y + dy));
            let d = b.dphi(y);
            for i in 0..2 {
                let fd = (hi[i] - lo[i]) / (2.0 * dy);
                let scale = 1e-6 * b.k_max();
                assert!((fd - d[i]).abs() < scale, "y = {y}, phi_{}: {fd} against {}", i + 1, d[i]);
            }
        }
    }

    #[test]
    fn closed_form_coefficients_for_paper_knots() {
        // By hand: a1 = -400/k2^2, b1 = 800/k2; a2 = -1e5/(2 (k3-k2)), b2 = -2 a2 k3.
        let b = LoadBasis::<f64>::from_knots(KNOTS).unwrap();
        let ([a1, b1], [a2, b2, _]) = b.coefficients();
        assert!((a1 / (-400.0 / 0.25e-6) - 1.0).abs() < 1e-12);
        assert!((b1 / (800.0 / 0.5e-3) - 1.0).abs() < 1e-12);
        assert!((a2 / (-1e5 / (2.0 * 7.5e-3)) - 1.0).abs() < 1e-12);
        assert!((b2 / (-2.0 * a2 * 8e-3) - 1.0).abs() < 1e-12);
    }
}
