"""Every message of an MCAP file read by the three ROS 2 readers that open graspkit's
recordings: Foxglove's (`@foxglove/rosmsg` parse + `@foxglove/rosmsg2-serialization`
CDR reader, run by tests/foxglove/decode.mjs under node), mcap-ros2-support's and
rosbags', each from the schema text in the file. `assert_readers_agree` checks that
each reader parses every schema and decodes every message, and that the three agree
value for value."""

import base64
import dataclasses
import json
import math
import pathlib
import subprocess

import numpy as np
from mcap.reader import make_reader
from mcap_ros2.decoder import DecoderFactory

ROOT = pathlib.Path(__file__).resolve().parent.parent.parent
_NODE_READY = []


def setup_node():
    """Installs the Foxglove packages (scripts/setup-node.sh, idempotent) once per run."""
    if not _NODE_READY:
        subprocess.run(["bash", str(ROOT / "scripts/setup-node.sh")], check=True, timeout=600)
        _NODE_READY.append(True)


def raw_messages(path):
    """(schemas {name: text}, [(topic, schema name, data bytes)]) in file order."""
    schemas, messages = {}, []
    with open(path, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert schema is not None, f"{channel.topic}: no schema"
            assert schema.encoding == "ros2msg", f"{schema.name}: {schema.encoding}"
            schemas[schema.name] = schema.data.decode()
            messages.append((channel.topic, schema.name, bytes(message.data)))
    return schemas, messages


def foxglove(schemas, messages, tmp_path):
    """Foxglove's parse of each schema and decode of each message (decode.mjs)."""
    setup_node()
    inp = tmp_path / "foxglove-in.json"
    inp.write_text(json.dumps({
        "schemas": [{"name": n, "text": t} for n, t in schemas.items()],
        "messages": [{"schema": s, "data": base64.b64encode(d).decode()} for _, s, d in messages],
    }))
    p = subprocess.run(["node", str(ROOT / "tests/foxglove/decode.mjs"), str(inp)],
                       capture_output=True, text=True, timeout=300, cwd=ROOT / "tests/foxglove")
    assert p.returncode == 0, p.stderr
    return json.loads(p.stdout)


def plain(msg):
    """A decoded message (mcap_ros2 dynamic or rosbags dataclass) as nested plain values."""
    if isinstance(msg, (bool, int, float, str)):
        return msg
    if isinstance(msg, (bytes, bytearray)):
        return list(msg)
    if isinstance(msg, np.ndarray):
        return [plain(v) for v in msg.tolist()]
    if isinstance(msg, (list, tuple)):
        return [plain(v) for v in msg]
    if dataclasses.is_dataclass(msg):
        # rosbags' message classes; constants are class variables, not fields.
        return {f.name: plain(getattr(msg, f.name)) for f in dataclasses.fields(msg)
                if f.name != "__msgtype__"}
    slots = getattr(msg, "__slots__", None)
    if slots:
        return {k.lstrip("_"): plain(getattr(msg, k)) for k in slots}
    raise TypeError(f"cannot compare a {type(msg)}")


def assert_equal(ref, other, path):
    """`other` (Foxglove's JSON or another reader's plain values) equals `ref`."""
    if isinstance(ref, dict):
        assert isinstance(other, dict), f"{path}: {other!r}"
        # Constants (UPPER_CASE by ROS's naming rules; field names are lower case) are
        # attributes of some readers' messages and not of others': compare fields.
        ref = {k: v for k, v in ref.items() if not k.isupper()}
        other = {k: v for k, v in other.items() if not k.isupper()}
        assert set(ref) == set(other), f"{path}: fields {sorted(set(ref) ^ set(other))}"
        for k in ref:
            assert_equal(ref[k], other[k], f"{path}.{k}")
    elif isinstance(ref, list):
        assert isinstance(other, list) and len(ref) == len(other), f"{path}: {len(ref)} vs {other!r:.80}"
        for i, (a, b) in enumerate(zip(ref, other)):
            assert_equal(a, b, f"{path}[{i}]")
    elif isinstance(ref, bool):
        assert other is ref, f"{path}: {ref!r} vs {other!r}"
    elif isinstance(ref, int):
        # Foxglove's 64-bit integers are bigints, written as decimal strings.
        assert not isinstance(other, bool) and int(other) == ref, f"{path}: {ref!r} vs {other!r}"
    elif isinstance(ref, float):
        b = float(other)  # "NaN", "Infinity" from Foxglove's JSON
        assert (math.isnan(ref) and math.isnan(b)) or ref == b, f"{path}: {ref!r} vs {other!r}"
    else:
        assert ref == other, f"{path}: {ref!r} vs {other!r}"


def assert_readers_agree(path, tmp_path):
    """Foxglove, mcap-ros2-support and rosbags read every schema and message of `path`
    and decode the same values. Returns (schema names, message count)."""
    from rosbags.typesys import Stores, get_types_from_msg, get_typestore

    schemas, messages = raw_messages(path)
    assert messages, f"{path}: no message"
    fox = foxglove(schemas, messages, tmp_path)
    failed = {s["name"]: s["error"] for s in fox["schemas"] if s["error"]}
    assert not failed, f"Foxglove's parser refuses: {failed}"
    # mcap-ros2-support, from the file's schemas.
    with open(path, "rb") as f:
        ref = [plain(d) for _, _, _, d in
               make_reader(f, decoder_factories=[DecoderFactory()]).iter_decoded_messages()]
    assert len(ref) == len(messages)
    # rosbags, from the same schema texts.
    store = get_typestore(Stores.EMPTY)
    for name, text in schemas.items():
        store.register(get_types_from_msg(text, name))
    for k, ((topic, schema, data), r, fm) in enumerate(zip(messages, ref, fox["messages"])):
        where = f"message {k} ({topic}, {schema})"
        assert fm["error"] is None, f"{where}: Foxglove: {fm['error']}"
        assert fm["read_bytes"] == len(data) and not fm["trailing"], \
            f"{where}: Foxglove read {fm['read_bytes']} of {len(data)} bytes"
        assert_equal(r, fm["value"], f"{where}: Foxglove")
        assert_equal(r, plain(store.deserialize_cdr(data, schema)), f"{where}: rosbags")
    return sorted(schemas), len(messages)
