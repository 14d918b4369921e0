//! What a ROS 2 mobile base publishes, made from one period of the robot: `/odom` (the
//! estimate, with the fused estimator's covariance), `/joint_states` (the wheels), `/imu` (the
//! gyro), `/tf` (`odom` → `base_link`) and `/diagnostics` (slip, saturation, the command's
//! state); for a bag also the reference and the truth.
//!
//! Frames as REP 105: `odom` is the world frame the estimate lives in, `base_link` the robot;
//! an Odometry's twist is in `base_link` (omnitrack's body twist).

use omnitrack_sim::record::sink::Frame;

use crate::msg::{
    DiagnosticArray, DiagnosticStatus, Header, Imu, JointState, KeyValue, Odometry, Pose, PoseWithCovariance, Quaternion, TfMessage, Time,
    Transform, TransformStamped, Twist, TwistWithCovariance, Vector3,
};

/// The robot as the topics name it.
#[derive(Debug, Clone, PartialEq)]
pub struct Robot {
    /// The wheels' joint names (`wheel_1` … by default).
    pub joints: Vec<String>,
    /// The gyro's noise, rad/s (its variance goes in `/imu`), if it has one.
    pub gyro_noise_rad_s: Option<f64>,
    /// The world frame of the estimate.
    pub odom_frame: String,
    /// The robot's frame.
    pub base_frame: String,
}

impl Robot {
    /// `wheels` wheels named `wheel_1` …, frames `odom` and `base_link`.
    pub fn new(wheels: usize, gyro_noise_rad_s: Option<f64>) -> Self {
        Self {
            joints: (1..=wheels).map(|i| format!("wheel_{i}")).collect(),
            gyro_noise_rad_s,
            odom_frame: "odom".into(),
            base_frame: "base_link".into(),
        }
    }

    /// For a scenario: its wheel count and its gyro, if any.
    pub fn of(s: &omnitrack_sim::Scenario) -> Self {
        let gyro = match &s.feedback {
            omnitrack_sim::FeedbackSpec::Odometry { sensors, .. } | omnitrack_sim::FeedbackSpec::Fused { sensors, .. } => {
                sensors.gyro.as_ref().map(|g| g.noise_rad_s)
            }
            omnitrack_sim::FeedbackSpec::Truth => None,
        };
        Self::new(s.robot.wheel_count(), gyro)
    }
}

/// Unused rows of a 6×6 covariance (z, roll, pitch): large, as REP 105 asks.
const UNUSED: f64 = 1e6;

/// The messages of a period; keeps the wheels' angles.
#[derive(Debug, Clone)]
pub struct Topics {
    robot: Robot,
    angles_rad: Vec<f64>,
    t_prev: Option<f64>,
}

impl Topics {
    /// For `robot`, its wheels at 0 rad.
    pub fn new(robot: Robot) -> Self {
        let n = robot.joints.len();
        Self { robot, angles_rad: vec![0.0; n], t_prev: None }
    }

    /// The robot.
    pub fn robot(&self) -> &Robot {
        &self.robot
    }

    /// Moves the wheels' angles on by the frame's spins (call once for every period).
    pub fn observe(&mut self, f: &Frame<'_>) {
        let dt = self.t_prev.map_or(0.0, |tp| (f.t_s - tp).max(0.0));
        for (a, w) in self.angles_rad.iter_mut().zip(f.wheel_speeds_rad_s) {
            *a += w * dt;
        }
        self.t_prev = Some(f.t_s);
    }

    fn header(&self, t_s: f64, frame: &str) -> Header {
        Header { stamp: Time::from_s(t_s), frame_id: frame.into() }
    }

    fn odometry_of(&self, t_s: f64, pose: [f64; 3], twist_body: [f64; 3], covariance: Option<[[f64; 3]; 3]>) -> Odometry {
        // (x, y, θ) into the 6×6 over (x, y, z, roll, pitch, yaw)
        let idx = [0usize, 1, 5];
        let mut pc = [0.0; 36];
        for (r, c) in [(2, 2), (3, 3), (4, 4)] {
            pc[6 * r + c] = UNUSED;
        }
        // the twist's spread is not estimated: unknown (0) but for the unused rows
        let tc = pc;
        if let Some(p) = covariance {
            for (i, &r) in idx.iter().enumerate() {
                for (j, &c) in idx.iter().enumerate() {
                    pc[6 * r + c] = p[i][j];
                }
            }
        }
        Odometry {
            header: self.header(t_s, &self.robot.odom_frame),
            child_frame_id: self.robot.base_frame.clone(),
            pose: PoseWithCovariance {
                pose: Pose { position: Vector3 { x: pose[0], y: pose[1], z: 0.0 }, orientation: Quaternion::yaw(pose[2]) },
                covariance: pc,
            },
            twist: TwistWithCovariance {
                twist: Twist {
                    linear: Vector3 { x: twist_body[0], y: twist_body[1], z: 0.0 },
                    angular: Vector3 { x: 0.0, y: 0.0, z: twist_body[2] },
                },
                covariance: tc,
            },
        }
    }

    /// `/odom`: the estimate, and the fused estimator's covariance.
    pub fn odometry(&self, f: &Frame<'_>) -> Odometry {
        let e = f.estimate;
        let cov =
            f.covariance.map(|p| [[p[(0, 0)], p[(0, 1)], p[(0, 2)]], [p[(1, 0)], p[(1, 1)], p[(1, 2)]], [p[(2, 0)], p[(2, 1)], p[(2, 2)]]]);
        self.odometry_of(f.t_s, e.pose_world.into(), e.twist_body.into(), cov)
    }

    /// `/omnitrack/truth`: the plant's own state.
    pub fn truth(&self, f: &Frame<'_>) -> Odometry {
        self.odometry_of(f.t_s, f.pose_world.into(), f.twist_body.into(), None)
    }

    /// `/omnitrack/reference`: where the controller was asked to be, and its twist in its own
    /// frame.
    pub fn reference(&self, f: &Frame<'_>) -> Odometry {
        let r = f.reference;
        let v = omnitrack_core::world_to_body(r.pose_world.z, &r.velocity_world);
        self.odometry_of(f.t_s, r.pose_world.into(), v.into(), None)
    }

    /// `/joint_states`: the wheels' angles and spins (as measured, with sensors).
    pub fn joint_states(&self, f: &Frame<'_>) -> JointState {
        JointState {
            header: self.header(f.t_s, &self.robot.base_frame),
            name: self.robot.joints.clone(),
            position: self.angles_rad.clone(),
            velocity: f.wheel_speeds_rad_s.to_vec(),
            effort: Vec::new(),
        }
    }

    /// `/imu`: the gyro's yaw rate (no orientation, no acceleration: covariance −1).
    pub fn imu(&self, f: &Frame<'_>) -> Imu {
        let none = [-1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let (rate, cov) = match (f.gyro_rad_s, self.robot.gyro_noise_rad_s) {
            (Some(g), noise) => {
                let v = noise.unwrap_or(0.0).powi(2);
                (g, [v, 0.0, 0.0, 0.0, v, 0.0, 0.0, 0.0, v])
            }
            (None, _) => (f.estimate.twist_body.z, none),
        };
        Imu {
            header: self.header(f.t_s, &self.robot.base_frame),
            orientation: Quaternion { x: 0.0, y: 0.0, z: 0.0, w: 1.0 },
            orientation_covariance: none,
            angular_velocity: Vector3 { x: 0.0, y: 0.0, z: rate },
            angular_velocity_covariance: cov,
            linear_acceleration: Vector3::default(),
            linear_acceleration_covariance: none,
        }
    }

    /// `/tf`: `odom` → `base_link` at the estimate.
    pub fn tf(&self, f: &Frame<'_>) -> TfMessage {
        let p = f.estimate.pose_world;
        TfMessage {
            transforms: vec![TransformStamped {
                header: self.header(f.t_s, &self.robot.odom_frame),
                child_frame_id: self.robot.base_frame.clone(),
                transform: Transform { translation: Vector3 { x: p.x, y: p.y, z: 0.0 }, rotation: Quaternion::yaw(p.z) },
            }],
        }
    }

    /// `/diagnostics`: OK, or WARN with why (slip flagged, voltages limited, commands timed
    /// out or refused); `command`: the command stream's state, for a node.
    pub fn diagnostics(&self, f: &Frame<'_>, command: Option<&str>) -> DiagnosticArray {
        let mut why = Vec::new();
        if f.slip {
            why.push("slip flagged".to_string());
        }
        if f.saturated {
            why.push("voltages at the supply's limit".to_string());
        }
        if let Some(c) = command.filter(|c| *c != "ok") {
            why.push(c.to_string());
        }
        let mut values = vec![
            KeyValue { key: "slip_signal_m_s".into(), value: format!("{:.6}", f.slip_signal_m_s) },
            KeyValue { key: "slip".into(), value: f.slip.to_string() },
            KeyValue { key: "saturated".into(), value: f.saturated.to_string() },
        ];
        for (i, u) in f.u_v.iter().enumerate() {
            values.push(KeyValue { key: format!("u{}_v", i + 1), value: format!("{u:.4}") });
        }
        if let Some(c) = command {
            values.push(KeyValue { key: "command".into(), value: c.into() });
        }
        DiagnosticArray {
            header: self.header(f.t_s, ""),
            status: vec![DiagnosticStatus {
                level: if why.is_empty() { 0 } else { 1 },
                name: "omnitrack: drive".into(),
                message: if why.is_empty() { "ok".into() } else { why.join("; ") },
                hardware_id: "omnitrack".into(),
                values,
            }],
        }
    }
}
