"""Training-time augmentation with OpenCV: random scale, a crop biased toward the task's classes,
horizontal flip (one affine warp), and ImageNet normalisation.

The crop follows the "non-empty crop" rule: when the (already mapped) label holds pixels of the
current task's classes, the crop is placed around one such pixel drawn at random, so that rare
new classes are not cropped away; otherwise it is placed uniformly.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

from topics.errors import ConfigError
from topics.label_specs import IGNORE_INDEX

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

    The result is that of resizing the whole sample by a random factor (bilinear image, nearest
    label), padding it to the crop size, cropping and flipping, but only the crop is resampled:
    one affine warp per map, whose cost does not grow with the image or the scale factor.
    """
    factor = rng.uniform(*config.scale)
    height, width = label.shape
    scaled = (max(1, round(height * factor)), max(1, round(width * factor)))
    top, left = _crop_origin(label, scaled, config.crop, rng, focus)
    flip = config.hflip and rng.random() < 0.5
    ch, cw = config.crop
    # crop pixel (u, v) samples the scaled image at (left + u, top + v), or at left + cw - 1 - u
    # when flipped; pixel centres map as in cv2.resize: src = (dst + 0.5) · (size / scaled) − 0.5
    sx, sy = width / scaled[1], height / scaled[0]
    x0 = left + cw - 1 if flip else left
    warp = np.array([[-sx if flip else sx, 0.0, (x0 + 0.5) * sx - 0.5], [0.0, sy, (top + 0.5) * sy - 0.5]])
    flags = cv2.WARP_INVERSE_MAP
    image = cv2.warpAffine(image, warp, (cw, ch), flags=flags | cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
    label = cv2.warpAffine(label, warp, (cw, ch), flags=flags | cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT,
                           borderValue=IGNORE_INDEX)
    # beyond the scaled image is padding: black (the replicated border only smooths the edge pixels)
    inside_h, inside_w = max(0, scaled[0] - top), max(0, scaled[1] - left)
    image[inside_h:] = 0
    if flip:
        image[:, : max(0, cw - inside_w)] = 0
    else:
        image[:, inside_w:] = 0
    return image, label


def _crop_origin(label: np.ndarray, scaled: tuple[int, int], crop: tuple[int, int], rng: np.random.Generator,
                 focus: np.ndarray | None) -> tuple[int, int]:
    """Top-left corner of the crop in the scaled (and padded) sample of size ``scaled``: around a
    random focus pixel if there is one, else uniform."""
    height, width = max(scaled[0], crop[0]), max(scaled[1], crop[1])
    max_top, max_left = height - crop[0], width - crop[1]
    pixel = _focus_pixel(label, focus, rng) if focus is not None else None
    if pixel is not None:
        y, x = divmod(pixel, label.shape[1])
        # the focus pixel's position after scaling (nearest-neighbour correspondence)
        y = min(scaled[0] - 1, int((y + 0.5) * scaled[0] / label.shape[0]))
        x = min(scaled[1] - 1, int((x + 0.5) * scaled[1] / label.shape[1]))
        top = int(rng.integers(max(0, y - crop[0] + 1), min(max_top, y) + 1))
        left = int(rng.integers(max(0, x - crop[1] + 1), min(max_left, x) + 1))
        return top, left
    return int(rng.integers(max_top + 1)), int(rng.integers(max_left + 1))


FOCUS_PROBES = 256
"""Random pixels tried before scanning the whole label for a focus pixel."""


def _focus_pixel(label: np.ndarray, focus: np.ndarray, rng: np.random.Generator) -> int | None:
    """A focus pixel's flat index, uniform over the label's focus pixels (None if there is none).

    The first focus pixel among uniform random probes is uniform over the focus pixels, so the full
    scan is only needed when the focus classes cover less than about 1 % of the label.
    """
    flat = label.reshape(-1)
    probes = rng.integers(flat.size, size=FOCUS_PROBES)
    hits = probes[focus[flat[probes]]]
    if hits.size:
        return int(hits[0])
    every = np.flatnonzero(focus[flat])
    return int(every[rng.integers(every.size)]) if every.size else None


def normalize(image: np.ndarray) -> np.ndarray:
    """(H, W, 3) uint8 RGB -> (3, H, W) float32 with ImageNet mean and std."""
    scaled = image.astype(np.float32) / 255.0
    return np.ascontiguousarray(((scaled - IMAGENET_MEAN) / IMAGENET_STD).transpose(2, 0, 1))
