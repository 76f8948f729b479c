#!/usr/bin/env python3
"""Assemble a solver model from two trained model folders of one architecture:
the position net (and the layout arrays) of POSITION_DIR, the rotation net of
ROTATION_DIR, and ROTATION_DIR's card, with a note that says where each net
came from. Used when the two stages were trained side by side (two runs, one
core each); the result's card has no metrics until `openmocap eval --write-card`
(the rotation run's own validation moves to extra.merged).

  scripts/merge-nets.py POSITION_DIR ROTATION_DIR OUT_DIR

Only the Python standard library: an .npz is a zip of .npy members.
"""
import os
import sys
import zipfile

from model_dir import init_model, load_card, open_npz, run, save_card
from model_dir import fail as tool_fail


def fail(msg):
    tool_fail("merge-nets", msg)


def net_record(model_dir, card, **fields):
    """Where one net came from; a model that was itself merged keeps the record of that merge."""
    record = {"model": model_dir, "command": card.get("command", ""), **fields}
    earlier = card.get("extra", {}).get("merged")
    if earlier is not None:
        record["merged"] = earlier
    return record


def main():
    if len(sys.argv) != 4:
        fail("usage: merge-nets.py POSITION_DIR ROTATION_DIR OUT_DIR")
    pos_dir, rot_dir, out_dir = sys.argv[1:]
    pos_card, rot_card = load_card(pos_dir), load_card(rot_dir)
    # The nets may differ in depth (openmocap train --grow-blocks): the position
    # net's from POSITION_DIR, the rotation net's from ROTATION_DIR.
    pos_arch, rot_arch = pos_card.get("architecture", {}), rot_card.get("architecture", {})
    def without_depths(arch):
        return {k: v for k, v in arch.items() if k not in ("depth", "rot_depth")}
    if without_depths(pos_arch) != without_depths(rot_arch):
        fail(f"{pos_dir} and {rot_dir} have different architectures (model.json 'architecture'; "
             "only depth and rot_depth may differ)")
    pos_path, pos = open_npz(pos_dir)
    rot_path, rot = open_npz(rot_dir)
    pos_names = {n for n in pos.namelist() if not n.startswith("rotation.")}
    rot_names = {n for n in rot.namelist() if n.startswith("rotation.")}
    want_rot = {n for n in pos.namelist() if n.startswith("rotation.")}
    def outside_blocks(names):
        return {n for n in names if not n.startswith("rotation.blocks.")}
    if outside_blocks(rot_names) != outside_blocks(want_rot):
        fail(f"{rot_path}: its rotation net's arrays differ from those of {pos_path}")
    for n in pos_names & set(rot.namelist()):
        if not n.startswith("position.") and pos.read(n) != rot.read(n):
            fail(f"{n} differs between {pos_path} and {rot_path} (not one layout)")
    os.makedirs(out_dir, exist_ok=True)
    tmp = os.path.join(out_dir, "model.npz.tmp")
    with zipfile.ZipFile(tmp, "w", zipfile.ZIP_DEFLATED) as z:
        # A fixed member time, so that the same inputs give the same file.
        for src, names in ((pos, pos_names), (rot, rot_names)):
            for n in sorted(names):
                z.writestr(zipfile.ZipInfo(n, date_time=(1980, 1, 1, 0, 0, 0)), src.read(n),
                           compress_type=zipfile.ZIP_DEFLATED)
    os.replace(tmp, os.path.join(out_dir, "model.npz"))
    card = rot_card
    card["architecture"]["depth"] = pos_arch.get("depth")
    extra = card.setdefault("extra", {})
    extra["merged"] = {
        "position_net": net_record(pos_dir, pos_card, training_time_s=pos_card.get("training_time_s", 0)),
        # The rotation run validated on its own (old) position net: kept here, not as this model's metrics.
        "rotation_net": net_record(rot_dir, rot_card, training_metrics=rot_card.get("metrics", {})),
        "note": "position net and layout arrays from position_net.model, rotation net and card from "
                "rotation_net.model (scripts/merge-nets.py); metrics: openmocap eval --write-card",
    }
    card["metrics"] = {}
    # A refinement calibrated for the rotation model's own position net does not hold for this
    # pair: refine-calibrate it again.
    dropped_refine = card.pop("segment_refine", None) is not None
    card.pop("segment_refine_calibration", None)
    # A card's training_time_s is its own run's (extra.init holds the lineage's).
    # Both runs started from the same init, so the merged run's own time is the sum.
    if init_model(pos_card) != init_model(rot_card):
        print("merge-nets: warning: the two runs have different inits; the card keeps the rotation run's lineage",
              file=sys.stderr)
    card["training_time_s"] = rot_card.get("training_time_s", 0) + pos_card.get("training_time_s", 0)
    save_card(out_dir, card)
    print(f"merge-nets: wrote {out_dir}/model.npz ({len(pos_names)} position/layout + {len(rot_names)} rotation arrays)")
    if dropped_refine:
        print(f"merge-nets: {rot_dir}'s segment_refine was dropped: run openmocap refine-calibrate --write-card on {out_dir}")


if __name__ == "__main__":
    run("merge-nets", main)
