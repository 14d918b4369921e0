//! Pose estimation: an extended Kalman filter on the world pose (x, y, θ), driven by the
//! odometry twist (with the gyro's yaw rate when there is one), corrected by delayed
//! absolute pose measurements (an omni-vision system), robust to outliers.
//!
//! - **Latency compensation.** A pose measurement taken at `t_m` arrives later. The filter
//!   keeps the last `H` prediction steps (state, covariance, input); it applies the update
//!   at `t_m` and re-runs the predictions since, so the correction lands where it belongs.
//! - **Outliers.** An innovation whose Mahalanobis distance² exceeds a gate (χ² with 3
//!   degrees of freedom) is refused.
//! - **Slip.** While the odometry flags slip, its velocity noise is inflated: the filter
//!   trusts the wheels less and the pose sensor more.
//!
//! No allocation: the history is a fixed ring of `H` entries.

use nalgebra::{Matrix3, Vector3};

use crate::error::{Domain, ParamError, check};
use crate::frames::wrap_angle;
use crate::odometry::integrate_twist;
use crate::real::Real;
use crate::state::Estimate;

/// Noise and tuning of the filter.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EkfConfig<T: Real> {
    /// Standard deviation of each odometry twist component per step at rest: m/s, m/s,
    /// rad/s, (0, +∞).
    pub twist_sigma: Vector3<T>,
    /// Growth of that standard deviation with the translational speed, per m/s of speed
    /// (odometry errors grow with speed: slip, wheel wear, carpet), [0, +∞).
    pub twist_sigma_per_speed: Vector3<T>,
    /// After this many pose measurements in a row refused by the gate, the next one is
    /// applied anyway (the estimate, not the sensor, has gone astray); 0: never, [0, 1e6].
    pub max_consecutive_rejections: u32,
    /// Factor on the twist variance while slip is flagged, [1, +∞).
    pub slip_inflation: T,
    /// Pose measurement standard deviations: m, m, rad, (0, +∞).
    pub pose_sigma: Vector3<T>,
    /// Gate on the innovation's Mahalanobis distance², (0, +∞); 16.27 is χ²₃ at 0.999.
    pub gate_chi2: T,
    /// Whether delayed measurements are applied at their own time (true) or as if current.
    pub compensate_latency: bool,
}

impl<T: Real> EkfConfig<T> {
    /// Checks every field.
    pub fn validate(&self) -> Result<(), ParamError> {
        for i in 0..3 {
            check("twist_sigma", self.twist_sigma[i].as_f64(), "", Domain::Positive)?;
            check("pose_sigma", self.pose_sigma[i].as_f64(), "", Domain::Positive)?;
        }
        for i in 0..3 {
            check("twist_sigma_per_speed", self.twist_sigma_per_speed[i].as_f64(), "", Domain::NonNegative)?;
        }
        check("slip_inflation", self.slip_inflation.as_f64(), "", Domain::Closed { min: 1.0, max: 1e12 })?;
        check("max_consecutive_rejections", self.max_consecutive_rejections as f64, "", Domain::Closed { min: 0.0, max: 1e6 })?;
        check("gate_chi2", self.gate_chi2.as_f64(), "", Domain::Positive)?;
        Ok(())
    }
}

/// What became of a pose measurement.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum UpdateOutcome<T: Real> {
    /// Applied; the innovation's Mahalanobis distance².
    Applied(T),
    /// Refused as an outlier; its distance².
    Rejected(T),
    /// Older than the history reaches, or from the future: ignored.
    OutOfWindow,
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Step<T: Real> {
    /// Time at the end of the step, s.
    t: T,
    dt: T,
    twist: Vector3<T>,
    q_scale: T,
    /// State and covariance at the end of the step.
    x: Vector3<T>,
    p: Matrix3<T>,
}

/// The filter, with `H` prediction steps of history.
#[derive(Debug, Clone, PartialEq)]
pub struct PoseEkf<T: Real, const H: usize> {
    cfg: EkfConfig<T>,
    x: Vector3<T>,
    p: Matrix3<T>,
    t: T,
    twist: Vector3<T>,
    ring: [Step<T>; H],
    head: usize,
    len: usize,
    rejected_in_a_row: u32,
}

impl<T: Real, const H: usize> PoseEkf<T, H> {
    /// A filter at `pose_world` with covariance `p0`, at time `t0_s`.
    #[inline(always)]
    pub fn new(cfg: EkfConfig<T>, pose_world: Vector3<T>, p0: Matrix3<T>, t0_s: T) -> Result<Self, ParamError> {
        cfg.validate()?;
        let s = Step { t: t0_s, dt: T::zero(), twist: Vector3::zeros(), q_scale: T::one(), x: pose_world, p: p0 };
        Ok(Self { cfg, x: pose_world, p: p0, t: t0_s, twist: Vector3::zeros(), ring: [s; H], head: 0, len: 0, rejected_in_a_row: 0 })
    }

    /// Starts again at `pose_world` with covariance `p0`, at time `t0_s`, its history empty
    /// (the tuning kept).
    pub fn restart(&mut self, pose_world: Vector3<T>, p0: Matrix3<T>, t0_s: T) {
        let s = Step { t: t0_s, dt: T::zero(), twist: Vector3::zeros(), q_scale: T::one(), x: pose_world, p: p0 };
        (self.x, self.p, self.t, self.twist) = (pose_world, p0, t0_s, Vector3::zeros());
        self.ring = [s; H];
        (self.head, self.len, self.rejected_in_a_row) = (0, 0, 0);
    }

    /// The current estimate: pose and the last twist.
    pub fn estimate(&self) -> Estimate<T> {
        Estimate { pose_world: self.x, twist_body: self.twist }
    }

    /// The pose covariance.
    pub fn covariance(&self) -> &Matrix3<T> {
        &self.p
    }

    /// Time of the estimate, s.
    pub fn time_s(&self) -> T {
        self.t
    }

    fn sigma(&self, twist: &Vector3<T>) -> Vector3<T> {
        let speed = (twist.x * twist.x + twist.y * twist.y).root();
        self.cfg.twist_sigma + self.cfg.twist_sigma_per_speed * speed
    }

    fn propagate(x: &Vector3<T>, p: &Matrix3<T>, twist: &Vector3<T>, dt: T, q_scale: T, sigma: &Vector3<T>) -> (Vector3<T>, Matrix3<T>) {
        let (s, c) = x.z.sincos();
        let (vx, vy) = (twist.x, twist.y);
        let mut f = Matrix3::identity();
        f[(0, 2)] = -(s * vx + c * vy) * dt;
        f[(1, 2)] = (c * vx - s * vy) * dt;
        // input noise through T(θ) dt
        let g = Matrix3::new(c * dt, -s * dt, T::zero(), s * dt, c * dt, T::zero(), T::zero(), T::zero(), dt);
        let q = Matrix3::from_diagonal(&sigma.component_mul(sigma)) * q_scale;
        let x1 = integrate_twist(x, twist, dt);
        (x1, f * p * f.transpose() + g * q * g.transpose())
    }

    /// Advances by `dt_s` with the body twist `twist_body` (odometry, yaw rate from the gyro
    /// if available); `slip`: the odometry flags slip.
    pub fn predict(&mut self, dt_s: T, twist_body: &Vector3<T>, slip: bool) {
        let t = self.t + dt_s;
        self.predict_to(t, dt_s, twist_body, slip);
    }

    /// [`PoseEkf::predict`], the filter's time then set to `t_s` (the measurement's own
    /// stamp) rather than summed from the steps: in `f32` a sum of 1 ms steps drifts by
    /// milliseconds over minutes, and the delayed poses are matched to these times.
    pub fn predict_to(&mut self, t_s: T, dt_s: T, twist_body: &Vector3<T>, slip: bool) {
        let q_scale = if slip { self.cfg.slip_inflation } else { T::one() };
        let sigma = self.sigma(twist_body);
        let (x, p) = Self::propagate(&self.x, &self.p, twist_body, dt_s, q_scale, &sigma);
        self.x = x;
        self.p = p;
        self.t = t_s;
        self.twist = *twist_body;
        if H > 0 {
            self.head = (self.head + 1) % H;
            self.ring[self.head] = Step { t: self.t, dt: dt_s, twist: *twist_body, q_scale, x, p };
            self.len = (self.len + 1).min(H);
        }
    }

    fn correct(x: &mut Vector3<T>, p: &mut Matrix3<T>, z: &Vector3<T>, r: &Matrix3<T>, gate: Option<T>) -> UpdateOutcome<T> {
        let mut nu = z - *x;
        nu.z = wrap_angle(nu.z);
        let Some(gate) = gate else {
            // forced through after a run of refusals: the estimate has lost its way, so
            // widen its covariance to make this innovation plausible, then correct
            *p += Matrix3::from_diagonal(&nu.component_mul(&nu));
            return Self::correct(x, p, z, r, Some(T::max_value().unwrap_or(T::one())));
        };
        let s = *p + *r;
        let Some(s_inv) = s.try_inverse() else { return UpdateOutcome::OutOfWindow };
        let d2 = (nu.transpose() * s_inv * nu)[(0, 0)];
        if d2 > gate {
            return UpdateOutcome::Rejected(d2);
        }
        let k = *p * s_inv;
        *x += k * nu;
        x.z = wrap_angle(x.z);
        let i_k = Matrix3::identity() - k;
        // Joseph form: stays symmetric positive definite
        *p = i_k * *p * i_k.transpose() + k * r * k.transpose();
        UpdateOutcome::Applied(d2)
    }

    /// A pose measurement `pose_world` (x m, y m, θ rad) taken at `t_meas_s`.
    pub fn update_pose(&mut self, t_meas_s: T, pose_world: &Vector3<T>) -> UpdateOutcome<T> {
        let lim = self.cfg.max_consecutive_rejections;
        let forced = lim > 0 && self.rejected_in_a_row >= lim;
        let out = self.update_pose_gated(t_meas_s, pose_world, if forced { None } else { Some(self.cfg.gate_chi2) });
        match out {
            UpdateOutcome::Rejected(_) => self.rejected_in_a_row += 1,
            UpdateOutcome::Applied(_) => self.rejected_in_a_row = 0,
            UpdateOutcome::OutOfWindow => {}
        }
        out
    }

    fn update_pose_gated(&mut self, t_meas_s: T, pose_world: &Vector3<T>, gate: Option<T>) -> UpdateOutcome<T> {
        let r = Matrix3::from_diagonal(&self.cfg.pose_sigma.component_mul(&self.cfg.pose_sigma));
        if !self.cfg.compensate_latency || H == 0 || self.len == 0 || t_meas_s >= self.t {
            if t_meas_s > self.t + T::lit(1e-9) {
                return UpdateOutcome::OutOfWindow;
            }
            return Self::correct(&mut self.x, &mut self.p, pose_world, &r, gate);
        }
        // the newest stored step that ends at or before the measurement
        let mut back = None;
        for k in 0..self.len {
            let i = (self.head + H - k) % H;
            if self.ring[i].t <= t_meas_s + T::lit(1e-12) {
                back = Some(k);
                break;
            }
        }
        let Some(k) = back else { return UpdateOutcome::OutOfWindow };
        let i0 = (self.head + H - k) % H;
        let (mut x, mut p) = (self.ring[i0].x, self.ring[i0].p);
        let out = Self::correct(&mut x, &mut p, pose_world, &r, gate);
        if !matches!(out, UpdateOutcome::Applied(_)) {
            return out;
        }
        self.ring[i0].x = x;
        self.ring[i0].p = p;
        // re-run the predictions since, with their own inputs
        for j in (0..k).rev() {
            let i = (self.head + H - j) % H;
            let st = self.ring[i];
            let sigma = self.sigma(&st.twist);
            let (x1, p1) = Self::propagate(&x, &p, &st.twist, st.dt, st.q_scale, &sigma);
            x = x1;
            p = p1;
            self.ring[i].x = x;
            self.ring[i].p = p;
        }
        self.x = x;
        self.p = p;
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg(compensate: bool) -> EkfConfig<f64> {
        EkfConfig {
            twist_sigma: Vector3::new(0.01, 0.01, 0.01),
            twist_sigma_per_speed: Vector3::zeros(),
            max_consecutive_rejections: 0,
            slip_inflation: 100.0,
            pose_sigma: Vector3::new(0.01, 0.01, 0.01),
            gate_chi2: 16.27,
            compensate_latency: compensate,
        }
    }

    #[test]
    fn prediction_alone_is_odometry_and_the_covariance_grows() {
        let mut f = PoseEkf::<f64, 8>::new(cfg(true), Vector3::zeros(), Matrix3::identity() * 1e-6, 0.0).unwrap();
        for _ in 0..1000 {
            f.predict(1e-3, &Vector3::new(1.0, 0.0, 0.0), false);
        }
        assert!((f.estimate().pose_world - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!(f.covariance()[(0, 0)] > 1e-6);
    }

    #[test]
    fn a_delayed_measurement_is_applied_where_it_was_taken() {
        // the true robot moves at 1 m/s; the filter's odometry says 0.9 m/s. A measurement
        // taken at t = 0.5 s (x = 0.5) arrives at t = 0.6 s.
        let run = |compensate: bool| {
            let mut f = PoseEkf::<f64, 256>::new(cfg(compensate), Vector3::zeros(), Matrix3::identity() * 1e-2, 0.0).unwrap();
            for k in 1..=600 {
                f.predict(1e-3, &Vector3::new(0.9, 0.0, 0.0), false);
                if k == 600 {
                    f.update_pose(0.5, &Vector3::new(0.5, 0.0, 0.0));
                }
            }
            (f.estimate().pose_world.x - 0.6).abs()
        };
        let (with, without) = (run(true), run(false));
        assert!(with < 0.25 * without, "with compensation {with}, without {without}");
    }

    #[test]
    fn an_outlier_is_refused_and_does_not_move_the_estimate() {
        let mut f = PoseEkf::<f64, 16>::new(cfg(true), Vector3::zeros(), Matrix3::identity() * 1e-4, 0.0).unwrap();
        f.predict(1e-3, &Vector3::zeros(), false);
        let before = f.estimate().pose_world;
        let out = f.update_pose(1e-3, &Vector3::new(2.0, -1.0, 0.0));
        assert!(matches!(out, UpdateOutcome::Rejected(d2) if d2 > 16.27), "{out:?}");
        assert_eq!(f.estimate().pose_world, before);
    }

    #[test]
    fn a_run_of_rejections_lets_the_next_measurement_through() {
        let mut c = cfg(true);
        c.max_consecutive_rejections = 3;
        let mut f = PoseEkf::<f64, 16>::new(c, Vector3::zeros(), Matrix3::identity() * 1e-6, 0.0).unwrap();
        f.predict(1e-3, &Vector3::zeros(), false);
        // the robot was really put down elsewhere: three refusals, then the estimate follows
        for k in 0..3 {
            assert!(matches!(f.update_pose(1e-3, &Vector3::new(1.0, 0.0, 0.0)), UpdateOutcome::Rejected(_)), "{k}");
        }
        assert!(matches!(f.update_pose(1e-3, &Vector3::new(1.0, 0.0, 0.0)), UpdateOutcome::Applied(_)));
        assert!(f.estimate().pose_world.x > 0.5);
    }

    #[test]
    fn slip_makes_the_filter_trust_the_pose_sensor_more() {
        let gain = |slip: bool| {
            let mut f = PoseEkf::<f64, 16>::new(cfg(true), Vector3::zeros(), Matrix3::identity() * 1e-10, 0.0).unwrap();
            for _ in 0..50 {
                f.predict(1e-3, &Vector3::new(1.0, 0.0, 0.0), slip);
            }
            let x0 = f.estimate().pose_world.x;
            f.update_pose(0.05, &Vector3::new(x0 + 0.001, 0.0, 0.0));
            f.estimate().pose_world.x - x0
        };
        assert!(gain(true) > 2.0 * gain(false), "{} vs {}", gain(true), gain(false));
    }

    #[test]
    fn bad_tuning_is_refused() {
        let mut c = cfg(true);
        c.slip_inflation = 0.5;
        assert_eq!(PoseEkf::<f64, 4>::new(c, Vector3::zeros(), Matrix3::identity(), 0.0).unwrap_err().field, "slip_inflation");
    }
}
