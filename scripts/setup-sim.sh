#!/usr/bin/env bash
# Adds to the project's venv .venv/ the independent physics simulator the planner is
# checked against (scripts/sim_check.py, tests/sim.rs): MuJoCo's Python bindings, with
# numpy.
#
# Idempotent: a stamp file records the hash of the package list; when it matches and
# `import mujoco` works, nothing is installed.
#
# Usage: scripts/setup-sim.sh            (from anywhere; the venv is <repo>/.venv)
#        GRASPKIT_VENV=/path/venv scripts/setup-sim.sh
# Needs: python3 (3.10 or later) with venv (python3-venv is installed with apt-get
# when root on Debian), PyPI (or a wheel directory pip finds).
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${GRASPKIT_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
STAMP="$VENV/.graspkit-setup-sim.stamp"

PIP_PACKAGES=("mujoco==4.0.0" "numpy>=1.23")

log() { echo "setup-sim: $*" >&2; }

if [[ ! -x "$VENV/bin/python" ]]; then
  # A fresh Debian may lack python3 or its venv module: installed with apt-get when
  # root.
  if ! "$PYTHON" -c "import venv, ensurepip" >/dev/null 2>&1; then
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
      log "installing python3 and python3-venv with apt-get"
      apt-get update -qq
      DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3 python3-venv
    else
      log "$PYTHON with its venv module is missing: install python3-venv, then rerun"
      exit 1
    fi
  fi
  log "creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi

HASH="$(printf '%s\n' "${PIP_PACKAGES[@]}" | sha256sum | cut -d' ' -f1)"
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" ]] &&
  "$VENV/bin/python" -c "import mujoco, numpy" >/dev/null 2>&1; then
  log "packages up to date"
else
  log "installing ${PIP_PACKAGES[*]}"
  "$VENV/bin/pip" install --quiet "${PIP_PACKAGES[@]}"
  echo "$HASH" >"$STAMP"
fi
log "ready: $VENV (mujoco $("$VENV/bin/python" -c 'import mujoco; print(mujoco.__version__)'))"
