"""Frames: inputs stamped in another frame than the hand's are transformed with TF
(/tf_static and /tf, tf2_msgs/TFMessage, published from rclpy as tf2's broadcasters
do), or refused with INVALID_INPUT and a diagnostic naming the frame; never used as if
in the hand frame."""

import math

import numpy as np
from geometry_msgs.msg import TransformStamped, WrenchStamped
from graspkit_msgs.msg import GraspState
from rclpy.qos import DurabilityPolicy, HistoryPolicy, QoSProfile, ReliabilityPolicy
from tf2_msgs.msg import TFMessage

from conftest import JOINT_NAMES, TRIPOD, Harness, NodeProcess, contact_array
from test_node import object_wrench_of

YAW = math.radians(30.0)
# The object frame in the hand frame: 30° about z, then 45° about x; origin (0.01, -0.02, 0.12) m.
R_Z = np.array([[math.cos(YAW), -math.sin(YAW), 0], [math.sin(YAW), math.cos(YAW), 0], [0, 0, 1]])
R_X = np.array([[1, 0, 0], [0, math.cos(math.pi / 4), -math.sin(math.pi / 4)],
                [0, math.sin(math.pi / 4), math.cos(math.pi / 4)]])
R_HO = R_Z @ R_X
P_HO = np.array([0.01, -0.02, 0.12])


def quaternion(r):
    """(x, y, z, w) of a rotation matrix (r[2,2] > -1 here)."""
    w = math.sqrt(max(0.0, 1 + r[0, 0] + r[1, 1] + r[2, 2])) / 2
    return ((r[2, 1] - r[1, 2]) / (4 * w), (r[0, 2] - r[2, 0]) / (4 * w), (r[1, 0] - r[0, 1]) / (4 * w), w)


def transform(parent, child, r, p, sec=0):
    t = TransformStamped()
    t.header.frame_id, t.child_frame_id = parent, child
    t.header.stamp.sec = sec
    t.transform.translation.x, t.transform.translation.y, t.transform.translation.z = [float(v) for v in p]
    q = t.transform.rotation
    q.x, q.y, q.z, q.w = quaternion(r)
    return t


def wrench(frame, w):
    msg = WrenchStamped()
    msg.header.frame_id = frame
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = [float(v) for v in w]
    return msg


def test_inputs_in_other_frames_are_transformed_or_refused(tmp_path, tripod_reference):
    from test_record import TIMING_FIELDS, as_ros_dict, assert_same, decoded, replay_json, strip_slots

    rec = tmp_path / "frames.mcap"
    node = NodeProcess(extra=("--record", str(rec)))
    h = Harness()
    try:
        static_qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE,
                                durability=DurabilityPolicy.TRANSIENT_LOCAL, history=HistoryPolicy.KEEP_LAST)
        tf_static = h.node.create_publisher(TFMessage, "/tf_static", static_qos)
        tf = h.node.create_publisher(TFMessage, "/tf", QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE))
        # The tree: world → hand (static), hand → object (static), world → table (/tf).
        tf_static.publish(TFMessage(transforms=[
            transform("world", "hand", np.eye(3), [0.5, 0.0, 0.8]),
            transform("hand", "object", R_HO, P_HO),
        ]))
        h.wait_matched()
        h.spin_until(lambda: tf_static.get_subscription_count() > 0 and tf.get_subscription_count() > 0,
                     what="the node's /tf and /tf_static subscriptions")
        # /tf_static's history reaches a late subscriber after discovery.
        h.wait_diagnostics(lambda v: int(v.get("tf_frames", 0)) >= 2, "tf_frames >= 2 in /diagnostics")
        h.send_contacts(TRIPOD)
        s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
        assert s.status == GraspState.OK and s.header.frame_id == "hand", s.status_message

        # A load in the hand frame, then the same load expressed in the object frame
        # (force and torque about the object centre, rotated): the same balance.
        w_hand = np.array([0.2, -0.1, -1.47, 0.004, -0.002, 0.001])
        w_obj = np.concatenate([R_HO.T @ w_hand[:3], R_HO.T @ w_hand[3:]])
        s = h.exchange(h.wrench_pub, wrench("hand", w_hand))
        assert s.status == GraspState.OK, s.status_message
        np.testing.assert_allclose(object_wrench_of(h, s), -w_hand, atol=1e-6)
        h.exchange(h.wrench_pub, wrench("hand", [0.0] * 6))
        s = h.exchange(h.wrench_pub, wrench("object", w_obj))
        assert s.status == GraspState.OK, s.status_message
        np.testing.assert_allclose(object_wrench_of(h, s), -w_hand, atol=1e-6)
        # Gravity in the world frame (world and hand axes agree here): −m g along z.
        s = h.exchange(h.wrench_pub, wrench("world", [0.0, 0.0, -1.47, 0.0, 0.0, 0.0]))
        np.testing.assert_allclose(object_wrench_of(h, s)[:3], [0.0, 0.0, 1.47], atol=1e-6)

        # An unknown frame: refused, the load in force is kept, the frame is named.
        s = h.exchange(h.wrench_pub, wrench("camera_link", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0]))
        assert s.status == GraspState.INVALID_INPUT
        assert "`camera_link`" in s.status_message and "`hand`" in s.status_message, s.status_message
        _, d = h.wait_diagnostics(lambda v: int(v.get("rejected_unknown_frame", 0)) >= 1, "rejected_unknown_frame")
        assert "camera_link" in d["last_rejection"], d
        assert d["hand_frame"] == "hand" and int(d["tf_frames"]) >= 2, d
        s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
        np.testing.assert_allclose(object_wrench_of(h, s)[:3], [0.0, 0.0, 1.47], atol=1e-6)

        # A dynamic transform (/tf) from "table": a stamp inside its samples is
        # interpolated; with a stamp far outside them the load is refused.
        tf.publish(TFMessage(transforms=[transform("hand", "table", np.eye(3), [0, 0, 0], sec=2000),
                                         transform("hand", "table", R_Z, [0, 0, 0], sec=2010)]))
        # Halfway between the samples: turned by half the angle.
        msg = wrench("table", [1.0, 0.0, 0.0, 0.0, 0.0, 0.0])
        msg.header.stamp.sec = 2005
        n = len(h.states)
        end_state = None
        for _ in range(50):
            h.wrench_pub.publish(msg)
            h.spin_until(lambda: len(h.states) > n, what="state after a /tf-framed load")
            end_state = h.states[-1]
            if end_state.status == GraspState.OK:
                break
            n = len(h.states)
        assert end_state.status == GraspState.OK, end_state.status_message
        half = YAW / 2
        np.testing.assert_allclose(object_wrench_of(h, end_state)[:3], [-math.cos(half), -math.sin(half), 0.0], atol=1e-6)
        msg.header.stamp.sec = 3000
        n = len(h.states)
        h.wrench_pub.publish(msg)
        h.spin_until(lambda: any(s.status == GraspState.INVALID_INPUT and "`table`" in s.status_message
                                 for s in h.states[n:]), what="a load stamped outside /tf's samples refused")

        # The object centre of a contact set, given in the object frame: its origin.
        s = h.exchange(h.contacts_pub, contact_array(TRIPOD, center=[0.0, 0.0, 0.0], frame="object"))
        assert s.status in (GraspState.OK, GraspState.FORCE_INFEASIBLE), s.status_message
        oc = s.object_center
        np.testing.assert_allclose([oc.x, oc.y, oc.z], P_HO, atol=1e-12)
    finally:
        h.destroy()
        assert node.stop() == 0, node.output()

    # The recording holds /tf and /tf_static; its replay transforms the same way.
    msgs = decoded(rec)
    topics = {t for t, *_ in msgs}
    assert {"/tf", "/tf_static"} <= topics, topics
    out = tmp_path / "replay.mcap"
    summary = replay_json(rec, "--out", out)
    assert summary["inputs"]["/tf_static"] >= 1 and summary["inputs"]["/tf"] >= 1, summary
    node_states = [strip_slots(as_ros_dict(m)) for t, *_, m in msgs if t == "/grasp/state"]
    replayed = [strip_slots(as_ros_dict(m)) for t, *_, m in decoded(out) if t == "/grasp/state"]
    assert len(replayed) == len(node_states)
    for k, (a, b) in enumerate(zip(node_states[1:], replayed[1:]), 1):
        assert_same(a, b, skip=TIMING_FIELDS, path=f"GraspState {k}")
