//! Motions the robot can follow: the feasible set of twists and accelerations under the
//! motors' voltage and the floor's grip ([`feasible`]), geometric paths ([`path`]), the set's
//! limits along a path ([`limits`]), their fastest time-scaling within that set ([`timing`];
//! the two share one false-position search, `search`),
//! the point-to-point planner built on both ([`point_to_point`]), its replanning in the loop ([`online`]), moves that meet a moving goal
//! ([`intercept`]) and the 1-D closed form it is checked against ([`bang_bang`]).
//!
//! No heap, `no_std`: a plan is a fixed grid of path speeds and times.

pub mod bang_bang;
pub mod feasible;
pub mod intercept;
pub mod limits;
pub mod online;
pub mod path;
pub mod point_to_point;
mod search;
pub mod timing;

pub use bang_bang::BangBang1d;
pub use feasible::{Feasibility, FeasibleSet, FeasibleSetError, MotionLimits};
pub use intercept::{Interceptor, MovingGoal, Sighting};
pub use limits::PathLimits;
pub use online::{Replanner, Tolerance};
pub use path::{Bezier, CirclePath, Curve, Headed, Heading, Lemniscate, Path, PathPoint, Segment, Spline, SplineError, SplinePath};
pub use point_to_point::PointToPoint;
pub use timing::{Ends, PlanError, TimeScaling, Timed, body_motion};
