"""rclpy test of the node's `robot_description` hand source: the URDF of the
three_fingered hand published latched (std_msgs/String, transient local, as
robot_state_publisher does) before the node starts; the node builds its hand from it
and analyses a fingertip grasp, whose contact points are the DH hand's fingertips in
metres."""

import math

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from conftest import CONFIG, ROOT, Harness, NodeProcess
from graspkit_msgs.msg import GraspState, HandContact
from sensor_msgs.msg import JointState

URDF = ROOT / "config" / "hands" / "three_fingered.urdf"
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
