#!/usr/bin/env python3
"""Average one net of several runs of one stage that started from one model (a
"model soup"): runs that differ only in their seed or learning rate end in
different points of one basin, and their mean can be better than each (for
two rotation seeds from the session-22 model it was not: docs/RESULTS.md,
"Two rotation runs from the shipped model, and their average").
--net rotation (the default) averages the rotation nets of rotation-stage
runs; --net position the position nets of position-stage runs. The other net
and the layout arrays must be the same in every model (a run of one stage
does not train them); the card is the first model's, with a record of every
averaged run, no metrics until `openmocap eval --write-card` and no segment
refinement until `openmocap refine-calibrate --write-card`.

  scripts/average-nets.py [--net rotation|position] OUT_DIR MODEL_DIR MODEL_DIR [MODEL_DIR...]

Only the Python standard library: an .npz is a zip of .npy members.
"""
import argparse
import os
import sys
import zipfile
from array import array

from model_dir import init_model, load_card, npy_values, open_npz, parse_npy, run, save_card
from model_dir import fail as tool_fail

# .npy dtypes this script can average, and the array typecode of each.
TYPECODES = {"<f4": "f", "<f8": "d"}
# The nets a model holds: the prefix of their arrays' names in model.npz.
NETS = ("rotation", "position")


def fail(msg):
    tool_fail("average-nets", msg)


class ArgumentParser(argparse.ArgumentParser):
    """argparse with the scripts' one error line and exit code 1 (argparse's own is 2)."""

    def error(self, message):
        fail(f"{message} (average-nets.py --help)")


def mean_array(where, raws):
    """The element-wise mean of one array over every model, in its own dtype."""
    parsed = [parse_npy(w, r) for w, r in zip(where, raws)]
    head, dtype, shape, _ = parsed[0]
    for w, (_, d, s, _) in zip(where[1:], parsed[1:]):
        if (d, s) != (dtype, shape):
            fail(f"{w}: dtype {d} shape {s}, but {where[0]} has dtype {dtype} shape {shape}")
    if dtype not in TYPECODES:
        fail(f"{where[0]}: dtype {dtype} cannot be averaged (only {', '.join(TYPECODES)})")
    values = [npy_values(w, TYPECODES[dtype], data) for (_, _, _, data), w in zip(parsed, where)]
    out = array(TYPECODES[dtype], (sum(column) / len(values) for column in zip(*values)))
    if sys.byteorder != "little":
        out.byteswap()
    return head + out.tobytes()


def run_folder(command):
    """The --out folder of a training command: one run, whatever it was resumed with.

    The trainer records its command as its arguments joined by spaces, unquoted.
    """
    words = command.split()
    for i, w in enumerate(words):
        if w == "--out" and i + 1 < len(words):
            return words[i + 1]
        if w.startswith("--out="):
            return w[len("--out="):]
    return command


def own_training_time(cards):
    """The runs' training time, each run once.

    A card's training_time_s is its own run's so far (extra.init holds the lineage's;
    a resumed run's includes the time before the resume). Snapshots of one run
    (exports of successive epochs into one --out folder) each carry that run's time
    up to their epoch: the run counts once, at its latest snapshot, or a soup of 24
    snapshots of two runs would claim 24 runs' minutes.
    """
    by_run = {}
    for i, c in enumerate(cards):
        key = run_folder(c.get("command", "")) or i  # no command: a run of its own
        by_run[key] = max(by_run.get(key, 0), c.get("training_time_s", 0))
    return sum(by_run.values())


def main():
    parser = ArgumentParser(prog="average-nets.py", description="Average one net over runs of one stage from one init.")
    parser.add_argument("--net", choices=NETS, default="rotation", help="the net to average (default rotation)")
    parser.add_argument("out_dir", metavar="OUT_DIR")
    parser.add_argument("dirs", metavar="MODEL_DIR", nargs="+")
    args = parser.parse_args()
    if len(args.dirs) < 2:
        parser.error("one model is not an average: give two MODEL_DIRs or more")
    net, out_dir, dirs = args.net, args.out_dir, args.dirs
    prefix = net + "."
    cards = [load_card(d) for d in dirs]
    for d, c in zip(dirs[1:], cards[1:]):
        if c.get("architecture") != cards[0].get("architecture"):
            fail(f"{d} and {dirs[0]} have different architectures (model.json 'architecture')")
        # Averaging weights is only meaningful for fine-tunes of one model.
        if init_model(c) is None or init_model(c) != init_model(cards[0]):
            fail(f"{d} and {dirs[0]} did not start from the same init (model.json extra.init)")
    npzs = [open_npz(d) for d in dirs]
    names = sorted(npzs[0][1].namelist())
    for p, z in npzs[1:]:
        if sorted(z.namelist()) != names:
            fail(f"{p}: its arrays differ from those of {npzs[0][0]}")
    # Every check before anything is written: a refusal leaves OUT_DIR as it was.
    members = []
    for n in names:
        raws = [z.read(n) for _, z in npzs]
        where = [f"{p}:{n}" for p, _ in npzs]
        if n.startswith(prefix):
            members.append((n, mean_array(where, raws)))
        else:
            for w, r in zip(where[1:], raws[1:]):
                if r != raws[0]:
                    fail(f"{w} differs from {where[0]}: only the {net} nets may differ (--net)")
            members.append((n, raws[0]))
    averaged = sum(n.startswith(prefix) for n, _ in members)
    if averaged == 0:
        fail(f"{npzs[0][0]} has no {net} net (no {prefix}* arrays)")
    os.makedirs(out_dir, exist_ok=True)
    tmp = os.path.join(out_dir, "model.npz.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as out:
        for n, data in members:
            # A fixed member time, so that the same inputs give the same file.
            out.writestr(zipfile.ZipInfo(n, date_time=(1980, 1, 1, 0, 0, 0)), data,
                         compress_type=zipfile.ZIP_DEFLATED)
    os.replace(tmp, os.path.join(out_dir, "model.npz"))
    card = cards[0]
    extra = card.setdefault("extra", {})
    extra["averaged"] = {
        "models": [{"model": d, "command": c.get("command", ""), "training_time_s": c.get("training_time_s", 0),
                    "training_metrics": c.get("metrics", {})} for d, c in zip(dirs, cards)],
        "net": net,
        "note": f"{net} net = element-wise mean of the models' {net} nets; the other net, layout arrays "
                "and card from the first (scripts/average-nets.py); metrics: openmocap eval --write-card",
    }
    card["metrics"] = {}
    card.pop("segment_refine", None)
    card.pop("segment_refine_calibration", None)
    card["training_time_s"] = own_training_time(cards)
    save_card(out_dir, card)
    print(f"average-nets: wrote {out_dir}/model.npz ({averaged} {net} arrays averaged over {len(dirs)} models)")


if __name__ == "__main__":
    run("average-nets", main)
