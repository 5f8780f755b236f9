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

from topics.data.augment import AugmentConfig, augment, normalize
from topics.data.layout import Sample
from topics.datasets import IGNORE_INDEX
from topics.images import read_image, read_label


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

    def __getitem__(self, index: int) -> tuple[torch.Tensor, torch.Tensor]:
        image, label = self._load(index)
        if self.augmentation is not None:
            rng = np.random.default_rng((self.seed, self.step, self.epoch, index))
            image, label = augment(image, label, rng, self.augmentation, self.focus if self.focus.any() else None)
        return torch.from_numpy(normalize(image)), torch.from_numpy(label.astype(np.int64))


def focus_channels(labelled: Sequence[int]) -> list[int]:
    """Channels the training crop should contain: the task's labelled classes except background."""
    return [c for c in labelled if c not in (0, IGNORE_INDEX)]
