"""graspkit: grasp analysis for robotic and human hands (SynGrasp 2.2 in Rust).

Hands from SynGrasp's built-in models, hand files or URDF; postural synergies;
hard-finger, soft-finger and complete contacts; the grasp matrix G, the hand
Jacobian J, the quasi-static maps, internal forces, rigid-body motions, stiffness,
quality metrics and the Ferrari-Canny epsilon as numpy arrays; force optimisation;
the grasp planner; synergy mapping; MCAP recordings and offline replay.

Units are the hand model's: mm for the built-in SynGrasp hands, m for URDF hands;
radians, newtons. Recordings and replay are SI (the ROS 2 node's messages).

    >>> import graspkit as gk
    >>> g = gk.Grasp("config/scenarios/tripod.json")
    >>> a = g.analyze()
    >>> a.G.shape
    (6, 9)

See docs/python.md.
"""

from __future__ import annotations

import os
from typing import Any, Iterator, Sequence

import numpy as np

from ._native import (
    Analysis,
    Grasp,
    Hand,
    InputError,
    __version__,
    hand_names,
    map_synergies,
    plan,
    santello,
)
from . import _native

__all__ = [
    "Analysis",
    "Contact",
    "Grasp",
    "Hand",
    "InputError",
    "Synergies",
    "__version__",
    "grasp",
    "hand_names",
    "map_synergies",
    "plan",
    "read_recording",
    "replay",
    "santello",
]

CONTACT_TYPES = ("hard_finger", "soft_finger", "complete")


class Contact(dict):
    """A contact of a scenario: on link `link` of finger `finger` (0-based) at
    fraction `alpha` of the link, or on the palm at `palm` (hand frame, hand's unit).
    `type`: hard_finger, soft_finger or complete."""

    def __init__(
        self,
        finger: int = 0,
        link: int = 0,
        alpha: float = 1.0,
        type: str = "hard_finger",
        palm: Sequence[float] | None = None,
    ) -> None:
        if palm is not None:
            super().__init__(palm=[float(x) for x in palm], type=type)
        else:
            super().__init__(finger=finger, link=link, alpha=alpha, type=type)


class Synergies:
    """A synergy choice of a scenario (the `synergies` key)."""

    def __init__(self, spec: dict) -> None:
        self.spec = spec

    @staticmethod
    def santello(n: int) -> "Synergies":
        """The first `n` Santello synergies (paradigmatic hand)."""
        return Synergies({"santello": int(n)})

    @staticmethod
    def matrix(s: Any) -> "Synergies":
        """An explicit nq x nz synergy matrix (rows = joints)."""
        return Synergies({"matrix": np.asarray(s, dtype=float).tolist()})

    @staticmethod
    def from_file(path: str | os.PathLike) -> "Synergies":
        """A synergy file (`graspkit map-synergies --out` writes one)."""
        return Synergies({"file": os.fspath(path)})

    def __repr__(self) -> str:
        return f"Synergies({self.spec!r})"


def grasp(
    hand: "Hand | str | os.PathLike",
    contacts: Sequence[dict],
    q: Any = None,
    synergies: "Synergies | dict | None" = None,
    object_center: Sequence[float] | None = None,
    stiffness: dict | None = None,
    force: dict | None = None,
    delta_zr: Sequence[float] | None = None,
    name: str = "grasp",
) -> Grasp:
    """A Grasp from its parts, through the scenario format of `graspkit analyze`.

    `q`: joint values (rad) or "santello_mean"; None: all zeros. `stiffness`:
    `{"contact": k, "joint": k, "synergy": k}` (scalars or matrices); `force`:
    `{"mu", "fmin", "fmax", "k", "w", "lambda", "torsional_coefficient"}`.
    """
    source = hand.source if isinstance(hand, Hand) else os.fspath(hand)
    if q is None:
        q = [0.0] * (hand.nq if isinstance(hand, Hand) else Hand(source).nq)
    scenario: dict[str, Any] = {
        "name": name,
        "hand": source,
        "q": q if isinstance(q, str) else np.asarray(q, dtype=float),
        "contacts": [dict(c) for c in contacts],
    }
    if synergies is not None:
        scenario["synergies"] = synergies.spec if isinstance(synergies, Synergies) else synergies
    if object_center is not None:
        scenario["object"] = {"center": [float(x) for x in object_center]}
    if stiffness is not None:
        scenario["stiffness"] = stiffness
    if force is not None:
        scenario["force"] = force
    if delta_zr is not None:
        scenario["delta_zr"] = np.asarray(delta_zr, dtype=float)
    return Grasp(scenario)


def _grasp_state(msg: dict) -> dict:
    """GraspState's flattened matrices as matrices."""
    cols = int(msg.get("grasp_matrix_cols", 0))
    g = msg.get("grasp_matrix")
    if isinstance(g, np.ndarray) and cols:
        msg["grasp_matrix"] = g.reshape(6, cols)
    k = msg.get("stiffness")
    if isinstance(k, np.ndarray) and k.size == 36:
        msg["stiffness"] = k.reshape(6, 6)
    return msg


def read_recording(path: str | os.PathLike) -> Iterator[tuple[str, int, dict | bytes]]:
    """Iterate over a recording (MCAP file, rosbag2 bag): (topic, log time in ns,
    message). A message of a type graspkit reads (joint states, contact arrays,
    wrenches, TF, Gazebo contacts, GraspStates, diagnostics, markers) is a dict with
    numpy arrays (points and vectors as n x 3; a GraspState's `grasp_matrix` 6 x n and
    `stiffness` 6 x 6, SI); any other message is its CDR bytes.

    The messages stream: a thread reads and decodes ahead of the loop (at most 1024
    messages), so a recording of any length is never held decoded, and leaving the
    loop early stops the decoding. A path that is not a recording raises OSError
    here, before the first message."""
    reader = _native.read_recording(path)

    def messages() -> Iterator[tuple[str, int, dict | bytes]]:
        try:
            for topic, time, schema, msg in reader:
                if isinstance(msg, dict) and schema.endswith("GraspState"):
                    msg = _grasp_state(msg)
                yield topic, time, msg
        finally:
            reader.close()

    return messages()


class Replay:
    """The GraspStates of a replay, in order (iterate: (time in ns, GraspState
    dict)), and `summary`: what `graspkit replay --json` prints."""

    def __init__(self, states: list, summary: dict) -> None:
        self.states = [(t, _grasp_state(m)) for t, m in states]
        self.summary = summary

    def __iter__(self) -> Iterator[tuple[int, dict]]:
        return iter(self.states)

    def __len__(self) -> int:
        return len(self.states)


def replay(path: str | os.PathLike, config: "str | os.PathLike | dict | None" = None) -> Replay:
    """Replay a recording offline through the node's pipeline (`graspkit replay`).

    `config`: a node config file or a dict of its keys; None: the config recorded in
    the file, else the built-in default. The GraspStates are those the node
    published (SI), `compute_time_us` and `force_solve_time_us` measured anew."""
    states, summary = _native.replay(path, config)
    return Replay(states, summary)
