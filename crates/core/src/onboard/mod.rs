//! The robot's whole control period, once: what runs on the robot's microcontroller every
//! period, and what the simulator, the bridge (`omnitrack control --stdio`) and the firmware
//! all drive.
//!
//! In, the period's [`Input`]: the time, the wheels (spins or encoder counts), the gyro if
//! any, the pose measurements that arrived with their capture times, or a full state from
//! outside (the simulator's truth, a motion-capture system). Out, an [`Output`]: the wheel
//! voltages and a [`Status`]. In between, in this order:
//!
//! 1. **Checks.** A time that goes back restarts the estimator and the controller (a driver
//!    was restarted); a time that does not advance, a wheel spin or yaw rate beyond its
//!    plausible range, or a non-finite reading is refused (0 V, nothing remembered of it).
//! 2. **Watchdog.** A gap longer than `max_gap_s` since the previous measurement: 0 V, and
//!    the estimate coasts over the gap.
//! 3. **Estimate.** Encoder counts become spins; odometry (with its slip signal), the gyro
//!    and delayed poses are fused ([`Estimator`]).
//! 4. **Control.** The [`Controller`] (the CTLC, the slip-aware controller) turns the
//!    estimate and the reference into voltages within its limit; a non-finite command (the
//!    estimate went astray) is answered with 0 V and restarts both.
//!
//! No allocation, no panics; `T` is `f32` on a microcontroller and `f64` in the simulator.

pub mod columns;
mod estimator;

use nalgebra::{SVector, Vector3};

pub use estimator::{Estimator, EstimatorStatus};

use crate::ctlc::{Command, Ctlc};
use crate::real::Real;
use crate::slip_aware::SlipAware;
use crate::state::Estimate;
use crate::trajectory::{Reference, Trajectory};

/// A control law as the onboard loop sees it.
pub trait Controller<T: Real, const N: usize> {
    /// The command at `t_s`, `dt_s` after the previous one (0 at the first period and after a
    /// restart), from the estimate, the reference and the measured wheel spins (rad/s).
    fn command(
        &mut self,
        t_s: T,
        dt_s: T,
        estimate: &Estimate<T>,
        reference: &Reference<T>,
        wheel_speeds_rad_s: &SVector<T, N>,
    ) -> Command<T, N>;

    /// Forgets its state (a restart).
    fn restart(&mut self) {}
}

impl<T: Real, const N: usize> Controller<T, N> for Ctlc<T, N> {
    #[inline]
    fn command(&mut self, _t: T, _dt: T, estimate: &Estimate<T>, reference: &Reference<T>, _w: &SVector<T, N>) -> Command<T, N> {
        self.update(estimate, reference)
    }
}

impl<T: Real, const N: usize> Controller<T, N> for SlipAware<T, N> {
    #[inline]
    fn command(&mut self, _t: T, dt_s: T, estimate: &Estimate<T>, reference: &Reference<T>, w: &SVector<T, N>) -> Command<T, N> {
        self.update(dt_s, estimate, reference, Some(w))
    }

    fn restart(&mut self) {
        self.reset();
    }
}

/// The wheels' reading in one period.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Wheels<T: Real, const N: usize> {
    /// Spins at the wheel, rad/s.
    Speeds(SVector<T, N>),
    /// Encoder counts on the motor shafts since start (cumulative); the spins are their
    /// differences over the period, through `rad_per_count`.
    Counts([i64; N]),
}

/// One period's measurements.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Input<'a, T: Real, const N: usize> {
    /// Measurement time, s (increasing).
    pub t_s: T,
    /// The wheels.
    pub wheels: Wheels<T, N>,
    /// Yaw rate, rad/s, if the robot has a gyro.
    pub gyro_rad_s: Option<T>,
    /// Pose measurements `(taken at s, (x m, y m, θ rad))` that arrived this period.
    pub poses: &'a [(T, Vector3<T>)],
    /// A full state from outside (the simulator's truth, a motion-capture system): when
    /// given, the estimator is bypassed.
    pub state: Option<Estimate<T>>,
}

/// What happened to a period, beyond control as usual.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event<T: Real> {
    /// Controlled as usual.
    None,
    /// The time went back (a restarted driver): the estimator and controller restarted at
    /// this period, which was then controlled.
    Restarted {
        /// The previous period's time, s.
        previous_s: T,
    },
    /// The time did not advance: refused, 0 V.
    TimeNotIncreasing {
        /// The previous period's time, s.
        previous_s: T,
    },
    /// A wheel spin or yaw rate beyond its range, or not finite: refused, 0 V.
    Implausible {
        /// Which: 0 the gyro, 1..=N a wheel.
        which: usize,
        /// The value, rad/s.
        value: T,
        /// Its bound, rad/s.
        limit: T,
    },
    /// The watchdog: this long since the previous measurement; 0 V, the estimate coasted.
    Gap {
        /// The gap, s.
        gap_s: T,
        /// The watchdog's limit, s.
        max_s: T,
    },
    /// The controller's voltages were not finite: 0 V, and the estimator and controller
    /// restarted.
    NonFiniteCommand,
    /// No state: the input carried none and the loop has no estimator.
    NoState,
}

/// How the period went.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Status<T: Real> {
    /// What happened, if anything.
    pub event: Event<T>,
    /// Whether the voltage limit changed the controller's voltages.
    pub saturated: bool,
    /// The estimator's slip signal, pose counts and covariance (default without one).
    pub estimator: EstimatorStatus<T>,
}

/// One period's answer.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Output<T: Real, const N: usize> {
    /// The wheel voltages to apply until the next period, V (0 on any event but a restart).
    pub u_v: SVector<T, N>,
    /// The controller's whole command, when it ran.
    pub command: Option<Command<T, N>>,
    /// The estimate the controller was shown.
    pub estimate: Estimate<T>,
    /// The reference at this period's time (NaN when the period was refused).
    pub reference: Reference<T>,
    /// The wheel spins the period was given, rad/s (from counts, their differences over the
    /// period; 0 when the period was refused).
    pub wheel_speeds_rad_s: SVector<T, N>,
    /// How the period went.
    pub status: Status<T>,
}

/// The limits the onboard loop checks its input against.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Limits<T: Real> {
    /// A gap between two measurement times longer than this trips the watchdog, s (0, +∞].
    pub max_gap_s: T,
    /// Wheel spins beyond this are refused, rad/s.
    pub max_wheel_speed_rad_s: T,
    /// Yaw rates beyond this are refused, rad/s.
    pub max_gyro_rad_s: T,
    /// Wheel radians per encoder count (for [`Wheels::Counts`]).
    pub rad_per_count: T,
    /// The control period the board's timer keeps, s: a time step within a quarter of it is
    /// taken as exactly it (`f32` stamps lose 0.1 % of a 1 ms period by t = 10 s, and every
    /// integrator in the loop would see it); 0: the stamps' own differences.
    pub period_s: T,
}

impl<T: Real> Limits<T> {
    /// No watchdog and no range checks (a simulator, whose clock never stops and whose
    /// readings are never corrupted; non-finite readings are still refused).
    pub fn unchecked() -> Self {
        let inf = T::lit(f64::INFINITY);
        Self { max_gap_s: inf, max_wheel_speed_rad_s: inf, max_gyro_rad_s: inf, rad_per_count: T::zero(), period_s: T::zero() }
    }
}

/// The robot's control period: estimator, reference, controller, limit and watchdog.
#[derive(Debug, Clone)]
pub struct Onboard<T: Real, C, Tr, const N: usize, const H: usize> {
    estimator: Option<Estimator<T, N, H>>,
    controller: C,
    trajectory: Tr,
    limits: Limits<T>,
    t_prev: Option<T>,
    counts_prev: Option<[i64; N]>,
}

impl<T: Real, C: Controller<T, N>, Tr: Trajectory<T>, const N: usize, const H: usize> Onboard<T, C, Tr, N, H> {
    /// The loop of `controller` following `trajectory`, estimating with `estimator` (`None`:
    /// every input carries its state).
    #[inline(always)]
    pub fn new(estimator: Option<Estimator<T, N, H>>, controller: C, trajectory: Tr, limits: Limits<T>) -> Self {
        Self { estimator, controller, trajectory, limits, t_prev: None, counts_prev: None }
    }

    /// The controller.
    pub fn controller(&self) -> &C {
        &self.controller
    }

    /// The controller, to change (the continuous loop evaluates it between periods).
    pub fn controller_mut(&mut self) -> &mut C {
        &mut self.controller
    }

    /// The estimator, if the loop has one.
    pub fn estimator(&self) -> Option<&Estimator<T, N, H>> {
        self.estimator.as_ref()
    }

    /// The trajectory.
    pub fn trajectory(&self) -> &Tr {
        &self.trajectory
    }

    /// The trajectory, to change (a [`crate::twist::TwistFollow`] takes its commands here).
    pub fn trajectory_mut(&mut self) -> &mut Tr {
        &mut self.trajectory
    }

    /// Starts afresh: the estimator at its start, the controller without state.
    pub fn restart(&mut self) {
        if let Some(e) = self.estimator.as_mut() {
            e.restart();
        }
        self.controller.restart();
        self.t_prev = None;
        self.counts_prev = None;
    }

    #[cold]
    #[inline(never)]
    fn refuse(&self, event: Event<T>, estimate: Option<Estimate<T>>) -> Output<T, N> {
        let nan = Vector3::from_element(T::lit(f64::NAN));
        let estimate = estimate.unwrap_or(Estimate { pose_world: nan, twist_body: nan });
        let estimator = self.estimator.as_ref().map(|e| *e.status()).unwrap_or_default();
        let reference = Reference { pose_world: nan, velocity_world: nan, accel_world: nan };
        Output {
            u_v: SVector::zeros(),
            command: None,
            estimate,
            reference,
            wheel_speeds_rad_s: SVector::zeros(),
            status: Status { event, saturated: false, estimator },
        }
    }

    /// The refusal of the first wheel spin that is not finite or beyond its range.
    #[cold]
    #[inline(never)]
    fn refuse_wheel(&self, speeds: &SVector<T, N>) -> Output<T, N> {
        let max = self.limits.max_wheel_speed_rad_s;
        let k = speeds.iter().position(|w| !(w.is_finite() && w.abs() <= max)).unwrap_or(0);
        self.refuse(Event::Implausible { which: k + 1, value: speeds[k], limit: max }, None)
    }

    /// One period.
    #[inline(always)]
    pub fn period(&mut self, input: &Input<'_, T, N>) -> Output<T, N> {
        let t = input.t_s;
        let mut event = Event::None;
        if !t.is_finite() {
            return self.refuse(Event::TimeNotIncreasing { previous_s: self.t_prev.unwrap_or(T::zero()) }, None);
        }
        if let Some(tp) = self.t_prev {
            if t < tp {
                self.restart();
                event = Event::Restarted { previous_s: tp };
            } else if t == tp {
                return self.refuse(Event::TimeNotIncreasing { previous_s: tp }, None);
            }
        }
        let mut dt = self.t_prev.map_or(T::zero(), |tp| t - tp);
        let p = self.limits.period_s;
        if p > T::zero() && (dt - p).abs() < p * T::lit(0.25) {
            dt = p;
        }
        if dt > self.limits.max_gap_s {
            // nothing is known of the gap: the estimate coasts, the counts restart from here
            self.t_prev = Some(t);
            if let Wheels::Counts(now) = input.wheels {
                self.counts_prev = Some(now);
            }
            if let Some(e) = self.estimator.as_mut() {
                e.coast_to(t);
                e.applied(&SVector::zeros());
            }
            return self.refuse(Event::Gap { gap_s: dt, max_s: self.limits.max_gap_s }, None);
        }
        // the wheel spins, checked before anything is remembered of this period
        let speeds = match input.wheels {
            Wheels::Speeds(w) => w,
            Wheels::Counts(now) => match (self.counts_prev, dt > T::zero()) {
                (Some(prev), true) => SVector::from_fn(|i, _| T::lit(now[i].wrapping_sub(prev[i]) as f64) * self.limits.rad_per_count / dt),
                _ => SVector::zeros(),
            },
        };
        // one test a wheel without a branch; which wheel, only when one fails
        let max = self.limits.max_wheel_speed_rad_s;
        if !speeds.iter().fold(true, |ok, w| ok & w.is_finite() & (w.abs() <= max)) {
            return self.refuse_wheel(&speeds);
        }
        if let Some(g) = input.gyro_rad_s
            && !(g.is_finite() && g.abs() <= self.limits.max_gyro_rad_s)
        {
            return self.refuse(Event::Implausible { which: 0, value: g, limit: self.limits.max_gyro_rad_s }, None);
        }
        if let Wheels::Counts(now) = input.wheels {
            self.counts_prev = Some(now);
        }
        self.t_prev = Some(t);
        let estimate = match (input.state, self.estimator.as_mut()) {
            (Some(s), _) => s,
            (None, Some(e)) => e.step_by(t, dt, &speeds, input.gyro_rad_s, input.poses),
            (None, None) => return self.refuse(Event::NoState, None),
        };
        self.trajectory.advance(t, &estimate);
        let reference = self.trajectory.sample(t);
        let command = self.controller.command(t, dt, &estimate, &reference, &speeds);
        if !command.u.iter().all(|x| x.is_finite()) {
            let out = self.refuse(Event::NonFiniteCommand, Some(estimate));
            self.restart();
            return out;
        }
        if let Some(e) = self.estimator.as_mut() {
            e.applied(&command.u);
        }
        let estimator = self.estimator.as_ref().map(|e| *e.status()).unwrap_or_default();
        Output {
            u_v: command.u,
            command: Some(command),
            estimate,
            reference,
            wheel_speeds_rad_s: speeds,
            status: Status { event, saturated: command.saturated, estimator },
        }
    }
}

#[cfg(test)]
mod tests;
