#!/usr/bin/env python3
"""Throughput of graspkit.distributed on a local Ray cluster with 1 and 2 workers
(CPUs), and the time and memory per task.

Plans hands x objects x seeds (one task each) with num_cpus=1, then num_cpus=2, on
loopback (no dashboard, no usage reports); checks that both give the rows of a
one-process run; prints one JSON object: tasks per second, and per task the median
wall time and the peak RSS of the worker process.

Usage: .venv/bin/python scripts/bench_ray.py [--samples N] [--seeds N]
"""

import argparse
import json
import os
import statistics
import time

os.environ.setdefault("RAY_USAGE_STATS_ENABLED", "0")

import ray  # noqa: E402

from graspkit import distributed as gd  # noqa: E402

HANDS = ["three_fingered", "modular"]
OBJECTS = ["box:50,50,50", "sphere:30", "cylinder:20,80"]


def run(cpus, seeds, samples, reference):
    ray.init(num_cpus=cpus, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1")
    try:
        # Start the workers before timing (Ray starts them on demand).
        gd.plan_dataset(HANDS[:1], OBJECTS[:1], seeds=range(1, cpus + 1), samples=2)
        start = time.perf_counter()
        table, tasks = gd.plan_dataset(HANDS, OBJECTS, seeds=seeds, samples=samples)
        wall = time.perf_counter() - start
    finally:
        ray.shutdown()
    assert table.equals(reference), "rows differ from the one-process run"
    return {
        "workers": cpus,
        "tasks": len(tasks),
        "wall_s": round(wall, 3),
        "tasks_per_s": round(len(tasks) / wall, 3),
        "task_s_median": round(statistics.median(t.seconds for t in tasks), 4),
        "task_s_max": round(max(t.seconds for t in tasks), 4),
        "worker_rss_before_mib_median": round(statistics.median(t.rss_before_mib for t in tasks), 1),
        "worker_peak_rss_mib_max": round(max(t.peak_rss_mib for t in tasks), 1),
    }


def main():
    p = argparse.ArgumentParser()
    p.add_argument("--samples", type=int, default=50)
    p.add_argument("--seeds", type=int, default=4)
    a = p.parse_args()
    seeds = list(range(1, a.seeds + 1))
    start = time.perf_counter()
    reference, local_tasks = gd.plan_dataset(HANDS, OBJECTS, seeds=seeds, samples=a.samples, use_ray=False)
    local = time.perf_counter() - start
    out = {
        "hands": HANDS, "objects": OBJECTS, "seeds": len(seeds), "samples": a.samples,
        "rows": reference.num_rows,
        "one_process": {"wall_s": round(local, 3), "tasks_per_s": round(len(local_tasks) / local, 3),
                        "task_s_median": round(statistics.median(t.seconds for t in local_tasks), 4)},
        "ray": [run(1, seeds, a.samples, reference), run(2, seeds, a.samples, reference)],
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
