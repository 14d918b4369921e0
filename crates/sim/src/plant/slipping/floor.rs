//! The floor under the slipping plant's wheels: each wheel's load, ride height and grip, and
//! the edges' normal forces on the body solved with its acceleration.

use nalgebra::{Matrix2, Matrix3, SVector, Vector2, Vector3};

use omnitrack_core::frames::{point_velocity, rotate_planar};

use super::SlipPlant;
use crate::plant::terrain::RideHeight;

impl<const N: usize> SlipPlant<N> {
    /// The floor under each wheel: its normal load (the lagged load transfer, and on an edge
    /// the corner's vertical acceleration along the ride height), the static load an edge's
    /// force starts from, the ride height and the floor's μ there.
    #[inline]
    pub(super) fn floor_under(&self, b: &SVector<f64, 8>, v: &Vector3<f64>, a_lt: &Vector2<f64>, (s_th, c_th): (f64, f64)) -> Floor<N> {
        let sp = &self.slip;
        let r = self.p.wheel_radius;
        let rot = |q: Vector2<f64>| rotate_planar(c_th, s_th, &q);
        let mut loads = self.static_loads(a_lt);
        let mut edge_static = loads;
        let features = self.terrain.has_floor_features();
        let mut ride = [RideHeight::FLAT; N];
        let mut mu = [sp.contact.floor_mu; N];
        if features {
            for i in 0..N {
                let ri = self.layout.positions()[i];
                let pw = Vector2::new(b[0], b[1]) + rot(ri);
                mu[i] = self.terrain.mu_at(&pw, sp.contact.floor_mu);
                if !self.terrain.obstacles.is_empty() {
                    ride[i] = self.terrain.ride_height(&pw, r, sp.edge_smoothing_m);
                    if ride[i].grad != Vector2::zeros() || ride[i].hess != Matrix2::zeros() {
                        // the corner's vertical acceleration along the ride height, for the
                        // traction limit (with the lagged acceleration, as the load transfer)
                        let vp = rot(point_velocity(v, &ri));
                        let ap = rot(a_lt - ri * (v.z * v.z));
                        let zdd = vp.dot(&(ride[i].hess * vp)) + ride[i].grad.dot(&ap);
                        edge_static[i] = self.static_loads(&Vector2::zeros())[i];
                        loads[i] = (loads[i] + self.corner_mass * zdd).max(0.0);
                    }
                }
            }
        }
        Floor { loads, edge_static, ride, mu }
    }

    /// The body's acceleration `q = (a_x, a_y, α)` under `force` (N, N, N·m, body frame)
    /// and the power the edges take. Terrain: the normal force's horizontal part, −N ∇z, at each climbing wheel. Its
    /// N = N_static + m_c z̈ holds the corner's vertical acceleration z̈ = k + Gᵀ q, which
    /// depends on the body's acceleration q = (a_x, a_y, α) itself: solved together,
    /// (M + Σ m_c G Gᵀ) q = F − Σ (N_static + m_c k) G, an added mass that is symmetric and
    /// positive, so climbing an edge stores and returns energy and never makes any. (With
    /// the lagged acceleration in its place the edge force fed back 20 ms late, and past
    /// m_c |∇z|² ≈ m, a 50 mm edge, it drove the robot to hundreds of m/s.)
    #[inline]
    pub(super) fn body_acceleration(
        &self,
        force: &Vector3<f64>,
        floor: &Floor<N>,
        v: &Vector3<f64>,
        (s_th, c_th): (f64, f64),
    ) -> (Vector3<f64>, f64) {
        let p = &self.p;
        let (ride, edge_static) = (&floor.ride, &floor.edge_static);
        let force = *force;
        let v = *v;
        let rot = |q: Vector2<f64>| rotate_planar(c_th, s_th, &q);
        let unrot = |q: Vector2<f64>| rotate_planar(c_th, -s_th, &q);
        let mut terrain_power = 0.0;
        let mut added = Matrix3::<f64>::zeros();
        let mut edge_force = Vector3::zeros();
        let mut active = [false; N];
        let mut edge_terms = [(Vector3::zeros(), 0.0); N];
        if !self.terrain.obstacles.is_empty() {
            for i in 0..N {
                if ride[i].grad != Vector2::zeros() {
                    let ri = self.layout.positions()[i];
                    let gb = unrot(ride[i].grad);
                    let g = Vector3::new(gb.x, gb.y, ri.x * gb.y - ri.y * gb.x);
                    let vp = rot(point_velocity(&v, &ri));
                    let k = vp.dot(&(ride[i].hess * vp)) - v.z * v.z * gb.dot(&ri);
                    edge_terms[i] = (g, edge_static[i] + self.corner_mass * k);
                    active[i] = true;
                }
            }
        }
        let m = p.mass;
        let inertia = Matrix3::from_diagonal(&Vector3::new(m, m, p.inertia_z));
        let mut q = Vector3::new(force.x / m, force.y / m, force.z / p.inertia_z);
        // a wheel whose normal force would pull (N < 0) has lifted off its edge: drop it, solve
        // again (on a flat floor, or off every edge, there is nothing to solve)
        for _ in 0..=N {
            if !active.iter().any(|a| *a) {
                q = Vector3::new(force.x / m, force.y / m, force.z / p.inertia_z);
                break;
            }
            added.fill(0.0);
            edge_force.fill(0.0);
            for i in 0..N {
                if active[i] {
                    let (g, n0) = edge_terms[i];
                    added += self.corner_mass * g * g.transpose();
                    edge_force -= n0 * g;
                }
            }
            q = crate::plant::solve3(&(inertia + added), &(force + edge_force)).unwrap_or(q);
            let mut changed = false;
            for i in 0..N {
                if active[i] {
                    let (g, n0) = edge_terms[i];
                    if n0 + self.corner_mass * g.dot(&q) < 0.0 {
                        active[i] = false;
                        changed = true;
                    }
                }
            }
            if !changed {
                break;
            }
        }
        for i in 0..N {
            if active[i] {
                let (g, n0) = edge_terms[i];
                let fb = -(n0 + self.corner_mass * g.dot(&q)) * g;
                let ri = self.layout.positions()[i];
                let pv = point_velocity(&v, &ri);
                terrain_power += fb.x * pv.x + fb.y * pv.y;
            }
        }
        (q, terrain_power)
    }
}

/// The floor under each wheel at one instant ([`SlipPlant::floor_under`]).
pub(super) struct Floor<const N: usize> {
    /// Normal loads, N.
    pub loads: [f64; N],
    /// The static load an edge's normal force starts from, N.
    pub edge_static: [f64; N],
    pub ride: [RideHeight; N],
    /// The floor's μ under each wheel.
    pub mu: [f64; N],
}
