"""rclpy test of the node's `robot_description` hand source: the URDF of the
three_fingered hand published latched (std_msgs/String, transient local, as
robot_state_publisher does) before the node starts; the node builds its hand from it
and analyses a fingertip grasp, whose contact points are the DH hand's fingertips in
metres."""

import json
import math
import os
import subprocess

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

from conftest import CONFIG, ROOT, Harness, NodeProcess
from graspkit_msgs.msg import GraspState, HandContact
from sensor_msgs.msg import JointState

URDF = ROOT / "config" / "hands" / "three_fingered.urdf"
PALM = "palm"  # the root link of three_fingered.urdf
JOINTS = ["finger0_j0", "finger0_j1"] + [f"finger{f}_j{k}" for f in (1, 2) for k in range(3)]


def config_text():
    text = CONFIG.read_text()
    for old, new in [
        ("\nhand: paradigmatic\n",
         "\nhand: robot_description\nrobot_description:\n  timeout_s: 20\n  tips:\n"
         "    - {link: finger0_tip, name: finger0}\n    - {link: finger1_tip, name: finger1}\n"
         "    - {link: finger2_tip, name: finger2}\n"),
        ("\nsynergies:\n  santello: 4\n", "\n"),
        ("\nposture: santello_mean\n", "\n"),
        # The outputs' frame: the URDF's palm link.
        ("\nframe_id: hand\n", "\n"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    # No Gazebo input (its collision map names the paradigmatic hand's fingers).
    start = text.index("\ngazebo:")
    end = text.index("\nmu:")
    return text[:start] + text[end:]


def fingertips_mm(q):
    """Fingertips of the three_fingered DH model (config/hands/three_fingered.yaml),
    recomputed here: base B, T = Rz(theta + q) Tz(d) Tx(a) Rx(alpha)."""
    c, s = math.cos(2 * math.pi / 3), math.sin(2 * math.pi / 3)
    bases = [
        np.array([[1, 0, 0, 50], [0, 0, 1, 0], [0, -1, 0, 0], [0, 0, 0, 1]], float),
        np.array([[c, -s, 0, 0], [s, c, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]], float),
        np.array([[c, s, 0, 0], [-s, c, 0, 0], [0, 0, -1, 0], [0, 0, 0, 1]], float),
    ]
    rows = [[(0, 50)] * 2, [(math.pi / 2, 50), (0, 50), (0, 50)], [(math.pi / 2, 50), (0, 50), (0, 50)]]
    tips, k = [], 0
    for b, dh in zip(bases, rows):
        t = b.copy()
        for alpha, a in dh:
            th = q[k]
            k += 1
            rz = np.array([[math.cos(th), -math.sin(th), 0, 0], [math.sin(th), math.cos(th), 0, 0], [0, 0, 1, 0], [0, 0, 0, 1]])
            tx = np.eye(4)
            tx[0, 3] = a
            rx = np.array([[1, 0, 0, 0], [0, math.cos(alpha), -math.sin(alpha), 0], [0, math.sin(alpha), math.cos(alpha), 0], [0, 0, 0, 1]])
            t = t @ rz @ tx @ rx
        tips.append(t[:3, 3])
    return np.array(tips)


def test_hand_from_robot_description(tmp_path):
    cfg = tmp_path / "rd.yaml"
    cfg.write_text(config_text())
    h = Harness()
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    pub = h.node.create_publisher(String, "/robot_description", latched)
    pub.publish(String(data=URDF.read_text()))
    p = NodeProcess(cfg)
    try:
        h.wait_matched()
        assert "waiting for the hand's URDF on /robot_description" in p.output()
        q = [0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7]
        h.send_contacts([(f"finger{f}", n - 1, 1.0, HandContact.HARD_FINGER, 0.0)
                         for f, n in ((0, 2), (1, 3), (2, 3))])
        s = h.send_joints(JOINTS, q)
        assert s.status == GraspState.OK, s.status_message
        assert list(s.joint_positions) == pytest.approx(q, abs=1e-15)
        assert s.header.frame_id == PALM
        points = np.array([[v.x, v.y, v.z] for v in s.contact_points])
        np.testing.assert_allclose(points, fingertips_mm(q) * 1e-3, atol=1e-12)
        assert "hand `three_fingered`" in p.output()
    finally:
        h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def test_no_robot_description_is_a_clear_error(tmp_path):
    cfg = tmp_path / "rd_timeout.yaml"
    cfg.write_text(config_text().replace("timeout_s: 20", "timeout_s: 1", 1)
                   .replace("robot_description:\n", "robot_description:\n  topic: /no_robot_here\n", 1))
    p = NodeProcess(cfg)
    p.proc.wait(30)
    assert p.proc.returncode != 0
    assert "no URDF on /no_robot_here" in p.output()


def test_record_with_robot_description(tmp_path):
    """`--record` with `hand: robot_description`: a valid MCAP with the URDF, the
    inputs and the outputs, read by the Python mcap readers; replay builds the same
    hand from the recorded URDF and gives the same GraspStates."""
    cfg = tmp_path / "rd.yaml"
    cfg.write_text(config_text())
    path = tmp_path / "rd.mcap"
    h = Harness()
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    pub = h.node.create_publisher(String, "/robot_description", latched)
    urdf = URDF.read_text()
    pub.publish(String(data=urdf))
    p = NodeProcess(cfg, extra=("--record", str(path)))
    sent = []
    try:
        h.wait_matched()
        h.send_contacts([(f"finger{f}", n - 1, 1.0, HandContact.HARD_FINGER, 0.0)
                         for f, n in ((0, 2), (1, 3), (2, 3))])
        for k in range(5):
            q = [0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7 + 0.01 * k]
            s = h.send_joints(JOINTS, q)
            assert s.status == GraspState.OK, s.status_message
            sent.append((s.header.stamp.sec, q))
    finally:
        h.destroy()
        code = p.stop()
    assert code == 0, p.output()
    assert "recording closed" in p.output(), p.output()

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        assert reader.get_header().profile == "ros2"
        summary = reader.get_summary()
        assert summary is not None and summary.statistics.message_count > 0
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
        msgs = [(c.topic, sch.name, d) for sch, c, _, d in reader.iter_decoded_messages()]
    g = meta["graspkit"]
    assert g["hand"] == "robot_description" and g["hand_name"] == "three_fingered"
    assert g["hand_joints"] == "8" and g["joint_names"] == ",".join(JOINTS)
    by_topic = {}
    for topic, schema, m in msgs:
        by_topic.setdefault((topic, schema), []).append(m)
    assert [m.data for m in by_topic[("/robot_description", "std_msgs/msg/String")]] == [urdf]
    assert by_topic[("/grasp/contacts", "graspkit_msgs/msg/HandContactArray")]
    recorded_js = {m.header.stamp.sec: list(m.position)
                   for m in by_topic[("/joint_states", "sensor_msgs/msg/JointState")]}
    for sec, q in sent:
        assert recorded_js[sec] == q
    states = {m.header.stamp.sec: m for m in by_topic[("/grasp/state", "graspkit_msgs/msg/GraspState")]}
    assert all(states[sec].status == GraspState.OK for sec, _ in sent)
    assert by_topic[("/diagnostics", "diagnostic_msgs/msg/DiagnosticArray")]

    # Replay (the config recorded in the file) builds the hand from the recorded URDF.
    out = tmp_path / "replay.mcap"
    r = subprocess.run([os.environ["GRASPKIT_BIN"], "replay", str(path), "--out", str(out), "--json"],
                       capture_output=True, text=True, timeout=120)
    assert r.returncode == 0, r.stderr
    summary = json.loads(r.stdout)
    assert summary["inputs"]["/joint_states"] >= len(sent)
    with open(out, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        replayed = {d.header.stamp.sec: d for _, c, _, d in reader.iter_decoded_messages()
                    if c.topic == "/grasp/state"}
    for sec, _ in sent:
        a, b = states[sec], replayed[sec]
        assert b.status == GraspState.OK
        assert list(a.grasp_matrix) == list(b.grasp_matrix)
        assert [(p.x, p.y, p.z) for p in a.contact_points] == [(p.x, p.y, p.z) for p in b.contact_points]
