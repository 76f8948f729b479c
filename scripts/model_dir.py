"""What scripts/merge-nets.py and scripts/average-nets.py share: reading a
model folder (model.json card, model.npz weights) with one clear error
naming the file, and the card's init record. Only the Python standard
library: an .npz is a zip of .npy members."""
import json
import os
import sys
import zipfile


class ModelDirError(Exception):
    """A model folder that cannot be read; the message names the file."""


def fail(tool, msg):
    print(f"{tool}: {msg}", file=sys.stderr)
    sys.exit(1)


def load_card(d):
    p = os.path.join(d, "model.json")
    try:
        with open(p) as f:
            return json.load(f)
    except (OSError, ValueError) as e:
        raise ModelDirError(f"{p}: {e}") from e


def open_npz(d):
    """(path, ZipFile) of a model folder's weights."""
    p = os.path.join(d, "model.npz")
    try:
        return p, zipfile.ZipFile(p)
    except (OSError, zipfile.BadZipFile) as e:
        raise ModelDirError(f"{p}: {e}") from e


def init_model(card):
    """The init model's record, without what describes the run that started from it."""
    init = card.get("extra", {}).get("init")
    if isinstance(init, dict):
        init = {k: v for k, v in init.items() if k not in ("fresh_rotation", "grown_blocks")}
    return init


def save_card(d, card):
    with open(os.path.join(d, "model.json"), "w") as f:
        json.dump(card, f, indent=2)
        f.write("\n")


def run(tool, main):
    """Runs a script's main; an unreadable model folder is one error line and exit code 1."""
    try:
        main()
    except ModelDirError as e:
        fail(tool, str(e))
