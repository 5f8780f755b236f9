"""Street furniture (depth-sorted objects on the sidewalks): trees, poles carrying a sign, a traffic
light or a lamp head, and bins and benches (static)."""

from __future__ import annotations

import functools

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import Polygon, _blob, _circle, _front_quads, _frontal, _ground_quad, _limb, _log_uniform, _min_width, _outline
from topics.data.scene.labels import POLE, SIGN_BACK, SIGN_FRONT, STATIC, TERRAIN, TRAFFIC_LIGHT, VEGETATION
from topics.data.scene.palette import (
    LAMP_OFF,
    LAMP_ON_COLOURS,
    LIGHT_HOUSING_COLOURS,
    METAL_COLOURS,
    SIGN_FRONT_COLOURS,
    STATIC_COLOURS,
    TERRAIN_COLOURS,
    TEX_BARK,
    TEX_FOLIAGE,
    TEX_GRASS,
    TEX_METAL,
    TEX_PAINT,
    TRUNK_COLOURS,
    VEGETATION_COLOURS,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import PRESENCE
from topics.data.scene.street import SIDES, _Street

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
