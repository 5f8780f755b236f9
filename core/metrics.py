"""Segmentation metrics of one step: per-class IoU and the CISS groups.

Confusion matrices are over the step's channels. An IoU counts only for classes with ground-truth
pixels at that step. Groups (the README defines them):

- base: classes labelled in task 1 (step 0), background excluded;
- novel: classes labelled in tasks 2..t+1;
- all: every class seen so far, background excluded; all_bg: the same with the background;
- relative degradation: (base mIoU after the first step − base mIoU now) / base mIoU after the first.
"""

from __future__ import annotations

import math

import numpy as np

from topics.label_specs import IGNORE_INDEX
from topics.protocol import ProtocolStep


def confusion_matrix(labels: np.ndarray, predictions: np.ndarray, num_classes: int) -> np.ndarray:
    """(C, C) int64, rows = ground truth, columns = prediction; label 255 is skipped."""
    keep = labels != IGNORE_INDEX
    index = labels[keep].astype(np.int64) * num_classes + predictions[keep].astype(np.int64)
    return np.bincount(index, minlength=num_classes * num_classes).reshape(num_classes, num_classes)


def iou_per_class(confusion: np.ndarray) -> np.ndarray:
    """(C,) IoU, NaN for classes without ground-truth pixels."""
    tp = np.diag(confusion).astype(np.float64)
    gt = confusion.sum(axis=1)
    union = gt + confusion.sum(axis=0) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(gt > 0, tp / np.maximum(union, 1), np.nan)


def _mean(values: list[float]) -> float | None:
    """Mean of the defined values; None (JSON null) when there are none."""
    finite = [v for v in values if not math.isnan(v)]
    return float(np.mean(finite)) if finite else None


def step_metrics(confusion: np.ndarray, step: ProtocolStep) -> dict:
    """Per-class IoU (by class name) and group mIoUs, in percent; ``confusion`` over the step's channels."""
    iou = iou_per_class(confusion) * 100
    seen = list(step.candidates)
    return class_metrics(iou[seen], [step.names[c] for c in seen], [int(step.task_of_class[c]) for c in seen],
                         [c == 0 for c in seen], pixel_accuracy(confusion))


def class_metrics(iou: np.ndarray, names: list[str], tasks: list[int], background: list[bool], accuracy: float) -> dict:
    """The metrics record from per-class IoUs (%) of the predictable classes, each with its name,
    the task that labelled it (0 = base) and whether it is the background (outside base and all)."""
    groups = {
        "base": [i for i, task in enumerate(tasks) if task == 0 and not background[i]],
        "novel": [i for i, task in enumerate(tasks) if task > 0],
        "all": [i for i in range(len(names)) if not background[i]],
        "all_bg": list(range(len(names))),
    }
    return {
        "iou": {name: (None if math.isnan(iou[i]) else float(iou[i])) for i, name in enumerate(names)},
        **{f"miou_{name}": _mean([iou[i] for i in members]) for name, members in groups.items()},
        "pixel_accuracy": accuracy,
    }


def pixel_accuracy(confusion: np.ndarray) -> float:
    return float(np.trace(confusion) / max(confusion.sum(), 1) * 100)


def relative_degradation(first_base: float | None, current_base: float | None) -> float | None:
    """(base mIoU after the first step − base mIoU now) / base mIoU after the first step."""
    if first_base is None or current_base is None or first_base <= 0:
        return None
    return (first_base - current_base) / first_base
