//! Simulated sensors, each seeded and deterministic: wheel encoders, a gyro, and a pose
//! sensor like an omni-directional vision system (low rate, noise, latency, dropouts,
//! occasional outliers).

use std::collections::VecDeque;

use nalgebra::{SVector, Vector3};
use omnitrack_core::ParamError;
use omnitrack_core::error::{Domain, check};
use rand_core::{Rng as _, SeedableRng};
use rand_xoshiro::Xoshiro256StarStar;

/// The sensors' seeded random numbers: xoshiro256** (`rand_xoshiro`, seeded through
/// SplitMix64), uniforms of 53 bits, normals by Box–Muller.
///
/// Box–Muller is kept by hand rather than `rand_distr`'s ziggurat: it is ten lines, exact, and
/// keeps every seeded figure written in docs/ and pinned by tests (the ziggurat draws a
/// different sequence from the same generator).
#[derive(Debug, Clone, PartialEq)]
pub struct Rng {
    inner: Xoshiro256StarStar,
    spare: Option<f64>,
}

impl Rng {
    /// A generator whose whole sequence follows from `seed`.
    pub fn new(seed: u64) -> Self {
        Self { inner: Xoshiro256StarStar::seed_from_u64(seed), spare: None }
    }

    fn next_u64(&mut self) -> u64 {
        self.inner.next_u64()
    }

    /// Uniform in [0, 1).
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }

    /// Standard normal (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        if let Some(v) = self.spare.take() {
            return v;
        }
        let u1 = self.uniform().max(1e-300);
        let u2 = self.uniform();
        let r = (-2.0 * u1.ln()).sqrt();
        let (s, c) = (std::f64::consts::TAU * u2).sin_cos();
        self.spare = Some(r * s);
        r * c
    }
}

/// Incremental wheel encoders on the motor shafts.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct EncoderConfig {
    /// Lines per motor revolution, [1, 1e7].
    pub counts_per_motor_rev: f64,
    /// Quadrature decoding: four counts per line (default true).
    #[serde(default = "yes")]
    pub quadrature: bool,
}

impl EncoderConfig {
    /// Wheel radians per count behind a gear of `gear_ratio` (motor turns per wheel turn): the
    /// one conversion the simulated encoders and the bridge's count columns share.
    pub fn wheel_rad_per_count(&self, gear_ratio: f64) -> f64 {
        let per_line = if self.quadrature { 4.0 } else { 1.0 };
        std::f64::consts::TAU / (self.counts_per_motor_rev * per_line) / gear_ratio
    }
}

fn yes() -> bool {
    true
}

/// A rate gyro about the vertical axis.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct GyroConfig {
    /// White noise per sample, rad/s, [0, 10].
    pub noise_rad_s: f64,
    /// Constant bias, rad/s, [−1, 1] (default 0).
    #[serde(default)]
    pub bias_rad_s: f64,
}

/// An absolute pose sensor (omni-vision). Options absent from a file are 0.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(deny_unknown_fields)]
pub struct PoseSensorConfig {
    /// Measurements per second, (0, 1000].
    pub rate_hz: f64,
    /// Position noise per axis, m, [0, 10].
    pub noise_m: f64,
    /// Heading noise, rad, [0, π].
    pub noise_rad: f64,
    /// Delay from taking a measurement to its arrival, s, [0, 1].
    #[serde(default)]
    pub latency_s: f64,
    /// Probability that a measurement is lost, [0, 1].
    #[serde(default)]
    pub dropout: f64,
    /// Probability that a measurement is an outlier, [0, 1].
    #[serde(default)]
    pub outlier_probability: f64,
    /// Size of an outlier's position error, m, [0, 100].
    #[serde(default)]
    pub outlier_m: f64,
}

/// Which sensors a run has.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SensorConfig {
    /// Encoders (always: odometry needs them).
    pub encoder: EncoderConfig,
    /// A gyro, if fitted.
    pub gyro: Option<GyroConfig>,
    /// A pose sensor, if fitted.
    pub pose: Option<PoseSensorConfig>,
    /// Seed of every random draw.
    pub seed: u64,
}

impl SensorConfig {
    /// Checks every field; errors name `encoder.…`, `gyro.…` or `pose.…`.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("encoder.counts_per_motor_rev", self.encoder.counts_per_motor_rev, "", Domain::Closed { min: 1.0, max: 1e7 })?;
        if let Some(g) = &self.gyro {
            check("gyro.noise_rad_s", g.noise_rad_s, "rad/s", Domain::Closed { min: 0.0, max: 10.0 })?;
            check("gyro.bias_rad_s", g.bias_rad_s, "rad/s", Domain::Closed { min: -1.0, max: 1.0 })?;
        }
        if let Some(p) = &self.pose {
            check("pose.rate_hz", p.rate_hz, "Hz", Domain::Closed { min: 1e-3, max: 1000.0 })?;
            check("pose.noise_m", p.noise_m, "m", Domain::Closed { min: 0.0, max: 10.0 })?;
            check("pose.noise_rad", p.noise_rad, "rad", Domain::Closed { min: 0.0, max: std::f64::consts::PI })?;
            check("pose.latency_s", p.latency_s, "s", Domain::Closed { min: 0.0, max: 1.0 })?;
            check("pose.dropout", p.dropout, "", Domain::Closed { min: 0.0, max: 1.0 })?;
            check("pose.outlier_probability", p.outlier_probability, "", Domain::Closed { min: 0.0, max: 1.0 })?;
            check("pose.outlier_m", p.outlier_m, "m", Domain::Closed { min: 0.0, max: 100.0 })?;
        }
        Ok(())
    }
}

/// What the sensors give at one control sample.
#[derive(Debug, Clone, PartialEq)]
pub struct Measurements<const N: usize> {
    /// Time, s.
    pub t_s: f64,
    /// Encoder counts (motor shaft), since the start.
    pub counts: [i64; N],
    /// Wheel spins from the count differences over the period, rad/s.
    pub wheel_speeds_rad_s: SVector<f64, N>,
    /// Gyro yaw rate, rad/s.
    pub gyro_rad_s: Option<f64>,
    /// Pose measurements arriving now: (time taken, pose x m, y m, θ rad).
    pub poses: Vec<(f64, Vector3<f64>)>,
}

impl<const N: usize> Measurements<N> {
    /// As one row of the measurement schema ([`omnitrack_core::onboard::columns`]): the spins,
    /// the gyro, the newest pose if several arrived.
    pub fn reading(&self) -> omnitrack_core::onboard::columns::Reading<f64, N> {
        omnitrack_core::onboard::columns::Reading {
            t_s: self.t_s,
            wheels: omnitrack_core::onboard::Wheels::Speeds(self.wheel_speeds_rad_s),
            gyro_rad_s: self.gyro_rad_s,
            pose: self.poses.last().copied(),
        }
    }
}

/// The sensors of one robot over a run.
#[derive(Debug, Clone)]
pub struct SensorSuite<const N: usize> {
    cfg: SensorConfig,
    gear_ratio: f64,
    rng: Rng,
    angle_motor: [f64; N],
    last_counts: [i64; N],
    last_wheel_speed: SVector<f64, N>,
    t_last: Option<f64>,
    next_pose_s: f64,
    in_flight: VecDeque<(f64, f64, Vector3<f64>)>,
}

impl<const N: usize> SensorSuite<N> {
    /// Sensors with `cfg`, for motors geared `gear_ratio` to the wheels.
    pub fn new(cfg: SensorConfig, gear_ratio: f64) -> Result<Self, ParamError> {
        cfg.validate()?;
        Ok(Self {
            cfg,
            gear_ratio,
            rng: Rng::new(cfg.seed),
            angle_motor: [0.0; N],
            last_counts: [0; N],
            last_wheel_speed: SVector::zeros(),
            t_last: None,
            next_pose_s: 0.0,
            in_flight: VecDeque::new(),
        })
    }

    /// Radians of wheel per encoder count.
    pub fn wheel_rad_per_count(&self) -> f64 {
        self.cfg.encoder.wheel_rad_per_count(self.gear_ratio)
    }

    /// Samples every sensor at `t_s` for the true pose, twist and wheel spins. The encoder
    /// angles advance by the trapezoid of the wheel spins since the last sample.
    pub fn sample(
        &mut self,
        t_s: f64,
        pose_world: &Vector3<f64>,
        twist_body: &Vector3<f64>,
        wheel_speeds: &SVector<f64, N>,
    ) -> Measurements<N> {
        let dt = self.t_last.map_or(0.0, |t0| t_s - t0);
        let k = 1.0 / self.wheel_rad_per_count();
        let mut counts = [0i64; N];
        let mut speeds = SVector::<f64, N>::zeros();
        for i in 0..N {
            self.angle_motor[i] += 0.5 * (wheel_speeds[i] + self.last_wheel_speed[i]) * dt;
            counts[i] = (self.angle_motor[i] * k).floor() as i64;
            if dt > 0.0 {
                speeds[i] = (counts[i] - self.last_counts[i]) as f64 / k / dt;
            }
        }
        self.last_counts = counts;
        self.last_wheel_speed = *wheel_speeds;
        self.t_last = Some(t_s);
        let gyro = self.cfg.gyro.map(|g| twist_body.z + g.bias_rad_s + g.noise_rad_s * self.rng.normal());
        let mut poses = Vec::new();
        if let Some(p) = self.cfg.pose {
            while t_s + 1e-12 >= self.next_pose_s {
                // the camera fires on the control clock: at the first sample at or after its
                // schedule, seeing the pose of that instant
                let taken = t_s;
                self.next_pose_s += 1.0 / p.rate_hz;
                let lost = self.rng.uniform() < p.dropout;
                let outlier = self.rng.uniform() < p.outlier_probability;
                let mut z = *pose_world
                    + Vector3::new(p.noise_m * self.rng.normal(), p.noise_m * self.rng.normal(), p.noise_rad * self.rng.normal());
                if outlier {
                    let a = std::f64::consts::TAU * self.rng.uniform();
                    z += Vector3::new(p.outlier_m * a.cos(), p.outlier_m * a.sin(), 0.0);
                }
                if !lost {
                    self.in_flight.push_back((taken + p.latency_s, taken, z));
                }
            }
            while let Some(&(arrive, taken, z)) = self.in_flight.front() {
                if arrive > t_s + 1e-12 {
                    break;
                }
                self.in_flight.pop_front();
                poses.push((taken, z));
            }
        }
        Measurements { t_s, counts, wheel_speeds_rad_s: speeds, gyro_rad_s: gyro, poses }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cfg() -> SensorConfig {
        // the shipped fused scenario's sensors, at 50 Hz with no losses, for exact counting
        let mut c = crate::sensing::spec::example_sensors(7);
        c.pose = c.pose.map(|p| PoseSensorConfig { rate_hz: 50.0, latency_s: 0.04, dropout: 0.0, outlier_probability: 0.0, ..p });
        c
    }

    #[test]
    fn rng_is_seeded_and_normal_has_unit_variance() {
        let (mut a, mut b) = (Rng::new(3), Rng::new(3));
        assert_eq!(a.uniform(), b.uniform());
        let n = 200_000;
        let xs: Vec<f64> = (0..n).map(|_| a.normal()).collect();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n as f64;
        assert!(mean.abs() < 0.01 && (var - 1.0).abs() < 0.01, "{mean} {var}");
    }

    #[test]
    fn encoders_count_the_wheel_angle_and_give_the_speed() {
        let mut s = SensorSuite::<4>::new(cfg(), 14.0).unwrap();
        let w = SVector::<f64, 4>::new(10.0, -5.0, 0.0, 2.5);
        let mut m = s.sample(0.0, &Vector3::zeros(), &Vector3::zeros(), &w);
        for k in 1..=1000 {
            m = s.sample(k as f64 * 1e-3, &Vector3::zeros(), &Vector3::zeros(), &w);
        }
        let q = s.wheel_rad_per_count();
        // 1 s at 10 rad/s is 10 rad of wheel: floor(10 / q) counts
        assert_eq!(m.counts[0], (10.0 / q).floor() as i64);
        for i in 0..4 {
            assert!((m.wheel_speeds_rad_s[i] - w[i]).abs() <= q / 1e-3 + 1e-9, "wheel {i}: {}", m.wheel_speeds_rad_s[i]);
        }
    }

    #[test]
    fn pose_measurements_arrive_late_at_their_rate() {
        let mut s = SensorSuite::<4>::new(cfg(), 14.0).unwrap();
        let mut got = Vec::new();
        for k in 0..=1000 {
            let t = k as f64 * 1e-3;
            let m = s.sample(t, &Vector3::new(t, 0.0, 0.0), &Vector3::zeros(), &SVector::zeros());
            for (taken, z) in m.poses {
                got.push((t, taken, z));
            }
        }
        assert_eq!(got.len(), 49, "50 Hz over 1 s, the last ones still in flight");
        for (arrived, taken, z) in &got {
            assert!((arrived - taken - 0.04).abs() < 1.5e-3);
            assert!((z.x - taken).abs() < 0.06);
        }
    }

    #[test]
    fn bad_sensor_configs_are_refused() {
        let mut c = cfg();
        c.pose.as_mut().unwrap().dropout = 1.5;
        assert_eq!(c.validate().unwrap_err().field, "pose.dropout");
        let mut c = cfg();
        c.encoder.counts_per_motor_rev = 0.0;
        assert_eq!(c.validate().unwrap_err().field, "encoder.counts_per_motor_rev");
    }
}
