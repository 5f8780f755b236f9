"""The Mapillary Vistas v2.0 on-disk layout.

``{training,validation,testing}/images/{key}.jpg`` holds the images and
``{split}/v2.0/labels/{key}.png`` palette PNGs whose *indices* are label ids (positions in
``config_v2.0.json["labels"]``). Colours repeat in v2.0, so classes are never decoded from colour.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np
from PIL import Image

from topics.data.samples import Sample, pair_by_name
from topics.errors import DataError
from topics.files import atomic_write_text
from topics.label_tables import MAPILLARY_V2_LABELS

SPLIT_DIRS = {"train": "training", "val": "validation", "test": "testing"}
CONFIG_NAME = "config_v2.0.json"


def find_samples(root: Path, split: str, *, labels: bool = True) -> list[Sample]:
    check_config(root)
    split_dir = root / SPLIT_DIRS[split]
    image_dir = split_dir / "images"
    label_dir = split_dir / "v2.0" / "labels"
    if not image_dir.is_dir():
        raise DataError(f"{root}: missing {image_dir.relative_to(root)}/ (expected the Mapillary layout {SPLIT_DIRS[split]}/images/*.jpg)")
    images = {p.stem: p for p in image_dir.glob("*.jpg")}
    found: dict[str, Path] = {}
    if labels:
        if not label_dir.is_dir():
            raise DataError(f"{root}: missing {label_dir.relative_to(root)}/ with the v2.0 label PNGs")
        found = {p.stem: p for p in label_dir.glob("*.png")}
    return pair_by_name(images, found, image_dir, labels)


def check_config(root: Path) -> None:
    """The folder's ``config_v2.0.json`` must list the 124 v2.0 labels in the official order."""
    path = root / CONFIG_NAME
    if not path.is_file():
        raise DataError(f"{root}: missing {CONFIG_NAME} (the Mapillary Vistas v2.0 label list)")
    try:
        labels = json.loads(path.read_text(encoding="utf-8"))["labels"]
        names = [str(label["name"]) for label in labels]
    except (OSError, UnicodeDecodeError, json.JSONDecodeError, KeyError, TypeError) as exc:
        raise DataError(f"{path}: not a Mapillary config ({type(exc).__name__}: {exc})") from None
    expected = [label.name for label in MAPILLARY_V2_LABELS]
    if len(names) != len(expected):
        raise DataError(f"{path}: lists {len(names)} labels; Mapillary Vistas v2.0 has {len(expected)}")
    for index, (got, want) in enumerate(zip(names, expected)):
        if got != want:
            raise DataError(f"{path}: label {index} is {got!r}, expected {want!r} (v2.0 order)")


def write_config(root: Path) -> None:
    labels = [
        {"name": l.name, "readable": l.readable, "color": list(l.color), "instances": l.has_instances, "evaluate": l.evaluated}
        for l in MAPILLARY_V2_LABELS
    ]
    config = {"labels": labels, "version": "2.0", "mapping": "mvd20", "folder_structure": "{split}/{content}/{key:.{22}}.{ext}"}
    atomic_write_text(root / CONFIG_NAME, json.dumps(config, indent=1))


_PALETTE = [channel for label in MAPILLARY_V2_LABELS for channel in label.color]


def write_sample(root: Path, split: str, key: str, image: np.ndarray, label_ids: np.ndarray) -> None:
    """Write one image (JPEG, quality 95) and its palette label PNG, in place (see cityscapes.write_sample)."""
    image_dir = root / SPLIT_DIRS[split] / "images"
    label_dir = root / SPLIT_DIRS[split] / "v2.0" / "labels"
    image_dir.mkdir(parents=True, exist_ok=True)
    label_dir.mkdir(parents=True, exist_ok=True)
    ok, data = cv2.imencode(".jpg", cv2.cvtColor(image, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 95])
    if not ok:
        raise DataError(f"{image_dir / key}.jpg: JPEG encoding failed")
    data.tofile(image_dir / f"{key}.jpg")
    label = Image.fromarray(label_ids)
    label.putpalette(_PALETTE)  # turns the 8-bit map into a palette image, indices unchanged
    label.save(label_dir / f"{key}.png", format="PNG", compress_level=1)
