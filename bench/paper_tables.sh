#!/usr/bin/env bash
# Regenerates every comparison table of docs/RESULTS.md with `openmocap
# compare`: Tables 1 and 2, Fig. 8 and solve speed (one run over every
# method), then the Table 3 analogue (the solver and the learned baselines
# trained on ray-traced + random vs random-only data: on real gap masks, on
# the synthetic test set, and on the real take 01_01 against its reference
# solve). Every model folder comes from the environment, so the script
# reruns with newer models; a table whose models are not given is skipped,
# with a line saying so.
#
# Usage: bench/paper_tables.sh [OUT=docs/RESULTS.md]
# Env (model folders, each with model.json):
#   SOLVER (default models/default), DENOISER, NO_CHAIN, COUPLED, NEIGHBOUR_FILL
#     -> Tables 1/2, Fig. 8 on $DATA (an `openmocap synth` output folder;
#        default /work/train-data/mh, where this project's runs keep it)
#   T3_SOLVER_RAY, T3_SOLVER_RANDOM, T3_DENOISER_RAY, T3_DENOISER_RANDOM,
#   T3_NF_RAY, T3_NF_RANDOM -> Table 3 rows (trained on DATA and on RANDOM_DATA)
#   DATA, REALGAPS_DATA (an `openmocap remask --mode real-gaps` output),
#   OMC (default build/bin/openmocap), SHARED (default ../shared/data),
#   SHARDS (default 8), FRAMES (default 300), TABLES (default "1 3": which to run)
# Writes: the compare sections of OUT (Tables 1/2/Fig. 8, and the real-take
# column), OUT's folder/compare-occlusion.svg, and the Table 3 reports
# OUT's folder/table3-realgaps.md and table3-synthetic.md.
set -euo pipefail
cd "$(dirname "$0")/.."
out="${1:-docs/RESULTS.md}"
omc="${OMC:-build/bin/openmocap}"
shared="${SHARED:-../shared/data}"
data="${DATA:-/work/train-data/mh}"
realgaps="${REALGAPS_DATA:-/work/train-data/mh-realgaps}"
shards="${SHARDS:-8}"
frames="${FRAMES:-300}"
solver="${SOLVER:-models/default}"
tables="${TABLES:-1 3}"
docs="$(dirname "$out")"
[ -x "$omc" ] || { echo "paper_tables: no openmocap binary at $omc (build first, or set OMC)" >&2; exit 1; }

# Table 1 / 2 / Fig. 8: every method on the same frames.
if [[ " $tables " != *" 1 "* ]]; then
  echo "paper_tables: Tables 1/2 not asked for (TABLES=$tables)" >&2
elif [ -f "$data/manifest.json" ]; then
  solvers=("openmocap=$solver")
  [ -n "${DENOISER:-}" ] && solvers+=("denoiser=$DENOISER")
  [ -n "${NO_CHAIN:-}" ] && solvers+=("no-chain=$NO_CHAIN")
  [ -n "${COUPLED:-}" ] && solvers+=("coupled=$COUPLED")
  [ -n "${NEIGHBOUR_FILL:-}" ] && solvers+=("neighbour-fill=$NEIGHBOUR_FILL")
  solvers+=(ik-gt ik-markers hybrid)
  echo "== Tables 1/2, Fig. 8 on $data" >&2
  "$omc" compare --data "$data" --solvers "${solvers[@]}" --max-shards "$shards" --max-frames "$frames" \
    --out "$out" --svg "$docs/compare-occlusion.svg"
else
  echo "paper_tables: skipping Tables 1/2 (no dataset at $data; set DATA)" >&2
fi

# Table 3: the same methods trained on the two datasets.
t3=()
[ -n "${T3_SOLVER_RAY:-}" ] && t3+=("openmocap@ray-traced=$T3_SOLVER_RAY")
[ -n "${T3_SOLVER_RANDOM:-}" ] && t3+=("openmocap@random-only=$T3_SOLVER_RANDOM")
[ -n "${T3_DENOISER_RAY:-}" ] && t3+=("denoiser@ray-traced=$T3_DENOISER_RAY")
[ -n "${T3_DENOISER_RANDOM:-}" ] && t3+=("denoiser@random-only=$T3_DENOISER_RANDOM")
[ -n "${T3_NF_RAY:-}" ] && t3+=("neighbour-fill@ray-traced=$T3_NF_RAY")
[ -n "${T3_NF_RANDOM:-}" ] && t3+=("neighbour-fill@random-only=$T3_NF_RANDOM")
if [[ " $tables " != *" 3 "* ]]; then
  echo "paper_tables: Table 3 not asked for (TABLES=$tables)" >&2
  exit 0
fi
if [ ${#t3[@]} -eq 0 ]; then
  echo "paper_tables: skipping Table 3 (set T3_SOLVER_RAY, T3_SOLVER_RANDOM, ...)" >&2
  exit 0
fi
for set in realgaps synthetic; do
  d="$realgaps"; [ "$set" = synthetic ] && d="$data"
  if [ ! -f "$d/manifest.json" ]; then echo "paper_tables: skipping Table 3 on $set (no dataset at $d)" >&2; continue; fi
  echo "== Table 3 on $set ($d)" >&2
  # Its own file: the Table 1 section of $out stays the full comparison.
  "$omc" compare --data "$d" --conditions ray+random --solvers "${t3[@]}" --max-shards "$shards" \
    --max-frames "$frames" --out "$docs/table3-$set.md" --json "${TMPDIR:-/tmp}/table3-$set.json"
done
echo "== Table 3 on the real take 01_01 against 01.asf + 01_01.amc" >&2
"$omc" compare --real-take "$shared/markers/real/cmu/01_01.c3d" \
  --reference "$shared/motions/cmu-asfamc/01.asf:$shared/motions/cmu-asfamc/01_01.amc" \
  --solvers "openmocap=$solver" "${t3[@]}" ik-markers --out "$out"
