"""The node's request/response services from rclpy clients: ~/analyze gives the
GraspState the topics would give for the same inputs and leaves the streaming state
alone; ~/plan_grasps plans grasps around an object with the node's hand, ranked,
deterministic for a seed, while the streaming analysis goes on; bad requests are
answered, not crashed."""

import re

import numpy as np
import pytest
import rclpy
from geometry_msgs.msg import WrenchStamped
from graspkit_msgs.msg import GraspState, HandContact, HandContactArray
from graspkit_msgs.srv import Analyze, PlanGrasps
from sensor_msgs.msg import JointState

from conftest import JOINT_NAMES, TRIPOD, Harness, NodeProcess
from test_record import TIMING_FIELDS, as_ros_dict, assert_same, strip_slots

NODE = "/graspkit"


def call(h, client, request, what, timeout=60.0):
    assert client.wait_for_service(timeout_sec=10.0), f"{what} service not found"
    future = client.call_async(request)
    h.spin_until(future.done, timeout=timeout, what=what)
    return future.result()


def contacts_msg(contacts):
    msg = HandContactArray()
    msg.header.frame_id = "hand"
    for finger, link, alpha, kind, mu in contacts:
        c = HandContact()
        c.finger, c.link, c.alpha, c.type, c.friction = finger, link, float(alpha), kind, float(mu)
        msg.contacts.append(c)
    return msg


def analyze_request(q, contacts, w=None, stamp=5000):
    r = Analyze.Request()
    r.joint_state = JointState(name=list(JOINT_NAMES), position=[float(v) for v in q])
    r.joint_state.header.stamp.sec = stamp
    r.contacts = contacts_msg(contacts)
    if w is not None:
        r.has_wrench = True
        r.wrench = WrenchStamped()
        r.wrench.header.frame_id = "hand"
        f, t = r.wrench.wrench.force, r.wrench.wrench.torque
        f.x, f.y, f.z, t.x, t.y, t.z = [float(v) for v in w]
    return r


def comparable(s):
    d = strip_slots(as_ros_dict(s))
    d.pop("header")
    return d


def test_analyze_on_demand_matches_the_stream_and_leaves_it_alone(harness, tripod_reference):
    h = harness
    q = tripod_reference["q"]
    w = [0.2, -0.1, -1.47, 0.004, -0.002, 0.001]
    client = h.node.create_client(Analyze, f"{NODE}/analyze")
    got = call(h, client, analyze_request(q, TRIPOD, w), "~/analyze").state
    assert got.status == GraspState.OK, got.status_message
    assert got.forces_status == GraspState.FORCES_OPTIMAL and got.forces_age_s == 0.0
    assert got.ferrari_canny_age_s == 0.0 and got.ferrari_canny > 0.0
    assert (got.header.stamp.sec, got.header.frame_id) == (5000, "hand")
    # The same inputs through the topics: the same analysis.
    h.send_contacts(TRIPOD)
    from test_node import send_wrench
    send_wrench(h, w)
    # ε of the stream is rate-limited: wait for an update that evaluated it.
    s = h.send_joints(JOINT_NAMES, q)
    for _ in range(50):
        if s.ferrari_canny_age_s == 0.0 and s.forces_age_s == 0.0:
            break
        s = h.send_joints(JOINT_NAMES, q)
    # The stream re-solves the force problem warm from its previous optimum, the
    # service solves it afresh: the optimum agrees to round-off, and the status names
    # the solver that answered each (the warm active set, the dense method, clarabel).
    forces = {"contact_forces", "contact_moments", "friction_margin"}
    skip = TIMING_FIELDS | forces | {"ferrari_canny_age_s", "status_message"}
    assert_same(comparable(s), comparable(got), skip=skip)
    solved_by = re.compile(r"^forces solved by (active_set|dense_ipm|clarabel)$")
    assert solved_by.match(s.status_message), s.status_message
    assert solved_by.match(got.status_message), got.status_message
    a, b = comparable(s), comparable(got)
    for k in sorted(forces):
        x = np.array([[v["x"], v["y"], v["z"]] for v in a[k]] if isinstance(a[k], list) else a[k])
        y = np.array([[v["x"], v["y"], v["z"]] for v in b[k]] if isinstance(b[k], list) else b[k])
        # Both optima certified to the solvers' tolerances: equal to 1e-6 of the
        # largest force, the agreement the fast path is held to against clarabel.
        assert x.shape == y.shape, (k, x, y)
        assert np.abs(x - y).max() <= 1e-6 * max(1.0, np.abs(y).max()), (k, x, y)
    # Another contact set on demand: the stream keeps its own.
    two = [c for c in TRIPOD if c[0] != "middle"]
    other = call(h, client, analyze_request(q, two), "~/analyze").state
    assert len(other.contacts) == 2
    s = h.send_joints(JOINT_NAMES, q)
    assert len(s.contacts) == 3 and s.status == GraspState.OK
    # Bad requests: answered with the reason, the node goes on.
    bad = analyze_request(q, [("pinky", 3, 1.0, HandContact.HARD_FINGER, 0.0)])
    r = call(h, client, bad, "~/analyze").state
    assert r.status == GraspState.INVALID_INPUT and "pinky" in r.status_message, r.status_message
    bad = analyze_request(q, TRIPOD, [float("nan")] + [0.0] * 5)
    r = call(h, client, bad, "~/analyze").state
    assert r.status == GraspState.INVALID_INPUT and "wrench" in r.status_message, r.status_message
    bad = analyze_request(q[:3], TRIPOD)
    bad.joint_state.position = bad.joint_state.position[:2]
    r = call(h, client, bad, "~/analyze").state
    assert r.status == GraspState.INVALID_INPUT, r.status_message
    s = h.send_joints(JOINT_NAMES, q)
    assert s.status == GraspState.OK and len(s.contacts) == 3


def test_plan_grasps_ranked_deterministic_and_streaming_goes_on(harness, tripod_reference):
    h = harness
    client = h.node.create_client(PlanGrasps, f"{NODE}/plan_grasps")
    req = PlanGrasps.Request(object="box:0.05,0.05,0.05", samples=12, metric="isotropy", seed=3, max_grasps=5)
    assert client.wait_for_service(timeout_sec=10.0)
    future = client.call_async(req)
    # The stream is answered while the plan runs.
    h.send_contacts(TRIPOD)
    s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == GraspState.OK
    h.spin_until(future.done, timeout=120.0, what="~/plan_grasps")
    r = future.result()
    assert r.success, r.message
    assert r.metric == "isotropy" and 1 <= len(r.grasps) <= 5, r.message
    scores = [g.score for g in r.grasps]
    assert scores == sorted(scores, reverse=True)
    for g in r.grasps:
        assert list(g.joint_names) == JOINT_NAMES and len(g.joint_positions) == 20
        assert len(g.contacts) >= 2 and len(g.object_points) == len(g.contacts)
        assert g.score == g.isotropy_index
        # Contact points on the cube's surface (m), within the planner's contact
        # tolerance (0.05 mm).
        for p in g.object_points:
            assert max(abs(p.x), abs(p.y), abs(p.z)) == pytest.approx(0.025, abs=1e-7)
        q = g.hand_pose.orientation
        assert np.linalg.norm([q.x, q.y, q.z, q.w]) == pytest.approx(1.0, abs=1e-12)
    again = call(h, client, req, "~/plan_grasps again", timeout=120.0)
    assert [list(g.joint_positions) for g in again.grasps] == [list(g.joint_positions) for g in r.grasps]
    assert [g.score for g in again.grasps] == scores
    # Bad requests.
    for bad, word in [
        (PlanGrasps.Request(object="sphere:0.035", metric="fastest"), "metric"),
        (PlanGrasps.Request(object="sphere:0.035", samples=20000), "samples"),
        (PlanGrasps.Request(object="teapot"), "object"),
        (PlanGrasps.Request(object="sphere:-1"), "object"),
    ]:
        r = call(h, client, bad, "~/plan_grasps (bad)")
        assert not r.success and word in r.message, (word, r.message)
