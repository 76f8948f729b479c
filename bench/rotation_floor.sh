#!/usr/bin/env bash
# What the markers determine: per-joint rotation error (JOE) of the solver
# against the Ceres IK on the ground-truth subject (true bone lengths and
# marker offsets), on the dataset's own input (ray-traced + random occlusion,
# shift noise) and on clean, fully visible markers of the same frames
# (`openmocap remask --occlusion-sigma 0 --shift-sigma 0`). The IK on clean
# markers is the geometric floor: what a method that fits the markers
# exactly reaches without any prior.
#
# Usage: bench/rotation_floor.sh [WORK=/work/eval/rotation-floor]
# Env: MODEL (default models/default), DATA (an `openmocap synth` folder;
#      default /work/train-data/mh), OMC (default build/bin/openmocap),
#      SHARDS (test shards to use, default one per test motion of the mh
#      set: the five of docs/RESULTS.md "Hybrid solver").
# Prints a markdown table (degrees per non-leaf joint, means, JPE).
set -euo pipefail
cd "$(dirname "$0")/.."
work="${1:-/work/eval/rotation-floor}"
omc="${OMC:-build/bin/openmocap}"
model="${MODEL:-models/default}"
data="${DATA:-/work/train-data/mh}"
shards="${SHARDS:-cmu-asfamc-02_07__test-b00 cmu-asfamc-02_08__test-b01 cmu-asfamc-05_04__test-b02 cmu-asfamc-135_08__test-b03 cmu-daz-08_01__test-b00}"
[ -x "$omc" ] || { echo "rotation_floor: no openmocap binary at $omc (build first, or set OMC)" >&2; exit 1; }
[ -f "$data/manifest.json" ] || { echo "rotation_floor: no manifest.json in $data" >&2; exit 1; }
mkdir -p "$work/noisy"

# A dataset folder with just these shards (symlinks, the manifest filtered).
python3 - "$data" "$work/noisy" $shards <<'PY'
import json, os, sys
src, dst, keep = sys.argv[1], sys.argv[2], sys.argv[3:]
m = json.load(open(os.path.join(src, "manifest.json")))
m["shards"] = [s for s in m["shards"] if any(s["file"].startswith(k + "__") for k in keep)]
if len(m["shards"]) != len(keep):
    sys.exit("rotation_floor: found %d of the %d shards in %s" % (len(m["shards"]), len(keep), src))
for s in m["shards"]:
    link = os.path.join(dst, s["file"])
    if not os.path.lexists(link):
        os.symlink(os.path.abspath(os.path.join(src, s["file"])), link)
json.dump(m, open(os.path.join(dst, "manifest.json"), "w"))
PY
"$omc" remask --data "$work/noisy" --out "$work/clean" --mode random-only --occlusion-sigma 0 --shift-sigma 0 \
  --splits test --no-progress

for cond in noisy clean; do
  "$omc" eval --model "$model" --data "$work/$cond" --split test --json "$work/net-$cond.json" --no-progress >/dev/null
  for f in "$work/$cond"/*.npz; do
    "$omc" ik "$f" --calibrate gt --model "$model" --out "$work/ik.bvh" --json "$work/ik-$cond-$(basename "$f" .npz).json" >/dev/null
  done
done

python3 - "$work" <<'PY'
import glob, json, os, statistics, sys
work = sys.argv[1]
def net(cond):
    d = json.load(open(os.path.join(work, "net-%s.json" % cond)))
    return {j["joint"]: j["rotation_error_deg"] for j in d["per_joint"] if not j["leaf"]}, d["jpe_cm"], d["frames"]
def ik(cond):
    acc, frames, jpe = {}, 0, 0.0
    for f in sorted(glob.glob(os.path.join(work, "ik-%s-*.json" % cond))):
        d = json.load(open(f)); n = d["metrics"]["frames"]; frames += n; jpe += d["metrics"]["jpe_cm"] * n
        for k, v in d["joe_per_joint_deg"].items(): acc[k] = acc.get(k, 0.0) + v * n
    return {k: v / frames for k, v in acc.items()}, jpe / frames, frames
cols = [("solver, dataset input", net("noisy")), ("IK (gt subject), dataset input", ik("noisy")),
        ("solver, clean markers", net("clean")), ("IK (gt subject), clean markers", ik("clean"))]
names = list(cols[0][1][0])
print("| joint | " + " | ".join(c[0] for c in cols) + " |")
print("|---" * (len(cols) + 1) + "|")
for n in names: print("| %s | " % n + " | ".join("%.1f" % c[1][0][n] for c in cols) + " |")
hands = {"LeftHand", "RightHand", "LeftFingerBase", "RightFingerBase"}
print("| **JOE** (mean of the %d) | " % len(names) + " | ".join("**%.2f**" % statistics.mean(c[1][0].values()) for c in cols) + " |")
print("| mean without the hands and finger bases | " + " | ".join("%.2f" % statistics.mean(v for k, v in c[1][0].items() if k not in hands) for c in cols) + " |")
print("| JPE (cm) | " + " | ".join("%.2f" % c[1][1] for c in cols) + " |")
print("| frames | " + " | ".join("%d" % c[1][2] for c in cols) + " |")
PY
