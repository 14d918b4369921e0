//! The simulated robot as a ROS 2 mobile base (`omnitrack ros2 SCENARIO`): the scenario's
//! plant, sensors, estimator and controller in real time, following the body twists that
//! arrive on `/cmd_vel`, and publishing what a base publishes.
//!
//! Each control period (the scenario's `controller.period_s`, 1 ms for the paper's robot):
//! take every `/cmd_vel` that arrived (refused when not finite, scaled into the limits when
//! beyond them), move the commanded reference on ([`omnitrack_core::twist::TwistFollow`]:
//! acceleration limits, the 0.5 s timeout to rest, the leash to the estimate), let the
//! controller answer what the sensors and the estimator show, and step the plant. Every
//! `1 / odom_rate_hz` s publish `/odom`, `/joint_states`, `/imu`, `/tf`, `/diagnostics` and
//! `/clock` ([`crate::topics`]), stamped with the simulation's clock.
//!
//! The pieces are the ones Python's `omnitrack.Sim` steps: the scenario's
//! [`omnitrack_sim::run::stepper::Stepper`] (plant, sensors, estimator) and its
//! [`omnitrack_sim::run::stepper::ScenarioController`].
//!
//! DDS is RustDDS (`ros2-client`): no ROS installation. Topics as ROS 2 names them on the wire
//! (`rt/cmd_vel`), QoS Reliable, Volatile, KeepLast 10. `ROS_DOMAIN_ID` picks the domain;
//! `ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST` (or `ROS_LOCALHOST_ONLY=1`) keeps discovery on
//! the loopback interface.

use std::net::{IpAddr, Ipv4Addr};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::{Context as _, Result, bail};
use omnitrack_core::nalgebra::Vector3;
use omnitrack_core::twist::CommandOutcome;
use omnitrack_sim::record::sink::Frame;
use omnitrack_sim::run::stepper::{ScenarioController, Stepper};
use omnitrack_sim::{Scenario, TrajectorySpec};
use ros2_client::dds::rustdds::DomainParticipantBuilder;
use ros2_client::{Context, MessageTypeName, Name, NodeName, NodeOptions, QosProfile};
use serde::Serialize;

use crate::msg::{self, MsgType, Time, Twist, TwistStamped};
use crate::topics::{Robot, Topics};

/// How the node runs.
#[derive(Debug, Clone, PartialEq)]
pub struct Options {
    /// Stop after this long (wall time), s; `None`: until stopped.
    pub duration_s: Option<f64>,
    /// `/odom` and the other topics per second, (0, 1000].
    pub odom_rate_hz: f64,
    /// `TwistStamped` on `/cmd_vel` (ros2_controllers' default since Jazzy), or `Twist`.
    pub stamped: bool,
    /// The DDS domain (`ROS_DOMAIN_ID`).
    pub domain_id: u16,
    /// Discovery on loopback only.
    pub localhost_only: bool,
    /// Simulated seconds per wall second, (0, 100] (1: real time).
    pub realtime_factor: f64,
}

impl Options {
    /// The defaults, with the domain and the discovery range from ROS 2's environment.
    pub fn from_env() -> Result<Self> {
        let domain_id = match std::env::var("ROS_DOMAIN_ID") {
            Ok(v) if !v.trim().is_empty() => {
                let d: u16 = v.trim().parse().map_err(|_| anyhow::anyhow!("ROS_DOMAIN_ID={v}: must be a number 0 to 232"))?;
                if d > 232 {
                    bail!("ROS_DOMAIN_ID={d}: must be 0 to 232");
                }
                d
            }
            _ => 0,
        };
        let range = std::env::var("ROS_AUTOMATIC_DISCOVERY_RANGE").unwrap_or_default();
        let localhost_only = range.eq_ignore_ascii_case("LOCALHOST") || std::env::var("ROS_LOCALHOST_ONLY").is_ok_and(|v| v.trim() == "1");
        Ok(Self { duration_s: None, odom_rate_hz: 50.0, stamped: false, domain_id, localhost_only, realtime_factor: 1.0 })
    }
}

/// What a node run did.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Report {
    /// Simulated time at the end, s.
    pub t_s: f64,
    /// Control periods run.
    pub periods: u64,
    /// Periods that started more than one period after their time.
    pub late_periods: u64,
    /// The latest a period started, s after its time.
    pub worst_lateness_s: f64,
    /// `/cmd_vel` messages taken, refused (not finite) and scaled into the limits.
    pub commands: u64,
    /// Refused.
    pub commands_refused: u64,
    /// Scaled.
    pub commands_clipped: u64,
    /// `/cmd_vel` messages the reader could not decode.
    pub commands_unreadable: u64,
    /// Simulated time of the first command, s.
    pub first_command_s: Option<f64>,
    /// `/odom` messages published.
    pub odom_published: u64,
    /// Messages a full send window refused.
    pub publish_dropped: u64,
    /// Mean time a period's work took (commands, estimate, control, plant), s: what the loop
    /// costs this machine against its period.
    pub compute_mean_s: f64,
    /// The median and the 99th percentile of how late periods started, s (a virtual machine's
    /// scheduler alone delays a 1 ms sleep by milliseconds now and then).
    pub lateness_p50_s: f64,
    /// The 99th percentile.
    pub lateness_p99_s: f64,
    /// The true pose at the end (x m, y m, θ rad).
    pub final_pose: [f64; 3],
    /// The estimate at the end.
    pub final_estimate: [f64; 3],
    /// Every command taken: (simulated s, V_x, V_y, ω, what became of it).
    pub command_log: Vec<(f64, f64, f64, f64, String)>,
}

const LATENESS_BUCKETS: usize = 1000;

/// The QoS of every topic: Reliable, Volatile, KeepLast 10 (a publish never waits: the loop
/// is real time, and a full window drops the oldest sample, as KeepLast says).
pub fn qos() -> QosProfile {
    use ros2_client::qos::{Durability, History, Reliability, WhenFull};
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable { when_full: WhenFull::Fail })
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

fn type_name(t: &MsgType) -> MessageTypeName {
    MessageTypeName::new(t.package, t.name)
}

struct Pubs {
    odom: ros2_client::Publisher<msg::Odometry>,
    joints: ros2_client::Publisher<msg::JointState>,
    imu: ros2_client::Publisher<msg::Imu>,
    tf: ros2_client::Publisher<msg::TfMessage>,
    diagnostics: ros2_client::Publisher<msg::DiagnosticArray>,
    clock: ros2_client::Publisher<msg::Clock>,
}

enum Sub {
    Plain(ros2_client::Subscription<Twist>),
    Stamped(ros2_client::Subscription<TwistStamped>),
}

impl Sub {
    /// The next command, if any: `Some(Ok(twist))`, or `Some(Err(()))` for one it could not read.
    fn take(&self) -> Option<std::result::Result<Twist, ()>> {
        match self {
            Sub::Plain(s) => match s.take() {
                Ok(Some((m, _))) => Some(Ok(m)),
                Ok(None) => None,
                Err(_) => Some(Err(())),
            },
            Sub::Stamped(s) => match s.take() {
                Ok(Some((m, _))) => Some(Ok(m.twist)),
                Ok(None) => None,
                Err(_) => Some(Err(())),
            },
        }
    }
}

/// The node's ROS 2 side: `/cmd_vel` in, every published topic out (from a thread of its own:
/// a send over loopback costs the loop's period many times, serialization and a datagram per
/// reader, and the loop must keep its clock).
pub struct Endpoints {
    sub: Sub,
    tx: Option<std::sync::mpsc::SyncSender<Batch>>,
    publisher: Option<std::thread::JoinHandle<u64>>,
    // kept alive while the endpoints are
    _node: ros2_client::Node,
}

impl Endpoints {
    /// A node `omnitrack` on `opts`' domain with every topic of the [module](self).
    pub fn open(opts: &Options) -> Result<Self> {
        let mut builder = DomainParticipantBuilder::new(opts.domain_id);
        if opts.localhost_only {
            builder = builder.with_only_networks([IpAddr::V4(Ipv4Addr::LOCALHOST)]);
        }
        let participant = builder.build().context("starting DDS")?;
        let context = Context::from_domain_participant(participant).context("starting the ROS 2 context")?;
        let mut node = context
            .new_node(NodeName::new("/", "omnitrack").expect("a valid name"), NodeOptions::new().enable_rosout(false))
            .map_err(|e| anyhow::anyhow!("creating the node: {e:?}"))?;
        let q = qos();
        let topic = |node: &mut ros2_client::Node, name: &str, t: &MsgType| {
            node.create_topic(&Name::new("/", name).expect("a valid topic name"), type_name(t), &q)
                .map_err(|e| anyhow::anyhow!("topic /{name}: {e:?}"))
        };
        let cmd_type = if opts.stamped { msg::TWIST_STAMPED } else { msg::TWIST };
        let cmd_topic = topic(&mut node, "cmd_vel", &cmd_type)?;
        let sub = if opts.stamped {
            Sub::Stamped(node.create_subscription(&cmd_topic, None).map_err(|e| anyhow::anyhow!("subscribing /cmd_vel: {e:?}"))?)
        } else {
            Sub::Plain(node.create_subscription(&cmd_topic, None).map_err(|e| anyhow::anyhow!("subscribing /cmd_vel: {e:?}"))?)
        };
        macro_rules! publisher {
            ($name:literal, $t:expr) => {{
                let t = topic(&mut node, $name, &$t)?;
                node.create_publisher(&t, None).map_err(|e| anyhow::anyhow!(concat!("publishing /", $name, ": {:?}"), e))?
            }};
        }
        let pubs = Pubs {
            odom: publisher!("odom", msg::ODOMETRY),
            joints: publisher!("joint_states", msg::JOINT_STATE),
            imu: publisher!("imu", msg::IMU),
            tf: publisher!("tf", msg::TF_MESSAGE),
            diagnostics: publisher!("diagnostics", msg::DIAGNOSTIC_ARRAY),
            clock: publisher!("clock", msg::CLOCK),
        };
        let (tx, rx) = std::sync::mpsc::sync_channel::<Batch>(64);
        let publisher = std::thread::spawn(move || {
            let mut dropped = 0u64;
            for b in rx {
                dropped += publish(&pubs, b);
            }
            dropped
        });
        Ok(Self { sub, tx: Some(tx), publisher: Some(publisher), _node: node })
    }

    /// Takes every `/cmd_vel` that arrived (at most 1,000: a flood waits in DDS's KeepLast
    /// history) into `c` at time `t_s`, counting them in `report`; `state`: what became of the
    /// last one, for `/diagnostics`.
    pub fn take_commands(
        &mut self,
        t_s: f64,
        c: &mut omnitrack_sim::motion::commanded::Commanded,
        report: &mut Report,
        state: &mut String,
    ) {
        for _ in 0..1000 {
            let Some(got) = self.sub.take() else { break };
            report.commands += 1;
            let Ok(tw) = got else {
                report.commands_unreadable += 1;
                *state = "an unreadable /cmd_vel".into();
                continue;
            };
            let v = Vector3::new(tw.linear.x, tw.linear.y, tw.angular.z);
            let what = match c.follow_mut().command(t_s, v) {
                CommandOutcome::Accepted => "ok".to_string(),
                CommandOutcome::Clipped { factor } => {
                    report.commands_clipped += 1;
                    format!("a /cmd_vel beyond the limits, scaled by {factor:.3e}")
                }
                CommandOutcome::Refused { which } => {
                    report.commands_refused += 1;
                    format!("a /cmd_vel with a non-finite component ({}) refused", ["linear.x", "linear.y", "angular.z", "time"][which])
                }
            };
            report.first_command_s.get_or_insert(t_s);
            if report.command_log.len() < 100_000 {
                report.command_log.push((t_s, v.x, v.y, v.z, what.clone()));
            }
            *state = what;
        }
    }

    /// Hands a period's topics to the publisher thread; false when it is too far behind (the
    /// period's messages are dropped, the loop goes on).
    pub fn publish(&self, topics: &Topics, frame: &Frame<'_>, command: &str) -> bool {
        let batch = Batch {
            odom: topics.odometry(frame),
            joints: topics.joint_states(frame),
            imu: topics.imu(frame),
            tf: topics.tf(frame),
            diagnostics: topics.diagnostics(frame, Some(command)),
            clock: msg::Clock { clock: Time::from_s(frame.t_s) },
        };
        self.tx.as_ref().is_some_and(|tx| tx.try_send(batch).is_ok())
    }

    /// Stops publishing; the messages a full send window refused.
    pub fn close(mut self) -> u64 {
        drop(self.tx.take());
        self.publisher.take().and_then(|p| p.join().ok()).unwrap_or(0)
    }
}

/// What became of the commands, for `/diagnostics`: the last one's fate, or that they stopped.
pub fn command_state(timed_out: bool, any_yet: bool, last: &str) -> &str {
    match (timed_out, any_yet) {
        (true, true) => "commands stopped: at rest after the timeout",
        (true, false) => "no command yet",
        (false, _) => last,
    }
}

/// Runs the node for `s` until `stop` is set or the duration is over; see the [module](self).
pub fn run(s: &Scenario, opts: &Options, stop: &AtomicBool) -> Result<Report> {
    if !(opts.odom_rate_hz.is_finite() && opts.odom_rate_hz > 0.0 && opts.odom_rate_hz <= 1000.0) {
        bail!("--odom-rate-hz {}: must be a finite number in (0, 1000]", opts.odom_rate_hz);
    }
    if !(opts.realtime_factor.is_finite() && opts.realtime_factor > 0.0 && opts.realtime_factor <= 100.0) {
        bail!("--realtime-factor {}: must be a finite number in (0, 100]", opts.realtime_factor);
    }
    if let Some(d) = opts.duration_s
        && !(d.is_finite() && d > 0.0 && d <= 1e7)
    {
        bail!("--duration {d}: must be a finite number of seconds in (0, 1e7]");
    }
    let TrajectorySpec::Commanded(commanded) = &s.trajectory else {
        bail!(
            "scenario `{}`: `omnitrack ros2` follows /cmd_vel; its [trajectory] must be kind = \"twist\" (configs/scenarios/ros2.toml)",
            s.name
        );
    };
    // the node's own run: as long as it is asked to go, the schedule left to `omnitrack run`
    let mut s = s.clone();
    s.trajectory = TrajectorySpec::Commanded(Box::new((**commanded).clone().without_schedule()));
    s.duration_s = opts.duration_s.map_or(1e7, |d| d * opts.realtime_factor + 1.0).min(1e7);
    let mut stepper = Stepper::new(&s).with_context(|| format!("scenario `{}`", s.name))?;
    let mut controller = ScenarioController::new(&s).with_context(|| format!("scenario `{}`", s.name))?;
    let period = stepper.period_s();

    let mut ends = Endpoints::open(opts)?;
    let mut topics = Topics::new(Robot::of(&s));
    let mut report = Report::default();
    let publish_every = ((1.0 / opts.odom_rate_hz) / period).round().max(1.0) as u64;
    let started = Instant::now();
    let wall_per_period = Duration::from_secs_f64(period / opts.realtime_factor);
    let mut last_state = "no command yet".to_string();
    let mut k: u64 = 0;
    let mut compute_s = 0.0;
    let mut lateness = vec![0u64; LATENESS_BUCKETS];
    loop {
        if stop.load(Ordering::SeqCst) {
            break;
        }
        let due = started + wall_per_period.mul_f64(k as f64);
        let now = Instant::now();
        if now < due {
            std::thread::sleep(due - now);
        }
        let late = Instant::now().saturating_duration_since(due).as_secs_f64();
        report.worst_lateness_s = report.worst_lateness_s.max(late);
        report.late_periods += u64::from(late > period);
        // 0.1 ms buckets to 100 ms
        lateness[((late * 1e4) as usize).min(LATENESS_BUCKETS - 1)] += 1;
        if opts.duration_s.is_some_and(|d| started.elapsed().as_secs_f64() >= d) || stepper.done() {
            break;
        }
        let t = stepper.t_s();
        let tick = Instant::now();
        // every command that arrived (at most 1,000 a period: a flood waits, the loop goes on)
        if let TrajectorySpec::Commanded(c) = stepper.trajectory_mut() {
            ends.take_commands(t, c, &mut report, &mut last_state);
        }
        let (estimate, wheels) = stepper.estimate()?;
        let reference = stepper.reference_now()?;
        let (info, gyro) = stepper.shown_info()?;
        let (u, saturated) = controller.command_to(t, &estimate, &reference, Some(&wheels))?;
        let timed_out = match stepper.trajectory_mut() {
            TrajectorySpec::Commanded(c) => c.follow().timed_out(t),
            _ => false,
        };
        let frame = Frame {
            t_s: t,
            pose_world: stepper.pose_world(),
            twist_body: stepper.twist_body(),
            reference: &reference,
            u_v: &u,
            saturated,
            estimate: &estimate,
            covariance: info.covariance,
            slip_signal_m_s: info.slip_signal_m_s,
            slip: info.slip,
            wheel_speeds_rad_s: &wheels,
            wheels_measured: true,
            gyro_rad_s: gyro,
            last: false,
        };
        topics.observe(&frame);
        if k.is_multiple_of(publish_every) {
            let state = command_state(timed_out, report.first_command_s.is_some(), &last_state);
            if ends.publish(&topics, &frame, state) {
                report.odom_published += 1;
            } else {
                report.publish_dropped += 6;
            }
        }
        stepper.step(&u, saturated).with_context(|| format!("at t = {t} s"))?;
        compute_s += tick.elapsed().as_secs_f64();
        report.periods += 1;
        k += 1;
    }
    report.publish_dropped += ends.close();
    report.compute_mean_s = compute_s / report.periods.max(1) as f64;
    let total: u64 = lateness.iter().sum();
    let quantile = |q: f64| {
        let mut seen = 0;
        for (i, n) in lateness.iter().enumerate() {
            seen += n;
            if seen as f64 >= q * total as f64 {
                return (i as f64 + 1.0) * 1e-4;
            }
        }
        f64::INFINITY
    };
    (report.lateness_p50_s, report.lateness_p99_s) = (quantile(0.5), quantile(0.99));
    report.t_s = stepper.t_s();
    report.final_pose = stepper.pose_world().into();
    if let Ok((e, _)) = stepper.estimate() {
        report.final_estimate = e.pose_world.into();
    }
    Ok(report)
}

/// One period's messages, on their way to the publisher thread.
pub struct Batch {
    odom: msg::Odometry,
    joints: msg::JointState,
    imu: msg::Imu,
    tf: msg::TfMessage,
    diagnostics: msg::DiagnosticArray,
    clock: msg::Clock,
}

/// Publishes one period's topics; the ones a full send window refused (a reader that does
/// not keep up) are counted, not waited for.
fn publish(p: &Pubs, b: Batch) -> u64 {
    let mut dropped = 0;
    let mut note = |ok: bool| dropped += u64::from(!ok);
    note(p.odom.publish(b.odom).is_ok());
    note(p.joints.publish(b.joints).is_ok());
    note(p.imu.publish(b.imu).is_ok());
    note(p.tf.publish(b.tf).is_ok());
    note(p.diagnostics.publish(b.diagnostics).is_ok());
    note(p.clock.publish(b.clock).is_ok());
    dropped
}
