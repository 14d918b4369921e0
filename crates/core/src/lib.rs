//! # omnitrack-core
//!
//! The model and the controller of an omnidirectional mobile robot (OMR), after Huang, Cao and
//! Leng, "The path-tracking controller based on dynamic model with slip for one four-wheeled
//! OMR" (Industrial Robot 37/2, 2010), with the errata of `MODEL.md` applied.
//!
//! This crate is `#![no_std]` and never allocates, so the same code runs in the simulator and
//! on a robot's microcontroller. It is generic over the float type ([`Real`]: `f32` or `f64`)
//! and over the number of wheels (a const generic `N`).
//!
//! The pieces, each in its own module:
//! - [`geometry`]: where the wheels are and which way they drive; the matrices J, H, H_F.
//! - [`params`]: the robot's physical parameters, with units and validation.
//! - [`model`]: the dynamic model `G V̇ + E V + m ω (−V_y, V_x, 0)ᵀ = H' U` in its three
//!   variants (`no-slip`, `paper`, `consistent`).
//! - [`allocation`]: minimum-norm voltage allocation and the voltage limit.
//! - [`drive`]: one wheel's motor, gear and friction referred to its contact point; the
//!   model sums it, the slipping plant and the slip-aware controller use it per wheel.
//! - [`contact`]: normal loads with load transfer and lift-off; the traction law and its
//!   inverse (slip-compensated odometry).
//! - [`ctlc`]: the computed-torque-like controller (CTLC) of eq. (18)–(20), exact form.
//! - [`slip_aware`]: the slip-aware controller: reference-twist feedforward, a disturbance
//!   observer, traction-aware allocation, slip detection, online damping and μ estimates.
//! - [`state`]: the robot's state as the controllers and trajectories see it (true or
//!   estimated).
//! - [`trajectory`]: desired motions (circle of eq. (21), straight line with a ramp).
//! - [`twist`]: a reference driven by commanded body twists (`/cmd_vel`), with acceleration
//!   limits, a command timeout and a leash to the estimate.
//! - [`estimator`], [`odometry`]: the pose EKF with its delay buffer; wheel odometry with its
//!   slip signal.
//! - [`onboard`]: the robot's whole control period (checks, watchdog, estimate, control),
//!   the one the simulator, the bridge and the firmware drive.
//! - [`plan`]: the feasible set, time-scaled paths, point-to-point moves, the replanner.
//! - [`frames`]: the rotation between the body and world frames, a body point's velocity,
//!   angles wrapped.
//! - [`error`], [`real`]: parameter ranges and their errors; the float type (`f32`, `f64`).
//!
//! Units are SI everywhere: m, s, rad, kg, N, V, A. Poses and their derivatives are in the
//! world frame {O}; twists named `*_body` are in the body frame {R}.
#![no_std]
#![warn(missing_docs)]
#![forbid(unsafe_code)]

#[cfg(test)]
extern crate std;

/// docs/CORE.md's Rust examples, compiled and run as doctests.
#[cfg(doctest)]
#[doc = include_str!("../../../docs/CORE.md")]
pub struct ReadmeDoctests;

pub mod allocation;
pub mod contact;
pub mod ctlc;
pub mod drive;
pub mod error;
pub mod estimator;
pub mod frames;
pub mod geometry;
pub mod model;
pub mod odometry;
pub mod onboard;
pub mod params;
pub mod plan;
pub mod real;
pub mod slip_aware;
pub mod state;
pub mod trajectory;
pub mod twist;

pub use allocation::{SaturationPolicy, VoltageLimit};
pub use contact::{Contact, FrictionEllipse, LoadSplit, SlipCompensation, SlipLaw};
pub use ctlc::{Command, Ctlc, CtlcGains, FeedforwardForm};
pub use drive::{Armature, ArmatureState, Drive};
pub use error::{Domain, ParamError};
pub use estimator::{EkfConfig, PoseEkf, UpdateOutcome};
pub use frames::{body_to_world, point_velocity, rotate, rotate_planar, world_to_body, wrap_angle};
pub use geometry::{LayoutError, WheelLayout};
pub use model::{DynamicModel, ModelVariant};
pub use odometry::{Odometry, OdometryReading, integrate_twist};
pub use onboard::{Estimator, Onboard};
pub use params::RobotParams;
pub use plan::{BangBang1d, Ends, Feasibility, FeasibleSet, MotionLimits, PlanError, PointToPoint, TimeScaling, Timed};
pub use real::Real;
pub use slip_aware::{SlipAware, SlipAwareGains, TractionModel};
pub use state::Estimate;
pub use trajectory::{Circle, HeadingMode, Reference, StraightLine, Trajectory};
pub use twist::{CommandOutcome, TwistFollow, TwistLimits};

/// Re-export of the linear-algebra crate, so users build vectors of the same version.
pub use nalgebra;
