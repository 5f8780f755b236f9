"""The ONNX metadata schema: what an exported model carries so the runtime needs nothing else.

Every entry is a JSON string under a ``topics.*`` key of ``ModelProto.metadata_props``. Writing
and reading both go through this module; reading parses JSON only (never Python literals) and
checks the fields, so a model that is not ours or whose metadata is broken is refused with a
``MetadataError`` naming the key.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from topics.errors import MetadataError

FORMAT_VERSION = 1
PREFIX = "topics."


@dataclass(frozen=True)
class ClassEntry:
    """One predictable class: value ``index`` of the ``labels`` output. ``label_ids`` are the dataset
    ids it stands for, ``output_id`` the one written to label maps, ``node`` its entry in ``nodes``."""

    index: int
    name: str
    label_ids: tuple[int, ...]
    output_id: int
    color: tuple[int, int, int]
    task: int
    node: int


@dataclass(frozen=True)
class NodeEntry:
    """One taxonomy node of the step (output value of the ``hierarchy`` map)."""

    index: int
    name: str
    parent: int
    depth: int


@dataclass(frozen=True)
class ModelMetadata:
    """Everything the runtime reads from an exported model."""

    classes: tuple[ClassEntry, ...]
    nodes: tuple[NodeEntry, ...]
    dataset: str
    preprocessing: dict[str, Any]
    hierarchy_threshold: float
    training_input: tuple[int, int]
    step: int
    protocol: dict[str, Any]
    taxonomy: dict[str, Any]
    toolkit_version: str
    parity: dict[str, Any] = field(default_factory=dict)
    quantization: dict[str, Any] = field(default_factory=dict)
    config: dict[str, Any] = field(default_factory=dict)

    def label_lut(self) -> np.ndarray:
        """(256,) int64: dataset label id -> class index (``labels`` output value); 255 for ids no
        class stands for (ignored in evaluation)."""
        lut = np.full(256, 255, dtype=np.int64)
        for entry in self.classes:
            lut[list(entry.label_ids)] = entry.index
        return lut

    def to_props(self) -> dict[str, str]:
        """The ``metadata_props`` entries (key -> JSON string), in a fixed order."""
        values = {
            "format_version": FORMAT_VERSION,
            "classes": [vars(c) | {"label_ids": list(c.label_ids), "color": list(c.color)} for c in self.classes],
            "nodes": [vars(n) for n in self.nodes],
            "dataset": self.dataset,
            "preprocessing": self.preprocessing,
            "hierarchy_threshold": self.hierarchy_threshold,
            "training_input": list(self.training_input),
            "step": self.step,
            "protocol": self.protocol,
            "taxonomy": self.taxonomy,
            "toolkit_version": self.toolkit_version,
            "parity": self.parity,
            "quantization": self.quantization,
            "config": self.config,
        }
        return {PREFIX + key: json.dumps(value, sort_keys=True, separators=(",", ":")) for key, value in values.items()}

    @classmethod
    def from_props(cls, props: dict[str, str], source: str = "model") -> ModelMetadata:
        """Parse ``metadata_props`` (for instance onnxruntime's ``custom_metadata_map``)."""
        if not any(key.startswith(PREFIX) for key in props):
            raise MetadataError(f"{source}: not a topics model (no {PREFIX}* metadata); export it with topics-export")
        values = {key[len(PREFIX):]: _parse(props, key, source) for key in props if key.startswith(PREFIX)}
        if values.get("format_version") != FORMAT_VERSION:
            raise MetadataError(f"{source}: metadata format version {values.get('format_version')!r}; this runtime reads {FORMAT_VERSION}")
        try:
            return cls(
                classes=tuple(ClassEntry(int(c["index"]), str(c["name"]), tuple(int(i) for i in c["label_ids"]), int(c["output_id"]),
                                         tuple(int(v) for v in c["color"]), int(c["task"]), int(c["node"])) for c in values["classes"]),
                nodes=tuple(NodeEntry(int(n["index"]), str(n["name"]), int(n["parent"]), int(n["depth"])) for n in values["nodes"]),
                dataset=str(values["dataset"]),
                preprocessing=dict(values["preprocessing"]),
                hierarchy_threshold=float(values["hierarchy_threshold"]),
                training_input=tuple(int(v) for v in values["training_input"]),
                step=int(values["step"]),
                protocol=dict(values["protocol"]),
                taxonomy=dict(values["taxonomy"]),
                toolkit_version=str(values["toolkit_version"]),
                parity=dict(values.get("parity", {})),
                quantization=dict(values.get("quantization", {})),
                config=dict(values.get("config", {})),
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise MetadataError(f"{source}: broken topics metadata ({type(exc).__name__}: {exc})") from None


def _parse(props: dict[str, str], key: str, source: str) -> Any:
    try:
        return json.loads(props[key])
    except (json.JSONDecodeError, TypeError) as exc:
        raise MetadataError(f"{source}: metadata {key!r} is not valid JSON ({exc})") from None
