"""rclpy tests of `graspkit node`: the reference tripod grasp in SI, and one test per
robustness case. Numbers are checked against SynGrasp's own results
(tests/data/syngrasp/paradigmatic_tripod_santello4.expected.json, in mm) converted to SI
here, and against numpy computations of the same quantities."""

import math
import signal
import time

import numpy as np
import pytest
import rclpy

from conftest import CONFIG, FINGERS, JOINT_NAMES, TRIPOD, Harness, NodeProcess, all_floats
from sensor_msgs.msg import JointState
from graspkit_msgs.msg import GraspState, HandContact


def mat(msg):
    return np.array(msg.grasp_matrix).reshape(6, msg.grasp_matrix_cols)


def assert_close(actual, expected, rel=1e-9, what=""):
    actual, expected = np.asarray(actual, float), np.asarray(expected, float)
    assert actual.shape == expected.shape, f"{what}: shape {actual.shape} vs {expected.shape}"
    tol = rel * max(1.0, float(np.abs(expected).max()))
    err = float(np.abs(actual - expected).max())
    assert err <= tol, f"{what}: max error {err:g} > {tol:g}\n{actual}\nvs\n{expected}"


def no_nan(msg):
    bad = [v for v in all_floats(msg) if not math.isfinite(v)]
    assert not bad, f"non-finite values in GraspState: {bad[:5]}"


def tripod_state(h, ref):
    h.send_contacts(TRIPOD)
    return h.send_joints(JOINT_NAMES, ref["q"])


def skew(r):
    return np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])


def grasp_matrix_from_geometry(s):
    """G of hard-finger contacts from the published contact points and object centre:
    [I; [p_i - o]x] per contact (independent of the node's G)."""
    o = np.array([s.object_center.x, s.object_center.y, s.object_center.z])
    blocks = []
    for p in s.contact_points:
        r = np.array([p.x, p.y, p.z]) - o
        blocks.append(np.vstack([np.eye(3), skew(r)]))
    return np.hstack(blocks)


def reference_g_si(ref):
    g = np.array(ref["G"], float)
    g[3:, :] /= 1000.0  # moment rows are lengths: mm -> m
    return g


def check_forces(s, w, g, fmin=1.0, fmax=30.0):
    """Equilibrium G λ = −w (1e-6 relative), each hard-finger force inside its friction
    cone and within [fmin, fmax], and friction_margin = min μλₙ − ‖λₜ‖, in numpy."""
    assert s.forces_status == GraspState.FORCES_OPTIMAL, s.status_message
    assert s.forces_age_s == 0.0 and s.force_solve_time_us > 0.0
    f = np.array([[v.x, v.y, v.z] for v in s.contact_forces])
    assert f.shape == (len(s.contacts), 3)
    assert len(s.contact_moments) == len(s.contacts)
    lam = f.reshape(-1)
    w = np.asarray(w, float)
    resid = g @ lam + w
    scale = max(1.0, float(np.abs(w).max()), float(np.abs(lam).max()))
    assert float(np.abs(resid).max()) <= 1e-6 * scale, f"G λ + w = {resid}"
    margins = []
    for fi, n, c in zip(f, s.contact_normals, s.contacts):
        n = np.array([n.x, n.y, n.z])
        fn = float(fi @ n)
        ft = float(np.linalg.norm(fi - fn * n))
        assert fn >= fmin - 1e-6, f"normal force {fn} < {fmin}"
        assert np.linalg.norm(fi) <= fmax + 1e-6, f"|f| = {np.linalg.norm(fi)} > {fmax}"
        assert ft <= c.friction * fn + 1e-9, f"outside the cone: |ft| {ft} > mu fn {c.friction * fn}"
        margins.append(c.friction * fn - ft)
    assert s.friction_margin == pytest.approx(min(margins), abs=1e-9)
    assert s.friction_margin > 0.0
    return lam


def object_wrench_of(h, s):
    """The grasp/object_wrench published with the GraspState `s` (same stamp)."""
    stamp = (s.header.stamp.sec, s.header.stamp.nanosec)
    h.spin_until(
        lambda: any((m.header.stamp.sec, m.header.stamp.nanosec) == stamp for m in h.wrenches),
        what=f"grasp/object_wrench with stamp {stamp}",
    )
    m = next(m for m in h.wrenches if (m.header.stamp.sec, m.header.stamp.nanosec) == stamp)
    assert m.header.frame_id == "hand"
    f, t = m.wrench.force, m.wrench.torque
    return np.array([f.x, f.y, f.z, t.x, t.y, t.z])


def send_wrench(h, w):
    from geometry_msgs.msg import WrenchStamped

    msg = WrenchStamped()
    msg.header.frame_id = "hand"
    f, t = msg.wrench.force, msg.wrench.torque
    f.x, f.y, f.z, t.x, t.y, t.z = [float(v) for v in w]
    return h.exchange(h.wrench_pub, msg)


def test_tripod_matches_reference_in_si(harness, tripod_reference):
    ref = tripod_reference
    s = tripod_state(harness, ref)
    assert s.status == GraspState.OK, s.status_message
    assert s.header.frame_id == "hand"
    no_nan(s)
    # G: force rows are dimensionless, moment rows are lengths: mm -> m.
    g_ref = np.array(ref["G"], float)
    g_ref[3:, :] /= 1000.0
    assert s.grasp_matrix_cols == 9
    assert_close(mat(s), g_ref, 1e-9, "G")
    pts = [[p.x, p.y, p.z] for p in s.contact_points]
    assert_close(pts, np.array(ref["contact_points"]) / 1000.0, 1e-9, "contact points")
    nrm = [[n.x, n.y, n.z] for n in s.contact_normals]
    assert_close(nrm, ref["contact_normals"], 1e-9, "contact normals")
    c = s.object_center
    assert_close([c.x, c.y, c.z], np.array(ref["object_center"]) / 1000.0, 1e-9, "object center")
    assert s.internal_forces_dim == ref["internal_forces_dim"]
    assert s.rigid_body_motions_dim == ref["rb_dim"]
    # K with unit stiffness in N/mm, N·mm/rad; the test config has the same in SI.
    # Blocks: [N/mm -> N/m (x1000), N/rad; N, N·mm/rad -> N·m/rad (/1000)].
    k_ref = np.array(ref["K"], float)
    k_ref[:3, :3] *= 1000.0
    k_ref[3:, 3:] /= 1000.0
    k = np.array(s.stiffness).reshape(6, 6)
    for (r, cc) in [(slice(0, 3), slice(0, 3)), (slice(0, 3), slice(3, 6)), (slice(3, 6), slice(0, 3)), (slice(3, 6), slice(3, 6))]:
        assert_close(k[r, cc], k_ref[r, cc], 1e-6, f"K block {r},{cc}")
    # Metrics of G in SI, computed here with numpy.
    sv = np.linalg.svd(g_ref, compute_uv=False)
    assert s.min_singular_value_g == pytest.approx(sv.min(), rel=1e-9)
    assert s.isotropy_index == pytest.approx(sv.min() / sv.max(), rel=1e-9)
    # Joint values as sent, by name; synergy reference z = S+(q - q0) = 0 at q = q0.
    assert list(s.joint_names) == JOINT_NAMES
    assert_close(s.joint_positions, ref["q"], 1e-15, "joint positions")
    assert_close(s.synergy_reference, np.zeros(4), 1e-12, "synergy reference")
    # Contacts echoed with friction resolved to the configured default.
    assert [(c.finger, c.link, c.type) for c in s.contacts] == [(f, 3, 0) for f in ("thumb", "index", "middle")]
    assert all(c.friction == 0.5 for c in s.contacts)
    # Optimal forces (no load yet): internal forces only, G λ = 0 with the reference
    # G in SI and with G rebuilt from the published geometry.
    check_forces(s, np.zeros(6), g_ref)
    check_forces(s, np.zeros(6), grasp_matrix_from_geometry(s))
    assert all(m.x == m.y == m.z == 0.0 for m in s.contact_moments)  # hard fingers
    assert s.compute_time_us > 0.0


def test_joint_names_any_order_unknown_ignored_missing_kept(harness, tripod_reference):
    ref = tripod_reference
    tripod_state(harness, ref)
    s_matrix = np.array(ref["S"], float)
    q0 = np.array(ref["q"], float)
    q = q0 + 0.1 * s_matrix[:, 1]
    order = list(reversed(range(20)))
    names = [JOINT_NAMES[i] for i in order] + ["wrist_roll"]
    positions = [q[i] for i in order] + [float("nan")]  # NaN on an unknown joint: ignored
    s = harness.send_joints(names, positions)
    assert s.status == GraspState.OK, s.status_message
    assert_close(s.joint_positions, q, 1e-15, "joint positions")
    assert_close(s.synergy_reference, [0.0, 0.1, 0.0, 0.0], 1e-9, "synergy reference")
    # Only one joint: the others keep their value.
    s = harness.send_joints(["index_j2"], [0.3])
    expected = q.copy()
    expected[JOINT_NAMES.index("index_j2")] = 0.3
    assert_close(s.joint_positions, expected, 1e-15, "joint positions after a partial message")
    # Only unknown names: nothing changes.
    s = harness.send_joints(["base_x", "base_y"], [1.0, 2.0])
    assert s.status == GraspState.OK
    assert_close(s.joint_positions, expected, 1e-15, "joint positions after unknown names")


@pytest.mark.parametrize("case", ["nan", "inf", "length_mismatch"])
def test_bad_joint_state_is_rejected(harness, tripod_reference, case):
    ref = tripod_reference
    good = tripod_state(harness, ref)
    names, positions = list(JOINT_NAMES), list(ref["q"])
    if case == "nan":
        positions[5] = float("nan")
    elif case == "inf":
        positions[7] = float("inf")
    else:
        positions = positions[:-1]
    s = harness.send_joints(names, positions)
    assert s.status == GraspState.INVALID_INPUT
    no_nan(s)
    if case == "length_mismatch":
        assert "20 names but 19 positions" in s.status_message
    else:
        assert JOINT_NAMES[5 if case == "nan" else 7] in s.status_message
    # The previous joint values stay in force.
    assert_close(s.joint_positions, good.joint_positions, 0.0, "joint positions kept")
    key = "rejected_length_mismatch" if case == "length_mismatch" else "rejected_not_finite"
    harness.wait_diagnostics(
        lambda d: int(d["rejected_joint_states"]) >= 1 and int(d[key]) >= 1,
        f"rejected_joint_states and {key} >= 1 in /diagnostics",
    )
    # And the node goes on.
    s = harness.send_joints(JOINT_NAMES, ref["q"])
    assert s.status == GraspState.OK


@pytest.mark.parametrize(
    "contacts,field,reason",
    [
        ([("thumb", 3, 1.0, 0, 0.0), ("pinky", 3, 1.0, 0, 0.0)], "contacts[1].finger", "unknown_finger"),
        ([("thumb", 3, 1.0, 0, 0.0), ("index", 4, 1.0, 0, 0.0)], "contacts[1].link", "link_out_of_range"),
        ([("thumb", 3, 1.5, 0, 0.0), ("index", 3, 1.0, 0, 0.0)], "contacts[0].alpha", "alpha_out_of_range"),
        ([("thumb", 3, -0.1, 0, 0.0)], "contacts[0].alpha", "alpha_out_of_range"),
        ([("thumb", 3, float("nan"), 0, 0.0)], "contacts[0].alpha", "not_finite"),
        ([("thumb", 3, 1.0, 7, 0.0)], "contacts[0].type", "unknown_contact_type"),
    ],
    ids=["unknown_finger", "link_out_of_range", "alpha_above_1", "alpha_below_0", "alpha_nan", "bad_type"],
)
def test_bad_contacts_are_rejected(harness, tripod_reference, contacts, field, reason):
    ref = tripod_reference
    tripod_state(harness, ref)
    s = harness.send_contacts(contacts)
    assert s.status == GraspState.INVALID_INPUT
    assert field in s.status_message, s.status_message
    no_nan(s)
    harness.wait_diagnostics(
        lambda d: int(d["rejected_contacts"]) >= 1 and int(d[f"rejected_{reason}"]) >= 1,
        f"rejected_contacts and rejected_{reason} >= 1 in /diagnostics",
    )
    # The tripod is still the contact set.
    s = harness.send_joints(JOINT_NAMES, ref["q"])
    assert s.status == GraspState.OK and len(s.contacts) == 3


def test_empty_contact_set(harness, tripod_reference):
    tripod_state(harness, tripod_reference)
    s = harness.send_contacts([])
    assert s.status == GraspState.NO_CONTACTS
    assert s.grasp_matrix_cols == 0 and len(s.grasp_matrix) == 0 and len(s.contact_points) == 0
    assert all(v == 0.0 for v in s.stiffness)
    no_nan(s)
    s = harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == GraspState.NO_CONTACTS


def test_singular_grasps(harness, tripod_reference):
    harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    # Two point contacts leave the rotation about their line free.
    s = harness.send_contacts(TRIPOD[:2])
    assert s.status == GraspState.SINGULAR, s.status_message
    assert "singular" in s.status_message
    assert s.grasp_matrix_cols == 6 and len(s.contact_points) == 2
    assert all(v == 0.0 for v in s.stiffness)
    assert s.internal_forces_dim == 0
    no_nan(s)
    # One contact: it is its own centroid, its normal is undefined.
    s = harness.send_contacts(TRIPOD[:1])
    assert s.status == GraspState.SINGULAR
    assert "normal is undefined" in s.status_message
    no_nan(s)


def test_soft_fingers_and_given_center(harness, tripod_reference):
    harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    soft = [(f, 3, 1.0, HandContact.SOFT_FINGER, 0.8) for f in ("thumb", "index", "middle")]
    center = (0.0, 0.06, 0.05)
    s = harness.send_contacts(soft, center=center)
    # With this centre the 4 synergies cannot squeeze every contact to 1 N: the
    # geometry is complete, the forces are infeasible (and say so).
    assert s.status == GraspState.FORCE_INFEASIBLE, s.status_message
    assert s.forces_status == GraspState.FORCES_INFEASIBLE
    assert "min_normal_force" in s.status_message, s.status_message
    assert s.grasp_matrix_cols == 12
    assert [c.friction for c in s.contacts] == [0.8, 0.8, 0.8]
    assert_close([s.object_center.x, s.object_center.y, s.object_center.z], center, 1e-15, "center")
    # Independent check of G for soft fingers: [I; [p-o]x] per force, [0; n] per moment.
    g = mat(s)
    o = np.array(center)
    for i, (p, n) in enumerate(zip(s.contact_points, s.contact_normals)):
        p = np.array([p.x, p.y, p.z])
        n = np.array([n.x, n.y, n.z])
        r = p - o
        cross = np.array([[0, -r[2], r[1]], [r[2], 0, -r[0]], [-r[1], r[0], 0]])
        assert_close(g[:3, 3 * i:3 * i + 3], np.eye(3), 1e-12, "G force block")
        assert_close(g[3:, 3 * i:3 * i + 3], cross, 1e-12, "G moment of force")
        assert_close(g[:, 9 + i], np.concatenate([np.zeros(3), n]), 1e-12, "G soft-finger column")
        assert_close(n, (o - p) / np.linalg.norm(o - p), 1e-12, "normal toward the centre")


def test_soft_finger_forces_balance_with_torsional_moments(harness, tripod_reference):
    """Optimal forces of soft fingers through the node: G (12 columns) balances the
    load with the forces and the torsional moments along the normals, inside the
    elliptic limit surface |(f_t, m/e)| <= mu f_n (e = forces.torsional_coefficient)."""
    ref = tripod_reference
    harness.send_joints(JOINT_NAMES, ref["q"])
    # Two soft fingers and a hard one (with 4 synergies three soft fingers cannot
    # squeeze to fmin at this posture: infeasible, tested above).
    kinds = [HandContact.SOFT_FINGER, HandContact.SOFT_FINGER, HandContact.HARD_FINGER]
    contacts = [(f, 3, 1.0, k, 0.0) for f, k in zip(("thumb", "index", "middle"), kinds)]
    s = harness.send_contacts(contacts)
    assert s.status == GraspState.OK, s.status_message
    assert s.grasp_matrix_cols == 11
    # Weight plus a twist about the vertical: the fingers must use their torsion.
    w = [0.1, 0.0, -1.0, 0.0, 0.0, 0.01]
    s = send_wrench(harness, w)
    assert s.status == GraspState.OK, s.status_message
    no_nan(s)
    assert s.forces_status == GraspState.FORCES_OPTIMAL, s.status_message
    e = 0.002
    f = np.array([[v.x, v.y, v.z] for v in s.contact_forces])
    m = np.array([[v.x, v.y, v.z] for v in s.contact_moments])
    nrm = np.array([[v.x, v.y, v.z] for v in s.contact_normals])
    # Each moment lies along its normal (a soft finger transmits only that component);
    # the hard finger transmits none.
    mn = np.einsum("ij,ij->i", m, nrm)
    assert_close(m, mn[:, None] * nrm, 1e-9, "soft-finger moments along the normals")
    assert mn[2] == 0.0
    lam = np.concatenate([f.reshape(-1), mn[:2]])
    g = mat(s)
    resid = g @ lam + np.array(w)
    assert float(np.abs(resid).max()) <= 1e-6 * max(1.0, float(np.abs(lam).max())), f"G λ + w = {resid}"
    # Independent of the node's G: the net wrench from the published geometry.
    o = np.array([s.object_center.x, s.object_center.y, s.object_center.z])
    net = np.zeros(6)
    for p, fi, mi in zip(s.contact_points, f, m):
        r = np.array([p.x, p.y, p.z]) - o
        net[:3] += fi
        net[3:] += np.cross(r, fi) + mi
    assert_close(net, -np.array(w), 1e-6, "Σ f = −w_f, Σ r×f + m = −w_m")
    margins = []
    for fi, mi, n, c in zip(f, mn, nrm, s.contacts):
        fn = float(fi @ n)
        ft = fi - fn * n
        ell = float(np.linalg.norm(np.concatenate([ft, [mi / e]] if c.type == HandContact.SOFT_FINGER else [ft])))
        assert fn >= 1.0 - 1e-6 and np.linalg.norm(fi) <= 30.0 + 1e-6
        assert ell <= c.friction * fn + 1e-7, f"outside the limit surface: {ell} > {c.friction * fn}"
        margins.append(c.friction * fn - ell)
    assert s.friction_margin == pytest.approx(min(margins), abs=1e-7)
    assert np.abs(mn).max() > 1e-6, "the twist is carried partly by torsion"


def test_undecodable_message_does_not_kill_the_node(harness, node_process, tripod_reference):
    tripod_state(harness, tripod_reference)
    # Raw CDR that is not a HandContactArray: a header, then a contact count of 1000
    # with no data behind it.
    garbage = bytes([0, 1, 0, 0]) + bytes(8) + bytes([1, 0, 0, 0, 0, 0, 0, 0]) + (1000).to_bytes(4, "little")
    for _ in range(5):
        harness.contacts_pub.publish(garbage)

    # Each is answered by an INVALID_INPUT GraspState naming the topic.
    harness.spin_until(
        lambda: any(s.status == GraspState.INVALID_INPUT for s in harness.states),
        what="an INVALID_INPUT GraspState for the undecodable message",
    )
    bad = next(s for s in harness.states if s.status == GraspState.INVALID_INPUT)
    assert bad.status_message.startswith("cannot decode a message on /grasp/contacts: "), bad.status_message
    no_nan(bad)
    _, d = harness.wait_diagnostics(
        lambda d: int(d["undecodable_messages"]) >= 1, "undecodable_messages >= 1 in /diagnostics"
    )
    assert int(d["rejected_undecodable"]) == int(d["undecodable_messages"])
    assert int(d["rejected_contacts"]) >= 1
    assert node_process.alive(), node_process.output()
    # The contact set in force stays.
    s = harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == GraspState.OK and len(s.contacts) == 3


def test_too_many_contacts_are_refused_naming_the_limit(harness, node_process, tripod_reference):
    tripod_state(harness, tripod_reference)
    # 65 contacts: over the default max_contacts = 64.
    many = [(f, 3, (k + 1) / 14, HandContact.HARD_FINGER, 0.0) for k in range(13) for f in FINGERS]
    s = harness.send_contacts(many)
    assert len(many) == 65
    assert s.status == GraspState.INVALID_INPUT
    assert s.status_message == "contacts: 65 contacts, more than max_contacts = 64"
    _, d = harness.wait_diagnostics(lambda d: int(d["rejected_too_many_contacts"]) >= 1,
                                    "rejected_too_many_contacts >= 1")
    # The tripod stays, and joint states are analysed at once.
    t0 = time.monotonic()
    s = harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == GraspState.OK and len(s.contacts) == 3
    assert time.monotonic() - t0 < 2.0
    # 64 are accepted.
    s = harness.send_contacts(many[:64])
    assert s.status != GraspState.INVALID_INPUT, s.status_message
    assert len(s.contacts) == 64
    assert node_process.alive(), node_process.output()


def test_markers_at_their_rate_and_the_last_state_s_markers(harness, tripod_reference):
    tripod_state(harness, tripod_reference)
    n0 = len(harness.markers)
    q = list(tripod_reference["q"])
    j = JOINT_NAMES.index("index_j2")
    stamps = []
    t0 = time.monotonic()
    # About 500 Hz for 0.6 s: GraspStates at that rate, markers at most 30 Hz.
    for k in range(300):
        msg = JointState()
        msg.name = JOINT_NAMES
        q[j] = 0.001 * k
        msg.position = [float(v) for v in q]
        stamps.append(harness.next_stamp())
        msg.header.stamp.sec = stamps[-1]
        harness.js_pub.publish(msg)
        rclpy.spin_once(harness.node, timeout_sec=0)
        while time.monotonic() < t0 + 0.002 * (k + 1):
            pass
    span = time.monotonic() - t0
    last = stamps[-1]

    def marker_stamp(m):
        return m.markers[0].header.stamp.sec if m.markers else None

    # The last state's markers arrive, though no input follows.
    harness.spin_until(lambda: any(marker_stamp(m) == last for m in harness.markers[n0:]),
                       what="the markers of the last GraspState")
    states = [s for s in harness.states if s.header.stamp.sec in stamps]
    markers = [m for m in harness.markers[n0:] if marker_stamp(m) in stamps]
    # More GraspStates than markers arrive (the harness may miss some of either).
    bound = 30 * (span + 0.1) + 2
    assert len(states) > 2 * bound, (len(states), span)
    # At most 30 per second of the burst (+ the first and the held-back last).
    assert 2 <= len(markers) <= bound, (len(markers), len(states), span)
    # Each marker message is a joint state's GraspState's (the latest at its time;
    # a keep-last writer may drop GraspStates the harness has not taken), in order,
    # without repeats.
    ms = [marker_stamp(m) for m in markers]
    assert ms == sorted(set(ms)) and ms[-1] == last


def test_a_config_with_only_the_hand(tmp_path):
    cfg = tmp_path / "one_line.yaml"
    cfg.write_text("hand: three_fingered\n")
    p = NodeProcess(cfg)
    h = None
    try:
        h = Harness()
        h.wait_matched()
        joints = ["finger0_j0", "finger0_j1"] + [f"finger{f}_j{k}" for f in (1, 2) for k in range(3)]
        q = [0.3, 0.6, 0.2, 0.5, 0.9, 0.4, 1.1, 0.7]
        # No default contact set for this hand until one arrives; full actuation.
        s = h.send_joints(joints, q)
        assert s.status == GraspState.NO_CONTACTS, s.status_message
        assert list(s.joint_positions) == pytest.approx(q, abs=1e-15)
        assert len(s.synergy_reference) == 8
        h.send_contacts([(f"finger{f}", n - 1, 1.0, HandContact.HARD_FINGER, 0.0)
                         for f, n in ((0, 2), (1, 3), (2, 3))])
        s = h.send_joints(joints, q)
        assert s.status == GraspState.OK, s.status_message
        assert s.forces_status == GraspState.FORCES_OPTIMAL, s.status_message
        no_nan(s)
        assert "hand `three_fingered`" in p.output()
    finally:
        if h:
            h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def test_diagnostics_and_markers(harness, tripod_reference):
    s = tripod_state(harness, tripod_reference)
    for _ in range(20):
        s = harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    # Counters of one diagnostics message: an input re-sent by `exchange` may add
    # updates before the last joint state is counted, so wait for both.
    status, d = harness.wait_diagnostics(
        lambda d: int(d["updates"]) >= 22 and int(d["received_joint_states"]) >= 21,
        "updates >= 22 and received_joint_states >= 21 in /diagnostics")
    assert status.name.endswith("grasp analysis")
    assert status.level in (0, b"\x00"), status.message  # `byte` is bytes in rclpy
    for key in ["update_rate_hz", "compute_time_us_mean", "compute_time_us_max", "updates",
                "rejected_total", "received_joint_states", "forces"]:
        assert key in d, key
    assert int(d["updates"]) >= 22
    assert float(d["compute_time_us_max"]) > 0.0
    assert int(d["received_joint_states"]) >= 21
    assert d["forces"] == "optimised"
    assert int(d["force_solves"]) >= 22 and int(d["forces_optimal"]) >= 22
    assert float(d["force_solve_us_max"]) > 0.0
    def contacts_marker(m):
        return next((mk for mk in m.markers if mk.ns == "contacts"), None)

    def complete(m):
        c = contacts_marker(m)
        return c is not None and len(c.points) == 3 and sum(mk.ns == "forces" for mk in m.markers) == 3

    harness.spin_until(lambda: any(complete(m) for m in harness.markers), what="markers")
    m = next(m for m in reversed(harness.markers) if complete(m))
    by_ns = {mk.ns: mk for mk in m.markers if mk.ns != "forces"}
    arrows = sorted((mk for mk in m.markers if mk.ns == "forces"), key=lambda mk: mk.id)
    pts = [[p.x, p.y, p.z] for p in by_ns["contacts"].points]
    assert_close(pts, [[p.x, p.y, p.z] for p in s.contact_points], 1e-12, "marker points")
    assert len(by_ns["normals"].points) == 6
    assert all(mk.header.frame_id == "hand" for mk in m.markers)
    # Friction cones: 8 generators per contact, at the friction angle around the normal.
    cones = by_ns["friction_cones"].points
    assert len(cones) == 3 * 16
    for i, (p, n) in enumerate(zip(s.contact_points, s.contact_normals)):
        n = np.array([n.x, n.y, n.z])
        for k in range(8):
            a, b = cones[16 * i + 2 * k], cones[16 * i + 2 * k + 1]
            g = np.array([b.x - a.x, b.y - a.y, b.z - a.z])
            assert math.isclose(float(g @ n) / np.linalg.norm(g), 1 / math.sqrt(1 + 0.5**2), rel_tol=1e-9)
    # Stiffness ellipsoid: axes along the eigenvectors of K's translational block,
    # lengths in proportion to its eigenvalues (numpy), the largest 5 cm.
    e = by_ns["stiffness_ellipsoid"]
    kt = np.array(s.stiffness).reshape(6, 6)[:3, :3]
    w, v = np.linalg.eigh(0.5 * (kt + kt.T))
    qx, qy, qz, qw = e.pose.orientation.x, e.pose.orientation.y, e.pose.orientation.z, e.pose.orientation.w
    rot = np.array([
        [1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
        [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
        [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)],
    ])
    scale = np.array([e.scale.x, e.scale.y, e.scale.z])
    # K = R diag(scale · max λ / 0.05) Rᵀ
    assert_close(rot @ np.diag(scale * w.max() / 0.05) @ rot.T, 0.5 * (kt + kt.T), 1e-9, "ellipsoid")
    # Force arrows: one ARROW per contact (id = index), from the contact point along
    # the force, 5 mm per newton.
    assert [a.id for a in arrows] == [0, 1, 2] and all(a.type == 0 and a.action == 0 for a in arrows)
    for a, p, f in zip(arrows, s.contact_points, s.contact_forces):
        tail, head = a.points
        assert_close([tail.x, tail.y, tail.z], [p.x, p.y, p.z], 1e-12, "arrow tail")
        assert_close([head.x - tail.x, head.y - tail.y, head.z - tail.z], 0.005 * np.array([f.x, f.y, f.z]), 1e-12, "arrow")
    # Links: 20 segments (LINE_LIST); the distal links of the tripod end at the contact
    # points (alpha = 1 on link 3 of thumb, index, middle).
    links = by_ns["links"].points
    assert by_ns["links"].type == 5 and len(links) == 40
    for k, p in enumerate(s.contact_points):
        end = links[2 * (4 * k + 3) + 1]
        assert_close([end.x, end.y, end.z], [p.x, p.y, p.z], 1e-12, "distal link end")
    assert harness.wrenches, "grasp/object_wrench was never published"


@pytest.mark.parametrize("sig", [signal.SIGINT, signal.SIGTERM], ids=["SIGINT", "SIGTERM"])
def test_clean_shutdown(sig):
    p = NodeProcess()
    try:
        h = Harness()
        h.wait_matched()
        h.destroy()
    finally:
        code = p.stop(sig)
    assert code == 0, p.output()
    assert "shutting down" in p.output()


def test_rate_limit_coalesces_and_node_name_override(tmp_path, tripod_reference):
    cfg = tmp_path / "rate.yaml"
    cfg.write_text(CONFIG.read_text().replace("\nmax_rate_hz: 0", "\nmax_rate_hz: 10"))
    p = NodeProcess(cfg, extra=["--node-name", "hand_analyser"])
    h = None
    try:
        h = Harness()
        h.wait_matched()
        tripod_state(h, tripod_reference)
        q = list(tripod_reference["q"])
        j = JOINT_NAMES.index("index_j2")
        stamps = []
        for k in range(30):
            msg = JointState()
            msg.name = JOINT_NAMES
            q[j] = 0.01 * k
            msg.position = [float(v) for v in q]
            stamps.append(h.next_stamp())
            msg.header.stamp.sec = stamps[-1]
            h.js_pub.publish(msg)
        h.spin_until(lambda: any(s.header.stamp.sec == stamps[-1] for s in h.states),
                     what="the GraspState of the last joint state of the burst")
        burst = [s for s in h.states if s.header.stamp.sec in stamps]
        # 30 messages in a few ms at most 10 updates/s: a handful of updates, the last
        # one with the latest values.
        assert len(burst) <= 5, [s.header.stamp.sec for s in burst]
        assert burst[-1].joint_positions[j] == pytest.approx(0.29, abs=1e-15)
        status, d = h.wait_diagnostics(lambda d: int(d["coalesced_updates"]) >= 1, "coalesced_updates >= 1")
        assert status.name == "hand_analyser: grasp analysis"
    finally:
        if h:
            h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def test_gazebo_contacts(harness, tripod_reference):
    from ros_gz_interfaces.msg import Contact, Contacts, Entity
    from geometry_msgs.msg import Vector3

    ref = tripod_reference
    harness.send_contacts([])
    harness.send_joints(JOINT_NAMES, ref["q"])
    pub = harness.node.create_publisher(Contacts, "grasp/gz_contacts", 10)
    harness.spin_until(lambda: pub.get_subscription_count() > 0, what="gz_contacts subscription")
    pts = np.array(ref["contact_points"]) / 1000.0
    nrm = np.array(ref["contact_normals"])
    # Given normals: the reference ones tilted (so that they differ from the default
    # "toward the centroid"), the index one reported outward (it must be flipped).
    tilt = np.array([0.2, -0.1, 0.15])
    given = [(n + tilt) / np.linalg.norm(n + tilt) for n in nrm]
    msg = Contacts()
    for i, f in enumerate(["thumb", "index", "middle"]):
        c = Contact()
        c.collision1 = Entity(name="box::link::collision", type=Entity.COLLISION)
        c.collision2 = Entity(name=f"hand::{f}_distal::collision", type=Entity.COLLISION)
        # Two points per contact, symmetric about the fingertip: the mean is the tip.
        d = np.array([0.0, 0.0, 0.001])
        for sgn in (1, -1):
            p = pts[i] + sgn * d
            c.positions.append(Vector3(x=p[0], y=p[1], z=p[2]))
            n = -given[i] if f == "index" else given[i]
            c.normals.append(Vector3(x=n[0], y=n[1], z=n[2]))
        c.depths = [1e-4, 1e-4]
        msg.contacts.append(c)
    # The object resting on the table: no hand collision, ignored.
    table = Contact()
    table.collision1 = Entity(name="box::link::collision")
    table.collision2 = Entity(name="ground::link::collision")
    table.positions = [Vector3(x=0.0, y=0.1, z=0.0)]
    table.normals = [Vector3(x=0.0, y=0.0, z=1.0)]
    msg.contacts.append(table)
    s = harness.exchange(pub, msg)
    assert s.status == GraspState.OK, s.status_message
    assert [c.finger for c in s.contacts] == ["thumb", "index", "middle"]
    assert all(abs(c.alpha - 1.0) < 1e-9 for c in s.contacts)  # projected on the link end
    g_ref = np.array(ref["G"], float)
    g_ref[3:, :] /= 1000.0
    assert_close(mat(s), g_ref, 1e-9, "G from Gazebo contacts")
    got = np.array([[n.x, n.y, n.z] for n in s.contact_normals])
    assert_close(got, np.array(given), 1e-12, "normals as given, oriented into the object")
    harness.wait_diagnostics(
        lambda d: int(d["gz_ignored_contacts"]) >= 1 and int(d["received_gz_contacts"]) >= 1,
        "gz_ignored_contacts >= 1",
    )
    # A Contact with 2 positions and 1 normal is rejected; the node goes on.
    bad = Contacts()
    c = Contact()
    c.collision2 = Entity(name="hand::thumb_distal::collision")
    c.positions = [Vector3(), Vector3()]
    c.normals = [Vector3(x=1.0)]
    bad.contacts.append(c)
    s = harness.exchange(pub, bad)
    assert s.status == GraspState.INVALID_INPUT
    assert "2 positions but 1 normals" in s.status_message

    # Surface points 6 mm off the link axes, as Gazebo reports them on a link's
    # collision surface: positions and normals are used as given.
    center = pts.mean(axis=0)
    surf = np.array([p + 0.006 * (center - p) / np.linalg.norm(center - p) for p in pts])
    msg = Contacts()
    for i, f in enumerate(["thumb", "index", "middle"]):
        c = Contact()
        c.collision1 = Entity(name="box::link::collision")
        c.collision2 = Entity(name=f"hand::{f}_distal::collision")
        c.positions = [Vector3(x=surf[i][0], y=surf[i][1], z=surf[i][2])]
        c.normals = [Vector3(x=given[i][0], y=given[i][1], z=given[i][2])]
        msg.contacts.append(c)
    s = harness.exchange(pub, msg)
    assert s.status == GraspState.OK, s.status_message
    got = np.array([[p.x, p.y, p.z] for p in s.contact_points])
    assert_close(got, surf, 1e-12, "contact points are the reported surface points")
    o = np.array([s.object_center.x, s.object_center.y, s.object_center.z])
    assert_close(o, surf.mean(axis=0), 1e-12, "object centre: centroid of the surface points")
    assert_close(mat(s), grasp_matrix_from_geometry(s), 1e-12, "G from the surface points")
    # The points are attached to their links: a new joint state moves them.
    s2 = harness.send_joints(JOINT_NAMES, [v + 0.05 for v in ref["q"]])
    assert s2.status == GraspState.OK, s2.status_message
    moved = np.array([[p.x, p.y, p.z] for p in s2.contact_points])
    assert np.linalg.norm(moved - surf, axis=1).min() > 1e-4


def test_bad_external_wrench_is_rejected(harness, tripod_reference):
    from geometry_msgs.msg import WrenchStamped

    tripod_state(harness, tripod_reference)
    w = WrenchStamped()
    w.wrench.force.z = float("nan")
    s = harness.exchange(harness.wrench_pub, w)
    assert s.status == GraspState.INVALID_INPUT
    assert "external wrench" in s.status_message
    no_nan(s)
    harness.wait_diagnostics(lambda d: int(d["rejected_external_wrench"]) >= 1, "rejected_external_wrench >= 1")
    s = harness.send_joints(JOINT_NAMES, tripod_reference["q"])
    assert s.status == GraspState.OK


def test_optimal_forces_balance_the_external_wrench(harness, tripod_reference):
    ref = tripod_reference
    tripod_state(harness, ref)
    g_ref = reference_g_si(ref)
    # A 150 g object's weight and a small moment about the object centre.
    w = [0.2, -0.1, -1.47, 0.004, -0.002, 0.001]
    s = send_wrench(harness, w)
    assert s.status == GraspState.OK, s.status_message
    no_nan(s)
    lam = check_forces(s, w, g_ref)
    check_forces(s, w, grasp_matrix_from_geometry(s))
    # grasp/object_wrench is G·λ (= −w), published with the same stamp.
    ow = object_wrench_of(harness, s)
    assert_close(ow, g_ref @ lam, 1e-9, "object wrench = G λ")
    assert_close(ow, -np.array(w), 1e-6, "object wrench = -w")
    # The load stays in force for the following joint states.
    s = harness.send_joints(JOINT_NAMES, ref["q"])
    check_forces(s, w, g_ref)
    # Ferrari–Canny ε runs at most 10 times a second (test config): within 0.1 s of
    # the contact set it has a value, with its age.
    end = time.monotonic() + 2.0
    while s.ferrari_canny_age_s < 0.0 and time.monotonic() < end:
        time.sleep(0.02)
        s = harness.send_joints(JOINT_NAMES, ref["q"])
    assert s.ferrari_canny_age_s >= 0.0, "ferrari_canny never evaluated"
    assert 0.0 < s.ferrari_canny < 1.0 and s.ferrari_canny_age_s < 0.2


def test_too_heavy_a_load_is_infeasible_and_the_node_goes_on(harness, node_process, tripod_reference):
    ref = tripod_reference
    tripod_state(harness, ref)
    # 3 contacts of at most 30 N cannot carry 200 N.
    s = send_wrench(harness, [0.0, 0.0, -200.0, 0.0, 0.0, 0.0])
    assert s.status == GraspState.FORCE_INFEASIBLE, s.status_message
    assert s.forces_status == GraspState.FORCES_INFEASIBLE
    assert "binding" in s.status_message and "max_force" in s.status_message, s.status_message
    assert len(s.contact_forces) == 0 and s.friction_margin == 0.0
    no_nan(s)
    # The analysis itself is still complete.
    assert s.grasp_matrix_cols == 9 and s.internal_forces_dim == ref["internal_forces_dim"]
    assert not any(
        (m.header.stamp.sec, m.header.stamp.nanosec) == (s.header.stamp.sec, s.header.stamp.nanosec)
        for m in harness.wrenches
    ), "object wrench published for infeasible forces"
    harness.wait_diagnostics(lambda d: int(d["forces_infeasible"]) >= 1, "forces_infeasible >= 1")
    assert node_process.alive(), node_process.output()
    s = send_wrench(harness, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0])
    check_forces(s, [0.0, 0.0, -1.0, 0.0, 0.0, 0.0], reference_g_si(ref))


def test_forces_can_be_switched_off(tmp_path, tripod_reference):
    cfg = tmp_path / "noforces.yaml"
    text = CONFIG.read_text()
    assert "optimize: true" in text
    cfg.write_text(text.replace("optimize: true", "optimize: false"))
    p = NodeProcess(cfg)
    h = None
    try:
        h = Harness()
        h.wait_matched()
        s = tripod_state(h, tripod_reference)
        assert s.status == GraspState.OK
        assert s.forces_status == GraspState.FORCES_NOT_COMPUTED
        assert len(s.contact_forces) == 0 and s.friction_margin == 0.0 and s.forces_age_s == -1.0
        assert "force optimisation is off" in s.status_message
        for _ in range(10):
            rclpy_spin(h)
        assert h.wrenches == []
    finally:
        if h:
            h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def test_force_rate_limit_keeps_analysing_every_joint_state(tmp_path, tripod_reference):
    cfg = tmp_path / "forcerate.yaml"
    text = CONFIG.read_text()
    assert "  max_rate_hz: 0\n" in text
    cfg.write_text(text.replace("  max_rate_hz: 0\n", "  max_rate_hz: 5\n"))
    p = NodeProcess(cfg)
    h = None
    try:
        h = Harness()
        h.wait_matched()
        tripod_state(h, tripod_reference)
        states = [h.send_joints(JOINT_NAMES, tripod_reference["q"]) for _ in range(10)]
        # Every joint state is analysed; forces are solved at most 5 times a second,
        # reused in between with their age, and the object wrench only with a solve.
        assert all(s.status == GraspState.OK for s in states)
        assert all(s.forces_status == GraspState.FORCES_OPTIMAL for s in states)
        reused = [s for s in states if s.forces_age_s > 0.0]
        assert reused, [s.forces_age_s for s in states]
        assert all(s.forces_age_s < 0.25 for s in reused)
        assert all("last solve" in s.status_message for s in reused)
    finally:
        if h:
            h.destroy()
        code = p.stop()
    assert code == 0, p.output()


def rclpy_spin(h):
    import rclpy

    rclpy.spin_once(h.node, timeout_sec=0.02)
