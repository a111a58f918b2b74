"""ROS 2 parameters of `graspkit node`, through the standard rcl_interfaces services
(what `ros2 param` uses) from rclpy's AsyncParameterClient: list, get, describe, set;
the effect of a change on the published GraspState; bad values refused with a reason
naming the parameter while the node keeps running; and with --record, the change as
an rcl_interfaces/msg/ParameterEvent in the recording (decoded with mcap-ros2-support)
and a replay that reproduces the node's outputs after it."""

import time

import numpy as np
import pytest
import rclpy
from rcl_interfaces.msg import ParameterEvent, ParameterType
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rclpy.parameter import Parameter
from rclpy.parameter_client import AsyncParameterClient

from conftest import JOINT_NAMES, TRIPOD, Harness, NodeProcess
from test_record import TIMING_FIELDS, as_ros_dict, assert_same, decoded, replay_json, strip_slots

NODE = "/graspkit"
OURS = {
    "max_rate_hz", "mu", "forces.optimize", "forces.objective", "forces.fmin",
    "forces.fmax", "forces.torsional_coefficient", "forces.max_rate_hz",
    "ferrari_canny.rate_hz", "ferrari_canny.edges", "markers", "markers_rate_hz",
    "max_contacts", "diagnostics_period_s",
}


def call(h, future, what):
    h.spin_until(future.done, what=what)
    return future.result()


def client(h):
    c = AsyncParameterClient(h.node, NODE)
    assert c.wait_for_services(timeout_sec=10.0), "parameter services of /graspkit not found"
    return c


def set_params(h, c, params):
    return call(h, c.set_parameters(params), "SetParameters response").results


def wait_state(h, pred, what, start):
    """The first GraspState received since index `start` that satisfies `pred`."""
    h.spin_until(lambda: any(pred(s) for s in h.states[start:]), what=what)
    return next(s for s in h.states[start:] if pred(s))


def rclpy_spin(h, seconds):
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        rclpy.spin_once(h.node, timeout_sec=0.02)


def margin_of(s):
    """min over contacts of μ f_n − ‖f_t‖ from the published forces and normals."""
    m = np.inf
    for f, n, c in zip(s.contact_forces, s.contact_normals, s.contacts):
        f = np.array([f.x, f.y, f.z])
        n = np.array([n.x, n.y, n.z])
        fn = f @ n
        m = min(m, c.friction * fn - np.linalg.norm(f - fn * n))
    return m


def test_parameters_through_the_services(harness, node_process, tripod_reference):
    h = harness
    c = client(h)
    events = []
    qos = QoSProfile(depth=100, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
    h.node.create_subscription(ParameterEvent, "/parameter_events", events.append, qos)
    names = set(call(h, c.list_parameters(), "ListParameters").result.names)
    assert OURS <= names, OURS - names
    values = call(h, c.get_parameters(["mu", "forces.objective", "ferrari_canny.edges"]), "GetParameters").values
    assert values[0].type == ParameterType.PARAMETER_DOUBLE and values[0].double_value == 0.5
    assert values[1].type == ParameterType.PARAMETER_STRING and values[1].string_value == "margin"
    assert values[2].type == ParameterType.PARAMETER_INTEGER and values[2].integer_value == 8
    described = call(h, c.describe_parameters(["mu", "markers"]), "DescribeParameters").descriptors
    assert [d.name for d in described] == ["mu", "markers"]
    assert [d.type for d in described] == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_BOOL]
    # Descriptions, constraints and ranges (served by the node, as rclcpp's).
    d = {x.name: x for x in call(h, c.describe_parameters(
        ["ferrari_canny.edges", "mu", "diagnostics_period_s", "use_sim_time", "nope"]), "DescribeParameters").descriptors}
    e = d["ferrari_canny.edges"]
    assert e.description.startswith("friction-cone edges") and not e.read_only, e
    assert [(r.from_value, r.to_value, r.step) for r in e.integer_range] == [(3, 1000, 1)]
    assert ">= 0" in d["mu"].additional_constraints and not d["mu"].floating_point_range
    assert [(r.from_value, r.to_value) for r in d["diagnostics_period_s"].floating_point_range] == [(0.01, 3600.0)]
    assert d["use_sim_time"].type == ParameterType.PARAMETER_BOOL
    assert d["nope"].type == ParameterType.PARAMETER_NOT_SET
    types = call(h, c.get_parameter_types(["mu", "nope"]), "GetParameterTypes").types
    assert list(types) == [ParameterType.PARAMETER_DOUBLE, ParameterType.PARAMETER_NOT_SET]
    forces = call(h, c.list_parameters(["forces"], 1), "ListParameters").result
    assert forces.names and all(n.startswith("forces.") for n in forces.names), forces
    assert list(forces.prefixes) == ["forces"]

    h.send_contacts(TRIPOD)
    before = h.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert before.status == before.OK and before.forces_status == before.FORCES_OPTIMAL
    assert [k.friction for k in before.contacts] == [0.5] * 3
    assert before.friction_margin == pytest.approx(margin_of(before), abs=1e-9)

    # μ 0.5 → 1.0: an update at once, with the new friction and a larger margin.
    n = len(h.states)
    results = set_params(h, c, [Parameter("mu", Parameter.Type.DOUBLE, 1.0)])
    assert results[0].successful, results[0].reason
    after = wait_state(h, lambda s: [k.friction for k in s.contacts] == [1.0] * 3, "GraspState with μ = 1", n)
    assert after.forces_status == after.FORCES_OPTIMAL and after.forces_age_s == 0.0
    assert after.friction_margin == pytest.approx(margin_of(after), abs=1e-9)
    assert after.friction_margin > before.friction_margin + 1.0
    assert list(after.grasp_matrix) == list(before.grasp_matrix)
    # ros2-client announces the change on /parameter_events.
    def announced():
        return any(
            e.node == NODE and any(p.name == "mu" and p.value.double_value == 1.0 for p in e.changed_parameters)
            for e in events
        )
    h.spin_until(announced, what="ParameterEvent for mu on /parameter_events")
    _, values = h.wait_diagnostics(lambda v: int(v.get("parameter_changes", 0)) >= 1, "parameter_changes in /diagnostics")
    # Later joint states keep it.
    s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert [k.friction for k in s.contacts] == [1.0] * 3
    assert s.friction_margin == pytest.approx(after.friction_margin, rel=1e-9)

    # Bad values: refused with a reason naming the parameter; nothing changes.
    for p, words in [
        (Parameter("mu", Parameter.Type.DOUBLE, -0.2), ["mu", "≥ 0"]),
        (Parameter("mu", Parameter.Type.INTEGER, 1), ["mu"]),
        (Parameter("friction", Parameter.Type.DOUBLE, 0.8), ["friction", "renamed to `mu`"]),
        (Parameter("forces.fmin", Parameter.Type.DOUBLE, 40.0), ["forces.fmin", "forces.fmax = 30"]),
        (Parameter("forces.objective", Parameter.Type.STRING, "fastest"), ["forces.objective", "margin"]),
        (Parameter("ferrari_canny.edges", Parameter.Type.INTEGER, 2), ["ferrari_canny.edges", "3"]),
        (Parameter("markers_rate_hz", Parameter.Type.DOUBLE, -1.0), ["markers_rate_hz", "at least 1e-6 Hz"]),
        (Parameter("max_contacts", Parameter.Type.INTEGER, 0), ["max_contacts", "between 1 and 1000"]),
        (Parameter("stiffness.contact", Parameter.Type.DOUBLE, 10.0), ["stiffness.contact"]),
    ]:
        r = set_params(h, c, [p])[0]
        assert not r.successful, p.name
        for w in words:
            assert w in r.reason, (p.name, r.reason)
    # Atomically: one bad value, nothing applied.
    r = call(h, c.set_parameters_atomically([
        Parameter("mu", Parameter.Type.DOUBLE, 0.7),
        Parameter("markers", Parameter.Type.INTEGER, 1),
    ]), "SetParametersAtomically").result
    assert not r.successful and "markers" in r.reason, r
    values = call(h, c.get_parameters(["mu", "forces.fmin"]), "GetParameters").values
    assert values[0].double_value == 1.0 and values[1].double_value == 1.0
    assert node_process.alive()
    s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == s.OK and [k.friction for k in s.contacts] == [1.0] * 3

    # Markers off, then on again.
    assert set_params(h, c, [Parameter("markers", Parameter.Type.BOOL, False)])[0].successful
    h.spin_until(lambda: call(h, c.get_parameters(["markers"]), "GetParameters").values[0].bool_value is False,
                 what="markers = false")
    time.sleep(0.2)
    rclpy_spin(h, 0.3)
    quiet = [h.send_joints(JOINT_NAMES, tripod_reference["q"]) for _ in range(3)]
    rclpy_spin(h, 0.5)
    stamps = {(m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec) for m in h.markers if m.markers}
    assert not any((s.header.stamp.sec, s.header.stamp.nanosec) in stamps for s in quiet), "markers while off"
    assert set_params(h, c, [Parameter("markers", Parameter.Type.BOOL, True)])[0].successful
    rclpy_spin(h, 0.3)
    s = h.send_joints(JOINT_NAMES, tripod_reference["q"])
    key = (s.header.stamp.sec, s.header.stamp.nanosec)
    h.spin_until(
        lambda: any(m.markers and (m.markers[0].header.stamp.sec, m.markers[0].header.stamp.nanosec) == key for m in h.markers),
        what="markers again",
    )

    # The force rate limit: from a solve per update (node_test.yaml) to 0.2 Hz,
    # then forces are carried with their age between solves.
    n = len(h.states)
    assert set_params(h, c, [Parameter("forces.max_rate_hz", Parameter.Type.DOUBLE, 0.2)])[0].successful
    wait_state(h, lambda s: s.header.stamp.sec > 10**6, "update after the rate change", n)
    aged = [h.send_joints(JOINT_NAMES, tripod_reference["q"]) for _ in range(3)]
    assert all(s.forces_age_s > 0.0 for s in aged), [s.forces_age_s for s in aged]
    # A new objective gives a new problem: solved at once whatever the rate limit.
    n = len(h.states)
    assert set_params(h, c, [Parameter("forces.objective", Parameter.Type.STRING, "min_normal")])[0].successful
    s = wait_state(h, lambda s: s.header.stamp.sec > 10**6, "update after the objective change", n)
    assert s.forces_age_s == 0.0
    assert s.forces_status == s.FORCES_OPTIMAL
    # Minimum normal forces: the sum of normal forces drops below the margin optimum's.
    total = lambda s: sum(
        np.dot([f.x, f.y, f.z], [n.x, n.y, n.z]) for f, n in zip(s.contact_forces, s.contact_normals)
    )
    assert total(s) < total(after) - 1e-3


def test_parameter_change_is_recorded_and_replayed(tmp_path, tripod_reference):
    path = tmp_path / "params.mcap"
    node = NodeProcess(extra=("--record", str(path)))
    h = Harness()
    q = np.array(tripod_reference["q"], float)
    try:
        h.wait_matched()
        c = client(h)
        h.send_contacts(TRIPOD)
        for k in range(4):
            h.send_joints(JOINT_NAMES, q + 0.01 * k)
        results = set_params(h, c, [
            Parameter("mu", Parameter.Type.DOUBLE, 0.8),
            Parameter("forces.fmin", Parameter.Type.DOUBLE, 2.0),
        ])
        assert all(r.successful for r in results), [r.reason for r in results]
        refused = set_params(h, c, [Parameter("mu", Parameter.Type.DOUBLE, -1.0)])
        assert not refused[0].successful
        wait_state(h, lambda s: s.contacts and s.contacts[0].friction == 0.8, "GraspState with μ = 0.8", 0)
        after = [h.send_joints(JOINT_NAMES, q + 0.01 * k) for k in range(4)]
        assert all(s.contacts[0].friction == 0.8 and s.friction_margin > 0 for s in after)
    finally:
        h.destroy()
        code = node.stop()
    assert code == 0, node.output()

    msgs = decoded(path)
    events = [(log, m) for t, schema, log, pub, m in msgs if t == "/parameter_events"]
    assert len(events) == 1, "one event for the one accepted request (the refused one is not recorded)"
    assert {schema for t, schema, *_ in msgs if t == "/parameter_events"} == {"rcl_interfaces/msg/ParameterEvent"}
    log, ev = events[0]
    assert ev.node == NODE
    changed = {p.name: p.value for p in ev.changed_parameters}
    assert set(changed) == {"mu", "forces.fmin"}
    assert changed["mu"].type == ParameterType.PARAMETER_DOUBLE and changed["mu"].double_value == 0.8
    assert changed["forces.fmin"].double_value == 2.0
    assert ev.stamp.sec * 10**9 + ev.stamp.nanosec == log
    # The recorded states: μ 0.5 before the event, 0.8 from the event on.
    states = [(lg, m) for t, _, lg, _, m in msgs if t == "/grasp/state" and m.contacts]
    assert all(m.contacts[0].friction == (0.8 if lg >= log else 0.5) for lg, m in states)

    out = tmp_path / "replay.mcap"
    summary = replay_json(path, "--out", out)
    assert summary["parameter_changes"] == 2 and summary["parameters_refused"] == 0
    assert summary["inputs"]["/parameter_events"] == 1
    node_states = [strip_slots(as_ros_dict(m)) for t, *_, m in msgs if t == "/grasp/state"]
    replayed = [strip_slots(as_ros_dict(m)) for t, *_, m in decoded(out) if t == "/grasp/state"]
    assert len(replayed) == len(node_states)
    # [0] is the start-up update: the node's at its start, the replay's at the
    # first recorded input. Every later one is an answer to a recorded input.
    for k, (a, b) in enumerate(zip(node_states[1:], replayed[1:]), 1):
        assert_same(a, b, skip=TIMING_FIELDS, path=f"GraspState {k}")
    assert sum(1 for s in replayed if s["contacts"] and s["contacts"][0]["friction"] == 0.8) >= 5
    # The replay's output carries the event too, so it replays again the same way.
    again = replay_json(out)
    assert again["parameter_changes"] == 2


def test_analysis_rate_limit_changes_at_run_time(harness, tripod_reference):
    """max_rate_hz 0 (node_test.yaml) → 2: a burst of joint states is coalesced and the
    last one is analysed at its slot (the node's slot timer follows the parameter)."""
    h = harness
    c = client(h)
    h.send_contacts(TRIPOD)
    h.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert set_params(h, c, [Parameter("max_rate_hz", Parameter.Type.DOUBLE, 2.0)])[0].successful
    rclpy_spin(h, 0.6)
    from sensor_msgs.msg import JointState
    q = np.array(tripod_reference["q"], float)
    stamps = []
    for k in range(10):
        msg = JointState()
        msg.name = JOINT_NAMES
        msg.position = [float(v) for v in q + 0.001 * k]
        msg.header.stamp.sec = 500000 + k
        h.js_pub.publish(msg)
        stamps.append(msg.header.stamp.sec)
    # The first is analysed at once, the rest coalesced into one update at the next
    # slot (0.5 s later), with no further input. (Best effort: a few may be lost.)
    burst = lambda: {s.header.stamp.sec for s in h.states} & set(stamps)
    h.spin_until(lambda: len(burst()) >= 2, timeout=3.0,
                 what="the coalesced joint states analysed at their slot")
    first, second = sorted(burst())[:2]
    assert second > first
    answered = {s.header.stamp.sec for s in h.states} & set(stamps)
    assert len(answered) < len(stamps), "a burst of 10 inputs at ≤ 2 Hz is coalesced"
    _, values = h.wait_diagnostics(lambda v: int(v["coalesced_updates"]) > 0, "coalesced_updates > 0")
