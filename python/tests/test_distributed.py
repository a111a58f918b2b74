"""graspkit.distributed on a local Ray cluster (2 CPUs, loopback, no dashboard):
the rows equal a one-process run's, and the Parquet file holds them."""

import json
import os

import pyarrow.parquet as pq
import pytest
import ray

import graspkit as gk
from graspkit import distributed as gd
from conftest import ROOT

HANDS = ["three_fingered", "underactuated1"]
OBJECTS = ["box:50,50,50", "sphere:30"]
SEEDS = [1, 2]


@pytest.fixture(scope="module")
def cluster():
    os.environ["RAY_USAGE_STATS_ENABLED"] = "0"
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, _node_ip_address="127.0.0.1")
    yield
    ray.shutdown()


def test_plan_dataset_on_ray_equals_one_process(cluster, tmp_path):
    out = tmp_path / "plans.parquet"
    table, tasks = gd.plan_dataset(HANDS, OBJECTS, seeds=SEEDS, samples=8, out=out)
    local, _ = gd.plan_dataset(HANDS, OBJECTS, seeds=SEEDS, samples=8, use_ray=False)
    assert table.num_rows > 0
    assert table.equals(local)
    assert pq.read_table(out).equals(table)
    assert len(tasks) == len(HANDS) * len(OBJECTS) * len(SEEDS)
    assert all(t.seconds > 0 and t.peak_rss_mib > 0 for t in tasks)
    rows = table.to_pylist()
    # Each row says how to make it again.
    r = next(r for r in rows if r["kept"] and r["rank"] == 0)
    settings = json.loads(r["settings"])
    again = gk.plan(r["hand"], r["object"], seed=r["seed"], threads=1, **settings)
    assert again["grasps"][0]["index"] == r["index"]
    assert again["grasps"][0]["q"].tolist() == r["q"]
    assert r["graspkit_version"] == gk.__version__
    assert {(x["hand"], x["object"], x["seed"]) for x in rows} <= {
        (h, o, s) for h in HANDS for o in OBJECTS for s in SEEDS
    }


def test_replay_dataset_on_ray_equals_one_process(cluster, tmp_path):
    bags = [
        (ROOT / "bags" / "paradigmatic_santello1_tripod.mcap", ROOT / "bags" / "paradigmatic_santello.yaml"),
        (ROOT / "bags" / "underactuated1_gz_contacts.mcap", ROOT / "bags" / "underactuated1_gz.yaml"),
    ]
    out = tmp_path / "replays.parquet"
    table, tasks = gd.replay_dataset(bags, out=out)
    local, _ = gd.replay_dataset(bags, use_ray=False)
    assert table.equals(local)
    assert pq.read_table(out).equals(table)
    assert len(tasks) == 2
    rows = table.to_pylist()
    assert {r["recording"] for r in rows} == {str(b) for b, _ in bags}
    assert all(len(r["recording_sha256"]) == 64 and "hand:" in r["config"] for r in rows)
    tripod = [r for r in rows if "tripod" in r["recording"]]
    assert sum(r["status"] == 0 for r in tripod) == 301


def test_a_bad_setting_is_refused_before_any_task():
    with pytest.raises(gk.InputError):
        gd.plan_dataset(HANDS, OBJECTS, samples=8, colour="red", use_ray=False)
