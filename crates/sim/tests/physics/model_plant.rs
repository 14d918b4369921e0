//! Physics of the model plant: energy balance, and limits that reduce one variant to another.

use nalgebra::{SVector, Vector3, Vector6};
use omnitrack_core::{DynamicModel, ModelVariant, RobotParams, WheelLayout};
use omnitrack_sim::ode::rk4_step;
use omnitrack_sim::{ModelPlant, Plant};

fn model(variant: ModelVariant, params: &RobotParams<f64>) -> DynamicModel<f64, 4> {
    let lay = WheelLayout::symmetric(0.2125, std::f64::consts::FRAC_PI_4).unwrap();
    DynamicModel::new(params, &lay, variant).unwrap()
}

/// Integrates the plant together with the work done on it, so that both see the same steps.
/// State: plant (6), work of the voltages ∫ Vᵀ H' U dt (1), dissipation ∫ Vᵀ E V dt (1).
fn run_with_energy(
    m: &DynamicModel<f64, 4>,
    x0: Vector6<f64>,
    u_of_t: impl Fn(f64) -> SVector<f64, 4>,
    t_end: f64,
    h: f64,
) -> (Vector6<f64>, f64, f64) {
    let plant = ModelPlant::new(m.clone());
    let f = |t: f64, s: &SVector<f64, 8>| {
        let x = s.fixed_rows::<6>(0).into_owned();
        let u = u_of_t(t);
        let d = plant.derivatives(t, &x, &u);
        let v = Vector3::new(x[3], x[4], x[5]);
        let mut out = SVector::<f64, 8>::zeros();
        out.fixed_rows_mut::<6>(0).copy_from(&d);
        out[6] = v.dot(&(m.h_prime() * u));
        out[7] = v.dot(&(m.e() * v));
        out
    };
    let mut s = SVector::<f64, 8>::zeros();
    s.fixed_rows_mut::<6>(0).copy_from(&x0);
    let n = (t_end / h).round() as usize;
    for k in 0..n {
        s = rk4_step(f, k as f64 * h, &s, h);
    }
    (s.fixed_rows::<6>(0).into_owned(), s[6], s[7])
}

#[test]
fn work_of_the_motors_equals_kinetic_energy_change_plus_dissipation() {
    let m = model(ModelVariant::Consistent, &RobotParams::paper());
    let plant = ModelPlant::new(m.clone());
    // varying voltages that make the robot translate and spin at once
    let u = |t: f64| SVector::<f64, 4>::new(12.0 * (2.0 * t).sin(), -6.0 + 3.0 * t, 20.0 * (0.7 * t).cos(), 5.0);
    let x0 = Vector6::new(0.0, 0.0, 0.0, 0.2, -0.1, 0.5);
    let (x1, work, diss) = run_with_energy(&m, x0, u, 3.0, 1e-3);
    let dk = plant.kinetic_energy(&x1) - plant.kinetic_energy(&x0);
    let rel = (work - diss - dk).abs() / work.abs().max(diss.abs());
    assert!(rel < 1e-9, "work {work} J, dissipated {diss} J, ΔK {dk} J, relative imbalance {rel:e}");
    assert!(x1[5].abs() > 0.1 && (x1[3].abs() + x1[4].abs()) > 0.1, "the test must exercise rotation and translation");
}

#[test]
fn unpowered_robot_coasts_to_rest_losing_exactly_its_kinetic_energy() {
    let m = model(ModelVariant::Consistent, &RobotParams::paper());
    let plant = ModelPlant::new(m.clone());
    let x0 = Vector6::new(0.0, 0.0, 0.0, 1.0, 0.5, 2.0);
    let (x1, work, diss) = run_with_energy(&m, x0, |_| SVector::zeros(), 2.0, 2.5e-4);
    assert_eq!(work, 0.0);
    assert!(plant.kinetic_energy(&x1) < 1e-12);
    let k0 = plant.kinetic_energy(&x0);
    assert!((diss - k0).abs() < 1e-9 * diss, "dissipated {diss} J, initial {k0} J");
}

#[test]
fn without_floor_friction_every_variant_is_the_no_slip_model() {
    let mut p = RobotParams::paper();
    p.hub_friction = 0.0;
    p.roller_friction = 0.0;
    let base = model(ModelVariant::NoSlip, &p);
    for v in [ModelVariant::Paper, ModelVariant::Consistent] {
        assert!((model(v, &p).e() - base.e()).norm() < 1e-12, "{v}");
    }
}

#[test]
fn without_rotor_inertia_g_is_the_rigid_body_mass_matrix() {
    let mut p = RobotParams::paper();
    p.rotor_inertia = 0.0;
    let g = *model(ModelVariant::Consistent, &p).g();
    assert!((g - nalgebra::Matrix3::from_diagonal(&Vector3::new(20.0, 20.0, 0.301))).norm() < 1e-15);
}

#[test]
fn steady_state_speed_under_constant_voltage_matches_e_v_equals_h_prime_u() {
    let m = model(ModelVariant::Consistent, &RobotParams::paper());
    let plant = ModelPlant::new(m.clone());
    let v_target = Vector3::new(0.8, -0.3, 0.0);
    let u = m.allocate(&(m.e() * v_target));
    let x = omnitrack_sim::run::closed_loop::integrate_open_loop(&plant, Vector6::zeros(), &u, 3.0, 3000);
    // slowest time constant G/E = 20.4/279 s ≈ 73 ms: 3 s is > 40 time constants
    assert!((plant.twist_body(&x) - v_target).norm() < 1e-9, "{}", plant.twist_body(&x));
}
