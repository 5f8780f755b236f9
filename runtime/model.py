"""An exported topics model under onnxruntime: session, metadata and the resize policy.

Resize policy. A model exported with dynamic shapes runs at the image's own size, except that an
image whose longer side exceeds ``max_side`` (default 2048) is first scaled down to that side,
keeping its aspect ratio, and an image with a side under 32 pixels is scaled up to 32. A static
model runs at its fixed size. In every case the outputs are resized back to the original size:
nearest neighbour for the label and hierarchy maps, bilinear for the confidence.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import cv2
import numpy as np

from topics.errors import MetadataError
from topics.onnx_metadata import ModelMetadata
from topics.onnx_session import cpu_session

MIN_SIDE = 32
DEFAULT_MAX_SIDE = 2048


@dataclass
class Maps:
    """Per-pixel outputs: ``labels`` (class indices), ``confidence`` and ``hierarchy`` (node
    indices, −1 for none)."""

    labels: np.ndarray
    confidence: np.ndarray
    hierarchy: np.ndarray


class SegmentationModel:
    """A loaded model. ``MetadataError`` when the file is not ONNX, not ours, or broken."""

    def __init__(self, path: str | Path, threads: int = 2, max_side: int = DEFAULT_MAX_SIDE, profile_prefix: str | None = None) -> None:
        self.path = Path(path)
        if not self.path.is_file():
            raise MetadataError(f"{self.path}: no such model file")
        start = time.perf_counter()
        try:
            self.session = cpu_session(self.path, threads, profile_prefix)
        except Exception as exc:  # onnxruntime raises its own exception types for unreadable models
            raise MetadataError(f"{self.path}: not a readable ONNX model ({str(exc).splitlines()[0][:160]})") from None
        self.load_seconds = time.perf_counter() - start
        self.metadata = ModelMetadata.from_props(self.session.get_modelmeta().custom_metadata_map, str(self.path))
        self._check_io()
        static = self.metadata.preprocessing.get("static_size")
        self.static_size = tuple(static) if static else None
        self.max_side = max_side
        self.output_ids = np.array([c.output_id for c in self.metadata.classes], dtype=np.uint8)
        self.colors = np.array([c.color for c in self.metadata.classes], dtype=np.uint8)
        self.class_nodes = np.array([c.node for c in self.metadata.classes], dtype=np.int64)

    def _check_io(self) -> None:
        inputs = [i.name for i in self.session.get_inputs()]
        outputs = [o.name for o in self.session.get_outputs()]
        if inputs != ["image"] or outputs[:3] != ["labels", "confidence", "hierarchy"]:
            raise MetadataError(f"{self.path}: inputs {inputs} / outputs {outputs} are not those of a topics export")

    def input_size(self, height: int, width: int) -> tuple[int, int]:
        """The (height, width) the model runs at for an image of this size (the resize policy)."""
        if self.static_size:
            return self.static_size
        scale = min(1.0, self.max_side / max(height, width))
        scale = max(scale, MIN_SIDE / min(height, width))
        return max(MIN_SIDE, round(height * scale)), max(MIN_SIDE, round(width * scale))

    def prepare(self, image: np.ndarray) -> np.ndarray:
        """(H, W, 3) uint8 RGB -> the model input at ``input_size``."""
        size = self.input_size(*image.shape[:2])
        if size != image.shape[:2]:
            interpolation = cv2.INTER_AREA if size[0] < image.shape[0] else cv2.INTER_LINEAR
            image = cv2.resize(image, (size[1], size[0]), interpolation=interpolation)
        return np.ascontiguousarray(image)

    def run(self, batch: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, float]:
        """One session run on (B, h, w, 3) uint8; returns the three maps and the seconds taken."""
        start = time.perf_counter()
        labels, confidence, hierarchy = self.session.run(["labels", "confidence", "hierarchy"], {"image": batch})
        return labels, confidence, hierarchy, time.perf_counter() - start

    @staticmethod
    def restore(labels: np.ndarray, confidence: np.ndarray, hierarchy: np.ndarray, size: tuple[int, int]) -> Maps:
        """One image's model outputs resized back to its original ``size`` (nearest for the label
        and hierarchy maps, bilinear for the confidence)."""
        if labels.shape != tuple(size):
            height, width = size
            labels = cv2.resize(labels.astype(np.int32), (width, height), interpolation=cv2.INTER_NEAREST)
            hierarchy = cv2.resize(hierarchy.astype(np.int32), (width, height), interpolation=cv2.INTER_NEAREST)
            confidence = cv2.resize(confidence, (width, height), interpolation=cv2.INTER_LINEAR)
        return Maps(labels.astype(np.int64), confidence.astype(np.float32), hierarchy.astype(np.int64))
