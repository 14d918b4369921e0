//! A scenario driven by commanded twists (`[trajectory] kind = "twist"`): the reference of
//! `omnitrack_core::twist::TwistFollow`, fed by a schedule in the file and by whoever drives
//! the run from outside (`omnitrack ros2`'s `/cmd_vel`).
//!
//! A schedule entry is a command held from its time until the next entry, re-sent every
//! period as a teleoperator's stream would be (so the timeout only acts after the last one,
//! or on a command from outside that stops coming). Without a schedule or commands the
//! robot stays where it starts.

use nalgebra::Vector3;
use omnitrack_core::twist::{TwistFollow, TwistLimits};
use omnitrack_core::{Estimate, Reference, Trajectory};

use crate::spec::error::ScenarioError;

/// A commanded-twist reference with its schedule; see the [module](self).
#[derive(Debug, Clone, PartialEq)]
pub struct Commanded {
    follow: TwistFollow<f64>,
    start: TwistFollow<f64>,
    /// `(from s, body twist)`, in time order.
    schedule: Vec<(f64, Vector3<f64>)>,
}

impl Commanded {
    /// At rest at `pose_world` at t = 0, with `limits`, following `schedule` (`(from s, body
    /// twist)`: times increasing in [0, 1e9] s, twists within the limits).
    pub fn new(pose_world: Vector3<f64>, limits: TwistLimits<f64>, schedule: Vec<(f64, Vector3<f64>)>) -> Result<Self, ScenarioError> {
        let bad = |m: String| ScenarioError::BadInput(format!("trajectory: {m}"));
        let follow = TwistFollow::new(pose_world, 0.0, limits).map_err(|e| bad(e.to_string()))?;
        let mut previous = -1.0;
        for (k, (at, v)) in schedule.iter().enumerate() {
            if !(at.is_finite() && (0.0..=1e9).contains(at)) || *at <= previous {
                return Err(bad(format!("command[{k}].at_s = {at}: times must increase, within [0, 1e9] s")));
            }
            previous = *at;
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(bad(format!("command[{k}].twist[{i}] = {}: must be a finite number", v[i])));
            }
            let speed = v.xy().norm();
            if speed > limits.max_speed_m_s || v.z.abs() > limits.max_rate_rad_s {
                return Err(bad(format!(
                    "command[{k}].twist = [{}, {}, {}]: beyond max_speed_m_s = {} or max_rate_rad_s = {}",
                    v.x, v.y, v.z, limits.max_speed_m_s, limits.max_rate_rad_s
                )));
            }
        }
        Ok(Self { follow, start: follow, schedule })
    }

    /// The reference, to command from outside (`TwistFollow::command`).
    pub fn follow_mut(&mut self) -> &mut TwistFollow<f64> {
        &mut self.follow
    }

    /// The reference.
    pub fn follow(&self) -> &TwistFollow<f64> {
        &self.follow
    }

    /// The schedule.
    pub fn schedule(&self) -> &[(f64, Vector3<f64>)] {
        &self.schedule
    }

    /// Without its schedule: every command from outside (`omnitrack ros2`).
    pub fn without_schedule(mut self) -> Self {
        self.schedule.clear();
        self
    }

    /// Back to the start: at rest where it began, no command.
    pub fn restart(&mut self) {
        self.follow = self.start;
    }

    /// The scheduled command in force at `t_s`, if any.
    fn scheduled(&self, t_s: f64) -> Option<&(f64, Vector3<f64>)> {
        let k = self.schedule.partition_point(|(at, _)| *at <= t_s);
        k.checked_sub(1).map(|k| &self.schedule[k])
    }
}

impl Trajectory<f64> for Commanded {
    #[inline]
    fn sample(&self, t_s: f64) -> Reference<f64> {
        self.follow.sample(t_s)
    }

    fn advance(&mut self, t_s: f64, estimate: &Estimate<f64>) {
        if let Some(&(_, v)) = self.scheduled(t_s) {
            self.follow.command(t_s, v);
        }
        self.follow.advance_to(t_s, Some(estimate));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn limits() -> TwistLimits<f64> {
        TwistLimits { max_speed_m_s: 1.5, max_accel_m_s2: 2.0, ..Default::default() }
    }

    #[test]
    fn a_schedule_is_held_between_its_entries_and_bad_ones_are_refused() {
        let schedule = vec![(0.0, Vector3::new(0.5, 0.0, 0.0)), (2.0, Vector3::zeros())];
        let mut c = Commanded::new(Vector3::zeros(), limits(), schedule).unwrap();
        let mut t = 0.0;
        for _ in 0..2000 {
            t += 1e-3;
            let at = c.sample(t).pose_world;
            c.advance(t, &Estimate { pose_world: at, twist_body: Vector3::zeros() });
        }
        // held for 2 s (no timeout between entries): 0.5 m/s reached after 0.25 s
        let r = c.sample(t);
        assert!((r.velocity_world.x - 0.5).abs() < 1e-9 && (r.pose_world.x - (2.0 * 0.5 - 0.0625)).abs() < 1e-3, "{r:?}");
        c.restart();
        assert_eq!(c.sample(0.0).pose_world, Vector3::zeros());
        for (schedule, why) in [
            (vec![(1.0, Vector3::zeros()), (1.0, Vector3::zeros())], "times must increase"),
            (vec![(0.0, Vector3::new(f64::NAN, 0.0, 0.0))], "twist[0] = NaN"),
            (vec![(0.0, Vector3::new(2.0, 0.0, 0.0))], "beyond max_speed_m_s = 1.5"),
        ] {
            let e = Commanded::new(Vector3::zeros(), limits(), schedule).unwrap_err().to_string();
            assert!(e.contains(why), "{e}");
        }
    }
}
