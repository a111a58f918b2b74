"""`graspkit replay --publish`, from rclpy: the sample bag played on ROS topics at
--rate R, received by an rclpy node, compared with what the same replay wrote to
--out (results) and with the recording (inputs), and its timing with the recorded
timing scaled by 1/R."""

import json
import os
import signal
import subprocess
import time

import rclpy
from rclpy.node import Node
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from conftest import ROOT
from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from graspkit_msgs.msg import GraspState, HandContactArray
from sensor_msgs.msg import JointState
from test_record import TIMING_FIELDS, as_ros_dict, assert_same, decoded, strip_slots

BAG = ROOT / "bags" / "paradigmatic_santello1_tripod.mcap"
BAG_CONFIG = ROOT / "bags" / "paradigmatic_santello.yaml"
RATE = 2.0


class Listener:
    """Subscribes to every topic the replay publishes; keeps (message info, message)
    per topic. The info's received_timestamp (ns) is when the DDS reader got it, its
    source_timestamp when the replay wrote it: callbacks run in subscription order,
    not arrival order, so the callback's own time would not do."""

    TOPICS = {
        "/grasp/state": GraspState,
        "/grasp/object_wrench": WrenchStamped,
        "/joint_states": JointState,
        "/grasp/contacts": HandContactArray,
        "/clock": Clock,
        "/diagnostics": DiagnosticArray,
    }

    def __init__(self, prefix=""):
        self.node = Node(f"graspkit_publish_test_{os.getpid()}_{time.monotonic_ns()}")
        # Keep all: nothing may be dropped on our side.
        qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_ALL)
        self.got = {t: [] for t in self.TOPICS}

        def keep(topic):
            return lambda msg, info: self.got[topic].append((info, msg))

        self.subs = [
            self.node.create_subscription(ty, (prefix + t) if t != "/clock" else t, keep(t), qos)
            for t, ty in self.TOPICS.items()
        ]

    def spin_while(self, proc, timeout):
        end = time.monotonic() + timeout
        while proc.poll() is None:
            assert time.monotonic() < end, f"replay did not finish within {timeout} s"
            rclpy.spin_once(self.node, timeout_sec=0.01)
        # Whatever is still queued.
        for _ in range(50):
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def destroy(self):
        self.node.destroy_node()


def start_replay(*args, env=None):
    return subprocess.Popen(
        [os.environ["GRASPKIT_BIN"], "replay", *map(str, args)],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env,
    )


def test_replay_publish_plays_results_and_inputs_at_the_scaled_timing(tmp_path):
    out = tmp_path / "published.mcap"
    listener = Listener()
    try:
        proc = start_replay(
            BAG, "--config", BAG_CONFIG, "--publish", "--rate", RATE, "--clock",
            "--wait-subscribers", len(Listener.TOPICS), "--out", out, "--json",
        )
        listener.spin_while(proc, timeout=30)
        stdout, stderr = proc.communicate()
        assert proc.returncode == 0, stderr
    finally:
        listener.destroy()
    summary = json.loads(stdout)
    got = listener.got

    # (a) The GraspStates received are the ones the replay wrote to --out, in order,
    # field by field (but the measured times).
    written = [m for t, _, _, _, m in decoded(out) if t == "/grasp/state"]
    received = [m for _, m in got["/grasp/state"]]
    assert len(written) == summary["grasp_states"] == 302
    assert len(received) == len(written), f"{len(received)} GraspStates received, {len(written)} written"
    for k, (r, w) in enumerate(zip(received, written)):
        assert_same(strip_slots(as_ros_dict(r)), strip_slots(as_ros_dict(w)),
                    skip=TIMING_FIELDS, path=f"GraspState[{k}]")
    wrenches = [m for t, _, _, _, m in decoded(out) if t == "/grasp/object_wrench"]
    assert len(got["/grasp/object_wrench"]) == len(wrenches) == summary["object_wrenches"]
    for (_, r), w in zip(got["/grasp/object_wrench"], wrenches):
        assert strip_slots(as_ros_dict(r)) == strip_slots(as_ros_dict(w))

    # (b) The inputs received are the recorded ones, in the recorded order.
    recorded = decoded(BAG)
    for topic in ("/joint_states", "/grasp/contacts"):
        want = [strip_slots(as_ros_dict(m)) for t, _, _, _, m in recorded if t == topic]
        have = [strip_slots(as_ros_dict(m)) for _, m in got[topic]]
        assert len(have) == len(want) == summary["inputs"][topic], topic
        for k, (h, w) in enumerate(zip(have, want)):
            assert h == w, f"{topic}[{k}] differs from the recording"
    assert summary["published"]["/joint_states"] == 300
    assert summary["published"]["/grasp/state"] == 302
    assert summary["publish_failures"] == 0

    # (c) Timing: the span of the received joint states is the recorded span / RATE,
    # and each joint state arrived about when its scaled log time said.
    logs = [lt for t, _, lt, _, _ in recorded if t == "/joint_states"]
    times = [i["received_timestamp"] * 1e-9 for i, _ in got["/joint_states"]]
    recorded_span = (logs[-1] - logs[0]) * 1e-9
    span = times[-1] - times[0]
    assert abs(span - recorded_span / RATE) <= 0.3 * recorded_span / RATE, (
        f"received over {span:.3f} s, recorded {recorded_span:.3f} s / {RATE}")
    print(f"joint states received over {span:.3f} s; recorded {recorded_span:.3f} s / {RATE}")
    lags = [(r - times[0]) - (lt - logs[0]) * 1e-9 / RATE for r, lt in zip(times, logs)]
    assert max(abs(x) for x in lags) < 0.25, f"worst lag {max(lags, key=abs):.3f} s"
    # Results follow their inputs: each GraspState was written after the joint state
    # with its stamp, before the next one.
    js_at = {(m.header.stamp.sec, m.header.stamp.nanosec): i["source_timestamp"]
             for i, m in got["/joint_states"]}
    sources = [i["source_timestamp"] for i, _ in got["/joint_states"]]
    followed = 0
    for i, m in got["/grasp/state"]:
        key = (m.header.stamp.sec, m.header.stamp.nanosec)
        if key in js_at:
            t = js_at[key]
            assert i["source_timestamp"] >= t
            later = [s for s in sources if s > t]
            assert not later or i["source_timestamp"] <= later[0]
            followed += 1
    assert followed == 300
    # /clock carries the recorded log times, never going back, up to the last
    # output: the last state's markers, held back by markers_rate_hz (30 Hz), at
    # their slot after the last input.
    clocks = [m.clock.sec * 10**9 + m.clock.nanosec for _, m in got["/clock"]]
    assert clocks == sorted(clocks) and len(clocks) >= 300
    all_logs = [lt for _, _, lt, _, _ in recorded]
    last_markers = max(lt for t, _, lt, _, _ in decoded(out) if t == "/grasp/markers")
    assert max(all_logs) < last_markers <= max(all_logs) + 1_000_000_000 // 30
    assert clocks[0] == min(all_logs) and clocks[-1] == last_markers
    # /diagnostics every diagnostics_period_s (0.2 s) of the 3 s recorded, stamped
    # with the recorded time, counting the joint states analysed so far.
    diags = [m for _, m in got["/diagnostics"]]
    assert len(diags) == summary["published"]["/diagnostics"] == 15
    stamps = [m.header.stamp.sec * 10**9 + m.header.stamp.nanosec for m in diags]
    assert all(0 < b - a <= 210_000_000 for a, b in zip(stamps, stamps[1:]))
    counts = [int({kv.key: kv.value for kv in m.status[0].values}["received_joint_states"]) for m in diags]
    assert counts == sorted(counts) and 0 < counts[0] and counts[-1] < 300


def test_replay_publish_with_a_topic_prefix(tmp_path):
    """--topic-prefix moves every topic but /clock under the prefix."""
    listener = Listener(prefix="/replay")
    try:
        proc = start_replay(
            # 5× the recorded rate: faster, and the writers' history (the config's
            # depth 10, as the node's) overflows before rclpy reads on a loaded machine.
            BAG, "--config", BAG_CONFIG, "--publish", "--rate", 5, "--topic-prefix", "/replay",
            "--wait-subscribers", len(Listener.TOPICS) - 1, "--json",
        )
        listener.spin_while(proc, timeout=30)
        stdout, stderr = proc.communicate()
        assert proc.returncode == 0, stderr
    finally:
        listener.destroy()
    summary = json.loads(stdout)
    assert summary["published"]["/replay/grasp/state"] == 302
    assert len(listener.got["/grasp/state"]) == 302
    assert len(listener.got["/joint_states"]) == 300
    assert not listener.got["/clock"]


def test_replay_publish_errors_are_clear():
    binary = os.environ["GRASPKIT_BIN"]

    def run(*args, env=None):
        return subprocess.run([binary, "replay", BAG, "--config", BAG_CONFIG, *map(str, args)],
                              capture_output=True, text=True, timeout=60, env=env)

    p = run("--publish", "--fast")
    assert p.returncode != 0 and "--fast would flood" in p.stderr, p.stderr
    p = run("--publish", env={**os.environ, "ROS_DOMAIN_ID": "999"})
    assert p.returncode != 0 and "ROS_DOMAIN_ID `999`" in p.stderr, p.stderr
    assert "panicked" not in p.stderr
    p = run("--publish", "--topic-prefix", "replay")
    assert p.returncode != 0 and "absolute name" in p.stderr, p.stderr
    # 192.0.2.1 (TEST-NET-1) is no address of this machine.
    p = run("--publish", "--network", "192.0.2.1")
    assert p.returncode != 0 and "network 192.0.2.1 is not usable" in p.stderr, p.stderr
    # Nobody subscribes: the wait gives up with the counts.
    p = run("--publish", "--wait-subscribers", 1, "--wait-timeout", 0.5)
    assert p.returncode != 0 and "0 of 1 subscriptions matched" in p.stderr, p.stderr
    assert "panicked" not in p.stderr
    p = run("--wait-subscribers", 1)
    assert p.returncode != 0 and "--publish" in p.stderr, p.stderr


def test_ctrl_c_stops_a_published_replay_cleanly(tmp_path):
    """SIGINT mid-replay: the summary is printed, --out is a finished file with what
    was played, exit status 0."""
    out = tmp_path / "stopped.mcap"
    proc = start_replay(BAG, "--config", BAG_CONFIG, "--publish", "--rate", 0.5, "--out", out, "--json")
    time.sleep(1.5)  # about 75 of the 300 joint states (6 s at half speed)
    assert proc.poll() is None, proc.communicate()
    stopped_at = time.monotonic()
    proc.send_signal(signal.SIGINT)
    stdout, stderr = proc.communicate(timeout=10)
    assert proc.returncode == 0, stderr
    assert time.monotonic() - stopped_at < 2.0
    summary = json.loads(stdout)
    assert summary["stopped"] and summary["skipped"] > 100
    played = summary["published"]["/joint_states"]
    assert 10 < played < 300 and summary["inputs"]["/joint_states"] == played
    assert summary["inputs_total"] + summary["skipped"] == summary["messages_read"]
    written = [m for t, _, _, _, m in decoded(out) if t == "/joint_states"]
    assert len(written) == played
