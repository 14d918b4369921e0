//! Identification: `omnitrack experiment sysid`, `measurements.csv` from a run with sensors,
//! `omnitrack identify`, and its clear errors for bad logs.

use std::path::Path;

use super::runs::{text, tmp};
use super::{bin, repo};

/// `omnitrack model ROBOT --json`'s G⁻¹E and G⁻¹H'.
fn true_matrices(robot: &std::path::Path) -> (Vec<Vec<f64>>, Vec<Vec<f64>>) {
    let o = bin().arg("model").arg(robot).arg("--json").output().unwrap();
    let j: serde_json::Value = serde_json::from_str(&text(&o).0).unwrap();
    let m = |k: &str| -> Vec<Vec<f64>> {
        j[k].as_array().unwrap().iter().map(|r| r.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()).collect()).collect()
    };
    let (g, e, h) = (m("G"), m("E"), m("H_prime"));
    let g = omnitrack_core::nalgebra::Matrix3::from_fn(|r, c| g[r][c]);
    let gi = g.try_inverse().unwrap();
    let prod = |x: &Vec<Vec<f64>>| -> Vec<Vec<f64>> {
        (0..3).map(|r| (0..x[0].len()).map(|c| (0..3).map(|k| gi[(r, k)] * x[k][c]).sum()).collect()).collect()
    };
    (prod(&e), prod(&h))
}

/// The largest entry error of `got` against `want`, relative to each row's largest entry.
fn worst(got: &serde_json::Value, want: &[Vec<f64>]) -> f64 {
    let mut w: f64 = 0.0;
    for (r, row) in want.iter().enumerate() {
        let scale = row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        for (c, v) in row.iter().enumerate() {
            w = w.max((got[r][c].as_f64().unwrap() - v).abs() / scale);
        }
    }
    w
}

/// The round trips' plant robot: the paper's with mass x1.1, inertia x0.9, mu_T x1.3,
/// mu_F x0.7 and armature resistance x1.05, on a floor of `floor_mu`.
fn plant_robot(floor_mu: f64) -> String {
    let nominal = std::fs::read_to_string(repo().join("configs/robots/paper.toml")).unwrap();
    let mut plant = nominal.clone();
    for (from, to) in [
        ("mass_kg = 20.0 ", "mass_kg = 22.0 ".to_string()),
        ("inertia_kg_m2 = 0.301 ", "inertia_kg_m2 = 0.2709 ".to_string()),
        ("armature_resistance_ohm = 1.11 ", "armature_resistance_ohm = 1.1655 ".to_string()),
        ("mu_t = 0.38 ", "mu_t = 0.494 ".to_string()),
        ("mu_f = 0.21 ", "mu_f = 0.147 ".to_string()),
        ("floor_mu = 1.5 ", format!("floor_mu = {floor_mu} ")),
    ] {
        assert!(plant.contains(from), "{from}");
        plant = plant.replacen(from, &to, 1);
    }
    plant
}

#[test]
fn a_model_plant_robot_unlike_its_guess_is_identified_from_the_sysid_experiment() {
    let plant = plant_robot(1.5);
    let dir = tmp("sysid");
    let o = bin().args(["experiment", "sysid"]).arg(repo().join("configs/robots/paper.toml")).arg("--out").arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    // the experiment planned on the nominal robot, run on the other one, on the model plant
    std::fs::write(dir.join("robot.toml"), &plant).unwrap();
    let scenario = std::fs::read_to_string(dir.join("sysid.toml")).unwrap();
    let plant_line = scenario.lines().find(|l| l.starts_with("kind = \"slipping\"")).unwrap().to_string();
    std::fs::write(dir.join("sysid.toml"), scenario.replace(&plant_line, "kind = \"model\"\nmodel = \"consistent\"")).unwrap();
    let run = tmp("sysid-run");
    let o = bin().arg("run").arg(dir.join("sysid.toml")).arg("--out").arg(&run).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let head = std::fs::read_to_string(run.join("measurements.csv")).unwrap().lines().next().unwrap().to_string();
    assert_eq!(head, "t,w1,w2,w3,w4,gyro,pose_t,x,y,theta,u1,u2,u3,u4");
    let out = tmp("sysid-id");
    let o = bin()
        .arg("identify")
        .arg(run.join("measurements.csv"))
        .arg("--robot")
        .arg(repo().join("configs/robots/paper.toml"))
        .args(["--fix", "body.mass_kg=22"])
        .arg("--out")
        .arg(&out)
        .arg("--json")
        .output()
        .unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let id: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(id, serde_json::from_str::<serde_json::Value>(&std::fs::read_to_string(out.join("identification.json")).unwrap()).unwrap());
    let robot_path = dir.join("robot.toml");
    let (a, b) = true_matrices(&robot_path);
    let (ea, eb) = (worst(&id["G_inv_E"], &a), worst(&id["G_inv_H_prime"], &b));
    // G⁻¹E and G⁻¹H' within 1 % (measured 0.04 % and 0.05 %)
    assert!(ea < 0.01, "G^-1 E off by {:.2} % of its rows", 100.0 * ea);
    assert!(eb < 0.01, "G^-1 H' off by {:.2} % of its rows", 100.0 * eb);
    // the guess was 10 % off in mass: identification moved it
    let (ga, _) = true_matrices(&repo().join("configs/robots/paper.toml"));
    assert!(worst(&id["G_inv_E"], &ga) > 3.0 * ea, "the fit is closer to the plant than to the guess");
    for axis in ["x", "y", "theta"] {
        let r2 = id["r2_holdout"][axis].as_f64().unwrap();
        assert!(r2 > 0.98, "held-out R^2 in {axis}: {r2}");
    }
    identification_report(&out, &id);
    bad_time_axes_are_refused(&run);
    encoder_counts_fit_the_same(&run, &a, &b);
    // on the model plant nothing slips: the traction test gives a lower bound only
    assert_eq!(id["traction"]["broke_away"], false, "{}", id["traction"]);
    assert!(id["traction"]["floor_mu"].as_f64().unwrap() > 1.5, "{}", id["traction"]);
    // the physical parameters with the mass fixed: the plant's within 1 %
    let phys = &id["physical"];
    for (key, want) in [("inertia_kg_m2", 0.2709), ("mu_t", 0.494), ("mu_f", 0.147), ("torque_constant_nm_per_a", 0.0364 * 1.11 / 1.1655)] {
        let got = phys[key].as_f64().unwrap();
        assert!((got / want - 1.0).abs() < 0.01, "{key}: {got} against the plant's {want}");
    }
    the_identified_robot_closes_the_loop(&out, &robot_path);
}

/// Findings (reports): identify writes a report: the fit's quality, the matrices against the
/// file's, each entry's ratio to the file's as a picture.
fn identification_report(out: &Path, id: &serde_json::Value) {
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let r2x = omnitrack_cli::report::sig4(id["r2_holdout"]["x"].as_f64().unwrap());
    assert!(html.contains("held-out R² of x") && html.contains(&r2x), "{html}");
    assert!(html.contains("G<sup>-1</sup> E (1/s)") && html.contains("fit_over_guess.svg"), "{html}");
    assert!(!html.contains("e-16") && !html.contains("e-14"), "round-off residue shown as 0: {html}");
    assert!(std::fs::read_to_string(out.join("fit_over_guess.svg")).unwrap().contains("[3,4]"));
}

/// Findings 7: the sysid log with its time axis stretched 1000 times, or a 600 s pause in it,
/// exited 0 with a fit that held nothing (R^2 -1e8 and 0.35): refused, nothing written; a log
/// stamped at twice its rate is said loudly, and refused when the robot's period is given.
fn bad_time_axes_are_refused(run: &Path) {
    let log = std::fs::read_to_string(run.join("measurements.csv")).unwrap();
    let retimed = |f: &dyn Fn(f64) -> f64| -> String {
        let mut lines = log.lines();
        let mut out = format!("{}\n", lines.next().unwrap());
        for l in lines {
            let (t, rest) = l.split_once(',').unwrap();
            out.push_str(&format!("{},{rest}\n", f(t.parse::<f64>().unwrap())));
        }
        out
    };
    for (name, body) in [("stretched", retimed(&|t| 1000.0 * t)), ("paused", retimed(&|t| if t > 30.0 { t + 600.0 } else { t }))] {
        let dir = tmp(&format!("sysid-{name}"));
        std::fs::create_dir_all(&dir).unwrap();
        let bad = dir.join("measurements.csv");
        std::fs::write(&bad, body).unwrap();
        let out = tmp(&format!("sysid-{name}-id"));
        let o = bin()
            .arg("identify")
            .arg(&bad)
            .arg("--robot")
            .arg(repo().join("configs/robots/paper.toml"))
            .arg("--out")
            .arg(&out)
            .output()
            .unwrap();
        let (_, se) = text(&o);
        assert!(!o.status.success(), "{name}: {se}");
        assert!(se.contains("the fit does not hold up") || se.contains("too short") || se.contains("no excitation"), "{name}: {se}");
        assert!(!out.join("identification.json").exists() && !out.join("robot.toml").exists(), "{name}: nothing written");
    }
    // findings 7: a log written at 1 kHz but stamped for 2 kHz (each stamp halved) fits a model
    // twice as fast: said loudly, and refused when the robot's period is given
    let fast = tmp("sysid-halved");
    std::fs::create_dir_all(&fast).unwrap();
    let halved = fast.join("measurements.csv");
    std::fs::write(&halved, retimed(&|t| 0.5 * t)).unwrap();
    let paper = repo().join("configs/robots/paper.toml");
    let o = bin().arg("identify").arg(&halved).arg("--robot").arg(&paper).arg("--sample-period-s").arg("0.001").output().unwrap();
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("stamps step by 0.000500 s") && se.contains("--sample-period-s"), "{se}");
    let o = bin().arg("identify").arg(&halved).arg("--robot").arg(&paper).arg("--json").output().unwrap();
    let (so, se) = text(&o);
    assert!(se.contains("the fit is the robot file's model run 2.") && se.contains("stamps at the wrong rate"), "{se}");
    let v: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert!(v["time_scale_warning"].is_string(), "{so}");
    // the right period passes, with no warning on the true log
    let o = bin()
        .arg("identify")
        .arg(run.join("measurements.csv"))
        .arg("--robot")
        .arg(&paper)
        .arg("--sample-period-s")
        .arg("0.001")
        .output()
        .unwrap();
    let (_, se) = text(&o);
    assert!(o.status.success() && !se.contains("warning"), "{se}");
}

/// The sysid log as encoder counts (2048 a motor turn, geared 14:1) gives the same fit, and a
/// counter that wraps is refused.
fn encoder_counts_fit_the_same(run: &Path, a: &[Vec<f64>], b: &[Vec<f64>]) {
    let measured = std::fs::read_to_string(run.join("measurements.csv")).unwrap();
    let cpr = 2048.0 * 14.0;
    let (mut angle, mut last_t) = ([0.0f64; 4], None::<f64>);
    let mut counts = String::from("t,c1,c2,c3,c4,gyro,pose_t,x,y,theta,u1,u2,u3,u4\n");
    let mut wrapped = counts.clone();
    for (k, line) in measured.lines().skip(1).enumerate() {
        let v: Vec<&str> = line.split(',').collect();
        let t: f64 = v[0].parse().unwrap();
        if let Some(t0) = last_t {
            for (i, a) in angle.iter_mut().enumerate() {
                *a += v[1 + i].parse::<f64>().unwrap() * (t - t0);
            }
        }
        last_t = Some(t);
        let c: Vec<i64> = angle.iter().map(|a| (a * cpr / std::f64::consts::TAU).round() as i64).collect();
        let rest = v[5..].join(",");
        counts.push_str(&format!("{},{},{},{},{},{rest}\n", v[0], c[0], c[1], c[2], c[3]));
        let c1 = if k >= 5000 { c[1] - 65536 } else { c[1] };
        wrapped.push_str(&format!("{},{},{},{},{},{rest}\n", v[0], c[0], c1, c[2], c[3]));
    }
    let cdir = tmp("sysid-counts");
    std::fs::write(cdir.join("counts.csv"), counts).unwrap();
    std::fs::write(cdir.join("wrapped.csv"), wrapped).unwrap();
    let from_counts = |file: &str| {
        bin()
            .arg("identify")
            .arg(cdir.join(file))
            .arg("--robot")
            .arg(repo().join("configs/robots/paper.toml"))
            .args(["--counts-per-wheel-rev", "28672", "--json"])
            .output()
            .unwrap()
    };
    let o = from_counts("counts.csv");
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let idc: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert!(worst(&idc["G_inv_E"], a) < 0.01 && worst(&idc["G_inv_H_prime"], b) < 0.015, "{idc}");
    let (_, se) = text(&from_counts("wrapped.csv"));
    assert!(se.contains("row 5001: c2 jumps by") && se.contains("a counter that wraps?"), "{se}");
}

/// Closing the loop: Fig. 5 on the plant robot, the CTLC built from the identified robot file,
/// from the true one and from the guess.
fn the_identified_robot_closes_the_loop(out: &Path, robot_path: &Path) {
    let fig5 = std::fs::read_to_string(repo().join("configs/scenarios/fig5.toml")).unwrap();
    let rms = |controller_robot: &std::path::Path, name: &str| -> f64 {
        let edited = fig5.replacen("robot = \"../robots/paper.toml\"", &format!("robot = \"{}\"", robot_path.display()), 1).replacen(
            "kind = \"ctlc\"",
            &format!("kind = \"ctlc\"\nrobot = \"{}\"", controller_robot.display()),
            1,
        );
        let path = tmp(name).join("fig5.toml");
        std::fs::write(&path, edited).unwrap();
        let dir = tmp(&format!("{name}-out"));
        let o = bin().arg("run").arg(&path).arg("--out").arg(&dir).output().unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o).1);
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
        s["rms_position_error_m"].as_f64().unwrap()
    };
    let (identified, truth, guessed) = (
        rms(&out.join("robot.toml"), "loop-id"),
        rms(robot_path, "loop-true"),
        rms(&repo().join("configs/robots/paper.toml"), "loop-guess"),
    );
    assert!((identified / truth - 1.0).abs() < 0.1, "rms error {identified} m with the identified robot, {truth} m with the true one");
    assert!(guessed > 2.0 * truth, "the guess tracks worse: {guessed} m");
}

#[test]
fn a_run_with_sensors_writes_its_measurements_and_one_without_does_not() {
    let out = tmp("measured");
    assert!(
        bin().arg("run").arg(repo().join("configs/scenarios/fig5_fused.toml")).arg("--out").arg(&out).output().unwrap().status.success()
    );
    let csv = std::fs::read_to_string(out.join("measurements.csv")).unwrap();
    let rows: Vec<&str> = csv.lines().collect();
    assert_eq!(rows.len(), 10_002, "a header and a row per period");
    // poses arrive at 30 Hz, with dropouts: most rows have none
    let with_pose = rows[1..].iter().filter(|r| !r.split(',').nth(6).unwrap().eq_ignore_ascii_case("nan")).count();
    assert!((200..320).contains(&with_pose), "{with_pose} rows with a pose");
    let plain = tmp("unmeasured");
    assert!(bin().arg("run").arg(repo().join("configs/scenarios/fig5.toml")).arg("--out").arg(&plain).output().unwrap().status.success());
    assert!(!plain.join("measurements.csv").exists(), "truth feedback has no sensors");
}

#[test]
fn bad_logs_are_clear_errors() {
    let dir = tmp("badlogs");
    let robot = repo().join("configs/robots/paper.toml");
    let head = "t,w1,w2,w3,w4,gyro,pose_t,x,y,theta,u1,u2,u3,u4";
    let row = |t: f64, w: f64| format!("{t},{w},{w},{w},{w},nan,nan,nan,nan,nan,1,1,1,1");
    let cases: Vec<(&str, String, &str)> = vec![
        ("no-u", "t,w1,w2,w3,w4\n0,0,0,0,0\n".into(), "no `u1` column"),
        ("no-t", "w1,w2,w3,w4,u1,u2,u3,u4\n0,0,0,0,0,0,0,0\n".into(), "no `t` column"),
        ("time", "time,w1\n0,0\n".into(), "unknown column `time`"),
        ("counts", "t,c1,c2,c3,c4,u1,u2,u3,u4\n0,0,0,0,0,0,0,0,0\n".into(), "encoder counts (c1..cN) need the counts per wheel revolution"),
        ("back", format!("{head}\n{}\n{}\n", row(0.0, 0.0), row(0.0, 0.0)), "row 2: t = 0 s is not after the previous row's 0 s"),
        ("cut", format!("{head}\n{}\n0.001,1,2\n", row(0.0, 0.0)), "row 2: 3 values where the header has 14 (a truncated file?)"),
        ("word", format!("{head}\n{}\n", row(0.0, 0.0).replacen("1,1", "one,1", 1)), "`one` in column u1 is not a number"),
        // spinning in place only: no excitation in x
        ("still", format!("{head}\n{}", (0..3000).map(|k| row(k as f64 * 1e-3, 5.0) + "\n").collect::<String>()), "no excitation in x"),
        (
            "short",
            format!("{head}\n{}", (0..50).map(|k| row(k as f64 * 1e-3, 5.0 * (k % 2) as f64) + "\n").collect::<String>()),
            "no excitation in x",
        ),
        // finding 13: a UTF-8 byte-order mark gave "no `t` column"; it is not part of the header
        ("bom", format!("\u{feff}{head}\n{}\n", row(0.0, 0.0)), "no excitation in x"),
    ];
    for (name, body, want) in cases {
        let path = dir.join(format!("{name}.csv"));
        std::fs::write(&path, body).unwrap();
        let o = bin().arg("identify").arg(&path).arg("--robot").arg(&robot).output().unwrap();
        let (_, se) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{name}: {se}");
        assert!(!se.contains("panicked"), "{name}: {se}");
        assert!(se.contains(want), "{name}: must say `{want}`: {se}");
    }
}

#[test]
fn a_three_wheeled_robot_is_identified_too_and_a_log_of_another_robot_is_refused() {
    let robot = repo().join("configs/robots/three_wheel.toml");
    let dir = tmp("sysid3");
    assert!(bin().args(["experiment", "sysid"]).arg(&robot).arg("--out").arg(&dir).output().unwrap().status.success());
    let run = tmp("sysid3-run");
    let o = bin().arg("run").arg(dir.join("sysid.toml")).arg("--out").arg(&run).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let o = bin().arg("identify").arg(run.join("measurements.csv")).arg("--robot").arg(&robot).arg("--json").output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let id: serde_json::Value = serde_json::from_str(&so).unwrap();
    let (a, b) = true_matrices(&robot);
    assert!(worst(&id["G_inv_E"], &a) < 0.01 && worst(&id["G_inv_H_prime"], &b) < 0.015, "{id}");
    let o = bin()
        .arg("identify")
        .arg(run.join("measurements.csv"))
        .arg("--robot")
        .arg(repo().join("configs/robots/paper.toml"))
        .output()
        .unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1));
    assert!(se.contains("the measurements have 3 wheels, the robot file 4"), "{se}");
    // the experiment's own bounds
    for (args, want) in [
        (vec!["--grip-mu", "50"], "--grip-mu 50: must be a finite number in [0.01, 10]"),
        (vec!["--room-m", "0.1"], "--room-m 0.1: must be a finite number in [0.2, 1000] m"),
        (vec!["--voltage-limit-v=-3"], "--voltage-limit-v -3: must be a finite number in (0, 1e4] V"),
    ] {
        let o = bin().args(["experiment", "sysid"]).arg(&robot).arg("--out").arg(tmp("sysid-bad")).args(&args).output().unwrap();
        let (_, se) = text(&o);
        assert!(!o.status.success() && se.contains(want), "{args:?}: {se}");
    }
}

#[test]
fn the_traction_test_finds_the_floors_grip_on_the_slipping_plant() {
    // the shipped experiment on the paper's robot, slipping plant, floor mu 1.5
    let run = tmp("sysid-slip");
    let o = bin().arg("run").arg(repo().join("configs/scenarios/sysid.toml")).arg("--out").arg(&run).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let out = tmp("sysid-slip-id");
    let o = bin()
        .arg("identify")
        .arg(run.join("measurements.csv"))
        .arg("--robot")
        .arg(repo().join("configs/robots/paper.toml"))
        .args(["--fix", "body.mass_kg=20", "--json", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let id: serde_json::Value = serde_json::from_str(&so).unwrap();
    let t = &id["traction"];
    assert_eq!(t["broke_away"], true, "{t}");
    let mu = t["floor_mu"].as_f64().unwrap();
    assert!((mu - 1.5).abs() < 0.05, "floor mu {mu} against the plant's 1.5");
    // slipping windows were found and left out, and the robot file carries the floor's mu
    assert!(id["windows"]["left_out_for_slip"].as_u64().unwrap() > 50, "{}", id["windows"]);
    let robot = std::fs::read_to_string(out.join("robot.toml")).unwrap();
    let line = robot.lines().find(|l| l.starts_with("floor_mu")).unwrap();
    let written: f64 = line.split('=').nth(1).unwrap().split('#').next().unwrap().trim().parse().unwrap();
    assert!((written - mu).abs() < 1e-5, "{line}");
    // the same log with every window kept, the slipping ones too: the fit moves away from the
    // rolling robot's matrices (what the controller's model is) — leaving them out is what
    // keeps it unbiased
    let text = std::fs::read_to_string(run.join("measurements.csv")).unwrap();
    let log = omnitrack_sim::record::measurements::MeasurementLog::parse(&text, "measurements.csv").unwrap();
    let paper = omnitrack_cli::config::load_robot(&repo().join("configs/robots/paper.toml")).unwrap();
    let (e_true, h_true) = true_matrices(&repo().join("configs/robots/paper.toml"));
    let fit = |threshold: f64| {
        let opts = omnitrack_sim::identify::IdentifyOptions {
            slip_threshold_m_s: threshold,
            traction_use_limit: if threshold.is_finite() { 0.8 } else { f64::INFINITY },
            floor_mu: Some(mu),
            mass_kg: Some(20.0),
            ..Default::default()
        };
        let id = omnitrack_sim::identify::identify(&paper, std::slice::from_ref(&log), opts).unwrap();
        let rel = |got: &dyn Fn(usize, usize) -> f64, want: &[Vec<f64>]| {
            want.iter().enumerate().fold(0.0_f64, |w, (r, row)| {
                let scale = row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                row.iter().enumerate().fold(w, |w, (c, v)| w.max((got(r, c) - v).abs() / scale))
            })
        };
        (rel(&|r, c| id.g_inv_e[(r, c)], &e_true), rel(&|r, c| id.g_inv_h[(r, c)], &h_true), id.windows.2)
    };
    let (left_out, kept_all) = (fit(0.05), fit(f64::INFINITY));
    assert!(left_out.2 > 50 && kept_all.2 == 0, "{left_out:?} {kept_all:?}");
    eprintln!("slip windows left out: G^-1 E {:.4}, G^-1 H' {:.4}; kept: {:.4}, {:.4}", left_out.0, left_out.1, kept_all.0, kept_all.1);
    assert!(kept_all.0.max(kept_all.1) > 1.5 * left_out.0.max(left_out.1), "{left_out:?} {kept_all:?}");
    // the same log cut before its traction test: no wheel breaks away, the floor's μ is taken
    // from the guess's [contact] (1.5 here), and the fit keeps its accuracy (measured 0.41 % and
    // 0.67 %; a linear creep with nothing left out for grip was 10-13 % off)
    let cut: String = text
        .lines()
        .enumerate()
        .filter(|(k, l)| *k == 0 || l.split(',').next().unwrap().parse::<f64>().unwrap() < 75.0)
        .map(|(_, l)| format!("{l}\n"))
        .collect();
    let cut_path = tmp("sysid-slip-cut").join("measurements.csv");
    std::fs::write(&cut_path, cut).unwrap();
    let o =
        bin().arg("identify").arg(&cut_path).arg("--robot").arg(repo().join("configs/robots/paper.toml")).arg("--json").output().unwrap();
    let (so, se) = super::runs::text(&o);
    assert!(o.status.success(), "{se}");
    let cut_id: serde_json::Value = serde_json::from_str(&so).unwrap();
    assert_eq!(cut_id["traction"]["broke_away"], false, "{}", cut_id["traction"]);
    assert_eq!(cut_id["creep"]["floor_mu_assumed"], 1.5, "{}", cut_id["creep"]);
    let (ea, eb) = (worst(&cut_id["G_inv_E"], &e_true), worst(&cut_id["G_inv_H_prime"], &h_true));
    assert!(ea < 0.015 && eb < 0.015, "cut before the traction test: G^-1 E {ea}, G^-1 H' {eb}");
}

#[test]
fn on_a_low_grip_floor_the_creep_is_fitted_and_the_slipping_windows_left_out() {
    // the plant robot on the slipping plant at floor mu 0.5, the experiment as shipped (full
    // steps): much of its excitation slips, often on all wheels at once (which the slip signal
    // cannot see), and every rolling wheel creeps ~5 % ahead of the floor
    let dir = tmp("sysid-mu05");
    let paper = repo().join("configs/robots/paper.toml");
    let o = bin().args(["experiment", "sysid"]).arg(&paper).arg("--out").arg(&dir).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    std::fs::write(dir.join("robot.toml"), plant_robot(0.5)).unwrap();
    let run = tmp("sysid-mu05-run");
    let o = bin().arg("run").arg(dir.join("sysid.toml")).arg("--out").arg(&run).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let o = bin()
        .arg("identify")
        .arg(run.join("measurements.csv"))
        .arg("--robot")
        .arg(&paper)
        .args(["--fix", "body.mass_kg=22", "--json"])
        .output()
        .unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    let id: serde_json::Value = serde_json::from_str(&so).unwrap();
    let (a, b) = true_matrices(&dir.join("robot.toml"));
    let (ea, eb) = (worst(&id["G_inv_E"], &a), worst(&id["G_inv_H_prime"], &b));
    eprintln!("floor mu 0.5: G^-1 E {ea:.4}, G^-1 H' {eb:.4}; {}; {}", id["creep"], id["windows"]);
    // every entry within 3 % (measured 0.44 % and 0.78 %; every window kept 77 %, rigid 12.6 %)
    assert!(ea < 0.03 && eb < 0.03, "G^-1 E off by {:.2} %, G^-1 H' by {:.2} %", 100.0 * ea, 100.0 * eb);
    // the floor as the plant has it: mu from the traction test, v_s from the creep
    let mu = id["traction"]["floor_mu"].as_f64().unwrap();
    assert!((mu / 0.5 - 1.0).abs() < 0.03, "floor mu {mu}");
    let vs = id["creep"]["slip_speed_m_s"].as_f64().unwrap();
    assert!((vs / 0.05 - 1.0).abs() < 0.1, "slip speed {vs} m/s against the plant's 0.05");
    let left_out = id["windows"]["left_out_for_slip"].as_u64().unwrap();
    assert!(left_out > 20, "{}", id["windows"]);
    // the same log fitted three ways: with the slipping windows kept, and as a rigid robot
    // (no creep), both are biased; the rigid fit by more than the 3 % asked
    let log = omnitrack_sim::record::measurements::MeasurementLog::parse(
        &std::fs::read_to_string(run.join("measurements.csv")).unwrap(),
        "measurements.csv",
    )
    .unwrap();
    let guess = omnitrack_cli::config::load_robot(&paper).unwrap();
    let base = omnitrack_sim::identify::IdentifyOptions { floor_mu: Some(mu), mass_kg: Some(22.0), ..Default::default() };
    let err = |opts: omnitrack_sim::identify::IdentifyOptions| {
        let id = omnitrack_sim::identify::identify(&guess, std::slice::from_ref(&log), opts).unwrap();
        let rel = |got: &dyn Fn(usize, usize) -> f64, want: &[Vec<f64>]| {
            want.iter().enumerate().fold(0.0_f64, |w, (r, row)| {
                let scale = row.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
                row.iter().enumerate().fold(w, |w, (c, v)| w.max((got(r, c) - v).abs() / scale))
            })
        };
        rel(&|r, c| id.g_inv_e[(r, c)], &a).max(rel(&|r, c| id.g_inv_h[(r, c)], &b))
    };
    let fitted = err(base);
    let kept =
        err(omnitrack_sim::identify::IdentifyOptions { slip_threshold_m_s: f64::INFINITY, traction_use_limit: f64::INFINITY, ..base });
    let rigid = err(omnitrack_sim::identify::IdentifyOptions { creep: false, ..base });
    eprintln!("worst entry: fitted {fitted:.4}, slipping windows kept {kept:.4}, rigid {rigid:.4}");
    assert!((fitted - ea.max(eb)).abs() < 2e-3, "the library's fit is the program's: {fitted} against {}", ea.max(eb));
    assert!(kept > 2.0 * fitted, "keeping the slipping windows: {kept}");
    assert!(rigid > 0.03, "a rigid fit: {rigid}");
}

#[test]
fn the_experiment_runs_through_the_bridge_and_its_recording_is_a_measurements_file() {
    // as on a real robot: the bridge answers the sysid schedule's voltages in measurement time
    // and records the lines with them; the recording is what `identify` reads
    use std::io::Write;
    let rec = tmp("bridge-rec").join("rec.csv");
    let mut child = bin()
        .args(["control", "--stdio"])
        .arg(repo().join("configs/scenarios/sysid.toml"))
        .arg("--record")
        .arg(&rec)
        .stdin(std::process::Stdio::piped())
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let mut input = String::from("# t w1 w2 w3 w4 gyro\n");
    for k in 0..400 {
        input.push_str(&format!("{:.3} 0 0 0 0 0\n", k as f64 * 1e-3));
    }
    child.stdin.take().unwrap().write_all(input.as_bytes()).unwrap();
    let o = child.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let answers: Vec<&str> = std::str::from_utf8(&o.stdout).unwrap().lines().filter(|l| !l.starts_with('#')).collect();
    assert_eq!(answers.len(), 400);
    // the schedule's first step, at 0.2 s
    assert!(answers[100].ends_with(" 0 0 0 0") && !answers[300].ends_with(" 0 0 0 0"), "{}", answers[300]);
    let recorded = std::fs::read_to_string(&rec).unwrap();
    assert!(recorded.starts_with("t,w1,w2,w3,w4,gyro,u1,u2,u3,u4\n"), "{}", &recorded[..60]);
    // read as measurements: refused only for what it lacks (a robot that never moved)
    let o = bin().arg("identify").arg(&rec).arg("--robot").arg(repo().join("configs/robots/paper.toml")).output().unwrap();
    let (_, se) = text(&o);
    assert!(se.contains("no excitation in x"), "{se}");
}

/// Finding 8: `experiment sysid` left the room it was given (room 0.2 m: 0.34 m; 10,000 V in
/// 2 m: 136 m; grip 0.01: 9.9 m). Flown on the model plant it is sized on, every schedule
/// stays within half the room.
#[test]
fn experiment_sysid_stays_within_half_its_room() {
    for (name, args, room) in [
        ("small-room", vec!["--room-m", "0.2"], 0.2),
        ("high-supply", vec!["--voltage-limit-v", "1e4"], 2.0),
        ("low-grip", vec!["--grip-mu", "0.01"], 2.0),
    ] {
        let dir = tmp(&format!("sysid-room-{name}"));
        let o = bin()
            .args(["experiment", "sysid"])
            .arg(repo().join("configs/robots/paper.toml"))
            .args(&args)
            .arg("--out")
            .arg(&dir)
            .output()
            .unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o).1);
        let scenario = std::fs::read_to_string(dir.join("sysid.toml")).unwrap();
        let plant_line = scenario.lines().find(|l| l.starts_with("kind = \"slipping\"")).unwrap().to_string();
        std::fs::write(dir.join("sysid.toml"), scenario.replace(&plant_line, "kind = \"model\"\nmodel = \"consistent\"")).unwrap();
        let run = tmp(&format!("sysid-room-{name}-run"));
        let o = bin().arg("run").arg(dir.join("sysid.toml")).arg("--out").arg(&run).output().unwrap();
        assert!(o.status.success(), "{name}: {}", text(&o).1);
        let log = std::fs::read_to_string(run.join("log.csv")).unwrap();
        let far = log
            .lines()
            .skip(1)
            .map(|l| {
                let f: Vec<f64> = l.split(',').take(3).map(|v| v.parse().unwrap()).collect();
                f[1].hypot(f[2])
            })
            .fold(0.0, f64::max);
        assert!(far <= 0.5 * room * 1.02, "{name}: {far} m from the start in a {room} m room");
    }
}

/// Finding 13: `identify /dev/zero` read until memory ran out.
#[test]
fn identify_refuses_a_device_or_a_folder_without_reading_it() {
    for path in ["/dev/zero", "/dev/urandom", "configs"] {
        let o = bin()
            .arg("identify")
            .arg(path)
            .arg("--robot")
            .arg(repo().join("configs/robots/paper.toml"))
            .current_dir(repo())
            .output()
            .unwrap();
        let (_, se) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{path}: {se}");
        assert!(se.contains("not a file of measurements (a device or a folder)"), "{path}: {se}");
    }
}
