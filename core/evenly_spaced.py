"""Picking a few items spread evenly over a sequence (e.g. images for a check or a calibration)."""

from __future__ import annotations

import numpy as np


def evenly_spaced_indices(total: int, count: int) -> list[int]:
    """Up to ``count`` distinct indices into a sequence of length ``total``, in increasing order.

    n = min(count, total) indices i_j = ⌊j·(total − 1)/(n − 1)⌋, j = 0 … n − 1 (the first and the
    last item; [0] for n = 1, [] for n = 0), each index once.
    """
    picks = np.unique(np.linspace(0, total - 1, num=min(count, total)).astype(int))
    return [int(i) for i in picks]
