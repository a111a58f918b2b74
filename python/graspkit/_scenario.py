"""Scenario dicts: what `graspkit.grasp()` writes and `graspkit.Grasp` reads.

The format is that of `graspkit analyze` (docs/user-guide.md); numpy arrays and
numpy scalars in a dict are written as lists and numbers.
"""

from __future__ import annotations

import json
import os
from typing import Any


def _plain(obj: Any) -> Any:
    if hasattr(obj, "tolist"):  # numpy arrays and scalars
        return obj.tolist()
    if isinstance(obj, os.PathLike):
        return os.fspath(obj)
    raise TypeError(f"{type(obj).__name__} is not allowed in a scenario")


def to_json(scenario: dict) -> str:
    """The scenario dict as JSON text."""
    return json.dumps(scenario, default=_plain, allow_nan=True)
