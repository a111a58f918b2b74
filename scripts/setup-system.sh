#!/usr/bin/env bash
# System packages a fresh Debian/Ubuntu machine needs to build graspkit.
# - libclang: qhull-sys generates its bindings to Qhull (the convex hull behind the
#   Ferrari–Canny metric) with bindgen at build time, and bindgen loads libclang.
# Idempotent: does nothing when everything is present.
set -euo pipefail

have_libclang() {
  [ -n "${LIBCLANG_PATH:-}" ] && return 0
  ldconfig -p 2>/dev/null | grep -q 'libclang\(-[0-9.]*\)\?\.so' && return 0
  compgen -G '/usr/lib/llvm-*/lib/libclang.so*' >/dev/null && return 0
  compgen -G '/usr/lib/x86_64-linux-gnu/libclang-[0-9]*.so*' >/dev/null && return 0
  return 1
}

if have_libclang; then
  echo "setup-system: libclang present"
  exit 0
fi

SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
echo "setup-system: installing libclang-dev (for qhull-sys/bindgen)"
$SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q libclang-dev \
  || { $SUDO apt-get update -q && $SUDO env DEBIAN_FRONTEND=noninteractive apt-get install -y -q libclang-dev; }
