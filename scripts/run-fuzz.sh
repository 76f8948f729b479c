#!/usr/bin/env bash
# Builds the libFuzzer targets with clang and runs each for a bounded time,
# seeding the corpus from the shared data files (when present) and the
# fixtures under fuzz/seeds/. Exits non-zero when a target finds a crash.
# Usage: scripts/run-fuzz.sh [SECONDS_PER_TARGET=20]
# FUZZ_SEED (default 1) fixes libFuzzer's seed so that a CI failure can be
# replayed; FUZZ_SEED=0 picks a random seed (use it for long local hunts).
set -euo pipefail
cd "$(dirname "$0")/.."
seconds="${1:-${FUZZ_SECONDS:-20}}"
data="${OPENMOCAP_DATA:-../shared/data}"
seed="${FUZZ_SEED:-1}"
build=build-fuzz
cmake -S . -B "$build" -G Ninja -DCMAKE_BUILD_TYPE=RelWithDebInfo \
  -DCMAKE_CXX_COMPILER=clang++-14 -DOPENMOCAP_FUZZ=ON >/dev/null
cmake --build "$build" -j2 --target fuzzers >/dev/null

seed_files() {  # target -> shared files that seed its corpus
  case "$1" in
    fuzz_c3d) ls "$data"/markers/c3d-format-samples/*.c3d "$data"/markers/c3d-format-samples/*.C3D 2>/dev/null | head -20 ;;
    fuzz_sfu_text) ls "$data"/markers/real/sfu/*.txt 2>/dev/null ;;
    fuzz_bvh) ls "$data"/motions/cmu/*.bvh 2>/dev/null | head -2 ;;
    fuzz_asf_amc) ls "$data"/motions/cmu-asfamc/*.asf 2>/dev/null | head -3 ;;
    fuzz_obj) ;;
    fuzz_trc) ;;  # seeds: fuzz/seeds/fuzz_trc/
    fuzz_stream_decoder) ;;  # seeds: fuzz/seeds/fuzz_stream_decoder/
    fuzz_npz) ls "$data"/openmocap-official/*.npz 2>/dev/null ;;
    fuzz_makehuman_target) ls "$data"/body/makehuman/targets/breast/*.target.gz 2>/dev/null | head -1 ;;
  esac
}

status=0
for exe in "$build"/bin/fuzz_*; do
  name=$(basename "$exe")
  corpus="$build/corpus/$name"
  mkdir -p "$corpus"
  for f in $(seed_files "$name"); do
    # Keep seeds small so that each run explores rather than parses.
    case "$f" in
      *.gz) gzip -dc "$f" | head -c 65536 > "$corpus/seed_$(basename "$f" .gz)" ;;
      *) head -c 65536 "$f" > "$corpus/seed_$(basename "$f")" ;;
    esac
  done
  [ -d "fuzz/seeds/$name" ] && cp fuzz/seeds/"$name"/* "$corpus"/ 2>/dev/null || true
  echo "fuzz: $name for ${seconds}s (seed $seed)"
  if ! "$exe" "$corpus" -max_total_time="$seconds" -seed="$seed" -max_len=65536 -rss_limit_mb=2048 \
        -artifact_prefix="$build/crash-$name-" >"$build/$name.log" 2>&1; then
    echo "fuzz: $name FAILED; see $build/$name.log"; tail -30 "$build/$name.log"; status=1
  else
    tail -1 "$build/$name.log"
  fi
done
exit $status
