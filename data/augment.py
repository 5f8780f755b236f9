"""Training-time augmentation with OpenCV: random scale, a crop biased toward the task's classes,
horizontal flip, and ImageNet normalisation.

The crop follows the "non-empty crop" rule: when the (already mapped) label holds pixels of the
current task's classes, the crop is placed around one such pixel drawn at random, so that rare
new classes are not cropped away; otherwise it is placed uniformly.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from topics.datasets import IGNORE_INDEX
from topics.errors import ConfigError

IMAGENET_MEAN = np.array([0.485, 0.456, 0.406], dtype=np.float32)
IMAGENET_STD = np.array([0.229, 0.224, 0.225], dtype=np.float32)


@dataclass(frozen=True, kw_only=True)
class AugmentConfig:
    """``crop`` is (height, width); ``scale`` the range of the random resize factor."""

    crop: tuple[int, int] = (128, 256)
    scale: tuple[float, float] = (0.5, 1.5)
    hflip: bool = True

    def __post_init__(self) -> None:
        if len(self.crop) != 2 or min(self.crop) < 8:
            raise ConfigError(f"crop must be (height, width) with both >= 8, got {self.crop}")
        low, high = self.scale
        if not 0.1 <= low <= high <= 10:
            raise ConfigError(f"scale must satisfy 0.1 <= low <= high <= 10, got {self.scale}")


def augment(image: np.ndarray, label: np.ndarray, rng: np.random.Generator, config: AugmentConfig,
            focus: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
    """Scale, crop and flip one sample.

    image: (H, W, 3) uint8 RGB; label: (H, W) uint8 class map (255 = ignore); focus: (256,) bool,
    True for the class values the crop should contain. Returns a (h, w, 3) uint8 image and an
    (h, w) uint8 label with (h, w) = ``config.crop``; padding is black in the image, 255 in the label.
    """
    factor = rng.uniform(*config.scale)
    height, width = label.shape
    size = (max(1, round(width * factor)), max(1, round(height * factor)))
    image = cv2.resize(image, size, interpolation=cv2.INTER_LINEAR)
    label = cv2.resize(label, size, interpolation=cv2.INTER_NEAREST)
    image, label = _pad_to(image, label, config.crop)
    top, left = _crop_origin(label, config.crop, rng, focus)
    ch, cw = config.crop
    image, label = image[top : top + ch, left : left + cw], label[top : top + ch, left : left + cw]
    if config.hflip and rng.random() < 0.5:
        image, label = image[:, ::-1], label[:, ::-1]
    return np.ascontiguousarray(image), np.ascontiguousarray(label)


def _pad_to(image: np.ndarray, label: np.ndarray, crop: tuple[int, int]) -> tuple[np.ndarray, np.ndarray]:
    pad_h, pad_w = max(0, crop[0] - label.shape[0]), max(0, crop[1] - label.shape[1])
    if pad_h or pad_w:
        image = cv2.copyMakeBorder(image, 0, pad_h, 0, pad_w, cv2.BORDER_CONSTANT, value=(0, 0, 0))
        label = cv2.copyMakeBorder(label, 0, pad_h, 0, pad_w, cv2.BORDER_CONSTANT, value=IGNORE_INDEX)
    return image, label


def _crop_origin(label: np.ndarray, crop: tuple[int, int], rng: np.random.Generator, focus: np.ndarray | None) -> tuple[int, int]:
    """Top-left corner of the crop: around a random focus pixel if there is one, else uniform."""
    height, width = label.shape
    max_top, max_left = height - crop[0], width - crop[1]
    if focus is not None:
        ys, xs = np.nonzero(focus[label])
        if ys.size:
            pick = rng.integers(ys.size)
            y, x = int(ys[pick]), int(xs[pick])
            top = int(rng.integers(max(0, y - crop[0] + 1), min(max_top, y) + 1))
            left = int(rng.integers(max(0, x - crop[1] + 1), min(max_left, x) + 1))
            return top, left
    return int(rng.integers(max_top + 1)), int(rng.integers(max_left + 1))


def normalize(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (3, H, W) float32 with ImageNet mean and std."""
    scaled = image.astype(np.float32) / 255.0
    return np.ascontiguousarray(((scaled - IMAGENET_MEAN) / IMAGENET_STD).transpose(2, 0, 1))
