#!/usr/bin/env python3
"""Latency benchmark of `graspkit node` (not part of the default tests).

rclpy publishes sensor_msgs/JointState at RATE Hz for DURATION s (paradigmatic hand,
5 fingertip contacts, full actuation unless --synergies N, the reference stiffness in
SI, config/node.yaml otherwise: force optimisation on at forces.max_rate_hz, or
--force-rate; 0 = a solve per update), and reports the latency from each JointState's
stamp to the receipt of the GraspState carrying that stamp (median, p99, max),
GraspStates missing, the node's CPU use, and the force solves seen in the GraspStates
(count, status, solve time inside the node).

Usage (from the repository, after `cargo build --release` and scripts/setup-ros.sh):
    .venv/bin/python scripts/bench_node.py [--rate 1000] [--duration 10] [--binary target/release/graspkit]
It runs on a random ROS_DOMAIN_ID, on loopback.
"""

import argparse
import json
import os
import pathlib
import random
import re
import signal
import subprocess
import sys
import tempfile
import time

ROOT = pathlib.Path(__file__).resolve().parent.parent


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rate", type=float, default=1000.0, help="JointState rate, Hz")
    ap.add_argument("--duration", type=float, default=10.0, help="seconds of publishing")
    ap.add_argument("--binary", default=str(ROOT / "target/release/graspkit"))
    ap.add_argument("--json", action="store_true", help="print the figures as JSON")
    ap.add_argument("--force-rate", type=float, default=None,
                    help="forces.max_rate_hz of the node (0: solve at every update; "
                         "default: config/node.yaml's)")
    ap.add_argument("--no-forces", action="store_true", help="forces.optimize: false")
    ap.add_argument("--synergies", type=int, default=0,
                    help="Santello synergies of the hand (0: full actuation, the default)")
    args = ap.parse_args()

    os.environ.setdefault("ROS_DOMAIN_ID", str(random.randint(100, 199)))
    os.environ["ROS_AUTOMATIC_DISCOVERY_RANGE"] = "LOCALHOST"

    import rclpy
    from rclpy.node import Node
    from rclpy.qos import QoSProfile, ReliabilityPolicy
    from diagnostic_msgs.msg import DiagnosticArray
    from graspkit_msgs.msg import GraspState
    from sensor_msgs.msg import JointState

    cfg_text = (ROOT / "config/node.yaml").read_text()
    five = "".join(
        f"  - {{finger: {f}, link: 3, alpha: 1.0, type: hard_finger}}\n"
        for f in ("thumb", "index", "middle", "ring", "little")
    )
    start = cfg_text.index("contacts:\n") + len("contacts:\n")
    end = cfg_text.index("# Object centre")
    cfg_text = cfg_text[:start] + five + cfg_text[end:]
    assert "optimize: true" in cfg_text
    forces_rate = re.search(r"^  max_rate_hz: (\S+)$", cfg_text, re.M)
    assert forces_rate, "forces.max_rate_hz not found in config/node.yaml"
    if args.force_rate is not None:
        cfg_text = cfg_text[:forces_rate.start(1)] + str(args.force_rate) + cfg_text[forces_rate.end(1):]
    force_rate = args.force_rate if args.force_rate is not None else float(forces_rate.group(1))
    # The reference scenario's stiffness (1 N/mm, 1 N·mm/rad) in SI: with the default
    # config's stiff joints the 5-fingertip grasp has no feasible forces.
    for old, new in [("  joint: 1.0 ", "  joint: 0.001 "), ("  synergy: 1.0 ", "  synergy: 0.001 ")]:
        assert old in cfg_text, old
        cfg_text = cfg_text.replace(old, new)
    if args.synergies == 0:
        # Full actuation: with 4 Santello synergies the 5-fingertip grasp has no
        # feasible forces at this posture (R(P) too small to squeeze all five).
        assert "synergies:\n  santello: 4\n" in cfg_text
        cfg_text = cfg_text.replace("synergies:\n  santello: 4\n", "synergies: null\n")
    else:
        cfg_text = cfg_text.replace("santello: 4\n", f"santello: {args.synergies}\n")
    if args.no_forces:
        cfg_text = cfg_text.replace("optimize: true", "optimize: false")
    cfg = tempfile.NamedTemporaryFile("w", suffix=".yaml", delete=False)
    cfg.write(cfg_text)
    cfg.close()

    log = tempfile.TemporaryFile("w+")
    node_proc = subprocess.Popen([args.binary, "node", "--config", cfg.name], stdout=log, stderr=subprocess.STDOUT)
    rclpy.init()
    n = Node("graspkit_bench")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = n.create_publisher(JointState, "/joint_states", qos)
    received = {}

    def on_state(m):
        received[(m.header.stamp.sec, m.header.stamp.nanosec)] = (
            time.time_ns(), m.status, m.compute_time_us, m.forces_status, m.forces_age_s, m.force_solve_time_us)

    sub = n.create_subscription(GraspState, "grasp/state", on_state, qos)
    node_side = []  # per diagnostics window: max of (update + publish) inside the node, µs

    def on_diag(m):
        v = {kv.key: kv.value for kv in m.status[0].values}
        node_side.append(float(v["update_and_publish_us_max"]))

    n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos)
    t_end = time.monotonic() + 15
    while time.monotonic() < t_end and (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0):
        rclpy.spin_once(n, timeout_sec=0.05)
    if pub.get_subscription_count() == 0:
        sys.exit("graspkit node not discovered")
    # Until the node's writer has matched us: send until a state comes back.
    names = [f"{f}_j{k}" for f in ("thumb", "index", "middle", "ring", "little") for k in range(4)]
    q0 = json.loads(subprocess.run([args.binary, "analyze", str(ROOT / "config/scenarios/tripod.json")],
                                   capture_output=True, text=True, check=True).stdout)["q"]
    warm = JointState(name=names, position=[float(v) for v in q0])
    t_end = time.monotonic() + 10
    while not received and time.monotonic() < t_end:
        warm.header.stamp = n.get_clock().now().to_msg()
        pub.publish(warm)
        for _ in range(10):
            rclpy.spin_once(n, timeout_sec=0.01)
    if not received:
        sys.exit("no GraspState from the node")
    received.clear()

    def cpu_ticks():
        fields = pathlib.Path(f"/proc/{node_proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime

    hz = os.sysconf("SC_CLK_TCK")
    sent = []
    period = 1.0 / args.rate
    count = int(args.rate * args.duration)
    msg = JointState(name=names, position=[float(v) for v in q0])
    cpu0, wall0 = cpu_ticks(), time.monotonic()
    node_side.clear()
    next_t = t_pub0 = time.perf_counter()
    for k in range(count):
        msg.position[5] = q0[5] + 1e-4 * (k % 100)
        stamp = n.get_clock().now().to_msg()
        msg.header.stamp = stamp
        pub.publish(msg)
        sent.append((stamp.sec, stamp.nanosec))
        next_t += period
        # Wait for the next slot inside the executor (handling received states), not
        # in a busy loop: on 2 cores a spinning publisher would starve the node.
        while True:
            left = next_t - time.perf_counter()
            if left <= 0:
                break
            rclpy.spin_once(n, timeout_sec=left)
    t_pub1 = time.perf_counter()
    t_drain = time.monotonic() + 2
    while time.monotonic() < t_drain and len(received) < len(sent):
        rclpy.spin_once(n, timeout_sec=0.01)
    cpu1, wall1 = cpu_ticks(), time.monotonic()
    node_proc.send_signal(signal.SIGINT)
    node_proc.wait(10)

    lat = sorted((received[s][0] - (s[0] * 10**9 + s[1])) / 1e3 for s in sent if s in received)
    compute = sorted(received[s][2] for s in sent if s in received)
    missing = sum(1 for s in sent if s not in received)
    got = [received[s] for s in sent if s in received]
    solved = [r for r in got if r[4] == 0.0]  # forces_age_s == 0: solved at that update
    solve_us = sorted(r[5] for r in solved)
    by_status = {}
    for r in got:
        by_status[r[3]] = by_status.get(r[3], 0) + 1

    def pct(v, p):
        return v[min(len(v) - 1, int(p * len(v)))] if v else float("nan")

    res = {
        "sent": len(sent),
        "received": len(lat),
        "missing": missing,
        "publish_rate_hz": len(sent) / (t_pub1 - t_pub0),
        "latency_us_median": pct(lat, 0.5),
        "latency_us_p99": pct(lat, 0.99),
        "latency_us_max": lat[-1] if lat else float("nan"),
        "node_compute_time_us_median": pct(compute, 0.5),
        "node_update_and_publish_us_max": max(node_side) if node_side else float("nan"),
        "node_cpu_percent_of_one_core": 100.0 * (cpu1 - cpu0) / hz / (wall1 - wall0),
        "forces_status_counts": {["NOT_COMPUTED", "OPTIMAL", "INFEASIBLE", "NUMERICAL_FAILURE"][k]: v
                                 for k, v in sorted(by_status.items())},
        "force_solves": len(solved),
        "force_solve_us_median": pct(solve_us, 0.5),
        "force_solve_us_p99": pct(solve_us, 0.99),
        "force_rate_limit_hz": force_rate,
        "synergies": args.synergies or "full actuation",
    }
    rclpy.shutdown()
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            print(f"{k:32s} {v:.1f}" if isinstance(v, float) else f"{k:32s} {v}")


if __name__ == "__main__":
    main()
