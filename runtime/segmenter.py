"""The Python API for integrators: ``Segmenter`` runs an exported model on arrays, ``Result`` holds
one image's outputs with ways to draw and save them.

    from topics.runtime import Segmenter
    segmenter = Segmenter("model.onnx", threads=2)
    result = segmenter(frame, bgr=True)          # one (H, W, 3) uint8 array, e.g. from cv2.imread
    results = segmenter([rgb_a, rgb_b])          # a list gives a list
    for index, result in segmenter.stream("drive.mp4", every=2):   # or a camera index: stream(0)
    result.labels, result.label_ids, result.confidence, result.hierarchy, result.timings
    result.overlay(); result.save("out", "frame0")

Everything the model needs (classes, palette, taxonomy, resize policy) comes from its metadata; no
torch is imported.
"""

from __future__ import annotations

import time
from collections.abc import Iterator, Sequence
from dataclasses import dataclass, field
from pathlib import Path, PurePosixPath

import cv2
import numpy as np

from topics.errors import DataError
from topics.runtime.model import DEFAULT_MAX_SIDE, SegmentationModel
from topics.runtime.outputs import OVERLAY_ALPHA, write_outputs
from topics.runtime.pictures import NO_NODE_COLOR, confidence_map, hierarchy_map, node_colors, with_colorbar, with_legend
from topics.runtime.sources import VideoSource, read_frames


@dataclass
class Result:
    """One image's outputs at its original size.

    ``labels``: (H, W) int64 class indices into ``class_names``; ``label_ids``: (H, W) uint8
    dataset label ids (Cityscapes labelIds, Mapillary v2.0 ids); ``confidence``: (H, W) float32 in
    [0, 1]; ``hierarchy``: (H, W) int64 index of the deepest confident taxonomy node into
    ``node_names`` (−1: none); ``timings``: seconds of ``preprocess`` (resize), ``inference``
    (the onnxruntime run) and ``postprocess`` (resizing the maps back, label ids); ``image``: the
    (H, W, 3) uint8 RGB input.
    """

    labels: np.ndarray
    label_ids: np.ndarray
    confidence: np.ndarray
    hierarchy: np.ndarray
    image: np.ndarray
    timings: dict[str, float]
    class_names: tuple[str, ...]
    node_names: tuple[str, ...]
    palette: np.ndarray = field(repr=False)
    node_palette: np.ndarray = field(repr=False)

    @property
    def seconds(self) -> float:
        """Total time for this image (preprocess + inference + postprocess)."""
        return sum(self.timings.values())

    def present(self) -> dict[str, float]:
        """Share of the pixels of each class present, by class name, largest first."""
        counts = np.bincount(self.labels.ravel(), minlength=len(self.class_names))
        order = np.argsort(-counts, kind="stable")
        return {self.class_names[i]: float(counts[i] / self.labels.size) for i in order if counts[i]}

    def colorize(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB: every pixel in its class's palette colour."""
        return self.palette[self.labels]

    def overlay(self, alpha: float = OVERLAY_ALPHA) -> np.ndarray:
        """(H, W, 3) uint8 RGB: the palette blended over the image with weight ``alpha``."""
        return cv2.addWeighted(self.image, 1 - alpha, self.colorize(), alpha, 0.0)

    def hierarchy_map(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB: each pixel in the colour of its deepest confident taxonomy node
        (internal nodes: the mean of their children's colours; no node: black)."""
        return hierarchy_map(self.hierarchy, self.node_palette)

    def confidence_map(self) -> np.ndarray:
        """(H, W, 3) uint8 RGB heat map of ``confidence`` (viridis: dark blue 0 → yellow 1)."""
        return confidence_map(self.confidence)

    def legend(self, image: np.ndarray, of: str = "classes") -> np.ndarray:
        """``image`` with a legend panel on its right listing the classes present (``of="nodes"``:
        the taxonomy nodes of the hierarchy map) with their colours and pixel shares."""
        if of == "nodes":
            counts = np.bincount(self.hierarchy.ravel() + 1, minlength=len(self.node_names) + 1)
            names, colors = ("(none)",) + self.node_names, np.vstack([[NO_NODE_COLOR], self.node_palette])
        else:
            counts = np.bincount(self.labels.ravel(), minlength=len(self.class_names))
            names, colors = self.class_names, self.palette
        share = counts / max(1, counts.sum())
        return with_legend(image, [(names[i], tuple(int(c) for c in colors[i]), float(share[i])) for i in np.flatnonzero(counts)])

    def save(self, folder: str | Path, stem: str = "image", legend: bool = False) -> dict[str, str]:
        """Write STEM_labels.png (label ids), STEM_color.png, STEM_overlay.jpg, STEM_hierarchy.png
        and STEM_confidence.png into ``folder`` (created if needed; each file written to a
        temporary name and renamed); ``legend`` adds a legend panel to the colour, overlay and
        hierarchy pictures and the colour scale to the confidence map. Returns the names."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        pictures = {"color": self.colorize(), "overlay": self.overlay(), "hierarchy": self.hierarchy_map()}
        confidence = self.confidence_map()
        if legend:
            pictures = {kind: self.legend(image, "nodes" if kind == "hierarchy" else "classes") for kind, image in pictures.items()}
            confidence = with_colorbar(confidence)
        return write_outputs(folder, stem, self.label_ids, {**pictures, "confidence": confidence})


class Segmenter:
    """An exported topics model, ready to segment arrays.

    ``threads``: onnxruntime intra-op threads; ``warmup``: runs on a blank image at load time, so
    that the first real image is not the slow one; ``max_side``: dynamic models scale longer sides
    down to this first. Raises ``MetadataError`` for a file that is not a topics export.
    """

    def __init__(self, path: str | Path, *, threads: int = 2, warmup: int = 1, max_side: int = DEFAULT_MAX_SIDE) -> None:
        self.model = SegmentationModel(path, threads, max_side)
        meta = self.model.metadata
        self.class_names = tuple(c.name for c in meta.classes)
        self.node_names = tuple(n.name for n in meta.nodes)
        self.node_palette = node_colors(meta)
        height, width = self.model.static_size or meta.training_input
        for _ in range(warmup):
            self(np.zeros((height, width, 3), np.uint8))

    @property
    def metadata(self):
        return self.model.metadata

    def __call__(self, images: np.ndarray | Sequence[np.ndarray], *, bgr: bool = False) -> Result | list[Result]:
        """Segment one (H, W, 3) uint8 image (RGB, or BGR with ``bgr=True``) or a list of them;
        returns a ``Result`` or a list. Images of one size run as one batch."""
        if isinstance(images, np.ndarray) and images.ndim != 4:
            return self._segment([images], bgr)[0]
        batch = list(images)
        if not batch:
            return []
        return self._segment(batch, bgr)

    def stream(self, source: str | Path | int, *, every: int = 1, limit: int | None = None) -> Iterator[tuple[int, Result]]:
        """Segment a video file (a path) or a camera (an OpenCV device index) frame by frame:
        yields (frame index, Result) for every ``every``-th frame, at most ``limit`` of them; each
        result's ``timings`` are that frame's latency."""
        video = VideoSource(PurePosixPath("camera"), camera=source) if isinstance(source, int) else VideoSource(PurePosixPath("video"), path=Path(source))
        capture = video.open()
        try:
            for index, frame in read_frames(capture, every, limit):
                yield index, self(frame, bgr=True)
        finally:
            capture.release()

    def _segment(self, images: list[np.ndarray], bgr: bool) -> list[Result]:
        rgb = [_checked(image, i, bgr) for i, image in enumerate(images)]
        start = time.perf_counter()
        prepared = [self.model.prepare(image) for image in rgb]
        if len({p.shape for p in prepared}) != 1:
            return [self._segment([image], False)[0] for image in rgb]
        preprocess = (time.perf_counter() - start) / len(rgb)
        labels, confidence, hierarchy, inference = self.model.run(np.stack(prepared))
        results = []
        for i, image in enumerate(rgb):
            start = time.perf_counter()
            restored = self.model.restore(labels[i], confidence[i], hierarchy[i], image.shape[:2])
            label_ids = self.model.output_ids[restored.labels]
            timings = {"preprocess": preprocess, "inference": inference / len(rgb), "postprocess": time.perf_counter() - start}
            results.append(Result(restored.labels, label_ids, restored.confidence, restored.hierarchy, image, timings,
                                  self.class_names, self.node_names, self.model.colors, self.node_palette))
        return results


def _checked(image: object, index: int, bgr: bool) -> np.ndarray:
    """``image`` as a contiguous (H, W, 3) uint8 RGB array, or one clear ``DataError``."""
    where = f"image {index}"
    if not isinstance(image, np.ndarray):
        raise DataError(f"{where}: expected a numpy array of shape (H, W, 3), got {type(image).__name__}")
    if image.dtype != np.uint8:
        raise DataError(f"{where}: expected dtype uint8 (0..255), got {image.dtype}; convert floats with (x * 255).round().astype(np.uint8)")
    if image.ndim != 3 or image.shape[2] != 3:
        raise DataError(f"{where}: expected shape (H, W, 3) with 3 colour channels, got {image.shape}")
    if min(image.shape[:2]) < 1:
        raise DataError(f"{where}: empty image of shape {image.shape}")
    if bgr:
        return cv2.cvtColor(image, cv2.COLOR_BGR2RGB)
    return np.ascontiguousarray(image)
