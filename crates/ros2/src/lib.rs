//! omnitrack in the ROS 2 world, without ROS installed.
//!
//! - [`msg`]: the messages (geometry, nav, sensor, tf2, diagnostics, clock), their CDR and
//!   their `ros2msg` schemas.
//! - [`topics`]: what a mobile base publishes, made from one period of the robot.
//! - [`bag`]: a run as a rosbag2 MCAP bag (`omnitrack run --ros2-bag`).
//! - [`params`]: ros2_controllers' `omni_wheel_drive_controller` and `mecanum_drive_controller`
//!   parameter files to a robot's geometry and back.
//! - [`node`]: the simulated robot as a ROS 2 mobile base over DDS (`omnitrack ros2`):
//!   `/cmd_vel` in, `/odom`, `/joint_states`, `/imu`, `/tf`, `/diagnostics` and `/clock` out.

pub mod bag;
pub mod msg;
pub mod node;
pub mod params;
pub mod topics;
