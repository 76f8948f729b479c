#!/usr/bin/env python3
"""Can a prior do better than the rotation net on the hands?

The four hand joints (LeftHand, LeftFingerBase, RightHand, RightFingerBase)
hold half of the test JOE, and cmu41 does not determine them (docs/RESULTS.md,
"What the markers determine"). The simplest prior for a joint that the markers
do not pin down is its parent's solved world rotation times the joint's mean
local rotation (the chordal mean over training frames): R_j = R_parent C_j.
This script scores, on solved validation shards, the world rotation error of
- the solver as it is (network, mirror pass and segment refinement as its card says),
- the prior R_parent C_j, with the solver's own parent rotation,
- blends of the two (quaternion nlerp, weight w on the prior),
- the same prior with each sequence's own mean local rotation (an oracle, not a
  method: it shows how much of a joint's rotation is the motion's constant offset).

  bench/hand_prior.py [--model DIR] [--data DIR ...] [--split val] [--bodies b00,b02]
                      [--train-shards 12] [--work DIR] [--omc build/bin/openmocap]

Only the Python standard library (the solved and ground-truth .npz are read as
zips of .npy members); about a minute for the default shards.
"""
import argparse
import json
import math
import os
import subprocess
import sys
import zipfile

sys.path.insert(0, os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "scripts"))
from model_dir import ModelDirError, npy_values, parse_npy  # noqa: E402
from model_dir import fail as tool_fail  # noqa: E402

HAND_JOINTS = {"LeftHand": "LeftForeArm", "LeftFingerBase": "LeftHand",
               "RightHand": "RightForeArm", "RightFingerBase": "RightHand"}
BLENDS = (0.1, 0.2, 0.3)
TYPECODES = {"<f4": "f", "<i4": "i", "|u1": "B"}


def fail(msg):
    tool_fail("hand_prior", msg)


def load_npz(path, keys):
    """{key: (values, shape)} of the named members; strings for <U arrays."""
    try:
        z = zipfile.ZipFile(path)
    except (OSError, zipfile.BadZipFile) as e:
        fail(f"{path}: {e}")
    out = {}
    for k in keys:
        try:
            raw = z.read(k + ".npy")
        except KeyError:
            fail(f"{path}: no array '{k}'")
        _, dtype, shape, data = parse_npy(f"{path}:{k}.npy", raw)
        if dtype in TYPECODES:
            out[k] = (npy_values(f"{path}:{k}.npy", TYPECODES[dtype], data), shape)
        elif isinstance(dtype, str) and dtype.startswith("<U"):
            n = int(dtype[2:]) * 4
            out[k] = ([data[i:i + n].decode("utf-32-le").rstrip("\0") for i in range(0, len(data), n)], shape)
        else:
            fail(f"{path}:{k}.npy: dtype {dtype} is not read")
    return out


def rotations(arrays, key="J_R"):
    """Per frame, per joint, the 3x3 world rotation as a row-major list of 9."""
    a, shape = arrays[key]
    frames, joints = shape[0], shape[1]
    return [[a[(f * joints + j) * 9:(f * joints + j) * 9 + 9].tolist() for j in range(joints)] for f in range(frames)]


def mul(a, b):
    return [sum(a[i * 3 + k] * b[k * 3 + j] for k in range(3)) for i in range(3) for j in range(3)]


def mul_tn(a, b):
    """a^T b."""
    return [sum(a[k * 3 + i] * b[k * 3 + j] for k in range(3)) for i in range(3) for j in range(3)]


def angle_deg(a, b):
    """Geodesic angle between two rotations (the JOE of ARCHITECTURE.md)."""
    c = (sum(x * y for x, y in zip(a, b)) - 1) / 2
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def chordal_mean(rs):
    """The rotation nearest the element-wise mean (polar decomposition by Newton iteration)."""
    x = [sum(r[i] for r in rs) / len(rs) for i in range(9)]
    for _ in range(30):
        a, b, c, d, e, f, g, h, i = x
        det = a * (e * i - f * h) - b * (d * i - f * g) + c * (d * h - e * g)
        inv_t = [(e * i - f * h), -(d * i - f * g), (d * h - e * g),
                 -(b * i - c * h), (a * i - c * g), -(a * h - b * g),
                 (b * f - c * e), -(a * f - c * d), (a * e - b * d)]
        x = [(x[k] + inv_t[k] / det) / 2 for k in range(9)]
    return x


def quat(r):
    a, b, c, d, e, f, g, h, i = r
    w = math.sqrt(max(0.0, 1 + a + e + i)) / 2
    x = math.copysign(math.sqrt(max(0.0, 1 + a - e - i)) / 2, h - f)
    y = math.copysign(math.sqrt(max(0.0, 1 - a + e - i)) / 2, c - g)
    z = math.copysign(math.sqrt(max(0.0, 1 - a - e + i)) / 2, d - b)
    return [w, x, y, z]


def matrix(q):
    w, x, y, z = q
    return [1 - 2 * (y * y + z * z), 2 * (x * y - w * z), 2 * (x * z + w * y),
            2 * (x * y + w * z), 1 - 2 * (x * x + z * z), 2 * (y * z - w * x),
            2 * (x * z - w * y), 2 * (y * z + w * x), 1 - 2 * (x * x + y * y)]


def nlerp(a, b, t):
    if sum(x * y for x, y in zip(a, b)) < 0:
        b = [-v for v in b]
    q = [(1 - t) * x + t * y for x, y in zip(a, b)]
    n = math.sqrt(sum(v * v for v in q))
    return [v / n for v in q]


def manifest(folder):
    p = os.path.join(folder, "manifest.json")
    try:
        with open(p) as f:
            return json.load(f)["shards"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        fail(f"{p}: not a dataset manifest ({e})")


def mean_local_rotations(folders, count):
    """C_j per hand joint: the chordal mean of R_parent^T R_j over train shards
    (count per folder, evenly spaced in manifest order; every 7th frame)."""
    locals_ = {j: [] for j in HAND_JOINTS}
    for folder in folders:
        train = [s for s in manifest(folder) if s.get("split") == "train"]
        step = max(1, len(train) // max(1, count))
        for s in train[::step][:count]:
            path = os.path.join(folder, s["file"])
            g = load_npz(path, ["J_R", "joint_names"])
            names, rs = g["joint_names"][0], rotations(g)
            for j, parent in HAND_JOINTS.items():
                ji, pi = names.index(j), names.index(parent)
                locals_[j] += [mul_tn(r[pi], r[ji]) for r in rs[::7]]
    if not locals_["LeftHand"]:
        fail("no train shards in " + ", ".join(folders))
    return {j: chordal_mean(v) for j, v in locals_.items()}


def main():
    ap = argparse.ArgumentParser(prog="hand_prior.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("--model", default="models/default")
    ap.add_argument("--data", nargs="+", default=["/work/train-data/mh", "/work/train-data/proc"])
    ap.add_argument("--split", default="val")
    ap.add_argument("--bodies", default="b00,b02", help="shards of these bodies of the split (comma list)")
    ap.add_argument("--train-shards", type=int, default=12, help="train shards per folder for the mean local rotations")
    ap.add_argument("--work", default="/tmp/hand_prior")
    ap.add_argument("--omc", default="build/bin/openmocap")
    args = ap.parse_args()
    if not os.access(args.omc, os.X_OK):
        fail(f"no openmocap binary at {args.omc} (build first, or give --omc)")
    os.makedirs(args.work, exist_ok=True)
    bodies = tuple(args.bodies.split(","))
    means = mean_local_rotations(args.data, args.train_shards)

    kinds = ["solver", "prior"] + [f"blend {w}" for w in BLENDS] + ["oracle"]
    total = {j: dict.fromkeys(kinds, 0.0) for j in HAND_JOINTS}
    frames = shards = 0
    for folder in args.data:
        for s in manifest(folder):
            if s.get("split") != args.split or not s.get("body", "").endswith(bodies):
                continue
            gt_path = os.path.join(folder, s["file"])
            out = os.path.join(args.work, os.path.basename(folder) + "__" + s["file"])
            solve = [args.omc, "solve", gt_path, "--model", args.model, "--out", out[:-4] + ".bvh", "--data-out", out]
            r = subprocess.run(solve, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                fail(f"{' '.join(solve)} failed: {r.stderr.strip()}")
            g = load_npz(gt_path, ["J_R", "joint_names"])
            p = load_npz(out, ["J_R", "joint_names", "valid"])
            if p["joint_names"][0] != g["joint_names"][0]:
                fail(f"{out}: its joints differ from those of {gt_path}")
            names, rg, rp, valid = g["joint_names"][0], rotations(g), rotations(p), p["valid"][0]
            kept = [f for f in range(len(rg)) if valid[f]]
            if not kept:
                continue
            shards += 1
            frames += len(kept)
            for j, parent in HAND_JOINTS.items():
                ji, pi = names.index(j), names.index(parent)
                own = chordal_mean([mul_tn(rg[f][pi], rg[f][ji]) for f in kept])
                t = total[j]
                for f in kept:
                    net, prior = rp[f][ji], mul(rp[f][pi], means[j])
                    t["solver"] += angle_deg(net, rg[f][ji])
                    t["prior"] += angle_deg(prior, rg[f][ji])
                    qn, qp = quat(net), quat(prior)
                    for w in BLENDS:
                        t[f"blend {w}"] += angle_deg(matrix(nlerp(qn, qp, w)), rg[f][ji])
                    t["oracle"] += angle_deg(mul(rp[f][pi], own), rg[f][ji])
    if frames == 0:
        fail(f"no solved frames: no {args.split} shards of bodies {args.bodies} in " + ", ".join(args.data))
    print(f"{shards} {args.split} shards, {frames} frames; model {args.model}; mean local rotations from "
          f"{args.train_shards} train shards per folder. World rotation error (deg):\n")
    print("| joint | " + " | ".join(kinds) + " |")
    print("|---" * (len(kinds) + 1) + "|")
    for j in HAND_JOINTS:
        print(f"| {j} | " + " | ".join(f"{total[j][k] / frames:.2f}" for k in kinds) + " |")
    sums = {k: sum(total[j][k] for j in HAND_JOINTS) / frames for k in kinds}
    print("| sum of the four | " + " | ".join(f"{sums[k]:.1f}" for k in kinds) + " |")


if __name__ == "__main__":
    try:
        main()
    except ModelDirError as e:
        fail(str(e))
