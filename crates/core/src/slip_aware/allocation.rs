//! The traction-aware allocation: body force to wheel voltages, the redundant direction chosen
//! for the least traction use inside the voltage limit, the acceleration scaled when no choice
//! keeps every wheel within its grip.

use nalgebra::{SVector, Vector2, Vector3};

use super::SlipAware;
use crate::contact::FrictionEllipse;
use crate::real::Real;

/// The largest value of `max_i |a_i + b_i λ| / w_i` and its minimiser over `[lo, hi]`: the
/// exact minimum of a convex piecewise-linear function, found among the interval's ends and
/// the crossings of a rising with a falling piece.
pub(super) fn minimax<T: Real, const N: usize>(a: &[T; N], b: &[T; N], w: &[T; N], lo: T, hi: T) -> (T, T) {
    let eval = |l: T| {
        let mut m = T::zero();
        for i in 0..N {
            let v = ((a[i] + b[i] * l) / w[i]).abs();
            if v > m {
                m = v;
            }
        }
        m
    };
    let mut best = (eval(lo), lo);
    let consider = |l: T, best: &mut (T, T)| {
        if l > lo && l < hi {
            let v = eval(l);
            if v < best.0 {
                *best = (v, l);
            }
        }
    };
    consider(hi, &mut best);
    let v_hi = eval(hi);
    if v_hi < best.0 {
        best = (v_hi, hi);
    }
    // pieces: s (a_i + b_i λ) / w_i for s = ±1
    for i in 0..N {
        for j in 0..N {
            for (si, sj) in [(T::one(), T::one()), (T::one(), -T::one())] {
                let (ai, bi) = (si * a[i] / w[i], si * b[i] / w[i]);
                let (aj, bj) = (sj * a[j] / w[j], sj * b[j] / w[j]);
                let db = bi - bj;
                if (i < j || si != sj) && db != T::zero() && (bi > T::zero()) != (bj > T::zero()) {
                    consider((aj - ai) / db, &mut best);
                }
            }
        }
    }
    best
}

impl<T: Real, const N: usize> SlipAware<T, N> {
    /// Voltages for the generalised force `k · inertial + rest` (`inertial` the translation's
    /// share, `acc` its acceleration; the turn's, `acc_turn`, is in `rest`), with the largest `k ∈ [0, 1]`
    /// whose best null-space choice keeps every wheel within its predicted grip. The null-space
    /// choice minimises the largest traction use inside the voltage limit, or, when no choice
    /// is inside it, the largest voltage. Returns the voltages and `k`.
    pub(super) fn allocate(
        &mut self,
        inertial: &Vector3<T>,
        rest: &Vector3<T>,
        acc: &Vector3<T>,
        acc_turn: &Vector3<T>,
        a_cog: &Vector2<T>,
        v: &Vector3<T>,
    ) -> (SVector<T, N>, T) {
        let zero = T::zero();
        let one = T::one();
        let Some(tr) = self.traction else {
            return (self.model.allocate(&(inertial + rest)), one);
        };
        let roller = self.h_f * v;
        let mu = self.state.mu;
        let floor = T::lit(1e-3) * self.model.mass() * tr.contact.gravity_m_s2;
        // each wheel's load (with the transfer of the acceleration scaled by k) and the grip
        // its hub direction has left beside the rollers' share of the friction ellipse
        // (loads, the grip each wheel has left, that grip weighted by the wheel's share)
        let grip = |k: T| -> ([T; N], [T; N], [T; N]) {
            let loads = self.split.loads(self.model.mass(), tr.contact.gravity_m_s2, tr.contact.cog_height_m, &(a_cog * k));
            let left: [T; N] = core::array::from_fn(|i| {
                FrictionEllipse::new(mu * loads[i], tr.contact.roller_grip_ratio).hub_room(self.drive.roller_force(roller[i])).max(floor)
            });
            let shared = core::array::from_fn(|i| (self.state.share[i] * left[i]).max(floor));
            (loads, left, shared)
        };
        let u_of = |k: T| self.model.allocate(&(inertial * k + rest));
        // the hub forces the floor must give: the body's own inertia and velocity products
        // less the rollers' drag, split least-squares (a friction mismatch in the motors does
        // not change them; the observer's estimate, of unknown origin, is left out)
        let coriolis = self.model.coriolis(v);
        let roller_body = self.h_f.transpose() * SVector::<T, N>::from_fn(|i, _| self.drive.roller_force(roller[i]));
        let turn = self.body_inertia.component_mul(acc_turn);
        let floor_force = |k: T| self.hub_split * (self.body_inertia.component_mul(acc) * k + turn + coriolis - roller_body);
        // the best null-space voltages for scale k: (voltages, largest traction use, within the limit)
        let solve = |k: T| -> (SVector<T, N>, T, [T; N]) {
            // the null space spreads the force by the shared grip (a slipping wheel gets less);
            // whether the acceleration must be scaled is judged on the floor's grip alone
            let (loads, left, budget) = grip(k);
            let mut u = u_of(k);
            let umax = self.limit.max_abs_v();
            let mut f = floor_force(k);
            for q in self.null.iter().take(self.null_count) {
                let f0: [T; N] = core::array::from_fn(|i| f[i]);
                let b: [T; N] = core::array::from_fn(|i| self.drive.force_per_volt * q[i]);
                let (mut lo, mut hi) = (-T::lit(1e9), T::lit(1e9));
                for i in 0..N {
                    if q[i].abs() > T::lit(1e-12) {
                        let (l1, l2) = ((-umax - u[i]) / q[i], (umax - u[i]) / q[i]);
                        let (l1, l2) = if l1 < l2 { (l1, l2) } else { (l2, l1) };
                        lo = lo.max(l1);
                        hi = hi.min(l2);
                    }
                }
                let lam = if lo <= hi {
                    minimax(&f0, &b, &budget, lo, hi).1
                } else {
                    // no choice within the limit: the smallest peak voltage (scaled afterwards)
                    let uu: [T; N] = core::array::from_fn(|i| u[i]);
                    let qq: [T; N] = core::array::from_fn(|i| q[i]);
                    minimax(&uu, &qq, &[one; N], -T::lit(1e9), T::lit(1e9)).1
                };
                u += q * lam;
                f += q * (self.drive.force_per_volt * lam);
            }
            let mut use_ = zero;
            for i in 0..N {
                use_ = use_.max((f[i] / left[i]).abs());
            }
            (u, use_, loads)
        };
        let (u, k, use_, loads) = 'found: {
            let (u1, use1, l1) = solve(one);
            if use1 <= one {
                break 'found (u1, one, use1, l1);
            }
            // scale the acceleration demand down (direction kept) until the predicted grip
            // suffices; if even no acceleration is within it, the prediction is off (an
            // obstacle, a wrong μ) and the command stands
            let (u0, use0, l0) = solve(zero);
            if use0 > one {
                break 'found (u1, one, use1, l1);
            }
            // the largest use grows with k, nearly linearly (the floor's forces are affine in
            // k): false position on [feasible, infeasible], two steps, the feasible end kept
            let (mut lo, mut hi) = ((zero, use0), (one, use1));
            let mut best = (u0, use0, l0);
            for _ in 0..2 {
                let k = lo.0 + (hi.0 - lo.0) * (one - lo.1) / (hi.1 - lo.1).max(T::lit(1e-12));
                let (u, use_, l) = solve(k);
                if use_ <= one {
                    lo = (k, use_);
                    best = (u, use_, l);
                } else {
                    hi = (k, use_);
                }
            }
            let lo = lo.0;
            (best.0, lo, best.1, best.2)
        };
        self.state.loads = loads;
        self.state.traction_use = use_;
        (u, k)
    }
}
