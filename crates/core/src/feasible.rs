//! The feasible set of motions: whether a body twist V and acceleration A can be driven by
//! the robot's motors within their voltage limit and by its wheels within the floor's grip,
//! and by how much. The ground a trajectory planner stands on (issue 10).
//!
//! For (V, A) in the body frame:
//!
//! - **Voltages.** The model gives the generalised force `τ = G A + E V + m ω (−V_y, V_x, 0)ᵀ`;
//!   its minimum-norm voltages `U = H'⁺ τ` (the allocation the controllers use) must stay within
//!   `(1 − margin)` of the supply. The back-EMF in E is what makes the bound shrink with speed.
//! - **Traction.** Each wheel's hub force `f_i = k_u u_i − c_h v_i − m_r a_i` and roller force
//!   `f_a,i = −c_r v_a,i` ([`Drive`]) must lie in its friction ellipse
//!   `(f_i / μN_i)² + (f_a,i / (κ μN_i))² ≤ (1 − margin)²`, with the normal loads `N_i` shifted by
//!   the centre of gravity's acceleration (load transfer, [`LoadSplit`]).
//!
//! `margin` is what is kept back for the feedback that corrects the tracking error. The model
//! should be the `consistent` variant: its G, E and H' are then exactly the drive's forces
//! summed over the wheels, so the wheel forces here balance the body's inertia (a test checks).
//!
//! No heap, `no_std`, generic over the float and the wheel count.

use nalgebra::{SVector, Vector2, Vector3};

use crate::contact::LoadSplit;
use crate::drive::Drive;
use crate::error::{Domain, ParamError, check};
use crate::geometry::WheelLayout;
use crate::model::DynamicModel;
use crate::real::Real;

/// The limits a motion must keep.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotionLimits<T: Real> {
    /// The supply's voltage limit, V, (0, 1e4].
    pub voltage_limit_v: T,
    /// The floor's friction coefficient μ, (0, 10].
    pub floor_mu: T,
    /// Height of the centre of gravity, m, [0, 10].
    pub cog_height_m: T,
    /// Gravity, m/s², (0, 100].
    pub gravity_m_s2: T,
    /// Friction ellipse: roller axis over hub axis, (0, 10].
    pub roller_grip_ratio: T,
    /// Fraction of both limits kept back for feedback, [0, 0.9].
    pub margin: T,
}

impl<T: Real> MotionLimits<T> {
    /// Every field in its range.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("voltage_limit_v", self.voltage_limit_v.as_f64(), "V", Domain::Closed { min: 1e-6, max: 1e4 })?;
        check("floor_mu", self.floor_mu.as_f64(), "", Domain::Closed { min: 1e-6, max: 10.0 })?;
        check("cog_height_m", self.cog_height_m.as_f64(), "m", Domain::Closed { min: 0.0, max: 10.0 })?;
        check("gravity_m_s2", self.gravity_m_s2.as_f64(), "m/s^2", Domain::Closed { min: 1e-3, max: 100.0 })?;
        check("roller_grip_ratio", self.roller_grip_ratio.as_f64(), "", Domain::Closed { min: 1e-3, max: 10.0 })?;
        check("margin", self.margin.as_f64(), "", Domain::Closed { min: 0.0, max: 0.9 })?;
        Ok(())
    }
}

/// How a motion (V, A) sits against the limits.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Feasibility<T: Real, const N: usize> {
    /// The largest |u_i| over the usable voltage `(1 − margin) U_max`: ≤ 1 is feasible.
    pub voltage_use: T,
    /// The largest friction-ellipse use `√((f/μN)² + (f_a/κμN)²)` over `(1 − margin)`: ≤ 1 is
    /// feasible; infinite when a wheel has lifted off and must still push.
    pub traction_use: T,
    /// The voltages, V.
    pub voltages_v: SVector<T, N>,
    /// The wheels' hub forces on the body, N.
    pub hub_force_n: SVector<T, N>,
    /// The wheels' roller forces on the body, N.
    pub roller_force_n: SVector<T, N>,
    /// The normal loads, N.
    pub loads_n: [T; N],
}

impl<T: Real, const N: usize> Feasibility<T, N> {
    /// Whether both limits hold.
    pub fn is_feasible(&self) -> bool {
        self.voltage_use <= T::one() && self.traction_use <= T::one()
    }

    /// How far inside the limits the motion is: `1 − max(voltage_use, traction_use)`;
    /// negative outside.
    pub fn slack(&self) -> T {
        T::one() - self.voltage_use.max(self.traction_use)
    }
}

/// Checks motions against the limits of one robot: its model, drive, layout and load split.
#[derive(Debug, Clone, PartialEq)]
pub struct FeasibleSet<T: Real, const N: usize> {
    model: DynamicModel<T, N>,
    drive: Drive<T>,
    layout: WheelLayout<T, N>,
    loads: LoadSplit<T, N>,
    limits: MotionLimits<T>,
}

/// Why a feasible set cannot be made.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum FeasibleSetError {
    /// A limit outside its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The contact points lie on a line: the robot cannot stand.
    #[error("the wheels' contact points lie on a line: the robot cannot stand")]
    CannotStand,
}

impl<T: Real, const N: usize> FeasibleSet<T, N> {
    /// The set of a robot with `model` (the `consistent` variant), `drive` and `layout`.
    pub fn new(
        model: DynamicModel<T, N>,
        drive: Drive<T>,
        layout: WheelLayout<T, N>,
        limits: MotionLimits<T>,
    ) -> Result<Self, FeasibleSetError> {
        limits.validate()?;
        let loads = LoadSplit::new(&layout).ok_or(FeasibleSetError::CannotStand)?;
        Ok(Self { model, drive, layout, loads, limits })
    }

    /// The limits.
    pub fn limits(&self) -> &MotionLimits<T> {
        &self.limits
    }

    /// The model.
    pub fn model(&self) -> &DynamicModel<T, N> {
        &self.model
    }

    /// How the body twist `twist_body` with acceleration `accel_body` (both body frame: m/s,
    /// rad/s; m/s², rad/s²) sits against the limits.
    pub fn check(&self, twist_body: &Vector3<T>, accel_body: &Vector3<T>) -> Feasibility<T, N> {
        let l = &self.limits;
        let usable = T::one() - l.margin;
        let tau = self.model.generalized_force(twist_body, accel_body);
        let u = self.model.allocate(&tau);
        let voltage_use = u.amax() / (usable * l.voltage_limit_v);
        let (j, hf) = (self.layout.j(), self.layout.h_f());
        let (v_hub, a_hub, v_roll) = (j * twist_body, j * accel_body, hf * twist_body);
        let hub = SVector::<T, N>::from_fn(|i, _| self.drive.hub_force(u[i], v_hub[i], a_hub[i]));
        let roller = SVector::<T, N>::from_fn(|i, _| self.drive.roller_force(v_roll[i]));
        // the centre of gravity's acceleration in the body frame: V̇ + ω × V
        let w = twist_body.z;
        let a_cog = Vector2::new(accel_body.x - w * twist_body.y, accel_body.y + w * twist_body.x);
        let loads = self.loads.loads(self.model.mass(), l.gravity_m_s2, l.cog_height_m, &a_cog);
        let mut traction_use = T::zero();
        for i in 0..N {
            let grip = l.floor_mu * loads[i];
            let (f, fa) = (hub[i], roller[i]);
            let used = if grip > T::zero() {
                let (x, y) = (f / grip, fa / (l.roller_grip_ratio * grip));
                (x * x + y * y).sqrt()
            } else if f == T::zero() && fa == T::zero() {
                T::zero()
            } else {
                T::lit(f64::INFINITY)
            };
            traction_use = traction_use.max(used / usable);
        }
        Feasibility { voltage_use, traction_use, voltages_v: u, hub_force_n: hub, roller_force_n: roller, loads_n: loads }
    }
}

/// The fastest move along one axis to rest at a goal, from any speed, as a voltage limit
/// allows, on a model whose dynamics along that axis are `g v̇ = h s − e v` with the voltage
/// scale `s ∈ [−1, 1]`: `s = first` until `switch_s`, then `s = −first` until it stops at the
/// goal at `duration_s` (bang-bang, as Pontryagin's principle gives for this system). Its top
/// speed `h / e` and time constant `g / e` make every arc a closed form; only the switch time
/// is solved for, by bisection on a monotone function.
///
/// Replanning is consistent: the move from any state on a move is that move's remainder (a
/// test checks), so planning afresh every control period does not overshoot.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BangBang1d<T: Real> {
    /// The first arc's voltage sign: +1 towards the goal, −1 away (braking first, when the
    /// start is too fast to stop at the goal).
    pub first: T,
    /// When to reverse, s.
    pub switch_s: T,
    /// When it stops at the goal, s.
    pub duration_s: T,
    /// The speed at the switch, m/s (or rad/s).
    pub peak_speed: T,
}

impl<T: Real> BangBang1d<T> {
    /// The fastest rest-to-rest move over `distance` (> 0): [`BangBang1d::to_rest`] from rest.
    pub fn rest_to_rest(distance: T, g: T, h: T, e: T) -> Option<Self> {
        if !distance.is_finite() || distance <= T::zero() {
            return None;
        }
        Self::to_rest(distance, T::zero(), g, h, e)
    }

    /// The fastest move from speed `v0` to rest `distance` ahead (either sign), for
    /// `g v̇ = h s − e v`, `|s| ≤ 1`, with `g`, `h`, `e` > 0 and `|v0|` below the top speed
    /// `h / e`. `None` for parameters outside that.
    pub fn to_rest(distance: T, v0: T, g: T, h: T, e: T) -> Option<Self> {
        let zero = T::zero();
        if !(g > zero && h > zero && e > zero && distance.is_finite() && v0.is_finite() && v0.abs() < h / e) {
            return None;
        }
        // pushing towards +: reachable are the goals at or past where full braking from v0 stops;
        // others are reached by the mirror image (push −, then +)
        if let Some(m) = Self::plus_first(distance, v0, g, h, e) {
            return Some(m);
        }
        Self::plus_first(-distance, -v0, g, h, e).map(|m| Self { first: -m.first, peak_speed: -m.peak_speed, ..m })
    }

    /// `s = +1` for `t1`, then `s = −1` to rest, landing at `distance`; `None` when even
    /// `t1` at its least lands past it.
    fn plus_first(distance: T, v0: T, g: T, h: T, e: T) -> Option<Self> {
        let (zero, one, two) = (T::zero(), T::one(), T::lit(2.0));
        let (vmax, tau) = (h / e, g / e);
        // under s = +1: v(t) = vmax + (v0 − vmax) e^{−t/τ}, x(t) = vmax t + τ (v0 − vmax)(1 − e^{−t/τ});
        // braking at s = −1 from v1 ≥ 0 to rest takes tb = τ ln(1 + v1/vmax) and covers τ v1 − vmax tb
        let land = |t1: T| {
            let decay = (-t1 / tau).exp();
            let v1 = vmax + (v0 - vmax) * decay;
            let x1 = vmax * t1 + tau * (v0 - vmax) * (one - decay);
            let tb = tau * (one + v1 / vmax).ln();
            (x1 + tau * v1 - vmax * tb, v1, tb)
        };
        // the first arc lasts at least until the speed is not negative (a robot moving away)
        let t_min = if v0 < zero { tau * ((vmax - v0) / vmax).ln() } else { zero };
        // a goal where full braking stops (to 1e-9 of the move's scale) is reached by braking
        // alone: a state a hair past it would otherwise plan an overshoot and return of
        // √(hair) (a replan from a state on a plan must be that plan's remainder)
        let eps = T::lit(1e-9) * (distance.abs() + vmax * tau);
        let (at_least, v_least, tb_least) = land(t_min);
        if (at_least - distance).abs() <= eps {
            return Some(Self { first: one, switch_s: t_min, duration_s: t_min + tb_least, peak_speed: v_least });
        }
        if at_least > distance {
            return None;
        }
        // the landing point grows with t1: bracket, then bisect to the float
        let mut hi = t_min + tau;
        while land(hi).0 < distance {
            hi = t_min + two * (hi - t_min);
            if hi > T::lit(1e9) {
                return None;
            }
        }
        let mut lo = t_min;
        for _ in 0..200 {
            let mid = (lo + hi) / two;
            if mid <= lo || mid >= hi {
                break;
            }
            if land(mid).0 < distance {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        let t1 = (lo + hi) / two;
        let (_, v1, tb) = land(t1);
        Some(Self { first: one, switch_s: t1, duration_s: t1 + tb, peak_speed: v1 })
    }

    /// The voltage scale at time `t_s` into the move: `first`, then `−first`, then 0 at rest.
    pub fn scale_at(&self, t_s: T) -> T {
        if t_s < self.switch_s {
            self.first
        } else if t_s < self.duration_s {
            -self.first
        } else {
            T::zero()
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ModelVariant;
    use crate::params::RobotParams;

    fn set(margin: f64) -> FeasibleSet<f64, 4> {
        let p = RobotParams::paper();
        let layout = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let model = DynamicModel::new(&p, &layout, ModelVariant::Consistent).unwrap();
        let limits =
            MotionLimits { voltage_limit_v: 24.0, floor_mu: 1.5, cog_height_m: 0.12, gravity_m_s2: 9.81, roller_grip_ratio: 1.0, margin };
        FeasibleSet::new(model, Drive::new(&p), layout, limits).unwrap()
    }

    #[test]
    fn at_rest_nothing_is_used_and_the_24_v_top_speed_uses_all_the_voltage() {
        let s = set(0.0);
        let f = s.check(&Vector3::zeros(), &Vector3::zeros());
        assert_eq!((f.voltage_use, f.traction_use), (0.0, 0.0));
        // the consistent model's top speed along x at 24 V: 1.394 m/s (README, model.rs)
        let mut lo = 0.0;
        let mut hi = 5.0;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if s.check(&Vector3::new(mid, 0.0, 0.0), &Vector3::zeros()).voltage_use < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        assert!((lo - 1.394).abs() < 5e-4, "top speed {lo}");
        // with 15 % kept for feedback the same speed is out of reach
        assert!(!set(0.15).check(&Vector3::new(1.3, 0.0, 0.0), &Vector3::zeros()).is_feasible());
    }

    #[test]
    fn the_wheel_forces_balance_the_bodys_inertia() {
        // consistent model: Jᵀ f + H_Fᵀ f_a = M A + m ω (−V_y, V_x, 0)ᵀ, the rigid body alone
        let s = set(0.0);
        let p = RobotParams::<f64>::paper();
        for (v, a) in
            [(Vector3::new(0.5, -0.2, 0.8), Vector3::new(1.0, 0.3, -2.0)), (Vector3::new(-1.0, 0.4, 0.0), Vector3::new(0.0, 0.0, 5.0))]
        {
            let f = s.check(&v, &a);
            let (j, hf) = (s.layout.j(), s.layout.h_f());
            let on_body = j.transpose() * f.hub_force_n + hf.transpose() * f.roller_force_n;
            let want = Vector3::new(p.mass * a.x, p.mass * a.y, p.inertia_z * a.z) + s.model().coriolis(&v);
            assert!((on_body - want).norm() < 1e-9 * want.norm().max(1.0), "{on_body} vs {want}");
        }
    }

    #[test]
    fn grip_bounds_the_acceleration_and_load_transfer_tightens_it() {
        // from rest along x, the traction use is 1 near μ g (a little less: the rotors take
        // their share of the motor force, and load transfer unloads the rear wheels)
        let s = set(0.0);
        let at = |a: f64| s.check(&Vector3::zeros(), &Vector3::new(a, 0.0, 0.0)).traction_use;
        let mut lo = 0.0;
        let mut hi = 50.0;
        for _ in 0..100 {
            let mid = 0.5 * (lo + hi);
            if at(mid) < 1.0 {
                lo = mid;
            } else {
                hi = mid;
            }
        }
        // the rear wheels, unloaded by m h a x / Σx², run out of grip first: each must give
        // m a / (4 cos 45°) along its hub, so μ (m g / 4 − m h a x / Σx²) = m a / (4 cos 45°)
        let (m, mu, g, h) = (20.0, 1.5, 9.81, 0.12);
        let x = 0.2125 * core::f64::consts::FRAC_1_SQRT_2;
        let want = mu * m * g / 4.0 / (m / (4.0 * core::f64::consts::FRAC_1_SQRT_2) + mu * m * h * x / (4.0 * x * x));
        assert!((lo - want).abs() < 1e-9, "grip-limited acceleration {lo} against {want} (μ g = {})", mu * g);
        let mut flat = set(0.0);
        flat.limits.cog_height_m = 0.0;
        assert!(flat.check(&Vector3::zeros(), &Vector3::new(lo, 0.0, 0.0)).traction_use < 1.0 - 1e-6, "no load transfer: more grip");
    }

    #[test]
    fn the_bang_bang_move_ends_at_rest_at_the_distance() {
        // integrate g v̇ = h s − e v numerically (RK4, steps aligned to the switch) with full
        // voltage to the switch and full reverse after: it ends at the distance, at rest
        let (g, h, e): (f64, f64, f64) = (20.433, 24.0 * 5.0, 279.385);
        for d in [0.01_f64, 0.5, 3.0] {
            let m = BangBang1d::rest_to_rest(d, g, h, e).unwrap();
            let f = |s: f64, (_, v): (f64, f64)| (v, (h * s - e * v) / g);
            let mut y = (0.0, 0.0);
            for (s, t) in [(1.0, m.switch_s), (-1.0, m.duration_s - m.switch_s)] {
                let n = 20_000;
                let dt = t / n as f64;
                for _ in 0..n {
                    let k1 = f(s, y);
                    let k2 = f(s, (y.0 + 0.5 * dt * k1.0, y.1 + 0.5 * dt * k1.1));
                    let k3 = f(s, (y.0 + 0.5 * dt * k2.0, y.1 + 0.5 * dt * k2.1));
                    let k4 = f(s, (y.0 + dt * k3.0, y.1 + dt * k3.1));
                    y = (
                        y.0 + dt / 6.0 * (k1.0 + 2.0 * k2.0 + 2.0 * k3.0 + k4.0),
                        y.1 + dt / 6.0 * (k1.1 + 2.0 * k2.1 + 2.0 * k3.1 + k4.1),
                    );
                }
                if s > 0.0 {
                    assert!((y.1 - m.peak_speed).abs() < 1e-9, "speed at the switch {} against {}", y.1, m.peak_speed);
                }
            }
            assert!((y.0 - d).abs() < 1e-9 && y.1.abs() < 1e-9, "d = {d}: ends at {} m, {} m/s", y.0, y.1);
            // a shorter move takes less time (the switch is found by bisection on a monotone map)
            let shorter = BangBang1d::rest_to_rest(d * (1.0 - 1e-6), g, h, e).unwrap();
            assert!(shorter.duration_s < m.duration_s);
        }
        assert!(BangBang1d::rest_to_rest(-1.0, g, h, e).is_none());
    }

    /// RK4 of `g v̇ = h s(t) − e v` from (0, v0) over `t`, the scale from `m`, steps aligned to
    /// the switch.
    fn fly(m: &BangBang1d<f64>, v0: f64, t_end: f64, (g, h, e): (f64, f64, f64)) -> (f64, f64) {
        let f = |s: f64, v: f64| (h * s - e * v) / g;
        let mut y = (0.0, v0);
        let cuts = [0.0, m.switch_s.min(t_end), t_end];
        for w in cuts.windows(2) {
            let (a, b) = (w[0], w[1]);
            if b <= a {
                continue;
            }
            let s = m.scale_at(0.5 * (a + b));
            let n = 20_000;
            let dt = (b - a) / n as f64;
            for _ in 0..n {
                let (k1x, k1v) = (y.1, f(s, y.1));
                let (k2x, k2v) = (y.1 + 0.5 * dt * k1v, f(s, y.1 + 0.5 * dt * k1v));
                let (k3x, k3v) = (y.1 + 0.5 * dt * k2v, f(s, y.1 + 0.5 * dt * k2v));
                let (k4x, k4v) = (y.1 + dt * k3v, f(s, y.1 + dt * k3v));
                y = (y.0 + dt / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x), y.1 + dt / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v));
            }
        }
        y
    }

    #[test]
    fn from_any_speed_the_move_ends_at_rest_at_the_goal_and_replanning_gives_its_remainder() {
        let p = (20.433, 24.0 * 5.0, 279.385);
        let (g, h, e) = p;
        let vmax = h / e;
        // ahead at speed, ahead moving away, too fast to stop in time (it brakes first and
        // comes back), behind, from rest
        for (d, v0) in [(1.0, 0.3), (1.0, -0.3), (0.005, 0.4), (-0.5, 0.2), (0.3, 0.0)] {
            let m = BangBang1d::to_rest(d, v0, g, h, e).unwrap();
            let (x, v) = fly(&m, v0, m.duration_s, p);
            assert!((x - d).abs() < 1e-9 && v.abs() < 1e-9, "d = {d}, v0 = {v0}: ends at {x} m, {v} m/s");
            if d == 0.005 {
                // braking from 0.4 m/s takes 8.6 mm: it overshoots, and comes back
                assert_eq!(m.first, -1.0, "too fast for 5 mm: brake first");
            }
            // halfway through the first arc and through the second, plan again from there
            for t in [0.5 * m.switch_s, 0.5 * (m.switch_s + m.duration_s)] {
                let (xt, vt) = fly(&m, v0, t, p);
                let again = BangBang1d::to_rest(d - xt, vt, g, h, e).unwrap();
                assert!(
                    (again.duration_s - (m.duration_s - t)).abs() < 1e-9,
                    "d = {d}, v0 = {v0}, t = {t}: {} left, planned {}",
                    m.duration_s - t,
                    again.duration_s
                );
                // and drives the same voltages from there on
                let left = m.duration_s - t;
                for f in [0.1, 0.37, 0.63, 0.9] {
                    assert_eq!(again.scale_at(f * left), m.scale_at(t + f * left), "d = {d}, v0 = {v0}, t = {t}, {f} of the rest");
                }
            }
        }
        assert!(BangBang1d::to_rest(1.0, 1.1 * vmax, g, h, e).is_none(), "faster than the top speed");
    }
}
