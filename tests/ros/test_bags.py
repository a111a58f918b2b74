"""rosbag2 bags in and out, without ROS: the sample recordings and `replay --out`
files read by Foxglove's, mcap-ros2-support's and rosbags' readers alike; the channel
metadata rosbag2 writes (offered QoS, type hashes); bags written by `rosbags` in every
storage and compression rosbag2 has (MCAP and sqlite3; per-message and whole-file
zstd) replayed to the same GraspStates as the graspkit recording they were copied
from; `replay --out DIR --rosbag2` checked against the metadata rosbags writes; a
replay that uses nothing; the `--json` summary against its JSON Schema."""

import json
import os
import pathlib
import subprocess

import pytest
import yaml
from mcap.reader import make_reader

from readers import assert_readers_agree, plain, raw_messages

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
BAGS = ROOT / "bags"
SAMPLES = [
    ("paradigmatic_santello1_tripod.mcap", "paradigmatic_santello.yaml"),
    ("underactuated1_gz_contacts.mcap", "underactuated1_gz.yaml"),
]
TIMING_FIELDS = {"compute_time_us", "force_solve_time_us"}


def graspkit(*args, code=0):
    p = subprocess.run([os.environ["GRASPKIT_BIN"], *map(str, args)],
                       capture_output=True, text=True, timeout=300)
    assert p.returncode == code, f"graspkit {' '.join(map(str, args))}: {p.returncode}\n{p.stderr}"
    return p


def replay_json(*args, code=0):
    return json.loads(graspkit("replay", *args, "--json", code=code).stdout)


def grasp_states(path):
    """The GraspStates of an MCAP file (or bag directory's first file), decoded as plain
    values, timing fields left out."""
    if path.is_dir():
        path = next(path.glob("*.mcap"))
    from mcap_ros2.decoder import DecoderFactory

    with open(path, "rb") as f:
        reader = make_reader(f, decoder_factories=[DecoderFactory()])
        out = []
        for _, c, _, m in reader.iter_decoded_messages(topics=["/grasp/state"]):
            d = plain(m)
            for k in TIMING_FIELDS:
                d.pop(k, None)
            out.append(d)
    return out


@pytest.mark.parametrize("bag,config", SAMPLES)
def test_readers_agree_on_samples_and_their_replay(bag, config, tmp_path):
    names, n = assert_readers_agree(BAGS / bag, tmp_path)
    assert "sensor_msgs/msg/JointState" in names and n > 300
    out = tmp_path / "out.mcap"
    replay_json(BAGS / bag, "--config", BAGS / config, "--out", out)
    names, n = assert_readers_agree(out, tmp_path)
    assert {"graspkit_msgs/msg/GraspState", "geometry_msgs/msg/WrenchStamped",
            "visualization_msgs/msg/MarkerArray"} <= set(names), names


def channel_metadata(path):
    with open(path, "rb") as f:
        summary = make_reader(f).get_summary()
    return {c.topic: (summary.schemas[c.schema_id], c.metadata) for c in summary.channels.values()}


def rosbags_store(schemas):
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    store = get_typestore(Stores.EMPTY)
    for name, text in schemas.items():
        store.register(get_types_from_msg(text, name))
    return store


def test_channel_metadata_is_rosbag2s(tmp_path):
    """offered_qos_profiles as rosbag2 writes it (YAML, integer policies: what Humble's
    rosbag2 reads), topic_type_hash the REP 2011 hash: rosbags' and rosidl's own."""
    from rosbags.rosbag2.metadata import parse_qos
    from rosbags.interfaces import QosDurability, QosHistory, QosReliability

    out = tmp_path / "out.mcap"
    bag, config = SAMPLES[1]
    replay_json(BAGS / bag, "--config", BAGS / config, "--out", out)
    with open(out, "rb") as f:
        summary = make_reader(f).get_summary()
    store = rosbags_store({s.name: s.data.decode() for s in summary.schemas.values()})
    share = ROOT / ".venv" / "share"
    meta = channel_metadata(out)
    assert set(meta) >= {"/joint_states", "/grasp/gz_contacts", "/tf_static", "/grasp/state"}
    checked_with_rosidl = 0
    for topic, (schema, m) in meta.items():
        assert set(m) == {"offered_qos_profiles", "topic_type_hash"}, topic
        (q,) = parse_qos(m["offered_qos_profiles"])
        assert q.history == QosHistory.KEEP_LAST and q.depth >= 1, topic
        assert all(isinstance(v, int) for v in yaml.safe_load(m["offered_qos_profiles"])[0].values()
                   if not isinstance(v, dict)), topic
        if topic == "/tf_static":
            assert (q.durability, q.reliability, q.depth) == (QosDurability.TRANSIENT_LOCAL, QosReliability.RELIABLE, 100)
        else:
            assert q.durability == QosDurability.VOLATILE, topic
        assert m["topic_type_hash"] == store.hash_rihs01(schema.name), topic
        pkg, _, name = schema.name.split("/")
        rosidl = share / pkg / "msg" / f"{name}.json"
        if rosidl.is_file():
            hashes = {h["type_name"]: h["hash_string"] for h in json.loads(rosidl.read_text())["type_hashes"]}
            assert m["topic_type_hash"] == hashes[schema.name], topic
            checked_with_rosidl += 1
    assert checked_with_rosidl >= 3


def copy_with_rosbags(src, dst, storage, compression, version=9):
    """The messages of the MCAP file `src` written by rosbags to a new bag `dst`."""
    from rosbags.rosbag2 import StoragePlugin, Writer
    from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

    schemas, _ = raw_messages(src)
    store = rosbags_store(schemas)
    w = Writer(dst, version=version, storage_plugin=storage)
    if compression is not None:
        w.set_compression(compression, CompressionFormat.ZSTD)
    with w:
        conns = {}
        with open(src, "rb") as f:
            for schema, channel, message in make_reader(f).iter_messages():
                if channel.topic not in conns:
                    conns[channel.topic] = w.add_connection(channel.topic, schema.name, typestore=store)
                w.write(conns[channel.topic], message.log_time, message.data)
    return dst


def storage_variants():
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2.enums import CompressionMode

    return [
        pytest.param(StoragePlugin.MCAP, None, id="mcap"),
        pytest.param(StoragePlugin.MCAP, CompressionMode.MESSAGE, id="mcap-message-zstd"),
        pytest.param(StoragePlugin.MCAP, CompressionMode.FILE, id="mcap-file-zstd"),
        pytest.param(StoragePlugin.SQLITE3, None, id="sqlite3"),
        pytest.param(StoragePlugin.SQLITE3, CompressionMode.MESSAGE, id="sqlite3-message-zstd"),
        pytest.param(StoragePlugin.SQLITE3, CompressionMode.FILE, id="sqlite3-file-zstd"),
    ]


@pytest.fixture(scope="module")
def reference_states(tmp_path_factory):
    """The GraspStates of the graspkit sample recordings' replays."""
    out = {}
    for bag, config in SAMPLES:
        path = tmp_path_factory.mktemp("ref") / "ref.mcap"
        summary = replay_json(BAGS / bag, "--config", BAGS / config, "--out", path)
        out[bag] = (summary, grasp_states(path))
    return out


@pytest.mark.parametrize("storage,compression", storage_variants())
@pytest.mark.parametrize("bag,config", SAMPLES)
def test_rosbags_bags_replay_like_the_graspkit_recording(bag, config, storage, compression,
                                                         tmp_path, reference_states):
    dst = copy_with_rosbags(BAGS / bag, tmp_path / "bag", storage, compression)
    meta = yaml.safe_load((dst / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    files = meta["relative_file_paths"]
    if compression is not None and compression.name == "FILE":
        assert files[0].endswith(".zstd")
    out = tmp_path / "out.mcap"
    summary = replay_json(dst, "--config", BAGS / config, "--out", out)
    ref_summary, ref_states = reference_states[bag]
    assert summary["undecodable"] == 0 and summary["warnings"] == [], summary["warnings"]
    assert summary["inputs"] == ref_summary["inputs"]
    assert summary["states_by_status"] == ref_summary["states_by_status"]
    assert summary["read"]["messages"] == ref_summary["read"]["messages"]
    states = grasp_states(out)
    assert len(states) == len(ref_states)
    for k, (a, b) in enumerate(zip(ref_states, states)):
        assert a == b, f"GraspState {k} differs"
    # The bag's one file alone replays the same.
    alone = replay_json(dst / files[0], "--config", BAGS / config)
    assert alone["inputs"] == ref_summary["inputs"]


def test_replay_writes_a_rosbag2_bag_like_rosbags(tmp_path):
    """`replay --out DIR --rosbag2`: metadata.yaml with what rosbags writes for the same
    messages (version 8: topics, types, counts, times, offered QoS, type hashes), and
    the bag read back by rosbags and by graspkit."""
    from rosbags.highlevel import AnyReader
    from rosbags.rosbag2 import StoragePlugin
    from rosbags.rosbag2.metadata import parse_qos

    bag, config = SAMPLES[0]
    dst = tmp_path / "results"
    graspkit("replay", BAGS / bag, "--config", BAGS / config, "--out", dst, "--rosbag2")
    ours = yaml.safe_load((dst / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    assert ours["relative_file_paths"] == ["results_0.mcap"]
    theirs_dir = copy_with_rosbags(dst / "results_0.mcap", tmp_path / "theirs", StoragePlugin.MCAP,
                                   None, version=8)
    theirs = yaml.safe_load((theirs_dir / "metadata.yaml").read_text())["rosbag2_bagfile_information"]
    for key in ["version", "storage_identifier", "duration", "starting_time", "message_count",
                "compression_format", "compression_mode"]:
        assert ours[key] == theirs[key], key
    assert ours["files"][0]["message_count"] == theirs["files"][0]["message_count"]
    assert ours["files"][0]["duration"] == theirs["files"][0]["duration"]

    def topics(m):
        return {t["topic_metadata"]["name"]: t for t in m["topics_with_message_count"]}

    a, b = topics(ours), topics(theirs)
    # rosbag2 lists every topic it recorded, with no message too; rosbags copied the
    # topics that have messages.
    assert set(b) <= set(a)
    assert all(a[t]["message_count"] == 0 for t in set(a) - set(b)), sorted(set(a) - set(b))
    for name in b:
        ta, tb = a[name]["topic_metadata"], b[name]["topic_metadata"]
        assert a[name]["message_count"] == b[name]["message_count"], name
        for key in ["type", "serialization_format", "type_description_hash"]:
            assert ta[key] == tb[key], (name, key)
        # rosbags copies no QoS (none given): ours parses as rosbags reads it.
        (q,) = parse_qos(ta["offered_qos_profiles"])
        assert q.depth >= 1
    with AnyReader([dst]) as reader:
        assert reader.message_count == ours["message_count"]
        js = [c for c in reader.connections if c.topic == "/joint_states"]
        n = sum(1 for _ in reader.messages(connections=js))
        assert n == a["/joint_states"]["message_count"] == 300
    again = replay_json(dst, "--config", BAGS / config)
    assert again["inputs"]["/joint_states"] == 300
    # An existing directory is refused, as ros2 bag record refuses it.
    p = graspkit("replay", BAGS / bag, "--config", BAGS / config, "--out", dst, "--rosbag2", code=2)
    assert "exists already" in p.stderr


def test_replay_that_uses_nothing_says_so(tmp_path):
    bag, _ = SAMPLES[0]
    # No topic of the recording is one the config reads.
    cfg = tmp_path / "other_topics.yaml"
    text = (BAGS / SAMPLES[0][1]).read_text()
    text = text.replace("joint_states: /joint_states", "joint_states: /other/joint_states")
    cfg.write_text(text.replace("contacts: grasp/contacts", "contacts: /other/contacts"))
    s = replay_json(BAGS / bag, "--config", cfg, code=3)
    assert s["used_nothing"] and s["inputs_total"] == 0
    (w,) = [w for w in s["warnings"] if w["kind"] == "no_inputs"]
    assert "/joint_states (sensor_msgs/msg/JointState, 300)" in w["message"]
    assert "/other/joint_states" in w["message"]
    p = graspkit("replay", BAGS / bag, "--config", cfg, code=3)
    assert "warning" in p.stderr and "no message of the recording is an input" in p.stderr
    # No joint name of the recording is a joint of the hand.
    cfg = tmp_path / "other_hand.yaml"
    cfg.write_text("hand: three_fingered\n")
    s = replay_json(BAGS / bag, "--config", cfg, code=3)
    assert s["used_nothing"] and s["joint_states_unmatched"] == 300
    (w,) = [w for w in s["warnings"] if w["kind"] == "no_joint_matched"]
    assert "none of the 300 joint states" in w["message"]
    # A replay that uses its recording: no warning, status 0.
    s = replay_json(BAGS / bag, "--config", BAGS / SAMPLES[0][1])
    assert not s["used_nothing"] and s["warnings"] == []


def test_json_summary_follows_its_schema(tmp_path):
    import jsonschema

    schema = json.loads((ROOT / "docs/schemas/replay-summary.schema.json").read_text())
    jsonschema.Draft202012Validator.check_schema(schema)
    validator = jsonschema.Draft202012Validator(schema)
    cfg = tmp_path / "other_hand.yaml"
    cfg.write_text("hand: three_fingered\n")
    cut = tmp_path / "cut.mcap"
    data = (BAGS / SAMPLES[1][0]).read_bytes()
    cut.write_bytes(data[: len(data) // 2])
    runs = [
        ((BAGS / SAMPLES[0][0], "--config", BAGS / SAMPLES[0][1]), 0),
        ((BAGS / SAMPLES[1][0], "--config", BAGS / SAMPLES[1][1], "--sequential"), 0),
        ((BAGS / SAMPLES[0][0], "--config", cfg), 3),
        ((cut, "--config", BAGS / SAMPLES[1][1]), 0),
    ]
    for args, code in runs:
        s = replay_json(*args, code=code)
        errors = sorted(validator.iter_errors(s), key=str)
        assert not errors, f"{args}: {[e.message for e in errors[:5]]}"
        # Every key documented is there (required) and no other (additionalProperties).
        assert set(s) == set(schema["properties"])
