"""Torch datasets over a split: training crops with augmentation, full images for evaluation.

Labels are mapped through a step's lookup table (dataset id -> channel) right after decoding.
Every training sample is augmented with its own generator seeded by (seed, step, epoch, index),
so a run is reproducible whatever the number of processes, and a resumed epoch repeats exactly.
Decoded images are cached in memory (the synthetic splits are small; real ones can disable it).
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import torch
from torch.utils.data import Dataset

from topics.data.augment import IMAGENET_MEAN, IMAGENET_STD, AugmentConfig, augment, normalize
from topics.data.samples import Sample
from topics.images import read_image, read_label
from topics.label_specs import IGNORE_INDEX


class SegmentationSamples(Dataset):
    """Samples of one split mapped through ``lut``; ``augmentation`` None means full images."""

    def __init__(self, samples: Sequence[Sample], lut: np.ndarray, *, augmentation: AugmentConfig | None = None,
                 focus: Sequence[int] = (), seed: int = 0, step: int = 0, cache: bool = True) -> None:
        self.samples = list(samples)
        self.lut = lut
        self.augmentation = augmentation
        self.focus = np.zeros(256, dtype=bool)
        self.focus[list(focus)] = True
        self.seed, self.step, self.epoch = seed, step, 0
        self._cache: dict[int, tuple[np.ndarray, np.ndarray]] | None = {} if cache else None

    def __len__(self) -> int:
        return len(self.samples)

    def set_epoch(self, epoch: int) -> None:
        self.epoch = epoch

    def _load(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        if self._cache is not None and index in self._cache:
            return self._cache[index]
        sample = self.samples[index]
        pair = read_image(sample.image), self.lut[read_label(sample.label)]
        if self._cache is not None:
            self._cache[index] = pair
        return pair

    def raw(self, index: int) -> tuple[np.ndarray, np.ndarray]:
        """The (augmented) sample before normalisation: (H, W, 3) uint8 image, (H, W) uint8 label."""
        image, label = self._load(index)
        if self.augmentation is not None:
            rng = np.random.default_rng((self.seed, self.step, self.epoch, index))
            image, label = augment(image, label, rng, self.augmentation, self.focus if self.focus.any() else None)
        return image, label

    def __getitem__(self, index: int) -> tuple[torch.Tensor, torch.Tensor]:
        image, label = self.raw(index)
        return torch.from_numpy(normalize(image)), torch.from_numpy(label.astype(np.int64))

    def batch(self, indices: Sequence[int]) -> tuple[torch.Tensor, torch.Tensor]:
        """Samples ``indices`` as one batch: (B, 3, H, W) normalised float32 in channels-last
        layout (what the convolutions take fastest) and (B, H, W) long labels; equal crop sizes
        required. Normalising the stacked uint8 batch costs a fraction of doing it per image."""
        images, labels = zip(*(self.raw(int(i)) for i in indices))
        return normalize_batch(torch.from_numpy(np.stack(images))), torch.from_numpy(np.stack(labels)).long()


_MEAN = torch.from_numpy(IMAGENET_MEAN * 255)
_INV_STD = torch.from_numpy(1 / (IMAGENET_STD * 255))


def normalize_batch(images: torch.Tensor) -> torch.Tensor:
    """(B, H, W, 3) uint8 RGB -> (B, 3, H, W) float32 with ImageNet mean and std, channels-last
    (the permuted view of the stacked images is already that layout)."""
    return images.permute(0, 3, 1, 2).float().sub_(_MEAN[:, None, None]).mul_(_INV_STD[:, None, None])


def focus_channels(labelled: Sequence[int]) -> list[int]:
    """Channels the training crop should contain: the task's labelled classes except background."""
    return [c for c in labelled if c not in (0, IGNORE_INDEX)]
