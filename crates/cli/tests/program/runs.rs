//! The `omnitrack` program, driven as a user drives it.

use std::path::{Path, PathBuf};

use crate::{bin, repo};
use std::process::Output;

pub(crate) fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omnitrack-test-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

pub(crate) fn text(o: &Output) -> (String, String) {
    (String::from_utf8_lossy(&o.stdout).into_owned(), String::from_utf8_lossy(&o.stderr).into_owned())
}

/// A number as a page of docs/ quotes it, against what the program wrote: equal when
/// rounded to as many decimals as the page gives.
pub(crate) fn quoted(page: &str, text: &str, value: f64) {
    let doc = std::fs::read_to_string(repo().join("docs").join(page)).unwrap();
    let decimals = text.split('.').nth(1).map_or(0, |d| d.len());
    let shown = format!("{value:.decimals$}");
    assert_eq!(shown, text, "docs/{page} quotes {text}; the program gives {value}");
    assert!(doc.contains(text), "docs/{page} should quote {text}");
}

/// The numbers of a row of a table in `page` whose first cell contains `label`: each cell's
/// leading number as written.
pub(crate) fn table_row(page: &str, label: &str) -> Vec<String> {
    let doc = std::fs::read_to_string(repo().join("docs").join(page)).unwrap();
    let row = doc
        .lines()
        .find(|l| l.starts_with('|') && l.split('|').nth(1).is_some_and(|c| c.contains(label)))
        .unwrap_or_else(|| panic!("docs/{page}: no row {label}"));
    row.split('|')
        .skip(2)
        .filter_map(|c| {
            let n: String = c.trim().trim_start_matches("**").chars().take_while(|ch| ch.is_ascii_digit() || *ch == '.').collect();
            (!n.is_empty()).then_some(n)
        })
        .collect()
}

pub(crate) fn check_outputs(dir: &Path, wheels: usize) -> serde_json::Value {
    // a run that follows no reference (an open-loop schedule) plots what the body did instead
    let open_loop = dir.join("displacement.png").exists();
    let stems = if open_loop {
        ["velocities", "path", "displacement", "voltages"]
    } else {
        ["velocity_errors", "path", "tracking_errors", "voltages"]
    };
    for stem in stems {
        let png = std::fs::read(dir.join(format!("{stem}.png"))).unwrap();
        assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n", "{stem}.png is a PNG");
        assert!(png.len() > 10_000, "{stem}.png has content");
        let svg = std::fs::read_to_string(dir.join(format!("{stem}.svg"))).unwrap();
        assert!(svg.contains("<svg") && svg.contains("(s)") || svg.contains("(m)"), "{stem}.svg has axis labels with units");
    }
    let html = std::fs::read_to_string(dir.join("report.html")).unwrap();
    assert!(html.matches("<svg").count() >= 4, "the plots inline");
    assert!(!html.contains("src=\"http") && !html.contains("href=\"http"), "report needs no network");
    let csv = std::fs::read_to_string(dir.join("log.csv")).unwrap();
    let header: Vec<&str> = csv.lines().next().unwrap().split(',').collect();
    let mut want = vec!["t", "x", "y", "theta", "vx", "vy", "omega", "x_d", "y_d", "theta_d", "vx_d", "vy_d", "omega_d"];
    let us: Vec<String> = (1..=wheels).map(|i| format!("u{i}")).collect();
    want.extend(us.iter().map(String::as_str));
    for w in want {
        assert!(header.contains(&w), "log.csv has column {w}: {header:?}");
    }
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("summary.json")).unwrap()).unwrap();
    for k in [
        "max_position_error_m",
        "rms_position_error_m",
        "final_position_error_m",
        "max_heading_error_rad",
        "peak_voltage_v",
        "saturated_fraction",
    ] {
        assert!(summary[k].is_number(), "summary.json has {k}");
    }
    summary
}

#[test]
fn reproduce_fig5_writes_log_summary_plots_and_report() {
    let out = tmp("fig5");
    let o = bin().args(["reproduce", "fig5", "--out"]).arg(&out).output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    let s = check_outputs(&out, 4);
    assert!((s["max_position_error_m"].as_f64().unwrap() - 3.139982506994574e-2).abs() < 1e-9);
    assert_eq!(s["saturated_fraction"].as_f64().unwrap(), 0.0);
    let csv = std::fs::read_to_string(out.join("log.csv")).unwrap();
    assert_eq!(csv.lines().count(), 1 + 10_001, "header + one row per 1 ms period + the final sample");
    // findings (README numbers): what docs/FIGURES.md says of Fig. 5 is what this run gives
    let mm = |k: &str| s[k].as_f64().unwrap() * 1e3;
    quoted("FIGURES.md", "31.4", mm("max_position_error_m"));
    quoted("FIGURES.md", "0.05", mm("final_position_error_m"));
    quoted("FIGURES.md", "10.7", s["peak_voltage_v"].as_f64().unwrap());
    // and with the feedback a real robot has: the tracking error of the true state, in the report
    let f = check_outputs(&out.join("fused"), 4);
    assert!(f["rms_position_error_m"].as_f64().unwrap() < 1.5 * s["rms_position_error_m"].as_f64().unwrap(), "{f}");
    assert!(f["rms_estimate_error_m"].as_f64().unwrap() > 0.0);
    for stem in ["estimate_error", "slip_signal"] {
        assert!(out.join("fused").join(format!("{stem}.png")).exists(), "{stem}");
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("Feedback like the real robot's") && html.contains("fused/report.html"));
    let header = std::fs::read_to_string(out.join("fused/log.csv")).unwrap().lines().next().unwrap().to_string();
    for c in ["x_hat", "y_hat", "theta_hat", "vx_hat", "vy_hat", "omega_hat", "slip_signal", "slip_flag"] {
        assert!(header.split(',').any(|h| h == c), "fused log.csv has {c}");
    }
}

#[test]
fn every_shipped_scenario_runs() {
    let dir = repo().join("configs/scenarios");
    let mut n = 0;
    for entry in std::fs::read_dir(&dir).unwrap() {
        let path = entry.unwrap().path();
        if path.extension().is_some_and(|e| e == "toml") {
            if path.file_stem().unwrap().to_str().unwrap().ends_with("_firmware") {
                // their controller is the firmware in QEMU: built first
                crate::firmware::firmware_built();
            }
            let out = tmp(&format!("shipped-{}", path.file_stem().unwrap().to_str().unwrap()));
            let o = bin().arg("run").arg(&path).arg("--out").arg(&out).output().unwrap();
            let (so, se) = text(&o);
            assert!(o.status.success(), "{}: {so}\n{se}", path.display());
            let s = check_outputs(&out, s_wheels(&out));
            if !s["controller"].as_str().unwrap().contains("open-loop") {
                assert!(s["final_position_error_m"].as_f64().unwrap() < 0.02, "{}: {s}", path.display());
            }
            n += 1;
        }
    }
    assert!(n >= 6, "found {n} scenarios");
}

fn s_wheels(out: &Path) -> usize {
    let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    s["wheel_count"].as_u64().unwrap() as usize
}

#[test]
fn model_json_prints_the_model_md_matrices() {
    let robot = repo().join("configs/robots/paper.toml");
    for (variant, e00, e01, e22) in
        [("no-slip", 72.885, 0.0, 6.582), ("paper", -60.115, -73.5, 18.594), ("consistent", 279.385, 0.0, 18.594)]
    {
        let o = bin().arg("model").arg(&robot).args(["--variant", variant, "--json"]).output().unwrap();
        assert!(o.status.success(), "{:?}", text(&o));
        let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
        let at = |m: &str, r: usize, c: usize| v[m][r][c].as_f64().unwrap();
        assert!((at("G", 0, 0) - 20.4330).abs() < 6e-5 && (at("G", 2, 2) - 0.340109).abs() < 1e-6);
        assert!((at("E", 0, 0) - e00).abs() < 6e-4, "{variant}");
        assert!((at("E", 0, 1) - e01).abs() < 6e-4, "{variant}");
        assert!((at("E", 2, 2) - e22).abs() < 6e-4, "{variant}");
        assert_eq!(v["H_prime"].as_array().unwrap().len(), 3);
        assert_eq!(v["H_prime"][0].as_array().unwrap().len(), 4);
        assert!((at("H_prime", 2, 0) - 5.738739 * 0.2125).abs() < 1e-5);
    }
    // the human-readable form too
    let o = bin().arg("model").arg(&robot).output().unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("279.385"));
}

#[test]
fn bench_reports_a_median() {
    let o = bin().arg("bench").arg(repo().join("configs/scenarios/fig5.toml")).args(["--repeat", "3", "--json"]).output().unwrap();
    assert!(o.status.success(), "{:?}", text(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
    assert!(v["median_run_s"].as_f64().unwrap() > 0.0);
    assert_eq!(v["repeat"], 3);
    // and as one run of a batch: the same 10,001 periods, what they cost on top, consistent
    let (batch, periods) = (v["median_batch_run_s"].as_f64().unwrap(), v["control_periods"].as_f64().unwrap());
    assert!(batch > 0.0 && (v["batch_robot_steps_per_s"].as_f64().unwrap() - periods / batch).abs() < 1e-6 * periods / batch, "{v}");
    assert!((v["batch_overhead"].as_f64().unwrap() - (batch / v["median_run_s"].as_f64().unwrap() - 1.0)).abs() < 1e-12, "{v}");
    // the human-readable form names both
    let o = bin().arg("bench").arg(repo().join("configs/scenarios/fig5.toml")).args(["--repeat", "1"]).output().unwrap();
    let (so, _) = text(&o);
    assert!(so.contains("per control period") && so.contains("as one run of `omnitrack batch`"), "{so}");
}

#[test]
fn shell_completions_know_every_command() {
    let o = bin().args(["completions", "bash"]).output().unwrap();
    assert!(o.status.success());
    let script = String::from_utf8_lossy(&o.stdout);
    for word in ["reproduce", "control", "keys", "--force", "--record"] {
        assert!(script.contains(word), "{word} in the bash completions");
    }
}

#[test]
fn every_shipped_robot_prints_its_model() {
    for entry in std::fs::read_dir(repo().join("configs/robots")).unwrap() {
        let path = entry.unwrap().path();
        for variant in ["no-slip", "paper", "consistent"] {
            let o = bin().arg("model").arg(&path).args(["--variant", variant, "--json"]).output().unwrap();
            assert!(o.status.success(), "{}: {:?}", path.display(), text(&o));
            let v: serde_json::Value = serde_json::from_slice(&o.stdout).unwrap();
            assert!(v["G"][0][0].as_f64().unwrap() > 0.0);
        }
    }
}

#[test]
fn reproduce_fig7_runs_both_controllers_on_the_slipping_plant_and_compares_them() {
    let out = tmp("fig7");
    let o = bin().args(["reproduce", "fig7", "--out"]).arg(&out).output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    assert!(so.contains("As measured, fed the true state: `slip-aware` deviated least"), "{so}");
    for run in ["no-slip", "consistent"] {
        let s = check_outputs(&out.join(run), 4);
        let csv = std::fs::read_to_string(out.join(run).join("log.csv")).unwrap();
        let header = csv.lines().next().unwrap();
        for c in ["w1", "slip4", "load2", "traction_use3", "i1", "z1"] {
            assert!(header.split(',').any(|h| h == c), "{run}: log.csv has {c}");
        }
        for stem in ["wheel_slip", "traction_use", "wheel_loads", "tracking_errors", "velocity_errors"] {
            assert!(out.join(run).join(format!("{stem}.png")).exists(), "{run}: {stem}.png");
            // where the wheel meets the obstacle is marked; no axis reads -0; Fig. 5's caption is Fig. 5's
            let svg = std::fs::read_to_string(out.join(run).join(format!("{stem}.svg"))).unwrap();
            assert!(svg.contains("a wheel meets the obstacle"), "{run}: {stem}.svg marks the obstacle");
            assert!(!svg.contains(">-0<") && !svg.contains(">-0.0") && !svg.contains("cf. Fig. 5"), "{run}: {stem}.svg");
        }
        let a = &s["after_obstacle"];
        // the robot meets the obstacle, recovers and goes on
        assert!(a["t_hit_s"].as_f64().unwrap() > 1.5, "{run}: {a}");
        assert!(a["final_lateral_deviation_m"].as_f64().unwrap().abs() < 1e-3, "{run}: {a}");
        assert!(a["settling_time_s"].as_f64().unwrap() < 1.5, "{run}: {a}");
    }
    for stem in ["x_t", "y_t", "heading_t"] {
        assert!(out.join(format!("{stem}.svg")).exists());
    }
    // findings (README numbers: Fig. 7 14.73 against 14.70 mm, …): docs/FIGURES.md's table is
    // what these runs give, each cell to the decimals it shows
    for run in ["no-slip", "consistent", "consistent-fused", "slip-aware", "slip-aware-fused"] {
        let s: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join(run).join("summary.json")).unwrap()).unwrap();
        let cells = table_row("FIGURES.md", &format!("`{run}`"));
        let got = [
            s["after_obstacle"]["peak_lateral_deviation_m"].as_f64().unwrap() * 1e3,
            s["max_heading_error_rad"].as_f64().unwrap(),
            s["final_position_error_m"].as_f64().unwrap() * 1e3,
        ];
        assert_eq!(cells.len(), 3, "{run}: {cells:?}");
        for (c, v) in cells.iter().zip(got) {
            quoted("FIGURES.md", c, v);
        }
    }
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    assert!(html.contains("As measured") && html.contains("no-slip/report.html"));
    assert!(html.contains("Feedback like the real robot's") && html.contains("consistent-fused/report.html"));
    let fused = check_outputs(&out.join("consistent-fused"), 4);
    assert!(fused["after_obstacle"]["final_lateral_deviation_m"].as_f64().unwrap().abs() < 5e-3, "{fused}");
    // golden figures of both runs (the adaptive Rosenbrock-W at rtol 3e-3 is deterministic;
    // Dormand-Prince at rtol 1e-9 puts the consistent run's peak at 0.0146959 m, Dormand-Prince
    // at 1e-3, the default before, at 0.0147348 m)
    let c: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("comparison.json")).unwrap()).unwrap();
    let peak = |i: usize| c[i]["after_obstacle"]["peak_lateral_deviation_m"].as_f64().unwrap();
    assert_eq!(c[0]["run"], "no-slip");
    assert!((peak(0) - 0.009549617122460552).abs() < 1e-9, "no-slip peak |y| {}", peak(0));
    assert!((peak(1) - 0.014695380040500703).abs() < 1e-9, "consistent peak |y| {}", peak(1));
    // the slip-aware controller beside them, with the true state and with the fused sensors
    let run =
        |name: &str| c.as_array().unwrap().iter().find(|r| r["run"] == name).unwrap_or_else(|| panic!("{name} in comparison.json")).clone();
    let (sa, saf) = (run("slip-aware"), run("slip-aware-fused"));
    let after = |r: &serde_json::Value, k: &str| r["after_obstacle"][k].as_f64().unwrap();
    assert!(after(&sa, "peak_lateral_deviation_m") <= 1.5e-3 && after(&sa, "peak_heading_error_rad") <= 0.02, "{sa}");
    assert!(sa["summary"]["final_position_error_m"].as_f64().unwrap() <= 2e-3, "{sa}");
    assert!(after(&saf, "peak_heading_error_rad") <= 0.03 && saf["summary"]["final_position_error_m"].as_f64().unwrap() <= 5e-3, "{saf}");
    assert!(after(&saf, "peak_lateral_deviation_m") < peak(1), "{saf}");
    for run in ["slip-aware", "slip-aware-fused"] {
        check_outputs(&out.join(run), 4);
    }
}

#[test]
fn the_robustness_study_writes_its_table_plot_and_report() {
    let out = tmp("robustness");
    let o = bin()
        .args(["study", "robustness"])
        .arg(repo().join("configs/scenarios/fig5_slip_aware.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    for f in ["robustness.csv", "robustness.md", "robustness.png", "robustness.svg", "report.html"] {
        assert!(out.join(f).exists(), "{f}");
    }
    let csv = std::fs::read_to_string(out.join("robustness.csv")).unwrap();
    // every variation with each of the three controllers
    assert!(csv.lines().count() > 3 * 10, "{csv}");
    let row = |v: &str, c: &str| -> f64 {
        let l = csv.lines().find(|l| l.starts_with(&format!("{v},{c},"))).unwrap_or_else(|| panic!("{v} {c}"));
        l.split(',').nth(2).unwrap().parse().unwrap()
    };
    // friction x0: the paper's CTLC runs away, the slip-aware controller stays within 4 mm
    assert!(row("friction x0", "ctlc") > 0.1, "{csv}");
    assert!(row("friction x0", "slip-aware") < 4e-3, "{csv}");
    assert!(so.contains("| friction x0 |"), "{so}");
}

/// Findings (README numbers: the retuned CTLC "2.1 rad" against 2.41): what docs/FIGURES.md
/// says of the Fig. 7 robustness study is what the study gives.
#[test]
fn robustness_numbers_in_figures_md_are_the_studys() {
    let out = tmp("robustness7");
    let o = bin()
        .args(["study", "robustness"])
        .arg(repo().join("configs/scenarios/fig7_slip_aware.toml"))
        .arg("--out")
        .arg(&out)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    let csv = std::fs::read_to_string(out.join("robustness.csv")).unwrap();
    let rows: Vec<Vec<String>> = csv.lines().skip(1).map(|l| l.split(',').map(String::from).collect()).collect();
    let worst_heading = |c: &str| rows.iter().filter(|r| r[1] == c).map(|r| r[3].parse::<f64>().unwrap()).fold(0.0, f64::max);
    quoted("FIGURES.md", "2.41", worst_heading("ctlc-retuned-4x"));
    quoted("FIGURES.md", "0.061", worst_heading("slip-aware"));
    let at = |v: &str, c: &str| rows.iter().find(|r| r[1] == c && r[0] == v).map(|r| r[2].parse::<f64>().unwrap() * 1e3).unwrap();
    quoted("FIGURES.md", "93.6", at("mass x0.7", "slip-aware"));
    quoted("FIGURES.md", "16.9", at("mass x0.7", "ctlc-retuned-4x"));
}

#[test]
fn an_unlimited_supply_runs_and_plots_no_limit_line() {
    // voltage_limit_v = inf is "no limit": it used to be stored as 1.8e308 V and the voltage
    // plot tried to draw lines there, for ever
    let good = std::fs::read_to_string(repo().join("configs/scenarios/fig5.toml")).unwrap();
    let robots = repo().join("configs/robots").canonicalize().unwrap();
    let edited =
        good.replacen("voltage_limit_v = 24.0", "voltage_limit_v = inf", 1).replace("\"../robots/", &format!("\"{}/", robots.display()));
    assert!(edited.contains("voltage_limit_v = inf"));
    let dir = tmp("unlimited");
    std::fs::write(dir.join("s.toml"), edited).unwrap();
    let o = bin().arg("run").arg(dir.join("s.toml")).arg("--out").arg(dir.join("out")).output().unwrap();
    let (so, se) = text(&o);
    assert!(o.status.success(), "{so}\n{se}");
    let svg = std::fs::read_to_string(dir.join("out").join("voltages.svg")).unwrap();
    assert!(!svg.contains("V limit"), "no limit line for no limit");
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(dir.join("out").join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["saturated_fraction"].as_f64(), Some(0.0));
}

#[test]
fn tick_labels_never_read_minus_zero_and_fit_the_span() {
    use omnitrack_cli::plots::tick;
    assert_eq!(tick(-0.0, 1.0), "0.00");
    assert_eq!(tick(-1e-17, 1.0), "0.00");
    assert_eq!(tick(-0.25, 1.0), "-0.25");
    assert_eq!(tick(0.3, 0.48), "0.300");
    assert_eq!(tick(1500.0, 4000.0), "1500");
    assert_eq!(tick(2e-4, 1e-3), "0.00020");
}

/// A polyline that turns back on itself is drawn in pieces: a thick line's mitred corner at a
/// reversal drew a voltage use of 0.99 up to about 1.03 in `plan_limits.png`.
#[test]
fn plan_limits_corners_above_the_data_are_gone() {
    use omnitrack_cli::plots::pieces;
    let zigzag: Vec<(f64, f64)> = (0..6).map(|i| (i as f64 * 0.01, if i % 2 == 0 { 0.95 } else { 0.99 })).collect();
    let parts = pieces(&zigzag, (1000.0, 1000.0));
    assert_eq!(parts.len(), 5, "{parts:?}");
    // every piece turns less than 100 degrees at each inner point, and the pieces share ends
    for w in parts.windows(2) {
        assert_eq!(w[0].last(), w[1].first());
    }
    // a smooth curve stays one piece
    let smooth: Vec<(f64, f64)> = (0..50).map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin())).collect();
    assert_eq!(pieces(&smooth, (100.0, 100.0)).len(), 1);
}

/// The open-loop launch follows no reference: its report plots what the body did and how
/// far it went, not "velocity errors" against a reference that does not exist.
#[test]
fn open_loop_launch_velocity_error_plot_is_gone() {
    let out = tmp("launch-plots");
    let o = bin().arg("run").arg(repo().join("configs/scenarios/launch_open_loop.toml")).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", text(&o).1);
    for stem in ["velocities", "displacement", "path", "voltages", "wheel_slip"] {
        assert!(out.join(format!("{stem}.svg")).is_file(), "{stem}");
    }
    for stem in ["velocity_errors", "tracking_errors"] {
        assert!(!out.join(format!("{stem}.svg")).exists(), "{stem}");
    }
    assert!(!std::fs::read_to_string(out.join("path.svg")).unwrap().contains("desired"));
}

/// A voltage limit of 9e307 V made the voltage plot's axis span overflow and its ticks loop
/// for ever while the report was written.
#[test]
fn plotting_hang_at_a_voltage_limit_of_9e307_is_gone() {
    let dir = tmp("huge-limit");
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(repo().join("configs/robots/paper.toml"), dir.join("robots/paper.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/scenarios/fig5.toml"))
        .unwrap()
        .replace("duration_s = 10.0", "duration_s = 0.2")
        .replace("voltage_limit_v = 24.0", "voltage_limit_v = 9e307");
    std::fs::write(dir.join("scenarios/fig5.toml"), text).unwrap();
    let mut child = bin().arg("run").arg(dir.join("scenarios/fig5.toml")).arg("--out").arg(dir.join("out")).spawn().unwrap();
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs() > 60 {
            let _ = child.kill();
            panic!("still writing after 60 s");
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(child.wait().unwrap().success());
    assert!(dir.join("out/voltages.png").is_file());
}

/// Finding (reports): the summary table was a JSON dump (quoted strings, `null`,
/// 0.00005188158050276876, 5.071942964002852e-16, metres beside a table in mm). Now: words
/// with units, four significant figures, errors in mm, round-off as 0, no quotes.
#[test]
fn the_reports_summary_table_is_for_people() {
    let rows = omnitrack_cli::report::summary_rows(&serde_json::json!({
        "final_position_error_m": 0.00005188158050276876,
        "final_heading_error_rad": 5.071942964002852e-16,
        "rms_position_error_m": 0.005032040584113472,
        "saturated_fraction": 0.0123,
        "controller": "CTLC on the consistent model",
        "preflight_peak_required_voltage_v": null,
        "samples": 10001,
        "after_obstacle": {"settling_time_s": 0.25},
        "inputs": ["inputs/fig5.toml", "inputs/paper.toml", "inputs/paper.toml"],
    }));
    let get = |k: &str| rows.iter().find(|(l, _)| l == k).unwrap_or_else(|| panic!("{k} in {rows:?}")).1.clone();
    assert_eq!(get("final position error (mm)"), "0.05188");
    assert_eq!(get("final heading error (rad)"), "0");
    assert_eq!(get("rms position error (mm)"), "5.032");
    assert_eq!(get("saturated (%)"), "1.23");
    assert_eq!(get("controller"), "CTLC on the consistent model");
    assert_eq!(get("preflight peak required voltage (V)"), "—");
    assert_eq!(get("samples"), "10001");
    assert_eq!(get("after obstacle: settling time (s)"), "0.25");
    assert_eq!(get("inputs"), "inputs/fig5.toml, inputs/paper.toml");
    assert_eq!(omnitrack_cli::report::sig4(-0.000001), "-1.000e-6");
    assert_eq!(omnitrack_cli::report::sig4(-1e-20), "-1.000e-20");
    assert_eq!(omnitrack_cli::report::sig4(1234567.0), "1.235e6");
    assert_eq!(omnitrack_cli::report::sig4(-0.0001), "-0.0001");
    let out = tmp("report-table");
    let inputs = tmp("report-table-inputs");
    std::fs::create_dir_all(inputs.join("scenarios")).unwrap();
    std::fs::create_dir_all(inputs.join("robots")).unwrap();
    std::fs::copy(repo().join("configs/robots/paper.toml"), inputs.join("robots/paper.toml")).unwrap();
    let text =
        std::fs::read_to_string(repo().join("configs/scenarios/fig5.toml")).unwrap().replace("duration_s = 10.0", "duration_s = 0.5");
    std::fs::write(inputs.join("scenarios/fig5.toml"), text).unwrap();
    assert!(bin().arg("run").arg(inputs.join("scenarios/fig5.toml")).arg("--out").arg(&out).status().unwrap().success());
    let html = std::fs::read_to_string(out.join("report.html")).unwrap();
    let table = &html[html.find("<h2>Summary</h2>").unwrap()..html.find("Data: <a").unwrap()];
    assert!(!table.contains("&quot;") && !table.contains("null") && table.contains("max position error (mm)"), "{table}");
}
