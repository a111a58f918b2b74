#!/usr/bin/env bash
# Replay benchmark: a 100 000-message recording of the paradigmatic hand (full
# actuation, 5 fingertip contacts, joint states at 1 kHz moving back and forth along
# Santello synergy 1, 100 s of recorded time), replayed with `graspkit replay --fast`
# and force optimisation on (bags/bench_paradigmatic_5contacts.yaml: forces at most
# 100 solves per second of recorded time, ε at 10 Hz). Release build; prints the
# replay summary (input messages per second on the last line), first with the default
# two threads (joint states analysed ahead on a worker), then with --sequential.
#
# Usage: scripts/bench_replay.sh [MESSAGES]   (default 100000)
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
N="${1:-100000}"
OUT="${TMPDIR:-/tmp}/graspkit-bench-replay"
mkdir -p "$OUT"
cd "$ROOT"
cargo build --release --quiet --bin graspkit --example make_recording
target/release/examples/make_recording santello --contacts 5 --messages "$N" --hz 1000 \
  --cycle 2.0 --out "$OUT/bench.mcap"
ls -l "$OUT/bench.mcap"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
for mode in two-threads sequential; do
  echo "== $mode"
  flag=""
  [ "$mode" = sequential ] && flag=--sequential
  target/release/graspkit replay "$OUT/bench.mcap" --fast $flag \
    --config bags/bench_paradigmatic_5contacts.yaml --out "$OUT/results-$mode.mcap"
  echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
done
