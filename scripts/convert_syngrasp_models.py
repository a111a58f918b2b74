#!/usr/bin/env python3
"""Converts SynGrasp 2.2's hand models and Santello synergies from
../shared/data/syngrasp_models.json into graspkit's YAML files in config/.

Run from the repository root: python3 scripts/convert_syngrasp_models.py [path/to/syngrasp_models.json]
Numbers are written with repr(), so they round-trip exactly.
"""
import json
import os
import sys

FINGER_NAMES = {
    "paradigmatic": ["thumb", "index", "middle", "ring", "little"],
    "human24": ["thumb", "index", "middle", "ring", "little"],
    "dlr_ii": ["thumb", "index", "middle", "ring", "little"],
    "three_fingered": ["finger0", "finger1", "finger2"],
    "modular": ["finger0", "finger1", "finger2"],
    "underactuated1": ["finger0", "finger1", "finger2"],
}
SOURCES = {
    "paradigmatic": "SynGrasp 2.2 SGparadigmatic",
    "human24": "SynGrasp 2.2 SGhuman24DoF",
    "dlr_ii": "SynGrasp 2.2 SGDLRHandII",
    "three_fingered": "SynGrasp 2.2 SG3Fingered",
    "modular": "SynGrasp 2.2 SGmodularHand",
    "underactuated1": "SynGrasp 2.2 SGunderActuated1",
}


def num(x):
    x = float(x)
    if x == int(x) and abs(x) < 1e15:
        return str(int(x)) if x != 0 else "0"
    return repr(x)


def row(values):
    return "[" + ", ".join(num(v) for v in values) + "]"


def hand_yaml(key, h):
    names = FINGER_NAMES[key]
    lines = [
        f"# {h['name']} hand, converted from SynGrasp 2.2 by scripts/convert_syngrasp_models.py",
        "# DH rows are [alpha, a, theta, d]; link transform T = Rz(theta + q) Tz(d) Tx(a) Rx(alpha).",
        f"name: {key}",
        f"length_unit: {h['length_unit']}",
        f"source: {SOURCES[key]}",
        "fingers:",
    ]
    limits = h["joint_limits"]
    j = 0
    for i, f in enumerate(h["fingers"]):
        n = len(f["dh"])
        lines.append(f"  - name: {names[i]}")
        lines.append("    base:")
        for r in f["base"]:
            lines.append(f"      - {row(r)}")
        lines.append("    dh:")
        for r in f["dh"]:
            lines.append(f"      - {row(r)}")
        lines.append("    joints: [" + ", ".join(f"{names[i]}_j{k}" for k in range(n)) + "]")
        lines.append("    limits:")
        for k in range(n):
            lines.append(f"      - {row(limits[j + k])}")
        j += n
    assert j == len(limits), key
    return "\n".join(lines) + "\n"


def main():
    src = sys.argv[1] if len(sys.argv) > 1 else "../shared/data/syngrasp_models.json"
    data = json.load(open(src))
    os.makedirs("config/hands", exist_ok=True)
    os.makedirs("config/synergies", exist_ok=True)
    for key in FINGER_NAMES:
        with open(f"config/hands/{key}.yaml", "w") as out:
            out.write(hand_yaml(key, data[key]))
    s = data["santello"]
    lines = [
        "# Santello postural synergies for the paradigmatic hand (SynGrasp 2.2 SGsantelloSynergies),",
        "# converted by scripts/convert_syngrasp_models.py.",
        f"# {s.get('note', '')}",
        "hand: paradigmatic",
        "q0: " + row(s["qm"]),
        "S:",
    ]
    for r in s["S"]:
        lines.append(f"  - {row(r)}")
    with open("config/synergies/santello.yaml", "w") as out:
        out.write("\n".join(lines) + "\n")


if __name__ == "__main__":
    main()
