//! Planned trajectories: `kind = "point-to-point"` and `kind = "path"` run on the slipping
//! plant, `omnitrack plan`, the supply check's proposal, and bad plan tables.

use super::refusals::{bad_scenario_edits, bad_scenario_file};
use super::runs::{check_outputs, text, tmp};
use super::{bin, repo};

/// The last row of a log, `t, x, y, theta`.
fn last_pose(dir: &std::path::Path) -> Vec<f64> {
    let csv = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    csv.lines().last().unwrap().split(',').take(4).map(|v| v.parse().unwrap()).collect()
}

/// A shipped scenario with edits applied, written beside absolute robot paths.
fn edited(file: &str, name: &str, edits: &[(&str, &str)]) -> std::path::PathBuf {
    let mut text = std::fs::read_to_string(repo().join("configs/scenarios").join(file)).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "test edit `{from}` must apply to {file}");
        text = text.replacen(from, to, 1);
    }
    let robots = repo().join("configs/robots").canonicalize().unwrap();
    let dir = tmp(name);
    let path = dir.join("scenario.toml");
    std::fs::write(&path, text.replace("\"../robots/", &format!("\"{}/", robots.display()))).unwrap();
    path
}

#[test]
fn the_shipped_plans_end_at_their_goals_on_the_slipping_plant_within_24_v() {
    // p2p: a diagonal with a quarter turn; fig7_feasible: Fig. 7's run over the bump at 24 V
    for (file, goal, wheels) in [("p2p.toml", [1.2, 0.9, core::f64::consts::FRAC_PI_2], 4), ("fig7_feasible.toml", [4.5, 0.0, 0.0], 4)] {
        let out = tmp(&format!("plan-run-{file}"));
        let o = bin().arg("run").arg(repo().join("configs/scenarios").join(file)).arg("--out").arg(&out).output().unwrap();
        let (_, se) = text(&o);
        assert!(o.status.success(), "{file}: {se}");
        let s = check_outputs(&out, wheels);
        // within 5 mm of the goal, the voltage limit active in under 1 % of the periods
        let last = last_pose(&out);
        let miss = ((last[1] - goal[0]).powi(2) + (last[2] - goal[1]).powi(2)).sqrt();
        assert!(miss < 5e-3, "{file}: ends {miss} m from the goal ({last:?})");
        assert!((last[3] - goal[2]).abs() < 0.01, "{file}: heading {} against {}", last[3], goal[2]);
        let sat = s["saturated_fraction"].as_f64().unwrap();
        assert!(sat < 0.01, "{file}: the voltage limit is active in {:.2} % of the periods", 100.0 * sat);
        // planned with the margin kept back: the reference never needs more than the rest
        let need = s["preflight_peak_required_voltage_v"].as_f64().unwrap();
        let margin = if file == "p2p.toml" { 0.15 } else { 0.30 };
        assert!(need <= (1.0 - margin) * 24.0 + 1e-6, "{file}: the reference needs {need} V");
    }
}

#[test]
fn the_shipped_interception_meets_the_rolling_ball_replanned_and_misses_it_planned_once() {
    // intercept.toml: a ball rolling 0.8 m/s that slows at 0.3 m/s^2 (the robot predicts it at
    // constant velocity), seen 20 times a second, on the slipping plant
    let mut summaries = Vec::new();
    for (name, edits) in [("intercept-replanned", &[][..]), ("intercept-once", &[("replan = true", "replan = false")][..])] {
        let out = tmp(&format!("{name}-out"));
        let o = bin().arg("run").arg(edited("intercept.toml", name, edits)).arg("--out").arg(&out).output().unwrap();
        let (_, se) = text(&o);
        assert!(o.status.success(), "{name}: {se}");
        summaries.push(check_outputs(&out, 4));
    }
    let (re, once) = (&summaries[0], &summaries[1]);
    let i = &re["intercept"];
    // replanned: with the ball (2 cm, 0.05 rad, 0.1 m/s) before it stops at 2.67 s, and still
    // with it at the end, where it lies; every period's reference followed within the supply
    // but for the grip's scale in under 1 % of the periods (30 of 4,000, after the sighting at
    // 1.90 s, where the replanned reference turns at the 85 % of the grip the plan may use and
    // the feedback asks for more than the rest), as the other planned scenarios
    let met = i["met_at_s"].as_f64().expect("the replanned robot meets the ball");
    assert!(met > 1.0 && met < 2.67, "met at {met} s");
    assert!(i["final_miss_m"].as_f64().unwrap() < 0.005 && i["final_speed_miss_m_s"].as_f64().unwrap() < 0.01, "{i}");
    assert!(re["replans"].as_u64().unwrap() >= 20, "{re}");
    assert!(re["saturated_fraction"].as_f64().unwrap() < 0.01, "{re}");
    assert!(re["max_position_error_m"].as_f64().unwrap() < 0.02, "tracks its replanned reference: {re}");
    // planned once, to where a ball at constant velocity would be: never with it
    let j = &once["intercept"];
    assert!(j["met_at_s"].is_null() && j["closest_m"].as_f64().unwrap() > 0.1, "{j}");
    assert!(once.get("replans").is_none_or(|r| r.is_null()), "{once}");
}

#[test]
fn bad_moving_goals_are_clear_errors() {
    for (name, from, to, key) in [
        ("mg-decel", "deceleration_m_s2 = 0.3", "deceleration_m_s2 = -0.3", "trajectory.moving_goal.deceleration_m_s2 = -0.3"),
        ("mg-rate", "sightings_hz = 20.0", "sightings_hz = 0.0", "trajectory.moving_goal.sightings_hz = 0"),
        ("mg-speed", "velocity_m_s = [-0.8, 0.0]", "velocity_m_s = [-0.8, 1e9]", "trajectory.moving_goal.velocity_m_s[1]"),
        ("mg-nan", "velocity_m_s = [-0.8, 0.0]", "velocity_m_s = [nan, 0.0]", "trajectory.moving_goal.velocity_m_s[0]"),
        ("mg-twist", "margin = 0.15", "margin = 0.15\ngoal_twist = [0.0, 0.0, 0.0]", "goal_twist goes with a goal that stands"),
        ("mg-key", "replan = true", "replan = true\nspeed = 2.0", "speed"),
        // faster than the motors can follow: the plan says so, it is not run
        ("mg-fast", "velocity_m_s = [-0.8, 0.0]", "velocity_m_s = [-3.0, 0.0]", "trajectory"),
    ] {
        super::refusals::bad_scenario_edits("intercept.toml", name, &[(from, to)], key);
    }
}

#[test]
fn plan_writes_the_table_the_plots_and_the_summary_and_every_sample_is_inside_the_limits() {
    let out = tmp("plan-out");
    let o = bin().arg("plan").arg(repo().join("configs/scenarios/p2p.toml")).arg("--out").arg(&out).arg("--json").output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let j: serde_json::Value = serde_json::from_str(&so).unwrap();
    let d = j["duration_s"].as_f64().unwrap();
    assert!(d > 1.0 && d < 3.0, "{j}");
    assert_eq!(j, serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(out.join("plan.json")).unwrap()).unwrap());
    // findings (reports): plan writes a report, its summary in words and units, its plots
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("max voltage use") && html.contains("peak speed (m/s)") && html.contains("plan_limits.svg"), "{html}");
    for stem in ["plan_speed", "plan_limits", "plan_voltages", "plan_path"] {
        let png = std::fs::read(out.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png");
        assert!(std::fs::read_to_string(out.join(format!("{stem}.svg"))).unwrap().contains("<svg"), "{stem}.svg");
    }
    let csv = std::fs::read_to_string(out.join("plan.csv")).unwrap();
    let mut lines = csv.lines();
    let head: Vec<&str> = lines.next().unwrap().split(',').collect();
    assert_eq!(head.len(), 10 + 4 + 4 + 1, "{head:?}");
    assert_eq!(head[10], "u1");
    let rows: Vec<Vec<f64>> = lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert!((rows.last().unwrap()[0] - d).abs() < 1e-9, "the table runs to the end");
    for r in &rows {
        let worst = r[14..].iter().copied().fold(0.0, f64::max);
        assert!(worst <= 1.0 + 1e-9, "t = {}: a limit is passed ({worst})", r[0]);
        assert!(r[10..14].iter().all(|u| u.abs() <= 0.85 * 24.0 + 1e-6), "t = {}: {:?}", r[0], &r[10..14]);
    }
    // the goal, at rest, facing +y
    let end = rows.last().unwrap();
    assert!((end[1] - 1.2).abs() < 1e-9 && (end[2] - 0.9).abs() < 1e-9 && (end[3] - core::f64::consts::FRAC_PI_2).abs() < 1e-9, "{end:?}");
    assert!(end[4..7].iter().all(|v| v.abs() < 1e-9), "at rest: {end:?}");
    // a three-wheeled robot plans too
    // (its file has no [contact] table: the grip is not planned for, and the model plant runs it)
    let three = edited(
        "p2p.toml",
        "plan-three",
        &[
            ("\"../robots/paper.toml\"", "\"../robots/three_wheel.toml\""),
            ("kind = \"slip-aware\"", "kind = \"slip-aware\"\ntraction = false"),
            ("kind = \"slipping\"", "kind = \"model\"\nmodel = \"consistent\""),
        ],
    );
    let o = bin().arg("plan").arg(&three).arg("--json").output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let j: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert!(j["max_voltage_use"].as_f64().unwrap() <= 1.0 && j["duration_s"].as_f64().unwrap() > 0.5, "{j}");
    // a trajectory that is not planned
    let o = bin().arg("plan").arg(repo().join("configs/scenarios/fig5.toml")).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(se.contains("its trajectory is not planned"), "{se}");
}

#[test]
fn every_path_shape_plans_and_a_slippery_floor_or_a_low_supply_makes_it_slower() {
    let line = [("shape = \"line\"\nfrom_m = [0.0, 0.0]\nto_m = [4.5, 0.0]", "")];
    let shapes = [
        (
            "circle",
            "shape = \"circle\"\ncenter_m = [0.0, 0.5]\nradius_m = 0.5\nturns = 1.0\nheading = \"along-path\"",
            "heading = \"fixed\"",
        ),
        ("eight", "shape = \"lemniscate\"\ncenter_m = [0.0, 0.0]\nhalf_width_m = 1.0\nlaps = 1.0", ""),
        (
            "waypoints",
            "shape = \"waypoints\"\nwaypoints_m = [[0.0, 0.0], [1.0, 0.3], [1.6, 1.2], [0.8, 1.8]]\nheadings_rad = [0.0, 0.5, 1.0, 1.5]",
            "heading = \"fixed\"",
        ),
        (
            "turning-line",
            "shape = \"line\"\nfrom_m = [0.0, 0.0]\nto_m = [2.0, 0.0]\nheading = \"linear\"\nheading_to_rad = 1.0",
            "heading = \"fixed\"",
        ),
    ];
    let plan = |path: &std::path::Path| -> f64 {
        let o = bin().arg("plan").arg(path).arg("--json").output().unwrap();
        let (so, se) = text(&o);
        assert!(o.status.success(), "{}: {se}", path.display());
        let j: serde_json::Value = serde_json::from_str(&so).unwrap();
        assert!(j["max_voltage_use"].as_f64().unwrap() <= 1.0 && j["max_traction_use"].as_f64().unwrap() <= 1.0, "{j}");
        j["duration_s"].as_f64().unwrap()
    };
    for (name, table, drop) in shapes {
        let mut edits = vec![(line[0].0, table), ("timing = \"speed\" ", "timing = \"fastest\" "), ("speed_m_s = 1.5\n", "")];
        if !drop.is_empty() {
            edits.push((drop, ""));
        }
        let fastest = plan(&edited("fig7_feasible.toml", &format!("shape-{name}"), &edits));
        let mut low = edits.clone();
        low.push(("voltage_limit_v = 24.0", "voltage_limit_v = 12.0"));
        let slower = plan(&edited("fig7_feasible.toml", &format!("shape-{name}-12v"), &low));
        assert!(slower > fastest * 1.05, "{name}: {fastest} s at 24 V, {slower} s at 12 V");
    }
}

#[test]
fn an_infeasible_reference_gets_the_fastest_feasible_time_scaling_of_its_path_proposed() {
    let path = edited("fig7.toml", "propose", &[("voltage_limit_v = 36.0", "voltage_limit_v = 24.0")]);
    let o = bin().arg("run").arg(&path).arg("--out").arg(tmp("propose-out")).output().unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{se}");
    assert!(se.contains("or plan it: the same path time-scaled within 24 V takes"), "{se}");
    assert!(se.contains("trajectory = { kind = \"path\", shape = \"line\""), "{se}");
    // the proposal is a line of a scenario file: in place of the [trajectory] table, the
    // scenario runs, its reference within the supply
    let line = se.lines().find_map(|l| l.split_once("s: trajectory = ")).map(|(_, t)| t).unwrap();
    let proposed: toml::Value = toml::from_str::<toml::Table>(&format!("t = {line}")).unwrap()["t"].clone();
    let mut table: toml::Table = std::fs::read_to_string(&path).unwrap().parse().unwrap();
    table.insert("trajectory".into(), proposed);
    let planned = tmp("propose-planned").join("scenario.toml");
    std::fs::write(&planned, toml::to_string(&table).unwrap()).unwrap();
    let o = bin().arg("run").arg(&planned).arg("--out").arg(tmp("propose-planned-out")).output().unwrap();
    assert!(o.status.success(), "the proposed trajectory = {line}: {}", text(&o).1);
    // findings (README numbers): docs/PLANNING.md quotes the time this prints
    let t = se.split("within 24 V takes ").nth(1).and_then(|r| r.split(' ').next()).unwrap();
    let doc = std::fs::read_to_string(repo().join("docs/PLANNING.md")).unwrap();
    assert!(doc.contains(&format!("takes\n{t}")) || doc.contains(&format!("takes {t}")), "docs/PLANNING.md should quote {t}");
}

#[test]
fn bad_plan_tables_are_clear_errors() {
    bad_scenario_file(
        "p2p.toml",
        "p2p-margin",
        "margin = 0.15 ",
        "margin = 1.5 ",
        "trajectory.margin = 1.5: must be a finite number in [0, 0.9]",
    );
    bad_scenario_edits(
        "p2p.toml",
        "p2p-here",
        &[("goal_pose = [1.2, 0.9, 1.5707963267948966]", "goal_pose = [0.0, 0.0, 0.0]")],
        "the goal must be a finite pose away from the start",
    );
    bad_scenario_file(
        "p2p.toml",
        "p2p-short",
        "goal_pose = [1.2, 0.9, 1.5707963267948966]",
        "goal_pose = [1.2, 0.9]",
        "trajectory: invalid length 2, expected an array of 3 numbers",
    );
    bad_scenario_file(
        "p2p.toml",
        "p2p-twist",
        "goal_twist = [0.0, 0.0, 0.0]",
        "goal_twist = [200.0, 0.0, 0.0]",
        "trajectory.goal_twist[0] = 200",
    );
    bad_scenario_file(
        "p2p.toml",
        "p2p-nolimit",
        "voltage_limit_v = 24.0",
        "voltage_limit_v = inf",
        "plans against the voltage limit; give controller.voltage_limit_v",
    );
    bad_scenario_file(
        "fig7_feasible.toml",
        "path-radius",
        "to_m = [4.5, 0.0]",
        "to_m = [4.5, 0.0]\nradius_m = 1.0",
        "radius_m does not go with shape = \"line\"",
    );
    bad_scenario_file("fig7_feasible.toml", "path-to", "to_m = [4.5, 0.0]\n", "", "shape = \"line\" needs to_m");
    bad_scenario_file("fig7_feasible.toml", "path-speed", "speed_m_s = 1.5", "speed_m_s = 0.0", "trajectory.speed_m_s = 0");
    bad_scenario_file("fig7_feasible.toml", "path-speed-missing", "speed_m_s = 1.5\n", "", "timing = \"speed\" needs speed_m_s");
    bad_scenario_file(
        "fig7_feasible.toml",
        "path-one-point",
        "shape = \"line\"\nfrom_m = [0.0, 0.0]\nto_m = [4.5, 0.0]",
        "shape = \"waypoints\"\nwaypoints_m = [[0.0, 0.0]]",
        "a path takes 2 to 32 waypoints; got 1",
    );
    bad_scenario_file(
        "fig7_feasible.toml",
        "path-repeat",
        "shape = \"line\"\nfrom_m = [0.0, 0.0]\nto_m = [4.5, 0.0]",
        "shape = \"waypoints\"\nwaypoints_m = [[0.0, 0.0], [0.0, 0.0]]",
        "waypoint 0 and the next coincide",
    );
    bad_scenario_file("fig7_feasible.toml", "path-shape", "shape = \"line\"", "shape = \"spiral\"", "unknown variant `spiral`");
    // finding 15: a goal twist past the motors was planned to end at 1.17 m/s; a path's end
    // 1e6 m away was accepted (1e300: "from_m and to_m must differ")
    bad_scenario_file(
        "p2p.toml",
        "p2p-twist-fast",
        "goal_twist = [0.0, 0.0, 0.0]",
        "goal_twist = [100.0, 0.0, 0.0]",
        "the goal twist is outside the limits: the path reaches 0.0",
    );
    for far in ["1e6", "1e300"] {
        bad_scenario_file(
            "fig7_feasible.toml",
            &format!("path-far-{far}"),
            "to_m = [4.5, 0.0]",
            &format!("to_m = [{far}, 0.0]"),
            &format!("trajectory: to_m[0] = {}: must be a finite number in [-1e5, 1e5] (m)", far.parse::<f64>().unwrap()),
        );
    }
}

#[test]
fn a_pushed_move_is_replanned_in_the_loop_and_ends_at_the_goal_without_overshoot() {
    // the shipped p2p, replanning on, with a 120 N sideways shove for 0.1 s on the way
    let plant = "kind = \"slipping\"            # floor and contact from the robot's [contact] table";
    let pushed = format!("{plant}\n\n[[push]]\nstart_s = 0.8\nduration_s = 0.1\nforce_world_n = [0.0, -120.0]\npoint_body_m = [0.0, 0.0]");
    let path = edited(
        "p2p.toml",
        "replan",
        &[("# [trajectory.replan]\n# position_m = 0.01 ", "[trajectory.replan]\nposition_m = 0.01 "), (plant, &pushed)],
    );
    let out = tmp("replan-out");
    let o = bin().arg("run").arg(&path).arg("--out").arg(&out).output().unwrap();
    let (_, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    let replans = s["replans"].as_u64().unwrap();
    assert!((1..=20).contains(&replans), "the push is replanned for: {replans} replans");
    let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
    let dir = (1.2f64 / 1.5, 0.9f64 / 1.5);
    let mut beyond: f64 = f64::NEG_INFINITY;
    let mut last = (0.0, 0.0);
    for line in csv.lines().skip(1) {
        let v: Vec<f64> = line.split(',').take(3).map(|x| x.parse().unwrap()).collect();
        beyond = beyond.max((v[1] - 1.2) * dir.0 + (v[2] - 0.9) * dir.1);
        last = (v[1], v[2]);
    }
    let miss = ((last.0 - 1.2).powi(2) + (last.1 - 0.9).powi(2)).sqrt();
    assert!(miss < 5e-3, "ends {miss} m from the goal");
    assert!(beyond < 1e-3, "passes the goal by {beyond} m");
    // without the table nothing is replanned and summary.json has no count
    let plain = tmp("replan-plain");
    assert!(bin().arg("run").arg(repo().join("configs/scenarios/p2p.toml")).arg("--out").arg(&plain).output().unwrap().status.success());
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(plain.join("summary.json")).unwrap()).unwrap();
    assert!(s.get("replans").is_none(), "{s}");
}

/// Findings 6: plans past their own limits between the planner's grid points were returned
/// with exit 0 (a 1 mm circle of 1,000 turns: traction 1.445; a 1 m lemniscate of 50 laps:
/// voltage 1.36; 32 waypoints zigzagging 1 mm apart: traction 1.10). Every plan returned is
/// within its limits at every sample (1 ms apart, or 20,000 over the plan), or refused.
#[test]
fn plans_over_their_limits_between_grid_points_are_refused() {
    let line = "shape = \"line\"\nfrom_m = [0.0, 0.0]\nto_m = [4.5, 0.0]";
    let zigzag: Vec<String> = (0..32).map(|k| format!("[{}, {}]", k as f64 * 1e-3, if k % 2 == 0 { 0.0 } else { 1e-3 })).collect();
    let zigzag = format!("shape = \"waypoints\"\nwaypoints_m = [{}]", zigzag.join(", "));
    for (name, table) in [
        ("tiny-circle", "shape = \"circle\"\ncenter_m = [0.0, 0.001]\nradius_m = 0.001\nturns = 1000.0".to_string()),
        ("long-eight", "shape = \"lemniscate\"\ncenter_m = [0.0, 0.0]\nhalf_width_m = 1.0\nlaps = 50.0".to_string()),
        ("zigzag", zigzag),
    ] {
        let path = edited(
            "fig7_feasible.toml",
            &format!("plan-over-{name}"),
            &[(line, &table), ("timing = \"speed\" ", "timing = \"fastest\" "), ("speed_m_s = 1.5\n", "")],
        );
        let o = bin().arg("plan").arg(&path).arg("--json").output().unwrap();
        let (so, se) = text(&o);
        if o.status.success() {
            let j: serde_json::Value = serde_json::from_str(&so).unwrap();
            let (v, g) = (j["max_voltage_use"].as_f64().unwrap(), j["max_traction_use"].as_f64().unwrap());
            assert!(v <= 1.02 && g <= 1.02, "{name}: returned a plan at {v} of its voltage and {g} of its grip");
        } else {
            assert!(se.contains("too long or too tight for the planner's 256-point grid"), "{name}: {se}");
        }
    }
}
