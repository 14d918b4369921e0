//! A scenario's `[feedback]` table: what the controller is told of the robot's state.

use omnitrack_core::EkfConfig;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_sim::{EncoderConfig, FeedbackSpec, GyroConfig, PoseSensorConfig, SensorConfig};
use serde::Deserialize;

use super::{ConfigError, invalid, range_err};

#[derive(Debug, Deserialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum FeedbackKind {
    Truth,
    Odometry,
    Fused,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct FeedbackFile {
    kind: FeedbackKind,
    #[serde(default)]
    seed: u64,
    #[serde(default)]
    slip_threshold_m_s: Option<f64>,
    #[serde(default)]
    compensate_slip: bool,
    #[serde(default)]
    estimate_odometry_scale: bool,
    #[serde(default)]
    encoder: Option<EncoderConfig>,
    #[serde(default)]
    gyro: Option<GyroConfig>,
    #[serde(default)]
    pose: Option<PoseSensorConfig>,
    #[serde(default)]
    estimator: Option<EstimatorFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EstimatorFile {
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    twist_sigma: Option<[f64; 3]>,
    #[serde(default, deserialize_with = "omnitrack_sim::de::option_array")]
    twist_sigma_per_speed: Option<[f64; 3]>,
    #[serde(default)]
    max_consecutive_rejections: Option<u32>,
    #[serde(default)]
    slip_inflation: Option<f64>,
    #[serde(default)]
    gate_chi2: Option<f64>,
    #[serde(default)]
    compensate_latency: Option<bool>,
}

/// The scenario's `[feedback]` table as a spec; errors name `feedback.…`.
pub(super) fn feedback_from(fb: Option<&FeedbackFile>, f: &str) -> Result<FeedbackSpec, ConfigError> {
    let Some(fb) = fb else { return Ok(FeedbackSpec::Truth) };
    if fb.kind == FeedbackKind::Truth {
        if fb.encoder.is_some()
            || fb.gyro.is_some()
            || fb.pose.is_some()
            || fb.estimator.is_some()
            || fb.compensate_slip
            || fb.estimate_odometry_scale
        {
            return Err(invalid(
                f,
                "feedback: sensors, estimator, compensate_slip and estimate_odometry_scale belong to kind = \"odometry\" or \"fused\"",
            ));
        }
        return Ok(FeedbackSpec::Truth);
    }
    let enc = fb.encoder.as_ref().ok_or_else(|| invalid(f, "feedback: missing table [feedback.encoder] (odometry needs encoders)"))?;
    let sensors = SensorConfig { encoder: *enc, gyro: fb.gyro, pose: fb.pose, seed: fb.seed };
    sensors.validate().map_err(|e| range_err(f, "feedback", e, 1.0, e.unit))?;
    let slip_threshold_m_s = fb.slip_threshold_m_s.unwrap_or(0.05);
    check("slip_threshold_m_s", slip_threshold_m_s, "m/s", Domain::Positive).map_err(|e| range_err(f, "feedback", e, 1.0, "m/s"))?;
    match fb.kind {
        FeedbackKind::Odometry => {
            if fb.pose.is_some() || fb.estimator.is_some() || fb.estimate_odometry_scale {
                return Err(invalid(
                    f,
                    "feedback: [feedback.pose], [feedback.estimator] and estimate_odometry_scale need kind = \"fused\"; odometry uses the encoders (and a gyro, if given) alone",
                ));
            }
            Ok(FeedbackSpec::Odometry { sensors, slip_threshold_m_s, compensate_slip: fb.compensate_slip })
        }
        _ => {
            let est = fb.estimator.as_ref();
            let pose = sensors.pose.ok_or_else(|| invalid(f, "feedback: kind = \"fused\" needs a [feedback.pose] sensor"))?;
            let d = omnitrack_sim::sensing::feedback::example_ekf();
            let ekf = EkfConfig {
                // defaults: the estimator tuning of docs/ESTIMATION.md, one copy (it is the preset)
                twist_sigma: est.and_then(|e| e.twist_sigma).map_or(d.twist_sigma, Vector3::from),
                twist_sigma_per_speed: est.and_then(|e| e.twist_sigma_per_speed).map_or(d.twist_sigma_per_speed, Vector3::from),
                max_consecutive_rejections: est.and_then(|e| e.max_consecutive_rejections).unwrap_or(d.max_consecutive_rejections),
                slip_inflation: est.and_then(|e| e.slip_inflation).unwrap_or(d.slip_inflation),
                pose_sigma: Vector3::new(pose.noise_m.max(1e-6), pose.noise_m.max(1e-6), pose.noise_rad.max(1e-6)),
                gate_chi2: est.and_then(|e| e.gate_chi2).unwrap_or(d.gate_chi2),
                compensate_latency: est.and_then(|e| e.compensate_latency).unwrap_or(true),
            };
            ekf.validate().map_err(|e| range_err(f, "feedback.estimator", e, 1.0, ""))?;
            Ok(FeedbackSpec::Fused {
                sensors,
                slip_threshold_m_s,
                ekf,
                compensate_slip: fb.compensate_slip,
                estimate_odometry_scale: fb.estimate_odometry_scale,
            })
        }
    }
}
