"""Procedural street-scene renderer with Cityscapes and Mapillary Vistas labels.

``render_scene`` draws one synthetic driving scene in memory: an RGB image, a
Cityscapes labelId map, a Mapillary Vistas v2.0 label-index map for the same
pixels, a Cityscapes-style instance map and the Cityscapes polygons in drawing
order. Only numpy, OpenCV and the standard library are used.

How it works:

* A pinhole camera looks down a straight street. Every part of the scene is
  placed in metres and projected, so sizes shrink with depth and all geometry
  scales with the image size.
* Shapes are drawn far-to-near (painter's order) into a single *region-code*
  map. Each code stands for (Cityscapes id, Mapillary id, instance id, base
  colour, texture family), so labels and image can never disagree and each
  shape costs one ``cv2.fillPoly`` call.
* The image is composed at the end from the code table: base colour, texture
  noise per texture family, then per-image nuisance (illumination, white
  balance, haze, cast shadows, blur, sensor noise).
* Siblings (e.g. car/truck/bus) share one colour palette and texture model and
  differ by shape, size, parts and context; different parent categories use
  different colour/texture families. A colour-only classifier therefore
  separates parents far better than leaves, while shape and position still
  identify the leaves.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, replace
from statistics import NormalDist
from types import MappingProxyType
from typing import Callable, Sequence

import cv2
import numpy as np

__all__ = ["Scene", "SceneLabel", "render_scene", "INSTANCE_CLASS_IDS"]

Colour = tuple[float, float, float]
Polygon = np.ndarray  # (N, 2) float image coordinates (x, y)


# --------------------------------------------------------------------------
# Label constants
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class SceneLabel:
    """A drawable label: Cityscapes name and id plus the Mapillary v2.0 index."""

    name: str
    cs_id: int
    mp_id: int


UNLABELED = SceneLabel("unlabeled", 0, 123)
EGO_VEHICLE = SceneLabel("ego vehicle", 1, 120)
RECTIFICATION_BORDER = SceneLabel("rectification border", 2, 123)
STATIC = SceneLabel("static", 4, 122)
ROAD = SceneLabel("road", 7, 21)
LANE_DASHED = SceneLabel("road", 7, 35)
LANE_SOLID = SceneLabel("road", 7, 36)
CROSSWALK = SceneLabel("road", 7, 45)
SIDEWALK = SceneLabel("sidewalk", 8, 24)
CURB = SceneLabel("sidewalk", 8, 4)
PARKING = SceneLabel("parking", 9, 17)
RAIL_TRACK = SceneLabel("rail track", 10, 20)
BUILDING = SceneLabel("building", 11, 27)
WALL = SceneLabel("wall", 12, 12)
FENCE = SceneLabel("fence", 13, 5)
GUARD_RAIL = SceneLabel("guard rail", 14, 6)
POLE = SceneLabel("pole", 17, 85)
TRAFFIC_LIGHT = SceneLabel("traffic light", 19, 90)
SIGN_FRONT = SceneLabel("traffic sign", 20, 100)
SIGN_BACK = SceneLabel("traffic sign", 20, 97)
VEGETATION = SceneLabel("vegetation", 21, 64)
TERRAIN = SceneLabel("terrain", 22, 63)
SKY = SceneLabel("sky", 23, 61)
PERSON = SceneLabel("person", 24, 30)
BICYCLIST = SceneLabel("rider", 25, 32)
MOTORCYCLIST = SceneLabel("rider", 25, 33)
CAR = SceneLabel("car", 26, 108)
TRUCK = SceneLabel("truck", 27, 114)
BUS = SceneLabel("bus", 28, 107)
CARAVAN = SceneLabel("caravan", 29, 109)
TRAILER = SceneLabel("trailer", 30, 113)
TRAIN = SceneLabel("train", 31, 111)
MOTORCYCLE = SceneLabel("motorcycle", 32, 110)
BICYCLE = SceneLabel("bicycle", 33, 105)

#: Cityscapes ids whose pixels get ``id * 1000 + k`` in the instance map.
INSTANCE_CLASS_IDS = frozenset(range(24, 34))

# --------------------------------------------------------------------------
# Appearance families (RGB). Siblings share a family; parents differ.
# --------------------------------------------------------------------------

#: Sky styles as (colour at the top, colour at the horizon) and their odds.
SKY_STYLES = (
    ((62, 120, 202), (166, 194, 226)),  # clear
    ((160, 168, 180), (204, 207, 212)),  # overcast
    ((70, 64, 116), (226, 150, 104)),  # dusk: warm horizon, like facades
)
SKY_STYLE_PROBS = (0.55, 0.3, 0.15)

#: Flat family: road asphalt; sidewalks add a shift smaller than the noise.
FLAT_COLOURS = ((92, 90, 96), (80, 80, 85), (104, 101, 98), (88, 86, 80), (72, 74, 80))
SIDEWALK_SHIFT = (4.0, 10.0)
LANE_PAINT = ((224, 224, 218), (216, 186, 70))

#: Construction family shared by buildings, walls and fences.
CONSTRUCTION_COLOURS = (
    (196, 180, 152), (178, 160, 130), (160, 94, 72), (136, 82, 66), (206, 196, 178),
    (156, 140, 120), (178, 150, 118), (132, 118, 104), (192, 170, 160), (142, 120, 96),
)
WINDOW_COLOURS = ((44, 54, 68), (60, 72, 88), (84, 96, 112), (122, 128, 132))

#: Nature family: vegetation is darker and leafy, terrain lighter and grainy.
VEGETATION_COLOURS = ((58, 84, 34), (72, 100, 40), (48, 70, 30), (86, 110, 48), (62, 90, 52))
TERRAIN_COLOURS = ((116, 126, 66), (132, 130, 78), (104, 114, 60), (140, 126, 88), (98, 118, 58))
TRUNK_COLOURS = ((86, 72, 58), (70, 60, 50), (104, 90, 72))

#: Human family shared by persons and riders.
CLOTHING_COLOURS = (
    (40, 40, 46), (52, 60, 96), (74, 92, 132), (142, 40, 46), (166, 146, 112), (96, 60, 122),
    (40, 110, 112), (196, 112, 52), (176, 150, 62), (112, 36, 58), (92, 78, 52), (196, 196, 190),
)
SKIN_COLOURS = ((214, 170, 140), (182, 132, 102), (122, 86, 64), (232, 194, 168))
HAIR_COLOURS = ((40, 30, 24), (92, 62, 32), (162, 132, 82), (22, 22, 22))

#: Vehicle family: ONE body palette and part colours for every vehicle class.
VEHICLE_COLOURS = (
    (228, 230, 236), (170, 178, 194), (30, 32, 40), (64, 72, 96), (28, 46, 104), (56, 96, 176),
    (168, 24, 30), (34, 84, 64), (214, 186, 36), (226, 118, 30), (128, 20, 44), (110, 150, 190),
)
VEHICLE_GLASS = (40, 48, 58)
TYRE_COLOUR = (24, 24, 26)
HUB_COLOUR = (104, 106, 110)
REAR_LIGHT = (196, 28, 28)
HEAD_LIGHT = (232, 232, 210)
PLATE_COLOUR = (222, 222, 212)

#: Object family: grey metal plus small distinguishing parts.
METAL_COLOURS = ((130, 134, 140), (106, 110, 116), (150, 152, 156), (84, 88, 92))
LIGHT_HOUSING_COLOURS = ((36, 38, 40), (58, 60, 58), (188, 158, 42))
LAMP_ON_COLOURS = ((242, 44, 32), (250, 182, 32), (42, 222, 112))
LAMP_OFF = (60, 56, 50)
SIGN_FRONT_COLOURS = ((202, 30, 38), (32, 72, 172), (236, 236, 236), (240, 202, 42))
STATIC_COLOURS = ((54, 78, 60), (70, 70, 74), (110, 86, 60))
EGO_HOOD_COLOURS = ((28, 30, 34), (60, 62, 70), (96, 30, 30), (180, 182, 186))
UNLABELED_COLOURS = ((60, 56, 52), (44, 42, 40), (78, 74, 70))

# --------------------------------------------------------------------------
# Texture families
# --------------------------------------------------------------------------

TEX_PAINT, TEX_ASPHALT, TEX_PLASTER, TEX_FOLIAGE, TEX_GRASS = 0, 1, 2, 3, 4
TEX_METAL, TEX_FABRIC, TEX_SKY, TEX_GLASS, TEX_BARK = 5, 6, 7, 8, 9


def _frozen(values: Sequence, dtype: type = np.float32) -> np.ndarray:
    """Return a read-only array so module constants cannot be mutated."""
    array = np.array(values, dtype=dtype)
    array.setflags(write=False)
    return array


def _gaussian_quantiles() -> np.ndarray:
    """Unit-variance standard-normal quantiles at the 256 byte midpoints (noise lookup table)."""
    values = np.array([NormalDist().inv_cdf((i + 0.5) / 256) for i in range(256)], np.float32)
    return _frozen(values / values.std())


GAUSSIAN_QUANTILES = _gaussian_quantiles()

#: Per texture: luminance noise amplitude for (fine, mid, coarse) noise fields.
TEXTURE_AMPLITUDES = _frozen([
    (2.0, 1.5, 4.0), (9.0, 4.0, 6.0), (5.0, 4.0, 10.0), (7.0, 22.0, 10.0), (12.0, 5.0, 9.0),
    (3.0, 2.0, 4.0), (5.0, 3.0, 2.0), (1.0, 0.0, 3.0), (2.0, 2.0, 9.0), (9.0, 6.0, 3.0),
])
#: Per texture: RGB tint of that noise (foliage varies mostly in green).
TEXTURE_TINTS = _frozen([
    (1, 1, 1), (1, 1, 1), (1.0, 0.95, 0.9), (0.7, 1.0, 0.45), (0.9, 1.0, 0.6),
    (1, 1, 1), (1, 1, 1), (0.9, 0.95, 1.0), (1.0, 1.0, 1.1), (1.0, 0.9, 0.8),
])
#: Per texture: 1 for ground surfaces (asphalt, grass), the only ones that receive cast shadows.
SHADOW_RECEIVERS = _frozen([0, 1, 0, 0, 1, 0, 0, 0, 0, 0])

# --------------------------------------------------------------------------
# Presence probabilities and sizes
# --------------------------------------------------------------------------

PRESENCE = MappingProxyType({
    "buildings_per_side": 0.8, "cross_facade": 0.25, "distant_band": 0.85,
    "verge_per_side": 0.25, "wall_per_side": 0.33, "fence_per_side": 0.33,
    "hedge_per_side": 0.2, "guard_rail": 0.06, "parking_per_side": 0.08,
    "rails": 0.1, "train_on_rails": 0.8, "crosswalk": 0.3, "trees_per_side": 0.6,
    "poles": 0.75, "statics": 0.15, "persons": 0.62, "riders": 0.3,
    "parked_bicycles": 0.3, "parked_motorcycles": 0.08, "cars": 0.96,
    "truck": 0.15, "bus": 0.13, "caravan": 0.03, "trailer": 0.03,
    "ego_vehicle": 0.3, "rectification_border": 0.15, "unlabeled_clutter": 0.25,
    "building_shadow": 0.35, "sidewalk_joints": 0.5, "two_way": 0.6, "tree_pits_per_side": 0.3,
})
#: Odds of what a pole carries.
POLE_KINDS = ("sign", "light", "lamp")
POLE_KIND_PROBS = (0.4, 0.42, 0.18)
#: Vehicle box sizes in metres: (length range, width range, height range).
VEHICLE_SIZES = MappingProxyType({
    "car": ((3.8, 4.9), (1.7, 1.95), (1.4, 1.65)),
    "truck": ((6.0, 10.0), (2.3, 2.55), (3.0, 3.8)),
    "bus": ((10.0, 18.0), (2.45, 2.6), (3.0, 3.4)),
    "train": ((22.0, 45.0), (2.5, 2.7), (3.4, 3.9)),
    "caravan": ((5.0, 7.5), (2.2, 2.4), (2.5, 2.9)),
    "trailer": ((4.0, 8.0), (2.2, 2.5), (1.3, 3.2)),
})
VEHICLE_LABELS = MappingProxyType({
    "car": CAR, "truck": TRUCK, "bus": BUS, "train": TRAIN, "caravan": CARAVAN, "trailer": TRAILER,
})
SIDES = ((0, -1.0), (1, 1.0))  # (index, sign of X) for the left and right side
MIN_SIZE = 16  # smallest image side the renderer accepts
COORD_LIMIT = 1e6  # projected coordinates are clamped to +-this many pixels
SKY_BANDS = 32  # the sky gradient is drawn as this many horizontal bands


# --------------------------------------------------------------------------
# Public result
# --------------------------------------------------------------------------


@dataclass(frozen=True, eq=False)
class Scene:
    """One rendered scene; all maps are (H, W) and describe the same pixels."""

    image: np.ndarray  # (H, W, 3) uint8 RGB
    cityscapes_ids: np.ndarray  # (H, W) uint8 Cityscapes labelIds 0..33
    mapillary_ids: np.ndarray  # (H, W) uint8 Mapillary v2.0 label indices 0..123
    instance_ids: np.ndarray  # (H, W) uint16, id*1000+k for instance classes
    polygons: tuple  # ((cityscapes_name, (N, 2) int32 x,y points), ...) in drawing order


# --------------------------------------------------------------------------
# Camera and street layout
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Camera:
    """Pinhole camera at height ``cam_height`` looking along +Z, with a small roll."""

    height: int
    width: int
    focal: float
    cam_height: float
    horizon: float
    centre_x: float
    roll: float

    def project(self, x: np.ndarray, y: np.ndarray, z: np.ndarray) -> np.ndarray:
        """World points (X right, Y up, Z forward; metres) to image (x, y) pixels."""
        inv = self.focal / np.asarray(z, float)
        u = np.asarray(x, float) * inv
        v = (self.cam_height - np.asarray(y, float)) * inv
        cos_r, sin_r = math.cos(self.roll), math.sin(self.roll)
        out = np.empty(np.broadcast_shapes(u.shape, v.shape) + (2,))
        out[..., 0] = self.centre_x + cos_r * u - sin_r * v
        out[..., 1] = self.horizon + sin_r * u + cos_r * v
        return np.clip(out, -COORD_LIMIT, COORD_LIMIT, out=out)

    def depth_of_row(self, row: float) -> float:
        """Depth of the ground point seen at ``row`` (ignoring roll)."""
        return self.focal * self.cam_height / max(row - self.horizon, 1e-3)

    def metres_per_pixel(self, z: float) -> float:
        """Size in metres of one pixel at depth ``z``."""
        return z / self.focal


@dataclass(frozen=True)
class _Street:
    """Lateral layout of the street; distances are |X| in metres per side (left, right)."""

    road: tuple[float, float]  # road edge
    curb: tuple[float, float]  # curb (road edge plus an optional parking strip)
    walk: tuple[float, float]  # outer edge of the sidewalk (== curb when none)
    line: tuple[float, float]  # building line (outer edge of the terrain verge)
    lane_width: float
    n_lanes: int
    oncoming_lanes: int  # lanes counted from the left that carry oncoming traffic
    curb_height: float
    buildings: tuple[bool, bool]
    guard_rail: tuple[bool, bool]
    rail_x: float | None  # centre X of a tram track, if any
    crosswalk_z: float | None
    z_near: float  # nearest depth drawn (below the bottom image row)
    z_bottom: float  # depth seen at the bottom image row
    z_far: float  # depth of the far end of the street
    z_end: float  # where side buildings stop (a cross facade may close the street)


def _random_camera(rng: np.random.Generator, height: int, width: int) -> _Camera:
    """Random focal length, horizon, vanishing column, camera height and roll."""
    return _Camera(
        height=height,
        width=width,
        focal=width * rng.uniform(0.85, 1.15),
        cam_height=rng.uniform(1.3, 1.8),
        horizon=height * rng.uniform(0.36, 0.52),
        centre_x=width * rng.uniform(0.38, 0.62),
        roll=math.radians(rng.uniform(-2.0, 2.0)),
    )


def _random_side_widths(rng: np.random.Generator, road: tuple[float, float], guard_rail: bool) -> dict:
    """Per side parking, sidewalk and verge widths; one side may get a guard rail instead of a sidewalk."""
    rail_side = int(rng.integers(2)) if guard_rail else -1
    out = {"curb": [], "walk": [], "line": [], "rail": []}
    for side, _ in SIDES:
        guarded = side == rail_side
        parking = 2.3 if (not guarded and rng.random() < PRESENCE["parking_per_side"]) else 0.0
        curb = road[side] + parking
        walk = curb if guarded else curb + rng.uniform(1.8, 4.5)
        verge = rng.uniform(3.0, 8.0) if guarded else (
            rng.uniform(1.0, 4.0) if rng.random() < PRESENCE["verge_per_side"] else 0.0)
        for key, value in (("curb", curb), ("walk", walk), ("line", walk + verge), ("rail", guarded)):
            out[key].append(value)
    return out


def _random_street(rng: np.random.Generator, cam: _Camera) -> _Street:
    """Lanes, sidewalks, verges, buildings, tram track and crosswalk of one street."""
    lane_w = rng.uniform(2.9, 3.6)
    n_lanes = int(rng.integers(2, 5))
    ego = int(rng.integers(n_lanes))
    left = max(0.8, (ego + 0.5) * lane_w + rng.uniform(-0.5, 0.5))
    road = (left, max(0.8, n_lanes * lane_w - left))
    rails = rng.random() < PRESENCE["rails"]
    sides = _random_side_widths(rng, road, rng.random() < PRESENCE["guard_rail"])
    buildings = tuple(bool(rng.random() < PRESENCE["buildings_per_side"]) and not sides["rail"][s]
                      for s, _ in SIDES)
    z_bottom = cam.depth_of_row(cam.height)
    z_far = rng.uniform(250.0, 400.0)
    cross = rng.random() < PRESENCE["cross_facade"]
    oncoming = ego if rng.random() < PRESENCE["two_way"] else 0
    return _Street(
        road=road, curb=tuple(sides["curb"]), walk=tuple(sides["walk"]), line=tuple(sides["line"]),
        lane_width=lane_w, n_lanes=n_lanes, oncoming_lanes=oncoming,
        curb_height=rng.uniform(0.1, 0.16), buildings=buildings, guard_rail=tuple(sides["rail"]),
        rail_x=(-left + (rng.integers(n_lanes) + 0.5) * lane_w) if rails else None,
        crosswalk_z=rng.uniform(max(8.0, z_bottom), 30.0) if rng.random() < PRESENCE["crosswalk"] else None,
        z_near=0.6 * z_bottom, z_bottom=z_bottom, z_far=z_far,
        z_end=rng.uniform(60.0, 150.0) if cross else z_far,
    )


# --------------------------------------------------------------------------
# Canvas: region codes, label table and polygons
# --------------------------------------------------------------------------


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

    def new_instance(self, label: SceneLabel) -> int:
        """Next Cityscapes instance id (id*1000+k, k counted per class from 0)."""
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


def _to_int(poly: Polygon) -> np.ndarray:
    """Round float image points to int32 (projection already clamps them)."""
    return np.rint(poly).astype(np.int32)


# --------------------------------------------------------------------------
# Small helpers: random colours and geometry
# --------------------------------------------------------------------------


def _pick(rng: np.random.Generator, palette: Sequence[Colour]) -> Colour:
    """Random palette entry."""
    return tuple(float(c) for c in palette[int(rng.integers(len(palette)))])


def _jitter(rng: np.random.Generator, colour: Colour, amount: float = 8.0) -> Colour:
    """Colour with a random brightness factor and per-channel offset."""
    gain = rng.uniform(0.9, 1.1)
    offsets = rng.uniform(-amount, amount, 3)
    return tuple(min(255.0, max(0.0, c * gain + float(o))) for c, o in zip(colour, offsets))


def _scaled(colour: Colour, factor: float) -> Colour:
    """Colour multiplied by a shading factor."""
    return tuple(float(min(255.0, c * factor)) for c in colour)


def _log_uniform(rng: np.random.Generator, low: float, high: float) -> float:
    """Sample uniformly in log space (more near objects than far ones)."""
    return float(math.exp(rng.uniform(math.log(low), math.log(max(high, low * 1.001)))))


def _ground_quad(cam: _Camera, x0: float, x1: float, z0: float, z1: float, y: float = 0.0) -> Polygon:
    """Horizontal rectangle at height ``y``."""
    return cam.project([x0, x1, x1, x0], y, [z0, z0, z1, z1])


def _side_quads(cam: _Camera, x: float, z0, z1, y0, y1) -> np.ndarray:
    """Rectangles on the vertical plane X = x (arrays broadcast to (n,)); (n, 4, 2)."""
    z0, z1, y0, y1 = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (z0, z1, y0, y1)))
    zs = np.stack((z0, z1, z1, z0), axis=-1)
    ys = np.stack((y0, y0, y1, y1), axis=-1)
    return cam.project(x, ys, zs)


def _front_quads(cam: _Camera, z: float, x0, x1, y0, y1) -> np.ndarray:
    """Rectangles on the vertical plane Z = z (arrays broadcast to (n,)); (n, 4, 2)."""
    x0, x1, y0, y1 = np.broadcast_arrays(*(np.atleast_1d(np.asarray(v, float)) for v in (x0, x1, y0, y1)))
    xs = np.stack((x0, x1, x1, x0), axis=-1)
    ys = np.stack((y0, y0, y1, y1), axis=-1)
    return cam.project(xs, ys, z)


def _frontal(cam: _Camera, x: float, z: float, local: np.ndarray, direction: float = 1.0,
             base: float = 0.0) -> Polygon:
    """Project local (u, v) metres on the plane Z = z, u along ``direction``."""
    local = np.asarray(local, float)
    return cam.project(x + direction * local[:, 0], base + local[:, 1], z)


def _limb(p0: Sequence[float], p1: Sequence[float], width: float) -> np.ndarray:
    """Quad of the given width around the segment p0-p1 (local metres)."""
    p0, p1 = np.asarray(p0, float), np.asarray(p1, float)
    d = p1 - p0
    n = np.array([-d[1], d[0]]) / max(float(np.hypot(*d)), 1e-6) * (width / 2)
    return np.array([p0 + n, p1 + n, p1 - n, p0 - n])


def _circle(centre: Sequence[float], rx: float, ry: float | None = None, n: int = 14) -> np.ndarray:
    """Polygon approximating an ellipse (local metres)."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    return np.stack((centre[0] + rx * np.cos(t), centre[1] + (rx if ry is None else ry) * np.sin(t)), -1)


def _blob(rng: np.random.Generator, centre: Sequence[float], rx: float, ry: float, n: int = 16) -> np.ndarray:
    """Irregular ellipse with radial noise, for tree crowns and bushes."""
    t = np.linspace(0, 2 * np.pi, n, endpoint=False)
    r = 1.0 + rng.uniform(-0.18, 0.18, n)
    return np.stack((centre[0] + rx * r * np.cos(t), centre[1] + ry * r * np.sin(t)), -1)


def _outline(polys: Sequence[Polygon], height: int, width: int) -> Polygon | None:
    """Outer contour of the union of polygons, clipped to the image, for the JSON."""
    ints = [_to_int(p) for p in polys if len(p) >= 3]
    if not ints:
        return None
    pts = np.concatenate(ints)
    x0, y0 = np.maximum(pts.min(0), 0)
    x1, y1 = np.minimum(pts.max(0), [width - 1, height - 1])
    if x1 < x0 or y1 < y0:
        return None
    mask = np.zeros((y1 - y0 + 1, x1 - x0 + 1), np.uint8)
    cv2.fillPoly(mask, [p - [x0, y0] for p in ints], 1)
    contours, _ = cv2.findContours(mask, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    if not contours:
        return None
    best = max(contours, key=lambda c: (cv2.contourArea(c), len(c)))
    return best[:, 0, :] + [x0, y0]


def _min_width(cam: _Camera, z: float, metres: float, pixels: float = 1.0) -> float:
    """Width in metres, widened so the shape stays at least ``pixels`` wide."""
    return max(metres, pixels * cam.metres_per_pixel(z))


# --------------------------------------------------------------------------
# Per-image look (colours and nuisance)
# --------------------------------------------------------------------------


@dataclass(frozen=True)
class _Look:
    """Per-image colours of the shared surfaces and the nuisance parameters."""

    sky_top: Colour
    sky_horizon: Colour
    road: Colour
    sidewalk: Colour
    paint: Colour
    gains: tuple[float, float, float]
    haze_colour: Colour
    haze: float
    noise_sigma: float
    blur_sigma: float


def _random_look(rng: np.random.Generator, width: int) -> _Look:
    """Sky style, flat colours, illumination, white balance, haze, noise and blur."""
    style = int(rng.choice(len(SKY_STYLES), p=SKY_STYLE_PROBS))
    top, horizon = (_jitter(rng, c, 10.0) for c in SKY_STYLES[style])
    road = _jitter(rng, _pick(rng, FLAT_COLOURS), 6.0)
    shift = rng.uniform(*SIDEWALK_SHIFT)
    warm = rng.uniform(-2.0, 3.0)
    sidewalk = tuple(float(c + shift + w) for c, w in zip(road, (warm, 0.0, -warm)))
    light = rng.uniform(0.7, 1.2) * (0.8 if style == 2 else 1.0)
    balance = (rng.uniform(0.88, 1.12) + (0.08 if style == 2 else 0.0), 1.0,
               rng.uniform(0.88, 1.12) - (0.1 if style == 2 else 0.0))
    return _Look(
        sky_top=top, sky_horizon=horizon, road=road, sidewalk=sidewalk,
        paint=_jitter(rng, LANE_PAINT[int(rng.random() < 0.2)], 6.0),
        gains=tuple(float(light * b) for b in balance),
        haze_colour=_jitter(rng, horizon, 6.0), haze=rng.uniform(0.0, 0.45),
        noise_sigma=rng.uniform(1.0, 6.0),
        blur_sigma=rng.uniform(0.3, 1.0) * math.sqrt(width / 512.0),
    )


# --------------------------------------------------------------------------
# Background: ground, distant skyline, street surface
# --------------------------------------------------------------------------


def _draw_ground(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """Base ground below the horizon: terrain beside open sides, unlabeled behind buildings."""
    for side, sign in SIDES:
        extent = sign * 3.0 * street.z_far
        quad = _ground_quad(cam, 0.0, extent, street.z_near, street.z_far)
        if street.buildings[side]:
            canvas.fill([quad], UNLABELED, _jitter(rng, _pick(rng, UNLABELED_COLOURS)), TEX_ASPHALT, record=True)
        else:
            canvas.fill([quad], TERRAIN, _jitter(rng, _pick(rng, TERRAIN_COLOURS)), TEX_GRASS, record=True)


def _draw_distant_band(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """A far skyline or tree line along the horizon, closing the view."""
    if rng.random() > PRESENCE["distant_band"]:
        return
    z = street.z_far
    if rng.random() < 0.5:
        edges = np.cumsum(rng.uniform(0.03, 0.12, 40) * z) - 1.5 * z
        edges = edges[edges < 1.5 * z]
        heights = rng.uniform(3.0, 18.0, len(edges))
        xs = np.repeat(edges, 2)[1:]
        ys = np.repeat(heights, 2)[:-1]
        label, colour, tex = BUILDING, _scaled(_pick(rng, CONSTRUCTION_COLOURS), 0.85), TEX_PLASTER
    else:
        xs = np.linspace(-1.5 * z, 1.5 * z, 60)
        ys = 8.0 + np.convolve(rng.uniform(-6, 6, 64), np.ones(5) / 5, "valid")
        label, colour, tex = VEGETATION, _pick(rng, VEGETATION_COLOURS), TEX_FOLIAGE
    local = np.concatenate(([[xs[0], 0.0]], np.stack((xs, ys[:len(xs)]), -1), [[xs[-1], 0.0]]))
    canvas.fill([_frontal(cam, 0.0, z, local)], label, _jitter(rng, colour), tex, record=True)
    if rng.random() < PRESENCE["unlabeled_clutter"]:
        band = _front_quads(cam, z * 0.8, -0.4 * z, 0.4 * z, 0.0, rng.uniform(1.5, 4.0))
        canvas.fill(list(band), UNLABELED, _jitter(rng, _pick(rng, UNLABELED_COLOURS)), TEX_PLASTER,
                    record=True)


def _draw_road(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Road surface, parking strips and the tram track."""
    zn, zf = street.z_near, street.z_far
    road = _ground_quad(cam, -street.road[0], street.road[1], zn, zf)
    canvas.fill([road], ROAD, look.road, TEX_ASPHALT, record=True)
    for side, sign in SIDES:
        if street.curb[side] > street.road[side]:
            strip = _ground_quad(cam, sign * street.road[side], sign * street.curb[side], zn, zf)
            canvas.fill([strip], PARKING, _jitter(rng, look.road, 4.0), TEX_ASPHALT, record=True)
            zs = np.arange(street.z_bottom, 60.0, 5.5)
            lines = _ground_quads_x(cam, sign * street.road[side], sign * street.curb[side], zs, zs + 0.15)
            canvas.fill(_visible(lines), PARKING, look.paint, TEX_PAINT)
    if street.rail_x is not None:
        x = street.rail_x
        band = _ground_quad(cam, x - 1.3, x + 1.3, zn, zf)
        canvas.fill([band], RAIL_TRACK, _jitter(rng, _scaled(look.road, 0.9), 4.0), TEX_ASPHALT, record=True)
        rails = [_ground_quad(cam, x + o - 0.04, x + o + 0.04, zn, min(zf, cam.focal * 0.08)) for o in (-0.72, 0.72)]
        canvas.fill(rails, RAIL_TRACK, _pick(rng, METAL_COLOURS), TEX_METAL)


def _ground_quads_x(cam: _Camera, x0: float, x1: float, z0: np.ndarray, z1: np.ndarray,
                    y: float = 0.0) -> np.ndarray:
    """Many ground rectangles spanning X in [x0, x1] at depth ranges [z0, z1]; (n, 4, 2)."""
    z0, z1 = np.atleast_1d(z0).astype(float), np.atleast_1d(z1).astype(float)
    xs = np.broadcast_to(np.array([x0, x1, x1, x0], float), (len(z0), 4))
    zs = np.stack((z0, z0, z1, z1), axis=-1)
    return cam.project(xs, y, zs)


def _visible(quads: np.ndarray, min_extent: float = 0.5) -> list[Polygon]:
    """Keep quads whose projected width or height reaches ``min_extent`` pixels."""
    if len(quads) == 0:
        return []
    extent = np.minimum(np.ptp(quads[..., 0], axis=1), np.ptp(quads[..., 1], axis=1))
    return list(quads[extent >= min_extent])


def _draw_markings(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Dashed lane lines, solid edge lines and an optional zebra crosswalk."""
    zn = street.z_near
    z_limit = min(street.z_far, cam.focal * 0.14 / 0.5)  # beyond this the line is under half a pixel
    dash, gap = (3.0, 6.0) if rng.random() < 0.6 else (6.0, 12.0)
    starts = np.arange(zn - rng.uniform(0, dash + gap), z_limit, dash + gap)
    starts = starts[starts + dash > zn + 0.1]
    dashes = []
    for i in range(1, street.n_lanes):
        x = -street.road[0] + i * street.lane_width
        solid = i == street.oncoming_lanes
        if not solid:
            dashes += [_ground_quad(cam, x - 0.07, x + 0.07, max(z, zn), z + dash) for z in starts]
        else:
            canvas.fill([_ground_quad(cam, x - 0.08, x + 0.08, zn, z_limit)], LANE_SOLID, look.paint, TEX_PAINT)
    canvas.fill(dashes, LANE_DASHED, look.paint, TEX_PAINT)
    edges = [_ground_quad(cam, s * (street.road[i] - 0.3) - 0.07, s * (street.road[i] - 0.3) + 0.07, zn, z_limit)
             for i, s in SIDES if rng.random() < 0.7]
    canvas.fill(edges, LANE_SOLID, look.paint, TEX_PAINT)
    if street.crosswalk_z is not None:
        xs = np.arange(-street.road[0] + 0.3, street.road[1] - 0.5, 1.0)
        z0 = street.crosswalk_z
        stripes = [_ground_quad(cam, x, x + 0.5, z0, z0 + 3.0) for x in xs]
        canvas.fill(stripes, CROSSWALK, look.paint, TEX_PAINT)


def _draw_sidewalks(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Curb faces, raised sidewalks with optional joints, and terrain verges."""
    zn, zf, h = street.z_near, street.z_far, street.curb_height
    curb_colour = _jitter(rng, _scaled(look.sidewalk, 1.25), 4.0)
    for side, sign in SIDES:
        inner, outer, line = (sign * street.curb[side], sign * street.walk[side], sign * street.line[side])
        if street.walk[side] > street.curb[side]:
            canvas.fill(list(_side_quads(cam, inner, zn, zf, 0.0, h)), CURB, curb_colour, TEX_ASPHALT, record=True)
            canvas.fill([_ground_quad(cam, inner, outer, zn, zf, h)], SIDEWALK, look.sidewalk, TEX_ASPHALT,
                        record=True)
            if rng.random() < PRESENCE["sidewalk_joints"]:
                zs = np.arange(zn, 80.0, rng.uniform(1.2, 2.5))
                joints = _ground_quads_x(cam, inner, outer, zs, zs + 0.05, h)
                canvas.fill(_visible(joints, 0.8), SIDEWALK, _scaled(look.sidewalk, 0.85), TEX_ASPHALT)
        if street.line[side] > street.walk[side]:
            colour = _jitter(rng, _pick(rng, TERRAIN_COLOURS))
            canvas.fill([_ground_quad(cam, outer, line, zn, zf, h)], TERRAIN, colour, TEX_GRASS, record=True)


# --------------------------------------------------------------------------
# Roadside structures: facades, walls, fences, hedges, guard rails
# --------------------------------------------------------------------------


def _draw_windows_side(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float,
                       span: tuple[float, float], height: float) -> None:
    """Window grid on a facade in the plane X = x."""
    floor_h, spacing = rng.uniform(2.8, 3.6), rng.uniform(2.2, 4.0)
    n_floors, n_cols = int((height - 0.6) / floor_h), int((span[1] - span[0] - 0.6) / spacing)
    if n_floors < 1 or n_cols < 1:
        return
    win_w, win_h = spacing * rng.uniform(0.4, 0.7), floor_h * rng.uniform(0.4, 0.6)
    zc = span[0] + (np.arange(n_cols) + 0.5) * (span[1] - span[0]) / n_cols
    zc, yc = (a.ravel() for a in np.meshgrid(zc, (np.arange(n_floors) + 0.55) * floor_h))
    quads = _side_quads(cam, x, zc - win_w / 2, zc + win_w / 2, yc - win_h / 2, yc + win_h / 2)
    _fill_window_groups(canvas, rng, quads)


def _fill_window_groups(canvas: _Canvas, rng: np.random.Generator, quads: np.ndarray) -> None:
    """Fill visible window quads in two glass shades (building label, glass texture)."""
    keep = np.minimum(np.ptp(quads[..., 0], axis=1), np.ptp(quads[..., 1], axis=1)) >= 0.7
    group = rng.random(len(quads)) < 0.3
    dark, light = _pick(rng, WINDOW_COLOURS[:2]), _pick(rng, WINDOW_COLOURS[2:])
    canvas.fill(list(quads[keep & ~group]), BUILDING, _jitter(rng, dark, 4.0), TEX_GLASS)
    canvas.fill(list(quads[keep & group]), BUILDING, _jitter(rng, light, 4.0), TEX_GLASS)


def _facade_segments(rng: np.random.Generator, z_start: float, z_end: float) -> list[tuple[float, float, float]]:
    """Consecutive (z0, z1, height) building blocks with occasional gaps."""
    segments, z = [], z_start
    while z < z_end:
        gap = rng.uniform(2.0, 8.0) if rng.random() < 0.3 else 0.0
        length = rng.uniform(8.0, 30.0)
        z0, z1 = z + gap, min(z + gap + length, z_end)
        if z1 > z0 + 1.0:
            segments.append((z0, z1, rng.uniform(6.0, 24.0)))
        z = z1
    return segments


def _draw_facades(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                  side: int, sign: float) -> None:
    """A row of buildings along one building line, far to near."""
    x = sign * street.line[side]
    for z0, z1, height in reversed(_facade_segments(rng, street.z_near, street.z_end)):
        colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
        end = _front_quads(cam, z0, x, x + sign * 12.0, 0.0, height)[0]
        face = _side_quads(cam, x, z0, z1, 0.0, height)[0]
        canvas.fill([end], BUILDING, _scaled(colour, 0.72), TEX_PLASTER, record=True)
        canvas.fill([face], BUILDING, colour, TEX_PLASTER, record=True)
        _draw_windows_side(canvas, cam, rng, x, (z0, z1), height)


def _draw_cross_facade(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """Buildings across the far end of the street, when the street is closed."""
    if street.z_end >= street.z_far:
        return
    z, left, right = street.z_end, -street.line[0] - 30.0, street.line[1] + 30.0
    edges = np.sort(np.concatenate(([left, right], rng.uniform(left, right, 4))))
    for x0, x1 in zip(edges[:-1], edges[1:]):
        height = rng.uniform(8.0, 26.0)
        colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
        canvas.fill(list(_front_quads(cam, z, x0, x1, 0.0, height)), BUILDING, colour, TEX_PLASTER, record=True)
        n_cols, n_floors = int((x1 - x0) / 3.0), int((height - 0.6) / 3.2)
        if n_cols < 1 or n_floors < 1:
            continue
        xc, yc = (a.ravel() for a in np.meshgrid(x0 + (np.arange(n_cols) + 0.5) * (x1 - x0) / n_cols,
                                                 (np.arange(n_floors) + 0.55) * 3.2))
        _fill_window_groups(canvas, rng, _front_quads(cam, z, xc - 0.7, xc + 0.7, yc - 0.8, yc + 0.8))


def _bumpy_band(cam: _Camera, x: float, z0: float, z1: float, heights: tuple[float, float],
                rng: np.random.Generator, base: float = 0.0) -> Polygon:
    """Band on the plane X = x whose top edge wobbles (hedges, tree lines)."""
    zs = np.geomspace(z0, z1, 40)
    top = base + rng.uniform(*heights) + np.convolve(rng.uniform(-1, 1, 44), np.ones(5) / 5, "valid") \
        * (heights[1] - heights[0])
    zs_all = np.concatenate(([z0], zs, [z1]))
    ys_all = np.concatenate(([base], np.maximum(top, base + 0.2), [base]))
    return cam.project(x, ys_all, zs_all)


def _draw_open_side(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                    side: int, sign: float) -> None:
    """A park or tree line instead of buildings."""
    x = sign * (street.line[side] + rng.uniform(2.0, 12.0))
    band = _bumpy_band(cam, x, street.z_near, street.z_end, (4.0, 14.0), rng)
    canvas.fill([band], VEGETATION, _jitter(rng, _pick(rng, VEGETATION_COLOURS)), TEX_FOLIAGE, record=True)


def _draw_wall(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, sign: float,
               z0: float, z1: float) -> None:
    """A low solid band with a coping strip (wall)."""
    height = rng.uniform(0.8, 3.0)
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
    end = _front_quads(cam, z0, x, x + sign * 0.3, 0.0, height)[0]
    canvas.fill([end], WALL, _scaled(colour, 0.75), TEX_PLASTER, record=True)
    canvas.fill([_side_quads(cam, x, z0, z1, 0.0, height)[0]], WALL, colour, TEX_PLASTER, record=True)
    coping = _side_quads(cam, x, z0, z1, height * 0.9, height)[0]
    canvas.fill([coping], WALL, _scaled(colour, 1.15), TEX_PLASTER)


def _draw_fence(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z0: float, z1: float) -> None:
    """A band with a lattice of bars and rails (fence)."""
    height = rng.uniform(1.0, 2.2)
    colour = _jitter(rng, _scaled(_pick(rng, CONSTRUCTION_COLOURS), 0.85))
    canvas.fill([_side_quads(cam, x, z0, z1, 0.0, height)[0]], FENCE, colour, TEX_PLASTER, record=True)
    zs = np.arange(z0, z1, rng.uniform(0.12, 0.3))
    bars = _side_quads(cam, x, zs, zs + 0.05, 0.0, height)
    dark = _scaled(colour, rng.uniform(0.45, 0.65))
    canvas.fill(_visible(bars, 0.6), FENCE, dark, TEX_METAL)
    rails = _side_quads(cam, x, z0, z1, np.array([0.1, 0.9]) * height, np.array([0.16, 0.97]) * height)
    canvas.fill(list(rails), FENCE, dark, TEX_METAL)


def _draw_low_structures(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                         side: int, sign: float) -> None:
    """Walls, fences and hedges along the building line or the sidewalk edge."""
    if street.guard_rail[side]:
        return
    spots = [sign * (street.line[side] - 0.1)]
    if street.line[side] > street.walk[side] + 0.5:
        spots.append(sign * (street.walk[side] + 0.1))
    for kind in ("wall", "fence", "hedge"):
        if rng.random() > PRESENCE[kind + "_per_side"]:
            continue
        x = spots[int(rng.integers(len(spots)))]
        z0 = _log_uniform(rng, street.z_bottom, 60.0)
        z1 = min(z0 + rng.uniform(5.0, 40.0), street.z_end)
        if kind == "wall":
            _draw_wall(canvas, cam, rng, x, sign, z0, z1)
        elif kind == "fence":
            _draw_fence(canvas, cam, rng, x, z0, z1)
        else:
            band = _bumpy_band(cam, x, z0, z1, (0.8, 1.6), rng, street.curb_height)
            canvas.fill([band], VEGETATION, _jitter(rng, _pick(rng, VEGETATION_COLOURS)), TEX_FOLIAGE, record=True)


def _draw_guard_rail(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                     side: int, sign: float) -> None:
    """Metal guard rail with posts along the road edge."""
    x = sign * (street.road[side] + 0.5)
    colour = _jitter(rng, _pick(rng, METAL_COLOURS))
    zs = np.arange(street.z_bottom * 0.8, 120.0, rng.uniform(2.0, 4.0))
    posts = _side_quads(cam, x, zs, zs + 0.12, 0.0, 0.75)
    canvas.fill(_visible(posts, 0.6), GUARD_RAIL, _scaled(colour, 0.8), TEX_METAL, record=True)
    band = _side_quads(cam, x, street.z_near, street.z_far, 0.45, 0.8)[0]
    canvas.fill([band], GUARD_RAIL, colour, TEX_METAL, record=True)


def _draw_roadside(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """All structures parallel to the road, outer planes first."""
    _draw_cross_facade(canvas, cam, street, rng)
    for side, sign in SIDES:
        if street.buildings[side]:
            _draw_facades(canvas, cam, street, rng, side, sign)
        else:
            _draw_open_side(canvas, cam, street, rng, side, sign)
        _draw_low_structures(canvas, cam, street, rng, side, sign)
        if street.guard_rail[side]:
            _draw_guard_rail(canvas, cam, street, rng, side, sign)


# --------------------------------------------------------------------------
# Depth-sorted objects
# --------------------------------------------------------------------------

_DrawFn = Callable[[_Canvas, _Camera, np.random.Generator], None]


def _draw_tree(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
               pit: bool) -> None:
    """Trunk, irregular crown with darker patches, optional terrain tree pit."""
    if pit:
        canvas.fill([_ground_quad(cam, x - 0.6, x + 0.6, z - 0.6, z + 0.6, base)], TERRAIN,
                    _jitter(rng, _pick(rng, TERRAIN_COLOURS)), TEX_GRASS, record=True)
    trunk_h, rx = rng.uniform(2.0, 3.5), rng.uniform(1.5, 3.5)
    ry = rx * rng.uniform(0.9, 1.3)
    trunk_w = _min_width(cam, z, rng.uniform(0.25, 0.4))
    trunk = _frontal(cam, x, z, _limb((0, 0), (0, trunk_h + ry * 0.5), trunk_w), base=base)
    crown = _frontal(cam, x, z, _blob(rng, (0.0, trunk_h + ry * 0.85), rx, ry), base=base)
    colour = _jitter(rng, _pick(rng, VEGETATION_COLOURS))
    canvas.fill([trunk], VEGETATION, _jitter(rng, _pick(rng, TRUNK_COLOURS)), TEX_BARK)
    canvas.fill([crown], VEGETATION, colour, TEX_FOLIAGE)
    patches = [_frontal(cam, x, z, _blob(rng, (rng.uniform(-0.5, 0.5) * rx, trunk_h + ry * rng.uniform(0.5, 1.2)),
                                         rx * 0.4, ry * 0.35, 10), base=base) for _ in range(3)]
    canvas.fill(patches, VEGETATION, _scaled(colour, rng.uniform(0.7, 1.2)), TEX_FOLIAGE)
    outline = _outline([trunk, crown], cam.height, cam.width)
    if outline is not None:
        canvas.record(VEGETATION, outline)


def _tree_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Rows of trees on the outer part of the sidewalks."""
    items = []
    for side, sign in SIDES:
        if street.walk[side] - street.curb[side] < 1.5 or rng.random() > PRESENCE["trees_per_side"]:
            continue
        spacing = rng.uniform(7.0, 16.0)
        z = street.z_bottom * rng.uniform(0.9, 2.0)
        pits = bool(rng.random() < PRESENCE["tree_pits_per_side"])
        while z < 90.0:
            x = sign * (street.walk[side] - rng.uniform(0.5, 0.9))
            items.append((z, functools.partial(_draw_tree, x=x, z=z, base=street.curb_height, pit=pits)))
            z += spacing * rng.uniform(0.7, 1.3)
    return items


def _draw_traffic_light(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                        top: float) -> list[Polygon]:
    """Housing with three lamps hanging from ``top``; returns the housing outline."""
    w, h = 0.32, rng.choice([0.9, 0.65])
    housing = _front_quads(cam, z, x - w / 2, x + w / 2, top - h, top)[0]
    canvas.fill([housing], TRAFFIC_LIGHT, _jitter(rng, _pick(rng, LIGHT_HOUSING_COLOURS), 4.0), TEX_METAL,
                record=True)
    if rng.random() < 0.25:  # seen from behind: no lamps
        return [housing]
    n = 3 if h > 0.8 else 2
    lit = int(rng.integers(n))
    for i in range(n):
        centre = (0.0, top - h * (i + 0.5) / n)
        colour = LAMP_ON_COLOURS[(i + 3 - n) % 3] if i == lit else LAMP_OFF
        lamp = _frontal(cam, x, z, _circle(centre, 0.09, n=10))
        canvas.fill([lamp], TRAFFIC_LIGHT, _jitter(rng, colour, 4.0), TEX_PAINT)
    return [housing]


def _sign_shape(kind: int, r: float, cy: float) -> np.ndarray:
    """Local polygon of a sign plate: circle, triangle, square, octagon or wide panel."""
    if kind == 0:
        return _circle((0.0, cy), r, n=16)
    if kind == 1:
        return np.array([(-r, cy - 0.8 * r), (r, cy - 0.8 * r), (0.0, cy + 0.9 * r)])
    if kind == 2:
        return np.array([(-r, cy - r), (r, cy - r), (r, cy + r), (-r, cy + r)]) * [0.9, 1.0]
    if kind == 3:
        return _circle((0.0, cy), r, n=8)
    return np.array([(-1.6 * r, cy - 0.6 * r), (1.6 * r, cy - 0.6 * r), (1.6 * r, cy + 0.6 * r),
                     (-1.6 * r, cy + 0.6 * r)])


def _draw_sign(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, cy: float) -> None:
    """Sign plate: coloured front with a symbol, or plain grey back (97)."""
    kind, r = int(rng.integers(5)), rng.uniform(0.3, 0.42)
    plate = _frontal(cam, x, z, _sign_shape(kind, r, cy))
    if rng.random() < 0.3:
        canvas.fill([plate], SIGN_BACK, _jitter(rng, _pick(rng, METAL_COLOURS), 5.0), TEX_METAL, record=True)
        return
    outer, inner = rng.choice(len(SIGN_FRONT_COLOURS), 2, replace=False)
    canvas.fill([plate], SIGN_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[outer], 5.0), TEX_PAINT, record=True)
    centre_y = cy - (0.1 * r if kind == 1 else 0.0)
    inner_poly = _frontal(cam, x, z, (_sign_shape(kind, r * 0.7, centre_y) - [0, centre_y]) * 0.95 + [0, centre_y])
    canvas.fill([inner_poly], SIGN_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[inner], 5.0), TEX_PAINT)
    symbol = _frontal(cam, x, z, _limb((-0.3 * r, centre_y), (0.3 * r, centre_y + 0.2 * r), 0.14 * r))
    canvas.fill([symbol], SIGN_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[outer], 5.0), TEX_PAINT)


def _draw_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
               kind: str, toward_road: float) -> None:
    """A grey pole carrying a sign, a traffic light (maybe on a mast arm) or a lamp head."""
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    top = {"sign": rng.uniform(2.6, 3.6), "light": rng.uniform(3.2, 4.5), "lamp": rng.uniform(5.0, 8.0)}[kind]
    width = _min_width(cam, z, rng.uniform(0.1, 0.18))
    canvas.fill([_front_quads(cam, z, x - width / 2, x + width / 2, base, base + top)[0]], POLE, metal,
                TEX_METAL, record=True)
    if kind == "lamp":
        head = _front_quads(cam, z, x - 0.05, x + toward_road * 0.9, base + top - 0.15, base + top)[0]
        canvas.fill([head], POLE, _scaled(metal, 0.8), TEX_METAL, record=True)
    elif kind == "sign" or rng.random() < 0.3:
        _draw_sign(canvas, cam, rng, x, z, base + (top if kind == "sign" else 2.4) - 0.35)
    if kind == "light":
        _draw_traffic_light(canvas, cam, rng, x, z, base + top)
        if rng.random() < 0.3:
            reach = x + toward_road * rng.uniform(2.0, 4.5)
            arm = _front_quads(cam, z, min(x, reach), max(x, reach), base + top - 0.12, base + top)[0]
            canvas.fill([arm], POLE, metal, TEX_METAL, record=True)
            _draw_traffic_light(canvas, cam, rng, reach, z, base + top - 0.12)


def _pole_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Poles near the curbs, each with a sign, a traffic light or a lamp head."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    if not sides or rng.random() > PRESENCE["poles"]:
        return []
    items = []
    for _ in range(int(rng.integers(1, 6))):
        side, sign = sides[int(rng.integers(len(sides)))]
        z = _log_uniform(rng, street.z_bottom * 1.1, 50.0)
        x = sign * (street.curb[side] + rng.uniform(0.3, 0.7))
        kind = POLE_KINDS[int(rng.choice(3, p=POLE_KIND_PROBS))]
        items.append((z, functools.partial(_draw_pole, x=x, z=z, base=street.curb_height, kind=kind,
                                           toward_road=-sign)))
    return items


def _draw_static(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float) -> None:
    """A bin or a bench (Cityscapes static, Mapillary void--static)."""
    colour = _jitter(rng, _pick(rng, STATIC_COLOURS))
    w, h = (0.6, 1.0) if rng.random() < 0.5 else (1.6, 0.8)
    box = _front_quads(cam, z, x - w / 2, x + w / 2, base, base + h)[0]
    canvas.fill([box], STATIC, colour, TEX_METAL, record=True)


def _static_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Occasional street furniture on a sidewalk."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s] + 1.0]
    if not sides or rng.random() > PRESENCE["statics"]:
        return []
    side, sign = sides[int(rng.integers(len(sides)))]
    z = _log_uniform(rng, street.z_bottom * 1.1, 35.0)
    x = sign * rng.uniform(street.curb[side] + 0.5, street.walk[side] - 0.4)
    return [(z, functools.partial(_draw_static, x=x, z=z, base=street.curb_height))]


# ---- figures (persons and riders share one model) -----------------------


@dataclass(frozen=True)
class _Outfit:
    """Colours of one figure: shirt, trousers, skin, hair (or helmet), shoes."""

    shirt: Colour
    pants: Colour
    skin: Colour
    hair: Colour


def _random_outfit(rng: np.random.Generator, helmet: bool = False) -> _Outfit:
    """Colours from the shared human palette."""
    hair = _pick(rng, CLOTHING_COLOURS if helmet else HAIR_COLOURS)
    return _Outfit(_jitter(rng, _pick(rng, CLOTHING_COLOURS)), _jitter(rng, _pick(rng, CLOTHING_COLOURS)),
                   _jitter(rng, _pick(rng, SKIN_COLOURS), 5.0), hair)


def _standing_joints(h: float, phase: float) -> dict[str, tuple[float, float]]:
    """Joint positions (local metres) of a walking figure of height ``h``."""
    stride, swing = 0.13 * h * phase, 0.07 * h * phase
    return {
        "hip": (0.0, 0.53 * h), "shoulder": (0.0, 0.81 * h), "head": (0.0, 0.915 * h),
        "l_hip": (-0.05 * h, 0.53 * h), "r_hip": (0.05 * h, 0.53 * h),
        "l_knee": (-0.055 * h + stride / 2, 0.28 * h), "r_knee": (0.055 * h - stride / 2, 0.28 * h),
        "l_foot": (-0.055 * h + stride, 0.02 * h), "r_foot": (0.055 * h - stride, 0.02 * h),
        "l_shoulder": (-0.12 * h, 0.79 * h), "r_shoulder": (0.12 * h, 0.79 * h),
        "l_hand": (-0.15 * h - swing, 0.44 * h), "r_hand": (0.15 * h + swing, 0.44 * h),
    }


def _knee(hip: np.ndarray, foot: np.ndarray, length: float) -> np.ndarray:
    """Knee of a two-segment leg (equal segments) bending forward (+u)."""
    d = foot - hip
    dist = float(np.hypot(*d))
    if dist >= 2 * length:
        return hip + d / 2
    mid = hip + d / 2
    perp = np.array([d[1], -d[0]]) / max(dist, 1e-6)
    if perp[0] < 0:
        perp = -perp
    return mid + perp * math.sqrt(length ** 2 - (dist / 2) ** 2)


def _seated_joints(h: float, hip: Sequence[float], hands: Sequence[float], pedals: Sequence[Sequence[float]],
                   lean: float) -> dict[str, tuple[float, float]]:
    """Joint positions of a figure sitting on a two-wheeler (side view, facing +u)."""
    hip = np.asarray(hip, float)
    axis = np.array([math.sin(lean), math.cos(lean)])
    shoulder = hip + 0.28 * h * axis
    head = shoulder + 0.11 * h * np.array([math.sin(lean * 0.5), math.cos(lean * 0.5)])
    feet = [np.asarray(p, float) for p in pedals]
    knees = [_knee(hip, f, 0.245 * h) for f in feet]
    return {
        "hip": tuple(hip), "shoulder": tuple(shoulder), "head": tuple(head),
        "l_hip": tuple(hip), "r_hip": tuple(hip), "l_knee": tuple(knees[0]), "r_knee": tuple(knees[1]),
        "l_foot": tuple(feet[0]), "r_foot": tuple(feet[1]),
        "l_shoulder": tuple(shoulder), "r_shoulder": tuple(shoulder),
        "l_hand": tuple(hands), "r_hand": tuple(hands),
    }


def _figure_parts(j: dict[str, tuple[float, float]], h: float, torso_w: float) -> list[tuple[np.ndarray, str]]:
    """Local polygons of a figure with the outfit field colouring each part."""
    hip, shoulder = np.asarray(j["hip"]), np.asarray(j["shoulder"])
    parts = []
    for s in ("l", "r"):
        parts.append((_limb(j[s + "_hip"], j[s + "_knee"], 0.08 * h), "pants"))
        parts.append((_limb(j[s + "_knee"], j[s + "_foot"], 0.065 * h), "pants"))
    axis = shoulder - hip
    n = np.array([-axis[1], axis[0]]) / max(float(np.hypot(*axis)), 1e-6)
    torso = np.array([hip + n * torso_w * 0.4, shoulder + n * torso_w * 0.5,
                      shoulder - n * torso_w * 0.5, hip - n * torso_w * 0.4])
    parts.append((torso, "shirt"))
    for s in ("l", "r"):
        parts.append((_limb(j[s + "_shoulder"], j[s + "_hand"], 0.055 * h), "shirt"))
    head = np.asarray(j["head"])
    parts.append((_circle(head, 0.065 * h, 0.07 * h, 12), "skin"))
    parts.append((_circle(head + [0, 0.025 * h], 0.062 * h, 0.045 * h, 10), "hair"))
    return parts


def _draw_figure(canvas: _Canvas, cam: _Camera, label: SceneLabel, parts: list[tuple[np.ndarray, str]],
                 outfit: _Outfit, x: float, z: float, direction: float, base: float) -> None:
    """Draw figure parts as one instance and record its outline."""
    instance = canvas.new_instance(label)
    polys = []
    tex = {"shirt": TEX_FABRIC, "pants": TEX_FABRIC, "skin": TEX_PAINT, "hair": TEX_FABRIC}
    for local, field in parts:
        poly = _frontal(cam, x, z, local, direction, base)
        canvas.fill([poly], label, getattr(outfit, field), tex[field], instance)
        polys.append(poly)
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)


def _draw_person(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                 height: float) -> None:
    """A walking pedestrian."""
    parts = _figure_parts(_standing_joints(height, rng.uniform(-1, 1)), height, 0.25 * height)
    _draw_figure(canvas, cam, PERSON, parts, _random_outfit(rng), x, z, 1.0, base)


def _person_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Pedestrians on the sidewalks and on the crosswalk."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    if not sides or rng.random() > PRESENCE["persons"]:
        return []
    items = []
    for _ in range(int(rng.integers(1, 7))):
        height = rng.uniform(1.55, 1.95) if rng.random() > 0.1 else rng.uniform(1.0, 1.4)
        if street.crosswalk_z is not None and rng.random() < 0.25:
            z = street.crosswalk_z + rng.uniform(0.5, 2.5)
            x, base = rng.uniform(-street.road[0], street.road[1]), 0.0
        else:
            side, sign = sides[int(rng.integers(len(sides)))]
            z = _log_uniform(rng, street.z_bottom * 1.05, 45.0)
            x, base = sign * rng.uniform(street.curb[side] + 0.3, street.walk[side] - 0.2), street.curb_height
        items.append((z, functools.partial(_draw_person, x=x, z=z, base=base, height=height)))
    return items


# ---- two-wheelers ---------------------------------------------------------

BICYCLE_GEOMETRY = MappingProxyType({
    "wheel": 0.34, "rear": (0.0, 0.34), "front": (1.05, 0.34), "crank": (0.45, 0.3),
    "seat": (0.3, 0.92), "head": (0.93, 0.9), "bar": (0.9, 1.03),
})
MOTORCYCLE_GEOMETRY = MappingProxyType({
    "wheel": 0.31, "rear": (0.0, 0.31), "front": (1.42, 0.31), "seat": (0.55, 0.86),
    "bar": (1.15, 1.02), "peg": (0.72, 0.38),
})
MOTORCYCLE_BODY = ((0.05, 0.55), (0.35, 0.78), (0.62, 0.8), (0.95, 0.92), (1.18, 0.84), (1.12, 0.55),
                   (0.85, 0.32), (0.45, 0.3))


def _wheel_parts(centre: Sequence[float], radius: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Tyre disc with a lighter hub area."""
    return [(_circle(centre, radius, n=16), TYRE_COLOUR, TEX_PAINT),
            (_circle(centre, radius * 0.78, n=14), HUB_COLOUR, TEX_METAL)]


def _bicycle_parts(rng: np.random.Generator, tube: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Local polygons of a side-view bicycle: wheels, frame tubes, handlebar."""
    g = BICYCLE_GEOMETRY
    frame = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    parts = _wheel_parts(g["rear"], g["wheel"]) + _wheel_parts(g["front"], g["wheel"])
    for a, b in (("rear", "crank"), ("rear", "seat"), ("seat", "crank"), ("crank", "head"),
                 ("seat", "head"), ("head", "front"), ("head", "bar")):
        parts.append((_limb(g[a], g[b], tube), frame, TEX_PAINT))
    return parts


def _motorcycle_parts(rng: np.random.Generator, tube: float) -> list[tuple[np.ndarray, Colour, int]]:
    """Local polygons of a side-view motorcycle: wheels, body, seat, fork, exhaust."""
    g = MOTORCYCLE_GEOMETRY
    body = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    parts = _wheel_parts(g["rear"], g["wheel"]) + _wheel_parts(g["front"], g["wheel"])
    parts.append((np.array(MOTORCYCLE_BODY), body, TEX_PAINT))
    parts.append((np.array([(0.3, 0.78), (0.72, 0.81), (0.74, 0.88), (0.3, 0.86)]), TYRE_COLOUR, TEX_PAINT))
    parts.append((_limb(g["front"], g["bar"], max(tube, 0.06)), HUB_COLOUR, TEX_METAL))
    parts.append((_limb((0.05, 0.36), (0.75, 0.3), max(tube, 0.07)), HUB_COLOUR, TEX_METAL))
    return parts


def _draw_two_wheeler(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                      motor: bool, ridden: bool, direction: float) -> None:
    """A bicycle or motorcycle (side view), optionally with a rider sitting on it."""
    tube = _min_width(cam, z, 0.045)
    parts = _motorcycle_parts(rng, tube) if motor else _bicycle_parts(rng, tube)
    label = MOTORCYCLE if motor else BICYCLE
    instance = canvas.new_instance(label)
    x0 = x - direction * (0.7 if motor else 0.52)
    polys = []
    for local, colour, tex in parts:
        poly = _frontal(cam, x0, z, local, direction, base)
        canvas.fill([poly], label, colour, tex, instance)
        polys.append(poly)
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)
    if ridden:
        _draw_rider(canvas, cam, rng, x0, z, base, motor, direction)


def _draw_rider(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x0: float, z: float, base: float,
                motor: bool, direction: float) -> None:
    """The shared figure model, seated: rider label, bicyclist or motorcyclist in Mapillary."""
    h = rng.uniform(1.6, 1.9)
    if motor:
        g = MOTORCYCLE_GEOMETRY
        joints = _seated_joints(h, g["seat"], g["bar"], (g["peg"], g["peg"]), math.radians(rng.uniform(15, 30)))
    else:
        g = BICYCLE_GEOMETRY
        angle = rng.uniform(0, 2 * np.pi)
        pedals = [np.array(g["crank"]) + 0.17 * np.array([math.cos(a), math.sin(a)]) for a in (angle, angle + np.pi)]
        joints = _seated_joints(h, np.array(g["seat"]) + [0, 0.04], g["bar"], pedals,
                                math.radians(rng.uniform(20, 45)))
    parts = _figure_parts(joints, h, 0.16 * h)
    label = MOTORCYCLIST if motor else BICYCLIST
    _draw_figure(canvas, cam, label, parts, _random_outfit(rng, helmet=motor), x0, z, direction, base)


def _two_wheeler_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Riders on the road and parked bicycles / motorcycles on sidewalks."""
    items = []
    if rng.random() < PRESENCE["riders"]:
        for _ in range(int(rng.integers(1, 3))):
            z = _log_uniform(rng, street.z_bottom * 1.05, 40.0)
            x = rng.uniform(-street.road[0] + 0.8, street.road[1] - 0.6)
            motor = rng.random() < 0.4
            items.append((z, functools.partial(_draw_two_wheeler, x=x, z=z, base=0.0, motor=motor, ridden=True,
                                               direction=float(rng.choice([-1.0, 1.0])))))
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    for motor, key in ((False, "parked_bicycles"), (True, "parked_motorcycles")):
        if not sides or rng.random() > PRESENCE[key]:
            continue
        side, sign = sides[int(rng.integers(len(sides)))]
        z0 = _log_uniform(rng, street.z_bottom * 1.05, 30.0)
        for i in range(int(rng.integers(1, 4))):
            z = z0 + i * rng.uniform(0.8, 1.5)
            x = sign * (street.curb[side] + rng.uniform(0.8, 1.4))
            items.append((z, functools.partial(_draw_two_wheeler, x=x, z=z, base=street.curb_height, motor=motor,
                                               ridden=False, direction=float(rng.choice([-1.0, 1.0])))))
    return items


# ---- vehicles: one box model, shared palette ------------------------------


@dataclass(frozen=True)
class _Box:
    """Axis-aligned box in world metres with its base colour."""

    x0: float
    x1: float
    y0: float
    y1: float
    z0: float
    z1: float
    colour: Colour


@dataclass(frozen=True)
class _VehiclePlan:
    """Parts of one vehicle: body boxes, glass, lights and wheels (world metres)."""

    boxes: tuple[_Box, ...]
    side_windows: tuple[tuple[int, float, float, float, float], ...]  # (box, z0, z1, y0, y1)
    end_windows: tuple[tuple[int, float, float, float, float], ...]  # (box, x0, x1, y0, y1) on the box's z0 face
    lights: tuple[tuple[float, float, float, float], ...]  # (x0, x1, y0, y1) on the first box's z0 face
    wheels: tuple[tuple[float, float], ...]  # (z centre, radius)
    plate: bool = True  # licence plate on the end face (Cityscapes keeps the vehicle id under it)


def _box_faces(cam: _Camera, box: _Box) -> list[tuple[Polygon, float]]:
    """Visible faces of a box with a shading factor each (end, side, top)."""
    faces = [(_front_quads(cam, box.z0, box.x0, box.x1, box.y0, box.y1)[0], 1.0)]
    side_x = box.x0 if box.x0 > 0 else (box.x1 if box.x1 < 0 else None)
    if side_x is not None:
        faces.append((_side_quads(cam, side_x, box.z0, box.z1, box.y0, box.y1)[0], 0.8))
    if box.y1 < cam.cam_height:
        faces.append((_ground_quad(cam, box.x0, box.x1, box.z0, box.z1, box.y1), 1.12))
    return faces


def _car_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
              oncoming: bool) -> _VehiclePlan:
    """Low body plus a set-back cabin, two side windows, rear or front screen."""
    length, _, height = size
    belt = 0.56 * height
    set_back = 0.2 if not oncoming else 0.22  # the windscreen side of the cabin is longer
    cab0, cab1 = z0 + set_back * length, z0 + (set_back + 0.58) * length
    boxes = (_Box(x0, x1, 0.28 * height, belt, z0, z0 + length, body),
             _Box(x0 + 0.12, x1 - 0.12, belt, height, cab0, cab1, body))
    mid, top = (cab0 + cab1) / 2, height - 0.06
    windows = ((1, cab0 + 0.15, mid - 0.05, belt + 0.05, top), (1, mid + 0.05, cab1 - 0.15, belt + 0.05, top))
    screen = ((1, x0 + 0.2, x1 - 0.2, belt + 0.04, height - 0.05),)
    lamp_y = (0.45 * height, 0.52 * height)
    lights = ((x0 + 0.05, x0 + 0.35) + lamp_y, (x1 - 0.35, x1 - 0.05) + lamp_y)
    wheels = ((z0 + 0.18 * length, 0.31), (z0 + 0.8 * length, 0.31))
    return _VehiclePlan(boxes, windows, screen, lights, wheels)


def _truck_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
                oncoming: bool) -> _VehiclePlan:
    """Cab plus a taller cargo box in a second colour, two or three axles."""
    length, _, height = size
    cargo_colour = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    cab_h = min(height, rng.uniform(2.6, 3.0))
    if oncoming:
        cab, cargo = (z0, z0 + 2.3), (z0 + 2.4, z0 + length)
    else:
        cab, cargo = (z0 + length - 2.3, z0 + length), (z0, z0 + length - 2.4)
    chassis = _Box(x0 + 0.2, x1 - 0.2, 0.45, 0.95, z0, z0 + length, TYRE_COLOUR)
    cargo_box = _Box(x0, x1, 0.95, height, cargo[0], cargo[1], cargo_colour)
    cab_box = _Box(x0 + 0.05, x1 - 0.05, 0.5, cab_h, cab[0], cab[1], body)
    # painter's order inside the vehicle: the farther of cab and cargo first
    boxes = (chassis, cargo_box, cab_box) if oncoming else (chassis, cab_box, cargo_box)
    cab_index = 2 if oncoming else 1
    windows = ((cab_index, cab[0] + 0.3, cab[1] - 0.4, cab_h * 0.6, cab_h - 0.2),)
    screen = ((cab_index, x0 + 0.25, x1 - 0.25, cab_h * 0.6, cab_h - 0.15),) if oncoming else ()
    lights = ((x0 + 0.05, x0 + 0.3, 1.0, 1.2), (x1 - 0.3, x1 - 0.05, 1.0, 1.2))
    axles = [cab[0] + 1.1, cargo[0] + 1.2] + ([cargo[0] + 2.5] if length > 8.0 else [])
    return _VehiclePlan(boxes, windows, screen, lights, tuple((z, 0.5) for z in axles))


def _long_plan(rng: np.random.Generator, x0: float, x1: float, z0: float, size: tuple, body: Colour,
               pitch: float, floor: float, wheel: float) -> _VehiclePlan:
    """Single long box with a window band (bus, train, caravan, trailer)."""
    length, _, height = size
    boxes = (_Box(x0, x1, floor, height, z0, z0 + length, body),)
    n = max(1, int((length - 1.5) / pitch))
    starts = z0 + 0.8 + np.arange(n) * (length - 1.3) / n
    band = (floor + 0.75 * (height - floor) * 0.55, floor + 0.9 * (height - floor))
    windows = tuple((0, float(s), float(s + 0.8 * (length - 1.3) / n), band[0], band[1]) for s in starts)
    screen = ((0, x0 + 0.15, x1 - 0.15, band[0], band[1]),)
    lights = ((x0 + 0.05, x0 + 0.3, floor + 0.3, floor + 0.5), (x1 - 0.3, x1 - 0.05, floor + 0.3, floor + 0.5))
    axles = (z0 + 0.2 * length, z0 + 0.8 * length) if length > 8 else (z0 + 0.55 * length,)
    return _VehiclePlan(boxes, windows, screen, lights, tuple((z, wheel) for z in axles))


def _vehicle_plan(rng: np.random.Generator, kind: str, x0: float, x1: float, z0: float, size: tuple,
                  body: Colour, oncoming: bool) -> _VehiclePlan:
    """Dispatch to the shape model of one vehicle class."""
    if kind == "car":
        return _car_plan(rng, x0, x1, z0, size, body, oncoming)
    if kind == "truck":
        return _truck_plan(rng, x0, x1, z0, size, body, oncoming)
    if kind == "trailer":
        plan = _long_plan(rng, x0, x1, z0, size, body, 99.0, 0.55, 0.38)
        return replace(plan, side_windows=(), end_windows=())
    pitch, floor, wheel = {"bus": (1.7, 0.3, 0.5), "train": (1.9, 0.6, 0.4), "caravan": (2.6, 0.4, 0.34)}[kind]
    plan = _long_plan(rng, x0, x1, z0, size, body, pitch, floor, wheel)
    return replace(plan, plate=False) if kind == "train" else plan


def _draw_vehicle_details(canvas: _Canvas, cam: _Camera, plan: _VehiclePlan, label: SceneLabel, instance: int,
                          oncoming: bool) -> list[Polygon]:
    """Glass, lights and wheels drawn over the body; returns the wheel polygons."""
    for i, z0, z1, y0, y1 in plan.side_windows:
        box = plan.boxes[i]
        side_x = box.x0 if box.x0 > 0 else (box.x1 if box.x1 < 0 else None)
        if side_x is not None:
            canvas.fill(list(_side_quads(cam, side_x, z0, z1, y0, y1)), label, VEHICLE_GLASS, TEX_GLASS, instance)
    for i, x0, x1, y0, y1 in plan.end_windows:
        quad = _front_quads(cam, plan.boxes[i].z0, x0, x1, y0, y1)
        canvas.fill(list(quad), label, VEHICLE_GLASS, TEX_GLASS, instance)
    z_end = plan.boxes[0].z0
    lamp = HEAD_LIGHT if oncoming else REAR_LIGHT
    canvas.fill([_front_quads(cam, z_end, *light)[0] for light in plan.lights], label, lamp, TEX_PAINT, instance)
    if plan.plate:
        first = plan.boxes[0]
        xc, y0 = (first.x0 + first.x1) / 2, first.y0 + 0.06
        plate = _front_quads(cam, z_end, xc - 0.26, xc + 0.26, y0, y0 + 0.12)
        canvas.fill(list(plate), label, PLATE_COLOUR, TEX_PAINT, instance)
    x0, x1 = min(b.x0 for b in plan.boxes), max(b.x1 for b in plan.boxes)
    side_x = x0 if x0 > 0 else (x1 if x1 < 0 else None)
    wheels = []
    if side_x is not None:
        for zc, r in plan.wheels:
            t = np.linspace(0, 2 * np.pi, 14, endpoint=False)
            tyre = cam.project(side_x, r + r * np.sin(t), zc + r * np.cos(t))
            hub = cam.project(side_x, r + 0.55 * r * np.sin(t), zc + 0.55 * r * np.cos(t))
            canvas.fill([tyre], label, TYRE_COLOUR, TEX_PAINT, instance)
            canvas.fill([hub], label, HUB_COLOUR, TEX_METAL, instance)
            wheels.append(tyre)
    return wheels


def _draw_transit_end(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, kind: str,
                      xs: tuple[float, float], z0: float, height: float, instance: int) -> None:
    """Bus/train end face extras: a skirt stripe and a destination display."""
    label, (x0, x1) = VEHICLE_LABELS[kind], xs
    floor = 0.6 if kind == "train" else 0.3
    stripe = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    canvas.fill(list(_front_quads(cam, z0, x0, x1, floor, floor + 0.45)), label, stripe, TEX_PAINT, instance)
    display = _front_quads(cam, z0, x0 + 0.4, x1 - 0.4, height - 0.42, height - 0.12)
    canvas.fill(list(display), label, TYRE_COLOUR, TEX_GLASS, instance)
    canvas.fill(list(_front_quads(cam, z0, x0 + 0.6, x0 + 1.4, height - 0.34, height - 0.2)), label,
                LAMP_ON_COLOURS[1], TEX_PAINT, instance)


def _draw_pantograph(canvas: _Canvas, cam: _Camera, xs: tuple[float, float], z0: float, height: float,
                     instance: int) -> list[Polygon]:
    """Current collector on a tram roof; drawn before the body so the roof edge hides it when near."""
    xc, zp = (xs[0] + xs[1]) / 2, z0 + 2.5
    w = _min_width(cam, zp, 0.05)
    arms = [_limb((xc - 0.5, height), (xc, height + 0.75), w), _limb((xc + 0.5, height), (xc, height + 0.75), w),
            _limb((xc - 0.7, height + 0.75), (xc + 0.7, height + 0.75), w)]
    polys = [_frontal(cam, 0.0, zp, arm) for arm in arms]
    canvas.fill(polys, TRAIN, TYRE_COLOUR, TEX_METAL, instance)
    return polys


def _draw_vehicle(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, kind: str, x: float, z0: float,
                  size: tuple, oncoming: bool) -> None:
    """One vehicle instance: end tyres, body faces, details, contact shadow, outline."""
    label = VEHICLE_LABELS[kind]
    instance = canvas.new_instance(label)
    body = _jitter(rng, _pick(rng, VEHICLE_COLOURS))
    x0, x1 = x - size[1] / 2, x + size[1] / 2
    plan = _vehicle_plan(rng, kind, x0, x1, z0, size, body, oncoming)
    zt = z0 + 0.25 * min(size[0], 4.0)
    tyres = list(_front_quads(cam, zt, [x0 + 0.08, x1 - 0.33], [x0 + 0.33, x1 - 0.08], 0.0, 0.55))
    canvas.fill(tyres, label, TYRE_COLOUR, TEX_PAINT, instance)
    polys = list(tyres)
    if kind == "train":
        polys += _draw_pantograph(canvas, cam, (x0, x1), z0, size[2], instance)
    for box in plan.boxes:
        for face, shade in _box_faces(cam, box):
            canvas.fill([face], label, _scaled(box.colour, shade), TEX_PAINT, instance)
            polys.append(face)
    polys += _draw_vehicle_details(canvas, cam, plan, label, instance, oncoming)
    if kind in ("bus", "train"):
        _draw_transit_end(canvas, cam, rng, kind, (x0, x1), z0, size[2], instance)
    canvas.shadows.append((_ground_quad(cam, x0 - 0.2, x1 + 0.2, z0 - 0.3, z0 + size[0]), 0.5))
    outline = _outline(polys, cam.height, cam.width)
    if outline is not None:
        canvas.record(label, outline)


def _vehicle_kinds(rng: np.random.Generator) -> list[str]:
    """Which road vehicles appear in this scene (biggest first, to place them first)."""
    kinds = [k for k in ("truck", "bus", "caravan", "trailer") if rng.random() < PRESENCE[k]]
    if rng.random() < PRESENCE["cars"]:
        kinds += ["car"] * int(rng.integers(1, 8))
    return kinds


def _vehicle_slots(street: _Street) -> list[tuple[int, float, bool]]:
    """Candidate (occupancy key, centre X, oncoming) positions: lanes and parking spots."""
    slots = []
    for i in range(street.n_lanes):
        slots.append((i, -street.road[0] + (i + 0.5) * street.lane_width, i < street.oncoming_lanes))
    for side, sign in SIDES:
        if street.guard_rail[side]:
            continue
        key = (-1 - side) if street.curb[side] > street.road[side] else (0 if side == 0 else street.n_lanes - 1)
        slots.append((key, sign * (street.curb[side] - 1.15), False))
    return slots


def _free(occupied: dict[int, list[tuple[float, float]]], key: int, z0: float, z1: float) -> bool:
    """True when the depth range is free in that lane or parking slot (with a gap)."""
    return all(z1 + 1.5 < a or z0 > b + 1.5 for a, b in occupied.get(key, []))


def _vehicle_items(cam: _Camera, street: _Street, rng: np.random.Generator) -> list[tuple[float, _DrawFn]]:
    """Cars, trucks, buses, caravans, trailers in lanes or parked, and a tram on its rails."""
    occupied: dict[int, list[tuple[float, float]]] = {}
    items = []
    kinds = _vehicle_kinds(rng)
    if street.rail_x is not None and rng.random() < PRESENCE["train_on_rails"]:
        lane = int(round((street.rail_x + street.road[0]) / street.lane_width - 0.5))
        kinds.insert(0, ("train", (lane, street.rail_x, lane < street.oncoming_lanes)))
    slots = _vehicle_slots(street)
    for kind in kinds:
        kind, fixed = kind if isinstance(kind, tuple) else (kind, None)
        size = tuple(rng.uniform(*r) for r in VEHICLE_SIZES[kind])
        z_max = 60.0 if kind == "car" else 45.0
        for _ in range(8):
            key, x, oncoming = fixed or slots[int(rng.integers(len(slots)))]
            if key < 0 and kind in ("bus", "truck", "train"):
                continue
            z0 = _log_uniform(rng, street.z_bottom * 0.9, z_max)
            if _free(occupied, key, z0, z0 + size[0]):
                occupied.setdefault(key, []).append((z0, z0 + size[0]))
                x += rng.uniform(-0.25, 0.25) if fixed is None else 0.0
                items.append((z0, functools.partial(_draw_vehicle, kind=kind, x=x, z0=z0, size=size,
                                                    oncoming=oncoming)))
                break
    return items


def _draw_objects(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """Collect every standing object and draw them far to near."""
    items = []
    for collect in (_tree_items, _pole_items, _static_items, _person_items, _two_wheeler_items, _vehicle_items):
        items += collect(cam, street, rng)
    items.sort(key=lambda item: -item[0])
    for _, draw in items:
        draw(canvas, cam, rng)


# --------------------------------------------------------------------------
# Image-space overlays: ego vehicle hood and rectification border
# --------------------------------------------------------------------------


def _draw_ego_hood(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Curved bonnet band at the bottom of the image (ego vehicle)."""
    h, w = cam.height, cam.width
    depth = h * rng.uniform(0.06, 0.14)
    xs = np.linspace(-0.05 * w, 1.05 * w, 24)
    top = h - depth + depth * 0.6 * ((xs - w / 2) / (w / 2)) ** 2
    hood = np.concatenate((np.stack((xs, top), -1), [[1.05 * w, h + 1.0], [-0.05 * w, h + 1.0]]))
    colour = _jitter(rng, _pick(rng, EGO_HOOD_COLOURS))
    canvas.fill([hood], EGO_VEHICLE, colour, TEX_PAINT, record=True)
    glare = np.concatenate((np.stack((xs, top + depth * 0.25), -1), np.stack((xs[::-1], top[::-1] + depth * 0.4), -1)))
    canvas.fill([glare], EGO_VEHICLE, _scaled(colour, 1.4), TEX_PAINT)


def _draw_border(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Thin dark wedges at the left/right (and sometimes bottom) image edges."""
    h, w = cam.height, cam.width
    a, b, c, d = (w * rng.uniform(0.003, 0.02) for _ in range(4))
    strips = [np.array([[-1, -1], [a, -1], [b, h], [-1, h]], float),
              np.array([[w, -1], [w - 1 - c, -1], [w - 1 - d, h], [w, h]], float)]
    if rng.random() < 0.4:
        e = h * rng.uniform(0.005, 0.02)
        strips.append(np.array([[-1, h], [-1, h - 1 - e], [w, h - 1 - e * 0.3], [w, h]], float))
    canvas.fill(strips, RECTIFICATION_BORDER, _jitter(rng, (8.0, 8.0, 10.0), 4.0), TEX_PAINT, record=True)


def _draw_overlays(canvas: _Canvas, cam: _Camera, rng: np.random.Generator) -> None:
    """Void regions that sit on top of the scene."""
    if rng.random() < PRESENCE["ego_vehicle"]:
        _draw_ego_hood(canvas, cam, rng)
    if rng.random() < PRESENCE["rectification_border"]:
        _draw_border(canvas, cam, rng)


def _add_building_shadow(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """Shadow of one building row falling across part of the street."""
    sides = [(s, g) for s, g in SIDES if street.buildings[s]]
    if not sides or rng.random() > PRESENCE["building_shadow"]:
        return
    side, sign = sides[int(rng.integers(len(sides)))]
    reach = street.line[side] + street.road[1 - side] * rng.uniform(-0.8, 0.9)
    z0 = _log_uniform(rng, street.z_bottom, 60.0)
    quad = _ground_quad(cam, sign * street.line[side], sign * (street.line[side] - reach), z0,
                        z0 + rng.uniform(10.0, 80.0))
    canvas.shadows.append((quad, rng.uniform(0.55, 0.8)))


# --------------------------------------------------------------------------
# Image composition: base colour, texture, nuisance
# --------------------------------------------------------------------------


def _smooth_noise(rng: np.random.Generator, h: int, w: int, cell: float) -> np.ndarray:
    """Unit-ish smooth noise with blobs of about ``cell`` pixels."""
    gh, gw = int(h / cell) + 2, int(w / cell) + 2
    grid = rng.standard_normal((gh, gw), dtype=np.float32)
    return cv2.resize(grid, (w, h), interpolation=cv2.INTER_LINEAR) * np.float32(1.5)


def _fine_noise(rng: np.random.Generator, h: int, w: int, count: int) -> list[np.ndarray]:
    """``count`` per-pixel Gaussian noise fields as shifted views of one draw.

    Random bytes mapped through a Gaussian quantile table are ~20x cheaper than
    ``standard_normal``; shifting one field by a few rows gives near-independent
    fields for the texture and the three sensor channels.
    """
    n = h * w
    shifts = [0] + sorted(int(s) for s in rng.integers(3 * w + 7, 9 * w + 13, count - 1))
    raw = np.frombuffer(rng.bytes(n + shifts[-1] + 1), np.uint8).reshape(1, -1)
    flat = cv2.LUT(raw, GAUSSIAN_QUANTILES).ravel()
    return [flat[s:s + n].reshape(h, w) for s in shifts]


def _code_table(canvas: _Canvas) -> np.ndarray:
    """Per-code float32 rows: colour (3), noise amplitudes (3), tint (3), shadow receiver (1)."""
    textures = np.array([e[3] for e in canvas.entries], np.intp)
    table = np.zeros((len(textures), 12), np.float32)
    table[:, 0:3] = [e[4] for e in canvas.entries]
    table[:, 3:6] = TEXTURE_AMPLITUDES[textures]
    table[:, 6:9] = TEXTURE_TINTS[textures]
    table[:, 9] = SHADOW_RECEIVERS[textures]
    return table


def _base_and_texture(canvas: _Canvas, rng: np.random.Generator, fine: np.ndarray) -> list[np.ndarray]:
    """Base colours, texture-family noise and cast shadows as three float32 (H, W) planes.

    Working on planes keeps every array contiguous, which is much faster than
    interleaved RGB for the per-pixel arithmetic.
    """
    h, w = canvas.codes.shape
    planes = np.take(_code_table(canvas).T.copy(), canvas.codes.astype(np.intp), axis=1)  # (12, H, W)
    lum = planes[3] * fine
    lum += planes[4] * _smooth_noise(rng, h, w, max(2.0, w / 200.0))
    lum += planes[5] * _smooth_noise(rng, h, w, max(5.0, w / 40.0))
    shade = None
    if canvas.shadows:
        shade = np.ones((h, w), np.float32)
        for poly, factor in canvas.shadows:
            cv2.fillPoly(shade, [_to_int(poly)], float(factor))
        shade -= 1.0
        shade *= planes[9]  # only ground surfaces receive shadows
        shade += 1.0
    channels = []
    for c in range(3):
        channel = lum * planes[6 + c]
        channel += planes[c]
        if shade is not None:
            channel *= shade
        channels.append(channel)
    return channels


def _apply_camera(channels: list[np.ndarray], cam: _Camera, look: _Look, sensor: list[np.ndarray]) -> np.ndarray:
    """Illumination, white balance, haze, blur and sensor noise per plane; returns uint8 RGB."""
    rows = np.arange(cam.height, dtype=np.float32)
    weight = (look.haze * np.exp(-np.abs(rows - cam.horizon) / (0.2 * cam.height))).astype(np.float32)[:, None]
    sigma = np.float32(look.noise_sigma)
    out = []
    for channel, gain, haze, noise in zip(channels, look.gains, look.haze_colour, sensor):
        channel *= (1.0 - weight) * np.float32(gain)
        channel += weight * np.float32(haze)
        if look.blur_sigma >= 0.3:
            channel = cv2.GaussianBlur(channel, (0, 0), look.blur_sigma)
        channel += sigma * noise
        np.clip(channel, 0.0, 255.0, out=channel)
        out.append(channel.astype(np.uint8))
    return cv2.merge(out)


def _compose_image(canvas: _Canvas, cam: _Camera, look: _Look, rng: np.random.Generator) -> np.ndarray:
    """Render the RGB image from the region codes."""
    fields = _fine_noise(rng, cam.height, cam.width, 4)
    channels = _base_and_texture(canvas, rng, fields[0])
    return _apply_camera(channels, cam, look, fields[1:])


# --------------------------------------------------------------------------
# Public entry point
# --------------------------------------------------------------------------


def _draw_sky(canvas: _Canvas, cam: _Camera, look: _Look) -> None:
    """Sky gradient as horizontal bands, top colour to horizon colour (image only)."""
    edges = np.linspace(0.0, cam.horizon + 0.1 * cam.height, SKY_BANDS + 1)
    top, horizon = np.asarray(look.sky_top), np.asarray(look.sky_horizon)
    bands = []
    for i in range(1, SKY_BANDS):
        colour = tuple(float(c) for c in top + (horizon - top) * (i / (SKY_BANDS - 1)) ** 1.25)
        quad = np.array([[-1, edges[i]], [cam.width, edges[i]], [cam.width, edges[i + 1]], [-1, edges[i + 1]]])
        bands.append((quad, colour))
    for quad, colour in bands:
        canvas.fill([quad], SKY, colour, TEX_SKY)


def _draw_background(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, rng: np.random.Generator) -> None:
    """Sky, ground, distant band and the street surface (below every standing object)."""
    _draw_sky(canvas, cam, look)
    _draw_ground(canvas, cam, street, rng)
    _draw_distant_band(canvas, cam, street, rng)
    _draw_road(canvas, cam, street, look, rng)
    _draw_markings(canvas, cam, street, look, rng)
    _draw_sidewalks(canvas, cam, street, look, rng)


def render_scene(rng: np.random.Generator, height: int, width: int) -> Scene:
    """Render one random street scene of ``height`` x ``width`` pixels.

    The result depends only on the state of ``rng`` (same seed, same arrays).
    Geometry is defined in metres and projected, so it scales with the size.
    """
    if not isinstance(rng, np.random.Generator):
        raise TypeError("rng must be a numpy.random.Generator")
    height, width = int(height), int(width)
    if height < MIN_SIZE or width < MIN_SIZE:
        raise ValueError(f"image must be at least {MIN_SIZE}x{MIN_SIZE}, got {height}x{width}")
    cam = _random_camera(rng, height, width)
    street = _random_street(rng, cam)
    look = _random_look(rng, width)
    canvas = _Canvas(height, width, SKY, look.sky_top, TEX_SKY)
    _draw_background(canvas, cam, street, look, rng)
    _draw_roadside(canvas, cam, street, rng)
    _add_building_shadow(canvas, cam, street, rng)
    _draw_objects(canvas, cam, street, rng)
    _draw_overlays(canvas, cam, rng)
    image = _compose_image(canvas, cam, look, rng)
    cs, mp, inst = canvas.label_maps()
    return Scene(image=image, cityscapes_ids=cs, mapillary_ids=mp, instance_ids=inst,
                 polygons=tuple(canvas.polygons))
