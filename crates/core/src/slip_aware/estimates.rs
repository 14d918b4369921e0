//! What the slip-aware controller learns while it runs: the plant's damping per axis (RLS with
//! forgetting), each wheel's share of the traction (a wheel slipping more than the others gets
//! less) and the floor's μ (the traction law inverted on the wheels that slip).

use nalgebra::{SVector, Vector2, Vector3};

use super::{SlipAware, TractionModel};
use crate::contact::FrictionEllipse;
use crate::real::Real;

impl<T: Real, const N: usize> SlipAware<T, N> {
    /// Step 4a: the plant's damping per axis, `y = E_ff V_ref − E V − ŵ ≈ δ ∘ V` (RLS,
    /// forgetting over the damping memory).
    #[inline]
    pub(super) fn learn_damping(&mut self, v: Vector3<T>, v_ref: Vector3<T>, dt: T) {
        let one = T::one();
        let lam = one - (dt / self.gains.damping_memory_s).min(T::lit(0.5));
        let y = self.damping_force(&v_ref) - self.model.e() * v - self.state.disturbance;
        let e_diag = self.model.e().diagonal();
        let vmin = [T::lit(0.05), T::lit(0.05), T::lit(0.1)];
        for k in 0..3 {
            let phi = v[k];
            if phi.abs() < vmin[k] {
                continue;
            }
            let p = self.state.damping_p[k];
            let den = lam + phi * p * phi;
            let gain = p * phi / den;
            let d = self.state.damping_delta[k] + gain * (y[k] - phi * self.state.damping_delta[k]);
            self.state.damping_delta[k] = d.clamp(-e_diag[k], T::lit(10.0) * e_diag[k]);
            // (p − gain φ p) / λ = p / (λ + φ p φ), without the cancellation that costs an
            // f32 firmware most of its digits while p is large
            self.state.damping_p[k] = (p / den).min(T::lit(1e4));
        }
    }

    /// Step 4b: each wheel's share of the traction from its slip against the best-gripping
    /// wheel's, and the centre of gravity's measured acceleration (low-passed as the loads
    /// follow it).
    #[inline]
    pub(super) fn learn_shares(&mut self, tr: &TractionModel<T>, slip: &SVector<T, N>, v: Vector3<T>, dt: T) {
        let (zero, one) = (T::zero(), T::one());
        let thr = tr.slip_threshold_m_s;
        // the centre of gravity's acceleration, measured, low-passed as the loads follow it
        if let (Some(vp), true) = (self.state.twist_prev, dt > zero) {
            let a = (v - vp) / dt;
            let a_cog = Vector2::new(a.x - v.z * v.y, a.y + v.z * v.x);
            let k = (dt / T::lit(0.02)).min(one);
            self.state.accel_measured += (a_cog - self.state.accel_measured) * k;
        }
        self.state.twist_prev = Some(v);
        let least = slip.iter().fold(T::max_value().unwrap_or(one), |a, x| a.min(x.abs()));
        for i in 0..N {
            // a wheel slipping more than the best-gripping one (by more than the threshold)
            // gets a smaller share of the traction: (thr / excess)²; a floor that makes
            // every wheel slip alike is the μ estimate's business
            let r = (slip[i].abs() - least) / thr;
            let target = if r <= one { one } else { one / (r * r) };
            let sh = &mut self.state.share[i];
            *sh = if target < *sh { target } else { (*sh + dt / T::lit(0.1)).min(target) };
            *sh = sh.max(T::lit(0.05));
        }
    }

    /// μ, wheel by wheel, from the traction law inverted: a wheel slipping by s past the
    /// threshold pushes the floor with its hub force f (the drive law: the voltage it
    /// had, its rim's speed and acceleration), and the plant's law is f = μ N σ(s/v_s)
    /// scaled back onto the friction ellipse when the rollers' drag B (their model
    /// force) takes part of it; solved for μ. Loads from the measured acceleration.
    /// Without such evidence the estimate relaxes to the prior (60 s).
    #[inline]
    pub(super) fn estimate_mu(&mut self, tr: &TractionModel<T>, slip: &SVector<T, N>, v: Vector3<T>, dt: T) {
        let (zero, one) = (T::zero(), T::one());
        let thr = tr.slip_threshold_m_s;
        let rims = self.j * v + slip;
        let roller = self.h_f * v;
        let loads = self.split.loads(self.model.mass(), tr.contact.gravity_m_s2, tr.contact.cog_height_m, &self.state.accel_measured);
        let least = T::lit(0.2) * self.model.mass() * tr.contact.gravity_m_s2 / T::lit(N as f64);
        let (mut sum, mut count) = (zero, 0usize);
        if let Some(prev) = self.state.rim_speed {
            for i in 0..N {
                let (sigma, _) = tr.contact.slip_law.sigma_and_slope(slip[i].abs() / tr.contact.slip_speed_m_s);
                if slip[i].abs() <= thr || loads[i] < least || sigma < T::lit(0.3) {
                    continue;
                }
                let f = self.drive.hub_force(self.state.u[i], rims[i], (rims[i] - prev[i]) / dt);
                let mu_n = FrictionEllipse::grip_for(f, sigma, self.drive.roller_damping * roller[i], tr.contact.roller_grip_ratio);
                sum += mu_n / loads[i];
                count += 1;
            }
        }
        let mu = self.state.mu;
        self.state.mu = if count > 0 {
            let sample = sum / T::lit(count as f64);
            mu + (dt / T::lit(0.1)).min(one) * (sample - mu)
        } else {
            mu + (dt / T::lit(60.0)).min(one) * (tr.contact.floor_mu - mu)
        }
        .clamp(T::lit(0.02), T::lit(10.0));
        self.state.rim_speed = Some(rims);
    }
}
