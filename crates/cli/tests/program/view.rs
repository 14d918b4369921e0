//! `--mcap`: a run as an MCAP file with Foxglove's schemas, read back with the `mcap` crate.

use super::runs::{text, tmp};
use super::{bin, repo};

fn messages(path: &std::path::Path, topic: &str) -> Vec<(u64, serde_json::Value)> {
    let bytes = std::fs::read(path).unwrap();
    mcap::MessageStream::new(&bytes)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == topic)
        .map(|m| (m.log_time, serde_json::from_slice(&m.data).unwrap()))
        .collect()
}

/// `omnitrack run configs/scenarios/SCENARIO --out OUT --mcap FILE`.
fn run_with_mcap(scenario: &str, out: &std::path::Path, file: &std::path::Path) -> std::process::Output {
    bin().arg("run").arg(repo().join("configs/scenarios").join(scenario)).arg("--out").arg(out).arg("--mcap").arg(file).output().unwrap()
}

#[test]
fn a_fig7_run_reads_back_channel_by_channel_on_the_simulation_clock() {
    let dir = tmp("mcap-fig7");
    let file = dir.join("fig7.mcap");
    let o = run_with_mcap("fig7.toml", &dir.join("out"), &file);
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("fig7.mcap (") && so.contains("open it in Foxglove"), "{so}");
    let (channels, first, last) = omnitrack_cli::view::read_back(&file).unwrap();
    let find = |t: &str| channels.channels.iter().find(|c| c.0 == t).unwrap_or_else(|| panic!("{t} in {channels:?}")).clone();
    // 4 s at 1 kHz: 4001 log rows; the scene at 50 Hz: 201 frames; the world once
    assert_eq!(find("/log"), ("/log".into(), "omnitrack.LogRow".into(), 4001));
    assert_eq!(find("/tf"), ("/tf".into(), "foxglove.FrameTransform".into(), 201));
    assert_eq!(find("/scene/robot"), ("/scene/robot".into(), "foxglove.SceneUpdate".into(), 201));
    assert_eq!(find("/scene/trail").2, 200);
    assert_eq!(find("/scene/world").2, 1);
    assert_eq!((first, last), (0, 4_000_000_000));
    // the log rows are log.csv's rows
    let csv = std::fs::read_to_string(dir.join("out/log.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let row_1000: Vec<f64> = csv.lines().nth(1001).unwrap().split(',').map(|v| v.parse().unwrap()).collect();
    let logs = messages(&file, "/log");
    assert_eq!(logs[1000].0, 1_000_000_000);
    for (h, v) in header.iter().zip(&row_1000) {
        assert_eq!(logs[1000].1[*h].as_f64().unwrap(), *v, "{h}");
    }
    // the pose is the log's, the robot has its body, 4 wheels, a heading and two arrows a wheel
    let tf = messages(&file, "/tf");
    let x = header.iter().position(|h| *h == "x").unwrap();
    assert_eq!((tf[50].0, tf[50].1["translation"]["x"].as_f64().unwrap()), (1_000_000_000, row_1000[x]));
    assert_eq!(tf[50].1["parent_frame_id"], "world");
    let robot = &messages(&file, "/scene/robot")[50].1["entities"][0];
    assert_eq!((robot["frame_id"].as_str(), robot["frame_locked"].as_bool()), (Some("base_link"), Some(true)));
    assert_eq!(robot["cubes"].as_array().unwrap().len(), 5);
    assert_eq!(robot["arrows"].as_array().unwrap().len(), 1 + 2 * 4);
    // wheel 1's force arrow is the plant's hub force (log column f1), 1 m per 100 N
    let f1 = row_1000[header.iter().position(|h| *h == "f1").unwrap()];
    let a = &robot["arrows"][1];
    let length = a["shaft_length"].as_f64().unwrap() + a["head_length"].as_f64().unwrap();
    assert!(f1.abs() > 1.0 && (length - f1.abs() / omnitrack_cli::view::NEWTONS_PER_M).abs() < 1e-12, "{f1} N, arrow {length} m");
    // the world: the floor and the obstacle (10 mm high), the reference path along x
    let world = &messages(&file, "/scene/world")[0].1["entities"];
    let cubes = world[0]["cubes"].as_array().unwrap();
    assert!(cubes.iter().any(|c| (c["size"]["z"].as_f64().unwrap() - 0.01).abs() < 1e-12), "the obstacle");
    let reference = world[1]["lines"][0]["points"].as_array().unwrap();
    assert!(reference.iter().all(|p| p["y"].as_f64().unwrap().abs() < 1e-12));
}

#[test]
fn a_run_without_wheel_reports_draws_no_wheel_arrows_and_a_bad_path_is_an_error() {
    let dir = tmp("mcap-fig5");
    let file = dir.join("fig5.mcap");
    let o = run_with_mcap("fig5.toml", &dir.join("out"), &file);
    assert!(o.status.success(), "{}", text(&o).1);
    let robot = &messages(&file, "/scene/robot")[10].1["entities"][0];
    assert_eq!(robot["arrows"].as_array().unwrap().len(), 1, "the heading only: the model plant reports no wheel forces");
    let o = run_with_mcap("fig5.toml", &dir.join("out2"), &dir.join("no/such/folder/x.mcap"));
    let (_, se) = text(&o);
    assert!(!o.status.success() && se.contains("--mcap") && se.contains("x.mcap"), "{se}");
}

#[test]
fn a_batch_writes_the_chosen_runs_as_mcap_files() {
    let out = tmp("mcap-batch").join("b");
    let o = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args(["--vary", "body.mass_kg=list:18,20,22", "--mcap-runs", "0,2", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    assert!(out.join("mcap/run-0.mcap").is_file() && out.join("mcap/run-2.mcap").is_file() && !out.join("mcap/run-1.mcap").exists());
    let o = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args(["--vary", "body.mass_kg=list:18,20", "--mcap-runs", "5", "--out"])
        .arg(tmp("mcap-batch-bad").join("b"))
        .output()
        .unwrap();
    assert!(text(&o).1.contains("--mcap-runs 5: the batch has runs 0 to 1"), "{}", text(&o).1);
}

/// Finding 14: `--mcap-runs K` with a run K that fails discarded the finished batch.
#[test]
fn a_failing_mcap_run_keeps_the_batch_and_says_why() {
    let out = tmp("mcap-batch-failing").join("b");
    // run 1 samples too slowly for the gains: its closed loop is unstable (an error row)
    let o = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args(["--vary", "controller.period_s=list:0.001,0.3", "--mcap-runs", "0,1", "--out"])
        .arg(&out)
        .output()
        .unwrap();
    let (_, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(out.join("runs.csv").is_file() && out.join("statistics.json").is_file(), "the batch is kept");
    assert!(out.join("mcap/run-0.mcap").is_file() && !out.join("mcap/run-1.mcap").exists());
    let why = std::fs::read_to_string(out.join("mcap/run-1.txt")).unwrap();
    assert!(why.starts_with("run 1 failed: ") && se.contains("--mcap-runs 1: the run failed"), "{why} / {se}");
}

/// Finding 16: a bad `--mcap` path was reported only after the run.
#[test]
fn a_bad_mcap_path_is_refused_before_the_run() {
    let out = std::env::temp_dir().join(format!("omnitrack-mcap-bad-{}", std::process::id()));
    for (bad, why) in [("/no/such/folder/run.mcap", "does not exist"), ("/tmp", "is a folder")] {
        let t0 = std::time::Instant::now();
        let o =
            bin().arg("run").arg(repo().join("configs/scenarios/fig5.toml")).arg("--out").arg(&out).args(["--mcap", bad]).output().unwrap();
        let se = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{se}");
        assert!(se.contains(&format!("--mcap {bad}")) && se.contains(why), "{se}");
        assert!(!out.join("summary.json").exists(), "refused before anything was written");
        assert!(t0.elapsed().as_secs() < 30);
    }
}
