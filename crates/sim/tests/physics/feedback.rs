//! Feedback like the real robot's: odometry, its slip signal, and the fused estimate.

use nalgebra::{SVector, Vector3};
use omnitrack_core::{EkfConfig, ModelVariant, Odometry};
use omnitrack_sim::spec::presets::{fig5, fig7};
use omnitrack_sim::{
    ControlLaw, ControllerSpec, FeedbackSpec, GyroConfig, Patch, PlantSpec, PoseSensorConfig, RunOptions, Scenario, SegmentSpec,
    SensorConfig, Terrain, TrajectorySpec,
};

/// The shipped fused scenario's sensors without gyro bias and outliers (tests add them).
fn sensors(seed: u64) -> SensorConfig {
    let mut s = omnitrack_sim::sensing::spec::example_sensors(seed);
    s.gyro = s.gyro.map(|g| GyroConfig { bias_rad_s: 0.0, ..g });
    s.pose = s.pose.map(|p| PoseSensorConfig { outlier_probability: 0.0, outlier_m: 0.0, ..p });
    s
}

fn ekf() -> EkfConfig<f64> {
    omnitrack_sim::sensing::spec::example_ekf()
}

fn fused(mut s: Scenario, sensors: SensorConfig, ekf: EkfConfig<f64>) -> Scenario {
    s.feedback = FeedbackSpec::Fused { sensors, slip_threshold_m_s: 0.05, ekf, compensate_slip: false, estimate_odometry_scale: false };
    s
}

fn run(s: &Scenario) -> omnitrack_sim::RunResult {
    s.run(RunOptions { record_log: true, progress: None, ..Default::default() }).unwrap()
}

/// Odometry from the plant's true wheel spins (no encoder), against the true pose.
fn odometry_drift(s: &Scenario) -> (f64, f64) {
    let r = run(s);
    let lay = s.robot.layout::<4>().unwrap();
    let mut odo = Odometry::new(lay, s.robot.params.wheel_radius, 0.05, s.initial_pose_world).unwrap();
    let t = r.log.column("t").unwrap();
    let w: Vec<Vec<f64>> = (1..=4).map(|i| r.log.column(&format!("w{i}")).unwrap_or_default()).collect();
    let (x, y) = (r.log.column("x").unwrap(), r.log.column("y").unwrap());
    let mut worst: f64 = 0.0;
    let mut worst_signal: f64 = 0.0;
    for k in 1..t.len() {
        let speeds = SVector::<f64, 4>::from_fn(|i, _| w[i][k - 1]);
        let reading = odo.update(t[k] - t[k - 1], &speeds);
        worst_signal = worst_signal.max(reading.slip_signal_m_s);
        worst = worst.max((odo.pose_world().x - x[k]).hypot(odo.pose_world().y - y[k]));
    }
    (worst, worst_signal)
}

fn slipping(mut s: Scenario, terrain: Terrain) -> Scenario {
    s.plant = PlantSpec::Slipping { slip: omnitrack_sim::SlipParams::default(), terrain };
    s.timing = fig7(ModelVariant::Consistent).timing;
    s
}

#[test]
fn odometry_from_gripping_wheels_is_exact_and_drifts_when_they_slip() {
    // Fig. 5 on the model plant (wheels that cannot slip), fed back through encoders and
    // odometry alone: exact but for the encoders' resolution
    let odometry_fig5 = |cpr: f64| {
        let mut s = fig5();
        let mut sens = sensors(0);
        sens.encoder.counts_per_motor_rev = cpr;
        sens.gyro = None;
        sens.pose = None;
        s.feedback = FeedbackSpec::Odometry { sensors: sens, slip_threshold_m_s: 0.05, compensate_slip: false };
        run(&s).summary
    };
    let fine = odometry_fig5(1e6);
    let coarse = odometry_fig5(512.0);
    eprintln!(
        "odometry pose error on the model plant: {:.2e} m (1e6 counts/rev), {:.2e} m (512)",
        fine.max_estimate_error_m, coarse.max_estimate_error_m
    );
    assert!(fine.max_estimate_error_m < 1e-5, "{}", fine.max_estimate_error_m);
    assert!(coarse.max_estimate_error_m < 1e-3, "{}", coarse.max_estimate_error_m);
    assert_eq!(fine.slip_flagged_fraction, 0.0);
    // Fig. 5 on the slipping plant: the wheels grip but for the few mm/s of slip the roller
    // drag and the centripetal force need; the residual stays far below the threshold
    let grip = slipping(fig5(), Terrain::default());
    let (drift_grip, signal_grip) = odometry_drift(&grip);
    // a launch with wheel 1 on ice: it spins, the body lags, odometry lies
    let mut launch =
        slipping(fig5(), Terrain { patches: vec![Patch { center_m: [0.15, 0.15], size_m: [0.2, 0.2], mu: 0.1 }], ..Default::default() });
    launch.trajectory = TrajectorySpec::Line(omnitrack_core::StraightLine::new(Vector3::zeros(), 0.0, 0.0, 0.0).unwrap());
    launch.initial_pose_world = Vector3::zeros();
    launch.duration_s = 0.5;
    launch.controller = ControllerSpec {
        law: ControlLaw::OpenLoop { segments: vec![SegmentSpec { at_s: 0.0, u_v: vec![-24.0, -24.0, 24.0, 24.0], ramp_s: 0.0 }] },
        limit: launch.controller.limit,
    };
    let (drift_slip, signal_slip) = odometry_drift(&launch);
    eprintln!(
        "odometry drift: gripping {drift_grip:.2e} m (signal {signal_grip:.2e} m/s); one wheel on ice {drift_slip:.3} m (signal {signal_slip:.3} m/s)"
    );
    assert!(drift_slip > 0.1, "{drift_slip}");
    assert!(drift_slip > 5.0 * drift_grip, "{drift_slip} vs {drift_grip}");
    // the slip signal: near zero while all wheels grip, over the 0.05 m/s threshold when one spins
    assert!(signal_grip < 0.01, "{signal_grip}");
    assert!(signal_slip > 0.05, "{signal_slip}");
}

#[test]
fn the_obstacle_hit_raises_the_slip_signal_over_its_threshold() {
    let s = fig7(ModelVariant::Consistent);
    let r = run(&s);
    let lay = s.robot.layout::<4>().unwrap();
    let odo = Odometry::new(lay, s.robot.params.wheel_radius, 0.05, Vector3::zeros()).unwrap();
    let t = r.log.column("t").unwrap();
    let w: Vec<Vec<f64>> = (1..=4).map(|i| r.log.column(&format!("w{i}")).unwrap()).collect();
    let (mut before, mut during): (f64, f64) = (0.0, 0.0);
    for k in 0..t.len() {
        let sig = odo.measure(&SVector::<f64, 4>::from_fn(|i, _| w[i][k])).slip_signal_m_s;
        if t[k] < 1.9 {
            before = before.max(sig);
        } else if t[k] < 2.6 {
            during = during.max(sig);
        }
    }
    eprintln!("slip signal before the obstacle {before:.4} m/s, during {during:.3} m/s");
    assert!(before < 0.05 && during > 0.05, "{before} {during}");
}

/// Average NEES of the fused estimate over `seeds` runs of Fig. 5 on the model plant, at
/// the samples `at`.
fn average_nees(seeds: u64, at: &[usize]) -> Vec<f64> {
    let mut sums = vec![0.0; at.len()];
    for seed in 0..seeds {
        // noise the filter knows exactly: a white-noise gyro (no bias), a Gaussian pose
        // sensor, fine encoders; the filter told the truth about them
        let mut sens = sensors(seed);
        sens.encoder.counts_per_motor_rev = 1e6;
        sens.pose = sens.pose.map(|p| PoseSensorConfig { dropout: 0.0, ..p });
        let cfg = EkfConfig {
            twist_sigma: Vector3::new(1e-5, 1e-5, 0.002),
            twist_sigma_per_speed: Vector3::zeros(),
            max_consecutive_rejections: 0,
            gate_chi2: 1e9,
            ..ekf()
        };
        let s = fused(fig5(), sens, cfg);
        let mut nees = vec![0.0; at.len()];
        let mut k = 0usize;
        let mut obs = |smp: &omnitrack_sim::Sample<'_, 4>| {
            if let Some(j) = at.iter().position(|&a| a == k) {
                let p = smp.feedback.covariance.unwrap();
                let mut e = smp.estimate.pose_world - smp.pose_world;
                e.z = omnitrack_core::wrap_angle(e.z);
                nees[j] = (e.transpose() * p.try_inverse().unwrap() * e)[(0, 0)];
            }
            k += 1;
        };
        let plant = omnitrack_sim::ModelPlant::new(s.robot.model::<4>(ModelVariant::Consistent).unwrap());
        let mut ctlc = omnitrack_core::Ctlc::new(
            s.robot.model::<4>(ModelVariant::Consistent).unwrap(),
            omnitrack_core::CtlcGains::paper(),
            s.controller.limit,
        )
        .unwrap();
        let FeedbackSpec::Fused { .. } = &s.feedback else { unreachable!() };
        // the filter starts from an error drawn from its own prior, P0 = (1 mm, 1 mm, 1 mrad)²
        let mut rng = omnitrack_sim::Rng::new(1000 + seed);
        let start = s.initial_pose_world + Vector3::new(rng.normal(), rng.normal(), rng.normal()) * 1e-3;
        let mut fb = omnitrack_sim::Sensed::<4>::new(&s.feedback, s.robot.layout::<4>().unwrap(), 0.08, 14.0, start).unwrap();
        let x0 = omnitrack_sim::ModelPlant::<4>::state(s.initial_pose_world, s.initial_twist_body);
        omnitrack_sim::run::closed_loop::simulate_with(&plant, &mut ctlc, &mut fb, &s.trajectory, x0, s.duration_s, s.timing, &mut obs)
            .unwrap();
        for j in 0..at.len() {
            sums[j] += nees[j];
        }
    }
    sums.iter().map(|v| v / seeds as f64).collect()
}

#[test]
fn the_fused_estimate_is_consistent_on_the_model_plant() {
    // 100 seeds, 3 degrees of freedom: the average NEES lies in [χ²₃₀₀(0.025), χ²₃₀₀(0.975)] / 100
    // = [2.53, 3.50] with 95 % probability at each instant if the filter is consistent
    let at = [2017, 5003, 8011];
    let nees = average_nees(100, &at);
    eprintln!("average NEES at t = 2.0, 5.0, 8.0 s: {nees:?}");
    for v in &nees {
        assert!(*v > 2.53 && *v < 3.50, "{nees:?}");
    }
}

#[test]
fn latency_compensation_measurably_reduces_the_estimate_error() {
    let with = run(&fused(fig5(), sensors(3), ekf())).summary;
    let without = run(&fused(fig5(), sensors(3), EkfConfig { compensate_latency: false, ..ekf() })).summary;
    eprintln!(
        "rms estimate error: with compensation {:.3} mm, without {:.3} mm",
        with.rms_estimate_error_m * 1e3,
        without.rms_estimate_error_m * 1e3
    );
    assert!(with.rms_estimate_error_m < 0.8 * without.rms_estimate_error_m);
}

#[test]
fn outliers_do_not_pull_the_estimate() {
    let mut noisy = sensors(5);
    noisy.pose = noisy.pose.map(|p| PoseSensorConfig { outlier_probability: 0.05, outlier_m: 0.5, ..p });
    let r = run(&fused(fig5(), noisy, ekf()));
    let gated = r.summary;
    let ungated = run(&fused(fig5(), noisy, EkfConfig { gate_chi2: 1e12, max_consecutive_rejections: 0, ..ekf() })).summary;
    let clean = run(&fused(fig5(), sensors(5), ekf())).summary;
    eprintln!(
        "max estimate error: clean {:.2} mm, 5 % outliers gated {:.2} mm, ungated {:.2} mm",
        clean.max_estimate_error_m * 1e3,
        gated.max_estimate_error_m * 1e3,
        ungated.max_estimate_error_m * 1e3
    );
    assert!(gated.max_estimate_error_m < 2.0 * clean.max_estimate_error_m + 1e-3);
    assert!(ungated.max_estimate_error_m > 3.0 * gated.max_estimate_error_m);
}

#[test]
fn fused_feedback_tracks_nearly_as_well_as_the_truth() {
    let truth = run(&fig5()).summary;
    let f = run(&fused(fig5(), sensors(1), ekf())).summary;
    eprintln!("Fig. 5 rms tracking error: truth {:.3} mm, fused {:.3} mm", truth.rms_position_error_m * 1e3, f.rms_position_error_m * 1e3);
    assert!(f.rms_position_error_m < 1.5 * truth.rms_position_error_m);
    assert!(f.final_position_error_m < 1e-2);
}
