"""ROS 2 command-line arguments of `graspkit node` (`--ros-args`), as `ros2 run` and
launch files pass them: namespace and node-name remapping moving the relative topics,
a topic remap, parameter values from a `ros__parameters` file and from `-p` (with the
rcl precedence), the log on /rosout at the requested level, and refusals with exit
status 2 and a message naming the argument."""

import subprocess
import time

import pytest
import rclpy
from rcl_interfaces.msg import Log
from rclpy.parameter_client import AsyncParameterClient
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy

from conftest import CONFIG, JOINT_NAMES, TRIPOD, Harness, NodeProcess
import os


def relative_config(tmp_path):
    """The test config with relative joint states (as the default config has)."""
    text = CONFIG.read_text().replace("joint_states: /joint_states", "joint_states: joint_states")
    path = tmp_path / "node.yaml"
    path.write_text(text)
    return path


def test_namespace_remaps_and_parameters_from_file_and_command_line(tmp_path):
    params = tmp_path / "params.yaml"
    params.write_text(
        "/**:\n  ros__parameters:\n    use_sim_time: false\n    mu: 0.6\n"
        "robot1:\n  grasp:\n    ros__parameters:\n      forces:\n        fmin: 35.0\n        fmax: 40.0\n"
        "/other_node:\n  ros__parameters:\n    mu: 0.1\n"
    )
    node = NodeProcess(
        relative_config(tmp_path),
        extra=["--ros-args", "-r", "__ns:=/robot1", "-r", "__node:=grasp",
               "-r", "grasp/object_wrench:=/viz/object_wrench",
               "--params-file", str(params), "-p", "mu:=0.8", "--"],
    )
    h = Harness(namespace="/robot1")
    rosout = []
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE,
                     history=HistoryPolicy.KEEP_LAST, durability=DurabilityPolicy.TRANSIENT_LOCAL)
    h.node.create_subscription(Log, "/rosout", rosout.append, qos)
    try:
        h.spin_until(
            lambda: ("grasp", "/robot1") in h.node.get_node_names_and_namespaces(),
            what="the node as /robot1/grasp in the graph",
        )
        h.wait_matched()
        assert h.js_pub.topic_name == "/robot1/joint_states"
        h.send_contacts(TRIPOD)
        s = h.send_joints(JOINT_NAMES, [0.1] * len(JOINT_NAMES))
        # mu from -p (over the file's 0.6) reaches the contacts without their own.
        assert [c.friction for c in s.contacts] == [0.8] * 3
        h.spin_until(lambda: "/viz/object_wrench" in dict(h.node.get_topic_names_and_types()),
                     what="the remapped /viz/object_wrench in the graph")
        names = dict(h.node.get_topic_names_and_types())
        assert h.node.count_publishers("/robot1/grasp/object_wrench") == 0
        assert "/robot1/grasp/state" in names and "/diagnostics" in names
        c = AsyncParameterClient(h.node, "/robot1/grasp")
        assert c.wait_for_services(timeout_sec=10.0)
        fut = c.get_parameters(["mu", "forces.fmin", "forces.fmax"])
        h.spin_until(fut.done, what="GetParameters")
        assert [v.double_value for v in fut.result().values] == [0.8, 35.0, 40.0]
        # A bad contact set: its warning also goes to /rosout, named after the node.
        h.send_contacts([("nofinger", 0, 0.5, 0, 0.0)])
        h.spin_until(lambda: any(m.level == Log.WARN and "nofinger" in m.msg for m in rosout),
                     what="the warning on /rosout")
        warn = next(m for m in rosout if m.level == Log.WARN)
        assert warn.name == "robot1.grasp"
    finally:
        h.destroy()
        assert node.stop() == 0, node.output()


def test_log_level_filters_the_console(tmp_path):
    node = NodeProcess(relative_config(tmp_path), extra=["--ros-args", "--log-level", "error"])
    h = Harness()
    try:
        h.wait_matched()
        h.send_contacts([("nofinger", 0, 0.5, 0, 0.0)])
    finally:
        h.destroy()
        assert node.stop() == 0
    out = node.output()
    assert "[INFO]" not in out and "[WARN]" not in out, out
    quiet = NodeProcess(relative_config(tmp_path))
    try:
        deadline = time.monotonic() + 10
        while "[INFO]" not in quiet.output() and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        assert quiet.stop() == 0
    assert "[INFO]" in quiet.output() and "[graspkit]: node /graspkit" in quiet.output()


@pytest.mark.parametrize("args, needle", [
    (["--enclave", "/e"], "security enclaves"),
    (["-p", "mu:=1"], "mu: expected a double"),
    (["-p", "forces.fmin:=50.0"], "forces.f"),
    (["-p", "use_sim_time:=yes please"], "use_sim_time: expected a bool"),
    (["-r", "__ns:=/9robot"], "starts with a digit"),
    (["--params-file", "/nonexistent/params.yaml"], "/nonexistent/params.yaml"),
    (["--frobnicate"], "unknown argument `--frobnicate`"),
])
def test_bad_ros_arguments_exit_2_naming_them(tmp_path, args, needle):
    binary = os.environ["GRASPKIT_BIN"]
    p = subprocess.run([binary, "node", "--config", str(relative_config(tmp_path)), "--ros-args", *args],
                       capture_output=True, text=True, timeout=30)
    assert p.returncode == 2, (p.returncode, p.stderr)
    assert needle in p.stderr and "panicked" not in p.stderr, p.stderr


def test_ros_arguments_are_for_the_node_only():
    p = subprocess.run([os.environ["GRASPKIT_BIN"], "analyze", "config/scenarios/tripod.json",
                        "--ros-args", "-p", "mu:=0.8"], capture_output=True, text=True, timeout=30)
    assert p.returncode == 2 and "only `graspkit node`" in p.stderr, p.stderr


def test_a_recording_keeps_the_arguments_and_replays_with_them(tmp_path):
    from test_record import TIMING_FIELDS, as_ros_dict, assert_same, decoded, replay_json, strip_slots
    params = tmp_path / "params.yaml"
    params.write_text("/**/grasp:\n  ros__parameters:\n    forces:\n      fmax: 45.0\n")
    rec = tmp_path / "rec.mcap"
    node = NodeProcess(
        relative_config(tmp_path),
        extra=["--record", str(rec), "--ros-args", "-r", "__ns:=/robot1", "-r", "__node:=grasp",
               "-p", "mu:=0.7", "--params-file", str(params)],
    )
    h = Harness(namespace="/robot1")
    try:
        h.wait_matched()
        h.send_contacts(TRIPOD)
        for k in range(5):
            h.send_joints(JOINT_NAMES, [0.05 * k] * len(JOINT_NAMES))
    finally:
        h.destroy()
        assert node.stop() == 0, node.output()
    recorded = [(t, m) for t, _, _, _, m in decoded(rec)]
    topics = {t for t, _ in recorded}
    assert "/robot1/joint_states" in topics and "/robot1/grasp/state" in topics, topics
    # Replay with the recorded config: the arguments are applied again.
    out = tmp_path / "replay.mcap"
    summary = replay_json(rec, "--out", out)
    assert summary["inputs"]["/robot1/joint_states"] >= 5, summary
    node_states = [strip_slots(as_ros_dict(m)) for t, m in recorded if t == "/robot1/grasp/state"]
    replayed = [strip_slots(as_ros_dict(m)) for t, _, _, _, m in decoded(out) if t == "/robot1/grasp/state"]
    # The harness may send the contact set more than once until the node answers, so
    # stamps repeat: compare the states in order (the replay reproduces the node's
    # sequence, ε's rate limit included), those with contacts.
    node_states = [s for s in node_states if s["contacts"]]
    replayed = [s for s in replayed if s["contacts"]]
    assert len(node_states) == len(replayed), (len(node_states), len(replayed))
    compared = 0
    for s, r in zip(node_states, replayed):
        assert [c["friction"] for c in s["contacts"]] == [0.7] * 3
        assert_same(s, r, skip=TIMING_FIELDS)
        compared += 1
    assert compared >= 5
