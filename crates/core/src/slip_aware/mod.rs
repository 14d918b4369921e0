//! The slip-aware controller: the CTLC's model-based feedforward, made robust to the friction
//! the robot's owner knows least, and aware of each wheel's grip.
//!
//! Four parts, each answering one way the paper's CTLC fails (MODEL.md §8):
//!
//! 1. **Damping as feedforward, never as feedback.** The model's damping is evaluated at the
//!    *reference* twist `V_ref = T(θ)⁻¹ Ẋ_d`, not the measured one, so a model with more friction
//!    than the robot no longer feeds the measured speed back positively.
//! 2. **A disturbance observer** (a generalised-momentum observer, bandwidth β) estimates the
//!    lumped force the model misses, `w = G V̇ + m ω (−V_y, V_x, 0)ᵀ + E_ff V_ref − H' U`
//!    (friction mismatch, a push, a slope, an obstacle's impulse) from the *applied* voltages —
//!    so it stays right while the voltage limit acts (its anti-windup) — and cancels it.
//!    Per axis, with plant damping `e_p ≥ 0` and inertia `g`, the error dynamics are
//!    `(λ² + K_v λ + K_p)(λ + β) + (e_p / g) λ² = 0`, Hurwitz for every `e_p ≥ 0` whatever the
//!    model's damping: the model's friction only forces the error, `(e_m − e_p) a_d`, and the
//!    observer removes that at rate β. The test `slip_aware` in the simulator checks the
//!    sampled loop's eigenvalues for plant friction from 0 to 3× the model's.
//! 3. **Traction-aware allocation.** The wheels' normal loads are predicted from the commanded
//!    acceleration (load transfer through the centre of gravity's height, [`LoadSplit`]), each
//!    wheel's floor force follows from the [`Drive`] law, and the redundant voltage direction
//!    (the null space of H', one direction for four wheels) is chosen to minimise the largest
//!    traction use `|f_i| / (μ N_i)` inside the voltage limit: the exact minimum of a 1-D
//!    piecewise-linear convex function. When no choice keeps every wheel within its grip, the
//!    commanded acceleration is scaled down as a whole; when no choice keeps the voltages
//!    within the limit, the one with the smallest peak is scaled down as a whole (never
//!    clipped wheel by wheel, which turns the body force): the direction of motion is kept.
//! 4. **Slip detection and adaptation.** Each wheel's rim speed is compared with the hub
//!    speed of the estimated twist. A wheel slipping more than the best-gripping one (by more
//!    than a threshold) gets a smaller share of the traction budget at once, recovering over
//!    0.1 s. Once the wheels have spun together for 50 ms (median slip past 2 v_s, where the
//!    traction law is saturated), traction control caps a spinning wheel's voltage at what
//!    gives the floor's whole grip at that slip: more would only spin it. The plant's damping
//!    per body axis is estimated by recursive least squares on the observer's output and fed
//!    forward (at the reference twist). Optionally (`estimate_mu`, off by default) the floor's
//!    μ is estimated from each slipping wheel's hub force (the drive law) with the traction law
//!    and the friction ellipse inverted; it then sets the grip the allocation plans with.
//!
//! No heap, `no_std`, generic over the float and the wheel count. The gains and the traction
//! model are in `params.rs`, the traction-aware allocation in `allocation.rs`.

use nalgebra::{SMatrix, SVector, Vector2, Vector3};

use crate::allocation::VoltageLimit;
use crate::contact::LoadSplit;
use crate::ctlc::{Command, tracking_error};
use crate::drive::Drive;
use crate::error::ParamError;
use crate::frames::rotate;
use crate::geometry::WheelLayout;
use crate::model::{DynamicModel, ModelError, ModelVariant};
use crate::params::RobotParams;
use crate::real::Real;
use crate::state::Estimate;
use crate::trajectory::Reference;

mod allocation;
mod estimates;
mod params;
#[cfg(test)]
mod tests;

pub use params::{SlipAwareGains, TractionModel};

/// The controller's internal state: everything an update changes. `Copy`, so a caller can
/// save and restore it (the stability test linearises the loop through it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SlipAwareState<T: Real, const N: usize> {
    /// Whether the first update has happened.
    pub started: bool,
    /// The observer's integral of the known forces (generalised momentum), N·s.
    pub momentum: Vector3<T>,
    /// The disturbance estimate ŵ, body frame, N, N, N·m.
    pub disturbance: Vector3<T>,
    /// The known forces of the last update, held over the period since: `H' U − m ω (…) − E_ff V_ref`.
    pub known_force: Vector3<T>,
    /// `∫ e dt`, world frame, m·s, m·s, rad·s.
    pub integral: Vector3<T>,
    /// Estimated damping beyond the model's, per body axis (diagonal), N·s/m, N·s/m, N·m·s.
    pub damping_delta: Vector3<T>,
    /// Its RLS variance per axis.
    pub damping_p: Vector3<T>,
    /// The floor's μ estimate.
    pub mu: T,
    /// Each wheel's share of its traction budget, (0, 1].
    pub share: [T; N],
    /// Whether the last command was limited (the integral is then frozen).
    pub saturated: bool,
    /// The voltages applied since the last update, V.
    pub u: SVector<T, N>,
    /// The wheels' rim speeds at the last update, m/s (`None` before the first).
    pub rim_speed: Option<SVector<T, N>>,
    /// The body twist at the last update, and the centre of gravity's acceleration measured
    /// from it, low-passed over 20 ms (the loads follow it), body frame, m/s².
    pub twist_prev: Option<Vector3<T>>,
    /// See [`SlipAwareState::twist_prev`].
    pub accel_measured: Vector2<T>,
    /// The wheels' predicted normal loads at the last update, N.
    pub loads: [T; N],
    /// The largest traction use the last allocation planned, [0, +∞).
    pub traction_use: T,
    /// The acceleration scale the last update needed to stay within grip and voltage, [0, 1].
    pub accel_scale: T,
    /// Whether the wheels slipped together at the last update (the median slip past the
    /// threshold); the damping estimate and the integral hold still meanwhile.
    pub floor_slipping: bool,
    /// How long the wheels have spun together (median slip past 2 v_s), s; past 50 ms (longer
    /// than an obstacle's edge takes) traction control caps the spinning wheels' voltages.
    pub spinning_for_s: T,
}

/// The slip-aware controller (module docs).
#[derive(Debug, Clone, PartialEq)]
pub struct SlipAware<T: Real, const N: usize> {
    model: DynamicModel<T, N>,
    drive: Drive<T>,
    j: SMatrix<T, N, 3>,
    h_f: SMatrix<T, N, 3>,
    /// `J (Jᵀ J)⁻¹`: a body force to the least hub forces that give it.
    hub_split: SMatrix<T, N, 3>,
    /// `(m, m, I_z)`: the body's own inertia, without the rotors.
    body_inertia: Vector3<T>,
    wheel_radius: T,
    split: LoadSplit<T, N>,
    gains: SlipAwareGains<T>,
    limit: VoltageLimit<T>,
    traction: Option<TractionModel<T>>,
    null: [SVector<T, N>; N],
    null_count: usize,
    state: SlipAwareState<T, N>,
}

/// Why a slip-aware controller could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SlipAwareError {
    /// A gain or traction parameter outside its range.
    #[error(transparent)]
    Param(#[from] ParamError),
    /// The model could not be built.
    #[error(transparent)]
    Model(#[from] ModelError),
    /// The wheel contacts lie on a line.
    #[error("the wheel contact points lie on a line: the loads are undetermined")]
    CannotStand,
}

/// The median of `|x_i|`.
fn median_abs<T: Real, const N: usize>(x: &SVector<T, N>) -> T {
    let mut m: [T; N] = core::array::from_fn(|i| x[i].abs());
    m.sort_unstable_by(|a, b| a.partial_cmp(b).unwrap_or(core::cmp::Ordering::Equal));
    if N % 2 == 1 { m[N / 2] } else { (m[N / 2 - 1] + m[N / 2]) * T::lit(0.5) }
}

impl<T: Real, const N: usize> SlipAware<T, N> {
    /// A controller on the model `variant` of a robot with `params` and `layout`, with
    /// `gains`, the voltage `limit`, and (for traction-aware allocation and slip handling)
    /// what it believes of the floor.
    pub fn new(
        params: &RobotParams<T>,
        layout: &WheelLayout<T, N>,
        variant: ModelVariant,
        gains: SlipAwareGains<T>,
        limit: VoltageLimit<T>,
        traction: Option<TractionModel<T>>,
    ) -> Result<Self, SlipAwareError> {
        gains.validate()?;
        if let Some(t) = &traction {
            t.validate()?;
        }
        let model = DynamicModel::new(params, layout, variant)?;
        let split = LoadSplit::new(layout).ok_or(SlipAwareError::CannotStand)?;
        // an orthonormal basis of the null space of H' (Gram–Schmidt on I − P H')
        let proj = SMatrix::<T, N, N>::identity() - model.allocation_matrix() * model.h_prime();
        let mut null = [SVector::<T, N>::zeros(); N];
        let mut null_count = 0;
        for c in 0..N {
            let mut v: SVector<T, N> = proj.column(c).into_owned();
            for q in null.iter().take(null_count) {
                v -= q * q.dot(&v);
            }
            let norm = v.norm_squared().root();
            if norm > T::lit(1e-6) && null_count < N.saturating_sub(3) {
                null[null_count] = v / norm;
                null_count += 1;
            }
        }
        let j = *layout.j();
        let hub_split = j * (j.transpose() * j).try_inverse().ok_or(SlipAwareError::CannotStand)?;
        let mu = traction.map_or(T::one(), |t| t.contact.floor_mu);
        let state = SlipAwareState {
            started: false,
            momentum: Vector3::zeros(),
            disturbance: Vector3::zeros(),
            known_force: Vector3::zeros(),
            integral: Vector3::zeros(),
            damping_delta: Vector3::zeros(),
            damping_p: Vector3::repeat(T::lit(1e4)),
            mu,
            share: [T::one(); N],
            saturated: false,
            u: SVector::zeros(),
            rim_speed: None,
            twist_prev: None,
            accel_measured: Vector2::zeros(),
            loads: [T::zero(); N],
            traction_use: T::zero(),
            accel_scale: T::one(),
            floor_slipping: false,
            spinning_for_s: T::zero(),
        };
        Ok(Self {
            model,
            drive: Drive::new(params),
            j,
            h_f: *layout.h_f(),
            hub_split,
            body_inertia: Vector3::new(params.mass, params.mass, params.inertia_z),
            wheel_radius: params.wheel_radius,
            split,
            gains,
            limit,
            traction,
            null,
            null_count,
            state,
        })
    }

    /// The controller's model.
    pub fn model(&self) -> &DynamicModel<T, N> {
        &self.model
    }

    /// The gains.
    pub fn gains(&self) -> &SlipAwareGains<T> {
        &self.gains
    }

    /// The voltage limit.
    pub fn limit(&self) -> &VoltageLimit<T> {
        &self.limit
    }

    /// The internal state (observer, integral, estimates).
    pub fn state(&self) -> &SlipAwareState<T, N> {
        &self.state
    }

    /// Replaces the internal state (with one saved by [`SlipAware::state`]).
    pub fn restore(&mut self, state: SlipAwareState<T, N>) {
        self.state = state;
    }

    /// Forgets everything learned: the observer restarts at the next update.
    pub fn reset(&mut self) {
        let mu = self.traction.map_or(T::one(), |t| t.contact.floor_mu);
        self.state.started = false;
        self.state.disturbance = Vector3::zeros();
        self.state.integral = Vector3::zeros();
        self.state.damping_delta = Vector3::zeros();
        self.state.damping_p = Vector3::repeat(T::lit(1e4));
        self.state.mu = mu;
        self.state.share = [T::one(); N];
        self.state.saturated = false;
        self.state.twist_prev = None;
        self.state.rim_speed = None;
    }

    /// The damping the controller currently believes in, per body axis (the model's diagonal
    /// plus the online estimate), N·s/m, N·s/m, N·m·s.
    pub fn damping_estimate(&self) -> Vector3<T> {
        let e = self.model.e();
        Vector3::new(e[(0, 0)], e[(1, 1)], e[(2, 2)]) + self.state.damping_delta
    }

    /// The floor's μ the controller currently believes in.
    pub fn mu_estimate(&self) -> T {
        self.state.mu
    }

    /// The feedforward damping force at body twist `v_ref`: `E V_ref` plus the online estimate.
    #[inline]
    fn damping_force(&self, v_ref: &Vector3<T>) -> Vector3<T> {
        self.model.e() * v_ref + self.state.damping_delta.component_mul(v_ref)
    }

    /// The voltages needed to follow `reference` exactly with no disturbance, before the
    /// limit (what the supply check compares with the supply).
    pub fn required_voltages(&self, reference: &Reference<T>) -> SVector<T, N> {
        let (s, c) = reference.pose_world.z.sincos();
        let v = rotate(c, -s, &reference.velocity_world);
        let mut acc = rotate(c, -s, &reference.accel_world);
        acc.x += v.z * v.y;
        acc.y -= v.z * v.x;
        self.model.allocate(&(self.model.g() * acc + self.model.coriolis(&v) + self.damping_force(&v)))
    }

    /// One update, `dt_s` after the previous one (0 for the first), for `estimate` to follow
    /// `reference`; `wheel_speeds_rad_s` are the measured wheel spins, if there are any (slip
    /// detection and the μ estimate need them).
    pub fn update(
        &mut self,
        dt_s: T,
        estimate: &Estimate<T>,
        reference: &Reference<T>,
        wheel_speeds_rad_s: Option<&SVector<T, N>>,
    ) -> Command<T, N> {
        let zero = T::zero();
        let one = T::one();
        let (s, c) = estimate.pose_world.z.sincos();
        let (e, edot) = tracking_error(c, s, estimate, reference);
        let v = estimate.twist_body;
        let g = *self.model.g();
        let beta = self.gains.observer_bandwidth_rad_s;
        let dt = if dt_s.is_finite() && dt_s > zero { dt_s } else { zero };

        // 0. do the wheels slip together? 1. the disturbance observer
        let (slip, slipping_now) = self.detect_slip(wheel_speeds_rad_s, v, dt);
        self.observe(g * v, dt, beta);
        // 4. what the controller learns of the plant and the floor (estimates.rs)
        let v_ref = rotate(c, -s, &reference.velocity_world);
        if dt > zero && self.gains.damping_memory_s > zero && beta > zero && !slipping_now {
            self.learn_damping(v, v_ref, dt);
        }
        if let (Some(slip), Some(tr)) = (slip, self.traction) {
            self.learn_shares(&tr, &slip, v, dt);
            if tr.estimate_mu && dt > zero {
                self.estimate_mu(&tr, &slip, v, dt);
            }
        }

        // 2. the law: PD(+I) on the world-frame error, damping at the reference twist, −ŵ
        if dt > zero && !self.state.saturated && !slipping_now {
            self.state.integral += e * dt;
            let cap = T::lit(0.05);
            self.state.integral.apply(|x| *x = x.clamp(-cap, cap));
        }
        let (acc_ff, acc, a_cog) = self.accelerations(&e, &edot, &v, (c, s), reference);
        let rest = self.model.coriolis(&v) + self.damping_force(&v_ref) - self.state.disturbance;
        // the grip scales the translation only: the heading's correction is kept (the
        // direction of motion too), a robot that cannot keep up still faces the right way
        let acc_turn = Vector3::new(zero, zero, acc.z);
        let acc_move = Vector3::new(acc.x, acc.y, zero);
        let inertial = g * acc_move;
        let rest = rest + g * acc_turn;
        let u_ff = self.model.allocate(&(g * acc_ff + self.model.coriolis(&v) + self.damping_force(&v_ref)));

        // 3. allocation inside grip and voltage, then traction control
        let (u_alloc, scale) = self.allocate(&inertial, &rest, &acc_move, &acc_turn, &a_cog, &v);
        let u_unlimited = u_alloc;
        let mut u = u_unlimited;
        if let Some(slip) = slip {
            self.traction_control(&mut u, &slip, v);
        }
        // past the limit the whole vector is scaled, whatever the limit's policy: clipping
        // single wheels turns the body force (a yaw correction can even change sign)
        let saturated = self.limit.scale(&mut u);
        let known = self.model.h_prime() * u - self.model.coriolis(&v) - self.damping_force(&v_ref);
        let st = &mut self.state;
        st.saturated = saturated || scale < one;
        st.accel_scale = scale;
        st.u = u;
        st.known_force = known;
        Command {
            u,
            u_unlimited,
            u_feedforward: u_ff,
            u_feedback: u_unlimited - u_ff,
            saturated: st.saturated,
            error_world: e,
            error_rate_world: edot,
        }
    }

    /// Step 0: each wheel's slip (rim − hub speed of the estimated twist), when the wheels are
    /// measured and the floor modelled, and whether the wheels slip together (the median
    /// |slip| past the threshold); counts how long they have spun together (past 2 v_s, where
    /// the traction law is saturated).
    #[inline]
    fn detect_slip(&mut self, wheel_speeds_rad_s: Option<&SVector<T, N>>, v: Vector3<T>, dt: T) -> (Option<SVector<T, N>>, bool) {
        let zero = T::zero();
        let slip = match (wheel_speeds_rad_s, self.traction) {
            (Some(w), Some(_)) => Some(w * self.wheel_radius - self.j * v),
            _ => None,
        };
        let median_slip = slip.as_ref().map_or(zero, median_abs);
        let slipping_now = self.traction.is_some_and(|tr| median_slip > tr.slip_threshold_m_s);
        self.state.floor_slipping = slipping_now;
        // spinning together: the median slip past 2 v_s, where the traction law is saturated
        let spinning = self.traction.is_some_and(|tr| median_slip > T::lit(2.0) * tr.contact.slip_speed_m_s);
        self.state.spinning_for_s = if spinning { self.state.spinning_for_s + dt } else { zero };

        (slip, slipping_now)
    }

    /// Step 1: the disturbance observer, `ŵ = β (G V − ∫ (known + ŵ) dt)` with `gv = G V`.
    #[inline]
    fn observe(&mut self, gv: Vector3<T>, dt: T, beta: T) {
        let zero = T::zero();
        if !self.state.started {
            self.state.momentum = gv;
            self.state.disturbance = Vector3::zeros();
            self.state.started = true;
        } else if dt > zero {
            let st = &mut self.state;
            st.momentum += (st.known_force + st.disturbance) * dt;
            st.disturbance = (gv - st.momentum) * beta;
            if !st.disturbance.iter().all(|x| x.is_finite()) {
                st.momentum = gv;
                st.disturbance = Vector3::zeros();
            }
        }
    }

    /// Step 2's accelerations: the reference's (feedforward, body frame), the commanded one
    /// (with the PD(+I) feedback) and its centre-of-gravity part, capped by the grip μ g and
    /// by the acceleration at which a wheel would unload.
    #[inline]
    fn accelerations(
        &self,
        e: &Vector3<T>,
        edot: &Vector3<T>,
        v: &Vector3<T>,
        (c, s): (T, T),
        reference: &Reference<T>,
    ) -> (Vector3<T>, Vector3<T>, Vector2<T>) {
        let zero = T::zero();
        let fb_world =
            -(self.gains.kv.component_mul(edot) + self.gains.kp.component_mul(e) + self.gains.ki.component_mul(&self.state.integral));
        // V̇_R = T⁻¹ Ẍ + ω (V_y, −V_x, 0)ᵀ (E5)
        let e5 = Vector3::new(v.z * v.y, -v.z * v.x, zero);
        let acc_ff = rotate(c, -s, &reference.accel_world) + e5;
        let mut acc = acc_ff + rotate(c, -s, &fb_world);
        let mut a_cog = Vector2::new(acc.x - e5.x, acc.y - e5.y);
        // no floor gives more than μ g, and past the acceleration at which a wheel unloads the
        // robot tips: a robot far behind its reference (it cannot follow it) is asked for at
        // most the smaller (with 10 % to spare for tipping), in the direction the law wants
        if let Some(tr) = self.traction {
            let n = a_cog.norm_squared().root();
            let tip = if n > zero { self.split.lift_off_accel(tr.contact.gravity_m_s2, tr.contact.cog_height_m, &(a_cog / n)) } else { n };
            let cap = (self.state.mu * tr.contact.gravity_m_s2).min(T::lit(0.9) * tip);
            if n > cap {
                a_cog *= cap / n;
                acc.x = a_cog.x + e5.x;
                acc.y = a_cog.y + e5.y;
            }
        }
        (acc_ff, acc, a_cog)
    }

    /// Step 3's traction control, wheel by wheel: past the voltage at which a wheel, slipping
    /// by 2 v_s (96 % of the traction law's limit), gives the floor's whole grip μ N, more
    /// voltage only spins it faster; so no wheel gets more (the floor's force, and with it the
    /// body's, is the same either way). Only once the wheels have spun together for 50 ms,
    /// and only for a wheel measured spinning past that slip: an edge that blocks a wheel for
    /// a moment, or more friction in the motor than the model has, need more voltage for the
    /// same force.
    #[inline]
    fn traction_control(&self, u: &mut SVector<T, N>, slip: &SVector<T, N>, v: Vector3<T>) {
        let zero = T::zero();
        if let (Some(tr), true) = (self.traction, self.state.spinning_for_s > T::lit(0.05)) {
            let hub = self.j * v;
            let s_max = T::lit(2.0) * tr.contact.slip_speed_m_s;
            let c = self.drive.force_per_volt;
            let damp = self.drive.hub_total_damping();
            let least = T::lit(0.1) * self.model.mass() * tr.contact.gravity_m_s2 / T::lit(N as f64);
            for i in 0..N {
                if slip[i].abs() <= s_max {
                    continue;
                }
                let grip = self.state.mu * self.state.loads[i].max(least);
                if slip[i] > zero {
                    u[i] = u[i].min((grip + damp * (hub[i] + s_max)) / c);
                } else {
                    u[i] = u[i].max((-grip + damp * (hub[i] - s_max)) / c);
                }
            }
        }
    }
}
