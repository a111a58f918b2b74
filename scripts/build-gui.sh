#!/usr/bin/env bash
# Rebuilds the page of `graspkit gui` (src/gui/web/dist/, embedded in the binary by
# src/gui/assets.rs) from its sources in src/gui/web/: `npm ci` installs three.js and
# esbuild at the versions of src/gui/web/package-lock.json, esbuild bundles
# src/main.js, and index.html and app.css are copied beside it. The same lockfile
# gives the same bundle; `cargo build` itself needs no npm.
#
# Usage: scripts/build-gui.sh [--check]   (--check: fail if dist/ differs from a rebuild)
# Needs: node (18 or later) and npm.
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
WEB="$ROOT/src/gui/web"
log() { echo "build-gui: $*" >&2; }

command -v npm >/dev/null 2>&1 || { log "node and npm are needed (scripts/setup-node.sh installs them)"; exit 1; }

(cd "$WEB" && npm ci --no-audit --no-fund --loglevel=error)
OUT="$WEB/dist"
if [[ "${1:-}" == "--check" ]]; then
  OUT="$(mktemp -d)"
  trap 'rm -rf "$OUT"' EXIT
fi
mkdir -p "$OUT"
(cd "$WEB" && ./node_modules/.bin/esbuild src/main.js --bundle --minify --format=esm \
  --target=es2020 --legal-comments=none --log-level=warning --outfile="$OUT/app.js")
cp "$WEB/index.html" "$WEB/app.css" "$OUT/"
if [[ "${1:-}" == "--check" ]]; then
  for f in index.html app.css app.js; do
    cmp -s "$OUT/$f" "$WEB/dist/$f" || { log "src/gui/web/dist/$f differs from a rebuild: run scripts/build-gui.sh"; exit 1; }
  done
  log "src/gui/web/dist/ is what the sources build"
else
  log "built $(du -sh "$OUT" | cut -f1) in src/gui/web/dist/"
fi
