//! `omnitrack control --stdio SCENARIO`: the controller and estimator of a scenario against a
//! plant outside the program. The protocol is in `omnitrack_sim::bridge` and the README.
//!
//! stdout carries exactly one answer (`t u1 … uN`) per measurement line, in order, and lines
//! starting with `#` for everything else; stderr repeats the notices for a person.

use std::io::{BufRead, Write};
use std::path::Path;
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use anyhow::{Context, Result, bail};
use omnitrack_core::nalgebra::SVector;
use omnitrack_core::onboard::Limits;
use omnitrack_sim::bridge::{Answer, Bridge, Columns, format_answer, time_field};
use omnitrack_sim::record::log::CsvRows;
use omnitrack_sim::{FeedbackSpec, Scenario};

use crate::config::BridgeFile;

/// The longest input line read, bytes; a longer one is refused (and not kept in memory).
pub const MAX_LINE_BYTES: usize = 64 * 1024;

/// Position uncertainty of the fused estimate, m, past which the bridge says it is lost.
pub const LOST_SIGMA_M: f64 = 0.5;

/// Input lines read ahead of the controller at most; the reader waits beyond that, so bulk
/// input never fills memory.
const READ_AHEAD_LINES: usize = 256;

/// Runs the bridge until stdin closes; `record`: also write every measurement and its
/// answer to this CSV file.
pub fn run(s: &Scenario, settings: BridgeFile, record: Option<&Path>) -> Result<()> {
    run_with(s, settings, record, None)
}

/// [`run`], and with `ros2` a ROS 2 mobile base in front of it: `/cmd_vel` drives the scenario's
/// `kind = "twist"` trajectory in measurement time, and `/odom`, `/joint_states`, `/imu`, `/tf`,
/// `/diagnostics` and `/clock` are published from the loop's estimate (docs/ROS2.md).
pub fn run_with(s: &Scenario, settings: BridgeFile, record: Option<&Path>, ros2: Option<omnitrack_ros2::node::Options>) -> Result<()> {
    if ros2.is_some() && !matches!(s.trajectory, omnitrack_sim::TrajectorySpec::Commanded(_)) {
        bail!("scenario `{}`: --ros2 follows /cmd_vel; its [trajectory] must be kind = \"twist\" (configs/scenarios/ros2.toml)", s.name);
    }
    // under ROS 2 the commands come from /cmd_vel: the file's schedule is left to `omnitrack run`
    let mut s = s.clone();
    if ros2.is_some()
        && let omnitrack_sim::TrajectorySpec::Commanded(c) = &s.trajectory
    {
        s.trajectory = omnitrack_sim::TrajectorySpec::Commanded(Box::new((**c).clone().without_schedule()));
    }
    let s = &s;
    omnitrack_sim::with_wheel_count!(s.robot.wheel_count(), run_n(s, settings, record, ros2), n => bail!("{n} wheels: omnitrack runs robots with 3 to 8 wheels"))
}

/// The ROS 2 side of a bridge: the endpoints, the topics, when to publish next.
struct Ros2Side {
    ends: omnitrack_ros2::node::Endpoints,
    topics: omnitrack_ros2::topics::Topics,
    report: omnitrack_ros2::node::Report,
    state: String,
    every_s: f64,
    next_s: f64,
}

impl Ros2Side {
    fn open(s: &Scenario, opts: &omnitrack_ros2::node::Options) -> Result<Self> {
        if !(opts.odom_rate_hz.is_finite() && opts.odom_rate_hz > 0.0 && opts.odom_rate_hz <= 1000.0) {
            bail!("--odom-rate-hz {}: must be a finite number in (0, 1000]", opts.odom_rate_hz);
        }
        Ok(Self {
            ends: omnitrack_ros2::node::Endpoints::open(opts)?,
            topics: omnitrack_ros2::topics::Topics::new(omnitrack_ros2::topics::Robot::of(s)),
            report: Default::default(),
            state: "no command yet".into(),
            every_s: 1.0 / opts.odom_rate_hz,
            next_s: f64::NEG_INFINITY,
        })
    }

    /// The commands that arrived, into the bridge's trajectory at measurement time `t`.
    fn take<const N: usize>(&mut self, bridge: &mut Bridge<N>, t: f64) {
        if let omnitrack_sim::TrajectorySpec::Commanded(c) = bridge.trajectory_mut() {
            self.ends.take_commands(t, c, &mut self.report, &mut self.state);
        }
    }

    /// The period just controlled (at measurement time `t`), published when it is time.
    fn after<const N: usize>(&mut self, bridge: &mut Bridge<N>, t: f64) {
        let Some(out) = bridge.last().copied() else { return };
        let Some(command) = out.command else { return };
        let frame = omnitrack_sim::record::sink::Frame {
            t_s: t,
            // a real robot's truth is not known here: the estimate stands for it
            pose_world: out.estimate.pose_world,
            twist_body: out.estimate.twist_body,
            reference: &out.reference,
            u_v: command.u.as_slice(),
            saturated: out.status.saturated,
            estimate: &out.estimate,
            covariance: out.status.estimator.covariance,
            slip_signal_m_s: out.status.estimator.slip_signal_m_s,
            slip: out.status.estimator.slip,
            wheel_speeds_rad_s: out.wheel_speeds_rad_s.as_slice(),
            wheels_measured: true,
            gyro_rad_s: None,
            last: false,
        };
        self.topics.observe(&frame);
        if t + 1e-12 >= self.next_s {
            // on the rate's grid; after a gap in the lines, from this one (no burst to catch up)
            let next = self.next_s + self.every_s;
            self.next_s = if next > t { next } else { t + self.every_s };
            let timed_out = match bridge.trajectory_mut() {
                omnitrack_sim::TrajectorySpec::Commanded(c) => c.follow().timed_out(t),
                _ => false,
            };
            let state = omnitrack_ros2::node::command_state(timed_out, self.report.first_command_s.is_some(), &self.state).to_string();
            if self.ends.publish(&self.topics, &frame, &state) {
                self.report.odom_published += 1;
            }
        }
    }
}

enum Input {
    Line(String),
    TooLong,
}

/// Reads stdin on its own thread, so silence can be noticed; lines past [`MAX_LINE_BYTES`]
/// are skipped to their end without being kept.
fn spawn_reader() -> mpsc::Receiver<Input> {
    let (tx, rx) = mpsc::sync_channel::<Input>(READ_AHEAD_LINES);
    std::thread::spawn(move || {
        let stdin = std::io::stdin();
        let mut lock = stdin.lock();
        let mut buf = Vec::new();
        loop {
            buf.clear();
            let mut too_long = false;
            let mut eof = false;
            loop {
                let chunk = match lock.fill_buf() {
                    Ok(c) => c,
                    Err(_) => return,
                };
                if chunk.is_empty() {
                    eof = true;
                    break;
                }
                let (take, done) = match chunk.iter().position(|&b| b == b'\n') {
                    Some(i) => (i + 1, true),
                    None => (chunk.len(), false),
                };
                if !too_long {
                    if buf.len() + take > MAX_LINE_BYTES {
                        too_long = true;
                        buf.clear();
                    } else {
                        buf.extend_from_slice(&chunk[..take]);
                    }
                }
                lock.consume(take);
                if done {
                    break;
                }
            }
            let msg = if too_long {
                Some(Input::TooLong)
            } else if buf.is_empty() {
                None
            } else {
                Some(Input::Line(String::from_utf8_lossy(&buf).into_owned()))
            };
            if let Some(m) = msg
                && tx.send(m).is_err()
            {
                return;
            }
            if eof {
                return;
            }
        }
    });
    rx
}

fn run_n<const N: usize>(
    s: &Scenario,
    settings: BridgeFile,
    record: Option<&Path>,
    ros2: Option<omnitrack_ros2::node::Options>,
) -> Result<()> {
    // an open-loop schedule runs too (in measurement time): an identification experiment on a
    // real robot, recorded with --record
    let sensors = match &s.feedback {
        FeedbackSpec::Truth => {
            bail!("feedback: the bridge estimates the state from measurements; set feedback.kind = \"odometry\" or \"fused\"")
        }
        FeedbackSpec::Odometry { sensors, .. } | FeedbackSpec::Fused { sensors, .. } => *sensors,
    };
    let rad_per_count = sensors.encoder.wheel_rad_per_count(s.robot.params.gear_ratio);
    let period_s = s.timing.sample_period_s();
    let max_gap_s = period_s * f64::from(settings.watchdog_periods);
    let limits =
        // period_s 0: the stamps' own differences (f64 stamps are exact enough)
        Limits {
            max_gap_s,
            max_wheel_speed_rad_s: settings.max_wheel_speed_rad_s,
            max_gyro_rad_s: settings.max_gyro_rad_s,
            rad_per_count,
            period_s: 0.0,
        };
    let fresh = |columns: Columns| -> Result<Bridge<N>> {
        Ok(Bridge::new(columns, s.sensed::<N>()?.estimator().clone(), s.controller.build::<N>(&s.robot)?, s.trajectory.clone(), limits))
    };
    let stdout = std::io::stdout();
    let mut session = Session {
        bridge: fresh(Columns::speeds(N))?,
        ros: ros2.as_ref().map(|o| Ros2Side::open(s, o)).transpose()?,
        recorder: None,
        out: stdout.lock(),
        limit_v: s.controller.limit.max_abs_v(),
        lineno: 0,
        estimate_lost: false,
    };
    let rx = spawn_reader();
    let (mut data_seen, mut silent_notice) = (false, false);
    // a gap too long for a Duration (period_s × watchdog_periods past ~1.8e19 s) waits for ever
    let wall_watchdog = Duration::try_from_secs_f64(max_gap_s).unwrap_or(Duration::MAX);
    // silence is judged from the last measurement line: blank, comment or keep-alive lines
    // between do not hide it
    let mut last_data = std::time::Instant::now();
    let mut comments_said = false;
    loop {
        let wait = wall_watchdog.saturating_sub(last_data.elapsed()).max(Duration::from_millis(1));
        if data_seen && !silent_notice && last_data.elapsed() >= wall_watchdog {
            session
                .say(&format!("watchdog: no measurement for {max_gap_s:.3} s; the robot should hold 0 V (its driver's own watchdog)"))?;
            silent_notice = true;
        }
        let line = match rx.recv_timeout(if silent_notice || !data_seen { wall_watchdog } else { wait }) {
            Ok(Input::Line(l)) => l,
            Ok(Input::TooLong) => {
                session.lineno += 1;
                session.say(&format!("line {}: longer than {MAX_LINE_BYTES} bytes; skipped, answering 0 V", session.lineno))?;
                session.answer("nan", &SVector::zeros())?;
                continue;
            }
            // a notice, once per silence (said above); answers only ever follow measurements
            Err(RecvTimeoutError::Timeout) => continue,
            Err(RecvTimeoutError::Disconnected) => break,
        };
        session.lineno += 1;
        let line = line.trim();
        if line.is_empty() {
            continue;
        }
        if line.starts_with('#') {
            if data_seen {
                if !comments_said {
                    eprintln!("line {}: a comment or header after data is ignored (said once)", session.lineno);
                    comments_said = true;
                }
                continue;
            }
            match omnitrack_sim::bridge::header(line, N) {
                Ok(c) => session.bridge = fresh(c)?,
                Err(e) => bail!("line {}: {e}", session.lineno),
            }
            continue;
        }
        if !data_seen {
            session.recorder = open_record::<N>(record, session.bridge.columns())?;
        }
        data_seen = true;
        silent_notice = false;
        last_data = std::time::Instant::now();
        session.measurement(line)?;
    }
    session.finish()
}

/// The `--record` file, its header the measurement columns and the voltages answered.
fn open_record<const N: usize>(record: Option<&Path>, columns: &Columns) -> Result<Option<CsvRows<std::io::BufWriter<std::fs::File>>>> {
    let Some(path) = record else { return Ok(None) };
    let f = std::fs::File::create(path).with_context(|| format!("creating {}", path.display()))?;
    let mut names = omnitrack_sim::bridge::names(columns);
    names.extend((1..=N).map(|i| format!("u{i}")));
    Ok(Some(CsvRows::new(std::io::BufWriter::new(f), &names).with_context(|| format!("writing {}", path.display()))?))
}

/// The bridge between its driver's lines: the onboard loop, the ROS 2 side, the recording and
/// what has been said.
struct Session<'a, const N: usize> {
    bridge: Bridge<N>,
    ros: Option<Ros2Side>,
    recorder: Option<CsvRows<std::io::BufWriter<std::fs::File>>>,
    out: std::io::StdoutLock<'a>,
    limit_v: f64,
    /// The input's line number.
    lineno: usize,
    /// Whether the estimate was last said lost.
    estimate_lost: bool,
}

impl<const N: usize> Session<'_, N> {
    /// `text` on stderr and, as a comment, on stdout.
    fn say(&mut self, text: &str) -> Result<()> {
        eprintln!("{text}");
        writeln!(self.out, "# {text}").context("writing to stdout")?;
        self.out.flush().context("writing to stdout")
    }

    /// The answer line for stamp `t`.
    fn answer(&mut self, t: &str, u: &SVector<f64, N>) -> Result<()> {
        writeln!(self.out, "{}", format_answer(t, u)).context("writing to stdout")?;
        self.out.flush().context("writing to stdout")
    }

    /// One measurement line: the period run on it, its voltages answered (0 V for a line
    /// refused or voltages past the limit), the estimator's health and the recording.
    fn measurement(&mut self, line: &str) -> Result<()> {
        let lineno = self.lineno;
        let limit_v = self.limit_v;
        let t = time_field(self.bridge.columns(), line);
        let t_s = t.parse::<f64>().ok().filter(|v| v.is_finite());
        if let (Some(r), Some(t_s)) = (self.ros.as_mut(), t_s) {
            r.take(&mut self.bridge, t_s);
        }
        let answer = self.bridge.line(line);
        if let (Some(r), Some(t_s), Ok(_)) = (self.ros.as_mut(), t_s, &answer) {
            r.after(&mut self.bridge, t_s);
        }
        if let Ok(Answer { restarted_from_s: Some(previous), .. }) = answer {
            self.say(&format!(
                "line {lineno}: resync: t went back from {previous} s to {t} s (a restarted driver?); the estimator and controller restart here"
            ))?;
        }
        let u = match answer {
            Ok(Answer { u_v: u, .. }) if u.iter().all(|v| v.is_finite() && v.abs() <= limit_v) => u,
            Ok(Answer { u_v: u, .. }) => {
                // never reached with the controllers here (they clip or scale); checked anyway,
                // as the last thing before the voltages leave
                self.say(&format!("line {lineno}: voltages {u:?} beyond the {limit_v} V limit; answering 0 V"))?;
                SVector::zeros()
            }
            Err(e) => {
                self.say(&format!("line {lineno}: {e}; answering 0 V"))?;
                SVector::zeros()
            }
        };
        self.answer(t, &u)?;
        self.health()?;
        if let Some(r) = self.recorder.as_mut()
            && let Ok((_, mut values)) = self.bridge.parse_values(line)
        {
            values.extend(u.iter());
            r.write_row(&values).context("writing the recording")?;
        }
        Ok(())
    }

    /// The estimator's health, said when it changes: past LOST_SIGMA_M of position
    /// uncertainty (no pose measurement for long) the estimate is no longer worth steering by.
    fn health(&mut self) -> Result<()> {
        let lineno = self.lineno;
        if let Some(sigma) = self.bridge.position_sigma_m() {
            let lost = sigma > LOST_SIGMA_M;
            if lost != self.estimate_lost {
                self.estimate_lost = lost;
                let text = if lost {
                    format!(
                        "line {lineno}: estimator: position uncertainty {sigma:.3} m (over {LOST_SIGMA_M} m): no pose measurement has reached it for long; the estimate drifts"
                    )
                } else {
                    format!("line {lineno}: estimator: position uncertainty back to {sigma:.3} m")
                };
                self.say(&text)?;
            }
        }
        Ok(())
    }

    /// The end of the input: the recording finished, the ROS 2 side's report and close.
    fn finish(self) -> Result<()> {
        if let Some(r) = self.recorder {
            r.finish().context("writing the recording")?;
        }
        if let Some(r) = self.ros {
            let rep = &r.report;
            eprintln!(
                "ROS 2: {} commands ({} refused, {} scaled into the limits); {} odometry messages",
                rep.commands, rep.commands_refused, rep.commands_clipped, rep.odom_published
            );
            r.ends.close();
        }
        Ok(())
    }
}
