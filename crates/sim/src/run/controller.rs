//! What drives the plant: a control law (the paper's CTLC, the slip-aware controller) or a
//! voltage schedule for experiments on the robot itself. The loop, the supply check and the
//! bridge see only the [`Controller`] trait; a new controller is one file that implements it
//! plus its line in [`crate::spec::controller::ControllerSpec::build`].

use nalgebra::SVector;
use omnitrack_core::ctlc::tracking_error;
use omnitrack_core::{Command, Ctlc, Estimate, ParamError, Reference, SlipAware, VoltageLimit};

/// A controller as the loop sees it: time, the state it is shown and the reference in, a
/// command out.
pub trait Controller<const N: usize> {
    /// The command at `t_s` (called once per control period, in time order; the continuous
    /// loop also calls it at the integrator's stages).
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>) -> Command<f64, N>;

    /// [`Controller::command`] given `(sin θ, cos θ)` of the estimate's heading, which the loop
    /// has already computed for the plant's step: the same command (to the bit), without the
    /// controller computing them again. By default they are not used.
    #[inline]
    fn command_with_heading(
        &mut self,
        t_s: f64,
        estimate: &Estimate<f64>,
        _heading_sin_cos: (f64, f64),
        reference: &Reference<f64>,
    ) -> Command<f64, N> {
        self.command(t_s, estimate, reference)
    }

    /// The voltage limit it applies, V (infinite for none).
    fn voltage_limit_v(&self) -> f64;

    /// The measured wheel spins, rad/s, given before each [`Controller::command`] (the
    /// slip-aware controller detects slipping wheels with them). Ignored by default.
    fn measure_wheels(&mut self, _wheel_speeds_rad_s: &SVector<f64, N>) {}

    /// The voltages following `reference` exactly needs, before the limit, under the
    /// controller's model; `None` for a controller without a model (an open loop).
    fn required_voltages(&self, _reference: &Reference<f64>) -> Option<SVector<f64, N>> {
        None
    }

    /// The name of the model variant it is built on, for messages (`""` if none).
    fn model_name(&self) -> &'static str {
        ""
    }

    /// Whether it keeps state between periods and so must be sampled (not evaluated at the
    /// continuous loop's integrator stages).
    fn is_stateful(&self) -> bool {
        false
    }

    /// How many times it made its plan afresh, for a controller that replans
    /// ([`crate::motion::replanning`]); `None` for the others.
    fn replans(&self) -> Option<usize> {
        None
    }

    /// The reference it followed in its last command, when it makes its own in place of the
    /// one it is given (a replanner's); the loop's summary and log then measure the run
    /// against it (asked only of a controller whose [`Controller::replans`] is `Some`). `None`
    /// for the others.
    fn followed(&self) -> Option<Reference<f64>> {
        None
    }

    /// The period's raw measurements, given before [`Controller::command`] when the loop has
    /// sensors (an external program estimates from them itself). Ignored by default.
    fn measure(&mut self, _measurements: &crate::sensing::sensors::Measurements<N>) {}

    /// Why it could not answer, once it could not (an external program that timed out or
    /// answered nonsense); its commands are then not finite.
    fn failure(&self) -> Option<&str> {
        None
    }

    /// Forgets its state (the onboard loop restarts it: time went back, or its voltages
    /// were not finite). Nothing to forget by default.
    fn restart(&mut self) {}
}

/// A limit's volts for reports: infinite for [`VoltageLimit::unlimited`], so plots and
/// messages see "no limit".
pub fn limit_v(limit: &VoltageLimit<f64>) -> f64 {
    limit.max_abs_v()
}

impl<const N: usize> Controller<N> for Ctlc<f64, N> {
    #[inline]
    fn command(&mut self, _t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>) -> Command<f64, N> {
        self.update(estimate, reference)
    }

    #[inline]
    fn command_with_heading(
        &mut self,
        _t_s: f64,
        estimate: &Estimate<f64>,
        (sin, cos): (f64, f64),
        reference: &Reference<f64>,
    ) -> Command<f64, N> {
        self.update_with_heading(cos, sin, estimate, reference)
    }

    fn voltage_limit_v(&self) -> f64 {
        limit_v(self.limit())
    }

    fn required_voltages(&self, reference: &Reference<f64>) -> Option<SVector<f64, N>> {
        Some(Ctlc::required_voltages(self, reference))
    }

    fn model_name(&self) -> &'static str {
        self.model().variant().name()
    }
}

/// The slip-aware controller with the loop's clock: it measures its own period.
#[derive(Debug, Clone)]
pub struct SlipAwareLoop<const N: usize> {
    /// The controller.
    pub inner: SlipAware<f64, N>,
    t_last: Option<f64>,
    wheels: Option<SVector<f64, N>>,
}

impl<const N: usize> SlipAwareLoop<N> {
    /// Wraps `inner`.
    pub fn new(inner: SlipAware<f64, N>) -> Self {
        Self { inner, t_last: None, wheels: None }
    }
}

impl<const N: usize> Controller<N> for SlipAwareLoop<N> {
    #[inline]
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>) -> Command<f64, N> {
        let dt = match self.t_last {
            Some(t0) if t_s > t0 => t_s - t0,
            _ => 0.0,
        };
        if self.t_last.is_some_and(|t0| t_s < t0) {
            // time went back (a resynchronised bridge): start afresh
            self.inner.reset();
        }
        self.t_last = Some(t_s);
        let w = self.wheels.take();
        self.inner.update(dt, estimate, reference, w.as_ref())
    }

    fn voltage_limit_v(&self) -> f64 {
        limit_v(self.inner.limit())
    }

    fn measure_wheels(&mut self, wheel_speeds_rad_s: &SVector<f64, N>) {
        self.wheels = Some(*wheel_speeds_rad_s);
    }

    fn restart(&mut self) {
        self.inner.reset();
        self.t_last = None;
        self.wheels = None;
    }

    fn required_voltages(&self, reference: &Reference<f64>) -> Option<SVector<f64, N>> {
        Some(self.inner.required_voltages(reference))
    }

    fn model_name(&self) -> &'static str {
        self.inner.model().variant().name()
    }

    fn is_stateful(&self) -> bool {
        true
    }
}

/// One change in an open-loop voltage schedule: from `at_s` on, the voltages move linearly
/// to `u_v` over `ramp_s` seconds (0: a step), then hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct VoltageSegment<const N: usize> {
    /// When the change starts, s, [0, +∞), increasing from one segment to the next.
    pub at_s: f64,
    /// The voltages it goes to, V, finite.
    pub u_v: [f64; N],
    /// How long the change takes, s, [0, +∞).
    pub ramp_s: f64,
}

/// Open loop: voltages as a function of time only (steps, ramps), within the supply limit.
#[derive(Debug, Clone, PartialEq)]
pub struct OpenLoop<const N: usize> {
    segments: Vec<VoltageSegment<N>>,
    limit: VoltageLimit<f64>,
}

impl<const N: usize> OpenLoop<N> {
    /// A schedule starting from 0 V. Segments must start at increasing times, each after the
    /// previous ramp has ended.
    pub fn new(segments: Vec<VoltageSegment<N>>, limit: VoltageLimit<f64>) -> Result<Self, ParamError> {
        use omnitrack_core::Domain::{Closed, Finite, NonNegative};
        use omnitrack_core::error::check;
        let mut earliest = 0.0;
        for s in &segments {
            check("at_s", s.at_s, "s", Closed { min: earliest, max: f64::MAX })?;
            check("ramp_s", s.ramp_s, "s", NonNegative)?;
            for u in s.u_v {
                check("u_v", u, "V", Finite)?;
            }
            earliest = s.at_s + s.ramp_s;
        }
        Ok(Self { segments, limit })
    }

    /// The scheduled voltages at `t_s`, before the limit.
    pub fn scheduled(&self, t_s: f64) -> SVector<f64, N> {
        let mut u = [0.0; N];
        for s in &self.segments {
            if t_s < s.at_s {
                break;
            }
            let w = if s.ramp_s > 0.0 { ((t_s - s.at_s) / s.ramp_s).min(1.0) } else { 1.0 };
            for (ui, target) in u.iter_mut().zip(s.u_v) {
                *ui += w * (target - *ui);
            }
        }
        SVector::from(u)
    }
}

impl<const N: usize> Controller<N> for OpenLoop<N> {
    fn command(&mut self, t_s: f64, estimate: &Estimate<f64>, reference: &Reference<f64>) -> Command<f64, N> {
        let (s, c) = estimate.pose_world.z.sin_cos();
        let (e, edot) = tracking_error(c, s, estimate, reference);
        let u_unlimited = self.scheduled(t_s);
        let mut u = u_unlimited;
        let saturated = self.limit.apply(&mut u);
        Command {
            u,
            u_unlimited,
            u_feedforward: u_unlimited,
            u_feedback: SVector::zeros(),
            saturated,
            error_world: e,
            error_rate_world: edot,
        }
    }

    fn voltage_limit_v(&self) -> f64 {
        limit_v(&self.limit)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use omnitrack_core::SaturationPolicy;

    #[test]
    fn schedule_steps_and_ramps() {
        let ol = OpenLoop::<2>::new(
            vec![
                VoltageSegment { at_s: 1.0, u_v: [10.0, -10.0], ramp_s: 0.0 },
                VoltageSegment { at_s: 2.0, u_v: [20.0, 0.0], ramp_s: 2.0 },
            ],
            VoltageLimit::new(24.0, SaturationPolicy::Clip).unwrap(),
        )
        .unwrap();
        assert_eq!(ol.scheduled(0.5), SVector::<f64, 2>::new(0.0, 0.0));
        assert_eq!(ol.scheduled(1.5), SVector::<f64, 2>::new(10.0, -10.0));
        assert_eq!(ol.scheduled(3.0), SVector::<f64, 2>::new(15.0, -5.0));
        assert_eq!(ol.scheduled(9.0), SVector::<f64, 2>::new(20.0, 0.0));
    }

    #[test]
    fn the_ctlc_given_its_headings_sine_and_cosine_commands_the_same_to_the_bit() {
        use omnitrack_core::onboard::Controller as _;
        let s = crate::spec::presets::fig5();
        let model = s.robot.model::<4>(omnitrack_core::ModelVariant::Consistent).unwrap();
        let mut c = Ctlc::new(model, omnitrack_core::CtlcGains::paper(), s.controller.limit).unwrap();
        let mut seam = crate::run::closed_loop::Seam::new(&mut c);
        let w = SVector::<f64, 4>::zeros();
        for (k, theta) in [0.0, 0.3, -2.9, 3.1, 1e-9].into_iter().enumerate() {
            let t = 0.37 * k as f64;
            let est = Estimate { pose_world: nalgebra::Vector3::new(0.1, -0.4, theta), twist_body: nalgebra::Vector3::new(0.2, -0.1, 0.5) };
            let r = omnitrack_core::Trajectory::sample(&s.trajectory, t);
            let plain = seam.command(t, 1e-3, &est, &r, &w);
            seam.heading = Some((theta, theta.sin_cos()));
            let given = seam.command(t, 1e-3, &est, &r, &w);
            assert_eq!(format!("{plain:?}"), format!("{given:?}"), "θ = {theta}");
            assert!(seam.heading.is_none(), "a heading serves one period");
            // a heading that is not the estimate's is not used (a wrong sine would move the command)
            seam.heading = Some((theta + 0.1, (0.0, 1.0)));
            assert_eq!(format!("{plain:?}"), format!("{:?}", seam.command(t, 1e-3, &est, &r, &w)));
        }
    }

    #[test]
    fn overlapping_segments_are_refused() {
        let lim = VoltageLimit::new(24.0, SaturationPolicy::Clip).unwrap();
        let e = OpenLoop::<1>::new(
            vec![VoltageSegment { at_s: 1.0, u_v: [1.0], ramp_s: 2.0 }, VoltageSegment { at_s: 2.0, u_v: [2.0], ramp_s: 0.0 }],
            lim,
        )
        .unwrap_err();
        assert_eq!(e.field, "at_s");
    }
}
