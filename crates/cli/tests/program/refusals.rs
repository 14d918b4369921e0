//! Bad input gets a clear error: robot files, scenarios, feedback, disturbances and
//! controllers with one thing wrong, each refused with the field and its range named, never a
//! panic or a silent NaN.

use super::runs::{text, tmp};
use super::{bin, repo};

/// A robot file with one edit, run through `omnitrack model`: must fail cleanly, naming `key`.
fn bad_robot(name: &str, from: &str, to: &str, key: &str) {
    let good = std::fs::read_to_string(repo().join("configs/robots/paper.toml")).unwrap();
    assert!(good.contains(from), "test edit `{from}` must apply");
    let dir = tmp(name);
    let path = dir.join("robot.toml");
    std::fs::write(&path, good.replacen(from, to, 1)).unwrap();
    let o = bin().arg("model").arg(&path).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{name}: {se}");
    assert!(!se.contains("panicked"), "{name}: {se}");
    assert!(se.contains("robot.toml") && se.contains(key), "{name}: message must name file and `{key}`: {se}");
}

#[test]
fn negative_mass_is_a_clear_error() {
    bad_robot("neg-mass", "mass_kg = 20.0", "mass_kg = -20.0", "body.mass_kg = -20: must be a finite number > 0");
}

#[test]
fn zero_wheel_radius_is_a_clear_error() {
    bad_robot("zero-radius", "radius_m = 0.08", "radius_m = 0.0", "wheels.radius_m = 0: must be a finite number > 0");
}

#[test]
fn unknown_field_is_a_clear_error() {
    bad_robot("unknown", "mass_kg = 20.0", "mass_kg = 20.0\nmas_kg = 3.0", "unknown field `mas_kg`");
}

#[test]
fn missing_field_is_a_clear_error() {
    bad_robot("missing", "inertia_kg_m2 = 0.301", "", "missing field `inertia_kg_m2`");
}

#[test]
fn text_where_a_number_belongs_is_a_clear_error() {
    bad_robot("text", "gear_ratio = 14.0", "gear_ratio = \"fourteen\"", "motor.gear_ratio: invalid type: string");
}

#[test]
fn nan_is_a_clear_error() {
    bad_robot("nan", "mu_f = 0.21", "mu_f = nan", "friction.mu_f = NaN");
}

#[test]
fn bad_contact_parameters_are_clear_errors() {
    bad_robot("contact-mu", "floor_mu = 1.5", "floor_mu = -1.5", "contact.floor_mu = -1.5: must be a finite number in [0.001, 10]");
    bad_robot("contact-vs", "slip_speed_m_s = 0.05", "slip_speed_m_s = 0.0", "contact.slip_speed_m_s = 0");
    bad_robot("contact-law", "slip_law = \"tanh\"", "slip_law = \"pacejka\"", "contact.slip_law: unknown variant `pacejka`");
}

#[test]
fn degenerate_layout_is_a_clear_error() {
    // four wheels all driving radially: nothing can turn the robot
    let custom = "layout = \"custom\"\n\
        [[wheels.wheel]]\nx_m = 0.2\ny_m = 0.0\ndrive_angle_deg = 0.0\n\
        [[wheels.wheel]]\nx_m = 0.0\ny_m = 0.2\ndrive_angle_deg = 90.0\n\
        [[wheels.wheel]]\nx_m = -0.2\ny_m = 0.0\ndrive_angle_deg = 180.0\n\
        [[wheels.wheel]]\nx_m = 0.0\ny_m = -0.2\ndrive_angle_deg = 270.0\n";
    let good = std::fs::read_to_string(repo().join("configs/robots/paper.toml")).unwrap();
    let start = good.find("layout = ").unwrap();
    let end = good.find("[motor]").unwrap();
    let dir = tmp("degenerate");
    let path = dir.join("robot.toml");
    std::fs::write(&path, format!("{}{}\n{}", &good[..start], custom, &good[end..])).unwrap();
    let o = bin().arg("model").arg(&path).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{se}");
    assert!(se.contains("robot.toml: wheels: wheel layout cannot produce all three motions"), "names the file: {se}");
    assert!(se.contains("(0.000, 0.000, 1.000)"), "names rotation as the missing motion: {se}");
    assert_eq!(se.matches("cannot produce all three motions").count(), 1, "said once: {se}");
}

/// The shipped Fig. 5 scenario with one edit, run through `omnitrack run`.
fn bad_scenario(name: &str, from: &str, to: &str, key: &str) {
    bad_scenario_file("fig5.toml", name, from, to, key);
}

#[test]
fn bad_scenarios_are_clear_errors() {
    bad_scenario("period", "period_s = 0.001", "period_s = -0.001", "controller.period_s = -0.001");
    bad_scenario("variant", "model = \"consistent\"         #", "model = \"slippy\" #", "controller.model: unknown variant `slippy`");
    bad_scenario("gain", "kp = [42.5, 36.3, 28.7]", "kp = [42.5, 0.0, 28.7]", "controller.kp[1] = 0");
    bad_scenario("radius", "radius_m = 0.5", "radius_m = -0.5", "trajectory.radius_m = -0.5");
    bad_scenario("robotfile", "robot = \"../robots/paper.toml\"", "robot = \"../robots/nope.toml\"", "nope.toml: cannot read");
    bad_scenario("kind", "kind = \"circle\"", "kind = \"spiral\"", "unknown variant `spiral`");
    bad_scenario("duration", "duration_s = 10.0", "duration_s = nan", "duration_s = NaN");
    bad_scenario("limit", "voltage_limit_v = 24.0", "voltage_limit_v = -24.0", "controller.voltage_limit_v = -24");
    bad_scenario("supply", "angular_rate_rad_s = 0.8", "angular_rate_rad_s = 4.0", "cannot be followed");
    // arrays are exactly as long as they should be, numbers all through
    bad_scenario(
        "kp-long",
        "kp = [42.5, 36.3, 28.7]",
        "kp = [42.5, 36.3, 28.7, 5.0]",
        "controller.kp: invalid length 4, expected an array of 3 numbers",
    );
    bad_scenario(
        "kp-banana",
        "kp = [42.5, 36.3, 28.7]",
        "kp = [42.5, 36.3, 28.7, \"banana\", {x = 1}]",
        "controller.kp[3]: invalid type: string \"banana\"",
    );
    // a robot somewhere on a floor, moving as robots move
    bad_scenario(
        "pose-far",
        "pose = [0.0, -0.5, 0.0]",
        "pose = [1e300, -0.5, 0.0]",
        "initial.pose[0] = 1e300: must be a finite number in [-1e5, 1e5] (m)",
    );
    bad_scenario(
        "twist-fast",
        "twist_body = [0.0, 0.0, 0.0]",
        "twist_body = [0.0, 0.0, 1e4]",
        "initial.twist_body[2] = 10000: must be a finite number in [-1000, 1000] (rad/s)",
    );
}

#[test]
fn unknown_command_and_missing_file_do_not_panic() {
    let o = bin().arg("fly").output().unwrap();
    assert_eq!(o.status.code(), Some(2));
    let o = bin().args(["run", "/nonexistent/s.toml", "--out", "/tmp/x"]).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(se.contains("/nonexistent/s.toml: cannot read"), "{se}");
}

/// Finding 15: `model` with `mu_t = 1e308` printed E as inf (JSON null) and exited 0.
#[test]
fn a_model_that_overflows_is_refused_not_printed_as_inf() {
    let text_in = std::fs::read_to_string(repo().join("configs/robots/paper.toml")).unwrap();
    let dir = tmp("model-overflow");
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("robot.toml");
    std::fs::write(&path, text_in.replace("mu_t = 0.38", "mu_t = 1e308")).unwrap();
    for json in [false, true] {
        let o = bin().arg("model").arg(&path).args(if json { &["--json"][..] } else { &[][..] }).output().unwrap();
        let (so, se) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{so}{se}");
        assert!(se.contains("its E matrix has an entry of inf") && so.is_empty(), "{se}");
    }
}

#[test]
fn bad_feedback_configs_are_clear_errors() {
    bad_scenario_file(
        "fig5_fused.toml",
        "dropout",
        "dropout = 0.05",
        "dropout = 1.5",
        "feedback.pose.dropout = 1.5: must be a finite number in [0, 1]",
    );
    bad_scenario_file("fig5_fused.toml", "no-pose", "[feedback.pose]", "[feedback.camera]", "unknown field `camera`");
    bad_scenario_file(
        "fig5_fused.toml",
        "odometry-pose",
        "kind = \"fused\"",
        "kind = \"odometry\"",
        "unknown field `estimator`, expected one of `seed`, `slip_threshold_m_s`, `compensate_slip`, `encoder`, `gyro` (with kind = \"odometry\")",
    );
    bad_scenario_file(
        "fig5_fused.toml",
        "truth-sensors",
        "kind = \"fused\"",
        "kind = \"truth\"",
        "feedback: unknown field `encoder`, there are no fields (with kind = \"truth\")",
    );
    bad_scenario_file(
        "fig5_fused.toml",
        "cpr",
        "counts_per_motor_rev = 512",
        "counts_per_motor_rev = 0",
        "feedback.encoder.counts_per_motor_rev = 0",
    );
    bad_scenario_file(
        "fig5_fused.toml",
        "continuous",
        "period_s = 0.001",
        "period_s = 0.001\ntiming = \"continuous\"",
        "a continuous controller needs kind = \"truth\"",
    );
    bad_scenario_file(
        "fig5_fused.toml",
        "inflation",
        "slip_inflation = 100.0",
        "slip_inflation = 0.5",
        "feedback.estimator.slip_inflation = 0.5",
    );
}

#[test]
fn fig7_at_24_v_is_refused_before_it_runs() {
    // MODEL.md section 6: the consistent model tops out at 1.394 m/s at 24 V
    bad_scenario_file("fig7.toml", "fig7-24v", "voltage_limit_v = 36.0", "voltage_limit_v = 24.0", "tops out at 1.394 m/s");
}

#[test]
fn bad_disturbances_are_clear_errors() {
    bad_scenario_file("fig7.toml", "neg-height", "height_m = 0.01", "height_m = -0.01", "obstacle[0].height_m = -0.01");
    bad_scenario_file(
        "fig7.toml",
        "tall",
        "height_m = 0.01",
        "height_m = 0.2",
        "obstacle[0].height_m = 0.2: must be a finite number in [1e-6, 0.04]",
    );
    bad_scenario_file("fig7.toml", "far", "center_m = [2.005, 0.150]", "center_m = [2.0e6, 0.150]", "obstacle[0].center_m = 2e6");
    bad_scenario_file(
        "line_push.toml",
        "patch-mu",
        "size_m = [1.0, 2.0]\nmu = 0.4",
        "size_m = [1.0, 2.0]\nmu = -0.4",
        "patch[0].mu = -0.4",
    );
    bad_scenario_file(
        "line_push.toml",
        "push",
        "impulse_world_n_s = [0.0, 6.0]",
        "force_world_n = [0.0, 1.0]\nimpulse_world_n_s = [0.0, 6.0]",
        "push[0]: give either",
    );
    bad_scenario_file(
        "line_push.toml",
        "model-with-push",
        "kind = \"slipping\"",
        "kind = \"model\"\nmodel = \"consistent\"",
        "need the slipping plant",
    );
    bad_scenario_file(
        "launch_open_loop.toml",
        "segment",
        "u_v = [-24.0, -24.0, 24.0, 24.0]",
        "u_v = [-24.0, 24.0]",
        "controller.segment[0].u_v: 2 voltages given for a robot with 4 wheels",
    );
}

/// A shipped scenario with one edit, run through `omnitrack run`: must fail cleanly, naming `key`.
pub(crate) fn bad_scenario_file(file: &str, name: &str, from: &str, to: &str, key: &str) {
    bad_scenario_edits(file, name, &[(from, to)], key);
}

/// [`bad_scenario_file`] with several edits.
pub(crate) fn bad_scenario_edits(file: &str, name: &str, edits: &[(&str, &str)], key: &str) {
    let mut edited = std::fs::read_to_string(repo().join("configs/scenarios").join(file)).unwrap();
    for (from, to) in edits {
        assert!(edited.contains(from), "test edit `{from}` must apply to {file}");
        edited = edited.replacen(from, to, 1);
    }
    let dir = tmp(&format!("bad-{name}"));
    let robots = repo().join("configs/robots").canonicalize().unwrap();
    let edited = edited.replace("\"../robots/", &format!("\"{}/", robots.display()));
    let path = dir.join("scenario.toml");
    std::fs::write(&path, edited).unwrap();
    let o = bin().arg("run").arg(&path).arg("--out").arg(dir.join("out")).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{name}: {se}");
    assert!(!se.contains("panicked"), "{name}: {se}");
    assert!(se.contains(key), "{name}: message must name `{key}`: {se}");
    assert!(!dir.join("out").join("log.csv").exists(), "{name}: nothing written on error");
}

#[test]
fn bad_slip_aware_configs_are_clear_errors() {
    bad_scenario_file(
        "fig5_slip_aware.toml",
        "sa-beta",
        "observer_bandwidth_rad_s = 60.0",
        "observer_bandwidth_rad_s = 900.0",
        "controller.observer_bandwidth_rad_s = 900: must be a finite number in [0, 500]",
    );
    bad_scenario_file("fig5_slip_aware.toml", "sa-ki", "ki = [0.0, 0.0, 0.0]", "ki = [0.0, -1.0, 0.0]", "controller.ki[1] = -1");
    bad_scenario_file("fig5_slip_aware.toml", "sa-kind", "kind = \"slip-aware\"", "kind = \"ctlc\"", "belong to kind = \"slip-aware\"");
    bad_scenario_file(
        "fig5_slip_aware.toml",
        "sa-continuous",
        "period_s = 0.001",
        "period_s = 0.001\ntiming = \"continuous\"",
        "feedback: a continuous controller needs kind = \"truth\"",
    );
    bad_scenario_file(
        "fig7_slip_aware.toml",
        "sa-slip-threshold",
        "slip_threshold_m_s = 0.05 ",
        "slip_threshold_m_s = 0.0 ",
        "controller.slip_threshold_m_s = 0",
    );
}

#[test]
fn a_scenario_given_for_a_robot_and_a_robot_for_a_scenario_are_named_as_such() {
    let o = bin().arg("model").arg(repo().join("configs/scenarios/fig5.toml")).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{se}");
    assert!(se.contains("this is a scenario file") && se.contains("a robot file is expected"), "{se}");
    let dir = tmp("robot-as-scenario");
    let o = bin().arg("run").arg(repo().join("configs/robots/paper.toml")).arg("--out").arg(dir.join("out")).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{se}");
    assert!(se.contains("this is a robot file") && se.contains("a scenario file is expected"), "{se}");
}

#[test]
fn an_unstable_loop_stops_with_a_message_and_a_nonzero_exit() {
    // a 4 s control period on Fig. 5 used to run to the end and report a 1.4e18 m error with
    // exit 0. Its RK4 step is 220 times the plant's fastest time constant: refused before the run
    bad_scenario_file("fig5.toml", "period-4", "period_s = 0.001", "period_s = 4.0", "is unstable on this plant");
    // semi-implicit Euler takes the slipping plant's body explicitly: 50 ms steps against its
    // 3.4 ms time constant are refused the same way
    bad_scenario_edits(
        "fig7.toml",
        "semi-implicit-long",
        &[
            ("period_s = 0.001", "period_s = 0.05"),
            ("integrator = \"rosenbrock-w2-adaptive\"", "integrator = \"semi-implicit-euler\""),
            ("rtol", "# rtol"),
        ],
        "semi-implicit-euler with a step of 5e-2 s is unstable",
    );
}
