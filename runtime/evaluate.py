"""Scoring what ships: an exported model (FP32 or INT8) on a labelled split, through the runtime.

Ground-truth label ids map to the class that stands for them in the model's metadata (ids no
class stands for, future classes among them, are ignored), predictions are the runtime's own
(``Segmenter``, at each image's size), and the metrics are those ``topics-eval`` reports for a
checkpoint: per-class IoU and base / novel / all / all+bg mIoU, with no torch involved.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np

from topics.data.layout import find_samples
from topics.images import read_image, read_label
from topics.metrics import class_metrics, confusion_matrix, iou_per_class, pixel_accuracy
from topics.runtime.segmenter import Segmenter


def evaluate_model(path: Path, data: Path, split: str = "val", threads: int = 2,
                   progress: Callable[[int], None] | None = None) -> dict:
    """Metrics of the ONNX model at ``path`` on ``split`` of ``data``."""
    segmenter = Segmenter(path, threads=threads)
    meta = segmenter.metadata
    samples = find_samples(data, meta.dataset, split)
    lut = meta.label_lut()
    confusion = np.zeros((len(meta.classes),) * 2, dtype=np.int64)
    seconds = []
    for sample in samples:
        result = segmenter(read_image(sample.image))
        confusion += confusion_matrix(lut[read_label(sample.label)], result.labels, len(meta.classes))
        seconds.append(result.seconds)
        if progress:
            progress(1)
    metrics = class_metrics(iou_per_class(confusion) * 100, [c.name for c in meta.classes], [c.task for c in meta.classes],
                            [c.node == 0 for c in meta.classes], pixel_accuracy(confusion))
    return {"model": str(path), "step": meta.step, "split": split, "images": len(samples),
            "mean_latency_ms": 1000 * float(np.mean(seconds)) if seconds else None, **metrics}
