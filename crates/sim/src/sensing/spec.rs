//! What a scenario's controller is shown, as a spec: [`FeedbackSpec`], the `[feedback]` table
//! of a scenario file, its rules, and the shipped sensors and estimator tuning.
//!
//! The file is flat (`seed`, `encoder`, `gyro`, `pose`, `estimator` side by side under
//! `kind`), the runtime type groups them (the [`SensorConfig`] the bridge, the firmware and
//! ROS 2 share; the filter's [`EkfConfig`], whose pose noise is the pose sensor's). serde's
//! `flatten` cannot be combined with `deny_unknown_fields`, so this private shape reads and
//! writes the table, and [`FeedbackSpec`] converts through it (`#[serde(from, into)]`). A key
//! of another kind (`pose` under `kind = "odometry"`) is an unknown field of this kind.

use nalgebra::Vector3;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::{EkfConfig, ParamError};
use serde::{Deserialize, Serialize};

use crate::sensing::sensors::{EncoderConfig, GyroConfig, PoseSensorConfig, SensorConfig};

/// The sensors of `configs/scenarios/fig5_fused.toml`: 512-line quadrature encoders, a gyro
/// (2 mrad/s noise, 0.5 mrad/s bias) and an omni-vision pose sensor (30 Hz, 5 mm / 5 mrad,
/// 50 ms latency, 5 % dropouts, 1 % outliers of 0.5 m).
pub fn example_sensors(seed: u64) -> SensorConfig {
    SensorConfig {
        encoder: EncoderConfig { counts_per_motor_rev: 512.0, quadrature: true },
        gyro: Some(GyroConfig { noise_rad_s: 0.002, bias_rad_s: 0.0005 }),
        pose: Some(PoseSensorConfig {
            rate_hz: 30.0,
            noise_m: 0.005,
            noise_rad: 0.005,
            latency_s: 0.05,
            dropout: 0.05,
            outlier_probability: 0.01,
            outlier_m: 0.5,
        }),
        seed,
    }
}

/// The estimator tuning of `configs/scenarios/fig5_fused.toml` (docs/ESTIMATION.md).
pub fn example_ekf() -> EkfConfig<f64> {
    EkfConfig {
        twist_sigma: Vector3::new(0.01, 0.01, 0.003),
        twist_sigma_per_speed: Vector3::new(0.15, 0.15, 0.15),
        max_consecutive_rejections: 10,
        slip_inflation: 100.0,
        pose_sigma: Vector3::new(0.005, 0.005, 0.005),
        gate_chi2: 16.27,
        compensate_latency: true,
    }
}

/// Fused feedback with [`example_sensors`] and [`example_ekf`], slip flagged at 0.05 m/s.
pub fn example_fused(seed: u64) -> FeedbackSpec {
    FeedbackSpec::Fused {
        sensors: example_sensors(seed),
        slip_threshold_m_s: 0.05,
        ekf: example_ekf(),
        compensate_slip: false,
        estimate_odometry_scale: false,
    }
}

/// Which feedback a scenario uses: a scenario's `[feedback]` table, `kind = "truth"`,
/// `"odometry"` or `"fused"` (read and written as the file has it, flat; the keys of one kind
/// are unknown to another). Check it with [`FeedbackSpec::validate`].
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize, serde::Serialize)]
#[serde(from = "FeedbackTable", into = "FeedbackTable")]
pub enum FeedbackSpec {
    /// The plant's true state.
    Truth,
    /// Encoders → odometry twist, integrated to a pose.
    Odometry {
        /// Sensors.
        sensors: SensorConfig,
        /// Slip flag threshold on the odometry residual, m/s.
        slip_threshold_m_s: f64,
        /// Take the traction slip predicted from the applied voltages out of the wheel speeds
        /// ([`omnitrack_core::SlipCompensation`]; needs the robot's `[contact]` table).
        compensate_slip: bool,
    },
    /// Odometry, gyro and delayed pose measurements fused by [`omnitrack_core::PoseEkf`].
    Fused {
        /// Sensors.
        sensors: SensorConfig,
        /// Slip flag threshold on the odometry residual, m/s.
        slip_threshold_m_s: f64,
        /// The filter's tuning.
        ekf: EkfConfig<f64>,
        /// As for [`FeedbackSpec::Odometry`].
        compensate_slip: bool,
        /// Estimate the odometry's translational scale from the pose sensor's corrections
        /// (wheels that run ahead of the floor by the traction slip read too fast).
        estimate_odometry_scale: bool,
    },
}

impl FeedbackSpec {
    /// Checks every field; errors name the table's keys (`encoder.…`, `pose.…`,
    /// `slip_threshold_m_s`, `estimator.…`).
    pub fn validate(&self) -> Result<(), ParamError> {
        let (sensors, threshold) = match self {
            FeedbackSpec::Truth => return Ok(()),
            FeedbackSpec::Odometry { sensors, slip_threshold_m_s, .. } => (sensors, *slip_threshold_m_s),
            FeedbackSpec::Fused { sensors, slip_threshold_m_s, .. } => (sensors, *slip_threshold_m_s),
        };
        sensors.validate()?;
        check("slip_threshold_m_s", threshold, "m/s", Domain::Positive)?;
        if let FeedbackSpec::Fused { sensors, ekf, .. } = self {
            if sensors.pose.is_none() {
                return Err(ParamError {
                    field: "pose.rate_hz",
                    value: 0.0,
                    unit: "Hz",
                    domain: Domain::Closed { min: 1e-3, max: 1000.0 },
                });
            }
            ekf.validate().map_err(|e| ParamError { field: in_estimator(e.field), ..e })?;
        }
        Ok(())
    }
}

/// An [`EkfConfig`] field's key in the `[feedback.estimator]` table.
fn in_estimator(field: &'static str) -> &'static str {
    match field {
        "twist_sigma" => "estimator.twist_sigma",
        "twist_sigma_per_speed" => "estimator.twist_sigma_per_speed",
        "slip_inflation" => "estimator.slip_inflation",
        "max_consecutive_rejections" => "estimator.max_consecutive_rejections",
        "gate_chi2" => "estimator.gate_chi2",
        // the pose noise is the pose sensor's
        "pose_sigma" => "pose.noise_m",
        other => other,
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum FeedbackTable {
    Truth {},
    Odometry {
        #[serde(default)]
        seed: u64,
        #[serde(default = "slip_threshold")]
        slip_threshold_m_s: f64,
        #[serde(default)]
        compensate_slip: bool,
        encoder: EncoderConfig,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        gyro: Option<GyroConfig>,
    },
    Fused {
        #[serde(default)]
        seed: u64,
        #[serde(default = "slip_threshold")]
        slip_threshold_m_s: f64,
        #[serde(default)]
        compensate_slip: bool,
        #[serde(default)]
        estimate_odometry_scale: bool,
        encoder: EncoderConfig,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        gyro: Option<GyroConfig>,
        pose: PoseSensorConfig,
        #[serde(default)]
        estimator: EstimatorTable,
    },
}

/// The default slip flag threshold on the odometry residual, m/s.
fn slip_threshold() -> f64 {
    0.05
}

/// `[feedback.estimator]`: the fused filter's tuning; what is absent is the tuning of
/// docs/ESTIMATION.md ([`example_ekf`]), and the pose noise is the pose sensor's.
#[derive(Debug, Clone, Copy, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct EstimatorTable {
    #[serde(default = "twist_sigma", with = "vector3")]
    twist_sigma: Vector3<f64>,
    #[serde(default = "twist_sigma_per_speed", with = "vector3")]
    twist_sigma_per_speed: Vector3<f64>,
    #[serde(default = "max_consecutive_rejections")]
    max_consecutive_rejections: u32,
    #[serde(default = "slip_inflation")]
    slip_inflation: f64,
    #[serde(default = "gate_chi2")]
    gate_chi2: f64,
    #[serde(default = "yes")]
    compensate_latency: bool,
}

fn twist_sigma() -> Vector3<f64> {
    example_ekf().twist_sigma
}
fn twist_sigma_per_speed() -> Vector3<f64> {
    example_ekf().twist_sigma_per_speed
}
fn max_consecutive_rejections() -> u32 {
    example_ekf().max_consecutive_rejections
}
fn slip_inflation() -> f64 {
    example_ekf().slip_inflation
}
fn gate_chi2() -> f64 {
    example_ekf().gate_chi2
}
fn yes() -> bool {
    true
}

impl Default for EstimatorTable {
    fn default() -> Self {
        EstimatorTable::from(example_ekf())
    }
}

impl From<EkfConfig<f64>> for EstimatorTable {
    fn from(e: EkfConfig<f64>) -> Self {
        EstimatorTable {
            twist_sigma: e.twist_sigma,
            twist_sigma_per_speed: e.twist_sigma_per_speed,
            max_consecutive_rejections: e.max_consecutive_rejections,
            slip_inflation: e.slip_inflation,
            gate_chi2: e.gate_chi2,
            compensate_latency: e.compensate_latency,
        }
    }
}

impl EstimatorTable {
    /// The filter's tuning, the pose measurement noise that of `pose` (at least 1e-6, so the
    /// filter's covariance stays invertible for a perfect sensor).
    fn ekf(self, pose: &PoseSensorConfig) -> EkfConfig<f64> {
        let (m, rad) = (pose.noise_m.max(1e-6), pose.noise_rad.max(1e-6));
        EkfConfig {
            twist_sigma: self.twist_sigma,
            twist_sigma_per_speed: self.twist_sigma_per_speed,
            max_consecutive_rejections: self.max_consecutive_rejections,
            slip_inflation: self.slip_inflation,
            pose_sigma: Vector3::new(m, m, rad),
            gate_chi2: self.gate_chi2,
            compensate_latency: self.compensate_latency,
        }
    }
}

/// A `Vector3` as an array of exactly three numbers.
mod vector3 {
    use nalgebra::Vector3;
    use serde::{Deserializer, Serializer};

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<Vector3<f64>, D::Error> {
        crate::de::array::<D, 3>(d).map(Vector3::from)
    }

    pub fn serialize<S: Serializer>(v: &Vector3<f64>, s: S) -> Result<S::Ok, S::Error> {
        serde::Serialize::serialize(&[v.x, v.y, v.z], s)
    }
}

impl From<FeedbackTable> for FeedbackSpec {
    fn from(t: FeedbackTable) -> Self {
        match t {
            FeedbackTable::Truth {} => FeedbackSpec::Truth,
            FeedbackTable::Odometry { seed, slip_threshold_m_s, compensate_slip, encoder, gyro } => {
                FeedbackSpec::Odometry { sensors: SensorConfig { encoder, gyro, pose: None, seed }, slip_threshold_m_s, compensate_slip }
            }
            FeedbackTable::Fused { seed, slip_threshold_m_s, compensate_slip, estimate_odometry_scale, encoder, gyro, pose, estimator } => {
                FeedbackSpec::Fused {
                    sensors: SensorConfig { encoder, gyro, pose: Some(pose), seed },
                    slip_threshold_m_s,
                    ekf: estimator.ekf(&pose),
                    compensate_slip,
                    estimate_odometry_scale,
                }
            }
        }
    }
}

impl From<FeedbackSpec> for FeedbackTable {
    /// The table of `f`. Lossy where the file cannot say what the type can: odometry's pose
    /// sensor (unused) and a fused filter's pose noise other than the sensor's. A fused spec
    /// without a pose sensor, which [`FeedbackSpec::validate`] refuses, is written with one
    /// of rate 0, which reading it back refuses too.
    fn from(f: FeedbackSpec) -> Self {
        match f {
            FeedbackSpec::Truth => FeedbackTable::Truth {},
            FeedbackSpec::Odometry { sensors, slip_threshold_m_s, compensate_slip } => FeedbackTable::Odometry {
                seed: sensors.seed,
                slip_threshold_m_s,
                compensate_slip,
                encoder: sensors.encoder,
                gyro: sensors.gyro,
            },
            FeedbackSpec::Fused { sensors, slip_threshold_m_s, ekf, compensate_slip, estimate_odometry_scale } => FeedbackTable::Fused {
                seed: sensors.seed,
                slip_threshold_m_s,
                compensate_slip,
                estimate_odometry_scale,
                encoder: sensors.encoder,
                gyro: sensors.gyro,
                pose: sensors.pose.unwrap_or(PoseSensorConfig {
                    rate_hz: 0.0,
                    noise_m: 0.0,
                    noise_rad: 0.0,
                    latency_s: 0.0,
                    dropout: 0.0,
                    outlier_probability: 0.0,
                    outlier_m: 0.0,
                }),
                estimator: ekf.into(),
            },
        }
    }
}
