//! `omnitrack control --stdio`: the controller and estimator as a separate process, driven
//! the way a robot's driver would drive it.

use std::io::{BufRead, BufReader, Write};
use std::path::Path;

use crate::repo;
use std::process::{Child, Command, Stdio};
use std::sync::mpsc;
use std::time::Duration;

use omnitrack_core::nalgebra::{SVector, Vector3};
use omnitrack_core::{ModelVariant, Trajectory};
use omnitrack_sim::{ModelPlant, Plant, RobotSpec, SensorSuite};

fn spawn(scenario: &str) -> Child {
    spawn_with(&repo().join("configs/scenarios").join(scenario), &[])
}

/// The bridge on the scenario file `path`, with `extra` arguments, its three pipes open.
fn spawn_with(path: &Path, extra: &[&std::ffi::OsStr]) -> Child {
    Command::new(env!("CARGO_BIN_EXE_omnitrack"))
        .args(["control", "--stdio"])
        .arg(path)
        .args(extra)
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap()
}

/// The child's stdout, line by line, on a channel (so a test can wait with a timeout).
fn lines_of(child: &mut Child) -> mpsc::Receiver<String> {
    let out = child.stdout.take().unwrap();
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || {
        for l in BufReader::new(out).lines().map_while(Result::ok) {
            if tx.send(l).is_err() {
                break;
            }
        }
    });
    rx
}

/// The next answer, skipping the bridge's `#` notices (as a client does).
fn next_answer(rx: &mpsc::Receiver<String>) -> String {
    loop {
        let l = rx.recv_timeout(Duration::from_secs(5)).expect("an answer per measurement line");
        if !l.starts_with('#') {
            return l;
        }
    }
}

/// An answer's echoed time and its voltages.
fn answer(line: &str) -> (String, Vec<f64>) {
    let mut f = line.split_whitespace();
    let t = f.next().unwrap().to_string();
    (t, f.map(|v| v.parse().unwrap()).collect())
}

const ZEROS: &str = "0 0 0 0";

/// This test is the robot: the model plant (with its friction scaled by `friction`), its
/// encoders, gyro and pose sensor; the bridge process running `scenario` gets their readings
/// and sends back voltages, period by period, for 4 s of the Fig. 5 circle. Returns the
/// distance from the circle at the end and the peak voltage.
fn drive_the_circle(scenario: &str, friction: f64) -> (f64, f64) {
    let mut child = spawn(scenario);
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    let mut robot = RobotSpec::paper();
    robot.params.hub_friction *= friction;
    robot.params.roller_friction *= friction;
    let plant = ModelPlant::new(robot.model::<4>(ModelVariant::Consistent).unwrap());
    // the shipped scenario's sensors, with no outliers (the test checks the path, not the gate)
    let mut cfg = omnitrack_sim::sensing::spec::example_sensors(11);
    cfg.pose = cfg.pose.map(|p| omnitrack_sim::PoseSensorConfig { outlier_probability: 0.0, ..p });
    let mut sensors = SensorSuite::<4>::new(cfg, 14.0).unwrap();
    writeln!(stdin, "# t c1 c2 c3 c4 gyro pose_t x y theta").unwrap();
    let mut x = ModelPlant::<4>::state(Vector3::new(0.0, -0.5, 0.0), Vector3::zeros());
    let circle = omnitrack_core::Circle::<f64>::paper(omnitrack_core::HeadingMode::Fixed(0.0));
    let mut pending: Vec<(f64, Vector3<f64>)> = Vec::new();
    let mut peak: f64 = 0.0;
    for k in 0..4000 {
        let t = k as f64 * 1e-3;
        let m = sensors.sample(t, &plant.pose_world(&x), &plant.twist_body(&x), &plant.wheel_speeds(&x));
        pending.extend(m.poses.iter().copied());
        let pose = match pending.pop() {
            Some((taken, z)) => format!("{taken} {} {} {}", z.x, z.y, z.z),
            None => "- - - -".into(),
        };
        pending.clear();
        writeln!(stdin, "{t} {} {} {} {} {} {pose}", m.counts[0], m.counts[1], m.counts[2], m.counts[3], m.gyro_rad_s.unwrap()).unwrap();
        let reply = next_answer(&rx);
        let (echo, u) = answer(&reply);
        assert_eq!(echo, t.to_string(), "the answer names its measurement: {reply}");
        assert_eq!(u.len(), 4, "{reply}");
        peak = peak.max(u.iter().fold(0.0, |a, b| a.max(b.abs())));
        let u = SVector::<f64, 4>::from_column_slice(&u);
        x = plant.step(t, &x, &u, 1e-3);
    }
    drop(stdin);
    let status = child.wait().unwrap();
    assert!(status.success());
    let err = (plant.pose_world(&x) - circle.sample(4.0).pose_world).fixed_rows::<2>(0).norm();
    eprintln!("{scenario}, friction x{friction}: after 4 s through the bridge {:.2} mm from the circle, peak {peak:.2} V", err * 1e3);
    (err, peak)
}

#[test]
fn the_bridge_drives_the_model_plant_around_the_fig5_circle() {
    let (err, peak) = drive_the_circle("fig5_fused.toml", 1.0);
    assert!(err < 5e-3, "{err}");
    assert!(peak > 1.0 && peak < 24.0);
}

#[test]
fn the_slip_aware_controller_through_the_bridge_holds_a_robot_with_no_friction() {
    // the same loop with the slip-aware controller, on a robot with none of the friction its
    // model has (the CTLC runs away there: MODEL.md §8)
    for friction in [1.0, 0.0] {
        let (err, peak) = drive_the_circle("fig5_slip_aware.toml", friction);
        assert!(err < 5e-3, "friction x{friction}: {err}");
        assert!(peak < 24.0 + 1e-9, "friction x{friction}: {peak}");
    }
}

#[test]
fn malformed_lines_nan_and_wrong_column_counts_are_answered_with_zero_volts() {
    let mut child = spawn("fig5_fused.toml");
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    let good = ["0 0 0 0 0", "0.001 1 -1 1 -1"];
    let bad = [
        "0.002 1 2 3",
        "0.002 one 2 3 4",
        "0.002 1 2 nan 4",
        "0.002 1 2 inf 4",
        "0.001 1 1 1 1",
        "\u{fffd}\u{1}garbage",
        "0.002 1 2 3 4 5",
        "0.002 1e200 0 0 0",
    ];
    for l in good.iter().chain(bad.iter()) {
        writeln!(stdin, "{l}").unwrap();
    }
    writeln!(stdin, "0.003 1 -1 1 -1").unwrap();
    drop(stdin);
    let replies: Vec<String> = (0..good.len() + bad.len() + 1).map(|_| next_answer(&rx)).collect();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    let echoes = ["0.002", "0.002", "0.002", "0.002", "0.001", "nan", "0.002", "0.002"];
    for (i, r) in replies.iter().enumerate().skip(good.len()).take(bad.len()) {
        assert_eq!(*r, format!("{} {ZEROS}", echoes[i - good.len()]), "line {}: {r}", i + 1);
        assert!(stderr.contains(&format!("line {}:", i + 1)), "line {} reported: {stderr}", i + 1);
    }
    assert!(stderr.contains("4 columns, expected 5") && stderr.contains("6 columns, expected 5"), "{stderr}");
    assert!(stderr.contains("`one` is not a number"), "{stderr}");
    assert!(stderr.contains("NaN is not a finite number") && stderr.contains("inf is not a finite number"), "{stderr}");
    assert!(stderr.contains("does not come after"), "{stderr}");
    // a wheel at 1e200 rad/s is refused, not fed to the estimator (it used to poison every
    // later answer with NaN)
    assert!(stderr.contains("wheel 1 speed") && stderr.contains("beyond the plausible"), "{stderr}");
    assert!(!stderr.contains("panicked"));
    assert_ne!(*replies.last().unwrap(), format!("0.003 {ZEROS}"), "good lines are answered again");
    assert!(replies.iter().all(|r| !r.contains("NaN")), "{replies:?}");
}

#[test]
fn the_watchdog_speaks_in_comments_and_judges_gaps_by_measurement_time() {
    let mut child = spawn("fig5_fused.toml"); // watchdog_periods = 20 at 1 ms: 20 ms
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    let first = next_answer(&rx);
    assert_ne!(first, format!("0 {ZEROS}"), "the circle asks for motion at t = 0");
    // say nothing for 300 ms: one `#` notice, and never an answer nobody asked for
    std::thread::sleep(Duration::from_millis(300));
    let said: Vec<String> = rx.try_iter().collect();
    assert_eq!(said.len(), 1, "{said:?}");
    assert!(said[0].starts_with("# watchdog: no measurement for 0.020 s"), "{said:?}");
    // measurements resume 0.3 s later in their own time: that gap is answered with 0 V...
    writeln!(stdin, "0.3 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    assert_eq!(next_answer(&rx), format!("0.3 {ZEROS}"));
    // ... and control resumes with the next
    writeln!(stdin, "0.301 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    let (t, u) = answer(&next_answer(&rx));
    assert!(t == "0.301" && u.iter().any(|v| v.abs() > 0.01), "{u:?}");
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("watchdog: 0.300 s since the previous measurement"), "{stderr}");
}

#[test]
fn a_plant_slower_than_real_time_stays_in_step() {
    // a simulator that takes 30 ms of wall time per 1 ms control period: every answer is
    // the answer to its own measurement, whatever the watchdog says between them
    let mut child = spawn("fig5_fused.toml");
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    for k in 0..8 {
        let t = format!("{}", k as f64 * 1e-3);
        writeln!(stdin, "{t} 0 0 0 0").unwrap();
        stdin.flush().unwrap();
        let (echo, u) = answer(&next_answer(&rx));
        assert_eq!(echo, t);
        assert!(u.iter().any(|v| v.abs() > 0.01), "line {k}: still controlling: {u:?}");
        std::thread::sleep(Duration::from_millis(30));
    }
    drop(stdin);
    assert!(child.wait().unwrap().success());
}

#[test]
fn a_clock_that_goes_back_restarts_the_bridge_instead_of_locking_it() {
    let mut child = spawn("fig5_fused.toml");
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    for l in ["1000 0 0 0 0", "0.002 0 0 0 0", "0.003 0 0 0 0"] {
        writeln!(stdin, "{l}").unwrap();
    }
    drop(stdin);
    let answers: Vec<(String, Vec<f64>)> = (0..3).map(|_| answer(&next_answer(&rx))).collect();
    for (t, u) in &answers[1..] {
        assert!(u.iter().any(|v| v.abs() > 0.01), "t = {t}: controlling again, not locked at 0 V: {u:?}");
    }
    let out = child.wait_with_output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("resync: t went back from 1000 s to 0.002 s"));
}

#[test]
fn a_huge_line_is_skipped_without_being_held_and_a_session_can_be_recorded() {
    let rec = std::env::temp_dir().join(format!("omnitrack-bridge-record-{}.csv", std::process::id()));
    let mut child = spawn_with(&repo().join("configs/scenarios/fig5_fused.toml"), &["--record".as_ref(), rec.as_os_str()]);
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 0 0 0 0").unwrap();
    writeln!(stdin, "{}", "9".repeat(1 << 20)).unwrap();
    writeln!(stdin, "0.001 1 1 1 1").unwrap();
    drop(stdin);
    let a: Vec<String> = (0..3).map(|_| next_answer(&rx)).collect();
    assert_eq!(a[1], format!("nan {ZEROS}"));
    assert!(a[2].starts_with("0.001 "));
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 2: longer than 65536 bytes"));
    let csv = std::fs::read_to_string(&rec).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines[0], "t,w1,w2,w3,w4,u1,u2,u3,u4");
    assert_eq!(lines.len(), 3, "{csv}");
    let row: Vec<f64> = lines[2].split(',').map(|v| v.parse().unwrap()).collect();
    assert_eq!(&row[..5], &[0.001, 1.0, 1.0, 1.0, 1.0]);
    let (_, u) = answer(&a[2]);
    for i in 0..4 {
        assert!((row[5 + i] - u[i]).abs() < 5e-4, "recorded {} answered {}", row[5 + i], u[i]);
    }
}

#[test]
fn a_bad_header_or_truth_feedback_is_refused_with_a_message() {
    let mut child = spawn("fig5_fused.toml");
    writeln!(child.stdin.take().unwrap(), "# t w1 w2 banana").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("line 1: header: unknown column `banana`"));
    let mut child = spawn("fig5_fused.toml");
    writeln!(child.stdin.take().unwrap(), "# t w1 w1 w2 w3 w4").unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("column `w1` given twice"), "{}", String::from_utf8_lossy(&out.stderr));
    let out = spawn("fig5.toml").wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("set feedback.kind = \"odometry\" or \"fused\""));
}

#[test]
fn the_plausible_ranges_are_the_scenarios_to_set() {
    // a robot whose wheels never turn faster than 50 rad/s: 60 rad/s is a corrupted line
    let dir = std::env::temp_dir().join(format!("omnitrack-bridge-ranges-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let robots = repo().join("configs/robots").canonicalize().unwrap();
    let text = std::fs::read_to_string(repo().join("configs/scenarios/fig5_fused.toml")).unwrap();
    let text = text.replace("\"../robots/", &format!("\"{}/", robots.display()));
    let edited = text.replacen("watchdog_periods = 20", "watchdog_periods = 20\nmax_wheel_speed_rad_s = 50.0", 1);
    assert_ne!(edited, text, "fig5_fused.toml has a [bridge] table");
    let path = dir.join("s.toml");
    std::fs::write(&path, edited).unwrap();
    let mut child = spawn_with(&path, &[]);
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 40 0 0 0").unwrap();
    writeln!(stdin, "0.001 60 0 0 0").unwrap();
    drop(stdin);
    let (a, b) = (next_answer(&rx), next_answer(&rx));
    assert!(a.starts_with("0 ") && a != format!("0 {ZEROS}"), "{a}");
    assert_eq!(b, format!("0.001 {ZEROS}"));
    let out = child.wait_with_output().unwrap();
    assert!(String::from_utf8_lossy(&out.stderr).contains("beyond the plausible ±50 rad/s"));
    // and a range that is not one is refused before anything runs
    std::fs::write(&path, text.replacen("watchdog_periods = 20", "watchdog_periods = 20\nmax_gyro_rad_s = -1.0", 1)).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_omnitrack")).args(["control", "--stdio"]).arg(&path).output().unwrap();
    assert_eq!(out.status.code(), Some(1));
    assert!(String::from_utf8_lossy(&out.stderr).contains("bridge.max_gyro_rad_s = -1"), "{}", String::from_utf8_lossy(&out.stderr));
}

#[test]
fn the_estimator_says_when_it_is_lost_and_when_it_is_back() {
    // 100 s without a measurement: the fused estimate coasts, its uncertainty past 0.5 m
    let mut child = spawn("fig5_fused.toml");
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    for l in ["# t w1 w2 w3 w4 x y theta", "0 0 0 0 0 0 -0.5 0", "100 0 0 0 0 - - -"] {
        writeln!(stdin, "{l}").unwrap();
    }
    // then the camera sees the robot again, every 33 ms for a second
    for k in 1..=1000 {
        let t = 100.0 + k as f64 * 1e-3;
        let pose = if k % 33 == 0 { "0 -0.5 0" } else { "- - -" };
        writeln!(stdin, "{t} 0 0 0 0 {pose}").unwrap();
    }
    drop(stdin);
    let said: Vec<String> = rx.iter().filter(|l| l.starts_with('#')).collect();
    assert!(child.wait().unwrap().success());
    let lost = said.iter().position(|l| l.contains("estimator: position uncertainty") && l.contains("over 0.5 m")).expect("lost is said");
    assert!(said[lost..].iter().any(|l| l.contains("position uncertainty back to")), "{said:?}");
}

#[test]
fn ctrl_c_ends_the_bridge_at_once() {
    // the bridge keeps the default Ctrl-C: a robot's operator stops it with one press
    let mut child = spawn("fig5_fused.toml");
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    next_answer(&rx);
    assert!(Command::new("kill").args(["-INT", &child.id().to_string()]).status().unwrap().success());
    let t0 = std::time::Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            assert!(!status.success(), "ended by the signal");
            break;
        }
        assert!(t0.elapsed() < Duration::from_secs(5), "still running 5 s after Ctrl-C");
        std::thread::sleep(Duration::from_millis(20));
    }
    drop(stdin);
}

/// A watchdog gap too long for a `Duration` (period 1e18 s × 20 periods) used to panic in
/// `Duration::from_secs_f64`; it is a wait without end, and the bridge answers as usual.
#[test]
fn bridge_panic_on_a_watchdog_gap_past_duration_max_is_gone() {
    let dir = std::env::temp_dir().join(format!("omnitrack-bridge-huge-gap-{}", std::process::id()));
    std::fs::create_dir_all(dir.join("scenarios")).unwrap();
    std::fs::create_dir_all(dir.join("robots")).unwrap();
    std::fs::copy(repo().join("configs/robots/paper.toml"), dir.join("robots/paper.toml")).unwrap();
    let text = std::fs::read_to_string(repo().join("configs/scenarios/fig5_fused.toml")).unwrap();
    let text = text.replace("duration_s = 10.0", "duration_s = 1e20").replace("period_s = 0.001", "period_s = 1e18");
    let path = dir.join("scenarios/fig5_fused.toml");
    std::fs::write(&path, text).unwrap();
    let mut child = spawn_with(&path, &[]);
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    let (t, u) = answer(&next_answer(&rx));
    assert!(t == "0" && u.len() == 4 && u.iter().all(|v| v.is_finite()), "{t} {u:?}");
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

/// Finding 12: blank, whitespace or `#` lines every 5 ms kept the silence notice from ever
/// being said; silence is judged from the last measurement line.
#[test]
fn keep_alive_lines_do_not_hide_the_silence_notice() {
    let mut child = spawn("fig5_fused.toml"); // watchdog_periods = 20 at 1 ms: 20 ms
    let rx = lines_of(&mut child);
    let mut stdin = child.stdin.take().unwrap();
    writeln!(stdin, "0 0 0 0 0").unwrap();
    stdin.flush().unwrap();
    next_answer(&rx);
    for k in 0..60 {
        let keep_alive = ["", "   ", "# still here"][k % 3];
        writeln!(stdin, "{keep_alive}").unwrap();
        stdin.flush().unwrap();
        std::thread::sleep(Duration::from_millis(5));
    }
    let said: Vec<String> = rx.try_iter().collect();
    assert_eq!(said.iter().filter(|l| l.starts_with("# watchdog: no measurement")).count(), 1, "{said:?}");
    drop(stdin);
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert_eq!(stderr.matches("a comment or header after data is ignored").count(), 1, "{stderr}");
}
