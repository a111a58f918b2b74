#!/usr/bin/env bash
# Installs Foxglove's ROS 2 message parser and CDR reader (@foxglove/rosmsg,
# @foxglove/rosmsg2-serialization, versions pinned by tests/foxglove/package-lock.json)
# into tests/foxglove/node_modules, for tests/foxglove/decode.mjs: the check that
# graspkit's recordings open in Foxglove (tests/ros/test_record.py).
#
# Idempotent: a stamp file records the hash of the package files; when it matches and
# the modules load, nothing is done.
#
# Usage: scripts/setup-node.sh   (from anywhere)
# Needs: node (18 or later) and npm; on Debian, installed with apt-get when root.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="$ROOT/tests/foxglove"
STAMP="$DIR/node_modules/.graspkit-setup-node.stamp"

log() { echo "setup-node: $*" >&2; }

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
    log "installing nodejs and npm with apt-get"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq nodejs npm
  else
    log "node and npm are needed (install them, then rerun)"
    exit 1
  fi
fi

HASH="$(cat "$0" "$DIR/package.json" "$DIR/package-lock.json" | sha256sum | cut -d' ' -f1)"
modules_ok() {
  (cd "$DIR" && node -e 'import("@foxglove/rosmsg").then(() => import("@foxglove/rosmsg2-serialization"))') \
    >/dev/null 2>&1
}
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" ]] && modules_ok; then
  log "$DIR/node_modules is up to date"
  exit 0
fi

log "installing the Foxglove packages with npm ci"
(cd "$DIR" && npm ci --no-audit --no-fund --loglevel=error)
modules_ok || { log "the Foxglove modules do not load after npm ci"; exit 1; }
echo "$HASH" >"$STAMP"
log "done"
