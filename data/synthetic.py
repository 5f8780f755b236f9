"""The embedded default dataset: procedural street scenes written in the real on-disk formats.

Each split is rendered scene by scene (``topics.data.scene``) with a seed of its own,
``numpy.random.default_rng((seed, split, index))``, so a dataset is reproducible image by image
and independent of the number of worker processes. The Mapillary format renders the same scenes
with the Mapillary-only classes added (``mapillary_detail``); the Cityscapes format never draws them. The dataset is staged in a hidden sibling folder
and renamed into place when complete: an interrupted run never leaves a half-written dataset.
"""

from __future__ import annotations

import base64
import hashlib
import json
import logging
import os
import shutil
from collections.abc import Callable
from dataclasses import asdict, dataclass
from enum import Enum
from pathlib import Path

import numpy as np

from topics import __version__
from topics.data import cityscapes, mapillary, scene
from topics.data.worker_pool import map_in_workers
from topics.errors import ConfigError, DataError

log = logging.getLogger(__name__)

MANIFEST = "synthetic.json"
_SPLIT_ID = {"train": 0, "val": 1}


class DataFormat(str, Enum):
    CITYSCAPES = "cityscapes"
    MAPILLARY = "mapillary"


@dataclass(frozen=True, kw_only=True)
class SyntheticConfig:
    """What to generate. Sizes are height x width in pixels."""

    train: int = 300
    val: int = 100
    height: int = 256
    width: int = 512
    seed: int = 0
    format: DataFormat = DataFormat.CITYSCAPES

    def __post_init__(self) -> None:
        _check_range("train", self.train, 1, 1_000_000)
        _check_range("val", self.val, 0, 1_000_000)
        _check_range("height", self.height, 32, 4096)
        _check_range("width", self.width, 64, 8192)
        _check_range("seed", self.seed, 0, 2**63 - 1)
        object.__setattr__(self, "format", DataFormat(self.format))


def _check_range(name: str, value: int, low: int, high: int) -> None:
    if not low <= value <= high:
        raise ConfigError(f"{name} must be between {low} and {high}, got {value}")


@dataclass(frozen=True)
class _Job:
    staging: str
    split: str
    index: int
    count: int
    config: SyntheticConfig


def generate_synthetic(out: str | Path, config: SyntheticConfig, *, overwrite: bool = False, workers: int = 2,
                       on_progress: Callable[[int], None] | None = None) -> Path:
    """Render ``config`` into ``out`` (created; replaced only with ``overwrite``). Returns ``out``."""
    out = Path(out)
    if out.exists() and not overwrite and not (out.is_dir() and not any(out.iterdir())):
        raise DataError(f"{out}: already exists and is not empty; pass --overwrite to replace it")
    try:
        out.parent.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        raise DataError(f"{out.parent}: cannot create the output's parent folder ({exc.strerror})") from None
    for stale in (*out.parent.glob(f".{out.name}.partial-*"), *out.parent.glob(f".{out.name}.old-*")):
        shutil.rmtree(stale, ignore_errors=True)  # left by a generation that was killed
    staging = out.parent / f".{out.name}.partial-{os.getpid()}"
    staging.mkdir()
    try:
        if config.format is DataFormat.MAPILLARY:
            mapillary.write_config(staging)
        jobs = [_Job(str(staging), split, i, n, config) for split, n in (("train", config.train), ("val", config.val)) for i in range(n)]
        _run_jobs(jobs, workers, on_progress)
        manifest = {"generator": "topics.data.synthetic", "version": __version__, **asdict(config), "format": config.format.value}
        (staging / MANIFEST).write_text(json.dumps(manifest, indent=1), encoding="utf-8")
        _publish(staging, out)
    finally:
        shutil.rmtree(staging, ignore_errors=True)
    return out


def _run_jobs(jobs: list[_Job], workers: int, on_progress: Callable[[int], None] | None) -> None:
    if workers <= 1:
        for job in jobs:
            _render_and_write(job)
            if on_progress:
                on_progress(1)
        return
    # every job seeds its own generator, so results do not depend on the workers
    for _ in map_in_workers(_render_and_write, jobs, workers):
        if on_progress:
            on_progress(1)


def _publish(staging: Path, out: Path) -> None:
    """Swap the finished staging folder in; an old dataset is removed only after the swap."""
    old = out.parent / f".{out.name}.old-{os.getpid()}"
    if out.exists():
        out.rename(old)
    staging.rename(out)
    shutil.rmtree(old, ignore_errors=True)


def _render_and_write(job: _Job) -> None:
    cfg = job.config
    rng = np.random.default_rng((cfg.seed, _SPLIT_ID[job.split], job.index))
    frame = scene.render_scene(rng, cfg.height, cfg.width, mapillary_detail=cfg.format is DataFormat.MAPILLARY)
    root = Path(job.staging)
    if cfg.format is DataFormat.CITYSCAPES:
        city, seq = city_of(job.split, job.index, job.count)
        name = cityscapes.sample_name(city, seq, 19)
        cityscapes.write_sample(root, job.split, city, name, frame.image, frame.cityscapes_ids, frame.instance_ids, list(frame.polygons))
    else:
        mapillary.write_sample(root, job.split, mapillary_key(cfg.seed, job.split, job.index), frame.image, frame.mapillary_ids)


def city_of(split: str, index: int, count: int) -> tuple[str, int]:
    """(city, sequence number): images are spread over up to 6 train or 3 val cities in blocks."""
    cities = cityscapes.TRAIN_CITIES[:6] if split == "train" else cityscapes.VAL_CITIES
    per_city = -(-count // min(len(cities), count))
    return cities[index // per_city], index % per_city


def mapillary_key(seed: int, split: str, index: int) -> str:
    """A 22-character key like Mapillary's, derived from the seed so that names are reproducible."""
    digest = hashlib.blake2b(f"{seed}/{split}/{index}".encode(), digest_size=18).digest()
    return base64.urlsafe_b64encode(digest).decode()[:22]
