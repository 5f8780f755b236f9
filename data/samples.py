"""One dataset sample (an image and its label map) and pairing images with labels by name."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

from topics.errors import DataError


@dataclass(frozen=True)
class Sample:
    """One image and its label map (None for splits without usable labels, such as test)."""

    name: str
    image: Path
    label: Path | None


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
