#!/usr/bin/env python3
"""Latency benchmark of `graspkit node` (not part of the default tests).

rclpy publishes sensor_msgs/JointState at RATE Hz for DURATION s (paradigmatic hand,
5 fingertip contacts, full actuation unless --synergies N, the reference stiffness in
SI, config/node.yaml otherwise: force optimisation on at forces.max_rate_hz, or
--force-rate; 0 = a solve per update), and reports the latency from each JointState's
stamp to the receipt of the GraspState carrying that stamp (median, p99, max),
GraspStates missing, the node's CPU use, and the force solves seen in the GraspStates
(count, status, solve time inside the node). GraspStates are taken serialized and
decoded after the run, and the executor is made once: decoding and re-creating it at
1 kHz in Python made this process the bottleneck on 2 cores, and its backlog the
latency. With --record the node's recording splits the latency into the two
directions (one_way_in: joint state stamp to the node's receipt; one_way_out: the
node's publish to the receipt here).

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
import resource
import signal
import struct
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
    ap.add_argument("--record", metavar="FILE.mcap", default=None,
                    help="the node records to FILE (its receipt time of each joint state and "
                         "the publish time of each GraspState split the latency into the two "
                         "directions: see the one_way_* figures)")
    ap.add_argument("--node-log", metavar="FILE", default=None, help="the node's output, kept in FILE")
    ap.add_argument("--dump", metavar="FILE.json", default=None,
                    help="per joint state sent: [stamp ns, receipt of its GraspState ns or null]")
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

    log = open(args.node_log, "w") if args.node_log else tempfile.TemporaryFile("w+")
    node_cmd = [args.binary, "node", "--config", cfg.name]
    if args.record:
        node_cmd += ["--record", args.record]
    node_proc = subprocess.Popen(node_cmd, stdout=log, stderr=subprocess.STDOUT)
    rclpy.init()
    n = Node("graspkit_bench")
    qos = QoSProfile(depth=1000, reliability=ReliabilityPolicy.RELIABLE)
    pub = n.create_publisher(JointState, "/joint_states", qos)
    from rclpy.executors import SingleThreadedExecutor
    from rclpy.serialization import deserialize_message
    executor = SingleThreadedExecutor()
    executor.add_node(n)
    # GraspStates are taken serialized (raw) and decoded after the run: decoding 1 000
    # of them a second in Python, beside publishing, would make this process the
    # bottleneck and its backlog the latency. The key is header.stamp, the first field
    # after the 4-byte CDR encapsulation header.
    raw_states = {}

    def on_state(data):
        raw_states.setdefault(struct.unpack_from("<iI", data, 4), (time.time_ns(), data))

    def decoded_states():
        out = {}
        for key, (t_ns, data) in raw_states.items():
            m = deserialize_message(data, GraspState)
            out[key] = (t_ns, m.status, m.compute_time_us, m.forces_status, m.forces_age_s, m.force_solve_time_us)
        return out

    sub = n.create_subscription(GraspState, "grasp/state", on_state, qos, raw=True)
    node_side = []  # per diagnostics window: max of (update + publish) inside the node, µs

    def on_diag(m):
        v = {kv.key: kv.value for kv in m.status[0].values}
        node_side.append(float(v["update_and_publish_us_max"]))

    n.create_subscription(DiagnosticArray, "/diagnostics", on_diag, qos)
    t_end = time.monotonic() + 15
    while time.monotonic() < t_end and (pub.get_subscription_count() == 0 or sub.get_publisher_count() == 0):
        executor.spin_once(timeout_sec=0.05)
    if pub.get_subscription_count() == 0:
        sys.exit("graspkit node not discovered")
    # Until the node's writer has matched us: send until a state comes back.
    names = [f"{f}_j{k}" for f in ("thumb", "index", "middle", "ring", "little") for k in range(4)]
    q0 = json.loads(subprocess.run([args.binary, "analyze", str(ROOT / "config/scenarios/tripod.json")],
                                   capture_output=True, text=True, check=True).stdout)["q"]
    warm = JointState(name=names, position=[float(v) for v in q0])
    t_end = time.monotonic() + 10
    while not raw_states and time.monotonic() < t_end:
        warm.header.stamp = n.get_clock().now().to_msg()
        pub.publish(warm)
        for _ in range(10):
            executor.spin_once(timeout_sec=0.01)
    if not raw_states:
        sys.exit("no GraspState from the node")
    raw_states.clear()

    def cpu_ticks():
        fields = pathlib.Path(f"/proc/{node_proc.pid}/stat").read_text().rsplit(")", 1)[1].split()
        return int(fields[11]) + int(fields[12])  # utime + stime

    hz = os.sysconf("SC_CLK_TCK")
    sent = []
    period = 1.0 / args.rate
    count = int(args.rate * args.duration)
    msg = JointState(name=names, position=[float(v) for v in q0])
    cpu0, wall0 = cpu_ticks(), time.monotonic()
    self0 = resource.getrusage(resource.RUSAGE_SELF)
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
            executor.spin_once(timeout_sec=left)
    t_pub1 = time.perf_counter()
    t_drain = time.monotonic() + 2
    while time.monotonic() < t_drain and len(raw_states) < len(sent):
        executor.spin_once(timeout_sec=0.01)
    cpu1, wall1 = cpu_ticks(), time.monotonic()
    self1 = resource.getrusage(resource.RUSAGE_SELF)
    node_proc.send_signal(signal.SIGINT)
    node_proc.wait(10)

    received = decoded_states()
    if args.dump:
        with open(args.dump, "w") as f:
            json.dump([[s[0] * 10**9 + s[1], received[s][0] if s in received else None] for s in sent], f)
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
        "bench_cpu_percent_of_one_core": 100.0 * (self1.ru_utime + self1.ru_stime - self0.ru_utime - self0.ru_stime)
        / (wall1 - wall0),
        "forces_status_counts": {["NOT_COMPUTED", "OPTIMAL", "INFEASIBLE", "NUMERICAL_FAILURE"][k]: v
                                 for k, v in sorted(by_status.items())},
        "force_solves": len(solved),
        "force_solve_us_median": pct(solve_us, 0.5),
        "force_solve_us_p99": pct(solve_us, 0.99),
        "force_rate_limit_hz": force_rate,
        "synergies": args.synergies or "full actuation",
    }
    rclpy.shutdown()
    if args.record:
        res.update(one_way(args.record, received, sent, pct))
    if args.json:
        print(json.dumps(res, indent=1))
    else:
        for k, v in res.items():
            print(f"{k:32s} {v:.1f}" if isinstance(v, float) else f"{k:32s} {v}")


def one_way(path, received, sent, pct):
    """The two directions of the latency, from the node's recording: joint state stamp
    to the node's receipt (rclpy -> node), and the node's publish of the GraspState to
    rclpy's receipt (node -> rclpy), in µs; and the samples over 5 ms in each."""
    from mcap.reader import make_reader
    got_js, pub_gs = {}, {}
    with open(path, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            stamp = divmod(message.publish_time, 10**9)
            if channel.topic.endswith("joint_states"):
                got_js.setdefault(stamp, message.log_time)
            elif channel.topic.endswith("grasp/state"):
                pub_gs.setdefault(stamp, message.log_time)
    sent_set = set(sent)
    inbound = sorted((t - (s[0] * 10**9 + s[1])) / 1e3 for s, t in got_js.items() if s in sent_set)
    outbound = sorted((received[s][0] - t) / 1e3 for s, t in pub_gs.items() if s in received and s in sent_set)
    return {
        "one_way_in_us_median": pct(inbound, 0.5),
        "one_way_in_us_p99": pct(inbound, 0.99),
        "one_way_in_over_5ms": sum(1 for v in inbound if v > 5000),
        "one_way_out_us_median": pct(outbound, 0.5),
        "one_way_out_us_p99": pct(outbound, 0.99),
        "one_way_out_over_5ms": sum(1 for v in outbound if v > 5000),
    }


if __name__ == "__main__":
    main()
