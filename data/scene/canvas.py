"""Canvas: region codes, label table and polygons; and ``_DrawFn``, the draw call of one depth-sorted
object."""

from __future__ import annotations

from typing import Callable, Sequence

import cv2
import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.geometry import Polygon, _to_int
from topics.data.scene.labels import INSTANCE_CLASS_IDS, SceneLabel
from topics.data.scene.palette import Colour


class _Canvas:
    """Drawing target of one scene: a uint16 region-code map plus its code table.

    Each code maps to (Cityscapes id, Mapillary id, instance id, texture,
    colour). Everything drawn goes through :meth:`fill`, so the labels and the
    image are derived from the same rasterisation.
    """

    def __init__(self, height: int, width: int, background: SceneLabel, colour: Colour, texture: int):
        """Start with every pixel in the background region (code 0), recorded as a full-frame polygon."""
        self.codes = np.zeros((height, width), np.uint16)
        self.entries: list[tuple[int, int, int, int, Colour]] = []
        self.polygons: list[tuple[str, np.ndarray]] = []
        self.shadows: list[tuple[Polygon, float]] = []
        self._lookup: dict[tuple, int] = {}
        self._next_instance: dict[int, int] = {}
        self._code(background, colour, texture, None)
        frame = np.array([[0, 0], [width - 1, 0], [width - 1, height - 1], [0, height - 1]], float)
        self.record(background, frame)

    def new_instance(self, label: SceneLabel) -> int | None:
        """Next Cityscapes instance id (id*1000+k, k counted per class from 0); None for a class
        without instances (Mapillary-only objects filed under e.g. dynamic keep the class id)."""
        if label.cs_id not in INSTANCE_CLASS_IDS:
            return None
        k = self._next_instance.get(label.cs_id, 0)
        self._next_instance[label.cs_id] = k + 1
        return label.cs_id * 1000 + k

    def _code(self, label: SceneLabel, colour: Colour, texture: int, instance: int | None) -> int:
        """Code of a (labels, texture, colour) region, registering it on first use."""
        inst = label.cs_id if instance is None else instance
        key = (label.cs_id, label.mp_id, inst, texture, tuple(round(c, 1) for c in colour))
        code = self._lookup.get(key)
        if code is None:
            code = len(self.entries)
            self.entries.append((label.cs_id, label.mp_id, inst, texture, key[4]))
            self._lookup[key] = code
        return code

    def fill(self, polys: Sequence[Polygon], label: SceneLabel, colour: Colour, texture: int,
             instance: int | None = None, record: bool = False) -> None:
        """Fill polygons with one region; optionally record them for the JSON."""
        polys = [p for p in polys if len(p) >= 3]
        if not polys:
            return
        code = self._code(label, colour, texture, instance)
        cv2.fillPoly(self.codes, [_to_int(p) for p in polys], code)
        if record:
            for poly in polys:
                self.record(label, poly)

    def record(self, label: SceneLabel, poly: Polygon) -> None:
        """Add a polygon to the Cityscapes polygon list without drawing it."""
        if len(poly) >= 3:
            self.polygons.append((label.name, _to_int(poly)))

    def label_maps(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cityscapes, Mapillary and instance maps from the code map.

        Instances that ended up with no visible pixel are dropped and the rest
        renumbered, so k runs 0, 1, 2, ... per class in drawing order.
        """
        table = np.array([e[:3] for e in self.entries], np.int64)
        used = np.bincount(self.codes.ravel(), minlength=len(table)) > 0
        visible = np.unique(table[used & (table[:, 2] >= 1000), 2])
        renumbered = {}
        for inst in visible:  # sorted, so creation order within each class
            cls = int(inst) // 1000
            renumbered[int(inst)] = cls * 1000 + sum(1 for v in renumbered if v // 1000 == cls)
        inst_col = np.array([renumbered.get(int(v), v) for v in table[:, 2]], np.uint16)
        codes = self.codes.astype(np.intp)
        cs = np.take(table[:, 0].astype(np.uint8), codes)
        mp = np.take(table[:, 1].astype(np.uint8), codes)
        return cs, mp, np.take(inst_col, codes)


_DrawFn = Callable[[_Canvas, _Camera, np.random.Generator], None]
