//! A scenario's plant stepped one control period at a time by a controller outside the loop
//! (Python's `omnitrack.Sim`, a user's own loop), and the scenario's controller on its own.
//!
//! [`Stepper::step`] does what one pass of [`crate::run::closed_loop::simulate_with`] does after the controller
//! has spoken: it records the sample (the state at `t`, the reference, the voltages given), and
//! holds the voltages over the period with the scenario's integrator. A loop that gives it the
//! scenario's own controller's voltages, `K + 1` times for `K` periods (the last at the end
//! time, recorded and not applied, as in the loop), has the summary [`Scenario::run`] has.
//!
//! Voltages beyond the supply are clipped to it, each wheel, and the period counted as
//! saturated. The true state is there ([`Stepper::pose_world`]), and what the scenario's
//! `[feedback]` shows a controller at this sample ([`Stepper::estimate`]: the sensors, the
//! odometry, the fused estimate; the truth under truth feedback), drawn once per sample as
//! the loop draws it, so a controller fed the estimate steps to the loop's figures too.

use nalgebra::{SVector, Vector3};
use omnitrack_core::{Command, Estimate, Reference, Trajectory};

use crate::plant::Plant;
use crate::record::summary::{Summary, SummaryAccumulator};
use crate::run::closed_loop::{ControlTiming, Observer, Sample, SimError, hold_period, unphysical};
use crate::run::controller::Controller;
use crate::run::runner::{AnyFeedback, SpeedGuard, build, build_feedback};
use crate::sensing::feedback::Feedback;
use crate::sensing::feedback::FeedbackInfo;
use crate::spec::error::ScenarioError;
use crate::spec::plant::with_plant;
use crate::spec::scenario::Scenario;
use crate::spec::trajectory::TrajectorySpec;

/// Why a step was refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum StepError {
    /// The run is over: reset it.
    #[error("the run ended at t = {0} s (duration_s); reset() to start again")]
    Done(f64),
    /// The wrong number of voltages.
    #[error("{given} voltages given for a robot with {wheels} wheels")]
    Length {
        /// Given.
        given: usize,
        /// Wheels.
        wheels: usize,
    },
    /// A voltage that is not a finite number.
    #[error("u[{index}] = {value}: voltages must be finite numbers (V)")]
    NotFinite {
        /// Which wheel.
        index: usize,
        /// Its value.
        value: f64,
    },
    /// The run failed (diverged, left the physical ranges, the obstacle model's range).
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// An earlier step failed: the state is where it failed; reset it.
    #[error("the simulation failed at t = {0} s: {1}; reset() to start again")]
    Failed(f64, String),
    /// The scenario's controller cannot be driven from outside (it runs continuously).
    #[error("controller.timing = \"continuous\": a stepped plant is sampled; use timing = \"sampled\"")]
    Continuous,
}

/// What a stepped plant is: its state and its voltages, type-erased over the plant and the
/// wheel count.
trait Stepping: Send {
    fn reset(&mut self, pose_world: Vector3<f64>, twist_body: Vector3<f64>);
    fn step(&mut self, u: &[f64], saturated: bool) -> Result<(), StepError>;
    fn t_s(&self) -> f64;
    fn pose_world(&self) -> Vector3<f64>;
    fn twist_body(&self) -> Vector3<f64>;
    fn wheel_speeds(&self) -> Vec<f64>;
    fn estimate(&mut self) -> Result<(Estimate<f64>, Vec<f64>), StepError>;
    fn trajectory_mut(&mut self) -> &mut TrajectorySpec;
    fn shown_info(&mut self) -> Result<(FeedbackInfo, Option<f64>), StepError>;
    fn reference_now(&mut self) -> Result<Reference<f64>, StepError>;
    fn done(&self) -> bool;
    fn summary(&self) -> Summary;
}

struct StepN<const N: usize, P: Plant<N>> {
    plant: P,
    x: P::State,
    x0: P::State,
    trajectory: TrajectorySpec,
    timing: (crate::Integrator, usize, f64),
    steps: usize,
    k: usize,
    h_adaptive: f64,
    limit_v: f64,
    summary: SummaryAccumulator,
    guard: SpeedGuard,
    guard0: SpeedGuard,
    /// The scenario, to build its feedback afresh at a reset.
    scenario: Scenario,
    feedback: AnyFeedback<N>,
    /// What the feedback showed at the current sample (drawn once), and its slip signal.
    shown: Option<(Estimate<f64>, FeedbackInfo)>,
    /// Where and why a step failed: every later step refuses until a reset.
    failed: Option<(f64, String)>,
}

impl<const N: usize, P: Plant<N>> StepN<N, P> {
    /// What the feedback shows at this sample, drawn the first time it is asked for.
    fn shown(&mut self, t: f64) -> (Estimate<f64>, FeedbackInfo) {
        if self.shown.is_none() {
            self.shown = Some(self.feedback.estimate(t, &self.plant, &self.x));
        }
        self.shown.expect("drawn above")
    }

    /// One period under voltages `u` (see [`Stepping::step`]).
    fn step_once(&mut self, u: &[f64], saturated: bool) -> Result<(), StepError> {
        let (integrator, substeps, period) = self.timing;
        let t = self.k as f64 * period;
        if self.k > self.steps {
            return Err(StepError::Done(self.steps as f64 * period));
        }
        if u.len() != N {
            return Err(StepError::Length { given: u.len(), wheels: N });
        }
        if let Some((index, &value)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return Err(StepError::NotFinite { index, value });
        }
        let given = SVector::<f64, N>::from_column_slice(u);
        let held = given.map(|v| v.clamp(-self.limit_v, self.limit_v));
        let pose = self.plant.pose_world(&self.x);
        let twist = self.plant.twist_body(&self.x);
        let (estimate, info) = self.shown(t);
        // a commanded reference moves on with the estimate (idempotent at one time)
        self.trajectory.advance(t, &estimate);
        let reference: Reference<f64> = self.trajectory.sample(t);
        self.shown = None;
        self.feedback.applied(&held);
        let command = Command {
            u: held,
            u_unlimited: given,
            u_feedforward: SVector::zeros(),
            u_feedback: SVector::zeros(),
            saturated: saturated || held != given,
            error_world: Vector3::zeros(),
            error_rate_world: Vector3::zeros(),
        };
        let last = self.k == self.steps;
        let sample = Sample {
            t_s: t,
            pose_world: pose,
            twist_body: twist,
            heading_sin_cos: pose.z.sin_cos(),
            reference: &reference,
            command: &command,
            last,
            wheels: None,
            estimate: &estimate,
            feedback: info,
            measurements: self.feedback.last_measurements(),
        };
        self.summary.observe(&sample);
        self.guard.observe(&sample);
        if let Some((t_s, speed_m_s)) = self.guard.tripped {
            return Err(ScenarioError::ObstacleModel { t_s, speed_m_s, bound_m_s: self.guard.bound_m_s }.into());
        }
        self.k += 1;
        if last {
            return Ok(());
        }
        let x = hold_period(&self.plant, integrator, substeps, t, period, &self.x, &held, &mut self.h_adaptive, None);
        let t1 = t + period;
        let (p1, v1) = (self.plant.pose_world(&x), self.plant.twist_body(&x));
        if !p1.iter().chain(v1.iter()).all(|v| v.is_finite()) {
            return Err(ScenarioError::Sim(SimError::Diverged { t_s: t1 }).into());
        }
        if let Some(what) = unphysical(&p1, &v1) {
            return Err(ScenarioError::Sim(SimError::Unphysical { t_s: t1, what }).into());
        }
        self.x = x;
        Ok(())
    }
}

impl<const N: usize, P: Plant<N> + Send> Stepping for StepN<N, P>
where
    P::State: Send,
{
    fn reset(&mut self, pose_world: Vector3<f64>, twist_body: Vector3<f64>) {
        let mut s = self.scenario.clone();
        (s.initial_pose_world, s.initial_twist_body) = (pose_world, twist_body);
        // the scenario built it once already: it builds again
        self.feedback = build_feedback::<N>(&s).unwrap_or(AnyFeedback::Truth);
        self.shown = None;
        self.x0 = self.plant.initial_state(pose_world, twist_body);
        self.x = self.x0;
        self.k = 0;
        self.h_adaptive = self.timing.2 / self.timing.1 as f64;
        self.summary = SummaryAccumulator::new();
        self.guard = self.guard0.clone();
        self.failed = None;
        if let TrajectorySpec::Commanded(c) = &mut self.trajectory {
            c.restart();
            c.follow_mut().restart(pose_world, 0.0);
        }
    }

    fn step(&mut self, u: &[f64], saturated: bool) -> Result<(), StepError> {
        if let Some((t, why)) = &self.failed {
            return Err(StepError::Failed(*t, why.clone()));
        }
        let k = self.k;
        let out = self.step_once(u, saturated);
        if let Err(StepError::Scenario(e)) = &out {
            // time and state stay where it failed, and it stays failed until a reset
            self.k = k;
            self.failed = Some((k as f64 * self.timing.2, e.to_string()));
        }
        out
    }

    fn t_s(&self) -> f64 {
        self.k.min(self.steps) as f64 * self.timing.2
    }

    fn estimate(&mut self) -> Result<(Estimate<f64>, Vec<f64>), StepError> {
        if self.k > self.steps {
            return Err(StepError::Done(self.steps as f64 * self.timing.2));
        }
        let (e, _) = self.shown(self.t_s());
        let w = self.feedback.measured_wheel_speeds().unwrap_or_else(|| self.plant.wheel_speeds(&self.x));
        Ok((e, w.iter().copied().collect()))
    }

    fn trajectory_mut(&mut self) -> &mut TrajectorySpec {
        &mut self.trajectory
    }

    fn shown_info(&mut self) -> Result<(FeedbackInfo, Option<f64>), StepError> {
        if self.k > self.steps {
            return Err(StepError::Done(self.steps as f64 * self.timing.2));
        }
        let (_, info) = self.shown(self.t_s());
        Ok((info, self.feedback.last_measurements().and_then(|m| m.gyro_rad_s)))
    }

    fn reference_now(&mut self) -> Result<Reference<f64>, StepError> {
        if self.k > self.steps {
            return Err(StepError::Done(self.steps as f64 * self.timing.2));
        }
        let t = self.t_s();
        let (e, _) = self.shown(t);
        self.trajectory.advance(t, &e);
        Ok(self.trajectory.sample(t))
    }

    fn pose_world(&self) -> Vector3<f64> {
        self.plant.pose_world(&self.x)
    }

    fn twist_body(&self) -> Vector3<f64> {
        self.plant.twist_body(&self.x)
    }

    fn wheel_speeds(&self) -> Vec<f64> {
        self.plant.wheel_speeds(&self.x).iter().copied().collect()
    }

    fn done(&self) -> bool {
        self.k > self.steps
    }

    fn summary(&self) -> Summary {
        self.summary.summary()
    }
}

/// A scenario's plant, stepped from outside; see the [module](self).
pub struct Stepper {
    inner: Box<dyn Stepping>,
    wheels: usize,
    period_s: f64,
    voltage_limit_v: f64,
    initial: (Vector3<f64>, Vector3<f64>),
}

impl Stepper {
    /// The plant of `s`, at its initial state, with its integrator, its duration and its
    /// controller's voltage limit as the supply.
    pub fn new(s: &Scenario) -> Result<Self, StepError> {
        let n = s.robot.wheel_count();
        crate::with_wheel_count!(n, stepper_n(s), n => Err(ScenarioError::WheelCount(n).into()))
    }
}

fn stepper_n<const N: usize>(s: &Scenario) -> Result<Stepper, StepError> {
    {
        let ControlTiming::Sampled { period_s, substeps, integrator } = s.timing else { return Err(StepError::Continuous) };
        let (plant, controller) = build::<N>(s)?;
        let limit_v = controller.voltage_limit_v();
        let steps = (s.duration_s / period_s).round() as usize;
        let guard = SpeedGuard::for_scenario(s, limit_v);
        let initial = (s.initial_pose_world, s.initial_twist_body);
        fn boxed<const N: usize, P: Plant<N> + Send + 'static>(
            plant: P,
            s: &Scenario,
            timing: (crate::Integrator, usize, f64),
            steps: usize,
            limit_v: f64,
            guard: SpeedGuard,
            feedback: AnyFeedback<N>,
        ) -> Box<dyn Stepping>
        where
            P::State: Send,
        {
            let x0 = plant.initial_state(s.initial_pose_world, s.initial_twist_body);
            Box::new(StepN::<N, P> {
                plant,
                x: x0,
                x0,
                trajectory: s.trajectory.clone(),
                timing,
                steps,
                k: 0,
                h_adaptive: timing.2 / timing.1 as f64,
                limit_v,
                summary: SummaryAccumulator::new(),
                guard: guard.clone(),
                guard0: guard,
                scenario: s.clone(),
                feedback,
                shown: None,
                failed: None,
            })
        }
        let timing = (integrator, substeps, period_s);
        let feedback = build_feedback::<N>(s)?;
        let inner = with_plant!(plant, |p| boxed::<N, _>(p, s, timing, steps, limit_v, guard, feedback));
        Ok(Stepper { inner, wheels: N, period_s, voltage_limit_v: limit_v, initial })
    }
}

impl Stepper {
    /// Back to the scenario's start (or the given pose and body twist), time 0, no samples.
    pub fn reset(&mut self, pose_world: Option<Vector3<f64>>, twist_body: Option<Vector3<f64>>) {
        self.inner.reset(pose_world.unwrap_or(self.initial.0), twist_body.unwrap_or(self.initial.1));
    }

    /// Records the sample at [`Stepper::t_s`] with voltages `u` (V, one per wheel) and holds
    /// them over one control period; at the end time it records and does not integrate.
    /// `saturated`: the controller's own limit changed them (a period is also counted as
    /// saturated when `u` is beyond the supply and clipped here).
    pub fn step(&mut self, u: &[f64], saturated: bool) -> Result<(), StepError> {
        self.inner.step(u, saturated)
    }

    /// Time of the next sample, s.
    pub fn t_s(&self) -> f64 {
        self.inner.t_s()
    }

    /// The true pose, world frame (x m, y m, θ rad).
    pub fn pose_world(&self) -> Vector3<f64> {
        self.inner.pose_world()
    }

    /// The true body twist (V_x m/s, V_y m/s, ω rad/s).
    pub fn twist_body(&self) -> Vector3<f64> {
        self.inner.twist_body()
    }

    /// The wheels' true spins, rad/s.
    pub fn wheel_speeds(&self) -> Vec<f64> {
        self.inner.wheel_speeds()
    }

    /// What the scenario's feedback shows a controller at this sample: the estimate (pose,
    /// body twist) and the wheel spins as measured (the truth under truth feedback). Drawn
    /// once per sample, whether asked for or not: the sensors' noise is the loop's.
    pub fn estimate(&mut self) -> Result<(Estimate<f64>, Vec<f64>), StepError> {
        self.inner.estimate()
    }

    /// The scenario's trajectory (a commanded one takes its twists here).
    pub fn trajectory_mut(&mut self) -> &mut TrajectorySpec {
        self.inner.trajectory_mut()
    }

    /// The reference at [`Stepper::t_s`], a commanded one first moved on to it with what the
    /// feedback shows (the sample [`Stepper::step`] records has this reference).
    pub fn reference_now(&mut self) -> Result<Reference<f64>, StepError> {
        self.inner.reference_now()
    }

    /// What the feedback adds at this sample (slip signal, the fused covariance) and the
    /// gyro's reading, if the robot has one.
    pub fn shown_info(&mut self) -> Result<(FeedbackInfo, Option<f64>), StepError> {
        self.inner.shown_info()
    }

    /// Whether the end time's sample has been recorded.
    pub fn done(&self) -> bool {
        self.inner.done()
    }

    /// The figures of the samples recorded so far (what `summary.json` has).
    pub fn summary(&self) -> Summary {
        self.inner.summary()
    }

    /// Wheels.
    pub fn wheel_count(&self) -> usize {
        self.wheels
    }

    /// The control period, s.
    pub fn period_s(&self) -> f64 {
        self.period_s
    }

    /// The supply's limit, V (infinite for none).
    pub fn voltage_limit_v(&self) -> f64 {
        self.voltage_limit_v
    }
}

/// A scenario's controller on its own: the state it is shown in, voltages out.
pub struct ScenarioController {
    inner: Box<dyn DynController>,
    trajectory: TrajectorySpec,
}

trait DynController: Send {
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>, wheels: Option<&[f64]>) -> (Vec<f64>, bool);
    fn wheels(&self) -> usize;
}

struct ControllerN<const N: usize>(Box<dyn Controller<N> + Send>);

impl<const N: usize> DynController for ControllerN<N> {
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>, wheels: Option<&[f64]>) -> (Vec<f64>, bool) {
        if let Some(w) = wheels.filter(|w| w.len() == N) {
            self.0.measure_wheels(&SVector::from_column_slice(w));
        }
        let c = self.0.command(t_s, estimate, reference);
        (c.u.iter().copied().collect(), c.saturated)
    }

    fn wheels(&self) -> usize {
        N
    }
}

impl ScenarioController {
    /// The controller of `s`, fresh (its state, if it keeps one, at the start).
    pub fn new(s: &Scenario) -> Result<Self, ScenarioError> {
        let n = s.robot.wheel_count();
        // built as the loop builds it: a planned move that replans is wrapped in its replanner
        fn make<const N: usize>(s: &Scenario) -> Result<Box<dyn DynController>, ScenarioError> {
            Ok(Box::new(ControllerN::<N>(build::<N>(s)?.1)))
        }
        let inner = crate::with_wheel_count!(n, make(s), n => Err(ScenarioError::WheelCount(n)))?;
        Ok(Self { inner, trajectory: s.trajectory.clone() })
    }

    /// The voltages at `t_s` for the state shown, and whether the limit changed them;
    /// `wheel_speeds_rad_s` (measured spins) for a controller that detects slip. Refused, with
    /// the value named: a time outside [0, 1e9] s, a pose or twist past a robot's (100 km,
    /// 1e4 rad; 100 m/s, 1e3 rad/s) or not finite, wheel spins of the wrong count or not
    /// finite, and voltages that come out not finite.
    pub fn command(
        &mut self,
        t_s: f64,
        pose_world: Vector3<f64>,
        twist_body: Vector3<f64>,
        wheel_speeds_rad_s: Option<&[f64]>,
    ) -> Result<(Vec<f64>, bool), ScenarioError> {
        let bad = |m: String| Err(ScenarioError::BadInput(m));
        if !(0.0..=1e9).contains(&t_s) {
            return bad(format!("t = {t_s} s: must be a time in [0, 1e9] s"));
        }
        for (what, v, max) in [
            ("pose[0] (m)", pose_world.x, 1e5),
            ("pose[1] (m)", pose_world.y, 1e5),
            ("pose[2] (rad)", pose_world.z, 1e4),
            ("twist[0] (m/s)", twist_body.x, 100.0),
            ("twist[1] (m/s)", twist_body.y, 100.0),
            ("twist[2] (rad/s)", twist_body.z, 1e3),
        ] {
            if v.is_nan() || v.abs() > max {
                let v = if v.abs() >= 1e6 { format!("{v:e}") } else { v.to_string() };
                return bad(format!("{what} = {v}: must be a finite number within ±{max}"));
            }
        }
        if let Some(w) = wheel_speeds_rad_s {
            let n = self.inner.wheels();
            if w.len() != n {
                return bad(format!("wheel_speeds: {} given for a robot with {n} wheels", w.len()));
            }
            if let Some((i, v)) = w.iter().enumerate().find(|(_, v)| !v.is_finite()) {
                return bad(format!("wheel_speeds[{i}] = {v}: must be a finite number of rad/s"));
            }
        }
        let estimate = Estimate { pose_world, twist_body };
        self.trajectory.advance(t_s, &estimate);
        let reference = self.trajectory.sample(t_s);
        self.command_to(t_s, &estimate, &reference, wheel_speeds_rad_s)
    }

    /// [`ScenarioController::command`] towards a given reference (one kept outside, such as
    /// a [`Stepper`]'s commanded twist), the inputs already checked.
    pub fn command_to(
        &mut self,
        t_s: f64,
        estimate: &Estimate<f64>,
        reference: &Reference<f64>,
        wheel_speeds_rad_s: Option<&[f64]>,
    ) -> Result<(Vec<f64>, bool), ScenarioError> {
        let bad = |m: String| Err(ScenarioError::BadInput(m));
        let (u, sat) = self.inner.command(t_s, estimate, reference, wheel_speeds_rad_s);
        if let Some((i, v)) = u.iter().enumerate().find(|(_, v)| !v.is_finite()) {
            return bad(format!("the controller's voltage u{} came out {v} at t = {t_s} s", i + 1));
        }
        Ok((u, sat))
    }

    /// The reference at `t_s`: desired pose, its rate and its acceleration, world frame.
    pub fn reference(&self, t_s: f64) -> Reference<f64> {
        self.trajectory.sample(t_s)
    }
}
