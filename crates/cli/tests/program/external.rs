//! `[controller] kind = "external"`: the simulated robot closes its loop around another
//! program speaking the bridge's protocol.

use std::path::{Path, PathBuf};

use crate::{bin, repo};

/// A fresh folder with `robots/paper.toml` and `scenarios/fig5_slip_aware.toml` (its duration
/// `duration_s`), and `scenarios/NAME.toml`: the same with its `[controller]` table replaced
/// by `controller` (the text of the new table, without its header).
fn setup(name: &str, duration_s: f64, controller: &str) -> (PathBuf, PathBuf, PathBuf) {
    let dir = std::env::temp_dir().join(format!("omnitrack-external-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(repo().join("configs/robots/paper.toml"), dir.join("robots/paper.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/scenarios/fig5_slip_aware.toml"))
        .unwrap()
        .replace("duration_s = 10.0", &format!("duration_s = {duration_s}"));
    let inner = dir.join("scenarios/fig5_slip_aware.toml");
    std::fs::write(&inner, &text).unwrap();
    let (head, rest) = text.split_once("[controller]").unwrap();
    let (_, tail) = rest.split_once("[plant]").unwrap();
    let ext = dir.join(format!("scenarios/{name}.toml"));
    std::fs::write(&ext, format!("{head}[controller]\nkind = \"external\"\n{controller}\n[plant]{tail}")).unwrap();
    (dir, inner, ext)
}

fn run(scenario: &Path, out: &Path) -> std::process::Output {
    bin().arg("run").arg(scenario).arg("--out").arg(out).output().unwrap()
}

/// The log's columns by name.
fn columns(log: &Path) -> Vec<(String, Vec<String>)> {
    let text = std::fs::read_to_string(log).unwrap();
    let mut lines = text.lines();
    let names: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let mut cols: Vec<(String, Vec<String>)> = names.into_iter().map(|n| (n, Vec::new())).collect();
    for l in lines {
        for (c, v) in cols.iter_mut().zip(l.split(',')) {
            c.1.push(v.to_string());
        }
    }
    cols
}

/// The program's own bridge on fig5_slip_aware.toml, as the external controller of the same
/// scenario: the run is the in-process run, sample by sample, to the last bit.
#[test]
fn an_external_control_stdio_reproduces_the_in_process_run_exactly() {
    let exe = env!("CARGO_BIN_EXE_omnitrack");
    let controller =
        format!("command = [\"{exe}\", \"control\", \"--stdio\", \"fig5_slip_aware.toml\"]\nperiod_s = 0.001\nvoltage_limit_v = 24.0\n");
    let (dir, inner, ext) = setup("same", 1.0, &controller);
    let o = run(&inner, &dir.join("in-process"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run(&ext, &dir.join("external"));
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let a = columns(&dir.join("in-process/log.csv"));
    let b = columns(&dir.join("external/log.csv"));
    for name in ["t", "x", "y", "theta", "vx", "vy", "omega", "u1", "u2", "u3", "u4", "x_hat", "y_hat", "theta_hat"] {
        let ca = &a.iter().find(|c| c.0 == name).unwrap_or_else(|| panic!("{name} in the log")).1;
        let cb = &b.iter().find(|c| c.0 == name).unwrap().1;
        assert_eq!(ca.len(), 1001);
        assert!(ca == cb, "{name} differs: first at row {:?}", ca.iter().zip(cb).position(|(p, q)| p != q));
    }
}

/// A program that does not answer in time, answers another period, answers text, or ends:
/// the run stops with an error naming the period and the line, and never hangs.
#[test]
fn an_external_controller_that_fails_stops_the_run_with_the_period_and_the_line() {
    let cases = [
        ("silent", "command = [\"sh\", \"-c\", \"sleep 30\"]\ntimeout_s = 0.5", "no answer within 0.5 s"),
        ("other-period", "command = [\"sh\", \"-c\", \"read h; read l; echo 7 0 0 0 0; sleep 5\"]", "answers another period"),
        ("text", "command = [\"sh\", \"-c\", \"read h; read l; set -- $l; echo $1 a b c d; sleep 5\"]", "has `a` for wheel 1"),
        ("short", "command = [\"sh\", \"-c\", \"read h; read l; set -- $l; echo $1 1 2; sleep 5\"]", "has 3 fields"),
        ("ends", "command = [\"sh\", \"-c\", \"echo bye >&2; exit 3\"]", "the program ended (exit status: 3)"),
    ];
    for (name, command, want) in cases {
        let (dir, _, ext) = setup(name, 0.5, &format!("{command}\nperiod_s = 0.001\nvoltage_limit_v = 24.0\n"));
        let t0 = std::time::Instant::now();
        let o = run(&ext, &dir.join("out"));
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(1), "{name}: {err}");
        assert!(err.contains(want) && err.contains("period 1 (t = 0 s)"), "{name}: {err}");
        assert!(t0.elapsed().as_secs() < 20, "{name}: took {:?}", t0.elapsed());
        if name == "ends" {
            assert!(err.contains("its stderr ended: bye"), "{err}");
        }
    }
}

/// An external controller needs sensors to send, and a command.
#[test]
fn an_external_controller_without_sensors_or_a_command_is_refused() {
    let (dir, _, ext) = setup("truth", 0.5, "command = [\"sh\"]\nperiod_s = 0.001\nvoltage_limit_v = 24.0\n");
    let text = std::fs::read_to_string(&ext).unwrap();
    let (head, _) = text.split_once("[feedback]").unwrap();
    std::fs::write(&ext, head).unwrap();
    let o = run(&ext, &dir.join("out"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("an external controller estimates from the sensors"), "{o:?}");
    let (dir, _, ext) = setup("nocommand", 0.5, "period_s = 0.001\nvoltage_limit_v = 24.0\n");
    let o = run(&ext, &dir.join("out"));
    assert!(String::from_utf8_lossy(&o.stderr).contains("controller.command: give the program"), "{o:?}");
}
