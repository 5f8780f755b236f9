"""Road markings drawn only for Mapillary, all in the scene's lane paint (the lane lines and the zebra
crosswalk are shared with Cityscapes and drawn in ``background``).

Markings on the carriageway: shoulder edge lines, stop lines, give-way rows and single give-way
triangles, the edge lines of a plain crossing (other marking), arrows of six kinds in the lanes,
words, diamond symbols, a zigzag line along a curb, diagonal hatching or the chevrons before a
traffic island, and bicycle symbols on the cycle tracks. Marking-only classes are the same paint off
the carriageway: the dashed divider of a shared path, a zebra across a side road, the bay lines and
words of a parking lot (and the shared parking strips' bay lines).

Every marking has the same colour and texture; siblings differ by shape (arrow kinds, hatch patterns,
letters), size and place (across the lanes, in one lane, along a curb)."""

from __future__ import annotations

from types import MappingProxyType

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import _circle, _ground_quad, _ground_quads_x, _limb, _on_ground, _visible
from topics.data.scene.labels import (
    ARROW_LEFT,
    ARROW_OTHER,
    ARROW_RIGHT,
    ARROW_SPLIT_LEFT,
    ARROW_SPLIT_RIGHT,
    ARROW_STRAIGHT,
    BAY_LINE,
    GIVE_WAY_ROW,
    GIVE_WAY_SINGLE,
    HATCHED_CHEVRON,
    HATCHED_DIAGONAL,
    LANE_SOLID,
    LANE_ZIGZAG,
    MARKING_TEXT,
    OFF_ROAD_TEXT,
    OTHER_MARKING,
    PATH_DASHED,
    SIDE_ROAD_ZEBRA,
    STOP_LINE,
    SYMBOL_BICYCLE,
    SYMBOL_OTHER,
    SceneLabel,
)
from topics.data.scene.look import _Look
from topics.data.scene.palette import TEX_PAINT
from topics.data.scene.presence import MAPILLARY_PRESENCE
from topics.data.scene.street import SIDES, _ego_lanes, _Street, _StreetDetail
from topics.data.scene.surfaces import CROSSING_LENGTH, LOT_ROWS

ARROW_LABELS = MappingProxyType({
    "left": ARROW_LEFT, "right": ARROW_RIGHT, "straight": ARROW_STRAIGHT, "split_left": ARROW_SPLIT_LEFT,
    "split_right": ARROW_SPLIT_RIGHT, "other": ARROW_OTHER,
})
#: Arrow kinds and their odds by the lane's place among the lanes of the camera's direction.
ARROW_ODDS = MappingProxyType({
    "only": (("left", "right", "straight", "split_left", "split_right", "other"), (1 / 6,) * 6),
    "leftmost": (("left", "split_left", "straight", "other"), (0.35, 0.25, 0.15, 0.25)),
    "rightmost": (("right", "split_right", "straight", "other"), (0.35, 0.25, 0.15, 0.25)),
    "middle": (("straight", "split_left", "split_right"), (0.4, 0.3, 0.3)),
})
SHAFT_WIDTH, HEAD_WIDTH, HEAD_LENGTH = 0.3, 0.9, 1.3

#: 3 x 5 block letters (rows top to bottom) of the words painted on the road and in parking lots.
GLYPHS = MappingProxyType({
    "A": ("010", "101", "111", "101", "101"), "B": ("110", "101", "110", "101", "110"),
    "E": ("111", "100", "111", "100", "111"), "I": ("111", "010", "010", "010", "111"),
    "L": ("100", "100", "100", "100", "111"), "O": ("111", "101", "101", "101", "111"),
    "P": ("111", "101", "111", "100", "100"), "S": ("111", "100", "111", "001", "111"),
    "T": ("111", "010", "010", "010", "010"), "U": ("101", "101", "101", "101", "111"),
    "W": ("101", "101", "101", "111", "101"), "X": ("101", "101", "010", "101", "101"),
})
ROAD_WORDS = ("BUS", "STOP", "SLOW", "TAXI")
LOT_WORDS = ("P", "EXIT", "BUS")
TRACK_WORDS = ("SLOW", "BUS", "STOP")
CELL = (0.2, 0.6)  # letter cell in metres across and along the road: road letters are elongated
TRACK_CELL = (0.1, 0.45)  # smaller letters fit a cycle track


def _head(base, direction, width: float, length: float) -> np.ndarray:
    """Triangular arrow head on ``base`` pointing along ``direction`` (local metres)."""
    d = np.asarray(direction, float)
    d = d / np.hypot(*d)
    n = np.array([-d[1], d[0]]) * width / 2
    b = np.asarray(base, float)
    return np.array([b + n, b + d * length, b - n])


def _arrow_parts(kind: str) -> list[np.ndarray]:
    """Local (across, along) polygons of an arrow of ``kind``, 5 m long, tail at the origin."""
    def branch(direction: float, start: float) -> list[np.ndarray]:
        elbow = (direction * 0.75, start + 0.9)
        return [_limb((0.0, start), elbow, SHAFT_WIDTH), _head(elbow, (direction, 0.35), HEAD_WIDTH, 1.0)]

    straight = [_limb((0.0, 0.0), (0.0, 3.7), SHAFT_WIDTH), _head((0.0, 3.7), (0.0, 1.0), HEAD_WIDTH, HEAD_LENGTH)]
    stem = [_limb((0.0, 0.0), (0.0, 2.4), SHAFT_WIDTH)]
    return {
        "straight": straight, "left": stem + branch(-1.0, 2.25), "right": stem + branch(1.0, 2.25),
        "split_left": straight + branch(-1.0, 1.6), "split_right": straight + branch(1.0, 1.6),
        "other": stem + branch(-1.0, 2.25) + branch(1.0, 2.25),
    }[kind]


def _word_cells(word: str, cell: tuple[float, float] = CELL) -> np.ndarray:
    """Local rectangles (n, 4, 2) of a word's block letters side by side, centred on u = 0, the letters'
    tops toward +v (the far end on the ground, up on a sign)."""
    cw, ch = cell
    gap = 0.75 * cw
    pitch = 3 * cw + gap
    left = -(len(word) * pitch - gap) / 2
    rects = []
    for k, letter in enumerate(word):
        for row, bits in enumerate(GLYPHS[letter]):
            v0 = (4 - row) * ch  # the top row is the far end
            for col, bit in enumerate(bits):
                if bit == "1":
                    u0 = left + k * pitch + col * cw
                    rects.append(((u0, v0), (u0 + cw, v0), (u0 + cw, v0 + ch), (u0, v0 + ch)))
    return np.array(rects, float)


def _paint(canvas: _Canvas, cam: _Camera, label: SceneLabel, look: _Look, x: float, z: float,
           parts, y: float = 0.0) -> None:
    """Paint local (across, along) shapes on the ground at (x, z)."""
    canvas.fill([_on_ground(cam, x, z, part, y) for part in parts], label, look.paint, TEX_PAINT)


def _ego_lane_centres(street: _Street, detail: _StreetDetail) -> list[float]:
    """X centres of the lanes in the camera's direction of travel."""
    x0, _ = _ego_lanes(street)
    return [x0 + (i + 0.5) * street.lane_width for i in range(street.n_lanes - street.oncoming_lanes)]


def _draw_lines_across(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Shoulder edge lines, the stop line or give-way row, and the edge lines of the plain crossing."""
    z_limit = min(street.z_far, cam.focal * 0.14 / 0.5)  # beyond this a line is under half a pixel
    edges = [_ground_quad(cam, sign * (street.road[side] - detail.shoulder[side]) - 0.07,
                          sign * (street.road[side] - detail.shoulder[side]) + 0.07, street.z_near, z_limit)
             for side, sign in SIDES if detail.shoulder[side]]
    canvas.fill(edges, LANE_SOLID, look.paint, TEX_PAINT)
    x0, x1 = _ego_lanes(street)
    if detail.stop_line_z is not None:
        z = detail.stop_line_z
        canvas.fill([_ground_quad(cam, x0, x1, z, z + 0.45)], STOP_LINE, look.paint, TEX_PAINT)
    if detail.give_way_z is not None:
        teeth = [np.array([(u - 0.25, 0.6), (u + 0.25, 0.6), (u, 0.0)]) for u in np.arange(x0 + 0.4, x1 - 0.3, 0.9)]
        _paint(canvas, cam, GIVE_WAY_ROW, look, 0.0, detail.give_way_z, teeth)
    if detail.plain_crosswalk_z is not None:
        z = detail.plain_crosswalk_z
        lines = _ground_quads_x(cam, -street.road[0], street.road[1], np.array([z, z + CROSSING_LENGTH - 0.15]),
                                np.array([z + 0.15, z + CROSSING_LENGTH]))
        canvas.fill(list(lines), OTHER_MARKING, look.paint, TEX_PAINT)


def _draw_arrows(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """One or two rows of arrows in the lanes of the camera's direction, kinds by the lane's place."""
    rng = detail.rng
    if rng.random() > MAPILLARY_PRESENCE["arrows"]:
        return
    centres = _ego_lane_centres(street, detail)
    z = rng.uniform(max(street.z_bottom * 1.1, 5.0), 20.0)
    rows = [z] + ([z + rng.uniform(15.0, 25.0)] if rng.random() < 0.4 else [])
    for i, x in enumerate(centres):
        place = "only" if len(centres) == 1 else ("leftmost" if i == 0 else
                                                  "rightmost" if i == len(centres) - 1 else "middle")
        kinds, odds = ARROW_ODDS[place]
        kind = kinds[int(rng.choice(len(kinds), p=odds))]
        for z_row in rows:
            if rng.random() < 0.8:
                _paint(canvas, cam, ARROW_LABELS[kind], look, x, z_row, _arrow_parts(kind))


def _draw_lane_symbols(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A single give-way triangle, a word and a diamond, each in a lane of the camera's direction."""
    rng = detail.rng
    centres = _ego_lane_centres(street, detail)
    near = max(street.z_bottom * 1.1, 5.0)
    shapes = (
        ("give_way_single", GIVE_WAY_SINGLE, [np.array([(-0.7, 5.0), (0.7, 5.0), (0.0, 0.0)])]),
        ("marking_text", MARKING_TEXT, list(_word_cells(ROAD_WORDS[int(rng.integers(len(ROAD_WORDS)))]))),
        ("symbol_other", SYMBOL_OTHER, [np.array([(0.0, 0.0), (0.5, 2.0), (0.0, 4.0), (-0.5, 2.0)])]),
    )
    for key, label, parts in shapes:
        if rng.random() < MAPILLARY_PRESENCE[key]:
            x = centres[int(rng.integers(len(centres)))]
            _paint(canvas, cam, label, look, x, rng.uniform(near, 25.0), parts)


def _draw_zigzag(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """A zigzag line inside one road edge (no stopping)."""
    rng = detail.rng
    if rng.random() > MAPILLARY_PRESENCE["zigzag"]:
        return
    side, sign = SIDES[int(rng.integers(2))]
    z0 = rng.uniform(street.z_near, 15.0)
    zs = np.arange(z0, z0 + rng.uniform(10.0, 25.0), 1.5)
    xs = sign * (street.road[side] - 0.45 + 0.25 * (-1.0) ** np.arange(len(zs)))
    points = np.stack((xs, zs), -1)
    parts = [_limb(a, b, 0.12) for a, b in zip(points[:-1], points[1:])]
    _paint(canvas, cam, LANE_ZIGZAG, look, 0.0, 0.0, parts)


def _draw_centre_hatching(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Diagonal hatching between two solid lines, or the chevrons leading to a traffic island."""
    if detail.centre not in ("hatched", "island"):
        return
    rng, cx = detail.rng, detail.centre_x
    if detail.centre == "hatched":
        z0, z1 = detail.centre_z
        half = rng.uniform(0.6, 1.3)
        rise = 3.0 * half  # stripes slant steeply along the road so perspective keeps them diagonal
        stripes = [np.array([(-half, v), (-half, v + 0.5), (half, v + 0.5 + rise), (half, v + rise)])
                   for v in np.arange(0.0, z1 - z0 - rise, rng.uniform(2.0, 3.0))]
        _paint(canvas, cam, HATCHED_DIAGONAL, look, cx, z0, stripes)
        rims = [np.array([(s * half - 0.07, 0.0), (s * half + 0.07, 0.0), (s * half + 0.07, z1 - z0),
                          (s * half - 0.07, z1 - z0)]) for s in (-1.0, 1.0)]
    else:
        z1 = detail.centre_z[0]
        z0 = max(street.z_near, z1 - rng.uniform(8.0, 14.0))
        half, length = 0.9, z1 - z0
        stripes = [part for v in np.arange(0.5, length - 0.6, 1.8)
                   for part in (_limb((0.0, v), (-half * v / length, v + 0.6), 0.3),
                                _limb((0.0, v), (half * v / length, v + 0.6), 0.3))]
        _paint(canvas, cam, HATCHED_CHEVRON, look, cx, z0, stripes)
        rims = [_limb((0.0, 0.0), (s * half, length), 0.14) for s in (-1.0, 1.0)]
    _paint(canvas, cam, LANE_SOLID, look, cx, z0, rims)


def _draw_bicycle_symbols(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Bicycle symbols along each cycle track, a word on it, and the dashed divider of the shared path
    beside it."""
    rng = detail.rng
    wheels = [_circle((0.0, 0.45), 0.28, 0.45, 10), _circle((0.0, 2.05), 0.28, 0.45, 10)]
    bike = wheels + [_limb((0.0, 0.5), (0.0, 2.0), 0.1), _limb((0.0, 1.6), (0.3, 2.1), 0.1)]
    h = street.curb_height
    for side, sign in SIDES:
        width = detail.bike_lane[side]
        if not width:
            continue
        x = sign * (street.curb[side] + width / 2)
        for z in np.arange(rng.uniform(street.z_near, 12.0), 60.0, rng.uniform(12.0, 20.0)):
            _paint(canvas, cam, SYMBOL_BICYCLE, look, x, z, bike, h)
        if rng.random() < 0.7:
            _draw_dashes(canvas, cam, street, look, sign * (street.curb[side] + width), rng)
        if rng.random() < MAPILLARY_PRESENCE["track_text"]:
            word = _word_cells(TRACK_WORDS[int(rng.integers(len(TRACK_WORDS)))], TRACK_CELL)
            _paint(canvas, cam, OFF_ROAD_TEXT, look, x, rng.uniform(max(street.z_bottom, 5.0), 20.0), list(word), h)


def _draw_dashes(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, x: float,
                 rng: np.random.Generator) -> None:
    """A dashed divider at X = x on the sidewalk (marking-only)."""
    zs = np.arange(street.z_near + rng.uniform(0.0, 2.0), 60.0, 2.0)
    dashes = _ground_quads_x(cam, x - 0.05, x + 0.05, zs, zs + 1.0, street.curb_height)
    canvas.fill(_visible(dashes), PATH_DASHED, look.paint, TEX_PAINT)


def _draw_marking_only(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look, detail: _StreetDetail) -> None:
    """Paint off the carriageway: a shared-path divider, a zebra across the side road, the bays and a
    word in the parking lot."""
    rng = detail.rng
    h = street.curb_height
    for side, sign in SIDES:
        if not detail.bike_lane[side] and street.walk[side] - street.curb[side] >= 2.5 \
                and rng.random() < MAPILLARY_PRESENCE["path_dashes"]:
            _draw_dashes(canvas, cam, street, look, sign * (street.curb[side] + street.walk[side]) / 2, rng)
    if detail.service_lane is not None:
        side, z0, z1 = detail.service_lane
        sign = SIDES[side][1]
        if rng.random() < MAPILLARY_PRESENCE["side_road_zebra"]:
            zs = np.arange(z0 + 0.3, z1 - 0.4, 1.0)
            stripes = _ground_quads_x(cam, sign * (street.curb[side] + 0.3), sign * (street.walk[side] - 0.3), zs,
                                      zs + 0.5, 0.03)
            canvas.fill(_visible(stripes), SIDE_ROAD_ZEBRA, look.paint, TEX_PAINT)

    if detail.parking_lot is not None:
        side, z0, z1 = detail.parking_lot
        sign, start = SIDES[side][1], street.walk[side]
        zs = np.arange(z0, z1, 2.5)
        lines = []
        for near, far, kind in LOT_ROWS:
            if kind == "bays":
                lines += _visible(_ground_quads_x(cam, sign * (start + near), sign * (start + far), zs, zs + 0.12, h))
        canvas.fill(lines, BAY_LINE, look.paint, TEX_PAINT)
        if rng.random() < MAPILLARY_PRESENCE["lot_text"]:
            aisle = next((near + far) / 2 for near, far, kind in LOT_ROWS if kind == "aisle")
            word = LOT_WORDS[int(rng.integers(len(LOT_WORDS)))]
            _paint(canvas, cam, OFF_ROAD_TEXT, look, sign * (start + aisle), rng.uniform(z0, (z0 + z1) / 2),
                   list(_word_cells(word)), h)


def _draw_mapillary_markings(canvas: _Canvas, cam: _Camera, street: _Street, look: _Look,
                             detail: _StreetDetail) -> None:
    """Every Mapillary-only marking, over the Mapillary-only surfaces."""
    _draw_lines_across(canvas, cam, street, look, detail)
    _draw_centre_hatching(canvas, cam, street, look, detail)
    _draw_arrows(canvas, cam, street, look, detail)
    _draw_lane_symbols(canvas, cam, street, look, detail)
    _draw_zigzag(canvas, cam, street, look, detail)
    _draw_bicycle_symbols(canvas, cam, street, look, detail)
    _draw_marking_only(canvas, cam, street, look, detail)
