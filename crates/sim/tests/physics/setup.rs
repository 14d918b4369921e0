//! Every set-up step bounded: 100,000 robots drawn across every key's range (positive keys
//! over 60 decades, non-negative ones with zero among them, the floor's keys over theirs)
//! through everything a run does before its first sample, on the model plant with the CTLC,
//! with sensors and the slip-aware controller, and on the slipping plant. Each is set up or
//! refused with an error; none hangs (nalgebra's eigenvalue iteration once never ended at
//! mass 19.381445835858763 kg) and none panics.

use omnitrack_core::ModelVariant;
use omnitrack_sim::run::scenario::{fig5, fig5_slip_aware, fig7_slip_aware_fused};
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
            c.floor_mu = draw(&mut rng, -3.0, 1.0, true);
            c.slip_speed_m_s = draw(&mut rng, -6.0, 1.0, false);
            c.cog_height_m = draw(&mut rng, -6.0, 1.0, true);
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
