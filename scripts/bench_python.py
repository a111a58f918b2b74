#!/usr/bin/env python3
"""The cost of one `Grasp.analyze(q)` call from Python over the Rust update.

Times N calls of `analyze(q)` one by one (perf_counter_ns around each call, the
median), then `analyze(q)` followed by reading G, J and K (views), and compares
with the median Rust update of the same scenario in the same build
(`Grasp.bench`, the code of `graspkit bench`). Prints one JSON object.

Usage: .venv/bin/python scripts/bench_python.py [SCENARIO] [--iterations N]
"""

import argparse
import json
import platform
import statistics
import time
from pathlib import Path

import graspkit as gk

ROOT = Path(__file__).resolve().parents[1]


def median_ns(f, n):
    times = []
    for _ in range(n // 10):  # warm-up
        f()
    for _ in range(n):
        t = time.perf_counter_ns()
        f()
        times.append(time.perf_counter_ns() - t)
    return statistics.median(times)


def main():
    p = argparse.ArgumentParser()
    p.add_argument("scenario", nargs="?", default=str(ROOT / "config" / "scenarios" / "tripod.json"))
    p.add_argument("--iterations", type=int, default=5000)
    a = p.parse_args()
    g = gk.Grasp(a.scenario)
    q = g.q.copy()
    rust = g.bench(a.iterations)["median_ns"]["total"]
    analyze = median_ns(lambda: g.analyze(q), a.iterations)

    def with_views():
        r = g.analyze(q)
        return r.G, r.J, r.K

    views = median_ns(with_views, a.iterations)
    noop = median_ns(lambda: None, a.iterations)
    print(json.dumps({
        "scenario": g.name,
        "nq": g.nq, "nz": g.nz, "nl": g.nl,
        "iterations": a.iterations,
        "rust_update_ns": rust,
        "python_analyze_ns": analyze,
        "python_analyze_and_3_views_ns": views,
        "timer_ns": noop,
        "overhead_ns": analyze - rust,
        "overhead_with_views_ns": views - rust,
        "python": platform.python_version(),
    }, indent=1))


if __name__ == "__main__":
    main()
