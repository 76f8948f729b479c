"""What scripts/merge-nets.py, scripts/average-nets.py and bench/hand_prior.py
share: reading a model folder (model.json card, model.npz weights) and the
.npy members of an .npz with one clear error naming the file, and the card's
init record. Only the Python standard library: an .npz is a zip of .npy
members."""
import ast
import json
import os
import struct
import sys
import zipfile
from array import array

MAGIC = b"\x93NUMPY"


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


def parse_npy(where, raw):
    """(header bytes, dtype, shape, data bytes) of one .npy member; where names it in errors."""
    if not raw.startswith(MAGIC) or len(raw) < 10:
        raise ModelDirError(f"{where}: not an .npy array")
    major = raw[6]
    if major == 1:
        (hlen,), start = struct.unpack("<H", raw[8:10]), 10
    elif major in (2, 3):
        (hlen,), start = struct.unpack("<I", raw[8:12]), 12
    else:
        raise ModelDirError(f"{where}: .npy version {major} is not known")
    try:
        header = ast.literal_eval(raw[start:start + hlen].decode("latin1"))
    except (ValueError, SyntaxError) as e:
        raise ModelDirError(f"{where}: unreadable .npy header ({e})") from e
    if not isinstance(header, dict) or header.get("fortran_order"):
        raise ModelDirError(f"{where}: only C-order .npy arrays are read")
    return raw[:start + hlen], header.get("descr"), tuple(header.get("shape", ())), raw[start + hlen:]


def npy_values(where, typecode, data):
    """The little-endian data bytes of an .npy member as an array of typecode, in host order."""
    a = array(typecode)
    try:
        a.frombytes(data)
    except ValueError as e:
        raise ModelDirError(f"{where}: truncated array data ({e})") from e
    if sys.byteorder != "little":
        a.byteswap()
    return a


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
