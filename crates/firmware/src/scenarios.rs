//! The scenarios the firmware carries. Written by `omnitrack firmware-config configs/scenarios/fig5_slip_aware.toml configs/scenarios/fig7_slip_aware_fused.toml`: do not edit.
// every number as the scenario files give it, to the last bit
#![allow(clippy::approx_constant, clippy::excessive_precision)]

use omnitrack_core::{Contact, ModelVariant, SaturationPolicy, SlipLaw, TractionModel};

#[allow(unused_imports)]
use crate::config::{Config, Ekf, Law, Path, Robot};

/// `fig5-slip-aware`: Fig. 5 circle, slip-aware controller fed the fused estimate.
pub const FIG5_SLIP_AWARE: Config = Config {
    name: "fig5-slip-aware",
    period_s: 0.001,
    robot: Robot {
        mass_kg: 20.0,
        inertia_kg_m2: 0.301,
        wheel_radius_m: 0.08,
        gear_ratio: 14.0,
        armature_resistance_ohm: 1.11,
        torque_constant_nm_per_a: 0.0364,
        back_emf_v_s_per_rad: 0.03628732702495214,
        rotor_inertia_kg_m2: 7.07e-6,
        hub_friction: 0.38,
        roller_friction: 0.21,
        wheel_positions_m: [[0.15026019100214136, 0.15026019100214133], [-0.15026019100214133, 0.15026019100214136], [-0.15026019100214139, -0.15026019100214133], [0.1502601910021413, -0.15026019100214139]],
        drive_directions: [[-0.7071067811865475, 0.7071067811865476], [-0.7071067811865476, -0.7071067811865475], [0.7071067811865475, -0.7071067811865477], [0.7071067811865477, 0.7071067811865474]],
    },
    law: Law::SlipAware {
        variant: ModelVariant::Consistent,
        kp: [42.5, 36.3, 28.7],
        kv: [15.0, 15.0, 25.0],
        ki: [0.0, 0.0, 0.0],
        observer_bandwidth_rad_s: 60.0,
        damping_memory_s: 2.0,
        traction: Some(TractionModel { contact: Contact { floor_mu: 1.5, slip_law: SlipLaw::Tanh, slip_speed_m_s: 0.05, cog_height_m: 0.12, load_transfer_time_constant_s: 0.02, roller_grip_ratio: 1.0, gravity_m_s2: 9.81 }, slip_threshold_m_s: 0.05, estimate_mu: false }),
    },
    voltage_limit_v: 24.0,
    saturation: SaturationPolicy::Clip,
    slip_threshold_m_s: 0.05,
    ekf: Some(Ekf {
        twist_sigma: [0.007, 0.007, 0.003],
        twist_sigma_per_speed: [0.12, 0.12, 0.12],
        max_consecutive_rejections: 10,
        slip_inflation: 100.0,
        pose_sigma: [0.005, 0.005, 0.005],
        gate_chi2: 16.27,
        compensate_latency: true,
    }),
    estimate_odometry_scale: true,
    start_pose: [0.0, -0.5, 0.0],
    path: Path::Circle { center_m: [0.0, 0.0], radius_m: 0.5, angular_rate_rad_s: 0.8, heading_rad: Some(0.0) },
    max_gap_s: 0.02,
    max_wheel_speed_rad_s: 1000.0,
    max_gyro_rad_s: 100.0,
    rad_per_count: 0.0002191401125550916,
};

/// `fig7-slip-aware-fused`: Fig. 7 on the slipping plant, slip-aware controller fed the fused estimate.
pub const FIG7_SLIP_AWARE_FUSED: Config = Config {
    name: "fig7-slip-aware-fused",
    period_s: 0.001,
    robot: Robot {
        mass_kg: 20.0,
        inertia_kg_m2: 0.301,
        wheel_radius_m: 0.08,
        gear_ratio: 14.0,
        armature_resistance_ohm: 1.11,
        torque_constant_nm_per_a: 0.0364,
        back_emf_v_s_per_rad: 0.03628732702495214,
        rotor_inertia_kg_m2: 7.07e-6,
        hub_friction: 0.38,
        roller_friction: 0.21,
        wheel_positions_m: [[0.15026019100214136, 0.15026019100214133], [-0.15026019100214133, 0.15026019100214136], [-0.15026019100214139, -0.15026019100214133], [0.1502601910021413, -0.15026019100214139]],
        drive_directions: [[-0.7071067811865475, 0.7071067811865476], [-0.7071067811865476, -0.7071067811865475], [0.7071067811865475, -0.7071067811865477], [0.7071067811865477, 0.7071067811865474]],
    },
    law: Law::SlipAware {
        variant: ModelVariant::Consistent,
        kp: [42.5, 36.3, 28.7],
        kv: [15.0, 15.0, 25.0],
        ki: [0.0, 0.0, 0.0],
        observer_bandwidth_rad_s: 60.0,
        damping_memory_s: 2.0,
        traction: Some(TractionModel { contact: Contact { floor_mu: 1.5, slip_law: SlipLaw::Tanh, slip_speed_m_s: 0.05, cog_height_m: 0.12, load_transfer_time_constant_s: 0.02, roller_grip_ratio: 1.0, gravity_m_s2: 9.81 }, slip_threshold_m_s: 0.05, estimate_mu: false }),
    },
    voltage_limit_v: 36.0,
    saturation: SaturationPolicy::Scale,
    slip_threshold_m_s: 0.05,
    ekf: Some(Ekf {
        twist_sigma: [0.007, 0.007, 0.003],
        twist_sigma_per_speed: [0.12, 0.12, 0.12],
        max_consecutive_rejections: 10,
        slip_inflation: 100.0,
        pose_sigma: [0.005, 0.005, 0.005],
        gate_chi2: 16.27,
        compensate_latency: true,
    }),
    estimate_odometry_scale: true,
    start_pose: [0.0, 0.0, 0.0],
    path: Path::Line { start: [0.0, 0.0, 0.0], direction_rad: 0.0, speed_m_s: 1.5, ramp_s: 1.5 },
    max_gap_s: 0.05,
    max_wheel_speed_rad_s: 1000.0,
    max_gyro_rad_s: 100.0,
    rad_per_count: 0.0002191401125550916,
};

/// Every scenario above; the first is the one a board runs.
pub const ALL: [&Config; 2] = [&FIG5_SLIP_AWARE, &FIG7_SLIP_AWARE_FUSED];
