#!/usr/bin/env bash
# Builds everything and runs the whole test suite (CTest), then the fuzz
# targets for a bounded time (FUZZ_SECONDS each, default 15; skip with
# OPENMOCAP_SKIP_FUZZ=1). This is what .ci/run calls. Ends with one line
# "tests: N passed, M failed" counting the CTest tests and the fuzz runs.
set -uo pipefail
cd "$(dirname "$0")/.."
bash scripts/install-deps.sh || exit 1
cmake -S . -B build -G Ninja -DCMAKE_BUILD_TYPE=Release >/dev/null || exit 1
cmake --build build -j2 || exit 1

log=build/ctest.log
ctest --test-dir build -j2 --output-on-failure --timeout 600 2>&1 | tee "$log"
ctest_status=${PIPESTATUS[0]}
total=$(sed -n 's/.*tests failed out of \([0-9]*\).*/\1/p' "$log" | tail -1)
failed=$(sed -n 's/.*, \([0-9]*\) tests failed out of.*/\1/p' "$log" | tail -1)
total=${total:-0}; failed=${failed:-0}
if [ "$ctest_status" -ne 0 ] && [ "$failed" -eq 0 ]; then failed=1; fi

fuzz_status=0
if [ "${OPENMOCAP_SKIP_FUZZ:-0}" != "1" ]; then
  bash scripts/run-fuzz.sh "${FUZZ_SECONDS:-15}" || fuzz_status=1
  total=$((total + 1))
  [ "$fuzz_status" -ne 0 ] && failed=$((failed + 1))
fi
echo "tests: $((total - failed)) passed, $failed failed"
[ "$ctest_status" -eq 0 ] && [ "$fuzz_status" -eq 0 ]
