//! The control loop: a controller against a plant, following a trajectory.

use nalgebra::{SVector, Vector3};
use omnitrack_core::onboard::{Input, Limits, Onboard, Wheels};
use omnitrack_core::{Command, Estimate, Reference, Trajectory};

use crate::sensing::sensors::Measurements;

use crate::plant::WheelReport;
use crate::run::controller::Controller;
use crate::sensing::feedback::{Feedback, FeedbackInfo, Truth};

use crate::integrate::{Integrator, rosenbrock_w2_pair, rosenbrock_w2_step, semi_implicit_euler_step};
use crate::ode::{OdeState, adaptive, dp45, rk4_step};
use crate::plant::Plant;

/// When the controller runs.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ControlTiming {
    /// A digital controller: the state is sampled every `period_s` seconds and the voltages
    /// are held for one period (zero-order hold). The plant is integrated with `substeps` RK4
    /// steps per period.
    Sampled {
        /// Control period, s, (0, +∞).
        period_s: f64,
        /// Integrator steps per control period, ≥ 1 (for the adaptive integrator: the first
        /// step it tries is the period over this).
        substeps: usize,
        /// How the plant is integrated over a period.
        integrator: Integrator,
    },
    /// The paper's continuous controller: evaluated at every RK4 stage, step `step_s` seconds.
    /// Samples are observed once per step.
    Continuous {
        /// Integrator step, s, (0, +∞).
        step_s: f64,
    },
}

impl ControlTiming {
    /// In words, for reports: `sampled every 0.001 s (1000 Hz), dormand-prince (rtol 0.001)`.
    pub fn label(&self) -> String {
        match *self {
            ControlTiming::Sampled { period_s, substeps, integrator } => {
                let how = match integrator {
                    Integrator::Rk4 => format!("rk4, {substeps} step(s) per period"),
                    Integrator::SemiImplicitEuler => format!("semi-implicit Euler, {substeps} step(s) per period"),
                    Integrator::RosenbrockW2 => format!("rosenbrock-w2, {substeps} step(s) per period"),
                    Integrator::RosenbrockW2Adaptive { rtol } => format!("rosenbrock-w2 adaptive (rtol {rtol})"),
                    Integrator::DormandPrince45 { rtol } => format!("dormand-prince (rtol {rtol})"),
                };
                format!("sampled every {period_s} s ({} Hz), {how}", 1.0 / period_s)
            }
            ControlTiming::Continuous { step_s } => format!("continuous (evaluated at every RK4 stage, step {step_s} s)"),
        }
    }

    /// Seconds between two observed samples.
    pub fn sample_period_s(&self) -> f64 {
        match *self {
            ControlTiming::Sampled { period_s, .. } => period_s,
            ControlTiming::Continuous { step_s } => step_s,
        }
    }
}

/// What the loop shows its observer once per sample: the state at `t_s` and the command
/// held (or, continuous, evaluated) from `t_s` on.
#[derive(Debug, Clone, Copy)]
pub struct Sample<'a, const N: usize> {
    /// Time, s.
    pub t_s: f64,
    /// True pose, world frame.
    pub pose_world: Vector3<f64>,
    /// True body twist.
    pub twist_body: Vector3<f64>,
    /// `(sin θ, cos θ)` of the true heading `pose_world.z` (the loop computes them once a
    /// period for the plant's step and for the observers).
    pub heading_sin_cos: (f64, f64),
    /// The reference at `t_s`.
    pub reference: &'a Reference<f64>,
    /// The controller's output at `t_s`.
    pub command: &'a Command<f64, N>,
    /// Whether this is the last sample (at the end time; its command is not applied).
    pub last: bool,
    /// Per-wheel quantities, when the plant reports them and an observer asked.
    pub wheels: Option<&'a WheelReport<N>>,
    /// What the controller was shown (the true state under truth feedback).
    pub estimate: &'a Estimate<f64>,
    /// The feedback's slip signal and measurement counts.
    pub feedback: FeedbackInfo,
    /// What the sensors produced at `t_s` (`None` under truth feedback).
    pub measurements: Option<&'a crate::sensing::sensors::Measurements<N>>,
}

impl<const N: usize> Sample<'_, N> {
    /// The true tracking error `X − X_d` (heading wrapped) and its rate, world frame: what
    /// the robot actually did, whatever the controller was shown.
    #[inline]
    pub fn true_error(&self) -> (nalgebra::Vector3<f64>, nalgebra::Vector3<f64>) {
        let (s, c) = self.heading_sin_cos;
        let truth = Estimate { pose_world: self.pose_world, twist_body: self.twist_body };
        omnitrack_core::ctlc::tracking_error(c, s, &truth, self.reference)
    }
}

/// Something that watches a run sample by sample (a log, a summary, progress).
pub trait Observer<const N: usize> {
    /// Called once per sample, in time order.
    fn observe(&mut self, sample: &Sample<'_, N>);

    /// Whether this observer uses [`Sample::wheels`] (which costs the plant an evaluation).
    fn wants_wheels(&self) -> bool {
        false
    }

    /// Whether the run should stop after this sample (cancelled, or the log cannot be written).
    fn stop(&self) -> bool {
        false
    }
}

impl<const N: usize> Observer<N> for () {
    #[inline]
    fn observe(&mut self, _: &Sample<'_, N>) {}
}

impl<const N: usize, O: Observer<N>> Observer<N> for Option<O> {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        if let Some(o) = self {
            o.observe(s);
        }
    }

    fn wants_wheels(&self) -> bool {
        self.as_ref().is_some_and(|o| o.wants_wheels())
    }

    fn stop(&self) -> bool {
        self.as_ref().is_some_and(|o| o.stop())
    }
}

impl<const N: usize, A: Observer<N>, B: Observer<N>> Observer<N> for (A, B) {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        self.0.observe(s);
        self.1.observe(s);
    }

    fn wants_wheels(&self) -> bool {
        self.0.wants_wheels() || self.1.wants_wheels()
    }

    fn stop(&self) -> bool {
        self.0.stop() || self.1.stop()
    }
}

impl<const N: usize, A: Observer<N>, B: Observer<N>, C: Observer<N>> Observer<N> for (A, B, C) {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        self.0.observe(s);
        self.1.observe(s);
        self.2.observe(s);
    }

    fn wants_wheels(&self) -> bool {
        self.0.wants_wheels() || self.1.wants_wheels() || self.2.wants_wheels()
    }

    fn stop(&self) -> bool {
        self.0.stop() || self.1.stop() || self.2.stop()
    }
}

impl<const N: usize, F: FnMut(&Sample<'_, N>)> Observer<N> for F {
    #[inline]
    fn observe(&mut self, s: &Sample<'_, N>) {
        self(s)
    }
}

/// Why a run could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
#[non_exhaustive]
pub enum SimError {
    /// A timing or duration parameter outside its domain.
    #[error("{field} = {value}: {why}")]
    BadTiming {
        /// The parameter.
        field: &'static str,
        /// Its value.
        value: f64,
        /// What it must be.
        why: &'static str,
    },
    /// The state became NaN or infinite.
    #[error("the simulation diverged at t = {t_s} s (the state is no longer finite)")]
    Diverged {
        /// When.
        t_s: f64,
    },
    /// The controller could not answer (an external program timed out, ended or answered
    /// nonsense).
    #[error("the controller failed at t = {t_s} s: {why}")]
    Controller {
        /// When.
        t_s: f64,
        /// What happened, with the line and the period.
        why: String,
    },
    /// An observer asked to stop: the run was cancelled (Ctrl-C) or its log cannot be written.
    #[error("the run was stopped at t = {t_s} s")]
    Stopped {
        /// When.
        t_s: f64,
    },
    /// The state left every physical range (a robot faster than 1 km/s, spinning faster than
    /// 10⁴ rad/s or 1000 km away): the closed loop is unstable, most often a control period or
    /// integrator step too long for the gains or the plant.
    #[error(
        "the run stopped at t = {t_s} s: {what} is no longer physical (the closed loop is unstable; a shorter controller.period_s or more plant.substeps usually cure it)"
    )]
    Unphysical {
        /// When.
        t_s: f64,
        /// What, with its value.
        what: String,
    },
}

/// Whether every component of `pose` and `twist` is finite: `v − v` is 0 for a finite `v` and
/// NaN otherwise, so their sum is 0 exactly when all are (no branch a component).
#[inline]
#[allow(clippy::eq_op)] // `v − v` is the test, not a slip
fn all_finite(pose: &Vector3<f64>, twist: &Vector3<f64>) -> bool {
    let z = |v: &Vector3<f64>| (v.x - v.x) + (v.y - v.y) + (v.z - v.z);
    z(pose) + z(twist) == 0.0
}

#[cfg(test)]
#[test]
fn all_finite_is_false_for_any_nan_or_infinity() {
    let ok = (Vector3::new(1e300, -2.0, 0.0), Vector3::new(-1e300, 5e-324, 3.0));
    assert!(all_finite(&ok.0, &ok.1));
    for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
        for i in 0..6 {
            let (mut p, mut v) = ok;
            if i < 3 {
                p[i] = bad
            } else {
                v[i - 3] = bad
            }
            assert!(!all_finite(&p, &v), "{bad} at {i}");
        }
    }
}

/// What of a state no robot reaches, if anything: speed beyond 1 km/s, yaw rate beyond
/// 10⁴ rad/s, a position 1000 km from the origin. Checked every period, so the test compares
/// squares and takes a root only to say what went wrong (two `hypot` calls a period had cost
/// the Fig. 5 loop an eighth of its time).
#[inline]
pub(crate) fn unphysical(pose: &Vector3<f64>, twist: &Vector3<f64>) -> Option<String> {
    let speed2 = twist.x * twist.x + twist.y * twist.y;
    let distance2 = pose.x * pose.x + pose.y * pose.y;
    // anything else (beyond, or NaN) is decided by the exact test below
    if speed2 <= 1e6 && twist.z.abs() <= 1e4 && distance2 <= 1e12 {
        return None;
    }
    unphysical_what(pose, twist)
}

#[cold]
#[inline(never)]
fn unphysical_what(pose: &Vector3<f64>, twist: &Vector3<f64>) -> Option<String> {
    let speed = twist.x.hypot(twist.y);
    if speed > 1e3 {
        Some(format!("the speed ({speed:.3e} m/s)"))
    } else if twist.z.abs() > 1e4 {
        Some(format!("the yaw rate ({:.3e} rad/s)", twist.z))
    } else if pose.x.hypot(pose.y) > 1e6 {
        Some(format!("the position ({:.3e} m from the origin)", pose.x.hypot(pose.y)))
    } else {
        None
    }
}

/// How a run ended.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SimOutcome<S> {
    /// The plant state at the end time.
    pub final_state: S,
    /// Number of samples observed (control periods plus the final one).
    pub samples: usize,
}

/// Runs `controller` on `plant` from `initial` for `duration_s` seconds, following
/// `trajectory`, feeding back the true state. Samples are observed at `t = k T` for
/// `k = 0..=K`, `K = duration_s / T` rounded.
pub fn simulate<const N: usize, P, C, Tr, O>(
    plant: &P,
    controller: &mut C,
    trajectory: &Tr,
    initial: P::State,
    duration_s: f64,
    timing: ControlTiming,
    observer: &mut O,
) -> Result<SimOutcome<P::State>, SimError>
where
    P: Plant<N>,
    C: Controller<N> + ?Sized,
    Tr: Trajectory<f64> + Clone,
    O: Observer<N> + ?Sized,
{
    simulate_with(plant, controller, &mut Truth, trajectory, initial, duration_s, timing, observer)
}

/// [`simulate`] with the controller shown what `feedback` makes of the state (odometry, a
/// fused estimate, …) instead of the truth. Only truth feedback works with a continuous
/// controller: sensors sample at the control period.
///
/// Never inlined: each instantiation is a function of its own, in which the period, the plant's
/// step and the observers are inlined (inlined into the runner, beside its other loops, they
/// were not, and a batch's Fig. 5 run took 1.4× the loop alone).
#[allow(clippy::too_many_arguments)]
#[inline(never)]
pub fn simulate_with<const N: usize, P, C, F, Tr, O>(
    plant: &P,
    controller: &mut C,
    feedback: &mut F,
    trajectory: &Tr,
    initial: P::State,
    duration_s: f64,
    timing: ControlTiming,
    observer: &mut O,
) -> Result<SimOutcome<P::State>, SimError>
where
    P: Plant<N>,
    C: Controller<N> + ?Sized,
    F: Feedback<N>,
    Tr: Trajectory<f64> + Clone,
    O: Observer<N> + ?Sized,
{
    let (period, substeps, steps) = checked_timing(timing, duration_s, feedback.is_truth())?;
    let wants_wheels = observer.wants_wheels();
    let replans = controller.replans().is_some();
    let mut x = initial;
    let h = period / substeps as f64;
    let mut h_adaptive = h;
    // the robot's side of the period: what runs on the robot, in the simulator
    // (its own copy of the trajectory: a commanded one keeps state as it advances)
    let mut onboard = Onboard::new(feedback.onboard_estimator(), Seam::new(controller), trajectory.clone(), Limits::unchecked());
    for k in 0..=steps {
        let t = k as f64 * period;
        let pose = plant.pose_world(&x);
        let twist = plant.twist_body(&x);
        if !all_finite(&pose, &twist) {
            return Err(SimError::Diverged { t_s: t });
        }
        if let Some(what) = unphysical(&pose, &twist) {
            return Err(SimError::Unphysical { t_s: t, what });
        }
        let heading_sin_cos = pose.z.sin_cos();
        let plant_wheels = plant.wheel_speeds(&x);
        let measurements = feedback.sense(t, plant, &x);
        if let Some(m) = measurements {
            onboard.controller_mut().controller.measure(m);
        }
        onboard.controller_mut().heading = Some((pose.z, heading_sin_cos));
        let out = onboard.period(&period_input(t, measurements, &plant_wheels, Estimate { pose_world: pose, twist_body: twist }));
        // borrowed, not moved out: a 184-byte copy a period was a tenth of the loop's time
        let Some(command) = out.command.as_ref() else {
            // a controller that could not answer commands non-finite voltages, which the
            // period refuses: asked why only then (a call a period through `dyn` otherwise)
            if let Some(why) = onboard.controller().controller.failure() {
                return Err(SimError::Controller { t_s: t, why: why.to_string() });
            }
            return Err(SimError::Diverged { t_s: t });
        };
        let wheels = if wants_wheels { plant.wheel_report(t, &x, &command.u) } else { None };
        // a controller that replans follows its own reference: the run is measured against it
        let followed = if replans { onboard.controller().controller.followed() } else { None };
        observer.observe(&Sample {
            measurements,
            wheels: wheels.as_ref(),
            estimate: &out.estimate,
            feedback: (&out.status.estimator).into(),
            t_s: t,
            pose_world: pose,
            twist_body: twist,
            heading_sin_cos,
            reference: followed.as_ref().unwrap_or(&out.reference),
            command,
            last: k == steps,
        });
        if k == steps {
            break;
        }
        if observer.stop() {
            return Err(SimError::Stopped { t_s: t });
        }
        match timing {
            ControlTiming::Sampled { integrator, .. } => {
                x = hold_period(plant, integrator, substeps, t, period, &x, &command.u, &mut h_adaptive, Some(heading_sin_cos));
            }
            ControlTiming::Continuous { .. } => {
                let controller = &mut *onboard.controller_mut().controller;
                x = rk4_step(
                    |tt, s: &P::State| {
                        let r = trajectory.sample(tt);
                        let est = Estimate { pose_world: plant.pose_world(s), twist_body: plant.twist_body(s) };
                        plant.derivatives(tt, s, &controller.command(tt, &est, &r).u)
                    },
                    t,
                    &x,
                    h,
                );
            }
        }
    }
    Ok(SimOutcome { final_state: x, samples: steps + 1 })
}

/// The control period, the plant's substeps in it and the periods in `duration_s`, or why
/// `timing` cannot run (a continuous controller needs `truth_feedback`).
fn checked_timing(timing: ControlTiming, duration_s: f64, truth_feedback: bool) -> Result<(f64, usize, usize), SimError> {
    if matches!(timing, ControlTiming::Continuous { .. }) && !truth_feedback {
        return Err(SimError::BadTiming {
            field: "timing",
            value: 0.0,
            why: "a continuous controller needs truth feedback (sensors sample at the control period)",
        });
    }
    if !(duration_s.is_finite() && duration_s > 0.0) {
        return Err(SimError::BadTiming { field: "duration_s", value: duration_s, why: "must be a finite number > 0 s" });
    }
    let period = timing.sample_period_s();
    if !(period.is_finite() && period > 0.0) {
        let field = match timing {
            ControlTiming::Sampled { .. } => "period_s",
            ControlTiming::Continuous { .. } => "step_s",
        };
        return Err(SimError::BadTiming { field, value: period, why: "must be a finite number > 0 s" });
    }
    let substeps = match timing {
        ControlTiming::Sampled { substeps, .. } => substeps,
        ControlTiming::Continuous { .. } => 1,
    };
    if substeps == 0 {
        return Err(SimError::BadTiming { field: "substeps", value: 0.0, why: "must be at least 1" });
    }
    let steps = (duration_s / period).round() as usize;
    if steps == 0 {
        return Err(SimError::BadTiming { field: "period_s", value: period, why: "is longer than the run" });
    }
    Ok((period, substeps, steps))
}

/// The onboard loop's input at `t`: the sensors' readings, or (truth feedback) the true
/// `state` with the plant's own wheel spins.
pub(crate) fn period_input<'a, const N: usize>(
    t: f64,
    measurements: Option<&'a Measurements<N>>,
    plant_wheels: &SVector<f64, N>,
    state: Estimate<f64>,
) -> Input<'a, f64, N> {
    match measurements {
        Some(m) => Input { t_s: t, wheels: Wheels::Speeds(m.wheel_speeds_rad_s), gyro_rad_s: m.gyro_rad_s, poses: &m.poses, state: None },
        None => Input { t_s: t, wheels: Wheels::Speeds(*plant_wheels), gyro_rad_s: None, poses: &[], state: Some(state) },
    }
}

/// A simulator [`Controller`] (behind `&mut` or a `Box`) at the onboard loop's controller
/// seam: the measured wheel spins first, then the command (the slip-aware loop keeps its own
/// clock).
///
/// The loop may leave it the heading it has the sine and cosine of (`heading`: θ, sin θ,
/// cos θ) before a period; when the estimate the period shows the controller has that very
/// heading (truth feedback), the controller is given them instead of computing them again.
pub struct Seam<P> {
    /// The controller.
    pub controller: P,
    /// θ with (sin θ, cos θ), for this period, if the loop has them.
    pub heading: Option<(f64, (f64, f64))>,
}

impl<P> Seam<P> {
    /// `controller` at the seam, with no heading given.
    pub fn new(controller: P) -> Self {
        Self { controller, heading: None }
    }
}

impl<P, const N: usize> omnitrack_core::onboard::Controller<f64, N> for Seam<P>
where
    P: core::ops::DerefMut,
    P::Target: Controller<N>,
{
    #[inline]
    fn command(
        &mut self,
        t_s: f64,
        _dt_s: f64,
        estimate: &Estimate<f64>,
        reference: &Reference<f64>,
        w: &SVector<f64, N>,
    ) -> Command<f64, N> {
        self.controller.measure_wheels(w);
        match self.heading.take() {
            // the same θ to the bit: the same sine and cosine
            Some((theta, sin_cos)) if theta.to_bits() == estimate.pose_world.z.to_bits() => {
                self.controller.command_with_heading(t_s, estimate, sin_cos, reference)
            }
            _ => self.controller.command(t_s, estimate, reference),
        }
    }

    fn restart(&mut self) {
        self.controller.restart();
    }
}

/// Integrates `plant` over one control period `[t, t + period]` under voltages `u` held
/// (zero-order hold) with `integrator`: `substeps` fixed steps, or adaptive steps starting
/// from `h_adaptive` (updated to the step the next period should try). `heading_sin_cos`:
/// `(sin θ, cos θ)` of `x`'s heading, if the caller has them (exactly `θ.sin_cos()`).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
pub(crate) fn hold_period<const N: usize, P: Plant<N>>(
    plant: &P,
    integrator: Integrator,
    substeps: usize,
    t: f64,
    period: f64,
    x: &P::State,
    u: &SVector<f64, N>,
    h_adaptive: &mut f64,
    heading_sin_cos: Option<(f64, f64)>,
) -> P::State {
    let h = period / substeps as f64;
    let mut x = *x;
    match integrator {
        Integrator::Rk4 => {
            if let Some(sc) = heading_sin_cos {
                x = plant.step_from_heading(t, &x, u, h, sc);
            } else {
                x = plant.step(t, &x, u, h);
            }
            for j in 1..substeps {
                x = plant.step(t + j as f64 * h, &x, u, h);
            }
        }
        Integrator::RosenbrockW2 => {
            for j in 0..substeps {
                x = rosenbrock_w2_step(plant, t + j as f64 * h, &x, u, h);
            }
        }
        Integrator::SemiImplicitEuler => {
            for j in 0..substeps {
                x = semi_implicit_euler_step(plant, t + j as f64 * h, &x, u, h);
            }
        }
        Integrator::RosenbrockW2Adaptive { rtol } => {
            let (x1, h_next) =
                adaptive(|tt, s: &P::State, hh| rosenbrock_w2_pair(plant, tt, s, u, hh), t, &x, t + period, rtol, 2, *h_adaptive);
            x = x1;
            *h_adaptive = h_next.min(period);
        }
        Integrator::DormandPrince45 { rtol } => {
            let (x1, h_next, _) = dp45(|tt, s: &P::State| plant.derivatives(tt, s, u), t, &x, t + period, rtol, *h_adaptive);
            x = x1;
            *h_adaptive = h_next.min(period);
        }
    }
    x
}

/// Integrates `plant` open loop under fixed voltages `u` for `duration_s` with `steps` RK4
/// steps; returns the final state.
pub fn integrate_open_loop<const N: usize, P: Plant<N>>(
    plant: &P,
    initial: P::State,
    u: &SVector<f64, N>,
    duration_s: f64,
    steps: usize,
) -> P::State
where
    P::State: OdeState,
{
    let h = duration_s / steps.max(1) as f64;
    let mut x = initial;
    for j in 0..steps.max(1) {
        x = plant.step(j as f64 * h, &x, u, h);
    }
    x
}
