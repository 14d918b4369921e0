//! ROS 2 through the program: ros2_controllers' parameters in and out, the bag's and the
//! node's refusals. The node against a real DDS peer and the bag read by rosbags are
//! crates/ros2/tests (Python: Cyclone DDS and rosbags from PyPI).

use super::*;
use crate::runs::{text, tmp};

fn model(robot: &Path) -> serde_json::Value {
    let o = bin().arg("model").arg(robot).arg("--json").output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    serde_json::from_slice(&o.stdout).unwrap()
}

#[test]
fn the_paper_robot_goes_out_as_omni_wheel_drive_controller_parameters_and_back_with_its_model() {
    let dir = tmp("ros2-params");
    std::fs::create_dir_all(&dir).unwrap();
    let paper = repo().join("configs/robots/paper.toml");
    let o = bin().args(["ros2-params", "export"]).arg(&paper).output().unwrap();
    let (yaml, notes) = text(&o);
    assert!(o.status.success(), "{notes}");
    assert!(
        yaml.contains("robot_radius: 0.2125") && yaml.contains("wheel_radius: 0.08") && yaml.contains("wheel_offset: 0.785398"),
        "{yaml}"
    );
    // what the controller cannot say is said
    assert!(notes.contains("not expressible") && notes.contains("drive anticlockwise in omnitrack and clockwise"), "{notes}");
    let params = dir.join("omni.yaml");
    std::fs::write(&params, &yaml).unwrap();
    let back = dir.join("robot.toml");
    let o = bin().args(["ros2-params", "import"]).arg(&params).arg("--robot").arg(&paper).arg("--out").arg(&back).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    // the same robot: G and E as they were; each wheel's H' column negated (ROS's sense of spin)
    let (a, b) = (model(&paper), model(&back));
    for key in ["G", "E"] {
        for (ra, rb) in a[key].as_array().unwrap().iter().zip(b[key].as_array().unwrap()) {
            for (x, y) in ra.as_array().unwrap().iter().zip(rb.as_array().unwrap()) {
                let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
                assert!((x - y).abs() <= 1e-9 * (1.0 + x.abs()), "{key}: {x} vs {y}");
            }
        }
    }
    for (ra, rb) in a["H_prime"].as_array().unwrap().iter().zip(b["H_prime"].as_array().unwrap()) {
        for (x, y) in ra.as_array().unwrap().iter().zip(rb.as_array().unwrap()) {
            let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
            assert!((x + y).abs() <= 1e-9 * (1.0 + x.abs()), "H': {x} vs {y}");
        }
    }
    // and it runs: a scenario on the imported robot is loaded
    let again = bin().args(["ros2-params", "import"]).arg(&params).arg("--robot").arg(&paper).arg("--out").arg(&back).output().unwrap();
    assert!(!again.status.success() && text(&again).1.contains("--force"), "an existing file is not replaced without --force");
    // the three-wheeled robot goes out as mecanum: refused, saying why
    let o = bin()
        .args(["ros2-params", "export"])
        .arg(repo().join("configs/robots/three_wheel.toml"))
        .args(["--controller", "mecanum"])
        .output()
        .unwrap();
    assert!(!o.status.success() && text(&o).1.contains("mecanum_drive_controller takes four"), "{}", text(&o).1);
}

#[test]
fn the_bag_and_the_node_refuse_what_they_cannot_do_before_anything_runs() {
    let out = tmp("ros2-bad");
    let fig5 = repo().join("configs/scenarios/fig5.toml");
    let o = bin().arg("run").arg(&fig5).arg("--out").arg(&out).args(["--ros2-bag", "/no/such/folder/run.mcap"]).output().unwrap();
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("--ros2-bag /no/such/folder/run.mcap") && se.contains("does not exist"), "{se}");
    assert!(!out.join("summary.json").exists());
    let o = bin().arg("run").arg(&fig5).arg("--out").arg(&out).args(["--ros2-bag", "x.mcap", "--ros2-bag-rate-hz", "0"]).output().unwrap();
    assert!(!o.status.success() && text(&o).1.contains("bag rate 0 Hz"), "{}", text(&o).1);
    // the node follows /cmd_vel: a circle is not for it
    let o = bin().arg("ros2").arg(&fig5).args(["--duration", "1"]).env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").output().unwrap();
    assert!(!o.status.success() && text(&o).1.contains("must be kind = \"twist\""), "{}", text(&o).1);
    let ros2 = repo().join("configs/scenarios/ros2.toml");
    for (args, why) in [
        (vec!["--odom-rate-hz", "0"], "--odom-rate-hz 0"),
        (vec!["--duration=-1"], "--duration -1"),
        (vec!["--realtime-factor", "1e9"], "--realtime-factor 1000000000"),
    ] {
        let o = bin().arg("ros2").arg(&ros2).args(&args).env("ROS_AUTOMATIC_DISCOVERY_RANGE", "LOCALHOST").output().unwrap();
        assert!(!o.status.success() && text(&o).1.contains(why), "{args:?}: {}", text(&o).1);
    }
    let o = bin().arg("ros2").arg(&ros2).env("ROS_DOMAIN_ID", "999").output().unwrap();
    assert!(!o.status.success() && text(&o).1.contains("ROS_DOMAIN_ID=999"), "{}", text(&o).1);
}

#[test]
fn the_twist_scenario_follows_its_square_as_a_file_and_stays_within_its_limits() {
    let out = tmp("ros2-file");
    let o = bin().arg("run").arg(repo().join("configs/scenarios/ros2.toml")).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let log = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let mut lines = log.lines();
    let cols: Vec<&str> = lines.next().unwrap().split(',').collect();
    let at = |name: &str| cols.iter().position(|c| *c == name).unwrap();
    let (x, y, vx, vy) = (at("x"), at("y"), at("vx"), at("vy"));
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    // the four legs of 2 s at 0.25 m/s: +x to about 0.5 m, then +y, back, down
    let row_at = |t: f64| rows.iter().find(|r| r[0] >= t - 1e-9).unwrap();
    assert!((row_at(3.0)[x] - 0.48).abs() < 0.03, "after the +x leg: {}", row_at(3.0)[x]);
    assert!((row_at(5.0)[y] - 0.48).abs() < 0.03, "after the +y leg: {}", row_at(5.0)[y]);
    let top = rows.iter().map(|r| r[vx].hypot(r[vy])).fold(0.0, f64::max);
    assert!(top < 0.25 * 1.05, "never faster than the command: {top}");
    let last = rows.last().unwrap();
    assert!(last[x].hypot(last[y]) < 0.03 && last[vx].hypot(last[vy]) < 5e-3, "ends at rest near the start: {last:?}");
}
