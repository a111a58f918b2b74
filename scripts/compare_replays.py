#!/usr/bin/env python3
"""Compare two graspkit replay outputs (MCAP files written by `graspkit replay --out`).

Every message of every topic is decoded (ROS 2 CDR, with the schemas in the file) and
compared field by field, floats bit for bit. Fields that hold measured wall times
(`compute_time_us`, `force_solve_time_us`) and the diagnostics topics (their values are
timings and rates) are left out; everything else must be equal.

Usage: compare_replays.py [--rtol R --atol A] A.mcap B.mcap   (run with the project
       venv's python: .venv/bin/python, made by scripts/setup-ros.sh)
With --rtol (and --atol, default 0), two floats are equal when |a − b| ≤ R·max(|a|, |b|)
+ A instead of bit for bit, and the largest difference is reported: for changes
that reorder floating-point operations.
Exit status 0 when equal, 1 with the first differences printed otherwise.
"""

import math
import struct
import sys

from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

TIMING_FIELDS = {"compute_time_us", "force_solve_time_us"}
# (rtol, atol) when floats are compared numerically; None: bit for bit.
TOLERANCE = None
# The largest |a − b| and |a − b| / max(|a|, |b|) seen among floats compared numerically.
LARGEST = {"abs": 0.0, "rel": 0.0}
SKIP_TOPICS = {"/diagnostics"}


def plain(value):
    """A decoded message as nested lists and dicts, floats as their bit patterns."""
    if isinstance(value, float):
        if math.isnan(value):
            return ("nan",)
        return ("f64", struct.pack("<d", value).hex(), value)
    if isinstance(value, (list, tuple)):
        return [plain(v) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex()
    slots = getattr(value, "__slots__", None)
    if slots is not None:
        return {s: plain(getattr(value, s)) for s in slots if s not in TIMING_FIELDS}
    return value


def read(path):
    """topic -> list of (log_time, schema name, plain message)."""
    topics = {}
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        for schema, channel, message, decoded in reader.iter_decoded_messages():
            if channel.topic in SKIP_TOPICS:
                continue
            topics.setdefault(channel.topic, []).append(
                (message.log_time, schema.name, plain(decoded))
            )
    return topics


def floats_equal(a, b):
    if a[1] == b[1]:
        return True
    if TOLERANCE is None:
        return False
    rtol, atol = TOLERANCE
    x, y = a[2], b[2]
    d = abs(x - y)
    scale = max(abs(x), abs(y))
    LARGEST["abs"] = max(LARGEST["abs"], d)
    if scale > 0:
        LARGEST["rel"] = max(LARGEST["rel"], d / scale)
    return d <= rtol * scale + atol


def first_difference(a, b, path=""):
    if isinstance(a, tuple) and isinstance(b, tuple) and a[0] == b[0] == "f64":
        return None if floats_equal(a, b) else f"{path}: {a[2]!r} != {b[2]!r}"
    if type(a) is not type(b):
        return f"{path}: {a!r} != {b!r}"
    if isinstance(a, dict):
        for k in a:
            if k not in b:
                return f"{path}.{k}: missing in second"
            d = first_difference(a[k], b[k], f"{path}.{k}")
            if d:
                return d
        return None
    if isinstance(a, list):
        if len(a) != len(b):
            return f"{path}: length {len(a)} != {len(b)}"
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{path}[{i}]")
            if d:
                return d
        return None
    return None if a == b else f"{path}: {a!r} != {b!r}"


def main():
    global TOLERANCE
    args = sys.argv[1:]
    rtol = atol = None
    try:
        while args and args[0].startswith("--"):
            flag, value = args[0], float(args[1])
            if flag == "--rtol":
                rtol = value
            elif flag == "--atol":
                atol = value
            else:
                raise ValueError(flag)
            args = args[2:]
    except (IndexError, ValueError):
        print(__doc__, file=sys.stderr)
        return 2
    if len(args) != 2 or (atol is not None and rtol is None):
        print(__doc__, file=sys.stderr)
        return 2
    if rtol is not None:
        TOLERANCE = (rtol, atol or 0.0)
    a, b = read(args[0]), read(args[1])
    problems = []
    if set(a) != set(b):
        problems.append(f"topics differ: {sorted(set(a) ^ set(b))}")
    compared = 0
    for topic in sorted(set(a) & set(b)):
        ma, mb = a[topic], b[topic]
        if len(ma) != len(mb):
            problems.append(f"{topic}: {len(ma)} != {len(mb)} messages")
            continue
        for i, (x, y) in enumerate(zip(ma, mb)):
            if x[0] != y[0]:
                problems.append(f"{topic}[{i}]: log time {x[0]} != {y[0]}")
            elif x[1] != y[1]:
                problems.append(f"{topic}[{i}]: schema {x[1]} != {y[1]}")
            else:
                d = first_difference(x[2], y[2])
                if d:
                    problems.append(f"{topic}[{i}]{d}")
            compared += 1
            if len(problems) > 10:
                break
    for p in problems[:10]:
        print(p)
    counts = ", ".join(f"{t} {len(m)}" for t, m in sorted(a.items()))
    verdict = "EQUAL" if not problems else "DIFFERENT"
    if TOLERANCE is not None:
        verdict += (
            f" (rtol {TOLERANCE[0]:g}, atol {TOLERANCE[1]:g}; largest difference"
            f" {LARGEST['abs']:.3g}, relative {LARGEST['rel']:.3g})"
        )
    print(f"{verdict}: {compared} messages compared ({counts})")
    return 0 if not problems else 1


if __name__ == "__main__":
    sys.exit(main())
