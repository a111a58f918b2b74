"""ECOS on graspkit's force problems: the cone programs of the replay benchmark's
trajectory (written by `force_tuning export`), each solved by ECOS in turn, five
passes, every call timed on its own (`ecos.solve` sets up and solves: ECOS has no
data update). Prints the median, 10th and 90th percentiles and the mean, and the
largest difference between ECOS's optimal value and graspkit's.

    cargo run --release --example force_tuning -- -n 500 export /tmp/programs.json
    .venv/bin/pip install ecos==2.0.14        # once; brings scipy
    .venv/bin/python scripts/bench_ecos.py /tmp/programs.json

`scripts/bench_force_solvers.sh` runs both with the criterion bench of the same
problems, so that the figures come from one run.
"""

import json
import statistics
import sys
import time

try:
    import ecos
    import numpy as np
    import scipy.sparse as sp
except ImportError as e:
    sys.exit(f"bench_ecos.py: {e}; install with .venv/bin/pip install ecos==2.0.14")

PASSES = 5


def main() -> None:
    if len(sys.argv) != 2:
        sys.exit("usage: bench_ecos.py PROGRAMS.json")
    with open(sys.argv[1]) as f:
        programs = json.load(f)["programs"]
    prepared = []
    for p in programs:
        rows, cols = p["rows"], p["cols"]
        a = np.array(p["a"], dtype=float).reshape((cols, rows)).T
        q = np.array(p["q"], dtype=float)
        if np.any(q[:-1] != 0.0):
            sys.exit("bench_ecos.py: expected a cost on the last variable only")
        dims = {"l": p["nonneg"], "q": list(p["soc"]), "e": 0}
        prepared.append(
            (q, sp.csc_matrix(a), np.array(p["b"], dtype=float), dims, q[-1] * p["objective"])
        )
    times = []
    worst = 0.0
    for _ in range(PASSES):
        for c, g, h, dims, own in prepared:
            t0 = time.perf_counter_ns()
            sol = ecos.solve(c, g, h, dims, verbose=False)
            times.append((time.perf_counter_ns() - t0) / 1e3)
            if sol["info"]["exitFlag"] != 0:
                sys.exit(f"bench_ecos.py: ECOS exit flag {sol['info']['exitFlag']}")
            worst = max(worst, abs(sol["info"]["pcost"] - own))
    times.sort()
    n = len(times)
    print(
        f"ecos {ecos.__version__}: {n} solves of {len(prepared)} programs, "
        f"median {statistics.median(times):.1f} µs, 10th percentile {times[n // 10]:.1f} µs, "
        f"90th percentile {times[9 * n // 10]:.1f} µs, mean {statistics.fmean(times):.1f} µs; "
        f"largest |optimal value − graspkit's| {worst:.2e}"
    )


if __name__ == "__main__":
    main()
