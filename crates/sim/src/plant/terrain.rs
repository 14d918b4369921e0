//! What the slipping plant's wheels meet: box obstacles, floor patches of another μ, and
//! pushes on the body.
//!
//! An obstacle is an axis-aligned box on the floor. A wheel of radius R meeting its edge rides
//! over it along the circle its rim makes about the edge: the height of the wheel's lowest
//! point above the floor is the floor "dilated" by a disc of radius R,
//! `z(d) = h − R + √(R² − d²)` at horizontal distance `d` from the box's footprint, for
//! `d < √(2Rh − h²)`. The contact normal is normal to that surface, so the ground's force on
//! the wheel tilts back against the motion while it climbs (and forward while it drops). The
//! first-contact kink is rounded over `edge_smoothing_m` of height, a stand-in for the rollers'
//! compliance.

use nalgebra::{Matrix2, Vector2};
use omnitrack_core::ParamError;
use omnitrack_core::error::{Domain, check};

/// The highest edge allowed, as a fraction of the wheel radius.
///
/// The model rides each wheel over the edge with its height quasi-static: the corner's
/// vertical acceleration is solved with the body's (an added mass, energy-consistent), but there
/// is no bounce. Coasting into an edge with the motors shorted, a robot must never end faster
/// than √(v₀² + 2 g h). Measured on the paper's robot (R = 80 mm):
///
/// | start speed | holds up to | first height that gains energy |
/// | --- | --- | --- |
/// | 2 m/s | 65 mm | 70 mm (9.01 m/s out of 2) |
/// | 3 m/s | 30 mm | 40 mm (3.51 m/s out of 3) |
/// | 4 m/s | 20 mm | 30 mm (4.54 m/s out of 4) |
/// | 6 m/s | 10 mm | 20 mm (6.55 m/s out of 6) |
///
/// Beyond, the edge is met so fast that the wheel would leave the floor (its normal force would
/// have to pull), which a quasi-static height cannot represent; it takes the body's vertical
/// motion as a state. Edges past half the radius are refused, and a run that gets faster than
/// its motors and edges allow is stopped with a message (`ScenarioError::ObstacleModel`).
/// `crates/sim/tests/physics/slip_plant.rs` pins both.
pub const MAX_OBSTACLE_HEIGHT_PER_RADIUS: f64 = 0.5;

/// A box obstacle, axis-aligned in the world frame.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Obstacle {
    /// Centre of the footprint, world frame, m.
    #[serde(deserialize_with = "crate::de::array")]
    pub center_m: [f64; 2],
    /// Footprint size along world x and y, m, each (0, 100].
    #[serde(deserialize_with = "crate::de::array")]
    pub size_m: [f64; 2],
    /// Height, m, (0, 0.5 R] ([`MAX_OBSTACLE_HEIGHT_PER_RADIUS`]).
    pub height_m: f64,
}

/// A rectangle of floor with its own friction coefficient.
#[derive(Debug, Clone, Copy, PartialEq, serde::Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Patch {
    /// Centre, world frame, m.
    #[serde(deserialize_with = "crate::de::array")]
    pub center_m: [f64; 2],
    /// Size along world x and y, m, each (0, 1e4].
    #[serde(deserialize_with = "crate::de::array")]
    pub size_m: [f64; 2],
    /// Friction coefficient there, [0, 10].
    pub mu: f64,
}

/// A force on the body at a point, over an interval (an impulse is a short one).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Push {
    /// Start, s, [0, +∞).
    pub start_s: f64,
    /// Duration, s, (0, +∞).
    pub duration_s: f64,
    /// Force, world frame, N, finite.
    pub force_world_n: [f64; 2],
    /// Where on the body it acts, body frame, m, finite.
    pub point_body_m: [f64; 2],
}

/// Everything on the floor and every push of a run.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Terrain {
    /// Obstacles.
    pub obstacles: Vec<Obstacle>,
    /// Floor patches (a later patch wins where two overlap).
    pub patches: Vec<Patch>,
    /// Pushes.
    pub pushes: Vec<Push>,
}

/// The floor under one wheel: height of its lowest point and the derivatives along the floor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RideHeight {
    /// Height, m.
    pub z: f64,
    /// Gradient, world frame.
    pub grad: Vector2<f64>,
    /// Hessian, world frame, 1/m.
    pub hess: Matrix2<f64>,
}

impl RideHeight {
    /// Flat floor.
    pub const FLAT: RideHeight = RideHeight { z: 0.0, grad: Vector2::new(0.0, 0.0), hess: Matrix2::new(0.0, 0.0, 0.0, 0.0) };
}

/// How far from the origin a floor feature may be, m.
const FAR: Domain = Domain::Closed { min: -1e4, max: 1e4 };

impl Obstacle {
    /// Checks the box: centre within ±1e4 m, sides in [1e-3, 100] m, a height up to
    /// [`MAX_OBSTACLE_HEIGHT_PER_RADIUS`] of `wheel_radius_m`.
    pub fn validate(&self, wheel_radius_m: f64) -> Result<(), ParamError> {
        check("obstacle.center_m", self.center_m[0], "m", FAR)?;
        check("obstacle.center_m", self.center_m[1], "m", FAR)?;
        check("obstacle.size_m", self.size_m[0], "m", Domain::Closed { min: 1e-3, max: 100.0 })?;
        check("obstacle.size_m", self.size_m[1], "m", Domain::Closed { min: 1e-3, max: 100.0 })?;
        let highest = MAX_OBSTACLE_HEIGHT_PER_RADIUS * wheel_radius_m;
        check("obstacle.height_m", self.height_m, "m", Domain::Closed { min: 1e-6, max: highest })
    }
}

impl Patch {
    /// Checks the patch: centre within ±1e4 m, sides in [1e-3, 1e4] m, μ in [0, 10].
    pub fn validate(&self) -> Result<(), ParamError> {
        check("patch.center_m", self.center_m[0], "m", FAR)?;
        check("patch.center_m", self.center_m[1], "m", FAR)?;
        check("patch.size_m", self.size_m[0], "m", Domain::Closed { min: 1e-3, max: 1e4 })?;
        check("patch.size_m", self.size_m[1], "m", Domain::Closed { min: 1e-3, max: 1e4 })?;
        check("patch.mu", self.mu, "", Domain::Closed { min: 0.0, max: 10.0 })
    }
}

impl Push {
    /// Checks the push: a start ≥ 0 s, a duration > 0 s, a finite force, a point within
    /// ±100 m of the body's origin.
    pub fn validate(&self) -> Result<(), ParamError> {
        check("push.start_s", self.start_s, "s", Domain::NonNegative)?;
        check("push.duration_s", self.duration_s, "s", Domain::Positive)?;
        for v in self.force_world_n {
            check("push.force_world_n", v, "N", Domain::Finite)?;
        }
        for v in self.point_body_m {
            check("push.point_body_m", v, "m", Domain::Closed { min: -100.0, max: 100.0 })?;
        }
        Ok(())
    }
}

impl Terrain {
    /// Checks every entry ([`Obstacle::validate`], [`Patch::validate`], [`Push::validate`]);
    /// `wheel_radius_m` bounds obstacle heights.
    pub fn validate(&self, wheel_radius_m: f64) -> Result<(), ParamError> {
        self.obstacles.iter().try_for_each(|o| o.validate(wheel_radius_m))?;
        self.patches.iter().try_for_each(Patch::validate)?;
        self.pushes.iter().try_for_each(Push::validate)
    }

    /// Whether any wheel position matters (obstacles or patches).
    pub fn has_floor_features(&self) -> bool {
        !self.obstacles.is_empty() || !self.patches.is_empty()
    }

    /// The friction coefficient at `p` (world), `floor_mu` outside every patch.
    pub fn mu_at(&self, p: &Vector2<f64>, floor_mu: f64) -> f64 {
        let mut mu = floor_mu;
        for q in &self.patches {
            if (p.x - q.center_m[0]).abs() <= 0.5 * q.size_m[0] && (p.y - q.center_m[1]).abs() <= 0.5 * q.size_m[1] {
                mu = q.mu;
            }
        }
        mu
    }

    /// The total push force (world, N) and its point (body, m) at `t`; pushes that overlap add
    /// (each with its own point, so they are returned one by one).
    pub fn pushes_at(&self, t: f64) -> impl Iterator<Item = &Push> {
        self.pushes.iter().filter(move |p| t >= p.start_s && t < p.start_s + p.duration_s)
    }

    /// The ride height of a wheel of radius `r` whose lowest point is above `p` (world).
    pub fn ride_height(&self, p: &Vector2<f64>, r: f64, smoothing_m: f64) -> RideHeight {
        let mut best = RideHeight::FLAT;
        for o in &self.obstacles {
            let rh = box_ride_height(o, p, r, smoothing_m);
            if rh.z > best.z {
                best = rh;
            }
        }
        best
    }
}

/// Ride height over one box (see the module docs).
pub fn box_ride_height(o: &Obstacle, p: &Vector2<f64>, r: f64, eps: f64) -> RideHeight {
    let h = o.height_m;
    let dx = p.x - o.center_m[0];
    let dy = p.y - o.center_m[1];
    let qx = dx.abs() - 0.5 * o.size_m[0];
    let qy = dy.abs() - 0.5 * o.size_m[1];
    if qx <= 0.0 && qy <= 0.0 {
        return RideHeight { z: h, ..RideHeight::FLAT };
    }
    if qx >= r || qy >= r {
        return RideHeight::FLAT;
    }
    // distance to the footprint, its gradient n and (at corners) its Hessian
    let (mx, my) = (qx.max(0.0), qy.max(0.0));
    let d = (mx * mx + my * my).sqrt();
    if d >= r {
        return RideHeight::FLAT;
    }
    let n = Vector2::new(mx / d * dx.signum(), my / d * dy.signum());
    let hess_d = if qx > 0.0 && qy > 0.0 { (Matrix2::identity() - n * n.transpose()) / d } else { Matrix2::zeros() };
    // the rim's arc about the edge, b(d), and its smooth maximum with the floor (0)
    let root = (r * r - d * d).sqrt();
    let b = h - r + root;
    let b1 = -d / root;
    let b2 = -r * r / (root * root * root);
    let (z, zb, zbb) = if b >= eps {
        (b, 1.0, 0.0)
    } else if b <= -eps {
        return RideHeight::FLAT;
    } else {
        ((b + eps) * (b + eps) / (4.0 * eps), (b + eps) / (2.0 * eps), 1.0 / (2.0 * eps))
    };
    let zd = zb * b1;
    let zdd = zbb * b1 * b1 + zb * b2;
    RideHeight { z, grad: n * zd, hess: n * n.transpose() * zdd + hess_d * zd }
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 0.08;

    fn cube() -> Obstacle {
        Obstacle { center_m: [2.0, 0.0], size_m: [0.01, 0.01], height_m: 0.01 }
    }

    #[test]
    fn ride_height_follows_the_rim_about_the_edge() {
        let o = cube();
        let edge = 2.0 - 0.005;
        // flat far away, h on top, the arc in between
        assert_eq!(box_ride_height(&o, &Vector2::new(1.5, 0.0), R, 1e-4).z, 0.0);
        assert_eq!(box_ride_height(&o, &Vector2::new(2.0, 0.0), R, 1e-4).z, 0.01);
        for d in [0.001, 0.01, 0.02, 0.03] {
            let rh = box_ride_height(&o, &Vector2::new(edge - d, 0.0), R, 1e-4);
            let want = 0.01 - R + (R * R - d * d).sqrt();
            assert!((rh.z - want).abs() < 1e-12, "d={d}: {} vs {want}", rh.z);
            // the slope is the tangent of the contact angle: d / √(R² − d²), uphill towards +x
            assert!((rh.grad.x - d / (R * R - d * d).sqrt()).abs() < 1e-12);
        }
        // first contact where the rim first touches the edge: d0 = √(2Rh − h²)
        let d0 = (2.0 * R * 0.01 - 1e-4_f64).sqrt();
        assert_eq!(box_ride_height(&o, &Vector2::new(edge - d0 - 1e-3, 0.0), R, 1e-4).z, 0.0);
        assert!(box_ride_height(&o, &Vector2::new(edge - d0 + 1e-3, 0.0), R, 1e-4).z > 0.0);
    }

    #[test]
    fn gradient_and_hessian_are_the_derivatives_of_the_height() {
        let o = cube();
        let e = 1e-7;
        for p in [Vector2::new(1.97, 0.0), Vector2::new(1.98, 0.02), Vector2::new(2.03, -0.015), Vector2::new(1.99, 0.001)] {
            let f = |q: Vector2<f64>| box_ride_height(&o, &q, R, 5e-4);
            let g = f(p).grad;
            let num = Vector2::new(
                (f(p + Vector2::x() * e).z - f(p - Vector2::x() * e).z) / (2.0 * e),
                (f(p + Vector2::y() * e).z - f(p - Vector2::y() * e).z) / (2.0 * e),
            );
            assert!((g - num).norm() < 1e-6, "{p}: {g} vs {num}");
            let hx = (f(p + Vector2::x() * e).grad - f(p - Vector2::x() * e).grad) / (2.0 * e);
            assert!((f(p).hess.column(0) - hx).norm() < 1e-4 * (1.0 + hx.norm()), "{p}: {} vs {hx}", f(p).hess);
        }
    }

    #[test]
    fn bad_terrain_is_refused() {
        let mut t = Terrain { obstacles: vec![Obstacle { height_m: -0.01, ..cube() }], ..Default::default() };
        assert_eq!(t.validate(R).unwrap_err().field, "obstacle.height_m");
        t.obstacles[0].height_m = 0.041; // past half the wheel radius: the model is not trusted there
        assert_eq!(t.validate(R).unwrap_err().field, "obstacle.height_m");
        t.obstacles[0] = Obstacle { center_m: [1e6, 0.0], ..cube() };
        assert_eq!(t.validate(R).unwrap_err().field, "obstacle.center_m");
        let t = Terrain { patches: vec![Patch { center_m: [0.0, 0.0], size_m: [1.0, 1.0], mu: -0.1 }], ..Default::default() };
        assert_eq!(t.validate(R).unwrap_err().field, "patch.mu");
        let t = Terrain {
            pushes: vec![Push { start_s: 1.0, duration_s: 0.0, force_world_n: [1.0, 0.0], point_body_m: [0.0, 0.0] }],
            ..Default::default()
        };
        assert_eq!(t.validate(R).unwrap_err().field, "push.duration_s");
    }
}
