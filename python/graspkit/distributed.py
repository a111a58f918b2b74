"""Dataset-scale planning and replay on Ray, results as Parquet rows.

`plan_dataset` plans grasps for every hand x object x seed, one Ray task each;
`replay_dataset` replays a set of recordings, one Ray task each. Every row records
what is needed to reproduce it: the hand and object as given (and the SHA-256 of a
hand, object or recording file), the seed, the settings as JSON and the graspkit
version. Rows hold results only (no timings), so the same inputs give the same
rows on one process, on a local Ray cluster or on many nodes; the timings and
memory of each task are returned beside the table (`TaskStats`).

    >>> from graspkit import distributed as gd
    >>> table, tasks = gd.plan_dataset(["three_fingered"], ["box:50,50,50"], seeds=[1, 2],
    ...                                samples=20, use_ray=False)

With `use_ray=True` (the default) the tasks go to the Ray cluster `ray.init()`
connected to (call it first; `ray.init(num_cpus=2)` starts a local one). Each task
plans on one thread (`threads=1`) and asks Ray for one CPU, so a cluster runs as
many tasks at once as it has CPUs. docs/python.md shows a multi-node run with
`ray job submit`.
"""

from __future__ import annotations

import hashlib
import json
import os
import resource
import time
from dataclasses import dataclass
from typing import Any, Iterable, Sequence

import numpy as np

import graspkit

__all__ = ["TaskStats", "plan_dataset", "replay_dataset", "write_parquet", "PLAN_SCHEMA", "REPLAY_SCHEMA"]


@dataclass(frozen=True)
class TaskStats:
    """What one task cost: wall time (s), the worker's RSS before and its peak RSS
    after the task (MiB; the peak is the process's, so it is at least that of any
    earlier task on the same worker), and the host's name."""

    key: str
    seconds: float
    rss_before_mib: float
    peak_rss_mib: float
    host: str


def _rss_mib() -> float:
    try:
        with open("/proc/self/statm") as f:
            pages = int(f.read().split()[1])
        return pages * os.sysconf("SC_PAGE_SIZE") / 2**20
    except OSError:
        return float("nan")


def _peak_rss_mib() -> float:
    # ru_maxrss is KiB on Linux.
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def _sha256(path: str) -> str | None:
    """SHA-256 of a file, or of every file of a directory (a rosbag2 bag) in name
    order; None when `path` is not a file (a built-in name, `box:...`)."""
    if os.path.isfile(path):
        files = [path]
    elif os.path.isdir(path):
        files = sorted(os.path.join(path, f) for f in os.listdir(path))
    else:
        return None
    h = hashlib.sha256()
    for p in files:
        with open(p, "rb") as f:
            for block in iter(lambda: f.read(1 << 20), b""):
                h.update(block)
    return h.hexdigest()


def _timed(key: str, f, *args) -> tuple[list[dict], TaskStats]:
    before = _rss_mib()
    start = time.perf_counter()
    rows = f(*args)
    stats = TaskStats(
        key=key,
        seconds=time.perf_counter() - start,
        rss_before_mib=before,
        peak_rss_mib=_peak_rss_mib(),
        host=os.uname().nodename,
    )
    return rows, stats


# ------------------------------------------------------------------ planning

#: The planner settings a row records (those of `graspkit.plan`), with defaults.
PLAN_DEFAULTS: dict[str, Any] = {
    "samples": 100,
    "metric": "isotropy",
    "mu": 0.5,
    "fmin": 1.0,
    "fmax": 30.0,
    "step": 0.02,
    "contact": "hard_finger",
}


def _plan_schema():
    import pyarrow as pa

    f64 = pa.float64()
    return pa.schema(
        [
            ("hand", pa.string()),
            ("hand_sha256", pa.string()),
            ("object", pa.string()),
            ("object_sha256", pa.string()),
            ("seed", pa.uint64()),
            ("settings", pa.string()),
            ("graspkit_version", pa.string()),
            ("rank", pa.int32()),
            ("kept", pa.bool_()),
            ("index", pa.int64()),
            ("metric", pa.string()),
            ("metric_value", f64),
            ("metrics", pa.string()),
            ("q", pa.list_(f64)),
            ("translation", pa.list_(f64)),
            ("quaternion_xyzw", pa.list_(f64)),
            ("contacts", pa.string()),
            ("dropped", pa.string()),
        ]
    )


def _plan_rows(hand: str, obj: str, seed: int, settings: dict) -> list[dict]:
    report = graspkit.plan(hand, obj, seed=seed, threads=1, **settings)
    common = {
        "hand": hand,
        "hand_sha256": _sha256(hand),
        "object": obj,
        "object_sha256": _sha256(obj),
        "seed": seed,
        "settings": json.dumps(settings, sort_keys=True),
        "graspkit_version": graspkit.__version__,
    }
    rows = []
    metric = report["metric"]
    for kept, grasps in ((True, report["grasps"]), (False, report["dropped"])):
        for rank, g in enumerate(grasps):
            metrics = g["metrics"]
            value = metrics.get(metric) if isinstance(metrics, dict) else None
            rows.append(
                {
                    **common,
                    "rank": rank,
                    "kept": kept,
                    "index": int(g["index"]),
                    "metric": metric,
                    "metric_value": None if value is None else float(value),
                    "metrics": json.dumps(metrics, sort_keys=True),
                    "q": np.asarray(g["q"], dtype=float).tolist(),
                    "translation": np.asarray(g["pose"]["translation"], dtype=float).tolist(),
                    "quaternion_xyzw": np.asarray(g["pose"]["quaternion_xyzw"], dtype=float).tolist(),
                    "contacts": json.dumps(g["contacts"], default=_jsonable, sort_keys=True),
                    "dropped": None if g["dropped"] is None else json.dumps(g["dropped"], default=_jsonable),
                }
            )
    return rows


def _jsonable(x: Any) -> Any:
    if hasattr(x, "tolist"):
        return x.tolist()
    raise TypeError(f"{type(x).__name__} is not JSON")


def _plan_task(hand: str, obj: str, seed: int, settings: dict):
    return _timed(f"{hand} | {obj} | seed {seed}", _plan_rows, hand, obj, seed, settings)


def _run(task, jobs: list[tuple], use_ray: bool) -> tuple[list[dict], list[TaskStats]]:
    if use_ray:
        import ray

        if not ray.is_initialized():
            raise RuntimeError("call ray.init() first (ray.init(num_cpus=2) for a local cluster)")
        remote = ray.remote(num_cpus=1)(task)
        results = ray.get([remote.remote(*job) for job in jobs])
    else:
        results = [task(*job) for job in jobs]
    rows: list[dict] = []
    stats: list[TaskStats] = []
    for r, s in results:  # job order, whatever order the tasks ran in
        rows.extend(r)
        stats.append(s)
    return rows, stats


def plan_dataset(
    hands: Iterable[str | os.PathLike],
    objects: Iterable[str | os.PathLike],
    seeds: Iterable[int] = (1,),
    out: str | os.PathLike | None = None,
    use_ray: bool = True,
    **settings: Any,
):
    """Plan grasps for every hand x object x seed, one task each.

    `hands`: built-in names or hand files; `objects`: `box:X,Y,Z`, `sphere:R`,
    `cylinder:R,H` (hand's unit) or mesh/object files; `settings`: those of
    `graspkit.plan` (samples, metric, mu, fmin, fmax, step, contact). Returns
    (pyarrow.Table with one row per evaluated grasp, kept ones ranked first, and
    list of TaskStats); writes the table to `out` (Parquet) when given.
    """
    unknown = set(settings) - set(PLAN_DEFAULTS)
    if unknown:
        raise graspkit.InputError(f"unknown planner setting(s): {', '.join(sorted(unknown))}")
    full = {**PLAN_DEFAULTS, **settings}
    jobs = [
        (os.fspath(h), os.fspath(o), int(s), full)
        for h in hands
        for o in objects
        for s in seeds
    ]
    rows, stats = _run(_plan_task, jobs, use_ray)
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=_plan_schema())
    if out is not None:
        write_parquet(table, out)
    return table, stats


# ------------------------------------------------------------------ replay


def _replay_schema():
    import pyarrow as pa

    f64 = pa.float64()
    return pa.schema(
        [
            ("recording", pa.string()),
            ("recording_sha256", pa.string()),
            ("config", pa.string()),
            ("graspkit_version", pa.string()),
            ("seq", pa.int64()),
            ("time_ns", pa.uint64()),
            ("status", pa.uint8()),
            ("status_message", pa.string()),
            ("joint_names", pa.list_(pa.string())),
            ("joint_positions", pa.list_(f64)),
            ("contact_points", pa.list_(f64)),
            ("contact_normals", pa.list_(f64)),
            ("grasp_matrix", pa.list_(f64)),
            ("grasp_matrix_cols", pa.uint32()),
            ("stiffness", pa.list_(f64)),
            ("internal_forces_dim", pa.uint32()),
            ("rigid_body_motions_dim", pa.uint32()),
            ("min_singular_value_g", f64),
            ("isotropy_index", f64),
            ("manipulability_ellipsoid_volume", f64),
            ("dist_singular_configuration", f64),
            ("uniformity_of_transformation", f64),
            ("ferrari_canny", f64),
            ("ferrari_canny_age_s", f64),
            ("forces_status", pa.uint8()),
            ("contact_forces", pa.list_(f64)),
            ("contact_moments", pa.list_(f64)),
            ("friction_margin", f64),
            ("forces_age_s", f64),
            ("synergy_reference", pa.list_(f64)),
        ]
    )


def _flat(x: Any) -> list[float]:
    return np.asarray(x, dtype=float).reshape(-1).tolist()


def _replay_rows(recording: str, config: str | None) -> list[dict]:
    result = graspkit.replay(recording, config)
    common = {
        "recording": recording,
        "recording_sha256": _sha256(recording),
        "config": config if config is None else _config_text(config),
        "graspkit_version": graspkit.__version__,
    }
    rows = []
    for seq, (t, m) in enumerate(result):
        rows.append(
            {
                **common,
                "seq": seq,
                "time_ns": t,
                "status": m["status"],
                "status_message": m["status_message"],
                "joint_names": list(m["joint_names"]),
                "joint_positions": _flat(m["joint_positions"]),
                "contact_points": _flat(m["contact_points"]),
                "contact_normals": _flat(m["contact_normals"]),
                "grasp_matrix": _flat(m["grasp_matrix"]),
                "grasp_matrix_cols": m["grasp_matrix_cols"],
                "stiffness": _flat(m["stiffness"]),
                "internal_forces_dim": m["internal_forces_dim"],
                "rigid_body_motions_dim": m["rigid_body_motions_dim"],
                "min_singular_value_g": m["min_singular_value_g"],
                "isotropy_index": m["isotropy_index"],
                "manipulability_ellipsoid_volume": m["manipulability_ellipsoid_volume"],
                "dist_singular_configuration": m["dist_singular_configuration"],
                "uniformity_of_transformation": m["uniformity_of_transformation"],
                "ferrari_canny": m["ferrari_canny"],
                "ferrari_canny_age_s": m["ferrari_canny_age_s"],
                "forces_status": m["forces_status"],
                "contact_forces": _flat(m["contact_forces"]),
                "contact_moments": _flat(m["contact_moments"]),
                "friction_margin": m["friction_margin"],
                "forces_age_s": m["forces_age_s"],
                "synergy_reference": _flat(m["synergy_reference"]),
            }
        )
    return rows


def _config_text(config: str) -> str:
    with open(config, encoding="utf-8") as f:
        return f.read()


def _replay_task(recording: str, config: str | None):
    return _timed(recording, _replay_rows, recording, config)


def replay_dataset(
    recordings: Sequence[str | os.PathLike] | Sequence[tuple[str | os.PathLike, str | os.PathLike | None]],
    config: str | os.PathLike | None = None,
    out: str | os.PathLike | None = None,
    use_ray: bool = True,
):
    """Replay every recording offline through the node's pipeline, one task each.

    `recordings`: paths, or (path, config) pairs; `config`: the node config of the
    paths given alone (None: the one recorded in each file). Returns (pyarrow.Table
    with one row per GraspState, the config's text in every row, and list of
    TaskStats); the measured `compute_time_us` and `force_solve_time_us` are left
    out. Writes the table to `out` (Parquet) when given.
    """
    jobs = []
    for r in recordings:
        path, cfg = r if isinstance(r, tuple) else (r, config)
        jobs.append((os.fspath(path), None if cfg is None else os.fspath(cfg)))
    rows, stats = _run(_replay_task, jobs, use_ray)
    import pyarrow as pa

    table = pa.Table.from_pylist(rows, schema=_replay_schema())
    if out is not None:
        write_parquet(table, out)
    return table, stats


def write_parquet(table, out: str | os.PathLike) -> None:
    """Write a table to a Parquet file (zstd)."""
    import pyarrow.parquet as pq

    pq.write_table(table, os.fspath(out), compression="zstd")


def __getattr__(name: str):
    if name == "PLAN_SCHEMA":
        return _plan_schema()
    if name == "REPLAY_SCHEMA":
        return _replay_schema()
    raise AttributeError(name)
