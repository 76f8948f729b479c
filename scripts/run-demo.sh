#!/usr/bin/env bash
# Builds the tool and runs the main job on built-in defaults.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2 --target openmocap
./build/bin/openmocap demo "$@"
