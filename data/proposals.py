"""Class-agnostic region proposals from a classical segmenter, for MicroSeg.

MicroSeg (Zhang et al., NeurIPS 2022) takes its proposals from a pretrained Mask2Former, which
cannot exist here. We use superpixels instead: k-means over colour and position (SLIC-like),
initialised on a regular grid so that the result is deterministic, computed at the network's
output stride. This is a weaker prior than Mask2Former masks.
"""

from __future__ import annotations

import numpy as np

POSITION_WEIGHT = 0.5
ITERATIONS = 5


def superpixels(image: np.ndarray, regions: int = 32) -> np.ndarray:
    """(h, w, C) float image -> (h, w) int64 region ids in [0, regions): k-means on colour + position."""
    height, width = image.shape[:2]
    grid_y = max(1, round(np.sqrt(regions * height / width)))
    grid_x = max(1, regions // grid_y)
    ys, xs = np.mgrid[0:height, 0:width]
    colour = image.reshape(-1, image.shape[2]).astype(np.float64)
    colour = (colour - colour.mean(axis=0)) / (colour.std(axis=0) + 1e-6)
    position = np.stack([ys.ravel() / height, xs.ravel() / width], axis=1) * POSITION_WEIGHT * np.sqrt(colour.shape[1]) * 2
    features = np.concatenate([colour, position], axis=1)
    cy = ((np.arange(grid_y) + 0.5) * height / grid_y).astype(int)
    cx = ((np.arange(grid_x) + 0.5) * width / grid_x).astype(int)
    centres = features[(cy[:, None] * width + cx[None, :]).ravel()]
    for _ in range(ITERATIONS):
        assign = ((features[:, None, :] - centres[None]) ** 2).sum(axis=2).argmin(axis=1)
        for k in range(len(centres)):
            members = features[assign == k]
            if len(members):
                centres[k] = members.mean(axis=0)
    return assign.reshape(height, width)
