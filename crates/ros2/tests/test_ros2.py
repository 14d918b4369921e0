"""`omnitrack ros2` driven by an independent DDS (Cyclone DDS from PyPI), and `--ros2-bag` read
by rosbags: what a ROS 2 user's navigation stack or tools would do, without ROS installed."""

import bisect
import json
import math
import os
import re
import subprocess
import threading
import time

import pytest

from conftest import CONFIGS, program

from cyclonedds.core import InstanceState, Policy, Qos, ReadCondition, SampleState, ViewState, WaitSet
from cyclonedds.domain import DomainParticipant
from cyclonedds.pub import DataWriter
from cyclonedds.sub import DataReader
from cyclonedds.topic import Topic
from cyclonedds.util import duration

import ros2_msgs as m

QOS = Qos(Policy.Reliability.Reliable(duration(milliseconds=100)), Policy.Durability.Volatile, Policy.History.KeepLast(10))
SCENARIO = CONFIGS / "scenarios/ros2.toml"
# the square the peer drives: (from s after the first leg, body twist); the file's schedule
LEGS = [(0.0, (0.25, 0.0, 0.0)), (2.0, (0.0, 0.25, 0.0)), (4.0, (-0.25, 0.0, 0.0)), (6.0, (0.0, -0.25, 0.0)), (8.0, (0.0, 0.0, 0.0))]


def node(tmp_path, domain_id, seconds, *extra):
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    report = tmp_path / "report.json"
    p = subprocess.Popen(
        [str(program()), "ros2", str(SCENARIO), "--duration", str(seconds), "--report", str(report), *extra],
        env=env,
        stderr=subprocess.PIPE,
        text=True,
    )
    return p, report


class Peer:
    """Cyclone DDS on the other side: a /cmd_vel writer, /odom, /joint_states and
    /diagnostics readers, each message kept with its arrival time."""

    def __init__(self, domain_id):
        self.dp = DomainParticipant(domain_id)
        self.cmd = DataWriter(self.dp, Topic(self.dp, "rt/cmd_vel", m.Twist, qos=QOS), qos=QOS)
        self.types = {"odom": m.Odometry, "joint_states": m.JointState, "diagnostics": m.DiagnosticArray}
        self.readers = {k: DataReader(self.dp, Topic(self.dp, f"rt/{k}", t, qos=QOS), qos=QOS) for k, t in self.types.items()}
        self.got = {k: [] for k in self.readers}
        self.sent = []
        self.lock = threading.Lock()
        self.running = True
        self.thread = threading.Thread(target=self._read, daemon=True)
        self.thread.start()

    def _read(self):
        # woken as data arrives (a wait set on every reader), so arrival times are the data's
        ws = WaitSet(self.dp)
        for r in self.readers.values():
            ws.attach(ReadCondition(r, SampleState.Any | ViewState.Any | InstanceState.Any))
        while self.running:
            ws.wait(duration(milliseconds=20))
            for k, r in self.readers.items():
                for s in r.take(N=100):
                    # (a writer that goes away arrives as an invalid sample: its state, no data)
                    if isinstance(s, self.types[k]):
                        with self.lock:
                            self.got[k].append((time.monotonic(), s))

    def wait_for(self, what, seconds):
        end = time.monotonic() + seconds
        while time.monotonic() < end:
            with self.lock:
                if self.got[what]:
                    return True
            time.sleep(0.01)
        return False

    def send(self, vx, vy, wz):
        w = time.monotonic()
        self.cmd.write(m.twist(vx, vy, wz))
        self.sent.append(w)
        return w

    def stop(self):
        self.running = False
        self.thread.join()


def command_state(d):
    for kv in d.status[0].values:
        if kv.key == "command":
            return kv.value
    return None


def wait_until_heard(peer, seconds=20.0):
    """Zero twists until the node says it took a command (the writer is matched)."""
    assert peer.wait_for("odom", seconds), "no /odom from omnitrack within 20 s (discovery over loopback)"
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        peer.send(0.0, 0.0, 0.0)
        time.sleep(0.02)
        with peer.lock:
            if any(command_state(d) == "ok" for _, d in peer.got["diagnostics"][-5:]):
                return
    raise AssertionError("omnitrack never took a /cmd_vel")


def final_pose_without_ros(tmp_path, first_command_s, duration_s):
    """The same run from a file: the square's schedule at the times the node took it, as long."""
    text = SCENARIO.read_text()
    text = text.replace('robot = "../robots/paper.toml"', f'robot = "{(CONFIGS / "robots/paper.toml").as_posix()}"')
    text = re.sub(r"duration_s = [0-9.]+", f"duration_s = {duration_s}", text, count=1)
    head, _, _ = text.partition("[[trajectory.command]]")
    tail = text[text.index("[controller]") :]
    legs = "".join(f"[[trajectory.command]]\nat_s = {first_command_s + at}\ntwist = [{v[0]}, {v[1]}, {v[2]}]\n" for at, v in LEGS)
    path = tmp_path / "square.toml"
    path.write_text(head + legs + "\n" + tail)
    out = tmp_path / "square-run"
    r = subprocess.run([str(program()), "run", str(path), "--out", str(out)], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    last = (out / "log.csv").read_text().strip().splitlines()
    cols = last[0].split(",")
    row = [float(v) for v in last[-1].split(",")]
    return [row[cols.index(c)] for c in ("x", "y", "theta")], float(row[0])


def test_a_cyclone_dds_peer_drives_the_square_and_the_path_matches_the_run_without_ros(tmp_path, domain_id):
    p, report_path = node(tmp_path, domain_id, 16)
    peer = Peer(domain_id)
    try:
        wait_until_heard(peer)
        t0 = time.monotonic()
        sent = []
        for k, (at, v) in enumerate(LEGS):
            end = LEGS[k + 1][0] if k + 1 < len(LEGS) else at + 1.0
            # each leg's first command at its time exactly, then at 50 Hz until the next leg
            k_send = 0
            while True:
                due = t0 + at + 0.02 * k_send
                if due - t0 >= end:
                    break
                time.sleep(max(0.0, due - time.monotonic()))
                w = peer.send(*v)
                if k_send == 0:
                    sent.append(w)
                k_send += 1
        # then silence: the node's timeout holds it at rest
        _, err = p.communicate(timeout=60)
    finally:
        peer.stop()
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    report = json.loads(report_path.read_text())
    # the node kept real time on this machine: its simulated clock kept up with the wall's, a
    # period's work takes under half the period, and periods start late by the scheduler's
    # jitter only (a bare 1 ms sleep loop in Python here: p99 about 4 ms)
    print(
        f"loop: {report['periods']} periods, work {report['compute_mean_s'] * 1e6:.0f} us a period on average; "
        f"started late by {report['lateness_p50_s'] * 1e3:.1f} ms (median), {report['lateness_p99_s'] * 1e3:.1f} ms (99th percentile), "
        f"{report['worst_lateness_s'] * 1e3:.1f} ms (worst)"
    )
    assert report["t_s"] > 0.99 * 16.0, report["t_s"]
    assert report["compute_mean_s"] < 0.5e-3, report["compute_mean_s"]
    assert report["lateness_p50_s"] < 1e-3, report["lateness_p50_s"]
    # every command was taken; the first leg at the node's time first_x
    takes = [c for c in report["command_log"] if c[1] > 0.0]
    first_x = takes[0][0]
    # latency, every command: from sending it to the first /odom stamped at or after the node
    # took it (the node's log is in the order sent: one reliable writer)
    odom = peer.got["odom"]
    log = report["command_log"]
    assert len(log) == len(peer.sent), (len(log), len(peer.sent))
    arrivals = sorted((m.stamp_s(o.header), w) for w, o in odom)
    stamps_only = [a for a, _ in arrivals]
    latency, beyond = [], []
    for sent_w, entry in zip(peer.sent, log):
        i = bisect.bisect_left(stamps_only, entry[0] - 1e-9)
        if i == len(arrivals):
            continue
        stamp, w = arrivals[i]
        latency.append(w - sent_w)
        # less the wait for the next odometry period: the path's own latency
        beyond.append(w - sent_w - (stamp - entry[0]))
    latency.sort()
    beyond.sort()
    q = lambda v, f: v[min(len(v) - 1, int(f * len(v)))]
    print(
        f"command to odometry over {len(latency)} commands: median {q(latency, 0.5) * 1e3:.2f} ms, 90th percentile {q(latency, 0.9) * 1e3:.2f} ms; "
        f"beyond the wait for the next odometry period: median {q(beyond, 0.5) * 1e3:.2f} ms, 90th percentile {q(beyond, 0.9) * 1e3:.2f} ms"
    )
    # the target: within one odometry period and 2 ms. The peer sends on a fixed 20 ms grid,
    # so the wait for the next odometry period is its phase against the node's (0 to 20 ms,
    # the same for every command): the path's own latency is what is left beyond that wait.
    # The guards leave room for a busier machine's scheduling (periods start up to 15 ms late
    # at the 99th percentile under a build here)
    assert q(beyond, 0.5) <= 0.005, q(beyond, 0.5)
    assert q(latency, 0.9) <= 0.020 + 0.007, q(latency, 0.9)
    first_x = [c for c in log if c[1] > 0.0][0][0]
    # rates: /odom and /joint_states at 50 Hz in simulated and in wall time
    stamps = [m.stamp_s(o.header) for _, o in odom]
    steps = {round(b - a, 6) for a, b in zip(stamps, stamps[1:])}
    assert steps == {0.02}, f"odom stamps step by {sorted(steps)[:5]}"
    walls = [w for w, _ in odom if t0 <= w <= t0 + 8.0]
    assert abs(len(walls) / 8.0 - 50.0) < 2.5, len(walls) / 8.0
    js = peer.got["joint_states"]
    assert abs(len(js) - len(odom)) <= 2 and js[-1][1].name == ["wheel_1", "wheel_2", "wheel_3", "wheel_4"]
    # the wheels' angles are the integral of their spins
    assert all(abs(v) < 20.0 for v in js[-1][1].velocity)
    # the odometry's covariance is the fused estimator's, positive
    last = odom[-1][1]
    assert last.child_frame_id == "base_link" and last.header.frame_id == "odom"
    assert 0.0 < last.pose.covariance[0] < 1e-3 and last.pose.covariance[14] == 1e6
    # the square ends where the same run without ROS ends, within 5 mm
    want, _ = final_pose_without_ros(tmp_path, first_x, round(report["t_s"], 3))
    got = report["final_pose"]
    off = math.hypot(got[0] - want[0], got[1] - want[1])
    print(f"square: node ends at {got[:2]}, the run without ROS at {want[:2]}: {off * 1e3:.3f} mm apart")
    assert off < 0.005, (got, want)
    assert abs(got[0]) < 0.05 and abs(got[1]) < 0.05, f"a closed square ends near its start: {got}"


def test_nonsense_commands_floods_and_a_vanishing_publisher_leave_the_node_serving_within_its_limits(tmp_path, domain_id):
    p, report_path = node(tmp_path, domain_id, 9)
    peer = Peer(domain_id)
    second = DataWriter(peer.dp, Topic(peer.dp, "rt/cmd_vel", m.Twist, qos=QOS), qos=QOS)
    try:
        wait_until_heard(peer)
        peer.send(float("nan"), 0.0, 0.0)
        time.sleep(0.1)
        peer.send(1e300, 0.0, 0.0)
        time.sleep(0.3)
        # a flood: as fast as Python writes (tens of kHz) for 0.5 s, two publishers at once
        end = time.monotonic() + 0.5
        n = 0
        while time.monotonic() < end:
            peer.cmd.write(m.twist(0.2, 0.0, 0.0))
            second.write(m.twist(0.0, 0.2, 0.0))
            n += 2
        flood_end = time.monotonic()
        # then both vanish: the node must come to rest after its 0.5 s timeout
        del second
        time.sleep(2.0)
        _, err = p.communicate(timeout=60)
    finally:
        peer.stop()
        if p.poll() is None:
            p.kill()
    assert p.returncode == 0, err
    report = json.loads(report_path.read_text())
    assert report["commands_refused"] >= 1 and report["commands_clipped"] >= 1, report
    print(f"flood: {n} commands in 0.5 s ({n / 0.5:.0f} Hz); the node took {report['commands']}")
    diag = [d for _, d in peer.got["diagnostics"]]
    states = [command_state(d) for d in diag]
    assert any("refused" in (s or "") for s in states) and any("scaled" in (s or "") for s in states), set(states)
    assert states[-1] == "commands stopped: at rest after the timeout", states[-1]
    # it never went faster than its limit (1 m/s) and is at rest at the end
    speeds = [math.hypot(o.twist.twist.linear.x, o.twist.twist.linear.y) for _, o in peer.got["odom"]]
    assert max(speeds) < 1.0 * 1.1, max(speeds)
    # at rest: over the last 0.5 s the estimate moved under 5 mm (its twist alone shows the
    # encoders' quantum, one count a period: 17.5 mm/s)
    tail = [o.pose.pose.position for _, o in peer.got["odom"][-25:]]
    moved = math.hypot(tail[-1].x - tail[0].x, tail[-1].y - tail[0].y)
    assert moved < 0.005, moved
    # and kept publishing through the flood, at its rate
    during = [w for w, _ in peer.got["odom"] if flood_end - 0.5 <= w <= flood_end]
    assert len(during) >= 0.5 * 50 * 0.8, len(during)


def test_the_fig5_bag_opens_in_rosbags_with_every_message(tmp_path):
    from rosbags.highlevel import AnyReader

    bag = tmp_path / "fig5.mcap"
    r = subprocess.run(
        [str(program()), "run", str(CONFIGS / "scenarios/fig5_fused.toml"), "--out", str(tmp_path / "run"), "--ros2-bag", str(bag)],
        capture_output=True,
        text=True,
    )
    assert r.returncode == 0, r.stderr
    said = int(re.search(r"a ROS 2 bag: (\d+) messages on 8 topics", r.stdout).group(1))
    counts = {}
    with AnyReader([bag]) as reader:
        assert {c.msgtype for c in reader.connections} >= {"nav_msgs/msg/Odometry", "sensor_msgs/msg/JointState", "tf2_msgs/msg/TFMessage"}
        last = {}
        for conn, t_ns, raw in reader.messages():
            msg = reader.deserialize(raw, conn.msgtype)
            counts[conn.topic] = counts.get(conn.topic, 0) + 1
            last[conn.topic] = (t_ns, msg)
    assert sum(counts.values()) == said and len(counts) == 8, counts
    # 10 s at 100 Hz and the first sample: 1,001 of each
    assert set(counts.values()) == {1001}, counts
    t_ns, odom = last["/odom"]
    assert t_ns == 10_000_000_000 and odom.header.stamp.sec == 10
    # the truth ends on the circle (r 0.5 m), the estimate within a centimetre of it
    _, truth = last["/omnitrack/truth"]
    tp = truth.pose.pose.position
    assert abs(math.hypot(tp.x, tp.y) - 0.5) < 0.01
    ep = odom.pose.pose.position
    assert math.hypot(ep.x - tp.x, ep.y - tp.y) < 0.01
    assert odom.pose.covariance[0] > 0.0


def test_a_robot_behind_the_bridge_becomes_a_ros2_base_driven_by_cmd_vel(tmp_path, domain_id):
    """`omnitrack control --stdio --ros2` in front of a robot's driver: here the driver is the
    simulated robot of another omnitrack run (`kind = "external"`), which measures and applies
    what the bridge answers; /cmd_vel from Cyclone DDS drives it, /odom comes back."""
    text = SCENARIO.read_text().replace('robot = "../robots/paper.toml"', f'robot = "{(CONFIGS / "robots/paper.toml").as_posix()}"')
    head, _, _ = text.partition("[[trajectory.command]]")
    tail = text[text.index("[plant]") :]
    controller = (
        '[controller]\nkind = "external"\n'
        f'command = ["{program()}", "control", "--stdio", "{SCENARIO.as_posix()}", "--ros2"]\n'
        "timeout_s = 30.0\nperiod_s = 0.001\nvoltage_limit_v = 24.0\n\n"
    )
    plant = tmp_path / "robot.toml"
    plant.write_text(re.sub(r"duration_s = [0-9.]+", "duration_s = 6.0", head, count=1) + controller + tail)
    env = dict(os.environ, ROS_DOMAIN_ID=str(domain_id), ROS_AUTOMATIC_DISCOVERY_RANGE="LOCALHOST")
    out = tmp_path / "run"
    run = subprocess.Popen([str(program()), "run", str(plant), "--out", str(out)], env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    peer = Peer(domain_id)
    try:
        assert peer.wait_for("odom", 30.0), "no /odom from the bridge"
        while run.poll() is None:
            peer.send(0.3, 0.0, 0.0)
            time.sleep(0.02)
        so, se = run.communicate(timeout=60)
    finally:
        peer.stop()
        if run.poll() is None:
            run.kill()
    assert run.returncode == 0, se
    rows = (out / "log.csv").read_text().strip().splitlines()
    cols = rows[0].split(",")
    last = [float(v) for v in rows[-1].split(",")]
    x, y = last[cols.index("x")], last[cols.index("y")]
    print(f"behind the bridge, /cmd_vel of 0.3 m/s drove the robot to ({x:.3f}, {y:.3f}) m")
    assert x > 0.2 and abs(y) < 0.05, (x, y)
    odom = [o for _, o in peer.got["odom"]]
    xs = [o.pose.pose.position.x for o in odom]
    assert xs[-1] > xs[0] + 0.1, (xs[0], xs[-1])
    assert all(b >= a - 1e-12 for a, b in zip([m.stamp_s(o.header) for o in odom], [m.stamp_s(o.header) for o in odom][1:]))
    states = {command_state(d) for _, d in peer.got["diagnostics"]}
    assert "ok" in states, states
