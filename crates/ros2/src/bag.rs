//! A run as a ROS 2 bag: a rosbag2 MCAP file (profile `ros2`, `ros2msg` schemas with their
//! dependencies, CDR payloads, chunked with message indexes) that ROS users open with
//! `ros2 bag`, `rosbags` or Foxglove.
//!
//! The topics a ROS 2 mobile base publishes, from what the robot measured and estimated
//! ([`crate::topics`]), and two that only a simulator knows: `/omnitrack/reference` and
//! `/omnitrack/truth` (both `nav_msgs/Odometry`, frame `odom`). Stamped with the simulation's
//! clock from 0, one message per topic every `1 / rate_hz` s (every sample at or above the
//! control rate), and the last sample always.

use std::collections::BTreeMap;
use std::fs::File;
use std::io::{self, BufWriter};
use std::path::Path;

use anyhow::{Context, Result};
use omnitrack_sim::record::sink::{Frame, FrameSink};

use crate::msg::{self, MsgType};
use crate::topics::{Robot, Topics};

/// Writes frames into a bag; see the [module](self).
pub struct BagWriter {
    w: mcap::Writer<BufWriter<File>>,
    channels: BTreeMap<&'static str, u16>,
    sequence: u32,
    topics: Topics,
    every_s: f64,
    next_s: f64,
    /// Messages written per topic.
    counts: BTreeMap<&'static str, usize>,
}

/// The bag's topics and their types.
pub const TOPICS: [(&str, MsgType); 8] = [
    ("/odom", msg::ODOMETRY),
    ("/joint_states", msg::JOINT_STATE),
    ("/imu", msg::IMU),
    ("/tf", msg::TF_MESSAGE),
    ("/diagnostics", msg::DIAGNOSTIC_ARRAY),
    ("/clock", msg::CLOCK),
    ("/omnitrack/reference", msg::ODOMETRY),
    ("/omnitrack/truth", msg::ODOMETRY),
];

impl BagWriter {
    /// A bag at `path` for `robot`, a message per topic every `1 / rate_hz` s.
    pub fn create(path: &Path, robot: Robot, rate_hz: f64) -> Result<Self> {
        if !(rate_hz.is_finite() && rate_hz > 0.0 && rate_hz <= 1e6) {
            anyhow::bail!("bag rate {rate_hz} Hz: must be a finite number in (0, 1e6]");
        }
        let file = File::create(path).with_context(|| format!("creating {}", path.display()))?;
        let opts = mcap::WriteOptions::new().profile("ros2").library("omnitrack").compression(None);
        let mut w = opts.create(BufWriter::new(file))?;
        let mut channels = BTreeMap::new();
        let mut schemas: BTreeMap<String, u16> = BTreeMap::new();
        for (topic, ty) in TOPICS {
            let name = ty.full_name();
            let sid = match schemas.get(&name) {
                Some(&id) => id,
                None => {
                    let id = w.add_schema(&name, "ros2msg", ty.definition.as_bytes())?;
                    schemas.insert(name, id);
                    id
                }
            };
            let mut meta = BTreeMap::new();
            // what rosbag2 records of a topic's QoS: Reliable, Volatile, KeepLast 10
            meta.insert("offered_qos_profiles".to_string(), QOS_YAML.to_string());
            channels.insert(topic, w.add_channel(sid, topic, "cdr", &meta)?);
        }
        Ok(Self { w, channels, sequence: 0, topics: Topics::new(robot), every_s: 1.0 / rate_hz, next_s: 0.0, counts: BTreeMap::new() })
    }

    fn write<M: serde::Serialize>(&mut self, topic: &'static str, t_s: f64, m: &M) -> Result<()> {
        let ns = (t_s.max(0.0) * 1e9).round() as u64;
        let header =
            mcap::records::MessageHeader { channel_id: self.channels[topic], sequence: self.sequence, log_time: ns, publish_time: ns };
        self.sequence = self.sequence.wrapping_add(1);
        self.w.write_to_known_channel(&header, &msg::to_cdr(m)?)?;
        *self.counts.entry(topic).or_default() += 1;
        Ok(())
    }

    fn write_frame(&mut self, f: &Frame<'_>) -> Result<()> {
        // the joints' angles integrate every sample, written or not
        self.topics.observe(f);
        if f.t_s + 1e-12 < self.next_s && !f.last {
            return Ok(());
        }
        self.next_s = f.t_s + self.every_s;
        let t = f.t_s;
        self.write("/odom", t, &self.topics.odometry(f))?;
        self.write("/joint_states", t, &self.topics.joint_states(f))?;
        self.write("/imu", t, &self.topics.imu(f))?;
        self.write("/tf", t, &self.topics.tf(f))?;
        self.write("/diagnostics", t, &self.topics.diagnostics(f, None))?;
        self.write("/clock", t, &msg::Clock { clock: msg::Time::from_s(t) })?;
        self.write("/omnitrack/reference", t, &self.topics.reference(f))?;
        self.write("/omnitrack/truth", t, &self.topics.truth(f))?;
        Ok(())
    }

    /// Closes the bag; the messages written per topic.
    pub fn finish(mut self) -> Result<BTreeMap<&'static str, usize>> {
        self.w.finish()?;
        Ok(self.counts)
    }
}

/// The QoS rosbag2 records with each topic (Reliable, Volatile, KeepLast 10).
const QOS_YAML: &str = "- history: 1\n  depth: 10\n  reliability: 1\n  durability: 2\n  deadline:\n    sec: 2147483647\n    nsec: 4294967295\n  lifespan:\n    sec: 2147483647\n    nsec: 4294967295\n  liveliness: 1\n  liveliness_lease_duration:\n    sec: 2147483647\n    nsec: 4294967295\n  avoid_ros_namespace_conventions: false\n";

impl FrameSink for BagWriter {
    fn frame(&mut self, f: &Frame<'_>) -> io::Result<()> {
        self.write_frame(f).map_err(|e| io::Error::other(format!("the ROS 2 bag: {e:#}")))
    }
}
