"""Finding image/label pairs in a dataset folder, whatever its on-disk format."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from topics.errors import DataError

SPLITS = ("train", "val", "test")


@dataclass(frozen=True)
class Sample:
    """One image and its label map (None for splits without usable labels, such as test)."""

    name: str
    image: Path
    label: Path | None


def find_samples(root: str | Path, dataset: str, split: str, *, labels: bool = True) -> list[Sample]:
    """All samples of ``split`` under ``root``, sorted by name; ``DataError`` names what is missing."""
    from topics.data import cityscapes, mapillary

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


def pair_by_name(images: dict[str, Path], labels: dict[str, Path], split_dir: Path, need_labels: bool) -> list[Sample]:
    """Join images and labels by sample name; a missing partner on either side is an error."""
    if need_labels:
        orphan_images = sorted(set(images) - set(labels))
        if orphan_images:
            raise DataError(f"{images[orphan_images[0]]}: image has no label file ({len(orphan_images)} such images in {split_dir})")
        orphan_labels = sorted(set(labels) - set(images))
        if orphan_labels:
            raise DataError(f"{labels[orphan_labels[0]]}: label file has no image ({len(orphan_labels)} such labels in {split_dir})")
    return [Sample(name, images[name], labels.get(name) if need_labels else None) for name in sorted(images)]
