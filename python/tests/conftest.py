"""Shared fixtures of the Python package's tests (run by tests/python.rs)."""

import json
import os
import subprocess
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]
REFERENCE = Path(os.environ.get("GRASPKIT_REFERENCE", ROOT / "tests" / "data" / "syngrasp"))


def cases():
    return sorted(REFERENCE.glob("*.scenario.json"))


@pytest.fixture(scope="session")
def graspkit_bin() -> str:
    """The command line built from the same library (tests/python.rs passes it)."""
    path = os.environ.get("GRASPKIT_BIN")
    assert path and os.path.exists(path), "GRASPKIT_BIN must name the graspkit binary"
    return path


def run_cli(binary: str, *args: str) -> subprocess.CompletedProcess:
    return subprocess.run([binary, *args], cwd=ROOT, capture_output=True, text=True, timeout=600)


def cli_json(binary: str, *args: str) -> dict:
    out = run_cli(binary, *args)
    assert out.returncode == 0, f"graspkit {' '.join(args)}: {out.stderr}"
    return json.loads(out.stdout)
