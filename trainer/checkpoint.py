"""Checkpoints: one ``Checkpoint`` record per file, stored as plain tensors and JSON-able data.

``Checkpoint`` is what the rest of the toolkit sees (``load`` / ``save``, ``build_model``,
``class_space``, ``method``); ``to_payload`` / ``from_payload`` convert it to and from the file's
dict. Layout of a file (``RUN/step{t}.pt``, or ``RUN/step{t}.partial.pt`` while a step runs)::

    kind          "topics-checkpoint"
    version       format version (1)
    toolkit       toolkit version that wrote it
    complete      True for a finished step, False for an epoch checkpoint
    step, epoch   the step, and the last finished epoch
    config        RunConfig as a dict
    taxonomy      Taxonomy.to_dict();  protocol: Protocol.to_dict()
    classes       channel names;  flat: class space of the method
    model         state_dict;  optimizer / scheduler: training state (partial only)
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
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import torch
from torch import Tensor

from topics import __version__
from topics.errors import CheckpointError, ConfigError, ProtocolError, TaxonomyError
from topics.files import atomic_path
from topics.protocol import Protocol, ProtocolStep, plan_protocol
from topics.taxonomy import Taxonomy
from topics.trainer.methods import Method, make_method
from topics.trainer.model import SegmentationNet
from topics.trainer.run_config import RunConfig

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


def write_payload(path: Path, payload: dict[str, Any]) -> None:
    """Write ``payload`` (with kind, version, toolkit and checksum added) atomically to ``path``."""
    record = {"kind": KIND, "version": VERSION, "toolkit": __version__, **payload}
    record["checksum"] = _digest(record)
    with atomic_path(path) as tmp:
        torch.save(record, tmp)


def read_payload(path: str | Path) -> dict[str, Any]:
    """Load and verify a checkpoint file's dict; ``CheckpointError`` with a one-line reason otherwise."""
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


@dataclass(frozen=True, eq=False)
class Checkpoint:
    """One step's trained model and everything needed to rebuild, continue, evaluate or export it.

    ``complete``: a finished step (with ``metrics``) or an epoch checkpoint of a running step (with
    the ``optimizer`` and ``scheduler`` states after ``epoch`` epochs)."""

    step: int
    config: RunConfig
    taxonomy: Taxonomy
    protocol: Protocol
    classes: tuple[str, ...]
    flat: bool
    weights: dict[str, Tensor]
    complete: bool
    epoch: int
    metrics: dict | None = None
    optimizer: dict | None = None
    scheduler: dict | None = None

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        """Read and verify ``path``; ``CheckpointError`` with a one-line reason otherwise."""
        return cls.from_payload(read_payload(path), str(path))

    def save(self, path: Path) -> None:
        """Write atomically (temporary file, fsync, rename)."""
        write_payload(path, self.to_payload())

    def to_payload(self) -> dict[str, Any]:
        payload = {
            "step": self.step, "config": self.config.to_dict(), "taxonomy": self.taxonomy.to_dict(),
            "protocol": self.protocol.to_dict(), "classes": list(self.classes), "flat": self.flat,
            "model": self.weights, "complete": self.complete, "epoch": self.epoch,
        }
        if self.complete:
            payload["metrics"] = self.metrics
        else:
            payload["optimizer"], payload["scheduler"] = self.optimizer, self.scheduler
        return payload

    @classmethod
    def from_payload(cls, payload: dict[str, Any], where: str = "checkpoint") -> Checkpoint:
        try:
            complete = bool(payload["complete"])
            return cls(
                step=int(payload["step"]),
                config=RunConfig.from_dict(payload["config"], f"{where}: config"),
                taxonomy=Taxonomy.from_dict(payload["taxonomy"], f"{where}: taxonomy"),
                protocol=Protocol.from_dict(payload["protocol"], f"{where}: protocol"),
                classes=tuple(payload["classes"]),
                flat=bool(payload["flat"]),
                weights=payload["model"],
                complete=complete,
                epoch=int(payload["epoch"]),
                metrics=payload.get("metrics") if complete else None,
                optimizer=None if complete else payload["optimizer"],
                scheduler=None if complete else payload["scheduler"],
            )
        except KeyError as exc:
            raise CheckpointError(f"{where}: the checkpoint lacks its {exc.args[0]!r} entry") from None
        except (TypeError, ValueError) as exc:  # e.g. a step that is not a number
            raise CheckpointError(f"{where}: unusable checkpoint record ({exc})") from None
        except (ConfigError, TaxonomyError, ProtocolError) as exc:
            raise CheckpointError(f"{where}: unusable checkpoint record ({exc})") from None

    def method(self) -> Method:
        """The method the checkpoint was trained with, with its options."""
        return make_method(self.config.method, self.config.options)

    def class_space(self) -> ProtocolStep:
        """The step's class space as its method trained it (channels, mappings, candidates)."""
        spaces = self.method().class_spaces(plan_protocol(self.protocol, self.taxonomy))
        space = next((s for s in spaces if s.step == self.step), None)
        if space is None or list(space.names) != list(self.classes):
            raise CheckpointError("checkpoint classes do not match its own taxonomy and protocol")
        return space

    def build_model(self) -> SegmentationNet:
        """The network the checkpoint describes, with its weights (training mode, as constructed)."""
        model = SegmentationNet(self.config.model, len(self.classes))
        try:
            model.load_state_dict(self.weights)
        except RuntimeError as exc:
            raise CheckpointError(f"checkpoint weights do not fit its own architecture ({str(exc).splitlines()[0]})") from None
        return model
