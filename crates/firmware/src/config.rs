//! What the firmware runs, as plain numbers (SI, `f64` as the scenario files give them), and
//! the onboard loop built from them in the firmware's float type. `scenarios.rs` holds the
//! shipped ones, written by `omnitrack firmware-config` from the scenario files.

use omnitrack_core::nalgebra::Vector3;
use omnitrack_core::onboard::{Controller, Estimator, Limits, Onboard};
use omnitrack_core::{
    Circle, Command, Ctlc, CtlcGains, EkfConfig, Estimate, HeadingMode, ModelVariant, Real, Reference, RobotParams, SaturationPolicy,
    SlipAware, SlipAwareGains, StraightLine, TractionModel, Trajectory, VoltageLimit, WheelLayout,
};

/// The wheel count the firmware is built for.
pub const WHEELS: usize = 4;

/// Prediction steps of history for delayed poses: 64 periods (64 ms at 1 kHz, for the pose
/// sensor's 50 ms latency).
pub const HISTORY: usize = 64;

/// The robot's parameters and wheel geometry.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Robot {
    /// Mass, kg.
    pub mass_kg: f64,
    /// Yaw inertia about the centre of gravity, kg m².
    pub inertia_kg_m2: f64,
    /// Wheel radius, m.
    pub wheel_radius_m: f64,
    /// Motor turns per wheel turn.
    pub gear_ratio: f64,
    /// Armature resistance, Ω.
    pub armature_resistance_ohm: f64,
    /// Torque constant, N m / A.
    pub torque_constant_nm_per_a: f64,
    /// Back-EMF constant, V s / rad.
    pub back_emf_v_s_per_rad: f64,
    /// Rotor inertia at the motor shaft, kg m².
    pub rotor_inertia_kg_m2: f64,
    /// Hub friction μ_t, N m s / m at the motor shaft.
    pub hub_friction: f64,
    /// Roller friction μ_f, N m s / m at the motor shaft.
    pub roller_friction: f64,
    /// Wheel contact points, body frame, m.
    pub wheel_positions_m: [[f64; 2]; WHEELS],
    /// Hub drive directions, body frame.
    pub drive_directions: [[f64; 2]; WHEELS],
}

/// The control law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Law {
    /// The paper's CTLC.
    Ctlc {
        /// Its model.
        variant: ModelVariant,
        /// Gains per world axis, 1/s², 1/s.
        kp: [f64; 3],
        /// Derivative gains.
        kv: [f64; 3],
    },
    /// The slip-aware controller.
    SlipAware {
        /// Its model.
        variant: ModelVariant,
        /// Gains per world axis.
        kp: [f64; 3],
        /// Derivative gains.
        kv: [f64; 3],
        /// Integral gains.
        ki: [f64; 3],
        /// Disturbance observer bandwidth, rad/s.
        observer_bandwidth_rad_s: f64,
        /// Online damping memory, s.
        damping_memory_s: f64,
        /// Its model of the floor.
        traction: Option<TractionModel<f64>>,
    },
}

/// The pose filter's tuning (see [`EkfConfig`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ekf {
    /// Per-step twist standard deviation at rest: m/s, m/s, rad/s.
    pub twist_sigma: [f64; 3],
    /// Its growth per m/s of speed.
    pub twist_sigma_per_speed: [f64; 3],
    /// Refusals in a row after which a pose is applied anyway.
    pub max_consecutive_rejections: u32,
    /// Twist variance factor while slip is flagged.
    pub slip_inflation: f64,
    /// Pose measurement standard deviations: m, m, rad.
    pub pose_sigma: [f64; 3],
    /// Outlier gate, χ².
    pub gate_chi2: f64,
    /// Delayed poses applied at their own time.
    pub compensate_latency: bool,
}

/// The desired motion.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Path {
    /// Eq. (21)'s circle.
    Circle {
        /// Centre, m.
        center_m: [f64; 2],
        /// Radius, m.
        radius_m: f64,
        /// Angular rate, rad/s.
        angular_rate_rad_s: f64,
        /// A fixed heading, rad; `None`: along the path.
        heading_rad: Option<f64>,
    },
    /// A straight run with a smooth ramp.
    Line {
        /// Start pose: m, m, rad.
        start: [f64; 3],
        /// Direction of travel, rad.
        direction_rad: f64,
        /// Cruise speed, m/s.
        speed_m_s: f64,
        /// Ramp time, s.
        ramp_s: f64,
    },
}

/// One configuration of the firmware: a scenario's robot side.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Config {
    /// The scenario's name (chosen with the semihosting argument).
    pub name: &'static str,
    /// Control period, s.
    pub period_s: f64,
    /// The robot, as the controller knows it.
    pub robot: Robot,
    /// The control law.
    pub law: Law,
    /// Voltage limit, V.
    pub voltage_limit_v: f64,
    /// Saturation policy.
    pub saturation: SaturationPolicy,
    /// Odometry's slip flag threshold, m/s.
    pub slip_threshold_m_s: f64,
    /// The pose filter (`None`: odometry alone).
    pub ekf: Option<Ekf>,
    /// Estimate the odometry's scale from the pose corrections.
    pub estimate_odometry_scale: bool,
    /// Where the robot starts: m, m, rad.
    pub start_pose: [f64; 3],
    /// The desired motion.
    pub path: Path,
    /// Watchdog gap, s.
    pub max_gap_s: f64,
    /// Plausible wheel spin, rad/s.
    pub max_wheel_speed_rad_s: f64,
    /// Plausible yaw rate, rad/s.
    pub max_gyro_rad_s: f64,
    /// Wheel radians per encoder count.
    pub rad_per_count: f64,
}

/// The control law in `T`.
#[derive(Debug, Clone)]
pub enum AnyLaw<T: Real> {
    /// The CTLC.
    Ctlc(Ctlc<T, WHEELS>),
    /// The slip-aware controller.
    SlipAware(SlipAware<T, WHEELS>),
}

impl<T: Real> Controller<T, WHEELS> for AnyLaw<T> {
    #[inline]
    fn command(
        &mut self,
        t: T,
        dt: T,
        e: &Estimate<T>,
        r: &Reference<T>,
        w: &omnitrack_core::nalgebra::SVector<T, WHEELS>,
    ) -> Command<T, WHEELS> {
        match self {
            AnyLaw::Ctlc(c) => c.command(t, dt, e, r, w),
            AnyLaw::SlipAware(c) => c.command(t, dt, e, r, w),
        }
    }

    fn restart(&mut self) {
        if let AnyLaw::SlipAware(c) = self {
            c.restart();
        }
    }
}

/// The desired motion in `T`.
#[derive(Debug, Clone, Copy)]
pub enum AnyPath<T: Real> {
    /// A circle.
    Circle(Circle<T>),
    /// A straight run.
    Line(StraightLine<T>),
}

impl<T: Real> Trajectory<T> for AnyPath<T> {
    #[inline]
    fn sample(&self, t_s: T) -> Reference<T> {
        match self {
            AnyPath::Circle(c) => c.sample(t_s),
            AnyPath::Line(l) => l.sample(t_s),
        }
    }
}

/// The firmware's onboard loop in `T`.
pub type Loop<T> = Onboard<T, AnyLaw<T>, AnyPath<T>, WHEELS, HISTORY>;

/// Why a configuration cannot be built (a value out of its range, a layout that cannot move).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Invalid(pub &'static str);

fn v3<T: Real>(a: [f64; 3]) -> Vector3<T> {
    Vector3::new(T::lit(a[0]), T::lit(a[1]), T::lit(a[2]))
}

fn pairs<T: Real>(a: [[f64; 2]; WHEELS]) -> [[T; 2]; WHEELS] {
    a.map(|p| [T::lit(p[0]), T::lit(p[1])])
}

impl Config {
    /// The robot's parameters in `T`.
    pub fn params<T: Real>(&self) -> RobotParams<T> {
        let r = &self.robot;
        RobotParams {
            mass: T::lit(r.mass_kg),
            inertia_z: T::lit(r.inertia_kg_m2),
            wheel_radius: T::lit(r.wheel_radius_m),
            gear_ratio: T::lit(r.gear_ratio),
            armature_resistance: T::lit(r.armature_resistance_ohm),
            torque_constant: T::lit(r.torque_constant_nm_per_a),
            back_emf_constant: T::lit(r.back_emf_v_s_per_rad),
            rotor_inertia: T::lit(r.rotor_inertia_kg_m2),
            hub_friction: T::lit(r.hub_friction),
            roller_friction: T::lit(r.roller_friction),
        }
    }

    /// The onboard loop in `T`.
    #[inline(always)]
    pub fn build<T: Real>(&self) -> Result<Loop<T>, Invalid> {
        let params = self.params::<T>();
        let layout = WheelLayout::new(pairs(self.robot.wheel_positions_m), pairs(self.robot.drive_directions))
            .map_err(|_| Invalid("robot.wheel_positions_m: the layout cannot move in x, y and rotation"))?;
        let limit =
            VoltageLimit::new(T::lit(self.voltage_limit_v), self.saturation).map_err(|_| Invalid("voltage_limit_v: must be > 0 V"))?;
        let law = match self.law {
            Law::Ctlc { variant, kp, kv } => {
                let model = omnitrack_core::DynamicModel::new(&params, &layout, variant).map_err(|_| Invalid("robot: no model"))?;
                AnyLaw::Ctlc(Ctlc::new(model, CtlcGains { kp: v3(kp), kv: v3(kv) }, limit).map_err(|_| Invalid("law: gains"))?)
            }
            Law::SlipAware { variant, kp, kv, ki, observer_bandwidth_rad_s, damping_memory_s, traction } => {
                let gains = SlipAwareGains {
                    kp: v3(kp),
                    kv: v3(kv),
                    ki: v3(ki),
                    observer_bandwidth_rad_s: T::lit(observer_bandwidth_rad_s),
                    damping_memory_s: T::lit(damping_memory_s),
                };
                let traction = traction.map(|t| TractionModel {
                    contact: t.contact.cast(),
                    slip_threshold_m_s: T::lit(t.slip_threshold_m_s),
                    estimate_mu: t.estimate_mu,
                });
                AnyLaw::SlipAware(
                    SlipAware::new(&params, &layout, variant, gains, limit, traction)
                        .map_err(|_| Invalid("law: the slip-aware controller"))?,
                )
            }
        };
        let ekf = self.ekf.map(|e| EkfConfig {
            twist_sigma: v3(e.twist_sigma),
            twist_sigma_per_speed: v3(e.twist_sigma_per_speed),
            max_consecutive_rejections: e.max_consecutive_rejections,
            slip_inflation: T::lit(e.slip_inflation),
            pose_sigma: v3(e.pose_sigma),
            gate_chi2: T::lit(e.gate_chi2),
            compensate_latency: e.compensate_latency,
        });
        let estimator = Estimator::new(layout, params.wheel_radius, T::lit(self.slip_threshold_m_s), v3(self.start_pose), ekf)
            .map_err(|_| Invalid("estimator: a value out of its range"))?
            .with_scale_estimate(self.estimate_odometry_scale);
        let path = match self.path {
            Path::Circle { center_m, radius_m, angular_rate_rad_s, heading_rad } => {
                let heading = heading_rad.map_or(HeadingMode::AlongPath, |h| HeadingMode::Fixed(T::lit(h)));
                AnyPath::Circle(
                    Circle::new([T::lit(center_m[0]), T::lit(center_m[1])], T::lit(radius_m), T::lit(angular_rate_rad_s), heading)
                        .map_err(|_| Invalid("path: the circle"))?,
                )
            }
            Path::Line { start, direction_rad, speed_m_s, ramp_s } => AnyPath::Line(
                StraightLine::new(v3(start), T::lit(direction_rad), T::lit(speed_m_s), T::lit(ramp_s))
                    .map_err(|_| Invalid("path: the line"))?,
            ),
        };
        let limits = Limits {
            max_gap_s: T::lit(self.max_gap_s),
            max_wheel_speed_rad_s: T::lit(self.max_wheel_speed_rad_s),
            max_gyro_rad_s: T::lit(self.max_gyro_rad_s),
            rad_per_count: T::lit(self.rad_per_count),
            period_s: T::lit(self.period_s),
        };
        Ok(Onboard::new(Some(estimator), law, path, limits))
    }
}
