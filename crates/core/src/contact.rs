//! The wheel–floor contact, written once: normal loads (the weight, load transfer through the
//! centre of gravity's height, lift-off; MODEL.md §7), the traction law with its inverse and
//! the friction ellipse that bounds a wheel's two forces together.
//! The slipping plant uses them to simulate, the slip-aware controller to predict each wheel's
//! grip, and slip-compensated odometry to take the traction slip out of the wheel speeds.

use nalgebra::{Matrix3, SMatrix, SVector, Vector2, Vector3};

use crate::drive::Drive;
use crate::error::{Domain, ParamError, check};
use crate::geometry::WheelLayout;
use crate::params::RobotParams;
use crate::real::Real;

/// The shape of the traction law `f = −μ N σ(s / v_s)`, with `s = v_d − R ω_w` the slip.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize), serde(rename_all = "kebab-case"))]
pub enum SlipLaw {
    /// σ(x) = tanh x.
    #[default]
    Tanh,
    /// σ(x) = x / √(1 + x²): the same slope at 0, a slower approach to the limit, cheaper.
    Algebraic,
}

impl SlipLaw {
    /// σ(x) and dσ/dx, sharing the work.
    #[inline]
    pub fn sigma_and_slope<T: Real>(self, x: T) -> (T, T) {
        match self {
            SlipLaw::Tanh => {
                let th = x.tanh();
                (th, T::one() - th * th)
            }
            SlipLaw::Algebraic => {
                let inv = T::one() / (T::one() + x * x).root();
                (x * inv, inv * inv * inv)
            }
        }
    }

    /// σ⁻¹(y) for |y| < 1: the normalised slip that transmits the traction fraction `y`.
    /// `y` is held inside ±0.99 (past it the slip is unbounded).
    #[inline]
    pub fn inverse<T: Real>(self, y: T) -> T {
        let lim = T::lit(0.99);
        let y = y.clamp(-lim, lim);
        match self {
            SlipLaw::Tanh => y.atanh(),
            SlipLaw::Algebraic => y / (T::one() - y * y).root(),
        }
    }
}

/// The floor and the wheels' contact with it, one type for all that need it: the slipping
/// plant simulates it (within `omnitrack_sim::SlipParams`), the slip-aware controller believes
/// it ([`crate::TractionModel`]), the planner plans within it ([`crate::MotionLimits`]). Each
/// contains it; none copies its numbers, and [`Contact::fields`] is the one table of their ranges.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Contact<T: Real> {
    /// The floor's friction coefficient μ, [1e-3, 10].
    pub floor_mu: T,
    /// The traction law's shape.
    pub slip_law: SlipLaw,
    /// The traction law's slip speed v_s, m/s, [1e-6, 10]: the traction reaches tanh(1) = 76 %
    /// of μN at this slip.
    pub slip_speed_m_s: T,
    /// Height of the centre of gravity above the floor, m, [0, 10]: the load transfer.
    pub cog_height_m: T,
    /// Lag of the load transfer behind the acceleration, s, [1e-5, 1].
    pub load_transfer_time_constant_s: T,
    /// Ratio of the friction ellipse's roller-direction axis to its hub-direction axis, [1e-3, 10].
    pub roller_grip_ratio: T,
    /// Gravity, m/s², [1e-3, 100].
    pub gravity_m_s2: T,
}

impl<T: Real> Contact<T> {
    /// The values of `configs/robots/paper.toml`'s `[contact]` table (the paper has none): μ 1.5,
    /// v_s 5 cm/s (tanh), the centre of gravity 12 cm up, a 20 ms load-transfer lag, a round
    /// ellipse, g 9.81 m/s².
    pub fn paper_floor() -> Self {
        Contact {
            floor_mu: T::lit(1.5),
            slip_law: SlipLaw::Tanh,
            slip_speed_m_s: T::lit(0.05),
            cog_height_m: T::lit(0.12),
            load_transfer_time_constant_s: T::lit(0.02),
            roller_grip_ratio: T::one(),
            gravity_m_s2: T::lit(9.81),
        }
    }

    /// Every number with its unit and allowed range (in `f64`).
    pub fn fields(&self) -> [(&'static str, f64, &'static str, Domain); 6] {
        use Domain::Closed;
        [
            ("floor_mu", self.floor_mu.as_f64(), "", Closed { min: 1e-3, max: 10.0 }),
            ("slip_speed_m_s", self.slip_speed_m_s.as_f64(), "m/s", Closed { min: 1e-6, max: 10.0 }),
            ("cog_height_m", self.cog_height_m.as_f64(), "m", Closed { min: 0.0, max: 10.0 }),
            ("load_transfer_time_constant_s", self.load_transfer_time_constant_s.as_f64(), "s", Closed { min: 1e-5, max: 1.0 }),
            ("roller_grip_ratio", self.roller_grip_ratio.as_f64(), "", Closed { min: 1e-3, max: 10.0 }),
            ("gravity_m_s2", self.gravity_m_s2.as_f64(), "m/s^2", Closed { min: 1e-3, max: 100.0 }),
        ]
    }

    /// Checks every field against its range ([`Contact::fields`]).
    pub fn validate(&self) -> Result<(), ParamError> {
        for (field, value, unit, domain) in self.fields() {
            check(field, value, unit, domain)?;
        }
        Ok(())
    }

    /// The same contact in another float type (the firmware's `f32`).
    pub fn cast<U: Real>(&self) -> Contact<U> {
        let c = |x: T| U::lit(x.as_f64());
        Contact {
            floor_mu: c(self.floor_mu),
            slip_law: self.slip_law,
            slip_speed_m_s: c(self.slip_speed_m_s),
            cog_height_m: c(self.cog_height_m),
            load_transfer_time_constant_s: c(self.load_transfer_time_constant_s),
            roller_grip_ratio: c(self.roller_grip_ratio),
            gravity_m_s2: c(self.gravity_m_s2),
        }
    }
}

/// A wheel's friction ellipse, written once: the floor gives a wheel at most `grip_n` = μ N
/// along its hub direction and κ μ N across it (the rollers' axis, κ the roller grip ratio),
/// with `(f/μN)² + (f_a/κμN)² ≤ 1` for both together. The slipping plant limits its contact
/// forces with it, the feasible set measures a motion's use of it, the slip-aware
/// allocation plans within it and its μ estimate inverts it
/// ([`FrictionEllipse::grip_for`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FrictionEllipse<T: Real> {
    /// The hub axis μ N, N (≥ 0; 0: a lifted wheel).
    pub grip_n: T,
    /// The roller axis κ μ N, N.
    pub roller_grip_n: T,
}

impl<T: Real> FrictionEllipse<T> {
    /// The ellipse of a wheel with `grip_n` = μ N and roller grip ratio κ.
    #[inline]
    pub fn new(grip_n: T, roller_grip_ratio: T) -> Self {
        Self { grip_n, roller_grip_n: roller_grip_ratio * grip_n }
    }

    /// `(f/μN)² + (f_a/κμN)²` of the hub force `hub_n` and roller force `roller_n`: ≤ 1 inside.
    /// For a positive grip only.
    #[inline]
    pub fn use_squared(&self, hub_n: T, roller_n: T) -> T {
        let (x, y) = (hub_n / self.grip_n, roller_n / self.roller_grip_n);
        x * x + y * y
    }

    /// The forces the floor can give for the wanted `(hub_n, roller_n)`: those, inside the
    /// ellipse, or scaled together onto it; with [`FrictionEllipse::use_squared`] of the
    /// wanted pair. For a positive grip only.
    #[inline]
    pub fn limit(&self, hub_n: T, roller_n: T) -> (T, T, T) {
        let q = self.use_squared(hub_n, roller_n);
        if q > T::one() {
            let k = T::one() / q.root();
            (hub_n * k, roller_n * k, q)
        } else {
            (hub_n, roller_n, q)
        }
    }

    /// The hub force still available beside the roller force `roller_n`:
    /// `μN √(1 − (f_a/κμN)²)` (0 when the rollers take it all or the wheel is lifted).
    #[inline]
    pub fn hub_room(&self, roller_n: T) -> T {
        if self.grip_n > T::zero() {
            let y = roller_n / self.roller_grip_n;
            (T::one() - y * y).max(T::zero()).root() * self.grip_n
        } else {
            T::zero()
        }
    }

    /// The grip μ N that makes a wheel slipping at traction fraction `sigma` (the slip law's
    /// σ) pass the hub force `hub_n` beside the rollers' wanted force `roller_n` (κ taken as
    /// `roller_grip_ratio`): `f/σ` while the pair is inside the ellipse, else the root of
    /// `σ² X² − f² σ² X − f² b² = 0` with `X = (μN)²`, `b = f_a/κ` (the pair scaled onto it).
    #[inline]
    pub fn grip_for(hub_n: T, sigma: T, roller_n: T, roller_grip_ratio: T) -> T {
        let (f, b) = (hub_n.abs(), (roller_n / roller_grip_ratio).abs());
        let inside = f / sigma;
        if (sigma * sigma + (b / inside) * (b / inside)) <= T::one() {
            inside
        } else {
            let (s2, f2) = (sigma * sigma, f * f);
            ((f2 * s2 + (f2 * f2 * s2 * s2 + T::lit(4.0) * s2 * f2 * b * b).root()) / (T::lit(2.0) * s2)).root()
        }
    }
}

/// The traction slip of each wheel predicted from the voltages applied and taken out of the
/// measured wheel speeds: `v_d = R ω_w + v_s σ⁻¹(f / (μ N))` with `f` the drive's floor force.
/// Wheel odometry then measures the floor's speed, not the rims' (which run ahead of the floor
/// by the slip that transmits the traction).
#[derive(Debug, Clone, PartialEq)]
pub struct SlipCompensation<T: Real, const N: usize> {
    drive: Drive<T>,
    loads: [T; N],
    floor_mu: T,
    slip_speed_m_s: T,
    law: SlipLaw,
    wheel_radius_m: T,
}

impl<T: Real, const N: usize> SlipCompensation<T, N> {
    /// For a robot with `params` and `layout` standing on a floor of friction `floor_mu` with
    /// slip speed `slip_speed_m_s` and traction `law`; `None` if it cannot stand.
    pub fn new(
        params: &RobotParams<T>,
        layout: &WheelLayout<T, N>,
        floor_mu: T,
        slip_speed_m_s: T,
        law: SlipLaw,
        gravity_m_s2: T,
    ) -> Option<Self> {
        let loads = LoadSplit::new(layout)?.loads(params.mass, gravity_m_s2, T::zero(), &Vector2::zeros());
        Some(Self { drive: Drive::new(params), loads, floor_mu, slip_speed_m_s, law, wheel_radius_m: params.wheel_radius })
    }

    /// The wheels' speeds over the floor, rad/s (as if they rolled without slip), from the
    /// measured spins `wheel_speeds_rad_s` under voltages `u_v`.
    pub fn floor_speeds(&self, wheel_speeds_rad_s: &SVector<T, N>, u_v: &SVector<T, N>) -> SVector<T, N> {
        let r = self.wheel_radius_m;
        SVector::from_fn(|i, _| {
            let rim = wheel_speeds_rad_s[i] * r;
            let cap = self.floor_mu * self.loads[i];
            if cap <= T::zero() {
                return wheel_speeds_rad_s[i];
            }
            let f = self.drive.hub_force(u_v[i], rim, T::zero());
            // f = −μ N σ(s / v_s) ⇒ s = −v_s σ⁻¹(f / μN), and v_d = R ω + s
            let s = -self.slip_speed_m_s * self.law.inverse(f / cap);
            (rim + s) / r
        })
    }
}

/// The minimum-norm split of weight and tipping moment over the wheels, with an active set
/// for wheels that would have to pull.
#[derive(Debug, Clone, PartialEq)]
pub struct LoadSplit<T: Real, const N: usize> {
    /// `Aᵀ (A Aᵀ)⁻¹` with `A` the rows `(1, x_i, y_i)`: (m g, −m h a_x, −m h a_y) to loads.
    split: SMatrix<T, N, 3>,
    rows: [Vector3<T>; N],
}

impl<T: Real, const N: usize> LoadSplit<T, N> {
    /// The split for `layout`; `None` if the contact points lie on a line (the robot cannot
    /// stand).
    pub fn new(layout: &WheelLayout<T, N>) -> Option<Self> {
        let rows: [Vector3<T>; N] = core::array::from_fn(|i| {
            let r = layout.positions()[i];
            Vector3::new(T::one(), r.x, r.y)
        });
        let mut a = SMatrix::<T, 3, N>::zeros();
        for (i, row) in rows.iter().enumerate() {
            a.set_column(i, row);
        }
        let aat = a * a.transpose();
        if aat.determinant().abs() < T::lit(1e-12) {
            return None;
        }
        let inv = aat.try_inverse()?;
        Some(Self { split: a.transpose() * inv, rows })
    }

    /// The acceleration magnitude along the unit direction `dir` (body frame) at which the
    /// first wheel's load reaches zero (the robot starts to tip), m/s²; infinite if none does
    /// (a centre of gravity on the floor).
    pub fn lift_off_accel(&self, gravity_m_s2: T, cog_height_m: T, dir: &Vector2<T>) -> T {
        // per unit mass: loads = split (g, −h a_x, −h a_y)
        let n0 = self.split * Vector3::new(gravity_m_s2, T::zero(), T::zero());
        let dn = self.split * Vector3::new(T::zero(), -cog_height_m * dir.x, -cog_height_m * dir.y);
        let mut a = T::max_value().unwrap_or_else(T::one);
        for i in 0..N {
            if dn[i] < T::zero() {
                a = a.min(n0[i] / -dn[i]);
            }
        }
        a
    }

    /// The loads of [`LoadSplit::loads`] with every wheel standing (no active set): affine in
    /// the acceleration, negative where a wheel would have to pull. Where all are ≥ 0 they
    /// are the loads.
    pub fn loads_standing(&self, mass_kg: T, gravity_m_s2: T, cog_height_m: T, accel_body: &Vector2<T>) -> SVector<T, N> {
        let m = mass_kg;
        self.split * Vector3::new(m * gravity_m_s2, -m * cog_height_m * accel_body.x, -m * cog_height_m * accel_body.y)
    }

    /// Normal loads, N, of a robot of `mass_kg` whose centre of gravity sits `cog_height_m`
    /// above the floor and accelerates at `accel_body` (m/s², body frame), under gravity
    /// `gravity_m_s2`: the minimum-norm split that carries m g and balances the moment
    /// `−m h a`; wheels that would pull are lifted off and the rest re-split (with fewer than
    /// three standing the robot is tipping, and the weight is shared equally among them).
    pub fn loads(&self, mass_kg: T, gravity_m_s2: T, cog_height_m: T, accel_body: &Vector2<T>) -> [T; N] {
        let m = mass_kg;
        let b = Vector3::new(m * gravity_m_s2, -m * cog_height_m * accel_body.x, -m * cog_height_m * accel_body.y);
        let all = self.split * b;
        let mut loads = [T::zero(); N];
        if all.iter().all(|&v| v >= T::zero()) {
            loads.copy_from_slice(all.as_slice());
            return loads;
        }
        let mut active = [true; N];
        loop {
            let count = active.iter().filter(|&&a| a).count();
            let mut s = Matrix3::<T>::zeros();
            for (row, _) in self.rows.iter().zip(&active).filter(|(_, a)| **a) {
                s += row * row.transpose();
            }
            let lam = if count >= 3 { s.try_inverse().map(|inv| inv * b) } else { None };
            let Some(lam) = lam else {
                let share = b.x / T::lit(count.max(1) as f64);
                for i in 0..N {
                    loads[i] = if active[i] { share } else { T::zero() };
                }
                return loads;
            };
            let mut worst: Option<usize> = None;
            for i in 0..N {
                loads[i] = if active[i] { self.rows[i].dot(&lam) } else { T::zero() };
                if active[i] && loads[i] < T::zero() && worst.is_none_or(|w| loads[i] < loads[w]) {
                    worst = Some(i);
                }
            }
            match worst {
                None => return loads,
                Some(w) => active[w] = false,
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_friction_ellipse_limits_measures_leaves_room_and_inverts() {
        for kappa in [1.0, 0.4, 2.5] {
            let e = FrictionEllipse::new(80.0, kappa);
            assert_eq!(e.roller_grip_n, 80.0 * kappa);
            // inside: unchanged, its use the sum of the squared fractions
            let (f, fa, q) = e.limit(30.0, -10.0 * kappa);
            assert_eq!((f, fa), (30.0, -10.0 * kappa));
            assert!((q - ((30.0f64 / 80.0).powi(2) + (10.0f64 / 80.0).powi(2))).abs() < 1e-15);
            // outside: scaled together onto the ellipse, the direction kept
            let (f, fa, q) = e.limit(-120.0, 60.0 * kappa);
            assert!(q > 1.0 && (e.use_squared(f, fa) - 1.0).abs() < 1e-12, "{f} {fa}");
            assert!((fa / f - (60.0 * kappa) / -120.0).abs() < 1e-12);
            // the hub room beside a roller force reaches the ellipse exactly, and none is left
            // past the roller axis or on a lifted wheel
            for roller in [0.0, 20.0 * kappa, -79.0 * kappa] {
                let room = e.hub_room(roller);
                assert!((e.use_squared(room, roller) - 1.0).abs() < 1e-12, "{roller}: {room}");
            }
            assert_eq!(e.hub_room(81.0 * kappa), 0.0);
            assert_eq!(FrictionEllipse::new(0.0, kappa).hub_room(1.0), 0.0);
            // the grip that passes the floor's force: inside the ellipse f/σ, on it the pair
            // scaled back; both give back the grip the force was made with
            for (sigma, roller) in [(0.6, 5.0), (0.9, 70.0), (0.99, 200.0)] {
                let (f, _, _) = e.limit(-80.0 * sigma, -roller * kappa);
                let grip = FrictionEllipse::grip_for(f, sigma, -roller * kappa, kappa);
                assert!((grip - 80.0).abs() < 1e-9, "sigma {sigma}, roller {roller}: {grip}");
            }
        }
    }

    fn split() -> LoadSplit<f64, 4> {
        LoadSplit::new(&WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap()).unwrap()
    }

    #[test]
    fn loads_carry_the_weight_and_balance_the_moment() {
        let (m, g, h) = (20.0, 9.81, 0.12);
        let a = Vector2::new(1.5, -0.7);
        let l = split().loads(m, g, h, &a);
        let lay = WheelLayout::<f64, 4>::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
        let sum: f64 = l.iter().sum();
        assert!((sum - m * g).abs() < 1e-9);
        let mut moment = Vector2::zeros();
        for (i, li) in l.iter().enumerate() {
            moment += lay.positions()[i] * *li;
        }
        assert!((moment + a * (m * h)).norm() < 1e-9, "{moment}");
    }

    #[test]
    fn lift_off_acceleration_is_g_l_over_2h_along_a_diagonal() {
        // along x the two front wheels (at ±45°, x = L/√2) unload together: g (L/√2) / h ...
        // and along a wheel's own direction (45°) that wheel alone: g L / (2 h) (the plant's test)
        let (g, h, l) = (9.81, 0.12, 0.2125);
        let s = split();
        let a45 = s.lift_off_accel(g, h, &Vector2::new(-core::f64::consts::FRAC_1_SQRT_2, -core::f64::consts::FRAC_1_SQRT_2));
        assert!((a45 - g * l / (2.0 * h)).abs() < 1e-9, "{a45}");
        let loads = s.loads(1.0, g, h, &Vector2::new(-a45 * core::f64::consts::FRAC_1_SQRT_2, -a45 * core::f64::consts::FRAC_1_SQRT_2));
        assert!(loads.iter().any(|&n| n.abs() < 1e-9), "{loads:?}");
    }

    #[test]
    fn a_wheel_lifts_off_rather_than_pulls() {
        let l = split().loads(20.0, 9.81, 0.12, &Vector2::new(30.0, 0.0));
        assert!(l.iter().all(|&v| v >= 0.0), "{l:?}");
        assert!((l.iter().sum::<f64>() - 196.2).abs() < 1e-9);
    }

    #[test]
    fn the_inverse_law_undoes_the_law() {
        for law in [SlipLaw::Tanh, SlipLaw::Algebraic] {
            for x in [-2.0_f64, -0.3, 0.0, 0.7, 1.9] {
                let (y, _) = law.sigma_and_slope(x);
                assert!((law.inverse(y) - x).abs() < 1e-9, "{law:?} {x}");
            }
        }
    }

    #[test]
    fn collinear_wheels_cannot_stand() {
        let lay = WheelLayout::<f64, 3>::new([[0.0, 0.0], [0.1, 0.0], [0.2, 0.0]], [[0.0, 1.0], [1.0, 0.0], [0.0, 1.0]]);
        if let Ok(lay) = lay {
            assert!(LoadSplit::new(&lay).is_none());
        }
    }
}
