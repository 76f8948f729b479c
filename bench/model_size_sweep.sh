#!/usr/bin/env bash
# Accuracy against model size and training time at an equal CPU budget:
# trains the solver at several token widths (same depth, heads, recipe and
# seed), two runs at a time with one torch thread each (the two cores of this
# machine), each for the same wall-clock budget, then scores every model on
# the test split. The curve against time comes from each run's log.csv
# (validation after every 100 steps).
#
# Usage: bench/model_size_sweep.sh [RUNS=/work/train-runs]
# Env: WIDTHS (default "64 32 96 128": run in pairs, in this order),
#      MINUTES (wall budget per run, default 42), OMC (default
#      build/bin/openmocap; copy it elsewhere first if you will rebuild while
#      it runs), DATA (default "/work/train-data/mh /work/train-data/proc":
#      the folders of docs/RESULTS.md "Solver accuracy"), SKIP_TRAIN=1 (only
#      score and tabulate existing runs).
# Writes: RUNS/size-wW/ (checkpoints, log.csv, model/), RUNS/size-wW/test.json;
# prints markdown tables.
set -euo pipefail
cd "$(dirname "$0")/.."
runs="${1:-/work/train-runs}"
omc="${OMC:-build/bin/openmocap}"
widths="${WIDTHS:-64 32 96 128}"
minutes="${MINUTES:-42}"
read -r -a data <<< "${DATA:-/work/train-data/mh /work/train-data/proc}"
[ -x "$omc" ] || { echo "model_size_sweep: no openmocap binary at $omc (build first, or set OMC)" >&2; exit 1; }
for d in "${data[@]}"; do
  [ -f "$d/manifest.json" ] || { echo "model_size_sweep: no manifest.json in $d" >&2; exit 1; }
done
mkdir -p "$runs"

train() {
  OMP_WAIT_POLICY=PASSIVE "$omc" train --data "${data[@]}" --out "$runs/size-w$1" --stage both --width "$1" \
    --depth 4 --rot-depth 2 --heads 4 --batch 128 --lr 1.5e-3 --warmup 150 --epoch-steps 100 \
    --time-budget "$minutes" --val-frames 1500 --threads 1 --seed 1 --no-progress > "$runs/size-w$1.log" 2>&1
}
if [ "${SKIP_TRAIN:-0}" != 1 ]; then
  set -- $widths
  while [ $# -gt 0 ]; do
    echo "model_size_sweep: training width $1${2:+ and $2} for $minutes min ($(date -u +%H:%M) UTC)" >&2
    train "$1" & a=$!
    if [ $# -gt 1 ]; then train "$2" & b=$!; wait "$b"; shift; fi
    wait "$a"; shift
  done
fi
for w in $widths; do
  "$omc" eval --model "$runs/size-w$w/model" --data "${data[@]}" --split test --json "$runs/size-w$w/test.json" \
    --no-progress > /dev/null
done

python3 - "$runs" $widths <<'PY'
import csv, json, os, sys
runs, widths = sys.argv[1], sys.argv[2:]
print("| width | parameters | steps | samples | frames/s | test JPE (cm) | test JOE (deg) | occluded markers (cm) | visible markers (cm) |")
print("|---|---|---|---|---|---|---|---|---|")
curves = {}
for w in widths:
    d = os.path.join(runs, "size-w" + w)
    card = json.load(open(os.path.join(d, "model", "model.json")))
    rows = list(csv.DictReader(open(os.path.join(d, "log.csv"))))
    t = json.load(open(os.path.join(d, "test.json")))
    params = card.get("extra", {}).get("parameters")
    last = rows[-1]
    print("| %s | %s | %s | %s | %.0f | %.2f | %.2f | %.2f | %.2f |" % (
        w, "{:,}".format(params) if isinstance(params, int) else "?", last["step"], "{:,}".format(int(last["samples"])),
        float(last["frames_per_second"]), t["jpe_cm"], t["joe_deg"], t["marker_occluded_cm"], t["marker_visible_cm"]))
    curves[w] = rows
marks = [5, 10, 20, 30, 40]
print()
print("Validation (1,510 val frames) against training minutes: JPE cm / JOE deg at the first log row past each mark")
print()
print("| width | " + " | ".join("%d min" % m for m in marks) + " | end |")
print("|---" * (len(marks) + 2) + "|")
for w, rows in curves.items():
    cells = []
    for m in marks:
        r = next((r for r in rows if float(r["seconds"]) >= 60 * m), None)
        cells.append("%.2f / %.1f" % (float(r["val_jpe_cm"]), float(r["val_joe_deg"])) if r else "-")
    r = rows[-1]
    cells.append("%.2f / %.1f (%.0f min)" % (float(r["val_jpe_cm"]), float(r["val_joe_deg"]), float(r["seconds"]) / 60))
    print("| %s | " % w + " | ".join(cells) + " |")
PY
