//! A controller that is another program: the plant side of the bridge's line protocol
//! ([`crate::bridge`]). Each period the simulated robot's sensors are written to the
//! program's stdin as one measurement line (`t w1..wN gyro pose_t x y theta`, every number in
//! its shortest exact form), and the program's answer (`t u1..uN`; `#` lines skipped) is the
//! voltages held over the period. So the simulated robot (any plant, its sensors, obstacles,
//! the log, summary and report) closes the loop around anything that speaks the protocol:
//! `omnitrack control --stdio`, the firmware in an emulator, a team's own firmware built for
//! the host, a Python policy.
//!
//! The program runs in the scenario's folder. An answer that does not come within
//! `timeout_s`, a line that is not an answer to this period, voltages that are not finite,
//! and the program's exit each stop the run with an error naming the period, the line and
//! the program's last words on stderr; the run never hangs.

use std::io::{BufRead, BufReader, Write};
use std::path::PathBuf;
use std::process::{Child, ChildStdin, Command as Process, Stdio};
use std::sync::mpsc::{self, Receiver, RecvTimeoutError};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use nalgebra::{SVector, Vector3};
use omnitrack_core::{Command, Estimate, Reference};

use omnitrack_core::onboard::columns::Columns;

use crate::run::controller::Controller;
use crate::sensing::sensors::Measurements;

/// A scenario's external controller: `[controller] kind = "external"`.
#[derive(Debug, Clone, PartialEq)]
pub struct ExternalSpec {
    /// The program and its arguments; a program path with a `/` is taken from `dir`.
    pub command: Vec<String>,
    /// The folder it runs in (the scenario's).
    pub dir: PathBuf,
    /// How long an answer may take, s (0, 3600].
    pub timeout_s: f64,
    /// Whether the sensors have a gyro (its column is sent).
    pub gyro: bool,
}

/// The lines of stderr kept for an error message.
const STDERR_LINES: usize = 8;

/// The running program.
pub struct External<const N: usize> {
    child: Child,
    stdin: Option<ChildStdin>,
    lines: Receiver<String>,
    stderr: Arc<Mutex<Vec<String>>>,
    stderr_reader: Option<std::thread::JoinHandle<()>>,
    timeout: Duration,
    limit_v: f64,
    period: usize,
    pending: Option<Measurements<N>>,
    failure: Option<String>,
    line: String,
    /// The input lines' layout (the schema's [`Columns::written`], without voltages).
    layout: Columns,
}

impl<const N: usize> External<N> {
    /// Starts the program of `spec`; answers beyond ±`limit_v` are clipped there (as a motor
    /// driver's supply would).
    /// `gyro`: the sensors have a gyro (its column is sent).
    pub fn start(spec: &ExternalSpec, limit_v: f64, gyro: bool) -> Result<Self, String> {
        if !(spec.timeout_s > 0.0 && spec.timeout_s <= 3600.0) {
            return Err(format!("controller.timeout_s = {}: must be in (0, 3600] s", spec.timeout_s));
        }
        let Some(program) = spec.command.first() else {
            return Err("controller.command: empty; give the program and its arguments".into());
        };
        let program = if program.contains('/') { spec.dir.join(program) } else { PathBuf::from(program) };
        let mut child = Process::new(&program)
            .args(&spec.command[1..])
            .current_dir(&spec.dir)
            .stdin(Stdio::piped())
            .stdout(Stdio::piped())
            .stderr(Stdio::piped())
            .spawn()
            .map_err(|e| format!("controller.command: cannot start {}: {e}", program.display()))?;
        let (tx, lines) = mpsc::channel();
        let out = child.stdout.take().expect("stdout piped");
        std::thread::spawn(move || {
            for l in BufReader::new(out).lines().map_while(Result::ok) {
                if tx.send(l).is_err() {
                    break;
                }
            }
        });
        let stderr = Arc::new(Mutex::new(Vec::new()));
        let err = child.stderr.take().expect("stderr piped");
        let keep = Arc::clone(&stderr);
        let stderr_reader = std::thread::spawn(move || {
            for l in BufReader::new(err).lines().map_while(Result::ok) {
                let mut k = keep.lock().unwrap_or_else(|e| e.into_inner());
                if k.len() == STDERR_LINES {
                    k.remove(0);
                }
                k.push(l);
            }
        });
        let mut ext = Self {
            stdin: child.stdin.take(),
            child,
            lines,
            stderr,
            stderr_reader: Some(stderr_reader),
            timeout: Duration::from_secs_f64(spec.timeout_s),
            limit_v,
            period: 0,
            pending: None,
            failure: None,
            line: String::new(),
            layout: Columns::written(N, gyro, false),
        };
        let header = format!("# {}", crate::bridge::names(&ext.layout).join(" "));
        // a program that has ended already is reported at the first period, with its exit
        // status and its last words
        let _ = ext.send(&header);
        Ok(ext)
    }

    fn send(&mut self, line: &str) -> Result<(), String> {
        let stdin = self.stdin.as_mut().ok_or("the program's stdin is closed")?;
        writeln!(stdin, "{line}").and_then(|_| stdin.flush()).map_err(|e| format!("writing to the program: {e}"))
    }

    /// The program's stderr, read to its end once the program has ended.
    fn said_at_exit(&mut self) -> String {
        if let Some(h) = self.stderr_reader.take() {
            let _ = h.join();
        }
        self.said()
    }

    fn said(&self) -> String {
        let k = self.stderr.lock().unwrap_or_else(|e| e.into_inner());
        if k.is_empty() { String::new() } else { format!("; its stderr ended: {}", k.join(" | ")) }
    }

    /// The measurement line for `m` (the newest pose if several arrived).
    fn measurement_line(&mut self, m: &Measurements<N>) -> &str {
        use std::fmt::Write as _;
        let c = &self.layout;
        let mut v = [0.0; omnitrack_core::onboard::columns::MAX_COLUMNS];
        c.write(&m.reading(), None, &mut v);
        let l = &mut self.line;
        l.clear();
        for (i, x) in v[..c.count].iter().enumerate() {
            let sep = if i == 0 { "" } else { " " };
            // none this period: `-`; + 0.0: no "-0"
            if c.is_pose(i) && x.is_nan() {
                let _ = write!(l, "{sep}-");
            } else {
                let _ = write!(l, "{sep}{}", x + 0.0);
            }
        }
        &self.line
    }

    /// One period: the line out, the answer in.
    fn exchange(&mut self, m: &Measurements<N>) -> Result<SVector<f64, N>, String> {
        self.period += 1;
        let line = self.measurement_line(m).to_string();
        let t = line.split(' ').next().unwrap_or("").to_string();
        if let Err(e) = self.send(&line) {
            // a closed pipe is most often a program that ended: say how
            let (why, said) = match self.child.wait_timeout() {
                Some(status) => (format!("the program ended ({status}) before answering `{line}`"), self.said_at_exit()),
                None => (e, self.said()),
            };
            return Err(format!("period {} (t = {t} s): {why}{said}", self.period));
        }
        loop {
            let answer = match self.lines.recv_timeout(self.timeout) {
                Ok(a) => a,
                Err(RecvTimeoutError::Timeout) => {
                    return Err(format!(
                        "period {} (t = {t} s): no answer within {} s to `{line}`{}",
                        self.period,
                        self.timeout.as_secs_f64(),
                        self.said()
                    ));
                }
                Err(RecvTimeoutError::Disconnected) => {
                    let status = self.child.wait_timeout().map_or_else(|| "its stdout closed".to_string(), |s| s.to_string());
                    let said = self.said_at_exit();
                    return Err(format!(
                        "period {} (t = {t} s): the program ended ({status}) before answering `{line}`{said}",
                        self.period
                    ));
                }
            };
            let a = answer.trim();
            if a.is_empty() || a.starts_with('#') {
                continue;
            }
            let bad = |why: &str| format!("period {} (t = {t} s): the answer `{a}` to `{line}` {why}", self.period);
            let fields: Vec<&str> = a.split(|c: char| c == ',' || c.is_whitespace()).filter(|s| !s.is_empty()).collect();
            if fields.len() != N + 1 {
                return Err(bad(&format!("has {} fields; an answer is the time and {N} voltages", fields.len())));
            }
            if fields[0] != t {
                return Err(bad("answers another period (its time is not this line's)"));
            }
            let mut u = SVector::<f64, N>::zeros();
            for (i, f) in fields[1..].iter().enumerate() {
                u[i] = match f.parse::<f64>() {
                    Ok(v) if v.is_finite() => v,
                    _ => return Err(bad(&format!("has `{f}` for wheel {}: a finite number of volts is needed", i + 1))),
                };
            }
            return Ok(u);
        }
    }
}

/// Waiting a moment for a child that is ending.
trait WaitTimeout {
    fn wait_timeout(&mut self) -> Option<std::process::ExitStatus>;
}

impl WaitTimeout for Child {
    fn wait_timeout(&mut self) -> Option<std::process::ExitStatus> {
        for _ in 0..100 {
            if let Ok(Some(s)) = self.try_wait() {
                return Some(s);
            }
            std::thread::sleep(Duration::from_millis(10));
        }
        None
    }
}

impl<const N: usize> Drop for External<N> {
    fn drop(&mut self) {
        // closing stdin ends a well-behaved program; one that lingers is killed
        drop(self.stdin.take());
        if self.child.wait_timeout().is_some() {
            return;
        }
        let _ = self.child.kill();
        let _ = self.child.wait();
    }
}

impl<const N: usize> Controller<N> for External<N> {
    fn command(&mut self, _t_s: f64, _estimate: &Estimate<f64>, _reference: &Reference<f64>) -> Command<f64, N> {
        let nan = SVector::from_element(f64::NAN);
        let result = match (self.failure.is_some(), self.pending.take()) {
            (true, _) => return Self::voltages(nan, false),
            (false, Some(m)) => self.exchange(&m),
            (false, None) => {
                Err(format!("period {}: no measurements (the external controller needs the sensed feedback)", self.period + 1))
            }
        };
        match result {
            Ok(u) => {
                let held = u.map(|v| v.clamp(-self.limit_v, self.limit_v));
                let mut c = Self::voltages(held, held != u);
                c.u_unlimited = u;
                c
            }
            Err(e) => {
                self.failure = Some(e);
                Self::voltages(nan, false)
            }
        }
    }

    fn voltage_limit_v(&self) -> f64 {
        self.limit_v
    }

    fn measure(&mut self, m: &Measurements<N>) {
        self.pending = Some(m.clone());
    }

    fn is_stateful(&self) -> bool {
        true
    }

    fn failure(&self) -> Option<&str> {
        self.failure.as_deref()
    }
}

impl<const N: usize> External<N> {
    fn voltages(u: SVector<f64, N>, saturated: bool) -> Command<f64, N> {
        Command {
            u,
            u_unlimited: u,
            u_feedforward: SVector::zeros(),
            u_feedback: SVector::zeros(),
            saturated,
            error_world: Vector3::zeros(),
            error_rate_world: Vector3::zeros(),
        }
    }
}
