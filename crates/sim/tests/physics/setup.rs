//! Every set-up step bounded: 100,000 robots drawn across every key's range (positive keys
//! over 60 decades, non-negative ones with zero among them, the floor's keys over theirs)
//! through everything a run does before its first sample, on the model plant with the CTLC,
//! with sensors and the slip-aware controller, and on the slipping plant. Each is set up or
//! refused with an error; none hangs (nalgebra's eigenvalue iteration once never ended at
//! mass 19.381445835858763 kg) and none panics.

use omnitrack_core::ModelVariant;
use omnitrack_sim::spec::presets::{fig5, fig5_slip_aware, fig7_slip_aware_fused};
use omnitrack_sim::{Rng, Scenario};

/// A value in `lo..hi` decades, log-uniform; zero one time in twenty when `zero`.
fn draw(rng: &mut Rng, lo: f64, hi: f64, zero: bool) -> f64 {
    if zero && rng.uniform() < 0.05 {
        return 0.0;
    }
    10f64.powf(lo + (hi - lo) * rng.uniform())
}

fn robots(seed: u64, count: usize, base: &Scenario) -> impl Iterator<Item = Scenario> + '_ {
    let mut rng = Rng::new(seed);
    (0..count).map(move |_| {
        let mut s = base.clone();
        let p = &mut s.robot.params;
        for (k, v) in [
            &mut p.mass,
            &mut p.inertia_z,
            &mut p.wheel_radius,
            &mut p.gear_ratio,
            &mut p.armature_resistance,
            &mut p.torque_constant,
            &mut p.back_emf_constant,
        ]
        .into_iter()
        .enumerate()
        {
            // every other robot near the paper's, to reach the loops the far ones skip
            *v = if k % 2 == 0 && rng.uniform() < 0.5 { *v * draw(&mut rng, -0.3, 0.3, false) } else { draw(&mut rng, -30.0, 30.0, false) };
        }
        for v in [&mut p.rotor_inertia, &mut p.hub_friction, &mut p.roller_friction] {
            *v = draw(&mut rng, -30.0, 30.0, true);
        }
        if let Some(c) = s.robot.contact.as_mut() {
            c.contact.floor_mu = draw(&mut rng, -3.0, 1.0, true);
            c.contact.slip_speed_m_s = draw(&mut rng, -6.0, 1.0, false);
            c.contact.cog_height_m = draw(&mut rng, -6.0, 1.0, true);
        }
        s
    })
}

#[test]
fn every_set_up_step_ends_for_100000_robots_drawn_across_every_keys_range() {
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let bases = [fig5(), fig5_slip_aware(), fig7_slip_aware_fused()];
        let (mut ok, mut refused) = (0usize, 0usize);
        for (b, base) in bases.iter().enumerate() {
            for s in robots(b as u64 + 1, [60_000, 20_000, 20_000][b], base) {
                match s.set_up() {
                    Ok(()) => ok += 1,
                    Err(e) => {
                        assert!(!e.to_string().is_empty());
                        refused += 1;
                    }
                }
            }
        }
        let _ = tx.send((ok, refused));
    });
    // a hang detector, not a speed test (the whole takes seconds)
    let (ok, refused) = rx.recv_timeout(std::time::Duration::from_secs(600)).expect("a set-up that does not end");
    assert_eq!(ok + refused, 100_000);
    assert!(ok > 10_000 && refused > 10_000, "{ok} set up, {refused} refused");
}

/// The reproducer itself, and the three model variants at that mass.
#[test]
fn endless_run_mass_19_381445835858763_sets_up_for_every_model() {
    for variant in [ModelVariant::NoSlip, ModelVariant::Paper, ModelVariant::Consistent] {
        let mut s = fig5();
        s.robot.params.mass = 19.381445835858763;
        if let omnitrack_sim::PlantSpec::Model { variant: v } = &mut s.plant {
            *v = variant;
        }
        s.set_up().unwrap();
    }
}

/// Every planner bounded, and every plan it returns inside its limits: robots drawn as above
/// (on the slipping plant's robot, whose `[contact]` the planners keep), each planning a
/// point-to-point move from rest, one from a moving start, and a line and a circle of drawn
/// size. Each plan is returned (and then audited sample by sample against the usable voltage
/// and grip by `planned::checked`, which every planner entry point calls) or refused with an
/// error; none hangs or panics. Fewer robots than the set-up test: a plan and its audit take
/// tens of milliseconds here, a set-up microseconds (400 robots found the plan of
/// [`a_plan_that_never_ended_ends`]).
#[test]
fn every_planner_ends_and_every_plan_it_returns_is_inside_its_limits_for_drawn_robots() {
    use omnitrack_core::nalgebra::Vector3;
    use omnitrack_core::plan::path::Heading;
    use omnitrack_core::plan::point_to_point::State;
    use omnitrack_sim::motion::planned::{self, PathShape, PathTiming, PlanLimits};
    const ROBOTS: usize = 200;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let mut rng = Rng::new(77);
        let (mut ok, mut refused) = (0usize, 0usize);
        let base = fig7_slip_aware_fused();
        for s in robots(11, ROBOTS, &base) {
            let r = &s.robot;
            let limits = PlanLimits { voltage_limit_v: draw(&mut rng, 0.0, 2.0, false), margin: 0.15 * rng.uniform() };
            let far = draw(&mut rng, -3.0, 1.5, false);
            let goal = State::at_rest(Vector3::new(far, 0.3 * far, 1.0));
            let moving = State { pose: Vector3::zeros(), twist: Vector3::new(0.5 * rng.uniform(), 0.2, 0.0) };
            let radius = draw(&mut rng, -2.0, 1.0, false);
            let plans = [
                planned::point_to_point(r, State::at_rest(Vector3::zeros()), goal, limits, None),
                planned::point_to_point(r, moving, goal, limits, None),
                planned::path(
                    r,
                    &PathShape::Line { from_m: [0.0, 0.0], to_m: [far, 0.0] },
                    Heading::Fixed(0.0),
                    PathTiming::Fastest,
                    limits,
                ),
                planned::path(
                    r,
                    &PathShape::Circle { center_m: [0.0, 0.0], radius_m: radius, turns: 1.0 },
                    Heading::AlongPath(0.0),
                    PathTiming::Fastest,
                    limits,
                ),
            ];
            for p in plans {
                match p {
                    Ok(p) => {
                        assert!(p.duration_s().is_finite() && p.duration_s() > 0.0);
                        ok += 1;
                    }
                    Err(e) => {
                        assert!(!e.to_string().is_empty());
                        refused += 1;
                    }
                }
            }
        }
        let _ = tx.send((ok, refused));
    });
    let (ok, refused) = rx.recv_timeout(std::time::Duration::from_secs(600)).expect("a plan that does not end");
    assert_eq!(ok + refused, 4 * ROBOTS);
    assert!(ok > ROBOTS / 4 && refused > ROBOTS / 4, "{ok} planned, {refused} refused");
}

/// The robot of the planner test that found it (the 356th drawn): the time-scaling's
/// bisection for the path speed narrowed to [0, 5e-324], where the midpoint is 0 itself, and
/// the point-to-point plan never ended. Now it ends, refused (no motion stays within the limits).
#[test]
fn a_plan_that_never_ended_ends() {
    use omnitrack_core::nalgebra::Vector3;
    use omnitrack_core::plan::point_to_point::State;
    use omnitrack_sim::motion::planned::{self, PlanLimits};
    let mut r = fig7_slip_aware_fused().robot;
    let p = &mut r.params;
    (p.mass, p.inertia_z, p.wheel_radius, p.gear_ratio) =
        (5.442804350081365e-29, 0.00023948034315008908, 1.1356403778877024e-29, 7.354472332241371e21);
    (p.armature_resistance, p.torque_constant, p.back_emf_constant) = (1.989528794951754e-26, 3.8907999715939666e21, 0.07721798650878169);
    (p.rotor_inertia, p.hub_friction, p.roller_friction) = (71053198253728.08, 9.012150167398694e16, 6.692480175855542e29);
    let c = r.contact.as_mut().unwrap();
    (c.contact.floor_mu, c.contact.slip_speed_m_s, c.contact.cog_height_m) = (2.7998514925406965, 7.0940332948873746, 1.512030065765233);
    let limits = PlanLimits { voltage_limit_v: 4.235586956196178, margin: 0.027398983837940614 };
    let far = 0.23919879799630478;
    let (tx, rx) = std::sync::mpsc::channel();
    std::thread::spawn(move || {
        let plan =
            planned::point_to_point(&r, State::at_rest(Vector3::zeros()), State::at_rest(Vector3::new(far, 0.3 * far, 1.0)), limits, None);
        let _ = tx.send(plan.map(|p| p.duration_s()).map_err(|e| e.to_string()));
    });
    let got = rx.recv_timeout(std::time::Duration::from_secs(120)).expect("the plan ends");
    assert!(got.as_ref().is_err_and(|e| e.contains("trajectory: ")), "{got:?}");
}
