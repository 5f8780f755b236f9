"""Finding image/label pairs in a dataset folder, whatever its on-disk format, and telling which
format (Cityscapes or Mapillary Vistas v2.0) a folder has."""

from __future__ import annotations

from pathlib import Path

from topics.data import cityscapes, mapillary
from topics.data.samples import Sample
from topics.errors import DataError

SPLITS = ("train", "val", "test")


def find_samples(root: str | Path, dataset: str, split: str, *, labels: bool = True) -> list[Sample]:
    """All samples of ``split`` under ``root``, sorted by name; ``DataError`` names what is missing."""
    if split not in SPLITS:
        raise DataError(f"unknown split {split!r}; choose one of: {', '.join(SPLITS)}")
    root = Path(root)
    if not root.is_dir():
        raise DataError(f"{root}: data directory does not exist")
    finder = {"cityscapes": cityscapes.find_samples, "mapillary": mapillary.find_samples}.get(dataset)
    if finder is None:
        raise DataError(f"unknown dataset {dataset!r}; choose cityscapes or mapillary")
    samples = finder(root, split, labels=labels)
    if not samples:
        raise DataError(f"{root}: no {split} images found for the {dataset} layout")
    return samples



def detect_dataset(root: str | Path) -> str | None:
    """The layout of the folder ``root``: "cityscapes" when it holds ``leftImg8bit/``, else
    "mapillary" when it holds ``config_v2.0.json``, else None (no dataset layout)."""
    root = Path(root)
    if (root / cityscapes.IMAGE_DIR).is_dir():
        return "cityscapes"
    if (root / mapillary.CONFIG_NAME).is_file():
        return "mapillary"
    return None
