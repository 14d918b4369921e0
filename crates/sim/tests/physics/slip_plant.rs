//! Physics of the slipping plant (MODEL.md §7).

use core::ops::{Add, Mul};

use nalgebra::{SVector, Vector2, Vector3};
use omnitrack_core::{Contact, DynamicModel, ModelVariant, RobotParams, WheelLayout};
use omnitrack_sim::ode::{OdeState, rk4_step};
use omnitrack_sim::plant::slipping::{SlipParams, SlipPlant, SlipState};
use omnitrack_sim::{ModelPlant, Obstacle, Plant, Terrain};

fn layout() -> WheelLayout<f64, 4> {
    WheelLayout::symmetric(0.2125, std::f64::consts::FRAC_PI_4).unwrap()
}

fn plant(slip: SlipParams) -> SlipPlant<4> {
    SlipPlant::new(RobotParams::paper(), layout(), slip, Terrain::default()).unwrap()
}

/// Minimum-norm voltages that drive the consistent model at `v` body twist in steady state.
fn steady_voltages(v: Vector3<f64>) -> SVector<f64, 4> {
    let m = DynamicModel::new(&RobotParams::paper(), &layout(), ModelVariant::Consistent).unwrap();
    m.allocate(&(m.e() * v))
}

fn run(
    p: &SlipPlant<4>,
    x0: SlipState<4>,
    u: impl Fn(f64) -> SVector<f64, 4>,
    t_end: f64,
    h: f64,
    mut each: impl FnMut(f64, &SlipState<4>),
) -> SlipState<4> {
    let n = (t_end / h).round() as usize;
    let mut x = x0;
    for k in 0..n {
        let t = k as f64 * h;
        each(t, &x);
        let uk = u(t);
        x = rk4_step(|tt, s: &SlipState<4>| p.derivatives(tt, s, &uk), t, &x, h);
    }
    x
}

#[test]
fn unbounded_grip_converges_to_the_consistent_model() {
    // the same voltages on both plants; as the traction stiffness μN/v_s grows, the slipping
    // plant's path approaches the model plant's, error shrinking in proportion
    let model = ModelPlant::new(DynamicModel::new(&RobotParams::paper(), &layout(), ModelVariant::Consistent).unwrap());
    let u = |t: f64| SVector::<f64, 4>::new(12.0 * (3.0 * t).sin(), -8.0, 10.0 + 4.0 * t, 6.0 * (2.0 * t).cos());
    let t_end: f64 = 1.0;
    let mut xm = ModelPlant::<4>::state(Vector3::zeros(), Vector3::zeros());
    let hm: f64 = 1e-4;
    for k in 0..(t_end / hm).round() as usize {
        let uk = u(k as f64 * hm);
        xm = rk4_step(|t, s: &nalgebra::Vector6<f64>| model.derivatives(t, s, &uk), k as f64 * hm, &xm, hm);
    }
    let mut errs = Vec::new();
    for v_s in [0.2, 0.05, 0.0125] {
        let p = plant(SlipParams {
            contact: Contact { floor_mu: 10.0, slip_speed_m_s: v_s, cog_height_m: 0.0, ..Contact::paper_floor() },
            ..SlipParams::default()
        });
        // step well inside the wheel-slip time constant I_w v_s / (R² μ N)
        let tau = 1.386e-3 * v_s / (0.08 * 0.08 * 10.0 * 49.05);
        let h = (tau / 3.0).min(1e-4);
        let xs = run(&p, p.state(Vector3::zeros(), Vector3::zeros()), u, t_end, h, |_, _| {});
        let pose_err = (p.pose_world(&xs) - model.pose_world(&xm)).norm();
        errs.push(pose_err);
    }
    eprintln!("pose error against the consistent model at v_s = 0.2, 0.05, 0.0125 m/s: {errs:?}");
    assert!(errs[0] > errs[1] && errs[1] > errs[2], "{errs:?}");
    // first order in 1/stiffness: each 4x stiffer grip cuts the error about 4x
    assert!(errs[1] / errs[2] > 3.0 && errs[0] / errs[1] > 3.0, "{errs:?}");
    assert!(errs[2] < 1e-3, "{errs:?}");
}

/// The plant's state with its energy accounts, integrated together.
#[derive(Clone, Copy)]
struct Aug(SlipState<4>, SVector<f64, 7>);
impl Add for Aug {
    type Output = Aug;
    fn add(self, o: Aug) -> Aug {
        Aug(self.0 + o.0, self.1 + o.1)
    }
}
impl Mul<f64> for Aug {
    type Output = Aug;
    fn mul(self, k: f64) -> Aug {
        Aug(self.0 * k, self.1 * k)
    }
}
impl OdeState for Aug {
    fn scaled_error(e: &Self, a: &Self, b: &Self, atol: f64, rtol: f64) -> f64 {
        SlipState::scaled_error(&e.0, &a.0, &b.0, atol, rtol)
    }

    fn zip_map(&self, o: &Self, f: impl Fn(f64, f64) -> f64) -> Self {
        Aug(self.0.zip_map(&o.0, &f), self.1.zip_map(&o.1, &f))
    }
}

fn energy_imbalance(slip: SlipParams, u: impl Fn(f64) -> SVector<f64, 4>) -> (f64, SVector<f64, 7>) {
    let p = plant(slip);
    let x0 = p.state(Vector3::zeros(), Vector3::zeros());
    let f = |t: f64, a: &Aug| {
        let ev = p.evaluate(t, &a.0, &u(t));
        let w = ev.powers;
        Aug(ev.derivative, SVector::from([w.electrical, w.joule, w.shaft_damping, w.roller, w.slip, w.conversion, w.push + w.terrain]))
    };
    let mut a = Aug(x0, SVector::zeros());
    let h = 2e-5;
    for k in 0..(1.5 / h) as usize {
        a = rk4_step(f, k as f64 * h, &a, h);
    }
    let e = a.1;
    let stored = p.kinetic_energy(&a.0) + p.magnetic_energy(&a.0) - p.kinetic_energy(&x0) - p.magnetic_energy(&x0);
    let losses = e[1] + e[2] + e[3] + e[4] + e[5];
    let imbalance = (e[0] - stored - losses + e[6]).abs() / e[0].abs();
    (imbalance, e)
}

/// A launch at full voltage on a slippery floor: the wheels spin up far faster than the body.
fn launch(t: f64) -> SVector<f64, 4> {
    let u = SVector::<f64, 4>::new(-24.0, -24.0, 24.0, 24.0);
    if t < 1.0 { u } else { -u * 0.5 }
}

#[test]
fn energy_in_equals_kinetic_energy_plus_every_loss_under_hard_slip() {
    let slip = SlipParams { contact: Contact { floor_mu: 0.3, ..Contact::paper_floor() }, ..SlipParams::default() };
    let (imb, e) = energy_imbalance(slip, launch);
    eprintln!(
        "energy: in {:.3} J, joule {:.3}, damping {:.3}, roller {:.3}, slip {:.3}, conversion {:.4}; imbalance {imb:e}",
        e[0], e[1], e[2], e[3], e[4], e[5]
    );
    // most of the energy heats the stalled armatures; slip dissipation is the next
    assert!(e[4] > 0.02 * e[0] && e[4] > 10.0, "the run must slip hard: slip dissipation {} of {} J", e[4], e[0]);
    assert!(imb < 1e-6, "relative imbalance {imb:e}");
}

#[test]
fn energy_balance_holds_with_armature_inductance_and_a_current_limit() {
    let slip = SlipParams {
        contact: Contact { floor_mu: 0.3, ..Contact::paper_floor() },
        armature_inductance_h: 2e-4,
        current_limit_a: 10.0,
        ..SlipParams::default()
    };
    let (imb, e) = energy_imbalance(slip, launch);
    assert!(e[4] > 0.02 * e[0] && e[4] > 10.0, "slip dissipation {} of {} J", e[4], e[0]);
    assert!(imb < 1e-6, "relative imbalance {imb:e}");
}

#[test]
fn a_24_v_launch_accelerates_no_faster_than_traction_allows_and_the_wheels_spin() {
    // By hand: each wheel pushes at most μ N_i along its drive direction, which is at 45° to
    // x; the loads sum to m g whatever the load transfer; roller friction only brakes. So
    // m a_x ≤ Σ μ N_i cos 45° = μ m g cos 45°, i.e. a_x ≤ 0.7071 μ g.
    let mu = 0.3;
    let p = plant(SlipParams { contact: Contact { floor_mu: mu, ..Contact::paper_floor() }, ..SlipParams::default() });
    let bound = mu * 9.81 * std::f64::consts::FRAC_1_SQRT_2;
    let (mut peak, mut spin) = (0.0_f64, 0.0_f64);
    let mut last_v = 0.0;
    let h = 5e-5;
    run(
        &p,
        p.state(Vector3::zeros(), Vector3::zeros()),
        |_| SVector::<f64, 4>::new(-24.0, -24.0, 24.0, 24.0),
        1.0,
        h,
        |t, x| {
            let v = x.body[3];
            if t > 0.0 {
                peak = peak.max((v - last_v) / h);
            }
            last_v = v;
            let ev = p.evaluate(t, x, &SVector::<f64, 4>::new(-24.0, -24.0, 24.0, 24.0));
            spin = spin.max(ev.wheels.slip_m_s.iter().map(|s| -s).fold(0.0, f64::max));
        },
    );
    eprintln!("peak a_x {peak:.4} m/s^2, bound {bound:.4}; largest rim-ahead-of-ground slip {spin:.2} m/s");
    assert!(peak <= bound * (1.0 + 1e-6), "{peak} > {bound}");
    assert!(peak > 0.8 * bound, "the launch must use the grip: {peak} vs {bound}");
    assert!(spin > 1.0, "the wheels must spin while the body lags: {spin} m/s");
}

#[test]
fn loads_carry_the_weight_balance_the_moment_and_lift_off_when_they_must() {
    let h = 0.1;
    let p = plant(SlipParams { contact: Contact { cog_height_m: h, ..Contact::paper_floor() }, ..SlipParams::default() });
    let (m, g, l) = (20.0, 9.81, 0.2125);
    let pos = layout().positions().map(|r| Vector2::new(r.x, r.y));
    for a in [Vector2::new(2.0, 0.0), Vector2::new(-1.0, 3.0), Vector2::new(0.0, 0.0)] {
        let n = p.static_loads(&a);
        let sum: f64 = n.iter().sum();
        let moment = pos.iter().zip(n.iter()).fold(Vector2::zeros(), |acc, (r, ni)| acc + r * *ni);
        assert!((sum - m * g).abs() < 1e-9, "sum {sum}");
        assert!((moment + a * (m * h)).norm() < 1e-9, "moment {moment} vs {}", -a * (m * h));
    }
    // by hand (symmetric layout): N_i = m g / 4 − m h (a·r_i) / (2 L²), so the wheel at 45°
    // lifts off when |a| along its direction reaches g L / (2 h)
    let a_crit = g * l / (2.0 * h);
    let dir = pos[0] / l;
    let below = p.static_loads(&(dir * (a_crit * 0.999)));
    let above = p.static_loads(&(dir * (a_crit * 1.2)));
    assert!(below.iter().all(|&n| n > 0.0), "{below:?}");
    assert_eq!(above[0], 0.0, "the leading wheel lifts off: {above:?}");
    assert!(above[1..].iter().all(|&n| n > 0.0));
    let sum: f64 = above.iter().sum();
    let moment = pos.iter().zip(above.iter()).fold(Vector2::zeros(), |acc, (r, ni)| acc + r * *ni);
    assert!((sum - m * g).abs() < 1e-9);
    assert!((moment + dir * (a_crit * 1.2 * m * h)).norm() < 1e-9, "three wheels still balance the moment");
}

#[test]
fn rolling_at_constant_speed_without_roller_drag_has_no_slip() {
    let mut params = RobotParams::paper();
    params.roller_friction = 0.0;
    let p = SlipPlant::new(params, layout(), SlipParams::default(), Terrain::default()).unwrap();
    let model = DynamicModel::new(&params, &layout(), ModelVariant::Consistent).unwrap();
    // (translation only, or rotation only: a robot that does both at once moves its centre on
    // a circle, and the centripetal force needs traction, hence slip)
    for v in [Vector3::new(0.6, -0.3, 0.0), Vector3::new(0.0, 0.0, 1.5)] {
        let u = model.allocate(&(model.e() * v));
        let x = run(&p, p.state(Vector3::zeros(), Vector3::zeros()), |_| u, 4.0, 1e-4, |_, _| {});
        let ev = p.evaluate(4.0, &x, &u);
        let worst = ev.wheels.slip_m_s.iter().fold(0.0_f64, |a, s| a.max(s.abs()));
        assert!(worst < 1e-7, "{v}: slip {worst} m/s");
        assert!((p.twist_body(&x) - v).norm() < 1e-6, "{}", p.twist_body(&x));
    }
}

#[test]
fn with_roller_drag_the_steady_slip_is_what_the_traction_law_needs() {
    // pure rotation: rollers are radial, so they see no motion; a pure x run makes them drag,
    // and the hub traction that balances the drag needs slip s = −v_s atanh(f / μN)
    let p = plant(SlipParams { contact: Contact { floor_mu: 1.0, cog_height_m: 0.0, ..Contact::paper_floor() }, ..SlipParams::default() });
    let v = Vector3::new(0.4, 0.0, 0.0);
    let u = steady_voltages(v) * 1.2;
    let x = run(&p, p.state(Vector3::zeros(), v), |_| u, 4.0, 1e-4, |_, _| {});
    let ev = p.evaluate(4.0, &x, &u);
    let vs = p.slip_params().contact.slip_speed_m_s;
    let mu_n = 1.0 * 20.0 * 9.81 / 4.0;
    for i in 0..4 {
        let want = -vs * (ev.hub_force_n[i] / mu_n).atanh();
        assert!((ev.wheels.slip_m_s[i] - want).abs() < 1e-9, "wheel {}: {} vs {want}", i + 1, ev.wheels.slip_m_s[i]);
        assert!(ev.wheels.slip_m_s[i].abs() > 1e-4, "the rollers' drag needs traction");
    }
}

#[test]
fn climbing_an_edge_costs_the_energy_of_lifting_its_wheels_share() {
    // a robot with its motors open (no current), no hub or roller friction and no load
    // transfer, coasting at 0.4 m/s: its two front wheels climb onto a 10 mm plateau together
    // (no yaw) and stay there.
    // The edge stores m g h / N in its normal force (the lifting's own vertical kinetic
    // energy comes back as the wheel crests), so the kinetic energy falls by just that, less
    // only what the wheels' slip dissipates while their spin follows the body's speed
    let (v, h) = (0.4, 0.01);
    let terrain = Terrain { obstacles: vec![Obstacle { center_m: [0.9, 0.0], size_m: [1.0, 1.0], height_m: h }], ..Default::default() };
    let params = RobotParams { armature_resistance: 1e9, hub_friction: 0.0, roller_friction: 0.0, ..RobotParams::paper() };
    let p = SlipPlant::new(
        params,
        layout(),
        SlipParams { contact: Contact { cog_height_m: 0.0, ..Contact::paper_floor() }, edge_smoothing_m: 2e-4, ..SlipParams::default() },
        terrain,
    )
    .unwrap();
    let x0 = p.state(Vector3::zeros(), Vector3::new(v, 0.0, 0.0));
    let (mut slip_loss, mut t_prev) = (0.0, 0.0);
    let dt = 1e-5;
    // wheels 1 and 4 sit at x = 0.150: they meet the edge at x = 0.4, near t = 0.53 s; the rear
    // wheels have not reached it by 1.2 s
    let x = run(
        &p,
        x0,
        |_| SVector::zeros(),
        1.2,
        dt,
        |t, x| {
            slip_loss += p.evaluate(t, x, &SVector::zeros()).powers.slip * (t - t_prev);
            t_prev = t;
        },
    );
    let z = p.evaluate(1.2, &x, &SVector::zeros()).wheels.ride_height_m;
    assert!((z[0] - h).abs() < 1e-9 && (z[3] - h).abs() < 1e-9 && z[1] == 0.0 && z[2] == 0.0, "the front wheels are on the plateau: {z:?}");
    assert!(x.body[2].abs() < 1e-6, "no yaw: {}", x.body[2]);
    let lost = p.kinetic_energy(&x0) - p.kinetic_energy(&x);
    let lift = 2.0 * (20.0 / 4.0) * 9.81 * h;
    eprintln!("kinetic energy lost {lost:.5} J = lift {lift:.5} J + slip {slip_loss:.5} J?");
    assert!((lost - lift - slip_loss).abs() < 5e-3 * lift, "lost {lost} J, lift {lift} J, slip {slip_loss} J");
}

#[test]
fn wheel_slip_time_constant_is_the_hand_formula() {
    // n² J0 v_s / (R² μ N) with N = 1.25 m g / 4: 196 · 7.07e-6 · 0.05 / (0.0064 · 1.5 · 61.3125)
    let p = plant(SlipParams::default());
    let want = 196.0 * 7.07e-6 * 0.05 / (0.08 * 0.08 * 1.5 * 1.25 * 20.0 * 9.81 / 4.0);
    assert!((p.wheel_slip_time_constant_s() - want).abs() < 1e-12 * want, "{}", p.wheel_slip_time_constant_s());
    // a grippier patch shortens it
    let q = SlipPlant::new(
        RobotParams::paper(),
        layout(),
        SlipParams::default(),
        Terrain { patches: vec![omnitrack_sim::Patch { center_m: [5.0, 5.0], size_m: [1.0, 1.0], mu: 3.0 }], ..Default::default() },
    )
    .unwrap();
    assert!((q.wheel_slip_time_constant_s() - want / 2.0).abs() < 1e-12 * want);
}

/// Coasting (motors shorted) into an edge as high as the model is trusted on, the robot never
/// ends up faster than the energy it had and the height it can fall allow: √(v₀² + 2 g h).
/// Past the bound it would (MAX_OBSTACLE_HEIGHT_PER_RADIUS's docs), so such edges are refused.
#[test]
fn coasting_over_the_highest_allowed_edge_creates_no_energy() {
    use omnitrack_sim::plant::terrain::MAX_OBSTACLE_HEIGHT_PER_RADIUS;
    use omnitrack_sim::{ControlLaw, PlantSpec, RunOptions};
    let base = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    let r = base.robot.params.wheel_radius;
    for (h, v0) in [(MAX_OBSTACLE_HEIGHT_PER_RADIUS * r, 2.0), (MAX_OBSTACLE_HEIGHT_PER_RADIUS * r, 1.0), (0.3 * r, 2.0)] {
        let mut s = base.clone();
        s.controller.law = ControlLaw::OpenLoop { segments: vec![] };
        s.supply_check = omnitrack_sim::SupplyCheck::Off;
        s.initial_pose_world = Vector3::zeros();
        s.initial_twist_body = Vector3::new(v0, 0.0, 0.0);
        s.duration_s = 0.5;
        let slip = omnitrack_sim::SlipParams::default();
        let terrain =
            Terrain { obstacles: vec![Obstacle { center_m: [0.25, 0.0], size_m: [0.1, 2.0], height_m: h }], ..Default::default() };
        s.plant = PlantSpec::Slipping { slip, terrain };
        let log = s.run(RunOptions { record_log: true, ..Default::default() }).unwrap().log;
        let (vx, vy) = (log.column("vx").unwrap(), log.column("vy").unwrap());
        let fastest = vx.iter().zip(&vy).map(|(a, b)| a.hypot(*b)).fold(0.0, f64::max);
        let bound = (v0 * v0 + 2.0 * 9.81 * h).sqrt();
        assert!(fastest <= bound + 1e-3, "h = {:.1} mm, v0 = {v0}: {fastest:.3} m/s > {bound:.3}", h * 1e3);
        // the edge was met: the wheels rode up it
        assert!(log.column("z1").unwrap().iter().any(|z| *z > 0.5 * h), "h = {h}: never climbed");
    }
    // met at 6 m/s (the motors' no-load speed is 3.8 m/s), a 30 mm edge is past what the model
    // holds: the run stops, saying so, instead of reporting a robot launched by the edge
    let mut s = base.clone();
    s.controller.law = ControlLaw::OpenLoop { segments: vec![] };
    s.supply_check = omnitrack_sim::SupplyCheck::Off;
    s.initial_pose_world = Vector3::zeros();
    s.initial_twist_body = Vector3::new(6.0, 0.0, 0.0);
    s.duration_s = 0.5;
    let terrain = Terrain { obstacles: vec![Obstacle { center_m: [0.25, 0.0], size_m: [0.1, 2.0], height_m: 0.03 }], ..Default::default() };
    s.plant = PlantSpec::Slipping { slip: omnitrack_sim::SlipParams::default(), terrain };
    let err = s.run(RunOptions::default()).unwrap_err();
    assert!(matches!(err, omnitrack_sim::ScenarioError::ObstacleModel { .. }), "{err}");
    assert!(err.to_string().contains("does not hold for an edge met this fast"), "{err}");
    let too_high = Terrain {
        obstacles: vec![Obstacle { center_m: [0.25, 0.0], size_m: [0.1, 2.0], height_m: 0.51 * MAX_OBSTACLE_HEIGHT_PER_RADIUS * 2.0 * r }],
        ..Default::default()
    };
    assert_eq!(too_high.validate(r).unwrap_err().field, "obstacle.height_m");
}

#[test]
fn the_w_solve_inverts_i_minus_gamma_h_j_with_the_plants_own_jacobian_in_twist_and_spins() {
    // a state that drives straight with the wheels creeping under traction, on a flat floor
    let p = plant(SlipParams { contact: Contact { floor_mu: 0.8, ..Contact::paper_floor() }, ..SlipParams::default() });
    let mut x = p.state(Vector3::new(0.1, -0.2, 0.3), Vector3::new(0.6, -0.2, 0.0));
    x.wheel_speed += SVector::<f64, 4>::new(0.004, -0.01, 0.02, 0.007) / 0.08;
    let u = SVector::<f64, 4>::new(6.0, -4.0, 9.0, 2.0);
    let (_, stiff) = p.derivatives_and_stiffness(0.0, &x, &u);
    let stiff = stiff.unwrap();
    // J by central differences over the twist (body 3..6) and the spins
    let comps: Vec<usize> = (3..6).chain(8..12).collect();
    let get = |s: &SlipState<4>, c: usize| if c < 8 { s.body[c] } else { s.wheel_speed[c - 8] };
    let set = |s: &mut SlipState<4>, c: usize, v: f64| if c < 8 { s.body[c] = v } else { s.wheel_speed[c - 8] = v };
    let mut jac = [[0.0; 7]; 7];
    for (col, &c) in comps.iter().enumerate() {
        let e = 1e-6 * get(&x, c).abs().max(1e-2);
        let (mut a, mut b) = (x, x);
        set(&mut a, c, get(&x, c) + e);
        set(&mut b, c, get(&x, c) - e);
        let (fa, fb) = (p.derivatives(0.0, &a, &u), p.derivatives(0.0, &b, &u));
        for (row, &r) in comps.iter().enumerate() {
            jac[row][col] = (get(&fa, r) - get(&fb, r)) / (2.0 * e);
        }
    }
    // the velocity products, which the W leaves out: V̇_x ∋ ω V_y, V̇_y ∋ −ω V_x
    let (vx, vy) = (x.body[3], x.body[4]);
    jac[0][2] -= vy;
    jac[1][2] += vx;
    let gamma_h = (1.0 + std::f64::consts::FRAC_1_SQRT_2) * 2.5e-4;
    let mut v = p.state(Vector3::new(1.0, 2.0, 3.0), Vector3::new(0.3, -0.7, 0.2));
    v.wheel_speed = SVector::<f64, 4>::new(5.0, -2.0, 1.0, 3.0);
    let z = p.w_solve(0.0, &x, &u, &stiff, gamma_h, &v);
    // (I − γh J) z = v in those components; the rest pass through
    for (row, &r) in comps.iter().enumerate() {
        let jz: f64 = comps.iter().enumerate().map(|(col, &c)| jac[row][col] * get(&z, c)).sum();
        let lhs = get(&z, r) - gamma_h * jz;
        assert!((lhs - get(&v, r)).abs() < 1e-5 * get(&v, r).abs().max(1.0), "component {r}: {lhs} against {}", get(&v, r));
    }
    for c in [0, 1, 2, 6, 7] {
        assert_eq!(z.body[c], v.body[c]);
    }
    // and the coupling matters: the diagonal alone misses
    let diag = v.zip_map(&stiff, |vi, ji| vi / (1.0 - gamma_h * ji));
    assert!((diag.body[3] - z.body[3]).abs() > 1e-3 * v.body[3].abs(), "{} {}", diag.body[3], z.body[3]);
}

#[test]
fn the_slipping_plants_default_integrator_stays_within_a_tenth_of_a_millimetre_of_a_tight_reference_on_fig7() {
    // Fig. 7 as shipped (the adaptive Rosenbrock-W at rtol 3e-3, its W coupling the wheels'
    // slip to the twist) against Dormand-Prince at rtol 1e-9, over the whole run with the
    // obstacle; the diagonal-W method at 4 fixed substeps per period, the fixed-step method
    // that comes closest, is 0.6 mm off (docs/INTEGRATORS.md)
    use omnitrack_sim::{ControlTiming, Integrator, RunOptions};
    let s = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    assert_eq!(
        s.timing,
        ControlTiming::Sampled { period_s: 1e-3, substeps: 1, integrator: Integrator::RosenbrockW2Adaptive { rtol: 3e-3 } }
    );
    let path = |s: &omnitrack_sim::Scenario| {
        let r = s.run(RunOptions { record_log: true, ..Default::default() }).unwrap();
        (r.log.column("x").unwrap(), r.log.column("y").unwrap())
    };
    let mut tight = s.clone();
    tight.timing = ControlTiming::Sampled { period_s: 1e-3, substeps: 1, integrator: Integrator::DormandPrince45 { rtol: 1e-9 } };
    let ((x, y), (rx, ry)) = (path(&s), path(&tight));
    assert_eq!(x.len(), rx.len());
    let worst = (0..x.len()).map(|k| (x[k] - rx[k]).hypot(y[k] - ry[k])).fold(0.0, f64::max);
    // measured 21 um
    assert!(worst < 1e-4, "{worst} m from the reference");
}
