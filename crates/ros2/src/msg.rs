//! The ROS 2 messages omnitrack speaks, field for field as their `.msg` files (Jazzy), with
//! their type names and the `ros2msg` schema text a bag carries (each with every dependency,
//! as rosbag2 writes it).
//!
//! Serialized with serde in the field order of the `.msg` file: that order is the CDR layout.

use serde::{Deserialize, Serialize};
use serde_big_array::BigArray;

/// `builtin_interfaces/Time`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
pub struct Time {
    /// Seconds.
    pub sec: i32,
    /// Nanoseconds, [0, 1e9).
    pub nanosec: u32,
}

impl Time {
    /// `t_s` seconds (clamped to what an `i32` of seconds holds; NaN as 0).
    pub fn from_s(t_s: f64) -> Self {
        let t = if t_s.is_finite() { t_s.clamp(i32::MIN as f64, i32::MAX as f64) } else { 0.0 };
        let ns = (t * 1e9).round() as i64;
        Self { sec: ns.div_euclid(1_000_000_000) as i32, nanosec: ns.rem_euclid(1_000_000_000) as u32 }
    }

    /// In seconds.
    pub fn as_s(&self) -> f64 {
        self.sec as f64 + self.nanosec as f64 * 1e-9
    }
}

/// `std_msgs/Header`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct Header {
    /// When.
    pub stamp: Time,
    /// The frame.
    pub frame_id: String,
}

/// `geometry_msgs/Vector3`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Vector3 {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
}

/// `geometry_msgs/Point`.
pub type Point = Vector3;

/// `geometry_msgs/Quaternion`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Quaternion {
    /// x.
    pub x: f64,
    /// y.
    pub y: f64,
    /// z.
    pub z: f64,
    /// w.
    pub w: f64,
}

impl Quaternion {
    /// A rotation by `yaw_rad` about z.
    pub fn yaw(yaw_rad: f64) -> Self {
        let (s, c) = (0.5 * yaw_rad).sin_cos();
        Self { x: 0.0, y: 0.0, z: s, w: c }
    }

    /// The rotation's yaw, rad.
    pub fn to_yaw(&self) -> f64 {
        (2.0 * (self.w * self.z + self.x * self.y)).atan2(1.0 - 2.0 * (self.y * self.y + self.z * self.z))
    }
}

/// `geometry_msgs/Pose`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Pose {
    /// Position.
    pub position: Point,
    /// Orientation.
    pub orientation: Quaternion,
}

/// `geometry_msgs/PoseWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseWithCovariance {
    /// The pose.
    pub pose: Pose,
    /// Row-major 6×6 over (x, y, z, rotation about x, y, z).
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `geometry_msgs/Twist`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Twist {
    /// m/s.
    pub linear: Vector3,
    /// rad/s.
    pub angular: Vector3,
}

/// `geometry_msgs/TwistStamped`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TwistStamped {
    /// Header.
    pub header: Header,
    /// The twist.
    pub twist: Twist,
}

/// `geometry_msgs/TwistWithCovariance`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TwistWithCovariance {
    /// The twist.
    pub twist: Twist,
    /// Row-major 6×6.
    #[serde(with = "BigArray")]
    pub covariance: [f64; 36],
}

/// `nav_msgs/Odometry`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Odometry {
    /// Header (the pose's frame).
    pub header: Header,
    /// The twist's frame.
    pub child_frame_id: String,
    /// Pose.
    pub pose: PoseWithCovariance,
    /// Twist, in `child_frame_id`.
    pub twist: TwistWithCovariance,
}

/// `sensor_msgs/JointState`.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct JointState {
    /// Header.
    pub header: Header,
    /// Joint names.
    pub name: Vec<String>,
    /// rad.
    pub position: Vec<f64>,
    /// rad/s.
    pub velocity: Vec<f64>,
    /// N·m.
    pub effort: Vec<f64>,
}

/// `sensor_msgs/Imu`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Imu {
    /// Header.
    pub header: Header,
    /// Orientation (none: its covariance starts with −1).
    pub orientation: Quaternion,
    /// Row-major 3×3.
    pub orientation_covariance: [f64; 9],
    /// rad/s.
    pub angular_velocity: Vector3,
    /// Row-major 3×3.
    pub angular_velocity_covariance: [f64; 9],
    /// m/s² (none: its covariance starts with −1).
    pub linear_acceleration: Vector3,
    /// Row-major 3×3.
    pub linear_acceleration_covariance: [f64; 9],
}

/// `geometry_msgs/Transform`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Transform {
    /// m.
    pub translation: Vector3,
    /// Rotation.
    pub rotation: Quaternion,
}

/// `geometry_msgs/TransformStamped`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TransformStamped {
    /// Header (the parent frame).
    pub header: Header,
    /// The child frame.
    pub child_frame_id: String,
    /// The transform.
    pub transform: Transform,
}

/// `tf2_msgs/TFMessage`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TfMessage {
    /// Transforms.
    pub transforms: Vec<TransformStamped>,
}

/// `diagnostic_msgs/KeyValue`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct KeyValue {
    /// Key.
    pub key: String,
    /// Value.
    pub value: String,
}

/// `diagnostic_msgs/DiagnosticStatus` (`level`: 0 OK, 1 WARN, 2 ERROR, 3 STALE).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticStatus {
    /// Level.
    pub level: u8,
    /// Name.
    pub name: String,
    /// What is the matter.
    pub message: String,
    /// The hardware.
    pub hardware_id: String,
    /// Values.
    pub values: Vec<KeyValue>,
}

/// `diagnostic_msgs/DiagnosticArray`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DiagnosticArray {
    /// Header.
    pub header: Header,
    /// Statuses.
    pub status: Vec<DiagnosticStatus>,
}

/// `rosgraph_msgs/Clock`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Clock {
    /// The time.
    pub clock: Time,
}

/// A message type: its package and name, and its `.msg` definition with its dependencies.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct MsgType {
    /// `geometry_msgs`.
    pub package: &'static str,
    /// `Twist`.
    pub name: &'static str,
    /// The definition, then each dependency after a `MSG:` separator.
    pub definition: &'static str,
}

impl MsgType {
    /// `geometry_msgs/msg/Twist`: the name a bag's schema and ROS 2 tools use.
    pub fn full_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }

    /// `geometry_msgs::msg::dds_::Twist_`: the DDS type name on the wire.
    pub fn dds_name(&self) -> String {
        format!("{}::msg::dds_::{}_", self.package, self.name)
    }
}

macro_rules! sep {
    ($name:literal) => {
        concat!("\n================================================================================\nMSG: ", $name, "\n")
    };
}

/// `geometry_msgs/Twist`.
pub const TWIST: MsgType = MsgType {
    package: "geometry_msgs",
    name: "Twist",
    definition: concat!("Vector3  linear\nVector3  angular\n", sep!("geometry_msgs/Vector3"), "float64 x\nfloat64 y\nfloat64 z\n"),
};

/// `geometry_msgs/TwistStamped`.
pub const TWIST_STAMPED: MsgType = MsgType {
    package: "geometry_msgs",
    name: "TwistStamped",
    definition: concat!(
        "std_msgs/Header header\nTwist twist\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n",
        sep!("geometry_msgs/Twist"),
        "Vector3  linear\nVector3  angular\n",
        sep!("geometry_msgs/Vector3"),
        "float64 x\nfloat64 y\nfloat64 z\n"
    ),
};

/// `nav_msgs/Odometry`.
pub const ODOMETRY: MsgType = MsgType {
    package: "nav_msgs",
    name: "Odometry",
    definition: concat!(
        "std_msgs/Header header\nstring child_frame_id\ngeometry_msgs/PoseWithCovariance pose\ngeometry_msgs/TwistWithCovariance twist\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n",
        sep!("geometry_msgs/PoseWithCovariance"),
        "Pose pose\nfloat64[36] covariance\n",
        sep!("geometry_msgs/Pose"),
        "Point position\nQuaternion orientation\n",
        sep!("geometry_msgs/Point"),
        "float64 x\nfloat64 y\nfloat64 z\n",
        sep!("geometry_msgs/Quaternion"),
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        sep!("geometry_msgs/TwistWithCovariance"),
        "Twist twist\nfloat64[36] covariance\n",
        sep!("geometry_msgs/Twist"),
        "Vector3  linear\nVector3  angular\n",
        sep!("geometry_msgs/Vector3"),
        "float64 x\nfloat64 y\nfloat64 z\n"
    ),
};

/// `sensor_msgs/JointState`.
pub const JOINT_STATE: MsgType = MsgType {
    package: "sensor_msgs",
    name: "JointState",
    definition: concat!(
        "std_msgs/Header header\nstring[] name\nfloat64[] position\nfloat64[] velocity\nfloat64[] effort\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n"
    ),
};

/// `sensor_msgs/Imu`.
pub const IMU: MsgType = MsgType {
    package: "sensor_msgs",
    name: "Imu",
    definition: concat!(
        "std_msgs/Header header\ngeometry_msgs/Quaternion orientation\nfloat64[9] orientation_covariance\ngeometry_msgs/Vector3 angular_velocity\nfloat64[9] angular_velocity_covariance\ngeometry_msgs/Vector3 linear_acceleration\nfloat64[9] linear_acceleration_covariance\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n",
        sep!("geometry_msgs/Quaternion"),
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n",
        sep!("geometry_msgs/Vector3"),
        "float64 x\nfloat64 y\nfloat64 z\n"
    ),
};

/// `tf2_msgs/TFMessage`.
pub const TF_MESSAGE: MsgType = MsgType {
    package: "tf2_msgs",
    name: "TFMessage",
    definition: concat!(
        "geometry_msgs/TransformStamped[] transforms\n",
        sep!("geometry_msgs/TransformStamped"),
        "std_msgs/Header header\nstring child_frame_id\nTransform transform\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n",
        sep!("geometry_msgs/Transform"),
        "Vector3 translation\nQuaternion rotation\n",
        sep!("geometry_msgs/Vector3"),
        "float64 x\nfloat64 y\nfloat64 z\n",
        sep!("geometry_msgs/Quaternion"),
        "float64 x 0\nfloat64 y 0\nfloat64 z 0\nfloat64 w 1\n"
    ),
};

/// `diagnostic_msgs/DiagnosticArray`.
pub const DIAGNOSTIC_ARRAY: MsgType = MsgType {
    package: "diagnostic_msgs",
    name: "DiagnosticArray",
    definition: concat!(
        "std_msgs/Header header\nDiagnosticStatus[] status\n",
        sep!("std_msgs/Header"),
        "builtin_interfaces/Time stamp\nstring frame_id\n",
        sep!("builtin_interfaces/Time"),
        "int32 sec\nuint32 nanosec\n",
        sep!("diagnostic_msgs/DiagnosticStatus"),
        "byte OK=0\nbyte WARN=1\nbyte ERROR=2\nbyte STALE=3\nbyte level\nstring name\nstring message\nstring hardware_id\nKeyValue[] values\n",
        sep!("diagnostic_msgs/KeyValue"),
        "string key\nstring value\n"
    ),
};

/// `rosgraph_msgs/Clock`.
pub const CLOCK: MsgType = MsgType {
    package: "rosgraph_msgs",
    name: "Clock",
    definition: concat!("builtin_interfaces/Time clock\n", sep!("builtin_interfaces/Time"), "int32 sec\nuint32 nanosec\n"),
};

/// A message as the CDR bytes ROS 2 puts on the wire and in a bag: the little-endian
/// encapsulation header `00 01 00 00`, then the fields.
pub fn to_cdr<M: Serialize>(msg: &M) -> anyhow::Result<Vec<u8>> {
    let mut out = vec![0u8, 1, 0, 0];
    out.extend(cdr_encoding::to_vec::<M, byteorder::LittleEndian>(msg).map_err(|e| anyhow::anyhow!("CDR: {e}"))?);
    Ok(out)
}

/// A message back from its CDR bytes (little-endian; the header checked).
pub fn from_cdr<M: serde::de::DeserializeOwned>(bytes: &[u8]) -> anyhow::Result<M> {
    if bytes.len() < 4 || bytes[..2] != [0, 1] {
        anyhow::bail!("not little-endian CDR (header {:02x?})", &bytes[..bytes.len().min(4)]);
    }
    let (m, _) = cdr_encoding::from_bytes::<M, byteorder::LittleEndian>(&bytes[4..]).map_err(|e| anyhow::anyhow!("CDR: {e}"))?;
    Ok(m)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_twist_is_the_bytes_ros_puts_on_the_wire() {
        // six float64s after the header, little-endian, no padding
        let t = Twist { linear: Vector3 { x: 1.0, y: -2.0, z: 0.0 }, angular: Vector3 { x: 0.0, y: 0.0, z: 0.5 } };
        let b = to_cdr(&t).unwrap();
        assert_eq!(b.len(), 4 + 48);
        assert_eq!(&b[..4], &[0, 1, 0, 0]);
        assert_eq!(&b[4..12], &1.0f64.to_le_bytes());
        assert_eq!(&b[12..20], &(-2.0f64).to_le_bytes());
        assert_eq!(&b[44..52], &0.5f64.to_le_bytes());
        assert_eq!(from_cdr::<Twist>(&b).unwrap(), t);
    }

    #[test]
    fn a_header_aligns_its_string_and_an_odometry_round_trips() {
        // Time (8 bytes), then the string's u32 length, its bytes and the NUL
        let h = Header { stamp: Time { sec: 3, nanosec: 5 }, frame_id: "odom".into() };
        let b = to_cdr(&h).unwrap();
        assert_eq!(&b[4..8], &3i32.to_le_bytes());
        assert_eq!(&b[8..12], &5u32.to_le_bytes());
        assert_eq!(&b[12..16], &5u32.to_le_bytes(), "length with the NUL");
        assert_eq!(&b[16..21], b"odom\0");
        let mut cov = [0.0; 36];
        cov[0] = 1e-4;
        cov[35] = 3e-3;
        let o = Odometry {
            header: h,
            child_frame_id: "base_link".into(),
            pose: PoseWithCovariance {
                pose: Pose { position: Vector3 { x: 1.0, y: 2.0, z: 0.0 }, orientation: Quaternion::yaw(0.3) },
                covariance: cov,
            },
            twist: TwistWithCovariance { twist: Twist::default(), covariance: cov },
        };
        let back: Odometry = from_cdr(&to_cdr(&o).unwrap()).unwrap();
        assert_eq!(back, o);
        assert!((back.pose.pose.orientation.to_yaw() - 0.3).abs() < 1e-15);
    }

    #[test]
    fn times_split_into_seconds_and_nanoseconds() {
        assert_eq!(Time::from_s(1.5), Time { sec: 1, nanosec: 500_000_000 });
        assert_eq!(Time::from_s(-0.25), Time { sec: -1, nanosec: 750_000_000 });
        assert_eq!(Time::from_s(f64::NAN), Time::default());
        assert!((Time::from_s(12.345678901).as_s() - 12.345678901).abs() < 1e-9);
    }

    #[test]
    fn every_definition_names_its_dependencies_once_each() {
        for m in [TWIST, TWIST_STAMPED, ODOMETRY, JOINT_STATE, IMU, TF_MESSAGE, DIAGNOSTIC_ARRAY, CLOCK] {
            let sections: Vec<&str> =
                m.definition.split("\n================================================================================\nMSG: ").collect();
            let mut names: Vec<&str> = sections[1..].iter().map(|s| s.lines().next().unwrap()).collect();
            let n = names.len();
            names.sort();
            names.dedup();
            assert_eq!(names.len(), n, "{}: a dependency twice", m.name);
            // every type a section uses (a capitalised or package/ name) has its section
            for s in &sections {
                for line in s.lines().skip(if std::ptr::eq(s, &sections[0]) { 0 } else { 1 }) {
                    let ty = line.split_whitespace().next().unwrap_or("");
                    let ty = ty.trim_end_matches("[]").split('[').next().unwrap();
                    let primitive = ["int32", "uint32", "float64", "string", "byte", "bool", "uint8"].contains(&ty);
                    if ty.is_empty() || primitive {
                        continue;
                    }
                    let short = ty.rsplit('/').next().unwrap();
                    assert!(names.iter().any(|n| n.ends_with(&format!("/{short}"))), "{}: {ty} has no MSG section", m.name);
                }
            }
        }
        assert_eq!(ODOMETRY.dds_name(), "nav_msgs::msg::dds_::Odometry_");
        assert_eq!(TWIST.full_name(), "geometry_msgs/msg/Twist");
    }
}
