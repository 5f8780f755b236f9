"""The Cityscapes on-disk layout (cityscapesScripts naming).

``leftImg8bit/{split}/{city}/{city}_{seq:06d}_{frame:06d}_leftImg8bit.png`` holds the RGB image and
``gtFine/{split}/{city}/{same}_gtFine_labelIds.png`` the raw label ids. A real download also holds
``_color.png``, ``_instanceIds.png``, ``_polygons.json`` and ``_labelTrainIds.png`` (when generated);
they are tolerated and not read.
"""

from __future__ import annotations

import json
from pathlib import Path

import cv2
import numpy as np

from topics.data.samples import Sample, pair_by_name
from topics.errors import DataError
from topics.label_tables import CITYSCAPES_LABELS

IMAGE_DIR = "leftImg8bit"
"""The top-level folder of the RGB images; its presence marks a folder as Cityscapes."""
IMAGE_SUFFIX = "_leftImg8bit.png"
LABEL_SUFFIX = "_gtFine_labelIds.png"
TRAIN_CITIES = ("aachen", "bochum", "bremen", "cologne", "darmstadt", "dusseldorf", "erfurt", "hamburg", "hanover",
                "jena", "krefeld", "monchengladbach", "strasbourg", "stuttgart", "tubingen", "ulm", "weimar", "zurich")
VAL_CITIES = ("frankfurt", "lindau", "munster")
TEST_CITIES = ("berlin", "bielefeld", "bonn", "leverkusen", "mainz", "munich")


def find_samples(root: Path, split: str, *, labels: bool = True) -> list[Sample]:
    image_dir = root / IMAGE_DIR / split
    label_dir = root / "gtFine" / split
    if not image_dir.is_dir():
        raise DataError(f"{root}: missing {image_dir.relative_to(root)}/ (expected the Cityscapes layout leftImg8bit/{split}/CITY/)")
    images = {p.name[: -len(IMAGE_SUFFIX)]: p for p in image_dir.glob(f"*/*{IMAGE_SUFFIX}")}
    found: dict[str, Path] = {}
    if labels:
        if not label_dir.is_dir():
            raise DataError(f"{root}: missing {label_dir.relative_to(root)}/ with the *{LABEL_SUFFIX} label maps")
        found = {p.name[: -len(LABEL_SUFFIX)]: p for p in label_dir.glob(f"*/*{LABEL_SUFFIX}")}
    return pair_by_name(images, found, image_dir, labels)


def sample_name(city: str, seq: int, frame: int) -> str:
    return f"{city}_{seq:06d}_{frame:06d}"


_COLORS = np.zeros((256, 3), dtype=np.uint8)
for _label in CITYSCAPES_LABELS:
    if _label.id >= 0:
        _COLORS[_label.id] = _label.color


def write_sample(root: Path, split: str, city: str, name: str, image: np.ndarray, label_ids: np.ndarray,
                 instance_ids: np.ndarray, polygons: list[tuple[str, np.ndarray]]) -> None:
    """Write one sample with every gtFine file a real download has (labelIds, color, instanceIds, polygons).

    Files are written in place: the synthetic generator stages the whole dataset and renames it.
    """
    image_dir = root / IMAGE_DIR / split / city
    label_dir = root / "gtFine" / split / city
    image_dir.mkdir(parents=True, exist_ok=True)
    label_dir.mkdir(parents=True, exist_ok=True)
    color = cv2.cvtColor(_COLORS[label_ids], cv2.COLOR_RGB2BGRA)
    _write_png(image_dir / f"{name}{IMAGE_SUFFIX}", cv2.cvtColor(image, cv2.COLOR_RGB2BGR))
    _write_png(label_dir / f"{name}{LABEL_SUFFIX}", label_ids)
    _write_png(label_dir / f"{name}_gtFine_color.png", color)
    _write_png(label_dir / f"{name}_gtFine_instanceIds.png", instance_ids.astype(np.uint16))
    height, width = label_ids.shape
    objects = []
    for label, points in polygons:
        clipped = clip_polygon(points, width, height)
        if len(clipped) >= 3:
            objects.append({"label": label, "polygon": clipped.tolist()})
    polygons_json = json.dumps({"imgHeight": height, "imgWidth": width, "objects": objects})
    (label_dir / f"{name}_gtFine_polygons.json").write_text(polygons_json, encoding="utf-8")


def clip_polygon(points: np.ndarray, width: int, height: int) -> np.ndarray:
    """Clip a polygon (N, 2) x,y to the image rectangle (Sutherland-Hodgman); int32 (M, 2).

    Rendered shapes may extend far outside the image; annotation files keep in-image coordinates.
    """
    poly = np.asarray(points, dtype=np.float64)
    for axis, limit, keep_below in ((0, 0.0, False), (0, width - 1.0, True), (1, 0.0, False), (1, height - 1.0, True)):
        if len(poly) == 0:
            break
        inside = poly[:, axis] <= limit if keep_below else poly[:, axis] >= limit
        out = []
        for i in range(len(poly)):
            cur, nxt = poly[i], poly[(i + 1) % len(poly)]
            cur_in, nxt_in = inside[i], inside[(i + 1) % len(poly)]
            if cur_in:
                out.append(cur)
            if cur_in != nxt_in:
                t = (limit - cur[axis]) / (nxt[axis] - cur[axis])
                out.append(cur + t * (nxt - cur))
        poly = np.array(out).reshape(-1, 2)
    return np.rint(poly).astype(np.int32)


def _write_png(path: Path, array: np.ndarray) -> None:
    ok, data = cv2.imencode(".png", array, [cv2.IMWRITE_PNG_COMPRESSION, 1])
    if not ok:
        raise DataError(f"{path}: PNG encoding failed")
    data.tofile(path)
