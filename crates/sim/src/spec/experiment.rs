//! Experiments that excite a robot for identification: open-loop voltage schedules.
//!
//! `sysid`: along x, y and rotation, each sign in turn, a step to half the supply held until
//! the robot nears its top speed (or half the room), a coast-down at 0 V, the same step the
//! other way back, and a slow ramp (quasistatic); then translation and rotation together, both
//! ways, which is what shows the velocity-product terms. Every step's voltages are the
//! minimum-norm allocation of a force along its axis, so the other axes stay still.

use nalgebra::{SMatrix, SVector, Vector3};
use omnitrack_core::ModelVariant;

use crate::spec::error::ScenarioError;
use crate::spec::robot::RobotSpec;

/// One segment of a schedule: from `at_s` the voltages go to `u_v` over `ramp_s`.
#[derive(Debug, Clone, PartialEq)]
pub struct Segment {
    /// When, s.
    pub at_s: f64,
    /// Voltages, V.
    pub u_v: Vec<f64>,
    /// Ramp, s.
    pub ramp_s: f64,
}

/// The sysid schedule for `robot` within `limit_v` and `room_m` (the free floor's side, m);
/// with `grip_mu`, sized for a floor of that friction coefficient (slower rises, lower switching).
///
/// The schedule is flown on the robot's model before it is returned: where its excursion from
/// the start would pass half the room (a supply far above the robot's, a floor of little grip,
/// a small room), its voltages are scaled down until it does not (the traction test, which
/// moves nothing, keeps its own); a schedule that cannot be kept within it is refused.
pub fn sysid(robot: &RobotSpec, limit_v: f64, room_m: f64, grip_mu: Option<f64>) -> Result<Vec<Segment>, ScenarioError> {
    crate::with_wheel_count!(robot.wheel_count(), sysid_in_room(robot, limit_v, room_m, grip_mu), n => Err(ScenarioError::WheelCount(n)))
}

fn sysid_in_room<const N: usize>(
    robot: &RobotSpec,
    limit_v: f64,
    room_m: f64,
    grip_mu: Option<f64>,
) -> Result<Vec<Segment>, ScenarioError> {
    let mut segs = sysid_n::<N>(robot, limit_v, room_m, grip_mu)?;
    let plant = crate::plant::ModelPlant::new(robot.model::<N>(ModelVariant::Consistent)?);
    // the traction test's two segments push the wheels against each other: no motion
    let moving = segs.len().saturating_sub(2);
    for _ in 0..12 {
        let far = excursion_m(&plant, &segs);
        if far <= 0.5 * room_m {
            return Ok(segs);
        }
        let k = 0.9 * 0.5 * room_m / far;
        for s in &mut segs[..moving] {
            s.u_v.iter_mut().for_each(|u| *u *= k);
        }
    }
    Err(ScenarioError::Plan(format!(
        "experiment sysid: the schedule cannot be kept within half of a {room_m} m room on this robot even at a small part of its supply; give a larger --room-m"
    )))
}

/// The farthest the model plant goes from its start under `segs`, m (1 ms steps).
fn excursion_m<const N: usize>(plant: &crate::plant::ModelPlant<N>, segs: &[Segment]) -> f64 {
    use crate::plant::Plant;
    let h = 1e-3;
    let end = duration_s(segs);
    let mut x = crate::plant::ModelPlant::<N>::state(Vector3::zeros(), Vector3::zeros());
    let mut far: f64 = 0.0;
    // walk the segments once: `from` is where the current one started ramping from
    let (mut next, mut from, mut held) = (0usize, SVector::<f64, N>::zeros(), SVector::<f64, N>::zeros());
    let mut current: Option<(f64, f64, SVector<f64, N>)> = None;
    let mut t = 0.0;
    while t < end {
        while next < segs.len() && segs[next].at_s <= t {
            if let Some((_, _, target)) = current {
                held = target;
            }
            from = held;
            let s = &segs[next];
            current = Some((s.at_s, s.ramp_s, SVector::from_column_slice(&s.u_v)));
            next += 1;
        }
        let u = match current {
            Some((at, ramp, target)) => {
                let f = if ramp > 0.0 { ((t - at) / ramp).min(1.0) } else { 1.0 };
                from + (target - from) * f
            }
            None => SVector::zeros(),
        };
        held = u;
        x = plant.step(t, &x, &u, h);
        let p = plant.pose_world(&x);
        far = far.max(p.x.hypot(p.y));
        if !far.is_finite() {
            return f64::INFINITY;
        }
        t += h;
    }
    far
}

fn sysid_n<const N: usize>(robot: &RobotSpec, limit_v: f64, room_m: f64, grip_mu: Option<f64>) -> Result<Vec<Segment>, ScenarioError> {
    let model = robot.model::<N>(ModelVariant::Consistent)?;
    // voltages pushing along a generalised-force direction, scaled so the largest is `v`
    let along = |dir: Vector3<f64>, v: f64| -> SVector<f64, N> {
        let u = model.allocate(&dir);
        u * (v / u.amax().max(1e-12))
    };
    // the steady speed under u (no rotation coupling at steady state along one axis)
    let steady =
        |u: &SVector<f64, N>| -> Vector3<f64> { model.e().try_inverse().unwrap_or_else(nalgebra::Matrix3::zeros) * (model.h_prime() * u) };
    let tau = (model.g()[(0, 0)] / model.e()[(0, 0)]).max(1e-3);
    let half = 0.5 * limit_v;
    // sized for a floor of friction `grip_mu`: the steps rise and fall over the time that keeps
    // their acceleration within half of μ g, and the switching is lowered so a launch asks at
    // most a quarter of it (a reversal at speed asks about twice its launch). Fewer transients:
    // on a floor that does not slip, leave it out (the fit is better without)
    let grip = grip_mu.map(|mu| mu * robot.contact.map_or(9.81, |c| c.contact.gravity_m_s2));
    let distance = robot.wheel_positions_m.iter().map(|p| (p[0] * p[0] + p[1] * p[1]).sqrt()).fold(0.0, f64::max);
    let within = |u: SVector<f64, N>, share: f64| -> SVector<f64, N> {
        let Some(g) = grip else { return u };
        let a = model.forced_acceleration(&u);
        let demand = a.xy().norm() + a.z.abs() * distance;
        if demand > share * g { u * (share * g / demand) } else { u }
    };
    let mut segs = Vec::new();
    let mut t = 0.2;
    let mut push =
        |at: f64, u: &SVector<f64, N>, ramp: f64| segs.push(Segment { at_s: at, u_v: u.iter().copied().collect(), ramp_s: ramp });
    let axes = [Vector3::x(), Vector3::y(), Vector3::z()];
    for (i, axis) in axes.iter().enumerate() {
        for sign in [1.0, -1.0] {
            let u = along(axis * sign, half);
            let v = steady(&u);
            // on a floor of known grip, the step rises (and falls) over the time that keeps its
            // acceleration within half of μ g
            let rise = grip.map_or(0.0, |g| (v.xy().norm() + v.z.abs() * distance) / (0.5 * g));
            let rise = if rise > 0.5 * tau { rise } else { 0.0 };
            // translation: at most half the room at the step's top speed; rotation: 4 τ
            let speed = if i < 2 { v.xy().norm() } else { 0.0 };
            let hold = if speed > 0.0 { (0.5 * room_m / speed).min(4.0 * tau).max(tau) } else { 4.0 * tau };
            for dir in [1.0, -1.0] {
                push(t, &(u * dir), rise);
                push(t + rise + hold, &SVector::zeros(), rise);
                t += 2.0 * rise + hold + 4.0 * tau;
            }
            // quasistatic: a slow ramp up to half the supply and back, its distance within the room
            let ramp = (room_m / speed.max(1e-9)).clamp(10.0 * tau, 1.0);
            push(t, &(u * 0.6), ramp);
            push(t + ramp, &SVector::zeros(), ramp);
            t += 2.0 * ramp + 4.0 * tau;
            push(t, &(-u * 0.6), ramp);
            push(t + ramp, &SVector::zeros(), ramp);
            t += 2.0 * ramp + 4.0 * tau;
        }
    }
    // pseudo-random switching between ±half the supply every τ to 3τ along each axis and
    // both translations with rotation: transients, which tell G⁻¹E from G⁻¹H' (in a steady
    // state only their ratio shows); zero mean, so the robot stays near where it is
    let mut seed: u64 = 0x9e37_79b9_7f4a_7c15;
    let mut next = || {
        seed = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        (seed >> 33) as f64 / (1u64 << 31) as f64
    };
    for dir in [Vector3::x(), Vector3::y(), Vector3::z(), Vector3::new(1.0, 0.0, 1.0), Vector3::new(0.0, 1.0, -1.0)] {
        let u = within(along(dir, half), 0.25);
        let mut sign = 1.0;
        for _ in 0..48 {
            push(t, &(u * sign), 0.0);
            t += tau * (1.0 + 2.0 * next());
            sign = -sign;
        }
        push(t, &SVector::zeros(), 0.0);
        t += 4.0 * tau;
    }
    // the voltages' null space (H' n = 0: no force on the body, the wheels push against each
    // other): shows B's last directions, which no motion along x, y or θ does
    let p = SMatrix::<f64, N, N>::identity() - model.allocation_matrix() * model.h_prime();
    let mut basis: Vec<SVector<f64, N>> = Vec::new();
    for k in 0..N {
        let mut v = p.column(k).into_owned();
        for b in &basis {
            v -= b * b.dot(&v);
        }
        if v.norm() > 1e-6 {
            basis.push(v.normalize());
        }
    }
    for n in &basis {
        for sign in [1.0, -1.0] {
            let u = n * (sign * 0.3 * limit_v / n.amax());
            push(t, &u, 0.0);
            push(t + 4.0 * tau, &SVector::zeros(), 0.0);
            t += 8.0 * tau;
        }
    }
    // translation and rotation together: the velocity products
    for (a, b) in [(1.0, 1.0), (-1.0, -1.0), (1.0, -1.0), (-1.0, 1.0)] {
        let u = within(along(Vector3::new(a, 0.0, 0.0), 0.3 * limit_v) + along(Vector3::new(0.0, 0.0, b), 0.3 * limit_v), 0.5);
        push(t, &u, 0.0);
        push(t + 4.0 * tau, &SVector::zeros(), 0.0);
        t += 8.0 * tau;
    }
    // the traction test (last: its wheels slip): the first null-space direction ramped to 80 %
    // of the supply over 2 s, the wheels pushing against each other harder until they break
    // away (TIGERs identify the floor's grip this way); then off
    if let Some(n) = basis.first() {
        let u = n * (0.8 * limit_v / n.amax());
        push(t, &u, 2.0);
        push(t + 2.2, &SVector::zeros(), 0.1);
    }
    Ok(segs)
}

/// The schedule's end, s (the last segment and its settling).
pub fn duration_s(segments: &[Segment]) -> f64 {
    segments.last().map_or(0.0, |s| s.at_s + s.ramp_s + 0.5)
}
