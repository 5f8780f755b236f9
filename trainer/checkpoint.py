"""Checkpoints: plain dicts of tensors and JSON-able data, loadable with ``weights_only=True``.

Layout of a checkpoint file (``RUN/step{t}.pt``, or ``RUN/step{t}.partial.pt`` while a step runs)::

    kind          "topics-checkpoint"
    version       format version (1)
    toolkit       toolkit version that wrote it
    complete      True for a finished step, False for an epoch checkpoint
    step, epoch   the step, and the last finished epoch
    config        RunConfig as a dict
    taxonomy      Taxonomy.to_dict();  protocol: Protocol.to_dict()
    classes       channel names;  flat: class space of the method
    model         state_dict;  optimizer / scheduler / rng: training state (partial only)
    metrics       evaluation of the finished step (complete only)
    checksum      SHA-256 over everything above, verified on load

Files are written atomically (temporary file, fsync, rename). Loading never unpickles code:
``torch.load(weights_only=True)`` refuses any object that is not a tensor or plain data.
"""

from __future__ import annotations

import hashlib
import json
import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from topics import __version__
from topics.errors import CheckpointError
from topics.files import atomic_path

KIND = "topics-checkpoint"
VERSION = 1


def _digest(payload: dict[str, Any]) -> str:
    """SHA-256 over the JSON of the plain entries and the raw bytes of every tensor, in key order."""
    h = hashlib.sha256()

    def feed(value: Any, path: str) -> None:
        if isinstance(value, torch.Tensor):
            h.update(path.encode())
            h.update(str((value.dtype, tuple(value.shape))).encode())
            h.update(value.detach().cpu().contiguous().reshape(-1).view(torch.uint8).numpy().tobytes() if value.numel() else b"")
        elif isinstance(value, dict):
            for key in sorted(value, key=str):
                feed(value[key], f"{path}/{key}")
        elif isinstance(value, (list, tuple)):
            for i, item in enumerate(value):
                feed(item, f"{path}[{i}]")
        else:
            h.update(f"{path}={json.dumps(value, sort_keys=True, default=str)}".encode())

    feed({k: v for k, v in payload.items() if k != "checksum"}, "")
    return h.hexdigest()


def save_checkpoint(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (with kind, version, toolkit and checksum added) atomically to ``path``."""
    record = {"kind": KIND, "version": VERSION, "toolkit": __version__, **payload}
    record["checksum"] = _digest(record)
    with atomic_path(path) as tmp:
        torch.save(record, tmp)


def load_checkpoint(path: str | Path) -> dict[str, Any]:
    """Load and verify a checkpoint; ``CheckpointError`` with a one-line reason otherwise."""
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"{path}: no such checkpoint file")
    if path.stat().st_size == 0:
        raise CheckpointError(f"{path}: checkpoint file is empty (0 bytes)")
    if not zipfile.is_zipfile(path):  # what torch.save writes; anything else is never unpickled
        raise CheckpointError(f"{path}: not a readable checkpoint (not a PyTorch archive; truncated or another kind of file)")
    try:
        record = torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        raise CheckpointError(f"{path}: refused to load: the file holds objects other than tensors and plain data "
                              f"(possibly code); only topics checkpoints are accepted ({_first_line(exc)})") from None
    except (RuntimeError, EOFError, zipfile.BadZipFile, OSError, ValueError) as exc:
        raise CheckpointError(f"{path}: not a readable checkpoint (truncated or corrupt: {_first_line(exc)})") from None
    if not isinstance(record, dict) or record.get("kind") != KIND:
        raise CheckpointError(f"{path}: not a topics checkpoint (no kind={KIND!r} record)")
    if record.get("version") != VERSION:
        raise CheckpointError(f"{path}: checkpoint format version {record.get('version')!r}; this toolkit reads version {VERSION}")
    if record.get("checksum") != _digest(record):
        raise CheckpointError(f"{path}: checksum mismatch: the checkpoint was modified or damaged")
    return record


def _first_line(exc: BaseException) -> str:
    text = str(exc).strip().splitlines()
    return text[0][:200] if text else type(exc).__name__
