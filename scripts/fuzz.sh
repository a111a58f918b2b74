#!/usr/bin/env bash
# Runs the recording-reader fuzz target (fuzz/fuzz_targets/read_recording.rs) for a
# bounded time, seeded with the sample bags. Not part of the tests (needs a nightly
# toolchain). Builds the target with the flags cargo-fuzz uses (libFuzzer coverage,
# AddressSanitizer, debug assertions), so cargo-fuzz itself is not needed; with it,
# `cargo +nightly fuzz run read_recording` is the same run.
#
# Usage: scripts/fuzz.sh [SECONDS]   (default 300)
# Crashes land in fuzz/artifacts/read_recording/ (the script exits non-zero).
set -euo pipefail
ROOT="$(cd "$(dirname "$0")/.." && pwd)"
SECS="${1:-300}"
TARGET="$(rustc -vV | sed -n 's/^host: //p')"
cd "$ROOT/fuzz"
mkdir -p corpus/read_recording artifacts/read_recording
cp -n "$ROOT"/bags/*.mcap corpus/read_recording/ 2>/dev/null || true
export RUSTFLAGS="-Cpasses=sancov-module -Cllvm-args=-sanitizer-coverage-level=4 \
-Cllvm-args=-sanitizer-coverage-inline-8bit-counters -Cllvm-args=-sanitizer-coverage-pc-table \
-Cllvm-args=-sanitizer-coverage-trace-compares --cfg fuzzing -Zsanitizer=address \
-Cdebug-assertions -Coverflow-checks"
cargo +nightly build --release --target "$TARGET" --bin read_recording
"target/$TARGET/release/read_recording" -max_total_time="$SECS" -rss_limit_mb=4096 \
  -artifact_prefix=artifacts/read_recording/ corpus/read_recording
