"""Roadside structures: facades, walls, fences, hedges, guard rails (the planes parallel to the road),
and the shadow a building row casts across the street."""

from __future__ import annotations

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas
from topics.data.scene.geometry import Polygon, _front_quads, _ground_quad, _log_uniform, _side_quads, _visible
from topics.data.scene.labels import BUILDING, FENCE, GUARD_RAIL, VEGETATION, WALL
from topics.data.scene.palette import (
    CONSTRUCTION_COLOURS,
    METAL_COLOURS,
    TEX_FOLIAGE,
    TEX_GLASS,
    TEX_METAL,
    TEX_PLASTER,
    VEGETATION_COLOURS,
    WINDOW_COLOURS,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import PRESENCE
from topics.data.scene.street import SIDES, _Street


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
