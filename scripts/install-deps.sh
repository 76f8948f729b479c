#!/usr/bin/env bash
# Installs the Debian 12 packages that OpenMoCap-cpp needs to build and test.
# Idempotent: when everything is present it prints nothing and exits 0.
# Usage: scripts/install-deps.sh [--with-optional]   (root or sudo)
set -euo pipefail

# Needed by the core build (io, skeleton, body, markers, CLI, tests; python3
# for scripts/merge-nets.py, which a trainer test runs).
required=(
  build-essential cmake ninja-build pkg-config ccache git
  libeigen3-dev nlohmann-json3-dev libcli11-dev libfmt-dev zlib1g-dev
  libtbb-dev libgtest-dev libgmock-dev libbenchmark-dev
  libembree-dev libceres-dev libtinygltf-dev libssl-dev
  libtorch-dev libopenblas0-pthread
  clang-14 libclang-rt-14-dev
  python3
)

# The viewer page (cmake/Viewer.cmake bundles web/viewer with npm and esbuild)
# and its browser test (headless Chromium). A Node.js that is already on PATH
# (e.g. a newer one than Debian's) is kept; Debian's nodejs + npm otherwise.
required+=(chromium)
if ! command -v npm >/dev/null 2>&1; then
  required+=(nodejs npm)
fi

missing=()
for p in "${required[@]}"; do
  if ! dpkg-query -W -f='${Status}' "$p" 2>/dev/null | grep -q "install ok installed"; then
    missing+=("$p")
  fi
done
[ ${#missing[@]} -eq 0 ] && exit 0

echo "install-deps: installing ${missing[*]}" >&2
SUDO=""
if [ "$(id -u)" -ne 0 ]; then SUDO="sudo"; fi
export DEBIAN_FRONTEND=noninteractive
$SUDO apt-get update -qq
$SUDO apt-get install -y -qq --no-install-recommends "${missing[@]}" >/dev/null
