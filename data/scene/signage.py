"""Signage drawn only for Mapillary (signs that are not traffic signs): store signs over shop fronts,
street-name plates and wall adverts on facades, and free-standing billboards and information boards
on posts, seen from behind (signage back) when they face away.

Every face uses one print palette; siblings differ by size, shape and height: a store sign is a long
thin band at 3 m, a name plate a small plate near a facade's end, an advert a large panel high on a
wall or on legs, an information board a medium panel at eye height. Backs are grey metal."""

from __future__ import annotations

import functools

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import _depth_in_view, _front_quads, _min_width, _side_quads
from topics.data.scene.labels import AD_SIGN, INFO_SIGN, OTHER_SIGN, POLE, SIGNAGE_BACK, STORE_SIGN, SceneLabel
from topics.data.scene.palette import METAL_COLOURS, SIGNAGE_COLOURS, TEX_METAL, TEX_PAINT, _jitter, _pick, _scaled
from topics.data.scene.presence import MAPILLARY_PRESENCE
from topics.data.scene.street import SIDES, _Street, _StreetDetail

FACADE_SIGNS_UP_TO = 60.0  # metres: farther facade signs are a pixel or less


def _print_colours(rng: np.random.Generator) -> tuple:
    """Background and lettering colours of one sign face."""
    back, front = rng.choice(len(SIGNAGE_COLOURS), 2, replace=False)
    return _jitter(rng, SIGNAGE_COLOURS[back], 6.0), _jitter(rng, SIGNAGE_COLOURS[front], 6.0)


def _draw_side_panel(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, label: SceneLabel, x: float,
                     zs: tuple[float, float], ys: tuple[float, float]) -> None:
    """A printed panel on the plane X = x with a row of lettering bars."""
    (z0, z1), (y0, y1) = zs, ys
    colour, ink = _print_colours(rng)
    canvas.fill(list(_side_quads(cam, x, z0, z1, y0, y1)), label, colour, TEX_PAINT)
    pitch = (y1 - y0) * 0.8
    starts = np.arange(z0 + pitch * 0.4, z1 - pitch * 0.6, pitch)
    bars = _side_quads(cam, x, starts, starts + pitch * 0.55, y0 + 0.25 * (y1 - y0), y1 - 0.25 * (y1 - y0))
    canvas.fill(list(bars), label, ink, TEX_PAINT)


def _draw_facade_signs(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, sign: float,
                       z0: float, z1: float, height: float) -> None:
    """Store sign, name plate and wall advert on one facade segment in the plane X = x."""
    if z0 > FACADE_SIGNS_UP_TO:
        return
    face = x - sign * 0.05  # just in front of the wall
    if rng.random() < MAPILLARY_PRESENCE["store_sign_per_facade"]:
        start = rng.uniform(z0 + 0.5, max(z0 + 0.6, z1 - 4.0))
        bottom = rng.uniform(2.6, 3.2)
        _draw_side_panel(canvas, cam, rng, STORE_SIGN, face, (start, min(z1 - 0.3, start + rng.uniform(3.0, 9.0))),
                         (bottom, bottom + rng.uniform(0.5, 0.9)))
    if rng.random() < MAPILLARY_PRESENCE["name_plate_per_facade"]:
        start = z0 + rng.uniform(0.3, 0.8)
        plate = _side_quads(cam, face, start, start + 0.7, 2.5, 2.8)
        canvas.fill(list(plate), OTHER_SIGN, _jitter(rng, _pick(rng, SIGNAGE_COLOURS), 6.0), TEX_PAINT)
    if height > 9.0 and z1 - z0 > 6.0 and rng.random() < MAPILLARY_PRESENCE["wall_advert_per_facade"]:
        start = rng.uniform(z0 + 0.5, z1 - 5.5)
        bottom = rng.uniform(4.5, height - 4.0)
        _draw_side_panel(canvas, cam, rng, AD_SIGN, face, (start, start + rng.uniform(4.0, 5.5)),
                         (bottom, bottom + rng.uniform(2.5, 3.5)))


def _draw_board(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z: float, base: float,
                size: tuple[float, float, float], label: SceneLabel, facing_away: bool) -> None:
    """A panel ``size`` = (width, bottom, top) on two posts facing the camera, or its grey back."""
    width, bottom, top = size
    metal = _jitter(rng, _pick(rng, METAL_COLOURS), 5.0)
    post = _min_width(cam, z, 0.1)
    for u in (-0.42 * width, 0.42 * width):
        canvas.fill(list(_front_quads(cam, z + 0.05, x + u - post / 2, x + u + post / 2, base, base + top)), POLE,
                    metal, TEX_METAL)
    panel = _front_quads(cam, z, x - width / 2, x + width / 2, base + bottom, base + top)
    if facing_away:
        canvas.fill(list(panel), SIGNAGE_BACK, _scaled(metal, 0.9), TEX_METAL)
        return
    colour, ink = _print_colours(rng)
    canvas.fill(list(panel), label, colour, TEX_PAINT)
    rows = np.linspace(bottom + 0.2 * (top - bottom), top - 0.2 * (top - bottom), 3)
    bars = _front_quads(cam, z - 0.01, x - 0.35 * width, x + rng.uniform(0.0, 0.35) * width, base + rows - 0.05,
                        base + rows + 0.05)
    canvas.fill(list(bars), label, ink, TEX_PAINT)


def _signage_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """A billboard beyond a sidewalk and an information board on one, each maybe facing away."""
    rng = detail.rng
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s] + 1.5]
    if not sides:
        return []
    items = []
    if rng.random() < MAPILLARY_PRESENCE["billboard"]:
        side, sign = sides[int(rng.integers(len(sides)))]
        x = sign * (street.walk[side] - 0.4)
        z = _depth_in_view(rng, cam, x, max(street.z_bottom * 2.0, 12.0), 45.0)
        size = (rng.uniform(3.0, 5.0), rng.uniform(2.2, 3.0), rng.uniform(4.8, 6.0))
        items.append((z, functools.partial(_draw_board, x=x, z=z, base=street.curb_height, size=size, label=AD_SIGN,
                                           facing_away=bool(rng.random() < 0.4))))
    if rng.random() < MAPILLARY_PRESENCE["info_board"]:
        side, sign = sides[int(rng.integers(len(sides)))]
        x = sign * rng.uniform(street.curb[side] + 0.8, street.walk[side] - 0.5)
        z = _depth_in_view(rng, cam, x, street.z_bottom * 1.2, 30.0)
        size = (rng.uniform(0.9, 1.4), rng.uniform(0.7, 0.9), rng.uniform(1.9, 2.3))
        items.append((z, functools.partial(_draw_board, x=x, z=z, base=street.curb_height, size=size, label=INFO_SIGN,
                                           facing_away=bool(rng.random() < 0.45))))
    return items
