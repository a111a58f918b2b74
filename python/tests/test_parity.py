"""The Python results equal the command line's, on every SynGrasp reference case."""

import json

import numpy as np
import pytest

import graspkit as gk
from conftest import ROOT, cases, cli_json, run_cli

CASES = cases()


def test_there_are_reference_cases():
    assert len(CASES) >= 10, CASES


def same(name, py, cli):
    """Equal to the bit (the same library computed both; JSON round-trips f64)."""
    cli = np.asarray(cli, dtype=float)
    py = np.asarray(py, dtype=float)
    assert py.shape == cli.shape, f"{name}: shape {py.shape} != {cli.shape}"
    assert np.array_equal(py, cli, equal_nan=True), (
        f"{name}: max difference {np.nanmax(np.abs(py - cli)) if py.size else 0}"
    )


@pytest.mark.parametrize("case", CASES, ids=[c.name.removesuffix(".scenario.json") for c in CASES])
def test_analyze_equals_cli(case, graspkit_bin):
    out = run_cli(graspkit_bin, "analyze", str(case))
    grasp = gk.Grasp(case)
    a = grasp.analyze()
    if out.returncode != 0:
        # The command line refuses a singular grasp; Python reports it as a status.
        assert "singular" in out.stderr, out.stderr
        assert a.status != "ok"
        return
    r = json.loads(out.stdout)
    assert a.status == "ok"
    for key in ["H", "G", "J", "S", "JS", "V", "P", "Q", "T", "Y", "Vq", "Pq", "K"]:
        same(key, getattr(a, key), r[key])
    if "X" in r:
        same("X", a.X, r["X"])
    else:
        assert a.X is None
    same("q", a.q, r["q"])
    same("fingertips", a.fingertips, r["fingertips"])
    same("contact_points", a.contact_points, r["contact_points"])
    same("contact_normals", a.contact_normals, r["contact_normals"])
    same("object_center", a.object_center, r["object_center"])
    assert a.internal_forces_dim == r["internal_forces_dim"]
    same("E", a.E, np.reshape(r["internal_forces_basis"], (grasp.nl, -1)))
    rb = a.rigid_body_motions()
    assert rb["dim"] == r["rb_dim"]
    if r["rb_dim"]:
        for k in ["Zrb", "Urb", "Qrb"]:
            same(k, rb[k], r["rb_" + k])
        # The norms here are numpy's (another summation order): equal to rounding.
        assert np.isclose(np.linalg.norm(rb["Lrb"]), r["rb_Lrb_norm"], rtol=1e-12, atol=0)
        assert np.isclose(np.linalg.norm(rb["Trb"]), r["rb_Trb_norm"], rtol=1e-12, atol=0)
    for k, v in r["quality"].items():
        assert a.quality[k] == v, k
    km = a.kinematic_manipulability()
    if "kin_manipulability_eigenvalues" in r:
        same("kin eigenvalues", km["eigenvalues"], r["kin_manipulability_eigenvalues"])
        same("kin u", km["output_directions"], r["kin_manipulability_u_directions"])
        same("kin zr", km["input_directions"], r["kin_manipulability_zr_directions"])
    fm = a.force_manipulability()
    if "force_manipulability_eigenvalues" in r:
        same("force eigenvalues", fm["eigenvalues"], r["force_manipulability_eigenvalues"])
    ga = a.grasp_analysis()
    for k in ["active_internal_forces", "internal_motions", "structural_forces"]:
        assert ga[k].shape[1] == r["grasp_analysis"][k + "_dim"], k
    eps = a.ferrari_canny()
    for k, v in r["ferrari_canny"].items():
        if k == "weakest_direction":
            same(k, eps[k], v)
        else:
            assert eps[k] == v, k
    assert a.epsilon == r["ferrari_canny"]["epsilon"]
    if grasp.delta_zr is not None:
        sol = a.quasistatic_solution(grasp.delta_zr)
        for k, v in sol.items():
            same(k, v, r[k])


def strip_timing(report):
    """Measured times are not results."""
    if isinstance(report, dict):
        return {k: strip_timing(v) for k, v in report.items() if not k.endswith(("_ms", "_us", "time_s"))}
    if isinstance(report, list):
        return [strip_timing(v) for v in report]
    return report


def plain(x):
    """numpy arrays as the lists the command line prints."""
    if isinstance(x, dict):
        return {k: plain(v) for k, v in x.items()}
    if isinstance(x, list):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return x.tolist()
    return x


@pytest.mark.parametrize("objective", ["margin", "min_normal", "min_torque"])
def test_optimize_equals_cli(objective, graspkit_bin):
    tripod = ROOT / "config" / "scenarios" / "tripod.json"
    r = cli_json(graspkit_bin, "optimize", str(tripod), "--objective", objective)
    py = gk.Grasp(tripod).optimize(objective=objective)
    assert plain(strip_timing(py)) == strip_timing(r)


def test_plan_equals_cli(graspkit_bin):
    args = ["--hand", "three_fingered", "--object", "box:50,50,50", "--samples", "12", "--seed", "3"]
    r = cli_json(graspkit_bin, "plan", *args)
    py = gk.plan("three_fingered", "box:50,50,50", samples=12, seed=3, threads=1)
    assert plain(strip_timing(py)) == strip_timing(r)
    assert isinstance(py["grasps"][0]["q"], np.ndarray)


def test_map_synergies_equals_cli(graspkit_bin):
    q = "0.7854,1.0472,1.0472,0.7854,1.0472,1.0472,0.7854,1.0472,1.0472"
    r = cli_json(graspkit_bin, "map-synergies", "--human", "paradigmatic", "--synergies", "5",
                 "--robot", "modular", "--robot-q", q)
    py = gk.map_synergies("modular", [float(x) for x in q.split(",")], synergies=5)
    S, q0 = py.pop("S"), py.pop("q0")
    assert plain(strip_timing(py)) == strip_timing(r)
    assert S.shape == (9, 5)
    same("q0", q0, [float(x) for x in q.split(",")])


def test_replay_equals_cli(graspkit_bin, tmp_path):
    bag = ROOT / "bags" / "paradigmatic_santello1_tripod.mcap"
    config = ROOT / "bags" / "paradigmatic_santello.yaml"
    out = tmp_path / "results.mcap"
    res = run_cli(graspkit_bin, "replay", str(bag), "--config", str(config), "--out", str(out))
    assert res.returncode == 0, res.stderr
    cli_states = [m for topic, t, m in gk.read_recording(out) if topic.endswith("grasp/state")]
    py = gk.replay(bag, config)
    assert len(py) == len(cli_states) > 300
    for (t, a), b in zip(py, cli_states):
        assert plain(strip_timing(a)) == plain(strip_timing(b))
