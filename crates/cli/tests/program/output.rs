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
    assert!(err.contains("not an omnitrack run's") && err.contains("--force"), "{err}");
    assert_eq!(std::fs::read_to_string(out.join("thesis.tex")).unwrap(), "precious");
    let o = bin().arg("run").arg(&s).arg("--out").arg(&out).arg("--force").output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(!out.join("thesis.tex").exists() && out.join("summary.json").is_file());
    no_leftovers(&out);
}

#[test]
fn ctrl_c_stops_the_run_and_leaves_the_old_folder_as_it_was() {
    let out = fresh("sigint");
    let inputs = fresh("sigint-inputs");
    let good = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 0.5"));
    assert!(bin().arg("run").arg(&good).arg("--out").arg(&out).status().unwrap().success());
    let before = std::fs::read(out.join("log.csv")).unwrap();
    // long enough that it is still running when interrupted
    let s = scenario(&inputs, |t| t.replace("duration_s = 10.0", "duration_s = 3000.0"));
    let child = bin().arg("run").arg(&s).arg("--out").arg(&out).stderr(std::process::Stdio::piped()).spawn().unwrap();
    let staging = out.with_file_name(format!(".{}.partial-{}", out.file_name().unwrap().to_string_lossy(), child.id()));
    let t0 = std::time::Instant::now();
    while !staging.join("log.csv").exists() && t0.elapsed().as_secs() < 30 {
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    std::thread::sleep(std::time::Duration::from_millis(300));
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let o = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(130), "{err}");
    assert!(err.contains("interrupted"), "{err}");
    assert_eq!(std::fs::read(out.join("log.csv")).unwrap(), before, "the old run is untouched");
    assert!(!staging.exists(), "the staging folder is removed");
    no_leftovers(&out);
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
