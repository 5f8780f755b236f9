"""Per-image label statistics of a split: which ids each image holds, and how many pixels.

Building the index decodes every image and label once, so corrupt files, images without labels,
size mismatches and unknown label ids are reported before any training starts. The result can be
cached (keyed by file names, sizes and modification times) because real datasets take a while.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from topics.data.layout import find_samples
from topics.data.samples import Sample
from topics.data.worker_pool import map_in_workers
from topics.errors import DataError
from topics.files import atomic_path
from topics.images import image_size, read_image, read_label
from topics.label_specs import DatasetSpec, get_dataset


@dataclass(frozen=True)
class LabelIndex:
    """``counts[i, v]`` = pixels of label id v in sample i; ``sizes[i]`` = (height, width)."""

    samples: tuple[Sample, ...]
    counts: np.ndarray
    sizes: np.ndarray

    @property
    def presence(self) -> np.ndarray:
        """(N, 256) bool: sample i contains id v."""
        return self.counts > 0

    def __len__(self) -> int:
        return len(self.samples)


def build_label_index(root: str | Path, dataset: str, split: str, *, workers: int = 2, cache_dir: Path | None = None,
                      on_progress: Callable[[int], None] | None = None) -> LabelIndex:
    """Index ``split`` of the dataset at ``root``; ``DataError`` names the first bad file."""
    spec = get_dataset(dataset)
    samples = tuple(find_samples(root, dataset, split))
    cache = _cache_path(cache_dir, samples) if cache_dir else None
    if cache and cache.is_file():
        with np.load(cache) as stored:
            return LabelIndex(samples, stored["counts"], stored["sizes"])
    jobs = [(s, spec) for s in samples]
    if workers > 1 and len(jobs) > 16:
        rows = [_progress(row, on_progress) for row in map_in_workers(_index_one, jobs, workers)]
    else:
        rows = [_progress(_index_one(job), on_progress) for job in jobs]
    index = LabelIndex(samples, np.stack([r[0] for r in rows]), np.array([r[1] for r in rows], dtype=np.int64))
    if cache:
        cache.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(cache) as tmp:
            np.savez(tmp, counts=index.counts, sizes=index.sizes)
    return index


def _progress(row, on_progress):
    if on_progress:
        on_progress(1)
    return row


def _index_one(job: tuple[Sample, DatasetSpec]) -> tuple[np.ndarray, tuple[int, int]]:
    sample, spec = job
    label = read_label(sample.label)
    height, width = image_size(sample.image)
    if (height, width) != label.shape:
        raise DataError(f"{sample.label}: label is {label.shape[1]}x{label.shape[0]} but its image is {width}x{height}")
    read_image(sample.image)  # decode fully: a truncated image should fail now, not mid-training
    counts = np.bincount(label.ravel(), minlength=256).astype(np.int64)
    check_known_ids(counts, spec, sample.label)
    return counts, (height, width)


def check_known_ids(counts: np.ndarray, spec: DatasetSpec, where: Path | str) -> None:
    """Every id present in a label map must be one of the dataset's label ids."""
    present = np.flatnonzero(counts)
    unknown = [int(v) for v in present if int(v) not in spec.pixel_ids]
    if unknown:
        raise DataError(f"{where}: label id {unknown[0]} is not a {spec.name} label id (unknown ids: {unknown[:8]})")


def _cache_path(cache_dir: Path, samples: tuple[Sample, ...]) -> Path:
    """Cache file named by a hash of every file's path, size and mtime (any change rebuilds it)."""
    digest = hashlib.sha256()
    for s in samples:
        for path in (s.image, s.label):
            st = path.stat()
            digest.update(json.dumps([str(path.resolve()), st.st_size, st.st_mtime_ns]).encode())
    return Path(cache_dir) / f"label-index-{digest.hexdigest()[:20]}.npz"
