//! Planned trajectories in scenarios: a point-to-point move or a path, time-scaled on the
//! controller's robot (its `consistent` model and `[contact]` grip) within a voltage limit and
//! a margin, and the table `omnitrack plan` writes of one (every sample's twist, acceleration,
//! wheel voltages and traction use).

use omnitrack_core::plan::path::{CirclePath, Headed, Heading, Lemniscate, Segment, Spline, SplinePath};
use omnitrack_core::plan::point_to_point::State;
use omnitrack_core::plan::{Ends, Interceptor, MovingGoal, Sighting, Timed, body_motion};
use omnitrack_core::{Contact, Drive, FeasibleSet, ModelVariant, MotionLimits, PointToPoint, Reference, Trajectory};

use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

/// Grid points of a path's time-scaling.
pub const PATH_GRID: usize = 256;

/// The limits a plan keeps: the supply and the share kept back for feedback.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanLimits {
    /// The supply's voltage limit, V.
    pub voltage_limit_v: f64,
    /// The share of the voltage and the grip kept for feedback, [0, 0.9].
    pub margin: f64,
}

/// A path's shape, world frame.
#[derive(Debug, Clone, PartialEq)]
pub enum PathShape {
    /// A straight segment.
    Line {
        /// Start, m.
        from_m: [f64; 2],
        /// End, m.
        to_m: [f64; 2],
    },
    /// The circle of eq. (21) about `center_m`, `turns` times round (negative: clockwise).
    Circle {
        /// Centre, m.
        center_m: [f64; 2],
        /// Radius, m.
        radius_m: f64,
        /// Laps.
        turns: f64,
    },
    /// Gerono's figure eight about `center_m`.
    Lemniscate {
        /// Centre, m.
        center_m: [f64; 2],
        /// Half width (and height), m.
        half_width_m: f64,
        /// Laps.
        laps: f64,
    },
    /// A polyline smoothed to continuous curvature (natural cubic spline), with optional
    /// headings at the waypoints.
    Waypoints {
        /// Waypoints, m.
        points_m: Vec<[f64; 2]>,
        /// Headings at the waypoints, rad (splined through them); `None`: from `heading`.
        headings_rad: Option<Vec<f64>>,
    },
}

/// How fast a path is run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum PathTiming {
    /// As fast as the limits allow.
    Fastest,
    /// At this translation speed where the limits allow it, slower where not, m/s.
    Speed(f64),
}

/// A trajectory planned within the robot's limits, with the limits it was planned for.
#[derive(Debug, Clone, PartialEq)]
pub struct Planned {
    /// The planned motion.
    pub motion: Motion,
    /// What it was planned within.
    pub limits: PlanLimits,
    /// Replanning in the loop (point-to-point moves only): the controller follows a plan made
    /// afresh from the estimate whenever the robot is off it ([`crate::motion::replanning`]).
    pub online: Option<Online>,
}

/// A move replanned in the loop.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Online {
    /// Where the move starts.
    pub start: State<f64>,
    /// Where it ends.
    pub goal: State<f64>,
    /// How far off the plan the robot may be before it is replanned.
    pub tolerance: omnitrack_core::plan::Tolerance<f64>,
    /// A goal that moves, seen afresh this often and planned to each time
    /// ([`omnitrack_core::plan::Interceptor`]); `goal` is then where it was at the start.
    pub moving: Option<Moving>,
}

/// A moving goal and how often the robot is told where it is.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Moving {
    /// How the goal moves (the world's truth; the robot predicts it at constant velocity).
    pub goal: MovingGoal<f64>,
    /// Sightings per second (a vision or AI stream's rate), Hz.
    pub sightings_hz: f64,
    /// Whether the move is planned afresh at each sighting (false: planned once, at the start,
    /// to where a goal at constant velocity would be met).
    pub replan: bool,
}

impl Moving {
    /// Every rule about it: the goal's ([`MovingGoal::validate`]) and a sighting rate in
    /// [0.1, 10⁴] Hz.
    pub fn validate(&self) -> Result<(), omnitrack_core::ParamError> {
        self.goal.validate()?;
        omnitrack_core::error::check("sightings_hz", self.sightings_hz, "Hz", omnitrack_core::error::Domain::Closed { min: 0.1, max: 1e4 })
    }
}

/// A planned motion: a move, or a time-scaled path of one of the shapes.
#[derive(Debug, Clone, PartialEq)]
pub enum Motion {
    /// A move from a state to a goal pose and twist.
    PointToPoint(Box<PointToPoint<f64>>),
    /// A straight path.
    Line(Box<Timed<Headed<Segment<f64>>, f64, PATH_GRID>>),
    /// A circular path.
    Circle(Box<Timed<Headed<CirclePath<f64>>, f64, PATH_GRID>>),
    /// A figure eight.
    Lemniscate(Box<Timed<Headed<Lemniscate<f64>>, f64, PATH_GRID>>),
    /// A smoothed polyline, heading from a profile.
    Spline(Box<Timed<Headed<Spline<f64>>, f64, PATH_GRID>>),
    /// A smoothed polyline with headings at its waypoints.
    SplineHeadings(Box<Timed<SplinePath<f64>, f64, PATH_GRID>>),
}

impl Planned {
    /// How long it takes, s.
    pub fn duration_s(&self) -> f64 {
        match &self.motion {
            Motion::PointToPoint(p) => p.duration_s(),
            Motion::Line(p) => p.duration_s(),
            Motion::Circle(p) => p.duration_s(),
            Motion::Lemniscate(p) => p.duration_s(),
            Motion::Spline(p) => p.duration_s(),
            Motion::SplineHeadings(p) => p.duration_s(),
        }
    }
}

impl Trajectory<f64> for Planned {
    fn sample(&self, t: f64) -> Reference<f64> {
        match &self.motion {
            Motion::PointToPoint(p) => p.sample(t),
            Motion::Line(p) => p.sample(t),
            Motion::Circle(p) => p.sample(t),
            Motion::Lemniscate(p) => p.sample(t),
            Motion::Spline(p) => p.sample(t),
            Motion::SplineHeadings(p) => p.sample(t),
        }
    }
}

/// The feasible set's limits for `robot`: its `[contact]` grip (ample without one).
fn motion_limits(robot: &RobotSpec, limits: PlanLimits) -> MotionLimits<f64> {
    let c = robot.contact.map_or(Contact { floor_mu: 10.0, cog_height_m: 0.0, ..Contact::paper_floor() }, |c| c.contact);
    MotionLimits {
        voltage_limit_v: limits.voltage_limit_v,
        contact: Contact { floor_mu: c.floor_mu.max(1e-6), ..c },
        margin: limits.margin,
    }
}

pub(crate) fn feasible_set<const N: usize>(robot: &RobotSpec, limits: PlanLimits) -> Result<FeasibleSet<f64, N>, ScenarioError> {
    if let Some(c) = robot.contact.filter(|c| c.contact.floor_mu < 1e-3) {
        return Err(ScenarioError::Plan(format!(
            "contact.floor_mu = {}: a plan needs a floor with grip, at least 0.001 (on this floor no wheel can push; a plan would take days)",
            c.contact.floor_mu
        )));
    }
    let model = robot.model::<N>(ModelVariant::Consistent)?;
    FeasibleSet::new(model, Drive::new(&robot.params), robot.layout::<N>()?, motion_limits(robot, limits))
        .map_err(|e| ScenarioError::Plan(e.to_string()))
}

fn plan_err(e: omnitrack_core::PlanError) -> ScenarioError {
    ScenarioError::Plan(e.to_string())
}

/// The fastest move from `start` to `goal` for `robot` within `limits`, replanned in the loop
/// with `replan` if given.
pub fn point_to_point(
    robot: &RobotSpec,
    start: State<f64>,
    goal: State<f64>,
    limits: PlanLimits,
    replan: Option<omnitrack_core::plan::Tolerance<f64>>,
) -> Result<Planned, ScenarioError> {
    fn at<const N: usize>(r: &RobotSpec, start: State<f64>, goal: State<f64>, limits: PlanLimits) -> Result<Motion, ScenarioError> {
        let set = feasible_set::<N>(r, limits)?;
        Ok(Motion::PointToPoint(Box::new(PointToPoint::plan(&set, &start, &goal).map_err(plan_err)?)))
    }
    let motion = crate::with_wheel_count!(robot.wheel_count(), at(robot, start, goal, limits), n => Err(ScenarioError::WheelCount(n)))?;
    checked(robot, Planned { motion, limits, online: replan.map(|tolerance| Online { start, goal, tolerance, moving: None }) })
}

/// The fastest move from `start` that meets the moving goal `moving` (with its heading, moving
/// with it) for `robot` within `limits`: the first plan, to where a goal at constant velocity
/// would be met, and (if `moving.replan`) the plan made afresh at each sighting in the loop.
pub fn intercept(
    robot: &RobotSpec,
    start: State<f64>,
    moving: Moving,
    limits: PlanLimits,
    tolerance: omnitrack_core::plan::Tolerance<f64>,
) -> Result<Planned, ScenarioError> {
    moving.validate()?;
    fn at<const N: usize>(r: &RobotSpec, start: State<f64>, m: &Moving, limits: PlanLimits) -> Result<Motion, ScenarioError> {
        let set = feasible_set::<N>(r, limits)?;
        let i = Interceptor::new(set, &start, Sighting::of(&m.goal, 0.0), m.goal.heading_rad, Default::default()).map_err(plan_err)?;
        Ok(Motion::PointToPoint(Box::new(*i.plan().0)))
    }
    let motion = crate::with_wheel_count!(robot.wheel_count(), at(robot, start, &moving, limits), n => Err(ScenarioError::WheelCount(n)))?;
    let g = &moving.goal;
    let goal = State {
        pose: nalgebra::Vector3::new(g.position_m.x, g.position_m.y, g.heading_rad),
        twist: nalgebra::Vector3::new(g.velocity_m_s.x, g.velocity_m_s.y, 0.0),
    };
    checked(robot, Planned { motion, limits, online: Some(Online { start, goal, tolerance, moving: Some(moving) }) })
}

/// How far past its usable voltage or grip a returned plan may reach between the points it
/// was planned on: 2 % (the margin for feedback, 15 % by default, stays nearly whole).
pub const PLAN_TOLERANCE: f64 = 0.02;

/// Samples per plan the audit of [`checked`] takes (at least one per millisecond for moves
/// shorter than 20 s, and never more: a move of days once took one per millisecond, billions,
/// and the allocation aborted the process).
const AUDIT_SAMPLES: f64 = 20_000.0;

/// `plan`, if it stays within its limits at every sample (its voltage and every wheel's
/// friction ellipse within the usable part, up to [`PLAN_TOLERANCE`]); else why not. The
/// planner meets its limits on its grid of path points; a path too long or too tight for the
/// grid (a 1 mm circle of 1,000 turns, 32 waypoints 1 mm apart) can break them between.
pub fn checked(robot: &RobotSpec, plan: Planned) -> Result<Planned, ScenarioError> {
    let duration = plan.duration_s();
    if !(duration.is_finite() && duration <= 1e7) {
        return Err(ScenarioError::Plan(format!(
            "the plan takes {duration:.3e} s: the robot cannot move it within its limits (a floor with no grip, a motor with no torque?)"
        )));
    }
    let dt = (duration / AUDIT_SAMPLES).max(1e-9);
    let rows = audit(robot, &plan, duration, dt, plan.limits)?;
    let worst = |f: &dyn Fn(&PlanRow) -> f64| {
        rows.iter().map(|r| (f(r), r.t_s)).fold((f64::NEG_INFINITY, 0.0), |a, b| if b.0 > a.0 || b.0.is_nan() { b } else { a })
    };
    let (v, tv) = worst(&|r| r.voltage_use);
    let (g, tg) = worst(&|r| r.traction_use.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    let over = 1.0 + PLAN_TOLERANCE;
    if v.is_nan() || g.is_nan() || v > over || g > over {
        let (what, use_, t) = if v.is_nan() || v > over { ("voltage", v, tv) } else { ("grip", g, tg) };
        return Err(ScenarioError::Plan(format!(
            "the plan would use {:.1} % of the usable {what} at t = {t:.3} s (at most {:.0} %): the path is too long or too tight for the planner's {PATH_GRID}-point grid; plan it in shorter pieces (fewer turns, waypoints further apart)",
            100.0 * use_,
            100.0 * over
        )));
    }
    Ok(plan)
}

/// `shape` with `heading`, time-scaled for `robot` within `limits` from rest to rest.
pub fn path(
    robot: &RobotSpec,
    shape: &PathShape,
    heading: Heading<f64>,
    timing: PathTiming,
    limits: PlanLimits,
) -> Result<Planned, ScenarioError> {
    fn at<const N: usize>(
        r: &RobotSpec,
        shape: &PathShape,
        heading: Heading<f64>,
        timing: PathTiming,
        limits: PlanLimits,
    ) -> Result<Planned, ScenarioError> {
        let set = feasible_set::<N>(r, limits)?;
        let ends = Ends {
            max_speed_m_s: match timing {
                PathTiming::Fastest => None,
                PathTiming::Speed(v) => Some(v),
            },
            ..Ends::rest_to_rest()
        };
        let bad = |e: omnitrack_core::ParamError| ScenarioError::Plan(format!("trajectory: {e}"));
        let motion = match shape {
            PathShape::Line { from_m, to_m } => {
                let seg = Segment::new(*from_m, *to_m)
                    .ok_or_else(|| ScenarioError::Plan("trajectory: the line's from_m and to_m must differ".into()))?;
                Motion::Line(Box::new(Timed::fastest(&set, Headed::new(seg, heading), ends).map_err(plan_err)?))
            }
            PathShape::Circle { center_m, radius_m, turns } => {
                let c = CirclePath::new(*center_m, *radius_m, *turns).map_err(bad)?;
                Motion::Circle(Box::new(Timed::fastest(&set, Headed::new(c, heading), ends).map_err(plan_err)?))
            }
            PathShape::Lemniscate { center_m, half_width_m, laps } => {
                let c = Lemniscate::new(*center_m, *half_width_m, *laps).map_err(bad)?;
                Motion::Lemniscate(Box::new(Timed::fastest(&set, Headed::new(c, heading), ends).map_err(plan_err)?))
            }
            PathShape::Waypoints { points_m, headings_rad } => {
                let sp = Spline::new(points_m, headings_rad.as_deref()).map_err(|e| ScenarioError::Plan(format!("trajectory: {e}")))?;
                if headings_rad.is_some() {
                    Motion::SplineHeadings(Box::new(Timed::fastest(&set, SplinePath(sp), ends).map_err(plan_err)?))
                } else {
                    Motion::Spline(Box::new(Timed::fastest(&set, Headed::new(sp, heading), ends).map_err(plan_err)?))
                }
            }
        };
        Ok(Planned { motion, limits, online: None })
    }
    let plan =
        crate::with_wheel_count!(robot.wheel_count(), at(robot, shape, heading, timing, limits), n => Err(ScenarioError::WheelCount(n)))?;
    checked(robot, plan)
}

/// One sample of a plan against the limits.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanRow {
    /// Time, s.
    pub t_s: f64,
    /// The reference.
    pub reference: Reference<f64>,
    /// Each wheel's voltage, V.
    pub voltages_v: Vec<f64>,
    /// Each wheel's friction-ellipse use over the usable grip (≤ 1 inside the margin).
    pub traction_use: Vec<f64>,
    /// The largest voltage over the usable voltage (≤ 1 inside the margin).
    pub voltage_use: f64,
}

/// `trajectory` sampled every `dt_s` over `duration_s` and checked against `robot`'s limits.
pub fn audit(
    robot: &RobotSpec,
    trajectory: &dyn Trajectory<f64>,
    duration_s: f64,
    dt_s: f64,
    limits: PlanLimits,
) -> Result<Vec<PlanRow>, ScenarioError> {
    fn at<const N: usize>(
        r: &RobotSpec,
        tr: &dyn Trajectory<f64>,
        duration_s: f64,
        dt_s: f64,
        limits: PlanLimits,
    ) -> Result<Vec<PlanRow>, ScenarioError> {
        let set = feasible_set::<N>(r, limits)?;
        let l = set.limits();
        let usable = 1.0 - l.margin;
        let steps = (duration_s / dt_s).ceil().max(1.0) as usize;
        Ok((0..=steps)
            .map(|k| {
                let t = (k as f64 * dt_s).min(duration_s);
                let reference = tr.sample(t);
                let (v, a) = body_motion(&reference);
                let f = set.check(&v, &a);
                let traction_use = (0..N)
                    .map(|i| {
                        let grip = l.contact.floor_mu * f.loads_n[i];
                        let (x, y) = (f.hub_force_n[i] / grip, f.roller_force_n[i] / (l.contact.roller_grip_ratio * grip));
                        (x * x + y * y).sqrt() / usable
                    })
                    .collect();
                PlanRow { t_s: t, reference, voltages_v: f.voltages_v.iter().copied().collect(), traction_use, voltage_use: f.voltage_use }
            })
            .collect())
    }
    crate::with_wheel_count!(robot.wheel_count(), at(robot, trajectory, duration_s, dt_s, limits), n => Err(ScenarioError::WheelCount(n)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::plant::slipping::SlipParams;
    use omnitrack_core::nalgebra::Vector3;

    /// Finding 15: a floor with μ = 0 gave a 15-day plan and exit 0.
    #[test]
    fn a_floor_without_grip_is_refused_and_a_little_grip_plans() {
        let goal = State::at_rest(Vector3::new(1.0, 0.0, 0.0));
        let start = State::at_rest(Vector3::zeros());
        let limits = PlanLimits { voltage_limit_v: 24.0, margin: 0.15 };
        let mut robot = RobotSpec::paper();
        for mu in [0.0, 1e-4] {
            robot.contact = Some(SlipParams { contact: Contact { floor_mu: mu, ..Contact::paper_floor() }, ..SlipParams::default() });
            let e = match point_to_point(&robot, start, goal, limits, None) {
                Ok(_) => panic!("floor_mu {mu} planned"),
                Err(e) => e.to_string(),
            };
            assert!(e.contains(&format!("contact.floor_mu = {mu}: a plan needs a floor with grip")), "{e}");
        }
        robot.contact = Some(SlipParams { contact: Contact { floor_mu: 0.05, ..Contact::paper_floor() }, ..SlipParams::default() });
        let p = point_to_point(&robot, start, goal, limits, None).unwrap();
        assert!(p.duration_s() > 1.0 && p.duration_s() < 100.0, "{}", p.duration_s());
    }
}
