//! Output folders are written whole or not at all: an old run is replaced, not mixed with the
//! new one; a failed or interrupted run leaves the folder as it was; a folder that is not an
//! omnitrack run's is refused unless `--force`; `summary.json` says what made it.

use std::path::{Path, PathBuf};

use crate::{bin, repo};
use std::process::Command;

/// A fresh, absent path under the temp folder.
fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("omnitrack-out-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn names(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
    v.sort();
    v
}

/// No staging folder is left beside `out`.
fn no_leftovers(out: &Path) {
    let stem = out.file_name().unwrap().to_string_lossy().into_owned();
    let left: Vec<String> = names(out.parent().unwrap()).into_iter().filter(|n| n.starts_with(&format!(".{stem}."))).collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}

/// A copy of fig5.toml (and its robot) in `dir`, with `edit` applied to the scenario's text.
fn scenario(dir: &Path, edit: impl Fn(String) -> String) -> PathBuf {
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(repo().join("configs/robots/paper.toml"), dir.join("robots/paper.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/scenarios/fig5.toml")).unwrap();
    let p = dir.join("scenarios/fig5.toml");
    std::fs::write(&p, edit(text)).unwrap();
    p
}

#[test]
fn a_new_run_replaces_an_old_one_whole_and_says_what_made_it() {
    let out = fresh("replace");
    let o = bin().args(["reproduce", "fig7", "--out"]).arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(out.join("comparison.json").is_file());
    let inputs = fresh("replace-inputs");
    let s = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 1.0"));
    let o = bin().arg("run").arg(&s).arg("--out").arg(&out).output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let have = names(&out);
    assert!(!have.iter().any(|n| n == "comparison.json" || n == "no-slip"), "fig7's files are gone: {have:?}");
    for f in ["log.csv", "summary.json", "report.html", "inputs"] {
        assert!(have.iter().any(|n| n == f), "{f} in {have:?}");
    }
    assert_eq!(names(&out.join("inputs")), vec!["fig5.toml".to_string(), "paper.toml".to_string()]);
    assert_eq!(std::fs::read_to_string(out.join("inputs/fig5.toml")).unwrap(), std::fs::read_to_string(&s).unwrap());
    let summary: serde_json::Value = serde_json::from_str(&std::fs::read_to_string(out.join("summary.json")).unwrap()).unwrap();
    assert_eq!(summary["omnitrack_version"], env!("CARGO_PKG_VERSION"));
    assert_eq!(summary["inputs"], serde_json::json!(["inputs/fig5.toml", "inputs/paper.toml"]));
    no_leftovers(&out);
}

#[test]
fn a_folder_that_is_not_a_runs_output_is_refused_unless_forced() {
    let out = fresh("foreign");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("thesis.tex"), "precious").unwrap();
    let inputs = fresh("foreign-inputs");
    let s = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    let o = bin().arg("run").arg(&s).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1));
    assert!(err.contains("not written by omnitrack") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("thesis.tex")).unwrap(), "precious");
    let o = bin().arg("run").arg(&s).arg("--out").arg(&out).arg("--force").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("thesis.tex").exists() && out.join("summary.json").is_file());
    no_leftovers(&out);
}

/// Waits (at most `limit_s`) for `child` to end; kills it and fails if it does not.
fn wait_at_most(mut child: std::process::Child, limit_s: f64) -> std::process::Output {
    let t0 = std::time::Instant::now();
    while child.try_wait().unwrap().is_none() {
        if t0.elapsed().as_secs_f64() > limit_s {
            let _ = child.kill();
            panic!("still running {limit_s} s after the signal");
        }
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    child.wait_with_output().unwrap()
}

fn signal(child: &std::process::Child, sig: &str) {
    assert!(Command::new("kill").args([&format!("-{sig}"), &child.id().to_string()]).status().unwrap().success());
}

/// Every file under `dir` with its bytes, sorted by path.
fn snapshot(dir: &Path) -> Vec<(PathBuf, Vec<u8>)> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else {
                out.push((p.strip_prefix(dir).unwrap().to_path_buf(), std::fs::read(&p).unwrap()));
            }
        }
    }
    out.sort();
    out
}

/// Ctrl-C (SIGINT), SIGTERM and SIGHUP mid-run: exit 130 within the grace (the limit here
/// only catches a hang), the old folder byte for byte as it was, no staging folder left.
#[test]
fn sigint_sigterm_and_sighup_mid_run_leave_the_old_folder_byte_identical() {
    let inputs = fresh("signals-inputs");
    let good = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    let long = scenario(&inputs.join("long"), |t| t.replace("duration_s = 10.0", "duration_s = 3000.0"));
    for sig in ["INT", "TERM", "HUP"] {
        let out = fresh(&format!("signal-{sig}"));
        assert!(bin().arg("run").arg(&good).arg("--out").arg(&out).status().unwrap().success());
        let before = snapshot(&out);
        let child = bin().arg("run").arg(&long).arg("--out").arg(&out).stderr(std::process::Stdio::piped()).spawn().unwrap();
        let staging = out.with_file_name(format!(".{}.partial-{}", out.file_name().unwrap().to_string_lossy(), child.id()));
        let t0 = std::time::Instant::now();
        while !staging.join("log.csv").exists() && t0.elapsed().as_secs() < 30 {
            std::thread::sleep(std::time::Duration::from_millis(20));
        }
        std::thread::sleep(std::time::Duration::from_millis(300));
        signal(&child, sig);
        let o = wait_at_most(child, 5.0);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(130), "SIG{sig}: {err}");
        assert!(err.contains("interrupted"), "SIG{sig}: {err}");
        assert!(snapshot(&out) == before, "SIG{sig}: the old run is untouched");
        assert!(!staging.exists(), "SIG{sig}: the staging folder is removed");
        no_leftovers(&out);
    }
}

/// Ctrl-C while the run is still being set up (before its first sample): the same.
#[test]
fn ctrl_c_at_set_up_stops_the_command_and_leaves_nothing_behind() {
    let out = fresh("sigint-setup");
    let inputs = fresh("sigint-setup-inputs");
    let good = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    assert!(bin().arg("run").arg(&good).arg("--out").arg(&out).status().unwrap().success());
    let before = snapshot(&out);
    for delay_ms in [0, 5, 20] {
        let child = bin()
            .args(["batch", "configs/scenarios/fig5.toml", "--vary", "body.mass_kg=uniform:18:24", "--runs", "100000", "--out"])
            .arg(&out)
            .current_dir(repo())
            .stderr(std::process::Stdio::piped())
            .spawn()
            .unwrap();
        std::thread::sleep(std::time::Duration::from_millis(delay_ms));
        signal(&child, "INT");
        let o = wait_at_most(child, 5.0);
        let err = String::from_utf8_lossy(&o.stderr);
        // a signal before the handler is in place ends the program by the signal itself
        assert!(o.status.code() == Some(130) || o.status.code().is_none(), "{delay_ms} ms: {err}");
        assert!(snapshot(&out) == before, "{delay_ms} ms: the old run is untouched");
        no_leftovers(&out);
    }
}

/// Ctrl-C mid-batch: the batch stops within the grace, its folder stays as it was, and the
/// rows it finished are written beside it (`OUT.interrupted.csv`).
#[test]
fn ctrl_c_mid_batch_stops_it_and_keeps_the_rows_it_finished() {
    let out = fresh("sigint-batch");
    let kept = out.with_file_name(format!("{}.interrupted.csv", out.file_name().unwrap().to_string_lossy()));
    let _ = std::fs::remove_file(&kept);
    let inputs = fresh("sigint-batch-inputs");
    let s = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.2"));
    let mut child = bin()
        .arg("batch")
        .arg(&s)
        .args(["--vary", "body.mass_kg=uniform:18:24", "--runs", "100000", "--threads", "1", "--out"])
        .arg(&out)
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    // let some runs finish (each is ~0.2 s of simulated time)
    std::thread::sleep(std::time::Duration::from_millis(1500));
    assert!(child.try_wait().unwrap().is_none(), "the batch ended by itself");
    signal(&child, "INT");
    let o = wait_at_most(child, 5.0);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(!out.exists(), "no folder was made");
    no_leftovers(&out);
    let csv = std::fs::read_to_string(&kept).unwrap_or_else(|e| panic!("{}: {e}; {err}", kept.display()));
    let rows: Vec<&str> = csv.lines().skip(1).collect();
    assert!(!rows.is_empty(), "{err}");
    assert!(err.contains(&format!("the {} runs that finished", rows.len())), "{err}");
    assert!(csv.starts_with("run,body.mass_kg,"), "{csv}");
    for r in &rows {
        assert!(r.ends_with(','), "finished without an error: {r}");
    }
}

/// A run killed with SIGKILL cannot clean up; the next run into the same place removes its
/// staging folder (and never one of a live process).
#[test]
fn a_killed_runs_staging_folder_is_removed_by_the_next_run() {
    let out = fresh("sigkill");
    let inputs = fresh("sigkill-inputs");
    let good = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    let long = scenario(&inputs.join("long"), |t| t.replace("duration_s = 10.0", "duration_s = 3000.0"));
    let mut child = bin().arg("run").arg(&long).arg("--out").arg(&out).spawn().unwrap();
    let staging = out.with_file_name(format!(".{}.partial-{}", out.file_name().unwrap().to_string_lossy(), child.id()));
    let t0 = std::time::Instant::now();
    while !staging.join("log.csv").exists() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    assert!(staging.exists(), "SIGKILL leaves its staging folder");
    // a folder named for a live process (this test's) is left alone
    let live = out.with_file_name(format!(".{}.partial-{}", out.file_name().unwrap().to_string_lossy(), std::process::id()));
    std::fs::create_dir_all(&live).unwrap();
    assert!(bin().arg("run").arg(&good).arg("--out").arg(&out).status().unwrap().success());
    assert!(!staging.exists(), "the dead run's staging folder is removed");
    assert!(live.exists(), "a live process's is not");
    std::fs::remove_dir_all(&live).unwrap();
    no_leftovers(&out);
}

/// A folder of a user's own files is not taken for a run's because it holds a file named as
/// one of a run's (`summary.json`): only the mark the program writes counts.
#[test]
fn user_files_beside_a_summary_json_of_their_own_are_not_deleted() {
    let out = fresh("user-summary");
    std::fs::create_dir_all(&out).unwrap();
    std::fs::write(out.join("summary.json"), "{}").unwrap();
    std::fs::write(out.join("thesis.tex"), "precious").unwrap();
    let inputs = fresh("user-summary-inputs");
    let s = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    let o = bin().arg("run").arg(&s).arg("--out").arg(&out).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("not written by omnitrack") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("thesis.tex")).unwrap(), "precious");
    // a folder the program wrote carries its mark and is replaced without --force
    let ours = fresh("user-summary-ours");
    assert!(bin().arg("run").arg(&s).arg("--out").arg(&ours).status().unwrap().success());
    assert!(ours.join(".omnitrack-run").is_file());
    assert!(bin().arg("run").arg(&s).arg("--out").arg(&ours).status().unwrap().success());
}

/// The reproducer of an endless run: the paper robot at this mass sent nalgebra's
/// eigenvalue iteration into a loop without end in the step-stability check.
#[test]
fn endless_run_at_mass_19_381445835858763_finishes() {
    let dir = fresh("endless-mass");
    let s = scenario(&dir, |t| t.replace("duration_s = 10.0", "duration_s = 0.2"));
    let robot = std::fs::read_to_string(dir.join("robots/paper.toml")).unwrap();
    std::fs::write(dir.join("robots/paper.toml"), robot.replace("mass_kg = 20.0", "mass_kg = 19.381445835858763")).unwrap();
    let child = bin().arg("run").arg(&s).arg("--out").arg(fresh("endless-mass-out")).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let o = wait_at_most(child, 60.0);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
}

#[test]
fn a_config_that_is_not_a_file_of_text_is_refused_without_reading_it_all() {
    let inputs = fresh("devzero");
    let s = scenario(&inputs, |t| t.replace("robot = \"../robots/paper.toml\"   # relative to this file", "robot = \"/dev/zero\""));
    let o = bin().arg("run").arg(&s).arg("--out").arg(fresh("devzero-out")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("/dev/zero") && err.contains("not a config file"), "{err}");
    let s = scenario(&inputs, |t| t.replace("name = \"fig5\"", &format!("name = \"{}\"", "x".repeat(10_000))));
    let o = bin().arg("run").arg(&s).arg("--out").arg(fresh("longname-out")).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("name: 10000 characters; at most 200"), "{err}");
}
