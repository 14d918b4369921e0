//! The hot paths for an instruction counter, on a machine too noisy for timings: each case
//! runs a fixed amount of work, so `valgrind --tool=callgrind` counts the same instructions
//! every time (docs/BENCHMARKS.md). Build it on two commits and compare:
//!
//! ```sh
//! cargo build --release -p omnitrack-bench --example count
//! valgrind --tool=callgrind --callgrind-out-file=/dev/null target/release/examples/count derivatives
//! ```
//!
//! Cases: `derivatives`, `evaluate` (the slipping plant at the Fig. 7 cruise, 100,000 times),
//! `update` (the slip-aware controller's update with its μ estimate, 100,000 times), `fig7`
//! (the Fig. 7 run, 4 s), `fig7-slip-aware`, `fig5` (one run each).

use nalgebra::{SVector, Vector3};
use omnitrack_core::{Circle, Estimate, HeadingMode, ModelVariant, RobotParams, Trajectory, VoltageLimit, WheelLayout};
use omnitrack_sim::Plant;
use std::hint::black_box;

fn slip_aware() -> omnitrack_core::SlipAware<f64, 4> {
    let lay = WheelLayout::symmetric(0.2125, core::f64::consts::FRAC_PI_4).unwrap();
    let traction = omnitrack_core::TractionModel {
        floor_mu: 1.5,
        cog_height_m: 0.12,
        gravity_m_s2: 9.81,
        roller_grip_ratio: 1.0,
        slip_threshold_m_s: 0.05,
        slip_speed_m_s: 0.05,
        slip_law: omnitrack_core::SlipLaw::Tanh,
        estimate_mu: true,
    };
    omnitrack_core::SlipAware::new(
        &RobotParams::paper(),
        &lay,
        ModelVariant::Consistent,
        omnitrack_core::SlipAwareGains::default_gains(),
        VoltageLimit::new(24.0, omnitrack_core::SaturationPolicy::Scale).unwrap(),
        Some(traction),
    )
    .unwrap()
}

fn main() {
    let what = std::env::args().nth(1).unwrap_or_default();
    let s = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    let omnitrack_sim::PlantSpec::Slipping { slip, terrain } = &s.plant else { unreachable!() };
    let p = omnitrack_sim::SlipPlant::<4>::new(s.robot.params, s.robot.layout::<4>().unwrap(), *slip, terrain.clone()).unwrap();
    let x = p.state(Vector3::new(1.0, 0.01, 0.02), Vector3::new(1.4, 0.02, 0.05));
    let u = SVector::<f64, 4>::new(-26.0, -25.0, 26.0, 25.5);
    match what.as_str() {
        "derivatives" => {
            for _ in 0..100_000 {
                black_box(p.derivatives(0.0, black_box(&x), black_box(&u)));
            }
        }
        "evaluate" => {
            for _ in 0..100_000 {
                black_box(p.evaluate(0.0, black_box(&x), black_box(&u)).derivative);
            }
        }
        "update" => {
            let mut c = slip_aware();
            let r = Circle::<f64>::paper(HeadingMode::Fixed(0.0)).sample(1.3);
            let est = Estimate { pose_world: Vector3::new(0.45, -0.2, 0.01), twist_body: Vector3::new(0.2, 0.33, -0.02) };
            let w = SVector::<f64, 4>::new(-3.5, -3.6, 3.5, 3.6);
            for _ in 0..100_000 {
                black_box(c.update(1e-3, black_box(&est), black_box(&r), black_box(Some(&w))));
            }
        }
        "fig7" => {
            let mut s = s.clone();
            s.duration_s = 4.0;
            black_box(s.time_runs(1).unwrap());
        }
        "fig7-slip-aware" => {
            black_box(omnitrack_sim::spec::presets::fig7_slip_aware().time_runs(1).unwrap());
        }
        "fig5" => {
            black_box(omnitrack_sim::spec::presets::fig5().time_runs(1).unwrap());
        }
        other => panic!("unknown case `{other}`: derivatives, evaluate, update, fig7, fig7-slip-aware or fig5"),
    }
}
