"""What ``topics-infer`` writes per image, and how output names are made safe.

Per input image NAME: ``NAME_labels.png`` (8-bit dataset label ids), ``NAME_color.png`` (the class
palette), ``NAME_overlay.jpg`` (the palette blended over the image), ``NAME_hierarchy.png`` (the
deepest confident taxonomy node) and ``NAME_confidence.png`` (a heat map of the confidence). Every part of NAME (the
input's stem, and its subfolders under ``--recursive``) keeps its letters and digits in any
script, ``.``, ``_`` and ``-``; anything else (spaces, punctuation, bytes that are not UTF-8)
becomes ``_``; a part is never empty and never starts with a dot; a name already taken in its
folder gets ``-2``, ``-3``... Every path is checked to stay inside the output folder, and every
file is written to a temporary name and renamed, so a crash leaves no half-written file.
"""

from __future__ import annotations

import re
from pathlib import Path, PurePosixPath

import cv2
import numpy as np

from topics.errors import DataError
from topics.files import atomic_path

_UNSAFE = re.compile(r"[^\w.-]")  # \w: letters and digits of any script, and _
OVERLAY_ALPHA = 0.5


def safe_part(text: str) -> str:
    """One path part made safe: see the module docstring."""
    return (_UNSAFE.sub("_", text).lstrip(".") or "image")[:120]


class OutputNames:
    """Hands out output locations under ``root``: ``claim(name)`` for an input named by a relative
    path (subfolders, then the stem) returns its folder (created) and a stem not yet taken there."""

    def __init__(self, root: Path) -> None:
        self.root = root
        self._taken: dict[Path, set[str]] = {root: {"summary"}}

    def claim(self, name: PurePosixPath) -> tuple[Path, str]:
        folder = self.root.joinpath(*(safe_part(part) for part in name.parts[:-1]))
        folder.mkdir(parents=True, exist_ok=True)
        taken = self._taken.setdefault(folder, set())
        stem = base = safe_part(name.name)
        k = 2
        while stem in taken:
            stem, k = f"{base}-{k}", k + 1
        taken.add(stem)
        return folder, stem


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


def write_label_ids(path: Path, label_ids: np.ndarray) -> None:
    """An 8-bit PNG of dataset label ids, written atomically."""
    _write(path, label_ids, [cv2.IMWRITE_PNG_COMPRESSION, 3])


PICTURE_FILES = {"color": "_color.png", "overlay": "_overlay.jpg", "hierarchy": "_hierarchy.png", "confidence": "_confidence.png"}


def write_outputs(out: Path, stem: str, label_ids: np.ndarray, pictures: dict[str, np.ndarray]) -> dict[str, str]:
    """Write one image's label ids and its RGB ``pictures`` (keys of ``PICTURE_FILES``); returns their names."""
    names = {"labels": f"{stem}_labels.png"} | {kind: stem + PICTURE_FILES[kind] for kind in pictures}
    write_label_ids(inside(out, names["labels"]), label_ids)
    for kind, picture in pictures.items():
        quality = [cv2.IMWRITE_JPEG_QUALITY, 90] if names[kind].endswith(".jpg") else [cv2.IMWRITE_PNG_COMPRESSION, 3]
        _write(inside(out, names[kind]), cv2.cvtColor(picture, cv2.COLOR_RGB2BGR), quality)
    return names
