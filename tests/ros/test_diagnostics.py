"""/diagnostics that tell the truth: WARN before the first joint state, OK while joint
states arrive, STALE when they stop for longer than joint_state_timeout_s, ERROR
when most inputs are rejected for two periods in a row, and back to OK; the status
named `graspkit: grasp analysis` (no leading slash) with the hand as hardware_id."""

import math
import time

import rclpy
from sensor_msgs.msg import JointState

from conftest import CONFIG, JOINT_NAMES, TRIPOD, Harness, NodeProcess

OK, WARN, ERROR, STALE = 0, 1, 2, 3


def level(status):
    return status.level if isinstance(status.level, int) else status.level[0]


def wait_level(h, want, what, publish=None, timeout=10.0):
    """Spins until a /diagnostics status of level `want` arrives (publishing
    `publish()` every 20 ms meanwhile, if given); returns it."""
    start = len(h.diagnostics)
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if publish:
            publish()
        rclpy.spin_once(h.node, timeout_sec=0.02)
        for d in h.diagnostics[start:]:
            if level(d.status[0]) == want:
                return d.status[0]
    seen = [(level(d.status[0]), d.status[0].message) for d in h.diagnostics[start:]][-5:]
    raise AssertionError(f"no {what} diagnostics within {timeout} s; last: {seen}")


def test_diagnostics_levels(tmp_path):
    config = tmp_path / "node.yaml"
    text = CONFIG.read_text().replace("joint_state_timeout_s: 30.0", "joint_state_timeout_s: 0.5")
    assert "joint_state_timeout_s: 0.5" in text
    config.write_text(text)
    node = NodeProcess(config)
    h = Harness()
    try:
        h.wait_matched()
        first = wait_level(h, WARN, "WARN (no joint state yet)")
        assert "joint state" in first.message and "/joint_states" in first.message, first.message
        assert first.name == "graspkit: grasp analysis"
        assert first.hardware_id == "paradigmatic", first.hardware_id
        h.send_contacts(TRIPOD)

        def good():
            msg = JointState()
            msg.name = JOINT_NAMES
            msg.position = [0.1] * len(JOINT_NAMES)
            h.js_pub.publish(msg)

        wait_level(h, OK, "OK (joint states arriving)", publish=good)
        stale = wait_level(h, STALE, "STALE (joint states stopped)")
        assert "no joint state on /joint_states" in stale.message, stale.message

        def bad():
            msg = JointState()
            msg.name = JOINT_NAMES
            msg.position = [math.nan] * len(JOINT_NAMES)
            h.js_pub.publish(msg)

        err = wait_level(h, ERROR, "ERROR (sustained rejections)", publish=bad)
        assert "rejected" in err.message and "joint_states" in err.message, err.message
        wait_level(h, OK, "OK again", publish=good)
    finally:
        h.destroy()
        assert node.stop() == 0, node.output()
