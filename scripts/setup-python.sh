#!/usr/bin/env bash
# Makes (or extends) the project's venv .venv/ with the Python package `graspkit`
# (python/, built by maturin in release into python/target) and what its tests and
# graspkit.distributed use: numpy, pyarrow, ray, pytest.
#
# Idempotent: a stamp file records the hash of the pip packages' list; when it
# matches they are not installed again. The extension is built and installed every
# time (cargo rebuilds only what changed: about 15 s in all when nothing did).
#
# Usage: scripts/setup-python.sh            (from anywhere; the venv is <repo>/.venv)
#        GRASPKIT_VENV=/path/venv scripts/setup-python.sh
# Needs: python3 (3.11 or later) with venv, the Rust toolchain, a C compiler (the
# library's SQLite and zstd), PyPI.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
VENV="${GRASPKIT_VENV:-$ROOT/.venv}"
PYTHON="${PYTHON:-python3}"
STAMP="$VENV/.graspkit-setup-python.stamp"

PIP_PACKAGES=(
  "maturin>=1.9,<2" "numpy>=1.23" "pyarrow>=14" "ray>=2.9" "pytest>=7"
)

log() { echo "setup-python: $*" >&2; }

if [[ ! -x "$VENV/bin/python" ]]; then
  "$PYTHON" -c "import venv, ensurepip" >/dev/null 2>&1 || {
    if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
      log "installing python3-venv with apt-get"
      apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq python3-venv
    else
      log "python3 has no venv module: install python3-venv, then rerun"
      exit 1
    fi
  }
  log "creating $VENV"
  "$PYTHON" -m venv "$VENV"
fi

HASH="$({ printf '%s\n' "${PIP_PACKAGES[@]}"; } | sha256sum | cut -d' ' -f1)"
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" ]] &&
  "$VENV/bin/python" -c "import numpy, pyarrow, ray, pytest" >/dev/null 2>&1 &&
  [[ -x "$VENV/bin/maturin" ]]; then
  log "packages up to date"
else
  log "installing ${PIP_PACKAGES[*]} (ray's wheel is large: the first time takes minutes)"
  "$VENV/bin/pip" install --quiet "${PIP_PACKAGES[@]}"
  echo "$HASH" >"$STAMP"
fi

log "building the extension (release, python/target)"
WHEELS="$ROOT/python/target/wheels"
rm -rf "$WHEELS"
(cd "$ROOT/python" && "$VENV/bin/maturin" build --release --quiet -i "$VENV/bin/python" -o "$WHEELS") ||
  { log "maturin build failed"; exit 1; }
WHEEL="$(ls "$WHEELS"/graspkit-*.whl)"
"$VENV/bin/pip" install --quiet --force-reinstall --no-deps "$WHEEL"
"$VENV/bin/python" -c "import graspkit, graspkit.distributed" || { log "graspkit does not import"; exit 1; }
log "ready: $VENV (graspkit $("$VENV/bin/python" -c 'import graspkit; print(graspkit.__version__)'))"
