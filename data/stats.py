"""The difficulty report of ``topics-data stats``: class frequencies and the colour-only probe."""

from __future__ import annotations

import math
from collections.abc import Callable, Iterator

import numpy as np

from topics.data.colour_baseline import colour_classifier_iou, fit_colour_classifier
from topics.data.label_index import LabelIndex
from topics.evenly_spaced import evenly_spaced_indices
from topics.images import read_image, read_label
from topics.label_specs import IGNORE_INDEX, DatasetSpec

PROBE_TRAIN_IMAGES = 200
PROBE_VAL_IMAGES = 100


def class_frequencies(index: LabelIndex, spec: DatasetSpec) -> dict[str, dict[str, float | int]]:
    """Per dataset class (by the dataset's own name): pixels, pixel share and number of images."""
    pixels = index.counts.sum(axis=0)
    images = index.presence.sum(axis=0)
    total = max(int(pixels.sum()), 1)
    return {
        spec.label_name(i): {"pixels": int(pixels[i]), "share": float(pixels[i]) / total, "images": int(images[i])}
        for i in sorted(spec.pixel_ids)
        if pixels[i] > 0
    }


def leaf_and_parent_groups(spec: DatasetSpec) -> tuple[np.ndarray, list[str], np.ndarray, list[str]]:
    """Lookup tables id -> leaf class and id -> parent class for the colour probe.

    Leaves are the dataset's evaluated, non-void labels; parents their own categories (Cityscapes'
    7 categories; for Mapillary the machine name without its last ``--`` part).
    """
    leaves = [l for l in spec.labels if l.evaluated and 0 <= l.id < 256 and l.id not in spec.void_ids]
    parent_names = sorted({_parent_name(l, spec) for l in leaves})
    leaf_lut = np.full(256, IGNORE_INDEX, dtype=np.int64)
    parent_lut = np.full(256, IGNORE_INDEX, dtype=np.int64)
    for i, label in enumerate(leaves):
        leaf_lut[label.id] = i
        parent_lut[label.id] = parent_names.index(_parent_name(label, spec))
    return leaf_lut, [l.name for l in leaves], parent_lut, parent_names


def _parent_name(label, spec: DatasetSpec) -> str:
    return label.category if spec.name == "cityscapes" else label.name.rsplit("--", 1)[0]


def colour_probe(train: LabelIndex, val: LabelIndex, spec: DatasetSpec, on_progress: Callable[[int], None] | None = None) -> dict:
    """Leaf- and parent-level IoU of the colour-only classifier (fit on train, scored on val)."""
    leaf_lut, leaf_names, parent_lut, parent_names = leaf_and_parent_groups(spec)
    report = {}
    for level, lut, names in (("leaf", leaf_lut, leaf_names), ("parent", parent_lut, parent_names)):
        table = fit_colour_classifier(_pairs(train, lut, PROBE_TRAIN_IMAGES, on_progress), len(names))
        iou = colour_classifier_iou(table, _pairs(val, lut, PROBE_VAL_IMAGES, on_progress), len(names))
        present = ~np.isnan(iou)
        report[level] = {
            "miou": float(np.mean(iou[present])) if present.any() else math.nan,
            "iou": {names[i]: float(iou[i]) for i in np.flatnonzero(present)},
        }
    report["images"] = {"train": min(len(train), PROBE_TRAIN_IMAGES), "val": min(len(val), PROBE_VAL_IMAGES)}
    return report


def _pairs(index: LabelIndex, lut: np.ndarray, limit: int, on_progress) -> Iterator[tuple[np.ndarray, np.ndarray]]:
    """Evenly spaced samples of the split, labels mapped through ``lut``."""
    for i in evenly_spaced_indices(len(index), limit):
        sample = index.samples[i]
        yield read_image(sample.image), lut[read_label(sample.label)]
        if on_progress:
            on_progress(1)
