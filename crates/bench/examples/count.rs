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
use omnitrack_bench::fixtures::{fig7_plant, slip_aware};
use omnitrack_core::{Circle, Estimate, HeadingMode, ModelVariant, Trajectory};
use omnitrack_sim::Plant;
use std::hint::black_box;

fn main() {
    let what = std::env::args().nth(1).unwrap_or_default();
    let s = omnitrack_sim::spec::presets::fig7(ModelVariant::Consistent);
    let (p, x, u) = fig7_plant();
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
            let mut c = slip_aware::<f64>(true);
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
