//! The figures that say how well a run tracked its reference.

use serde::Serialize;

use crate::run::closed_loop::{Observer, Sample};

/// Tracking figures of one run. Errors are world-frame, `e = X − X_d`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Summary {
    /// Largest `√(e_x² + e_y²)` over all samples, m.
    pub max_position_error_m: f64,
    /// Root mean square of `√(e_x² + e_y²)` over all samples, m.
    pub rms_position_error_m: f64,
    /// `√(e_x² + e_y²)` at the end time, m.
    pub final_position_error_m: f64,
    /// Largest |e_θ| (wrapped), rad.
    pub max_heading_error_rad: f64,
    /// |e_θ| at the end time, rad.
    pub final_heading_error_rad: f64,
    /// Largest `√(ė_x² + ė_y²)`, m/s.
    pub max_speed_error_m_s: f64,
    /// Largest |u_i| applied, V.
    pub peak_voltage_v: f64,
    /// Fraction of control periods in which the voltage limit changed the command, [0, 1].
    pub saturated_fraction: f64,
    /// Largest distance between the estimate the controller was shown and the truth, m (0
    /// under truth feedback).
    pub max_estimate_error_m: f64,
    /// Root mean square of that distance, m.
    pub rms_estimate_error_m: f64,
    /// Fraction of samples in which the odometry flagged slip, [0, 1].
    pub slip_flagged_fraction: f64,
    /// Samples observed.
    pub samples: usize,
    /// Simulated time, s.
    pub duration_s: f64,
}

/// Builds a [`Summary`] as a run goes, without storing the run.
#[derive(Debug, Clone, Default)]
pub struct SummaryAccumulator {
    max_pos2: f64,
    sum_sq_pos: f64,
    final_pos2: f64,
    max_head: f64,
    final_head: f64,
    max_speed2: f64,
    peak_u: f64,
    saturated: usize,
    applied: usize,
    samples: usize,
    t_end: f64,
    max_est2: f64,
    sum_est2: f64,
    slip_flags: usize,
}

impl SummaryAccumulator {
    /// Nothing observed yet.
    pub fn new() -> Self {
        Self::default()
    }

    /// The figures of what was observed.
    pub fn summary(&self) -> Summary {
        Summary {
            max_position_error_m: self.max_pos2.sqrt(),
            rms_position_error_m: if self.samples > 0 { (self.sum_sq_pos / self.samples as f64).sqrt() } else { 0.0 },
            final_position_error_m: self.final_pos2.sqrt(),
            max_heading_error_rad: self.max_head,
            final_heading_error_rad: self.final_head,
            max_speed_error_m_s: self.max_speed2.sqrt(),
            peak_voltage_v: self.peak_u,
            saturated_fraction: if self.applied > 0 { self.saturated as f64 / self.applied as f64 } else { 0.0 },
            max_estimate_error_m: self.max_est2.sqrt(),
            rms_estimate_error_m: if self.samples > 0 { (self.sum_est2 / self.samples as f64).sqrt() } else { 0.0 },
            slip_flagged_fraction: if self.samples > 0 { self.slip_flags as f64 / self.samples as f64 } else { 0.0 },
            samples: self.samples,
            duration_s: self.t_end,
        }
    }
}

impl<const N: usize> Observer<N> for SummaryAccumulator {
    #[inline(always)]
    fn observe(&mut self, s: &Sample<'_, N>) {
        // squares here, square roots once in `summary()`; errors of the true state
        let (e, de) = s.true_error();
        let pos2 = e.x * e.x + e.y * e.y;
        let d = s.estimate.pose_world - s.pose_world;
        let est2 = d.x * d.x + d.y * d.y;
        self.max_est2 = self.max_est2.max(est2);
        self.sum_est2 += est2;
        self.slip_flags += s.feedback.slip as usize;
        self.max_pos2 = self.max_pos2.max(pos2);
        self.sum_sq_pos += pos2;
        self.final_pos2 = pos2;
        self.max_head = self.max_head.max(e.z.abs());
        self.final_head = e.z.abs();
        self.max_speed2 = self.max_speed2.max(de.x * de.x + de.y * de.y);
        self.samples += 1;
        self.t_end = s.t_s;
        if !s.last {
            self.peak_u = self.peak_u.max(s.command.u.amax());
            self.applied += 1;
            self.saturated += s.command.saturated as usize;
        }
    }
}

/// How a run met a moving goal (a planned move to one, replanned or not).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Intercept {
    /// When the robot first was with the goal: within 2 cm of it, 0.05 rad of the heading to
    /// meet it with, and 0.1 m/s of its velocity (`None`: never), s.
    pub met_at_s: Option<f64>,
    /// The distance to the goal at the end of the run, m.
    pub final_miss_m: f64,
    /// The closest the robot came to the goal, m.
    pub closest_m: f64,
    /// The robot's speed relative to the goal's at the end, m/s.
    pub final_speed_miss_m_s: f64,
}

/// Watches a run's true state against a moving goal, for its [`Intercept`].
#[derive(Debug, Clone)]
pub struct GoalWatch {
    goal: omnitrack_core::plan::MovingGoal<f64>,
    met_at_s: Option<f64>,
    closest_m: f64,
    last: (f64, f64),
}

impl GoalWatch {
    /// A watch on `goal`.
    pub fn new(goal: omnitrack_core::plan::MovingGoal<f64>) -> Self {
        Self { goal, met_at_s: None, closest_m: f64::INFINITY, last: (f64::NAN, f64::NAN) }
    }

    /// What it saw.
    pub fn intercept(&self) -> Intercept {
        Intercept { met_at_s: self.met_at_s, final_miss_m: self.last.0, closest_m: self.closest_m, final_speed_miss_m_s: self.last.1 }
    }
}

impl<const N: usize> Observer<N> for GoalWatch {
    fn observe(&mut self, s: &Sample<'_, N>) {
        let (at, v) = self.goal.at(s.t_s);
        let miss = (s.pose_world.xy() - at).norm();
        let (sn, cs) = s.heading_sin_cos;
        let speed_miss = (omnitrack_core::rotate(cs, sn, &s.twist_body).xy() - v).norm();
        let heading = omnitrack_core::wrap_angle(s.pose_world.z - self.goal.heading_rad).abs();
        if self.met_at_s.is_none() && miss <= 0.02 && heading <= 0.05 && speed_miss <= 0.1 {
            self.met_at_s = Some(s.t_s);
        }
        self.closest_m = self.closest_m.min(miss);
        self.last = (miss, speed_miss);
    }
}

/// How a run answered a disturbance that began at `t_hit_s` (figures from its log).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct DisturbanceResponse {
    /// When the disturbance began, s.
    pub t_hit_s: f64,
    /// Largest |y − y_d| after it, m.
    pub peak_lateral_deviation_m: f64,
    /// y − y_d at the end, m.
    pub final_lateral_deviation_m: f64,
    /// Largest |θ − θ_d| after it, rad.
    pub peak_heading_error_rad: f64,
    /// Time from the hit until |y − y_d| stays within `settle_band_m` for good, s (the rest
    /// of the run if it never does).
    pub settling_time_s: f64,
    /// The band: 5 % of the peak lateral deviation, at least 1 mm, m.
    pub settle_band_m: f64,
}

/// The [`DisturbanceResponse`] in `log` (columns `t`, `ey`, `etheta`) after `t_hit_s`.
pub fn disturbance_response(log: &crate::Log, t_hit_s: f64) -> Option<DisturbanceResponse> {
    let t = log.column("t")?;
    let ey = log.column("ey")?;
    let eth = log.column("etheta")?;
    let after: Vec<usize> = (0..t.len()).filter(|&i| t[i] >= t_hit_s).collect();
    let first = *after.first()?;
    let peak_y = after.iter().map(|&i| ey[i].abs()).fold(0.0, f64::max);
    let peak_th = after.iter().map(|&i| eth[i].abs()).fold(0.0, f64::max);
    let band = (0.05 * peak_y).max(1e-3);
    let last_out = after.iter().rev().find(|&&i| ey[i].abs() > band).copied();
    let settle = match last_out {
        None => 0.0,
        Some(i) if i + 1 < t.len() => t[i + 1] - t[first],
        Some(_) => t[t.len() - 1] - t[first],
    };
    Some(DisturbanceResponse {
        t_hit_s,
        peak_lateral_deviation_m: peak_y,
        final_lateral_deviation_m: ey[t.len() - 1],
        peak_heading_error_rad: peak_th,
        settling_time_s: settle,
        settle_band_m: band,
    })
}

/// The first time any wheel rides on an obstacle (a `z1..zN` column above 0), if ever.
pub fn first_obstacle_contact(log: &crate::Log, wheels: usize) -> Option<f64> {
    let t = log.column("t")?;
    let mut best: Option<f64> = None;
    for i in 1..=wheels {
        let z = log.column(&format!("z{i}"))?;
        if let Some(k) = z.iter().position(|&v| v > 0.0) {
            best = Some(best.map_or(t[k], |b: f64| b.min(t[k])));
        }
    }
    best
}
