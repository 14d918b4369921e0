//! The README's commands, run as written: each `omnitrack …` of its capability table in a
//! fresh folder that holds the repository's `configs/`, so that every `out/…` it names is its
//! own and no two commands write the same place.

use std::path::Path;
use std::process::{Command, Stdio};

use super::runs::{text, tmp};
use super::{bin, repo};

/// The code spans of the README's table rows that are `omnitrack` commands (with any
/// `NAME=value` before them), split into words.
fn commands(readme: &str) -> Vec<Vec<String>> {
    let mut out = Vec::new();
    for line in readme.lines().filter(|l| l.starts_with('|')) {
        for (i, span) in line.split('`').enumerate() {
            let words: Vec<String> = span.split_whitespace().map(String::from).collect();
            let first = words.iter().position(|w| !w.contains('='));
            if i % 2 == 1 && first.is_some_and(|k| words[k] == "omnitrack") {
                out.push(words);
            }
        }
    }
    out
}

/// Where a command writes: its `--out`, `--mcap` and `--ros2-bag` arguments.
fn targets(cmd: &[String]) -> Vec<String> {
    cmd.windows(2).filter(|w| ["--out", "--mcap", "--ros2-bag"].contains(&w[0].as_str())).map(|w| w[1].clone()).collect()
}

/// A folder like a clone's root for the commands: `configs/` (linked) and the firmware's
/// source folder, which `firmware-config` writes into.
fn workspace(name: &str) -> std::path::PathBuf {
    let dir = tmp(name);
    std::os::unix::fs::symlink(repo().join("configs").canonicalize().unwrap(), dir.join("configs")).unwrap();
    std::fs::create_dir_all(dir.join("crates/firmware/src")).unwrap();
    dir
}

/// Runs `cmd` (its first word `omnitrack` after any `NAME=value`) in `cwd`. A command that
/// runs until stopped (`omnitrack ros2`) is stopped with Ctrl-C after `run_s`.
fn run(cmd: &[String], cwd: &Path, run_s: f64) -> std::process::Output {
    let k = cmd.iter().position(|w| w == "omnitrack").unwrap();
    let mut c = bin();
    c.current_dir(cwd).args(&cmd[k + 1..]).stdin(Stdio::null()).stdout(Stdio::piped()).stderr(Stdio::piped());
    for w in &cmd[..k] {
        let (name, value) = w.split_once('=').unwrap();
        c.env(name, value);
    }
    let until_stopped = cmd[k + 1] == "ros2" && !cmd.iter().any(|w| w == "--duration");
    let child = c.spawn().unwrap();
    if until_stopped {
        std::thread::sleep(std::time::Duration::from_secs_f64(run_s));
        assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    }
    child.wait_with_output().unwrap()
}

/// Findings (README): its commands overwrote each other's folders (`run fig5.toml --out
/// out/fig5` replaced `reproduce fig5`'s), named a file that is not shipped, and took a
/// placeholder for a scenario. Every one now runs as written, into a place of its own, and
/// writes what it says.
#[test]
fn readme_commands_overwrite_each_other_no_more_and_each_runs_as_written() {
    let readme = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let cmds = commands(&readme);
    assert!(cmds.len() >= 20, "the table's commands: {cmds:?}");
    // no placeholders: every word is a value, a flag or a file that is shipped
    for cmd in &cmds {
        for w in cmd.iter().filter(|w| w.ends_with(".toml") && !w.contains('=')) {
            assert!(repo().join(w).is_file(), "{cmd:?}: {w} is not in the repository");
        }
        assert!(!cmd.iter().any(|w| w.chars().all(|c| c.is_ascii_uppercase() || c == '_') && w.len() > 1), "{cmd:?}: a placeholder");
    }
    // no two write the same place, nor one inside another's folder
    let all: Vec<String> = cmds.iter().flat_map(|c| targets(c)).collect();
    for (i, a) in all.iter().enumerate() {
        for b in &all[i + 1..] {
            assert!(a != b && !b.starts_with(&format!("{a}/")) && !a.starts_with(&format!("{b}/")), "{a} and {b}");
        }
    }
    // all of them in one folder, one after the other, as a user would: each one's output
    // stays as it wrote it
    let cwd = workspace("readme");
    let mut written: Vec<(String, Vec<String>)> = Vec::new();
    for cmd in &cmds {
        let o = run(cmd, &cwd, 3.0);
        let (so, se) = text(&o);
        assert!(o.status.success(), "{}: exit {:?}\n{so}\n{se}", cmd.join(" "), o.status.code());
        for t in targets(cmd) {
            let p = cwd.join(&t);
            assert!(p.exists(), "{}: wrote no {t}", cmd.join(" "));
            let listing = if p.is_dir() {
                let mut v: Vec<String> =
                    std::fs::read_dir(&p).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
                v.sort();
                v
            } else {
                vec![]
            };
            written.push((t, listing));
        }
    }
    for (t, listing) in &written {
        if listing.is_empty() {
            continue;
        }
        let mut now: Vec<String> =
            std::fs::read_dir(cwd.join(t)).unwrap().map(|e| e.unwrap().file_name().to_string_lossy().into_owned()).collect();
        now.sort();
        assert_eq!(&now, listing, "{t} was changed by a later command");
    }
    // the firmware's scenarios as the README writes them are the shipped ones
    let fw = cwd.join("crates/firmware/src/scenarios.rs");
    assert_eq!(std::fs::read_to_string(fw).unwrap(), std::fs::read_to_string(repo().join("crates/firmware/src/scenarios.rs")).unwrap());
}
