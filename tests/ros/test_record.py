"""MCAP recording and replay, from rclpy: `graspkit node --record` fed by a scripted
publisher, the file decoded with the Python `mcap` + `mcap-ros2-support` readers (and
`rosbags`), `graspkit replay` of it compared with what the node published, a node
killed with SIGKILL mid-recording, and a rosbag2-layout bag (metadata.yaml + .mcap
written here following rosbag2's MCAP conventions)."""

import json
import math
import os
import pathlib
import signal
import subprocess
import time

import numpy as np
import pytest
import rclpy
from mcap.exceptions import EndOfFile, RecordLengthLimitExceeded
from mcap.reader import make_reader
from mcap.records import Message as McapMessage
from mcap.stream_reader import StreamReader
from mcap_ros2.decoder import DecoderFactory

from conftest import CONFIG, JOINT_NAMES, TRIPOD, Harness, NodeProcess
from graspkit_msgs.msg import GraspState
from sensor_msgs.msg import JointState

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
# Fields that are measurements of this run, not results.
TIMING_FIELDS = {"compute_time_us", "force_solve_time_us"}


def graspkit(*args, check=True):
    binary = os.environ["GRASPKIT_BIN"]
    p = subprocess.run([binary, *map(str, args)], capture_output=True, text=True, timeout=120)
    if check:
        assert p.returncode == 0, f"graspkit {' '.join(map(str, args))}: {p.returncode}\n{p.stderr}"
    return p


def decoded(path):
    """(topic, schema name, log_time, publish_time, decoded message) of a finished file."""
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        return [
            (c.topic, s.name, m.log_time, m.publish_time, d)
            for s, c, m, d in reader.iter_decoded_messages()
        ]


def santello_closing(ref, n):
    """n postures from the Santello mean closing along synergy 1 up to the reference q."""
    q = np.array(ref["q"], float)
    q0 = q - 0.3 * (q - q.mean())  # a more open hand, same shape of motion
    return [q0 + (q - q0) * k / (n - 1) for k in range(n)]


def as_ros_dict(msg):
    """A decoded message (rclpy or mcap_ros2 dynamic) as nested plain values."""
    if isinstance(msg, (bool, int, float, str, bytes)):
        return msg
    if isinstance(msg, (list, tuple, np.ndarray)) or type(msg).__name__ == "array":
        return [as_ros_dict(v) for v in msg]
    if hasattr(msg, "get_fields_and_field_types"):
        return {k: as_ros_dict(getattr(msg, k)) for k in msg.get_fields_and_field_types()}
    slots = getattr(msg, "__slots__", None)
    if slots:
        return {k: as_ros_dict(getattr(msg, k)) for k in slots}
    return msg


def assert_same(a, b, skip=(), path=""):
    if isinstance(a, dict):
        assert isinstance(b, dict) and set(a) == set(b), f"{path}: fields {set(a) ^ set(b)}"
        for k in a:
            if k not in skip:
                assert_same(a[k], b[k], skip, f"{path}.{k}")
    elif isinstance(a, list):
        assert len(a) == len(b), f"{path}: {len(a)} vs {len(b)} elements"
        for i, (x, y) in enumerate(zip(a, b)):
            assert_same(x, y, skip, f"{path}[{i}]")
    elif isinstance(a, float):
        assert (math.isnan(a) and math.isnan(b)) or a == b, f"{path}: {a!r} vs {b!r}"
    else:
        assert a == b, f"{path}: {a!r} vs {b!r}"


def strip_slots(d):
    """mcap_ros2 dynamic messages carry no leading underscores; rclpy's do: normalise."""
    if isinstance(d, dict):
        return {k.lstrip("_"): strip_slots(v) for k, v in d.items()}
    if isinstance(d, list):
        return [strip_slots(v) for v in d]
    return d


def record_session(tmp_path, ref, n=12):
    """Runs the node with --record; publishes the tripod and a closing motion; returns
    (recording path, sent joint states, GraspStates received by rclpy)."""
    path = tmp_path / "session.mcap"
    node = NodeProcess(extra=("--record", str(path)))
    h = Harness()
    try:
        h.wait_matched()
        h.send_contacts(TRIPOD)
        sent = []
        for q in santello_closing(ref, n):
            s = h.send_joints(JOINT_NAMES, q)
            sent.append((s.header.stamp.sec, [float(v) for v in q]))
        # At least one /diagnostics (every 0.2 s) in the recording, however fast
        # discovery and the exchanges were.
        h.wait_diagnostics(lambda v: True, "a /diagnostics message")
        received = list(h.states)
    finally:
        h.destroy()
        code = node.stop()
    assert code == 0, node.output()
    assert "recording closed" in node.output(), node.output()
    return path, sent, received


@pytest.fixture(scope="module")
def session(tmp_path_factory, tripod_reference):
    return record_session(tmp_path_factory.mktemp("rec"), tripod_reference)


def test_recording_decodes_with_mcap_ros2(session):
    path, sent, received = session
    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        header = reader.get_header()
        summary = reader.get_summary()
        assert header.profile == "ros2"
        assert header.library.startswith("graspkit")
        assert {s.encoding for s in summary.schemas.values()} == {"ros2msg"}
        assert {c.message_encoding for c in summary.channels.values()} == {"cdr"}
        assert summary.statistics.chunk_count >= 1
        assert all(ci.compression == "zstd" for ci in summary.chunk_indexes)
        meta = {m.name: m.metadata for m in reader.iter_metadata()}
    g = meta["graspkit"]
    assert g["kind"] == "node" and g["hand_name"] == "paradigmatic"
    assert g["graspkit_version"] and "forces:" in g["config_yaml"]
    assert g["config_source"] == str(CONFIG)

    msgs = decoded(path)
    topics = {t for t, *_ in msgs}
    assert {"/joint_states", "/grasp/contacts", "/grasp/state", "/grasp/markers", "/diagnostics"} <= topics
    # Every joint state sent is in the file, decoded equal to what was sent (the
    # harness re-sends until answered, so a stamp may appear more than once).
    js = {}
    for t, schema, log, pub, m in msgs:
        if t == "/joint_states":
            assert schema == "sensor_msgs/msg/JointState"
            assert pub == m.header.stamp.sec * 10**9 + m.header.stamp.nanosec
            js[m.header.stamp.sec] = m
    for sec, q in sent:
        m = js[sec]
        assert list(m.name) == JOINT_NAMES
        assert list(m.position) == q
    contacts = [m for t, _, _, _, m in msgs if t == "/grasp/contacts"]
    assert [(c.finger, c.link, c.alpha, c.type) for c in contacts[-1].contacts] == [
        (f, l, a, k) for f, l, a, k, _ in TRIPOD
    ]
    # Every GraspState rclpy received is in the file, field for field.
    recorded = {}
    for t, schema, log, pub, m in msgs:
        if t == "/grasp/state":
            assert schema == "graspkit_msgs/msg/GraspState"
            recorded.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), []).append(m)
    for r in received:
        key = (r.header.stamp.sec, r.header.stamp.nanosec)
        candidates = [strip_slots(as_ros_dict(m)) for m in recorded[key]]
        want = strip_slots(as_ros_dict(r))
        assert any(c == want for c in candidates), f"GraspState {key} differs from the recorded one"


def test_every_reader_decodes_the_recording(session, tmp_path):
    """Foxglove's parser and CDR reader, mcap-ros2-support and rosbags read every schema
    and message of a node's recording alike; each channel has rosbag2's metadata."""
    from readers import assert_readers_agree
    from rosbags.rosbag2.metadata import parse_qos

    path, _, _ = session
    names, n = assert_readers_agree(path, tmp_path)
    assert {"sensor_msgs/msg/JointState", "graspkit_msgs/msg/HandContactArray",
            "graspkit_msgs/msg/GraspState", "geometry_msgs/msg/WrenchStamped",
            "diagnostic_msgs/msg/DiagnosticArray"} <= set(names), names
    with open(path, "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    for c in channels:
        assert c.metadata["topic_type_hash"].startswith("RIHS01_"), c.topic
        (qos,) = parse_qos(c.metadata["offered_qos_profiles"])
        assert qos.depth >= 1, c.topic


def test_recording_reads_with_rosbags(session, tmp_path):
    """rosbags reads the recording as a rosbag2 bag (a metadata.yaml beside it)."""
    from rosbags.highlevel import AnyReader
    from rosbags.typesys import Stores, get_typestore

    path, sent, _ = session
    bag = tmp_path / "bag"
    bag.mkdir()
    (bag / "session.mcap").write_bytes(path.read_bytes())
    with open(path, "rb") as f:
        channels = make_reader(f).get_summary().channels.values()
    qos = {c.topic: c.metadata["offered_qos_profiles"] for c in channels}
    write_rosbag2_metadata(bag, ["session.mcap"], decoded(path), qos)
    store = get_typestore(Stores.ROS2_KILTED) if hasattr(Stores, "ROS2_KILTED") else get_typestore(Stores.LATEST)
    with AnyReader([bag], default_typestore=store) as reader:
        conns = [c for c in reader.connections if c.topic == "/joint_states"]
        got = {}
        for conn, _, raw in reader.messages(connections=conns):
            m = reader.deserialize(raw, conn.msgtype)
            got[m.header.stamp.sec] = list(m.position)
    for sec, q in sent:
        assert got[sec] == q


def replay_json(*args):
    p = graspkit("replay", *args, "--json")
    return json.loads(p.stdout)


def test_replay_reproduces_the_node(session, tmp_path):
    path, sent, received = session
    out = tmp_path / "replay.mcap"
    summary = replay_json(path, "--config", CONFIG, "--out", out)
    assert summary["read"]["finished"] and summary["read"]["damaged_chunks"] == 0
    assert summary["inputs"]["/joint_states"] >= len(sent)
    assert summary["states_by_status"].get("OK", 0) >= len(sent)
    node_states = {}
    for t, _, _, _, m in decoded(path):
        if t == "/grasp/state":
            node_states.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), []).append(m)
    replayed = {}
    for t, _, _, _, m in decoded(out):
        if t == "/grasp/state":
            replayed.setdefault((m.header.stamp.sec, m.header.stamp.nanosec), []).append(m)
    compared = 0
    for sec, _ in sent:
        key = (sec, 0)
        a = [strip_slots(as_ros_dict(m)) for m in node_states[key]]
        b = [strip_slots(as_ros_dict(m)) for m in replayed[key]]
        assert len(a) == len(b)
        for x, y in zip(a, b):
            assert_same(x, y, skip=TIMING_FIELDS, path=f"GraspState {sec}")
            compared += 1
    assert compared >= len(sent)
    # Replaying twice gives the same messages.
    out2 = tmp_path / "replay2.mcap"
    replay_json(path, "--config", CONFIG, "--out", out2)
    a = [strip_slots(as_ros_dict(m)) for t, *_, m in decoded(out) if t == "/grasp/state"]
    b = [strip_slots(as_ros_dict(m)) for t, *_, m in decoded(out2) if t == "/grasp/state"]
    assert len(a) == len(b)
    for x, y in zip(a, b):
        assert_same(x, y, skip=TIMING_FIELDS)


def test_sigkill_mid_recording_replays_complete_chunks(tmp_path, tripod_reference):
    path = tmp_path / "killed.mcap"
    node = NodeProcess(extra=("--record", str(path)))
    h = Harness()
    sent = []  # (stamp sec, monotonic send time)
    try:
        h.wait_matched()
        h.send_contacts(TRIPOD)
        msg = JointState()
        msg.name = JOINT_NAMES
        end = time.monotonic() + 3.0
        k = 0
        while time.monotonic() < end:
            k += 1
            msg.header.stamp.sec = 100000 + k
            msg.position = [float(v) for v in tripod_reference["q"]]
            h.js_pub.publish(msg)
            sent.append((msg.header.stamp.sec, time.monotonic()))
            rclpy.spin_once(h.node, timeout_sec=0.005)
        killed_at = time.monotonic()
        killed_ns = time.time_ns()
        node.proc.send_signal(signal.SIGKILL)
        node.proc.wait(10)
    finally:
        h.destroy()
    assert node.proc.returncode == -signal.SIGKILL
    # The Python stream reader reads the unfinished file's complete chunks (it stops
    # with an exception at the incomplete one: its placeholder length, 2^64 - 1, or
    # the end of the file).
    py = 0
    with open(path, "rb") as f:
        try:
            for r in StreamReader(f).records:
                py += isinstance(r, McapMessage)
        except (RecordLengthLimitExceeded, EndOfFile):
            pass  # the incomplete last chunk
    out = tmp_path / "recovered.mcap"
    summary = replay_json(path, "--config", CONFIG, "--out", out)
    read = summary["read"]
    assert not read["finished"]
    assert read["chunks"] >= 2
    # Recovered vs lost: nothing is damaged before the end, so nothing is counted lost;
    # what the killed node still held is reported as uncounted, after the last
    # recovered message, within the recorder's flush interval (0.5 s, from the file)
    # of the kill (plus scheduling slack).
    assert read["messages"] == summary["messages_read"] > 0
    assert read["damaged_chunks"] == 0 and read["lost_messages"] == 0, read
    assert read["lost_uncounted"] is True
    assert read["flush_interval_s"] == 0.5
    assert read["partial_chunks"] in (0, 1)
    assert 0 <= killed_ns - read["last_log_time_ns"] < 1.5e9, (killed_ns, read["last_log_time_ns"])
    # graspkit recovers what the Python reader does, plus the readable start of the
    # incomplete chunk.
    assert read["messages"] == py + read["partial_chunk_messages"], (py, read)
    # The joint states recovered (the replay's output holds the inputs it used) are
    # ones sent, in order, each once.
    stamps = [m.header.stamp.sec for t, *_, m in decoded(out) if t == "/joint_states"]
    assert stamps == sorted(stamps) and len(set(stamps)) == len(stamps)
    assert set(stamps) <= {s for s, _ in sent}
    # Chunks close at least every 0.5 s: every joint state sent more than 1.5 s before
    # the kill was recovered (best-effort QoS may drop a few in transit: allow 2 %).
    early = [s for s, t in sent if t < killed_at - 1.5]
    recovered = summary["inputs"].get("/joint_states", 0)
    assert recovered >= 0.98 * len(early), f"{recovered} recovered, {len(early)} sent before kill-1.5 s"
    assert summary["states_by_status"].get("OK", 0) >= recovered
    p = graspkit("replay", path, "--config", CONFIG)
    assert "unfinished file" in p.stderr
    assert f"{read['messages']} recovered, 0 known lost" in p.stderr, p.stderr
    assert "cannot say how many" in p.stderr and "every 0.5 s" in p.stderr, p.stderr


# --- rosbag2 layout -------------------------------------------------------------

def msg_definition(full_type):
    """The ros2msg schema text (definition + dependencies, `MSG: pkg/Type`) from the
    venv's share/."""
    import re

    share = pathlib.Path(os.environ.get("VIRTUAL_ENV", ROOT / ".venv")) / "share"
    if not share.is_dir():
        share = ROOT / ".venv" / "share"
    prims = set("bool byte char float32 float64 int8 uint8 int16 uint16 int32 uint32 int64 uint64 string wstring".split())

    def text(t):
        pkg, name = t.split("/")[0], t.split("/")[-1]
        return (share / pkg / "msg" / f"{name}.msg").read_text()

    def deps(t):
        pkg = t.split("/")[0]
        out = []
        for line in text(t).splitlines():
            line = line.split("#")[0].strip()
            if not line:
                continue
            ty = re.sub(r"\[.*\]$", "", line.split()[0])
            ty = re.sub(r"<=\d+$", "", ty)
            if ty in prims:
                continue
            p, n = (ty.split("/")[0], ty.split("/")[-1]) if "/" in ty else (pkg, ty)
            out.append(f"{p}/{n}")  # rosbag2 names a dependency as the field does
        return out

    body, seen, stack = text(full_type), [full_type], list(reversed(deps(full_type)))
    while stack:
        d = stack.pop()
        if d in seen:
            continue
        seen.append(d)
        body += "\n" + "=" * 80 + "\nMSG: " + d + "\n" + text(d)
        stack.extend(reversed(deps(d)))
    return body


def write_rosbag2_metadata(bag, files, messages, qos=None):
    """A metadata.yaml for `files`; `qos`: topic → offered_qos_profiles (as in the MCAP
    channel metadata, which rosbags matches against it), [] for others."""
    qos = qos or {}
    counts = {}
    for t, schema, *_ in messages:
        counts.setdefault((t, schema), 0)
        counts[(t, schema)] += 1
    logs = [m[2] for m in messages] or [0]
    topics = "".join(
        f"""    - topic_metadata:
        name: {t}
        type: {schema}
        serialization_format: cdr
        offered_qos_profiles: {json.dumps(qos[t]) if t in qos else "[]"}
        type_description_hash: ""
      message_count: {n}
"""
        for (t, schema), n in counts.items()
    )
    (bag / "metadata.yaml").write_text(
        f"""rosbag2_bagfile_information:
  version: 9
  storage_identifier: mcap
  duration:
    nanoseconds: {max(logs) - min(logs)}
  starting_time:
    nanoseconds_since_epoch: {min(logs)}
  message_count: {len(messages)}
  topics_with_message_count:
{topics}  compression_format: ""
  compression_mode: ""
  relative_file_paths:
{"".join(f"    - {f}{chr(10)}" for f in files)}  files:
{"".join(f"    - path: {f}{chr(10)}      starting_time:{chr(10)}        nanoseconds_since_epoch: {min(logs)}{chr(10)}      duration:{chr(10)}        nanoseconds: {max(logs) - min(logs)}{chr(10)}      message_count: {len(messages)}{chr(10)}" for f in files)}  custom_data: ~
  ros_distro: kilted
"""
    )


@pytest.mark.parametrize("compression", ["zstd", "lz4"])
def test_rosbag2_layout_bag_replays(tmp_path, tripod_reference, compression):
    """A bag as `ros2 bag record -s mcap` writes it: directory with metadata.yaml and
    <name>_0.mcap; profile ros2, library rosbag2, schemas pkg/msg/Type in ros2msg,
    channels with offered_qos_profiles metadata, CDR from rclpy's serializer; zstd
    chunks (rosbag2's default) or lz4 ones (its `compression_format: lz4` storage
    option, and Foxglove's), by the Python mcap writer."""
    from mcap.writer import CompressionType, Writer
    from rclpy.serialization import serialize_message
    from graspkit_msgs.msg import HandContact, HandContactArray

    bag = tmp_path / "rosbag2_test"
    bag.mkdir()
    name = "rosbag2_test_0.mcap"
    t0 = 1_700_000_000 * 10**9
    contacts = HandContactArray()
    contacts.header.stamp.sec = t0 // 10**9
    contacts.header.frame_id = "hand"
    for f, l, a, k, mu in TRIPOD:
        c = HandContact()
        c.finger, c.link, c.alpha, c.type, c.friction = f, l, float(a), k, float(mu)
        contacts.contacts.append(c)
    records = [("/grasp/contacts", "graspkit_msgs/msg/HandContactArray", t0, contacts)]
    n = 50
    for k, q in enumerate(santello_closing(tripod_reference, n)):
        m = JointState()
        t = t0 + (k + 1) * 10_000_000  # 100 Hz
        m.header.stamp.sec, m.header.stamp.nanosec = t // 10**9, t % 10**9
        m.name = JOINT_NAMES
        m.position = [float(v) for v in q]
        records.append(("/joint_states", "sensor_msgs/msg/JointState", t, m))
    # graspkit_msgs definitions come from msg/msg (built into the venv's share/ too).
    with open(bag / name, "wb") as f:
        kind = {"zstd": CompressionType.ZSTD, "lz4": CompressionType.LZ4}[compression]
        # Small chunks: several of them, and a cut one below.
        w = Writer(f, compression=kind, chunk_size=4096)
        w.start(profile="ros2", library="rosbag2")
        qos = "- history: 3\n  depth: 0\n  reliability: 1\n  durability: 2\n"
        channels = {}
        for topic, ty, _, _ in records:
            if topic not in channels:
                sid = w.register_schema(ty, "ros2msg", msg_definition(ty).encode())
                channels[topic] = w.register_channel(topic, "cdr", sid, {"offered_qos_profiles": qos, "topic_type_hash": ""})
        for seq, (topic, ty, t, m) in enumerate(records):
            w.add_message(channels[topic], log_time=t, data=serialize_message(m), publish_time=t, sequence=seq)
        w.finish()
    write_rosbag2_metadata(bag, [name], [(t, ty, lt, lt) for t, ty, lt, _ in records])
    with open(bag / name, "rb") as f:
        assert {c.compression for c in make_reader(f).get_summary().chunk_indexes} == {compression}
    out = tmp_path / "out.mcap"
    summary = replay_json(bag, "--config", CONFIG, "--out", out)
    assert summary["read"]["finished"] and summary["read"]["files"] == 1
    assert summary["inputs"] == {"/grasp/contacts": 1, "/joint_states": n}
    assert summary["states_by_status"] == {"OK": n + 1, "NO_CONTACTS": 1}
    states = [m for t, *_, m in decoded(out) if t == "/grasp/state"]
    last = states[-1]
    assert last.status == GraspState.OK and last.forces_status == GraspState.FORCES_OPTIMAL
    assert list(last.joint_positions) == pytest.approx(tripod_reference["q"], abs=1e-12)
    # The bare .mcap of the bag replays the same.
    s2 = replay_json(bag / name, "--config", CONFIG)
    assert s2["inputs"] == summary["inputs"] and s2["states_by_status"] == summary["states_by_status"]
    assert summary["read"]["chunks"] > 3 and summary["read"]["lost_messages"] == 0
    # Cut in the middle: the complete chunks replay, nothing counted lost before the
    # last recovered message (the Python writer numbers the sequence across channels,
    # not per channel: no gap counting), the tail reported as uncounted.
    data = (bag / name).read_bytes()
    cut = tmp_path / "cut.mcap"
    cut.write_bytes(data[: len(data) // 2])
    s3 = replay_json(cut, "--config", CONFIG)
    r = s3["read"]
    assert not r["finished"] and r["chunks"] >= 1 and r["lost_uncounted"]
    assert r["damaged_chunks"] == 0 and r["lost_messages"] == 0
    assert 0 < s3["inputs"]["/joint_states"] < n
