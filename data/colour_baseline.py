"""A colour-only per-pixel classifier: the difficulty probe of a dataset.

Each pixel's RGB is quantised into 16 x 16 x 16 bins; the classifier predicts, for every bin, the
class most frequent in that bin on the training images (the best any colour-only rule can do on
them). Its mean IoU at the leaf level versus the parent level tells whether telling siblings apart
needs more than colour, i.e. whether the hierarchy matters.
"""

from __future__ import annotations

from collections.abc import Iterable

import numpy as np

from topics.label_specs import IGNORE_INDEX

BITS = 4
NUM_BINS = 1 << (3 * BITS)


def colour_bins(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (H, W) int64 bin index in [0, 4096)."""
    q = (image >> (8 - BITS)).astype(np.int64)
    return (q[..., 0] << (2 * BITS)) | (q[..., 1] << BITS) | q[..., 2]


def fit_colour_classifier(pairs: Iterable[tuple[np.ndarray, np.ndarray]], num_classes: int) -> np.ndarray:
    """(NUM_BINS,) int64 table: majority class per bin over ``(image, class map)`` pairs.

    Class maps hold 0..num_classes-1 or IGNORE_INDEX; bins never seen predict class 0.
    """
    votes = np.zeros(NUM_BINS * num_classes, dtype=np.int64)
    for image, classes in pairs:
        keep = classes != IGNORE_INDEX
        keys = colour_bins(image)[keep] * num_classes + classes[keep]
        votes += np.bincount(keys, minlength=votes.size)
    return votes.reshape(NUM_BINS, num_classes).argmax(axis=1)


def colour_classifier_iou(table: np.ndarray, pairs: Iterable[tuple[np.ndarray, np.ndarray]], num_classes: int) -> np.ndarray:
    """(num_classes,) IoU on ``pairs``; NaN for classes without ground-truth pixels."""
    confusion = np.zeros(num_classes * num_classes, dtype=np.int64)
    for image, classes in pairs:
        keep = classes != IGNORE_INDEX
        predicted = table[colour_bins(image)[keep]]
        confusion += np.bincount(classes[keep].astype(np.int64) * num_classes + predicted, minlength=confusion.size)
    confusion = confusion.reshape(num_classes, num_classes)
    tp = np.diag(confusion).astype(np.float64)
    gt = confusion.sum(axis=1)
    union = gt + confusion.sum(axis=0) - tp
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(gt > 0, tp / union, np.nan)
