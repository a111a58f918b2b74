"""rclpy test of the grippers of config/hands/ (parallel jaw, Robotiq 2F-85-style
four-bar, Allegro-style hand) through `hand: robot_description`: each URDF published
latched, the node builds the hand with its mimic couplings, a joint state naming only
the actuated joints drives the whole hand, and a joint state whose mimic joint
disagrees with its leader is answered with INVALID_INPUT."""

import math

import numpy as np
import pytest
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from std_msgs.msg import String

from conftest import CONFIG, ROOT, Harness, NodeProcess
from graspkit_msgs.msg import GraspState, HandContact

HANDS = ROOT / "config" / "hands"
JAW_Z = 0.0584 + 0.04525


def config_text(palm, tips, radius):
    text = CONFIG.read_text()
    tip_lines = "".join(f"    - {{link: {link}, name: {name}}}\n" for link, name in tips)
    for old, new in [
        ("\nhand: paradigmatic\n",
         f"\nhand: robot_description\nrobot_description:\n  timeout_s: 20\n  palm: {palm}\n"
         f"  link_radius: {radius}\n  tips:\n{tip_lines}"),
        ("\nsynergies:\n  santello: 4\n", "\n"),
        ("\nposture: santello_mean\n", "\n"),
        ("\nframe_id: hand\n", "\n"),
    ]:
        assert old in text, old
        text = text.replace(old, new)
    start = text.index("\ngazebo:")
    end = text.index("\nmu:")
    return text[:start] + text[end:]


def run_node(tmp_path, urdf, palm, tips, radius, body):
    cfg = tmp_path / "grip.yaml"
    cfg.write_text(config_text(palm, tips, radius))
    h = Harness()
    latched = QoSProfile(depth=1, reliability=ReliabilityPolicy.RELIABLE,
                         durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
    pub = h.node.create_publisher(String, "/robot_description", latched)
    pub.publish(String(data=(HANDS / urdf).read_text()))
    p = NodeProcess(cfg)
    try:
        h.wait_matched()
        body(h)
    finally:
        h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def test_parallel_jaw_from_robot_description(tmp_path):
    def body(h):
        h.send_contacts([("left", 0, 1.0, HandContact.SOFT_FINGER, 0.0),
                         ("right", 0, 1.0, HandContact.SOFT_FINGER, 0.0)])
        s = h.send_joints(["finger_joint1"], [0.025])
        assert s.status == GraspState.OK, s.status_message
        assert list(s.joint_positions) == pytest.approx([0.025, 0.025], abs=1e-15)
        points = np.array([[v.x, v.y, v.z] for v in s.contact_points])
        np.testing.assert_allclose(points, [[0, 0.025, JAW_Z], [0, -0.025, JAW_Z]], atol=1e-12)
        # Both fingers given, consistent within the tolerance: accepted.
        s = h.send_joints(["finger_joint1", "finger_joint2"], [0.02, 0.02 + 5e-5])
        assert s.status == GraspState.OK, s.status_message
        assert list(s.joint_positions) == pytest.approx([0.02, 0.02], abs=1e-15)
        # A mimic joint 1 mm off its leader: refused, naming it.
        s = h.send_joints(["finger_joint1", "finger_joint2"], [0.02, 0.021])
        assert s.status == GraspState.INVALID_INPUT
        assert "finger_joint2" in s.status_message and "mimic" in s.status_message
    run_node(tmp_path, "parallel_jaw.urdf", "hand",
             [("leftfinger_tip", "left"), ("rightfinger_tip", "right")], 0.002, body)


def test_robotiq_from_robot_description(tmp_path):
    def body(h):
        h.send_contacts([("left", 1, 1.0, HandContact.HARD_FINGER, 0.0),
                         ("right", 1, 1.0, HandContact.HARD_FINGER, 0.0),
                         ("left", 0, 0.5, HandContact.HARD_FINGER, 0.0)])
        s = h.send_joints(["robotiq_85_left_knuckle_joint"], [0.4])
        assert list(s.joint_positions) == pytest.approx([0.4, -0.4, -0.4, 0.4], abs=1e-15)
        assert s.status != GraspState.INVALID_INPUT, s.status_message
        # The pads mirror each other about x = 0.
        p = np.array([[v.x, v.y, v.z] for v in s.contact_points])
        assert abs(p[0][0] + p[1][0]) < 1e-4 and abs(p[0][2] - p[1][2]) < 1e-12
    run_node(tmp_path, "robotiq_2f85_style.urdf", "robotiq_85_base_link",
             [("robotiq_85_left_finger_tip_link", "left"), ("robotiq_85_right_finger_tip_link", "right")],
             0.006, body)


def test_allegro_from_robot_description(tmp_path):
    names = [f"joint_{j}.0" for j in range(16)]
    def body(h):
        h.send_contacts([(f, 3, 1.0, HandContact.SOFT_FINGER, 0.0)
                         for f in ("index", "middle", "ring", "thumb")])
        q = [0.0, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, 0.0, 0.6, 0.6, 0.6, 1.2, 0.5, 0.4, 0.4]
        s = h.send_joints(names, q)
        assert s.status != GraspState.INVALID_INPUT, s.status_message
        assert list(s.joint_positions) == pytest.approx(q, abs=1e-15)
        assert len(s.contact_points) == 4
        assert all(math.isfinite(v) for v in s.grasp_matrix)
    run_node(tmp_path, "allegro_style.urdf", "base_link",
             [("link_3.0_tip", "index"), ("link_7.0_tip", "middle"), ("link_11.0_tip", "ring"),
              ("link_15.0_tip", "thumb")], 0.012, body)
