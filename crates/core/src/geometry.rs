//! Wheel geometry for any number of omni wheels (MODEL.md §2).
//!
//! Wheel i sits at `r_i` (body frame, metres) and its hub drives the contact point along the
//! unit vector `d_i`; its passive rollers let the contact point move freely along `a_i`, `d_i`
//! turned by −90°. Then, row by row:
//!
//! - `J_i = [d_i, d_i × r_i]`: hub-direction speed of the contact point, `V_ω = J V_R`
//!   (eq. 3);
//! - `H = Jᵀ`: wheel forces to body force and torque (eq. 6);
//! - `H_F,i = [a_i, a_i × r_i]`: roller-direction speed of the contact point (eq. 14).
//!
//! (`p × q` here is the planar cross product `p_y q_x − p_x q_y`, the moment arm that turns a
//! body rotation rate into a speed along `p`.)

use nalgebra::{Matrix3, SMatrix, SVector, SymmetricEigen, Vector2, Vector3};

use crate::real::{Real, c};

/// Why a wheel layout was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum LayoutError {
    /// Fewer than three wheels can never give three independent motions.
    #[error("a wheel layout needs at least 3 wheels to move in x, y and rotation; it has {count}")]
    TooFewWheels {
        /// The number of wheels given.
        count: usize,
    },
    /// A coordinate or direction is NaN or infinite.
    #[error("wheel {wheel}: {what} must be finite numbers")]
    NonFinite {
        /// 1-based wheel index.
        wheel: usize,
        /// Which quantity ("position" or "drive direction").
        what: &'static str,
    },
    /// A drive direction of (almost) zero length.
    #[error("wheel {wheel}: drive direction has zero length; give a nonzero vector")]
    ZeroDriveDirection {
        /// 1-based wheel index.
        wheel: usize,
    },
    /// The wheels cannot produce some body motion: J has rank < 3.
    #[error(
        "wheel layout cannot produce all three motions (x, y, rotation): the body motion \
         (vx, vy, omega*{scale_m:.3} m) ~ ({:.3}, {:.3}, {:.3}) turns no wheel \
         (smallest/largest singular value of J = {ratio:.2e}, must be > 1e-6)",
        direction[0], direction[1], direction[2]
    )]
    Degenerate {
        /// The body twist (normalised, rotation scaled by `scale_m`) that moves no wheel.
        direction: [f64; 3],
        /// The length that makes the rotation column comparable to translation, metres.
        scale_m: f64,
        /// Smallest over largest singular value of the scaled J.
        ratio: f64,
    },
}

/// Positions and drive directions of N omni wheels, with the matrices built from them.
#[derive(Debug, Clone, PartialEq)]
pub struct WheelLayout<T: Real, const N: usize> {
    positions: [Vector2<T>; N],
    drive: [Vector2<T>; N],
    j: SMatrix<T, N, 3>,
    h_f: SMatrix<T, N, 3>,
    /// `J⁺ = (Jᵀ J)⁻¹ Jᵀ` (3×N): the least-squares inverse of the kinematics.
    j_pinv: SMatrix<T, 3, N>,
}

/// Planar cross product `p × q = p_y q_x − p_x q_y`: the moment arm of `q` seen along `p`.
#[inline]
fn arm<T: Real>(p: &Vector2<T>, q: &Vector2<T>) -> T {
    p.y * q.x - p.x * q.y
}

impl<T: Real, const N: usize> WheelLayout<T, N> {
    /// A layout from each wheel's contact position (body frame, metres) and hub drive
    /// direction (any nonzero length; normalised here).
    ///
    /// Fails when there are fewer than 3 wheels, a number is not finite, a direction is zero,
    /// or the wheels cannot produce all three body motions.
    pub fn new(positions_m: [[T; 2]; N], drive_directions: [[T; 2]; N]) -> Result<Self, LayoutError> {
        if N < 3 {
            return Err(LayoutError::TooFewWheels { count: N });
        }
        let mut positions = [Vector2::zeros(); N];
        let mut drive = [Vector2::zeros(); N];
        let mut j = SMatrix::<T, N, 3>::zeros();
        let mut h_f = SMatrix::<T, N, 3>::zeros();
        let mut scale = T::zero();
        for i in 0..N {
            let r = Vector2::new(positions_m[i][0], positions_m[i][1]);
            let d = Vector2::new(drive_directions[i][0], drive_directions[i][1]);
            if !(r.x.is_finite() && r.y.is_finite()) {
                return Err(LayoutError::NonFinite { wheel: i + 1, what: "position" });
            }
            if !(d.x.is_finite() && d.y.is_finite()) {
                return Err(LayoutError::NonFinite { wheel: i + 1, what: "drive direction" });
            }
            let len = d.norm_squared().root();
            if len <= c(1e-9) {
                return Err(LayoutError::ZeroDriveDirection { wheel: i + 1 });
            }
            let d = d / len;
            let a = Vector2::new(d.y, -d.x);
            j[(i, 0)] = d.x;
            j[(i, 1)] = d.y;
            j[(i, 2)] = arm(&d, &r);
            h_f[(i, 0)] = a.x;
            h_f[(i, 1)] = a.y;
            h_f[(i, 2)] = arm(&a, &r);
            positions[i] = r;
            drive[i] = d;
            scale = scale.max(r.norm_squared().root());
        }
        check_rank(&j, scale)?;
        let jtj: Matrix3<T> = j.transpose() * j;
        let j_pinv = match jtj.cholesky() {
            Some(ch) => ch.inverse() * j.transpose(),
            None => return Err(LayoutError::Degenerate { direction: [0.0; 3], scale_m: scale.as_f64(), ratio: 0.0 }),
        };
        Ok(Self { positions, drive, j, h_f, j_pinv })
    }

    /// N wheels evenly spaced on a circle of radius `distance_m`, the first at angle
    /// `first_angle_rad` from the body x axis, each driving tangentially (counter-clockwise):
    /// `r_i = L (cos β_i, sin β_i)`, `d_i = (−sin β_i, cos β_i)`, `β_i = β_1 + 2π (i−1)/N`.
    pub fn symmetric(distance_m: T, first_angle_rad: T) -> Result<Self, LayoutError> {
        let mut pos = [[T::zero(); 2]; N];
        let mut dir = [[T::zero(); 2]; N];
        for i in 0..N {
            (pos[i], dir[i]) = symmetric_wheel(i, N, distance_m, first_angle_rad);
        }
        Self::new(pos, dir)
    }

    /// Contact positions, body frame, metres.
    pub fn positions(&self) -> &[Vector2<T>; N] {
        &self.positions
    }

    /// Unit hub drive directions, body frame.
    pub fn drive_directions(&self) -> &[Vector2<T>; N] {
        &self.drive
    }

    /// J (N×3): body twist `(V_x m/s, V_y m/s, ω rad/s)` to hub-direction contact speeds, m/s.
    pub fn j(&self) -> &SMatrix<T, N, 3> {
        &self.j
    }

    /// H = Jᵀ (3×N): hub-direction wheel forces, N, to body force and torque `(F_x, F_y, M_z)`.
    pub fn h(&self) -> SMatrix<T, 3, N> {
        self.j.transpose()
    }

    /// H_F (N×3): body twist to roller-direction contact speeds, m/s.
    pub fn h_f(&self) -> &SMatrix<T, N, 3> {
        &self.h_f
    }

    /// Hub-direction contact speeds `V_ω = J V_R`, m/s, for a body twist `V_R`.
    #[inline]
    pub fn hub_speeds(&self, twist_body: &Vector3<T>) -> SVector<T, N> {
        self.j * twist_body
    }

    /// Body twist from hub-direction contact speeds by least squares, `V_R = J⁺ V_ω`.
    ///
    /// Exact when the speeds are consistent (no slip); otherwise the best fit. The layout is
    /// known to have rank 3, so the normal equations are solvable.
    #[inline]
    pub fn twist_from_hub_speeds(&self, speeds: &SVector<T, N>) -> Vector3<T> {
        self.j_pinv * speeds
    }

    /// The part of `speeds` no body twist explains, `V_ω − J J⁺ V_ω`, m/s: zero when every
    /// wheel rolls without slip (for N > 3; three wheels have no redundancy, so it is always
    /// zero). For the paper's 4-wheel layout it lies along (1, −1, 1, −1), the null space of Jᵀ.
    #[inline]
    pub fn hub_speed_residual(&self, speeds: &SVector<T, N>) -> SVector<T, N> {
        speeds - self.j * (self.j_pinv * speeds)
    }
}

/// Wheel `i` (0-based) of `count` evenly spaced on a circle of radius `distance_m`, the first
/// at `first_angle_rad`, driving counter-clockwise: its position (m) and drive direction.
/// [`WheelLayout::symmetric`] is made of these; front ends that know the count only at run
/// time use it directly.
pub fn symmetric_wheel<T: Real>(i: usize, count: usize, distance_m: T, first_angle_rad: T) -> ([T; 2], [T; 2]) {
    let beta = first_angle_rad + T::two_pi() * c::<T>(i as f64) / c::<T>(count as f64);
    let (s, co) = beta.sincos();
    ([distance_m * co, distance_m * s], [-s, co])
}

/// Refuses J whose columns (rotation scaled by `scale`) are (nearly) dependent.
fn check_rank<T: Real, const N: usize>(j: &SMatrix<T, N, 3>, scale: T) -> Result<(), LayoutError> {
    let scale = if scale > T::zero() { scale } else { T::one() };
    let mut js = *j;
    for i in 0..N {
        js[(i, 2)] /= scale;
    }
    let jtj: Matrix3<T> = js.transpose() * js;
    // a symmetric 3×3 converges in a handful of sweeps; the cap keeps non-finite input from looping
    let Some(eig) = SymmetricEigen::try_new(jtj, T::default_epsilon(), 1000) else {
        return Err(LayoutError::Degenerate { direction: [0.0; 3], ratio: 0.0, scale_m: scale.as_f64() });
    };
    let (mut imin, mut imax) = (0, 0);
    for k in 1..3 {
        if eig.eigenvalues[k] < eig.eigenvalues[imin] {
            imin = k;
        }
        if eig.eigenvalues[k] > eig.eigenvalues[imax] {
            imax = k;
        }
    }
    let lo = eig.eigenvalues[imin].max(T::zero()).root().as_f64();
    let hi = eig.eigenvalues[imax].max(T::zero()).root().as_f64();
    let ratio = if hi > 0.0 { lo / hi } else { 0.0 };
    if ratio.is_nan() || ratio <= 1e-6 {
        let v = eig.eigenvectors.column(imin);
        // sign convention: largest component positive, for a stable message
        let mut dir = [v[0].as_f64(), v[1].as_f64(), v[2].as_f64()];
        let big = dir.iter().fold(0.0_f64, |m, x| if x.abs() > m.abs() { *x } else { m });
        if big < 0.0 {
            dir.iter_mut().for_each(|x| *x = -*x);
        }
        for x in dir.iter_mut() {
            if x.abs() < 5e-4 {
                *x = 0.0;
            }
        }
        return Err(LayoutError::Degenerate { direction: dir, scale_m: scale.as_f64(), ratio });
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::string::ToString;

    const L: f64 = 0.2125;
    const S: f64 = core::f64::consts::FRAC_1_SQRT_2;

    fn paper() -> WheelLayout<f64, 4> {
        WheelLayout::symmetric(L, core::f64::consts::FRAC_PI_4).unwrap()
    }

    fn assert_matrix<const R: usize, const C: usize>(got: &SMatrix<f64, R, C>, want: [[f64; C]; R]) {
        for r in 0..R {
            for col in 0..C {
                assert!((got[(r, col)] - want[r][col]).abs() < 1e-12, "entry ({r},{col}): got {}, printed {}", got[(r, col)], want[r][col]);
            }
        }
    }

    #[test]
    fn paper_layout_reproduces_printed_j_eq3() {
        assert_matrix(paper().j(), [[-S, S, L], [-S, -S, L], [S, -S, L], [S, S, L]]);
    }

    #[test]
    fn paper_layout_reproduces_printed_h_eq6() {
        assert_matrix(&paper().h(), [[-S, -S, S, S], [S, -S, -S, S], [L, L, L, L]]);
    }

    #[test]
    fn paper_layout_reproduces_printed_h_f_eq14() {
        assert_matrix(paper().h_f(), [[S, S, 0.0], [-S, S, 0.0], [-S, -S, 0.0], [S, -S, 0.0]]);
    }

    #[test]
    fn eq5_forces_match_h() {
        // eq. (5) written out for an arbitrary force vector
        let f = SVector::<f64, 4>::new(1.0, -2.0, 0.5, 3.0);
        let b = paper().h() * f;
        assert!((b.x - S * (-f[0] - f[1] + f[2] + f[3])).abs() < 1e-12);
        assert!((b.y - S * (f[0] - f[1] - f[2] + f[3])).abs() < 1e-12);
        assert!((b.z - L * (f[0] + f[1] + f[2] + f[3])).abs() < 1e-12);
    }

    fn three_wheel() -> WheelLayout<f64, 3> {
        // wheels at 90°, 210°, 330°, driving counter-clockwise, L = 0.2 m
        WheelLayout::symmetric(0.2, core::f64::consts::FRAC_PI_2).unwrap()
    }

    #[test]
    fn three_wheel_pure_x_matches_hand_computation() {
        // d_i = (−sin β, cos β): β=90° → (−1, 0); β=210° → (0.5, −√3/2); β=330° → (0.5, √3/2)
        let w = three_wheel().hub_speeds(&Vector3::new(1.0, 0.0, 0.0));
        let want = [-1.0, 0.5, 0.5];
        for i in 0..3 {
            assert!((w[i] - want[i]).abs() < 1e-12, "wheel {}: {} vs {}", i + 1, w[i], want[i]);
        }
    }

    #[test]
    fn three_wheel_pure_y_matches_hand_computation() {
        let h3 = 3.0_f64.sqrt() / 2.0;
        let w = three_wheel().hub_speeds(&Vector3::new(0.0, 1.0, 0.0));
        let want = [0.0, -h3, h3];
        for i in 0..3 {
            assert!((w[i] - want[i]).abs() < 1e-12, "wheel {}: {} vs {}", i + 1, w[i], want[i]);
        }
    }

    #[test]
    fn three_wheel_pure_rotation_matches_hand_computation() {
        // every wheel's contact point moves at L ω along its drive direction
        let w = three_wheel().hub_speeds(&Vector3::new(0.0, 0.0, 2.0));
        for i in 0..3 {
            assert!((w[i] - 0.4).abs() < 1e-12, "wheel {}: {}", i + 1, w[i]);
        }
    }

    #[test]
    fn least_squares_twist_inverts_consistent_speeds() {
        let lay = paper();
        let v = Vector3::new(0.3, -1.2, 0.7);
        let back = lay.twist_from_hub_speeds(&lay.hub_speeds(&v));
        assert!((back - v).norm() < 1e-12);
    }

    #[test]
    fn layout_with_all_wheels_driving_radially_is_rejected() {
        // drive directions point at the centre: no wheel can make the robot turn
        let pos = [[0.2, 0.0], [0.0, 0.2], [-0.2, 0.0], [0.0, -0.2]];
        let dir = [[1.0, 0.0], [0.0, 1.0], [-1.0, 0.0], [0.0, -1.0]];
        let err = WheelLayout::<f64, 4>::new(pos, dir).unwrap_err();
        match err {
            LayoutError::Degenerate { direction, .. } => {
                assert_eq!(direction, [0.0, 0.0, 1.0], "rotation is the missing motion");
            }
            other => panic!("wrong error {other:?}"),
        }
        let msg = err.to_string();
        assert!(msg.contains("cannot produce all three motions"), "{msg}");
    }

    #[test]
    fn layout_with_parallel_wheels_is_rejected() {
        let pos = [[0.2, 0.1], [-0.2, 0.1], [0.0, -0.2]];
        let dir = [[1.0, 0.0], [1.0, 0.0], [1.0, 0.0]];
        let err = WheelLayout::<f64, 3>::new(pos, dir).unwrap_err();
        assert!(matches!(err, LayoutError::Degenerate { .. }), "{err:?}");
    }

    #[test]
    fn bad_numbers_and_too_few_wheels_are_rejected() {
        let e = WheelLayout::<f64, 2>::new([[0.1, 0.0], [0.0, 0.1]], [[0.0, 1.0], [1.0, 0.0]]);
        assert_eq!(e.unwrap_err(), LayoutError::TooFewWheels { count: 2 });
        let e = WheelLayout::<f64, 3>::new([[f64::NAN, 0.0], [0.0, 0.1], [0.1, 0.1]], [[0.0, 1.0], [1.0, 0.0], [1.0, 1.0]]);
        assert_eq!(e.unwrap_err(), LayoutError::NonFinite { wheel: 1, what: "position" });
        let e = WheelLayout::<f64, 3>::new([[0.1, 0.0], [0.0, 0.1], [0.1, 0.1]], [[0.0, 1.0], [0.0, 0.0], [1.0, 1.0]]);
        assert_eq!(e.unwrap_err(), LayoutError::ZeroDriveDirection { wheel: 2 });
    }

    #[test]
    fn f32_layout_matches_f64() {
        let l32 = WheelLayout::<f32, 4>::symmetric(0.2125, core::f32::consts::FRAC_PI_4).unwrap();
        let l64 = paper();
        for r in 0..4 {
            for col in 0..3 {
                assert!((l32.j()[(r, col)] as f64 - l64.j()[(r, col)]).abs() < 1e-6);
            }
        }
    }
}
