//! Building a [`Scenario`] into its plant, controller and feedback, and running it: the
//! step-stability check, the speed guard, progress, the log and the summary.

use std::time::Instant;

use crate::plant::Plant;
use crate::record::log::{Log, LogRecorder};
use crate::record::measurements::MeasurementRecorder;
use crate::record::summary::{GoalWatch, Summary, SummaryAccumulator};
use crate::run::closed_loop::{ControlTiming, Observer, Sample, SimError, simulate_with};
use crate::run::controller::Controller;
use crate::run::preflight::{Infeasible, PreflightReport, check_supply};
use crate::sensing::feedback::{Feedback, FeedbackInfo, Sensed, Truth};
use crate::sensing::spec::FeedbackSpec;
use crate::spec::controller::ControllerSpec;
use crate::spec::error::ScenarioError;
use crate::spec::plant::{AnyPlant, PlantSpec, with_plant};
use crate::spec::robot::RobotSpec;
use crate::spec::scenario::{Scenario, SupplyCheck};
use crate::spec::trajectory::TrajectorySpec;
use omnitrack_core::{Estimate, Trajectory};

/// How to run.
#[derive(Default)]
pub struct RunOptions<'a> {
    /// Keep samples in [`RunResult::log`] (off for benchmarks).
    pub record_log: bool,
    /// Keep only every k-th sample (and the last) in that log; 0 or 1: every one. The
    /// summary always sees every sample.
    pub log_stride: usize,
    /// Every sample, as a CSV row with the log's columns, written here while the run goes:
    /// memory stays bounded however long the run.
    pub stream_csv: Option<&'a mut dyn std::io::Write>,
    /// What the sensors produced, as `measurements.csv` rows ([`crate::record::measurements`]),
    /// written here while the run goes; only for a scenario with sensors (`[feedback]`).
    pub measurements_csv: Option<&'a mut dyn std::io::Write>,
    /// Every sample as a [`crate::record::sink::Frame`], given here while the run goes (the ROS 2
    /// bag); an error it returns stops the run.
    pub frames: Option<&'a mut dyn crate::record::sink::FrameSink>,
    /// Called now and then with the fraction of simulated time done, [0, 1].
    pub progress: Option<&'a mut dyn FnMut(f64)>,
    /// Set (e.g. by a Ctrl-C handler) to stop the run at the next sample.
    pub cancel: Option<&'a std::sync::atomic::AtomicBool>,
    /// Supply checks already made (a batch's): a run whose check is there skips it.
    pub supply_cache: Option<&'a SupplyCache>,
}

/// What a run produced.
#[derive(Debug, Clone, PartialEq)]
pub struct RunResult {
    /// Every sample (empty unless asked for).
    pub log: Log,
    /// The tracking figures.
    pub summary: Summary,
    /// The supply check's finding (None when it was off).
    pub preflight: Option<PreflightReport>,
    /// Things the user should know (e.g. an infeasible motion run anyway).
    pub warnings: Vec<String>,
    /// Number of wheels.
    pub wheel_count: usize,
    /// The voltage limit, V (infinite when unlimited).
    pub voltage_limit_v: f64,
    /// How many times a controller that replans made its plan afresh (`None`: it does not).
    pub replans: Option<usize>,
    /// How the robot met a moving goal, for a move to one.
    pub intercept: Option<crate::record::summary::Intercept>,
}

/// The supply checks of a batch's runs, kept: runs that differ only in what the check does not
/// read (the plant's robot, the floor, the start, the sensors) share one check, and a run that
/// changes the controller, its robot, the trajectory, the duration or the period gets its own.
/// Shared by the batch's threads; it keeps the last 16 checks.
#[derive(Debug, Default)]
pub struct SupplyCache {
    entries: std::sync::Mutex<Vec<(SupplyKey, Result<PreflightReport, Infeasible>)>>,
}

/// Everything [`check_supply`] (and its proposal) reads.
#[derive(Debug, Clone, PartialEq)]
struct SupplyKey {
    controller: ControllerSpec,
    robot: RobotSpec,
    trajectory: TrajectorySpec,
    duration_s: f64,
    period_s: f64,
}

impl SupplyCache {
    /// Nothing checked yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// How many checks it holds.
    pub fn len(&self) -> usize {
        self.entries.lock().map_or(0, |e| e.len())
    }

    /// Whether it holds none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn get_or_check(
        &self,
        s: &Scenario,
        check: impl FnOnce() -> Result<PreflightReport, Infeasible>,
    ) -> Result<PreflightReport, Infeasible> {
        let key = SupplyKey {
            controller: s.controller.clone(),
            robot: s.controller.own_robot().unwrap_or(&s.robot).clone(),
            trajectory: s.trajectory.clone(),
            duration_s: s.duration_s,
            period_s: s.timing.sample_period_s(),
        };
        // a poisoned lock (a run panicked) only costs the cache
        if let Ok(entries) = self.entries.lock()
            && let Some((_, found)) = entries.iter().find(|(k, _)| *k == key)
        {
            return found.clone();
        }
        let found = check();
        if let Ok(mut entries) = self.entries.lock()
            && !entries.iter().any(|(k, _)| *k == key)
        {
            if entries.len() == 16 {
                let _oldest = entries.remove(0);
            }
            entries.push((key, found.clone()));
        }
        found
    }
}

pub(crate) enum AnyFeedback<const N: usize> {
    Truth,
    Sensed(Box<Sensed<N>>),
}

impl<const N: usize> Feedback<N> for AnyFeedback<N> {
    #[inline]
    fn estimate<P: Plant<N>>(&mut self, t: f64, plant: &P, s: &P::State) -> (Estimate<f64>, FeedbackInfo) {
        match self {
            AnyFeedback::Truth => Truth.estimate(t, plant, s),
            AnyFeedback::Sensed(f) => f.estimate(t, plant, s),
        }
    }

    fn sense<P: Plant<N>>(&mut self, t: f64, plant: &P, s: &P::State) -> Option<&crate::sensing::sensors::Measurements<N>> {
        match self {
            AnyFeedback::Truth => None,
            AnyFeedback::Sensed(f) => f.sense(t, plant, s),
        }
    }

    fn onboard_estimator(&self) -> Option<omnitrack_core::Estimator<f64, N, { crate::sensing::feedback::HISTORY }>> {
        match self {
            AnyFeedback::Truth => None,
            AnyFeedback::Sensed(f) => f.onboard_estimator(),
        }
    }

    fn is_truth(&self) -> bool {
        matches!(self, AnyFeedback::Truth)
    }

    fn measured_wheel_speeds(&self) -> Option<nalgebra::SVector<f64, N>> {
        match self {
            AnyFeedback::Truth => None,
            AnyFeedback::Sensed(f) => f.measured_wheel_speeds(),
        }
    }

    fn last_measurements(&self) -> Option<&crate::sensing::sensors::Measurements<N>> {
        match self {
            AnyFeedback::Truth => None,
            AnyFeedback::Sensed(f) => f.last_measurements(),
        }
    }

    fn applied(&mut self, u_v: &nalgebra::SVector<f64, N>) {
        if let AnyFeedback::Sensed(f) = self {
            f.applied(u_v);
        }
    }
}

pub(crate) fn build_feedback<const N: usize>(s: &Scenario) -> Result<AnyFeedback<N>, ScenarioError> {
    Ok(match &s.feedback {
        FeedbackSpec::Truth => AnyFeedback::Truth,
        _ => AnyFeedback::Sensed(Box::new(s.sensed::<N>()?)),
    })
}

pub(crate) type Parts<const N: usize> = (AnyPlant<N>, Box<dyn Controller<N> + Send>);

pub(crate) fn build<const N: usize>(s: &Scenario) -> Result<Parts<N>, ScenarioError> {
    let plant = s.plant.build::<N>(&s.robot, &s.timing)?;
    let mut controller = s.controller.build::<N>(&s.robot)?;
    if let TrajectorySpec::Planned(p) = &s.trajectory
        && p.online.as_ref().is_some_and(|o| o.moving.is_none_or(|m| m.replan))
    {
        let robot = s.controller.own_robot().unwrap_or(&s.robot);
        let inner = controller;
        controller = Box::new(crate::motion::replanning::Replanning::new(inner, robot, p)?.expect("online settings checked above"));
    }
    if matches!(s.trajectory, TrajectorySpec::Commanded(_)) && matches!(s.timing, ControlTiming::Continuous { .. }) {
        return Err(ScenarioError::Sim(SimError::BadTiming {
            field: "controller.timing",
            value: 0.0,
            why: "a commanded twist moves on once a period: the controller runs sampled, not continuous",
        }));
    }
    if controller.is_stateful() && matches!(s.timing, ControlTiming::Continuous { .. }) {
        return Err(ScenarioError::Sim(SimError::BadTiming {
            field: "controller.timing",
            value: 0.0,
            why: "the slip-aware controller keeps state between periods: it runs sampled, not continuous",
        }));
    }
    Ok((plant, controller))
}

struct Progress<'a, 'b> {
    report: &'a mut Option<&'b mut dyn FnMut(f64)>,
    cancel: Option<&'b std::sync::atomic::AtomicBool>,
    every: usize,
    count: usize,
    duration_s: f64,
}

impl<const N: usize> Observer<N> for Progress<'_, '_> {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        self.count += 1;
        if self.count.is_multiple_of(self.every)
            && let Some(f) = self.report.as_mut()
        {
            f(s.t_s / self.duration_s);
        }
    }

    fn stop(&self) -> bool {
        self.cancel.is_some_and(|c| c.load(std::sync::atomic::Ordering::Relaxed))
    }
}

/// Stops a run whose robot goes faster than energy allows (see [`ScenarioError::ObstacleModel`]).
#[derive(Debug, Clone)]
pub(crate) struct SpeedGuard {
    pub(crate) bound_m_s: f64,
    pub(crate) tripped: Option<(f64, f64)>,
}

impl SpeedGuard {
    /// The fastest a robot of `s` can go: its motors' no-load rim speed at the voltage limit (or
    /// its start, if faster), plus the fall from the highest edge, plus every push's impulse;
    /// with 2 % and 5 cm/s to spare. Infinite (no guard) without obstacles or voltage limit.
    pub(crate) fn for_scenario(s: &Scenario, limit_v: f64) -> Self {
        let PlantSpec::Slipping { slip, terrain } = &s.plant else { return Self { bound_m_s: f64::INFINITY, tripped: None } };
        if terrain.obstacles.is_empty() || !limit_v.is_finite() {
            return Self { bound_m_s: f64::INFINITY, tripped: None };
        }
        let p = &s.robot.params;
        let rim = limit_v / (p.back_emf_constant * p.gear_ratio) * p.wheel_radius;
        let v0 = s.initial_twist_body.x.hypot(s.initial_twist_body.y);
        let h = terrain.obstacles.iter().map(|o| o.height_m).fold(0.0, f64::max);
        let pushes: f64 = terrain.pushes.iter().map(|q| q.duration_s * q.force_world_n[0].hypot(q.force_world_n[1])).sum::<f64>() / p.mass;
        let v = rim.max(v0);
        Self { bound_m_s: 1.02 * (v * v + 2.0 * slip.contact.gravity_m_s2 * h).sqrt() + pushes + 0.05, tripped: None }
    }
}

impl<const N: usize> Observer<N> for SpeedGuard {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        // squares: a root only when the guard trips (without obstacles the bound is +∞)
        let v2 = s.twist_body.x * s.twist_body.x + s.twist_body.y * s.twist_body.y;
        if v2 > self.bound_m_s * self.bound_m_s && self.tripped.is_none() {
            let v = s.twist_body.x.hypot(s.twist_body.y);
            if v > self.bound_m_s {
                self.tripped = Some((s.t_s, v));
            }
        }
    }

    fn stop(&self) -> bool {
        self.tripped.is_some()
    }
}

fn initial<const N: usize, P: Plant<N>>(plant: &P, s: &Scenario) -> P::State {
    plant.initial_state(s.initial_pose_world, s.initial_twist_body)
}

pub(super) fn run_n<const N: usize>(s: &Scenario, mut options: RunOptions<'_>) -> Result<RunResult, ScenarioError> {
    let (plant, mut controller) = build::<N>(s)?;
    let mut warnings = Vec::new();
    let preflight = match s.supply_check {
        SupplyCheck::Off => None,
        _ if controller.required_voltages(&s.trajectory.sample(0.0)).is_none() => None,
        mode => {
            let check = || {
                check_supply(&*controller, &s.trajectory, s.duration_s, s.timing.sample_period_s()).map_err(|mut e| {
                    e.proposal =
                        s.trajectory.time_scaled_proposal(s.controller.own_robot().unwrap_or(&s.robot), s.duration_s, e.report.limit_v);
                    e
                })
            };
            let checked = match options.supply_cache {
                Some(cache) => cache.get_or_check(s, check),
                None => check(),
            };
            match checked {
                Ok(r) => Some(r),
                Err(e) if mode == SupplyCheck::Warn => {
                    warnings.push(e.to_string());
                    Some(e.report)
                }
                Err(e) => return Err(e.into()),
            }
        }
    };
    let limit = controller.voltage_limit_v();
    let progress = Progress { report: &mut options.progress, cancel: options.cancel, every: 1000, count: 0, duration_s: s.duration_s };
    let wheels = plant.reports_wheels();
    let mut feedback = build_feedback::<N>(s)?;
    let estimates = !feedback.is_truth();
    let c = &mut *controller;
    let keep = options.record_log.then_some(options.log_stride.max(1));
    let guard = SpeedGuard::for_scenario(s, limit);
    let bound_m_s = guard.bound_m_s;
    let tripped = |guard: &SpeedGuard, stopped: bool| match guard.tripped {
        Some((t_s, speed_m_s)) if stopped => Some(ScenarioError::ObstacleModel { t_s, speed_m_s, bound_m_s }),
        _ => None,
    };
    // a moving goal's figures: the true state against where the goal really is
    let watch = match &s.trajectory {
        TrajectorySpec::Planned(p) => p.online.as_ref().and_then(|o| o.moving).map(|m| GoalWatch::new(m.goal)),
        _ => None,
    };
    let (summary, log, intercept) = with_plant!(&plant, |p| {
        let x0 = initial(p, s);
        if keep.is_some() || options.stream_csv.is_some() || options.frames.is_some() {
            let mut rec = LogRecorder::<N>::new(wheels, estimates).keep_every(keep);
            if let Some(w) = options.stream_csv.take() {
                rec = rec.streaming(w);
            }
            let measured = match options.measurements_csv.take() {
                Some(w) if estimates => Some(MeasurementRecorder::<N>::new(w).map_err(|e| ScenarioError::LogWrite(e.to_string()))?),
                _ => None,
            };
            let frames = options.frames.take().map(crate::record::sink::SinkObserver::new);
            let mut obs = (SummaryAccumulator::new(), rec, ((progress, guard, measured), (frames, watch)));
            let ran = simulate_with(p, c, &mut feedback, &s.trajectory, x0, s.duration_s, s.timing, &mut obs);
            let (summary, rec, ((_, guard, measured), (frames, watch))) = obs;
            let (log, written) = rec.finish();
            written.map_err(|e| ScenarioError::LogWrite(e.to_string()))?;
            if let Some(f) = frames {
                f.finish().map_err(|e| ScenarioError::LogWrite(e.to_string()))?;
            }
            if let Some(m) = measured {
                m.finish().map_err(|e| ScenarioError::LogWrite(e.to_string()))?;
            }
            if let Some(e) = tripped(&guard, matches!(ran, Err(SimError::Stopped { .. }))) {
                return Err(e);
            }
            ran?;
            (summary.summary(), log, watch.map(|w| w.intercept()))
        } else {
            let mut obs = (SummaryAccumulator::new(), (progress, guard), watch);
            let ran = simulate_with(p, c, &mut feedback, &s.trajectory, x0, s.duration_s, s.timing, &mut obs);
            if let Some(e) = tripped(&obs.1.1, matches!(ran, Err(SimError::Stopped { .. }))) {
                return Err(e);
            }
            ran?;
            (obs.0.summary(), Log::default(), obs.2.map(|w| w.intercept()))
        }
    });
    if summary.saturated_fraction > 0.0 {
        warnings.push(format!(
            "the voltage limit of {limit} V was active in {:.1}% of the control periods",
            100.0 * summary.saturated_fraction
        ));
    }
    Ok(RunResult { log, summary, preflight, warnings, wheel_count: N, voltage_limit_v: limit, replans: c.replans(), intercept })
}

pub(super) fn set_up_n<const N: usize>(s: &Scenario) -> Result<(), ScenarioError> {
    let _parts = build::<N>(s)?;
    let _feedback = build_feedback::<N>(s)?;
    Ok(())
}

pub(super) fn peak_n<const N: usize>(s: &Scenario) -> Result<Option<f64>, ScenarioError> {
    let c = s.controller.build::<N>(&s.robot)?;
    if c.required_voltages(&s.trajectory.sample(0.0)).is_none() {
        return Ok(None);
    }
    Ok(Some(match check_supply(&*c, &s.trajectory, s.duration_s, s.timing.sample_period_s()) {
        Ok(r) => r.peak_required_v,
        Err(e) => e.report.peak_required_v,
    }))
}

pub(super) fn time_n<const N: usize>(s: &Scenario, repeat: usize) -> Result<Vec<f64>, ScenarioError> {
    let (plant, _) = build::<N>(s)?;
    let mut times = Vec::with_capacity(repeat);
    with_plant!(&plant, |p| {
        let x0 = initial(p, s);
        for _ in 0..repeat {
            let mut controller = s.controller.build::<N>(&s.robot)?;
            let mut summary = SummaryAccumulator::new();
            let mut feedback = build_feedback::<N>(s)?;
            let t0 = Instant::now();
            let out = simulate_with(p, &mut *controller, &mut feedback, &s.trajectory, x0, s.duration_s, s.timing, &mut summary)?;
            times.push(t0.elapsed().as_secs_f64());
            std::hint::black_box((out.samples, summary.summary()));
        }
    });
    Ok(times)
}

/// Running a scenario: the runtime wheel count becomes the const generic here, once for each
/// entry point.
impl Scenario {
    fn check_wheels(&self) -> Result<usize, ScenarioError> {
        let n = self.robot.wheel_count();
        if let Some(r) = self.controller.own_robot()
            && r.wheel_count() != n
        {
            return Err(ScenarioError::WheelCountMismatch { plant: n, controller: r.wheel_count() });
        }
        Ok(n)
    }

    /// Runs the scenario.
    pub fn run(&self, options: RunOptions<'_>) -> Result<RunResult, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, run_n(self, options), n => Err(ScenarioError::WheelCount(n)))
    }

    /// Everything a run does before its first sample, without the run: the plant (with the
    /// step-stability check), the controller, the feedback. An error where the run would
    /// fail before it starts.
    pub fn set_up(&self) -> Result<(), ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, set_up_n(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// The largest voltage following the reference exactly needs under the controller's
    /// model, V (`None` for a controller without a model, an open loop).
    pub fn required_peak_voltage(&self) -> Result<Option<f64>, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, peak_n(self), n => Err(ScenarioError::WheelCount(n)))
    }

    /// Runs the closed loop `repeat` times (built once, no log, no preflight) and returns the
    /// wall time of each run, seconds.
    pub fn time_runs(&self, repeat: usize) -> Result<Vec<f64>, ScenarioError> {
        let n = self.check_wheels()?;
        crate::with_wheel_count!(n, time_n(self, repeat), n => Err(ScenarioError::WheelCount(n)))
    }
}
