"""Roadside structures: facades, walls, fences, hedges, guard rails (the planes parallel to the road),
and the shadow a building row casts across the street. For Mapillary also the signage on facades, a
garage at the end of a driveway, concrete blocks, bollards (other barrier), lane separators, and as
depth-sorted objects a bridge over the street, a tunnel portal and the temporary barriers of road
works. Every barrier and structure takes the construction colours (guard rails metal); siblings
differ by shape, height and place."""

from __future__ import annotations

import functools

import numpy as np

from topics.data.scene.camera import _Camera
from topics.data.scene.canvas import _Canvas, _DrawFn
from topics.data.scene.geometry import (
    _bumpy_band,
    _circle,
    _depth_in_view,
    _front_quads,
    _frontal,
    _ground_quad,
    _log_uniform,
    _min_width,
    _posts,
    _side_quads,
    _visible,
)
from topics.data.scene.labels import (
    BRIDGE,
    BUILDING,
    CONCRETE_BLOCK,
    FENCE,
    GARAGE,
    GUARD_RAIL,
    OTHER_BARRIER,
    SEPARATOR,
    TEMPORARY_BARRIER,
    TUNNEL,
    VEGETATION,
    WALL,
    SceneLabel,
)
from topics.data.scene.palette import (
    CONSTRUCTION_COLOURS,
    METAL_COLOURS,
    STRIPE_COLOUR,
    TEX_FOLIAGE,
    TEX_GLASS,
    TEX_METAL,
    TEX_PAINT,
    TEX_PLASTER,
    VEGETATION_COLOURS,
    WINDOW_COLOURS,
    Colour,
    _jitter,
    _pick,
    _scaled,
)
from topics.data.scene.presence import MAPILLARY_PRESENCE, PRESENCE
from topics.data.scene.signage import _draw_facade_signs
from topics.data.scene.street import SIDES, _Street, _StreetDetail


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
                  side: int, sign: float, detail: _StreetDetail | None) -> None:
    """A row of buildings along one building line, far to near (with signage for Mapillary)."""
    x = sign * street.line[side]
    for z0, z1, height in reversed(_facade_segments(rng, street.z_near, street.z_end)):
        colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
        end = _front_quads(cam, z0, x, x + sign * 12.0, 0.0, height)[0]
        face = _side_quads(cam, x, z0, z1, 0.0, height)[0]
        canvas.fill([end], BUILDING, _scaled(colour, 0.72), TEX_PLASTER, record=True)
        canvas.fill([face], BUILDING, colour, TEX_PLASTER, record=True)
        _draw_windows_side(canvas, cam, rng, x, (z0, z1), height)
        if detail is not None:
            _draw_facade_signs(canvas, cam, detail.rng, x, sign, z0, z1, height)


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


def _draw_garage(canvas: _Canvas, cam: _Camera, street: _Street, detail: _StreetDetail) -> None:
    """A garage with a ribbed roller door where the driveway meets the building line."""
    if detail.driveway is None:
        return
    rng = detail.rng
    side, z0, z1 = detail.driveway
    sign, h = SIDES[side][1], street.curb_height
    x, top = sign * (street.line[side] - 0.15), h + rng.uniform(2.5, 3.0)
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
    if not street.buildings[side]:  # free-standing: its near end shows too
        canvas.fill(list(_front_quads(cam, z0 - 0.4, x, x + sign * 6.0, h, top)), GARAGE, _scaled(colour, 0.75),
                    TEX_PLASTER)
    canvas.fill(list(_side_quads(cam, x, z0 - 0.4, z1 + 0.4, h, top)), GARAGE, colour, TEX_PLASTER)
    door = _scaled(_pick(rng, METAL_COLOURS), 0.9)
    canvas.fill(list(_side_quads(cam, x, z0 + 0.1, z1 - 0.1, h, top - 0.4)), GARAGE, door, TEX_METAL)
    ribs = np.arange(h + 0.3, top - 0.5, 0.3)
    canvas.fill(_visible(_side_quads(cam, x, z0 + 0.1, z1 - 0.1, ribs, ribs + 0.05), 0.6), GARAGE,
                _scaled(door, 0.75), TEX_METAL)


def _draw_concrete_blocks(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """A row of concrete blocks inside one road edge, far to near (face toward the road, near end)."""
    side, sign = SIDES[int(rng.integers(2))]
    x_face, x_back = sign * (street.road[side] - 0.65), sign * (street.road[side] - 0.05)
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS[:2] + CONSTRUCTION_COLOURS[4:6]))
    length = rng.uniform(2.0, 3.0)
    starts = rng.uniform(street.z_bottom * 1.1, 18.0) + np.arange(int(rng.integers(3, 10))) * (length + 0.15)
    for z0 in starts[::-1]:
        canvas.fill(list(_side_quads(cam, x_face, z0, z0 + length, 0.0, 0.8)), CONCRETE_BLOCK, colour, TEX_PLASTER)
        canvas.fill(list(_front_quads(cam, z0, min(x_face, x_back), max(x_face, x_back), 0.0, 0.8)), CONCRETE_BLOCK,
                    _scaled(colour, 0.8), TEX_PLASTER)


def _draw_post_row(canvas: _Canvas, cam: _Camera, label: SceneLabel, x: float, zs: np.ndarray, base: float,
                   height: float, colour: Colour) -> None:
    """Upright posts at X = x with a reflective band near the top (bollards, lane delineators)."""
    width = _min_width(cam, float(zs.min()) if len(zs) else 1.0, 0.14)
    canvas.fill(list(_posts(cam, zs[::-1], x, width, base, base + height)), label, colour, TEX_PAINT)
    bands = _posts(cam, zs[::-1], x, width, base + 0.75 * height, base + 0.88 * height)
    canvas.fill(_visible(bands, 0.6), label, STRIPE_COLOUR, TEX_PAINT)


def _draw_bollards(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """A row of bollards along one curb, on the sidewalk (other barrier)."""
    sides = [(s, g) for s, g in SIDES if street.walk[s] > street.curb[s]]
    if not sides:
        return
    side, sign = sides[int(rng.integers(len(sides)))]
    zs = rng.uniform(street.z_bottom * 1.1, 15.0) + np.arange(int(rng.integers(4, 12))) * rng.uniform(1.5, 2.5)
    colour = _jitter(rng, _scaled(_pick(rng, CONSTRUCTION_COLOURS), 0.7))
    _draw_post_row(canvas, cam, OTHER_BARRIER, sign * (street.curb[side] + 0.3), zs, street.curb_height, 0.9, colour)


def _draw_separator(canvas: _Canvas, cam: _Camera, detail: _StreetDetail) -> None:
    """A low kerb with delineator posts along the centre lane line (lane separator)."""
    rng = detail.rng
    z0, z1 = detail.centre_z
    x = detail.centre_x
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
    canvas.fill(list(_side_quads(cam, x, z0, z1, 0.0, 0.15)), SEPARATOR, _scaled(colour, 0.85), TEX_PLASTER)
    _draw_post_row(canvas, cam, SEPARATOR, x, np.arange(z0, z1, rng.uniform(2.0, 3.5)), 0.0, 0.8, colour)


def _draw_rail_segment(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator) -> None:
    """A stretch of guard rail along one curb (more guard rail than the rare guarded roads give)."""
    side, sign = SIDES[int(rng.integers(2))]
    x = sign * (street.curb[side] - 0.25)
    z0 = _depth_in_view(rng, cam, x, street.z_bottom, 25.0)
    z1 = z0 + rng.uniform(15.0, 60.0)
    colour = _jitter(rng, _pick(rng, METAL_COLOURS))
    zs = np.arange(z0, z1, rng.uniform(2.0, 4.0))
    canvas.fill(_visible(_side_quads(cam, x, zs, zs + 0.12, 0.0, 0.75), 0.6), GUARD_RAIL, _scaled(colour, 0.8), TEX_METAL)
    canvas.fill(list(_side_quads(cam, x, z0, z1, 0.45, 0.8)), GUARD_RAIL, colour, TEX_METAL)


def _draw_mapillary_roadside(canvas: _Canvas, cam: _Camera, street: _Street, detail: _StreetDetail) -> None:
    """Garage, concrete blocks, bollards, a guard rail stretch and the separator, in front of the
    shared roadside."""
    rng = detail.rng
    _draw_garage(canvas, cam, street, detail)
    if rng.random() < MAPILLARY_PRESENCE["guard_rail_segment"]:
        _draw_rail_segment(canvas, cam, street, rng)
    if rng.random() < MAPILLARY_PRESENCE["concrete_blocks"]:
        _draw_concrete_blocks(canvas, cam, street, rng)
    if rng.random() < MAPILLARY_PRESENCE["bollards"]:
        _draw_bollards(canvas, cam, street, rng)
    if detail.centre == "separator":
        _draw_separator(canvas, cam, detail)


def _draw_roadside(canvas: _Canvas, cam: _Camera, street: _Street, rng: np.random.Generator,
                   detail: _StreetDetail | None = None) -> None:
    """All structures parallel to the road, outer planes first (Mapillary extras with ``detail``)."""
    _draw_cross_facade(canvas, cam, street, rng)
    for side, sign in SIDES:
        if street.buildings[side]:
            _draw_facades(canvas, cam, street, rng, side, sign, detail)
        else:
            _draw_open_side(canvas, cam, street, rng, side, sign)
        _draw_low_structures(canvas, cam, street, rng, side, sign)
        if street.guard_rail[side]:
            _draw_guard_rail(canvas, cam, street, rng, side, sign)
    if detail is not None:
        _draw_mapillary_roadside(canvas, cam, street, detail)


def _span_between_lines(street: _Street, extra: float) -> tuple[float, float]:
    """X range across the street up to the building lines (``extra`` metres further on open sides)."""
    left = street.line[0] + (0.0 if street.buildings[0] else extra)
    right = street.line[1] + (0.0 if street.buildings[1] else extra)
    return -left, right


def _draw_bridge(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, street: _Street, z: float) -> None:
    """A bridge over the street: pillars beside the road, the deck's underside, front face and parapet."""
    x0, x1 = _span_between_lines(street, 40.0)
    bottom = rng.uniform(4.5, 6.5)
    top = bottom + rng.uniform(1.0, 1.8)
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
    pillars = [sign * (max(street.walk[side], street.road[side] + 1.0) + 0.5) for side, sign in SIDES]
    for px in pillars:
        canvas.fill(list(_front_quads(cam, z + 1.0, px - 0.45, px + 0.45, 0.0, bottom)), BRIDGE,
                    _scaled(colour, 0.8), TEX_PLASTER)
    canvas.fill([_ground_quad(cam, x0, x1, z, z + rng.uniform(8.0, 12.0), bottom)], BRIDGE, _scaled(colour, 0.6),
                TEX_PLASTER)
    canvas.fill(list(_front_quads(cam, z, x0, x1, bottom, top)), BRIDGE, colour, TEX_PLASTER)
    canvas.fill(list(_front_quads(cam, z, x0, x1, top, top + 0.9)), BRIDGE, _scaled(colour, 1.1), TEX_PLASTER)


def _draw_tunnel(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, street: _Street, z: float) -> None:
    """A tunnel portal across the street with a dark arched opening over the road."""
    x0, x1 = _span_between_lines(street, 30.0)
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS))
    canvas.fill(list(_front_quads(cam, z, x0, x1, 0.0, rng.uniform(7.0, 12.0))), TUNNEL, colour, TEX_PLASTER)
    half, centre = (street.road[0] + street.road[1]) / 2 + 0.5, (street.road[1] - street.road[0]) / 2
    spring = rng.uniform(3.8, 4.8)
    arch = _circle((0.0, spring), half, 1.6, 16)
    arch = np.concatenate(([(half, 0.0)], arch[:9], [(-half, 0.0)]))  # the upper half and the walls
    canvas.fill([_frontal(cam, centre, z, arch)], TUNNEL, _scaled(colour, 0.25), TEX_PLASTER)


def _draw_temporary_panel(canvas: _Canvas, cam: _Camera, rng: np.random.Generator, x: float, z0: float, z1: float,
                          across: tuple[float, float] | None) -> None:
    """One striped barrier panel on feet, along the closed lane (or across it when ``across``)."""
    colour = _jitter(rng, _pick(rng, CONSTRUCTION_COLOURS[2:4]), 5.0)
    if across is None:
        panel = _side_quads(cam, x, z0, z1, 0.25, 1.0)
        stripes = _side_quads(cam, x, z0, z1, np.array([0.4, 0.7]), np.array([0.52, 0.82]))
        feet = _side_quads(cam, x, np.array([z0, z1 - 0.12]), np.array([z0 + 0.12, z1]), 0.0, 0.25)
    else:
        panel = _front_quads(cam, z0, *across, 0.25, 1.0)
        stripes = _front_quads(cam, z0, *across, np.array([0.4, 0.7]), np.array([0.52, 0.82]))
        feet = _front_quads(cam, z0, np.array([across[0], across[1] - 0.12]), np.array([across[0] + 0.12, across[1]]),
                            0.0, 0.25)
    canvas.fill(list(feet), TEMPORARY_BARRIER, _scaled(colour, 0.6), TEX_PAINT)
    canvas.fill(list(panel), TEMPORARY_BARRIER, colour, TEX_PAINT)
    canvas.fill(list(stripes), TEMPORARY_BARRIER, STRIPE_COLOUR, TEX_PAINT)


def _structure_items(cam: _Camera, street: _Street, detail: _StreetDetail) -> list[tuple[float, _DrawFn]]:
    """A bridge over the street, a tunnel portal where it ends, and the road-works barriers."""
    rng = detail.rng
    items = []
    if rng.random() < MAPILLARY_PRESENCE["bridge"]:
        z = rng.uniform(25.0, 80.0)
        items.append((z, functools.partial(_draw_bridge, street=street, z=z)))
    far = min(110.0, street.z_end - 5.0)
    if far > 45.0 and rng.random() < MAPILLARY_PRESENCE["tunnel"]:
        z = rng.uniform(45.0, far)
        items.append((z, functools.partial(_draw_tunnel, street=street, z=z)))
    if detail.road_works is not None:
        side, z0, z1 = detail.road_works
        sign, edge = SIDES[side][1], street.road[side]
        x = sign * (edge - street.lane_width + 0.5)
        across = tuple(sorted((x, sign * (edge - 0.3))))
        items.append((z0, functools.partial(_draw_temporary_panel, x=x, z0=z0, z1=z0, across=across)))
        for start in np.arange(z0, z1 - 1.0, 1.35):
            items.append((float(start), functools.partial(_draw_temporary_panel, x=x, z0=float(start),
                                                          z1=float(start) + 1.2, across=None)))
    return items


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
