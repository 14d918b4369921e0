//! Fig. 5 of the paper at 1 kHz with the 24 V limit: it tracks the circle, and its figures
//! stay what they were when this test was written (a golden summary).

use omnitrack_sim::spec::presets::fig5;
use omnitrack_sim::{RunOptions, Scenario};

fn run(s: &Scenario) -> omnitrack_sim::RunResult {
    s.run(RunOptions { record_log: true, progress: None, ..Default::default() }).unwrap()
}

#[test]
fn fig5_tracks_the_circle_and_pins_its_summary() {
    let r = run(&fig5());
    let s = r.summary;
    eprintln!("{s:#?}");
    assert_eq!(s.samples, 10_001);
    assert_eq!(r.log.len(), 10_001);
    // golden figures (tolerance far below any change of the model, controller or loop)
    let pins = [
        ("max_position_error_m", s.max_position_error_m, 3.139982506994574e-2),
        ("rms_position_error_m", s.rms_position_error_m, 5.03204058411347e-3),
        ("final_position_error_m", s.final_position_error_m, 5.1881580502769626e-5),
        ("max_heading_error_rad", s.max_heading_error_rad, 0.0),
        ("max_speed_error_m_s", s.max_speed_error_m_s, 0.4),
        ("peak_voltage_v", s.peak_voltage_v, 10.679209344372063),
    ];
    for (name, got, want) in pins {
        assert!((got - want).abs() <= 1e-9 * want.abs() + 1e-12, "{name}: {got:e} vs pinned {want:e}");
    }
    // the circle asks for 0.4 m/s at t = 0 and the robot is at rest: the voltages stay
    // well inside 24 V, so the limit never acts
    assert_eq!(s.saturated_fraction, 0.0);
    // it tracks: once the initial velocity error has decayed, within 0.2 mm of the circle
    let (t, ex, ey) = (r.log.column("t").unwrap(), r.log.column("ex").unwrap(), r.log.column("ey").unwrap());
    let late = t.iter().zip(ex.iter().zip(&ey)).filter(|(t, _)| **t >= 3.0).map(|(_, (x, y))| x.hypot(*y)).fold(0.0, f64::max);
    assert!(late < 2e-4, "position error after 3 s: {late} m");
    // and the path is a circle of radius 0.5 m about the origin
    let (x, y) = (r.log.column("x").unwrap(), r.log.column("y").unwrap());
    for i in (3000..x.len()).step_by(250) {
        assert!((x[i].hypot(y[i]) - 0.5).abs() < 2e-4, "radius at row {i}");
    }
}

#[test]
fn sampled_loop_converges_to_the_continuous_controller_as_the_period_shrinks() {
    // the ZOH costs accuracy of order T: the gap to the continuous loop shrinks with T
    let base = fig5();
    let figure = |timing| {
        let mut s = base.clone();
        s.timing = timing;
        run(&s).summary.max_position_error_m
    };
    let cont = figure(omnitrack_sim::ControlTiming::Continuous { step_s: 1e-4 });
    let gaps: Vec<f64> = [4e-3, 2e-3, 1e-3]
        .iter()
        .map(|&p| {
            (figure(omnitrack_sim::ControlTiming::Sampled { period_s: p, substeps: 1, integrator: omnitrack_sim::Integrator::Rk4 }) - cont)
                .abs()
        })
        .collect();
    eprintln!("gap to continuous at 4, 2, 1 ms: {gaps:?}");
    assert!(gaps[0] > gaps[1] && gaps[1] > gaps[2], "{gaps:?}");
    assert!(gaps[2] < 1e-3, "{gaps:?}");
}

#[test]
fn supply_check_refuses_a_circle_the_motors_cannot_follow() {
    let mut s = fig5();
    s.trajectory = omnitrack_sim::TrajectorySpec::Circle(
        omnitrack_core::Circle::new([0.0, 0.0], 0.5, 3.0, omnitrack_core::HeadingMode::Fixed(0.0)).unwrap(),
    );
    let err = s.run(RunOptions::default()).unwrap_err();
    let msg = err.to_string();
    assert!(msg.contains("cannot be followed") && msg.contains("24.00 V"), "{msg}");
    s.supply_check = omnitrack_sim::SupplyCheck::Warn;
    let r = s.run(RunOptions::default()).unwrap();
    assert!(r.warnings.iter().any(|w| w.contains("cannot be followed")), "{:?}", r.warnings);
    assert!(r.summary.saturated_fraction > 0.0);
}

#[test]
fn a_controller_with_a_wrong_model_leaves_eq_20_and_still_tracks() {
    // model mismatch is one line: the controller's own robot is 20 % heavier than the plant
    let matched = run(&fig5());
    let mut s = fig5();
    let mut heavy = omnitrack_sim::RobotSpec::paper();
    heavy.params.mass *= 1.2;
    if let omnitrack_sim::ControlLaw::Ctlc { robot, .. } = &mut s.controller.law {
        *robot = Some(Box::new(heavy));
    }
    let mismatched = run(&s);
    let (xa, xb) = (matched.log.column("ex").unwrap(), mismatched.log.column("ex").unwrap());
    let gap = xa.iter().zip(&xb).map(|(a, b)| (a - b).abs()).fold(0.0, f64::max);
    eprintln!(
        "largest e_x difference {:.3} mm; rms position error matched {:.3} mm, mass +20 % in the controller {:.3} mm",
        gap * 1e3,
        matched.summary.rms_position_error_m * 1e3,
        mismatched.summary.rms_position_error_m * 1e3
    );
    // the error no longer follows the matched (eq. 20) response ...
    assert!(gap > 1e-3, "{gap}");
    // ... but the loop still tracks the circle
    eprintln!("final position error with the mismatch: {:.3} mm", mismatched.summary.final_position_error_m * 1e3);
    assert!(mismatched.summary.final_position_error_m < 5e-3);
}

/// The streamed CSV is every sample, exactly; the log kept in memory is every k-th and the
/// last: memory bounded, nothing lost on disk.
#[test]
fn the_streamed_log_has_every_sample_and_the_kept_one_every_kth() {
    let mut s = fig5();
    s.duration_s = 1.0;
    let full = run(&s).log;
    let mut csv = Vec::new();
    let kept = s.run(RunOptions { record_log: true, log_stride: 7, stream_csv: Some(&mut csv), ..Default::default() }).unwrap().log;
    let text = String::from_utf8(csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(lines.next().unwrap().split(',').collect::<Vec<_>>(), full.columns().iter().map(String::as_str).collect::<Vec<_>>());
    let mut n = 0;
    for (i, line) in lines.enumerate() {
        let row: Vec<f64> = line.split(',').map(|v| v.parse().unwrap()).collect();
        let want = full.row(i);
        assert!(row.iter().zip(want).all(|(a, b)| a.to_bits() == b.to_bits() || a.is_nan() && b.is_nan()), "row {i}");
        n += 1;
    }
    assert_eq!(n, full.len());
    let want: Vec<usize> = (0..full.len()).filter(|i| i % 7 == 0 || *i == full.len() - 1).collect();
    assert_eq!(kept.len(), want.len());
    for (j, i) in want.iter().enumerate() {
        assert_eq!(kept.row(j), full.row(*i));
    }
}
