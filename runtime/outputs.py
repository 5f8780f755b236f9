"""What ``topics-infer`` writes per image, and how output names are made safe.

Per input image NAME: ``NAME_labels.png`` (8-bit dataset label ids), ``NAME_color.png`` (the class
palette) and ``NAME_overlay.jpg`` (the palette blended over the image). NAME is the input's file
stem reduced to letters, digits, ``.``, ``_`` and ``-`` (anything else, including bytes that are
not UTF-8, becomes ``_``), never empty and never starting with a dot; repeated names get ``-2``,
``-3``... Every path is checked to stay inside the output folder, and every file is written to a
temporary name and renamed, so a crash leaves no half-written file.
"""

from __future__ import annotations

import re
from pathlib import Path

import cv2
import numpy as np

from topics.errors import DataError
from topics.files import atomic_path

_UNSAFE = re.compile(r"[^A-Za-z0-9._-]")
OVERLAY_ALPHA = 0.5


def safe_stem(path: Path, taken: set[str]) -> str:
    """A file-name stem that is safe in any folder and not yet in ``taken`` (which it joins)."""
    stem = _UNSAFE.sub("_", path.stem).lstrip(".") or "image"
    stem = stem[:120]
    name, k = stem, 2
    while name in taken:
        name, k = f"{stem}-{k}", k + 1
    taken.add(name)
    return name


def inside(out: Path, name: str) -> Path:
    """``out / name``, refusing anything that would resolve outside ``out``."""
    target = (out / name).resolve()
    if target.parent != out.resolve():
        raise DataError(f"{name!r}: output name would leave the output folder {out}")
    return target


def _write(path: Path, array: np.ndarray, params: list[int]) -> None:
    ok, data = cv2.imencode(path.suffix, array, params)
    if not ok:
        raise DataError(f"{path}: encoding failed")
    with atomic_path(path) as tmp:
        data.tofile(tmp)


def write_outputs(out: Path, stem: str, label_ids: np.ndarray, color: np.ndarray, overlay: np.ndarray) -> dict[str, str]:
    """Write the three files of one image (label ids; RGB colour and overlay images); returns their names."""
    names = {"labels": f"{stem}_labels.png", "color": f"{stem}_color.png", "overlay": f"{stem}_overlay.jpg"}
    _write(inside(out, names["labels"]), label_ids, [cv2.IMWRITE_PNG_COMPRESSION, 3])
    _write(inside(out, names["color"]), cv2.cvtColor(color, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_PNG_COMPRESSION, 3])
    _write(inside(out, names["overlay"]), cv2.cvtColor(overlay, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, 90])
    return names
