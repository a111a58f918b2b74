#!/usr/bin/env bash
# Runs the cargo-fuzz targets of fuzz/fuzz_targets/ for a bounded time each, seeded
# with the project's own files: the recording reader (the sample bags), scenarios
# (the reference cases), hand files and URDFs (config/hands), objects (a few object
# files, meshes and descriptions written here) and node configs (config/, bags/).
# Not part of the tests (needs a nightly toolchain); the bounded, stable version of
# the same properties is `cargo test --test core mutations` and
# `cargo test --test ros seeded_mutations_never_panic`. Builds the targets with the
# flags cargo-fuzz uses (libFuzzer coverage, AddressSanitizer, debug assertions), so
# cargo-fuzz itself is not needed; with it, `cargo +nightly fuzz run TARGET` is the
# same run.
#
# Usage: scripts/fuzz.sh [SECONDS] [TARGET...]   (default 300 s each, every target)
# Crashes land in fuzz/artifacts/TARGET/ (the script exits non-zero); each target's
# last lines (runs, coverage) are printed at the end.
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SECS="${1:-300}"
shift || true
ALL=(read_recording scenario hand_file urdf object_file node_config)
TARGETS=("${@:-${ALL[@]}}")
TARGET="$(rustc -vV | sed -n 's/^host: //p')"
cd "$ROOT/fuzz"

seed() { # seed TARGET FILE...
  local dir="corpus/$1"
  shift
  mkdir -p "$dir"
  for f in "$@"; do cp -n "$f" "$dir/" 2>/dev/null || true; done
}
seed read_recording "$ROOT"/bags/*.mcap
seed scenario "$ROOT"/tests/data/syngrasp/*.scenario.json "$ROOT"/config/scenarios/*.json
seed hand_file "$ROOT"/config/hands/*.yaml
seed urdf "$ROOT"/config/hands/*.urdf
seed node_config "$ROOT"/config/node.yaml "$ROOT"/bags/*.yaml
# Objects: the first byte chooses the parser (0 object file, 1 OBJ, 2 STL, 3 description).
mkdir -p corpus/object_file
printf '\0shape: box\nsize: [40, 30, 20]\nposition: [0, 0, 60]\nrotation_rpy: [0, 0.3, 0]\n' \
  > corpus/object_file/box.yaml
printf '\0{"shape": "cylinder", "radius": 20, "height": 80, "quaternion_xyzw": [0, 0, 0, 1]}' \
  > corpus/object_file/cylinder.json
printf '\1v 0 0 0\nv 10 0 0\nv 0 10 0\nv 0 0 10\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n' \
  > corpus/object_file/tetra.obj
printf '\2solid t\nfacet normal 0 0 1\nouter loop\nvertex 0 0 0\nvertex 10 0 0\nvertex 0 10 0\nendloop\nendfacet\nendsolid t\n' \
  > corpus/object_file/tri.stl
printf '\3sphere:25' > corpus/object_file/sphere.txt

export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Zsanitizer=address \
-Cdebug-assertions -Coverflow-checks"
BINS=()
for t in "${TARGETS[@]}"; do BINS+=(--bin "$t"); done
cargo +nightly build --release --target "$TARGET" "${BINS[@]}"

status=0
for t in "${TARGETS[@]}"; do
  mkdir -p "corpus/$t" "artifacts/$t"
  echo "== $t: ${SECS} s"
  if ! "target/$TARGET/release/$t" -max_total_time="$SECS" -rss_limit_mb=4096 -timeout=20 \
      -artifact_prefix="artifacts/$t/" "corpus/$t" 2> "artifacts/$t/log.txt"; then
    status=1
    echo "   CRASH: see fuzz/artifacts/$t/ and fuzz/artifacts/$t/log.txt"
  fi
  grep -E '^Done|^#[0-9]+ *DONE' "artifacts/$t/log.txt" | tail -2 | sed 's/^/   /' || true
done
exit "$status"
