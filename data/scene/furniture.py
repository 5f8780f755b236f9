"""Street furniture (depth-sorted objects on the sidewalks): trees, poles carrying a sign, a traffic
light or a lamp head, and bins and benches (static). For Mapillary the shared lamp head is a street
light, the shared three-lamp light general upright and the two-lamp one a pedestrian light; and
more poles carry the other traffic-light kinds (single, horizontal on a mast arm, cyclists, other),
parking signs, direction signs on sign frames, banners and CCTV cameras, beside tall utility poles
and the temporary signs of road works.

Siblings share a family: supports are grey metal, traffic-light housings and lamps one palette,
traffic-sign faces one palette with grey metal backs; kinds differ by shape, size and height."""

from __future__ import annotations

import functools
from types import MappingProxyType

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import (
    Polygon,
    _blob,
    _circle,
    _depth_in_view,
    _front_quads,
    _frontal,
    _ground_quad,
    _limb,
    _log_uniform,
    _min_width,
    _outline,
)
from topics.data.scene.labels import (
    BANNER,
    CCTV_CAMERA,
    DIRECTION_BACK,
    DIRECTION_FRONT,
    LIGHT_CYCLISTS,
    LIGHT_HORIZONTAL,
    LIGHT_OTHER,
    LIGHT_PEDESTRIANS,
    LIGHT_UPRIGHT,
    PARKING_SIGN,
    POLE,
    SIGN_BACK,
    SIGN_FRAME,
    SIGN_FRONT,
    STATIC,
    STREET_LIGHT,
    TEMPORARY_SIGN_BACK,
    TEMPORARY_SIGN_FRONT,
    TERRAIN,
    TRAFFIC_LIGHT,
    UTILITY_POLE,
    VEGETATION,
    SceneLabel,
)
from topics.data.scene.markings import _word_cells
from topics.data.scene.palette import (
    HEAD_LIGHT,
    LAMP_OFF,
    LAMP_ON_COLOURS,
    LIGHT_HOUSING_COLOURS,
    METAL_COLOURS,
    SIGN_FRONT_COLOURS,
    STATIC_COLOURS,
    STREET_OBJECT_COLOURS,
    TERRAIN_COLOURS,
    TEX_BARK,
    TEX_FABRIC,
    TEX_FOLIAGE,
    TEX_GLASS,
    TEX_GRASS,
    TEX_METAL,
    TEX_PAINT,
    TRUNK_COLOURS,
    VEGETATION_COLOURS,
    VEHICLE_GLASS,
    Colour,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import MAPILLARY_PRESENCE, PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail

#: Odds of what a pole carries.
POLE_KINDS = ("sign", "light", "lamp")
POLE_KIND_PROBS = (0.4, 0.42, 0.18)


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
                        top: float, mapillary: bool = False) -> list[Polygon]:
    """Housing with three lamps hanging from ``top``; returns the housing outline.

    For Mapillary a three-lamp light is general upright and a two-lamp one a pedestrian light whose
    square lamps show a figure; ``rng`` is drawn from exactly as for Cityscapes.
    """
    w, h = 0.32, rng.choice([0.9, 0.65])
    label = TRAFFIC_LIGHT if not mapillary else (LIGHT_UPRIGHT if h > 0.8 else LIGHT_PEDESTRIANS)
    housing = _front_quads(cam, z, x - w / 2, x + w / 2, top - h, top)[0]
    canvas.fill([housing], label, _jitter(rng, _pick(rng, LIGHT_HOUSING_COLOURS), 4.0), TEX_METAL,
                record=True)
    if rng.random() < 0.25:  # seen from behind: no lamps
        return [housing]
    n = 3 if h > 0.8 else 2
    lit = int(rng.integers(n))
    for i in range(n):
        centre = (0.0, top - h * (i + 0.5) / n)
        colour = LAMP_ON_COLOURS[(i + 3 - n) % 3] if i == lit else LAMP_OFF
        if label is LIGHT_PEDESTRIANS:
            lamp = _frontal(cam, x, z, np.array([(-0.1, -0.1), (0.1, -0.1), (0.1, 0.1), (-0.1, 0.1)]) + centre)
            figure = _frontal(cam, x, z, _limb((0.0, centre[1] - 0.07), (0.0, centre[1] + 0.06), 0.04))
            canvas.fill([lamp], label, _jitter(rng, colour, 4.0), TEX_PAINT)
            canvas.fill([figure], label, LAMP_OFF, TEX_PAINT)
        else:
            lamp = _frontal(cam, x, z, _circle(centre, 0.09, n=10))
            canvas.fill([lamp], label, _jitter(rng, colour, 4.0), TEX_PAINT)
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
               kind: str, toward_road: float, mapillary: bool = False) -> None:
    """A grey pole carrying a sign, a traffic light (maybe on a mast arm) or a lamp head.

    For Mapillary the lamp head is a street light with a lit lens and the lights take their kinds.
    """
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    top = {"sign": rng.uniform(2.6, 3.6), "light": rng.uniform(3.2, 4.5), "lamp": rng.uniform(5.0, 8.0)}[kind]
    width = _min_width(cam, z, rng.uniform(0.1, 0.18))
    canvas.fill([_front_quads(cam, z, x - width / 2, x + width / 2, base, base + top)[0]], POLE, metal,
                TEX_METAL, record=True)
    if kind == "lamp":
        head = _front_quads(cam, z, x - 0.05, x + toward_road * 0.9, base + top - 0.15, base + top)[0]
        canvas.fill([head], STREET_LIGHT if mapillary else POLE, _scaled(metal, 0.8), TEX_METAL, record=True)
        if mapillary:
            lens = _front_quads(cam, z, x + toward_road * 0.45, x + toward_road * 0.85, base + top - 0.2,
                                base + top - 0.13)
            canvas.fill(list(lens), STREET_LIGHT, HEAD_LIGHT, TEX_PAINT)
    elif kind == "sign" or rng.random() < 0.3:
        _draw_sign(canvas, cam, rng, x, z, base + (top if kind == "sign" else 2.4) - 0.35)
    if kind == "light":
        _draw_traffic_light(canvas, cam, rng, x, z, base + top, mapillary)
        if rng.random() < 0.3:
            reach = x + toward_road * rng.uniform(2.0, 4.5)
            arm = _front_quads(cam, z, min(x, reach), max(x, reach), base + top - 0.12, base + top)[0]
            canvas.fill([arm], POLE, metal, TEX_METAL, record=True)
            _draw_traffic_light(canvas, cam, rng, reach, z, base + top - 0.12, mapillary)


def _pole_items(cam: _Camera, street: _Street, rng: np.random.Generator,
                mapillary: bool = False) -> list[tuple[float, _DrawFn]]:
    """Poles near the curbs, each with a sign, a traffic light or a lamp head (Mapillary kinds if asked)."""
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
                                           toward_road=-sign, mapillary=mapillary)))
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


# --------------------------------------------------------------------------
# Drawn only for Mapillary
# --------------------------------------------------------------------------

#: Mapillary-only traffic-light kinds: housing (width, height) and lamp centres (across, down from the top).
LIGHT_KINDS = MappingProxyType({
    "single": (TRAFFIC_LIGHT, (0.34, 0.36), ((0.0, 0.18),)),
    "horizontal": (LIGHT_HORIZONTAL, (0.95, 0.34), ((-0.3, 0.17), (0.0, 0.17), (0.3, 0.17))),
    "cyclists": (LIGHT_CYCLISTS, (0.26, 0.6), ((0.0, 0.15), (0.0, 0.45))),
    "other": (LIGHT_OTHER, (0.42, 0.42), ((0.0, 0.21),)),
})
TRANSIT_LAMP = (236, 236, 222)  # the white bar of a tram or bus signal ("other" light)


def _draw_light_head(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, top: float,
                     kind: str) -> None:
    """A Mapillary-only traffic light hanging from ``top``: one lamp, three in a row, two lamps with a
    bicycle glyph, or a transit signal showing a white bar."""
    label, (w, h), lamps = LIGHT_KINDS[kind]
    housing = _front_quads(cam, z, x - w / 2, x + w / 2, top - h, top)
    canvas.fill(list(housing), label, _jitter(rng, _pick(rng, LIGHT_HOUSING_COLOURS), 4.0), TEX_METAL)
    lit = int(rng.integers(len(lamps)))
    for i, (u, down) in enumerate(lamps):
        centre = (u, top - down)
        if kind == "other":
            bar = _limb((u - 0.13, centre[1]), (u + 0.13, centre[1]), 0.06)
            canvas.fill([_frontal(cam, x, z, bar)], label, TRANSIT_LAMP, TEX_PAINT)
            continue
        colour = LAMP_ON_COLOURS[int(rng.integers(3))] if i == lit else LAMP_OFF
        canvas.fill([_frontal(cam, x, z, _circle(centre, 0.09, n=10))], label, _jitter(rng, colour, 4.0), TEX_PAINT)
        if kind == "cyclists":
            glyph = [_circle((u - 0.04, centre[1] - 0.02), 0.025, n=6), _circle((u + 0.04, centre[1] - 0.02), 0.025, n=6)]
            canvas.fill([_frontal(cam, x, z, g) for g in glyph], label, LAMP_OFF, TEX_PAINT)


def _draw_metal_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                     height: float, label: SceneLabel = POLE, thickness: float = 0.14) -> Colour:
    """A grey upright from ``base`` to ``base + height``; returns its colour."""
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    width = _min_width(cam, z, thickness)
    canvas.fill(list(_front_quads(cam, z, x - width / 2, x + width / 2, base, base + height)), label, metal,
                TEX_METAL)
    return metal


def _draw_light_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                     kind: str, toward_road: float) -> None:
    """A pole with a Mapillary-only traffic light: horizontal ones hang from a mast arm over the road."""
    top = rng.uniform(2.6, 3.1) if kind == "cyclists" else rng.uniform(3.2, 4.5)
    metal = _draw_metal_pole(canvas, cam, rng, x, z, base, top)
    if kind == "horizontal":
        reach = x + toward_road * rng.uniform(2.5, 4.5)
        arm = _front_quads(cam, z, min(x, reach), max(x, reach), base + top - 0.12, base + top)
        canvas.fill(list(arm), POLE, metal, TEX_METAL)
        x = reach
    _draw_light_head(canvas, cam, rng, x, z, base + top - 0.05, kind)


def _draw_utility_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                       base: float) -> None:
    """A tall pole with a cross arm and insulators (utility pole)."""
    height = rng.uniform(8.0, 11.0)
    metal = _draw_metal_pole(canvas, cam, rng, x, z, base, height, UTILITY_POLE, 0.26)
    arm_y = base + height - 0.6
    canvas.fill(list(_front_quads(cam, z, x - 0.9, x + 0.9, arm_y, arm_y + 0.12)), UTILITY_POLE, metal, TEX_METAL)
    insulators = [_front_quads(cam, z, u - 0.04, u + 0.04, arm_y + 0.12, arm_y + 0.3)[0] for u in (x - 0.7, x, x + 0.7)]
    canvas.fill(insulators, UTILITY_POLE, _scaled(metal, 0.7), TEX_METAL)


def _direction_panel(width: float, height: float, point: float) -> np.ndarray:
    """Local outline of a direction sign: a rectangle whose end toward ``point`` (+-1) is a tip."""
    half, tip = width / 2, 0.3 * height
    return np.array([(-half * point, 0.0), ((half - tip) * point, 0.0), (half * point, height / 2),
                     ((half - tip) * point, height), (-half * point, height)])


def _draw_direction_sign(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                         facing_away: bool) -> None:
    """A direction sign on a frame of two posts and two rails; its grey back when it faces away."""
    width, height, bottom = rng.uniform(1.6, 2.6), rng.uniform(0.6, 1.0), rng.uniform(2.2, 2.8)
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    post = _min_width(cam, z, 0.08)
    frame = [_front_quads(cam, z + 0.05, x + u - post / 2, x + u + post / 2, base, base + bottom + height + 0.1)[0]
             for u in (-0.42 * width, 0.42 * width)]
    frame += list(_front_quads(cam, z + 0.03, x - width / 2 - 0.1, x + width / 2 + 0.1,
                               base + bottom + np.array([0.1, height - 0.16]), base + bottom + np.array([0.16, height - 0.1])))
    canvas.fill(frame, SIGN_FRAME, metal, TEX_METAL)
    panel = _frontal(cam, x, z, _direction_panel(width, height, float(rng.choice([-1.0, 1.0]))), base=base + bottom)
    if facing_away:
        canvas.fill([panel], DIRECTION_BACK, _scaled(metal, 0.9), TEX_METAL)
        return
    face, ink = rng.choice(len(SIGN_FRONT_COLOURS), 2, replace=False)
    canvas.fill([panel], DIRECTION_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[face], 5.0), TEX_PAINT)
    rows = base + bottom + height * np.array([0.3, 0.62])
    words = _front_quads(cam, z - 0.01, x - 0.3 * width, x + rng.uniform(0.0, 0.2) * width, rows, rows + 0.1 * height)
    canvas.fill(list(words), DIRECTION_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[ink], 5.0), TEX_PAINT)


def _draw_parking_sign(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                       base: float) -> None:
    """A pole with a blue square sign showing a white P (information parking)."""
    top = rng.uniform(2.4, 2.9)
    _draw_metal_pole(canvas, cam, rng, x, z, base, top)
    plate = _front_quads(cam, z - 0.02, x - 0.27, x + 0.27, base + top - 0.6, base + top)
    canvas.fill(list(plate), PARKING_SIGN, _jitter(rng, SIGN_FRONT_COLOURS[1], 5.0), TEX_PAINT)
    letter = _word_cells("P", (0.09, 0.09)) + [0.0, base + top - 0.52]
    canvas.fill([_frontal(cam, x, z - 0.03, cell) for cell in letter], PARKING_SIGN, SIGN_FRONT_COLOURS[2], TEX_PAINT)


def _draw_temporary_sign(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float,
                         facing_away: bool) -> None:
    """A road-works sign on a stand of splayed legs (sign frame): yellow with a black symbol, or its back."""
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    legs = [_limb((0.0, 0.8), (u, 0.0), 0.05) for u in (-0.45, 0.45)]
    canvas.fill([_frontal(cam, x, z + 0.05, leg) for leg in legs], SIGN_FRAME, metal, TEX_METAL)
    r = rng.uniform(0.4, 0.55)
    triangle = np.array([(-r, 0.75), (r, 0.75), (0.0, 0.75 + 1.7 * r)])
    if facing_away:
        canvas.fill([_frontal(cam, x, z, triangle)], TEMPORARY_SIGN_BACK, _scaled(metal, 0.9), TEX_METAL)
        return
    canvas.fill([_frontal(cam, x, z, triangle)], TEMPORARY_SIGN_FRONT, _jitter(rng, SIGN_FRONT_COLOURS[3], 5.0),
                TEX_PAINT)
    symbol = _limb((0.0, 0.85 + 0.3 * r), (0.0, 0.75 + 1.2 * r), 0.12 * r)
    canvas.fill([_frontal(cam, x, z - 0.01, symbol)], TEMPORARY_SIGN_FRONT, LAMP_OFF, TEX_PAINT)


def _draw_banner_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                      toward_road: float) -> None:
    """A pole with an arm from which a vertical fabric banner hangs."""
    top = rng.uniform(4.0, 6.0)
    metal = _draw_metal_pole(canvas, cam, rng, x, z, base, top)
    reach = x + toward_road * 0.8
    canvas.fill(list(_front_quads(cam, z, min(x, reach), max(x, reach), base + top - 0.3, base + top - 0.22)), POLE,
                metal, TEX_METAL)
    cloth, stripe = rng.choice(len(STREET_OBJECT_COLOURS), 2, replace=False)
    u0, u1 = sorted((x + toward_road * 0.15, x + toward_road * 0.75))
    length = rng.uniform(1.2, 1.8)
    canvas.fill(list(_front_quads(cam, z - 0.02, u0, u1, base + top - 0.3 - length, base + top - 0.3)), BANNER,
                _jitter(rng, STREET_OBJECT_COLOURS[cloth]), TEX_FABRIC)
    canvas.fill(list(_front_quads(cam, z - 0.03, u0, u1, base + top - 0.3 - 0.6 * length, base + top - 0.3 - 0.45 * length)),
                BANNER, _jitter(rng, STREET_OBJECT_COLOURS[stripe]), TEX_FABRIC)


def _draw_cctv_camera(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, height: float,
                      toward_road: float) -> None:
    """A camera body on a bracket with a dark lens, at ``height`` on a wall or a pole top."""
    colour = _jitter(rng, _pick(rng, STREET_OBJECT_COLOURS))
    tip = x + toward_road * 0.4
    bracket = _limb((x, height), (tip, height - 0.1), 0.05)
    canvas.fill([_frontal(cam, 0.0, z, bracket)], CCTV_CAMERA, _scaled(colour, 0.7), TEX_METAL)
    body = _front_quads(cam, z, min(tip, tip + toward_road * 0.35), max(tip, tip + toward_road * 0.35),
                        height - 0.25, height - 0.08)
    canvas.fill(list(body), CCTV_CAMERA, colour, TEX_METAL)
    lens = _circle((tip + toward_road * 0.35, height - 0.165), 0.06, n=8)
    canvas.fill([_frontal(cam, 0.0, z - 0.01, lens)], CCTV_CAMERA, VEHICLE_GLASS, TEX_GLASS)


def _draw_cctv_pole(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                    toward_road: float) -> None:
    """A slim pole with a CCTV camera at its top."""
    top = rng.uniform(3.5, 5.0)
    _draw_metal_pole(canvas, cam, rng, x, z, base, top, thickness=0.1)
    _draw_cctv_camera(canvas, cam, rng, x, z, base + top, toward_road)


def _curb_spot(rng: np.random.Generator, cam: _Camera, street: _Street, near: float,
               far: float) -> tuple[int, float, float, float]:
    """(side, sign, x, z) of a spot in view near a curb on a side with a sidewalk."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    side, sign = sides[int(rng.integers(len(sides)))]
    x = sign * (street.curb[side] + rng.uniform(0.3, 0.7))
    return side, sign, x, _depth_in_view(rng, cam, x, near, far)


def _temporary_sign_items(street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """The sign before road works and, often, the back of one after them (for oncoming traffic)."""
    if detail.road_works is None:
        return []
    side, z0, z1 = detail.road_works
    sign, edge = SIDES[side][1], street.road[side]
    x = sign * (edge - street.lane_width / 2)
    items = [(z0 - 2.5, functools.partial(_draw_temporary_sign, x=x, z=z0 - 2.5, facing_away=False))]
    if detail.rng.random() < 0.7:
        x_back = sign * (edge - street.lane_width - 0.6)
        items.append((z1 + 1.5, functools.partial(_draw_temporary_sign, x=x_back, z=z1 + 1.5, facing_away=True)))
    return items


def _utility_pole_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """A row of up to three utility poles along the outer edge of one sidewalk."""
    rng = detail.rng
    if rng.random() > MAPILLARY_PRESENCE["utility_poles"]:
        return []
    side, sign, _, z = _curb_spot(rng, cam, street, street.z_bottom * 1.3, 20.0)
    x = sign * max(street.walk[side] - 0.3, street.curb[side] + 0.3)
    zs = z + np.cumsum(np.concatenate(([0.0], rng.uniform(25.0, 40.0, int(rng.integers(0, 3))))))
    return [(float(zk), functools.partial(_draw_utility_pole, x=x, z=float(zk), base=street.curb_height)) for zk in zs]


def _mapillary_pole_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """Poles and frames drawn only for Mapillary: traffic lights of the other kinds, utility poles,
    direction signs, a parking sign, a banner, a CCTV camera and the temporary signs of road works."""
    rng, p = detail.rng, MAPILLARY_PRESENCE
    items = _temporary_sign_items(street, detail)
    if not any(street.walk[s] > street.curb[s] for s, _ in SIDES):
        return items
    h, near = street.curb_height, street.z_bottom * 1.1
    if rng.random() < p["mapillary_lights"]:
        for _ in range(int(rng.integers(1, 3))):
            side, sign, x, z = _curb_spot(rng, cam, street, near, 45.0)
            kind = tuple(LIGHT_KINDS)[int(rng.integers(len(LIGHT_KINDS)))]
            items.append((z, functools.partial(_draw_light_pole, x=x, z=z, base=h, kind=kind, toward_road=-sign)))
    items += _utility_pole_items(cam, street, detail)
    if rng.random() < p["direction_signs"]:
        for _ in range(int(rng.integers(1, 3))):
            side, sign, x, z = _curb_spot(rng, cam, street, near * 1.2, 35.0)
            items.append((z, functools.partial(_draw_direction_sign, x=x + sign * 0.6, z=z, base=h,
                                               facing_away=bool(rng.random() < 0.4))))
    if rng.random() < p["parking_sign"]:
        _, _, x, z = _curb_spot(rng, cam, street, near, 35.0)
        items.append((z, functools.partial(_draw_parking_sign, x=x, z=z, base=h)))
    for key, draw in (("banner", _draw_banner_pole), ("cctv_camera", _draw_cctv_pole)):
        if rng.random() < p[key]:
            side, sign, x, z = _curb_spot(rng, cam, street, near, 35.0)
            items.append((z, functools.partial(draw, x=x, z=z, base=h, toward_road=-sign)))
    return items
