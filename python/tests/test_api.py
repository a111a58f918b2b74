"""The API: hands, scenarios from parts, views, errors naming the field, the GIL."""

import threading
import time

import numpy as np
import pytest

import graspkit as gk
from conftest import ROOT

TRIPOD = ROOT / "config" / "scenarios" / "tripod.json"


def tripod_from_parts():
    hand = gk.Hand("paradigmatic")
    contacts = [gk.Contact(finger=f, link=3, alpha=1.0) for f in range(3)]
    return gk.grasp(hand, contacts, q="santello_mean", synergies=gk.Synergies.santello(4),
                    delta_zr=[0, 1, 0, 0], name="tripod")


def test_hands():
    assert "paradigmatic" in gk.hand_names()
    h = gk.Hand("paradigmatic")
    assert (h.nq, h.n_fingers, h.length_unit) == (20, 5, "mm")
    assert len(h.joint_names) == 20
    urdf = gk.Hand(ROOT / "config" / "hands" / "three_fingered.urdf")
    assert urdf.length_unit == "m" and urdf.nq == 8
    hand_file = gk.Hand(ROOT / "config" / "hands" / "modular.yaml")
    assert hand_file.nq == 9


def test_grasp_from_parts_equals_the_scenario_file():
    a, b = tripod_from_parts().analyze(), gk.Grasp(TRIPOD).analyze()
    for k in ["G", "J", "H", "V", "P", "Q", "T", "Y", "K", "E"]:
        assert np.array_equal(getattr(a, k), getattr(b, k)), k
    assert a.epsilon == b.epsilon


def test_the_solver_is_chosen_and_named():
    g = gk.Grasp(ROOT / "config" / "scenarios" / "tripod.json")
    fast, exact = g.optimize(), g.optimize(solver="clarabel")
    assert exact["solver"] == "clarabel"
    assert fast["solver"] in ("active_set", "dense_ipm", "clarabel")
    assert fast["status"] == exact["status"] == "optimal"
    lf, le = np.asarray(fast["lambda"]), np.asarray(exact["lambda"])
    assert np.abs(lf - le).max() <= 1e-6 * max(1.0, np.abs(le).max())


def test_santello_synergies():
    S, q0 = gk.santello(4)
    assert S.shape == (20, 4) and q0.shape == (20,)
    g = gk.grasp("paradigmatic", [gk.Contact(f, 3) for f in range(3)], q=q0,
                 synergies=gk.Synergies.matrix(S))
    assert np.array_equal(g.S, S)
    with pytest.raises(gk.InputError) as e:
        gk.santello(99)
    assert e.value.field == "n"


def test_analyze_at_other_joint_values():
    g = gk.Grasp(TRIPOD)
    q = g.q.copy()
    q[1] += 0.05
    a, b = g.analyze(), g.analyze(q)
    assert not np.array_equal(a.J, b.J)
    assert np.array_equal(b.q, q)
    assert np.array_equal(g.analyze(list(q)).J, b.J)


def test_matrices_are_read_only_views_of_the_analysis():
    a = gk.Grasp(TRIPOD).analyze()
    G1, G2 = a.G, a.G
    assert np.shares_memory(G1, G2)
    assert G1.base is not None and not G1.flags.writeable
    assert G1.flags.f_contiguous
    with pytest.raises(ValueError):
        G1[0, 0] = 1.0
    del a
    assert np.isfinite(G1).all()  # the view keeps the analysis alive


def test_errors_name_the_field():
    hand = gk.Hand("paradigmatic")
    with pytest.raises(gk.InputError) as e:
        gk.grasp(hand, [gk.Contact(finger=9, link=3)], q="santello_mean")
    assert "contacts[0].finger" in str(e.value)
    g = gk.Grasp(TRIPOD)
    with pytest.raises(gk.InputError) as e:
        g.analyze(np.zeros(7))
    assert e.value.field == "q"
    q = g.q.copy()
    q[3] = np.nan
    with pytest.raises(gk.InputError) as e:
        g.analyze(q)
    assert e.value.field == "q[3]"
    with pytest.raises(gk.InputError) as e:
        g.analyze("abc")
    assert e.value.field == "q"
    with pytest.raises(gk.InputError) as e:
        gk.Hand("no_such_hand")
    assert "no_such_hand" in str(e.value)
    with pytest.raises(gk.InputError) as e:
        gk.Grasp({"name": "x", "hand": "paradigmatic", "q": "santello_mean", "contacts": [], "colour": 1})
    assert "colour" in str(e.value)
    with pytest.raises(gk.InputError) as e:
        g.optimize(objective="fastest")
    assert e.value.field == "objective"
    with pytest.raises(gk.InputError) as e:
        g.optimize(solver="fastest")
    assert e.value.field == "solver"
    with pytest.raises(gk.InputError) as e:
        gk.plan("three_fingered", "box:50,50,50", samples=0)
    assert e.value.field == "samples"
    with pytest.raises(gk.InputError) as e:
        gk.plan("three_fingered", "box:50,50,50", metric="beauty")
    assert e.value.field == "metric"
    with pytest.raises(gk.InputError) as e:
        gk.plan("three_fingered", "box:50,50,50", epsilon_edges=2)
    assert e.value.field == "epsilon_edges"
    with pytest.raises(gk.InputError) as e:
        gk.plan("three_fingered", "box:50,50,50", torsional_coefficient=0.0)
    assert e.value.field == "torsional_coefficient"
    with pytest.raises(gk.InputError) as e:
        g.analyze().ferrari_canny(mu=-1)
    assert e.value.field == "mu"
    with pytest.raises(gk.InputError) as e:
        g.analyze().quasistatic_solution([1.0])
    assert e.value.field == "delta_zr"
    with pytest.raises(OSError):
        gk.Grasp(ROOT / "no" / "such.json")
    with pytest.raises(OSError):
        gk.read_recording(ROOT / "no" / "such.mcap")
    assert issubclass(gk.InputError, ValueError)


def test_singular_grasp_is_a_status():
    # One hard contact: G·Kc·Gᵀ is singular.
    g = gk.grasp("paradigmatic", [gk.Contact(1, 3)], q="santello_mean", object_center=[0, 0, 0])
    a = g.analyze()
    assert a.status == "singular_grasp"
    with pytest.raises(RuntimeError):
        a.E
    assert a.G.shape == (6, 3)


def test_long_calls_release_the_gil():
    ticks = []
    done = threading.Event()

    def work():
        gk.plan("three_fingered", "box:50,50,50", samples=100, threads=1)
        done.set()

    t = threading.Thread(target=work)
    t.start()
    while not done.is_set():
        ticks.append(time.perf_counter())
        time.sleep(0.001)
    t.join()
    # The main thread ran while the planner did (it holds the GIL for none of it).
    assert len(ticks) > 5, len(ticks)


def test_plan_is_the_same_on_any_number_of_threads():
    a = gk.plan("three_fingered", "box:50,50,50", samples=16, seed=5, threads=1)
    b = gk.plan("three_fingered", "box:50,50,50", samples=16, seed=5, threads=2)
    assert [g["index"] for g in a["grasps"]] == [g["index"] for g in b["grasps"]]
    for x, y in zip(a["grasps"], b["grasps"]):
        assert np.array_equal(x["q"], y["q"])


def test_read_recording():
    bag = ROOT / "bags" / "paradigmatic_santello1_tripod.mcap"
    msgs = list(gk.read_recording(bag))
    topics = {}
    for topic, t, m in msgs:
        topics[topic] = topics.get(topic, 0) + 1
    assert topics["/joint_states"] == 300, topics
    assert topics["/grasp/contacts"] == 1, topics
    js = next(m for topic, t, m in msgs if topic == "/joint_states")
    assert js["position"].dtype == np.float64 and js["position"].shape == (20,)
    times = [t for _, t, _ in msgs]
    assert times == sorted(times)


def test_read_recording_streams():
    bag = ROOT / "bags" / "paradigmatic_santello1_tripod.mcap"
    whole = [(topic, t) for topic, t, _ in gk.read_recording(bag)]
    assert len(whole) > 300
    # Leaving the loop early, and several readers at once, each in order.
    first = gk.read_recording(bag)
    second = gk.read_recording(bag)
    head = [next(first)[:2] for _ in range(10)]
    assert head == whole[:10]
    assert [(topic, t) for topic, t, _ in second] == whole
    first.close()
    with pytest.raises(StopIteration):
        next(first)
    # The native reader ends, and stays ended.
    native = gk._native.read_recording(bag)
    assert sum(1 for _ in native) == len(whole)
    with pytest.raises(StopIteration):
        next(native)


def test_read_recording_of_a_file_that_is_not_one(tmp_path):
    junk = tmp_path / "junk.mcap"
    junk.write_bytes(b"not a recording at all")
    with pytest.raises(OSError, match="junk.mcap"):
        list(gk.read_recording(junk))


def test_replay_states():
    bag = ROOT / "bags" / "paradigmatic_santello1_tripod.mcap"
    r = gk.replay(bag, ROOT / "bags" / "paradigmatic_santello.yaml")
    states = [m for _, m in r]
    assert sum(1 for m in states if m["status"] == 0) == 301
    last = states[-1]
    assert last["grasp_matrix"].shape == (6, 9)
    assert last["stiffness"].shape == (6, 6)
    assert last["contact_points"].shape == (3, 3)
    # SI: the tripod's contact points are centimetres from the palm, in metres.
    assert 0.01 < np.abs(last["contact_points"]).max() < 0.3


def test_a_reused_workspace_gives_the_results_of_a_fresh_one():
    g = gk.Grasp(TRIPOD)
    q = g.q.copy()
    q[2] -= 0.1
    for _ in range(3):
        g.analyze()  # dropped at once: its workspace goes back to the grasp's pool
    reused = g.analyze(q)
    fresh = gk.Grasp(TRIPOD).analyze(q)
    for k in ["G", "J", "V", "P", "Q", "T", "Y", "K", "E"]:
        assert np.array_equal(getattr(reused, k), getattr(fresh, k)), k
    assert reused.quality == fresh.quality
    assert reused.epsilon == fresh.epsilon
