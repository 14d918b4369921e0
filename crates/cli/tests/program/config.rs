//! Robot and scenario files read into the simulator's types.

use std::path::Path;

use omnitrack_cli::config::robot::{self, robot_from_str};
use omnitrack_cli::config::{Folder, load_scenario, scenario_from_str};

use omnitrack_core::ModelVariant;
use omnitrack_core::error::Domain;
use omnitrack_sim::{FeedbackSpec, RobotSpec, Scenario};

const PAPER: &str = include_str!("../../../../configs/robots/paper.toml");

#[test]
fn paper_robot_file_gives_the_paper_parameters() {
    let r = robot_from_str(PAPER, "paper.toml").unwrap();
    let want = RobotSpec::paper();
    assert_eq!(r.wheel_count(), 4);
    let fields = r.params.fields();
    for (i, (name, v, _, _)) in want.params.fields().into_iter().enumerate() {
        assert!((fields[i].1 - v).abs() <= 1e-12 * v.abs(), "{name}: {} vs {v}", fields[i].1);
    }
    for i in 0..4 {
        for k in 0..2 {
            assert!((r.wheel_positions_m[i][k] - want.wheel_positions_m[i][k]).abs() < 1e-12);
            assert!((r.drive_directions[i][k] - want.drive_directions[i][k]).abs() < 1e-12);
        }
    }
}

fn shipped(name: &str) -> Scenario {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    load_scenario(&dir.join(name)).unwrap()
}

#[test]
fn a_fused_scenario_without_estimator_table_gets_the_documented_tuning() {
    // one copy of the defaults: the config reader once said 0.01 rad/s for the heading's
    // twist noise where the preset (docs/ESTIMATION.md) says 0.003
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("../../configs/scenarios");
    let text = std::fs::read_to_string(dir.join("fig5_fused.toml")).unwrap();
    let cut = &text[..text.find("[feedback.estimator]").unwrap()];
    let s = scenario_from_str(cut, "fig5_fused.toml", &Folder(dir)).unwrap();
    let FeedbackSpec::Fused { ekf, .. } = s.feedback else { panic!("fused") };
    assert_eq!(ekf, omnitrack_sim::sensing::spec::example_ekf());
}

#[test]
fn feedback_specs_are_written_as_the_files_have_them_and_read_back_the_same() {
    // the simulator's FeedbackSpec is the [feedback] table: what serde writes is a table a
    // scenario file may hold, and it reads back to the same spec, for every kind
    let mut odometry = shipped("sysid.toml").feedback;
    if let FeedbackSpec::Odometry { sensors, compensate_slip, .. } = &mut odometry {
        sensors.gyro = Some(omnitrack_sim::GyroConfig { noise_rad_s: 0.01, bias_rad_s: -0.002 });
        *compensate_slip = true;
    } else {
        panic!("sysid.toml has odometry feedback");
    }
    for spec in [FeedbackSpec::Truth, odometry, shipped("fig5_fused.toml").feedback, shipped("fig7_slip_aware_fused.toml").feedback] {
        spec.validate().unwrap();
        let text = toml::to_string(&spec).unwrap();
        assert!(text.starts_with("kind = "), "{text}");
        let back: FeedbackSpec = toml::from_str(&text).unwrap_or_else(|e| panic!("{e}\n{text}"));
        assert_eq!(back, spec, "{text}");
    }
    // a fused spec the file cannot hold (no pose sensor) is refused, naming the sensor
    let FeedbackSpec::Fused { ekf, .. } = shipped("fig5_fused.toml").feedback else { panic!("fused") };
    let sensors = omnitrack_sim::SensorConfig { pose: None, ..omnitrack_sim::sensing::spec::example_sensors(1) };
    let no_pose = FeedbackSpec::Fused { sensors, slip_threshold_m_s: 0.05, ekf, compensate_slip: false, estimate_odometry_scale: false };
    assert_eq!(no_pose.validate().unwrap_err().field, "pose.rate_hz");
    assert!(toml::from_str::<FeedbackSpec>(&toml::to_string(&no_pose).unwrap()).unwrap().validate().is_err());
}

#[test]
fn shipped_fig5_and_fig7_files_are_the_presets_the_benchmarks_run() {
    use omnitrack_sim::spec::presets as sc;
    for (file, preset) in [
        ("fig5.toml", sc::fig5()),
        ("fig7.toml", sc::fig7(ModelVariant::Consistent)),
        ("fig5_slip_aware.toml", sc::fig5_slip_aware()),
        ("fig7_slip_aware.toml", sc::fig7_slip_aware()),
        ("fig7_slip_aware_fused.toml", sc::fig7_slip_aware_fused()),
    ] {
        let mut s = shipped(file);
        assert_eq!(s.name, preset.name);
        s.description = preset.description.clone();
        s.robot.name = preset.robot.name.clone();
        // the file's robot is read from paper.toml; equal to the preset's to rounding of the unit conversions
        for ((a, va, _, _), (_, vb, _, _)) in s.robot.params.fields().into_iter().zip(preset.robot.params.fields()) {
            assert!((va - vb).abs() <= 1e-12 * vb.abs(), "{file}: {a}");
        }
        s.robot.params = preset.robot.params;
        for (p, q) in s.robot.wheel_positions_m.iter_mut().zip(&preset.robot.wheel_positions_m) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
            *p = *q;
        }
        for (p, q) in s.robot.drive_directions.iter_mut().zip(&preset.robot.drive_directions) {
            assert!((p[0] - q[0]).abs() < 1e-12 && (p[1] - q[1]).abs() < 1e-12);
            *p = *q;
        }
        assert_eq!(s, preset, "{file} and its preset in omnitrack-sim have drifted apart");
    }
    // the fused scenario's sensors and tuning are the presets tests and benchmarks use
    assert_eq!(shipped("fig5_fused.toml").feedback, omnitrack_sim::sensing::spec::example_fused(1));
}

fn err(text: &str) -> String {
    robot_from_str(text, "r.toml").unwrap_err().to_string()
}

#[test]
fn robot_errors_name_file_key_and_range() {
    let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = -20.0"));
    assert!(e.contains("r.toml: body.mass_kg = -20: must be a finite number > 0"), "{e}");
    let e = err(&PAPER.replace("k3_v_per_rpm = 0.0038", "k3_v_per_rpm = -0.0038"));
    assert!(e.contains("motor.k3_v_per_rpm = -0.0038"), "{e}");
    let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = \"heavy\""));
    assert!(e.contains("body.mass_kg") && e.contains("invalid type"), "{e}");
    let e = err(&PAPER.replace("mass_kg = 20.0", "mass_kg = 20.0\ncolour = \"red\""));
    assert!(e.contains("unknown field `colour`"), "{e}");
    let e = err(&PAPER.replace("k2_mnm_per_a = 36.4", ""));
    assert!(e.contains("missing field `motor.k2_mnm_per_a` (or `motor.k2_nm_per_a`)"), "{e}");
    let e = err(&PAPER.replace("mu_t = 0.38", "mu_t = nan"));
    assert!(e.contains("friction.mu_t = NaN"), "{e}");
}

/// docs/CONFIG.md's table of robot keys is `omnitrack keys`' output, made from [`robot::ROBOT_KEYS`].
#[test]
fn readme_key_table_is_the_parsers_table() {
    let readme = include_str!("../../../../docs/CONFIG.md");
    let table = robot::key_table();
    assert!(readme.contains(&table), "docs/CONFIG.md's robot key table differs from `omnitrack keys`; paste this in:\n{table}");
}

/// Every key of the table, set outside its range, is refused naming that key and its unit;
/// and the value read is the one written, converted by the table's factor.
#[test]
fn every_robot_key_is_read_and_range_checked_through_the_table() {
    let base: toml::Table = PAPER.parse().unwrap();
    for k in robot::ROBOT_KEYS {
        let (table, name) = k.key.split_once('.').unwrap();
        let mut t = base.clone();
        let section = t.get_mut(table).and_then(|v| v.as_table_mut()).unwrap();
        // the alternative key of the same quantity, if any, goes
        for other in robot::ROBOT_KEYS.iter().filter(|o| o.field == k.field && o.key != k.key) {
            section.remove(other.key.split_once('.').unwrap().1);
        }
        section.insert(name.into(), toml::Value::Float(-1.0));
        let text = toml::to_string(&t).unwrap();
        let err = robot_from_str(&text, "r.toml").unwrap_err().to_string();
        assert!(err.contains(&format!("{} = -1", k.key)), "{}: {err}", k.key);
        if !k.unit.is_empty() {
            assert!(err.contains(&format!("({})", k.unit)) || err.contains(&format!("({};", k.unit)), "{}: unit missing in {err}", k.key);
        }
        // a good value (file units) arrives multiplied by the table's factor (SI)
        let mut domains: Vec<(&str, Domain)> = RobotSpec::paper().params.fields().iter().map(|f| (f.0, f.3)).collect();
        domains.extend(omnitrack_sim::SlipParams::default().fields().iter().map(|f| (f.0, f.3)));
        let good = match domains.iter().find(|(f, _)| *f == k.field).unwrap().1 {
            Domain::Closed { min, max } => 0.5 * (min + max) / k.si_per_unit,
            _ => 0.5,
        };
        let section = t.get_mut(table).and_then(|v| v.as_table_mut()).unwrap();
        section.insert(name.into(), toml::Value::Float(good));
        let r = robot_from_str(&toml::to_string(&t).unwrap(), "r.toml").unwrap();
        let mut si: Vec<(&str, f64)> = r.params.fields().iter().map(|f| (f.0, f.1)).collect();
        si.extend(r.contact.unwrap().fields().iter().map(|f| (f.0, f.1)));
        let got = si.iter().find(|(f, _)| *f == k.field).unwrap().1;
        assert!((got - good * k.si_per_unit).abs() <= 1e-12 * got.abs(), "{}: read {got}, want {}", k.key, good * k.si_per_unit);
    }
}

/// The shipped configs/scenarios/sysid.toml is what `omnitrack experiment sysid` writes for the
/// paper's robot (its robot path pointing at the shipped file), so it does not drift from the
/// command.
#[test]
fn the_shipped_sysid_scenario_is_what_the_experiment_command_writes() {
    let dir = super::runs::tmp("sysid-shipped");
    let o = super::bin()
        .args(["experiment", "sysid"])
        .arg(super::repo().join("configs/robots/paper.toml"))
        .arg("--out")
        .arg(&dir)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", super::runs::text(&o).1);
    let written =
        std::fs::read_to_string(dir.join("sysid.toml")).unwrap().replace("robot = \"robot.toml\"", "robot = \"../robots/paper.toml\"");
    let shipped = std::fs::read_to_string(super::repo().join("configs/scenarios/sysid.toml")).unwrap();
    assert!(
        written == shipped,
        "configs/scenarios/sysid.toml is not what the command writes; run `omnitrack experiment sysid configs/robots/paper.toml --out DIR` and copy DIR/sysid.toml, robot = \"../robots/paper.toml\""
    );
}

/// The simulator's tables are written as they are read: every shipped scenario's
/// `[controller]`, `[plant]` and `[trajectory]`, read, written by serde and read again, is the
/// same table (so a file the program writes, the sysid scenario, means what it says).
#[test]
fn every_shipped_scenarios_tables_are_written_as_they_are_read() {
    use omnitrack_sim::spec::controller::ControllerTable;
    use omnitrack_sim::spec::plant::PlantTable;
    use omnitrack_sim::spec::trajectory::TrajectoryTable;
    fn again<T: serde::Serialize + serde::de::DeserializeOwned + PartialEq + std::fmt::Debug>(v: &toml::Value, what: &str) -> usize {
        let read: T = v.clone().try_into().unwrap_or_else(|e| panic!("{what}: {e}"));
        let text = toml::to_string(&read).unwrap_or_else(|e| panic!("{what}: writing: {e}"));
        let back: T = toml::from_str(&text).unwrap_or_else(|e| panic!("{what}: reading what was written: {e}\n{text}"));
        assert_eq!(back, read, "{what}: written as\n{text}");
        // the keys written: a key given otherwise than its default is written
        text.parse::<toml::Table>().unwrap().len()
    }
    let dir = super::repo().join("configs/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_none_or(|e| e != "toml") {
            continue;
        }
        let table: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
        let name = path.file_name().unwrap().to_string_lossy().into_owned();
        assert!(again::<ControllerTable>(&table["controller"], &format!("{name} [controller]")) > 0);
        assert!(again::<PlantTable>(&table["plant"], &format!("{name} [plant]")) > 0);
        assert!(again::<TrajectoryTable>(&table["trajectory"], &format!("{name} [trajectory]")) > 0);
        n += 1;
    }
    assert!(n >= 15, "{n} scenarios");
    // and keys the shipped files leave at their defaults, each given otherwise
    let given: toml::Table = r#"
        plant = { kind = "model", model = "consistent", substeps = 4, integrator = "dormand-prince", rtol = 1e-6 }
        controller = { kind = "ctlc", model = "paper", kp = [1.0, 2.0, 3.0], kv = [4.0, 5.0, 6.0], feedforward = "as-printed", timing = "continuous", period_s = 1e-4, voltage_limit_v = 12.0, saturation = "scale", robot = "other.toml" }
        trajectory = { kind = "path", shape = "circle", radius_m = 0.5, turns = 1.5, heading = "linear", heading_rad = 0.1, heading_to_rad = 2.0, timing = "speed", speed_m_s = 0.4, margin = 0.1 }
    "#
    .parse()
    .unwrap();
    for (key, n) in [
        ("plant", again::<PlantTable>(&given["plant"], "[plant]")),
        ("controller", again::<ControllerTable>(&given["controller"], "[controller]")),
        ("trajectory", again::<TrajectoryTable>(&given["trajectory"], "[trajectory]")),
    ] {
        assert_eq!(n, given[key].as_table().unwrap().len(), "[{key}]: not every key given was written");
    }
}
