#!/usr/bin/env bash
# Builds everything and runs the whole test suite (CTest), then the fuzz
# targets for a bounded time. This is what .ci/run calls.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null
cmake --build build -j2
ctest --test-dir build -j2 --output-on-failure --timeout 600
if [ "${OPENMOCAP_SKIP_FUZZ:-0}" != "1" ]; then
  bash scripts/run-fuzz.sh "${FUZZ_SECONDS:-15}"
fi
