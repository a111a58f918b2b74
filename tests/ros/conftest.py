"""Fixtures of the rclpy tests of `graspkit node`.

Run by tests/ros/node.rs (`cargo test --test ros`), which sets GRASPKIT_BIN (the
built binary), ROS_DOMAIN_ID (random per run) and
ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST.
Each test gets its own node process and its own rclpy node; discovery is awaited by
match counts, and each input is re-sent until the GraspState answering it (same
stamp) arrives, so no test relies on a sleep.
"""

import json
import math
import os
import pathlib
import signal
import subprocess
import time

import pytest
import rclpy
from rclpy.node import Node
from rclpy.qos import QoSProfile, ReliabilityPolicy, HistoryPolicy

from diagnostic_msgs.msg import DiagnosticArray
from geometry_msgs.msg import WrenchStamped
from graspkit_msgs.msg import GraspState, HandContact, HandContactArray
from sensor_msgs.msg import JointState
from visualization_msgs.msg import MarkerArray

HERE = pathlib.Path(__file__).resolve().parent
ROOT = HERE.parent.parent
CONFIG = HERE / "node_test.yaml"
FINGERS = ["thumb", "index", "middle", "ring", "little"]
JOINT_NAMES = [f"{f}_j{k}" for f in FINGERS for k in range(4)]
TIMEOUT = 10.0


def reference_dir():
    env = os.environ.get("GRASPKIT_REFERENCE")
    return pathlib.Path(env) if env else ROOT / "tests" / "data" / "syngrasp"


def load_reference(name):
    path = reference_dir() / f"{name}.expected.json"
    assert path.is_file(), f"reference case missing: {path}"
    return json.loads(path.read_text())


def all_floats(msg):
    """Every float of a GraspState, for the no-NaN checks."""
    out = [msg.object_center.x, msg.object_center.y, msg.object_center.z]
    out += list(msg.grasp_matrix) + list(msg.stiffness) + list(msg.joint_positions)
    out += list(msg.synergy_reference)
    for p in list(msg.contact_points) + list(msg.contact_normals) + list(msg.contact_forces):
        out += [p.x, p.y, p.z]
    out += [
        msg.min_singular_value_g, msg.isotropy_index, msg.manipulability_ellipsoid_volume,
        msg.dist_singular_configuration, msg.uniformity_of_transformation, msg.ferrari_canny,
        msg.friction_margin, msg.compute_time_us,
    ]
    out += [c.alpha for c in msg.contacts] + [c.friction for c in msg.contacts]
    return out


class NodeProcess:
    """The `graspkit node` under test."""

    def __init__(self, config=CONFIG, extra=()):
        binary = os.environ.get("GRASPKIT_BIN")
        assert binary, "GRASPKIT_BIN is not set (run through `cargo test --test ros node::`)"
        self.log_path = pathlib.Path(os.environ.get("TMPDIR", "/tmp")) / f"graspkit-node-{os.getpid()}-{time.monotonic_ns()}.log"
        self.log = open(self.log_path, "w+")
        self.proc = subprocess.Popen(
            [binary, "node", "--config", str(config), *extra],
            stdout=self.log, stderr=subprocess.STDOUT,
        )

    def alive(self):
        return self.proc.poll() is None

    def output(self):
        self.log.flush()
        return self.log_path.read_text()

    def stop(self, sig=signal.SIGINT, timeout=10.0):
        if self.alive():
            self.proc.send_signal(sig)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
                raise AssertionError(f"node did not stop within {timeout} s of {sig!r}")
        return self.proc.returncode


def contact_array(contacts, center=None, frame="hand"):
    """A HandContactArray of (finger, link, alpha, type, friction) tuples, with the
    object centre `center` (in `frame`) when given."""
    msg = HandContactArray()
    msg.header.frame_id = frame
    for finger, link, alpha, kind, mu in contacts:
        c = HandContact()
        c.finger, c.link, c.alpha, c.type, c.friction = finger, link, float(alpha), kind, float(mu)
        msg.contacts.append(c)
    if center is not None:
        msg.has_object_center = True
        msg.object_center.x, msg.object_center.y, msg.object_center.z = [float(v) for v in center]
    return msg


class Harness:
    """An rclpy node publishing the node's inputs and recording its outputs."""

    def __init__(self, namespace=None):
        """In `namespace` (relative names move with it, as the node's do under
        `-r __ns:=...`; joint states then relative too), else in the root."""
        self.node = Node(f"graspkit_test_{os.getpid()}_{time.monotonic_ns()}", namespace=namespace or "")
        qos = QoSProfile(depth=50, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.js_pub = self.node.create_publisher(JointState, "joint_states" if namespace else "/joint_states", qos)
        self.contacts_pub = self.node.create_publisher(HandContactArray, "grasp/contacts", qos)
        self.wrench_pub = self.node.create_publisher(WrenchStamped, "grasp/external_wrench", qos)
        self.states, self.diagnostics, self.markers, self.wrenches = [], [], [], []
        self.state_sub = self.node.create_subscription(GraspState, "grasp/state", self.states.append, qos)
        self.diag_sub = self.node.create_subscription(DiagnosticArray, "/diagnostics", self.diagnostics.append, qos)
        self.markers_sub = self.node.create_subscription(MarkerArray, "grasp/markers", self.markers.append, qos)
        self.wrench_sub = self.node.create_subscription(WrenchStamped, "grasp/object_wrench", self.wrenches.append, qos)
        self.stamp_counter = 1000

    def spin_until(self, cond, timeout=TIMEOUT, what="condition"):
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if cond():
                return
            rclpy.spin_once(self.node, timeout_sec=0.05)
        raise AssertionError(f"timed out after {timeout} s waiting for {what}")

    def wait_matched(self):
        pubs = [self.js_pub, self.contacts_pub]
        subs = [self.state_sub, self.diag_sub, self.markers_sub]
        self.spin_until(
            lambda: all(p.get_subscription_count() > 0 for p in pubs)
            and all(s.get_publisher_count() > 0 for s in subs),
            what="discovery of the graspkit node (match counts)",
        )

    def next_stamp(self):
        self.stamp_counter += 1
        return self.stamp_counter

    def exchange(self, publisher, msg, timeout=TIMEOUT):
        """Publishes `msg` with a fresh stamp until the GraspState carrying that stamp
        arrives (the node's writer may discover our reader after we discovered it)."""
        sec = self.next_stamp()
        msg.header.stamp.sec = sec
        msg.header.stamp.nanosec = 0
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            publisher.publish(msg)
            resend = time.monotonic() + 0.5
            while time.monotonic() < min(resend, end):
                for s in self.states:
                    if s.header.stamp.sec == sec:
                        return s
                rclpy.spin_once(self.node, timeout_sec=0.02)
        raise AssertionError(f"no GraspState with stamp {sec} within {timeout} s")

    def send_joints(self, names, positions, **kw):
        msg = JointState()
        msg.name = list(names)
        msg.position = [float(v) for v in positions]
        return self.exchange(self.js_pub, msg, **kw)

    def send_contacts(self, contacts, center=None):
        return self.exchange(self.contacts_pub, contact_array(contacts, center))

    def wait_diagnostics(self, pred, what, timeout=TIMEOUT):
        """Waits for a /diagnostics message whose values satisfy `pred` (counters are
        monotonic; a message already queued may predate the input just sent)."""
        def ok():
            if not self.diagnostics:
                return False
            status = self.diagnostics[-1].status[0]
            return pred({kv.key: kv.value for kv in status.values})
        self.spin_until(ok, timeout, what)
        status = self.diagnostics[-1].status[0]
        return status, {kv.key: kv.value for kv in status.values}

    def destroy(self):
        self.node.destroy_node()


TRIPOD = [(f, 3, 1.0, HandContact.HARD_FINGER, 0.0) for f in ("thumb", "index", "middle")]


@pytest.fixture(scope="session", autouse=True)
def ros_context():
    assert os.environ.get("ROS_AUTOMATIC_DISCOVERY_RANGE") == "LOCALHOST", "DDS must stay on loopback"
    rclpy.init()
    yield
    rclpy.shutdown()


@pytest.fixture
def node_process():
    p = NodeProcess()
    yield p
    code = p.stop()
    # A node that died during the test fails it, with its log.
    assert code == 0, f"graspkit node exited with {code}:\n{p.output()}"


@pytest.fixture
def harness(node_process):
    h = Harness()
    h.wait_matched()
    yield h
    h.destroy()
    assert node_process.alive(), f"graspkit node died:\n{node_process.output()}"


@pytest.fixture(scope="session")
def tripod_reference():
    return load_reference("paradigmatic_tripod_santello4")
