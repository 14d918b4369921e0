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
//! (the Fig. 7 run, 4 s), `fig7-slip-aware`, `fig5` (one run each); `fig5-loop`, `fig5-onboard`,
//! `fig5-bare` and `fig5-c` (the Fig. 5 loops of `hot_paths.rs`: `simulate`, through the onboard
//! period, bare, and the C loop; a second argument runs each that many times, so that the
//! difference of two counts is the loop's alone), `fig5-batch` (one Fig. 5 run as `omnitrack
//! batch` makes it, likewise), `timescale` and `timescale-polyline`
//! (a 100-point time-scaling of the circle and of the polyline of `benches/planning.rs`),
//! `p2p-rest` and `p2p-moving` (its shipped move planned from rest and from a moving start);
//! these four likewise.

use nalgebra::{SVector, Vector3};
use omnitrack_bench::fixtures::{fig7_plant, planning_set, slip_aware};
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
        "fig5-loop" | "fig5-c" | "fig5-bare" | "fig5-onboard" => {
            // the Fig. 5 closed loop as `hot_paths`' `fig5_closed_loop_10s_1khz` times it, or
            // the C loop beside it: `reps` runs each (set-up counted once)
            let reps = reps();
            let s = omnitrack_sim::spec::presets::fig5();
            let model = s.robot.model::<4>(ModelVariant::Consistent).unwrap();
            if what == "fig5-bare" || what == "fig5-onboard" {
                use omnitrack_core::onboard::{Input, Limits, Wheels};
                use omnitrack_sim::Plant as _;
                let plant = omnitrack_sim::ModelPlant::new(model.clone());
                let c = omnitrack_core::Ctlc::new(model, omnitrack_core::CtlcGains::paper(), s.controller.limit).unwrap();
                let x0 = omnitrack_sim::ModelPlant::<4>::state(s.initial_pose_world, s.initial_twist_body);
                let steps = (s.duration_s / 1e-3).round() as usize;
                for _ in 0..reps {
                    let mut onboard = omnitrack_core::Onboard::<f64, _, _, 4, 1>::new(None, c.clone(), &s.trajectory, Limits::unchecked());
                    let (mut x, mut worst) = (x0, 0.0f64);
                    for k in 0..=steps {
                        let t = k as f64 * 1e-3;
                        let est = Estimate { pose_world: plant.pose_world(&x), twist_body: plant.twist_body(&x) };
                        let u = if what == "fig5-bare" {
                            let cmd = c.update(&est, &s.trajectory.sample(t));
                            worst = worst.max(cmd.error_world.x * cmd.error_world.x + cmd.error_world.y * cmd.error_world.y);
                            cmd.u
                        } else {
                            let input = Input {
                                t_s: t,
                                wheels: Wheels::Speeds(plant.wheel_speeds(&x)),
                                gyro_rad_s: None,
                                poses: &[],
                                state: Some(est),
                            };
                            let out = onboard.period(&input);
                            let Some(cmd) = out.command.as_ref() else { break };
                            worst = worst.max(cmd.error_world.x * cmd.error_world.x + cmd.error_world.y * cmd.error_world.y);
                            cmd.u
                        };
                        x = plant.step(t, &x, &u, 1e-3);
                    }
                    black_box((x, worst));
                }
            } else if what == "fig5-c" {
                let c = omnitrack_baseline::Fig5C::new(&model, &omnitrack_core::CtlcGains::paper(), 24.0, 0.5, 0.8, 1e-3, 10.0);
                for _ in 0..reps {
                    black_box(c.run());
                }
            } else {
                let plant = omnitrack_sim::ModelPlant::new(model.clone());
                let mut c = omnitrack_core::Ctlc::new(model, omnitrack_core::CtlcGains::paper(), s.controller.limit).unwrap();
                let x0 = omnitrack_sim::ModelPlant::<4>::state(s.initial_pose_world, s.initial_twist_body);
                for _ in 0..reps {
                    let mut summary = omnitrack_sim::SummaryAccumulator::new();
                    let out = omnitrack_sim::simulate(&plant, &mut c, &s.trajectory, x0, s.duration_s, s.timing, &mut summary).unwrap();
                    black_box((out, summary.summary()));
                }
            }
        }
        "fig5-batch" => {
            // one Fig. 5 run as `omnitrack batch` makes it (hot_paths' `fig5_batch_run`): loaded
            // from memory, built, the supply check (shared), the loop, the summary's map
            let reps = reps();
            let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios/fig5.toml");
            let files = omnitrack_cli::config::overrides::ScenarioFiles::read(&path).unwrap();
            let checked = omnitrack_sim::SupplyCache::new();
            for _ in 0..reps {
                let out = omnitrack_cli::batch::run_one_checked(&files, &[], &checked);
                assert!(matches!(out, omnitrack_cli::batch::Outcome::Done(_)));
                black_box(out);
            }
        }
        "p2p-rest" | "p2p-moving" => {
            // the planning benchmarks' shipped move, from rest and from 0.5 m/s across it
            use omnitrack_core::plan::PointToPoint;
            use omnitrack_core::plan::point_to_point::State;
            let reps = reps();
            let set = planning_set();
            let twist = if what == "p2p-rest" { Vector3::zeros() } else { Vector3::new(0.3, -0.4, 0.0) };
            let start = State { pose: Vector3::zeros(), twist };
            let goal = State::at_rest(Vector3::new(1.2, 0.9, core::f64::consts::FRAC_PI_2));
            for _ in 0..reps {
                black_box(PointToPoint::plan(&set, black_box(&start), &goal).unwrap().duration_s());
            }
        }
        "timescale" | "timescale-polyline" => {
            use omnitrack_core::plan::path::{CirclePath, Headed, Heading, Spline};
            use omnitrack_core::plan::{Ends, Timed};
            let reps = reps();
            let set = planning_set();
            if what == "timescale" {
                let c = Headed::new(CirclePath::new([0.0, 0.5], 0.5, 1.0).unwrap(), Heading::AlongPath(0.0));
                for _ in 0..reps {
                    black_box(Timed::<_, f64, 100>::fastest(&set, black_box(c), Ends::rest_to_rest()).unwrap().duration_s());
                }
            } else {
                let pts = [[0.0, 0.0], [1.0, 0.3], [1.6, 1.2], [0.8, 1.8], [0.0, 1.2], [-0.5, 0.4]];
                let p = Headed::new(Spline::new(&pts, None).unwrap(), Heading::AlongPath(0.0));
                for _ in 0..reps {
                    black_box(Timed::<_, f64, 100>::fastest(&set, black_box(p), Ends::rest_to_rest()).unwrap().duration_s());
                }
            }
        }
        other => {
            panic!(
                "unknown case `{other}`: derivatives, evaluate, update, fig7, fig7-slip-aware, fig5, timescale, timescale-polyline, p2p-rest or p2p-moving"
            )
        }
    }
}

/// The runs a case makes: the second argument, 1 when there is none.
fn reps() -> usize {
    std::env::args().nth(2).and_then(|r| r.parse().ok()).unwrap_or(1)
}
