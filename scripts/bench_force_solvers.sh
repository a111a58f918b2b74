#!/usr/bin/env bash
# The force solve along the replay benchmark's trajectory (paradigmatic hand, full
# actuation, 5 fingertip hard contacts, margin objective, 500 configurations in
# turn), by graspkit's default path, its dense interior-point method alone,
# clarabel's re-solve and ECOS, in one run: the criterion bench
# `margin_replay_trajectory` (its own print gives the median of 2 500 single
# solves), then the same 500 cone programs exported and solved by ECOS
# (scripts/bench_ecos.py). Installs ECOS into the project's venv (.venv, made by
# scripts/setup-ros.sh) on first use.
#
# Usage: scripts/bench_force_solvers.sh
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
cd "$ROOT"
PY=.venv/bin/python
[ -x "$PY" ] || scripts/setup-ros.sh
"$PY" -c "import ecos" 2>/dev/null || .venv/bin/pip install --quiet ecos==2.0.14
OUT="${TMPDIR:-/tmp}/graspkit-force-programs.json"
echo "load before: $(cut -d' ' -f1-3 /proc/loadavg)"
cargo bench --bench optimize --no-default-features --features replay -- \
  margin_replay_trajectory --warm-up-time 1 --measurement-time 4 2>&1 |
  grep -E "single solves|trajectory problems|^margin_replay_trajectory/|time:"
cargo run --release --quiet --example force_tuning -- -n 500 export "$OUT"
"$PY" scripts/bench_ecos.py "$OUT"
echo "load after: $(cut -d' ' -f1-3 /proc/loadavg)"
