#!/usr/bin/env bash
# graspkit against SynGrasp 2.2 itself, in the same run: for each reference case of
# tests/data/syngrasp/ (or scenario file), SynGrasp's per-update work in GNU Octave
# (scripts/bench_syngrasp.m: built from the scenario with SynGrasp's own functions, checked
# against the case's expected.json, then timed with tic/toc) between two runs of
# `graspkit bench` on the same scenario (graspkit, Octave, graspkit: both see the same
# machine state). Prints a table of the medians per update and their ratio, which check
# was used, and the load average.
#
# Usage: scripts/bench_syngrasp.sh --syngrasp DIR [--seconds S] [--iterations N] [CASE|FILE ...]
#   --syngrasp DIR   a SynGrasp 2.2 checkout (the folder with analysis/, grasp_definition/,
#                    modeling/, ..., or one above it, e.g. a clone whose Syngrasp2.2/ holds
#                    them); default $SYNGRASP_DIR. SynGrasp is not part of this repository:
#                    get it yourself (see docs/benchmarks.md).
#   --seconds S      SynGrasp's timing per case, about (default 1.5; at least 5 updates)
#   --iterations N   graspkit bench's iterations per run (default 10000)
#   CASE ...         case names (tests/data/syngrasp/CASE.scenario.json); default: every
#                    case whose contacts are all hard_finger. Cases with soft_finger or
#                    complete contacts are skipped (SynGrasp's quasi-static functions
#                    assume 3 force components per contact).
#   FILE ...         a scenario file in the reference format (tests/data/syngrasp/README.md),
#                    any path (an argument holding a / or ending in .json, or an existing
#                    file). Its name: the file's, less .json and .scenario. Checked against
#                    NAME.expected.json beside it when there is one; otherwise against
#                    `graspkit analyze FILE` (the same keys, the same tolerance: it checks
#                    that SynGrasp and graspkit agree on that scenario, not that either
#                    agrees with a stored reference). The table says which check was used.
# Environment: SYNGRASP_DIR, GRASPKIT_BIN (default $CARGO_TARGET_DIR or target/, release;
# built with `cargo build --release --bin graspkit` when absent), OCTAVE (octave-cli).
# Needs: GNU Octave 7 or later (scripts/setup-octave.sh), python3 (reads graspkit's JSON).
#
# SynGrasp's checkout is never modified. Its defects on Linux/Octave are worked around in
# a copy in a temporary directory, removed at exit:
#   - SGhuman24DoF calls SGmakefinger/SGmakehand (the functions are SGmakeFinger and
#     SGmakeHand: fine on case-insensitive file systems only) and opens a figure and plots
#     the hand (no graphics toolkit in octave-cli): the copy calls the right names and does
#     not plot;
#   - resources/ker.m, ortco.m and sums.m end with a DOS end-of-file byte (0x1A), a parse
#     error for Octave: the copy drops that byte;
#   - the Jacobian's sign under a reflected finger base (three_fingered) is corrected in
#     bench_syngrasp.m, as the reference data is.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DATA="$ROOT/tests/data/syngrasp"
SYNGRASP="${SYNGRASP_DIR:-}"
SECONDS_PER_CASE=1.5
ITERATIONS=10000
OCTAVE="${OCTAVE:-octave-cli}"
CASES=()

log() { echo "bench_syngrasp: $*" >&2; }
usage() { sed -n '2,/^set -euo/p' "$0" | sed '$d; s/^# \{0,1\}//' >&2; }

while [[ $# -gt 0 ]]; do
  case "$1" in
    --syngrasp) SYNGRASP="${2:?--syngrasp needs a directory}"; shift 2 ;;
    --syngrasp=*) SYNGRASP="${1#*=}"; shift ;;
    --seconds) SECONDS_PER_CASE="${2:?}"; shift 2 ;;
    --iterations) ITERATIONS="${2:?}"; shift 2 ;;
    -h|--help) usage; exit 0 ;;
    -*) log "unknown option $1"; usage; exit 2 ;;
    *) CASES+=("$1"); shift ;;
  esac
done

need_syngrasp() {
  log "$1"
  log "this benchmark needs a checkout of SynGrasp 2.2 (MATLAB/Octave toolbox, not part of graspkit):"
  log "  pass --syngrasp DIR or set SYNGRASP_DIR to the folder holding its analysis/, grasp_definition/,"
  log "  grasp_quality_metrics/, modeling/, resources/ and utils/ (or a folder above it)."
  log "  SynGrasp 2.2 is distributed at http://sirslab.dii.unisi.it/syngrasp/ ; docs/benchmarks.md names"
  log "  the public copy this benchmark was run with."
  exit 2
}

[[ -n "$SYNGRASP" ]] || need_syngrasp "no SynGrasp directory given"
[[ -d "$SYNGRASP" ]] || need_syngrasp "$SYNGRASP is not a directory"
SYNGRASP="$(cd "$SYNGRASP" && pwd)"

# SynGrasp's functions this benchmark calls (and what they call).
REQUIRED=(
  SGparadigmatic SGhuman24DoF SGDLRHandII SG3Fingered SGmodularHand SGunderActuated1
  SGmakeFinger SGmakeHand SGmoveHand SGfingertips SGjoints SGDHMatrix SGsantelloSynergies
  SGdefineSynergies SGjointStiffness SGsynergyStiffness SGcontactStiffness
  SGaddContact SGmakeObject SGselectionMatrix SGhMatrix SGgraspMatrix SGgTildeMatrix
  SGjacobianMatrix SGskew SGisHand SGisObject SGisFinger
  SGminSVG SGgraspIsotropyIndex SGdistSingularConfiguration SGmanipEllipsoidVolume
  SGunifTransf SGgraspStiffness SGquasistaticMaps SGquasistatic ima ker ortco
)
# The folder that holds grasp_definition/SGgraspMatrix.m (examples/ and GUI/ are not used).
mapfile -t found < <(find "$SYNGRASP" -maxdepth 3 -path '*/grasp_definition/SGgraspMatrix.m' | sort)
[[ ${#found[@]} -gt 0 ]] || need_syngrasp "no grasp_definition/SGgraspMatrix.m under $SYNGRASP"
[[ ${#found[@]} -eq 1 ]] || need_syngrasp "$SYNGRASP holds more than one SynGrasp: ${found[*]%/grasp_definition/SGgraspMatrix.m}"
CORE="$(dirname "$(dirname "${found[0]}")")"
find_fn() { find "$1" -name "$2.m" -not -path '*/examples/*' -not -path '*/GUI/*' -print -quit; }
missing=()
for f in "${REQUIRED[@]}"; do [[ -n "$(find_fn "$CORE" "$f")" ]] || missing+=("$f"); done
for f in S_matrix qm; do
  [[ -n "$(find "$CORE" -name "$f.mat" -print -quit)" ]] || missing+=("$f.mat")
done
[[ ${#missing[@]} -eq 0 ]] || need_syngrasp "$CORE lacks ${missing[*]}"

command -v "$OCTAVE" >/dev/null 2>&1 || { log "$OCTAVE not found: run scripts/setup-octave.sh"; exit 2; }
command -v python3 >/dev/null 2>&1 || { log "python3 is needed (it reads graspkit bench's JSON)"; exit 2; }

GRASPKIT="${GRASPKIT_BIN:-${CARGO_TARGET_DIR:-$ROOT/target}/release/graspkit}"
if [[ ! -x "$GRASPKIT" ]]; then
  log "building graspkit (cargo build --release --bin graspkit)"
  (cd "$ROOT" && cargo build --release --bin graspkit)
fi

# The cases: named, or every all-hard-finger case.
if [[ ${#CASES[@]} -eq 0 ]]; then
  for f in "$DATA"/*.scenario.json; do
    CASES+=("$(basename "$f" .scenario.json)")
  done
fi

# A copy of SynGrasp's core, with the run-time fixes (see the header).
TMP="$(mktemp -d "${TMPDIR:-/tmp}/bench_syngrasp.XXXXXX")"
trap 'rm -rf "$TMP"' EXIT
mkdir -p "$TMP/sg"
for d in "$CORE"/*/; do
  case "$(basename "$d")" in examples|GUI|graphics|graspplanner) continue ;; esac
  cp -r "$d" "$TMP/sg/"
done
while IFS= read -r -d '' f; do
  tr -d '\032' <"$f" >"$f.fixed" && mv "$f.fixed" "$f"
done < <(grep -rlZ $'\x1a' --include='*.m' "$TMP/sg" || true)
H24="$(find_fn "$TMP/sg" SGhuman24DoF)"
sed -i -E 's/\bSGmakefinger\(/SGmakeFinger(/; s/\bSGmakehand\(/SGmakeHand(/;
           /^\s*(figure|hold on|axis\(.equal.\)|SGplotHand\(new_hand\))\s*;?\s*\r?$/d' "$H24"
if grep -qE '\bSGmake(finger|hand)\(|^\s*(figure|SGplotHand)\b' "$H24"; then
  log "warning: could not fix $H24 (a SynGrasp other than 2.2?): the human24 cases may fail"
fi
PATHS=()
for f in "${REQUIRED[@]}"; do PATHS+=("$(dirname "$(find_fn "$TMP/sg" "$f")")"); done
PATHS+=("$(dirname "$(find "$TMP/sg" -name S_matrix.mat -print -quit)")")
ADDPATH="warning('off', 'Octave:shadowed-function'); addpath($(printf "'%s'\n" "${PATHS[@]}" "$ROOT/scripts" | sort -u | paste -sd, -));"

# SynGrasp's identity: its git commit when the checkout is a git work tree, and a digest
# of the files it runs here.
SG_COMMIT="$(git -C "$SYNGRASP" rev-parse HEAD 2>/dev/null || echo "not a git work tree")"
SG_DIGEST="$(cd "$CORE" && for f in "${REQUIRED[@]}"; do find_fn . "$f"; done | sort | xargs cat | sha256sum | cut -c1-16)"

echo "# graspkit vs SynGrasp 2.2 in Octave, the same run"
echo "date:      $(date)"
echo "graspkit:  $GRASPKIT, graspkit bench --iterations $ITERATIONS (the work tree: $(git -C "$ROOT" rev-parse --short HEAD 2>/dev/null || echo '?'); its code, src/ Cargo.* vendor/, last changed in $(git -C "$ROOT" log -1 --format='%h %cd' --date=short -- src Cargo.toml Cargo.lock vendor 2>/dev/null || echo '?'))"
echo "SynGrasp:  $CORE (commit: $SG_COMMIT; sha256 of the $((${#REQUIRED[@]})) functions' files: $SG_DIGEST)"
echo "Octave:    $("$OCTAVE" --version | head -n1); $("$OCTAVE" --norc -q --eval 'printf("%s; %s\n", version("-blas"), version("-lapack"))' 2>/dev/null | head -n1)"
echo "machine:   $(nproc) cores, $(grep -m1 'model name' /proc/cpuinfo | cut -d: -f2- | sed 's/^ //')"
echo "load:      $(cut -d' ' -f1-3 /proc/loadavg) (1, 5, 15 min) at the start"
echo

STAGES=(kinematics contacts_h_g_j metrics stiffness quasistatic_maps_and_e)
# graspkit bench's medians (µs): total, then the stages.
graspkit_us() {
  "$GRASPKIT" bench "$1" --iterations "$ITERATIONS" | python3 -c '
import json, sys
m = json.load(sys.stdin)["median_ns"]
print(" ".join("%.3f" % (m[k] / 1e3) for k in ["total"] + sys.argv[1:]))' "${STAGES[@]}"
}

ROWS=()
STAGE_ROWS=()
CHECKS=()
for arg in "${CASES[@]}"; do
  if [[ "$arg" == */* || "$arg" == *.json || -f "$arg" ]]; then
    # A scenario file: its expected.json beside it, or graspkit analyze's output.
    [[ -f "$arg" ]] || { log "no scenario file $arg"; exit 2; }
    sc="$(cd "$(dirname "$arg")" && pwd)/$(basename "$arg")"
    c="$(basename "$sc" .json)"
    c="${c%.scenario}"
    ex="$(dirname "$sc")/$c.expected.json"
    if [[ -f "$ex" ]]; then
      check="expected.json"
    else
      check="graspkit analyze"
      ex="$TMP/$c.analyze.json"
      if ! "$GRASPKIT" analyze "$sc" >"$ex" 2>"$TMP/$c.analyze.err"; then
        cat "$TMP/$c.analyze.err" >&2
        log "graspkit analyze failed on $sc"; exit 2
      fi
    fi
  else
    c="$arg"
    sc="$DATA/$c.scenario.json"
    ex="$DATA/$c.expected.json"
    check="expected.json"
    if [[ ! -f "$sc" || ! -f "$ex" ]]; then
      log "no $c.scenario.json and $c.expected.json in $DATA"; exit 2
    fi
  fi
  if grep -qE '"type": *"(soft_finger|complete)"' "$sc"; then
    echo "## $c: skipped (soft_finger/complete contacts: SynGrasp's quasi-static functions assume 3 force components per contact)"
    echo
    continue
  fi
  echo "## $c"
  read -r -a g1 <<<"$(graspkit_us "$sc")"
  out="$TMP/$c.octave.txt"
  if ! "$OCTAVE" --norc --no-window-system -q \
      --eval "$ADDPATH bench_syngrasp('$sc', '$ex', $SECONDS_PER_CASE, [], '$check')" >"$out" 2>&1; then
    grep -v 'ignoring const execution_exception' "$out" || true
    log "Octave failed on $c"
    ROWS+=("| $c | | | | error | | | $check |")
    continue
  fi
  read -r -a g2 <<<"$(graspkit_us "$sc")"
  grep -v -e 'ignoring const execution_exception' -e '^SGBENCH' "$out" || true
  line="$(grep '^SGBENCH' "$out")"
  get() { sed -E "s/.* $1=([^ ]+).*/\1/" <<<"$line"; }
  echo "  graspkit bench: median ${g1[0]} µs, then ${g2[0]} µs per update; load $(cut -d' ' -f1 /proc/loadavg)"
  echo
  gk="$(awk -v a="${g1[0]}" -v b="${g2[0]}" 'BEGIN { printf "%.2f", (a + b) / 2 }')"
  sg="$(awk -v s="$(get total_ms)" 'BEGIN { printf "%.3f", s }')"
  ratio="$(awk -v s="$sg" -v g="$gk" 'BEGIN { printf "%.0f", s * 1000 / g }')"
  ROWS+=("| $c | $(get nq)/$(get nz)/$(get nc) | ${g1[0]} / ${g2[0]} | $sg | $(get reps) | ${ratio}× | $(get checks) $(get passed) | $check |")
  srow="| $c |"
  for i in "${!STAGES[@]}"; do
    s="${STAGES[$i]}"
    gs="$(awk -v a="${g1[$((i + 1))]}" -v b="${g2[$((i + 1))]}" 'BEGIN { printf "%.2f", (a + b) / 2 }')"
    ss="$(get "${s}_ms")"
    srow+=" $gs / $(awk -v s="$ss" 'BEGIN { printf "%.3f", s }') ($(awk -v s="$ss" -v g="$gs" 'BEGIN { if (g > 0) printf "%.0f×", s * 1000 / g; else printf "–" }')) |"
  done
  STAGE_ROWS+=("$srow")
  CHECKS+=("$c: $(get checks) $(get passed) against $check")
done

echo "## Medians per update"
echo
echo "| case | nq/nz/contacts | graspkit µs (run before / after) | SynGrasp ms | SynGrasp updates | ratio | checks | checked against |"
echo "| --- | --- | --- | --- | --- | --- | --- | --- |"
printf '%s\n' "${ROWS[@]}"
echo
echo "ratio: SynGrasp's median over the mean of graspkit's two medians. checked against:"
echo "expected.json (SynGrasp's stored reference for the case) or graspkit analyze (graspkit's"
echo "own output for that scenario: SynGrasp and graspkit agree, no stored reference)."
echo
echo "## Stages: graspkit µs / SynGrasp ms (ratio)"
echo
echo "| case |$(printf ' %s |' "${STAGES[@]}")"
echo "| --- |$(printf ' --- |%.0s' "${STAGES[@]}")"
printf '%s\n' "${STAGE_ROWS[@]}"
echo
echo "load: $(cut -d' ' -f1-3 /proc/loadavg) (1, 5, 15 min) at the end"
