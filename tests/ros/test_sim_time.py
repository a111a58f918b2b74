"""Simulated time: with `use_sim_time` (`-p use_sim_time:=true` or the parameter) the
node's stamps, rate limits, ages and diagnostics follow /clock (rosgraph_msgs/Clock,
what Gazebo and `ros2 bag play --clock` publish), as an rclcpp node's do; the node's
/clock subscription has that type; switching the parameter at run time switches the
time source."""

import time

import pytest
import rclpy
from builtin_interfaces.msg import Time
from rclpy.parameter import Parameter
from rclpy.qos import HistoryPolicy, QoSProfile, ReliabilityPolicy
from rosgraph_msgs.msg import Clock

from conftest import JOINT_NAMES, TRIPOD, Harness, NodeProcess, contact_array
from test_params import call, client, set_params

WALL = 10**9  # any stamp of the system clock is later than this, s


def stamp_s(stamp):
    return stamp.sec + stamp.nanosec * 1e-9


class SimHarness(Harness):
    def __init__(self):
        super().__init__()
        qos = QoSProfile(depth=10, reliability=ReliabilityPolicy.RELIABLE, history=HistoryPolicy.KEEP_LAST)
        self.clock_pub = self.node.create_publisher(Clock, "/clock", qos)

    def tick(self, t):
        """Publishes /clock = t (s) and lets it arrive."""
        msg = Clock()
        msg.clock = Time(sec=int(t), nanosec=int(round((t - int(t)) * 1e9)))
        self.clock_pub.publish(msg)
        end = time.monotonic() + 0.05
        while time.monotonic() < end:
            rclpy.spin_once(self.node, timeout_sec=0.01)

    def unstamped_contacts(self, t, timeout=10.0):
        """Publishes the tripod without a stamp at simulated time t (re-sent with the
        clock until the node has it): the GraspState answering it, stamped by the node."""
        msg = contact_array(TRIPOD)
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            self.tick(t)
            n = len(self.states)
            self.contacts_pub.publish(msg)
            until = time.monotonic() + 0.3
            while time.monotonic() < until:
                rclpy.spin_once(self.node, timeout_sec=0.02)
                for s in self.states[n:]:
                    if s.contacts and s.header.stamp.sec < WALL and abs(stamp_s(s.header.stamp) - t) < 1e-9:
                        return s
        raise AssertionError(f"no GraspState stamped {t} s")


def test_stamps_ages_and_diagnostics_follow_clock():
    node = NodeProcess(extra=["--ros-args", "-p", "use_sim_time:=true"])
    h = SimHarness()
    try:
        h.wait_matched()
        h.spin_until(lambda: h.clock_pub.get_subscription_count() > 0, what="the node's /clock subscription")
        # The node's /clock subscription has the type the publishers have.
        types = {i.topic_type for i in h.node.get_subscriptions_info_by_topic("/clock")}
        assert types == {"rosgraph_msgs/msg/Clock"}, types
        c = client(h)
        assert call(h, c.get_parameters(["use_sim_time"]), "GetParameters").values[0].bool_value is True

        # Outputs without an input stamp get the simulated time.
        s = h.unstamped_contacts(100.0)
        assert s.ferrari_canny > 0 and s.ferrari_canny_age_s == 0.0
        # ε runs at most at 10 Hz (node_test.yaml): 50 ms of simulated time later it
        # is carried with an age of exactly 50 ms; 300 ms later it is evaluated again.
        h.tick(100.05)
        s = h.send_joints(JOINT_NAMES, [0.0] * len(JOINT_NAMES))
        assert s.ferrari_canny_age_s == pytest.approx(0.05, abs=1e-9), s.ferrari_canny_age_s
        h.tick(100.35)
        s = h.send_joints(JOINT_NAMES, [0.01] * len(JOINT_NAMES))
        assert s.ferrari_canny_age_s == 0.0

        # Diagnostics every 0.2 s of simulated time (node_test.yaml), stamped with it.
        n = len(h.diagnostics)
        for k in range(1, 11):
            h.tick(100.35 + 0.1 * k)
        h.spin_until(lambda: len(h.diagnostics) >= n + 4, what="diagnostics as /clock advances")
        stamps = [stamp_s(d.header.stamp) for d in h.diagnostics[n:]]
        assert all(100.3 <= t <= 101.36 for t in stamps), stamps
        assert len(stamps) <= 6, stamps
        # The clock stands still: no diagnostics (the period is simulated).
        time.sleep(0.1)
        rclpy.spin_once(h.node, timeout_sec=0.05)
        n = len(h.diagnostics)
        end = time.monotonic() + 1.0
        while time.monotonic() < end:
            rclpy.spin_once(h.node, timeout_sec=0.05)
        assert len(h.diagnostics) == n, [stamp_s(d.header.stamp) for d in h.diagnostics[n:]]

        # Back to the system clock at run time, then to the simulated one again (it
        # resumes at the last /clock).
        assert set_params(h, c, [Parameter("use_sim_time", Parameter.Type.BOOL, False)])[0].successful
        h.spin_until(lambda: len(h.diagnostics) > n and h.diagnostics[-1].header.stamp.sec > WALL,
                     what="diagnostics on the system clock")
        s = h.send_contacts(TRIPOD)
        assert set_params(h, c, [Parameter("use_sim_time", Parameter.Type.BOOL, True)])[0].successful
        s = h.unstamped_contacts(101.35)
        assert abs(stamp_s(s.header.stamp) - 101.35) < 1e-9
        r = set_params(h, c, [Parameter("use_sim_time", Parameter.Type.STRING, "yes")])[0]
        assert not r.successful and "use_sim_time" in r.reason
    finally:
        h.destroy()
        assert node.stop() == 0, node.output()
