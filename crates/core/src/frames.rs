//! Frames: the planar rotation `T(θ)` of eq. (2) between the body frame {R} and the world
//! frame {O}, the velocity of a point of the body, and angles wrapped to (−π, π]. Every frame
//! change in the crates goes through these.

use nalgebra::{Vector2, Vector3};

use crate::real::Real;

/// The planar rotation `T(θ)` of eq. (2): body frame {R} to world frame {O}.
///
/// `Ẋ_world = T(θ) V_body`. `theta` in radians.
#[inline]
pub fn body_to_world<T: Real>(theta: T, v_body: &Vector3<T>) -> Vector3<T> {
    let (s, c) = theta.sincos();
    rotate(c, s, v_body)
}

/// `T(θ)⁻¹`: world frame {O} to body frame {R}. `theta` in radians.
#[inline]
pub fn world_to_body<T: Real>(theta: T, v_world: &Vector3<T>) -> Vector3<T> {
    let (s, c) = theta.sincos();
    rotate(c, -s, v_world)
}

/// Rotates the planar part of `v` by the angle whose cosine and sine are `c`, `s`: the one
/// rotation every frame change here goes through.
#[inline]
pub fn rotate<T: Real>(c: T, s: T, v: &Vector3<T>) -> Vector3<T> {
    Vector3::new(c * v.x - s * v.y, s * v.x + c * v.y, v.z)
}

/// Wraps an angle to (−π, π], radians.
#[inline]
pub fn wrap_angle<T: Real>(angle: T) -> T {
    let pi = T::pi();
    let two_pi = T::two_pi();
    if angle > -pi && angle <= pi {
        return angle;
    }
    let mut a = angle - two_pi * (angle / two_pi).round();
    if a <= -pi {
        a += two_pi;
    } else if a > pi {
        a -= two_pi;
    }
    a
}

/// [`rotate`] for a planar vector: `(c x − s y, s x + c y)`.
#[inline]
pub fn rotate_planar<T: Real>(c: T, s: T, v: &Vector2<T>) -> Vector2<T> {
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

/// The velocity of the body point `r` (body frame, m) of a body moving with twist
/// `(V_x, V_y, ω)`: `(V_x − ω r_y, V_y + ω r_x)`, body frame, m/s.
#[inline]
pub fn point_velocity<T: Real>(twist_body: &Vector3<T>, r: &Vector2<T>) -> Vector2<T> {
    let v = twist_body;
    Vector2::new(v.x - v.z * r.y, v.y + v.z * r.x)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_angle_maps_into_half_open_interval() {
        let pi = core::f64::consts::PI;
        assert_eq!(wrap_angle(0.5_f64), 0.5);
        assert!((wrap_angle(3.0 * pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(-pi) - pi).abs() < 1e-12);
        assert!((wrap_angle(2.0 * pi + 0.25) - 0.25).abs() < 1e-12);
        assert!((wrap_angle(-2.0 * pi - 0.25) + 0.25).abs() < 1e-12);
        for k in -50..50 {
            let a = wrap_angle(0.37 * k as f64);
            assert!(a > -pi && a <= pi, "{a}");
        }
    }

    #[test]
    fn rotations_are_inverse_and_match_eq_2() {
        let v = Vector3::new(1.0_f64, 2.0, 0.3);
        let th = 0.7_f64;
        let w = body_to_world(th, &v);
        // eq. (2) written out
        assert!((w.x - (th.cos() * 1.0 - th.sin() * 2.0)).abs() < 1e-15);
        assert!((w.y - (th.sin() * 1.0 + th.cos() * 2.0)).abs() < 1e-15);
        assert_eq!(w.z, 0.3);
        let b = world_to_body(th, &w);
        assert!((b - v).norm() < 1e-14);
    }

    #[test]
    fn planar_rotation_and_a_points_velocity() {
        let (s, c) = 0.7_f64.sin_cos();
        let q = Vector2::new(1.0, 2.0);
        let r3 = rotate(c, s, &Vector3::new(q.x, q.y, 5.0));
        assert_eq!(rotate_planar(c, s, &q), Vector2::new(r3.x, r3.y));
        assert_eq!(rotate_planar(c, -s, &rotate_planar(c, s, &q)).map(|x| (x * 1e12).round()), q.map(|x| x * 1e12));
        // a point 0.2 m ahead of a robot turning at 2 rad/s on the spot moves sideways at 0.4 m/s
        assert_eq!(point_velocity(&Vector3::new(0.0, 0.0, 2.0), &Vector2::new(0.2, 0.0)), Vector2::new(0.0, 0.4));
        assert_eq!(point_velocity(&Vector3::new(0.5, -0.1, 0.0), &Vector2::new(0.3, 0.4)), Vector2::new(0.5, -0.1));
    }
}
