//! Wheel odometry: the body twist from the wheels by least squares, integrated to a pose,
//! and the least-squares residual as a slip signal (MODEL.md §7).
//!
//! The kinematics are the layout's ([`WheelLayout::twist_from_hub_speeds`]): the controller's
//! model, the plant and the odometry all use the one J.

use nalgebra::{SVector, Vector3};

use crate::error::{Domain, ParamError, check};
use crate::geometry::WheelLayout;
use crate::real::{Real, c};

/// One odometry reading.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OdometryReading<T: Real> {
    /// Body twist `V̂_R = J⁺ (R ω_w)`: m/s, m/s, rad/s.
    pub twist_body: Vector3<T>,
    /// Norm of the least-squares residual of the hub speeds, m/s: near zero while every wheel
    /// grips, large when one spins or is blocked.
    pub slip_signal_m_s: T,
    /// Whether the signal exceeds the threshold.
    pub slip: bool,
}

/// Integrates a constant body twist over `dt_s` seconds from `pose_world` along the exact
/// arc (the SE(2) exponential): exact whenever the twist is constant over the step.
#[inline]
pub fn integrate_twist<T: Real>(pose_world: &Vector3<T>, twist_body: &Vector3<T>, dt_s: T) -> Vector3<T> {
    let (vx, vy, w) = (twist_body.x, twist_body.y, twist_body.z);
    let a = w * dt_s;
    // (sin a)/w and (1 − cos a)/w, by series for small a
    let (s_over, c_over) = if a.abs() < c(1e-4) {
        (dt_s * (T::one() - a * a / c(6.0)), dt_s * a * (c::<T>(0.5) - a * a / c(24.0)))
    } else {
        let (sa, ca) = a.sincos();
        (sa / w, (T::one() - ca) / w)
    };
    let dx_b = s_over * vx - c_over * vy;
    let dy_b = c_over * vx + s_over * vy;
    let (s, co) = pose_world.z.sincos();
    Vector3::new(pose_world.x + co * dx_b - s * dy_b, pose_world.y + s * dx_b + co * dy_b, pose_world.z + a)
}

/// Wheel odometry for N wheels.
#[derive(Debug, Clone, PartialEq)]
pub struct Odometry<T: Real, const N: usize> {
    layout: WheelLayout<T, N>,
    wheel_radius_m: T,
    threshold_m_s: T,
    pose_world: Vector3<T>,
}

impl<T: Real, const N: usize> Odometry<T, N> {
    /// Odometry on `layout` with wheels of radius `wheel_radius_m` (0, +∞), flagging slip
    /// when the residual exceeds `slip_threshold_m_s` (0, +∞), starting at `pose_world`.
    pub fn new(layout: WheelLayout<T, N>, wheel_radius_m: T, slip_threshold_m_s: T, pose_world: Vector3<T>) -> Result<Self, ParamError> {
        check("wheel_radius", wheel_radius_m.as_f64(), "m", Domain::Positive)?;
        check("slip_threshold_m_s", slip_threshold_m_s.as_f64(), "m/s", Domain::Positive)?;
        Ok(Self { layout, wheel_radius_m, threshold_m_s: slip_threshold_m_s, pose_world })
    }

    /// The reading for wheel speeds `wheel_speeds_rad_s` (rad/s, at the wheel), without moving
    /// the pose.
    #[inline]
    pub fn measure(&self, wheel_speeds_rad_s: &SVector<T, N>) -> OdometryReading<T> {
        let hub = wheel_speeds_rad_s * self.wheel_radius_m;
        let twist_body = self.layout.twist_from_hub_speeds(&hub);
        let signal = self.layout.hub_speed_residual(&hub).norm_squared().root();
        OdometryReading { twist_body, slip_signal_m_s: signal, slip: signal > self.threshold_m_s }
    }

    /// The reading, and the pose advanced by its twist over `dt_s` seconds.
    #[inline]
    pub fn update(&mut self, dt_s: T, wheel_speeds_rad_s: &SVector<T, N>) -> OdometryReading<T> {
        let r = self.measure(wheel_speeds_rad_s);
        self.pose_world = integrate_twist(&self.pose_world, &r.twist_body, dt_s);
        r
    }

    /// The integrated pose, world frame.
    pub fn pose_world(&self) -> &Vector3<T> {
        &self.pose_world
    }

    /// Puts the pose somewhere (e.g. from an absolute sensor).
    pub fn reset(&mut self, pose_world: Vector3<T>) {
        self.pose_world = pose_world;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn odo() -> Odometry<f64, 4> {
        let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        Odometry::new(lay, 0.08, 0.02, Vector3::zeros()).unwrap()
    }

    fn wheel_speeds(o: &Odometry<f64, 4>, twist: Vector3<f64>) -> SVector<f64, 4> {
        o.layout.hub_speeds(&twist) / 0.08
    }

    #[test]
    fn odometry_is_exact_for_pure_x_pure_y_and_rotation() {
        for (twist, want) in [
            (Vector3::new(0.5, 0.0, 0.0), Vector3::new(1.0, 0.0, 0.0)),
            (Vector3::new(0.0, -0.25, 0.0), Vector3::new(0.0, -0.5, 0.0)),
            (Vector3::new(0.0, 0.0, 1.0), Vector3::new(0.0, 0.0, 2.0)),
        ] {
            let mut o = odo();
            let w = wheel_speeds(&o, twist);
            for _ in 0..2000 {
                let r = o.update(1e-3, &w);
                assert!((r.twist_body - twist).norm() < 1e-12);
                assert!(r.slip_signal_m_s < 1e-12 && !r.slip);
            }
            assert!((o.pose_world() - want).norm() < 1e-10, "{} vs {want}", o.pose_world());
        }
    }

    #[test]
    fn odometry_follows_a_circle_exactly_when_the_body_turns_with_it() {
        // a constant body twist (v, 0, ω) is a circle of radius v/ω: after a half turn the
        // robot is 2v/ω to the side, facing back
        let (v, w) = (0.4, 0.8);
        let mut o = odo();
        let speeds = wheel_speeds(&o, Vector3::new(v, 0.0, w));
        let n = 3927; // ≈ π/ω / 1 ms
        let dt = core::f64::consts::PI / w / n as f64;
        for _ in 0..n {
            o.update(dt, &speeds);
        }
        assert!((o.pose_world() - Vector3::new(0.0, 2.0 * v / w, core::f64::consts::PI)).norm() < 1e-10, "{}", o.pose_world());
    }

    #[test]
    fn one_spinning_wheel_raises_the_slip_signal() {
        let o = odo();
        let mut w = wheel_speeds(&o, Vector3::new(1.0, 0.0, 0.0));
        assert!(!o.measure(&w).slip);
        w[2] += 5.0; // wheel 3 spins 0.4 m/s faster than the floor
        let r = o.measure(&w);
        // the residual is the spin's component along (1, −1, 1, −1)/2: 0.4 / 2 m/s
        assert!((r.slip_signal_m_s - 0.2).abs() < 1e-12, "{}", r.slip_signal_m_s);
        assert!(r.slip);
    }

    #[test]
    fn twist_integration_matches_a_fine_euler_sum() {
        let p0 = Vector3::new(0.3, -0.1, 0.7);
        let tw = Vector3::new(0.9, -0.4, 2.5);
        let exact = integrate_twist(&p0, &tw, 0.37);
        let mut p = p0;
        let n = 200_000;
        for _ in 0..n {
            p = p + crate::frames::body_to_world(p.z, &tw) * (0.37 / n as f64);
        }
        assert!((exact - p).norm() < 1e-5, "{exact} vs {p}");
        // and the small-angle series is the same arc: against the general formula evaluated
        // in f64 at an angle where both are accurate
        for a in [0.5e-4, 0.99e-4] {
            let tw = Vector3::new(0.9, -0.4, a / 0.01);
            let series = integrate_twist(&p0, &tw, 0.01);
            let (w, dt) = (tw.z, 0.01);
            let (so, co) = ((w * dt).sin() / w, (1.0 - (w * dt).cos()) / w);
            let (dx, dy) = (so * tw.x - co * tw.y, co * tw.x + so * tw.y);
            let general = Vector3::new(p0.x + p0.z.cos() * dx - p0.z.sin() * dy, p0.y + p0.z.sin() * dx + p0.z.cos() * dy, p0.z + w * dt);
            assert!((series - general).norm() < 1e-12, "{a}: {series} vs {general}");
        }
    }
}
