//! A scenario's trajectory: its spec ([`TrajectorySpec`]: a circle, a line, commanded twists,
//! or a motion planned within the robot's limits, [`crate::motion::planned`]) and the
//! `[trajectory]` table a file writes it as (a point-to-point move or a path planned as it is
//! read), with every rule about it.

use crate::motion::planned::{self, PathShape, PathTiming, PlanLimits};
use crate::spec::error::SpecError;
use crate::spec::robot::RobotSpec;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_core::plan::Heading;
use omnitrack_core::plan::point_to_point::State;
use omnitrack_core::{Circle, HeadingMode, Reference, StraightLine, Trajectory};
use serde::{Deserialize, Serialize};

#[derive(Debug, Deserialize, Serialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum HeadingKind {
    #[default]
    Fixed,
    AlongPath,
    Linear,
}

#[derive(Debug, Deserialize, Serialize, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum ShapeKind {
    Line,
    Circle,
    Lemniscate,
    Waypoints,
}

#[derive(Debug, Deserialize, Serialize, Default, Clone, Copy, PartialEq)]
#[serde(rename_all = "kebab-case")]
enum TimingKind {
    #[default]
    Fastest,
    Speed,
}

/// A desired motion a scenario can name.
#[derive(Debug, Clone, PartialEq)]
pub enum TrajectorySpec {
    /// The circle of eq. (21).
    Circle(Circle<f64>),
    /// A straight line with a smooth ramp-up.
    Line(StraightLine<f64>),
    /// A move or a path planned within the robot's limits ([`crate::motion::planned`]).
    Planned(crate::motion::planned::Planned),
    /// Commanded twists: a schedule, or commands from outside (`omnitrack ros2`)
    /// ([`crate::motion::commanded`]).
    Commanded(Box<crate::motion::commanded::Commanded>),
}

impl Trajectory<f64> for TrajectorySpec {
    #[inline]
    fn sample(&self, t: f64) -> Reference<f64> {
        match self {
            TrajectorySpec::Circle(c) => c.sample(t),
            TrajectorySpec::Line(l) => l.sample(t),
            TrajectorySpec::Planned(p) => p.sample(t),
            TrajectorySpec::Commanded(c) => c.sample(t),
        }
    }

    #[inline]
    fn advance(&mut self, t: f64, estimate: &omnitrack_core::Estimate<f64>) {
        if let TrajectorySpec::Commanded(c) = self {
            c.advance(t, estimate);
        }
    }
}

impl TrajectorySpec {
    /// For a circle or a line the supply cannot follow: the same path, time-scaled within
    /// `limit_v` with 15 % kept for feedback, as the `trajectory = { … }` line of a scenario file
    /// that plans it (written by serde) and the time it takes; `None` for other trajectories or
    /// when even that cannot be planned.
    pub fn time_scaled_proposal(&self, robot: &RobotSpec, duration_s: f64, limit_v: f64) -> Option<String> {
        use crate::motion::planned::{PathShape, PathTiming, PlanLimits, path};
        use omnitrack_core::HeadingMode;
        use omnitrack_core::plan::Heading;
        if !limit_v.is_finite() {
            return None;
        }
        let limits = PlanLimits { voltage_limit_v: limit_v, margin: 0.15 };
        // positions to 0.1 mm and turns to 1e-4, as the proposal has always given them
        let round = |v: f64| (v * 1e4).round() / 1e4;
        let (shape, heading, timing, table) = match self {
            TrajectorySpec::Circle(c) => {
                let (center_m, radius_m, rate, mode) = c.parts();
                let turns = round(rate * duration_s / core::f64::consts::TAU);
                let (heading, kind, heading_rad) = match mode {
                    HeadingMode::Fixed(h) => (Heading::Fixed(h), HeadingKind::Fixed, Some(h)),
                    HeadingMode::AlongPath => (Heading::AlongPath(0.0), HeadingKind::AlongPath, None),
                };
                let table = PathTable {
                    center_m: Some(center_m),
                    radius_m: Some(radius_m),
                    turns: Some(turns),
                    heading: kind,
                    heading_rad,
                    ..PathTable::of(ShapeKind::Circle, limits.margin)
                };
                (PathShape::Circle { center_m, radius_m, turns }, heading, PathTiming::Fastest, table)
            }
            TrajectorySpec::Line(l) => {
                let (a, b) = (l.sample(0.0).pose_world, l.sample(duration_s).pose_world);
                let v = l.speed_m_s();
                let (from_m, to_m) = ([round(a.x), round(a.y)], [round(b.x), round(b.y)]);
                let table = PathTable {
                    from_m: Some(from_m),
                    to_m: Some(to_m),
                    heading_rad: Some(a.z),
                    timing: TimingKind::Speed,
                    speed_m_s: Some(v),
                    ..PathTable::of(ShapeKind::Line, limits.margin)
                };
                (PathShape::Line { from_m, to_m }, Heading::Fixed(a.z), PathTiming::Speed(v), table)
            }
            TrajectorySpec::Planned(_) | TrajectorySpec::Commanded(_) => return None,
        };
        let plan = path(robot, &shape, heading, timing, limits).ok()?;
        // the table as a scenario's `trajectory` key holds it, written by serde on one line
        let mut text = String::from("trajectory = ");
        serde::Serialize::serialize(&TrajectoryTable(Kind::Path(Box::new(table))), toml::ser::ValueSerializer::new(&mut text)).ok()?;
        Some(format!("the same path time-scaled within {limit_v} V takes {:.3} s: {text}", plan.duration_s()))
    }
}

/// The `[trajectory]` table, `kind` choosing among `circle`, `line`, `twist`,
/// `point-to-point` and `path`; [`TrajectoryTable::spec`] checks it and plans what is planned.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(transparent)]
pub struct TrajectoryTable(Kind);

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
enum Kind {
    Circle {
        radius_m: f64,
        angular_rate_rad_s: f64,
        #[serde(default, deserialize_with = "crate::de::array")]
        center_m: [f64; 2],
        #[serde(default, skip_serializing_if = "crate::de::is_default")]
        heading: HeadingKind,
        #[serde(default, skip_serializing_if = "Option::is_none")]
        heading_rad: Option<f64>,
    },
    Line {
        #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
        start_pose: Option<[f64; 3]>,
        #[serde(default)]
        direction_rad: f64,
        speed_m_s: f64,
        ramp_s: f64,
    },
    PointToPoint(PointToPointTable),
    Path(Box<PathTable>),
    Twist(TwistTable),
}

/// `kind = "point-to-point"`: a planned move to a goal, which may roll.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct PointToPointTable {
    #[serde(deserialize_with = "crate::de::array")]
    goal_pose: [f64; 3],
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    goal_twist: Option<[f64; 3]>,
    #[serde(default = "default_margin")]
    margin: f64,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    replan: Option<ReplanTable>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    moving_goal: Option<MovingGoalTable>,
}

/// `kind = "twist"`: commanded body twists (a schedule here, `/cmd_vel` under `omnitrack
/// ros2`), followed within these limits.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct TwistTable {
    #[serde(default = "twist_defaults::speed")]
    max_speed_m_s: f64,
    #[serde(default = "twist_defaults::rate")]
    max_rate_rad_s: f64,
    #[serde(default = "twist_defaults::accel")]
    max_accel_m_s2: f64,
    #[serde(default = "twist_defaults::alpha")]
    max_alpha_rad_s2: f64,
    #[serde(default = "twist_defaults::timeout")]
    timeout_s: f64,
    #[serde(default = "twist_defaults::leash")]
    leash_m: f64,
    #[serde(default = "twist_defaults::leash_rad")]
    leash_rad: f64,
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    command: Vec<TwistCommandTable>,
}

/// `[[trajectory.command]]`: from `at_s` on, move at `twist` (body frame: V_x, V_y m/s; ω rad/s).
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct TwistCommandTable {
    at_s: f64,
    #[serde(deserialize_with = "crate::de::array")]
    twist: [f64; 3],
}

/// The defaults of a commanded twist: the core's ([`omnitrack_core::TwistLimits`]).
mod twist_defaults {
    use omnitrack_core::TwistLimits;
    fn d() -> TwistLimits<f64> {
        TwistLimits::default()
    }
    pub(super) fn speed() -> f64 {
        d().max_speed_m_s
    }
    pub(super) fn rate() -> f64 {
        d().max_rate_rad_s
    }
    pub(super) fn accel() -> f64 {
        d().max_accel_m_s2
    }
    pub(super) fn alpha() -> f64 {
        d().max_alpha_rad_s2
    }
    pub(super) fn timeout() -> f64 {
        d().timeout_s
    }
    pub(super) fn leash() -> f64 {
        d().leash_m
    }
    pub(super) fn leash_rad() -> f64 {
        d().leash_rad
    }
}

/// `[trajectory.moving_goal]`: the goal (at `goal_pose` at the start) rolls on the floor, and
/// the robot is told where it is this often.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct MovingGoalTable {
    #[serde(deserialize_with = "crate::de::array")]
    velocity_m_s: [f64; 2],
    #[serde(default)]
    deceleration_m_s2: f64,
    #[serde(default = "default_sightings_hz")]
    sightings_hz: f64,
    #[serde(default = "default_true")]
    replan: bool,
}

fn default_sightings_hz() -> f64 {
    50.0
}
fn default_true() -> bool {
    true
}

/// `[trajectory.replan]`: replan in the loop when the estimate is off the plan by more than
/// these.
#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct ReplanTable {
    #[serde(default = "default_replan_position")]
    position_m: f64,
    #[serde(default = "default_replan_heading")]
    heading_rad: f64,
    #[serde(default = "default_replan_speed")]
    speed_m_s: f64,
}

fn default_replan_position() -> f64 {
    omnitrack_core::plan::Tolerance::<f64>::default().position_m
}
fn default_replan_heading() -> f64 {
    omnitrack_core::plan::Tolerance::<f64>::default().heading_rad
}
fn default_replan_speed() -> f64 {
    omnitrack_core::plan::Tolerance::<f64>::default().speed_m_s
}

#[derive(Debug, Clone, PartialEq, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
struct PathTable {
    shape: ShapeKind,
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    from_m: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    to_m: Option<[f64; 2]>,
    #[serde(default, deserialize_with = "crate::de::option_array", skip_serializing_if = "Option::is_none")]
    center_m: Option<[f64; 2]>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    radius_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    turns: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    half_width_m: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    laps: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    waypoints_m: Option<Vec<[f64; 2]>>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    headings_rad: Option<Vec<f64>>,
    #[serde(default, skip_serializing_if = "crate::de::is_default")]
    heading: HeadingKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    heading_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    heading_to_rad: Option<f64>,
    #[serde(default, skip_serializing_if = "crate::de::is_default")]
    timing: TimingKind,
    #[serde(default, skip_serializing_if = "Option::is_none")]
    speed_m_s: Option<f64>,
    #[serde(default = "default_margin")]
    margin: f64,
}

impl PathTable {
    /// A `shape` with nothing else given: its keys to be set, the fastest timing, `margin`.
    fn of(shape: ShapeKind, margin: f64) -> Self {
        Self {
            shape,
            from_m: None,
            to_m: None,
            center_m: None,
            radius_m: None,
            turns: None,
            half_width_m: None,
            laps: None,
            waypoints_m: None,
            headings_rad: None,
            heading: HeadingKind::Fixed,
            heading_rad: None,
            heading_to_rad: None,
            timing: TimingKind::Fastest,
            speed_m_s: None,
            margin,
        }
    }
}

/// The share of the voltage and the grip a planned move leaves for feedback.
fn default_margin() -> f64 {
    0.15
}

impl TrajectoryTable {
    /// `kind = "line"` from the initial pose along `direction_rad`, at `speed_m_s` after a ramp
    /// of `ramp_s`.
    pub fn line(direction_rad: f64, speed_m_s: f64, ramp_s: f64) -> Self {
        Self(Kind::Line { start_pose: None, direction_rad, speed_m_s, ramp_s })
    }

    /// The trajectory; a line starts at the initial pose unless it says otherwise.
    /// `planner` and `limit_v`: the robot and the supply a planned move is planned for; `initial`
    /// the scenario's start (pose, body twist).
    pub fn spec(&self, initial: (Vector3<f64>, Vector3<f64>), planner: &RobotSpec, limit_v: f64) -> Result<TrajectorySpec, SpecError> {
        let initial_pose = initial.0;
        Ok(match &self.0 {
            Kind::Twist(tw) => {
                let limits = omnitrack_core::TwistLimits {
                    max_speed_m_s: tw.max_speed_m_s,
                    max_rate_rad_s: tw.max_rate_rad_s,
                    max_accel_m_s2: tw.max_accel_m_s2,
                    max_alpha_rad_s2: tw.max_alpha_rad_s2,
                    timeout_s: tw.timeout_s,
                    leash_m: tw.leash_m,
                    leash_rad: tw.leash_rad,
                };
                limits.validate().map_err(|e| SpecError::in_table("trajectory", e, e.unit))?;
                let schedule = tw.command.iter().map(|c| (c.at_s, Vector3::from(c.twist))).collect();
                TrajectorySpec::Commanded(Box::new(
                    crate::motion::commanded::Commanded::new(initial_pose, limits, schedule)
                        .map_err(|e| SpecError::invalid(e.to_string()))?,
                ))
            }
            Kind::Circle { radius_m, angular_rate_rad_s, center_m, heading, heading_rad } => {
                let mode = match (heading, heading_rad) {
                    (HeadingKind::Fixed, h) => HeadingMode::Fixed(h.unwrap_or(0.0)),
                    (HeadingKind::AlongPath, None) => HeadingMode::AlongPath,
                    (HeadingKind::AlongPath, Some(_)) => {
                        return Err(SpecError::invalid(
                            "trajectory: heading_rad goes with heading = \"fixed\"; along-path sets the heading to omega*t",
                        ));
                    }
                    (HeadingKind::Linear, _) => {
                        return Err(SpecError::invalid("trajectory: a circle's heading is \"fixed\" or \"along-path\""));
                    }
                };
                TrajectorySpec::Circle(
                    Circle::new(*center_m, *radius_m, *angular_rate_rad_s, mode)
                        .map_err(|e| SpecError::in_table("trajectory", e, e.unit))?,
                )
            }
            Kind::Line { start_pose, direction_rad, speed_m_s, ramp_s } => {
                let start = start_pose.map(Vector3::from).unwrap_or(initial_pose);
                TrajectorySpec::Line(
                    StraightLine::new(start, *direction_rad, *speed_m_s, *ramp_s)
                        .map_err(|e| SpecError::in_table("trajectory", e, e.unit))?,
                )
            }
            Kind::PointToPoint(p) => p.spec(initial, planner, limit_v)?,
            Kind::Path(p) => {
                margin_ok(p.margin)?;
                need_limit("path", limit_v)?;
                let (shape, heading, timing) = path_from(p, initial_pose)?;
                let limits = PlanLimits { voltage_limit_v: limit_v, margin: p.margin };
                TrajectorySpec::Planned(
                    planned::path(planner, &shape, heading, timing, limits).map_err(|e| SpecError::invalid(e.to_string()))?,
                )
            }
        })
    }
}

impl PointToPointTable {
    /// The move from `initial` (pose, body twist) to the goal, planned for `planner` within
    /// `limit_v`; a rolling goal is intercepted.
    fn spec(&self, initial: (Vector3<f64>, Vector3<f64>), planner: &RobotSpec, limit_v: f64) -> Result<TrajectorySpec, SpecError> {
        let PointToPointTable { goal_pose, goal_twist, margin, replan, moving_goal } = self;
        let (initial_pose, initial_twist_body) = initial;
        let pose_keys = [("goal_pose[0]", "m", 1e5), ("goal_pose[1]", "m", 1e5), ("goal_pose[2]", "rad", 1e4)];
        let twist_keys = [("goal_twist[0]", "m/s", 100.0), ("goal_twist[1]", "m/s", 100.0), ("goal_twist[2]", "rad/s", 1e3)];
        let twist = goal_twist.unwrap_or_default();
        for (v, (k, unit, max)) in goal_pose.iter().zip(pose_keys).chain(twist.iter().zip(twist_keys)) {
            check(k, *v, unit, Domain::Closed { min: -max, max }).map_err(|e| SpecError::in_table("trajectory", e, unit))?;
        }
        margin_ok(*margin)?;
        need_limit("point-to-point", limit_v)?;
        // the start: the initial pose and twist (body frame in the file, world frame here)
        let start = State { pose: initial_pose, twist: omnitrack_core::body_to_world(initial_pose.z, &initial_twist_body) };
        let goal = State { pose: Vector3::from(*goal_pose), twist: Vector3::from(twist) };
        let limits = PlanLimits { voltage_limit_v: limit_v, margin: *margin };
        let tolerance = match replan {
            None => None,
            Some(r) => {
                for (k, v, unit, max) in [
                    ("position_m", r.position_m, "m", 10.0),
                    ("heading_rad", r.heading_rad, "rad", 10.0),
                    ("speed_m_s", r.speed_m_s, "m/s", 100.0),
                ] {
                    check(k, v, unit, Domain::Closed { min: 1e-6, max }).map_err(|e| SpecError::in_table("trajectory.replan", e, unit))?;
                }
                Some(omnitrack_core::plan::Tolerance { position_m: r.position_m, heading_rad: r.heading_rad, speed_m_s: r.speed_m_s })
            }
        };
        let Some(m) = moving_goal else {
            return Ok(TrajectorySpec::Planned(
                planned::point_to_point(planner, start, goal, limits, tolerance).map_err(|e| SpecError::invalid(e.to_string()))?,
            ));
        };
        if goal_twist.is_some() {
            return Err(SpecError::invalid("trajectory: a moving goal is met moving with it; goal_twist goes with a goal that stands"));
        }
        let goal = omnitrack_core::plan::MovingGoal {
            position_m: goal.pose.xy(),
            velocity_m_s: m.velocity_m_s.into(),
            deceleration_m_s2: m.deceleration_m_s2,
            heading_rad: goal.pose.z,
        };
        let moving = planned::Moving { goal, sightings_hz: m.sightings_hz, replan: m.replan };
        moving.validate().map_err(|e| SpecError::in_table("trajectory.moving_goal", e, e.unit))?;
        Ok(TrajectorySpec::Planned(
            planned::intercept(planner, start, moving, limits, tolerance.unwrap_or_default())
                .map_err(|e| SpecError::invalid(e.to_string()))?,
        ))
    }
}

/// Refuses a planned move without a voltage limit to plan against.
fn need_limit(kind: &str, limit_v: f64) -> Result<(), SpecError> {
    if limit_v.is_finite() {
        Ok(())
    } else {
        Err(SpecError::invalid(format!("trajectory: kind = \"{kind}\" plans against the voltage limit; give controller.voltage_limit_v")))
    }
}

/// Refuses a planning margin outside [0, 0.9].
fn margin_ok(m: f64) -> Result<(), SpecError> {
    check("margin", m, "", Domain::Closed { min: 0.0, max: 0.9 }).map_err(|e| SpecError::in_table("trajectory", e, ""))
}

/// A path table's shape, heading and timing, each key checked against the shape it goes with.
fn path_from(p: &PathTable, initial_pose: Vector3<f64>) -> Result<(PathShape, Heading<f64>, PathTiming), SpecError> {
    let shape_name = match p.shape {
        ShapeKind::Line => "line",
        ShapeKind::Circle => "circle",
        ShapeKind::Lemniscate => "lemniscate",
        ShapeKind::Waypoints => "waypoints",
    };
    // which keys each shape takes
    let keys: [(&str, bool, &[ShapeKind]); 8] = [
        ("from_m", p.from_m.is_some(), &[ShapeKind::Line]),
        ("to_m", p.to_m.is_some(), &[ShapeKind::Line]),
        ("center_m", p.center_m.is_some(), &[ShapeKind::Circle, ShapeKind::Lemniscate]),
        ("radius_m", p.radius_m.is_some(), &[ShapeKind::Circle]),
        ("turns", p.turns.is_some(), &[ShapeKind::Circle]),
        ("half_width_m", p.half_width_m.is_some(), &[ShapeKind::Lemniscate]),
        ("laps", p.laps.is_some(), &[ShapeKind::Lemniscate]),
        ("waypoints_m", p.waypoints_m.is_some(), &[ShapeKind::Waypoints]),
    ];
    for (key, given, shapes) in keys {
        if given && !shapes.contains(&p.shape) {
            return Err(SpecError::invalid(format!("trajectory: {key} does not go with shape = \"{shape_name}\"")));
        }
    }
    // every point of a path on the same floor as goal_pose: within 100 km of the origin
    let points = [("from_m", p.from_m.as_slice()), ("to_m", p.to_m.as_slice()), ("center_m", p.center_m.as_slice())];
    for (key, pts) in points.iter().copied().chain([("waypoints_m", p.waypoints_m.as_deref().unwrap_or(&[]))]) {
        for (k, pt) in pts.iter().enumerate() {
            for (axis, v) in pt.iter().enumerate() {
                let name = if key == "waypoints_m" { format!("{key}[{k}][{axis}]") } else { format!("{key}[{axis}]") };
                if !(v.is_finite() && v.abs() <= 1e5) {
                    return Err(SpecError::invalid(format!("trajectory: {name} = {v}: must be a finite number in [-1e5, 1e5] (m)")));
                }
            }
        }
    }
    let missing = |key: &str| SpecError::invalid(format!("trajectory: shape = \"{shape_name}\" needs {key}"));
    let shape = match p.shape {
        ShapeKind::Line => {
            PathShape::Line { from_m: p.from_m.unwrap_or([initial_pose.x, initial_pose.y]), to_m: p.to_m.ok_or_else(|| missing("to_m"))? }
        }
        ShapeKind::Circle => PathShape::Circle {
            center_m: p.center_m.unwrap_or_default(),
            radius_m: p.radius_m.ok_or_else(|| missing("radius_m"))?,
            turns: p.turns.unwrap_or(1.0),
        },
        ShapeKind::Lemniscate => PathShape::Lemniscate {
            center_m: p.center_m.unwrap_or_default(),
            half_width_m: p.half_width_m.ok_or_else(|| missing("half_width_m"))?,
            laps: p.laps.unwrap_or(1.0),
        },
        ShapeKind::Waypoints => PathShape::Waypoints {
            points_m: p.waypoints_m.clone().ok_or_else(|| missing("waypoints_m"))?,
            headings_rad: p.headings_rad.clone(),
        },
    };
    if p.headings_rad.is_some() && p.shape != ShapeKind::Waypoints {
        return Err(SpecError::invalid("trajectory: headings_rad go with shape = \"waypoints\""));
    }
    if p.headings_rad.is_some() && (p.heading != HeadingKind::Fixed || p.heading_rad.is_some()) {
        return Err(SpecError::invalid("trajectory: headings_rad sets the heading at the waypoints; leave out heading and heading_rad"));
    }
    let from = p.heading_rad.unwrap_or(initial_pose.z);
    check("heading_rad", from, "rad", Domain::Closed { min: -1e4, max: 1e4 }).map_err(|e| SpecError::in_table("trajectory", e, "rad"))?;
    let heading = match p.heading {
        HeadingKind::Fixed => Heading::Fixed(from),
        HeadingKind::AlongPath => Heading::AlongPath(p.heading_rad.unwrap_or(0.0)),
        HeadingKind::Linear => {
            let to = p.heading_to_rad.ok_or_else(|| SpecError::invalid("trajectory: heading = \"linear\" needs heading_to_rad"))?;
            check("heading_to_rad", to, "rad", Domain::Closed { min: -1e4, max: 1e4 })
                .map_err(|e| SpecError::in_table("trajectory", e, "rad"))?;
            Heading::Linear(from, to)
        }
    };
    if p.heading_to_rad.is_some() && p.heading != HeadingKind::Linear {
        return Err(SpecError::invalid("trajectory: heading_to_rad goes with heading = \"linear\""));
    }
    let timing = match (p.timing, p.speed_m_s) {
        (TimingKind::Fastest, None) => PathTiming::Fastest,
        (TimingKind::Speed, Some(v)) => {
            check("speed_m_s", v, "m/s", Domain::Closed { min: 1e-3, max: 100.0 })
                .map_err(|e| SpecError::in_table("trajectory", e, "m/s"))?;
            PathTiming::Speed(v)
        }
        (TimingKind::Speed, None) => return Err(SpecError::invalid("trajectory: timing = \"speed\" needs speed_m_s")),
        (TimingKind::Fastest, Some(_)) => return Err(SpecError::invalid("trajectory: speed_m_s goes with timing = \"speed\"")),
    };
    Ok((shape, heading, timing))
}
