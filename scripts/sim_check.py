#!/usr/bin/env python3
"""The planner's grasps checked in MuJoCo, an independent physics simulator.

Loads a hand's URDF into MuJoCo (its collision geometry: boxes, cylinders,
spheres, meshes), adds the planned object as a free body, and for each grasp of
`graspkit plan --json` reports sets the joints and the object's pose in the palm
frame, runs mj_forward and reads MuJoCo's contacts (geom margin 2 mm, so that
`dist` is the signed distance of every pair closer than 2 mm; negative:
penetration). Per grasp: the palm's and each link's deepest penetration into the
object, the links within 2 mm of the object that the planner counted neither as
a contact nor as a near miss, and the deepest overlap of two links of different
fingers (pairs that overlap at the open posture, the hand's build, left out).

  sim_check.py stats URDF PLAN.json...     one table row per plan (JSON lines)
  sim_check.py check URDF PLAN.json...     exit 1 unless every kept grasp is
                                           clear and every dropped one is not

`check` asserts: no kept grasp has the palm or a link more than TOL inside the
object or two fingers overlapping by more than TOL (TOL: the planner's
tolerance plus 0.1 mm, printed); every grasp dropped because the palm
penetrates has MuJoCo's palm penetration within 0.1 mm of the depth the planner
reported; every grasp dropped for a finger crossing has the two named links
overlapping in MuJoCo by more than the planner's tolerance.

The plans must be in metres (a URDF hand file without `length_unit: mm`).
"""
import json
import re
import sys

import mujoco
import numpy as np

MARGIN = 0.002
# A finger–finger overlap counted as a crossing in the statistics (m).
CROSSING = 1e-4
# Slack of the check beyond the planner's tolerance (m).
SLACK = 1e-4


def load(urdf_path, obj):
    spec = mujoco.MjSpec.from_file(urdf_path)
    # A free body, not a mocap one: MuJoCo does not collide two static bodies, and
    # the palm (the URDF's root link) is fused into the static world body.
    body = spec.worldbody.add_body(name="grasp_object")
    body.add_freejoint(name="grasp_object_free")
    shape = obj["shape"]
    if shape == "box":
        geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_BOX, size=[s / 2 for s in obj["size"]])
    elif shape == "sphere":
        geom = body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[obj["radius"], 0, 0])
    elif shape == "cylinder":
        geom = body.add_geom(
            type=mujoco.mjtGeom.mjGEOM_CYLINDER, size=[obj["radius"], obj["height"] / 2, 0]
        )
    else:
        raise SystemExit(f"object shape {shape} is not supported here")
    geom.name = "grasp_object"
    model = spec.compile()
    model.geom_margin[:] = MARGIN
    return model


def quat_wxyz(xyzw):
    x, y, z, w = xyzw
    return np.array([w, x, y, z])


def hand_parts(model, joints):
    """body id -> ("palm", None) or ("link", (finger, link)); fingers start at
    joints whose body hangs from the palm body."""
    palm = None
    parts = {}
    finger, link = -1, 0
    for name in joints:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        if jid < 0:
            raise SystemExit(f"joint {name} is not in the MuJoCo model")
        b = model.jnt_bodyid[jid]
        parent = model.body_parentid[b]
        if palm is None:
            palm = parent
        if parent == palm:
            finger, link = finger + 1, 0
        else:
            link += 1
        parts[b] = ("link", (finger, link))
    parts[palm] = ("palm", None)
    return parts


def measure(model, data, plan, grasp):
    joints = plan["joints"]
    parts = hand_parts(model, joints)
    for name, q in zip(joints, grasp["q"]):
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        data.qpos[model.jnt_qposadr[jid]] = q
    # Object pose in the palm frame: hand⁻¹ · object.
    hq = quat_wxyz(grasp["pose"]["quaternion_xyzw"])
    ht = np.array(grasp["pose"]["translation"])
    oq = quat_wxyz(plan["object"]["quaternion_xyzw"])
    ot = np.array(plan["object"]["position"])
    hinv = np.zeros(4)
    mujoco.mju_negQuat(hinv, hq)
    rel = np.zeros(3)
    mujoco.mju_rotVecQuat(rel, ot - ht, hinv)
    relq = np.zeros(4)
    mujoco.mju_mulQuat(relq, hinv, oq)
    free = model.jnt_qposadr[mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, "grasp_object_free")]
    data.qpos[free : free + 3] = rel
    data.qpos[free + 3 : free + 7] = relq
    mujoco.mj_forward(model, data)
    obj_geom = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_GEOM, "grasp_object")
    palm_dist = None
    link_dist = {}
    cross = {}
    for c in data.contact[: data.ncon]:
        g1, g2 = c.geom1, c.geom2
        d = float(c.dist)
        if obj_geom in (g1, g2):
            other = g2 if g1 == obj_geom else g1
            kind, key = parts.get(model.geom_bodyid[other], (None, None))
            if kind == "palm":
                palm_dist = d if palm_dist is None else min(palm_dist, d)
            elif kind == "link":
                link_dist[key] = min(link_dist.get(key, d), d)
            continue
        a = parts.get(model.geom_bodyid[g1], (None, None))
        b = parts.get(model.geom_bodyid[g2], (None, None))
        if a[0] == "link" and b[0] == "link" and a[1][0] != b[1][0]:
            key = tuple(sorted([a[1], b[1]]))
            cross[key] = min(cross.get(key, d), d)
    return palm_dist, link_dist, cross


def built_in(model, data, plan):
    """Link pairs of different fingers that overlap at the open posture (q = 0
    within the limits), the object far away: the hand's build, which neither the
    planner nor these statistics count as crossings."""
    q = []
    for name in plan["joints"]:
        jid = mujoco.mj_name2id(model, mujoco.mjtObj.mjOBJ_JOINT, name)
        lo, hi = model.jnt_range[jid]
        q.append(min(max(0.0, lo), hi))
    far = {"pose": {"translation": [0.0, 0.0, 0.0], "quaternion_xyzw": [0, 0, 0, 1]}, "q": q}
    saved = plan["object"]
    plan = dict(plan, object=dict(saved, position=[10.0, 10.0, 10.0]))
    _, _, cross = measure(model, data, plan, far)
    return {k for k, d in cross.items() if d < -CROSSING}


def grasps(plan):
    for g in plan["grasps"]:
        yield g, None
    for g in plan["dropped"]:
        yield g, g["dropped"]


def stats(urdf, path):
    plan = json.load(open(path))
    model = load(urdf, plan["object"])
    data = mujoco.MjData(model)
    tol = 5e-5  # the planner's default tolerance in metres
    build = built_in(model, data, plan)
    rows = {"kept": [], "all": []}
    for g, dropped in grasps(plan):
        palm, links, cross = measure(model, data, plan, g)
        cross = {k: d for k, d in cross.items() if k not in build}
        contacts = {(c["finger"], c["link"]) for c in g["contacts"]}
        near = {(n["finger"], n["link"]) for n in g["near_misses"] if n["part"] == "link"}
        pen = max([0.0] + [-d for d in links.values()] + ([-palm] if palm is not None else []))
        uncounted = [
            k for k, d in links.items() if tol < d <= MARGIN and k not in contacts and k not in near
        ]
        palm_uncounted = (
            palm is not None
            and tol < palm <= MARGIN
            and not any(n["part"] == "palm" for n in g["near_misses"])
        )
        r = {
            "penetration": pen,
            "palm_penetration": max(0.0, -palm) if palm is not None else 0.0,
            "near_links": sum(1 for k, d in links.items() if tol < d <= MARGIN and k not in contacts),
            "uncounted": len(uncounted) + int(palm_uncounted),
            "crossing": max([0.0] + [-d for d in cross.values()]),
        }
        rows["all"].append(r)
        if dropped is None:
            rows["kept"].append(r)

    def summary(rs):
        return {
            "grasps": len(rs),
            "penetration_over_2mm": sum(r["penetration"] > 0.002 for r in rs),
            "palm_penetration_over_2mm": sum(r["palm_penetration"] > 0.002 for r in rs),
            "worst_penetration_mm": 1e3 * max([0.0] + [r["penetration"] for r in rs]),
            "with_near_links": sum(r["near_links"] > 0 for r in rs),
            "with_uncounted_near": sum(r["uncounted"] > 0 for r in rs),
            "finger_crossings": sum(r["crossing"] > CROSSING for r in rs),
            "worst_crossing_mm": 1e3 * max([0.0] + [r["crossing"] for r in rs]),
        }

    reasons = {}
    for g in plan["dropped"]:
        key = re.sub(r"[-+0-9.e]+", "#", g["dropped"])
        key = "palm" if "palm" in key else "crossing" if "cross" in key else "contacts"
        reasons[key] = reasons.get(key, 0) + 1
    return {
        "plan": path,
        "object": plan["object"],
        "samples": plan["samples"],
        "kept_count": plan["kept"],
        "dropped": reasons,
        "all": summary(rows["all"]),
        "kept": summary(rows["kept"]),
    }


def check(urdf, path):
    plan = json.load(open(path))
    model = load(urdf, plan["object"])
    data = mujoco.MjData(model)
    tol = 5e-5 + SLACK
    failures = []
    counts = {"kept": 0, "palm": 0, "crossing": 0}
    build = built_in(model, data, plan)
    for g, dropped in grasps(plan):
        palm, links, cross = measure(model, data, plan, g)
        cross = {k: d for k, d in cross.items() if k not in build}
        i = g["index"]
        if dropped is None:
            counts["kept"] += 1
            if palm is not None and palm < -tol:
                failures.append(f"kept grasp {i}: palm {palm:.3e} inside")
            for k, d in links.items():
                if d < -tol:
                    failures.append(f"kept grasp {i}: finger {k[0]} link {k[1]} {d:.3e} inside")
            for k, d in cross.items():
                if d < -tol:
                    failures.append(f"kept grasp {i}: links {k} overlap by {-d:.3e}")
        elif "palm penetrates" in dropped:
            counts["palm"] += 1
            depth = float(dropped.rsplit(" ", 1)[1])
            got = -palm if palm is not None else 0.0
            if abs(got - depth) > SLACK:
                failures.append(f"dropped grasp {i}: {dropped}, MuJoCo {got:.3e}")
        elif "cross" in dropped:
            counts["crossing"] += 1
            n = [int(w) for w in dropped.split() if w.isdigit()]
            key = tuple(sorted([(n[0], n[1]), (n[2], n[3])]))
            got = -cross.get(key, 1.0)
            if got <= 5e-5:
                failures.append(f"dropped grasp {i}: {dropped}, MuJoCo overlap {got:.3e}")
    print(f"{path}: {counts}, tolerance {tol:.1e} m")
    for f in failures:
        print(f)
    return not failures, counts


def main():
    if len(sys.argv) < 4 or sys.argv[1] not in ("stats", "check"):
        raise SystemExit(__doc__)
    mode, urdf, plans = sys.argv[1], sys.argv[2], sys.argv[3:]
    if mode == "stats":
        for p in plans:
            print(json.dumps(stats(urdf, p)))
        return
    ok = True
    total = {"kept": 0, "palm": 0, "crossing": 0}
    for p in plans:
        good, counts = check(urdf, p)
        ok &= good
        for k in total:
            total[k] += counts[k]
    print(json.dumps(total))
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()
