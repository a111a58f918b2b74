#!/usr/bin/env bash
# Installs what the browser tests of `graspkit gui` need (tests/gui.rs runs it):
# Debian's Chromium (/usr/bin/chromium, with apt-get when root) and Playwright's
# driver library `playwright-core` (version pinned by tests/gui/package-lock.json)
# into tests/gui/node_modules. Playwright's own browser download is not used: the
# tests launch /usr/bin/chromium.
#
# Idempotent: skips Chromium when /usr/bin/chromium exists, and npm when a stamp
# file holds the hash of the package files and the module loads.
#
# Usage: scripts/setup-gui.sh   (from anywhere)
set -euo pipefail

ROOT="$(cd "$(dirname "$0")/.." && pwd)"
DIR="$ROOT/tests/gui"
STAMP="$DIR/node_modules/.graspkit-setup-gui.stamp"
log() { echo "setup-gui: $*" >&2; }

apt_install() {
  if [[ $(id -u) -eq 0 ]] && command -v apt-get >/dev/null 2>&1; then
    log "installing $* with apt-get"
    apt-get update -qq
    DEBIAN_FRONTEND=noninteractive apt-get install -y -qq --no-install-recommends "$@" >/dev/null
  else
    log "$* needed: install it (Debian: apt-get install $*), then rerun"
    exit 1
  fi
}

if [[ ! -x /usr/bin/chromium ]]; then
  apt_install chromium
fi
/usr/bin/chromium --version >/dev/null 2>&1 || { log "/usr/bin/chromium does not run"; exit 1; }

if ! command -v node >/dev/null 2>&1 || ! command -v npm >/dev/null 2>&1; then
  apt_install nodejs npm
fi

HASH="$(cat "$0" "$DIR/package.json" "$DIR/package-lock.json" | sha256sum | cut -d' ' -f1)"
module_ok() { (cd "$DIR" && node -e 'require("playwright-core")') >/dev/null 2>&1; }
if [[ -f "$STAMP" && "$(cat "$STAMP")" == "$HASH" ]] && module_ok; then
  log "tests/gui/node_modules is up to date"
  exit 0
fi
log "installing playwright-core with npm ci"
# PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD: playwright-core downloads nothing, but say so.
(cd "$DIR" && PLAYWRIGHT_SKIP_BROWSER_DOWNLOAD=1 npm ci --no-audit --no-fund --loglevel=error)
module_ok || { log "playwright-core does not load after npm ci"; exit 1; }
echo "$HASH" >"$STAMP"
log "done"
