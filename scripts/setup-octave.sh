#!/usr/bin/env bash
# Installs GNU Octave (Debian's package, 7.3.0 on bookworm) for scripts/bench_syngrasp.sh:
# the benchmark that runs SynGrasp 2.2 itself and graspkit in the same run.
#
# Idempotent: when `octave-cli` runs, nothing is done. Otherwise, as root on Debian,
# `apt-get update` once and `apt-get install -y --no-install-recommends octave`.
#
# Usage: scripts/setup-octave.sh   (from anywhere)
# Needs: root and apt-get (Debian bookworm or later), or an Octave already on PATH.
set -euo pipefail

log() { echo "setup-octave: $*" >&2; }

if command -v octave-cli >/dev/null 2>&1 && octave-cli --version >/dev/null 2>&1; then
  log "$(octave-cli --version | head -n1) is installed"
  exit 0
fi

if [[ $(id -u) -ne 0 ]] || ! command -v apt-get >/dev/null 2>&1; then
  log "GNU Octave is needed (octave-cli on PATH): install it (root with apt-get does it here), then rerun"
  exit 1
fi

log "apt-cache policy octave:"
apt-cache policy octave >&2 || true
log "installing octave with apt-get (no recommends)"
apt-get update -qq
DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends octave
log "$(octave-cli --version | head -n1) is installed"
