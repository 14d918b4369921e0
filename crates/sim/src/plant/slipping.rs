//! The slipping plant (MODEL.md §7): a robot richer than any controller's model.
//!
//! Each wheel has its own spin ω_w. The contact point moves at `v_d = J_i V_R` along the hub
//! and `v_a = H_F,i V_R` along the rollers; the wheel's rim at `R ω_w`. The longitudinal slip
//! `s = v_d − R ω_w` gives the hub-direction traction `f_d = −μ N σ(s / v_s)` (σ = tanh, or an
//! algebraic sigmoid), the rollers give `f_a = −(n/R) μ_F v_a`, and both together stay inside
//! the friction ellipse `(f_d / μN)² + (f_a / ρμN)² ≤ 1`. Normal loads N_i carry the weight,
//! shift with acceleration through the centre-of-gravity height (first-order lag τ, a state),
//! grow and vanish as a wheel rides over an obstacle, and are never negative (lift-off).
//!
//! Per wheel: `n² J0 ω̇_w = n k2 i − n μ_T R ω_w − R f_d` (J0 includes the wheel; μ_T is the
//! shaft damping); the armature current is quasi-static, `i = (u − k3 n ω_w)/R_a`, or follows
//! `L_a di/dt = u − R_a i − k3 n ω_w`; an optional driver current limit holds |i| ≤ i_max.
//! Body: `A V̇ + m ω (−V_y, V_x, 0)ᵀ = Jᵀ f_d + H_Fᵀ f_a + (terrain and push forces)`.
//!
//! With unbounded grip (μ → ∞, v_s → 0) and no load effects this is the `consistent` model.

use core::ops::{Add, Mul};

use nalgebra::{Matrix3, SVector, Vector2, Vector3};
pub use omnitrack_core::contact::SlipLaw;
use omnitrack_core::error::{Domain, check};
use omnitrack_core::frames::{point_velocity, rotate_planar};
use omnitrack_core::{Armature, ArmatureState, Drive, FrictionEllipse, LoadSplit, ParamError, RobotParams, WheelLayout};

use crate::ode::OdeState;
pub use crate::plant::contact::SlipParams;
use crate::plant::terrain::Terrain;
use crate::plant::{Plant, WheelReport};

mod floor;

/// The slipping plant's state.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipState<const N: usize> {
    /// `(x, y, θ)` world pose, `(V_x, V_y, ω)` body twist, `(a_x, a_y)` the lagged body
    /// acceleration the load transfer follows (m/s²).
    pub body: SVector<f64, 8>,
    /// Wheel spins ω_w, rad/s.
    pub wheel_speed: SVector<f64, N>,
    /// Armature currents, A (a state only with inductance; otherwise unused, kept at 0).
    pub current: SVector<f64, N>,
}

impl<const N: usize> Add for SlipState<N> {
    type Output = Self;
    #[inline]
    fn add(self, o: Self) -> Self {
        Self { body: self.body + o.body, wheel_speed: self.wheel_speed + o.wheel_speed, current: self.current + o.current }
    }
}

impl<const N: usize> Mul<f64> for SlipState<N> {
    type Output = Self;
    #[inline]
    fn mul(self, k: f64) -> Self {
        Self { body: self.body * k, wheel_speed: self.wheel_speed * k, current: self.current * k }
    }
}

impl<const N: usize> OdeState for SlipState<N> {
    fn scaled_error(e: &Self, a: &Self, b: &Self, atol: f64, rtol: f64) -> f64 {
        use crate::ode::scaled_error_of as f;
        f(e.body.as_slice(), a.body.as_slice(), b.body.as_slice(), atol, rtol)
            .max(f(e.wheel_speed.as_slice(), a.wheel_speed.as_slice(), b.wheel_speed.as_slice(), atol, rtol))
            .max(f(e.current.as_slice(), a.current.as_slice(), b.current.as_slice(), atol, rtol))
    }

    fn zip_map(&self, o: &Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Self {
            body: self.body.zip_map(&o.body, &f),
            wheel_speed: self.wheel_speed.zip_map(&o.wheel_speed, &f),
            current: self.current.zip_map(&o.current, &f),
        }
    }
}

/// Everything the plant computes at one instant: the derivative and its parts.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Evaluation<const N: usize> {
    /// The state derivative.
    pub derivative: SlipState<N>,
    /// Per wheel: spin, slip, load, traction use, current.
    pub wheels: WheelReport<N>,
    /// Hub-direction traction on the body, N.
    pub hub_force_n: [f64; N],
    /// Roller-direction force on the body, N.
    pub roller_force_n: [f64; N],
    /// Voltage at each motor's terminals, V (the command, unless the current limit acts).
    pub terminal_voltage_v: [f64; N],
    /// Power flows, W: see [`Powers`].
    pub powers: Powers,
    /// `∂ω̇_w,i / ∂ω_w,i`, 1/s (≤ 0): how fast wheel i's own spin relaxes; the stiff part.
    pub wheel_stiffness: [f64; N],
}

/// Where the power goes at one instant, W. Electrical power in equals the rate of change of
/// kinetic and magnetic energy plus every loss, minus the work of pushes and terrain:
/// `electrical = d(KE + E_mag)/dt + joule + shaft_damping + roller + slip + conversion − push − terrain`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Powers {
    /// Σ terminal voltage × current.
    pub electrical: f64,
    /// Σ R_a i².
    pub joule: f64,
    /// Σ n μ_T R ω_w².
    pub shaft_damping: f64,
    /// Σ −f_a v_a (≥ 0).
    pub roller: f64,
    /// Σ −f_d s (≥ 0): the power the slip dissipates.
    pub slip: f64,
    /// Σ (k3 − k2) n ω_w i: electrical power the motor constants' mismatch does not convert
    /// (zero for an ideal motor, k2 = k3 in SI).
    pub conversion: f64,
    /// Power of the pushes on the body.
    pub push: f64,
    /// Power of the terrain's normal forces on the body (climbing an edge costs power).
    pub terrain: f64,
    /// d/dt of ½ L_a Σ i².
    pub magnetic_rate: f64,
}

/// The slipping plant of an N-wheeled robot.
#[derive(Debug, Clone)]
pub struct SlipPlant<const N: usize> {
    p: RobotParams<f64>,
    slip: SlipParams,
    layout: WheelLayout<f64, N>,
    terrain: Terrain,
    /// Minimum-norm split of (m g, −m h a_x, −m h a_y) over the wheels, with lift-off.
    load_split: LoadSplit<f64, N>,
    wheel_inertia: f64,
    corner_mass: f64,
    drive: Drive<f64>,
    armature: Armature<f64>,
}

/// Why a slipping plant could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlipPlantError {
    /// A parameter outside its domain.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The wheel contacts do not span the floor plane, so the loads are undetermined.
    #[error("the wheel contact points lie on a line: the robot cannot stand")]
    CannotStand,
}

impl<const N: usize> SlipPlant<N> {
    /// A slipping plant. The robot needs `rotor_inertia > 0` here: a wheel with no inertia
    /// would have no spin dynamics to slip with.
    pub fn new(params: RobotParams<f64>, layout: WheelLayout<f64, N>, slip: SlipParams, terrain: Terrain) -> Result<Self, SlipPlantError> {
        params.validate()?;
        check("rotor_inertia", params.rotor_inertia, "kg*m^2", Domain::Positive)?;
        slip.validate()?;
        terrain.validate(params.wheel_radius)?;
        let load_split = LoadSplit::new(&layout).ok_or(SlipPlantError::CannotStand)?;
        let n = params.gear_ratio;
        Ok(Self {
            load_split,
            wheel_inertia: n * n * params.rotor_inertia,
            corner_mass: params.mass / N as f64,
            drive: Drive::new(&params),
            armature: Armature::new(&params, slip.armature_inductance_h, slip.current_limit_a),
            p: params,
            slip,
            layout,
            terrain,
        })
    }

    /// The robot parameters.
    pub fn params(&self) -> &RobotParams<f64> {
        &self.p
    }

    /// The floor and contact parameters.
    pub fn slip_params(&self) -> &SlipParams {
        &self.slip
    }

    /// The wheel layout.
    pub fn layout(&self) -> &WheelLayout<f64, N> {
        &self.layout
    }

    /// A state at `pose_world` with body twist `twist_body`, every wheel rolling without
    /// slip, no lagged acceleration, zero current.
    pub fn state(&self, pose_world: Vector3<f64>, twist_body: Vector3<f64>) -> SlipState<N> {
        let mut body = SVector::<f64, 8>::zeros();
        body.fixed_rows_mut::<3>(0).copy_from(&pose_world);
        body.fixed_rows_mut::<3>(3).copy_from(&twist_body);
        SlipState { body, wheel_speed: self.layout.hub_speeds(&twist_body) / self.p.wheel_radius, current: SVector::zeros() }
    }

    /// The shortest wheel-slip time constant to expect, s: `n² J0 v_s / (R² μ N)` with the
    /// grippiest floor (patches included) and a wheel loaded a quarter above its share of the
    /// weight. Explicit fixed steps much longer than this are unstable.
    pub fn wheel_slip_time_constant_s(&self) -> f64 {
        let mu = self.terrain.patches.iter().map(|q| q.mu).fold(self.slip.contact.floor_mu, f64::max);
        let n_max = 1.25 * self.corner_mass * self.slip.contact.gravity_m_s2;
        let r = self.p.wheel_radius;
        self.wheel_inertia * self.slip.contact.slip_speed_m_s / (r * r * mu.max(1e-9) * n_max)
    }

    /// The body's time constant against the floor's traction, s: v_s / (μ g) with the
    /// grippiest floor. Semi-implicit Euler takes the wheels implicitly but the body explicitly,
    /// so its step must stay under twice this.
    pub fn body_slip_time_constant_s(&self) -> f64 {
        let mu = self.terrain.patches.iter().map(|q| q.mu).fold(self.slip.contact.floor_mu, f64::max);
        self.slip.contact.slip_speed_m_s / (mu.max(1e-9) * self.slip.contact.gravity_m_s2)
    }

    /// Kinetic energy, J: body `½ m |v|² + ½ I_z ω²` plus wheels `½ n² J0 Σ ω_w²`.
    pub fn kinetic_energy(&self, s: &SlipState<N>) -> f64 {
        let v = s.body.fixed_rows::<3>(3);
        0.5 * self.p.mass * (v[0] * v[0] + v[1] * v[1])
            + 0.5 * self.p.inertia_z * v[2] * v[2]
            + 0.5 * self.wheel_inertia * s.wheel_speed.norm_squared()
    }

    /// Magnetic energy in the armatures, J.
    pub fn magnetic_energy(&self, s: &SlipState<N>) -> f64 {
        0.5 * self.slip.armature_inductance_h * s.current.norm_squared()
    }

    /// Normal loads, N, for a body-frame acceleration of the centre of gravity `a` (m/s²),
    /// before obstacles: the minimum-norm split that carries m g and balances the moment
    /// `−m h a`; wheels that would pull are lifted off and the rest re-split (with fewer than
    /// three wheels left standing the robot is tipping, and the weight is shared equally).
    pub fn static_loads(&self, a: &Vector2<f64>) -> [f64; N] {
        self.load_split.loads(self.p.mass, self.slip.contact.gravity_m_s2, self.slip.contact.cog_height_m, a)
    }

    /// A wheel's damping of its own spin apart from the floor, N m per rad/s times R (so that
    /// `∂ω̇/∂ω = −this / J_w` before traction): the shaft's hub friction, and the motor's
    /// back-EMF damping (the drive's, referred back by R²) unless the current is a state
    /// (inductance) or held at the driver's limit.
    fn shaft_damping(&self, u_v: f64, wheel_speed: f64) -> f64 {
        let p = &self.p;
        let (r, n) = (p.wheel_radius, p.gear_ratio);
        let motor = if self.armature.emf_damps(u_v, wheel_speed) { self.drive.back_emf_damping * r * r } else { 0.0 };
        n * p.hub_friction * r + motor
    }

    /// Everything at one instant.
    pub fn evaluate(&self, t: f64, x: &SlipState<N>, u: &SVector<f64, N>) -> Evaluation<N> {
        self.eval(t, x, u, true)
    }

    /// [`SlipPlant::evaluate`]; with `full` false only the derivative is computed (the
    /// integrators' hot path): no powers, stiffness or traction use.
    fn eval(&self, t: f64, x: &SlipState<N>, u: &SVector<f64, N>, full: bool) -> Evaluation<N> {
        let p = &self.p;
        let sp = &self.slip;
        let b = &x.body;
        let v = Vector3::new(b[3], b[4], b[5]);
        let a_lt = Vector2::new(b[6], b[7]);
        let heading = b[2].sin_cos();
        let (s_th, c_th) = heading;
        let rot = |q: Vector2<f64>| rotate_planar(c_th, s_th, &q);
        let unrot = |q: Vector2<f64>| rotate_planar(c_th, -s_th, &q);
        let floor = self.floor_under(b, &v, &a_lt, heading);
        let j = self.layout.j();
        let hf = self.layout.h_f();
        let mut force = Vector3::zeros();
        let mut d = SlipState { body: SVector::zeros(), wheel_speed: SVector::zeros(), current: SVector::zeros() };
        let mut rep = WheelReport {
            speed_rad_s: [0.0; N],
            slip_m_s: [0.0; N],
            load_n: floor.loads,
            traction_use: [0.0; N],
            hub_force_n: [0.0; N],
            current_a: [0.0; N],
            ride_height_m: floor.ride.map(|r| r.z),
        };
        let (mut hub_f, mut rol_f, mut term_u) = ([0.0; N], [0.0; N], [0.0; N]);
        let mut pw = Powers::default();
        let mut stiff = [0.0; N];
        for i in 0..N {
            let w = x.wheel_speed[i];
            let vd = j[(i, 0)] * v.x + j[(i, 1)] * v.y + j[(i, 2)] * v.z;
            let va = hf[(i, 0)] * v.x + hf[(i, 1)] * v.y + hf[(i, 2)] * v.z;
            let wh = self.wheel(w, x.current[i], u[i], (vd, va), floor.mu[i] * floor.loads[i], full);
            let (fd, fa, cur) = (wh.hub_force_n, wh.roller_force_n, wh.current_a);
            force += Vector3::new(j[(i, 0)] * fd + hf[(i, 0)] * fa, j[(i, 1)] * fd + hf[(i, 1)] * fa, j[(i, 2)] * fd + hf[(i, 2)] * fa);
            d.wheel_speed[i] = wh.spin_rate;
            d.current[i] = wh.current_rate;
            rep.speed_rad_s[i] = w;
            rep.slip_m_s[i] = wh.slip_m_s;
            rep.hub_force_n[i] = fd;
            rep.current_a[i] = cur;
            hub_f[i] = fd;
            rol_f[i] = fa;
            term_u[i] = wh.terminal_v;
            if full {
                stiff[i] = wh.stiffness;
                rep.traction_use[i] = wh.traction_use;
                pw.electrical += wh.terminal_v * cur;
                pw.joule += p.armature_resistance * cur * cur;
                pw.shaft_damping += p.gear_ratio * p.hub_friction * p.wheel_radius * w * w;
                pw.roller -= fa * va;
                pw.slip -= fd * wh.slip_m_s;
                pw.conversion += (p.back_emf_constant - p.torque_constant) * p.gear_ratio * w * cur;
                pw.magnetic_rate += sp.armature_inductance_h * cur * wh.current_rate;
            }
        }
        for push in self.terrain.pushes_at(t) {
            let fb = unrot(Vector2::from(push.force_world_n));
            let pt = Vector2::from(push.point_body_m);
            force += Vector3::new(fb.x, fb.y, pt.x * fb.y - pt.y * fb.x);
            let pv = point_velocity(&v, &pt);
            pw.push += fb.x * pv.x + fb.y * pv.y;
        }
        let (q, terrain_power) = self.body_acceleration(&force, &floor, &v, heading);
        pw.terrain = terrain_power;
        // body: A V̇ + m ω (−V_y, V_x, 0) = force, with the edges' part: q = (a_cog, α)
        let acc_cog = Vector2::new(q.x, q.y);
        let vdot = Vector3::new(acc_cog.x + v.z * v.y, acc_cog.y - v.z * v.x, q.z);
        let xy = rot(Vector2::new(v.x, v.y));
        d.body = SVector::<f64, 8>::from([
            xy.x,
            xy.y,
            v.z,
            vdot.x,
            vdot.y,
            vdot.z,
            (acc_cog.x - a_lt.x) / sp.contact.load_transfer_time_constant_s,
            (acc_cog.y - a_lt.y) / sp.contact.load_transfer_time_constant_s,
        ]);
        Evaluation {
            derivative: d,
            wheels: rep,
            hub_force_n: hub_f,
            roller_force_n: rol_f,
            terminal_voltage_v: term_u,
            powers: pw,
            wheel_stiffness: stiff,
        }
    }

    /// One wheel at one instant, spinning at `w` (rad/s) with armature current `current` (A)
    /// under `u_v` (V), its hub and roller directions moving at `(vd, va)` (m/s) over a floor
    /// that holds it with at most `grip` (μ N, N): its motor, its slip and the floor's force on
    /// it inside the friction ellipse (MODEL.md §7).
    #[inline]
    fn wheel(&self, w: f64, current: f64, u_v: f64, (vd, va): (f64, f64), grip: f64, full: bool) -> WheelForces {
        let p = &self.p;
        let sp = &self.slip;
        let (r, n) = (p.wheel_radius, p.gear_ratio);
        let ArmatureState { current_a: cur, current_rate: didt, terminal_v: um } = self.armature.state(u_v, w, current);
        let s = vd - r * w;
        let lim = grip;
        let (mut fd, mut fa) = (0.0, 0.0);
        let (mut stiffness, mut traction_use) = (0.0, 0.0);
        if full {
            stiffness = -self.shaft_damping(u_v, w) / self.wheel_inertia;
        }
        if lim > 0.0 {
            let (sigma, slope) = sp.contact.slip_law.sigma_and_slope(s / sp.contact.slip_speed_m_s);
            let q;
            (fd, fa, q) = FrictionEllipse::new(lim, sp.contact.roller_grip_ratio).limit(-lim * sigma, -(n / r) * p.roller_friction * va);
            if full {
                stiffness -= r * r * lim * slope / (sp.contact.slip_speed_m_s * self.wheel_inertia);
                traction_use = q.sqrt().min(1.0);
            }
        }
        WheelForces {
            current_a: cur,
            current_rate: didt,
            terminal_v: um,
            slip_m_s: s,
            hub_force_n: fd,
            roller_force_n: fa,
            // the ground pushes the rim back with −f_d
            spin_rate: (n * p.torque_constant * cur - n * p.hub_friction * r * w - r * fd) / self.wheel_inertia,
            stiffness,
            traction_use,
        }
    }
}

/// One wheel at one instant ([`SlipPlant::wheel`]).
struct WheelForces {
    /// Armature current, A; its rate, A/s; the terminal voltage, V.
    current_a: f64,
    current_rate: f64,
    terminal_v: f64,
    /// Slip `v_d − R ω`, m/s.
    slip_m_s: f64,
    /// The floor's force along the hub and the roller directions, N.
    hub_force_n: f64,
    roller_force_n: f64,
    /// ω̇, rad/s²; its own stiffness ∂ω̇/∂ω, 1/s (only with `full`); the ellipse's use, [0, 1]
    /// (only with `full`).
    spin_rate: f64,
    stiffness: f64,
    traction_use: f64,
}

impl<const N: usize> Plant<N> for SlipPlant<N> {
    type State = SlipState<N>;

    #[inline]
    fn derivatives(&self, t_s: f64, state: &SlipState<N>, u: &SVector<f64, N>) -> SlipState<N> {
        self.eval(t_s, state, u, false).derivative
    }

    fn wheel_speeds(&self, s: &SlipState<N>) -> SVector<f64, N> {
        s.wheel_speed
    }

    fn initial_state(&self, pose_world: Vector3<f64>, twist_body: Vector3<f64>) -> SlipState<N> {
        self.state(pose_world, twist_body)
    }

    fn pose_world(&self, s: &SlipState<N>) -> Vector3<f64> {
        Vector3::new(s.body[0], s.body[1], s.body[2])
    }

    fn twist_body(&self, s: &SlipState<N>) -> Vector3<f64> {
        Vector3::new(s.body[3], s.body[4], s.body[5])
    }

    fn wheel_report(&self, t_s: f64, state: &SlipState<N>, u: &SVector<f64, N>) -> Option<WheelReport<N>> {
        Some(self.evaluate(t_s, state, u).wheels)
    }

    /// The wheel spins' own slip stiffness ([`Evaluation::wheel_stiffness`]) and, with
    /// inductance, the currents' `−R_a / L_a`; the body is not stiff.
    fn derivatives_and_stiffness(&self, t_s: f64, x: &SlipState<N>, u: &SVector<f64, N>) -> (SlipState<N>, Option<SlipState<N>>) {
        let ev = self.evaluate(t_s, x, u);
        let el = if self.slip.armature_inductance_h > 0.0 { -self.p.armature_resistance / self.slip.armature_inductance_h } else { 0.0 };
        let stiff = SlipState { body: SVector::zeros(), wheel_speed: SVector::from(ev.wheel_stiffness), current: SVector::repeat(el) };
        (ev.derivative, Some(stiff))
    }

    /// The wheels' slip couples each wheel's spin to the body's twist: with `g_i = μ N σ' / v_s`
    /// the traction's slope in the slip (recovered from the wheel's diagonal stiffness),
    /// `∂ω̇_i/∂V = R g_i J_i / J_w`, `∂V̇/∂ω_i = M⁻¹ J_iᵀ R g_i`, `∂V̇/∂V = −M⁻¹ (Σ g_i J_iᵀ J_i + c_r H_Fᵀ H_F)`
    /// (the velocity products, the edges' added mass and the friction ellipse left out). The
    /// solve eliminates the wheels (diagonal) into a 3×3 system for the twist. With the
    /// armature's inductance the currents keep their diagonal.
    fn w_solve(
        &self,
        _t_s: f64,
        x: &SlipState<N>,
        u: &SVector<f64, N>,
        stiffness: &SlipState<N>,
        gamma_h: f64,
        v: &SlipState<N>,
    ) -> SlipState<N> {
        let p = &self.p;
        let (r, n) = (p.wheel_radius, p.gear_ratio);
        let jw = self.wheel_inertia;
        let j = self.layout.j();
        let hf = self.layout.h_f();
        let m_inv = Vector3::new(1.0 / p.mass, 1.0 / p.mass, 1.0 / p.inertia_z);
        let mut out = *v;
        // currents (with inductance): their own diagonal
        for i in 0..N {
            out.current[i] = v.current[i] / (1.0 - gamma_h * stiffness.current[i]);
        }
        let mut a_vv = Matrix3::<f64>::zeros();
        let mut rhs = Vector3::new(v.body[3], v.body[4], v.body[5]);
        let mut wheel_den = [1.0; N];
        let mut a_wv = [Vector3::zeros(); N];
        for i in 0..N {
            let base = self.shaft_damping(u[i], x.wheel_speed[i]);
            let g = ((-stiffness.wheel_speed[i] * jw - base) / (r * r)).max(0.0);
            let ji = Vector3::new(j[(i, 0)], j[(i, 1)], j[(i, 2)]);
            let hfi = Vector3::new(hf[(i, 0)], hf[(i, 1)], hf[(i, 2)]);
            let den = 1.0 - gamma_h * stiffness.wheel_speed[i];
            wheel_den[i] = den;
            a_wv[i] = ji * (r * g / jw);
            // the twist's own: the slip's and the rollers' damping
            let roller = (n / r) * p.roller_friction;
            a_vv -= (ji * ji.transpose()) * g + (hfi * hfi.transpose()) * roller;
            // eliminating wheel i: A_Vw,i A_wV,i / den and A_Vw,i v_w,i / den
            let a_vw = ji * (r * g);
            a_vv += a_vw * a_wv[i].transpose() * (gamma_h / den);
            rhs += a_vw.component_mul(&m_inv) * (gamma_h * v.wheel_speed[i] / den);
        }
        let a_vv = Matrix3::from_fn(|row, col| m_inv[row] * a_vv[(row, col)]);
        let w = Matrix3::identity() - a_vv * gamma_h;
        let zv = super::solve3(&w, &rhs).unwrap_or(rhs);
        out.body[3] = zv.x;
        out.body[4] = zv.y;
        out.body[5] = zv.z;
        for i in 0..N {
            out.wheel_speed[i] = (v.wheel_speed[i] + gamma_h * a_wv[i].dot(&zv)) / wheel_den[i];
        }
        out
    }
}
