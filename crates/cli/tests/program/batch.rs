//! Overrides and `omnitrack batch`: keys set from outside checked as the files are, the same
//! table for a seed whatever the thread count, runs that fail kept as rows.

use omnitrack_cli::batch::{self, Design, Dist, Outcome, Table, Vary};
use omnitrack_cli::config::overrides::{Override, ScenarioFiles};

use super::runs::{text, tmp};
use super::{bin, repo};

fn files(name: &str) -> ScenarioFiles {
    ScenarioFiles::read(&repo().join("configs/scenarios").join(name)).unwrap()
}

fn err(f: &ScenarioFiles, o: &[Override]) -> String {
    f.load(o).map(|_| ()).unwrap_err().to_string()
}

#[test]
fn robot_overrides_change_the_plant_and_leave_the_controller_the_files_robot() {
    let f = files("fig5.toml");
    let plain = f.load(&[]).unwrap();
    assert_eq!(plain, omnitrack_cli::config::load_scenario(&repo().join("configs/scenarios/fig5.toml")).unwrap());
    let s = f.load(&[Override::number("body.mass_kg", 22.0), Override::number("friction.mu_t", 0.5)]).unwrap();
    assert_eq!(s.robot.params.mass, 22.0);
    assert_eq!(s.robot.params.hub_friction, 0.5);
    let own = s.controller.own_robot().expect("the controller keeps the file's robot");
    assert_eq!((own.params.mass, own.params.hub_friction), (20.0, 0.38));
    // a scenario key: the start pose
    let s =
        f.load(&[Override { key: "initial.pose".into(), value: toml::Value::Array(vec![0.0.into(), (-0.4).into(), 0.1.into()]) }]).unwrap();
    assert_eq!(s.initial_pose_world, omnitrack_core::nalgebra::Vector3::new(0.0, -0.4, 0.1));
    assert!(s.controller.own_robot().is_none(), "scenario keys leave the controller as the file has it");
    // an entry of an array of tables
    let f7 = files("fig7.toml");
    let s = f7.load(&[Override::number("obstacle[0].height_m", 0.005)]).unwrap();
    match s.plant {
        omnitrack_sim::PlantSpec::Slipping { terrain, .. } => assert_eq!(terrain.obstacles[0].height_m, 0.005),
        other => panic!("fig7's plant is the slipping one: {other:?}"),
    }
}

#[test]
fn an_override_equal_to_the_file_runs_exactly_as_the_file() {
    let f = files("fig5.toml");
    let a = batch::run_one(&f, &[]);
    let b = batch::run_one(&f, &[Override::number("body.mass_kg", 20.0)]);
    let (Outcome::Done(a), Outcome::Done(b)) = (a, b) else { panic!("both run") };
    assert_eq!(batch::figures(&a), batch::figures(&b));
}

#[test]
fn bad_overrides_are_refused_with_the_key_and_its_range() {
    let f = files("fig5.toml");
    let e = err(&f, &[Override::number("body.mass_kg", -1.0)]);
    assert!(e.contains("body.mass_kg = -1") && e.contains("must be"), "{e}");
    let e = err(&f, &[Override::number("body.mass", 20.0)]);
    assert!(e.contains("body") && e.contains("unknown field `mass`"), "{e}");
    let e = err(&f, &[Override::number("chassis.mass_kg", 20.0)]);
    assert!(e.contains("`chassis.mass_kg`: not a key of a scenario file") && e.contains("body"), "{e}");
    let e = err(&f, &[Override::number("controller.kp.x", 1.0)]);
    assert!(e.contains("`controller.kp` is a value, not a table"), "{e}");
    let e = err(&f, &[Override::number("obstacle[3].height_m", 0.01)]);
    assert!(e.contains("obstacle"), "{e}");
    let e = err(&f, &[Override::number("initial.pose", 1.0)]);
    assert!(e.contains("initial.pose") || e.contains("pose"), "{e}");
    let e = err(&f, &[Override::number("contact.floor_mu", 50.0)]);
    assert!(e.contains("contact.floor_mu = 50: must be a finite number in [0.001, 10]"), "{e}");
}

#[test]
fn vary_reads_its_four_forms_and_refuses_the_rest() {
    let v: Vary = "body.mass_kg=uniform:18:24".parse().unwrap();
    assert_eq!(v.dist, Dist::Uniform { lo: 18.0, hi: 24.0 });
    assert_eq!("a.b=normal:1:0.1".parse::<Vary>().unwrap().dist, Dist::Normal { mean: 1.0, sd: 0.1 });
    assert_eq!("a.b=list:1,2,3".parse::<Vary>().unwrap().dist, Dist::List(vec![1.0, 2.0, 3.0]));
    assert_eq!("a.b=grid:0:1:5".parse::<Vary>().unwrap().dist, Dist::Grid { lo: 0.0, hi: 1.0, n: 5 });
    for (bad, says) in [
        ("body.mass_kg", "expected KEY=uniform"),
        ("=uniform:1:2", "the key is empty"),
        ("a=uniform:2:1", "LO < HI"),
        ("a=uniform:1", "takes LO:HI"),
        ("a=normal:1:-1", "SD >= 0"),
        ("a=grid:0:1:0", "COUNT must be"),
        ("a=list:1,x", "`x` is not a number"),
        ("a=poisson:1", "unknown distribution `poisson`"),
        ("a=uniform:0:inf", "not finite"),
    ] {
        let e = bad.parse::<Vary>().unwrap_err();
        assert!(e.contains(says), "`{bad}`: {e}");
    }
}

#[test]
fn the_design_sweeps_every_combination_and_draws_in_range() {
    let v: Vec<Vary> = ["a=list:1,2", "b=grid:0:1:3", "c=uniform:5:6", "d=normal:0:1"].iter().map(|s| s.parse().unwrap()).collect();
    let d = batch::design(&v, 4, 7).unwrap();
    assert_eq!(d.rows.len(), 2 * 3 * 4);
    // first sweep slowest, each combination `runs` times
    assert_eq!((d.rows[0][0], d.rows[0][1]), (1.0, 0.0));
    assert_eq!((d.rows[4][0], d.rows[4][1]), (1.0, 0.5));
    assert_eq!((d.rows[12][0], d.rows[12][1]), (2.0, 0.0));
    assert!(d.rows.iter().all(|r| (5.0..6.0).contains(&r[2])));
    assert_eq!(d, batch::design(&v, 4, 7).unwrap(), "the same seed, the same draws");
    assert_ne!(d, batch::design(&v, 4, 8).unwrap());
    // normal draws: mean and spread of 20,000
    let d = batch::design(&["x=normal:3:2".parse().unwrap()], 20_000, 1).unwrap();
    let n = d.rows.len() as f64;
    let mean = d.rows.iter().map(|r| r[0]).sum::<f64>() / n;
    let sd = (d.rows.iter().map(|r| (r[0] - mean).powi(2)).sum::<f64>() / n).sqrt();
    assert!((mean - 3.0).abs() < 0.05 && (sd - 2.0).abs() < 0.05, "mean {mean}, sd {sd}");
    assert!(batch::design(&v, 0, 1).is_err());
}

#[test]
fn percentiles_are_numpys_linear_ones() {
    let v = [1.0, 2.0, 3.0, 4.0];
    assert_eq!(batch::percentile(&v, 0.0), 1.0);
    assert_eq!(batch::percentile(&v, 100.0), 4.0);
    assert_eq!(batch::percentile(&v, 50.0), 2.5);
    assert!((batch::percentile(&v, 95.0) - 3.85).abs() < 1e-12);
}

fn table(d: &Design, threads: usize) -> String {
    let f = files("fig5.toml");
    let runs: Vec<Vec<Override>> = d.rows.iter().map(|r| d.keys.iter().zip(r).map(|(k, v)| Override::number(k, *v)).collect()).collect();
    let out = batch::run_all(&f, &runs, Some(threads), &|| {}).unwrap();
    Table::new(d, &out).csv()
}

#[test]
fn a_seed_gives_the_same_table_on_one_thread_and_on_four() {
    let v: Vec<Vary> = ["body.mass_kg=uniform:18:24", "friction.mu_f=normal:0.21:0.05"].iter().map(|s| s.parse().unwrap()).collect();
    let d = batch::design(&v, 6, 3).unwrap();
    let one = table(&d, 1);
    assert_eq!(one, table(&d, 4));
    assert_eq!(one.lines().count(), 7);
}

#[test]
fn a_draw_the_files_refuse_is_a_row_with_its_error_and_the_batch_goes_on() {
    // a normal draw around 0.05 with sd 0.1 gives negative friction in about a third of the runs
    let d = batch::design(&["friction.mu_t=normal:0.05:0.1".parse().unwrap()], 12, 2).unwrap();
    let csv = table(&d, 2);
    let failed = csv.lines().skip(1).filter(|l| l.contains("friction.mu_t = -")).count();
    let negative = d.rows.iter().filter(|r| r[0] < 0.0).count();
    assert!(negative > 0, "the seed draws some negative values");
    assert_eq!(failed, negative, "{csv}");
    assert_eq!(csv.lines().count(), 13);
}

#[test]
fn batch_writes_runs_statistics_plots_and_a_report() {
    let out = tmp("batch-fig5").join("b");
    let o = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args(["--vary", "body.mass_kg=uniform:18:24", "--vary", "friction.mu_t=list:0.3,0.45", "--runs", "5", "--seed", "9"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{se}");
    assert!(so.contains("fig5: 10 runs (0 failed)"), "{so}");
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(&header[..3], ["run", "body.mass_kg", "friction.mu_t"]);
    assert_eq!(*header.last().unwrap(), "error");
    let col = header.iter().position(|h| *h == "rms_position_error_m").unwrap();
    let mut rms: Vec<f64> = csv.lines().skip(1).map(|l| l.split(',').nth(col).unwrap().parse().unwrap()).collect();
    assert_eq!(rms.len(), 10);
    rms.sort_by(f64::total_cmp);
    let stats: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("statistics.json")).unwrap()).unwrap();
    let s = &stats["figures"]["rms_position_error_m"];
    assert_eq!(s["count"], 10);
    // (serde_json reads floats to within an ulp, not exactly)
    let close = |a: f64, b: f64| (a - b).abs() <= 1e-15 * b.abs();
    assert!(close(s["p50"].as_f64().unwrap(), batch::percentile(&rms, 50.0)), "{s}");
    assert!(close(s["max"].as_f64().unwrap(), rms[9]), "{s}");
    // the nominal robot tracks Fig. 5 to 5.0 mm rms; a heavier or lighter one, with the nominal
    // model in its controller, does worse
    assert!(rms[0] > 5.0e-3, "{rms:?}");
    for p in ["cdf_rms_position_error_m.png", "hist_rms_position_error_m.svg", "report.html"] {
        assert!(out.join(p).is_file(), "{p}");
    }
    // findings (reports): every figure against every varied key; the swept key's values told
    // apart by colour; a histogram of bars with no empty legend; the table in words and units,
    // to four figures, constants said once
    for key in ["body_mass_kg", "friction_mu_t"] {
        assert!(out.join(format!("rms_position_error_m_vs_{key}.svg")).is_file(), "{key}");
    }
    let by_mass = std::fs::read_to_string(out.join("rms_position_error_m_vs_body_mass_kg.svg")).unwrap();
    assert!(by_mass.contains("friction.mu_t = 0.3") && by_mass.contains("friction.mu_t = 0.45"), "grouped by the sweep");
    let hist = std::fs::read_to_string(out.join("hist_rms_position_error_m.svg")).unwrap();
    assert!(hist.contains("rms position error (mm)") && hist.matches("<rect").count() >= 5, "bars, in mm");
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let p50 = omnitrack_cli::report::sig4(batch::percentile(&rms, 50.0) * 1e3);
    assert!(html.contains("<td>rms position error (mm)</td>") && html.contains(&format!("<td>{p50}</td>")), "{html}");
    assert!(html.contains("The same in every run:") && html.contains("samples: 10001"), "{html}");
    assert!(!html.contains("width=\"640\"") && !html.contains("rms_position_error_m</td>"), "{html}");
    // the same batch run again is the same table
    let again = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args([
            "--vary",
            "body.mass_kg=uniform:18:24",
            "--vary",
            "friction.mu_t=list:0.3,0.45",
            "--runs",
            "5",
            "--seed",
            "9",
            "--threads",
            "1",
        ])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(again.status.success());
    assert_eq!(csv, std::fs::read_to_string(out.join("runs.csv")).unwrap());
}

#[test]
fn batch_refuses_a_misspelt_key_before_it_starts() {
    let out = tmp("batch-bad").join("b");
    let o = bin()
        .arg("batch")
        .arg(repo().join("configs/scenarios/fig5.toml"))
        .args(["--vary", "body.mas_kg=uniform:18:24", "--runs", "100"])
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let (_, se) = text(&o);
    assert!(!o.status.success());
    assert!(se.contains("unknown field `mas_kg`"), "{se}");
    assert!(!out.exists(), "nothing written");
}

/// Findings 14: the same `--vary` key twice was accepted (the run used the last), a varied
/// `duration_s` appeared twice in runs.csv, and ten million runs were accepted (~42 GB).
#[test]
fn batch_same_key_twice_refused_duration_once_in_the_table_and_the_run_count_capped() {
    let v = |s: &str| s.parse::<Vary>().unwrap();
    let e = batch::design(&[v("body.mass_kg=list:20,21"), v("body.mass_kg=list:22")], 1, 1).unwrap_err().to_string();
    assert!(e.contains("--vary body.mass_kg: the key is given twice"), "{e}");
    let e = batch::design(&[v("body.mass_kg=uniform:18:24")], batch::MAX_RUNS + 1, 1).unwrap_err().to_string();
    assert!(e.contains("more than 1000000 runs"), "{e}");
    let out = tmp("batch-duration");
    let o = bin()
        .args(["batch", "configs/scenarios/fig5.toml", "--vary", "duration_s=list:0.2,0.3", "--out"])
        .arg(&out)
        .current_dir(repo())
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let csv = std::fs::read_to_string(out.join("runs.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    assert_eq!(header.iter().filter(|h| **h == "duration_s").count(), 1, "{header:?}");
}

/// Finding 11: a 30,000-level dotted key in `--vary` overflowed the stack (exit 134).
#[test]
fn a_thirty_thousand_level_key_is_an_error_not_a_stack_overflow() {
    let deep = format!("initial.{}b=list:1", "a.".repeat(30_000));
    let o = bin()
        .args(["batch", "configs/scenarios/fig5.toml", "--vary", &deep, "--out"])
        .arg(tmp("deep-key"))
        .current_dir(repo())
        .output()
        .unwrap();
    let (_, se) = text(&o);
    assert_eq!(o.status.code(), Some(1), "{}", &se[se.len().saturating_sub(300)..]);
    assert!(se.contains("dotted parts: at most 200 and 16"), "{}", &se[se.len().saturating_sub(300)..]);
}

/// Finding 14: `list:-1,20` refused the batch while `list:20,-1` ran it with an error row.
#[test]
fn a_bad_list_value_refuses_the_batch_wherever_it_stands() {
    for list in ["list:-1,20", "list:20,-1", "grid:20:-1:3"] {
        let o = bin()
            .args(["batch", "configs/scenarios/fig5.toml", "--vary", &format!("body.mass_kg={list}"), "--out"])
            .arg(tmp("bad-list"))
            .current_dir(repo())
            .output()
            .unwrap();
        let (_, se) = text(&o);
        assert_eq!(o.status.code(), Some(1), "{list}: {se}");
        assert!(se.contains("--vary body.mass_kg") && se.contains("body.mass_kg = -1: must be"), "{list}: {se}");
    }
}
